// Pose errors, matching, recognition-rate arithmetic, BOP recalls and the CSV files of the
// evaluation, on the embedded default parts and hand-made tables.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/core.hpp>
#include <random>

#include "core/errors.h"
#include "eval/eval.h"
#include "io/config.h"
#include "render/render.h"
#include "synth/synth.h"

namespace cascade {
namespace {

namespace fs = std::filesystem;

// Default parts: 1 hex nut (6-fold discrete), 2 flanged bushing (continuous), 9 l_bracket
// (asymmetric).
constexpr int kHexNut = 1, kBushing = 2, kBracket = 9;

const ObjectModel& Part(int id) {
  static const std::vector<ObjectModel> parts = DefaultParts();
  for (const ObjectModel& m : parts)
    if (m.id == id) return m;
  throw std::runtime_error("no part");
}

const EvalModel& Eval(int id) {
  static std::map<int, std::unique_ptr<EvalModel>> cache;
  auto& m = cache[id];
  if (!m) m = std::make_unique<EvalModel>(Part(id), EvalOptions().max_model_points);
  return *m;
}

Rigid3d SomePose() {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(-0.7, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(2.1, Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  return Rigid3d(r, Eigen::Vector3d(20, -15, 700));
}

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::path(CASCADE_TEST_OUTPUT_DIR) / "eval_metrics" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(EvalOptions, DefaultsPassAndBadValuesFail) {
  EvalOptions o;
  EXPECT_NO_THROW(o.Check());
  o.km = {};
  EXPECT_THROW(o.Check(), InputError);
  o = EvalOptions();
  o.vsd_delta = 0;
  EXPECT_THROW(o.Check(), InputError);
  o = EvalOptions();
  o.mspd_thresholds = {5, -1};
  EXPECT_THROW(o.Check(), InputError);
}

TEST(PoseErrors, AddOfIdenticalPosesIsZero) {
  const Rigid3d pose = SomePose();
  for (int id : {kHexNut, kBracket}) {
    EXPECT_NEAR(AddError(Eval(id), pose, pose), 0.0, 1e-9);
    EXPECT_NEAR(AdiError(Eval(id), pose, pose), 0.0, 1e-9);
    EXPECT_NEAR(MssdError(Eval(id), pose, pose), 0.0, 1e-9);
    EXPECT_NEAR(MspdError(Eval(id), pose, pose, Camera::KinectV1()), 0.0, 1e-9);
    const RtError rt = RotationTranslationError(Eval(id), pose, pose);
    EXPECT_NEAR(rt.rotation, 0.0, 1e-6);
    EXPECT_NEAR(rt.translation, 0.0, 1e-9);
  }
}

TEST(PoseErrors, PureTranslationGivesAddDelta) {
  const Rigid3d truth = SomePose();
  for (double delta : {1.0, 7.5, 40.0}) {
    Rigid3d est = truth;
    est.translation += delta * Eigen::Vector3d(2, -1, 2).normalized();
    EXPECT_NEAR(AddError(Eval(kBracket), est, truth), delta, 1e-9);
    EXPECT_NEAR(MssdError(Eval(kBracket), est, truth), delta, 1e-9);
    EXPECT_NEAR(RotationTranslationError(Eval(kBracket), est, truth).translation, delta, 1e-9);
    // The closest point is never farther than the corresponding one.
    EXPECT_LE(AdiError(Eval(kBracket), est, truth), delta + 1e-9);
    EXPECT_GT(AdiError(Eval(kBracket), est, truth), 0.0);
  }
  // A shift along x at depth z moves every projection by about fx * delta / z.
  Rigid3d est = truth;
  est.translation.x() += 5.0;
  const double mspd = MspdError(Eval(kBracket), est, truth, Camera::KinectV1());
  const double expected = Camera::KinectV1().fx() * 5.0 / truth.translation.z();
  EXPECT_NEAR(mspd, expected, 0.15 * expected);
}

TEST(PoseErrors, RotationErrorIsTheAngle) {
  const Rigid3d truth = SomePose();
  Rigid3d est = truth;
  est.rotation = truth.rotation *
                 Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const RtError rt = RotationTranslationError(Eval(kBracket), est, truth);
  EXPECT_NEAR(rt.rotation, 0.3, 1e-9);
  EXPECT_NEAR(rt.translation, 0.0, 1e-9);
}

TEST(PoseErrors, SymmetricModelRotatedBySymmetryHasZeroAdiButNonzeroAdd) {
  const EvalModel& nut = Eval(kHexNut);
  ASSERT_TRUE(nut.symmetric());
  ASSERT_GE(Part(kHexNut).symmetries_discrete.size(), 1u);
  const Rigid3d truth = SomePose();
  for (const Rigid3d& s : Part(kHexNut).symmetries_discrete) {
    const Rigid3d est = truth * s;
    EXPECT_GT(AddError(nut, est, truth), 1.0);
    EXPECT_NEAR(AdiError(nut, est, truth), 0.0, 1e-3);
    EXPECT_NEAR(MssdError(nut, est, truth), 0.0, 1e-3);
    EXPECT_NEAR(MspdError(nut, est, truth, Camera::KinectV1()), 0.0, 1e-3);
    EXPECT_NEAR(RotationTranslationError(nut, est, truth).rotation, 0.0, 1e-6);
    EXPECT_NEAR(PoseError(nut, est, truth), AdiError(nut, est, truth), 1e-12);
  }
  // Continuous symmetry: any angle about the axis, up to the tessellation (64 segments: a vertex is
  // up to half a segment, about 1.7 mm on the rim, from the closest vertex of the turned model;
  // measured ADI 0.9 mm) and the BOP discretisation (0.01 rad steps).
  const EvalModel& bushing = Eval(kBushing);
  const ContinuousSymmetry axis = Part(kBushing).symmetries_continuous.at(0);
  const Rigid3d spin(Eigen::AngleAxisd(1.234, axis.axis.normalized()).toRotationMatrix(),
                     Eigen::Vector3d::Zero());
  const Rigid3d est = truth * spin;
  EXPECT_GT(AddError(bushing, est, truth), 5.0);
  EXPECT_LT(AdiError(bushing, est, truth), 0.02 * bushing.diameter());
  EXPECT_LT(MssdError(bushing, est, truth), 0.02 * bushing.diameter());
  // The asymmetric bracket uses ADD.
  EXPECT_FALSE(Eval(kBracket).symmetric());
  EXPECT_EQ(PoseError(Eval(kBracket), est, truth), AddError(Eval(kBracket), est, truth));
}

TEST(PoseErrors, ClosestPointGridEqualsBruteForce) {
  const EvalModel& m = Eval(kBracket);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 300; ++i) {
    // Near the surface, inside the box and far outside it.
    const double scale = i < 100 ? 0.3 : (i < 200 ? 0.8 : 5.0);
    const Eigen::Vector3d q = scale * m.diameter() * Eigen::Vector3d(u(rng), u(rng), u(rng));
    double best = 1e30;
    for (const auto& p : m.points()) best = std::min(best, (p - q).norm());
    ASSERT_NEAR(m.ClosestPointDistance(q), best, 1e-9) << "query " << q.transpose();
  }
}

TEST(PoseErrors, VsdIsZeroForIdenticalPosesAndGrowsWithDepthOffset) {
  const Camera camera = Camera::KinectV1();
  Renderer renderer;
  const int index = renderer.AddModel(Part(kBracket));
  const Rigid3d truth = SomePose();
  RenderOptions ro;
  ro.outputs = kRenderDepth;
  const cv::Mat scene = renderer.Render(index, truth, camera, {}, ro).depth;
  const EvalOptions o;
  const std::vector<double> same =
      VsdErrors(renderer, index, Eval(kBracket), truth, truth, scene, camera, o);
  ASSERT_EQ(same.size(), o.vsd_taus.size());
  for (double e : same) EXPECT_NEAR(e, 0.0, 1e-9);

  // 30 mm farther: every overlapping pixel differs by about 30 mm (> tau for tau <= 25), so the
  // error is about 1 there and much smaller for tau >= 35.
  Rigid3d far = truth;
  far.translation *= (truth.translation.norm() + 30.0) / truth.translation.norm();
  const std::vector<double> e =
      VsdErrors(renderer, index, Eval(kBracket), far, truth, scene, camera, o);
  EXPECT_GT(e[0], 0.95);  // tau 5
  EXPECT_GT(e[4], 0.9);   // tau 25
  EXPECT_LT(e[9], 0.3);   // tau 50
  for (size_t k = 1; k < e.size(); ++k) EXPECT_LE(e[k], e[k - 1] + 1e-12);

  // Behind the camera's view: nothing visible -> 1.
  Rigid3d away = truth;
  away.translation = Eigen::Vector3d(5000, 0, 700);
  const std::vector<double> none =
      VsdErrors(renderer, index, Eval(kBracket), away, away, scene, camera, o);
  for (double v : none) EXPECT_EQ(v, 1.0);
}

// Each cause of a miss, from hand-placed candidates around an asymmetric part's true pose; a
// symmetric part's candidate turned by its symmetry is a right one.
TEST(Misses, EachCauseFromHandPlacedCandidates) {
  const EvalModel& bracket = Eval(kBracket);
  const Rigid3d truth = SomePose();
  const double d = bracket.diameter();
  auto moved = [&](double mm, double turn_deg) {
    Rigid3d p = truth;
    p.rotation = truth.rotation *
                 Eigen::AngleAxisd(turn_deg * M_PI / 180, Eigen::Vector3d::UnitX()).matrix();
    p.translation += Eigen::Vector3d(mm, 0, 0);
    return p;
  };
  MissOptions o;  // 0.25 d, 15 degrees, score 0.8
  auto cause = [&](const std::vector<CandidatePose>& c) {
    return ExplainMiss(bracket, truth, c, o);
  };
  EXPECT_EQ(cause({}), MissCause::kNoCandidate);
  EXPECT_EQ(cause({{kBracket, 0.9, moved(0.5 * d, 0)}, {kHexNut, 0.9, truth}}),
            MissCause::kNoCandidate);  // too far, and another object's
  EXPECT_EQ(cause({{kBracket, 0.9, moved(0.1 * d, 40)}}), MissCause::kWrongRotation);
  EXPECT_EQ(cause({{kBracket, 0.7, moved(0.1 * d, 5)}, {kBracket, 0.9, moved(0, 90)}}),
            MissCause::kBelowThreshold);
  EXPECT_EQ(cause({{kBracket, 0.85, moved(0.1 * d, 5)}, {kBracket, 0.9, moved(0, 90)}}),
            MissCause::kNotBest);
  EXPECT_EQ(cause({{kBracket, 0.95, moved(0.1 * d, 5)}, {kBracket, 0.9, moved(0, 90)}}),
            MissCause::kLater);
  EXPECT_EQ(ToString(MissCause::kLater), "lost after verification");

  const EvalModel& nut = Eval(kHexNut);
  Rigid3d turned = truth;  // a sixth of a turn about the nut's axis: the same pose
  turned.rotation = truth.rotation * Eigen::AngleAxisd(M_PI / 3, Eigen::Vector3d::UnitZ()).matrix();
  EXPECT_EQ(ExplainMiss(nut, truth, {{kHexNut, 0.9, turned}}, o), MissCause::kLater);
}

TEST(Matching, GreedyByScoreTakesTheLowestErrorLeft) {
  // Estimate 0 (best score) takes gt 1; estimate 1 would prefer gt 1 too and gets gt 0; estimate 2
  // finds nothing left.
  const std::vector<std::vector<double>> errors = {{5, 1, 9}, {3, 2, 9}, {1, 1, 9}};
  const std::vector<int> m = GreedyMatch({{5, 1}, {3, 2}, {1, 1}});
  EXPECT_EQ(m, (std::vector<int>{1, 0, -1}));
  EXPECT_EQ(GreedyMatch(errors), (std::vector<int>{1, 0, 2}));
  EXPECT_EQ(GreedyMatch({{5, 4}}, 3.0), (std::vector<int>{-1}));
}

TEST(Matching, ImageWithTwoInstancesAndFalseDetections) {
  const EvalOptions o;
  const EvalModelSet models({Part(kBracket), Part(kHexNut)}, o);
  const double d = models.Find(kBracket)->diameter();
  std::vector<GtInstance> gt(2);
  gt[0].obj_id = kBracket;
  gt[0].cam_from_model = SomePose();
  gt[1].obj_id = kBracket;
  gt[1].cam_from_model = SomePose();
  gt[1].cam_from_model.translation.x() += 200;
  std::vector<GtInfo> info(2);
  info[0].visib_fract = 0.9;
  info[1].visib_fract = 0.5;
  const auto estimate = [](int obj, double score, Rigid3d pose) {
    PoseEstimate e;
    e.obj_id = obj;
    e.score = score;
    e.cam_from_model = pose;
    return e;
  };
  Rigid3d near1 = gt[1].cam_from_model;
  near1.translation.z() += 0.05 * d;  // correct at k_m 0.1
  Rigid3d far0 = gt[0].cam_from_model;
  far0.translation.z() += 0.3 * d;  // wrong
  const std::vector<PoseEstimate> est = {
      estimate(kBracket, 0.95, near1), estimate(kBracket, 0.90, far0),
      estimate(kBracket, 0.85, gt[0].cam_from_model),  // third: beyond inst_count 2
      estimate(kHexNut, 0.99, SomePose())};            // object not in the image
  const std::vector<Target> targets = {{1, 7, kBracket, 2}};
  const ImageEvaluation r =
      EvaluateImage(targets, gt, info, est, cv::Mat(), Camera::KinectV1(), models, o);
  ASSERT_EQ(r.targets.size(), 2u);
  EXPECT_TRUE(r.targets[0].detected);
  EXPECT_EQ(r.targets[0].gt_index, 1);
  EXPECT_NEAR(r.targets[0].pose_error, 0.05 * d, 1e-6);
  EXPECT_EQ(r.targets[0].visib_fract, 0.5);
  EXPECT_TRUE(r.targets[1].detected);
  EXPECT_EQ(r.targets[1].gt_index, 0);
  EXPECT_NEAR(r.targets[1].pose_error, 0.3 * d, 1e-6);
  EXPECT_TRUE(r.targets[1].vsd.empty());  // no depth
  // False detections, best score first: the nut (not in the image) is false, near1 takes gt 1, far0
  // is too far from gt 0 (false), the exact one takes gt 0.
  EXPECT_EQ(r.detections, 4);
  EXPECT_EQ(r.true_positives, 2);
  EXPECT_EQ(r.false_positives, 2);
  // The same judgement per detection, best first, for the precision-recall curve.
  ASSERT_EQ(r.scored.size(), 4u);
  const bool truth[] = {false, true, false, true};
  const double scores[] = {0.99, 0.95, 0.90, 0.85};
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(r.scored[i].true_positive, truth[i]) << i;
    EXPECT_DOUBLE_EQ(r.scored[i].score, scores[i]) << i;
  }
  // 2 instances: precision 0/1, 1/2, 1/3, 2/4; recall 0, 0.5, 0.5, 1.
  const std::vector<PrecisionRecallPoint> pr = PrecisionRecall(r.scored, 2);
  ASSERT_EQ(pr.size(), 4u);
  EXPECT_DOUBLE_EQ(pr[0].precision, 0.0);
  EXPECT_DOUBLE_EQ(pr[1].precision, 0.5);
  EXPECT_DOUBLE_EQ(pr[1].recall, 0.5);
  EXPECT_NEAR(pr[2].precision, 1.0 / 3, 1e-12);
  EXPECT_DOUBLE_EQ(pr[3].recall, 1.0);
  EXPECT_DOUBLE_EQ(pr[3].threshold, 0.85);
  const cv::Mat plot = DrawPrecisionRecallPlot(pr, 0.85);
  EXPECT_FALSE(plot.empty());
  // The scaling plot draws both series (blue time, red recall) at every point.
  const cv::Mat scaling =
      DrawScalingPlot({{1, 100, 200.0, 0.7}, {8, 800, 700.0, 0.8}, {30, 3000, 1900.0, 0.75}}, 0.1);
  ASSERT_EQ(scaling.type(), CV_8UC3);
  cv::Mat blue, red;
  cv::inRange(scaling, cv::Scalar(180, 119, 31), cv::Scalar(180, 119, 31), blue);
  cv::inRange(scaling, cv::Scalar(40, 39, 214), cv::Scalar(40, 39, 214), red);
  EXPECT_GT(cv::countNonZero(blue), 200);
  EXPECT_GT(cv::countNonZero(red), 200);
  // Round trip through detections.csv.
  const fs::path csv =
      fs::temp_directory_path() / ("cascade_scored_" + std::to_string(getpid()) + ".csv");
  fs::remove(csv);
  std::vector<ScoredDetection> with_parts = r.scored;
  with_parts[1].parts.assign(ScoredParts().size(), std::numeric_limits<double>::quiet_NaN());
  with_parts[1].parts[1] = 0.75;  // agreement
  AppendScoredCsv(csv, with_parts);
  const std::vector<ScoredDetection> back = ReadScoredCsv(csv);
  ASSERT_EQ(back.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(back[i].true_positive, r.scored[i].true_positive);
    EXPECT_NEAR(back[i].score, r.scored[i].score, 1e-6);
    EXPECT_EQ(back[i].obj_id, r.scored[i].obj_id);
    ASSERT_EQ(back[i].parts.size(), ScoredParts().size());
    for (size_t k = 0; k < ScoredParts().size(); ++k)
      EXPECT_EQ(std::isnan(back[i].parts[k]), !(i == 1 && k == 1)) << i << " " << k;
  }
  EXPECT_NEAR(back[1].parts[1], 0.75, 1e-6);
  // A file of an earlier release, without the parts' columns, reads with no parts.
  fs::remove(csv);
  {
    std::ofstream old_file(csv);
    old_file << "scene_id,im_id,obj_id,score,true_positive\n1,0,5,0.9,1\n";
  }
  const std::vector<ScoredDetection> old_rows = ReadScoredCsv(csv);
  ASSERT_EQ(old_rows.size(), 1u);
  EXPECT_TRUE(std::isnan(old_rows[0].parts[0]));
  fs::remove(csv);
}

std::vector<TargetRecord> HandMadeTable() {
  // Object 1 (d = 100): errors 4, 9, 28 mm and one miss; object 2 (d = 50): 1 mm and 24 mm.
  std::vector<TargetRecord> rows;
  const auto add = [&](int obj, double d, bool detected, double err) {
    TargetRecord r;
    r.obj_id = obj;
    r.im_id = static_cast<int>(rows.size());
    r.diameter = d;
    r.detected = detected;
    r.pose_error = detected ? err : kNoError;
    r.mssd = r.pose_error;
    r.mspd = detected ? err / 2 : kNoError;  // px
    r.vsd.assign(10, detected ? err / d : kNoError);
    rows.push_back(r);
  };
  add(1, 100, true, 4);
  add(1, 100, true, 9);
  add(1, 100, true, 28);
  add(1, 100, false, 0);
  add(2, 50, true, 1);
  add(2, 50, true, 24);
  return rows;
}

TEST(Recognition, RatesOnAHandMadeTable) {
  const RecognitionTable t = ComputeRecognition(HandMadeTable(), EvalOptions().km);
  ASSERT_EQ(t.objects.size(), 2u);
  const int k05 = t.KmIndex(0.05), k10 = t.KmIndex(0.10), k30 = t.KmIndex(0.30),
            k50 = t.KmIndex(0.50);
  EXPECT_EQ(t.objects[0].targets, 4);
  EXPECT_DOUBLE_EQ(t.objects[0].rate[k05], 0.25);  // 4 < 5
  EXPECT_DOUBLE_EQ(t.objects[0].rate[k10], 0.50);  // 4, 9 < 10
  EXPECT_DOUBLE_EQ(t.objects[0].rate[k30], 0.75);  // 28 < 30
  EXPECT_DOUBLE_EQ(t.objects[0].rate[k50], 0.75);  // the miss never counts
  EXPECT_DOUBLE_EQ(t.objects[1].rate[k05], 0.5);   // 1 < 2.5
  EXPECT_DOUBLE_EQ(t.objects[1].rate[k10], 0.5);   // 24 >= 5
  EXPECT_DOUBLE_EQ(t.objects[1].rate[k50], 1.0);   // 24 < 25
  // Average of objects vs pooled over instances.
  EXPECT_DOUBLE_EQ(t.average[k10], 0.5);
  EXPECT_DOUBLE_EQ(t.average[k30], (0.75 + 0.5) / 2);
  EXPECT_DOUBLE_EQ(t.pooled.rate[k30], 4.0 / 6);
  EXPECT_EQ(t.pooled.targets, 6);

  const std::string md = RecognitionMarkdown(t, 0.1, {{1, "nut"}});
  EXPECT_NE(md.find("**k_m = 0.10**"), std::string::npos) << md;
  EXPECT_NE(md.find("obj 1 nut"), std::string::npos) << md;
  EXPECT_NE(md.find("**50.0**"), std::string::npos) << md;
  const cv::Mat plot = DrawRecognitionPlot(t);
  EXPECT_EQ(plot.type(), CV_8UC3);
  EXPECT_GT(plot.cols, 400);
}

TEST(Recognition, BopRecallsOnAHandMadeTable) {
  EvalOptions o;
  const BopScores s = ComputeBopScores(HandMadeTable(), o);
  EXPECT_EQ(s.targets, 6);
  // MSSD = pose error: per threshold th (x d) the count of errors below it.
  double mssd = 0;
  for (double th : o.mssd_thresholds)
    mssd += (4 < th * 100) + (9 < th * 100) + (28 < th * 100) + (1 < th * 50) + (24 < th * 50);
  EXPECT_NEAR(s.recall_mssd, mssd / (6 * 10), 1e-12);
  // MSPD = err / 2 px against 5..50 px (width 640).
  double mspd = 0;
  for (double th : o.mspd_thresholds)
    mspd += (2 < th) + (4.5 < th) + (14 < th) + (0.5 < th) + (12 < th);
  EXPECT_NEAR(s.recall_mspd, mspd / 60, 1e-12);
  // VSD = err / d at every tau.
  double vsd = 0;
  for (double th : o.vsd_thresholds)
    vsd += (0.04 < th) + (0.09 < th) + (0.28 < th) + (0.02 < th) + (0.48 < th);
  EXPECT_NEAR(s.recall_vsd, vsd / 60, 1e-12);
  EXPECT_NEAR(s.ar, (s.recall_vsd + s.recall_mssd + s.recall_mspd) / 3, 1e-12);
  // Without VSD values AR is not available.
  std::vector<TargetRecord> rows = HandMadeTable();
  rows[0].vsd.clear();
  EXPECT_TRUE(std::isnan(ComputeBopScores(rows, o).ar));
}

TEST(EvalFiles, ErrorsAndTimingCsvRoundTrip) {
  const fs::path dir = TempDir("csv");
  std::vector<TargetRecord> rows = HandMadeTable();
  rows[3].failure = "frame.png: unreadable, truly";
  rows[2].rotation_error = 0.5;
  rows[2].symmetric = true;
  rows[2].visib_fract = 0.25;
  const EvalOptions o;
  AppendErrorsCsv(dir / "errors.csv", {rows[0], rows[1]}, o.vsd_taus);
  AppendErrorsCsv(dir / "errors.csv", {rows.begin() + 2, rows.end()}, o.vsd_taus);
  const std::vector<TargetRecord> back = ReadErrorsCsv(dir / "errors.csv");
  ASSERT_EQ(back.size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(back[i].obj_id, rows[i].obj_id);
    EXPECT_EQ(back[i].detected, rows[i].detected);
    EXPECT_EQ(back[i].symmetric, rows[i].symmetric);
    EXPECT_EQ(back[i].pose_error == kNoError, rows[i].pose_error == kNoError);
    if (rows[i].detected) {
      EXPECT_NEAR(back[i].pose_error, rows[i].pose_error, 1e-6);
    }
    EXPECT_EQ(back[i].vsd.size(), 10u);
  }
  EXPECT_NEAR(back[2].rotation_error, 0.5, 1e-6);
  EXPECT_NEAR(back[2].visib_fract, 0.25, 1e-9);
  EXPECT_EQ(back[3].failure, "frame.png: unreadable; truly");
  // The recognition table from the file equals the one from memory.
  EXPECT_EQ(ComputeRecognition(back, o.km).pooled.correct,
            ComputeRecognition(rows, o.km).pooled.correct);

  ImageRecord im;
  im.scene_id = 3;
  im.im_id = 12;
  im.detections = 4;
  im.false_positives = 1;
  im.detect_ms = 812.25;
  ImageRecord failed = im;
  failed.ok = false;
  failed.im_id = 13;
  AppendTimingCsv(dir / "timing.csv", {im, failed});
  const std::vector<ImageRecord> t = ReadTimingCsv(dir / "timing.csv");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_TRUE(t[0].ok);
  EXPECT_FALSE(t[1].ok);
  EXPECT_EQ(t[0].detections, 4);
  EXPECT_NEAR(t[0].detect_ms, 812.25, 1e-9);

  std::ofstream(dir / "bad.csv") << "scene_id,im_id\n1\n";
  EXPECT_THROW(ReadTimingCsv(dir / "bad.csv"), InputError);
}

}  // namespace
}  // namespace cascade

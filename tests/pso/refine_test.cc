// The pose objective and the refinement on noisy synthetic frames rendered with the Renderer.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "core/errors.h"
#include "pso/pso.h"
#include "synth/pose_trials.h"

namespace cascade {
namespace {

using pose_trials::Add;
using pose_trials::Detection;
using pose_trials::kPi;
using pose_trials::MakeDetection;

class RefineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new ObjectModel(pose_trials::MakeBracket());
    renderer_ = new Renderer();
    model_index_ = renderer_->AddModel(*model_);
    plane_index_ = renderer_->AddMesh(pose_trials::MakePlane(3000));
  }
  static void TearDownTestSuite() {
    delete renderer_;
    delete model_;
  }
  static Detection Make(uint64_t seed, double max_translation, double max_angle_deg,
                        bool exact = false) {
    return MakeDetection(*renderer_, model_index_, plane_index_, *model_, seed, max_translation,
                         max_angle_deg * kPi / 180, pose_trials::Noise::kSensor, exact);
  }

  static ObjectModel* model_;
  static Renderer* renderer_;
  static int model_index_;
  static int plane_index_;
};

ObjectModel* RefineTest::model_ = nullptr;
Renderer* RefineTest::renderer_ = nullptr;
int RefineTest::model_index_ = 0;
int RefineTest::plane_index_ = 0;

TEST_F(RefineTest, PreparedSceneHasEdgesAroundTheObjectAndNormalsOnIt) {
  const Detection det = Make(1, 0, 0);
  const PsoOptions options = PsoOptions::Fast();
  const RefineScene scene = PrepareRefineScene(det.frame, options);
  ASSERT_EQ(scene.depth.size(), det.frame.depth.size());
  EXPECT_EQ(scene.normals.type(), CV_32FC3);
  EXPECT_EQ(scene.distance.type(), CV_32F);
  const Eigen::Vector2d c = det.frame.camera.Project(det.gt * model_->centroid);
  const int u = static_cast<int>(std::lround(c.x())), v = static_cast<int>(std::lround(c.y()));
  const cv::Rect around(u - 60, v - 60, 121, 121);
  EXPECT_GT(cv::countNonZero(scene.edges(around)), 50);
  // Normals face the camera where depth is known.
  int known = 0, facing = 0;
  for (int y = around.y; y < around.br().y; ++y)
    for (int x = around.x; x < around.br().x; ++x) {
      const cv::Vec3f n = scene.normals.at<cv::Vec3f>(y, x);
      if (n[2] == 0) continue;
      ++known;
      facing += n[2] < 0;
    }
  EXPECT_GT(known, 5000);
  EXPECT_EQ(facing, known);
  EXPECT_THROW(PrepareRefineScene(RgbdFrame(), options), InputError);
  EXPECT_THROW(PoseObjective(RefineScene(), *renderer_, model_index_, *model_, det.gt, options),
               InputError);
}

TEST_F(RefineTest, ObjectiveAtTruthBeatsPerturbedPosesIncreasinglyWithPerturbation) {
  const std::vector<double> levels = {2, 5, 10, 15};  // mm and degrees
  const int trials = 8;
  std::vector<double> mean(levels.size() + 1, 0.0);
  for (int trial = 0; trial < trials; ++trial) {
    const Detection det = Make(100 + trial, 0, 0);
    const PsoOptions options = PsoOptions::Fast();
    const RefineScene scene = PrepareRefineScene(det.frame, options);
    const PoseObjective objective(scene, *renderer_, model_index_, *model_, det.gt, options);
    const double at_truth = objective.Evaluate(det.gt, 1).value();
    EXPECT_LT(at_truth, 0);
    mean[0] += at_truth / trials;
    std::mt19937_64 rng(trial);
    for (size_t l = 0; l < levels.size(); ++l) {
      double sum = 0;
      const int draws = 4;
      for (int k = 0; k < draws; ++k) {
        const Rigid3d perturbed = pose_trials::Perturb(det.gt, model_->centroid, levels[l],
                                                       levels[l] * kPi / 180, rng, true);
        sum += objective.Evaluate(perturbed, 1).value();
      }
      mean[l + 1] += sum / draws / trials;
    }
  }
  for (size_t l = 0; l + 1 < mean.size(); ++l)
    EXPECT_LT(mean[l], mean[l + 1]) << "level " << l << ": " << mean[l] << " vs " << mean[l + 1];
}

TEST_F(RefineTest, RefinedPoseIsWithinFivePercentOfTheDiameterFromPerturbedTruth) {
  const int trials = 30;
  int good = 0;
  std::vector<double> adds;
  double time_ms = 0;
  for (int trial = 0; trial < trials; ++trial) {
    const Detection det = Make(1000 + trial, 15, 10);
    PsoOptions options = PsoOptions::Fast();
    options.swarm.seed = trial;
    const RefineScene scene = PrepareRefineScene(det.frame, options);
    const RefineResult r =
        RefinePose(scene, *renderer_, model_index_, *model_, det.initial, options);
    EXPECT_NE(r.termination, RefineTermination::kInsufficientData);
    EXPECT_LE(r.final_objective, r.initial_objective);
    const double add = Add(model_->mesh, r.cam_from_model, det.gt);
    adds.push_back(add);
    good += add < 0.05 * model_->diameter;
    time_ms += r.time_ms;
  }
  std::sort(adds.begin(), adds.end());
  EXPECT_GE(good, 27) << "median ADD " << adds[trials / 2] << " mm, worst " << adds.back()
                      << " mm, diameter " << model_->diameter << " mm";
  RecordProperty("mean_ms", std::to_string(time_ms / trials));
  std::cout << "[refine] " << good << "/" << trials << " within 0.05 d; median ADD "
            << adds[trials / 2] << " mm; " << time_ms / trials << " ms per detection\n";
}

TEST_F(RefineTest, SameSeedSameResult) {
  const Detection det = Make(7, 15, 10);
  PsoOptions options = PsoOptions::Fast();
  options.swarm.seed = 5;
  const RefineScene scene = PrepareRefineScene(det.frame, options);
  const RefineResult a = RefinePose(scene, *renderer_, model_index_, *model_, det.initial, options);
  const RefineResult b = RefinePose(scene, *renderer_, model_index_, *model_, det.initial, options);
  EXPECT_EQ(a.cam_from_model.rotation, b.cam_from_model.rotation);
  EXPECT_EQ(a.cam_from_model.translation, b.cam_from_model.translation);
  EXPECT_EQ(a.final_objective, b.final_objective);
  EXPECT_EQ(a.generations, b.generations);
  options.swarm.seed = 6;
  const RefineResult c = RefinePose(scene, *renderer_, model_index_, *model_, det.initial, options);
  EXPECT_NE(a.cam_from_model.translation, c.cam_from_model.translation);
}

TEST_F(RefineTest, StageCheckAbandonsAtTheCoarsePoseWithoutPolish) {
  const Detection det = Make(21, 15, 10);
  const PsoOptions options = PsoOptions::Fast();
  ASSERT_GE(options.Swarm().stages, 2);
  const RefineScene scene = PrepareRefineScene(det.frame, options);
  Rigid3d seen;
  int checks = 0;
  const RefineResult r = RefinePose(scene, *renderer_, model_index_, *model_, det.initial, options,
                                    /*polish=*/true, [&](const Rigid3d& pose) {
                                      seen = pose;
                                      ++checks;
                                      return false;
                                    });
  EXPECT_EQ(checks, 1);
  EXPECT_EQ(r.termination, RefineTermination::kAbandoned);
  EXPECT_FALSE(r.polished);
  EXPECT_EQ(r.cam_from_model.translation, seen.translation);
  EXPECT_EQ(r.cam_from_model.rotation, seen.rotation);
  EXPECT_LT(r.generations, options.swarm.generations);
  // The coarse stage already moved the pose towards the truth.
  EXPECT_LT(Add(model_->mesh, r.cam_from_model, det.gt), Add(model_->mesh, det.initial, det.gt));
  const RefineResult full = RefinePose(scene, *renderer_, model_index_, *model_, det.initial,
                                       options, false, [](const Rigid3d&) { return true; });
  EXPECT_NE(full.termination, RefineTermination::kAbandoned);
}

TEST_F(RefineTest, DetectionAtTheBorderIsInsufficientData) {
  Detection det = Make(11, 5, 3);
  const PsoOptions options = PsoOptions::Fast();
  // Slide the initial pose so that its projection is mostly left of the image.
  const Eigen::Vector3d c = det.initial * model_->centroid;
  const Eigen::Vector2d uv = det.frame.camera.Project(c);
  det.initial.translation.x() -= (uv.x() + 20) * c.z() / det.frame.camera.fx();
  const RefineScene scene = PrepareRefineScene(det.frame, options);
  const RefineResult r = RefinePose(scene, *renderer_, model_index_, *model_, det.initial, options);
  EXPECT_EQ(r.termination, RefineTermination::kInsufficientData);
  EXPECT_EQ(r.cam_from_model.translation, det.initial.translation);
  EXPECT_EQ(r.cam_from_model.rotation, det.initial.rotation);
  EXPECT_EQ(r.generations, 0);
}

TEST_F(RefineTest, TooFewValidDepthPixelsIsInsufficientData) {
  Detection det = Make(12, 5, 3);
  const PsoOptions options = PsoOptions::Fast();
  // A frame whose depth is lost except for a sparse sprinkle of pixels.
  cv::Mat depth = det.frame.depth.clone();
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u)
      if ((u * 7 + v * 13) % 61 != 0) depth.at<float>(v, u) = 0;
  det.frame.depth = depth;
  const RefineScene scene = PrepareRefineScene(det.frame, options);
  const RefineResult r = RefinePose(scene, *renderer_, model_index_, *model_, det.initial, options);
  EXPECT_EQ(r.termination, RefineTermination::kInsufficientData);
  EXPECT_EQ(r.cam_from_model.translation, det.initial.translation);

  // The same detection with its depth intact is refined.
  Detection intact = Make(12, 5, 3);
  const RefineScene good = PrepareRefineScene(intact.frame, options);
  const RefineResult ok =
      RefinePose(good, *renderer_, model_index_, *model_, intact.initial, options);
  EXPECT_NE(ok.termination, RefineTermination::kInsufficientData);
}

TEST_F(RefineTest, CeresPolishReducesASmallError) {
  // Point-to-plane alignment cannot fix sliding along a single visible face of the bracket,
  // so the test asks for a clear reduction on average and on most trials, not on every one.
  // The polish of a detection's initial pose with `options`, its correspondences in *used.
  auto polish = [&](const Detection& det, const PsoOptions& options, int* used) {
    const RefineScene scene = PrepareRefineScene(det.frame, options);
    const PoseObjective objective(scene, *renderer_, model_index_, *model_, det.initial, options);
    *used = 0;
    return PolishPose(scene, *renderer_, model_index_, *model_, det.initial, objective.box(),
                      options.polish, used);
  };
  int improved = 0;
  const int trials = 6;
  double before_sum = 0, after_sum = 0;
  for (int trial = 0; trial < trials; ++trial) {
    const Detection det = Make(300 + trial, 4, 3);
    int used = 0;
    const Rigid3d polished = polish(det, PsoOptions::Fast(), &used);
    EXPECT_GT(used, 100);
    const double before = Add(model_->mesh, det.initial, det.gt);
    const double after = Add(model_->mesh, polished, det.gt);
    before_sum += before;
    after_sum += after;
    improved += after < before;
  }
  EXPECT_LT(after_sum, 0.6 * before_sum)
      << "mean ADD " << before_sum / trials << " -> " << after_sum / trials << " mm";
  EXPECT_GE(improved, trials - 2);
  // With a limit on how far it may move the pose (the detection is 4 mm off), the polish is
  // rejected: the pose comes back unchanged, with no correspondences.
  const Detection det = Make(300, 4, 3);
  PsoOptions limited = PsoOptions::Fast();
  limited.polish.max_translation = 0.5;
  int used = -1;
  const Rigid3d kept = polish(det, limited, &used);
  EXPECT_EQ(used, 0);
  EXPECT_EQ((kept.translation - det.initial.translation).norm(), 0.0);
}

TEST_F(RefineTest, PsoPlusCeresIsAtLeastAsGoodOnAverage) {
  double pso_sum = 0, polished_sum = 0;
  const int trials = 8;
  for (int trial = 0; trial < trials; ++trial) {
    const Detection det = Make(400 + trial, 12, 8);
    PsoOptions options = PsoOptions::Fast();
    options.swarm.seed = trial;
    const RefineScene scene = PrepareRefineScene(det.frame, options);
    const RefineResult r =
        RefinePose(scene, *renderer_, model_index_, *model_, det.initial, options, /*polish=*/true);
    ASSERT_NE(r.termination, RefineTermination::kInsufficientData);
    pso_sum += Add(model_->mesh, r.pso_cam_from_model, det.gt);
    polished_sum += Add(model_->mesh, r.cam_from_model, det.gt);
  }
  EXPECT_LE(polished_sum, pso_sum)
      << "mean ADD PSO " << pso_sum / trials << " mm, PSO+Ceres " << polished_sum / trials << " mm";
}

}  // namespace
}  // namespace cascade

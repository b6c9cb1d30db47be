// Unit tests of the verification stage (tests I-VI), the candidate it makes,
// NMS and the initial pose, on templates of an embedded default part rendered
// into clean frames.
#include "verify/verify.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <random>

#include "core/errors.h"
#include "render/render.h"
#include "synth/synth.h"
#include "templates/templates.h"

namespace cascade {
namespace {

constexpr int kBracket = 9;  // l_bracket of DefaultParts()

TEST(Verify, MedianWithinAgreesWithSortedMedian) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> value(0, 100);
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<float> v(1 + rng() % 40);
    for (float& x : v) x = std::round(value(rng));  // ties are common
    float lo = std::round(value(rng)), hi = std::round(value(rng));
    if (lo > hi) std::swap(lo, hi);
    std::vector<float> sorted = v;
    std::sort(sorted.begin(), sorted.end());
    const float median = sorted[sorted.size() / 2];
    EXPECT_EQ(MedianWithin(v, lo, hi), median >= lo && median <= hi)
        << "n " << v.size() << " lo " << lo << " hi " << hi << " median " << median;
  }
  EXPECT_FALSE(MedianWithin({}, 0, 1));
}

TEST(Verify, CandidateBoxIsTheMaskBoxMappedIntoTheFrame) {
  Template t;
  t.mask_box = cv::Rect(10, 20, 30, 40);
  t.area = 900;
  VerifyResult r;
  r.passed = true;
  r.score = 0.75;
  r.measured_distance = 812;
  WindowPlacement p;
  p.x0 = 100;
  p.y0 = 50;
  p.scale = 2.0;
  const Candidate c = MakeCandidate(t, 7, 42, p, r);
  EXPECT_EQ(c.obj_id, 7);
  EXPECT_EQ(c.template_id, 42u);
  // Template px x maps to x0 + (x + 0.5) s - 0.5: the box's edges at x = 9.5 and 39.5.
  EXPECT_EQ(c.bbox, cv::Rect(120, 90, 60, 80));
  EXPECT_DOUBLE_EQ(c.score, 0.75);
  EXPECT_DOUBLE_EQ(c.nms_score, 0.75 * 900 * 2.0);
  EXPECT_DOUBLE_EQ(c.measured_distance, 812);
}

TEST(Verify, RejectionsAreCountedPerTest) {
  RejectionCounts a, b;
  ++a[VerifyTest::kGradients];
  ++a[VerifyTest::kSilhouette];
  b[VerifyTest::kSilhouette] = 4;
  a += b;
  EXPECT_EQ(a[VerifyTest::kGradients], 1);
  EXPECT_EQ(a[VerifyTest::kSilhouette], 5);
  EXPECT_EQ(a[VerifyTest::kSize], 0);
  // The order the tests run in names every test once.
  std::vector<std::string> names;
  for (const VerifyTest test : kVerifyTestOrder) names.push_back(ToString(test));
  EXPECT_EQ(names, (std::vector<std::string>{"III", "I", "II", "VI", "IV", "V"}));
}

// A candidate of object `obj` for the NMS tests: its box, m / 4 and NMS score (r = m a s).
Candidate NmsCandidate(int obj, cv::Rect box, double score, double nms_score, uint32_t id = 0) {
  Candidate c;
  c.obj_id = obj;
  c.template_id = id;
  c.bbox = box;
  c.score = score;
  c.nms_score = nms_score;
  return c;
}

TEST(Verify, NmsKeepsBestAndSuppressesOverlaps) {
  auto candidate = [](int obj, cv::Rect box, double score) {
    return NmsCandidate(obj, box, score, score);
  };
  const std::vector<Candidate> input = {
      candidate(1, {0, 0, 100, 100}, 0.9),   // best
      candidate(1, {10, 0, 100, 100}, 0.8),  // IoU 0.82 with the best: removed
      candidate(2, {5, 5, 100, 100},
                0.85),                        // other object, IoU 0.9: removed across objects
      candidate(1, {300, 0, 100, 100}, 0.5),  // far away: kept
  };
  NmsOptions o;
  std::vector<Candidate> kept = NonMaximaSuppression(input, o);
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_DOUBLE_EQ(kept[0].score, 0.9);
  EXPECT_DOUBLE_EQ(kept[1].score, 0.5);
  o.across_objects = false;
  kept = NonMaximaSuppression(input, o);
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_EQ(kept[1].obj_id, 2);
  // Below strong_score the best removes only its own object's candidates.
  o.across_objects = true;
  kept = NonMaximaSuppression(input, o, /*strong_score=*/0.95);
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_EQ(kept[1].obj_id, 2);
  EXPECT_EQ(NonMaximaSuppression(input, o, /*strong_score=*/0.9).size(), 2u);
  EXPECT_NEAR(BoxIoU({0, 0, 10, 10}, {5, 0, 10, 10}), 50.0 / 150.0, 1e-12);
  o.iou_threshold = 1.5;
  EXPECT_THROW(o.Check(), InputError);
}

// A large view below the threshold (best m a s) over a smaller one above it. In the paper's order
// (NMS, then the threshold) it hands its place to the best-m candidate above the threshold that
// overlaps it by IoU (and, with nms.weak_across_objects, removes other objects' candidates); with
// by_verify_score the threshold runs first and the place's members are what its winner suppressed,
// containment too, best m / 4 first.
TEST(Verify, PlacesInThePapersOrderOrThresholdFirst) {
  auto candidate = [](int obj, uint32_t id, cv::Rect box, double score, double nms_score) {
    return NmsCandidate(obj, box, score, nms_score, id);
  };
  const std::vector<Candidate> input = {
      candidate(1, 0, {0, 0, 120, 120}, 0.75, 9.0),  // large, below the threshold
      candidate(1, 1, {10, 10, 100, 100}, 0.85, 5.0),
      candidate(1, 2, {30, 30, 50, 50}, 0.95, 2.0),    // inside the winner: a member by containment
      candidate(2, 3, {12, 12, 100, 100}, 0.99, 1.0),  // another object: removed, no member
      candidate(1, 4, {400, 0, 100, 100}, 0.9, 4.0),   // a place of its own
      candidate(1, 5, {405, 0, 100, 100}, 0.95, 3.0),  // IoU 0.90 with it: a member
  };
  NmsOptions o;
  o.weak_across_objects = true;  // the paper's order; the default is checked below
  auto ids = [](const std::vector<Candidate>& members) {
    std::vector<uint32_t> out;
    for (const Candidate& c : members) out.push_back(c.template_id);
    return out;
  };

  std::vector<NmsPlace> places = SuppressToPlaces(input, 0.8, o, true, /*by_verify_score=*/true);
  ASSERT_EQ(places.size(), 2u);
  EXPECT_EQ(places[0].winner.template_id, 1u);
  EXPECT_EQ(ids(places[0].members), (std::vector<uint32_t>{2, 1}));
  EXPECT_EQ(places[1].winner.template_id, 4u);
  EXPECT_EQ(ids(places[1].members), (std::vector<uint32_t>{5, 4}));
  EXPECT_TRUE(SuppressToPlaces(input, 0.8, o, false, true)[0].members.empty());

  // The paper's order: the large view removes 1, 2 (inside it) and the other object's 3; its
  // place goes to the best m / 4 of its object that it removed, 2. Members: what the heir removes
  // of its object (1 by containment), best NMS score first.
  places = SuppressToPlaces(input, 0.8, o, true, /*by_verify_score=*/false);
  ASSERT_EQ(places.size(), 2u);
  EXPECT_EQ(places[0].winner.template_id, 2u);
  EXPECT_TRUE(places[0].inherited);
  EXPECT_FALSE(places[1].inherited);
  EXPECT_EQ(ids(places[0].members), (std::vector<uint32_t>{1, 2}));
  EXPECT_EQ(places[1].winner.template_id, 4u);
  EXPECT_EQ(ids(places[1].members), (std::vector<uint32_t>{4, 5}));
  EXPECT_TRUE(SuppressToPlaces(input, 0.8, o, false, false)[0].members.empty());
  // At 0.9 only 2 can inherit the large view's place (1 is below); 4 keeps its own.
  places = SuppressToPlaces(input, 0.9, o, false, /*by_verify_score=*/false);
  ASSERT_EQ(places.size(), 2u);
  EXPECT_EQ(places[0].winner.template_id, 2u);
  EXPECT_EQ(places[1].winner.template_id, 4u);
  // At 0.96 nothing of object 1 above the threshold was removed by either winner below it: both
  // places are dropped (and the other object's 3 was removed across objects).
  EXPECT_TRUE(SuppressToPlaces(input, 0.96, o, false, /*by_verify_score=*/false).empty());
  // Only what the winner removes inherits: a candidate beside it (IoU 0.25, 40 % of it inside)
  // keeps a place of its own.
  const std::vector<Candidate> beside = {
      candidate(1, 0, {0, 0, 100, 100}, 0.7, 9.0),
      candidate(1, 1, {60, 0, 100, 100}, 0.9, 1.0),
  };
  places = SuppressToPlaces(beside, 0.8, o, false, /*by_verify_score=*/false);
  ASSERT_EQ(places.size(), 1u);
  EXPECT_EQ(places[0].winner.template_id, 1u);
  EXPECT_FALSE(places[0].inherited);
  // Two large views below the threshold at two places: each hands its place to the best of what
  // it removed.
  const std::vector<Candidate> two = {
      candidate(1, 0, {0, 0, 120, 120}, 0.7, 9.0),    candidate(1, 1, {300, 0, 120, 120}, 0.7, 8.5),
      candidate(1, 2, {10, 10, 60, 60}, 0.9, 2.0),     // inside 0
      candidate(1, 3, {310, 0, 100, 100}, 0.95, 3.0),  // IoU 0.69 with 1
      candidate(1, 4, {305, 5, 110, 110}, 0.85, 1.0),  // inside 1
  };
  places = SuppressToPlaces(two, 0.8, o, false, /*by_verify_score=*/false);
  ASSERT_EQ(places.size(), 2u);
  EXPECT_EQ(places[0].winner.template_id, 2u);
  EXPECT_EQ(places[1].winner.template_id, 3u);
  EXPECT_TRUE(places[1].inherited);
  // An heir that a place which won the NMS removes (half of it inside that place's box) is that
  // place again: it is dropped (without that rule: 2, 1 and 5).
  const std::vector<Candidate> covered = {
      candidate(1, 0, {0, 0, 120, 120}, 0.7, 9.0),
      candidate(1, 1, {100, 0, 120, 120}, 0.9, 8.0),  // beside 0 (IoU 0.09): a place of its own
      candidate(1, 2, {80, 0, 40, 120}, 0.95, 2.0),   // inside 0, half inside 1
      candidate(1, 3, {-400, 0, 120, 120}, 0.7, 7.0),
      candidate(1, 4, {-430, 0, 120, 120}, 0.7, 6.5),  // IoU 0.6 with 3: removed by it
      candidate(1, 5, {-390, 10, 60, 60}, 0.9, 1.5),   // inside 3: its heir
      candidate(1, 6, {-395, 10, 60, 60}, 0.85, 1.0),  // inside 3 and 5
  };
  places = SuppressToPlaces(covered, 0.8, o, false, /*by_verify_score=*/false);
  ASSERT_EQ(places.size(), 2u);
  EXPECT_EQ(places[0].winner.template_id, 1u);
  EXPECT_FALSE(places[0].inherited);
  EXPECT_EQ(places[1].winner.template_id, 5u);
  EXPECT_TRUE(places[1].inherited);
  // Two winners below the threshold that overlap one candidate: only the first inherits it.
  const std::vector<Candidate> twins = {
      candidate(1, 0, {0, 0, 100, 100}, 0.7, 9.0),
      candidate(1, 1, {60, 0, 100, 100}, 0.7, 8.0),  // IoU 0.25 with 0: a place of its own
      candidate(1, 2, {30, 0, 100, 100}, 0.9, 1.0),  // IoU 0.54 with both
  };
  places = SuppressToPlaces(twins, 0.8, o, false, /*by_verify_score=*/false);
  ASSERT_EQ(places.size(), 1u);
  EXPECT_EQ(places[0].winner.template_id, 2u);
  // Of two candidates that could inherit, the best m / 4 does (not the best NMS score).
  const std::vector<Candidate> heirs = {
      candidate(1, 0, {0, 0, 100, 100}, 0.7, 9.0),
      candidate(1, 1, {5, 0, 100, 100}, 0.85, 5.0),
      candidate(1, 2, {0, 5, 100, 100}, 0.95, 2.0),
  };
  places = SuppressToPlaces(heirs, 0.8, o, true, /*by_verify_score=*/false);
  ASSERT_EQ(places.size(), 1u);
  EXPECT_EQ(places[0].winner.template_id, 2u);
  EXPECT_TRUE(places[0].inherited);

  // By default the large view below the threshold removes only its own object's candidates: the
  // other object's 3 keeps a place of its own (candidates 1 and 2, which would have removed it,
  // were removed first), and the rest is as in the paper's order.
  o.weak_across_objects = false;
  EXPECT_FALSE(NmsOptions().weak_across_objects);
  places = SuppressToPlaces(input, 0.8, o, true, /*by_verify_score=*/false);
  ASSERT_EQ(places.size(), 3u);
  EXPECT_EQ(places[0].winner.template_id, 2u);
  EXPECT_TRUE(places[0].inherited);
  EXPECT_EQ(places[1].winner.template_id, 4u);
  EXPECT_EQ(places[2].winner.template_id, 3u);
  EXPECT_FALSE(places[2].inherited);
  // A winner above the threshold still removes other objects' candidates.
  const std::vector<Candidate> strong = {
      candidate(1, 0, {0, 0, 100, 100}, 0.85, 9.0),
      candidate(2, 1, {5, 5, 100, 100}, 0.99, 1.0),
  };
  places = SuppressToPlaces(strong, 0.8, o, false, /*by_verify_score=*/false);
  ASSERT_EQ(places.size(), 1u);
  EXPECT_EQ(places[0].winner.template_id, 0u);
}

// Boxes of one object that lie mostly inside each other suppress each other whatever their IoU;
// those of another object only by IoU.
TEST(Verify, NmsRemovesTheSameObjectInsideItself) {
  auto candidate = [](int obj, cv::Rect box, double nms_score) {
    return NmsCandidate(obj, box, nms_score, nms_score);
  };
  const std::vector<Candidate> input = {
      candidate(1, {0, 0, 100, 100}, 0.9),
      candidate(1, {20, 20, 40, 40}, 0.8),    // inside the best, IoU 0.16: removed
      candidate(2, {30, 30, 40, 40}, 0.7),    // another object inside: kept (IoU 0.16)
      candidate(1, {80, 80, 100, 100}, 0.6),  // 400 of 10,000 px shared: kept
      candidate(3, {300, 0, 50, 50}, 0.5),
      candidate(3, {290, 0, 100, 100}, 0.4),  // around the better one of its object: removed
  };
  NmsOptions o;
  std::vector<Candidate> kept = NonMaximaSuppression(input, o);
  std::vector<double> scores;
  for (const Candidate& c : kept) scores.push_back(c.nms_score);
  EXPECT_EQ(scores, (std::vector<double>{0.9, 0.7, 0.6, 0.5}));
  o.containment = 0;  // IoU only
  EXPECT_EQ(NonMaximaSuppression(input, o).size(), input.size());
  o.containment = 1.5;
  EXPECT_THROW(o.Check(), InputError);
}

TEST(Verify, SequentialPlanRejectsFewJustPassingCandidatesAndWeakOnesEarly) {
  const int n = 100, needed = 60;
  const SequentialPlan& plan = SequentialPlanFor(n, needed, 3.5);
  std::vector<uint16_t> sorted = plan.order;
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < n; ++i) ASSERT_EQ(sorted[i], i);
  EXPECT_NE(plan.order[0] + plan.order[1] + plan.order[2], 0 + 1 + 2);  // shuffled
  ASSERT_EQ(plan.least.size(), 9u);
  for (size_t j = 0; j < plan.least.size(); ++j)
    EXPECT_LE(plan.least[j], needed * SequentialPlan::kEvery * static_cast<int>(j + 1) / n);
  // The reading test III does: rejected (and after how many features) or not.
  auto run = [&](const std::vector<bool>& match, int* read_out) {
    int matched = 0, read = 0;
    for (const int least : plan.least) {
      for (const int end = read + SequentialPlan::kEvery; read < end; ++read)
        matched += match[plan.order[read]];
      if (matched < least || read - matched > n - needed) break;
    }
    *read_out = read;
    return read < n &&
           (read - matched > n - needed || matched < plan.least[read / SequentialPlan::kEvery - 1]);
  };
  std::mt19937 rng(7);
  auto draw = [&](int matches) {
    std::vector<bool> m(n, false);
    std::fill(m.begin(), m.begin() + matches, true);
    std::shuffle(m.begin(), m.end(), rng);
    return m;
  };
  int rejected = 0, read = 0;
  long long weak_read = 0;
  const int trials = 20000;
  for (int i = 0; i < trials; ++i) rejected += run(draw(needed), &read);
  EXPECT_LT(rejected, trials / 200) << "just-passing candidates rejected";  // < 0.5 %
  rejected = 0;
  for (int i = 0; i < trials; ++i) rejected += run(draw(70), &read);
  EXPECT_LE(rejected, 4) << "candidates matching 70 % rejected";
  int weak_rejected = 0;
  for (int i = 0; i < trials; ++i) {
    weak_rejected += run(draw(30), &read);
    weak_read += read;
  }
  EXPECT_EQ(weak_rejected, trials);
  // The exact exit alone reads 58.6 features on average at 30 % matching.
  EXPECT_LT(static_cast<double>(weak_read) / trials, 35.0);
  EXPECT_TRUE(SequentialPlanFor(n, needed, 0.0).least.empty());
}

// A few templates of the bracket and frames rendered from their poses.
class VerifyScene : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    for (ObjectModel& m : DefaultParts())
      if (m.id == kBracket) model_ = std::make_unique<ObjectModel>(std::move(m));
    renderer_ = std::make_unique<Renderer>();
    renderer_->AddModel(*model_);
    TrainingOptions o;
    o.viewpoints = ViewpointOptions::Hemisphere();
    o.viewpoints.azimuth_step = 90.0 * M_PI / 180;
    o.viewpoints.elevation_min = 30.0 * M_PI / 180;
    o.viewpoints.elevation_max = 60.0 * M_PI / 180;
    o.viewpoints.elevation_step = 30.0 * M_PI / 180;
    o.viewpoints.inplane_min = o.viewpoints.inplane_max = 0;
    training_ = o;
    templates_ = std::make_unique<std::vector<Template>>(TrainObjectTemplates(
        *model_, *renderer_, 0, Camera::KinectV1(), o, 0.3 * model_->diameter));
  }
  static void TearDownTestSuite() {
    templates_.reset();
    renderer_.reset();
    model_.reset();
  }

  // The frame of the full camera with the object at `cam_from_model` (no
  // background).
  static SceneFeatures Scene(const Rigid3d& cam_from_model, RgbdFrame* frame_out = nullptr) {
    const Camera camera = Camera::KinectV1();
    RenderOptions ro;
    ro.outputs = kRenderDepth | kRenderMask | kRenderColor;
    const Rendering r = renderer_->Render(0, cam_from_model, camera, {}, ro);
    RgbdFrame frame;
    frame.camera = camera;
    frame.depth = r.depth;
    frame.rgb = r.color;
    frame.name = "rendered";
    if (frame_out) *frame_out = frame;
    return ComputeSceneFeatures(frame, training_.normals, training_.gradients, {3, 5, 7});
  }

  static std::unique_ptr<ObjectModel> model_;
  static std::unique_ptr<Renderer> renderer_;
  static std::unique_ptr<std::vector<Template>> templates_;
  static TrainingOptions training_;
};

std::unique_ptr<ObjectModel> VerifyScene::model_;
std::unique_ptr<Renderer> VerifyScene::renderer_;
std::unique_ptr<std::vector<Template>> VerifyScene::templates_;
TrainingOptions VerifyScene::training_;

TEST_F(VerifyScene, TemplateOnItsOwnRenderingPassesEveryTest) {
  ASSERT_GE(templates_->size(), 4u);
  for (const Template& t : *templates_) {
    const SceneFeatures scene = Scene(t.cam_from_model);
    WindowPlacement p;
    p.x0 = t.offset.x;
    p.y0 = t.offset.y;
    const VerifyResult r = VerifyCandidate(scene, t, model_->diameter, p, VerifyOptions());
    ASSERT_TRUE(r.passed) << "view " << t.view_index << " failed test " << ToString(r.failed_test);
    EXPECT_GT(r.score, 0.9);
    EXPECT_NEAR(r.measured_distance, t.z_t, 2.0);
  }
}

TEST_F(VerifyScene, SequentialRejectionKeepsWhatPassesAndItsScore) {
  VerifyOptions exact;
  exact.sequential_z = 0;
  int passed = 0, compared = 0;
  for (const Template& t : *templates_) {
    const SceneFeatures scene = Scene(t.cam_from_model);
    for (const int dx : {0, 3, 6, 12}) {
      WindowPlacement p;
      p.x0 = t.offset.x + dx;
      p.y0 = t.offset.y;
      const VerifyResult a = VerifyCandidate(scene, t, model_->diameter, p, exact);
      const VerifyResult b = VerifyCandidate(scene, t, model_->diameter, p, VerifyOptions());
      ++compared;
      if (dx == 0) ASSERT_TRUE(b.passed) << "view " << t.view_index;
      if (!b.passed) continue;
      ++passed;
      ASSERT_TRUE(a.passed);
      EXPECT_EQ(a.score, b.score);
      for (int k = 0; k < 4; ++k) EXPECT_EQ(a.fractions[k], b.fractions[k]);
    }
  }
  EXPECT_LT(passed, compared);  // some shifted windows fail
}

TEST_F(VerifyScene, MisplacedOrMisscaledWindowsFail) {
  const Template& t = templates_->front();
  // The object 1.5 times farther than the window's scale expects: test I. Test III runs first
  // and rejects it as well (the silhouette is smaller), so it is switched off to reach test I.
  Rigid3d far = t.cam_from_model;
  far.translation *= 1.5;
  WindowPlacement p;
  p.x0 = t.offset.x;
  p.y0 = t.offset.y;
  VerifyOptions no_gradients;
  no_gradients.test_gradients = false;
  VerifyResult r = VerifyCandidate(Scene(far), t, model_->diameter, p, no_gradients);
  EXPECT_FALSE(r.passed);
  EXPECT_EQ(r.failed_test, VerifyTest::kSize);
  r = VerifyCandidate(Scene(far), t, model_->diameter, p, VerifyOptions());
  EXPECT_FALSE(r.passed);
  // With test I off the same candidate still fails a later test (the silhouette
  // is smaller).
  VerifyOptions no_size;
  no_size.test_size = false;
  r = VerifyCandidate(Scene(far), t, model_->diameter, p, no_size);
  EXPECT_FALSE(r.passed);
  EXPECT_NE(r.failed_test, VerifyTest::kNone);
  EXPECT_NE(r.failed_test, VerifyTest::kSize);
  // The right distance but the window 40 px to the side.
  p.x0 += 40;
  r = VerifyCandidate(Scene(t.cam_from_model), t, model_->diameter, p, VerifyOptions());
  EXPECT_FALSE(r.passed);
  // Another view of the object at the same place fails too (different
  // normals/gradients).
  const Template& other = (*templates_)[templates_->size() / 2];
  WindowPlacement q;
  q.x0 = other.offset.x;
  q.y0 = other.offset.y;
  r = VerifyCandidate(Scene(t.cam_from_model), other, model_->diameter, q, VerifyOptions());
  EXPECT_FALSE(r.passed);
}

TEST_F(VerifyScene, ColourTestRejectsWrongHue) {
  const Template& t = templates_->front();
  RgbdFrame frame;
  Scene(t.cam_from_model, &frame);
  // Repaint the object in a saturated colour of another hue than the part's.
  cv::Mat hsv = BgrToHsv(frame.rgb);
  for (int y = 0; y < frame.rgb.rows; ++y)
    for (int x = 0; x < frame.rgb.cols; ++x)
      if (frame.depth.at<float>(y, x) > 0) {
        cv::Vec3b& c = hsv.at<cv::Vec3b>(y, x);
        c[0] = static_cast<uint8_t>((c[0] + 90) % 180);
        c[1] = 255;
        c[2] = std::max<uint8_t>(c[2], 120);
      }
  SceneFeatures scene =
      ComputeSceneFeatures(frame, training_.normals, training_.gradients, {3, 5, 7});
  scene.hsv = hsv;
  WindowPlacement p;
  p.x0 = t.offset.x;
  p.y0 = t.offset.y;
  VerifyOptions o;
  const VerifyResult r = VerifyCandidate(scene, t, model_->diameter, p, o);
  EXPECT_FALSE(r.passed);
  EXPECT_EQ(r.failed_test, VerifyTest::kColor);
  o.test_color = false;
  EXPECT_TRUE(VerifyCandidate(scene, t, model_->diameter, p, o).passed);
}

// The bracket is light grey zinc (achromatic). Its light points (V >= achromatic_light) do not
// match black, and match a mid grey that shading could give them; with achromatic_light 256 any
// achromatic pixel matches. (theta_c is lowered so that the fractions are reported.)
TEST_F(VerifyScene, ColourTestTellsBlackFromWhite) {
  const Template& t = templates_->front();
  VerifyOptions o;
  o.theta_c = 0.3;
  const double n = static_cast<double>(t.normal_features.size());
  int light = 0;
  for (const NormalFeature& f : t.normal_features)
    light += f.hsv[1] < o.min_saturation && f.hsv[2] >= o.achromatic_light;
  ASSERT_GT(light, 0.2 * n) << "the template has too few light grey points";
  RgbdFrame frame;
  Scene(t.cam_from_model, &frame);
  WindowPlacement p;
  p.x0 = t.offset.x;
  p.y0 = t.offset.y;
  auto repainted = [&](int value) {
    SceneFeatures scene =
        ComputeSceneFeatures(frame, training_.normals, training_.gradients, {3, 5, 7});
    for (int y = 0; y < frame.rgb.rows; ++y)
      for (int x = 0; x < frame.rgb.cols; ++x)
        if (frame.depth.at<float>(y, x) > 0)
          scene.hsv.at<cv::Vec3b>(y, x) = {0, 0, static_cast<uint8_t>(value)};
    return scene;
  };
  const SceneFeatures black = repainted(20), grey = repainted(80);
  const VerifyResult on_grey = VerifyCandidate(grey, t, model_->diameter, p, o);
  const VerifyResult on_black = VerifyCandidate(black, t, model_->diameter, p, o);
  ASSERT_TRUE(on_grey.passed && on_black.passed);
  EXPECT_GT(on_grey.fractions[3], 0.95);
  EXPECT_LT(on_black.fractions[3], on_grey.fractions[3] - 0.8 * light / n);
  o.achromatic_light = 256;
  EXPECT_EQ(VerifyCandidate(black, t, model_->diameter, p, o).fractions[3], on_grey.fractions[3]);
  o.achromatic_light = o.min_value - 1;
  EXPECT_THROW(o.Check(), InputError);
}

// A saturated blue point of the model matches the same hue in shadow (dimmer than min_value, down
// to dim_value), not a pixel too dark for its hue to mean anything, nor another hue; dark
// achromatic points match dim pixels as before.
TEST(Verify, ColourMatchesItsHueInShadow) {
  VerifyOptions o;
  const cv::Vec3b blue(115, 120, 70), shadowed(108, 150, 30), too_dark(108, 150, 12),
      red_shadow(5, 150, 30), black(0, 0, 20);
  EXPECT_TRUE(ColorsMatch(blue, cv::Vec3b(112, 110, 90), o));
  EXPECT_TRUE(ColorsMatch(blue, shadowed, o));
  EXPECT_FALSE(ColorsMatch(blue, too_dark, o));
  EXPECT_FALSE(ColorsMatch(blue, red_shadow, o));
  EXPECT_TRUE(ColorsMatch(black, shadowed, o));
  o.dim_value = 256;  // off: a chromatic point needs a chromatic pixel
  EXPECT_FALSE(ColorsMatch(blue, shadowed, o));
  o.dim_value = 300;
  EXPECT_THROW(o.Check(), InputError);
}

TEST_F(VerifyScene, SilhouetteTestNeedsDepthEdgesOnTheContour) {
  // Only tests I and VI on: the template on its own rendering passes (its outline is a depth
  // edge against the empty background); on a frame whose depth is the object's front surface
  // continued by a plane at the object's median depth around it, it fails test VI.
  const Template& t = templates_->front();
  RgbdFrame frame;
  SceneFeatures scene = Scene(t.cam_from_model, &frame);
  VerifyOptions o;
  o.test_normals = o.test_gradients = o.test_depth = o.test_color = false;
  WindowPlacement p;
  p.x0 = t.offset.x;
  p.y0 = t.offset.y;
  AddSilhouetteEdges(frame.depth, o.silhouette_edge, 1000.0, &scene);
  VerifyResult r = VerifyCandidate(scene, t, model_->diameter, p, o);
  ASSERT_TRUE(r.passed) << "failed test " << ToString(r.failed_test);
  EXPECT_GT(r.silhouette_fraction, 0.8);

  cv::Mat flat(frame.depth.size(), CV_32F, cv::Scalar(t.median_depth));
  SceneFeatures plane = Scene(t.cam_from_model);
  plane.depth = flat;
  AddSilhouetteEdges(flat, o.silhouette_edge, 1000.0, &plane);
  r = VerifyCandidate(plane, t, model_->diameter, p, o);
  EXPECT_FALSE(r.passed);
  EXPECT_EQ(r.failed_test, VerifyTest::kSilhouette);
  EXPECT_LT(r.silhouette_fraction, 0.05);
  o.test_silhouette = false;
  EXPECT_TRUE(VerifyCandidate(plane, t, model_->diameter, p, o).passed);
}

TEST_F(VerifyScene, InitialPoseRecoversAnOffAxisPose) {
  // The object of a template moved off the optical axis and farther away,
  // turned with its viewing ray: the window placed over it at the matching
  // scale gives back the pose.
  const Camera camera = Camera::KinectV1();
  for (const Template& t : *templates_) {
    const Eigen::Vector3d c(-150, 90, 900);
    const Eigen::Matrix3d ray =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), c.normalized())
            .toRotationMatrix();
    const Eigen::Matrix3d r = ray * t.cam_from_model.rotation;
    const Rigid3d truth(r, c - r * model_->box.Center());
    const SceneFeatures scene = Scene(truth);
    const double s = t.z_t / c.norm();
    const Eigen::Vector2d px = camera.Project(c);
    WindowPlacement p;
    p.scale = s;
    p.x0 = static_cast<int>(std::lround(px.x() - (t.center.x + 0.5) * s + 0.5));
    p.y0 = static_cast<int>(std::lround(px.y() - (t.center.y + 0.5) * s + 0.5));
    // Off the axis the object's normals are turned by the ray's rotation, which
    // the template's quantised normals do not model; the pose is what is tested
    // here.
    VerifyOptions o;
    o.test_normals = false;
    const VerifyResult v = VerifyCandidate(scene, t, model_->diameter, p, o);
    ASSERT_TRUE(v.passed) << "view " << t.view_index << " failed test " << ToString(v.failed_test);
    const Rigid3d pose = InitialPose(t, model_->box.Center(), p, v.measured_distance, camera);
    EXPECT_LT((pose * model_->box.Center() - c).norm(), 5.0) << "view " << t.view_index;
    EXPECT_LT(RotationAngleBetween(pose.rotation, r), 2.0 * M_PI / 180) << "view " << t.view_index;
  }
}

}  // namespace
}  // namespace cascade

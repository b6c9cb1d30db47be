// Unit tests of the final verification: an object rendered into a frame scores high at its own
// pose and lower when moved; an occluder cuts the visible fraction without counting as an
// error; the same shape pressed into a flat wall has no silhouette and is rejected; a box
// resting on a table passes, and a box sunk into the table up to its top face (a patch of the
// table that fits it) penetrates the table and is rejected; the NMS across objects removes a
// hypothesis whose agreeing pixels a better one already explains; an object placed where the
// scene lies clearly behind it is seen through.
#include "final/final.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <memory>

#include "core/errors.h"
#include "core/image_ops.h"
#include "synth/synth.h"

namespace cascade {
namespace {

constexpr int kBracket = 9;  // l_bracket of DefaultParts()

class FinalVerifyTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    for (ObjectModel& m : DefaultParts())
      if (m.id == kBracket) model_ = std::make_unique<ObjectModel>(std::move(m));
    renderer_ = std::make_unique<Renderer>();
    renderer_->AddModel(*model_);
    wall_ = renderer_->AddMesh(MakeBoxMesh({2000, 2000, 10}, {0.6f, 0.6f, 0.6f}));
    occluder_ = renderer_->AddMesh(MakeBoxMesh({400, 400, 10}, {0.6f, 0.6f, 0.6f}));
    box_ = std::make_unique<ObjectModel>();
    box_->id = 100;
    box_->mesh = MakeBoxMesh({170, 80, 40}, {0.6f, 0.6f, 0.6f});
    box_->ComputeGeometry();
    box_index_ = renderer_->AddModel(*box_);
  }
  static void TearDownTestSuite() {
    renderer_.reset();
    model_.reset();
    box_.reset();
  }

  // The object 600 mm in front of the camera, seen from 30 degrees above.
  static Rigid3d Pose() {
    Rigid3d pose;
    pose.rotation = Eigen::AngleAxisd(-2.1, Eigen::Vector3d::UnitX()).toRotationMatrix();
    pose.translation = Eigen::Vector3d(0, 0, 600) - pose.rotation * model_->box.Center();
    return pose;
  }

  // A frame of the given instances (depth and shaded colour).
  static RgbdFrame Frame(const std::vector<RenderInstance>& instances) {
    const Camera camera = Camera::KinectV1();
    RenderOptions ro;
    ro.outputs = kRenderDepth | kRenderColor;
    const Rendering r = renderer_->RenderScene(instances, camera, {}, ro);
    RgbdFrame frame;
    frame.camera = camera;
    frame.depth = r.depth;
    frame.rgb = r.color;
    frame.name = "rendered";
    return frame;
  }

  static FinalScores Score(const RgbdFrame& frame, const Rigid3d& pose) {
    const RefineScene refine = PrepareRefineScene(frame, PsoOptions::Fast());
    const FinalScene scene{&refine, BgrToHsv(frame.rgb)};
    return FinalVerify(scene, *renderer_, 0, *model_, pose, FinalVerifyOptions(), VerifyOptions());
  }

  // A wall facing the camera at depth z (mm).
  static RenderInstance Wall(double z) {
    Rigid3d wall;
    wall.translation = Eigen::Vector3d(0, 0, z);
    return {wall_, wall, Eigen::Vector3d::Constant(0.5)};
  }

  static std::unique_ptr<ObjectModel> model_, box_;
  static std::unique_ptr<Renderer> renderer_;
  static int wall_, occluder_, box_index_;
};
std::unique_ptr<ObjectModel> FinalVerifyTest::model_;
std::unique_ptr<ObjectModel> FinalVerifyTest::box_;
int FinalVerifyTest::box_index_ = 0;
std::unique_ptr<Renderer> FinalVerifyTest::renderer_;
int FinalVerifyTest::wall_ = 0;
int FinalVerifyTest::occluder_ = 0;

TEST_F(FinalVerifyTest, OptionsCheckNamesTheKey) {
  EXPECT_NO_THROW(FinalVerifyOptions().Check());
  auto expect_refused = [](const FinalVerifyOptions& o, const std::string& key) {
    try {
      o.Check();
      ADD_FAILURE() << key << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  FinalVerifyOptions o;
  o.min_visible_fraction = 2;
  expect_refused(o, "final.min_visible_fraction");
  FinalVerifyOptions v;
  v.max_violations = 1.5;
  expect_refused(v, "final.max_violations");
}

TEST_F(FinalVerifyTest, ObjectAtItsOwnPoseScoresHighAndAMovedOneLower) {
  const Rigid3d pose = Pose();
  const RgbdFrame frame = Frame({{0, pose}, Wall(900)});
  const FinalScores at = Score(frame, pose);
  EXPECT_TRUE(at.passed) << at.Summary();
  EXPECT_GT(at.depth, 0.95) << at.Summary();
  EXPECT_GT(at.normals, 0.8) << at.Summary();
  EXPECT_GT(at.silhouette, 0.9) << at.Summary();  // the wall is 300 mm behind
  EXPECT_GT(at.visible, 0.95) << at.Summary();
  EXPECT_LE(at.violations, 0.02 * at.known) << at.Summary();  // the median filter at edges
  EXPECT_FALSE(at.seen_through) << at.Summary();
  // The box is the rendered silhouette's, about the projection of the model.
  EXPECT_GT((at.box & ProjectedBox(model_->mesh, pose, frame.camera)).area(), 0.8 * at.box.area());
  Rigid3d moved = pose;
  moved.translation.x() += 0.3 * model_->diameter;
  const FinalScores off = Score(frame, moved);
  EXPECT_LT(off.agreement, at.agreement - 0.2) << off.Summary();
  EXPECT_GT(off.violations, 0) << off.Summary();  // the wall seen through the moved object
  EXPECT_TRUE(off.seen_through) << off.Summary();
  FinalVerifyOptions loose;
  loose.max_violations = 1.0;  // off
  const RefineScene refine = PrepareRefineScene(frame, PsoOptions::Fast());
  const FinalScene scene{&refine, BgrToHsv(frame.rgb)};
  EXPECT_FALSE(
      FinalVerify(scene, *renderer_, 0, *model_, moved, loose, VerifyOptions()).seen_through);
}

TEST_F(FinalVerifyTest, ObjectInFrontOfAWallItIsNotOnIsSeenThrough) {
  // The object stands 60 mm in front of its true place: the wall behind shows through most of it
  // while its silhouette still stands out.
  const Rigid3d pose = Pose();
  const RgbdFrame frame = Frame({{0, pose}, Wall(900)});
  Rigid3d nearer = pose;
  nearer.translation.z() -= 60;
  const FinalScores s = Score(frame, nearer);
  EXPECT_GT(s.violations, FinalVerifyOptions().max_violations * (s.known - s.occluded))
      << s.Summary();
  EXPECT_TRUE(s.seen_through) << s.Summary();
}

TEST_F(FinalVerifyTest, OccluderCutsTheVisibleFractionWithoutCountingAsError) {
  const Rigid3d pose = Pose();
  Rigid3d front;
  front.translation = Eigen::Vector3d(-200 - 0.05 * model_->diameter, 0, 450);
  const RgbdFrame frame = Frame({{0, pose}, Wall(900), {occluder_, front}});
  const FinalScores s = Score(frame, pose);
  EXPECT_GT(s.occluded, 0) << s.Summary();
  EXPECT_LT(s.visible, 0.8) << s.Summary();
  EXPECT_GT(s.depth, 0.95) << s.Summary();  // of the visible part
}

TEST_F(FinalVerifyTest, ShapePressedIntoAWallHasNoSilhouetteAndIsRejected) {
  // The scene is the object pressed into a wall that is flush with its front all round: render
  // the object alone and fill every other pixel with the object's nearest depth.
  const Rigid3d pose = Pose();
  RgbdFrame frame = Frame({{0, pose}});
  const cv::Mat object = frame.depth > 0;
  double near = 0, far = 0;
  cv::minMaxLoc(frame.depth, &near, &far, nullptr, nullptr, object);
  frame.depth.setTo(static_cast<float>(near), ~object);  // flush with the object's front
  frame.rgb.setTo(cv::Scalar(150, 150, 150), ~object);
  const FinalScores s = Score(frame, pose);
  EXPECT_LT(s.silhouette, FinalVerifyOptions().min_silhouette) << s.Summary();
  EXPECT_FALSE(s.passed) << s.Summary();
}

TEST_F(FinalVerifyTest, BoxRestingOnATablePassesAndOneSunkIntoItIsRejected) {
  // A 10 mm table slab 800 mm away, tilted by 40 degrees; the box lies flat on it, its 40 mm
  // side along the table's normal.
  Rigid3d table;
  table.rotation = Eigen::AngleAxisd(-0.7, Eigen::Vector3d::UnitX()).toRotationMatrix();
  table.translation = Eigen::Vector3d(0, 0, 800);
  const Eigen::Vector3d up = -table.rotation.col(2);  // toward the camera
  Rigid3d resting = table, sunk = table;
  resting.translation = table.translation + up * (5 + 20);
  sunk.translation = table.translation + up * (5 - 20);  // its top face on the table's surface
  const RenderInstance slab{wall_, table, Eigen::Vector3d::Constant(0.6)};
  auto score = [&](const RgbdFrame& frame, const Rigid3d& pose) {
    const RefineScene refine = PrepareRefineScene(frame, PsoOptions::Fast());
    const FinalScene scene{&refine, BgrToHsv(frame.rgb)};
    return FinalVerify(scene, *renderer_, box_index_, *box_, pose, FinalVerifyOptions(),
                       VerifyOptions());
  };
  const FinalScores on = score(Frame({{box_index_, resting}, slab}), resting);
  EXPECT_TRUE(on.passed) << on.Summary();
  EXPECT_LT(on.penetration, 0.05) << on.Summary();
  const FinalScores in = score(Frame({slab}), sunk);
  EXPECT_GT(in.depth, 0.9) << in.Summary();  // the table fits the box's top face
  EXPECT_GT(in.flush, 0.5) << in.Summary();  // the table all round
  EXPECT_GT(in.penetration, FinalVerifyOptions().max_penetration) << in.Summary();
  EXPECT_FALSE(in.passed) << in.Summary();
}

// Hand-made hypotheses: a box and its agreeing pixels on a grid of `stride` starting at `origin`
// (x, y) of the box.
FinalScores Hypothesis(const cv::Rect& box, int origin, int stride = 2) {
  FinalScores h;
  h.box = box;
  for (int v = box.y + origin; v < box.y + box.height; v += stride)
    for (int u = box.x + origin; u < box.x + box.width; u += stride)
      h.agreeing_pixels.emplace_back(u, v);
  return h;
}

TEST(SuppressAcrossObjects, RemovesOverlappingBoxesAndHypothesesAlreadyExplained) {
  const FinalScores large = Hypothesis({100, 100, 100, 100}, 0);
  const FinalScores inside = Hypothesis({130, 130, 30, 30}, 1);  // IoU 0.09, on the other grid
  const FinalScores apart = Hypothesis({300, 100, 30, 30}, 0);
  const FinalScores same_box = Hypothesis({105, 105, 100, 100}, 0);
  const FinalScores astride = Hypothesis({185, 130, 50, 30}, 1);  // 30 % inside the large one
  const FinalScores no_pixels{};
  const std::vector<const FinalScores*> hypotheses{&inside,   &large,   &apart,
                                                   &same_box, &astride, &no_pixels};
  const std::vector<double> scores{0.6, 0.8, 0.5, 0.7, 0.55, 0.45};
  const std::vector<int> kept =
      SuppressAcrossObjects(hypotheses, scores, {640, 480}, FinalVerifyOptions());
  EXPECT_EQ(kept, (std::vector<int>{1, 4, 2, 5}));
  // With the explained rule at its limit only the box overlap removes.
  FinalVerifyOptions loose;
  loose.max_explained = 1.0;
  EXPECT_EQ(SuppressAcrossObjects({&large, &inside}, {0.8, 0.6}, {640, 480}, loose),
            (std::vector<int>{0}));  // all of its pixels are explained: 1.0 still removes it
  EXPECT_EQ(SuppressAcrossObjects({&large, &astride}, {0.8, 0.6}, {640, 480}, loose),
            (std::vector<int>{0, 1}));
}

}  // namespace
}  // namespace cascade

// The detector with the template pyramid (and flat LINE2D) as candidate generator: the same
// verification, NMS and initial pose after it, on synthetic frames at the pyramid's distances.
#include <gtest/gtest.h>

#include <memory>

#include "core/errors.h"
#include "pipeline/pipeline.h"
#include "pyramid/pyramid.h"
#include "render/render.h"
#include "synth/synth.h"
#include "templatedb/templatedb.h"

namespace cascade {
namespace {

constexpr int kBracket = 9;  // l_bracket of DefaultParts()
constexpr double kDeg = M_PI / 180;

class PyramidCandidates : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    for (ObjectModel& m : DefaultParts())
      if (m.id == kBracket) model_ = std::make_unique<ObjectModel>(std::move(m));
    // A coarse hashing DB: the detector needs one for the objects, camera and options.
    TrainingOptions training;
    training.viewpoints = ViewpointOptions::Hemisphere();
    training.viewpoints.azimuth_step = training.viewpoints.elevation_step =
        training.viewpoints.inplane_step = 40 * kDeg;
    db_ = std::make_shared<TemplateDb>(
        TrainTemplateDb({*model_}, Camera::KinectV1(), training, HashingOptions()));
    // The paper's steps over the latitudes of the scenes below (24-72 deg), radius 540-660 mm.
    PyramidOptions o;
    o.grid.latitude_min = 24 * kDeg;
    o.grid.latitude_max = 75 * kDeg;
    o.grid.radius_min = 540;
    o.grid.radius_max = 660;
    o.max_levels = 3;
    Renderer renderer;
    const int index = renderer.AddModel(*model_);
    pyramid_ = std::make_shared<const TemplatePyramid>(
        BuildTemplatePyramid(*model_, renderer, index, Camera::KinectV1(), o));
  }
  static void TearDownTestSuite() {
    db_.reset();
    pyramid_.reset();
    model_.reset();
  }

  static std::unique_ptr<ObjectModel> model_;
  static std::shared_ptr<TemplateDb> db_;
  static std::shared_ptr<const TemplatePyramid> pyramid_;
};

std::unique_ptr<ObjectModel> PyramidCandidates::model_;
std::shared_ptr<TemplateDb> PyramidCandidates::db_;
std::shared_ptr<const TemplatePyramid> PyramidCandidates::pyramid_;

TEST_F(PyramidCandidates, FindsTheObjectWithPyramidAndExhaustiveSearch) {
  SynthOptions so = BenchScenePreset({kBracket}, /*seed=*/5, /*boxes=*/2, /*cylinders=*/2,
                                     /*max_occlusion=*/0.1, {560, 640, 30, 65});
  so.texture_contrast = 0.1;
  Synthesizer synth(so);
  for (CandidateSource source : {CandidateSource::kPyramid, CandidateSource::kExhaustive}) {
    DetectorOptions o;
    o.candidates = source;
    Detector detector(db_, {*model_}, o);
    detector.SetPyramids({pyramid_});
    int found = 0, frames = 0;
    for (int scene_id = 0; scene_id < 5; ++scene_id) {
      const SynthScene scene = synth.MakeScene(scene_id);
      const SynthFrame f = synth.RenderFrame(scene, 0);
      const DetectionOutput out = detector.Detect(RgbdFrame{f.rgb, f.depth, f.camera, "synthetic"});
      ++frames;
      EXPECT_GT(out.stats.windows, 0);
      const Eigen::Vector3d center = f.gt[0].cam_from_model * model_->box.Center();
      for (const Detection& d : out.detections) {
        if (d.obj_id == kBracket &&
            (d.initial_cam_from_model * model_->box.Center() - center).norm() <
                0.25 * model_->diameter) {
          ++found;
          break;
        }
      }
    }
    EXPECT_GE(found, frames - 1) << ToString(source) << ": found in " << found << " of " << frames
                                 << " frames";
  }
}

TEST_F(PyramidCandidates, MissingPyramidOrMeshIsAnInputError) {
  DetectorOptions o;
  o.candidates = CandidateSource::kPyramid;
  // No mesh: the pyramid's object cannot be verified.
  Detector no_mesh(db_, {}, o);
  EXPECT_THROW(no_mesh.SetPyramids({pyramid_}), InputError);
  // No pyramid set: Detect says which object lacks one.
  Detector no_pyramid(db_, {*model_}, o);
  RgbdFrame frame;
  frame.camera = Camera::KinectV1();
  frame.rgb = cv::Mat(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  frame.depth = cv::Mat(480, 640, CV_32F, cv::Scalar(800));
  frame.name = "flat";
  try {
    no_pyramid.Detect(frame);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no pyramid for object 9"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ParseCandidateSource("exhaustive"), CandidateSource::kExhaustive);
  EXPECT_THROW(ParseCandidateSource("hash"), InputError);
}

}  // namespace
}  // namespace cascade

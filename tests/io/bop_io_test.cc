#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include "core/errors.h"
#include "io/io.h"
#include "test_util.h"

namespace cascade {
namespace {

using testing_io::LmoDir;
using testing_io::TestDir;

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

double Iou(const cv::Rect& a, const cv::Rect& b) {
  const double inter = (a & b).area();
  return inter / (a.area() + b.area() - inter);
}

TEST(BopDatasetTest, LmoSampleScene) {
  CASCADE_SKIP_WITHOUT_LMO();
  const BopDataset dataset(LmoDir(), "test");
  EXPECT_EQ(dataset.SceneIds(), std::vector<int>{2});
  const SceneData scene = dataset.ReadScene(2);
  EXPECT_EQ(scene.scene_id, 2);
  ASSERT_EQ(scene.cameras.size(), 40u);
  ASSERT_EQ(scene.gt.size(), 40u);
  ASSERT_EQ(scene.gt_info.size(), 40u);
  const Camera kinect = Camera::KinectV1();
  size_t instances = 0;
  for (const auto& [im_id, camera] : scene.cameras) {
    EXPECT_TRUE(camera.K.isApprox(kinect.K, 1e-9)) << "image " << im_id;
    EXPECT_EQ(camera.width, 640);  // from the dataset's camera.json
    EXPECT_EQ(camera.height, 480);
    EXPECT_EQ(camera.depth_scale, 1.0);
    // Up to the 8 LM-O objects, each at most once (the sample's scene_gt.json lists 6 to 8
    // per image, 303 in all).
    const std::vector<GtInstance>& gt = scene.gt.at(im_id);
    EXPECT_GE(gt.size(), 6u) << "image " << im_id;
    EXPECT_LE(gt.size(), 8u) << "image " << im_id;
    EXPECT_EQ(scene.gt_info.at(im_id).size(), gt.size()) << "image " << im_id;
    std::set<int> objects;
    for (const GtInstance& g : gt) objects.insert(g.obj_id);
    EXPECT_EQ(objects.size(), gt.size());
    for (int obj_id : objects)
      EXPECT_TRUE((std::set<int>{1, 5, 6, 8, 9, 10, 11, 12}).count(obj_id)) << obj_id;
    instances += gt.size();
  }
  EXPECT_EQ(instances, 303u);
  EXPECT_EQ(scene.gt.at(8).size(), 8u);
  // The first instance of image 8, as in the file.
  const GtInstance& ape = scene.gt.at(8)[0];
  EXPECT_EQ(ape.obj_id, 1);
  EXPECT_DOUBLE_EQ(ape.cam_from_model.rotation(0, 1), 0.43540977);
  EXPECT_DOUBLE_EQ(ape.cam_from_model.rotation(1, 0), 0.43772791);
  EXPECT_DOUBLE_EQ(ape.cam_from_model.translation.z(), 1097.18626032);
  const GtInfo& ape_info = scene.gt_info.at(8)[0];
  EXPECT_EQ(ape_info.bbox_obj, cv::Rect(292, 218, 33, 39));
  EXPECT_EQ(ape_info.px_count_visib, 718);
  EXPECT_NEAR(ape_info.visib_fract, 0.6825095057034221, 1e-15);

  // Frames: rgb only (the sample has no depth).
  for (int im_id : {8, scene.cameras.rbegin()->first}) {
    const RgbdFrame frame = dataset.LoadFrame(2, im_id, scene);
    EXPECT_EQ(frame.rgb.type(), CV_8UC3);
    EXPECT_EQ(frame.rgb.cols, 640);
    EXPECT_EQ(frame.rgb.rows, 480);
    EXPECT_FALSE(frame.HasDepth());
    EXPECT_NE(frame.name.find("000002"), std::string::npos);
  }
  EXPECT_THROW(dataset.LoadFrame(2, 1, scene), InputError);  // no such image

  const std::vector<Target> targets = dataset.ReadTargets();
  ASSERT_FALSE(targets.empty());
  for (const Target& t : targets) {
    EXPECT_EQ(t.scene_id, 2);
    EXPECT_TRUE(scene.cameras.count(t.im_id)) << t.im_id;
    EXPECT_GE(t.inst_count, 1);
    const auto& gt = scene.gt.at(t.im_id);
    EXPECT_EQ(std::count_if(gt.begin(), gt.end(),
                            [&](const GtInstance& g) { return g.obj_id == t.obj_id; }),
              t.inst_count);
  }
}

// Projecting every model with its ground-truth pose reproduces BOP's bbox_obj: this pins the
// rotation's row-major order, the direction of the transform and the units.
TEST(BopDatasetTest, GroundTruthProjectsOntoBboxObj) {
  CASCADE_SKIP_WITHOUT_LMO();
  const BopDataset dataset(LmoDir(), "test");
  const SceneData scene = dataset.ReadScene(2);
  std::map<int, ObjectModel> models;
  for (ObjectModel& m : LoadObjectModels(dataset.ModelsDir())) models[m.id] = std::move(m);
  int checked = 0;
  double worst_iou = 1.0;
  for (const auto& [im_id, instances] : scene.gt) {
    const Camera& camera = scene.cameras.at(im_id);
    for (size_t i = 0; i < instances.size(); ++i) {
      const GtInstance& g = instances[i];
      const cv::Rect expected = scene.gt_info.at(im_id)[i].bbox_obj;
      if (expected.width <= 0 || expected.height <= 0) continue;  // not projected in BOP
      double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
      for (const Eigen::Vector3f& p : models.at(g.obj_id).mesh.vertices) {
        const Eigen::Vector3d q = g.cam_from_model * p.cast<double>();
        ASSERT_GT(q.z(), 0.0);
        const Eigen::Vector2d uv = camera.Project(q);
        u0 = std::min(u0, uv.x());
        v0 = std::min(v0, uv.y());
        u1 = std::max(u1, uv.x());
        v1 = std::max(v1, uv.y());
      }
      // BOP's bbox_obj is the box of the whole projection, not clipped to the image.
      const cv::Rect projected(
          cv::Point(static_cast<int>(std::lround(u0)), static_cast<int>(std::lround(v0))),
          cv::Point(static_cast<int>(std::lround(u1)), static_cast<int>(std::lround(v1))));
      const double iou = Iou(projected, expected);
      worst_iou = std::min(worst_iou, iou);
      EXPECT_GT(iou, 0.9) << "image " << im_id << " object " << g.obj_id << ": projected "
                          << projected << " vs bbox_obj " << expected;
      const Eigen::Vector2d c = camera.Project(g.cam_from_model * models.at(g.obj_id).centroid);
      EXPECT_TRUE(expected.contains(cv::Point(static_cast<int>(c.x()), static_cast<int>(c.y()))))
          << "image " << im_id << " object " << g.obj_id;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 303);
  RecordProperty("worst_iou", std::to_string(worst_iou));
}

// A small synthetic dataset written with the BOP writers and read back.
class SyntheticBopTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = TestDir(std::string("bop_") +
                    ::testing::UnitTest::GetInstance()->current_test_info()->name());
    scene_dir_ = root_ / "test" / "000007";
    fs::create_directories(scene_dir_ / "rgb");
    fs::create_directories(root_ / "test" / "not_a_scene");
    camera_ = Camera(500.25, 501.5, 80.125, 60.0625, 160, 120, 0.1);
    for (int im_id : {3, 11}) {
      cameras_[im_id] = camera_;
      cv::Mat rgb(120, 160, CV_8UC3, cv::Scalar(10, 20, 30 + im_id));
      WriteImage(scene_dir_ / "rgb" / (im_id == 3 ? "000003.png" : "000011.png"), rgb);
      Eigen::Matrix3d r =
          Eigen::AngleAxisd(0.3 * im_id, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
      gt_[im_id] = {{4, Rigid3d(r, Eigen::Vector3d(1.0 / 3.0, -2.5, 700.125))},
                    {4, Rigid3d(r.transpose(), Eigen::Vector3d(0, 0, 900))},
                    {9, Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(5, 6, 1e3))}};
      GtInfo info;
      info.bbox_obj = cv::Rect(1, 2, 30, 40);
      info.bbox_visib = cv::Rect(-1, -1, -1, -1);
      info.px_count_all = 1200;
      info.px_count_valid = 1100;
      info.px_count_visib = 0;
      info.visib_fract = 0.1 * im_id;
      gt_info_[im_id] = {info, info, info};
    }
    WriteSceneCamera(scene_dir_ / "scene_camera.json", cameras_);
    WriteSceneGt(scene_dir_ / "scene_gt.json", gt_);
    WriteSceneGtInfo(scene_dir_ / "scene_gt_info.json", gt_info_);
  }

  fs::path root_, scene_dir_;
  Camera camera_;
  std::map<int, Camera> cameras_;
  std::map<int, std::vector<GtInstance>> gt_;
  std::map<int, std::vector<GtInfo>> gt_info_;
};

TEST_F(SyntheticBopTest, WritersRoundTrip) {
  const BopDataset dataset(root_);
  EXPECT_EQ(dataset.SceneIds(), std::vector<int>{7});
  const SceneData scene = dataset.ReadScene(7);
  ASSERT_EQ(scene.cameras.size(), 2u);
  for (const auto& [im_id, camera] : scene.cameras) {
    EXPECT_EQ(camera.K, camera_.K);
    EXPECT_EQ(camera.width, 160);
    EXPECT_EQ(camera.height, 120);
    EXPECT_EQ(camera.depth_scale, 0.1);
  }
  ASSERT_EQ(scene.gt.size(), 2u);
  for (const auto& [im_id, instances] : gt_) {
    ASSERT_EQ(scene.gt.at(im_id).size(), instances.size());
    for (size_t i = 0; i < instances.size(); ++i) {
      EXPECT_EQ(scene.gt.at(im_id)[i].obj_id, instances[i].obj_id);
      EXPECT_EQ(scene.gt.at(im_id)[i].cam_from_model.rotation,
                instances[i].cam_from_model.rotation);
      EXPECT_EQ(scene.gt.at(im_id)[i].cam_from_model.translation,
                instances[i].cam_from_model.translation);
      const GtInfo& a = scene.gt_info.at(im_id)[i];
      const GtInfo& b = gt_info_.at(im_id)[i];
      EXPECT_EQ(a.bbox_obj, b.bbox_obj);
      EXPECT_EQ(a.bbox_visib, b.bbox_visib);
      EXPECT_EQ(a.px_count_all, b.px_count_all);
      EXPECT_EQ(a.px_count_valid, b.px_count_valid);
      EXPECT_EQ(a.px_count_visib, b.px_count_visib);
      EXPECT_EQ(a.visib_fract, b.visib_fract);
    }
  }
  // Deterministic bytes; image ids in numeric order (3 before 11).
  const std::string text = ReadAll(scene_dir_ / "scene_gt.json");
  EXPECT_LT(text.find("\"3\""), text.find("\"11\""));
  WriteSceneGt(root_ / "again.json", scene.gt);
  EXPECT_EQ(ReadAll(root_ / "again.json"), text);
  WriteSceneCamera(root_ / "again_camera.json", scene.cameras);
  EXPECT_EQ(ReadAll(root_ / "again_camera.json"), ReadAll(scene_dir_ / "scene_camera.json"));

  // No targets file: one target per object and image, counting instances.
  const std::vector<Target> fallback = dataset.ReadTargets();
  ASSERT_EQ(fallback.size(), 4u);
  EXPECT_EQ(fallback[0].scene_id, 7);
  EXPECT_EQ(fallback[0].im_id, 3);
  EXPECT_EQ(fallback[0].obj_id, 4);
  EXPECT_EQ(fallback[0].inst_count, 2);
  EXPECT_EQ(fallback[1].obj_id, 9);
  EXPECT_EQ(fallback[1].inst_count, 1);
  EXPECT_EQ(fallback[3].im_id, 11);

  // Targets written and read back, through the dataset's default file name.
  std::vector<Target> targets = {{7, 3, 4, 2}, {7, 11, 9, 1}};
  WriteTargets(root_ / "test_targets_bop19.json", targets);
  const std::vector<Target> back = dataset.ReadTargets();
  ASSERT_EQ(back.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back[i].scene_id, targets[i].scene_id);
    EXPECT_EQ(back[i].im_id, targets[i].im_id);
    EXPECT_EQ(back[i].obj_id, targets[i].obj_id);
    EXPECT_EQ(back[i].inst_count, targets[i].inst_count);
  }
  EXPECT_EQ(ReadTargets(root_ / "test_targets_bop19.json").size(), 2u);

  const RgbdFrame frame = dataset.LoadFrame(7, 11, scene);
  EXPECT_EQ(frame.rgb.at<cv::Vec3b>(5, 5), cv::Vec3b(10, 20, 41));
  EXPECT_FALSE(frame.HasDepth());
}

TEST_F(SyntheticBopTest, DepthAndMasks) {
  fs::create_directories(scene_dir_ / "depth");
  fs::create_directories(scene_dir_ / "mask_visib");
  cv::Mat depth(120, 160, CV_16U, cv::Scalar(7000));
  depth.at<uint16_t>(0, 0) = 0;
  WriteImage(scene_dir_ / "depth" / "000003.png", depth);
  cv::Mat mask(120, 160, CV_8U, cv::Scalar(0));
  mask(cv::Rect(10, 20, 30, 40)).setTo(1);  // any non-zero value counts
  WriteImage(scene_dir_ / "mask_visib" / "000003_000001.png", mask);
  const BopDataset dataset(root_);
  const SceneData scene = dataset.ReadScene(7);
  const RgbdFrame frame = dataset.LoadFrame(7, 3, scene);
  ASSERT_TRUE(frame.HasDepth());
  EXPECT_EQ(frame.depth.type(), CV_32F);
  EXPECT_FLOAT_EQ(frame.depth.at<float>(5, 5), 700.0f);  // 7000 x depth_scale 0.1
  EXPECT_EQ(frame.depth.at<float>(0, 0), 0.0f);
  // Image 11 has no depth file although the folder exists.
  EXPECT_INPUT_ERROR(dataset.LoadFrame(7, 11, scene), "000011.png", "not found");
  const cv::Mat m = dataset.LoadVisibleMask(7, 3, 1);
  EXPECT_EQ(m.type(), CV_8U);
  EXPECT_EQ(cv::countNonZero(m), 30 * 40);
  EXPECT_EQ(m.at<uint8_t>(25, 15), 255);
  EXPECT_INPUT_ERROR(dataset.LoadVisibleMask(7, 3, 0), "000003_000000.png");
}

TEST_F(SyntheticBopTest, SizeFromImagesWhenCamerasHaveNone) {
  // scene_camera.json without width/height and no dataset camera.json: size from rgb/.
  testing_io::WriteFile(scene_dir_ / "scene_camera.json",
                        R"({"3": {"cam_K": [500, 0, 80, 0, 500, 60, 0, 0, 1], "depth_scale": 1.0},
                            "11": {"cam_K": [500, 0, 80, 0, 500, 60, 0, 0, 1], "depth_scale": 1.0}})");
  const SceneData scene = BopDataset(root_).ReadScene(7);
  EXPECT_EQ(scene.cameras.at(3).width, 160);
  EXPECT_EQ(scene.cameras.at(11).height, 120);
  // With a dataset camera.json that disagrees with the images, LoadFrame refuses the image.
  WriteCameraJson(root_ / "camera.json", Camera(500, 500, 80, 60, 320, 240));
  const BopDataset dataset(root_);
  const SceneData scene2 = dataset.ReadScene(7);
  EXPECT_EQ(scene2.cameras.at(3).width, 320);
  EXPECT_INPUT_ERROR(dataset.LoadFrame(7, 3, scene2), "000003.png", "160x120", "320x240");
}

// A greyscale-only set (BOP's ITODD): the images are in gray/, 8-bit single channel, and are read
// as colour with three equal channels.
TEST_F(SyntheticBopTest, GrayFolderOfAGreyscaleSet) {
  fs::remove_all(scene_dir_ / "rgb");
  fs::create_directories(scene_dir_ / "gray");
  cv::Mat gray(120, 160, CV_8U, cv::Scalar(42));
  gray.at<uint8_t>(7, 9) = 200;
  WriteImage(scene_dir_ / "gray" / "000003.png", gray);
  const BopDataset dataset(root_);
  const SceneData scene = dataset.ReadScene(7);
  const RgbdFrame frame = dataset.LoadFrame(7, 3, scene);
  ASSERT_EQ(frame.rgb.type(), CV_8UC3);
  EXPECT_EQ(frame.rgb.at<cv::Vec3b>(7, 9), cv::Vec3b(200, 200, 200));
  EXPECT_EQ(frame.rgb.at<cv::Vec3b>(0, 0), cv::Vec3b(42, 42, 42));
}

}  // namespace
}  // namespace cascade

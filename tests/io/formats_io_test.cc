#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/errors.h"
#include "io/io.h"
#include "test_util.h"

namespace cascade {
namespace {

using testing_io::TestDir;
using testing_io::WriteFile;

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Rigid3d SomePose(double angle, const Eigen::Vector3d& t) {
  return Rigid3d(
      Eigen::AngleAxisd(angle, Eigen::Vector3d(0.2, -1, 0.5).normalized()).toRotationMatrix(), t);
}

void ExpectSameEstimate(const PoseEstimate& a, const PoseEstimate& b) {
  EXPECT_EQ(a.scene_id, b.scene_id);
  EXPECT_EQ(a.im_id, b.im_id);
  EXPECT_EQ(a.obj_id, b.obj_id);
  EXPECT_EQ(a.score, b.score);
  EXPECT_EQ(a.cam_from_model.rotation, b.cam_from_model.rotation);
  EXPECT_EQ(a.cam_from_model.translation, b.cam_from_model.translation);
  EXPECT_EQ(a.time_s, b.time_s);
}

TEST(ResultsCsvTest, WriteAppendReadIsExact) {
  const fs::path dir = TestDir("results_csv");
  std::vector<PoseEstimate> first(2), second(1);
  first[0] = {2,   8, 1, 0.123456789012345678, SomePose(0.7, {1.0 / 3.0, -2e-7, 1097.18626032}),
              0.25};
  first[1] = {2, 8, 5, 1.0, SomePose(-2.9, {0, 0, 1e3}), 0.25};
  second[0] = {2, 39, 12, 1e-300, SomePose(3.14159, {-71.92675656, 22.59198434, 1015.1}), -1.0};

  const fs::path written = dir / "written.csv";
  WriteResultsCsv(written, first);
  AppendResultsCsv(written, second);
  const fs::path appended = dir / "appended.csv";  // new file: header written by the append
  AppendResultsCsv(appended, first);
  AppendResultsCsv(appended, second);
  EXPECT_EQ(ReadAll(written), ReadAll(appended));
  const std::string text = ReadAll(written);
  EXPECT_EQ(text.substr(0, text.find('\n')), "scene_id,im_id,obj_id,score,R,t,time");

  const std::vector<PoseEstimate> back = ReadResultsCsv(written);
  ASSERT_EQ(back.size(), 3u);
  ExpectSameEstimate(back[0], first[0]);
  ExpectSameEstimate(back[1], first[1]);
  ExpectSameEstimate(back[2], second[0]);
  // Rewriting what was read gives the same bytes.
  WriteResultsCsv(dir / "again.csv", back);
  EXPECT_EQ(ReadAll(dir / "again.csv"), text);
  // An empty result set is a header only, and reads back empty.
  WriteResultsCsv(dir / "empty.csv", {});
  EXPECT_TRUE(ReadResultsCsv(dir / "empty.csv").empty());
}

TEST(DetectionsJsonTest, RoundTrip) {
  FrameDetections d;
  d.frame = "frames/000008";
  d.time_ms = {{"prefilter", 12.5}, {"hashing", 3.25}, {"verify", 40.0}, {"nms", 0.125}};
  d.counts = {{"windows", 123456789012LL}, {"candidates", 42}, {"detections", 2}};
  DetectionRecord a;
  a.obj_id = 5;
  a.score = 0.8765432109876543;
  a.bbox = cv::Rect(10, 20, 108, 96);
  a.template_id = 1234;
  a.scale = 1.2 * 1.2;
  a.cam_from_model = SomePose(1.1, {-35.06928638, 168.30972002, 978.15874479});
  RefineRecord r;
  r.initial_score = 0.5;
  r.final_score = 0.75;
  r.generations = 100;
  r.termination = "max_generations";
  a.refine = r;
  // Not in alphabetical order: the parts keep theirs.
  a.score_parts = {{"verify", 0.9}, {"depth", 0.95}, {"colour", 0.5}, {"violations", 3}};
  DetectionRecord b = a;
  b.obj_id = 1;
  b.refine.reset();
  b.score_parts.clear();
  b.template_id = -1;
  d.detections = {a, b};

  const fs::path dir = TestDir("detections_json");
  WriteDetectionsJson(dir / "d.json", d);
  const FrameDetections back = ReadDetectionsJson(dir / "d.json");
  EXPECT_EQ(back.frame, d.frame);
  EXPECT_EQ(back.time_ms, d.time_ms);  // values and stage order
  EXPECT_EQ(back.counts, d.counts);
  ASSERT_EQ(back.detections.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const DetectionRecord& x = back.detections[i];
    const DetectionRecord& y = d.detections[i];
    EXPECT_EQ(x.obj_id, y.obj_id);
    EXPECT_EQ(x.score, y.score);
    EXPECT_EQ(x.bbox, y.bbox);
    EXPECT_EQ(x.template_id, y.template_id);
    EXPECT_EQ(x.scale, y.scale);
    EXPECT_EQ(x.cam_from_model.rotation, y.cam_from_model.rotation);
    EXPECT_EQ(x.cam_from_model.translation, y.cam_from_model.translation);
    EXPECT_EQ(x.refine.has_value(), y.refine.has_value());
    EXPECT_EQ(x.score_parts, y.score_parts);  // values and order
  }
  ASSERT_TRUE(back.detections[0].refine);
  EXPECT_EQ(back.detections[0].refine->initial_score, 0.5);
  EXPECT_EQ(back.detections[0].refine->final_score, 0.75);
  EXPECT_EQ(back.detections[0].refine->generations, 100);
  EXPECT_EQ(back.detections[0].refine->termination, "max_generations");
  // The documented layout.
  const std::string text = ReadAll(dir / "d.json");
  for (const char* key : {"\"frame\"", "\"time_ms\"", "\"counts\"", "\"detections\"", "\"bbox\"",
                          "\"template_id\"", "\"R\"", "\"t\"", "\"refine\""})
    EXPECT_NE(text.find(key), std::string::npos) << key;
  WriteDetectionsJson(dir / "again.json", back);
  EXPECT_EQ(ReadAll(dir / "again.json"), text);
}

TEST(CameraJsonTest, BothStylesAndRoundTrip) {
  const fs::path dir = TestDir("camera_json");
  WriteFile(dir / "dataset_style.json",
            R"({"cx": 325.2611, "cy": 242.04899, "depth_scale": 1.0, "fx": 572.4114,
                "fy": 573.57043, "height": 480, "width": 640})");
  const Camera a = ReadCameraJson(dir / "dataset_style.json");
  EXPECT_TRUE(a.K.isApprox(Camera::KinectV1().K, 1e-12));
  EXPECT_EQ(a.width, 640);
  EXPECT_EQ(a.height, 480);
  EXPECT_EQ(a.depth_scale, 1.0);

  WriteFile(dir / "scene_style.json",
            R"({"cam_K": [1075.65, 0, 360.2, 0, 1073.9, 270.4, 0, 0, 1], "depth_scale": 0.1})");
  const Camera b = ReadCameraJson(dir / "scene_style.json");
  EXPECT_EQ(b.fx(), 1075.65);
  EXPECT_EQ(b.fy(), 1073.9);
  EXPECT_EQ(b.cx(), 360.2);
  EXPECT_EQ(b.cy(), 270.4);
  EXPECT_EQ(b.width, 0);  // to be filled from the images
  EXPECT_EQ(b.height, 0);
  EXPECT_EQ(b.depth_scale, 0.1);

  const Camera c(500.123456789, 501.987654321, 319.5, 239.25, 640, 480, 0.1);
  WriteCameraJson(dir / "written.json", c);
  const Camera d = ReadCameraJson(dir / "written.json");
  EXPECT_EQ(d.K, c.K);
  EXPECT_EQ(d.width, c.width);
  EXPECT_EQ(d.height, c.height);
  EXPECT_EQ(d.depth_scale, c.depth_scale);
  EXPECT_NE(ReadAll(dir / "written.json").find("\"cam_K\""), std::string::npos);
}

TEST(FrameFolderTest, WriteReadRoundTrip) {
  RgbdFrame frame;
  frame.camera = Camera(300, 310, 39.5, 29.5, 80, 60, 0.1);
  frame.rgb = cv::Mat(60, 80, CV_8UC3);
  frame.depth = cv::Mat(60, 80, CV_32F);
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 80; ++x) {
      frame.rgb.at<cv::Vec3b>(y, x) = cv::Vec3b(x, y, (x * y) % 256);
      frame.depth.at<float>(y, x) = (x + y) % 7 == 0 ? 0.0f : 500.0f + 0.1f * (x * 60 + y);
    }
  const fs::path dir = TestDir("frame_folder") / "frame";
  WriteFrameFolder(dir, frame);
  EXPECT_TRUE(fs::exists(dir / "rgb.png"));
  EXPECT_TRUE(fs::exists(dir / "depth.png"));
  EXPECT_TRUE(fs::exists(dir / "camera.json"));
  // depth.png is 16-bit, in units of depth_scale.
  const cv::Mat raw = ReadImage(dir / "depth.png", 1, CV_16U);
  EXPECT_EQ(raw.at<uint16_t>(0, 1), 5060);  // (500 + 0.1 * 60) mm / 0.1

  const RgbdFrame back = ReadFrameFolder(dir);
  EXPECT_EQ(back.camera.K, frame.camera.K);
  EXPECT_EQ(back.camera.depth_scale, 0.1);
  EXPECT_EQ(cv::norm(back.rgb, frame.rgb, cv::NORM_INF), 0.0);
  ASSERT_TRUE(back.HasDepth());
  EXPECT_LE(cv::norm(back.depth, frame.depth, cv::NORM_INF), 0.05 + 1e-3);  // half a unit
  EXPECT_EQ(back.depth.at<float>(0, 0), 0.0f);
  EXPECT_EQ(back.name, dir.string());

  // Without depth: written without depth.png and read with empty depth.
  frame.depth.release();
  WriteFrameFolder(dir, frame);
  EXPECT_FALSE(fs::exists(dir / "depth.png"));
  EXPECT_FALSE(ReadFrameFolder(dir).HasDepth());
}

TEST(ImageIoTest, WriteReadAndChecks) {
  const fs::path dir = TestDir("image_io");
  cv::Mat gray16(4, 5, CV_16U, cv::Scalar(65535));
  WriteImage(dir / "g.png", gray16);
  const cv::Mat back = ReadImage(dir / "g.png", 1, CV_16U);
  EXPECT_EQ(cv::norm(back, gray16, cv::NORM_INF), 0.0);
  EXPECT_INPUT_ERROR(ReadImage(dir / "g.png", 1, CV_8U), "g.png", "8-bit", "16-bit");
  EXPECT_INPUT_ERROR(ReadImage(dir / "g.png", 3, CV_16U), "g.png", "3 channel");
  // No temporary files are left behind.
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(WriteTextAtomicTest, ReplacesContentAndCreatesFolders) {
  const fs::path path = TestDir("atomic") / "sub" / "file.txt";
  WriteTextAtomic(path, "first");
  WriteTextAtomic(path, "second\n");
  EXPECT_EQ(ReadAll(path), "second\n");
  int files = 0;
  for (const auto& e : fs::directory_iterator(path.parent_path())) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

}  // namespace
}  // namespace cascade

// Bad input: every case throws InputError whose message names the file (and the field).
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "core/errors.h"
#include "io/io.h"
#include "test_util.h"

namespace cascade {
namespace {

using testing_io::TestDir;
using testing_io::WriteFile;

const char* kCameraJson =
    R"({"cam_K": [300, 0, 39.5, 0, 300, 29.5, 0, 0, 1], "depth_scale": 1.0, "width": 80, "height": 60})";

// A valid frame folder (80x60) to be broken by each test.
fs::path GoodFrameFolder(const std::string& name) {
  const fs::path dir = TestDir(name);
  WriteFile(dir / "camera.json", kCameraJson);
  cv::imwrite((dir / "rgb.png").string(), cv::Mat(60, 80, CV_8UC3, cv::Scalar(1, 2, 3)));
  cv::imwrite((dir / "depth.png").string(), cv::Mat(60, 80, CV_16U, cv::Scalar(900)));
  return dir;
}

TEST(BadInputTest, GoodFrameFolderReads) {  // the baseline the other tests break
  const RgbdFrame frame = ReadFrameFolder(GoodFrameFolder("good_frame"));
  EXPECT_EQ(frame.rgb.cols, 80);
  EXPECT_FLOAT_EQ(frame.depth.at<float>(3, 3), 900.0f);
}

TEST(BadInputTest, MissingFiles) {
  const fs::path dir = TestDir("missing");
  EXPECT_INPUT_ERROR(LoadMesh(dir / "nothing.ply"), "nothing.ply", "not found");
  EXPECT_INPUT_ERROR(ReadImage(dir / "nothing.png", 3, CV_8U), "nothing.png", "not found");
  EXPECT_INPUT_ERROR(ReadCameraJson(dir / "camera.json"), "camera.json", "not found");
  EXPECT_INPUT_ERROR(ReadModelsInfo(dir / "models_info.json"), "models_info.json", "not found");
  EXPECT_INPUT_ERROR(ReadResultsCsv(dir / "r.csv"), "r.csv", "not found");
  EXPECT_INPUT_ERROR(ReadDetectionsJson(dir / "d.json"), "d.json", "not found");
  EXPECT_INPUT_ERROR(ReadTargets(dir / "t.json"), "t.json", "not found");
  EXPECT_INPUT_ERROR(ReadFrameFolder(dir / "no_frame"), "no_frame", "not found");
  EXPECT_INPUT_ERROR(BopDataset(dir / "no_dataset"), "no_dataset", "not found");
  // A frame folder without rgb.png.
  const fs::path frame = GoodFrameFolder("missing_rgb");
  fs::remove(frame / "rgb.png");
  EXPECT_INPUT_ERROR(ReadFrameFolder(frame), "rgb.png", "not found");
  // models_info.json lists an object whose mesh is absent.
  const fs::path models = TestDir("missing_mesh");
  WriteFile(models / "models_info.json",
            R"({"3": {"diameter": 1, "min_x": 0, "min_y": 0, "min_z": 0, "size_x": 1,
                      "size_y": 1, "size_z": 1}})");
  EXPECT_INPUT_ERROR(LoadObjectModels(models), "obj_000003.ply", "not found");
}

TEST(BadInputTest, CorruptPng) {
  const fs::path dir = TestDir("corrupt_png");
  WriteFile(dir / "x.png", "\x89PNG\r\n\x1a\n this is not really a png at all");
  EXPECT_INPUT_ERROR(ReadImage(dir / "x.png", 3, CV_8U), "x.png", "cannot decode");
  const fs::path frame = GoodFrameFolder("corrupt_rgb");
  WriteFile(frame / "rgb.png", "garbage");
  EXPECT_INPUT_ERROR(ReadFrameFolder(frame), "rgb.png", "cannot decode");
}

// An 8-bit greyscale rgb.png (BOP's ITODD) is read as colour with three equal channels; a
// 16-bit greyscale one is still refused.
TEST(BadInputTest, GrayRgbImage) {
  const fs::path frame = GoodFrameFolder("gray_rgb");
  cv::Mat gray(60, 80, CV_8U);
  for (int v = 0; v < gray.rows; ++v)
    for (int u = 0; u < gray.cols; ++u) gray.at<uint8_t>(v, u) = static_cast<uint8_t>(u + v);
  cv::imwrite((frame / "rgb.png").string(), gray);
  const RgbdFrame f = ReadFrameFolder(frame);
  ASSERT_EQ(f.rgb.type(), CV_8UC3);
  std::vector<cv::Mat> channels;
  cv::split(f.rgb, channels);
  for (const cv::Mat& c : channels) EXPECT_EQ(cv::norm(c, gray, cv::NORM_INF), 0.0);
  cv::imwrite((frame / "rgb.png").string(), cv::Mat(60, 80, CV_16U, cv::Scalar(7)));
  EXPECT_INPUT_ERROR(ReadFrameFolder(frame), "rgb.png", "3 channel", "has 1");
}

TEST(BadInputTest, EightBitDepthImage) {
  const fs::path frame = GoodFrameFolder("depth_8bit");
  cv::imwrite((frame / "depth.png").string(), cv::Mat(60, 80, CV_8U, cv::Scalar(7)));
  EXPECT_INPUT_ERROR(ReadFrameFolder(frame), "depth.png", "16-bit", "8-bit");
}

TEST(BadInputTest, ImageSizeNotMatchingCamera) {
  const fs::path frame = GoodFrameFolder("size_rgb");
  cv::imwrite((frame / "rgb.png").string(), cv::Mat(48, 64, CV_8UC3));
  EXPECT_INPUT_ERROR(ReadFrameFolder(frame), "rgb.png", "64x48", "80x60");
  const fs::path frame2 = GoodFrameFolder("size_depth");
  cv::imwrite((frame2 / "depth.png").string(), cv::Mat(60, 81, CV_16U, cv::Scalar(1)));
  EXPECT_INPUT_ERROR(ReadFrameFolder(frame2), "depth.png", "81x60", "80x60");
}

TEST(BadInputTest, MalformedJson) {
  const fs::path dir = TestDir("malformed_json");
  WriteFile(dir / "camera.json", R"({"cam_K": [1, 0, 0, 0, 1, 0, 0, 0, 1], )");
  EXPECT_INPUT_ERROR(ReadCameraJson(dir / "camera.json"), "camera.json", "malformed JSON");
  WriteFile(dir / "models_info.json", "{'1': {}}");
  EXPECT_INPUT_ERROR(ReadModelsInfo(dir / "models_info.json"), "models_info.json",
                     "malformed JSON");
  WriteFile(dir / "d.json", "[1, 2");
  EXPECT_INPUT_ERROR(ReadDetectionsJson(dir / "d.json"), "d.json", "malformed JSON");
  // Inside a dataset: scene_gt.json.
  const fs::path scene = dir / "ds" / "test" / "000001";
  fs::create_directories(scene);
  WriteFile(scene / "scene_camera.json",
            R"({"0": {"cam_K": [300, 0, 39.5, 0, 300, 29.5, 0, 0, 1], "depth_scale": 1.0,
                      "width": 80, "height": 60}})");
  WriteFile(scene / "scene_gt.json", R"({"0": [{"obj_id": 1,]})");
  EXPECT_INPUT_ERROR(BopDataset(dir / "ds").ReadScene(1), "scene_gt.json", "malformed JSON");
}

TEST(BadInputTest, MissingOrIllTypedKey) {
  const fs::path dir = TestDir("missing_key");
  WriteFile(dir / "models_info.json",
            R"({"1": {"diameter": 10, "min_x": 0, "min_y": 0, "min_z": 0, "size_x": 1,
                      "size_y": 1, "size_z": 1},
                "5": {"min_x": 0, "min_y": 0, "min_z": 0, "size_x": 1, "size_y": 1,
                      "size_z": 1}})");
  EXPECT_INPUT_ERROR(ReadModelsInfo(dir / "models_info.json"),
                     "models_info.json: object 5: key 'diameter' missing");
  WriteFile(dir / "models_info.json",
            R"({"5": {"diameter": "big", "min_x": 0, "min_y": 0, "min_z": 0, "size_x": 1,
                      "size_y": 1, "size_z": 1}})");
  EXPECT_INPUT_ERROR(ReadModelsInfo(dir / "models_info.json"), "models_info.json", "object 5",
                     "'diameter'", "must be a number");
  WriteFile(dir / "models_info.json",
            R"({"5": {"diameter": 1, "min_x": 0, "min_y": 0, "min_z": 0, "size_x": 1,
                      "size_y": 1, "size_z": 1, "symmetries_discrete": [[1, 0, 0]]}})");
  EXPECT_INPUT_ERROR(ReadModelsInfo(dir / "models_info.json"), "models_info.json",
                     "symmetries_discrete", "16 values");
  WriteFile(dir / "camera.json", R"({"depth_scale": 1.0, "width": 80, "height": 60})");
  EXPECT_INPUT_ERROR(ReadCameraJson(dir / "camera.json"), "camera.json", "'cam_K' missing");
  WriteFile(dir / "camera.json", R"({"cam_K": [300, 0, 39.5, 0, 300, 29.5, 0, 0], "width": 80,
                                     "height": 60})");
  EXPECT_INPUT_ERROR(ReadCameraJson(dir / "camera.json"), "camera.json", "cam_K", "9 values");
  WriteFile(dir / "targets.json", R"([{"im_id": 3, "obj_id": 1, "scene_id": 2}])");
  EXPECT_INPUT_ERROR(ReadTargets(dir / "targets.json"), "targets.json", "target 0",
                     "'inst_count' missing");
  WriteFile(dir / "d.json", R"({"frame": "f", "time_ms": {}, "counts": {},
                                "detections": [{"obj_id": 1, "score": 0.5}]})");
  EXPECT_INPUT_ERROR(ReadDetectionsJson(dir / "d.json"), "d.json", "detection 0", "'bbox' missing");
  const std::string detection = R"("obj_id": 1, "score": 0.5, "bbox": [1, 2, 3, 4],
      "template_id": 0, "scale": 1, "R": [1, 0, 0, 0, 1, 0, 0, 0, 1], "t": [0, 0, 500])";
  WriteFile(dir / "d.json", R"({"frame": "f", "time_ms": {}, "counts": {}, "detections": [{)" +
                                detection + R"(, "score_parts": [0.5]}]})");
  EXPECT_INPUT_ERROR(ReadDetectionsJson(dir / "d.json"), "d.json", "detection 0", "score_parts");
  WriteFile(dir / "d.json", R"({"frame": "f", "time_ms": {}, "counts": {}, "detections": [{)" +
                                detection + R"(, "score_parts": {"depth": "high"}}]})");
  EXPECT_INPUT_ERROR(ReadDetectionsJson(dir / "d.json"), "d.json", "score_parts.depth");
  // scene_gt.json without a translation.
  const fs::path scene = dir / "ds" / "test" / "000001";
  fs::create_directories(scene);
  WriteFile(scene / "scene_camera.json",
            R"({"4": {"cam_K": [300, 0, 39.5, 0, 300, 29.5, 0, 0, 1], "depth_scale": 1.0,
                      "width": 80, "height": 60}})");
  WriteFile(scene / "scene_gt.json",
            R"({"4": [{"obj_id": 1, "cam_R_m2c": [1, 0, 0, 0, 1, 0, 0, 0, 1]}]})");
  EXPECT_INPUT_ERROR(BopDataset(dir / "ds").ReadScene(1), "scene_gt.json", "image 4",
                     "'cam_t_m2c' missing");
}

TEST(BadInputTest, InvalidIntrinsicMatrix) {
  const fs::path dir = TestDir("bad_k");
  WriteFile(dir / "camera.json",
            R"({"cam_K": [-300, 0, 39.5, 0, 300, 29.5, 0, 0, 1], "width": 80, "height": 60})");
  EXPECT_INPUT_ERROR(ReadCameraJson(dir / "camera.json"), "camera.json", "cam_K", "positive focal");
  WriteFile(dir / "camera.json",
            R"({"cam_K": [300, 0, 39.5, 0, 300, 29.5, 0, 1, 1], "width": 80, "height": 60})");
  EXPECT_INPUT_ERROR(ReadCameraJson(dir / "camera.json"), "camera.json", "cam_K", "0 0 1");
  WriteFile(dir / "camera.json",
            R"({"cam_K": [300, 0, 39.5, 0, 300, 29.5, 0, 0, 1], "depth_scale": 0})");
  EXPECT_INPUT_ERROR(ReadCameraJson(dir / "camera.json"), "camera.json", "depth_scale");
  // The same check inside a BOP scene names the image.
  const fs::path scene = dir / "ds" / "test" / "000003";
  fs::create_directories(scene);
  WriteFile(scene / "scene_camera.json",
            R"({"9": {"cam_K": [300, 0, 39.5, 0, -300, 29.5, 0, 0, 1], "depth_scale": 1.0,
                      "width": 80, "height": 60}})");
  EXPECT_INPUT_ERROR(BopDataset(dir / "ds").ReadScene(3), "scene_camera.json", "image 9", "cam_K");
}

TEST(BadInputTest, EmptyMesh) {
  const fs::path dir = TestDir("empty_mesh");
  WriteFile(dir / "empty.ply",
            "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
            "property float z\nelement face 0\nproperty list uchar int vertex_indices\n"
            "end_header\n");
  EXPECT_INPUT_ERROR(LoadMesh(dir / "empty.ply"), "empty.ply", "no vertices");
  WriteFile(dir / "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  EXPECT_INPUT_ERROR(LoadMesh(dir / "points.obj"), "points.obj", "no triangles");
  WriteFile(dir / "empty.stl", "solid nothing\nendsolid nothing\n");
  EXPECT_INPUT_ERROR(LoadMesh(dir / "empty.stl"), "empty.stl");
}

TEST(BadInputTest, UnreadableMesh) {
  const fs::path dir = TestDir("unreadable_mesh");
  const char ply_garbage[] = "\x01\x02\x03 not a mesh \xff\xfe";
  WriteFile(dir / "garbage.ply", std::string(ply_garbage, sizeof(ply_garbage) - 1));
  EXPECT_INPUT_ERROR(LoadMesh(dir / "garbage.ply"), "garbage.ply", "not a PLY");
  const char stl_garbage[] = "\x01\x02 not a mesh";
  WriteFile(dir / "garbage.stl", std::string(stl_garbage, sizeof(stl_garbage) - 1));
  EXPECT_INPUT_ERROR(LoadMesh(dir / "garbage.stl"), "garbage.stl", "not an STL file");
  // A binary STL whose facet count promises more than the file holds.
  std::string stl(80, '\0');
  stl += std::string("\x05\0\0\0", 4) + std::string(50, '\0');
  WriteFile(dir / "truncated.stl", stl);
  EXPECT_INPUT_ERROR(LoadMesh(dir / "truncated.stl"), "truncated.stl", "declares 5 facets");
  // A binary PLY cut short (assimp itself would read past the end).
  WriteFile(dir / "truncated.ply",
            "ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\n"
            "property float y\nproperty float z\nelement face 50\n"
            "property list uchar int vertex_indices\nend_header\n\x01\x02\x03");
  EXPECT_INPUT_ERROR(LoadMesh(dir / "truncated.ply"), "truncated.ply", "truncated");
  WriteFile(dir / "truncated_ascii.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n");
  EXPECT_INPUT_ERROR(LoadMesh(dir / "truncated_ascii.ply"), "truncated_ascii.ply", "truncated",
                     "face");
  WriteFile(dir / "bad.obj", "v 0 0 0\nv 1 0 zero\nf 1 2 3\n");
  EXPECT_INPUT_ERROR(LoadMesh(dir / "bad.obj"), "bad.obj", "line 2", "zero");
  WriteFile(dir / "bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
  EXPECT_INPUT_ERROR(LoadMesh(dir / "bad_index.obj"), "bad_index.obj", "line 4", "'4'");
  // A face index beyond the vertices of a PLY.
  WriteFile(dir / "bad_index.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
  EXPECT_INPUT_ERROR(LoadMesh(dir / "bad_index.ply"), "bad_index.ply", "vertex index 7");
}

TEST(BadInputTest, MalformedResultsCsv) {
  const fs::path dir = TestDir("bad_csv");
  WriteFile(dir / "no_header.csv", "2,8,1,0.5,1 0 0 0 1 0 0 0 1,0 0 100,-1\n");
  EXPECT_INPUT_ERROR(ReadResultsCsv(dir / "no_header.csv"), "no_header.csv", "header");
  WriteFile(dir / "bad_r.csv",
            "scene_id,im_id,obj_id,score,R,t,time\n2,8,1,0.5,1 0 0 0 1 0 0 0,0 0 100,-1\n");
  EXPECT_INPUT_ERROR(ReadResultsCsv(dir / "bad_r.csv"), "bad_r.csv", "line 2", "'R'", "9");
  WriteFile(dir / "bad_score.csv",
            "scene_id,im_id,obj_id,score,R,t,time\n2,8,1,high,1 0 0 0 1 0 0 0 1,0 0 100,-1\n");
  EXPECT_INPUT_ERROR(ReadResultsCsv(dir / "bad_score.csv"), "bad_score.csv", "'score'", "high");
}

}  // namespace
}  // namespace cascade

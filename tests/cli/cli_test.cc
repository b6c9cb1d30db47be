// The `cascade` binary as a user meets it: help, exit codes, one-line errors on bad input.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "support/run_cascade.h"

namespace {

namespace fs = std::filesystem;

using cascade::test::RunCascade;
using Result = cascade::test::CommandResult;

fs::path TempDir(const std::string& name) { return cascade::test::FreshDir("cli", name); }

void WriteFile(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

fs::path GoodFrame(const std::string& name) {
  const fs::path dir = TempDir(name);
  cv::imwrite((dir / "rgb.png").string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(10, 20, 30)));
  cv::imwrite((dir / "depth.png").string(), cv::Mat(48, 64, CV_16U, cv::Scalar(700)));
  WriteFile(dir / "camera.json",
            R"({"cam_K": [50, 0, 32, 0, 50, 24, 0, 0, 1], "depth_scale": 1.0})");
  return dir;
}

TEST(Cli, HelpListsSubcommands) {
  const Result r = RunCascade("--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("info"), std::string::npos) << r.output;
}

TEST(Cli, UnknownSubcommandIsUsageError) {
  const Result r = RunCascade("no-such-command");
  EXPECT_EQ(r.code, 2) << r.output;
}

TEST(Cli, GoodFrameIsAccepted) {
  const fs::path dir = GoodFrame("good");
  const Result r = RunCascade("info --rgbd " + dir.string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("64x48"), std::string::npos) << r.output;
}

TEST(Cli, MissingFrameFolderNamesIt) {
  const Result r = RunCascade("info --rgbd /nonexistent/frame_dir");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("nonexistent/frame_dir"), std::string::npos) << r.output;
}

TEST(Cli, InvalidIntrinsicsNameTheField) {
  const fs::path dir = GoodFrame("bad_k");
  WriteFile(dir / "camera.json",
            R"({"cam_K": [-50, 0, 32, 0, 50, 24, 0, 0, 1], "depth_scale": 1.0})");
  const Result r = RunCascade("info --rgbd " + dir.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("camera.json"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("cam_K"), std::string::npos) << r.output;
}

TEST(Cli, WrongDepthBitDepthNamesTheFile) {
  const fs::path dir = GoodFrame("bad_depth");
  cv::imwrite((dir / "depth.png").string(), cv::Mat(48, 64, CV_8U, cv::Scalar(7)));
  const Result r = RunCascade("info --rgbd " + dir.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("depth.png"), std::string::npos) << r.output;
}

TEST(Cli, SizeMismatchIsReported) {
  const fs::path dir = GoodFrame("bad_size");
  cv::imwrite((dir / "depth.png").string(), cv::Mat(24, 32, CV_16U, cv::Scalar(700)));
  const Result r = RunCascade("info --rgbd " + dir.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("32x24"), std::string::npos) << r.output;
}

// Every candidate generator needs depth: a frame folder without depth.png is an error of the
// frame (exit 2, naming the file), reported before the template DB is read.
TEST(Cli, DetectWithoutDepthNamesTheMissingFile) {
  const fs::path dir = GoodFrame("no_depth");
  fs::remove(dir / "depth.png");
  const Result r =
      RunCascade("detect --rgbd " + dir.string() + " --templates " + (dir / "absent.tdb").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("depth.png: missing"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("absent.tdb"), std::string::npos) << r.output;
}

// The limits of a sensor camera: depth_scale in [1e-4, 100] mm per unit, the principal point
// inside the image.
TEST(Cli, CameraLimitsNameTheField) {
  const fs::path dir = GoodFrame("camera_limits");
  WriteFile(dir / "camera.json",
            R"({"cam_K": [50, 0, 32, 0, 50, 24, 0, 0, 1], "depth_scale": 1e30})");
  Result r = RunCascade("info --rgbd " + dir.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("depth_scale must be in"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("camera.json"), std::string::npos) << r.output;
  WriteFile(dir / "camera.json",
            R"({"cam_K": [50, 0, 3200, 0, 50, 24, 0, 0, 1], "depth_scale": 1.0})");
  r = RunCascade("info --rgbd " + dir.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("principal point"), std::string::npos) << r.output;
}

TEST(Cli, MalformedJsonNamesTheFile) {
  const fs::path dir = GoodFrame("bad_json");
  WriteFile(dir / "camera.json", R"({"cam_K": [50, 0, 32,)");
  const Result r = RunCascade("info --rgbd " + dir.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("camera.json"), std::string::npos) << r.output;
}

}  // namespace

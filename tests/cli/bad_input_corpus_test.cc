// The bad-input corpus: `cascade detect`, `train`, `eval`, `synth` and `info` as a user runs
// them on broken input. Every case exits with 2, names the file and the field (or the limit)
// in its message, and leaves no file, whole or half-written, under the output's name and no
// temporary file beside it; for `eval`, the rows of the images already done stay intact.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "support/run_cascade.h"

namespace {

namespace fs = std::filesystem;

using cascade::test::CommandResult;
using cascade::test::RunCascade;

const std::string kBinary = CASCADE_BINARY;

fs::path Dir(const std::string& name) { return cascade::test::FreshDir("bad_input_corpus", name); }

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs `command` through the shell (for resource limits), stdout and stderr together.
CommandResult RunShell(const std::string& command) {
  CommandResult r;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return r;
  char buffer[4096];
  size_t n;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) r.output.append(buffer, n);
  const int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// `cascade ARGS` with writes limited to `blocks` x 512 bytes per file (a full disk: writes past
// the limit fail with EFBIG instead of killing the process).
CommandResult RunWithFileLimit(const std::string& args, int blocks) {
  return RunShell("sh -c 'ulimit -f " + std::to_string(blocks) + " && trap \"\" XFSZ && exec " +
                  kBinary + " " + args + "'");
}

// Files under `dir` whose name holds ".tmp." (the atomic writers' temporaries).
std::vector<std::string> Temporaries(const fs::path& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  if (!fs::exists(dir, ec)) return found;
  for (const auto& e : fs::recursive_directory_iterator(dir, ec))
    if (e.path().filename().string().find(".tmp.") != std::string::npos)
      found.push_back(e.path().string());
  return found;
}

// Exit 2, every part in the message, `absent` not written and no temporary beside it.
void ExpectRefused(const CommandResult& r, std::initializer_list<std::string> parts,
                   const fs::path& absent = {}) {
  EXPECT_EQ(r.code, 2) << r.output;
  for (const std::string& part : parts)
    EXPECT_NE(r.output.find(part), std::string::npos) << "'" << part << "' not in: " << r.output;
  EXPECT_EQ(r.output.find("internal error"), std::string::npos) << r.output;
  if (!absent.empty()) {
    std::error_code ec;
    EXPECT_FALSE(fs::exists(absent, ec)) << absent << " was written";
    EXPECT_TRUE(Temporaries(absent.parent_path()).empty())
        << "temporary left: " << Temporaries(absent.parent_path()).front();
  }
}

cv::Mat Rgb(int rows = 48, int cols = 64) {
  return cv::Mat(rows, cols, CV_8UC3, cv::Scalar(10, 20, 30));
}
cv::Mat Depth(int rows = 48, int cols = 64, int value = 700) {
  return cv::Mat(rows, cols, CV_16U, cv::Scalar(value));
}
const char kCamera[] = R"({"cam_K": [50, 0, 32, 0, 50, 24, 0, 0, 1], "depth_scale": 1.0})";

fs::path Frame(const std::string& name) {
  const fs::path dir = Dir(name);
  cv::imwrite((dir / "rgb.png").string(), Rgb());
  cv::imwrite((dir / "depth.png").string(), Depth());
  WriteFile(dir / "camera.json", kCamera);
  return dir;
}

// A tiny dataset of the embedded parts (3 frames) and a coarse DB of object 1, made once with
// the CLI itself.
class BadInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // CTest runs every case in a process of its own, in parallel: one fixture per process.
    root_ = new fs::path(Dir("fixture_" + std::to_string(::getpid())));
    const CommandResult synth =
        RunCascade("synth --scenes 1 --frames 3 --seed 4 --quiet --out " + Dataset().string());
    ASSERT_EQ(synth.code, 0) << synth.output;
    // The DB holds one object that the dataset's targets hold.
    const auto targets = nlohmann::json::parse(ReadFile(Dataset() / "test_targets_bop19.json"));
    ASSERT_FALSE(targets.empty());
    object_ = targets[0]["obj_id"].get<int>();
    const CommandResult train =
        RunCascade("train --models " + Models().string() + " --objects " + std::to_string(object_) +
                   " --views hemisphere --step-deg 30 --quiet --out " + Db().string());
    ASSERT_EQ(train.code, 0) << train.output;
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*root_, ec);
    delete root_;
    root_ = nullptr;
  }
  static fs::path Dataset() { return *root_ / "dataset"; }
  static fs::path Models() { return Dataset() / "models"; }
  static fs::path Db() { return *root_ / "templates.tdb"; }

  // A copy of the models folder to break.
  static fs::path CopyModels(const std::string& name) {
    const fs::path dir = Dir(name) / "models";
    fs::create_directories(dir);
    fs::copy(Models(), dir, fs::copy_options::recursive);
    return dir;
  }
  // A copy of the dataset to break.
  static fs::path CopyDataset(const std::string& name) {
    const fs::path dir = Dir(name) / "dataset";
    fs::create_directories(dir);
    fs::copy(Dataset(), dir, fs::copy_options::recursive);
    return dir;
  }
  static std::string Detect(const fs::path& frame, const std::string& more = "") {
    return "detect --rgbd " + frame.string() + " --templates " + Db().string() + " --quiet " + more;
  }
  static std::string Eval(const fs::path& dataset, const fs::path& out,
                          const std::string& more = "") {
    return "eval --dataset " + dataset.string() + " --templates " + Db().string() + " --out " +
           out.string() + " --no-vsd --quiet " + more;
  }

  static inline fs::path* root_ = nullptr;
  static inline int object_ = 0;  // the DB's object
};

// ---------------------------------------------------------------------------------------
// detect: the frame folder

TEST_F(BadInput, NanInCameraJson) {
  const fs::path f = Frame("nan_camera");
  WriteFile(f / "camera.json", R"({"cam_K": [NaN, 0, 32, 0, 50, 24, 0, 0, 1]})");
  ExpectRefused(RunCascade(Detect(f, "--out " + (f / "d.json").string())),
                {"camera.json", "malformed JSON"}, f / "d.json");
}

TEST_F(BadInput, InfinityInCameraJson) {
  const fs::path f = Frame("inf_camera");
  WriteFile(f / "camera.json", R"({"cam_K": [1e999, 0, 32, 0, 50, 24, 0, 0, 1]})");
  ExpectRefused(RunCascade(Detect(f)), {"camera.json", "1e999"});
}

TEST_F(BadInput, DepthScaleOfTheWrongType) {
  const fs::path f = Frame("scale_type");
  WriteFile(f / "camera.json", R"({"cam_K": [50, 0, 32, 0, 50, 24, 0, 0, 1], "depth_scale": "1"})");
  ExpectRefused(RunCascade(Detect(f)), {"camera.json", "depth_scale", "number"});
}

TEST_F(BadInput, DepthScaleBelowTheLimit) {
  const fs::path f = Frame("scale_small");
  WriteFile(f / "camera.json",
            R"({"cam_K": [50, 0, 32, 0, 50, 24, 0, 0, 1], "depth_scale": 1e-9})");
  ExpectRefused(RunCascade(Detect(f)), {"camera.json", "depth_scale must be in"});
}

TEST_F(BadInput, CameraMatrixOfEightValues) {
  const fs::path f = Frame("k8");
  WriteFile(f / "camera.json", R"({"cam_K": [50, 0, 32, 0, 50, 24, 0, 0]})");
  ExpectRefused(RunCascade(Detect(f)), {"camera.json", "cam_K", "9 values"});
}

TEST_F(BadInput, ZeroFocalLength) {
  const fs::path f = Frame("fx0");
  WriteFile(f / "camera.json", R"({"cam_K": [0, 0, 32, 0, 50, 24, 0, 0, 1]})");
  ExpectRefused(RunCascade(Detect(f)), {"camera.json", "cam_K"});
}

TEST_F(BadInput, CameraJsonNotAnObject) {
  const fs::path f = Frame("camera_array");
  WriteFile(f / "camera.json", "[50, 0, 32]");
  ExpectRefused(RunCascade(Detect(f)), {"camera.json", "object"});
}

TEST_F(BadInput, CameraJsonEmpty) {
  const fs::path f = Frame("camera_empty");
  WriteFile(f / "camera.json", "");
  ExpectRefused(RunCascade(Detect(f)), {"camera.json"});
}

TEST_F(BadInput, CameraJsonMissing) {
  const fs::path f = Frame("camera_missing");
  fs::remove(f / "camera.json");
  ExpectRefused(RunCascade(Detect(f)), {"camera.json", "missing"});
}

TEST_F(BadInput, CameraSizeDisagreesWithTheImages) {
  const fs::path f = Frame("camera_size");
  WriteFile(f / "camera.json",
            R"({"cam_K": [50, 0, 32, 0, 50, 24, 0, 0, 1], "width": 640, "height": 480})");
  ExpectRefused(RunCascade(Detect(f)), {"64x48", "640x480"});
}

TEST_F(BadInput, ImageOverTheSizeLimit) {
  const fs::path f = Frame("too_wide");
  cv::imwrite((f / "rgb.png").string(), Rgb(8, 4200));
  cv::imwrite((f / "depth.png").string(), Depth(8, 4200));
  WriteFile(f / "camera.json", R"({"cam_K": [50, 0, 2100, 0, 50, 4, 0, 0, 1]})");
  ExpectRefused(RunCascade(Detect(f)), {"4200", "4096"});
}

TEST_F(BadInput, PrincipalPointOutsideTheImage) {
  const fs::path f = Frame("principal_point");
  WriteFile(f / "camera.json", R"({"cam_K": [50, 0, -5, 0, 50, 24, 0, 0, 1]})");
  ExpectRefused(RunCascade(Detect(f)), {"camera.json", "principal point"});
}

TEST_F(BadInput, TruncatedRgbPng) {
  const fs::path f = Frame("truncated_png");
  const std::string png = ReadFile(f / "rgb.png");
  WriteFile(f / "rgb.png", png.substr(0, png.size() / 2));
  ExpectRefused(RunCascade(Detect(f)), {"rgb.png"});
}

TEST_F(BadInput, RgbPngIsAFolder) {
  const fs::path f = Frame("rgb_folder");
  fs::remove(f / "rgb.png");
  fs::create_directory(f / "rgb.png");
  ExpectRefused(RunCascade(Detect(f)), {"rgb.png", "not a regular file"});
}

TEST_F(BadInput, SixteenBitColour) {
  const fs::path f = Frame("rgb16");
  cv::imwrite((f / "rgb.png").string(), cv::Mat(48, 64, CV_16UC3, cv::Scalar(1000, 2000, 3000)));
  ExpectRefused(RunCascade(Detect(f)), {"rgb.png", "8-bit"});
}

TEST_F(BadInput, ColourDepthImage) {
  const fs::path f = Frame("depth3");
  cv::imwrite((f / "depth.png").string(), Rgb());
  ExpectRefused(RunCascade(Detect(f)), {"depth.png", "channel"});
}

TEST_F(BadInput, DepthLinkedToADevice) {
  const fs::path f = Frame("depth_device");
  fs::remove(f / "depth.png");
  fs::create_symlink("/dev/zero", f / "depth.png");
  ExpectRefused(RunCascade(Detect(f)), {"depth.png", "not a regular file"});
}

// Float depth with NaN and Inf (a TIFF under the PNG's name): only 16-bit depth is read.
TEST_F(BadInput, FloatDepthWithNanAndInf) {
  const fs::path f = Frame("float_depth");
  cv::Mat depth(48, 64, CV_32F, cv::Scalar(700));
  depth.at<float>(3, 3) = std::numeric_limits<float>::quiet_NaN();
  depth.at<float>(4, 4) = std::numeric_limits<float>::infinity();
  ASSERT_TRUE(cv::imwrite((f / "depth.tiff").string(), depth));
  fs::rename(f / "depth.tiff", f / "depth.png");
  ExpectRefused(RunCascade(Detect(f)), {"depth.png", "16-bit"});
}

// Depth that is saturated everywhere (65535, the sensors' "no return") holds no measurement: a
// warning, and a run that detects nothing, rather than objects at 65 m.
TEST_F(BadInput, SaturatedDepthWarns) {
  const fs::path f = Frame("saturated_depth");
  cv::imwrite((f / "depth.png").string(), Depth(48, 64, 65535));
  const CommandResult r = RunCascade(Detect(f, "--out " + (f / "d.json").string()));
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("depth.png: no valid depth pixel"), std::string::npos) << r.output;
  EXPECT_NE(ReadFile(f / "d.json").find("\"detections\": []"), std::string::npos);
}

TEST_F(BadInput, UnreadableRgb) {
  if (::geteuid() == 0) GTEST_SKIP() << "running as root: file permissions do not apply";
  const fs::path f = Frame("unreadable");
  ::chmod((f / "rgb.png").c_str(), 0);
  ExpectRefused(RunCascade(Detect(f)), {"rgb.png"});
}

// ---------------------------------------------------------------------------------------
// detect: the template DB, the config and the outputs

TEST_F(BadInput, TruncatedDb) {
  const fs::path f = Frame("truncated_db");
  WriteFile(f / "t.tdb", ReadFile(Db()).substr(0, 1000));
  ExpectRefused(RunCascade("detect --rgbd " + f.string() + " --templates " +
                           (f / "t.tdb").string() + " --out " + (f / "d.json").string()),
                {"t.tdb", "template DB"}, f / "d.json");
}

TEST_F(BadInput, DbOfAnotherVersion) {
  const fs::path f = Frame("db_version");
  std::string db = ReadFile(Db());
  db[8] = static_cast<char>(db[8] + 1);  // the format version after the 8-byte magic
  WriteFile(f / "v.tdb", db);
  ExpectRefused(
      RunCascade("detect --rgbd " + f.string() + " --templates " + (f / "v.tdb").string()),
      {"v.tdb", "version"});
}

TEST_F(BadInput, DbWithAFlippedByte) {
  const fs::path f = Frame("db_checksum");
  std::string db = ReadFile(Db());
  db[db.size() / 2] ^= 0x40;
  WriteFile(f / "c.tdb", db);
  ExpectRefused(
      RunCascade("detect --rgbd " + f.string() + " --templates " + (f / "c.tdb").string()),
      {"c.tdb", "checksum"});
}

TEST_F(BadInput, NotADb) {
  const fs::path f = Frame("not_db");
  WriteFile(f / "x.tdb", std::string(5000, 'x'));
  ExpectRefused(
      RunCascade("detect --rgbd " + f.string() + " --templates " + (f / "x.tdb").string()),
      {"x.tdb", "not a template DB"});
}

TEST_F(BadInput, DbLinkedToADevice) {
  const fs::path f = Frame("db_device");
  fs::create_symlink("/dev/zero", f / "z.tdb");
  ExpectRefused(
      RunCascade("detect --rgbd " + f.string() + " --templates " + (f / "z.tdb").string()),
      {"z.tdb", "not a regular file"});
}

TEST_F(BadInput, ObjectsNotInTheDb) {
  const fs::path f = Frame("objects_not_in_db");
  ExpectRefused(RunCascade(Detect(f, "--objects 7 --out " + (f / "d.json").string())),
                {"7", "templates.tdb"}, f / "d.json");
}

TEST_F(BadInput, ConfigWithAnUnknownKey) {
  const fs::path f = Frame("config_key");
  WriteFile(f / "c.yaml", "pso:\n  particles: 16\n  partciles: 8\n");
  ExpectRefused(RunCascade(Detect(f, "--config " + (f / "c.yaml").string())),
                {"c.yaml", "pso.partciles"});
}

TEST_F(BadInput, ConfigValueOfTheWrongType) {
  const fs::path f = Frame("config_type");
  WriteFile(f / "c.yaml", "pso:\n  particles: many\n");
  ExpectRefused(RunCascade(Detect(f, "--config " + (f / "c.yaml").string())),
                {"c.yaml", "pso.particles"});
}

TEST_F(BadInput, ConfigValueNotANumber) {
  const fs::path f = Frame("config_nan");
  WriteFile(f / "c.yaml", "pso:\n  inertia: .nan\n");
  ExpectRefused(RunCascade(Detect(f, "--config " + (f / "c.yaml").string())),
                {"c.yaml", "pso.inertia"});
}

TEST_F(BadInput, MalformedConfig) {
  const fs::path f = Frame("config_yaml");
  WriteFile(f / "c.yaml", "pso: [1, 2\n");
  ExpectRefused(RunCascade(Detect(f, "--config " + (f / "c.yaml").string())), {"c.yaml", "YAML"});
}

TEST_F(BadInput, OutputUnderAFile) {
  const fs::path f = Frame("out_under_file");
  ExpectRefused(RunCascade(Detect(f, "--out " + (f / "rgb.png" / "d.json").string())), {"d.json"});
  EXPECT_TRUE(fs::is_regular_file(f / "rgb.png"));
}

TEST_F(BadInput, OverlayUnderAFile) {
  const fs::path f = Frame("overlay_under_file");
  ExpectRefused(RunCascade(Detect(f, "--overlay " + (f / "camera.json" / "o.png").string())),
                {"o.png"});
}

TEST_F(BadInput, ReadOnlyOutputFolder) {
  if (::geteuid() == 0) GTEST_SKIP() << "running as root: folder permissions do not apply";
  const fs::path f = Frame("read_only");
  fs::create_directory(f / "ro");
  ::chmod((f / "ro").c_str(), 0555);
  ExpectRefused(RunCascade(Detect(f, "--out " + (f / "ro" / "d.json").string())), {"d.json"},
                f / "ro" / "d.json");
}

TEST_F(BadInput, DetectionsOnAFullDisk) {
  const fs::path f = Frame("full_disk_detect");
  WriteFile(f / "d.json", "earlier result\n");  // an earlier file of that name stays whole
  ExpectRefused(RunWithFileLimit(Detect(f, "--out " + (f / "d.json").string()), 0), {"d.json"});
  EXPECT_EQ(ReadFile(f / "d.json"), "earlier result\n");
  EXPECT_TRUE(Temporaries(f).empty());
}

// ---------------------------------------------------------------------------------------
// train: the models folder and the DB written

TEST_F(BadInput, TrainWithoutModelsFolder) {
  const fs::path d = Dir("train_no_models");
  ExpectRefused(
      RunCascade("train --models " + (d / "none").string() + " --out " + (d / "t.tdb").string()),
      {"none"}, d / "t.tdb");
}

TEST_F(BadInput, ModelsInfoDiameterDisagreesWithThePly) {
  const fs::path m = CopyModels("diameter_disagrees");
  std::string info = ReadFile(m / "models_info.json");
  const size_t at = info.find("\"diameter\": ");
  ASSERT_NE(at, std::string::npos);
  info = info.substr(0, at + 12) + "3" + info.substr(at + 12);  // 44.5 -> 344.5 mm
  WriteFile(m / "models_info.json", info);
  const fs::path out = m.parent_path() / "t.tdb";
  ExpectRefused(RunCascade("train --models " + m.string() + " --objects 1 --out " + out.string()),
                {"diameter", "obj_000001.ply"}, out);
}

TEST_F(BadInput, ModelsInfoListsAMissingPly) {
  const fs::path m = CopyModels("missing_ply");
  fs::remove(m / "obj_000002.ply");
  const fs::path out = m.parent_path() / "t.tdb";
  ExpectRefused(RunCascade("train --models " + m.string() + " --out " + out.string()),
                {"obj_000002.ply"}, out);
}

TEST_F(BadInput, TruncatedPly) {
  const fs::path m = CopyModels("truncated_ply");
  const std::string ply = ReadFile(m / "obj_000001.ply");
  WriteFile(m / "obj_000001.ply", ply.substr(0, ply.size() - 100));
  const fs::path out = m.parent_path() / "t.tdb";
  ExpectRefused(RunCascade("train --models " + m.string() + " --objects 1 --out " + out.string()),
                {"obj_000001.ply", "truncated"}, out);
}

TEST_F(BadInput, PlyLinkedToADevice) {
  const fs::path m = CopyModels("ply_device");
  fs::remove(m / "obj_000001.ply");
  fs::create_symlink("/dev/zero", m / "obj_000001.ply");
  const fs::path out = m.parent_path() / "t.tdb";
  ExpectRefused(RunCascade("train --models " + m.string() + " --objects 1 --out " + out.string()),
                {"obj_000001.ply", "not a regular file"}, out);
}

TEST_F(BadInput, PlyWithNanVertex) {
  const fs::path m = CopyModels("ply_nan");
  WriteFile(m / "obj_000001.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\nnan 0 0\n0 10 0\n3 0 1 2\n");
  const fs::path out = m.parent_path() / "t.tdb";
  ExpectRefused(RunCascade("train --models " + m.string() + " --objects 1 --out " + out.string()),
                {"obj_000001.ply", "not finite"}, out);
}

TEST_F(BadInput, ModelsInfoWithInfinity) {
  const fs::path m = CopyModels("info_inf");
  std::string info = ReadFile(m / "models_info.json");
  const size_t at = info.find("\"min_x\": ");
  ASSERT_NE(at, std::string::npos);
  info.replace(at, 9, "\"min_x\": 1e999, \"was_min_x\": ");
  WriteFile(m / "models_info.json", info);
  const fs::path out = m.parent_path() / "t.tdb";
  ExpectRefused(RunCascade("train --models " + m.string() + " --out " + out.string()),
                {"models_info.json", "1e999"}, out);
}

TEST_F(BadInput, ModelsInfoWithNegativeDiameter) {
  const fs::path m = CopyModels("info_negative");
  std::string info = ReadFile(m / "models_info.json");
  const size_t at = info.find("\"diameter\": ");
  info = info.substr(0, at + 12) + "-" + info.substr(at + 12);
  WriteFile(m / "models_info.json", info);
  const fs::path out = m.parent_path() / "t.tdb";
  ExpectRefused(RunCascade("train --models " + m.string() + " --out " + out.string()),
                {"models_info.json", "diameter"}, out);
}

TEST_F(BadInput, TrainZeroStep) {
  const fs::path d = Dir("train_step");
  ExpectRefused(RunCascade("train --models " + Models().string() + " --step-deg 0 --out " +
                           (d / "t.tdb").string()),
                {"--step-deg"}, d / "t.tdb");
}

TEST_F(BadInput, TrainObjectsNotInTheModels) {
  const fs::path d = Dir("train_objects");
  ExpectRefused(RunCascade("train --models " + Models().string() + " --objects 99 --out " +
                           (d / "t.tdb").string()),
                {"99", "models_info.json"}, d / "t.tdb");
}

TEST_F(BadInput, TrainOverTheTemplateLimit) {
  const fs::path d = Dir("train_template_limit");
  // The whole sphere at 1 deg: millions of templates, refused before anything is rendered.
  ExpectRefused(RunCascade("train --models " + Models().string() + " --step-deg 1 --out " +
                           (d / "t.tdb").string()),
                {"exceed the limit of 1000000", "--step-deg"}, d / "t.tdb");
}

TEST_F(BadInput, PlyOverTheMeshLimit) {
  const fs::path m = CopyModels("ply_limit");
  WriteFile(m / "obj_000001.ply",
            "ply\nformat binary_little_endian 1.0\nelement vertex 60000000\nproperty float x\n"
            "property float y\nproperty float z\nelement face 1\n"
            "property list uchar int vertex_indices\nend_header\n");
  const fs::path out = m.parent_path() / "t.tdb";
  ExpectRefused(RunCascade("train --models " + m.string() + " --objects 1 --out " + out.string()),
                {"obj_000001.ply", "60000000 vertices", "exceeds the limits"}, out);
}

TEST_F(BadInput, TrainCameraWithBadMatrix) {
  const fs::path d = Dir("train_camera");
  WriteFile(d / "camera.json", R"({"cam_K": [500, 0, 320, 0, -500, 240, 0, 0, 1]})");
  ExpectRefused(RunCascade("train --models " + Models().string() + " --camera " +
                           (d / "camera.json").string() + " --out " + (d / "t.tdb").string()),
                {"camera.json", "cam_K"}, d / "t.tdb");
}

TEST_F(BadInput, TrainOutputUnderAFile) {
  const fs::path d = Dir("train_out_file");
  WriteFile(d / "file", "x");
  ExpectRefused(RunCascade("train --models " + Models().string() + " --objects 1 --out " +
                           (d / "file" / "t.tdb").string()),
                {"t.tdb"});
}

TEST_F(BadInput, TrainOnAFullDisk) {
  const fs::path d = Dir("train_full_disk");
  const fs::path out = d / "t.tdb";
  ExpectRefused(
      RunWithFileLimit("train --models " + Models().string() +
                           " --objects 1 --views hemisphere --step-deg 30 --quiet --out " +
                           out.string(),
                       64),
      {"t.tdb"}, out);
}

// ---------------------------------------------------------------------------------------
// eval: the dataset and the outputs

TEST_F(BadInput, EvalWithoutDataset) {
  const fs::path d = Dir("eval_no_dataset");
  ExpectRefused(RunCascade(Eval(d / "none", d / "out")), {"none"});
}

TEST_F(BadInput, EvalMalformedSceneGt) {
  const fs::path ds = CopyDataset("eval_scene_gt");
  WriteFile(ds / "test" / "000001" / "scene_gt.json", R"({"0": [{"obj_id": 1, "cam_R_m2c": [1,)");
  ExpectRefused(RunCascade(Eval(ds, ds.parent_path() / "out")), {"scene_gt.json"});
}

TEST_F(BadInput, EvalNanInSceneCamera) {
  const fs::path ds = CopyDataset("eval_scene_camera");
  std::string cameras = ReadFile(ds / "test" / "000001" / "scene_camera.json");
  const size_t at = cameras.find("\"cam_K\": [");
  ASSERT_NE(at, std::string::npos);
  cameras = cameras.substr(0, at + 10) + "1e999, " + cameras.substr(at + 10);
  WriteFile(ds / "test" / "000001" / "scene_camera.json", cameras);
  ExpectRefused(RunCascade(Eval(ds, ds.parent_path() / "out")), {"scene_camera.json", "1e999"});
}

TEST_F(BadInput, EvalMalformedTargets) {
  const fs::path ds = CopyDataset("eval_targets");
  WriteFile(ds / "test_targets_bop19.json", R"([{"scene_id": 1, "im_id": "zero"}])");
  ExpectRefused(RunCascade(Eval(ds, ds.parent_path() / "out")),
                {"test_targets_bop19.json", "im_id"});
}

TEST_F(BadInput, EvalObjectsNotInTheDb) {
  const fs::path d = Dir("eval_objects");
  const int other = object_ % 10 + 1;  // an object of the models, not of the DB
  ExpectRefused(RunCascade(Eval(Dataset(), d / "out", "--objects " + std::to_string(other))),
                {"object " + std::to_string(other), "templates.tdb"});
}

TEST_F(BadInput, EvalSceneNotInTheSplit) {
  const fs::path d = Dir("eval_scene");
  ExpectRefused(RunCascade(Eval(Dataset(), d / "out", "--scenes 9")), {"scene 9"});
}

TEST_F(BadInput, EvalOutputUnderAFile) {
  const fs::path d = Dir("eval_out_file");
  WriteFile(d / "file", "x");
  ExpectRefused(RunCascade(Eval(Dataset(), d / "file" / "out")), {"out"});
}

// A disk that fills during the run: exit 2 naming the file; the rows of the images done before
// stay, and --resume then gives the rows of an uninterrupted run.
TEST_F(BadInput, EvalOnAFullDiskKeepsTheImagesDone) {
  const fs::path d = Dir("eval_full_disk");
  const fs::path dataset = d / "dataset";
  ASSERT_EQ(
      RunCascade("synth --scenes 1 --frames 8 --seed 4 --quiet --out " + dataset.string()).code, 0);
  const CommandResult whole = RunCascade(Eval(dataset, d / "whole"));
  ASSERT_EQ(whole.code, 0) << whole.output;
  // One block (512 bytes) per file: the longer per-image files cannot be finished.
  const CommandResult full = RunWithFileLimit(Eval(dataset, d / "part"), 1);
  EXPECT_EQ(full.code, 2) << full.output;
  EXPECT_NE(full.output.find("write failed"), std::string::npos) << full.output;
  EXPECT_NE(full.output.find(".csv"), std::string::npos) << full.output;
  // What was written is the start of the whole run's file (its last row may be torn).
  const std::string done = ReadFile(d / "part" / "errors.csv");
  const std::string all = ReadFile(d / "whole" / "errors.csv");
  ASSERT_FALSE(done.empty());
  EXPECT_LT(done.size(), all.size());
  EXPECT_EQ(all.compare(0, done.size(), done), 0);
  const CommandResult resumed = RunCascade(Eval(dataset, d / "part", "--resume"));
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  for (const char* name : {"errors.csv", "detections.csv", "recognition.csv"})
    EXPECT_EQ(ReadFile(d / "part" / name), ReadFile(d / "whole" / name)) << name;
}

// ---------------------------------------------------------------------------------------
// synth and info

TEST_F(BadInput, SynthWithBrokenModelsInfo) {
  const fs::path m = CopyModels("synth_models");
  WriteFile(m / "models_info.json", R"({"1": {"diameter": "big"}})");
  const fs::path out = m.parent_path() / "out";
  ExpectRefused(
      RunCascade("synth --models " + m.string() + " --scenes 1 --frames 1 --out " + out.string()),
      {"models_info.json", "diameter"});
  EXPECT_FALSE(fs::exists(out / "test"));
}

TEST_F(BadInput, SynthZeroScenes) {
  const fs::path d = Dir("synth_scenes");
  ExpectRefused(RunCascade("synth --scenes 0 --out " + (d / "out").string()), {"--scenes"});
}

TEST_F(BadInput, SynthUnknownSurroundings) {
  const fs::path d = Dir("synth_surroundings");
  ExpectRefused(
      RunCascade("synth --scenes 1 --frames 1 --surroundings bin --out " + (d / "out").string()),
      {"--surroundings", "plain", "real"});
  EXPECT_FALSE(fs::exists(d / "out"));
}

TEST_F(BadInput, SynthBackgroundsWithoutFrames) {
  const fs::path d = Dir("synth_backgrounds");
  fs::create_directories(d / "empty" / "sub");
  ExpectRefused(RunCascade("synth --scenes 1 --frames 1 --backgrounds " + (d / "empty").string() +
                           " --out " + (d / "out").string()),
                {"--backgrounds", "frame folder"});
  // A frame folder without depth: the background needs it.
  fs::create_directories(d / "nodepth");
  WriteFile(d / "nodepth" / "camera.json",
            R"({"cam_K": [572.4, 0, 325.3, 0, 573.6, 242.0, 0, 0, 1], "depth_scale": 1.0})");
  cv::imwrite((d / "nodepth" / "rgb.png").string(), cv::Mat(480, 640, CV_8UC3, cv::Scalar(90)));
  ExpectRefused(RunCascade("synth --scenes 1 --frames 1 --backgrounds " + (d / "nodepth").string() +
                           " --out " + (d / "out2").string()),
                {"nodepth", "depth"});
}

TEST_F(BadInput, SynthOutputUnderAFile) {
  const fs::path d = Dir("synth_out_file");
  WriteFile(d / "file", "x");
  ExpectRefused(RunCascade("synth --scenes 1 --frames 1 --out " + (d / "file" / "out").string()),
                {"out"});
}

TEST_F(BadInput, SynthCameraWithBadMatrix) {
  const fs::path d = Dir("synth_camera");
  WriteFile(d / "camera.json", R"({"cam_K": [500, 0, 320, 0, 500, 240, 0, 0, 2]})");
  ExpectRefused(RunCascade("synth --scenes 1 --frames 1 --camera " + (d / "camera.json").string() +
                           " --out " + (d / "out").string()),
                {"camera.json", "cam_K"});
}

// Images written whole or not at all: on a full disk no PNG is left half-written.
TEST_F(BadInput, SynthOnAFullDisk) {
  const fs::path d = Dir("synth_full_disk");
  const fs::path out = d / "out";
  const CommandResult r =
      RunWithFileLimit("synth --scenes 1 --frames 2 --quiet --out " + out.string(), 16);
  ExpectRefused(r, {"write"});
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(out, ec)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
    if (e.path().extension() == ".png") {
      EXPECT_FALSE(cv::imread(e.path().string(), cv::IMREAD_UNCHANGED).empty()) << e.path();
    }
  }
}

TEST_F(BadInput, InfoTruncatedDb) {
  const fs::path d = Dir("info_db");
  WriteFile(d / "t.tdb", ReadFile(Db()).substr(0, 100));
  ExpectRefused(RunCascade("info --templates " + (d / "t.tdb").string()), {"t.tdb"});
}

TEST_F(BadInput, InfoBrokenPly) {
  const fs::path m = CopyModels("info_ply");
  WriteFile(m / "obj_000001.ply", "ply\nformat ascii 1.0\nend_header\n");
  ExpectRefused(RunCascade("info --models " + m.string()), {"obj_000001.ply"});
}

TEST_F(BadInput, InfoGreyscaleSixteenBitRgb) {
  const fs::path f = Frame("info_rgb16");
  cv::imwrite((f / "rgb.png").string(), Depth());
  ExpectRefused(RunCascade("info --rgbd " + f.string()), {"rgb.png"});
}

TEST_F(BadInput, InfoDatasetWithoutSplit) {
  const fs::path d = Dir("info_dataset");
  ExpectRefused(RunCascade("info --dataset " + d.string()), {d.filename().string()});
}

}  // namespace

// `cascade inspect` as a user runs it: a synthetic inspection image of an embedded part, the
// result JSON, the tree cache, --strict exit codes, and bad inputs (exit 2, the file and the
// field named, no result written).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "chamfer/chamfer.h"
#include "io/io.h"
#include "render/render.h"
#include "support/run_cascade.h"
#include "synth/synth.h"
#include "templates/templates.h"

namespace {

namespace fs = std::filesystem;
using cascade::test::CommandResult;
using cascade::test::RunCascade;
const auto ReadFile = cascade::test::ReadFileBytes;

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

std::string PoseJson(const cascade::Rigid3d& pose) {
  nlohmann::json j;
  j["R"] = pose.RotationRowMajor();
  j["t"] = {pose.translation.x(), pose.translation.y(), pose.translation.z()};
  return j.dump();
}

constexpr char kRanges[] = "rho:-6:6:2,eps:-6:6:2,lambda:-6:6:2";

class InspectCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(
        cascade::test::FreshDir("inspect_cli", "fixture_" + std::to_string(::getpid())));
    std::vector<cascade::ObjectModel> parts = cascade::DefaultParts();
    cascade::WriteModelsFolder(*root_ / "models", parts);
    const cascade::ObjectModel& part = parts.at(8);  // the L-bracket
    object_ = part.id;
    const cascade::Camera camera = cascade::Camera::KinectV1();
    cascade::WriteCameraJson(*root_ / "camera.json", camera);
    reference_ =
        cascade::Rigid3d(cascade::LookAtRotation(0.5, 0.9, 0.0), Eigen::Vector3d(10, 5, 450));
    WriteFile(*root_ / "reference.json", PoseJson(reference_));
    cascade::Renderer renderer;
    const int id = renderer.AddModel(part);
    cascade::Rigid3d shifted = reference_;
    shifted.translation += Eigen::Vector3d(0.5, -0.5, 2);
    cascade::WriteImage(*root_ / "ok.png",
                        cascade::RenderInspectionImage(renderer, id, shifted, camera,
                                                       cascade::InspectionLighting::kRing, 3));
    const cascade::Rigid3d faulty(
        cascade::PoseAnglesRotation({0, 4 * cascade::kChamferDegree, -4 * cascade::kChamferDegree},
                                    false, reference_.rotation),
        reference_.translation);
    cascade::WriteImage(*root_ / "fault.png", cascade::RenderInspectionImage(
                                                  renderer, id, faulty, camera,
                                                  cascade::InspectionLighting::kRingAndSpot, 4));
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*root_, ec);
    delete root_;
  }
  // The synthetic part is measured to about 1 deg (bench_inspect): a 2.5 deg tolerance keeps
  // the verdicts of these tests away from the boundary.
  static std::string Args(const std::string& image, const std::string& more = "",
                          const std::string& ranges = kRanges) {
    return "inspect --rgb " + (*root_ / image).string() + " --camera " +
           (*root_ / "camera.json").string() + " --models " + (*root_ / "models").string() +
           " --object " + std::to_string(object_) + " --reference " +
           (*root_ / "reference.json").string() + " --ranges " + ranges + " --tolerance-deg 2.5 " +
           more;
  }
  static fs::path Out(const std::string& name) {
    return cascade::test::FreshDir("inspect_cli", name);
  }
  static void ExpectRefused(const CommandResult& r, std::initializer_list<std::string> parts,
                            const fs::path& absent) {
    EXPECT_EQ(r.code, 2) << r.output;
    for (const std::string& p : parts)
      EXPECT_NE(r.output.find(p), std::string::npos) << "'" << p << "' not in: " << r.output;
    EXPECT_EQ(r.output.find("internal error"), std::string::npos) << r.output;
    std::error_code ec;
    EXPECT_FALSE(fs::exists(absent, ec)) << absent << " was written";
  }
  static inline fs::path* root_ = nullptr;
  static inline int object_ = 0;
  static inline cascade::Rigid3d reference_;
};

TEST_F(InspectCli, OkImageGivesOkAndTheResultJsonAndReusesTheTree) {
  const fs::path dir = Out("ok");
  const fs::path tree = dir / "part.tree", out = dir / "result.json";
  const CommandResult first =
      RunCascade(Args("ok.png", "--tree " + tree.string() + " --out " + out.string() +
                                    " --overlay " + (dir / "overlay.png").string()));
  ASSERT_EQ(first.code, 0) << first.output;
  EXPECT_NE(first.output.find("building the template tree"), std::string::npos) << first.output;
  EXPECT_NE(first.output.find(": ok"), std::string::npos) << first.output;
  ASSERT_TRUE(fs::exists(tree));
  EXPECT_TRUE(fs::exists(dir / "overlay.png"));
  const nlohmann::json j = nlohmann::json::parse(ReadFile(out));
  EXPECT_EQ(j["obj_id"].get<int>(), object_);
  EXPECT_EQ(j["verdict"].get<std::string>(), "ok");
  EXPECT_EQ(j["R"].size(), 9u);
  EXPECT_EQ(j["t"].size(), 3u);
  EXPECT_EQ(j["deviation"]["angles_deg"].size(), 3u);
  EXPECT_LT(j["deviation"]["rotation_deg"].get<double>(), 4.0);
  EXPECT_NEAR(j["deviation"]["translation_mm"][0].get<double>(), 0.5, 1.5);
  EXPECT_EQ(j["tree"]["templates"].get<int>(), 343);
  EXPECT_GE(j["tree"]["levels"].get<int>(), 2);
  EXPECT_LT(j["tree"]["evaluations"].get<double>(), j["tree"]["flat_evaluations"].get<double>());
  EXPECT_GT(j["time_ms"].get<double>(), 0.0);
  // The second run reads the tree and gives the same pose.
  const CommandResult second =
      RunCascade(Args("ok.png", "--tree " + tree.string() + " --out " + out.string()));
  ASSERT_EQ(second.code, 0) << second.output;
  EXPECT_EQ(second.output.find("building"), std::string::npos) << second.output;
  EXPECT_EQ(nlohmann::json::parse(ReadFile(out))["R"], j["R"]);
  // Other ranges: the cached tree no longer fits and is built again.
  const CommandResult third =
      RunCascade(Args("ok.png", "--tree " + tree.string(), "rho:-4:4:2,eps:-4:4:2,lambda:-4:4:2"));
  ASSERT_EQ(third.code, 0) << third.output;
  EXPECT_NE(third.output.find("building it again"), std::string::npos) << third.output;
}

TEST_F(InspectCli, FaultIsReportedAndStrictExitsThree) {
  const fs::path dir = Out("fault");
  const CommandResult plain = RunCascade(Args("fault.png", "--out " + (dir / "r.json").string()));
  ASSERT_EQ(plain.code, 0) << plain.output;
  const nlohmann::json j = nlohmann::json::parse(ReadFile(dir / "r.json"));
  EXPECT_EQ(j["verdict"].get<std::string>(), "fault");
  EXPECT_NEAR(j["deviation"]["angles_deg"][1].get<double>(), 4.0, 1.5);
  EXPECT_NEAR(j["deviation"]["angles_deg"][2].get<double>(), -4.0, 1.5);
  EXPECT_EQ(RunCascade(Args("fault.png", "--strict --quiet")).code, 3);
  EXPECT_EQ(RunCascade(Args("ok.png", "--strict --quiet")).code, 0);
}

TEST_F(InspectCli, ConfigSetsTheOptionsAndGivenFlagsOverrideIt) {
  const fs::path dir = Out("config");
  const fs::path strict_config = dir / "strict.yaml", loose = dir / "loose.yaml",
                 bad = dir / "bad.yaml";
  std::ofstream(strict_config) << "inspect:\n  match:\n    max_distance_px: 0.01\n";
  std::ofstream(loose) << "inspect:\n  tolerance_deg: 10\n";
  std::ofstream(bad) << "inspect:\n  match:\n    num_bets: 3\n";
  // The config's max distance makes the part not found.
  EXPECT_EQ(RunCascade(Args("ok.png", "--strict --quiet --config " + strict_config.string())).code,
            4);
  // --tolerance-deg 2.5 (in Args) overrides the config's 10 deg: the fault stays a fault.
  EXPECT_EQ(RunCascade(Args("fault.png", "--strict --quiet --config " + loose.string())).code, 3);
  // A misspelt key is refused by name.
  const CommandResult r = RunCascade(Args("ok.png", "--config " + bad.string()));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("inspect.match.num_bets"), std::string::npos) << r.output;
}

TEST_F(InspectCli, MissingPartIsNotFoundAndStrictExitsFour) {
  const fs::path dir = Out("missing");
  cv::Mat empty(480, 640, CV_8UC3, cv::Scalar(100, 110, 120));
  cascade::WriteImage(dir / "empty.png", empty);
  const std::string args = "inspect --rgb " + (dir / "empty.png").string() + " --camera " +
                           (*root_ / "camera.json").string() + " --models " +
                           (*root_ / "models").string() + " --object " + std::to_string(object_) +
                           " --reference " + (*root_ / "reference.json").string() + " --ranges " +
                           kRanges;
  const CommandResult r = RunCascade(args + " --out " + (dir / "r.json").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(nlohmann::json::parse(ReadFile(dir / "r.json"))["verdict"].get<std::string>(),
            "not found");
  EXPECT_EQ(RunCascade(args + " --strict --quiet").code, 4);
}

TEST_F(InspectCli, BadInputsAreRefusedByName) {
  const fs::path dir = Out("bad");
  const fs::path out = dir / "result.json";
  const std::string o = " --out " + out.string();
  // The reference pose file.
  WriteFile(dir / "no_t.json", R"({"R": [1, 0, 0, 0, 1, 0, 0, 0, 1]})");
  WriteFile(dir / "not_rotation.json", R"({"R": [1, 0, 0, 0, 2, 0, 0, 0, 1], "t": [0, 0, 500]})");
  WriteFile(dir / "behind.json", R"({"R": [1, 0, 0, 0, 1, 0, 0, 0, 1], "t": [0, 0, -500]})");
  WriteFile(dir / "outside.json", R"({"R": [1, 0, 0, 0, 1, 0, 0, 0, 1], "t": [900, 0, 500]})");
  WriteFile(dir / "broken.json", R"({"R": [1, 0, 0)");
  auto with_reference = [&](const std::string& file) {
    return "inspect --rgb " + (*root_ / "ok.png").string() + " --camera " +
           (*root_ / "camera.json").string() + " --models " + (*root_ / "models").string() +
           " --object " + std::to_string(object_) + " --reference " + (dir / file).string() +
           " --ranges " + kRanges + o;
  };
  ExpectRefused(RunCascade(with_reference("no_t.json")), {"no_t.json", "'t'"}, out);
  ExpectRefused(RunCascade(with_reference("not_rotation.json")),
                {"not_rotation.json", "'R'", "rotation"}, out);
  ExpectRefused(RunCascade(with_reference("behind.json")), {"behind.json", "'t'"}, out);
  ExpectRefused(RunCascade(with_reference("outside.json")), {"outside.json", "outside"}, out);
  ExpectRefused(RunCascade(with_reference("broken.json")), {"broken.json"}, out);
  // Ranges, object, image and camera.
  ExpectRefused(RunCascade(Args("ok.png", o, "rho:-6:6:2,eps:-6:6:2")), {"--ranges", "all three"},
                out);
  ExpectRefused(
      RunCascade("inspect --rgb " + (*root_ / "ok.png").string() + " --camera " +
                 (*root_ / "camera.json").string() + " --models " + (*root_ / "models").string() +
                 " --object 99 --reference " + (*root_ / "reference.json").string() + o),
      {"99"}, out);
  cascade::WriteImage(dir / "small.png", cv::Mat(240, 320, CV_8UC3, cv::Scalar(0)));
  ExpectRefused(RunCascade("inspect --rgb " + (dir / "small.png").string() + " --camera " +
                           (*root_ / "camera.json").string() + " --models " +
                           (*root_ / "models").string() + " --object " + std::to_string(object_) +
                           " --reference " + (*root_ / "reference.json").string() + o),
                {"small.png", "320x240", "camera.json"}, out);
  ExpectRefused(RunCascade(Args("missing.png", o)), {"missing.png"}, out);
  // A damaged tree cache is named, not silently rebuilt over.
  WriteFile(dir / "bad.tree", "CSCHTREE but not really a tree file at all.........");
  ExpectRefused(RunCascade(Args("ok.png", "--tree " + (dir / "bad.tree").string() + o)),
                {"bad.tree"}, out);
  // Options out of range.
  EXPECT_EQ(RunCascade(Args("ok.png", "--distance-tolerance 0.5" + o)).code, 2);
  EXPECT_EQ(RunCascade(Args("ok.png", "--tolerance-deg -1" + o)).code, 2);
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace

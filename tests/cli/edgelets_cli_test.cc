// `cascade train --edgelets`, `cascade detect --candidates edgelets` on a frame without depth, and
// `cascade eval --task 2d`, end to end on a small synthetic dataset; and their refusals.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../support/run_cascade.h"

namespace {

namespace fs = std::filesystem;
using cascade::test::FreshDir;
using cascade::test::ReadFileBytes;
using cascade::test::RunCascade;

// One synthetic dataset and a codebook of two of its parts, made once per test process (CTest
// runs the tests in parallel, each in its own folder).
struct Fixture {
  fs::path dir, dataset, codebook, frame;
};

const Fixture& Data() {
  static const Fixture f = [] {
    Fixture x;
    x.dir = FreshDir(
        "cli_edgelets",
        std::string(testing::UnitTest::GetInstance()->current_test_info()->name()) + "_data");
    x.dataset = x.dir / "synth";
    const auto synth = RunCascade("synth --out " + x.dataset.string() +
                                  " --scenes 1 --frames 2 --objects 1,5 --quiet");
    EXPECT_EQ(synth.code, 0) << synth.output;
    x.codebook = x.dir / "parts.edgelets";
    // Only the codebook: no --out.
    const auto train =
        RunCascade("train --models " + (x.dataset / "models").string() +
                   " --objects 1,5 --edgelets " + x.codebook.string() + " --step-deg 30 --quiet");
    EXPECT_EQ(train.code, 0) << train.output;
    // A frame folder with rgb.png and camera.json only.
    x.frame = x.dir / "frame";
    fs::create_directories(x.frame);
    fs::copy_file(x.dataset / "test" / "000001" / "rgb" / "000000.png", x.frame / "rgb.png");
    fs::copy_file(x.dataset / "camera.json", x.frame / "camera.json");
    return x;
  }();
  return f;
}

TEST(EdgeletsCli, TrainsOnlyTheCodebookAndDetectsWithoutDepth) {
  const Fixture& d = Data();
  ASSERT_TRUE(fs::exists(d.codebook));
  const fs::path out = FreshDir("cli_edgelets", "detect");
  const auto r =
      RunCascade("detect --rgbd " + d.frame.string() + " --candidates edgelets --edgelets " +
                 d.codebook.string() + " --min-score 0 --out " + (out / "det.json").string() +
                 " --overlay " + (out / "ov.png").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("edgelets (RGB only)"), std::string::npos) << r.output;
  const nlohmann::json j = nlohmann::json::parse(ReadFileBytes(out / "det.json"));
  ASSERT_TRUE(j.contains("detections"));
  ASSERT_FALSE(j["detections"].empty()) << j.dump();
  const auto& first = j["detections"][0];
  EXPECT_TRUE(first["obj_id"] == 1 || first["obj_id"] == 5);
  EXPECT_EQ(first["bbox"].size(), 4u);
  // The score is its parts combined by the default rule (edgelets.detect: clutter and colour
  // weights 0.5).
  const auto& parts = first["score_parts"];
  const double coverage = parts["coverage"], clutter = parts["clutter"], colour = parts["colour"];
  EXPECT_NEAR(first["score"].get<double>(),
              coverage * (1 - 0.5 * clutter) * (1 - 0.5 * (1 - colour)), 1e-6);
  EXPECT_GT(fs::file_size(out / "ov.png"), 1000u);
}

TEST(EdgeletsCli, WithDepthAndTemplatesItsHypothesesAreVerifiedAndRefined) {
  const Fixture& d = Data();
  const fs::path out = FreshDir("cli_edgelets", "with_depth");
  const auto train =
      RunCascade("train --models " + (d.dataset / "models").string() + " --objects 1,5 --out " +
                 (out / "parts.db").string() + " --step-deg 30 --quiet");
  ASSERT_EQ(train.code, 0) << train.output;
  const fs::path frame = out / "frame";
  fs::create_directories(frame);
  fs::copy_file(d.frame / "rgb.png", frame / "rgb.png");
  fs::copy_file(d.frame / "camera.json", frame / "camera.json");
  fs::copy_file(d.dataset / "test" / "000001" / "depth" / "000000.png", frame / "depth.png");
  const auto r = RunCascade(
      "detect --rgbd " + frame.string() + " --templates " + (out / "parts.db").string() +
      " --models " + (d.dataset / "models").string() + " --candidates edgelets --edgelets " +
      d.codebook.string() + " --refine pso --out " + (out / "det.json").string());
  ASSERT_EQ(r.code, 0) << r.output;
  // The cascade's stage table, not the RGB-only one.
  EXPECT_EQ(r.output.find("RGB only"), std::string::npos) << r.output;
  const nlohmann::json j = nlohmann::json::parse(ReadFileBytes(out / "det.json"));
  ASSERT_TRUE(j.contains("counts"));
  EXPECT_TRUE(j["counts"].contains("verified")) << j.dump();
  for (const auto& det : j["detections"]) EXPECT_TRUE(det["score_parts"].contains("verify"));
  // Without the meshes the hypotheses cannot be verified.
  const auto bad =
      RunCascade("detect --rgbd " + frame.string() + " --templates " + (out / "parts.db").string() +
                 " --candidates edgelets --edgelets " + d.codebook.string());
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--models"), std::string::npos) << bad.output;
}

TEST(EdgeletsCli, EvalTask2dWritesCurvesAndReport) {
  const Fixture& d = Data();
  const fs::path out = FreshDir("cli_edgelets", "eval");
  const auto r = RunCascade("eval --task 2d --dataset " + d.dataset.string() + " --edgelets " +
                            d.codebook.string() + " --out " + out.string() + " --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* name : {"detections_2d.json", "dr_fppi.csv", "dr_fppi.png", "report_2d.md"})
    EXPECT_TRUE(fs::exists(out / name)) << name;
  const nlohmann::json j = nlohmann::json::parse(ReadFileBytes(out / "detections_2d.json"));
  ASSERT_TRUE(j.is_array());
  for (const auto& e : j) {
    EXPECT_TRUE(e.contains("scene_id") && e.contains("image_id") && e.contains("category_id") &&
                e.contains("bbox") && e.contains("score"));
  }
  EXPECT_NE(ReadFileBytes(out / "report_2d.md").find("DR at 1 FPPI"), std::string::npos);
}

TEST(EdgeletsCli, BadInputIsRefused) {
  const Fixture& d = Data();
  // No codebook for --candidates edgelets.
  auto r = RunCascade("detect --rgbd " + d.frame.string() + " --candidates edgelets");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--edgelets"), std::string::npos) << r.output;
  // Another file as the codebook.
  r = RunCascade("detect --rgbd " + d.frame.string() + " --candidates edgelets --edgelets " +
                 (d.frame / "camera.json").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("camera.json"), std::string::npos) << r.output;
  // A damaged codebook.
  const fs::path bad = FreshDir("cli_edgelets", "bad") / "cut.edgelets";
  const std::string bytes = ReadFileBytes(d.codebook);
  std::ofstream(bad, std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  r = RunCascade("detect --rgbd " + d.frame.string() + " --candidates edgelets --edgelets " +
                 bad.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("cut.edgelets"), std::string::npos) << r.output;
  // The other candidate generators still need the DB.
  r = RunCascade("detect --rgbd " + d.frame.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--templates"), std::string::npos) << r.output;
  // train with neither output.
  r = RunCascade("train --models " + (d.dataset / "models").string());
  EXPECT_EQ(r.code, 2) << r.output;
  // eval --task 2d without a codebook.
  r = RunCascade("eval --task 2d --dataset " + d.dataset.string() + " --out " +
                 (d.dir / "e2").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--edgelets"), std::string::npos) << r.output;
}

}  // namespace

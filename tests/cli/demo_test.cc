// `cascade demo` as a user meets it: help, bad input, and a tiny end-to-end run (one part, four
// frames, coarse viewpoints) that must write the dataset, templates, evaluation report, plot and
// overlay and print the recognition table.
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

fs::path TempDir(const std::string& name) { return cascade::test::FreshDir("cli_demo", name); }

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(CliDemo, HelpListsEveryFlagAndTheOutputs) {
  const Result r = RunCascade("demo --help");
  EXPECT_EQ(r.code, 0) << r.output;
  for (const char* flag :
       {"--out", "--objects", "--frames", "--config", "--threads", "--seed", "--quiet"})
    EXPECT_TRUE(Contains(r.output, flag)) << flag << "\n" << r.output;
  for (const char* output : {"report.md", "overlay.png", "recognition_vs_km.png", "templates.db"})
    EXPECT_TRUE(Contains(r.output, output)) << output << "\n" << r.output;
}

TEST(CliDemo, BadPartIdIsUsageErrorNamingTheFlag) {
  const fs::path dir = TempDir("bad_id");
  const Result r = RunCascade("demo --objects 11 --out " + (dir / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "--objects")) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out")) << "a refused run must not create its output folder";
}

// The whole default file, eval section included, is accepted by demo and eval (they fail later,
// on the part id and on the dataset folder).
TEST(CliDemo, DefaultConfigWithEvalSectionIsAccepted) {
  const fs::path dir = TempDir("default_config");
  const std::string config = std::string(" --config ") + CASCADE_DEFAULT_CONFIG;
  Result r = RunCascade("demo --objects 11 --out " + (dir / "out").string() + config);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "--objects")) << r.output;
  EXPECT_FALSE(Contains(r.output, "default.yaml")) << r.output;
  r = RunCascade("eval --dataset " + (dir / "none").string() + " --templates x.db --out " +
                 (dir / "eval").string() + config);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "dataset folder not found")) << r.output;
}

TEST(CliDemo, UnknownEvalKeyIsUsageErrorNamingIt) {
  const fs::path dir = TempDir("bad_key");
  std::ofstream(dir / "bad.yaml") << "eval:\n  km_higlight: 0.1\n";
  const Result r = RunCascade("demo --out " + (dir / "out").string() + " --config " +
                              (dir / "bad.yaml").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "eval.km_higlight")) << r.output;
}

// One part, four frames, 180 templates (30/20/40 deg steps); the eval section of the config moves
// the highlighted k_m to 0.2, which the printed table must show.
TEST(CliDemo, TinyRunWritesEveryOutputAndPrintsTheTable) {
  const fs::path dir = TempDir("tiny");
  std::ofstream(dir / "tiny.yaml") << "training:\n"
                                      "  viewpoints:\n"
                                      "    views: hemisphere\n"
                                      "    azimuth_step_deg: 30\n"
                                      "    elevation_step_deg: 20\n"
                                      "    inplane_step_deg: 40\n"
                                      "eval:\n"
                                      "  km: [0.1, 0.2, 0.3]\n"
                                      "  km_highlight: 0.2\n";
  const fs::path out = dir / "out";
  const Result r = RunCascade("demo --frames 4 --objects 9 --threads 2 --out " + out.string() +
                              " --config " + (dir / "tiny.yaml").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(Contains(r.output, "synthesised 4 frames")) << r.output;
  EXPECT_TRUE(Contains(r.output, "Recognition rate [%] at k_m = 0.20")) << r.output;
  EXPECT_TRUE(Contains(r.output, "l_bracket")) << r.output;
  EXPECT_TRUE(Contains(r.output, "Average")) << r.output;
  EXPECT_TRUE(Contains(r.output, (out / "eval" / "report.md").string())) << r.output;
  EXPECT_TRUE(Contains(r.output, (out / "overlay.png").string())) << r.output;
  for (const fs::path& p :
       {out / "dataset" / "test_targets_bop19.json", out / "templates.db",
        out / "frame" / "rgb.png", out / "eval" / "report.md", out / "eval" / "recognition.md",
        out / "eval" / "recognition.csv", out / "eval" / "errors.csv",
        out / "eval" / "recognition_vs_km.png", out / "overlay.png"})
    EXPECT_TRUE(fs::is_regular_file(p)) << p;
  const cv::Mat overlay = cv::imread((out / "overlay.png").string());
  EXPECT_EQ(overlay.cols, 640);
  EXPECT_EQ(overlay.rows, 480);
  // The report carries the table of every k_m of the config.
  std::ifstream report(out / "eval" / "recognition.md");
  const std::string md((std::istreambuf_iterator<char>(report)), std::istreambuf_iterator<char>());
  EXPECT_TRUE(Contains(md, "0.30")) << md;
  // The DB the demo trained, summarised: one object, its training distance and table coverage.
  const Result info = RunCascade("info --templates " + (out / "templates.db").string());
  ASSERT_EQ(info.code, 0) << info.output;
  EXPECT_TRUE(Contains(info.output, "templates of 1 objects")) << info.output;
  EXPECT_TRUE(Contains(info.output, "obj  9:")) << info.output;
  EXPECT_TRUE(Contains(info.output, "Z_t ")) << info.output;
  EXPECT_TRUE(Contains(info.output, " tables (least ")) << info.output;
  // The tables a template is in, at most all 100 (multi-entry puts it in several bins of one).
  const size_t in = info.output.find(", in ");
  ASSERT_NE(in, std::string::npos) << info.output;
  const double tables = std::stod(info.output.substr(in + 5));
  EXPECT_GT(tables, 0);
  EXPECT_LE(tables, 100) << info.output;
  EXPECT_TRUE(Contains(info.output, " bins per table")) << info.output;
  const Result bad = RunCascade("info --templates " + (out / "eval" / "report.md").string());
  EXPECT_NE(bad.code, 0);
  EXPECT_TRUE(Contains(bad.output, "report.md")) << bad.output;
}

}  // namespace

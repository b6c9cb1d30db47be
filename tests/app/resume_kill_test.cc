// Exact resume: `cascade eval` killed with SIGKILL at delays drawn from a seed, then resumed with
// --resume, again and again, ends with the files of an uninterrupted run, byte for byte, except
// the measured times (the BOP CSV's time column, timing.csv's *_ms columns, report.md's time
// table). No temporary file is left in the output folder.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "support/run_cascade.h"

namespace {

namespace fs = std::filesystem;

using cascade::test::RunCascade;

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> Split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(text);
  while (std::getline(in, part, sep)) parts.push_back(part);
  return parts;
}

// A CSV with the columns named in `drop` emptied (the measured times).
std::string WithoutColumns(const std::string& csv, const std::vector<std::string>& drop,
                           bool drop_ms = false) {
  const std::vector<std::string> lines = Split(csv, '\n');
  if (lines.empty()) return csv;
  const std::vector<std::string> header = Split(lines[0], ',');
  std::vector<bool> skip(header.size(), false);
  for (size_t c = 0; c < header.size(); ++c) {
    for (const std::string& d : drop) skip[c] = skip[c] || header[c] == d;
    skip[c] = skip[c] || (drop_ms && header[c].size() > 3 &&
                          header[c].compare(header[c].size() - 3, 3, "_ms") == 0);
  }
  std::string out;
  for (const std::string& line : lines) {
    const std::vector<std::string> cells = Split(line, ',');
    for (size_t c = 0; c < cells.size(); ++c)
      out += (c < skip.size() && skip[c] ? "" : cells[c]) + ",";
    out += "\n";
  }
  return out;
}

// report.md without the row of stage times under "## Time per image".
std::string WithoutTimes(const std::string& report) {
  const std::vector<std::string> lines = Split(report, '\n');
  std::string out;
  int row = -1;
  for (const std::string& line : lines) {
    if (line.rfind("## Time per image", 0) == 0) row = 0;
    if (row >= 0 && line.rfind("| ", 0) == 0 && line.find("---") == std::string::npos &&
        line.find("load") == std::string::npos) {
      row = -1;
      continue;  // the times
    }
    out += line + "\n";
  }
  return out;
}

// Starts `cascade ARGS` (no shell), kills it with SIGKILL after `delay`; true when it had
// finished by itself before.
bool RunAndKill(const std::vector<std::string>& args, std::chrono::milliseconds delay) {
  std::vector<char*> argv;
  std::string binary = CASCADE_BINARY;
  argv.push_back(binary.data());
  std::vector<std::string> copy = args;
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    freopen("/dev/null", "w", stdout);
    freopen("/dev/null", "w", stderr);
    execv(binary.c_str(), argv.data());
    _exit(127);
  }
  const auto end = std::chrono::steady_clock::now() + delay;
  int status = 0;
  while (std::chrono::steady_clock::now() < end) {
    if (waitpid(pid, &status, WNOHANG) == pid) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return WIFEXITED(status);
}

TEST(EvalResume, KilledAtRandomPointsAndResumedGivesTheFilesOfOneRun) {
  const fs::path dir = cascade::test::FreshDir("eval_resume_kill", "run");
  const fs::path dataset = dir / "dataset";
  ASSERT_EQ(
      RunCascade("synth --scenes 2 --frames 4 --seed 6 --quiet --out " + dataset.string()).code, 0);
  const auto targets = nlohmann::json::parse(ReadFile(dataset / "test_targets_bop19.json"));
  const std::string object = std::to_string(targets[0]["obj_id"].get<int>());
  const fs::path db = dir / "templates.tdb";
  ASSERT_EQ(RunCascade("train --models " + (dataset / "models").string() + " --objects " + object +
                       " --views hemisphere --step-deg 20 --quiet --out " + db.string())
                .code,
            0);
  auto args = [&](const fs::path& out) {
    return std::vector<std::string>{
        "eval",  "--dataset",  dataset.string(), "--templates", db.string(), "--refine", "pso",
        "--out", out.string(), "--resume",       "--quiet",     "--threads", "1"};
  };
  std::string whole_command;
  for (const std::string& a : args(dir / "whole")) whole_command += a + " ";
  const auto start = std::chrono::steady_clock::now();
  const auto whole = RunCascade(whole_command);
  const double whole_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(whole.code, 0) << whole.output;

  // Ten kills at delays in [0, 1.1 x the whole run], then one run to the end.
  std::mt19937 rng(20261223);
  std::uniform_real_distribution<double> delay(0.0, 1.1 * whole_ms);
  int finished_early = 0;
  for (int k = 0; k < 10; ++k)
    finished_early +=
        RunAndKill(args(dir / "part"), std::chrono::milliseconds(static_cast<int>(delay(rng))));
  std::string part_command;
  for (const std::string& a : args(dir / "part")) part_command += a + " ";
  const auto last = RunCascade(part_command);
  ASSERT_EQ(last.code, 0) << last.output;
  EXPECT_LT(finished_early, 10) << "no run was interrupted";

  const fs::path a = dir / "whole", b = dir / "part";
  for (const char* name : {"errors.csv", "detections.csv", "recognition.csv", "recognition.md"})
    EXPECT_EQ(ReadFile(a / name), ReadFile(b / name)) << name;
  const char* results = "cascade_dataset-test.csv";
  EXPECT_EQ(WithoutColumns(ReadFile(a / results), {"time"}),
            WithoutColumns(ReadFile(b / results), {"time"}));
  EXPECT_EQ(WithoutColumns(ReadFile(a / "timing.csv"), {}, /*drop_ms=*/true),
            WithoutColumns(ReadFile(b / "timing.csv"), {}, /*drop_ms=*/true));
  EXPECT_EQ(WithoutTimes(ReadFile(a / "report.md")), WithoutTimes(ReadFile(b / "report.md")));
  for (const auto& e : fs::directory_iterator(b))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
}

}  // namespace

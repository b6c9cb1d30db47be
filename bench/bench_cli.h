// Command-line parsing shared by the benchmarks: CLI11, as the `cascade` tool uses it.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <string>
#include <vector>

namespace cascade::bench {

// The first of `candidates` that exists (the shared data seen from the repository or the build
// folder), else an empty string.
inline std::string FirstExisting(const std::vector<std::string>& candidates) {
  for (const std::string& c : candidates)
    if (std::filesystem::exists(c)) return c;
  return "";
}

// Shows each option's default value in --help; call before adding the options.
inline void ShowDefaults(CLI::App* app) { app->option_defaults()->always_capture_default(); }

// Parses the command line into the options of `app`. Returns -1 to go on, else the exit code:
// 0 after --help (printed), 2 for an unknown flag or a bad value (with CLI11's message).
inline int ParseFlags(CLI::App* app, int argc, char** argv) {
  try {
    app->parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app->exit(e) == 0 ? 0 : 2;
  }
  return -1;
}

}  // namespace cascade::bench

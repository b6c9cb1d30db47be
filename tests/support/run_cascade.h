// Helpers of the tests that run the `cascade` binary as a user does: the command with its exit
// status and output, and fresh output folders. CASCADE_BINARY (the binary's path) and
// CASCADE_TEST_OUTPUT_DIR are set by the test's CMake target.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace cascade::test {

struct CommandResult {
  int code = -1;       // exit status; -1 when the command did not exit normally
  std::string output;  // stdout and stderr together
};

#ifdef CASCADE_BINARY
// Runs `cascade ARGS` through the shell.
inline CommandResult RunCascade(const std::string& args) {
  const std::string command = std::string(CASCADE_BINARY) + " " + args + " 2>&1";
  CommandResult r;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) r.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}
#endif

// CASCADE_TEST_OUTPUT_DIR/group/name, emptied and created.
inline std::filesystem::path FreshDir(const std::string& group, const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(CASCADE_TEST_OUTPUT_DIR) / group / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// The whole file as bytes (empty when it cannot be read).
inline std::string ReadFileBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace cascade::test

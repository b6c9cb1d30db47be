// Shared helpers of the fuzz targets: the verdict on one input (an InputError is the expected
// answer to bad input; any other exception is a finding and aborts), a scratch folder per
// process for readers that take paths, and the split of one input into several files.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "core/errors.h"

namespace cascade::fuzz {

namespace fs = std::filesystem;

// Runs `read` on one input. Returns normally when it succeeds or throws InputError; prints and
// aborts on any other exception, so that libFuzzer (and the corpus replay) records the input.
template <typename F>
void Expect(F&& read) {
  try {
    read();
  } catch (const InputError&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "finding: %s escaped as a non-InputError exception\n", e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "finding: an exception of unknown type escaped\n");
    std::abort();
  }
}

inline void RemoveScratchDir();

// A folder of this process's own under /dev/shm (or the temp folder), made once and removed
// when the process exits.
inline const fs::path& ScratchDir() {
  // Never destroyed, so that the exit handler can still read it.
  static const fs::path* const dir = [] {
    std::error_code ec;
    fs::path base =
        fs::is_directory("/dev/shm", ec) ? fs::path("/dev/shm") : fs::temp_directory_path();
    auto* d = new fs::path(base / ("cascade_fuzz_" + std::to_string(::getpid())));
    fs::create_directories(*d, ec);
    std::atexit(RemoveScratchDir);
    return d;
  }();
  return *dir;
}

inline void RemoveScratchDir() {
  std::error_code ec;
  fs::remove_all(ScratchDir(), ec);
}

inline void WriteBytes(const fs::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// The separator between the files of one input (the frame folder's rgb, depth and camera).
inline constexpr std::string_view kPartSeparator = "\n--8<--\n";

// Splits `data` at kPartSeparator into exactly `n` parts (missing ones are empty, extra
// separators stay in the last part).
inline std::vector<std::string_view> SplitParts(const uint8_t* data, size_t size, size_t n) {
  std::string_view all(reinterpret_cast<const char*>(data), size);
  std::vector<std::string_view> parts;
  while (parts.size() + 1 < n) {
    const size_t at = all.find(kPartSeparator);
    if (at == std::string_view::npos) break;
    parts.push_back(all.substr(0, at));
    all.remove_prefix(at + kPartSeparator.size());
  }
  parts.push_back(all);
  while (parts.size() < n) parts.emplace_back();
  return parts;
}

inline std::string Join(const std::vector<std::string>& parts) {
  std::string out;
  for (size_t i = 0; i < parts.size(); ++i) {
    if (i) out += kPartSeparator;
    out += parts[i];
  }
  return out;
}

}  // namespace cascade::fuzz

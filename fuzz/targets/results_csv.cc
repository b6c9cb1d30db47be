// Fuzz target: the files `cascade eval` reads back (and `--resume` continues): the BOP results
// CSV, errors.csv, timing.csv, detections.csv, and the detections JSON of `cascade detect`. The
// first byte picks the reader, the rest is the file.
#include "../fuzz_util.h"
#include "eval/eval.h"
#include "io/io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cascade;
  if (size < 1) return 0;
  const fuzz::fs::path path = fuzz::ScratchDir() / "results.csv";
  fuzz::WriteBytes(path, {reinterpret_cast<const char*>(data) + 1, size - 1});
  fuzz::Expect([&] {
    switch (data[0] % 5) {
      case 0:
        (void)ReadResultsCsv(path);
        break;
      case 1:
        (void)ReadErrorsCsv(path);
        break;
      case 2:
        (void)ReadTimingCsv(path);
        break;
      case 3:
        (void)ReadScoredCsv(path);
        break;
      default:
        (void)ReadDetectionsJson(path);
        break;
    }
  });
  return 0;
}

// Fuzz target: a BOP models_info.json (diameters, extents, discrete and continuous symmetries).
#include "../fuzz_util.h"
#include "io/io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cascade;
  const fuzz::fs::path path = fuzz::ScratchDir() / "models_info.json";
  fuzz::WriteBytes(path, {reinterpret_cast<const char*>(data), size});
  fuzz::Expect([&] {
    const auto info = ReadModelsInfo(path);
    (void)info;
  });
  return 0;
}

// Fuzz target: a frame folder (rgb.png, depth.png, camera.json) as `cascade detect --rgbd` reads
// it. The input is the three files joined by the part separator; an empty part is a missing file.
#include "../fuzz_util.h"
#include "io/io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cascade;
  const auto parts = fuzz::SplitParts(data, size, 3);
  const fuzz::fs::path dir = fuzz::ScratchDir() / "frame";
  std::error_code ec;
  fuzz::fs::remove_all(dir, ec);
  fuzz::fs::create_directories(dir, ec);
  const char* names[] = {"rgb.png", "depth.png", "camera.json"};
  for (int i = 0; i < 3; ++i)
    if (!parts[i].empty()) fuzz::WriteBytes(dir / names[i], parts[i]);
  fuzz::Expect([&] {
    const RgbdFrame frame = ReadFrameFolder(dir);
    (void)frame;
  });
  return 0;
}

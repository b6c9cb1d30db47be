// Fuzz target: PLY, OBJ and STL meshes through LoadMesh. The first byte picks the extension, the
// rest is the file.
#include "../fuzz_util.h"
#include "io/io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cascade;
  if (size < 1) return 0;
  const char* extensions[] = {".ply", ".obj", ".stl"};
  const fuzz::fs::path path = fuzz::ScratchDir() / (std::string("mesh") + extensions[data[0] % 3]);
  fuzz::WriteBytes(path, {reinterpret_cast<const char*>(data) + 1, size - 1});
  fuzz::Expect([&] {
    const Mesh mesh = LoadMesh(path);
    (void)mesh;
  });
  return 0;
}

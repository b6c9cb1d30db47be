// Fuzz target: the inspection tree cache (cascade inspect --tree). With the first byte odd the
// rest is the whole file; with it even the rest is a payload in a valid header and checksum.
#include "../fuzz_util.h"
#include "chamfer/chamfer.h"
#include "core/binary_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cascade;
  if (size < 1) return 0;
  const fuzz::fs::path path = fuzz::ScratchDir() / "part.tree";
  const std::string_view rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (data[0] & 1) {
    fuzz::WriteBytes(path, rest);
  } else {
    const BinaryFormat format{"CSCHTREE", 1, "inspection tree", "", ""};
    WriteBinaryFile(path, format, std::string(rest));
  }
  fuzz::Expect([&] {
    uint64_t key = 0;
    const ChamferTree tree = ReadChamferTree(path, &key);
    (void)tree;
  });
  return 0;
}

// Fuzz target: the edgelet codebook (cascade train --edgelets, detect --edgelets). With the first
// byte odd the rest is the whole file; with it even the rest is a payload in a valid header and
// checksum.
#include "../fuzz_util.h"
#include "core/binary_io.h"
#include "edgelets/edgelets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cascade;
  if (size < 1) return 0;
  const fuzz::fs::path path = fuzz::ScratchDir() / "parts.edgelets";
  const std::string_view rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (data[0] & 1) {
    fuzz::WriteBytes(path, rest);
  } else {
    const BinaryFormat format{"CSCEDGEL", 1, "edgelet codebook", "", ""};
    WriteBinaryFile(path, format, std::string(rest));
  }
  fuzz::Expect([&] {
    const EdgeletCodebook book = ReadEdgeletCodebook(path);
    (void)book;
  });
  return 0;
}

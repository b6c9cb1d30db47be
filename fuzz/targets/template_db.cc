// Fuzz target: the template DB loader. With the first byte odd the rest is the whole file; with it
// even the rest is a payload, wrapped in a valid header and checksum so that the fuzzer reaches
// the payload's parser.
#include "../fuzz_util.h"
#include "core/binary_io.h"
#include "templatedb/templatedb.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cascade;
  if (size < 1) return 0;
  const fuzz::fs::path path = fuzz::ScratchDir() / "templates.tdb";
  const std::string_view rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (data[0] & 1) {
    fuzz::WriteBytes(path, rest);
  } else {
    const BinaryFormat format{"CSCDTDB",
                              kTemplateDbVersion,
                              "template DB",
                              "",
                              "",
                              /*word_checksum=*/true};
    WriteBinaryFile(path, format, std::string(rest));
  }
  fuzz::Expect([&] {
    const TemplateDb db = LoadTemplateDb(path, /*with_masks=*/(data[0] & 2) != 0);
    (void)db;
  });
  return 0;
}

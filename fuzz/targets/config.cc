// Fuzz target: a YAML configuration bound to every stage's options, as `--config` reads it:
// parse, apply, refuse unknown keys, check the values.
#include "io/config.h"

#include "../fuzz_util.h"
#include "options/options.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cascade;
  const std::string yaml(reinterpret_cast<const char*>(data), size);
  fuzz::Expect([&] {
    const Config config = Config::FromString(yaml, "fuzz.yaml");
    CascadeOptions options;
    ApplyConfig(config, &options);
    config.CheckAllKeysUsed();
    options.Check();
  });
  return 0;
}

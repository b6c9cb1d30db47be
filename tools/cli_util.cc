#include "cli_util.h"

#include <sstream>

#include "core/errors.h"
#include "io/config.h"

namespace cascade::tools {

void LoadOptionsFile(const std::string& path, TrainingOptions* training, HashingOptions* hashing,
                     DetectorOptions* detector, SynthOptions* synth, EvalOptions* eval) {
  const Config config = Config::Load(path);
  TrainingOptions t;
  HashingOptions h;
  DetectorOptions d;
  SynthOptions s;
  EvalOptions e;
  ApplyConfig(config, training ? training : &t, hashing ? hashing : &h);
  ApplyConfig(config, detector ? detector : &d);
  ApplyConfig(config, synth ? synth : &s);
  ApplyConfig(config, eval ? eval : &e);
  config.CheckAllKeysUsed();
}

std::vector<int> ParseIdList(const std::string& text, const std::string& flag) {
  std::vector<int> ids;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    size_t used = 0;
    int id = 0;
    try {
      id = std::stoi(item, &used);
    } catch (...) {
      used = 0;
    }
    CASCADE_INPUT_CHECK(used == item.size() && id > 0,
                        flag << ": expected comma-separated positive ids, got '" << item << "'");
    ids.push_back(id);
  }
  return ids;
}

}  // namespace cascade::tools

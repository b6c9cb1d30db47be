#include "cli_util.h"

#include <cstdio>
#include <filesystem>
#include <sstream>

#include "core/errors.h"
#include "options/options.h"

namespace cascade::tools {

void LoadOptionsFile(const std::string& path, TrainingOptions* training, HashingOptions* hashing,
                     DetectorOptions* detector, SynthOptions* synth, EvalOptions* eval,
                     PyramidOptions* pyramid, EdgeletTrainOptions* edgelets,
                     EdgeletDetectOptions* edgelet_detect, InspectOptions* inspect) {
  CascadeOptions o;
  if (training) o.training = *training;
  if (hashing) o.hashing = *hashing;
  if (detector) o.detector = *detector;
  if (synth) o.synth = *synth;
  if (eval) o.eval = *eval;
  if (pyramid) o.pyramid = *pyramid;
  if (edgelets) o.edgelets = *edgelets;
  if (edgelet_detect) o.edgelet_detect = *edgelet_detect;
  if (inspect) o.inspect = *inspect;
  LoadOptions(path, &o);
  if (inspect) *inspect = o.inspect;
  if (edgelets) *edgelets = o.edgelets;
  if (edgelet_detect) *edgelet_detect = o.edgelet_detect;
  if (training) *training = o.training;
  if (hashing) *hashing = o.hashing;
  if (detector) *detector = o.detector;
  if (synth) *synth = o.synth;
  if (eval) *eval = o.eval;
  if (pyramid) *pyramid = o.pyramid;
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

std::string PyramidFileName(int obj_id) {
  char name[32];
  std::snprintf(name, sizeof(name), "obj_%06d.pyr", obj_id);
  return name;
}

std::vector<std::shared_ptr<const TemplatePyramid>> LoadPyramids(const std::string& dir,
                                                                 const std::vector<int>& obj_ids) {
  std::vector<std::shared_ptr<const TemplatePyramid>> out;
  for (int id : obj_ids) {
    const std::filesystem::path path = std::filesystem::path(dir) / PyramidFileName(id);
    CASCADE_INPUT_CHECK(std::filesystem::exists(path),
                        path.string()
                            << ": no template pyramid of object " << id
                            << " (write it with `cascade train --pyramid " << dir << "`)");
    out.push_back(std::make_shared<const TemplatePyramid>(LoadTemplatePyramid(path)));
    CASCADE_INPUT_CHECK(out.back()->obj_id == id, path.string()
                                                      << ": holds the pyramid of object "
                                                      << out.back()->obj_id << ", not " << id);
  }
  return out;
}

}  // namespace cascade::tools

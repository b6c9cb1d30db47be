// Small helpers shared by the subcommands.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "eval/eval.h"
#include "pipeline/pipeline.h"
#include "pyramid/pyramid.h"
#include "synth/synth.h"
#include "templatedb/templatedb.h"

namespace cascade::tools {

// Loads a YAML options file (configs/default.yaml documents every key; options/options.h binds
// it) into the given structs (null: read into defaults and dropped); every command accepts the
// whole file, and a key no section knows is an error naming it.
void LoadOptionsFile(const std::string& path, TrainingOptions* training, HashingOptions* hashing,
                     DetectorOptions* detector, SynthOptions* synth, EvalOptions* eval = nullptr,
                     PyramidOptions* pyramid = nullptr, EdgeletTrainOptions* edgelets = nullptr,
                     EdgeletDetectOptions* edgelet_detect = nullptr,
                     InspectOptions* inspect = nullptr);

// File name of an object's template pyramid in a pyramid folder: obj_NNNNNN.pyr.
std::string PyramidFileName(int obj_id);
// Loads the pyramids of `obj_ids` from `dir` (written by `cascade train --pyramid DIR`); throws
// InputError naming the missing or broken file.
std::vector<std::shared_ptr<const TemplatePyramid>> LoadPyramids(const std::string& dir,
                                                                 const std::vector<int>& obj_ids);

// "1,5,8" -> {1, 5, 8}; throws InputError naming `flag` for anything but positive integers.
std::vector<int> ParseIdList(const std::string& text, const std::string& flag);

}  // namespace cascade::tools

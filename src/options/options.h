// One place binds a YAML configuration to the options of every stage (in the spirit of COLMAP's
// option manager). configs/default.yaml lists every key with its default, unit and paper section:
// its sections are `training`, `hashing`, `pyramid`, `scales`, `prefilter`, `verify`, `nms`,
// `detect`, `final`, `pso` (with `polish`), `edgelets`, `inspect`, `synth`, `noise` and `eval`;
// keys are the Options fields, angles with a _deg suffix in degrees.
#pragma once

#include <filesystem>

#include "edgelets/edgelets.h"
#include "eval/eval.h"
#include "hashing/tables.h"
#include "pipeline/pipeline.h"
#include "pyramid/pyramid.h"
#include "synth/synth.h"
#include "templates/templates.h"

namespace cascade {

class Config;

// The options of every stage, each as its stage defines them.
struct CascadeOptions {
  TrainingOptions training;  // training
  HashingOptions hashing;    // hashing: the trained keys (stored in the template DB)
  PyramidOptions pyramid;    // pyramid (stored in each pyramid file)
  // scales, prefilter, hashing (the detection-time keys: vote), verify, nms, detect, final, pso
  DetectorOptions detector;
  // edgelets: the codebook's training (stored in it), and edgelets.detect for RGB-only detection
  // (detect --candidates edgelets without depth, eval --task 2d); the detector's candidates take
  // the same section with edgelets.candidates' min_score and max_detections.
  EdgeletTrainOptions edgelets;
  EdgeletDetectOptions edgelet_detect;
  InspectOptions inspect;  // inspect (chamfer inspection)
  SynthOptions synth;      // synth, noise
  EvalOptions eval;        // eval

  void Check() const;
};

// Reads every section of `config` into `options`. Absent keys keep their values; a key of the
// wrong type is an InputError naming the file and the key. Unknown keys are left to
// Config::CheckAllKeysUsed.
void ApplyConfig(const Config& config, CascadeOptions* options);

// Config::Load(path), ApplyConfig and CheckAllKeysUsed: a key that no stage knows is an error
// naming it.
void LoadOptions(const std::filesystem::path& path, CascadeOptions* options);

}  // namespace cascade

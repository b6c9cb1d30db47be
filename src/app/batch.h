// The application layer: orchestration that ties the detector to the evaluation library. The batch
// runner behind `cascade eval` and `cascade demo` runs detection on every target image of a BOP
// split, evaluates the estimates with src/eval, keeps resumable per-image outputs and writes the
// final tables, plot and report.
//
// Resumability: each image's rows go to the results CSV, then errors.csv, then timing.csv, each
// appended and flushed. An image counts as done when its timing.csv row exists. With `resume` the
// three files are first cut back to the rows of done images (rows of an image interrupted half-way
// and a last line cut short are dropped), so a resumed run ends with exactly the rows of an
// uninterrupted one.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/object_model.h"
#include "eval/eval.h"

namespace cascade {

struct TemplatePyramid;
struct TemplateDb;
struct DetectorOptions;

struct BatchOptions {
  std::filesystem::path dataset;  // BOP dataset folder
  std::string split = "test";
  std::optional<std::filesystem::path> targets;  // default: dataset/test_targets_bop19.json
  std::vector<int> scenes;                       // empty = all scenes of the targets
  std::vector<int> objects;                      // empty = every DB object that has targets
  std::filesystem::path out;
  std::string method = "cascade";  // results file name: METHOD_DATASET-SPLIT.csv
  bool resume = false;
  int max_images = 0;  // > 0: stop after this many images (testing)
  bool progress = true;
  // Recall and time per frame with this many objects' templates loaded (paper Fig. 6 bottom); empty
  // = not run. Counts above the DB's object count are clipped.
  std::vector<int> loaded_objects;
  int loaded_objects_max_images = 20;  // images per count (0 = all)
  EvalOptions eval;
  // Why each missed target was missed (eval/eval.h ExplainMiss): misses.csv and a table in the
  // report. Not with resume (the reasons of the resumed images are not kept).
  bool explain = false;
  std::string templates_name;  // for the report
  // Template pyramids for DetectorOptions::candidates pyramid / exhaustive (one per object).
  std::vector<std::shared_ptr<const TemplatePyramid>> pyramids;
};

struct BatchSummary {
  int images = 0;          // evaluated in total (this run and resumed)
  int images_run = 0;      // detected in this run
  int images_skipped = 0;  // already present (--resume)
  int images_failed = 0;
  std::string first_failure;  // errors.csv's first failure, empty when none
  RecognitionTable recognition;
  BopScores bop;
  int detections = 0, true_positives = 0, false_positives = 0;
  double precision = 0.0;  // NaN without detections
  double false_positives_per_image = 0.0;
  double mean_detect_ms = 0.0;
  struct LoadedObjects {
    int count = 0;
    double recall = 0.0;  // at km_highlight, pooled over the targets evaluated
    double mean_ms = 0.0;
    int images = 0;
  };
  std::vector<LoadedObjects> loaded_objects;
  // explain: the missed targets per object and cause (MissCause order).
  std::map<int, std::array<int, kNumMissCauses>> misses;
  std::filesystem::path results_csv, errors_csv, recognition_csv, recognition_md, plot_png,
      timing_csv, report_md, detections_csv, precision_recall_png, misses_csv;
  // False when resuming a folder without detections.csv (then no precision_recall.png).
  bool precision_recall_complete = true;
};

// The file name of the results CSV: METHOD_DATASET-SPLIT.csv, DATASET the folder name.
std::string ResultsFileName(const BatchOptions& options);

// Runs detection on every target image (in scene, image order), evaluates, and writes the outputs
// under options.out (see the module comment and docs/ARCHITECTURE.md). `models`: the meshes of the
// DB objects. Without `resume` earlier outputs in options.out are replaced; with it the images
// already in timing.csv are kept and skipped. Throws InputError for a missing folder or bad ids; a
// failure on one image is recorded and the run goes on.
BatchSummary RunBatchEvaluation(const BatchOptions& options, std::shared_ptr<const TemplateDb> db,
                                std::vector<ObjectModel> models,
                                const DetectorOptions& detector_options);

}  // namespace cascade

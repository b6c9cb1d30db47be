// cascade eval: detection (and refinement) on every target image of a BOP-style split, pose errors,
// recognition rate vs k_m, BOP'19 recalls, false detections, timing and a report.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>

#include "app/batch.h"
#include "cli_util.h"
#include "commands.h"
#include "core/errors.h"
#include "eval/eval.h"
#include "io/io.h"
#include "pipeline/pipeline.h"
#include "templatedb/templatedb.h"

namespace cascade::tools {
namespace {

namespace fs = std::filesystem;

struct EvalFlags {
  std::string dataset;
  std::string split = "test";
  std::string targets;
  std::string scenes;
  std::string templates;
  std::string models;
  std::string objects;
  std::string refine;
  std::string candidates;
  std::string pyramid;
  int pyramid_levels = 0;
  std::string out;
  std::string loaded_objects;
  int loaded_objects_images = 20;
  double min_score = -1;
  bool resume = false;
  bool no_vsd = false;
  int max_images = 0;
  CommonFlags common;
};

// Scene ids are >= 0 in BOP (object ids start at 1); "0,3" -> {0, 3}.
std::vector<int> ParseSceneList(const std::string& text) {
  std::vector<int> ids;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    size_t used = 0;
    int id = -1;
    try {
      id = std::stoi(item, &used);
    } catch (...) {
      used = 0;
    }
    CASCADE_INPUT_CHECK(used == item.size() && id >= 0,
                        "--scenes: expected comma-separated scene ids >= 0, got '" << item << "'");
    ids.push_back(id);
  }
  return ids;
}

std::string Pct(double v) {
  if (!std::isfinite(v)) return "n/a";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.1f %%", 100.0 * v);
  return buffer;
}

void RunEval(const EvalFlags& f) {
  ApplyCommonFlags(f.common);
  DetectorOptions options;
  BatchOptions batch;
  // The whole options file is accepted; the detector sections and `eval` are used.
  if (!f.common.config.empty())
    LoadOptionsFile(f.common.config, nullptr, nullptr, &options, nullptr, &batch.eval);
  if (!f.refine.empty()) options.refine = ParseRefineMode(f.refine);
  if (!f.candidates.empty()) options.candidates = ParseCandidateSource(f.candidates);
  if (f.pyramid_levels > 0) options.pyramid_levels = f.pyramid_levels;
  // With refinement the threshold is the final score's, without it the cascade's m / 4.
  if (f.min_score >= 0) {
    (options.refine != RefineMode::kNone && options.final_verify.enabled
         ? options.final_verify.min_score
         : options.min_score) = f.min_score;
  }
  options.pso.swarm.seed = f.common.seed;
  if (f.no_vsd) batch.eval.compute_vsd = false;
  batch.eval.Check();
  options.Check();

  batch.dataset = f.dataset;
  batch.split = f.split;
  if (!f.targets.empty()) batch.targets = fs::path(f.targets);
  batch.scenes = ParseSceneList(f.scenes);
  batch.objects = ParseIdList(f.objects, "--objects");
  batch.out = f.out;
  batch.resume = f.resume;
  batch.max_images = f.max_images;
  batch.progress = !f.common.quiet;
  batch.loaded_objects = ParseIdList(f.loaded_objects, "--loaded-objects");
  batch.loaded_objects_max_images = f.loaded_objects_images;
  batch.templates_name = fs::path(f.templates).filename().string();

  std::error_code ec;
  CASCADE_INPUT_CHECK(fs::is_directory(f.dataset, ec), f.dataset << ": dataset folder not found");
  const fs::path models_dir =
      f.models.empty() ? fs::path(f.dataset) / "models" : fs::path(f.models);
  CASCADE_INPUT_CHECK(fs::is_directory(models_dir, ec),
                      models_dir.string() << ": models folder not found (give --models DIR)");
  auto db = std::make_shared<TemplateDb>(LoadTemplateDb(f.templates, /*with_masks=*/false));
  std::vector<int> ids;
  for (const ObjectEntry& o : db->objects) ids.push_back(o.obj_id);
  std::vector<ObjectModel> models = LoadObjectModels(models_dir, ids);
  if (options.candidates != CandidateSource::kHashing) {
    CASCADE_INPUT_CHECK(!f.pyramid.empty(),
                        "--candidates " << ToString(options.candidates) << " needs --pyramid DIR");
    batch.pyramids = LoadPyramids(f.pyramid, batch.objects.empty() ? ids : batch.objects);
  }

  const BatchSummary s = RunBatchEvaluation(batch, db, std::move(models), options);
  // A run in which no image could be evaluated is an error of its input, quiet or not (the
  // outputs stay written: errors.csv holds each image's failure).
  CASCADE_INPUT_CHECK(
      s.images == 0 || s.images_failed < s.images,
      "eval " << f.dataset << ": every one of the " << s.images << " images failed, e.g. "
              << (s.first_failure.empty() ? std::string("(no message)") : s.first_failure)
              << " (see " << s.errors_csv.string() << ")");
  if (f.common.quiet) return;
  const RecognitionTable& t = s.recognition;
  const int h = t.KmIndex(batch.eval.km_highlight);
  std::printf(
      "eval %s (%s): %d images (%d run now, %d resumed, %d failed), %d "
      "target instances\n",
      f.dataset.c_str(), f.split.c_str(), s.images, s.images_run, s.images_skipped, s.images_failed,
      t.pooled.targets);
  std::printf("  recognition rate at k_m = %.2f (ADD, ADI for symmetric objects):\n",
              batch.eval.km_highlight);
  for (const RecognitionRow& r : t.objects)
    std::printf("    obj %-4d %6.1f %%  (%d of %d)\n", r.obj_id, 100.0 * r.rate[h], r.correct[h],
                r.targets);
  std::printf("    average  %6.1f %%  (pooled %.1f %%)\n", 100.0 * t.average[h],
              100.0 * t.pooled.rate[h]);
  std::printf("  BOP'19: VSD %s, MSSD %s, MSPD %s, AR %s\n", Pct(s.bop.recall_vsd).c_str(),
              Pct(s.bop.recall_mssd).c_str(), Pct(s.bop.recall_mspd).c_str(),
              Pct(s.bop.ar).c_str());
  std::printf("  detections %d: precision %s, %.2f false positives per image\n", s.detections,
              Pct(s.precision).c_str(), s.false_positives_per_image);
  std::printf("  mean detection time %.0f ms per image\n", s.mean_detect_ms);
  for (const auto& e : s.loaded_objects)
    std::printf("  %d objects loaded: recall %s, %.0f ms per frame (%d images)\n", e.count,
                Pct(e.recall).c_str(), e.mean_ms, e.images);
  std::printf("wrote %s\n", s.report_md.c_str());
}

}  // namespace

CASCADE_REGISTER_COMMAND(eval, 30) {
  auto flags = std::make_shared<EvalFlags>();
  CLI::App* sub = app.add_subcommand("eval",
                                     "Evaluate detection and 6D pose on a BOP-style dataset: "
                                     "recognition rate vs k_m, "
                                     "BOP'19 recalls, false detections, timing, report");
  sub->add_option("--dataset", flags->dataset, "BOP dataset folder (models/, SPLIT/, targets)")
      ->required();
  sub->add_option("--split", flags->split, "split folder (default test)");
  sub->add_option("--targets", flags->targets,
                  "targets JSON (default DATASET/test_targets_bop19.json; without it every "
                  "annotated instance)");
  sub->add_option("--scenes", flags->scenes, "comma-separated scene ids (default: all)");
  sub->add_option("--templates", flags->templates, "template DB written by `cascade train`")
      ->required();
  sub->add_option("--models", flags->models, "BOP models folder (default DATASET/models)");
  sub->add_option("--objects", flags->objects,
                  "comma-separated object ids to detect and evaluate (default: "
                  "all in the DB)");
  sub->add_option("--refine", flags->refine, "pose refinement: none (default), pso, pso+ceres");
  sub->add_option("--candidates", flags->candidates,
                  "candidate generation: hashing (default), pyramid or exhaustive (flat LINE2D); "
                  "the last two need --pyramid");
  sub->add_option("--pyramid", flags->pyramid,
                  "folder of template pyramids written by `cascade train --pyramid`");
  sub->add_option("--pyramid-levels", flags->pyramid_levels, "pyramid search height (default 3)");
  sub->add_option("--min-score", flags->min_score,
                  "score threshold: with --refine the final score's (default final.min_score "
                  "0.4), without it m / 4's (default detect.min_score 0.8); precision and false "
                  "positives are counted at it");
  sub->add_option("--out", flags->out, "output folder")->required();
  sub->add_flag("--resume", flags->resume,
                "keep the images already in DIR's outputs and run only the others");
  sub->add_flag("--no-vsd", flags->no_vsd, "skip VSD (two renders per estimate)");
  sub->add_option("--loaded-objects", flags->loaded_objects,
                  "also measure recall and time per frame with this many "
                  "objects' templates "
                  "loaded, e.g. 1,4,8 (paper Fig. 6 bottom)");
  sub->add_option("--loaded-objects-images", flags->loaded_objects_images,
                  "images per --loaded-objects count (0 = all; default 20)");
  // Stops after N images, as if interrupted (tests of --resume).
  sub->add_option("--max-images", flags->max_images)->group("");
  AddCommonFlags(sub, &flags->common);
  sub->callback([flags] { RunEval(*flags); });
}

}  // namespace cascade::tools

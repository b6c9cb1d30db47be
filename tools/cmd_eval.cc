// cascade eval: detection (and refinement) on every target image of a BOP-style split, pose errors,
// recognition rate vs k_m, BOP'19 recalls, false detections, timing and a report.
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>

#include "app/batch.h"
#include "cli_util.h"
#include "commands.h"
#include "core/errors.h"
#include "core/progress.h"
#include "edgelets/edgelets.h"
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
  bool explain = false;
  int max_images = 0;
  std::string task = "6d";
  std::string edgelets;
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

// --task 2d: the RGB-only edgelet detector on every image of the split; DR/FPPI (Damen et al.,
// the appendix's Fig. 4) and COCO-style AP (BOP's 2D detection task) against bbox_visib, instances
// under 50 % visible ignored.
void Run2dEval(const EvalFlags& f) {
  CASCADE_INPUT_CHECK(f.candidates.empty() || f.candidates == "edgelets",
                      "--task 2d evaluates the RGB-only edgelet detector: give --candidates "
                      "edgelets (or leave it out)");
  CASCADE_INPUT_CHECK(!f.edgelets.empty(),
                      "--task 2d needs --edgelets FILE (from `cascade train --edgelets`)");
  CASCADE_INPUT_CHECK(!f.explain, "--explain explains the misses of --task 6d");
  std::error_code ec;
  CASCADE_INPUT_CHECK(fs::is_directory(f.dataset, ec), f.dataset << ": dataset folder not found");
  const EdgeletCodebook book = ReadEdgeletCodebook(f.edgelets);
  EdgeletDetectOptions options;
  if (!f.common.config.empty())
    LoadOptionsFile(f.common.config, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr,
                    &options);
  options.objects = ParseIdList(f.objects, "--objects");
  for (int id : options.objects)
    CASCADE_INPUT_CHECK(book.FindObject(id) != nullptr,
                        "--objects: object " << id << " is not in the codebook " << f.edgelets);
  // The curves sweep the score: keep every verified detection above a low floor (the config's
  // edgelets.detect.min_score is for single frames).
  options.min_score = f.min_score >= 0 ? f.min_score : 0.2;
  options.seed = static_cast<uint64_t>(f.common.seed);
  options.Check();
  std::vector<int> ids = options.objects;
  if (ids.empty())
    for (const EdgeletObject& o : book.objects) ids.push_back(o.obj_id);

  BopDataset data(f.dataset, f.split);
  const std::vector<int> wanted = ParseSceneList(f.scenes);
  struct Image {
    int scene_id, im_id;
  };
  std::vector<Image> images;
  std::map<int, SceneData> scenes;
  for (int scene_id : data.SceneIds()) {
    if (!wanted.empty() && std::find(wanted.begin(), wanted.end(), scene_id) == wanted.end())
      continue;
    scenes[scene_id] = data.ReadScene(scene_id);
    for (const auto& [im_id, gt] : scenes[scene_id].gt) images.push_back({scene_id, im_id});
  }
  if (f.max_images > 0 && static_cast<int>(images.size()) > f.max_images)
    images.resize(f.max_images);
  CASCADE_INPUT_CHECK(!images.empty(), f.dataset << "/" << f.split << ": no images to evaluate");
  fs::create_directories(f.out);

  std::vector<GtBox2d> gts;
  std::vector<Detection2d> detections;
  std::ostringstream json;
  json << "[";
  bool first = true;
  double total_ms = 0;
  ProgressBar bar("eval 2d", images.size(), !f.common.quiet);
  for (const Image& image : images) {
    const SceneData& scene = scenes[image.scene_id];
    const int key = image.scene_id * 1000000 + image.im_id;
    const std::vector<GtInstance>& gt = scene.gt.at(image.im_id);
    const auto info = scene.gt_info.find(image.im_id);
    CASCADE_INPUT_CHECK(info != scene.gt_info.end() && info->second.size() == gt.size(),
                        data.SceneDir(image.scene_id).string()
                            << "/scene_gt_info.json: image " << image.im_id
                            << " needs bbox_visib and visib_fract for each of its " << gt.size()
                            << " instances (--task 2d)");
    for (size_t k = 0; k < gt.size(); ++k) {
      if (std::find(ids.begin(), ids.end(), gt[k].obj_id) == ids.end()) continue;
      gts.push_back({key, gt[k].obj_id, info->second[k].bbox_visib, info->second[k].visib_fract});
    }
    const RgbdFrame frame = data.LoadFrame(image.scene_id, image.im_id, scene);
    Timer timer;
    const std::vector<EdgeletDetection> found =
        DetectEdgelets(book, frame.rgb, frame.camera, options);
    const double ms = timer.ElapsedMs();
    total_ms += ms;
    for (const EdgeletDetection& d : found) {
      detections.push_back({key, d.obj_id, d.score, d.bbox});
      char row[256];
      std::snprintf(row, sizeof(row),
                    "%s\n  {\"scene_id\": %d, \"image_id\": %d, \"category_id\": %d, \"score\": "
                    "%.6f, \"bbox\": [%d, %d, %d, %d], \"time\": %.4f}",
                    first ? "" : ",", image.scene_id, image.im_id, d.obj_id, d.score, d.bbox.x,
                    d.bbox.y, d.bbox.width, d.bbox.height, ms / 1000);
      json << row;
      first = false;
    }
    bar.Advance();
  }
  bar.Finish();
  json << "\n]\n";
  const int n = static_cast<int>(images.size());
  Detection2dOptions metric;
  const auto overall = DrFppiCurve(gts, detections, n, metric);
  const auto per = DrFppiCurvesPerObject(gts, detections, n, metric);
  const Ap2d ap = AveragePrecisionCoco(gts, detections, metric);
  const fs::path out(f.out);
  WriteTextAtomic(out / "detections_2d.json", json.str());
  WriteDrFppiCsv(out / "dr_fppi.csv", overall, per);
  WriteImage(out / "dr_fppi.png", DrawDrFppiPlot(overall, per));
  std::ostringstream md;
  md << "# 2D detection: " << f.dataset << " (" << f.split << ")\n\n"
     << n << " images, " << detections.size() << " detections (score >= " << options.min_score
     << "), " << static_cast<int>(total_ms / n) << " ms per image. True positive: the right "
     << "object with IoU >= 0.5 against bbox_visib; instances under 50 % visible ignored.\n\n"
     << "| obj | instances | DR at 0.5 FPPI | DR at 1 FPPI | AP (IoU 0.5:0.95) |\n"
     << "|---:|---:|---:|---:|---:|\n";
  char line[200];
  for (int id : ids) {
    int instances = 0;
    for (const GtBox2d& g : gts)
      instances +=
          g.obj_id == id && g.visib_fract >= metric.min_visib_fract && !g.bbox_visib.empty();
    const auto it = per.find(id);
    const auto a = ap.per_object.find(id);
    std::snprintf(line, sizeof(line), "| %d | %d | %.1f %% | %.1f %% | %.3f |\n", id, instances,
                  it == per.end() ? 0.0 : 100 * DetectionRateAtFppi(it->second, 0.5),
                  it == per.end() ? 0.0 : 100 * DetectionRateAtFppi(it->second, 1.0),
                  a == ap.per_object.end() ? 0.0 : a->second);
    md << line;
  }
  std::snprintf(line, sizeof(line), "| all | | %.1f %% | %.1f %% | %.3f (AP50 %.3f) |\n",
                100 * DetectionRateAtFppi(overall, 0.5), 100 * DetectionRateAtFppi(overall, 1.0),
                ap.ap, ap.ap50);
  md << line;
  WriteTextAtomic(out / "report_2d.md", md.str());
  if (f.common.quiet) return;
  std::fputs(md.str().c_str(), stdout);
  std::printf("wrote %s (detections_2d.json, dr_fppi.csv, dr_fppi.png, report_2d.md)\n",
              f.out.c_str());
}

void RunEval(const EvalFlags& f) {
  ApplyCommonFlags(f.common);
  if (f.task == "2d") return Run2dEval(f);
  CASCADE_INPUT_CHECK(!f.templates.empty(), "--templates DB is required for --task 6d");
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
  batch.explain = f.explain;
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
  if (batch.explain) {
    std::array<int, kNumMissCauses> total{};
    for (const auto& [obj, counts] : s.misses)
      for (int c = 0; c < kNumMissCauses; ++c) total[c] += counts[c];
    std::printf("  missed targets:");
    for (int c = 0; c < kNumMissCauses; ++c)
      std::printf("%s %s %d", c ? "," : "", ToString(static_cast<MissCause>(c)).c_str(), total[c]);
    std::printf(" (misses.csv)\n");
  }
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
  sub->add_option("--templates", flags->templates,
                  "template DB written by `cascade train` (required for --task 6d)");
  sub->add_option("--task", flags->task,
                  "6d (default): poses, recognition rate vs k_m, BOP'19 recalls; 2d: boxes of "
                  "the RGB-only edgelet detector (--edgelets), DR/FPPI and COCO AP at IoU "
                  "0.5:0.95 against bbox_visib, instances under 50 % visible ignored; writes "
                  "detections_2d.json (BOP's 2D format), dr_fppi.csv, dr_fppi.png, report_2d.md")
      ->check(CLI::IsMember({"6d", "2d"}));
  sub->add_option("--edgelets", flags->edgelets,
                  "edgelet codebook written by `cascade train --edgelets` (--task 2d)");
  sub->add_option("--models", flags->models, "BOP models folder (default DATASET/models)");
  sub->add_option("--objects", flags->objects,
                  "comma-separated object ids to detect and evaluate (default: "
                  "all in the DB)");
  sub->add_option("--refine", flags->refine, "pose refinement: none (default), pso, pso+ceres");
  sub->add_option("--candidates", flags->candidates,
                  "candidate generation: hashing (default), pyramid or exhaustive (flat LINE2D); "
                  "the last two need --pyramid; --task 2d runs edgelets (the only one it takes)");
  sub->add_option("--pyramid", flags->pyramid,
                  "folder of template pyramids written by `cascade train --pyramid`");
  sub->add_option("--pyramid-levels", flags->pyramid_levels, "pyramid search height (default 3)");
  sub->add_option(
      "--min-score", flags->min_score,
      "score threshold: with --refine the final score's (default final.min_score "
      "0.4), without it m / 4's (default detect.min_score 0.8); precision and false "
      "positives are counted at it. --task 2d: the lowest score kept (default 0.2; the curves "
      "sweep above it)");
  sub->add_option("--out", flags->out, "output folder")->required();
  sub->add_flag("--resume", flags->resume,
                "keep the images already in DIR's outputs and run only the others");
  sub->add_flag("--no-vsd", flags->no_vsd, "skip VSD (two renders per estimate)");
  sub->add_flag("--explain", flags->explain,
                "say why each missed target was missed, from its image's verified candidates "
                "at their initial poses: no candidate near it, none with the right rotation, the "
                "right ones below detect.min_score, a wrong one best, or lost in refinement or "
                "the final score; writes misses.csv and a table in report.md (--task 6d, not "
                "with --resume)");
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

// cascade demo: the main job on the embedded default objects, from nothing but the binary.
// Synthesises a small BOP-style dataset of the procedural parts with Kinect-like noise (upright
// parts, camera 550-850 mm away), trains their templates (the paper's 2,916 views per object),
// evaluates the detection cascade with PSO refinement on every frame with the batch runner of
// `cascade eval` (src/app), prints the recognition rate at k_m = 0.1 per object and on average
// (the paper's Table I), and writes an overlay of the ground truth and of the detections of one
// frame.
#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <opencv2/imgproc.hpp>

#include "app/batch.h"
#include "cli_util.h"
#include "commands.h"
#include "core/errors.h"
#include "core/progress.h"
#include "eval/eval.h"
#include "io/io.h"
#include "pipeline/pipeline.h"
#include "render/render.h"
#include "synth/synth.h"
#include "templatedb/templatedb.h"

namespace cascade::tools {
namespace {

namespace fs = std::filesystem;

// Frames per synthetic scene: each scene is a new arrangement of the parts and the clutter.
constexpr int kFramesPerScene = 10;

struct DemoFlags {
  std::string out = "demo_out";
  std::string objects = "5,8,9";
  int frames = 50;
  CommonFlags common;
};

// Output of the demo; --quiet silences it (errors still go to stderr).
bool quiet = false;
__attribute__((format(printf, 1, 2))) void Say(const char* format, ...) {
  if (quiet) return;
  va_list args;
  va_start(args, format);
  std::vprintf(format, args);
  va_end(args);
  std::fflush(stdout);
}

std::string Percent(double v) {
  if (!std::isfinite(v)) return "n/a";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.1f %%", 100.0 * v);
  return buffer;
}

// The paper's Table I layout: one row per object and the average of the objects, at k_m.
void PrintRecognitionTable(const RecognitionTable& t, double km,
                           const std::map<int, std::string>& names) {
  const int h = t.KmIndex(km);
  if (h < 0) return;
  Say("\nRecognition rate [%%] at k_m = %.2f (error < %.0f %% of the diameter; ADD, "
      "ADI for symmetric parts)\n\n",
      t.km[h], 100.0 * t.km[h]);
  Say("  %-4s %-18s %8s %8s %8s\n", "id", "object", "targets", "correct", "rate");
  Say("  %-4s %-18s %8s %8s %8s\n", "----", "------------------", "-------", "-------", "-------");
  for (const RecognitionRow& r : t.objects) {
    const auto name = names.find(r.obj_id);
    Say("  %-4d %-18s %8d %8d %8.1f\n", r.obj_id, name == names.end() ? "" : name->second.c_str(),
        r.targets, r.correct[h], 100.0 * r.rate[h]);
  }
  Say("  %-4s %-18s %8d %8d %8.1f\n", "", "Average", t.pooled.targets, t.pooled.correct[h],
      100.0 * t.average[h]);
  Say("  (average of the objects' rates; all targets pooled: %.1f %%)\n", 100.0 * t.pooled.rate[h]);
}

void RunDemo(const DemoFlags& f) {
  ApplyCommonFlags(f.common);
  quiet = f.common.quiet;
  CASCADE_INPUT_CHECK(f.frames >= 1, "--frames: give at least 1 frame, got " << f.frames);
  // --config sets the training, hashing, detection, sensor-noise and evaluation options; the
  // demo's scene layout below is fixed.
  // The demo's scenes are upright (LINEMOD-like): it trains the hemisphere of views unless a
  // config's training.viewpoints says otherwise.
  TrainingOptions training;
  training.viewpoints = ViewpointOptions::Hemisphere();
  HashingOptions hashing;
  DetectorOptions options;
  SynthOptions from_file;
  BatchOptions batch;
  if (!f.common.config.empty())
    LoadOptionsFile(f.common.config, &training, &hashing, &options, &from_file, &batch.eval);
  // The demo always refines: pso+ceres, or pso when the file asks for it.
  if (options.refine == RefineMode::kNone) options.refine = RefineMode::kPsoCeres;
  options.pso.swarm.seed = f.common.seed;
  training.Check();
  options.Check();
  batch.eval.Check();

  const std::vector<int> ids = ParseIdList(f.objects, "--objects");
  CASCADE_INPUT_CHECK(!ids.empty(),
                      "--objects: give at least one part id (1.." << kNumDefaultParts << ")");
  for (int id : ids)
    CASCADE_INPUT_CHECK(id >= 1 && id <= kNumDefaultParts, "--objects: part "
                                                               << id << " does not exist (1.."
                                                               << kNumDefaultParts << ")");

  const fs::path out = f.out;
  fs::create_directories(out);

  // Display names of the parts (the models folder names them obj_NNNNNN).
  std::map<int, std::string> names;
  for (const ObjectModel& part : DefaultParts()) names[part.id] = part.name;

  // 1. A small synthetic dataset of the default parts: scenes of up to kFramesPerScene frames.
  SynthOptions synth_options;
  synth_options.noise = from_file.noise;
  synth_options.object_ids = ids;
  synth_options.targets_per_scene = static_cast<int>(ids.size());
  synth_options.upright = true;
  synth_options.num_scenes = (f.frames + kFramesPerScene - 1) / kFramesPerScene;
  synth_options.frames_per_scene =
      (f.frames + synth_options.num_scenes - 1) / synth_options.num_scenes;
  synth_options.camera_distance_min_mm = 550;
  synth_options.camera_distance_max_mm = 850;
  synth_options.max_occlusion = 0.3;
  synth_options.seed = f.common.seed;
  synth_options.progress = !f.common.quiet;
  const fs::path dataset = out / "dataset";
  fs::remove_all(dataset);  // no frames of an earlier, larger run
  Timer total;
  Timer timer;
  int frames = 0;
  {
    Synthesizer synth(synth_options);
    frames = synth.WriteDataset(dataset);
  }
  Say("demo: synthesised %d frames (%d scene%s) of parts %s into %s (%.1f s)\n", frames,
      synth_options.num_scenes, synth_options.num_scenes == 1 ? "" : "s", f.objects.c_str(),
      dataset.c_str(), timer.ElapsedMs() / 1000);

  // 2. Templates of the parts (the hemisphere: the paper's 2,916 views each, fewer for the
  // symmetric ones).
  timer.Restart();
  std::vector<ObjectModel> models = LoadObjectModels(dataset / "models", ids);
  for (ObjectModel& m : models) m.name = names[m.id];
  const size_t views = CountTrainingViews(models, synth_options.camera, training);
  std::shared_ptr<const TemplateDb> db;
  {
    ProgressBar bar("train", views, !f.common.quiet);
    db = std::make_shared<const TemplateDb>(TrainTemplateDb(
        models, synth_options.camera, training, hashing, [&](size_t n) { bar.Advance(n); }));
    bar.Finish();
  }
  const fs::path db_path = out / "templates.db";
  SaveTemplateDb(db_path, *db);
  Say("demo: trained %zu templates of %zu objects in %.1f s -> %s\n", db->templates.size(),
      models.size(), timer.ElapsedMs() / 1000, db_path.c_str());

  // 3. Evaluation of detection + PSO refinement on every frame (the runner of `cascade eval`).
  timer.Restart();
  batch.dataset = dataset;
  batch.out = out / "eval";
  batch.progress = !f.common.quiet;
  batch.templates_name = db_path.filename().string();
  const BatchSummary s = RunBatchEvaluation(batch, db, models, options);
  Say("demo: evaluated %d frames (%d failed) with %s refinement in %.1f s "
      "(detection %.0f ms per frame) -> %s\n",
      s.images, s.images_failed, options.refine == RefineMode::kPsoCeres ? "pso+ceres" : "pso",
      timer.ElapsedMs() / 1000, s.mean_detect_ms, batch.out.c_str());
  PrintRecognitionTable(s.recognition, batch.eval.km_highlight, names);
  Say("\n  detections %d: precision %s, %.2f false positives per frame; BOP'19 AR %s "
      "(VSD %s, MSSD %s, MSPD %s)\n",
      s.detections, Percent(s.precision).c_str(), s.false_positives_per_image,
      Percent(s.bop.ar).c_str(), Percent(s.bop.recall_vsd).c_str(),
      Percent(s.bop.recall_mssd).c_str(), Percent(s.bop.recall_mspd).c_str());

  // 4. One frame as a frame folder, and its overlay: ground truth (white, thick, so that it shows
  // around a detection on top of it) and the detections the evaluation found in it (green), with
  // their pose errors.
  const BopDataset bop(dataset);
  const int scene_id = bop.SceneIds().front();
  const SceneData scene = bop.ReadScene(scene_id);
  const int im_id = scene.cameras.begin()->first;
  const RgbdFrame frame = bop.LoadFrame(scene_id, im_id, scene);
  const fs::path frame_dir = out / "frame";
  WriteFrameFolder(frame_dir, frame);
  std::vector<PoseEstimate> detections;
  for (const PoseEstimate& e : ReadResultsCsv(s.results_csv))
    if (e.scene_id == scene_id && e.im_id == im_id) detections.push_back(e);
  std::sort(detections.begin(), detections.end(),
            [](const PoseEstimate& a, const PoseEstimate& b) { return a.score > b.score; });
  Renderer renderer;
  std::map<int, int> render_index;
  std::map<int, EvalModel> eval_models;
  for (const ObjectModel& m : models) {
    render_index[m.id] = renderer.AddModel(m);
    eval_models.emplace(m.id, EvalModel(m, batch.eval.max_model_points));
  }
  const std::vector<GtInstance>& gts = scene.gt.at(im_id);
  cv::Mat overlay = frame.rgb.clone();
  for (const GtInstance& gt : gts) {
    if (!render_index.count(gt.obj_id)) continue;
    DrawPoseContour(overlay, renderer, render_index.at(gt.obj_id), gt.cam_from_model, frame.camera,
                    cv::Scalar(255, 255, 255), "", /*thickness=*/5);
  }
  Say("\nDetections in scene %d, image %d (the overlay):\n  %5s %7s %14s\n", scene_id, im_id, "obj",
      "score", "pose error mm");
  for (const PoseEstimate& d : detections) {
    if (!render_index.count(d.obj_id)) continue;
    const EvalModel& m = eval_models.at(d.obj_id);
    double error = kNoError;
    for (const GtInstance& gt : gts)
      if (gt.obj_id == d.obj_id)
        error = std::min(error, PoseError(m, d.cam_from_model, gt.cam_from_model));
    char label[64];
    std::snprintf(label, sizeof(label), "obj %d %.2f", d.obj_id, d.score);
    DrawPoseContour(overlay, renderer, render_index.at(d.obj_id), d.cam_from_model, frame.camera,
                    cv::Scalar(0, 220, 0), label);
    if (std::isfinite(error))
      Say("  %5d %7.3f %14.1f (%.0f %% of the diameter)\n", d.obj_id, d.score, error,
          100.0 * error / m.diameter());
    else
      Say("  %5d %7.3f %14s (not in the frame)\n", d.obj_id, d.score, "-");
  }
  if (detections.empty()) Say("  (no detections)\n");
  const fs::path overlay_path = out / "overlay.png";
  WriteImage(overlay_path, overlay);

  Say("\ndemo: done in %.1f s\n", total.ElapsedMs() / 1000);
  Say("  report:  %s\n", s.report_md.c_str());
  Say("  plot:    %s (recognition rate vs k_m)\n", s.plot_png.c_str());
  Say("  overlay: %s (frame %d/%d; ground truth white, detections green)\n", overlay_path.c_str(),
      scene_id, im_id);
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  const std::string binary = ec ? "cascade" : self.string();
  Say("demo: try it yourself:\n  %s detect --rgbd %s --templates %s --models %s "
      "--refine pso+ceres --overlay detections.png\n",
      binary.c_str(), frame_dir.c_str(), db_path.c_str(), (dataset / "models").c_str());
  Say("  %s eval --dataset %s --templates %s --refine pso+ceres --out eval_out\n", binary.c_str(),
      dataset.c_str(), db_path.c_str());
}

}  // namespace

CASCADE_REGISTER_COMMAND(demo, 50) {
  auto flags = std::make_shared<DemoFlags>();
  CLI::App* sub = app.add_subcommand(
      "demo",
      "The main job on the embedded parts: synthesise a BOP-style dataset, train templates, "
      "evaluate detection with PSO refinement and the Ceres polish on every frame, print the "
      "recognition rate at "
      "k_m = 0.1 (paper Table I) and write a report, a plot and an overlay");
  sub->footer(
      "Outputs under --out: dataset/ (BOP format), templates.db, eval/ (report.md, "
      "recognition.md/.csv, recognition_vs_km.png, errors.csv, timing.csv, the BOP results CSV), "
      "frame/ (one frame folder for `cascade detect`) and overlay.png (ground truth white, "
      "detections green). --config FILE reads the training, hashing, scales, prefilter, verify, "
      "nms, detect, pso, noise and eval sections (refine none becomes pso+ceres); the scene layout "
      "is "
      "fixed: upright parts, camera 550-850 mm away, at most 30 % occlusion. --seed sets the "
      "scenes and the PSO. The defaults take about 3 minutes on 2 cores.");
  sub->add_option("--out", flags->out, "output folder")->capture_default_str();
  sub->add_option("--objects", flags->objects, "comma-separated default part ids (1..10)")
      ->capture_default_str();
  sub->add_option("--frames", flags->frames,
                  "frames to synthesise and evaluate, in scenes of up to 10 frames (rounded up to "
                  "a multiple of the number of scenes)")
      ->capture_default_str();
  AddCommonFlags(sub, &flags->common);
  sub->callback([flags] { RunDemo(*flags); });
}

}  // namespace cascade::tools

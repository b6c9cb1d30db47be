// Detection benchmark (Hodan et al. 2015, Sec. III; the scalability claim of Fig. 6 bottom): the
// same synthetic VGA frames detected with the templates of one object (2,916 templates) and of
// eight objects (23,328 templates), per stage.
//
//   bench_detect [--frames N] [--objects 9,5,8,1,2,3,6,7] [--models DIR] [--cache DIR]
//                [--threads T] [--seed S] [--config FILE] [--quiet] [--vote-diagnostics]
//
// Objects: the embedded default parts (or the meshes of a BOP models folder given with --models);
// the first id is the one-object DB, all ids the multi-object DB. Frames: the first three ids as
// targets on a support plane with box and cylinder clutter, camera at 500-1100 mm, 30-70 deg
// elevation, Kinect-like noise (seeded). Template DBs are cached under --cache (default
// bench_cache/) and retrained when absent. Prints per-stage wall time (ms/frame), the counts of
// the paper's Fig. 2, the recall of the target instances of the loaded objects (a detection of
// the right object within 0.1 d of the true centre) and the false detections per frame, then the
// ratio of the multi-object time to the one-object time, measured in the same run. Run with
// OMP_WAIT_POLICY=passive on a shared machine. --vote-diagnostics adds, for the detections that
// found an instance, how their templates' votes came about (ExplainVote at the detection's window:
// tables the template is in, window points valid, which part of the key missed); it recomputes
// the scene features of each frame outside the timed detection.
#include <omp.h>
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bench_cli.h"
#include "core/errors.h"
#include "core/progress.h"
#include "hashing/vote.h"
#include "options/options.h"
#include "io/io.h"
#include "pipeline/pipeline.h"
#include "synth/synth.h"
#include "templatedb/templatedb.h"

using namespace cascade;
namespace fs = std::filesystem;

namespace {

double CpuMs() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

std::vector<int> ParseIds(const std::string& text) {
  std::vector<int> ids;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) ids.push_back(std::stoi(item));
  return ids;
}

struct Totals {
  std::string name;
  int frames = 0;
  StageStats sum;
  int instances = 0, found = 0, false_detections = 0;
  double cpu_ms = 0;    // process CPU time over the frames (all threads)
  VoteBreakdown votes;  // --vote-diagnostics: summed over the found instances' detections
  int explained = 0;
};

void Print(const Totals& t) {
  const double n = std::max(1, t.frames);
  const StageStats& s = t.sum;
  std::printf(
      "%-26s total %8.1f ms/frame (cpu %8.1f) | features %6.1f  prefilter %5.1f  "
      "hashing %7.1f  verify %7.1f"
      "  nms %5.1f\n",
      t.name.c_str(), s.total_ms / n, t.cpu_ms / n, s.features_ms / n, s.prefilter_ms / n,
      s.hashing_ms / n, s.verify_ms / n, s.nms_ms / n);
  std::printf(
      "%-26s windows %9.0f -> prefilter %8.0f (rejected %.1f %%) -> "
      "depth gate %8.0f -> candidates %10.0f"
      " (%.1f/window) -> verified %7.0f -> NMS %5.1f\n",
      "", s.windows / n, s.after_prefilter / n, 100.0 * s.RejectedFraction(),
      s.after_depth_gate / n, s.candidates / n,
      s.after_depth_gate ? static_cast<double>(s.candidates) / s.after_depth_gate : 0.0,
      s.verified / n, s.after_nms / n);
  std::printf("%-26s rejected by test", "");
  for (const VerifyTest test : kVerifyTestOrder)
    std::printf(" %s %.0f", ToString(test), s.rejected[test] / n);
  std::printf(" (per frame)\n");
  std::printf("%-26s recall %d/%d (%.1f %%), false detections %.2f/frame\n", "", t.found,
              t.instances, t.instances ? 100.0 * t.found / t.instances : 0.0,
              t.false_detections / n);
  if (t.explained > 0) {
    const VoteBreakdown& v = t.votes;
    const double e = t.explained;
    std::printf(
        "%-26s votes of the %d found: template in %.1f tables, window valid in %.1f, key agrees "
        "in %.1f (misses: d2 %.1f, d3 %.1f, normals %.1f); a point's normal misses %.1f %%\n",
        "", t.explained, v.tables / e, v.window_valid / e, v.votes / e, v.depth2_misses / e,
        v.depth3_misses / e, v.normal_misses / e,
        v.points ? 100.0 * v.point_normal_misses / v.points : 0.0);
  }
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 10;
  std::string objects_text = "9,5,8,1,2,3,6,7";
  fs::path models_dir, cache = "bench_cache", config_path;
  int threads = 2;
  uint64_t seed = 7;
  bool quiet = false, vote_diagnostics = false;
  CLI::App app{"Detection benchmark: one object's templates against all objects' templates."};
  bench::ShowDefaults(&app);
  app.add_option("--frames", frames, "synthetic frames");
  app.add_option("--objects", objects_text, "object ids; the first is the one-object DB");
  app.add_option("--models", models_dir, "BOP models folder (default: the embedded parts)");
  app.add_option("--cache", cache, "folder of the cached template DBs");
  app.add_option("--threads", threads, "OpenMP threads")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "seed of the synthetic frames");
  app.add_option("--config", config_path, "options file (training, hashing, detector)");
  app.add_flag("--quiet", quiet, "no progress bars");
  app.add_flag("--vote-diagnostics", vote_diagnostics,
               "explain the hashing votes of the detections that found an instance");
  if (const int code = bench::ParseFlags(&app, argc, argv); code >= 0) return code;
  omp_set_num_threads(threads);
  try {
    const std::vector<int> ids = ParseIds(objects_text);
    if (ids.empty()) throw InputError("--objects: no ids");
    std::vector<ObjectModel> models;
    if (models_dir.empty()) {
      for (ObjectModel& m : DefaultParts())
        if (std::find(ids.begin(), ids.end(), m.id) != ids.end()) models.push_back(std::move(m));
    } else {
      models = LoadObjectModels(models_dir, ids);
    }
    std::sort(models.begin(), models.end(), [&](const ObjectModel& a, const ObjectModel& b) {
      return std::find(ids.begin(), ids.end(), a.id) < std::find(ids.begin(), ids.end(), b.id);
    });
    if (models.size() != ids.size())
      throw InputError("--objects: unknown id among " + objects_text);

    CascadeOptions all;
    if (!config_path.empty()) LoadOptions(config_path, &all);
    const TrainingOptions& training = all.training;
    const HashingOptions& hashing = all.hashing;
    const DetectorOptions& options = all.detector;
    if (vote_diagnostics && options.candidates != CandidateSource::kHashing)
      throw InputError("--vote-diagnostics explains hashing votes; the config sets candidates: " +
                       ToString(options.candidates));
    const Camera camera = Camera::KinectV1();
    fs::create_directories(cache);
    const std::string tag = models_dir.empty() ? "parts" : "models";
    auto load_or_train = [&](size_t count) {
      std::string name = tag;
      for (size_t i = 0; i < count; ++i) name += "_" + std::to_string(ids[i]);
      const fs::path path = cache / (name + ".tdb");
      if (fs::exists(path)) {
        // A cached DB of another format version or other training options is retrained.
        try {
          auto db = std::make_shared<TemplateDb>(LoadTemplateDb(path));
          if (TrainedWith(*db, training, hashing)) return db;
          std::fprintf(stderr, "%s: trained with other options; retraining\n", path.c_str());
        } catch (const InputError& e) {
          std::fprintf(stderr, "%s; retraining\n", e.what());
        }
      }
      Timer timer;
      const std::vector<ObjectModel> chosen(models.begin(), models.begin() + count);
      auto db = std::make_shared<TemplateDb>(TrainTemplateDb(chosen, camera, training, hashing));
      SaveTemplateDb(path, *db);
      std::fprintf(stderr, "trained %zu templates of %zu object(s) in %.1f s -> %s\n",
                   db->templates.size(), count, timer.ElapsedMs() / 1000, path.c_str());
      return db;
    };
    const auto db_one = load_or_train(1);
    const auto db_all = load_or_train(ids.size());

    // Frames.
    SynthOptions so = BenchScenePreset(
        std::vector<int>(ids.begin(), ids.begin() + std::min<size_t>(3, ids.size())), seed);
    so.models_dir = models_dir;
    Synthesizer synth(so);
    std::vector<SynthFrame> synth_frames;
    for (int i = 0; i < frames; ++i) {
      const SynthScene scene = synth.MakeScene(i);
      synth_frames.push_back(synth.RenderFrame(scene, 0));
    }

    struct Run {
      std::string name;
      std::shared_ptr<TemplateDb> db;
    };
    const std::vector<Run> runs = {
        {"1 object (" + std::to_string(db_one->templates.size()) + " tpl)", db_one},
        {std::to_string(ids.size()) + " objects (" + std::to_string(db_all->templates.size()) +
             " tpl)",
         db_all}};
    std::vector<Totals> totals;
    for (const Run& run : runs) {
      std::vector<ObjectModel> loaded;
      for (const ObjectEntry& e : run.db->objects)
        for (const ObjectModel& m : models)
          if (m.id == e.obj_id) loaded.push_back(m);
      DetectorOptions o = options;
      o.refine = RefineMode::kNone;
      Detector detector(run.db, loaded, o);
      // --vote-diagnostics: the DB's grid.
      const std::vector<cv::Point> grid_points =
          GridPoints(run.db->training.template_size, run.db->training.grid_size);
      Totals t;
      t.name = run.name;
      // One warm-up frame (page faults, thread start-up), not counted.
      detector.Detect(
          RgbdFrame{synth_frames[0].rgb, synth_frames[0].depth, synth_frames[0].camera, "warm-up"});
      ProgressBar bar(run.name, synth_frames.size(), !quiet);
      for (const SynthFrame& f : synth_frames) {
        RgbdFrame frame{f.rgb, f.depth, f.camera, "frame"};
        const double cpu_start = CpuMs();
        const DetectionOutput out = detector.Detect(frame);
        t.cpu_ms += CpuMs() - cpu_start;
        ++t.frames;
        t.sum += out.stats;
        std::vector<bool> used(out.detections.size(), false);
        SceneFeatures scene;
        if (vote_diagnostics)
          scene = ComputeSceneFeatures(frame, run.db->training.normals, run.db->training.gradients,
                                       {}, o.vote.normal_probe_margin);
        for (size_t g = 0; g < f.gt.size(); ++g) {
          const GtInstance& gt = f.gt[g];
          const ObjectEntry* e = run.db->FindObject(gt.obj_id);
          if (e == nullptr || !f.is_target[g]) continue;
          ++t.instances;
          const Eigen::Vector3d c = gt.cam_from_model * e->center;
          for (size_t k = 0; k < out.detections.size(); ++k) {
            const Detection& d = out.detections[k];
            if (used[k] || d.obj_id != gt.obj_id) continue;
            if ((d.cam_from_model * e->center - c).norm() < 0.1 * e->diameter) {
              used[k] = true;
              ++t.found;
              if (vote_diagnostics) {
                std::vector<GridSample> grid;
                SampleWindowGrid(scene, d.window, grid_points, run.db->training.grid_size, &grid);
                t.votes += ExplainVote(run.db->tables, grid, run.db->templates[d.template_id].grid,
                                       run.db->hashing, o.vote);
                ++t.explained;
              }
              break;
            }
          }
        }
        for (size_t k = 0; k < out.detections.size(); ++k) {
          if (used[k]) continue;
          // Unmatched: a false detection unless it sits on an instance that is
          // not a target (too occluded) or was already matched by another
          // detection.
          bool near_instance = false;
          for (const GtInstance& gt : f.gt) {
            const ObjectEntry* e = run.db->FindObject(gt.obj_id);
            if (e && gt.obj_id == out.detections[k].obj_id &&
                (out.detections[k].cam_from_model * e->center - gt.cam_from_model * e->center)
                        .norm() < 0.1 * e->diameter)
              near_instance = true;
          }
          if (!near_instance) ++t.false_detections;
        }
        bar.Advance();
      }
      totals.push_back(t);
    }
    std::printf("bench_detect: %d VGA frames, %d threads, objects %s (%s)\n", frames, threads,
                objects_text.c_str(), models_dir.empty() ? "default parts" : models_dir.c_str());
    for (const Totals& t : totals) Print(t);
    const double t1 = totals[0].sum.total_ms / std::max(1, totals[0].frames);
    const double t8 = totals[1].sum.total_ms / std::max(1, totals[1].frames);
    std::printf("ratio %zu objects / 1 object: %.2fx wall, %.2fx cpu (templates x%.1f)\n",
                ids.size(), t8 / t1, totals[1].cpu_ms / std::max(1e-9, totals[0].cpu_ms),
                static_cast<double>(db_all->templates.size()) / db_one->templates.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_detect: %s\n", e.what());
    return 2;
  }
  return 0;
}

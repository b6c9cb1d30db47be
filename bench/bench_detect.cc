// Detection benchmark (Hodan et al. 2015, Sec. III; the scalability claim of Fig. 6 bottom): the
// same synthetic VGA frames detected with the templates of one object and of eight objects, per
// stage, for both view sets (the whole sphere, the default, and the LINEMOD hemisphere) and on
// both kinds of frames (targets lying on any face, and upright).
//
//   bench_detect [--frames N] [--objects 9,5,8,1,2,3,6,7] [--models DIR] [--cache DIR]
//                [--views both|sphere|hemisphere] [--poses both|any|upright]
//                [--threads T] [--seed S] [--config FILE] [--quiet] [--vote-diagnostics]
//
// Objects: the embedded default parts (or the meshes of a BOP models folder given with --models);
// the first id is the one-object DB, all ids the multi-object DB. Frames: the first three ids as
// targets on a support plane with box and cylinder clutter, camera at 500-1100 mm, 30-70 deg
// elevation, Kinect-like noise (seeded). Template DBs are cached under --cache (default
// bench_cache/) and retrained when absent. Prints per-stage wall time (ms/frame), the counts of
// the paper's Fig. 2, the recall of the target instances of the loaded objects (a detection of
// the right object within 0.1 d of the true centre) and the false detections per frame, then the
// ratios of the multi-object time to the one-object time and of the sphere's to the hemisphere's,
// measured in the same run. The config's training.viewpoints are replaced by the view set. Run with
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
#include "io/io.h"
#include "options/options.h"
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
  std::string views_text = "both", poses_text = "both";
  CLI::App app{"Detection benchmark: one object's templates against all objects' templates."};
  bench::ShowDefaults(&app);
  app.add_option("--frames", frames, "synthetic frames");
  app.add_option("--objects", objects_text, "object ids; the first is the one-object DB");
  app.add_option("--models", models_dir, "BOP models folder (default: the embedded parts)");
  app.add_option("--cache", cache, "folder of the cached template DBs");
  app.add_option("--threads", threads, "OpenMP threads")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "seed of the synthetic frames");
  app.add_option("--config", config_path, "options file (training, hashing, detector)");
  app.add_option("--views", views_text, "template view sets: sphere, hemisphere or both")
      ->check(CLI::IsMember({"both", "sphere", "hemisphere"}));
  app.add_option("--poses", poses_text, "frames: targets on any face, upright, or both")
      ->check(CLI::IsMember({"both", "any", "upright"}));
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
    const HashingOptions& hashing = all.hashing;
    const DetectorOptions& options = all.detector;
    if (vote_diagnostics && options.candidates != CandidateSource::kHashing)
      throw InputError("--vote-diagnostics explains hashing votes; the config sets candidates: " +
                       ToString(options.candidates));
    const Camera camera = Camera::KinectV1();
    fs::create_directories(cache);
    const std::string tag = models_dir.empty() ? "parts" : "models";
    auto load_or_train = [&](size_t count, const std::string& views) {
      TrainingOptions training = all.training;
      training.viewpoints = ParseViewPreset(views, "--views");
      std::string name = tag + "_" + views;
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
    std::vector<std::string> view_sets;
    if (views_text != "hemisphere") view_sets.push_back("sphere");
    if (views_text != "sphere") view_sets.push_back("hemisphere");
    struct Run {
      std::string name;
      std::string views;
      size_t objects = 0;
      std::shared_ptr<TemplateDb> db;
    };
    std::vector<Run> runs;
    for (const std::string& views : view_sets) {
      for (const size_t count : {size_t{1}, ids.size()}) {
        auto db = load_or_train(count, views);
        runs.push_back({views + ", " + std::to_string(count) + " object" + (count == 1 ? "" : "s") +
                            " (" + std::to_string(db->templates.size()) + " tpl)",
                        views, count, db});
      }
    }

    // Frames: the same scenes with the targets on any face and upright.
    struct FrameSet {
      std::string name;
      std::vector<SynthFrame> frames;
    };
    std::vector<FrameSet> frame_sets;
    for (const bool upright : {false, true}) {
      if ((upright && poses_text == "any") || (!upright && poses_text == "upright")) continue;
      SynthOptions so = BenchScenePreset(
          std::vector<int>(ids.begin(), ids.begin() + std::min<size_t>(3, ids.size())), seed);
      so.models_dir = models_dir;
      so.upright = upright;
      Synthesizer synth(so);
      FrameSet set{upright ? "upright" : "any pose", {}};
      for (int i = 0; i < frames; ++i) {
        const SynthScene scene = synth.MakeScene(i);
        set.frames.push_back(synth.RenderFrame(scene, 0));
      }
      frame_sets.push_back(std::move(set));
    }

    std::printf("bench_detect: %d VGA frames per set, %d threads, objects %s (%s)\n", frames,
                threads, objects_text.c_str(),
                models_dir.empty() ? "default parts" : models_dir.c_str());
    for (const FrameSet& set : frame_sets) {
      const std::vector<SynthFrame>& synth_frames = set.frames;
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
        detector.Detect(RgbdFrame{synth_frames[0].rgb, synth_frames[0].depth,
                                  synth_frames[0].camera, "warm-up"});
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
            scene =
                ComputeSceneFeatures(frame, run.db->training.normals, run.db->training.gradients,
                                     {}, o.vote.normal_probe_margin, o.normals_along_rays);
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
                  t.votes +=
                      ExplainVote(run.db->tables, grid, run.db->templates[d.template_id].grid,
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
      std::printf("\n%s frames:\n", set.name.c_str());
      for (const Totals& t : totals) Print(t);
      auto per_frame = [](const Totals& t) { return t.sum.total_ms / std::max(1, t.frames); };
      auto vote_us = [](const Totals& t) {
        return t.sum.after_depth_gate ? 1000.0 * t.sum.hashing_ms / t.sum.after_depth_gate : 0.0;
      };
      for (size_t r = 0; r + 1 < runs.size(); r += 2) {
        std::printf(
            "%s, %s: ratio %zu objects / 1 object: %.2fx wall, %.2fx cpu (templates x%.1f)\n",
            set.name.c_str(), runs[r].views.c_str(), ids.size(),
            per_frame(totals[r + 1]) / per_frame(totals[r]),
            totals[r + 1].cpu_ms / std::max(1e-9, totals[r].cpu_ms),
            static_cast<double>(runs[r + 1].db->templates.size()) / runs[r].db->templates.size());
      }
      for (size_t r = 0; r < runs.size(); ++r) {
        std::printf("%s, %s: vote %.2f us per voting window, %.1f candidates per voting window\n",
                    set.name.c_str(), runs[r].name.c_str(), vote_us(totals[r]),
                    totals[r].sum.after_depth_gate ? static_cast<double>(totals[r].sum.candidates) /
                                                         totals[r].sum.after_depth_gate
                                                   : 0.0);
      }
      if (runs.size() == 4) {
        for (size_t r = 0; r < 2; ++r) {
          std::printf(
              "%s: sphere / hemisphere, %zu object%s: %.2fx wall (templates x%.1f)\n",
              set.name.c_str(), runs[r].objects, runs[r].objects == 1 ? "" : "s",
              per_frame(totals[r]) / per_frame(totals[r + 2]),
              static_cast<double>(runs[r].db->templates.size()) / runs[r + 2].db->templates.size());
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_detect: %s\n", e.what());
    return 2;
  }
  return 0;
}

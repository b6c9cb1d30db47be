// Real-data benchmark: the full detector (hashing candidates, verification, NMS, refinement) on
// real sensor frames, with the templates of the eight LM-O objects and with the cat's alone.
//
//   bench_real [--data DIR] [--models DIR] [--cache DIR] [--out DIR] [--config FILE]
//              [--threads N] [--seed S] [--refine none|pso|pso+ceres] [--quiet]
//
// Frames: every frame folder (rgb.png, depth.png, camera.json) under --data (default
// ../shared/data/real, see its README.md): lm_cat0 (LINEMOD, the cat annotated in
// scene_gt.json) and the IC-BIN frames icbin/scene{1,2}_{0,1,2}, where no LM-O object stands,
// so every detection there is false. On lm_cat0 only the cat is annotated (other LINEMOD
// objects stand there unannotated), so only the cat's detections are scored there.
//
// Templates: trained for the camera `cascade train` uses by default (camera.json next to the
// models folder, else Kinect v1); the detector scales the windows by the focal ratio of each
// frame's camera to it. The DBs are cached under --cache and retrained when absent or trained
// with other options or another camera.
//
// Per frame and configuration one row: detections, true and false ones, the time of each stage
// (StageStats), the pre-filter pass rate (after_prefilter / windows) and the candidates per
// voting window (candidates / after_depth_gate); then a summary per configuration: false
// detections per frame on IC-BIN (scene 1 and scene 2), whether the cat was found (ADD below
// 0.1 x diameter; the cat is not symmetric), its ADD, and the cat detections beyond the matched
// one. Writes <out>/bench_real.csv and one overlay PNG per frame and configuration (each
// detection's silhouette contour with object id and score, the ground truth in white). Each
// configuration detects the first frame once before the timed frames (warm-up). Run with
// OMP_WAIT_POLICY=passive on a shared machine.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "bench_cli.h"
#include "core/errors.h"
#include "core/progress.h"
#include "eval/eval.h"
#include "io/io.h"
#include "options/options.h"
#include "pipeline/pipeline.h"
#include "render/render.h"
#include "templatedb/templatedb.h"

using namespace cascade;
namespace fs = std::filesystem;

namespace {

constexpr int kCatId = 6;
const std::vector<int> kLmoIds = {1, 5, 6, 8, 9, 10, 11, 12};

// Frame folders under `root` (folders holding camera.json and rgb.png), sorted by name.
std::vector<fs::path> FindFrameFolders(const fs::path& root) {
  std::vector<fs::path> dirs;
  if (fs::exists(root / "camera.json") && fs::exists(root / "rgb.png")) dirs.push_back(root);
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (!entry.is_directory()) continue;
    if (fs::exists(entry.path() / "camera.json") && fs::exists(entry.path() / "rgb.png"))
      dirs.push_back(entry.path());
  }
  std::sort(dirs.begin(), dirs.end());
  return dirs;
}

// The instances of image 0 of a frame folder's scene_gt.json (BOP format: cam_R_m2c row-major,
// cam_t_m2c in mm); empty when the folder has none.
std::vector<GtInstance> ReadFrameGt(const fs::path& dir) {
  const fs::path path = dir / "scene_gt.json";
  std::vector<GtInstance> gt;
  if (!fs::exists(path)) return gt;
  cv::FileStorage file(path.string(), cv::FileStorage::READ | cv::FileStorage::FORMAT_JSON);
  CASCADE_INPUT_CHECK(file.isOpened(), path.string() << ": cannot be read as JSON");
  const cv::FileNode list = file["0"];
  CASCADE_INPUT_CHECK(list.isSeq(), path.string() << ": key '0' must be a list of instances");
  for (const cv::FileNode& e : list) {
    std::vector<double> r, t;
    e["cam_R_m2c"] >> r;
    e["cam_t_m2c"] >> t;
    CASCADE_INPUT_CHECK(r.size() == 9 && t.size() == 3 && !e["obj_id"].empty(),
                        path.string() << ": each instance needs obj_id, cam_R_m2c (9 numbers) "
                                         "and cam_t_m2c (3 numbers)");
    GtInstance g;
    g.obj_id = static_cast<int>(e["obj_id"]);
    g.cam_from_model = Rigid3d::FromRowMajor(r, t);
    gt.push_back(g);
  }
  return gt;
}

// Distinct colours for the detections (BGR); white is the ground truth's.
cv::Scalar DetectionColor(int i) {
  static const cv::Scalar kColors[] = {{0, 255, 0},     {0, 200, 255},  {255, 128, 0},
                                       {255, 0, 255},   {0, 0, 255},    {255, 255, 0},
                                       {128, 255, 128}, {200, 128, 255}};
  return kColors[i % 8];
}

struct Row {
  std::string config, frame;
  bool icbin = false;
  int icbin_scene = 0;    // 1 or 2 on IC-BIN frames
  bool cat_only = false;  // only the cat's detections are scored (lm_cat0, 8 objects)
  int detections = 0, true_detections = 0, false_detections = 0;
  int cat_detections = 0;  // lm_cat0: detections of the cat
  double cat_add = -1;     // lm_cat0: ADD of the matched cat detection (else of the best one)
  double cat_add_initial = -1;
  RtError cat_rt, cat_rt_initial;  // rotation (rad) and translation (mm) errors
  double cat_score = 0;
  std::string cat_refine;  // termination, generations and objective of its refinement
  bool cat_found = false;
  StageStats stats;
  std::map<int, int> per_object;  // detections per obj_id
};

double PassRate(const StageStats& s) {
  return s.windows ? static_cast<double>(s.after_prefilter) / s.windows : 0.0;
}
double CandidatesPerWindow(const StageStats& s) {
  return s.after_depth_gate ? static_cast<double>(s.candidates) / s.after_depth_gate : 0.0;
}

void PrintHeader() {
  std::printf("%-8s %-15s %4s %4s %5s %9s %9s %9s %9s %6s %8s %9s %7s %8s\n", "config", "frame",
              "det", "true", "false", "feat ms", "prefil ms", "hash ms", "verify ms", "nms ms",
              "refine ms", "total ms", "pass %", "cand/win");
}

void PrintRow(const Row& r) {
  const StageStats& s = r.stats;
  char false_text[16];
  std::snprintf(false_text, sizeof(false_text), "%d%s", r.false_detections, r.cat_only ? "*" : "");
  std::printf("%-8s %-15s %4d %4d %5s %9.1f %9.1f %9.1f %9.1f %6.1f %8.1f %9.1f %7.2f %8.1f\n",
              r.config.c_str(), r.frame.c_str(), r.detections, r.true_detections, false_text,
              s.features_ms, s.prefilter_ms, s.hashing_ms, s.verify_ms, s.nms_ms, s.refine_ms,
              s.total_ms, 100.0 * PassRate(s), CandidatesPerWindow(s));
}

std::string CsvRow(const Row& r) {
  const StageStats& s = r.stats;
  char add[32] = "";
  if (r.cat_add >= 0) std::snprintf(add, sizeof(add), "%.2f", r.cat_add);
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "%s,%s,%d,%d,%d,%s,%.2f,%.2f,%.2f,%.2f,%.2f,%.2f,%.2f,%lld,%lld,%lld,%lld,%lld,"
                "%lld,%.5f,%.2f,%s",
                r.config.c_str(), r.frame.c_str(), r.detections, r.true_detections,
                r.false_detections, r.cat_only ? "cat" : "all", s.features_ms, s.prefilter_ms,
                s.hashing_ms, s.verify_ms, s.nms_ms, s.refine_ms, s.total_ms, s.windows,
                s.after_prefilter, s.after_depth_gate, s.candidates, s.verified, s.after_nms,
                PassRate(s), CandidatesPerWindow(s), add);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path data_dir, models_dir, cache = "bench_cache", out_dir = "bench_real_out", config_path;
  int threads = 2;
  uint64_t seed = 1;
  bool quiet = false;
  std::string refine_text = "pso+ceres";
  CLI::App app{
      "Real-data benchmark: the detector on real RGB-D frames, 8 LM-O objects and the cat."};
  bench::ShowDefaults(&app);
  app.add_option(
      "--data", data_dir,
      "folder of frame folders (default: ../shared/data/real or ../../shared/data/real)");
  app.add_option("--models", models_dir,
                 "LM-O models folder (default: ../shared/data/lmo/models or "
                 "../../shared/data/lmo/models)");
  app.add_option("--cache", cache, "folder of the cached template DBs");
  app.add_option("--out", out_dir, "folder of the overlays and bench_real.csv");
  app.add_option("--config", config_path, "options file (training, hashing, detector, pso)");
  app.add_option("--threads", threads, "OpenMP threads")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "seed of the PSO refinement");
  app.add_option("--refine", refine_text, "pose refinement")
      ->check(CLI::IsMember({"none", "pso", "pso+ceres"}));
  app.add_flag("--quiet", quiet, "no progress bars");
  if (const int code = bench::ParseFlags(&app, argc, argv); code >= 0) return code;
  omp_set_num_threads(threads);
  try {
    if (data_dir.empty())
      data_dir = bench::FirstExisting({"../shared/data/real", "../../shared/data/real"});
    if (models_dir.empty())
      models_dir =
          bench::FirstExisting({"../shared/data/lmo/models", "../../shared/data/lmo/models"});
    CASCADE_INPUT_CHECK(!data_dir.empty() && fs::is_directory(data_dir),
                        "no real-data folder: give --data DIR");
    CASCADE_INPUT_CHECK(!models_dir.empty() && fs::is_directory(models_dir),
                        "no LM-O models folder: give --models DIR");

    CascadeOptions all;
    if (!config_path.empty()) LoadOptions(config_path, &all);
    const TrainingOptions& training = all.training;
    const HashingOptions& hashing = all.hashing;
    DetectorOptions options = all.detector;
    options.refine = ParseRefineMode(refine_text);
    options.pso.swarm.seed = seed;
    EvalOptions eval_options = all.eval;

    // The camera `cascade train` uses by default: camera.json next to the models folder, else
    // Kinect v1.
    fs::path models_norm = models_dir.lexically_normal();
    if (models_norm.filename().empty()) models_norm = models_norm.parent_path();
    const fs::path camera_file = models_norm.parent_path() / "camera.json";
    Camera camera = Camera::KinectV1();
    if (fs::exists(camera_file)) camera = ReadCameraJson(camera_file);
    camera.Check(fs::exists(camera_file) ? camera_file.string() : "Kinect v1 camera");

    const std::vector<ObjectModel> models = LoadObjectModels(models_dir, kLmoIds);
    CASCADE_INPUT_CHECK(models.size() == kLmoIds.size(), models_dir.string()
                                                             << ": expected the 8 LM-O objects");

    fs::create_directories(cache);
    auto load_or_train = [&](const std::vector<int>& ids) {
      std::string name =
          training.viewpoints.sampler == ViewSampler::kSphere ? "real_sphere" : "real_views";
      for (int id : ids) name += "_" + std::to_string(id);
      const fs::path path = cache / (name + ".tdb");
      if (fs::exists(path)) {
        // A cached DB of another format version, other training options or another camera is
        // retrained.
        try {
          auto db = std::make_shared<TemplateDb>(LoadTemplateDb(path, /*with_masks=*/false));
          const bool same_camera = std::abs(db->camera.fx() - camera.fx()) < 1e-6 &&
                                   std::abs(db->camera.fy() - camera.fy()) < 1e-6 &&
                                   std::abs(db->camera.cx() - camera.cx()) < 1e-6 &&
                                   std::abs(db->camera.cy() - camera.cy()) < 1e-6;
          if (TrainedWith(*db, training, hashing) && same_camera) return db;
          std::fprintf(stderr, "%s: trained with other options or camera; retraining\n",
                       path.c_str());
        } catch (const InputError& e) {
          std::fprintf(stderr, "%s; retraining\n", e.what());
        }
      }
      std::vector<ObjectModel> chosen;
      for (const ObjectModel& m : models)
        if (std::find(ids.begin(), ids.end(), m.id) != ids.end()) chosen.push_back(m);
      Timer timer;
      auto db = std::make_shared<TemplateDb>(TrainTemplateDb(chosen, camera, training, hashing));
      SaveTemplateDb(path, *db);
      std::fprintf(stderr, "trained %zu templates of %zu object(s) in %.1f s -> %s\n",
                   db->templates.size(), chosen.size(), timer.ElapsedMs() / 1000, path.c_str());
      return db;
    };

    // Frames and their ground truth.
    struct FrameData {
      std::string name;  // relative to the data folder
      RgbdFrame frame;
      std::vector<GtInstance> gt;
      bool icbin = false;
      int icbin_scene = 0;
    };
    std::vector<FrameData> frames;
    for (const fs::path& dir : FindFrameFolders(data_dir)) {
      FrameData f;
      f.name = fs::relative(dir, data_dir).generic_string();
      if (f.name == ".") f.name = dir.filename().string();
      f.frame = ReadFrameFolder(dir);
      f.gt = ReadFrameGt(dir);
      f.icbin = f.name.rfind("icbin/", 0) == 0;
      if (f.icbin) {
        const std::string leaf = dir.filename().string();
        if (leaf.rfind("scene", 0) == 0 && leaf.size() > 5) f.icbin_scene = leaf[5] - '0';
      }
      frames.push_back(std::move(f));
    }
    CASCADE_INPUT_CHECK(!frames.empty(), data_dir.string() << ": no frame folders");

    const EvalModel cat_eval(*std::find_if(models.begin(), models.end(),
                                           [](const ObjectModel& m) { return m.id == kCatId; }),
                             eval_options.max_model_points);
    const double add_threshold = eval_options.false_positive_km * cat_eval.diameter();

    struct Config {
      std::string name;
      std::vector<int> ids;
    };
    const std::vector<Config> configs = {{"lmo8", kLmoIds}, {"cat", {kCatId}}};
    fs::create_directories(out_dir);
    std::vector<Row> rows;
    std::vector<size_t> templates_per_config;
    for (const Config& config : configs) {
      const auto db = load_or_train(config.ids);
      templates_per_config.push_back(db->templates.size());
      std::vector<ObjectModel> loaded;
      for (const ObjectModel& m : models)
        if (db->FindObject(m.id) != nullptr) loaded.push_back(m);
      Detector detector(db, loaded, options);
      // One warm-up frame (page faults, thread start-up), not counted.
      detector.Detect(frames[0].frame);
      ProgressBar bar(config.name, frames.size(), !quiet);
      for (const FrameData& f : frames) {
        const DetectionOutput out = detector.Detect(f.frame);
        for (const std::string& w : out.warnings)
          std::fprintf(stderr, "%s: warning: %s\n", f.name.c_str(), w.c_str());
        Row r;
        r.config = config.name;
        r.frame = f.name;
        r.icbin = f.icbin;
        r.icbin_scene = f.icbin_scene;
        r.stats = out.stats;
        r.detections = static_cast<int>(out.detections.size());
        for (const Detection& d : out.detections) ++r.per_object[d.obj_id];
        const GtInstance* cat_gt = nullptr;
        for (const GtInstance& g : f.gt)
          if (g.obj_id == kCatId) cat_gt = &g;
        if (f.icbin) {
          r.false_detections = r.detections;
        } else if (cat_gt != nullptr) {
          // Only the cat is annotated: with several objects loaded only its detections are
          // scored. The matched one is the cat detection of the lowest ADD when below 0.1 d.
          r.cat_only = config.ids.size() > 1;
          int best = -1;
          double best_add = std::numeric_limits<double>::infinity();
          for (size_t k = 0; k < out.detections.size(); ++k) {
            const Detection& d = out.detections[k];
            if (d.obj_id != kCatId) continue;
            ++r.cat_detections;
            const double add = AddError(cat_eval, d.cam_from_model, cat_gt->cam_from_model);
            if (add < best_add) {
              best_add = add;
              best = static_cast<int>(k);
            }
          }
          if (best >= 0) {
            const Detection& d = out.detections[best];
            r.cat_add = best_add;
            r.cat_add_initial =
                AddError(cat_eval, d.initial_cam_from_model, cat_gt->cam_from_model);
            r.cat_score = d.score;
            r.cat_rt = RotationTranslationError(cat_eval, d.cam_from_model, cat_gt->cam_from_model);
            r.cat_rt_initial = RotationTranslationError(cat_eval, d.initial_cam_from_model,
                                                        cat_gt->cam_from_model);
            if (d.refine) {
              char buf[128];
              std::snprintf(buf, sizeof(buf), "%s after %d generations, objective %.3f -> %.3f",
                            ToString(d.refine->termination).c_str(), d.refine->generations,
                            d.refine->initial_objective, d.refine->final_objective);
              r.cat_refine = buf;
            }
            r.cat_found = best_add < add_threshold;
          }
          r.true_detections = r.cat_found ? 1 : 0;
          r.false_detections = r.cat_detections - r.true_detections;
          if (!r.cat_only)  // the cat alone: every other detection is false as well
            r.false_detections = r.detections - r.true_detections;
        } else {
          // A frame without the cat's ground truth: nothing can be scored.
          r.cat_only = true;
        }
        rows.push_back(r);

        // Overlay: the ground truth in white, 6 px wide so that it shows around a detection's
        // contour on it, then each detection, best last (on top).
        cv::Mat image = f.frame.rgb.clone();
        for (const GtInstance& g : f.gt) {
          const int index = detector.RenderIndex(g.obj_id);
          if (index >= 0)
            DrawPoseContour(image, detector.renderer(), index, g.cam_from_model, f.frame.camera,
                            cv::Scalar(255, 255, 255), "", 6);
        }
        for (int k = static_cast<int>(out.detections.size()) - 1; k >= 0; --k) {
          const Detection& d = out.detections[k];
          char label[64];
          std::snprintf(label, sizeof(label), "obj %d  %.2f", d.obj_id, d.score);
          const int index = detector.RenderIndex(d.obj_id);
          if (index >= 0)
            DrawPoseContour(image, detector.renderer(), index, d.cam_from_model, f.frame.camera,
                            DetectionColor(k), label);
        }
        std::string file = config.name + "_" + f.name;
        std::replace(file.begin(), file.end(), '/', '_');
        WriteImage(out_dir / (file + ".png"), image);
        bar.Advance();
      }
    }

    // The table.
    std::printf("bench_real: %zu frames from %s, %d threads, refine %s, seed %llu\n", frames.size(),
                data_dir.c_str(), threads, ToString(options.refine).c_str(),
                static_cast<unsigned long long>(seed));
    for (size_t c = 0; c < configs.size(); ++c)
      std::printf("  %-5s %zu templates of object(s)%s\n", configs[c].name.c_str(),
                  templates_per_config[c],
                  [&] {
                    std::string s;
                    for (int id : configs[c].ids) s += " " + std::to_string(id);
                    return s;
                  }()
                      .c_str());
    std::printf("  templates trained for fx %.2f fy %.2f; frames scaled by their focal ratio\n\n",
                camera.fx(), camera.fy());
    PrintHeader();
    for (const Row& r : rows) PrintRow(r);
    std::printf(
        "* lm_cat0 with 8 objects: only the cat's detections are scored (other LINEMOD objects "
        "stand there unannotated); true/false count cat detections only.\n"
        "pass %% = after_prefilter / windows; cand/win = candidates / after_depth_gate.\n");

    // Summary per configuration.
    std::printf("\nsummary (cat: ADD correct below %.1f mm = %.2f x diameter %.1f mm)\n",
                add_threshold, eval_options.false_positive_km, cat_eval.diameter());
    for (const Config& config : configs) {
      int n1 = 0, n2 = 0, f1 = 0, f2 = 0, frames_n = 0;
      double total_ms = 0, icbin_ms = 0;
      int icbin_n = 0;
      const Row* cat_row = nullptr;
      std::map<int, int> icbin_per_object;
      for (const Row& r : rows) {
        if (r.config != config.name) continue;
        if (r.icbin)
          for (const auto& [id, n] : r.per_object) icbin_per_object[id] += n;
        ++frames_n;
        total_ms += r.stats.total_ms;
        if (r.icbin) {
          ++icbin_n;
          icbin_ms += r.stats.total_ms;
          (r.icbin_scene == 1 ? n1 : n2)++;
          (r.icbin_scene == 1 ? f1 : f2) += r.false_detections;
        } else if (r.frame == "lm_cat0") {
          cat_row = &r;
        }
      }
      std::printf(
          "%-5s IC-BIN false detections/frame: scene 1 %.2f (%d frames), scene 2 %.2f (%d "
          "frames), all %.2f; time %.0f ms/frame (IC-BIN %.0f)\n",
          config.name.c_str(), n1 ? static_cast<double>(f1) / n1 : 0.0, n1,
          n2 ? static_cast<double>(f2) / n2 : 0.0, n2,
          icbin_n ? static_cast<double>(f1 + f2) / icbin_n : 0.0,
          frames_n ? total_ms / frames_n : 0.0, icbin_n ? icbin_ms / icbin_n : 0.0);
      if (!icbin_per_object.empty()) {
        std::printf("%-5s IC-BIN false detections per object (all frames):", "");
        for (const auto& [id, n] : icbin_per_object) std::printf(" obj %d: %d", id, n);
        std::printf("\n");
      }
      if (cat_row != nullptr) {
        if (cat_row->cat_add >= 0) {
          std::printf(
              "%-5s lm_cat0: cat %s, ADD %.2f mm (%.2f deg, %.2f mm; initial pose: ADD %.2f mm, "
              "%.2f deg, %.2f mm), score %.2f; cat detections %d, beyond the matched one %d; "
              "detections of all objects %d\n",
              "", cat_row->cat_found ? "found" : "NOT found", cat_row->cat_add,
              cat_row->cat_rt.rotation * 180 / M_PI, cat_row->cat_rt.translation,
              cat_row->cat_add_initial, cat_row->cat_rt_initial.rotation * 180 / M_PI,
              cat_row->cat_rt_initial.translation, cat_row->cat_score, cat_row->cat_detections,
              cat_row->cat_detections - (cat_row->cat_found ? 1 : 0), cat_row->detections);
          if (!cat_row->cat_refine.empty())
            std::printf("%-5s lm_cat0: its refinement: %s\n", "", cat_row->cat_refine.c_str());
        } else {
          std::printf("%-5s lm_cat0: cat NOT found (no cat detection); detections %d\n", "",
                      cat_row->detections);
        }
        if (config.ids.size() == 1)
          std::printf("%-5s second cat detections (cat alone): %d\n", "",
                      cat_row->cat_detections - (cat_row->cat_found ? 1 : 0));
      }
    }

    // CSV.
    std::ofstream csv(out_dir / "bench_real.csv");
    csv << "config,frame,detections,true,false,scored,features_ms,prefilter_ms,hashing_ms,"
           "verify_ms,nms_ms,refine_ms,total_ms,windows,after_prefilter,after_depth_gate,"
           "candidates,verified,after_nms,prefilter_pass_rate,candidates_per_window,cat_add_mm\n";
    for (const Row& r : rows) csv << CsvRow(r) << "\n";
    CASCADE_INPUT_CHECK(csv.good(), (out_dir / "bench_real.csv").string() << ": cannot be written");
    std::printf("\nwrote %s and %zu overlays\n", (out_dir / "bench_real.csv").c_str(), rows.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_real: %s\n", e.what());
    return 2;
  }
  return 0;
}

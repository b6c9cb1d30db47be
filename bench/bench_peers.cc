// Side-by-side benchmark of this project's cascade against cv::linemod (LINEMOD) and
// cv::ppf_match_3d (Drost PPF) from OpenCV contrib, on identical frames and objects
// (bench/peers/peers.h describes each method).
//
//   bench_peers [--dataset BOP_DIR] [--objects ids] [--out DIR] [--frames N]
//               [--scaling 1,4,8] [--scaling-frames K] [--methods cascade,cascade-pyramid,...]
//               [--models DIR] [--cache DIR] [--pyramid-radius MIN,MAX,STEP]
//               [--pyramid-inplane MIN,MAX,STEP] [--coarse] [--views hemisphere|sphere]
//               [--threads T] [--seed S] [--config FILE] [--no-isolate] [--synth-only]
//               [--quiet]
//
// Without --dataset it synthesises (once, cached under --cache) a BOP dataset of the meshes of
// --models (default ../shared/data/lmo/models, the 8 LM-O objects), all of them annotated in
// every frame, upright on a weakly textured plane with box, cylinder and part clutter, camera at
// 500-1100 mm, 30-70 deg elevation, Kinect v1 noise, seed --seed; --frames images in scenes of
// 10. Each method runs with all --objects loaded on the first --frames images (the table), and
// with the first n objects for each n of --scaling on the first --scaling-frames images (time per
// frame vs objects loaded). Every (method, n) runs in a child process of its own, so its peak
// memory is the child's ru_maxrss (training or loading, the frames and the detection);
// --no-isolate runs in this process and reports the growth of this process's peak instead.
// The cascade's and LINEMOD's templates cover the hemisphere (the frames are upright) unless
// --views sphere asks for every pose. --synth-only writes the dataset and prints its path. Outputs
// in --out: peers.csv, peers.md, scaling.png.
#include <omp.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/core/utility.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bench_cli.h"
#include "core/errors.h"
#include "io/io.h"
#include "options/options.h"
#include "peers/peers.h"
#include "synth/synth.h"

extern char** environ;

using namespace cascade;
namespace fs = std::filesystem;

namespace {

std::vector<int> ParseIds(const std::string& text) {
  std::vector<int> ids;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) ids.push_back(std::stoi(item));
  return ids;
}

std::vector<std::string> ParseList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

// Runs argv in a child process; returns its exit status and peak RSS (kB).
int Spawn(const std::vector<std::string>& args, long* peak_rss_kb) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  int status = 0;
  rusage usage{};
  if (wait4(pid, &status, 0, &usage) < 0) return -1;
  *peak_rss_kb = usage.ru_maxrss;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace

int main(int argc, char** argv) {
  fs::path dataset, out = "peers_out", models_dir = "../shared/data/lmo/models",
                    cache = "bench_cache", config_path, child_result, frame_folder;
  std::string objects_text, scaling_text = "1,4,8", methods_text, child_method,
                            radius_text = "500,1100,100", inplane_text = "0,0,10",
                            views_text = "hemisphere";
  int frames = 50, scaling_frames = 10, threads = 2, child_loaded = 0, child_frames = 0;
  uint64_t seed = 1;
  bool coarse = false, isolate = true, quiet = false, synth_only = false;
  CLI::App app{"Peers side by side: cv::linemod, PPF and the cascade on the same frames."};
  bench::ShowDefaults(&app);
  app.add_option("--dataset", dataset, "BOP dataset (default: a cached synthetic one)");
  app.add_option("--frame-folder", frame_folder,
                 "one frame folder (rgb.png, depth.png, camera.json and BOP's scene_gt.json, as "
                 "../shared/data/real/lm_cat0), made into a one-image BOP dataset under --cache "
                 "with the --models meshes");
  app.add_option("--objects", objects_text, "object ids (default: every model)");
  app.add_option("--out", out, "output folder: peers.csv, peers.md, plot");
  app.add_option("--frames", frames, "frames of the table");
  app.add_option("--scaling", scaling_text, "numbers of loaded objects for the time per frame");
  app.add_option("--scaling-frames", scaling_frames, "frames per number of loaded objects");
  app.add_option("--methods", methods_text, "methods to run (default: all)");
  app.add_option("--models", models_dir, "BOP models folder");
  app.add_option("--cache", cache, "folder of the cached dataset, DBs and pyramids");
  app.add_option("--pyramid-radius", radius_text, "pyramid radius grid MIN,MAX,STEP (mm)");
  app.add_option("--pyramid-inplane", inplane_text, "pyramid in-plane grid MIN,MAX,STEP (deg)");
  app.add_flag("--coarse", coarse, "coarse view and pyramid grids (quick runs)");
  app.add_option("--views", views_text,
                 "views of the cascade's and LINEMOD's templates: hemisphere (the upright "
                 "frames' poses) or sphere (every pose)")
      ->check(CLI::IsMember({"hemisphere", "sphere"}));
  app.add_option("--threads", threads, "OpenMP and OpenCV threads")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "seed of the synthetic dataset");
  app.add_option("--config", config_path, "options file (training, hashing, detector)");
  bool no_isolate = false;
  app.add_flag("--no-isolate", no_isolate, "run every method in this process");
  app.add_flag("--quiet", quiet, "no progress bars");
  app.add_flag("--synth-only", synth_only, "write the dataset, print its path and stop");
  // A child process's job (isolation); not for users.
  app.add_option("--child", child_method)->group("");
  app.add_option("--child-loaded", child_loaded)->group("");
  app.add_option("--child-frames", child_frames)->group("");
  app.add_option("--child-result", child_result)->group("");
  if (const int code = bench::ParseFlags(&app, argc, argv); code >= 0) return code;
  isolate = !no_isolate;
  omp_set_num_threads(threads);
  cv::setNumThreads(threads);
  try {
    // A frame folder becomes a BOP dataset of one image (its scene_gt.json is the ground truth);
    // a child process gets that dataset's path.
    const bool child = !child_method.empty();
    if (!frame_folder.empty() && !child) {
      CASCADE_INPUT_CHECK(dataset.empty(), "--frame-folder and --dataset exclude each other");
      const RgbdFrame frame = ReadFrameFolder(frame_folder);
      CASCADE_INPUT_CHECK(fs::exists(frame_folder / "scene_gt.json"),
                          (frame_folder / "scene_gt.json").string()
                              << ": missing (the ground truth)");
      dataset = cache / ("frame_" + frame_folder.filename().string());
      const fs::path scene = dataset / "test" / "000000";
      {
        fs::remove_all(dataset);
        fs::create_directories(scene / "rgb");
        fs::create_directories(scene / "depth");
        fs::copy_file(frame_folder / "rgb.png", scene / "rgb" / "000000.png");
        fs::copy_file(frame_folder / "depth.png", scene / "depth" / "000000.png");
        fs::copy_file(frame_folder / "scene_gt.json", scene / "scene_gt.json");
        WriteSceneCamera(scene / "scene_camera.json", {{0, frame.camera}});
        CASCADE_INPUT_CHECK(fs::is_directory(models_dir),
                            models_dir.string() << ": models folder not found (give --models)");
        fs::create_directory_symlink(fs::absolute(models_dir), dataset / "models");
      }
    }
    // Objects and their models.
    const fs::path models_path = dataset.empty() ? models_dir : dataset / "models";
    std::vector<ObjectModel> models = LoadObjectModels(models_path, ParseIds(objects_text));
    std::vector<int> ids = ParseIds(objects_text);
    if (ids.empty())
      for (const ObjectModel& m : models) ids.push_back(m.id);
    std::sort(models.begin(), models.end(), [&](const ObjectModel& a, const ObjectModel& b) {
      return std::find(ids.begin(), ids.end(), a.id) < std::find(ids.begin(), ids.end(), b.id);
    });
    if (models.size() != ids.size()) throw InputError("--objects: unknown id in " + objects_text);

    PeerOptions options;
    options.training.viewpoints = ParseViewPreset(views_text, "--views");
    if (views_text == "sphere") options.cache_tag = "sphere";
    options.cache = cache;
    options.progress = !quiet;
    if (coarse) {
      ViewpointOptions& v = options.training.viewpoints;
      v.view_step = v.azimuth_step = v.elevation_step = v.inplane_step = 40 * M_PI / 180;
      options.pyramid.grid.latitude_step = 15 * M_PI / 180;
      options.pyramid.grid.longitude_step = 30 * M_PI / 180;
      options.cache_tag = views_text == "sphere" ? "sphere_coarse" : "coarse";
    }
    {
      const std::vector<int> r = ParseIds(radius_text);
      if (r.size() != 3) throw InputError("--pyramid-radius: MIN,MAX,STEP in mm");
      options.pyramid.grid.radius_min = r[0];
      options.pyramid.grid.radius_max = r[1];
      options.pyramid.grid.radius_step = r[2];
      // The pyramid's optional 4th dimension, the in-plane angle (degrees; min = max: none).
      const std::vector<int> a = ParseIds(inplane_text);
      if (a.size() != 3 || a[0] > a[1] || a[2] <= 0)
        throw InputError("--pyramid-inplane: MIN,MAX,STEP in degrees, MIN <= MAX, STEP > 0");
      options.pyramid.grid.inplane_min = a[0] * M_PI / 180;
      options.pyramid.grid.inplane_max = a[1] * M_PI / 180;
      options.pyramid.grid.inplane_step = a[2] * M_PI / 180;
    }
    if (!config_path.empty()) {
      CascadeOptions all;
      all.training = options.training;
      all.hashing = options.hashing;
      all.detector = options.detector;
      LoadOptions(config_path, &all);
      options.training = all.training;
      options.hashing = all.hashing;
      options.detector = all.detector;
      options.pso = options.detector.pso;
    }

    // Frames: the given dataset or the cached synthetic one.
    if (dataset.empty()) {
      std::ostringstream name;
      name << "peers_synth_s" << seed << "_f" << frames;
      for (int id : ids) name << "_" << id;
      dataset = cache / name.str();
      if (!child && !fs::exists(dataset / "test_targets_bop19.json")) {
        SynthOptions so = BenchScenePreset(ids, seed, /*boxes=*/2, /*cylinders=*/1, 0.4);
        so.models_dir = models_dir;
        so.frames_per_scene = std::min(frames, 10);
        so.num_scenes = (frames + so.frames_per_scene - 1) / so.frames_per_scene;
        so.distractor_parts = 2;
        so.texture_contrast = 0.1;  // weak texture, as bench_pyramid
        so.progress = !quiet;
        Synthesizer synth(so);
        fs::remove_all(dataset);
        synth.WriteDataset(dataset);
      }
    }
    if (synth_only) {
      std::printf("%s\n", dataset.c_str());
      return 0;
    }

    if (child) {
      const std::vector<PeerFrame> f = LoadPeerFrames(dataset, ids, child_frames);
      const std::vector<ObjectModel> loaded(models.begin(), models.begin() + child_loaded);
      const std::vector<PeerRun> runs =
          RunPeerMethod(ParsePeerMethod(child_method), loaded, f, options);
      std::ofstream file(child_result);
      for (const PeerRun& r : runs) file << SerializePeerRun(r) << '\n';
      return file.good() ? 0 : 1;
    }

    std::vector<PeerMethod> methods;
    for (const std::string& m : ParseList(methods_text)) methods.push_back(ParsePeerMethod(m));
    if (methods.empty()) methods = AllPeerMethods();
    std::vector<int> counts;
    for (int n : ParseIds(scaling_text))
      if (n >= 1 && n < static_cast<int>(ids.size())) counts.push_back(n);
    counts.push_back(static_cast<int>(ids.size()));

    fs::create_directories(out);
    std::vector<PeerRun> all;
    std::vector<PeerFrame> frames_in_process;
    for (PeerMethod method : methods) {
      for (int n : counts) {
        const int nf = n == static_cast<int>(ids.size()) ? frames : scaling_frames;
        std::fprintf(stderr, "bench_peers: %s with %d object(s) on %d frame(s)\n",
                     ToString(method).c_str(), n, nf);
        std::vector<PeerRun> runs;
        if (isolate) {
          const fs::path result = out / ("run_" + ToString(method) + "_" + std::to_string(n));
          // The child gets this run's dataset (the given one, the synthetic one, or the one made
          // of --frame-folder) in place of the command line's.
          std::vector<std::string> args = {fs::canonical("/proc/self/exe").string()};
          for (int a = 1; a < argc; ++a) {
            const std::string arg = argv[a];
            if (arg == "--dataset" || arg == "--frame-folder") {
              ++a;
              continue;
            }
            if (arg.rfind("--dataset=", 0) == 0 || arg.rfind("--frame-folder=", 0) == 0) continue;
            args.push_back(arg);
          }
          for (const std::string& s :
               {std::string("--dataset"), dataset.string(), std::string("--child"),
                ToString(method), std::string("--child-loaded"), std::to_string(n),
                std::string("--child-frames"), std::to_string(nf), std::string("--child-result"),
                result.string()})
            args.push_back(s);
          long rss = 0;
          const int rc = Spawn(args, &rss);
          if (rc != 0) {
            std::fprintf(stderr, "bench_peers: %s with %d object(s) failed (exit %d)\n",
                         ToString(method).c_str(), n, rc);
            continue;
          }
          std::ifstream file(result);
          for (std::string line; std::getline(file, line);)
            if (!line.empty()) runs.push_back(ParsePeerRun(line));
          fs::remove(result);
          for (PeerRun& r : runs) r.peak_rss_kb = rss;
        } else {
          if (frames_in_process.empty()) frames_in_process = LoadPeerFrames(dataset, ids, frames);
          const std::vector<PeerFrame> f(
              frames_in_process.begin(),
              frames_in_process.begin() + std::min<size_t>(nf, frames_in_process.size()));
          const long before = PeakRssKb();
          runs = RunPeerMethod(method, {models.begin(), models.begin() + n}, f, options);
          for (PeerRun& r : runs) r.peak_rss_kb = PeakRssKb() - before;
        }
        for (const PeerRun& r : runs) {
          std::fprintf(stderr, "  %-16s %d obj: %d/%d correct (%.1f %%), %.0f ms/frame, %.0f MB\n",
                       r.method.c_str(), n, r.correct, r.targets, 100 * r.pooled, r.MsPerFrame(),
                       r.peak_rss_kb / 1024.0);
          all.push_back(r);
        }
      }
    }
    std::ostringstream note;
    note << "Dataset `" << dataset.string() << "`, objects " << objects_text
         << (objects_text.empty() ? "(all)" : "") << "; " << threads << " threads; templates "
         << (coarse ? "coarse (40 deg steps)" : "2,916 views per object")
         << " for the cascade and cv::linemod (same views, renderer and training distance); "
            "pyramid radius "
         << radius_text << " mm, in-plane " << inplane_text
         << " deg; PSO `PsoOptions::Fast()` for cascade and linemod+pso. "
         << "Recognition: ADD (ADI for symmetric objects) < 0.1 d over the targets of the loaded "
            "objects, the mean over objects and pooled. Time: wall time per frame. Peak RSS: "
         << (isolate ? "ru_maxrss of the method's own child process (setup + frames + detection)"
                     : "growth of this process's ru_maxrss during the method (in-process run)")
         << ". The ms/frame columns per loaded-object count are over the first " << scaling_frames
         << " frames.";
    WritePeerReport(out, all, note.str());
    std::cout << std::ifstream(out / "peers.md").rdbuf();
    return 0;
  } catch (const InputError& e) {
    std::fprintf(stderr, "bench_peers: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_peers: %s\n", e.what());
    return 1;
  }
}

// PSO refinement benchmark: the same synthetic detections refined by the naive configuration
// (paper: 100 particles x 100 generations, full-resolution renders of b) and by the fast
// configuration (PsoOptions::Fast()), then the fast one with the Ceres polish.
//
//   bench_pso [--detections N] [--models DIR] [--skip-naive] [--naive-every K]
//             [--noise simple|sensor|none] [--threads T] [--fast-particles P]
//             [--fast-generations G] [--fast-stall S] [--fast-samples A,B,...]
//
// Detections: an object (LM-O meshes from DIR, default <shared>/data/lmo/models when present,
// else a procedural bracket) at 600-1000 mm resting on a tilted plane, Kinect-like depth noise
// (synth/pose_trials.h; simple by default, sensor = src/synth's model), the initial
// pose perturbed by a rotation of up to 10 deg and a translation of up to 12 mm per axis, as a
// template match would leave it. Prints ms per detection (RefinePose only, wall and process CPU;
// the per-frame preparation is listed apart), the recall at 0.1 d (ADD, ADI for symmetric
// objects) and the mean ADD/ADI of PSO vs PSO+Ceres. On a shared machine run it with
// OMP_WAIT_POLICY=passive: spinning OpenMP workers cost several times the CPU under load.
#include <omp.h>
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "bench_cli.h"
#include "core/progress.h"
#include "io/io.h"
#include "pso/pso.h"
#include "synth/pose_trials.h"

using namespace cascade;

namespace {

double CpuMs() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

struct Stats {
  std::string name;
  double total_ms = 0;
  double cpu_ms = 0;
  int correct = 0;
  double error_sum = 0;
  int insufficient = 0;
  long long evaluations = 0;
  int generations = 0;
  std::vector<double> errors;
};

void Print(const Stats& s) {
  const int n = std::max<int>(1, static_cast<int>(s.errors.size()));
  std::vector<double> e = s.errors;
  std::sort(e.begin(), e.end());
  std::printf(
      "%-22s %8.2f ms/det (cpu %8.2f ms)  recall@0.1d %5.1f %%  mean err %6.2f mm  median %5.2f mm "
      " "
      "evals/det %7.1f  gens/det %5.1f  insufficient %d  (n = %d)\n",
      s.name.c_str(), s.total_ms / n, s.cpu_ms / n, 100.0 * s.correct / n, s.error_sum / n,
      e.empty() ? 0.0 : e[e.size() / 2], static_cast<double>(s.evaluations) / n,
      static_cast<double>(s.generations) / n, s.insufficient, n);
}

}  // namespace

int main(int argc, char** argv) {
  int detections = 100;
  bool skip_naive = false;
  int threads = 2;
  int naive_every = 1;
  pose_trials::Noise noise = pose_trials::Noise::kSimple;
  PsoOptions fast = PsoOptions::Fast();
  std::filesystem::path models_dir;
  std::string noise_name = "simple";
  std::vector<int> fast_samples = fast.grid_samples;
  CLI::App app{"PSO refinement benchmark: the naive and the fast configuration, then Ceres."};
  bench::ShowDefaults(&app);
  app.add_option("--detections", detections, "synthetic detections");
  app.add_option("--models", models_dir, "BOP models folder (default: LM-O when present)");
  app.add_flag("--skip-naive", skip_naive, "leave out the naive configuration");
  app.add_option("--naive-every", naive_every, "run the naive configuration on every K-th one")
      ->check(CLI::PositiveNumber);
  app.add_option("--noise", noise_name, "depth noise model")
      ->check(CLI::IsMember({"simple", "sensor", "none"}));
  app.add_option("--threads", threads, "OpenMP threads")->check(CLI::PositiveNumber);
  app.add_option("--fast-particles", fast.swarm.particles, "particles of the fast configuration");
  app.add_option("--fast-generations", fast.swarm.generations, "generations of the fast configuration");
  app.add_option("--fast-stall", fast.swarm.stall_generations,
                 "stall generations of the fast configuration");
  app.add_option("--fast-samples", fast_samples, "grid samples of the fast configuration")
      ->delimiter(',');
  if (const int code = bench::ParseFlags(&app, argc, argv); code >= 0) return code;
  noise = noise_name == "sensor"   ? pose_trials::Noise::kSensor
          : noise_name == "simple" ? pose_trials::Noise::kSimple
                                   : pose_trials::Noise::kNone;
  fast.grid_samples = fast_samples;
  omp_set_num_threads(threads);

  std::vector<ObjectModel> models;
  if (models_dir.empty()) {
    for (const char* candidate : {"../shared/data/lmo/models", "../../shared/data/lmo/models"}) {
      if (std::filesystem::exists(candidate)) {
        models_dir = candidate;
        break;
      }
    }
  }
  try {
    if (!models_dir.empty()) models = LoadObjectModels(models_dir);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "could not load %s (%s); using the procedural bracket\n",
                 models_dir.c_str(), e.what());
    models.clear();
  }
  if (models.empty()) models.push_back(pose_trials::MakeBracket());
  const char* wait_policy = std::getenv("OMP_WAIT_POLICY");
  std::printf("models: %s (%zu objects), %d detections, %d threads, OMP_WAIT_POLICY=%s\n",
              models_dir.empty() ? "procedural bracket" : models_dir.c_str(), models.size(),
              detections, threads, wait_policy ? wait_policy : "(unset)");

  Renderer renderer;
  std::vector<int> index;
  for (const auto& m : models) index.push_back(renderer.AddModel(m));
  const int plane = renderer.AddMesh(pose_trials::MakePlane(3000));

  PsoOptions naive;  // paper defaults: 100 x 100, stride 1, no early stop
  PsoOptions fast_ceres = fast;  // refined with the polish

  Stats initial, s_naive, s_fast, s_ceres, s_fast_subset;
  s_fast_subset.name = "fast (naive's subset)";
  initial.name = "initial (no refine)";
  s_naive.name = "naive 100x100 s1";
  s_fast.name = "fast";
  s_ceres.name = "fast + ceres";
  double prepare_ms = 0;
  int pso_better = 0, ceres_better = 0;
  auto summary = [&](int done) {
    std::printf("---- after %d of %d detections\n", done, detections);
    std::printf("per-frame preparation (median, normals, edges, distance transform): %.2f ms\n",
                prepare_ms / done);
    Print(initial);
    if (!skip_naive) Print(s_naive);
    Print(s_fast);
    if (!skip_naive && naive_every > 1) Print(s_fast_subset);
    Print(s_ceres);
    std::printf(
        "ceres polish vs PSO alone (same detections): mean ADD/ADI %.2f -> %.2f mm; "
        "better on %d, worse on %d of %d\n",
        s_fast.error_sum / done, s_ceres.error_sum / done, ceres_better, pso_better, done);
    if (!skip_naive && !s_naive.errors.empty()) {
      const double n = std::max<size_t>(1, s_naive.errors.size());
      std::printf(
          "speed-up fast vs naive: %.1fx; recall difference (fast - naive, same %d "
          "detections): %+.1f points\n",
          s_naive.total_ms / std::max(1e-9, s_fast_subset.total_ms), static_cast<int>(n),
          100.0 * (s_fast_subset.correct - s_naive.correct) / n);
    }
    std::fflush(stdout);
  };
  for (int k = 0; k < detections; ++k) {
    const int m = k % static_cast<int>(models.size());
    const ObjectModel& model = models[m];
    const pose_trials::Detection det = pose_trials::MakeDetection(
        renderer, index[m], plane, model, 5000 + k, 12.0, 10.0 * pose_trials::kPi / 180, noise);
    const bool symmetric = model.IsSymmetric();
    auto error = [&](const Rigid3d& pose) {
      return symmetric ? pose_trials::Adi(model.mesh, pose, det.gt)
                       : pose_trials::Add(model.mesh, pose, det.gt);
    };
    const double threshold = 0.1 * model.diameter;
    auto record = [&](Stats& s, const Rigid3d& pose, const RefineResult* r, double cpu = 0) {
      s.cpu_ms += cpu;
      const double e = error(pose);
      s.errors.push_back(e);
      s.error_sum += e;
      s.correct += e < threshold;
      if (r) {
        s.total_ms += r->time_ms;
        s.evaluations += r->evaluations;
        s.generations += r->generations;
        s.insufficient += r->termination == RefineTermination::kInsufficientData;
      }
      return e;
    };
    const Timer prep;
    const RefineScene scene = PrepareRefineScene(det.frame, fast);
    prepare_ms += prep.ElapsedMs();
    record(initial, det.initial, nullptr);
    naive.swarm.seed = fast.swarm.seed = fast_ceres.swarm.seed = k;
    if (!skip_naive && k % naive_every == 0) {
      const double c0 = CpuMs();
      const RefineResult r = RefinePose(scene, renderer, index[m], model, det.initial, naive);
      record(s_naive, r.cam_from_model, &r, CpuMs() - c0);
    }
    double c0 = CpuMs();
    const RefineResult rf = RefinePose(scene, renderer, index[m], model, det.initial, fast);
    const double cpu_fast = CpuMs() - c0;
    const double e_fast = record(s_fast, rf.cam_from_model, &rf, cpu_fast);
    if (!skip_naive && k % naive_every == 0)
      record(s_fast_subset, rf.cam_from_model, &rf, cpu_fast);
    c0 = CpuMs();
    const RefineResult rc = RefinePose(scene, renderer, index[m], model, det.initial, fast_ceres,
                                             /*polish=*/true);
    const double e_ceres = record(s_ceres, rc.cam_from_model, &rc, CpuMs() - c0);
    pso_better += e_fast < e_ceres - 1e-9;
    ceres_better += e_ceres < e_fast - 1e-9;
    if ((k + 1) % 10 == 0 && k + 1 < detections) summary(k + 1);
    if ((k + 1) % 10 == 0) {
      std::fprintf(stderr, "%d/%d  fast %.1f ms/det recall %.1f %%\n", k + 1, detections,
                   s_fast.total_ms / (k + 1), 100.0 * s_fast.correct / (k + 1));
    }
  }
  summary(detections);
  return 0;
}

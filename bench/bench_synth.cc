// Synthesis throughput: 640x480 Kinect frames with 8 target parts, clutter and sensor noise,
// written as a BOP dataset (PNG files included). Usage: bench_synth [frames] [threads] [dir]
#include <omp.h>
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "bench_cli.h"
#include "core/progress.h"
#include "synth/synth.h"

namespace {
// CPU seconds (user + system) of the process, all threads.
double CpuSeconds() {
  rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}
}  // namespace

int main(int argc, char** argv) {
  using namespace cascade;
  int frames = 40;
  int threads = 2;
  fs::path dir = fs::temp_directory_path() / "cascade_bench_synth";
  CLI::App app{"Synthesis throughput: Kinect frames with targets, clutter and sensor noise."};
  bench::ShowDefaults(&app);
  app.add_option("frames", frames, "frames (two scenes)")->check(CLI::PositiveNumber);
  app.add_option("threads", threads, "OpenMP threads")->check(CLI::PositiveNumber);
  app.add_option("dir", dir, "output folder of the dataset");
  if (const int code = bench::ParseFlags(&app, argc, argv); code >= 0) return code;
  omp_set_num_threads(threads);
  SynthOptions o;
  o.num_scenes = 2;
  o.frames_per_scene = std::max(1, frames / 2);
  o.targets_per_scene = 8;
  o.distractor_parts = 2;
  o.distractor_boxes = 3;
  o.distractor_cylinders = 2;
  o.progress = false;
  std::printf("bench_synth: %dx%d, %d targets + %d clutter per scene, noise on, %d threads\n",
              o.camera.width, o.camera.height, o.targets_per_scene,
              o.distractor_parts + o.distractor_boxes + o.distractor_cylinders, threads);

  Timer setup;
  Synthesizer synth(o);
  std::printf("  setup (parts, BVHs):          %8.1f ms\n", setup.ElapsedMs());

  // Rendering, ground truth and noise only (no files).
  SynthScene scene = synth.MakeScene(1);
  const int n = o.frames_per_scene;
  Timer render;
  double cpu0 = CpuSeconds();
  long long tries = 0;
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : tries)
  for (int i = 0; i < n; ++i) tries += synth.RenderFrame(scene, i).camera_tries;
  const double render_ms = render.ElapsedMs();
  double cpu = CpuSeconds() - cpu0;
  std::printf(
      "  frames in memory:             %8.2f frames/s wall, %6.1f ms CPU/frame (%d frames, %.1f "
      "camera tries/frame)\n",
      1000.0 * n / render_ms, 1000.0 * cpu / n, n, double(tries) / n);

  // The whole dataset, PNG files included.
  fs::remove_all(dir);
  Timer write;
  cpu0 = CpuSeconds();
  const int written = synth.WriteDataset(dir);
  const double write_ms = write.ElapsedMs();
  cpu = CpuSeconds() - cpu0;
  std::printf(
      "  dataset written (with PNGs):  %8.2f frames/s wall, %6.1f ms CPU/frame (%d frames in %.2f "
      "s)\n",
      1000.0 * written / write_ms, 1000.0 * cpu / written, written, write_ms / 1000.0);
  std::printf(
      "  CPU-bound rate on %d idle cores: %.1f frames/s (wall figures drop when the cores are "
      "shared)\n",
      threads, threads * written / std::max(cpu, 1e-9));
  fs::remove_all(dir);
  return 0;
}

// Throughput of the Embree renderer on a real LM-O mesh (the ape, obj 1) at ~600 mm in front
// of a Kinect v1 camera: 108x108 ROI renders (depth + normals + mask) of poses near the
// nominal one, with one thread and with all threads, and full 640x480 frames.
//
//   bench_render [--models DIR] [--poses N] [--repeats R]
#include <omp.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "bench_cli.h"
#include "core/camera.h"
#include "core/errors.h"
#include "io/io.h"
#include "render/render.h"

namespace {

using cascade::Camera;
using cascade::Rigid3d;

double CpuNow() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Row {
  std::string what;
  int threads = 1;
  long long renders = 0;
  long long rays = 0;
  double seconds = 0;      // wall, best of the repeats
  double cpu_seconds = 0;  // CPU time of all threads in that repeat
};

void PrintRow(const Row& r) {
  std::printf("%-36s %7d %8lld %10.3f %10.3f %10.2f %10.1f\n", r.what.c_str(), r.threads, r.renders,
              1e3 * r.seconds / r.renders, 1e3 * r.cpu_seconds / r.renders,
              r.rays / r.seconds / 1e6, r.renders / r.seconds);
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path models = "../shared/data/lmo/models";
  int num_poses = 2000;
  int repeats = 3;
  CLI::App app{"Throughput of the Embree renderer on the LM-O ape."};
  cascade::bench::ShowDefaults(&app);
  app.add_option("--models", models, "LM-O models folder");
  app.add_option("--poses", num_poses, "ROI renders per pass")->check(CLI::PositiveNumber);
  app.add_option("--repeats", repeats, "passes (the best one counts)")->check(CLI::PositiveNumber);
  if (const int code = cascade::bench::ParseFlags(&app, argc, argv); code >= 0) return code;
  const std::filesystem::path mesh_path = models / cascade::ModelFileName(1);
  if (!std::filesystem::exists(mesh_path)) {
    std::cerr << "bench_render: the ape model " << mesh_path.string()
              << " does not exist; pass the LM-O models folder with --models DIR\n";
    return 2;
  }

  cascade::Mesh mesh;
  try {
    mesh = cascade::LoadMesh(mesh_path);
  } catch (const cascade::InputError& e) {
    std::cerr << "bench_render: " << e.what() << "\n";
    return 2;
  }
  cascade::Renderer renderer;
  const double t_build = Now();
  const int model = renderer.AddMesh(mesh);
  const double build_ms = 1e3 * (Now() - t_build);

  const Camera camera = Camera::KinectV1();
  // Nominal pose: the ape seen from the front-top at 600 mm, its centre on the optical axis.
  const Eigen::Matrix3d r0 = (Eigen::AngleAxisd(2.3, Eigen::Vector3d::UnitX()) *
                              Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()))
                                 .toRotationMatrix();
  const Rigid3d nominal(r0, Eigen::Vector3d(0, 0, 600));
  const Eigen::Vector2d c = camera.Project(nominal.translation);
  const cascade::RenderRegion roi{cv::Rect(static_cast<int>(std::lround(c.x())) - 54,
                                           static_cast<int>(std::lround(c.y())) - 54, 108, 108),
                                  1};

  // Poses near the nominal one: up to ~10 degrees and ~10 mm away (deterministic).
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<Rigid3d> poses;
  for (int i = 0; i < num_poses; ++i) {
    const Eigen::Vector3d w(n(rng), n(rng), n(rng));
    const Eigen::Matrix3d dr =
        Eigen::AngleAxisd(0.1 * std::abs(n(rng)), w.normalized()).toRotationMatrix();
    poses.emplace_back(dr * r0,
                       nominal.translation + 5.0 * Eigen::Vector3d(n(rng), n(rng), n(rng)));
  }

  cascade::RenderOptions options;  // depth + normals + mask
  const int max_threads = omp_get_max_threads();
  const long long roi_rays = 108LL * 108LL;
  std::printf("ape: %zu vertices, %zu triangles, BVH build %.1f ms, packet size %d\n",
              mesh.vertices.size(), mesh.triangles.size(), build_ms, renderer.PacketSize());
  {
    const cascade::Rendering one = renderer.Render(model, nominal, camera, roi, options);
    std::printf("ROI %dx%d at (%d, %d), %d of %lld pixels hit at the nominal pose\n\n",
                roi.roi.width, roi.roi.height, roi.roi.x, roi.roi.y, one.HitCount(), roi_rays);
  }
  std::printf("%-36s %7s %8s %10s %10s %10s %10s\n", "render", "threads", "renders", "ms/render",
              "cpu ms", "Mrays/s", "renders/s");

  std::vector<Row> rows;
  // Runs body `repeats` times; keeps the fastest wall time and its CPU time in `row`.
  auto best_of = [&](Row& row, auto&& body) {
    row.seconds = 1e30;
    for (int k = 0; k < repeats; ++k) {
      const double t = Now(), c = CpuNow();
      body();
      const double wall = Now() - t;
      if (wall < row.seconds) {
        row.seconds = wall;
        row.cpu_seconds = CpuNow() - c;
      }
    }
  };

  // One thread, reusing one Rendering (the PSO inner loop).
  {
    cascade::Rendering out;
    renderer.RenderInto(model, poses[0], camera, roi, options, out);
    Row row{"108x108 ROI, RenderInto loop", 1, num_poses, num_poses * roi_rays, 0};
    best_of(row, [&] {
      for (const Rigid3d& p : poses) renderer.RenderInto(model, p, camera, roi, options, out);
    });
    PrintRow(row);
  }
  for (const int threads : {1, max_threads}) {
    omp_set_num_threads(threads);
    renderer.RenderBatch(model, {poses.begin(), poses.begin() + std::min(num_poses, 64)}, camera,
                         roi, options);
    Row row{"108x108 ROI, RenderBatch", threads, num_poses, num_poses * roi_rays, 0};
    best_of(row, [&] { renderer.RenderBatch(model, poses, camera, roi, options); });
    PrintRow(row);
    if (threads == max_threads) break;
  }
  {
    omp_set_num_threads(max_threads);
    std::vector<cascade::Rendering> reused;
    renderer.RenderBatchInto(model, poses, camera, roi, options, reused);
    Row row{"108x108 ROI, RenderBatchInto (reused)", max_threads, num_poses, num_poses * roi_rays,
            0};
    best_of(row, [&] { renderer.RenderBatchInto(model, poses, camera, roi, options, reused); });
    PrintRow(row);
  }
  {
    omp_set_num_threads(max_threads);
    cascade::RenderOptions depth_only;
    depth_only.outputs = cascade::kRenderDepth;
    Row row{"108x108 ROI, depth only, RenderBatch", max_threads, num_poses, num_poses * roi_rays,
            0};
    best_of(row, [&] { renderer.RenderBatch(model, poses, camera, roi, depth_only); });
    PrintRow(row);
  }
  {
    const int frames = std::max(10, num_poses / 40);
    const std::vector<Rigid3d> frame_poses(poses.begin(), poses.begin() + frames);
    cascade::Rendering out;
    Row row{"640x480 full frame", 1, frames, frames * 640LL * 480LL, 0};
    best_of(row, [&] {
      for (const Rigid3d& p : frame_poses) renderer.RenderInto(model, p, camera, {}, options, out);
    });
    PrintRow(row);
    cascade::RenderOptions all;
    all.outputs = cascade::kRenderAll;
    Row all_row{"640x480 full frame, all outputs", 1, frames, frames * 640LL * 480LL, 0};
    best_of(all_row, [&] {
      for (const Rigid3d& p : frame_poses) renderer.RenderInto(model, p, camera, {}, all, out);
    });
    PrintRow(all_row);
  }
  {
    // Fifteen apes in one instanced scene (a top-level BVH is built per call).
    std::vector<cascade::RenderInstance> instances;
    for (int i = 0; i < 15; ++i) {
      cascade::RenderInstance inst;
      inst.model = model;
      inst.cam_from_model = poses[i];
      inst.cam_from_model.translation += Eigen::Vector3d(-280 + 40 * i, 60 * std::sin(i), 100);
      instances.push_back(inst);
    }
    cascade::RenderOptions all;
    all.outputs = cascade::kRenderAll;
    const int frames = 20;
    Row row{"640x480 RenderScene, 15 objects, all", 1, frames, frames * 640LL * 480LL, 0};
    omp_set_num_threads(1);
    best_of(row, [&] {
      for (int f = 0; f < frames; ++f) renderer.RenderScene(instances, camera, {}, all);
    });
    PrintRow(row);
  }
  std::printf("\nMrays/s counts every pixel of the region (hit or not).\n");
  return 0;
}

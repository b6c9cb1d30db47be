// cascade train: renders the templates of the objects of a BOP models folder, builds the hash
// tables and writes the template DB.
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "cli_util.h"
#include "commands.h"
#include "core/errors.h"
#include "core/progress.h"
#include "edgelets/edgelets.h"
#include "io/config.h"
#include "io/io.h"
#include "render/render.h"
#include "templatedb/templatedb.h"

namespace cascade::tools {
namespace {

namespace fs = std::filesystem;

struct TrainFlags {
  std::string models;
  std::string objects;
  std::string out;
  std::string camera;
  std::string sampler;
  std::string views;
  std::string pyramid;
  std::string edgelets;
  double step_deg = 0;  // 0 = keep the options' steps
  CommonFlags common;
  bool seed_given = false;
};

// The edgelet codebook (Appendix B): views over the sphere, one in-plane rotation each.
void TrainEdgelets(const TrainFlags& f, const std::vector<ObjectModel>& models,
                   const Camera& camera) {
  EdgeletTrainOptions options;
  if (!f.common.config.empty())
    LoadOptionsFile(f.common.config, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr,
                    &options);
  if (f.step_deg > 0) options.views.view_step = f.step_deg * M_PI / 180;
  options.Check();
  const size_t views = [&] {
    size_t n = 0;
    for (const ObjectModel& m : models) n += SampleObjectViewpoints(options.views, m).size();
    return n;
  }();
  if (!f.common.quiet) {
    std::printf("train: edgelet codebook of %zu objects, %zu views (sphere, %.0f deg apart)\n",
                models.size(), views, options.views.view_step * 180 / M_PI);
    std::fflush(stdout);
  }
  ProgressBar bar("edgelets", views, !f.common.quiet);
  EdgeletTrainSummary summary;
  const EdgeletCodebook book = TrainEdgeletCodebook(models, camera, options, &summary, &bar);
  WriteEdgeletCodebook(f.edgelets, book);
  if (!f.common.quiet)
    std::printf(
        "train: %d views, %.0f edgelets per view, %lld constellations under %lld keys (%lld "
        "keys over %d entries dropped) in %.1f s; wrote %s (%.1f MB)\n",
        summary.views, static_cast<double>(summary.edgelets) / std::max(1, summary.views),
        summary.entries, summary.keys, summary.dropped_keys, options.max_bucket, summary.ms / 1000,
        f.edgelets.c_str(), static_cast<double>(fs::file_size(f.edgelets)) / 1e6);
}

void RunTrain(const TrainFlags& f) {
  ApplyCommonFlags(f.common);
  CASCADE_INPUT_CHECK(!f.models.empty(), "train: --models DIR is required");
  CASCADE_INPUT_CHECK(!f.out.empty() || !f.edgelets.empty(),
                      "train: give --out DB (the template DB) or --edgelets FILE (the edgelet "
                      "codebook), or both");
  CASCADE_INPUT_CHECK(f.pyramid.empty() || !f.out.empty(),
                      "train: --pyramid needs --out DB (the pyramid's candidates are verified "
                      "with the DB's options)");
  TrainingOptions training;
  HashingOptions hashing;
  PyramidOptions pyramid_options;
  if (!f.common.config.empty())
    LoadOptionsFile(f.common.config, &training, &hashing, nullptr, nullptr, nullptr,
                    &pyramid_options);
  if (f.seed_given) hashing.seed = f.common.seed;
  if (!f.views.empty()) {
    const bool use_symmetries = training.viewpoints.use_symmetries;
    training.viewpoints = ParseViewPreset(f.views, "--views");
    training.viewpoints.use_symmetries = use_symmetries;
  }
  if (!f.sampler.empty()) training.viewpoints.sampler = ParseViewSampler(f.sampler, "--sampler");
  if (f.step_deg > 0) {
    const double step = f.step_deg * M_PI / 180;
    training.viewpoints.view_step = training.viewpoints.azimuth_step =
        training.viewpoints.elevation_step = training.viewpoints.inplane_step = step;
  }
  training.Check();
  hashing.Check();
  pyramid_options.Check();

  Camera camera = Camera::KinectV1();
  fs::path camera_file = f.camera;
  if (camera_file.empty() && fs::exists(fs::path(f.models).parent_path() / "camera.json")) {
    camera_file = fs::path(f.models).parent_path() / "camera.json";
  }
  if (!camera_file.empty()) camera = ReadCameraJson(camera_file);
  camera.Check(camera_file.empty() ? "Kinect v1 camera" : camera_file.string());

  Timer load_timer;
  const std::vector<ObjectModel> models =
      LoadObjectModels(f.models, ParseIdList(f.objects, "--objects"));
  CASCADE_INPUT_CHECK(!models.empty(), f.models << ": no objects to train");
  if (!f.edgelets.empty()) TrainEdgelets(f, models, camera);
  if (f.out.empty()) return;
  CheckTrainingSize(models, camera, training);
  const size_t total_views = CountTrainingViews(models, camera, training);
  if (!f.common.quiet) {
    std::printf(
        "train: %zu objects, %zu viewpoints (%s, %zu per object before symmetries), camera fx "
        "%.1f fy %.1f (%s), models loaded in %.1f s\n",
        models.size(), total_views, f.views.empty() ? "config" : f.views.c_str(),
        SampleViewpoints(training.viewpoints).size(), camera.fx(), camera.fy(),
        camera_file.empty() ? "Kinect v1" : camera_file.string().c_str(),
        load_timer.ElapsedMs() / 1000);
    std::fflush(stdout);
  }
  ProgressBar bar("train", total_views, !f.common.quiet);
  TrainReport report;
  Timer timer;
  const TemplateDb db = TrainTemplateDb(
      models, camera, training, hashing, [&](size_t n) { bar.Advance(n); }, &report);
  bar.Finish();
  const double train_s = timer.ElapsedMs() / 1000;
  Timer save_timer;
  SaveTemplateDb(f.out, db);
  const double save_s = save_timer.ElapsedMs() / 1000;
  if (!f.pyramid.empty()) {
    // One pose-space pyramid per object (pyramid/pyramid.h, the paper's grid by default).
    fs::create_directories(f.pyramid);
    Renderer renderer;
    for (const ObjectModel& m : models) {
      const int index = renderer.AddModel(m);
      Timer pyramid_timer;
      ProgressBar pbar("pyramid obj " + std::to_string(m.id),
                       static_cast<size_t>(BuildPyramidLevels(pyramid_options.grid, 1)[0].size()),
                       !f.common.quiet);
      const TemplatePyramid pyramid = BuildTemplatePyramid(
          m, renderer, index, camera, pyramid_options, [&](size_t n) { pbar.Advance(n); });
      pbar.Finish();
      const fs::path path = fs::path(f.pyramid) / PyramidFileName(m.id);
      SaveTemplatePyramid(path, pyramid);
      if (!f.common.quiet)
        std::printf("  pyramid obj %2d: %zu templates, %zu levels in %.1f s -> %s\n", m.id,
                    pyramid.templates.size(), pyramid.levels.size(),
                    pyramid_timer.ElapsedMs() / 1000, path.c_str());
    }
  }
  if (!f.common.quiet) {
    for (const ObjectEntry& o : db.objects) {
      std::printf("  obj %2d: %u templates, diameter %.1f mm, Z_t %.1f mm, min depth edges %d%s\n",
                  o.obj_id, o.num_templates, o.diameter, o.z_t, o.min_depth_edge_count,
                  !o.symmetric  ? ""
                  : o.views_cut ? " (symmetric: views cut)"
                  : db.training.viewpoints.use_symmetries
                      ? " (declared symmetric, but it looks different under the symmetry: every "
                        "view trained)"
                      : " (symmetric; use_symmetries off)");
    }
    std::printf("  hashing: %s\n", report.hashing.Summary().c_str());
    std::printf(
        "train: %zu templates in %.1f s (render %.1f s, features %.1f s, hashing %.1f s); "
        "wrote %s (%.1f MB) in %.2f s\n",
        db.templates.size(), train_s, report.render_ms / 1000, report.features_ms / 1000,
        report.hashing_ms / 1000, f.out.c_str(), static_cast<double>(fs::file_size(f.out)) / 1e6,
        save_s);
  }
}

}  // namespace

CASCADE_REGISTER_COMMAND(train, 10) {
  auto flags = std::make_shared<TrainFlags>();
  CLI::App* sub = app.add_subcommand(
      "train", "Render templates of the objects of a BOP models folder and write the template DB");
  sub->add_option("--models", flags->models, "BOP models folder (models_info.json, obj_*.ply)")
      ->required();
  sub->add_option("--objects", flags->objects, "comma-separated object ids (default: all)");
  sub->add_option("--out", flags->out,
                  "template DB file to write (needed unless only --edgelets is trained)");
  sub->add_option(
      "--edgelets", flags->edgelets,
      "also (or only) write the edgelet codebook for `detect --candidates edgelets` "
      "(RGB-only): view directions over the sphere, --step-deg apart (default 15), each at "
      "two sizes");
  sub->add_option("--camera", flags->camera,
                  "camera.json of the test camera (default: camera.json next to the models "
                  "folder, else Kinect v1)");
  sub->add_option("--pyramid", flags->pyramid,
                  "also write each object's template pyramid (pose grid alpha 0-87 deg, beta "
                  "0-355 deg, r 500-680 mm: 15,120 templates) into this folder, for "
                  "`detect --candidates pyramid|exhaustive`");
  sub->add_option("--views", flags->views,
                  "sphere (default): the whole view sphere x the full circle of in-plane "
                  "rotation (17,136 views per object at 10 deg, fewer for symmetric objects); "
                  "hemisphere: the LINEMOD setting, elevation 0-80 deg x in-plane -40..40 deg "
                  "(2,916 per object). Replaces the config's training.viewpoints")
      ->check(CLI::IsMember({"sphere", "hemisphere"}));
  sub->add_option("--sampler", flags->sampler,
                  "viewing directions: sphere (evenly spread, the default), grid (azimuth x "
                  "elevation, the hemisphere's) or icosphere");
  sub->add_option("--step-deg", flags->step_deg,
                  "one angular step (deg), default 10. sphere: between neighbouring "
                  "directions and between in-plane rotations (8 deg: 33.5 K views per "
                  "object, 12 deg: 9.9 K); grid: the azimuth, elevation and in-plane steps; "
                  "icosphere: the in-plane step only (the subdivision sets the directions)")
      ->check(CLI::Range(1.0, 90.0));
  AddCommonFlags(sub, &flags->common);
  sub->get_option("--config")
      ->description(
          "YAML file: its `training` (with `viewpoints`, `normals`, `gradients`), "
          "`hashing` and `pyramid` sections set the options, and `edgelets` those of "
          "--edgelets; other sections are ignored here; command-line flags override it");
  sub->get_option("--seed")->each([flags](const std::string&) { flags->seed_given = true; });
  sub->callback([flags] { RunTrain(*flags); });
}

}  // namespace cascade::tools

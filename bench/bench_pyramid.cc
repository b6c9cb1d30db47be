// The template pyramid against flat LINE2D (the paper's Fig. 8): one object, the paper's
// 15,120-template grid (latitude 0-87 deg step 3, longitude step 5, radius 500-680 mm step 30),
// synthetic frames of that object alone on a textured plane (camera 500-680 mm from the scene
// centre, elevation 20-80 deg, no roll, Kinect v1 noise), and pyramid heights 1-5: the mean best
// matching score, the time per frame (scene features and matching, single-threaded) and the
// templates matched per frame. Height 1 is the flat search over all 15,120 templates.
//
//   bench_pyramid [--models DIR] [--object ID] [--frames N] [--cache FILE] [--edges canny|thick]
//                 [--normals] [--tracked N] [--texture C] [--rebuild]
//
// --tracked: candidates tracked per level (the paper: 4); --texture: relative contrast of the
// plane and background texture (default 0.1, weakly textured: LINE2D's spread orientations
// match anything on strong texture, and the paper's images have no clutter either).
//
// Models: LM-O meshes from DIR (default <shared>/data/lmo/models when present; object 1, the
// ape), else the embedded default part 9 (L-bracket). The pyramid is built once and cached
// in FILE (default bench_cache/pyramid_obj<ID>.pyr); a cache built with other options is
// rebuilt. Run it on a quiet machine: timings are wall clock.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "bench_cli.h"
#include "core/errors.h"
#include "core/progress.h"
#include "io/io.h"
#include "pyramid/pyramid.h"
#include "render/render.h"
#include "synth/synth.h"

using namespace cascade;

namespace {

struct Row {
  double score = 0.0, scene_ms = 0.0, match_ms = 0.0, matched = 0.0;
  int found = 0, same_as_flat = 0, near_flat = 0;
};

bool SameGridAndFeatures(const PyramidOptions& a, const PyramidOptions& b) {
  const PoseGridOptions &g = a.grid, &h = b.grid;
  const PyramidFeatureOptions &f = a.features, &e = b.features;
  return g.latitude_min == h.latitude_min && g.latitude_max == h.latitude_max &&
         g.latitude_step == h.latitude_step && g.longitude_step == h.longitude_step &&
         g.radius_min == h.radius_min && g.radius_max == h.radius_max &&
         g.radius_step == h.radius_step && g.inplane_min == h.inplane_min &&
         g.inplane_max == h.inplane_max && g.inplane_step == h.inplane_step &&
         f.num_gradient_features == e.num_gradient_features && f.use_normals == e.use_normals &&
         f.num_normal_features == e.num_normal_features &&
         f.gradients.magnitude_threshold == e.gradients.magnitude_threshold &&
         f.gradients.blur_size == e.gradients.blur_size && a.max_levels == b.max_levels;
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path models_dir, cache;
  int object = 1, frames = 20, tracked = 4;
  double texture = 0.1;
  bool rebuild = false, normals = false;
  EdgeMode edges = EdgeMode::kCanny;
  std::string edges_name = "canny";
  CLI::App app{"The template pyramid against flat LINE2D (Fig. 8)."};
  bench::ShowDefaults(&app);
  app.add_option("--models", models_dir, "BOP models folder (default: LM-O when present)");
  app.add_option("--object", object, "object id in the models folder");
  app.add_option("--frames", frames, "synthetic frames");
  app.add_option("--cache", cache, "cached pyramid file");
  app.add_option("--edges", edges_name, "scene edge mode")
      ->check(CLI::IsMember({"canny", "thick"}));
  app.add_flag("--normals", normals, "add depth normals to the features");
  app.add_option("--tracked", tracked, "candidates tracked per level");
  app.add_option("--texture", texture, "relative contrast of the plane and background texture");
  app.add_flag("--rebuild", rebuild, "rebuild the cached pyramid");
  if (const int code = bench::ParseFlags(&app, argc, argv); code >= 0) return code;
  edges = edges_name == "thick" ? EdgeMode::kThick : EdgeMode::kCanny;
  if (models_dir.empty()) {
    for (const char* c : {"../shared/data/lmo/models", "../../shared/data/lmo/models"}) {
      if (std::filesystem::exists(std::filesystem::path(c) / "models_info.json")) {
        models_dir = c;
        break;
      }
    }
  }
  ObjectModel model;
  if (!models_dir.empty()) {
    model = LoadObjectModels(models_dir, {object}).at(0);
  } else {
    object = 9;
    for (const ObjectModel& m : DefaultParts()) {
      if (m.id == object) model = m;
    }
  }
  if (cache.empty()) {
    std::filesystem::create_directories("bench_cache");
    cache =
        std::filesystem::path("bench_cache") / ("pyramid_obj" + std::to_string(object) + ".pyr");
  }
  std::printf("object %d (%s) from %s\n", model.id, model.name.c_str(),
              models_dir.empty() ? "the default parts" : models_dir.c_str());

  PyramidOptions options;
  options.features.edges = edges;
  options.features.use_normals = normals;
  const Camera camera = Camera::KinectV1();
  TemplatePyramid pyramid;
  bool loaded = false;
  if (!rebuild && std::filesystem::exists(cache)) {
    try {
      pyramid = LoadTemplatePyramid(cache);
      loaded = pyramid.obj_id == model.id && SameGridAndFeatures(pyramid.options, options);
    } catch (const InputError& e) {
      std::printf("cache %s unusable: %s\n", cache.c_str(), e.what());
    }
  }
  if (loaded) {
    std::printf("pyramid: %zu templates from %s\n", pyramid.templates.size(), cache.c_str());
  } else {
    Renderer renderer;
    const int index = renderer.AddModel(model);
    Timer timer;
    ProgressBar bar("templates", options.grid.latitude_max > 0 ? 15120 : 0, true);
    pyramid = BuildTemplatePyramid(model, renderer, index, camera, options,
                                   [&](size_t n) { bar.Advance(n); });
    bar.Finish();
    std::printf("pyramid: %zu templates built in %.1f s, cached in %s\n", pyramid.templates.size(),
                timer.ElapsedMs() / 1000, cache.c_str());
    SaveTemplatePyramid(cache, pyramid);
  }
  pyramid.options.features.edges = edges;  // a scene-side option
  std::printf("levels:");
  for (const PyramidLevel& l : pyramid.levels) std::printf(" %d", l.size());
  std::printf("\n");

  // Synthetic frames of the object alone on a textured plane.
  SynthOptions so = IsolatedObjectPreset(model.id, texture);
  so.models_dir = models_dir;
  so.frames_per_scene = 5;
  so.num_scenes = (frames + 4) / 5;
  Synthesizer synth(so);
  std::vector<RgbdFrame> scenes;
  for (int s = 0; s < so.num_scenes && static_cast<int>(scenes.size()) < frames; ++s) {
    const SynthScene scene = synth.MakeScene(s + 1);
    for (int f = 0; f < so.frames_per_scene && static_cast<int>(scenes.size()) < frames; ++f) {
      const SynthFrame sf = synth.RenderFrame(scene, f);
      RgbdFrame frame;
      frame.rgb = sf.rgb;
      frame.depth = sf.depth;
      frame.camera = sf.camera;
      frame.name = "scene " + std::to_string(s + 1) + " frame " + std::to_string(f);
      scenes.push_back(frame);
    }
  }
  std::printf("%zu frames\n\n", scenes.size());

  const int heights = std::min<int>(5, static_cast<int>(pyramid.levels.size()));
  std::vector<Row> rows(heights);
  std::vector<int> flat_best(scenes.size(), -1);
  for (size_t i = 0; i < scenes.size(); ++i) {
    for (int h = 1; h <= heights; ++h) {
      PyramidSearchOptions search = pyramid.options.search;
      search.num_levels = h;
      search.num_tracked = tracked;
      PyramidMatchStats stats;
      const PyramidScene scene = ComputePyramidScene(scenes[i], pyramid, search, h == 1);
      const std::vector<PyramidMatch> m = h == 1 ? MatchExhaustive(pyramid, scene, search, &stats)
                                                 : MatchPyramid(pyramid, scene, search, &stats);
      Row& r = rows[h - 1];
      r.scene_ms += stats.scene_ms;
      r.match_ms += stats.match_ms;
      r.matched += stats.templates_matched;
      if (!m.empty()) {
        ++r.found;
        r.score += m[0].score;
        if (h == 1) flat_best[i] = m[0].template_id;
        if (flat_best[i] >= 0) {
          const int d = GridDistance(pyramid, flat_best[i], m[0].template_id);
          r.same_as_flat += d == 0;
          r.near_flat += d <= 1;
        }
      }
    }
  }
  const double n = static_cast<double>(scenes.size());
  std::printf(
      "height | top level | mean best score | mean over found | found | same/±1 step as flat | "
      "templates matched | scene ms | match ms | total ms | speed-up (match) | "
      "speed-up (total)\n");
  std::printf(
      "-----: | --------: | --------------: | --------------: | ----: | ------------------: | "
      "----------------: | -------: | -------: | -------: | ---------------: | "
      "---------------:\n");
  const double flat_match = rows[0].match_ms / n,
               flat_total = (rows[0].match_ms + rows[0].scene_ms) / n;
  for (int h = 1; h <= heights; ++h) {
    const Row& r = rows[h - 1];
    const double total = (r.match_ms + r.scene_ms) / n;
    std::printf(
        "%6d | %9d | %15.4f | %15.4f | %2d/%-2d | %9d / %-8d | %17.1f | %8.2f | %8.2f | %8.2f | "
        "%15.1fx | %15.1fx\n",
        h, pyramid.levels[h - 1].size(), r.score / n, r.found ? r.score / r.found : 0.0, r.found,
        static_cast<int>(n), r.same_as_flat, r.near_flat, r.matched / n, r.scene_ms / n,
        r.match_ms / n, total, flat_match / (r.match_ms / n), flat_total / total);
  }
  std::printf(
      "\nmean best score: over all frames, 0 where nothing reached the thresholds; mean over "
      "found: over the frames with a result. same/±1 step as flat: the best template equals the "
      "flat search's first best one / lies within one grid step of it. Times per frame, one "
      "thread; speed-up against height 1.\n");
  return 0;
}

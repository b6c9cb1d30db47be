// cascade synth: writes a synthetic BOP-style RGB-D dataset (default parts or a models folder).
#include <algorithm>
#include <cstdio>
#include <sstream>

#include "cli_util.h"
#include "commands.h"
#include "core/errors.h"
#include "core/progress.h"
#include "io/config.h"
#include "io/io.h"
#include "synth/synth.h"

namespace cascade::tools {
namespace {

struct SynthFlags {
  std::string out;
  std::string models;
  std::string objects;
  std::string camera;
  std::string noise = "on";
  std::string surroundings = "plain";
  std::string backgrounds;
  int scenes = 1;
  int frames = 10;
  double occlusion = 0.5;
  bool upright = false;
  double camera_jitter = 0;
  int instances = 1;
  CommonFlags common;
  bool seed_given = false;
};

void RunSynth(const SynthFlags& f, const CLI::App& sub) {
  ApplyCommonFlags(f.common);
  CASCADE_INPUT_CHECK(!f.out.empty(), "synth: --out DIR is required");
  CASCADE_INPUT_CHECK(f.noise == "on" || f.noise == "off",
                      "--noise: expected 'on' or 'off', got '" << f.noise << "'");
  CASCADE_INPUT_CHECK(f.surroundings == "plain" || f.surroundings == "real",
                      "--surroundings: expected 'plain' or 'real', got '" << f.surroundings << "'");
  SynthOptions o;
  if (!f.common.config.empty()) {
    LoadOptionsFile(f.common.config, nullptr, nullptr, nullptr, &o);
  }
  // Flags given on the command line override the config.
  auto given = [&](const char* name) { return sub.count(name) > 0; };
  if (given("--scenes")) o.num_scenes = f.scenes;
  if (given("--frames")) o.frames_per_scene = f.frames;
  if (given("--seed") || f.common.config.empty()) o.seed = f.common.seed;
  if (given("--occlusion")) o.max_occlusion = f.occlusion;
  if (given("--models")) o.models_dir = f.models;
  if (given("--objects")) o.object_ids = ParseIdList(f.objects, "--objects");
  if (given("--upright")) o.upright = f.upright;
  if (given("--camera")) {
    o.camera = ReadCameraJson(f.camera);
    CASCADE_INPUT_CHECK(o.camera.width > 0 && o.camera.height > 0,
                        f.camera << ": width and height are required for synthesis");
  }
  if (given("--camera-jitter")) o.principal_point_jitter_px = f.camera_jitter;
  if (given("--instances")) o.instances_per_target = f.instances;
  if (given("--surroundings") && f.surroundings == "real") UseRealSurroundings(&o);
  if (given("--backgrounds")) {
    // One frame folder, or a folder of them.
    const fs::path dir = f.backgrounds;
    CASCADE_INPUT_CHECK(fs::is_directory(dir),
                        "--backgrounds: " << dir.string() << " is not a folder");
    o.backgrounds.clear();
    if (fs::exists(dir / "rgb.png")) {
      o.backgrounds.push_back(dir);
    } else {
      for (const fs::directory_entry& e : fs::directory_iterator(dir))
        if (e.is_directory() && fs::exists(e.path() / "rgb.png")) o.backgrounds.push_back(e.path());
      std::sort(o.backgrounds.begin(), o.backgrounds.end());
    }
    CASCADE_INPUT_CHECK(!o.backgrounds.empty(),
                        "--backgrounds: " << dir.string()
                                          << " holds no frame folder (rgb.png, depth.png, "
                                             "camera.json)");
  }
  if (given("--noise") && f.noise == "off") o.noise = NoiseOptions::Off();
  if (given("--noise") && f.noise == "on") o.noise.enabled = true;
  o.progress = !f.common.quiet;
  Timer timer;
  Synthesizer synth(o);
  const int frames = synth.WriteDataset(f.out);
  const double s = timer.ElapsedMs() / 1000.0;
  if (!f.common.quiet)
    std::printf(
        "synth: wrote %d frames (%d scenes, %zu target objects) to %s in %.1f s (%.1f frames/s)\n",
        frames, o.num_scenes, synth.targets().size(), f.out.c_str(), s, frames / std::max(s, 1e-9));
}

}  // namespace

CASCADE_REGISTER_COMMAND(synth, 40) {
  auto flags = std::make_shared<SynthFlags>();
  CLI::App* sub = app.add_subcommand(
      "synth", "Write a synthetic BOP-style RGB-D dataset with sensor noise and ground truth");
  sub->add_option("--out", flags->out, "output dataset folder")->required();
  sub->add_option("--models", flags->models,
                  "BOP models folder of the target objects (default: the embedded parts)");
  sub->add_option("--objects", flags->objects, "comma-separated target object ids (default: all)");
  sub->add_option("--scenes", flags->scenes, "number of scenes")
      ->capture_default_str()
      ->check(CLI::Range(1, 999999));
  sub->add_option("--frames", flags->frames, "frames per scene")
      ->capture_default_str()
      ->check(CLI::Range(1, 999999));
  sub->add_option("--occlusion", flags->occlusion,
                  "maximum occluded fraction of each target, in [0, 1]")
      ->capture_default_str();
  sub->add_option("--noise", flags->noise, "sensor noise on|off")->capture_default_str();
  sub->add_flag("--upright", flags->upright,
                "targets stand on their model -z face (model +z up), as in LINEMOD scenes; "
                "default: any face of their box down");
  sub->add_option("--surroundings", flags->surroundings,
                  "plain: the objects and some clutter on a textured plane; real: as real "
                  "frames, 2 walls beside them, a large box among them and more distractors "
                  "(synth.walls, synth.large_boxes and the distractor counts in a --config)")
      ->capture_default_str();
  sub->add_option(
      "--backgrounds", flags->backgrounds,
      "real RGB-D backgrounds: a frame folder (rgb.png, depth.png, camera.json) or a "
      "folder of them; scene s uses the s-th (cycling) with its camera, and each "
      "frame places the targets anew on its dominant plane, hidden where the real "
      "scene is in front (no synthetic clutter; --camera is not used, --surroundings real is "
      "refused). Use backgrounds "
      "without the targets in them: real instances are not annotated");
  sub->add_option("--camera", flags->camera,
                  "camera.json with intrinsics, size and depth_scale (default: Kinect v1, "
                  "640x480, depth_scale 1)");
  sub->add_option("--camera-jitter", flags->camera_jitter,
                  "a camera per image: each frame's principal point moves within +-PX, written "
                  "to scene_camera.json (as T-LESS's crops; default 0)")
      ->check(CLI::Range(0.0, 10000.0));
  sub->add_option("--instances", flags->instances,
                  "instances of each target object per scene (1-20, default 1)")
      ->check(CLI::Range(1, 20));
  AddCommonFlags(sub, &flags->common);
  sub->callback([flags, sub] { RunSynth(*flags, *sub); });
}

}  // namespace cascade::tools

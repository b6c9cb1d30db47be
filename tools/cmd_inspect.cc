// cascade inspect: measures a part's pose around a known reference pose in one grey or colour
// image by hierarchical chamfer matching, and judges it (ok / fault / not found).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "chamfer/chamfer.h"
#include "cli_util.h"
#include "commands.h"
#include "core/errors.h"
#include "core/progress.h"
#include "io/io.h"
#include "render/render.h"

namespace cascade::tools {
namespace {

namespace fs = std::filesystem;

constexpr double kDeg = kChamferDegree;

struct InspectFlags {
  std::string rgb;
  std::string camera;
  std::string models;
  int object = 0;
  std::string reference;
  std::string ranges = "rho:-12:12:2,eps:-12:12:2,lambda:-12:12:2";
  double distance_tolerance = 0.03;
  double tolerance_deg = 1.5;
  double tolerance_mm = 2.0;
  double search_mm = 10.0;
  bool strict = false;
  bool texture_edges = false;
  bool flat = false;
  std::string tree;
  std::string out;
  std::string overlay;
  CommonFlags common;
  // Which of the flags that override the config were given.
  bool distance_tolerance_given = false, tolerance_deg_given = false, tolerance_mm_given = false,
       search_mm_given = false, seed_given = false;
};

std::vector<double> Vec(const Eigen::Vector3d& v, double f = 1.0) {
  return {v.x() * f, v.y() * f, v.z() * f};
}

void RunInspect(const InspectFlags& f) {
  ApplyCommonFlags(f.common);
  InspectOptions options;
  if (!f.common.config.empty())
    LoadOptionsFile(f.common.config, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr,
                    nullptr, &options);
  // Flags given on the command line override the config.
  if (f.distance_tolerance_given || f.common.config.empty())
    options.match.distance_tolerance = f.distance_tolerance;
  if (f.search_mm_given || f.common.config.empty()) options.match.search_radius_mm = f.search_mm;
  if (f.tolerance_deg_given || f.common.config.empty()) options.tolerance = f.tolerance_deg * kDeg;
  if (f.tolerance_mm_given || f.common.config.empty()) options.tolerance_mm = f.tolerance_mm;
  if (f.seed_given || f.common.config.empty())
    options.tree.seed = static_cast<unsigned>(f.common.seed);
  if (f.texture_edges) options.templates.texture_edges = true;
  options.Check();
  const PoseRanges ranges = ParsePoseRanges(f.ranges, "--ranges");

  // Cheap inputs first, then the mesh.
  const cv::Mat image = ReadImage(f.rgb, 3, CV_8U);
  Camera camera = ReadCameraJson(f.camera);
  if (camera.width == 0 || camera.height == 0) {
    camera.width = image.cols;
    camera.height = image.rows;
  }
  camera.CheckSensor(f.camera);
  CASCADE_INPUT_CHECK(camera.width == image.cols && camera.height == image.rows,
                      f.rgb << ": " << image.cols << "x" << image.rows << " px, but " << f.camera
                            << " says " << camera.width << "x" << camera.height);
  const Rigid3d reference = ReadPoseJson(f.reference);
  CASCADE_INPUT_CHECK(
      reference.translation.z() > 0,
      f.reference << ": key 't' must place the part in front of the camera (z > 0)");
  const Eigen::Vector2d at = camera.Project(reference.translation);
  CASCADE_INPUT_CHECK(camera.Contains(at.x(), at.y()),
                      f.reference << ": the reference pose puts the part's origin at (" << at.x()
                                  << ", " << at.y() << ") px, outside the " << camera.width << "x"
                                  << camera.height << " image");
  const std::vector<ObjectModel> models = LoadObjectModels(f.models, {f.object});
  const ObjectModel& model = models.at(0);

  // The tree: from the cache while its inputs match, else built (and cached).
  const uint64_t key = InspectionTreeKey(model, camera, reference, ranges, options);
  ChamferTree tree;
  bool have = false;
  std::error_code ec;
  if (!f.tree.empty() && fs::exists(f.tree, ec)) {
    uint64_t stored = 0;
    tree = ReadChamferTree(f.tree, &stored);
    have = stored == key;
    if (!have && !f.common.quiet)
      std::fprintf(stderr,
                   "%s: built for other inputs (mesh, camera, reference, ranges or "
                   "options); building it again\n",
                   f.tree.c_str());
  }
  double build_ms = 0;
  if (!have) {
    if (!f.common.quiet)
      std::fprintf(stderr, "building the template tree: %d templates (%s) ...\n",
                   ranges.NumTemplates(), FormatPoseRanges(ranges).c_str());
    Timer build;
    tree = BuildInspectionTree(model, camera, reference, ranges, options, nullptr, !f.common.quiet);
    build_ms = build.ElapsedMs();
    if (!f.tree.empty()) WriteChamferTree(f.tree, tree, key);
  }

  const InspectionResult res = Inspect(tree, image, options, f.flat);
  const Rigid3d& pose = res.cam_from_model;
  std::vector<int> per_level;
  for (const ChamferNode& n : tree.nodes) {
    if (n.level >= static_cast<int>(per_level.size())) per_level.resize(n.level + 1, 0);
    ++per_level[n.level];
  }
  nlohmann::ordered_json j;
  j["obj_id"] = f.object;
  j["R"] = pose.RotationRowMajor();
  j["t"] = Vec(pose.translation);
  j["score"] = res.score;
  j["distance_px"] = res.distance;
  j["deviation"] = {{"angles_deg", Vec(res.angles_deviation, 1 / kDeg)},
                    {"rotation_deg", res.rotation_deviation / kDeg},
                    {"translation_mm", Vec(res.translation_deviation)}};
  j["verdict"] = ToString(res.verdict);
  j["tolerances"] = {{"angle_deg", f.tolerance_deg}, {"position_mm", f.tolerance_mm}};
  j["time_ms"] = res.time_ms;
  j["tree"] = {{"levels", tree.levels},
               {"nodes_per_level", per_level},
               {"templates", tree.templates.size()},
               {"templates_matched", res.match.templates_matched},
               {"evaluations", res.match.evaluations},
               {"flat_evaluations", res.match.flat_evaluations},
               {"built_ms", build_ms},
               {"ranges", FormatPoseRanges(tree.ranges)}};
  if (!f.out.empty()) WriteTextAtomic(f.out, j.dump(1) + "\n");
  if (!f.overlay.empty()) {
    Renderer renderer;
    const int id = renderer.AddModel(model);
    cv::Mat out = image.clone();
    DrawPoseContour(out, renderer, id, reference, camera, {255, 128, 0}, "", 1);
    const cv::Scalar colour = res.verdict == InspectionVerdict::kOk      ? cv::Scalar(0, 220, 0)
                              : res.verdict == InspectionVerdict::kFault ? cv::Scalar(0, 0, 255)
                                                                         : cv::Scalar(0, 200, 255);
    if (res.verdict != InspectionVerdict::kNotFound)
      DrawPoseContour(out, renderer, id, pose, camera, colour,
                      std::to_string(f.object) + " " + ToString(res.verdict));
    WriteImage(f.overlay, out);
  }
  if (!f.common.quiet) {
    const Eigen::Vector3d a = res.angles_deviation / kDeg;
    std::printf(
        "object %d: %s  (drho %+.2f, deps %+.2f, dlambda %+.2f deg; rotation %.2f deg; "
        "x %+.2f, y %+.2f, z %+.2f mm; distance %.2f px; %.0f ms; %d of %zu templates matched)\n",
        f.object, ToString(res.verdict).c_str(), a.x(), a.y(), a.z(), res.rotation_deviation / kDeg,
        res.translation_deviation.x(), res.translation_deviation.y(), res.translation_deviation.z(),
        res.distance, res.time_ms, res.match.templates_matched, tree.templates.size());
  }
  std::fflush(stdout);
  if (f.strict && res.verdict == InspectionVerdict::kFault) throw CommandExit{3};
  if (f.strict && res.verdict == InspectionVerdict::kNotFound) throw CommandExit{4};
}

}  // namespace

CASCADE_REGISTER_COMMAND(inspect, 25) {
  auto flags = std::make_shared<InspectFlags>();
  CLI::App* sub = app.add_subcommand(
      "inspect",
      "Measure a part's pose near a known reference pose in one grey or colour image "
      "(hierarchical chamfer matching on CAD edge templates) and judge it: ok, fault or not found");
  sub->add_option("--rgb", flags->rgb, "the image (8-bit colour or grey PNG)")->required();
  sub->add_option("--camera", flags->camera,
                  "camera.json: cam_K (or fx, fy, cx, cy), width and height (optional)")
      ->required();
  sub->add_option("--models", flags->models, "BOP models folder (obj_NNNNNN.ply, models_info.json)")
      ->required();
  sub->add_option("--object", flags->object, "object id of the part")
      ->required()
      ->check(CLI::PositiveNumber);
  sub->add_option("--reference", flags->reference,
                  "reference pose JSON: {\"R\": [9 values, row-major], \"t\": [3 values, mm]}, "
                  "cam_from_model of the correctly assembled part")
      ->required();
  sub->add_option(
      "--ranges", flags->ranges,
      "pose angles searched, degrees, NAME:FROM:TO:STEP for rho (about the optical axis), eps "
      "(about the camera's x axis) and lambda (about its y axis), as offsets from the reference "
      "(default rho:-12:12:2,eps:-12:12:2,lambda:-12:12:2, 2,197 templates). A leading 'abs,' "
      "gives absolute angles instead: rho turns the part about its model z axis, eps is the "
      "camera's elevation above the model's xy plane, lambda the roll about the optical axis; "
      "the paper's hierarchy 1 is abs,rho:0:180:2,eps:18:72:6,lambda:-12:12:6 (4,550 templates)");
  sub->add_option("--distance-tolerance", flags->distance_tolerance,
                  "the part's distance is known to this fraction (default 0.03): the search "
                  "covers the image scales it allows")
      ->check(CLI::Range(0.0, 0.3));
  sub->add_option("--search-mm", flags->search_mm,
                  "the part lies within this distance (mm) of the reference position in x and y "
                  "(default 10)")
      ->check(CLI::Range(0.0, 1000.0));
  sub->add_option("--tolerance-deg", flags->tolerance_deg,
                  "ok when every angle deviates by at most this (default 1.5 deg)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--tolerance-mm", flags->tolerance_mm,
                  "... and x and y by at most this (default 2 mm); z is fixed by the known "
                  "distance and only reported")
      ->check(CLI::PositiveNumber);
  sub->add_flag("--texture-edges", flags->texture_edges,
                "add the edges of the mesh's vertex colours (printed marks, labels) to the "
                "templates' silhouette and crease edges");
  sub->add_flag("--strict", flags->strict, "exit 3 on a fault and 4 when the part is not found");
  sub->add_flag("--flat", flags->flat,
                "match every template at every position (exhaustive, the baseline of the tree)");
  sub->add_option("--tree", flags->tree,
                  "cache the template tree in this file: built on the first run, reused while "
                  "the mesh, camera, reference, ranges and options match");
  sub->add_option("--out", flags->out,
                  "write result.json: obj_id, R, t, score, deviation, verdict, time_ms, tree");
  sub->add_option("--overlay", flags->overlay,
                  "write a PNG with the reference contour (blue) and the measured one (green ok, "
                  "red fault)");
  AddCommonFlags(sub, &flags->common);
  sub->get_option("--config")
      ->description(
          "YAML file: its `inspect` section (templates, tree, match, tolerances) sets the "
          "options; other sections are ignored here; flags given on the command line override "
          "it");
  sub->callback([flags, sub] {
    flags->distance_tolerance_given = sub->get_option("--distance-tolerance")->count() > 0;
    flags->tolerance_deg_given = sub->get_option("--tolerance-deg")->count() > 0;
    flags->tolerance_mm_given = sub->get_option("--tolerance-mm")->count() > 0;
    flags->search_mm_given = sub->get_option("--search-mm")->count() > 0;
    flags->seed_given = sub->get_option("--seed")->count() > 0;
    RunInspect(*flags);
  });
}

}  // namespace cascade::tools

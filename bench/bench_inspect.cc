// Inspection by hierarchical chamfer matching (cascade inspect): accuracy on synthetic inspection
// scenes and on the real LM-O frames, fault detection (ROC), and speed of the tree against the
// flat (exhaustive) chamfer search in the same run.
//
//   bench_inspect [--part synth|real|speed|all] [--lmo DIR] [--cases N] [--gt-cost] [--texture]
//                 [--objects N] [--overlays DIR] [--weight-power P]
//
// synth: for each embedded part (and each LM-O mesh when the data is there) a reference pose at
//   500 mm, elevation 40-60 deg; per lighting (ring; ring and spot) N scenes at the reference and
//   N with the paper's fault (Δrho, Δeps, Δlambda) = (0, 2.5, -3.5) deg, the part jittered inside a
//   1 cm cube (the paper's 125 positions, sampled), over a cluttered textured background. Prints
//   the error of each measured angle (median, 95th percentile) and the ROC area of the fault rule
//   "some |Δangle| > threshold" over the threshold.
// real: the LM-O RGB frames (no depth): for each object at least 70 % visible, the reference is
//   the ground truth turned by a random 3-10 deg and shifted by up to 10 mm in x and y, its
//   distance off by up to 3 %; the rotation error of the measured pose against the ground truth,
//   per object (median, 90th percentile).
// speed: Table 1's hierarchy 1 (rho 0-180 step 2, eps 18-72 step 6, lambda -12-12 step 6: 4,550
//   templates) on synthetic images: time per image and templates matched, the tree against the
//   flat search, and the speed-up.
//
// Run with OMP_WAIT_POLICY=passive on a shared machine: timings are wall clock.
#include <omp.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "bench_cli.h"
#include "chamfer/chamfer.h"
#include "core/errors.h"
#include "core/progress.h"
#include "io/io.h"
#include "render/render.h"
#include "synth/synth.h"
#include "templates/templates.h"

using namespace cascade;
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = kChamferDegree;

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(pos));
  const size_t j = std::min(v.size() - 1, i + 1);
  return v[i] + (pos - i) * (v[j] - v[i]);
}

// Area under the ROC curve of scores (higher = fault) for positives against negatives.
double RocArea(const std::vector<double>& pos, const std::vector<double>& neg) {
  if (pos.empty() || neg.empty()) return NAN;
  double wins = 0;
  for (double p : pos)
    for (double n : neg) wins += p > n ? 1.0 : p == n ? 0.5 : 0.0;
  return wins / (pos.size() * neg.size());
}

struct SynthRow {
  std::string name;
  std::vector<double> err[3];  // |measured - true| per angle, deg
  std::vector<double> ok_scores, fault_scores;
  double ms = 0;
  int cases = 0, not_found = 0;
  int templates = 0;
};

void PrintSynthRow(const SynthRow& r) {
  std::printf("%-22s %5d %4d | %5.2f %5.2f | %5.2f %5.2f | %5.2f %5.2f | %6.3f | %6.1f\n",
              r.name.c_str(), r.cases, r.not_found, Percentile(r.err[0], 0.5),
              Percentile(r.err[0], 0.95), Percentile(r.err[1], 0.5), Percentile(r.err[1], 0.95),
              Percentile(r.err[2], 0.5), Percentile(r.err[2], 0.95),
              RocArea(r.fault_scores, r.ok_scores), r.ms / std::max(1, r.cases));
}

// One part: a tree at a reference pose, then ok and fault scenes under both lightings.
SynthRow RunSynthObject(const ObjectModel& model, const std::string& name, int cases,
                        const InspectOptions& options, uint64_t seed, const std::string& overlays) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Camera camera = Camera::KinectV1();
  Rigid3d reference;
  reference.rotation = LookAtRotation(2 * M_PI * unit(rng), (40 + 20 * unit(rng)) * kDeg, 0.0);
  reference.translation = Eigen::Vector3d(-40 + 80 * unit(rng), -30 + 60 * unit(rng), 500);
  const PoseRanges ranges;
  ChamferTreeSummary ts;
  const ChamferTree tree = BuildInspectionTree(model, camera, reference, ranges, options, &ts);
  Renderer renderer;
  const int id = renderer.AddModel(model);
  SynthRow row;
  row.name = name;
  row.templates = static_cast<int>(tree.templates.size());
  const Eigen::Vector3d fault(0.0, 2.5 * kDeg, -3.5 * kDeg);
  for (int lighting = 0; lighting < 2; ++lighting)
    for (int k = 0; k < 2 * cases; ++k) {
      const bool is_fault = k >= cases;
      const Eigen::Vector3d truth = is_fault ? fault : Eigen::Vector3d::Zero();
      Rigid3d pose(PoseAnglesRotation(truth, false, reference.rotation), reference.translation);
      for (int a = 0; a < 3; ++a) pose.translation[a] += -5.0 + 10.0 * unit(rng);
      const cv::Mat image = RenderInspectionImage(
          renderer, id, pose, camera,
          lighting ? InspectionLighting::kRingAndSpot : InspectionLighting::kRing, rng());
      const InspectionResult res = Inspect(tree, image, options);
      ++row.cases;
      row.ms += res.time_ms;
      if (res.verdict == InspectionVerdict::kNotFound) ++row.not_found;
      // The measured angles against the truth of this scene (relative to the reference).
      const Eigen::Vector3d measured = res.angles_deviation;
      const Eigen::Vector3d true_angles = RelativePoseAngles(pose.rotation, reference.rotation);
      for (int a = 0; a < 3; ++a)
        row.err[a].push_back(std::abs(std::remainder(measured[a] - true_angles[a], 2 * M_PI)) /
                             kDeg);
      (is_fault ? row.fault_scores : row.ok_scores).push_back(measured.cwiseAbs().maxCoeff());
      if (!overlays.empty() && k == 0) {
        cv::Mat out = image.clone();
        DrawPoseContour(out, renderer, id, res.cam_from_model, camera, {0, 255, 0},
                        ToString(res.verdict));
        fs::create_directories(overlays);
        WriteImage(
            fs::path(overlays) / ("synth_" + name + "_l" + std::to_string(lighting) + ".png"), out);
      }
    }
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  std::string part = "all", models_dir, lmo_dir, overlays;
  int cases = 6, max_objects = 100;
  double weight_power = -1, prune = -1, truncation = -1, crease_deg = -1, canny_low = -1;
  int max_points = -1;
  bool texture = false, gt_cost = false;
  CLI::App app{"bench_inspect: hierarchical chamfer inspection, accuracy, ROC and speed"};
  bench::ShowDefaults(&app);
  app.add_option("--part", part, "synth, real, speed or all")
      ->check(CLI::IsMember({"synth", "real", "speed", "all"}));
  app.add_option("--lmo", lmo_dir, "LM-O dataset folder (default ../shared/data/lmo)");
  app.add_option("--cases", cases,
                 "scenes per object, lighting and class (synth); frames per "
                 "object (real)")
      ->check(CLI::PositiveNumber);
  app.add_option("--objects", max_objects, "at most this many objects per model set")
      ->check(CLI::PositiveNumber);
  app.add_option("--overlays", overlays, "write overlay PNGs here");
  app.add_option("--weight-power", weight_power,
                 "interpolation weights 1/d^P (default: the option's)");
  app.add_option("--prune", prune, "pruning factor of the node thresholds (default: the option's)");
  app.add_option("--truncation", truncation, "distance truncation, px (default: the option's)");
  app.add_option("--crease-deg", crease_deg,
                 "crease angle of the templates (default: the option's)");
  app.add_option("--max-points", max_points, "edge points per template (default: the option's)");
  app.add_option("--canny-low", canny_low,
                 "lower Canny threshold; the upper is 2.25x (default: the option's)");
  app.add_flag("--texture", texture, "texture edges of the vertex colours in the templates");
  app.add_flag("--gt-cost", gt_cost,
               "real: also print each case's best distance against the ground truth's (the ground "
               "truth's rotation, position and scale searched)");
  if (int rc = bench::ParseFlags(&app, argc, argv); rc >= 0) return rc;
  if (lmo_dir.empty())
    lmo_dir = bench::FirstExisting({"../shared/data/lmo", "../../shared/data/lmo"});
  try {
    InspectOptions options;
    if (weight_power >= 0) options.match.weight_power = weight_power;
    if (prune >= 0) options.match.prune_factor = prune;
    if (truncation > 0) options.match.truncation = truncation;
    if (crease_deg > 0) options.templates.crease_angle = crease_deg * kDeg;
    if (max_points > 0) options.templates.max_points = max_points;
    options.templates.texture_edges = options.templates.texture_edges || texture;
    if (canny_low > 0) {
      options.match.edges.canny_low = canny_low;
      options.match.edges.canny_high = 2.25 * canny_low;
    }
    std::printf("threads %d, OMP_WAIT_POLICY=%s\n", omp_get_max_threads(),
                std::getenv("OMP_WAIT_POLICY") ? std::getenv("OMP_WAIT_POLICY") : "(unset)");
    if (part == "synth" || part == "all") {
      std::printf(
          "\n== synthetic inspection scenes: default ranges (+-12 deg, step 2: 2,197 "
          "templates), %d ok + %d fault scenes per lighting ==\n",
          cases, cases);
      std::printf("%-22s %5s %4s | %-11s | %-11s | %-11s | %6s | %6s\n", "object", "cases", "nf",
                  "rho med p95", "eps med p95", "lam med p95", "ROC", "ms");
      std::vector<std::pair<std::string, ObjectModel>> objects;
      const std::vector<ObjectModel> parts = DefaultParts();
      for (int i = 0; i < std::min<int>(max_objects, parts.size()); ++i)
        objects.push_back({"part " + std::to_string(parts[i].id) + " " + parts[i].name, parts[i]});
      if (!lmo_dir.empty()) {
        const std::vector<ObjectModel> lmo = LoadObjectModels(fs::path(lmo_dir) / "models");
        for (int i = 0; i < std::min<int>(max_objects, lmo.size()); ++i)
          objects.push_back({"lmo " + std::to_string(lmo[i].id), lmo[i]});
      }
      SynthRow all;
      all.name = "all";
      for (size_t i = 0; i < objects.size(); ++i) {
        const SynthRow r =
            RunSynthObject(objects[i].second, objects[i].first, cases, options, 100 + i, overlays);
        PrintSynthRow(r);
        std::fflush(stdout);
        for (int a = 0; a < 3; ++a)
          all.err[a].insert(all.err[a].end(), r.err[a].begin(), r.err[a].end());
        all.ok_scores.insert(all.ok_scores.end(), r.ok_scores.begin(), r.ok_scores.end());
        all.fault_scores.insert(all.fault_scores.end(), r.fault_scores.begin(),
                                r.fault_scores.end());
        all.cases += r.cases;
        all.not_found += r.not_found;
        all.ms += r.ms;
      }
      PrintSynthRow(all);
      std::printf("targets: median <= 0.5 deg and p95 <= 1 deg per angle; ROC area >= 0.98\n");
    }
    if ((part == "real" || part == "all") && !lmo_dir.empty()) {
      std::printf(
          "\n== real LM-O RGB frames: reference = GT turned 3-10 deg, shifted <= 10 mm, "
          "distance off <= 3 %%; objects >= 70 %% visible, up to %d frames each ==\n",
          cases);
      std::printf("%-8s %6s %8s %8s %8s %8s\n", "object", "cases", "med deg", "p90 deg", "t med mm",
                  "ms");
      BopDataset data(lmo_dir);
      const int scene_id = data.SceneIds().at(0);
      const SceneData scene = data.ReadScene(scene_id);
      const std::vector<ObjectModel> models = LoadObjectModels(data.ModelsDir());
      std::vector<double> all_err;
      for (const ObjectModel& model : models) {
        Renderer renderer;
        const int id = renderer.AddModel(model);
        std::vector<double> err, terr, ms;
        std::mt19937_64 rng(7 + model.id);
        std::uniform_real_distribution<double> unit(0.0, 1.0);
        for (const auto& [im_id, gts] : scene.gt) {
          if (static_cast<int>(err.size()) >= cases) break;
          for (size_t g = 0; g < gts.size(); ++g) {
            if (gts[g].obj_id != model.id) continue;
            if (scene.gt_info.at(im_id)[g].visib_fract < 0.7) continue;
            const RgbdFrame frame = data.LoadFrame(scene_id, im_id, scene);
            const Rigid3d& gt = gts[g].cam_from_model;
            Eigen::Vector3d axis(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5);
            axis.normalize();
            const double angle = (3 + 7 * unit(rng)) * kDeg;
            Rigid3d reference(Eigen::AngleAxisd(angle, axis).toRotationMatrix() * gt.rotation,
                              gt.translation);
            const double phi = 2 * M_PI * unit(rng), rad = 10 * std::sqrt(unit(rng));
            reference.translation.x() += rad * std::cos(phi);
            reference.translation.y() += rad * std::sin(phi);
            reference.translation.z() *= 1 + 0.06 * (unit(rng) - 0.5);
            const ChamferTree tree =
                BuildInspectionTree(model, frame.camera, reference, PoseRanges(), options);
            const InspectionResult res = Inspect(tree, frame.rgb, options);
            if (gt_cost) {
              Rigid3d at_gt = reference;
              at_gt.rotation = gt.rotation;
              const ChamferTree one = BuildInspectionTree(
                  model, frame.camera, at_gt,
                  ParsePoseRanges("rho:0:0:1,eps:0:0:1,lambda:0:0:1", "gt"), options);
              const InspectionResult g = Inspect(one, frame.rgb, options);
              std::printf("  obj %d im %d: found %.3f px (rot err %.1f), ground truth %.3f px\n",
                          model.id, im_id, res.distance,
                          RotationAngleBetween(res.cam_from_model.rotation, gt.rotation) / kDeg,
                          g.distance);
            }
            // Modulo the object's symmetries (eggbox and glue).
            double e = 1e9;
            for (const Rigid3d& sym : model.symmetries)
              e = std::min(
                  e, RotationAngleBetween(res.cam_from_model.rotation * sym.rotation, gt.rotation));
            err.push_back(e / kDeg);
            terr.push_back((res.cam_from_model.translation - gt.translation).head<2>().norm());
            ms.push_back(res.time_ms);
            if (!overlays.empty()) {
              cv::Mat out = frame.rgb.clone();
              DrawPoseContour(out, renderer, id, gt, frame.camera, {255, 0, 0}, "", 1);
              DrawPoseContour(out, renderer, id, res.cam_from_model, frame.camera, {0, 255, 0},
                              std::to_string(model.id));
              fs::create_directories(overlays);
              WriteImage(fs::path(overlays) / ("real_obj" + std::to_string(model.id) + "_im" +
                                               std::to_string(im_id) + ".png"),
                         out);
            }
          }
        }
        all_err.insert(all_err.end(), err.begin(), err.end());
        std::printf("%-8d %6zu %8.2f %8.2f %8.2f %8.1f\n", model.id, err.size(),
                    Percentile(err, 0.5), Percentile(err, 0.9), Percentile(terr, 0.5),
                    Percentile(ms, 0.5));
        std::fflush(stdout);
      }
      std::printf("%-8s %6zu %8.2f %8.2f\n", "all", all_err.size(), Percentile(all_err, 0.5),
                  Percentile(all_err, 0.9));
      std::printf("targets: median <= 2 deg, 90th percentile <= 5 deg per object\n");
    }
    if (part == "speed" || part == "all") {
      std::printf(
          "\n== speed: Table 1 hierarchy 1 (abs rho 0-180/2, eps 18-72/6, lambda "
          "-12-12/6), synthetic images, tree against flat in the same run ==\n");
      const PoseRanges ranges =
          ParsePoseRanges("abs,rho:0:180:2,eps:18:72:6,lambda:-12:12:6", "hierarchy 1");
      std::vector<ObjectModel> objects = {DefaultParts().at(0)};
      if (!lmo_dir.empty())
        objects.push_back(LoadObjectModels(fs::path(lmo_dir) / "models", {1})[0]);
      std::printf("%-10s %9s %7s %9s %9s %9s %9s %8s %10s %10s %7s\n", "object", "templates",
                  "levels", "build s", "tree ms", "flat ms", "speed-up", "matched", "evals",
                  "flat evals", "same");
      for (const ObjectModel& model : objects) {
        const Camera camera = Camera::KinectV1();
        Rigid3d reference(LookAtRotation(40 * kDeg, 48 * kDeg, 0.0), Eigen::Vector3d(0, 0, 500));
        Timer build;
        ChamferTreeSummary ts;
        const ChamferTree tree =
            BuildInspectionTree(model, camera, reference, ranges, options, &ts);
        const double build_s = build.ElapsedMs() / 1000;
        Renderer renderer;
        const int id = renderer.AddModel(model);
        std::mt19937_64 rng(3);
        std::uniform_real_distribution<double> unit(0.0, 1.0);
        std::vector<double> tree_ms, flat_ms, matched, evals, flat_evals;
        int same = 0;
        const int images = 4;
        for (int k = 0; k < images; ++k) {
          Rigid3d pose(LookAtRotation((40 + 20 * unit(rng)) * kDeg, (30 + 20 * unit(rng)) * kDeg,
                                      (-6 + 12 * unit(rng)) * kDeg),
                       reference.translation);
          for (int a = 0; a < 3; ++a) pose.translation[a] += -5.0 + 10.0 * unit(rng);
          const cv::Mat image =
              RenderInspectionImage(renderer, id, pose, camera, InspectionLighting::kRing, rng());
          const InspectionResult t = Inspect(tree, image, options, false);
          const InspectionResult f = Inspect(tree, image, options, true);
          tree_ms.push_back(t.time_ms);
          flat_ms.push_back(f.time_ms);
          matched.push_back(t.match.templates_matched);
          evals.push_back(static_cast<double>(t.match.evaluations));
          flat_evals.push_back(static_cast<double>(f.match.evaluations));
          same +=
              !t.best.empty() && !f.best.empty() && t.best[0].template_id == f.best[0].template_id;
        }
        const double tm = Percentile(tree_ms, 0.5), fm = Percentile(flat_ms, 0.5);
        std::printf("%-10d %9zu %7d %9.1f %9.1f %9.1f %8.1fx %8.0f %10.0f %10.0f %4d/%d\n",
                    model.id, tree.templates.size(), tree.levels, build_s, tm, fm, fm / tm,
                    Percentile(matched, 0.5), Percentile(evals, 0.5), Percentile(flat_evals, 0.5),
                    same, images);
        std::fflush(stdout);
      }
      std::printf("target: <= 200 ms per image on 2 cores for 4,550 templates\n");
    }
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}

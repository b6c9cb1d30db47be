// bench_edgelets: RGB-only detection by edgelet constellations (Appendix B) on the real LM-O RGB
// frames and on synthetic any-pose frames of the embedded parts: DR/FPPI per object, COCO AP, the
// template pyramid's LINE2D search on the RGB alone as the baseline, and speed (the Hough-based
// tracing against the exhaustive one on the same frames).
//
//   bench_edgelets [--part real|synth|speed|all] [--lmo DIR] [--frames N] [--codebook FILE]
//                  [--view-step-deg D] [--bounce K] [--traces T] [--overlays DIR]
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/imgproc.hpp>

#include "bench_cli.h"
#include "core/errors.h"
#include "core/image_ops.h"
#include "core/progress.h"
#include "edgelets/edgelets.h"
#include "eval/eval.h"
#include "io/io.h"
#include "pyramid/pyramid.h"
#include "render/render.h"
#include "synth/synth.h"

using namespace cascade;
namespace fs = std::filesystem;

namespace {

struct Frame2d {
  int key = 0;
  cv::Mat bgr;
  Camera camera;
  std::vector<GtBox2d> gt;
};

struct MethodResult {
  std::vector<Detection2d> detections;
  double ms = 0;           // sum over frames
  EdgeletSummary summary;  // sums (edgelets method)
};

void Report(const std::string& title, const std::vector<Frame2d>& frames, const MethodResult& r,
            const std::vector<int>& ids) {
  std::vector<GtBox2d> gts;
  for (const Frame2d& f : frames) gts.insert(gts.end(), f.gt.begin(), f.gt.end());
  const int n = static_cast<int>(frames.size());
  Detection2dOptions options;
  const auto overall = DrFppiCurve(gts, r.detections, n, options);
  const auto per = DrFppiCurvesPerObject(gts, r.detections, n, options);
  const Ap2d ap = AveragePrecisionCoco(gts, r.detections, options);
  std::printf("\n%s: %d frames, %.0f ms per frame\n", title.c_str(), n, r.ms / std::max(1, n));
  std::printf("  %-6s %6s %9s %9s %7s\n", "obj", "inst", "DR@0.5", "DR@1", "AP");
  double mean05 = 0, mean1 = 0;
  int counted = 0;
  for (int id : ids) {
    int inst = 0;
    for (const GtBox2d& g : gts)
      if (g.obj_id == id && g.visib_fract >= options.min_visib_fract) ++inst;
    const auto it = per.find(id);
    const double d05 = it == per.end() ? 0 : DetectionRateAtFppi(it->second, 0.5);
    const double d1 = it == per.end() ? 0 : DetectionRateAtFppi(it->second, 1.0);
    const auto a = ap.per_object.find(id);
    std::printf("  %-6d %6d %8.1f%% %8.1f%% %7.3f\n", id, inst, 100 * d05, 100 * d1,
                a == ap.per_object.end() ? 0.0 : a->second);
    if (inst > 0) {
      mean05 += d05;
      mean1 += d1;
      ++counted;
    }
  }
  std::printf(
      "  %-6s %6s %8.1f%% %8.1f%% %7.3f   (mean over objects; all instances pooled: "
      "DR@0.5 %.1f%%, DR@1 %.1f%%; AP50 %.3f)\n",
      "mean", "", 100 * mean05 / std::max(1, counted), 100 * mean1 / std::max(1, counted), ap.ap,
      100 * DetectionRateAtFppi(overall, 0.5), 100 * DetectionRateAtFppi(overall, 1.0), ap.ap50);
}

// Where the true detections rank: per instance at least 50 % visible, the best-ranked detection of
// its object with IoU >= 0.5 (any score), and the scores of true and false detections.
void Diagnose(const std::vector<Frame2d>& frames, const std::vector<Detection2d>& detections) {
  int instances = 0, found = 0, top1 = 0, top5 = 0, top20 = 0;
  double true_score = 0, false_score = 0;
  int true_n = 0, false_n = 0;
  for (const Frame2d& f : frames) {
    std::vector<Detection2d> mine;
    for (const Detection2d& d : detections)
      if (d.im_key == f.key) mine.push_back(d);
    std::stable_sort(mine.begin(), mine.end(),
                     [](const Detection2d& a, const Detection2d& b) { return a.score > b.score; });
    std::vector<bool> is_true(mine.size(), false);
    for (const GtBox2d& g : f.gt) {
      if (g.visib_fract < 0.5 || g.bbox_visib.empty()) continue;
      ++instances;
      for (size_t k = 0; k < mine.size(); ++k) {
        if (mine[k].obj_id != g.obj_id || BoxIoU(mine[k].bbox, g.bbox_visib) < 0.5) continue;
        ++found;
        top1 += k < 1;
        top5 += k < 5;
        top20 += k < 20;
        is_true[k] = true;
        break;
      }
    }
    for (size_t k = 0; k < mine.size(); ++k)
      (is_true[k] ? true_score : false_score) += mine[k].score, ++(is_true[k] ? true_n : false_n);
  }
  std::printf(
      "  diagnosis: %d instances >= 50 %% visible; a detection of the object at IoU >= 0.5 "
      "exists for %d, ranked first in its frame %d, in the top 5 %d, top 20 %d; mean score "
      "true %.3f (%d), false %.3f (%d)\n",
      instances, found, top1, top5, top20, true_score / std::max(1, true_n), true_n,
      false_score / std::max(1, false_n), false_n);
}

MethodResult RunEdgelets(const EdgeletCodebook& book, const std::vector<Frame2d>& frames,
                         const EdgeletDetectOptions& options, const std::string& overlays) {
  MethodResult r;
  for (const Frame2d& f : frames) {
    EdgeletSummary s;
    Timer t;
    const auto found = DetectEdgelets(book, f.bgr, f.camera, options, &s);
    r.ms += t.ElapsedMs();
    r.summary.edgelets += s.edgelets;
    r.summary.tracing.constellations += s.tracing.constellations;
    r.summary.tracing.stripe_queries += s.tracing.stripe_queries;
    r.summary.matches += s.matches;
    r.summary.hypotheses += s.hypotheses;
    r.summary.clusters += s.clusters;
    r.summary.edges_ms += s.edges_ms;
    r.summary.trace_ms += s.trace_ms;
    r.summary.vote_ms += s.vote_ms;
    r.summary.verify_ms += s.verify_ms;
    for (const EdgeletDetection& d : found)
      r.detections.push_back({f.key, d.obj_id, d.score, d.bbox});
    if (!overlays.empty()) {
      cv::Mat out = f.bgr.clone();
      for (const GtBox2d& g : f.gt) cv::rectangle(out, g.bbox_visib, cv::Scalar(255, 255, 255), 1);
      for (size_t i = 0; i < found.size() && i < 12; ++i) {
        const EdgeletDetection& d = found[i];
        const cv::Scalar colour = i == 0 ? cv::Scalar(0, 255, 0) : cv::Scalar(0, 160, 255);
        cv::rectangle(out, d.bbox, colour, 2);
        if (i < 5) DrawEdgeletContour(out, book, d, colour);
        char label[64];
        std::snprintf(label, sizeof(label), "%d %.2f", d.obj_id, d.score);
        cv::putText(out, label, d.bbox.tl() + cv::Point(2, 14), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                    colour, 1, cv::LINE_AA);
      }
      fs::create_directories(overlays);
      WriteImage(fs::path(overlays) / ("edgelets_" + std::to_string(f.key) + ".png"), out);
    }
  }
  const double n = std::max<size_t>(1, frames.size());
  std::printf(
      "  per frame: %.0f edgelets, %.0f constellations, %.0f matched, %.0f hypotheses, %.0f "
      "clusters; edges %.0f ms, tracing %.0f ms, votes %.0f ms, verification %.0f ms\n",
      r.summary.edgelets / n, r.summary.tracing.constellations / n, r.summary.matches / n,
      r.summary.hypotheses / n, r.summary.clusters / n, r.summary.edges_ms / n,
      r.summary.trace_ms / n, r.summary.vote_ms / n, r.summary.verify_ms / n);
  return r;
}

std::vector<Frame2d> LoadLmoFrames(const std::string& lmo_dir, int max_frames) {
  BopDataset data(lmo_dir);
  std::vector<Frame2d> frames;
  for (int scene_id : data.SceneIds()) {
    const SceneData scene = data.ReadScene(scene_id);
    for (const auto& [im_id, gts] : scene.gt) {
      if (max_frames > 0 && static_cast<int>(frames.size()) >= max_frames) break;
      Frame2d f;
      f.key = scene_id * 100000 + im_id;
      const RgbdFrame frame = data.LoadFrame(scene_id, im_id, scene);
      f.bgr = frame.rgb;
      f.camera = frame.camera;
      const auto info = scene.gt_info.find(im_id);
      for (size_t k = 0; k < gts.size(); ++k) {
        GtBox2d g;
        g.im_key = f.key;
        g.obj_id = gts[k].obj_id;
        if (info != scene.gt_info.end() && k < info->second.size()) {
          g.bbox_visib = info->second[k].bbox_visib;
          g.visib_fract = info->second[k].visib_fract;
        }
        f.gt.push_back(g);
      }
      frames.push_back(std::move(f));
    }
  }
  return frames;
}

// The baseline: the template pyramid's LINE2D search on the RGB alone, called through the library
// API, each match boxed (no depth tests), per object; the pyramids are cached in `cache_dir`.
MethodResult RunLine2d(const std::vector<ObjectModel>& models, const Camera& camera,
                       const std::vector<Frame2d>& frames, const std::string& cache_dir) {
  PyramidOptions options;
  // LM-O's objects lie 360-1430 mm away, seen from above the table.
  options.grid.latitude_step = 6.0 * M_PI / 180;
  options.grid.longitude_step = 10.0 * M_PI / 180;
  options.grid.radius_min = 600;
  options.grid.radius_max = 1300;
  options.grid.radius_step = 100;
  Renderer renderer;
  std::vector<TemplatePyramid> pyramids;
  Timer build;
  for (const ObjectModel& m : models) {
    const fs::path path = fs::path(cache_dir) / ("obj_" + std::to_string(m.id) + ".pyr");
    if (!cache_dir.empty() && fs::exists(path)) {
      pyramids.push_back(LoadTemplatePyramid(path));
      continue;
    }
    const int index = renderer.AddModel(m);
    pyramids.push_back(BuildTemplatePyramid(m, renderer, index, camera, options));
    if (!cache_dir.empty()) {
      fs::create_directories(cache_dir);
      SaveTemplatePyramid(path, pyramids.back());
    }
  }
  std::printf(
      "\nLINE2D baseline: %zu templates per object (latitude 0-84 deg in 6, longitude 10, r "
      "600-1300 mm in 100), ready in %.1f s\n",
      pyramids.front().templates.size(), build.ElapsedMs() / 1000);
  MethodResult r;
  for (const Frame2d& f : frames) {
    RgbdFrame frame;
    frame.rgb = f.bgr;
    frame.camera = f.camera;
    Timer t;
    for (const TemplatePyramid& p : pyramids) {
      PyramidSearchOptions search = p.options.search;
      search.max_results = 20;
      for (const PyramidMatch& m : MatchPyramid(p, frame, search))
        r.detections.push_back({f.key, p.obj_id, m.score, m.box});
    }
    r.ms += t.ElapsedMs();
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string part = "all", lmo_dir, codebook_path, overlays;
  int synth_scenes = 4, max_screened = -1;
  bool diagnose = false, baseline = true;
  std::string pyramid_cache;
  int frames_max = 0, bounce = -1, traces = -1, detect_bounce = -1, max_verified = -1;
  double view_step = -1, min_score = 0.3, tolerance = -1, delta_step = -1;
  std::vector<double> object_sizes;
  int phi_bins = -1;
  double clutter_weight = -1, colour_weight = -1;
  CLI::App app{"bench_edgelets: RGB-only detection by edgelet constellations"};
  bench::ShowDefaults(&app);
  app.add_option("--part", part, "real, synth, speed or all")
      ->check(CLI::IsMember({"real", "synth", "speed", "all"}));
  app.add_option("--lmo", lmo_dir, "LM-O dataset folder (default ../shared/data/lmo)");
  app.add_option("--frames", frames_max, "at most this many frames per set (0 = all)");
  app.add_option("--synth-scenes", synth_scenes, "synthetic scenes of 5 frames each");
  app.add_option("--codebook", codebook_path,
                 "LM-O codebook: read when it exists, else trained and written here");
  app.add_option("--view-step-deg", view_step, "training view step (default: the option's)");
  app.add_option("--bounce", bounce, "training bounce (default: the option's)");
  app.add_option("--detect-bounce", detect_bounce, "detection bounce k (default: the option's)");
  app.add_option("--traces", traces, "detection traces per start (default: the option's)");
  app.add_option("--max-screened", max_screened, "places screened (default: the option's)");
  app.add_option("--max-verified", max_verified, "clusters verified (default: the option's)");
  app.add_option("--phi-bins", phi_bins, "descriptor orientation bins (default: the option's)");
  app.add_option("--delta-step", delta_step, "descriptor ln(delta) bin (default: the option's)");
  app.add_option("--object-sizes", object_sizes,
                 "training sizes, px at 640x480 (default: the option's)")
      ->delimiter(',');
  app.add_option("--clutter-weight", clutter_weight,
                 "weight of the interior clutter (default: the option's)");
  app.add_option("--colour-weight", colour_weight,
                 "weight of the interior colour (default: the option's)");
  app.add_option("--tolerance", tolerance, "verification tolerance, px at 320x240");
  app.add_option("--min-score", min_score, "lowest score kept (the curves sweep above it)");
  app.add_option("--overlays", overlays, "write overlay PNGs here");
  app.add_flag("!--no-baseline", baseline, "skip the LINE2D baseline on the real frames");
  app.add_option("--pyramid-cache", pyramid_cache,
                 "folder of the baseline's pyramids: read when there, else built and written");
  app.add_flag("--diagnose", diagnose,
               "real: where the true detections rank and how they score against false ones");
  if (int rc = bench::ParseFlags(&app, argc, argv); rc >= 0) return rc;
  if (lmo_dir.empty())
    lmo_dir = bench::FirstExisting({"../shared/data/lmo", "../../shared/data/lmo"});
  try {
    std::printf("threads %d, OMP_WAIT_POLICY=%s\n", omp_get_max_threads(),
                std::getenv("OMP_WAIT_POLICY") ? std::getenv("OMP_WAIT_POLICY") : "(unset)");
    EdgeletTrainOptions train;
    if (view_step > 0) train.views.view_step = view_step * M_PI / 180;
    if (bounce > 0) train.tracing.bounce = bounce;
    if (phi_bins > 0) train.descriptor.phi_bins = phi_bins;
    if (delta_step > 0) train.descriptor.delta_log_step = delta_step;
    if (!object_sizes.empty()) train.object_sizes = object_sizes;
    if (detect_bounce > 0) train.tracing.detect_bounce = detect_bounce;
    if (traces > 0) train.tracing.traces = traces;
    EdgeletDetectOptions detect;
    detect.min_score = min_score;
    if (max_verified > 0) detect.max_verified = max_verified;
    if (max_screened > 0) detect.max_screened = max_screened;
    if (tolerance > 0) detect.tolerance = tolerance;
    if (clutter_weight >= 0) detect.clutter_weight = clutter_weight;
    if (colour_weight >= 0) detect.colour_weight = colour_weight;
    if ((part == "real" || part == "all") && !lmo_dir.empty()) {
      const std::vector<ObjectModel> models = LoadObjectModels(fs::path(lmo_dir) / "models");
      const Camera camera = ReadCameraJson(fs::path(lmo_dir) / "camera.json");
      EdgeletCodebook book;
      if (!codebook_path.empty() && fs::exists(codebook_path)) {
        book = ReadEdgeletCodebook(codebook_path);
      } else {
        EdgeletTrainSummary ts;
        book = TrainEdgeletCodebook(models, camera, train, &ts);
        std::printf(
            "trained %zu objects: %d views, %.0f edgelets per view, %lld constellations, %lld "
            "entries under %lld keys (%lld keys over the bucket limit dropped), %.1f s\n",
            models.size(), ts.views, static_cast<double>(ts.edgelets) / std::max(1, ts.views),
            ts.constellations, ts.entries, ts.keys, ts.dropped_keys, ts.ms / 1000);
        if (!codebook_path.empty()) WriteEdgeletCodebook(codebook_path, book);
      }
      // Detection-time tracing options can differ from the trained ones.
      if (detect_bounce > 0) book.options.tracing.detect_bounce = detect_bounce;
      if (traces > 0) book.options.tracing.traces = traces;
      const std::vector<Frame2d> frames = LoadLmoFrames(lmo_dir, frames_max);
      std::vector<int> ids;
      for (const ObjectModel& m : models) ids.push_back(m.id);
      const MethodResult edgelets = RunEdgelets(book, frames, detect, overlays);
      Report("== real LM-O RGB frames, edgelet constellations", frames, edgelets, ids);
      if (diagnose) Diagnose(frames, edgelets.detections);
      if (baseline) {
        const MethodResult line2d = RunLine2d(models, camera, frames, pyramid_cache);
        Report("== real LM-O RGB frames, LINE2D pyramid on the RGB (baseline)", frames, line2d,
               ids);
        if (diagnose) Diagnose(frames, line2d.detections);
      }
      if (part == "all" || part == "speed") {
        // The same frames' edgelets, traced with the Hough index and exhaustively (same seed: the
        // same constellations).
        double hough_ms = 0, exhaustive_ms = 0;
        long long hough_n = 0, exhaustive_n = 0, queries = 0;
        for (const Frame2d& f : frames) {
          const EdgeletImage image =
              ExtractEdgeletImage(f.bgr, book.options.edgelets, 4 * detect.tolerance);
          TracingOptions tracing = book.options.tracing;
          for (bool hough : {true, false}) {
            tracing.hough = hough;
            TracingSummary ts;
            const auto cs = TraceConstellations(image.edgelets, f.bgr.size(), image.scale, tracing,
                                                false, 0, &ts);
            (hough ? hough_ms : exhaustive_ms) += ts.ms;
            (hough ? hough_n : exhaustive_n) += static_cast<long long>(cs.size());
            if (hough) queries += ts.stripe_queries;
          }
        }
        const double n = std::max<size_t>(1, frames.size());
        std::printf(
            "\n== tracing speed on the same %zu frames: Hough-based %.1f ms, exhaustive %.1f ms "
            "per "
            "frame (%.1fx), %.0f stripe queries per frame; constellations %lld and %lld (equal: "
            "%s)\n",
            frames.size(), hough_ms / n, exhaustive_ms / n,
            exhaustive_ms / std::max(1e-9, hough_ms), queries / n, hough_n, exhaustive_n,
            hough_n == exhaustive_n ? "yes" : "no");
      }
    }
    if (part == "synth" || part == "all") {
      SynthOptions so;
      so.num_scenes = synth_scenes;
      so.frames_per_scene = 5;
      so.seed = 7;
      so.upright = false;
      so.progress = false;
      Synthesizer synth(so);
      std::vector<Frame2d> frames;
      for (int s = 0; s < so.num_scenes; ++s) {
        const SynthScene scene = synth.MakeScene(s);
        for (int i = 0; i < so.frames_per_scene; ++i) {
          const SynthFrame sf = synth.RenderFrame(scene, i);
          Frame2d f;
          f.key = s * 100000 + i;
          f.bgr = sf.rgb;
          f.camera = sf.camera;
          for (size_t k = 0; k < sf.gt.size(); ++k)
            f.gt.push_back(
                {f.key, sf.gt[k].obj_id, sf.gt_info[k].bbox_visib, sf.gt_info[k].visib_fract});
          frames.push_back(std::move(f));
        }
      }
      EdgeletTrainSummary ts;
      EdgeletCodebook book = TrainEdgeletCodebook(synth.targets(), so.camera, train, &ts);
      std::printf("\ntrained the %zu embedded parts: %d views, %lld entries, %.1f s\n",
                  synth.targets().size(), ts.views, ts.entries, ts.ms / 1000);
      if (detect_bounce > 0) book.options.tracing.detect_bounce = detect_bounce;
      if (traces > 0) book.options.tracing.traces = traces;
      std::vector<int> ids;
      for (const ObjectModel& m : synth.targets()) ids.push_back(m.id);
      const MethodResult edgelets =
          RunEdgelets(book, frames, detect, overlays.empty() ? "" : overlays + "/synth");
      Report("== synthetic any-pose frames of the embedded parts, edgelet constellations", frames,
             edgelets, ids);
      if (diagnose) Diagnose(frames, edgelets.detections);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}

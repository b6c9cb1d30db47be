// cascade detect: runs the detection cascade (and optionally PSO refinement) on one frame.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <opencv2/imgproc.hpp>

#include "cli_util.h"
#include "commands.h"
#include "core/errors.h"
#include "core/progress.h"
#include "edgelets/edgelets.h"
#include "io/config.h"
#include "io/io.h"
#include "pipeline/pipeline.h"
#include "render/render.h"

namespace cascade::tools {
namespace {

namespace fs = std::filesystem;

struct DetectFlags {
  std::string rgbd;
  std::string templates;
  std::string models;
  std::string objects;
  std::string refine;
  std::string candidates;
  std::string pyramid;
  std::string edgelets;
  int pyramid_levels = 0;
  std::string out;
  std::string overlay;
  double min_score = -1;
  int max_detections = -1;
  CommonFlags common;
};

FrameDetections ToRecords(const std::string& frame_name, const DetectionOutput& out) {
  FrameDetections r;
  r.frame = frame_name;
  const StageStats& s = out.stats;
  r.time_ms = {{"features", s.features_ms}, {"prefilter", s.prefilter_ms},
               {"hashing", s.hashing_ms},   {"verify", s.verify_ms},
               {"nms", s.nms_ms},           {"refine", s.refine_ms},
               {"final", s.final_ms},       {"total", s.total_ms}};
  r.counts = {{"windows", s.windows},
              {"prefilter", s.after_prefilter},
              {"depth_gate", s.after_depth_gate},
              {"candidates", s.candidates},
              {"verified", s.verified},
              {"nms", s.after_nms},
              {"final", s.after_final}};
  for (const Detection& d : out.detections) {
    DetectionRecord rec;
    rec.obj_id = d.obj_id;
    rec.score = d.score;
    rec.bbox = d.bbox;
    rec.template_id = static_cast<int>(d.template_id);
    rec.scale = d.scale;
    rec.cam_from_model = d.cam_from_model;
    if (d.refine) {
      RefineRecord refine;
      refine.initial_score = d.refine->initial_objective;
      refine.final_score = d.refine->final_objective;
      refine.generations = d.refine->generations;
      refine.termination = ToString(d.refine->termination);
      refine.hypothesis = d.hypothesis;
      refine.hypotheses_refined = d.hypotheses_refined;
      rec.refine = refine;
    }
    rec.score_parts = ScoreParts(d);
    r.detections.push_back(rec);
  }
  return r;
}

// Distinct colours for overlays (BGR).
cv::Scalar OverlayColor(int i) {
  static const cv::Scalar kColors[] = {{0, 255, 0},     {0, 200, 255},  {255, 128, 0},
                                       {255, 0, 255},   {0, 0, 255},    {255, 255, 0},
                                       {128, 255, 128}, {200, 128, 255}};
  return kColors[i % 8];
}

// RGB only (no depth, or no template DB): the edgelet detections are the output, 2D boxes with a
// coarse pose.
void RunEdgeletsRgb(const DetectFlags& f, const DetectorOptions& options, const RgbdFrame& frame) {
  Timer load;
  const EdgeletCodebook book = ReadEdgeletCodebook(f.edgelets);
  for (int id : options.objects) {
    if (book.FindObject(id)) continue;
    std::ostringstream has;
    for (size_t k = 0; k < book.objects.size(); ++k)
      has << (k ? "," : "") << book.objects[k].obj_id;
    throw InputError("--objects: object " + std::to_string(id) + " is not in the codebook " +
                     f.edgelets + " (it has " + has.str() + ")");
  }
  const double load_ms = load.ElapsedMs();
  EdgeletDetectOptions eo;
  if (!f.common.config.empty())
    LoadOptionsFile(f.common.config, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr,
                    &eo);
  eo.objects = options.objects;
  eo.seed = static_cast<uint64_t>(f.common.seed);
  if (f.min_score >= 0) eo.min_score = f.min_score;
  if (f.max_detections >= 0) eo.max_detections = f.max_detections;
  EdgeletSummary s;
  const std::vector<EdgeletDetection> found = DetectEdgelets(book, frame.rgb, frame.camera, eo, &s);
  if (!f.common.quiet) {
    std::printf(
        "detect %s: edgelets (RGB only), %zu objects (codebook loaded in %.0f ms)\n"
        "  edges      %6d edgelets  %7.1f ms\n"
        "  tracing    %6lld constellations %7.1f ms\n"
        "  votes      %6lld matched, %lld hypotheses, %lld places %7.1f ms\n"
        "  verify     %6lld verified, %lld passed %7.1f ms\n"
        "  nms        %6lld detections %7.1f ms\n"
        "  total      %7.1f ms\n",
        f.rgbd.c_str(), book.objects.size(), load_ms, s.edgelets, s.edges_ms,
        s.tracing.constellations, s.trace_ms, s.matches, s.hypotheses, s.clusters, s.vote_ms,
        s.verified, s.passed, s.verify_ms, s.detections, s.nms_ms, s.total_ms);
    std::printf("\n  %3s %5s %6s %5s %20s %6s %8s %8s %8s\n", "#", "obj", "score", "votes",
                "box x,y,w,h", "view", "t_x", "t_y", "t_z");
    for (size_t i = 0; i < found.size(); ++i) {
      const EdgeletDetection& d = found[i];
      char box[48];
      std::snprintf(box, sizeof(box), "%d,%d,%d,%d", d.bbox.x, d.bbox.y, d.bbox.width,
                    d.bbox.height);
      const Eigen::Vector3d& t = d.cam_from_model.translation;
      std::printf("  %3zu %5d %6.3f %5d %20s %6d %8.1f %8.1f %8.1f\n", i + 1, d.obj_id, d.score,
                  d.votes, box, d.view, t.x(), t.y(), t.z());
    }
    if (found.empty()) std::printf("  (no detections)\n");
  }
  if (!f.out.empty()) {
    FrameDetections r;
    r.frame = f.rgbd;
    r.time_ms = {{"edges", s.edges_ms},   {"tracing", s.trace_ms}, {"votes", s.vote_ms},
                 {"verify", s.verify_ms}, {"nms", s.nms_ms},       {"total", s.total_ms}};
    r.counts = {{"edgelets", s.edgelets},    {"constellations", s.tracing.constellations},
                {"matched", s.matches},      {"hypotheses", s.hypotheses},
                {"places", s.clusters},      {"verified", s.verified},
                {"detections", s.detections}};
    for (const EdgeletDetection& d : found) {
      DetectionRecord rec;
      rec.obj_id = d.obj_id;
      rec.score = d.score;
      rec.bbox = d.bbox;
      rec.template_id = d.view;
      rec.scale = d.scale;
      rec.cam_from_model = d.cam_from_model;
      rec.score_parts = {{"coverage", d.coverage},
                         {"clutter", d.clutter},
                         {"colour", d.colour},
                         {"votes", static_cast<double>(d.votes)},
                         {"rotation_deg", d.rotation * 180 / M_PI}};
      r.detections.push_back(rec);
    }
    WriteDetectionsJson(f.out, r);
    if (!f.common.quiet) std::printf("wrote %s\n", f.out.c_str());
  }
  if (!f.overlay.empty()) {
    cv::Mat image = frame.rgb.clone();
    for (size_t i = 0; i < found.size(); ++i) {
      const EdgeletDetection& d = found[i];
      const cv::Scalar color = OverlayColor(static_cast<int>(i));
      DrawEdgeletContour(image, book, d, color);
      cv::rectangle(image, d.bbox, color, 2);
      char label[64];
      std::snprintf(label, sizeof(label), "obj %d  %.2f", d.obj_id, d.score);
      cv::putText(image, label, d.bbox.tl() + cv::Point(2, -4), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                  color, 1, cv::LINE_AA);
    }
    WriteImage(f.overlay, image);
    if (!f.common.quiet) std::printf("wrote %s\n", f.overlay.c_str());
  }
}

void RunDetect(const DetectFlags& f) {
  ApplyCommonFlags(f.common);
  DetectorOptions options;
  if (!f.common.config.empty())
    LoadOptionsFile(f.common.config, nullptr, nullptr, &options, nullptr);
  if (!f.objects.empty()) options.objects = ParseIdList(f.objects, "--objects");
  if (!f.refine.empty()) options.refine = ParseRefineMode(f.refine);
  if (!f.candidates.empty()) options.candidates = ParseCandidateSource(f.candidates);
  if (f.pyramid_levels > 0) options.pyramid_levels = f.pyramid_levels;
  // With refinement the threshold is the final score's, without it the cascade's m / 4.
  if (f.min_score >= 0) {
    (options.refine != RefineMode::kNone && options.final_verify.enabled
         ? options.final_verify.min_score
         : options.min_score) = f.min_score;
  }
  if (f.max_detections >= 0) options.max_detections = f.max_detections;
  options.pso.swarm.seed = f.common.seed;

  // The frame first: a bad frame folder is reported before the (slow) DB load. Every candidate
  // generator but the edgelets (hashing, the pyramid, exhaustive LINE2D) needs depth.
  RgbdFrame frame = ReadFrameFolder(f.rgbd);
  if (options.candidates == CandidateSource::kEdgelets) {
    CASCADE_INPUT_CHECK(!f.edgelets.empty(),
                        "--candidates edgelets needs --edgelets FILE (from `cascade train "
                        "--edgelets`)");
    if (!frame.HasDepth() || f.templates.empty()) return RunEdgeletsRgb(f, options, frame);
  }
  CASCADE_INPUT_CHECK(!f.templates.empty(),
                      "--templates DB is required (only --candidates "
                      "edgelets runs without it, on the RGB alone)");
  CASCADE_INPUT_CHECK(frame.HasDepth(), (fs::path(f.rgbd) / "depth.png").string()
                                            << ": missing; --candidates "
                                            << ToString(options.candidates)
                                            << " needs a depth image");

  Timer load;
  auto db = std::make_shared<TemplateDb>(LoadTemplateDb(f.templates, /*with_masks=*/false));
  for (int id : options.objects) {
    if (db->FindObject(id)) continue;
    std::ostringstream has;
    for (size_t k = 0; k < db->objects.size(); ++k) has << (k ? "," : "") << db->objects[k].obj_id;
    throw InputError("--objects: object " + std::to_string(id) + " is not in the template DB " +
                     f.templates + " (it has " + has.str() + ")");
  }
  std::vector<ObjectModel> models;
  if (!f.models.empty()) {
    std::vector<int> ids;
    for (const ObjectEntry& o : db->objects) ids.push_back(o.obj_id);
    models = LoadObjectModels(f.models, ids);
  }
  CASCADE_INPUT_CHECK(
      options.refine == RefineMode::kNone || !f.models.empty(),
      "--refine " << ToString(options.refine) << " needs the meshes: give --models DIR");
  const bool pyramid = options.candidates == CandidateSource::kPyramid ||
                       options.candidates == CandidateSource::kExhaustive;
  const bool edgelets = options.candidates == CandidateSource::kEdgelets;
  CASCADE_INPUT_CHECK(!edgelets || !f.models.empty(),
                      "--candidates edgelets with depth and --templates needs --models DIR (its "
                      "hypotheses are verified with rendered templates)");
  CASCADE_INPUT_CHECK(
      !pyramid || (!f.models.empty() && !f.pyramid.empty()),
      "--candidates " << ToString(options.candidates) << " needs --pyramid DIR and --models DIR");
  Detector detector(db, std::move(models), options);
  if (pyramid) {
    std::vector<int> ids = options.objects;
    if (ids.empty())
      for (const ObjectEntry& o : db->objects) ids.push_back(o.obj_id);
    detector.SetPyramids(LoadPyramids(f.pyramid, ids));
  }
  if (edgelets)
    detector.SetEdgelets(std::make_shared<EdgeletCodebook>(ReadEdgeletCodebook(f.edgelets)));
  const double load_ms = load.ElapsedMs();

  const DetectionOutput out = detector.Detect(frame);
  for (const std::string& w : out.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());

  if (!f.common.quiet) {
    const StageStats& s = out.stats;
    std::printf("detect %s: %zu templates of %zu objects (loaded in %.0f ms), %d scales\n",
                f.rgbd.c_str(), db->templates.size(), db->objects.size(), load_ms, s.scales);
    std::fputs(s.Summary().c_str(), stdout);
    std::printf("\n  %3s %5s %6s %6s %8s %8s %8s %s\n", "#", "obj", "score", "m/4", "t_x", "t_y",
                "t_z", "refine");
    for (size_t i = 0; i < out.detections.size(); ++i) {
      const Detection& d = out.detections[i];
      const Eigen::Vector3d& t = d.cam_from_model.translation;
      std::string refine = "-";
      if (d.refine) {
        char buf[96];
        std::snprintf(buf, sizeof(buf), "%s, %d gen, %.0f ms",
                      ToString(d.refine->termination).c_str(), d.refine->generations,
                      d.refine->time_ms);
        refine = buf;
      }
      std::printf("  %3zu %5d %6.3f %6.3f %8.1f %8.1f %8.1f %s\n", i + 1, d.obj_id, d.score,
                  d.verify_score, t.x(), t.y(), t.z(), refine.c_str());
      if (d.final) std::printf("      %s\n", d.final->Summary().c_str());
    }
    if (out.detections.empty()) std::printf("  (no detections)\n");
  }
  if (!f.out.empty()) {
    WriteDetectionsJson(f.out, ToRecords(f.rgbd, out));
    if (!f.common.quiet) std::printf("wrote %s\n", f.out.c_str());
  }
  if (!f.overlay.empty()) {
    cv::Mat image = frame.rgb.clone();
    for (size_t i = 0; i < out.detections.size(); ++i) {
      const Detection& d = out.detections[i];
      char label[64];
      std::snprintf(label, sizeof(label), "obj %d  %.2f", d.obj_id, d.score);
      const int index = detector.RenderIndex(d.obj_id);
      if (index >= 0) {
        DrawPoseContour(image, detector.renderer(), index, d.cam_from_model, frame.camera,
                        OverlayColor(static_cast<int>(i)), label);
      } else {
        cv::rectangle(image, d.bbox, OverlayColor(static_cast<int>(i)), 2);
        cv::putText(image, label, d.bbox.tl() + cv::Point(2, -4), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                    OverlayColor(static_cast<int>(i)), 1, cv::LINE_AA);
      }
    }
    WriteImage(f.overlay, image);
    if (!f.common.quiet) std::printf("wrote %s\n", f.overlay.c_str());
  }
}

}  // namespace

CASCADE_REGISTER_COMMAND(detect, 20) {
  auto flags = std::make_shared<DetectFlags>();
  CLI::App* sub = app.add_subcommand(
      "detect", "Detect objects and estimate their 6D poses in one RGB-D frame folder");
  sub->add_option("--rgbd", flags->rgbd, "frame folder: rgb.png, depth.png, camera.json")
      ->required();
  sub->add_option("--templates", flags->templates,
                  "template DB written by `cascade train` (required but with --candidates "
                  "edgelets, which runs on the RGB alone without it or without depth.png)");
  sub->add_option("--models", flags->models,
                  "BOP models folder of the trained objects (needed by --refine and for model "
                  "contours in --overlay)");
  sub->add_option("--objects", flags->objects,
                  "comma-separated object ids (default: all in the DB)");
  sub->add_option("--refine", flags->refine, "pose refinement: none (default), pso, or pso+ceres");
  sub->add_option("--min-score", flags->min_score,
                  "drop detections scoring below this: with --refine the final score (m / 4 "
                  "times the depth, normal and colour agreement at the refined pose; default "
                  "final.min_score 0.4), without it m / 4 (default detect.min_score 0.8)");
  sub->add_option("--max-detections", flags->max_detections,
                  "keep at most this many detections, best first (0 = all)");
  sub->add_option("--candidates", flags->candidates,
                  "candidate generation: hashing (default, the paper's votes), pyramid (the "
                  "hierarchical template pyramid), exhaustive (flat LINE2D over the pyramid's "
                  "templates) or edgelets (edgelet constellations, Appendix B: RGB only without "
                  "depth.png or --templates, writing 2D boxes with a coarse pose; with both, its "
                  "hypotheses go on through verification and refinement)");
  sub->add_option("--pyramid", flags->pyramid,
                  "folder of template pyramids written by `cascade train --pyramid`");
  sub->add_option("--edgelets", flags->edgelets,
                  "edgelet codebook written by `cascade train --edgelets`, for --candidates "
                  "edgelets");
  sub->add_option("--pyramid-levels", flags->pyramid_levels, "pyramid search height (default 3)");
  sub->add_option("--out", flags->out, "write the detections JSON here");
  sub->add_option("--overlay", flags->overlay,
                  "write a PNG of the frame with each detection's contour, id and score");
  AddCommonFlags(sub, &flags->common);
  sub->callback([flags] { RunDetect(*flags); });
}

}  // namespace cascade::tools

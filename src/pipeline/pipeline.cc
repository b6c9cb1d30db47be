#include "pipeline/pipeline.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/progress.h"
#include "io/config.h"
#include "render/render.h"

namespace cascade {

void ScaleOptions::Check() const {
  CASCADE_INPUT_CHECK(num_larger >= 0 && num_larger <= 20,
                      "scales.num_larger must be in [0, 20] (got " << num_larger << ")");
  CASCADE_INPUT_CHECK(num_smaller >= 0 && num_smaller <= 20,
                      "scales.num_smaller must be in [0, 20] (got " << num_smaller << ")");
  CASCADE_INPUT_CHECK(factor > 1.01 && factor <= 2,
                      "scales.factor must be in (1.01, 2] (got " << factor << ")");
  CASCADE_INPUT_CHECK(min_depth > 0 && max_depth > min_depth,
                      "scales.min_depth and scales.max_depth must satisfy 0 < min < max (got "
                          << min_depth << ", " << max_depth << ")");
  CASCADE_INPUT_CHECK(min_window >= 8,
                      "scales.min_window must be >= 8 px (got " << min_window << ")");
  CASCADE_INPUT_CHECK(step >= 1 && step <= 54,
                      "scales.step must be in [1, 54] px (got " << step << ")");
  CASCADE_INPUT_CHECK(min_step >= 1 && min_step <= 54,
                      "scales.min_step must be in [1, 54] px (got " << min_step << ")");
}

std::string ToString(RefineMode mode) {
  switch (mode) {
    case RefineMode::kNone:
      return "none";
    case RefineMode::kPso:
      return "pso";
    case RefineMode::kPsoCeres:
      return "pso+ceres";
  }
  return "none";
}

std::string ToString(CandidateSource source) {
  switch (source) {
    case CandidateSource::kHashing:
      return "hashing";
    case CandidateSource::kPyramid:
      return "pyramid";
    case CandidateSource::kExhaustive:
      return "exhaustive";
  }
  return "hashing";
}

CandidateSource ParseCandidateSource(const std::string& text) {
  if (text == "hashing") return CandidateSource::kHashing;
  if (text == "pyramid") return CandidateSource::kPyramid;
  if (text == "exhaustive") return CandidateSource::kExhaustive;
  throw InputError("candidates must be hashing, pyramid or exhaustive (got '" + text + "')");
}

RefineMode ParseRefineMode(const std::string& text) {
  if (text == "none") return RefineMode::kNone;
  if (text == "pso") return RefineMode::kPso;
  if (text == "pso+ceres") return RefineMode::kPsoCeres;
  throw InputError("refine must be none, pso or pso+ceres (got '" + text + "')");
}

void DetectorOptions::Check() const {
  scales.Check();
  prefilter.Check();
  verify.Check();
  nms.Check();
  pso.Check();
  // The DB's entry margins are checked against the probe margins by the Detector.
  vote.Check();
  CASCADE_INPUT_CHECK(pyramid_levels >= 1 && pyramid_levels <= 10,
                      "detect.pyramid_levels must be in [1, 10] (got " << pyramid_levels << ")");
  CASCADE_INPUT_CHECK(min_score >= 0 && min_score <= 1,
                      "detect.min_score must be in [0, 1] (got " << min_score << ")");
  CASCADE_INPUT_CHECK(max_detections >= 0,
                      "detect.max_detections must be >= 0 (got " << max_detections << ")");
}

void ApplyConfig(const Config& config, DetectorOptions* o) {
  const ConfigSection scales = config.Section("scales");
  scales.Get("num_larger", &o->scales.num_larger);
  scales.Get("num_smaller", &o->scales.num_smaller);
  scales.Get("factor", &o->scales.factor);
  scales.Get("auto_range", &o->scales.auto_range);
  scales.Get("min_depth", &o->scales.min_depth);
  scales.Get("max_depth", &o->scales.max_depth);
  scales.Get("min_window", &o->scales.min_window);
  scales.Get("step", &o->scales.step);
  scales.Get("min_step", &o->scales.min_step);
  config.Section("prefilter").Get("min_edge_fraction", &o->prefilter.min_edge_fraction);
  config.Section("prefilter").Get("reference_depth", &o->prefilter.reference_depth);
  const ConfigSection hashing = config.Section("hashing");
  hashing.Get("min_votes", &o->vote.min_votes);
  hashing.Get("max_candidates", &o->vote.max_candidates);
  hashing.GetDegrees("normal_probe_margin_deg", &o->vote.normal_probe_margin);
  hashing.Get("depth_probe_margin", &o->vote.depth_probe_margin);
  hashing.Get("max_bin_fraction", &o->vote.max_bin_fraction);
  hashing.Get("votes_per_table", &o->vote.votes_per_table);
  hashing.Get("depth_gate", &o->vote.depth_gate);
  const ConfigSection verify = config.Section("verify");
  verify.Get("theta_c", &o->verify.theta_c);
  verify.Get("neighbourhood", &o->verify.neighbourhood);
  verify.Get("depth_k", &o->verify.depth_k);
  verify.Get("hue_tolerance", &o->verify.hue_tolerance);
  verify.Get("min_saturation", &o->verify.min_saturation);
  verify.Get("min_value", &o->verify.min_value);
  verify.Get("achromatic_light", &o->verify.achromatic_light);
  verify.Get("silhouette_fraction", &o->verify.silhouette_fraction);
  verify.Get("silhouette_edge", &o->verify.silhouette_edge);
  verify.Get("test_silhouette", &o->verify.test_silhouette);
  verify.Get("test_size", &o->verify.test_size);
  verify.Get("test_normals", &o->verify.test_normals);
  verify.Get("test_gradients", &o->verify.test_gradients);
  verify.Get("test_depth", &o->verify.test_depth);
  verify.Get("test_color", &o->verify.test_color);
  const ConfigSection nms = config.Section("nms");
  nms.Get("iou_threshold", &o->nms.iou_threshold);
  nms.Get("across_objects", &o->nms.across_objects);
  nms.Get("containment", &o->nms.containment);
  const ConfigSection detect = config.Section("detect");
  detect.Get("min_score", &o->min_score);
  detect.Get("max_detections", &o->max_detections);
  detect.Get("objects", &o->objects);
  detect.Get("pyramid_levels", &o->pyramid_levels);
  std::string candidates = ToString(o->candidates);
  detect.Get("candidates", &candidates);
  try {
    o->candidates = ParseCandidateSource(candidates);
  } catch (const InputError& e) {
    throw InputError(config.name() + ": key 'detect.candidates': " + e.what());
  }
  std::string refine = ToString(o->refine);
  detect.Get("refine", &refine);
  try {
    o->refine = ParseRefineMode(refine);
  } catch (const InputError& e) {
    throw InputError(config.name() + ": key 'detect.refine': " + e.what());
  }
  const ConfigSection pso = config.Section("pso");
  pso.Get("particles", &o->pso.particles);
  pso.Get("generations", &o->pso.generations);
  pso.Get("inertia", &o->pso.inertia);
  pso.Get("cognitive", &o->pso.cognitive);
  pso.Get("social", &o->pso.social);
  pso.Get("velocity_clamp", &o->pso.velocity_clamp);
  pso.Get("translation_range", &o->pso.translation_range);
  pso.GetDegrees("rotation_range_deg", &o->pso.rotation_range);
  pso.Get("depth_threshold", &o->pso.depth_threshold);
  pso.Get("box_inflation", &o->pso.box_inflation);
  pso.Get("obb_margin", &o->pso.obb_margin);
  pso.Get("median_kernel", &o->pso.median_kernel);
  pso.Get("edge_threshold", &o->pso.edge_threshold);
  pso.Get("strides", &o->pso.strides);
  pso.Get("grid_samples", &o->pso.grid_samples);
  pso.Get("stall_generations", &o->pso.stall_generations);
  pso.Get("stall_tolerance", &o->pso.stall_tolerance);
  pso.Get("convergence_radius", &o->pso.convergence_radius);
  const ConfigSection polish = config.Section("pso").Section("polish");
  polish.Get("rounds", &o->pso.polish.rounds);
  polish.Get("solver_iterations", &o->pso.polish.solver_iterations);
  polish.Get("loss_scale", &o->pso.polish.loss_scale);
  polish.Get("max_distance", &o->pso.polish.max_distance);
  o->pso.polish.enabled = o->refine == RefineMode::kPsoCeres;
}

Detector::Detector(std::shared_ptr<const TemplateDb> db, std::vector<ObjectModel> models,
                   DetectorOptions options)
    : db_(std::move(db)), models_(std::move(models)), options_(std::move(options)) {
  CASCADE_CHECK(db_ != nullptr, "Detector needs a template DB");
  options_.pso.polish.enabled = options_.refine == RefineMode::kPsoCeres;
  options_.verify.scale_factor = options_.scales.factor;
  options_.Check();
  CASCADE_INPUT_CHECK(!db_->objects.empty() && !db_->templates.empty(),
                      "the template DB holds no templates");
  db_->hashing.Check();
  CheckProbeMargins(options_.vote, db_->hashing);
  object_enabled_.assign(db_->objects.size(), options_.objects.empty());
  for (int id : options_.objects) {
    bool found = false;
    for (size_t k = 0; k < db_->objects.size(); ++k) {
      if (db_->objects[k].obj_id == id) object_enabled_[k] = found = true;
    }
    CASCADE_INPUT_CHECK(found, "object " << id << " is not in the template DB");
  }
  CASCADE_INPUT_CHECK(db_->objects.size() < 65535, "the template DB holds too many objects");
  template_object_.assign(db_->templates.size(), 0);
  min_template_edges_ = 0;
  bool first = true;
  for (size_t k = 0; k < db_->objects.size(); ++k) {
    const ObjectEntry& e = db_->objects[k];
    for (uint32_t i = e.first_template; i < e.first_template + e.num_templates; ++i) {
      template_object_[i] = static_cast<uint16_t>(k);
      if (!object_enabled_[k]) continue;
      const int edges = db_->templates[i].depth_edge_count;
      if (first || edges < min_template_edges_) min_template_edges_ = edges;
      first = false;
    }
  }
  renderer_ = std::make_unique<Renderer>();
  for (const ObjectModel& m : models_) render_index_.push_back(renderer_->AddModel(m));
  if (options_.refine != RefineMode::kNone) {
    for (size_t k = 0; k < db_->objects.size(); ++k) {
      if (!object_enabled_[k]) continue;
      CASCADE_INPUT_CHECK(
          Model(db_->objects[k].obj_id) != nullptr,
          "refinement needs the mesh of object " << db_->objects[k].obj_id << " (give --models)");
    }
  }
}

namespace {

double FocalRatio(const Camera& frame, const Camera& templates) {
  return 0.5 * (frame.fx() / templates.fx() + frame.fy() / templates.fy());
}

// Percentile of the valid depths (sampled on a grid for speed).
std::pair<double, double> DepthRange(const cv::Mat& depth) {
  std::vector<float> values;
  for (int y = 0; y < depth.rows; y += 4) {
    const float* row = depth.ptr<float>(y);
    for (int x = 0; x < depth.cols; x += 4)
      if (row[x] > 0) values.push_back(row[x]);
  }
  if (values.size() < 10) return {0, 0};
  std::sort(values.begin(), values.end());
  return {values[values.size() / 100], values[values.size() * 99 / 100]};
}

// Depth for the pre-filter's edges: unknown pixels take the largest (farthest) known depth of
// their 5x5 neighbourhood, so isolated sensor dropouts do not read as discontinuities while a
// projector shadow beside an object still gives the step to the background; larger holes
// stay unknown (and their borders are edges, as in the templates).
cv::Mat FillSmallHoles(const cv::Mat& depth) {
  cv::Mat dilated;
  cv::dilate(depth, dilated, cv::Mat::ones(5, 5, CV_8U));
  cv::Mat filled = depth.clone();
  dilated.copyTo(filled, depth <= 0);
  return filled;
}

}  // namespace

Detector::~Detector() = default;

void Detector::SetPyramids(std::vector<std::shared_ptr<const TemplatePyramid>> pyramids) {
  pyramids_.assign(db_->objects.size(), nullptr);
  for (auto& p : pyramids) {
    CASCADE_CHECK(p != nullptr, "SetPyramids: null pyramid");
    int index = -1;
    for (size_t k = 0; k < db_->objects.size(); ++k)
      if (db_->objects[k].obj_id == p->obj_id) index = static_cast<int>(k);
    CASCADE_INPUT_CHECK(
        index >= 0, "the pyramid of object " << p->obj_id << " has no object in the template DB");
    CASCADE_INPUT_CHECK(Model(p->obj_id) != nullptr, "pyramid candidates need the mesh of object "
                                                         << p->obj_id << " (give --models)");
    pyramids_[index] = std::move(p);
  }
  std::lock_guard<std::mutex> lock(verify_cache_mutex_);
  verify_cache_.clear();
}

std::shared_ptr<const Template> Detector::PyramidVerifyTemplate(int object, int template_id) const {
  {
    std::lock_guard<std::mutex> lock(verify_cache_mutex_);
    auto it = verify_cache_.find({object, template_id});
    if (it != verify_cache_.end()) return it->second;
  }
  const TemplatePyramid& pyramid = *pyramids_[object];
  const PyramidTemplate& pt = pyramid.templates[template_id];
  // A crop around the principal point (where the object's centre projects) that holds the
  // template's features with a margin: the object at r is rendered at its true size.
  int reach = 0;
  for (int v : {pt.min_dx, pt.max_dx, pt.min_dy, pt.max_dy}) reach = std::max(reach, std::abs(v));
  TrainingOptions training = db_->training;
  training.template_size = std::max(32, 2 * reach + 12);
  cv::Point offset;
  const Camera crop = TemplateCamera(pyramid.camera, training.template_size, &offset);
  RenderOptions render_options;
  render_options.outputs = kRenderDepth | kRenderMask | kRenderColor;
  const Rendering r = renderer_->Render(RenderIndex(pyramid.obj_id), pt.cam_from_model, crop,
                                        RenderRegion::Full(), render_options);
  auto t = std::make_shared<Template>();
  t->obj_id = pyramid.obj_id;
  t->view_index = template_id;
  t->cam_from_model = pt.cam_from_model;
  t->z_t = pt.radius;
  t->center = cv::Point2f(static_cast<float>(crop.cx()), static_cast<float>(crop.cy()));
  t->offset = offset;
  ExtractTemplateFeatures({r.depth, r.mask, r.color}, crop, training, db_->theta_e, t.get());
  std::lock_guard<std::mutex> lock(verify_cache_mutex_);
  verify_cache_[{object, template_id}] = t;
  return t;
}

std::vector<Candidate> Detector::PyramidCandidates(const RgbdFrame& frame,
                                                   const SceneFeatures& scene,
                                                   StageStats* stats) const {
  const TemplateDb& db = *db_;
  std::vector<Candidate> all;
  const bool exhaustive = options_.candidates == CandidateSource::kExhaustive;
  Timer timer;
  struct Match {
    int object;
    PyramidMatch match;
  };
  std::vector<Match> matches;
  for (size_t k = 0; k < db.objects.size(); ++k) {
    if (!object_enabled_[k]) continue;
    CASCADE_INPUT_CHECK(k < pyramids_.size() && pyramids_[k] != nullptr,
                        "candidates " << ToString(options_.candidates) << ": no pyramid for object "
                                      << db.objects[k].obj_id << " (give --pyramid)");
    const TemplatePyramid& pyramid = *pyramids_[k];
    const double ratio = FocalRatio(frame.camera, pyramid.camera);
    CASCADE_INPUT_CHECK(std::abs(ratio - 1.0) < 0.02,
                        frame.name << ": the pyramid of object " << pyramid.obj_id
                                   << " was rendered for focal length " << pyramid.camera.fx()
                                   << " px, the frame has " << frame.camera.fx()
                                   << " px (pyramid candidates need the same camera)");
    PyramidSearchOptions search = pyramid.options.search;
    search.num_levels =
        std::min<int>(options_.pyramid_levels, static_cast<int>(pyramid.levels.size()));
    search.max_results = options_.vote.max_candidates;
    PyramidMatchStats match_stats;
    const std::vector<PyramidMatch> found =
        exhaustive ? MatchExhaustive(pyramid, frame, search, &match_stats)
                   : MatchPyramid(pyramid, frame, search, &match_stats);
    stats->windows += match_stats.templates_matched;
    for (const PyramidMatch& m : found) matches.push_back({static_cast<int>(k), m});
  }
  stats->after_prefilter = stats->after_depth_gate = stats->windows;
  stats->candidates = static_cast<long long>(matches.size());
  stats->hashing_ms = timer.ElapsedMs();

  // Verification of each match with a template rendered at its grid pose, placed so that the
  // object's centre falls on the matched anchor.
  timer.Restart();
  std::vector<std::shared_ptr<const Template>> templates(matches.size());
  for (size_t i = 0; i < matches.size(); ++i)
    templates[i] = PyramidVerifyTemplate(matches[i].object, matches[i].match.template_id);
  long long failed[6] = {0, 0, 0, 0, 0, 0};
  for (size_t i = 0; i < matches.size(); ++i) {
    const Template& t = *templates[i];
    const ObjectEntry& object = db.objects[matches[i].object];
    WindowPlacement placement;
    placement.scale = 1.0;
    placement.focal_ratio = 1.0;
    placement.spread = SpreadFor(1.0);
    placement.x0 = static_cast<int>(std::lround(matches[i].match.position.x - t.center.x));
    placement.y0 = static_cast<int>(std::lround(matches[i].match.position.y - t.center.y));
    const VerifyResult r = VerifyCandidate(scene, t, object.diameter, placement, options_.verify);
    if (!r.passed) {
      if (r.failed_test >= 1 && r.failed_test <= 6) ++failed[r.failed_test - 1];
      continue;
    }
    Candidate c;
    c.obj_id = object.obj_id;
    c.template_id = static_cast<uint32_t>(matches[i].match.template_id);
    c.placement = placement;
    const cv::Point2d tl = placement.Map(t.mask_box.x - 0.5, t.mask_box.y - 0.5);
    const cv::Point2d br = placement.Map(t.mask_box.x + t.mask_box.width - 0.5,
                                         t.mask_box.y + t.mask_box.height - 0.5);
    c.bbox = cv::Rect(cv::Point(static_cast<int>(std::lround(tl.x + 0.5)),
                                static_cast<int>(std::lround(tl.y + 0.5))),
                      cv::Point(static_cast<int>(std::lround(br.x + 0.5)),
                                static_cast<int>(std::lround(br.y + 0.5))));
    c.score = r.score;
    c.nms_score = r.score * t.area;
    c.measured_distance = r.measured_distance;
    c.verify_template = templates[i];
    all.push_back(c);
  }
  std::copy(failed, failed + 6, stats->failed);
  stats->verified = static_cast<long long>(all.size());
  stats->verify_ms = timer.ElapsedMs();
  return all;
}

const ObjectModel* Detector::Model(int obj_id) const {
  for (const ObjectModel& m : models_)
    if (m.id == obj_id) return &m;
  return nullptr;
}

int Detector::RenderIndex(int obj_id) const {
  for (size_t i = 0; i < models_.size(); ++i)
    if (models_[i].id == obj_id) return render_index_[i];
  return -1;
}

const Renderer& Detector::renderer() const { return *renderer_; }

std::vector<double> Detector::ScalesFor(const RgbdFrame& frame) const {
  const ScaleOptions& o = options_.scales;
  const double template_size = db_->training.template_size;
  const double max_scale = std::min(frame.camera.width, frame.camera.height) / template_size;
  const double min_scale = o.min_window / template_size;
  std::vector<double> scales;
  if (!o.auto_range) {
    for (int k = -o.num_smaller; k <= o.num_larger; ++k) scales.push_back(std::pow(o.factor, k));
  } else {
    double lo = o.min_depth, hi = o.max_depth;
    if (frame.HasDepth()) {
      const auto [d_lo, d_hi] = DepthRange(frame.depth);
      if (d_hi > 0) {
        lo = std::max(lo, d_lo);
        hi = std::min(hi, d_hi);
      }
    }
    if (hi < lo) std::swap(lo, hi);
    const double ratio = FocalRatio(frame.camera, db_->camera);
    const double sqrt_f = std::sqrt(o.factor);
    std::map<int, bool> ks;
    for (size_t k = 0; k < db_->objects.size(); ++k) {
      if (!object_enabled_[k]) continue;
      // Scale s covers distances [z / sqrt f, z sqrt f] with z = ratio Z_t / s.
      const double z_t = db_->objects[k].z_t * ratio;
      const double s_lo = z_t / (hi * sqrt_f), s_hi = z_t * sqrt_f / lo;
      const int k_lo = static_cast<int>(std::ceil(std::log(s_lo) / std::log(o.factor) - 0.5));
      const int k_hi = static_cast<int>(std::floor(std::log(s_hi) / std::log(o.factor) + 0.5));
      for (int i = k_lo; i <= k_hi; ++i) ks[i] = true;
    }
    for (const auto& [k, unused] : ks) scales.push_back(std::pow(o.factor, k));
  }
  std::vector<double> out;
  for (double s : scales)
    if (s >= min_scale - 1e-9 && s <= max_scale + 1e-9) out.push_back(s);
  return out;
}

int Detector::WindowStep(double s) const {
  return std::max(options_.scales.min_step,
                  static_cast<int>(std::lround(options_.scales.step * s)));
}

int Detector::SpreadFor(double s) const {
  return std::max(SpreadSizeForScale(options_.verify.neighbourhood, s), WindowStep(s) | 1);
}

namespace {

struct Window {
  int x0, y0;
  int scale_index;
  int edges;  // depth-edge pixels in the window
};

}  // namespace

DetectionOutput Detector::Detect(const RgbdFrame& frame) const {
  Timer total;
  DetectionOutput out;
  frame.Check();
  const TemplateDb& db = *db_;
  const int tsize = db.training.template_size;
  const int grid_size = db.training.grid_size;

  bool has_depth = frame.HasDepth() && cv::countNonZero(frame.depth > 0) > 0;
  if (!has_depth) {
    out.warnings.push_back(frame.name + ": no valid depth; nothing can be detected");
    out.stats.total_ms = total.ElapsedMs();
    return out;
  }

  // Scales and the spread sizes they need.
  // The pyramid's templates are matched at the scale they were rendered at (their radius
  // dimension covers the distances).
  out.scales = options_.candidates == CandidateSource::kHashing ? ScalesFor(frame)
                                                                : std::vector<double>{1.0};
  out.stats.scales = static_cast<int>(out.scales.size());
  std::vector<int> spreads;
  for (double s : out.scales) spreads.push_back(SpreadFor(s));

  Timer timer;
  SceneFeatures scene = ComputeSceneFeatures(frame, db.training.normals, db.training.gradients,
                                             spreads, options_.vote.normal_probe_margin);
  // Depth edges on the median-filtered, hole-filled depth; per scale only the edge pixels at a
  // distance where some loaded object of that scale can be (its Z_e band widened by the
  // object's diameter) count, each scale with its own integral image.
  cv::Mat edge_depth;
  cv::medianBlur(FillSmallHoles(scene.depth), edge_depth, 5);
  const cv::Mat edges = DepthEdges(edge_depth, db.theta_e, options_.prefilter.reference_depth);
  if (options_.verify.test_silhouette)
    AddSilhouetteEdges(edge_depth, options_.verify.silhouette_edge,
                       options_.prefilter.reference_depth, &scene);
  const double ratio = FocalRatio(frame.camera, db.camera);
  std::vector<EdgeCounter> counters(out.scales.size());
#pragma omp parallel for schedule(dynamic)
  for (int si = 0; si < static_cast<int>(out.scales.size()); ++si) {
    double lo = 1e30, hi = 0;
    for (size_t k = 0; k < db.objects.size(); ++k) {
      if (!object_enabled_[k]) continue;
      const double z_e = ratio * db.objects[k].z_t / out.scales[si];
      const double sqrt_f = std::sqrt(options_.scales.factor);
      lo = std::min(lo, z_e / sqrt_f - db.objects[k].diameter);
      hi = std::max(hi, z_e * sqrt_f + db.objects[k].diameter);
    }
    cv::Mat in_band = edges & (edge_depth >= lo) & (edge_depth <= hi);
    counters[si] = EdgeCounter(in_band);
  }
  out.stats.features_ms = timer.ElapsedMs();

  std::vector<Candidate> all;
  if (options_.candidates != CandidateSource::kHashing) {
    all = PyramidCandidates(frame, scene, &out.stats);
  } else {
    // Windows and the pre-filter.
    timer.Restart();
    std::vector<Window> windows;
    for (size_t si = 0; si < out.scales.size(); ++si) {
      const double s = out.scales[si];
      const int side = static_cast<int>(std::lround(tsize * s));
      const int step = WindowStep(s);
      const double needed = MinWindowEdges(min_template_edges_, s, options_.prefilter);
      for (int y0 = 0; y0 + side <= frame.camera.height; y0 += step) {
        for (int x0 = 0; x0 + side <= frame.camera.width; x0 += step) {
          ++out.stats.windows;
          const int edges = counters[si].Count(cv::Rect(x0, y0, side, side));
          if (edges >= needed) windows.push_back({x0, y0, static_cast<int>(si), edges});
        }
      }
    }
    out.stats.after_prefilter = static_cast<long long>(windows.size());
    out.stats.prefilter_ms = timer.ElapsedMs();

    // Depth gate and hashing votes per window.
    timer.Restart();
    const std::vector<cv::Point> grid_points = GridPoints(tsize, grid_size);
    // Per scale and enabled object: the depth band of the gate.
    struct GateBand {
      int object;
      float lo, hi;
      double needed_edges;  // the pre-filter's threshold for this object
    };
    std::vector<std::vector<GateBand>> bands(out.scales.size());
    for (size_t si = 0; si < out.scales.size(); ++si) {
      const double sqrt_f = std::sqrt(options_.scales.factor);
      for (size_t k = 0; k < db.objects.size(); ++k) {
        if (!object_enabled_[k]) continue;
        const ObjectEntry& e = db.objects[k];
        const double z_e = ratio * e.z_t / out.scales[si];
        const double slack = options_.vote.depth_gate * e.bounding_radius;
        bands[si].push_back(
            {static_cast<int>(k), static_cast<float>(z_e / sqrt_f - slack),
             static_cast<float>(z_e * sqrt_f + slack),
             MinWindowEdges(e.min_depth_edge_count, out.scales[si], options_.prefilter)});
      }
    }
    // The central grid points: the middle half of the grid in each direction.
    std::vector<int> central;
    for (int r = grid_size / 4; r < grid_size - grid_size / 4; ++r)
      for (int c = grid_size / 4; c < grid_size - grid_size / 4; ++c)
        central.push_back(r * grid_size + c);
    std::vector<std::vector<VoteCandidate>> votes(windows.size());
    long long candidate_count = 0, gated = 0;
#pragma omp parallel reduction(+ : candidate_count, gated)
    {
      VoteScratch scratch;
      std::vector<GridSample> grid(grid_points.size());
      std::vector<uint8_t> allowed(db.objects.size(), 0);
      std::vector<std::pair<uint32_t, uint32_t>> ranges;
      ranges.reserve(db.objects.size());
      VoteFilter filter{template_object_.data(), allowed.data()};
#pragma omp for schedule(dynamic, 16)
      for (long long w = 0; w < static_cast<long long>(windows.size()); ++w) {
        const Window& win = windows[w];
        const double s = out.scales[win.scale_index];
        const WindowPlacement placement{win.x0, win.y0, s, ratio, 0};
        SampleWindowGrid(scene, placement, grid_points, grid_size, &grid);
        bool any = false;
        if (options_.vote.depth_gate > 0) {
          float depths[144];
          int n = 0;
          for (int g : central)
            if (grid[g].valid && n < 144) depths[n++] = grid[g].depth;
          const float mid =
              n > 0 ? (std::nth_element(depths, depths + n / 2, depths + n), depths[n / 2]) : 0.0f;
          for (const GateBand& band : bands[win.scale_index]) {
            allowed[band.object] =
                n > 0 && mid >= band.lo && mid <= band.hi && win.edges >= band.needed_edges;
            any |= allowed[band.object] != 0;
          }
        } else {
          for (const GateBand& band : bands[win.scale_index]) {
            allowed[band.object] = win.edges >= band.needed_edges;
            any |= allowed[band.object] != 0;
          }
        }
        // The template id ranges of the allowed objects, neighbours merged.
        ranges.clear();
        for (const GateBand& band : bands[win.scale_index]) {
          if (!allowed[band.object]) continue;
          const ObjectEntry& e = db.objects[band.object];
          const uint32_t first = e.first_template, end = e.first_template + e.num_templates;
          if (!ranges.empty() && ranges.back().second == first) {
            ranges.back().second = end;
          } else {
            ranges.emplace_back(first, end);
          }
        }
        filter.ranges = ranges.data();
        filter.num_ranges = static_cast<int>(ranges.size());
        if (!any) continue;
        ++gated;
        std::vector<VoteCandidate> c = Vote(db.tables, grid, options_.vote, &scratch, &filter);
        candidate_count += static_cast<long long>(c.size());
        votes[w] = std::move(c);
      }
    }
    out.stats.after_depth_gate = gated;
    out.stats.candidates = candidate_count;
    out.stats.hashing_ms = timer.ElapsedMs();

    // Verification.
    timer.Restart();
    std::vector<std::vector<Candidate>> verified(windows.size());
    long long f1 = 0, f2 = 0, f3 = 0, f4 = 0, f5 = 0, f6 = 0;
#pragma omp parallel for schedule(dynamic, 8) reduction(+ : f1, f2, f3, f4, f5, f6)
    for (long long w = 0; w < static_cast<long long>(windows.size()); ++w) {
      const Window& win = windows[w];
      const double s = out.scales[win.scale_index];
      const WindowPlacement placement{win.x0, win.y0, s, ratio, spreads[win.scale_index]};
      for (const VoteCandidate& vc : votes[w]) {
        const Template& t = db.templates[vc.template_id];
        const ObjectEntry& object = db.objects[template_object_[vc.template_id]];
        const VerifyResult r =
            VerifyCandidate(scene, t, object.diameter, placement, options_.verify);
        if (!r.passed) {
          f1 += r.failed_test == 1;
          f2 += r.failed_test == 2;
          f3 += r.failed_test == 3;
          f4 += r.failed_test == 4;
          f5 += r.failed_test == 5;
          f6 += r.failed_test == 6;
          continue;
        }
        Candidate c;
        c.obj_id = object.obj_id;
        c.template_id = vc.template_id;
        c.placement = placement;
        const cv::Point2d tl = placement.Map(t.mask_box.x - 0.5, t.mask_box.y - 0.5);
        const cv::Point2d br = placement.Map(t.mask_box.x + t.mask_box.width - 0.5,
                                             t.mask_box.y + t.mask_box.height - 0.5);
        c.bbox = cv::Rect(cv::Point(static_cast<int>(std::lround(tl.x + 0.5)),
                                    static_cast<int>(std::lround(tl.y + 0.5))),
                          cv::Point(static_cast<int>(std::lround(br.x + 0.5)),
                                    static_cast<int>(std::lround(br.y + 0.5))));
        c.score = r.score;
        c.nms_score = r.score * t.area * placement.scale;
        c.measured_distance = r.measured_distance;
        verified[w].push_back(c);
      }
    }
    for (auto& v : verified) all.insert(all.end(), v.begin(), v.end());
    out.stats.verified = static_cast<long long>(all.size());
    const long long failed[6] = {f1, f2, f3, f4, f5, f6};
    std::copy(failed, failed + 6, out.stats.failed);
    out.stats.verify_ms = timer.ElapsedMs();
  }

  // NMS (deterministic: candidates are in window order, ties broken by template id).
  timer.Restart();
  std::vector<Candidate> kept = NonMaximaSuppression(std::move(all), options_.nms);
  kept.erase(std::remove_if(kept.begin(), kept.end(),
                            [&](const Candidate& c) { return c.score < options_.min_score; }),
             kept.end());
  if (options_.max_detections > 0 && static_cast<int>(kept.size()) > options_.max_detections)
    kept.resize(options_.max_detections);
  out.stats.after_nms = static_cast<long long>(kept.size());
  for (const Candidate& c : kept) {
    const Template& t = c.verify_template ? *c.verify_template : db.templates[c.template_id];
    const ObjectEntry& object = *db.FindObject(c.obj_id);
    Detection d;
    d.obj_id = c.obj_id;
    d.score = c.score;
    d.nms_score = c.nms_score;
    d.bbox = c.bbox;
    d.template_id = c.template_id;
    d.scale = c.placement.scale;
    d.window = c.placement;
    d.initial_cam_from_model =
        InitialPose(t, object.center, c.placement, c.measured_distance, frame.camera);
    d.cam_from_model = d.initial_cam_from_model;
    out.detections.push_back(d);
  }
  out.stats.nms_ms = timer.ElapsedMs();

  // Refinement.
  if (options_.refine != RefineMode::kNone && !out.detections.empty()) {
    timer.Restart();
    const RefineScene refine_scene = PrepareRefineScene(frame, options_.pso);
    for (Detection& d : out.detections) {
      const ObjectModel* model = Model(d.obj_id);
      CASCADE_CHECK(model != nullptr, "no model for object " << d.obj_id);
      RefineResult r = RefinePose(refine_scene, *renderer_, RenderIndex(d.obj_id), *model,
                                  d.initial_cam_from_model, options_.pso);
      d.cam_from_model = r.cam_from_model;
      d.refine = std::move(r);
    }
    out.stats.refine_ms = timer.ElapsedMs();
  }
  out.stats.total_ms = total.ElapsedMs();
  return out;
}

}  // namespace cascade

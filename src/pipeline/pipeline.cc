#include "pipeline/pipeline.h"

#include <omp.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <map>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/progress.h"
#include "render/render.h"

namespace cascade {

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

EdgeletDetectOptions EdgeletCandidateDefaults() {
  EdgeletDetectOptions o;
  o.min_score = 0.3;
  o.max_detections = 100;
  return o;
}

std::string ToString(CandidateSource source) {
  switch (source) {
    case CandidateSource::kHashing:
      return "hashing";
    case CandidateSource::kPyramid:
      return "pyramid";
    case CandidateSource::kExhaustive:
      return "exhaustive";
    case CandidateSource::kEdgelets:
      return "edgelets";
  }
  return "hashing";
}

CandidateSource ParseCandidateSource(const std::string& text) {
  if (text == "hashing") return CandidateSource::kHashing;
  if (text == "pyramid") return CandidateSource::kPyramid;
  if (text == "exhaustive") return CandidateSource::kExhaustive;
  if (text == "edgelets") return CandidateSource::kEdgelets;
  throw InputError("candidates must be hashing, pyramid, exhaustive or edgelets (got '" + text +
                   "')");
}

RefineMode ParseRefineMode(const std::string& text) {
  if (text == "none") return RefineMode::kNone;
  if (text == "pso") return RefineMode::kPso;
  if (text == "pso+ceres") return RefineMode::kPsoCeres;
  throw InputError("refine must be none, pso or pso+ceres (got '" + text + "')");
}

void HypothesisOptions::Check() const {
  CASCADE_INPUT_CHECK(per_place >= 1 && per_place <= 20,
                      "hypotheses.per_place must be in [1, 20] (got " << per_place << ")");
  CASCADE_INPUT_CHECK(
      min_rotation > 0 && min_rotation <= M_PI,
      "hypotheses.min_rotation_deg must be in (0, 180] (got " << min_rotation * 180 / M_PI << ")");
  CASCADE_INPUT_CHECK(stop_score >= 0 && stop_score <= 1,
                      "hypotheses.stop_score must be in [0, 1] (got " << stop_score << ")");
  CASCADE_INPUT_CHECK(
      min_initial_score >= 0 && min_initial_score <= 1,
      "hypotheses.min_initial_score must be in [0, 1] (got " << min_initial_score << ")");
  CASCADE_INPUT_CHECK(inherited_min_initial_score >= 0 && inherited_min_initial_score <= 1,
                      "hypotheses.inherited_min_initial_score must be in [0, 1] (got "
                          << inherited_min_initial_score << ")");
  CASCADE_INPUT_CHECK(fallbacks >= 0 && fallbacks <= 100,
                      "hypotheses.fallbacks must be in [0, 100] (got " << fallbacks << ")");
  CASCADE_INPUT_CHECK(fallback_min_initial_score >= 0 && fallback_min_initial_score <= 1,
                      "hypotheses.fallback_min_initial_score must be in [0, 1] (got "
                          << fallback_min_initial_score << ")");
  CASCADE_INPUT_CHECK(
      min_coarse_score >= 0 && min_coarse_score <= 1,
      "hypotheses.min_coarse_score must be in [0, 1] (got " << min_coarse_score << ")");
}

void DetectorOptions::Check() const {
  scales.Check();
  hypotheses.Check();
  prefilter.Check();
  verify.Check();
  nms.Check();
  pso.Check();
  final_verify.Check();
  edgelets.Check();
  // The DB's entry margins are checked against the probe margins by the Detector.
  vote.Check();
  CASCADE_INPUT_CHECK(pyramid_levels >= 1 && pyramid_levels <= 10,
                      "detect.pyramid_levels must be in [1, 10] (got " << pyramid_levels << ")");
  CASCADE_INPUT_CHECK(pyramid_max_results >= 1, "detect.pyramid_max_results must be >= 1 (got "
                                                    << pyramid_max_results << ")");
  CASCADE_INPUT_CHECK(min_score >= 0 && min_score <= 1,
                      "detect.min_score must be in [0, 1] (got " << min_score << ")");
  CASCADE_INPUT_CHECK(max_detections >= 0,
                      "detect.max_detections must be >= 0 (got " << max_detections << ")");
}

namespace {

// The median depth of the valid central grid points (0 when none is valid).
float CentralDepth(const std::vector<GridSample>& grid, const std::vector<int>& central) {
  float depths[144];
  int n = 0;
  for (const int g : central)
    if (grid[g].valid && n < 144) depths[n++] = grid[g].depth;
  if (n == 0) return 0.0f;
  std::nth_element(depths, depths + n / 2, depths + n);
  return depths[n / 2];
}

// The distances [lo, hi] (mm) at which an object expected at z_e (Z_t / s) is looked for at that
// scale: test I's factor sqrt f around it, cut to the working range with auto_range. False when
// the range leaves none.
bool ObjectDistances(double z_e, const ScaleOptions& scales, double* lo, double* hi) {
  const double sqrt_f = std::sqrt(scales.factor);
  *lo = z_e / sqrt_f, *hi = z_e * sqrt_f;
  if (scales.auto_range) {
    *lo = std::max(*lo, scales.min_depth);
    *hi = std::min(*hi, scales.max_depth);
  }
  return *lo <= *hi;
}

// The central grid points of the depth gate: the middle half of the grid in each direction.
std::vector<int> CentralGridPoints(int grid_size) {
  std::vector<int> central;
  for (int r = grid_size / 4; r < grid_size - grid_size / 4; ++r)
    for (int c = grid_size / 4; c < grid_size - grid_size / 4; ++c)
      central.push_back(r * grid_size + c);
  return central;
}

}  // namespace

Detector::Detector(std::shared_ptr<const TemplateDb> db, std::vector<ObjectModel> models,
                   DetectorOptions options)
    : db_(std::move(db)), models_(std::move(models)), options_(std::move(options)) {
  CASCADE_CHECK(db_ != nullptr, "Detector needs a template DB");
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
  if (db_->objects.size() > 1) {
    std::vector<uint32_t> first;
    for (const ObjectEntry& e : db_->objects) first.push_back(e.first_template);
    first.push_back(static_cast<uint32_t>(db_->templates.size()));
    bool contiguous = first.front() == 0;
    for (size_t k = 0; k + 1 < db_->objects.size(); ++k)
      contiguous &= db_->objects[k].first_template + db_->objects[k].num_templates == first[k + 1];
    if (contiguous && db_->tables.num_templates() == db_->templates.size())
      object_bins_ = MakeObjectBins(db_->tables, first);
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

StageStats& StageStats::operator+=(const StageStats& o) {
  windows += o.windows;
  after_prefilter += o.after_prefilter;
  after_depth_gate += o.after_depth_gate;
  candidates += o.candidates;
  rejected += o.rejected;
  verified += o.verified;
  after_nms += o.after_nms;
  hypotheses_refined += o.hypotheses_refined;
  hypotheses_screened += o.hypotheses_screened;
  hypotheses_abandoned += o.hypotheses_abandoned;
  after_final += o.after_final;
  scales += o.scales;
  features_ms += o.features_ms;
  prefilter_ms += o.prefilter_ms;
  hashing_ms += o.hashing_ms;
  verify_ms += o.verify_ms;
  nms_ms += o.nms_ms;
  refine_ms += o.refine_ms;
  final_ms += o.final_ms;
  total_ms += o.total_ms;
  return *this;
}

std::string StageStats::Summary(double frames) const {
  const double n = frames > 0 ? frames : 1;
  std::string out;
  char line[200];
  auto row = [&](const char* name, const char* count, double ms, const std::string& note) {
    std::snprintf(line, sizeof(line), "  %-12s %12s %9.1f  %s\n", name, count, ms / n,
                  note.c_str());
    out += line;
  };
  auto count = [n](long long c) {
    char text[32];
    std::snprintf(text, sizeof(text), "%.0f", c / n);
    return std::string(text);
  };
  auto note = [&](const char* format, double value) {
    char text[96];
    std::snprintf(text, sizeof(text), format, value);
    return std::string(text);
  };
  std::snprintf(line, sizeof(line), "  %-12s %12s %9s\n", "stage", "count", "ms");
  out += line;
  if (source == "hashing") {
    row("features", count(windows).c_str(), features_ms, "(windows)");
    row("prefilter", count(after_prefilter).c_str(), prefilter_ms,
        note("(%.1f %% of windows rejected)", 100.0 * RejectedFraction()));
    row("depth gate", count(after_depth_gate).c_str(), 0, "(windows that vote)");
    row("hashing", count(candidates).c_str(), hashing_ms,
        note("(candidates, %.1f per voting window)",
             after_depth_gate ? static_cast<double>(candidates) / after_depth_gate : 0.0));
  } else {
    row("features", "", features_ms, "");
    row(source.c_str(), count(windows).c_str(), hashing_ms,
        note(source == "edgelets" ? "(constellations traced; %.0f candidates)"
                                  : "(templates matched; %.0f candidates)",
             candidates / n));
  }
  std::string rejections = "(rejected by";
  for (const VerifyTest test : kVerifyTestOrder)
    rejections += note((std::string(" ") + ToString(test) + " %.0f").c_str(), rejected[test] / n);
  row("verify", count(verified).c_str(), verify_ms, rejections + ")");
  row("nms", count(after_nms).c_str(), nms_ms, "");
  if (refine_ms > 0)
    row("refine", count(after_nms).c_str(), refine_ms,
        "(" + count(hypotheses_refined) + " hypotheses refined" +
            (hypotheses_screened > 0 ? ", " + count(hypotheses_screened) + " screened out" : "") +
            (hypotheses_abandoned > 0
                 ? ", " + count(hypotheses_abandoned) + " abandoned after the coarse stage"
                 : "") +
            (hypotheses_refined > 0 ? note("; %.1f ms of the stage per refined one",
                                           refine_ms / static_cast<double>(hypotheses_refined))
                                    : std::string()) +
            ")");
  if (final_ms > 0) row("final", count(after_final).c_str(), final_ms, "(final verification)");
  row("total", "", total_ms, "");
  return out;
}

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

std::shared_ptr<const Template> Detector::RenderVerifyTemplate(int obj_id, int view_index,
                                                               const Rigid3d& cam_from_model,
                                                               int reach, double z_t,
                                                               const Camera& camera) const {
  // A crop around the principal point (where the object's centre projects) that holds the
  // template's features with a margin: the object at its distance is rendered at its true size.
  TrainingOptions training = db_->training;
  training.template_size = std::max(32, 2 * reach + 12);
  training.entry_grid_scale = 1.0;  // verification reads no scaled grids
  cv::Point offset;
  const Camera crop = TemplateCamera(camera, training.template_size, &offset);
  RenderOptions render_options;
  render_options.outputs = kRenderDepth | kRenderMask | kRenderColor;
  const Rendering r = renderer_->Render(RenderIndex(obj_id), cam_from_model, crop,
                                        RenderRegion::Full(), render_options);
  auto t = std::make_shared<Template>();
  t->obj_id = obj_id;
  t->view_index = view_index;
  t->cam_from_model = cam_from_model;
  t->z_t = z_t;
  t->center = cv::Point2f(static_cast<float>(crop.cx()), static_cast<float>(crop.cy()));
  t->offset = offset;
  ExtractTemplateFeatures({r.depth, r.mask, r.color}, crop, training, db_->theta_e, t.get());
  return t;
}

std::shared_ptr<const Template> Detector::PyramidVerifyTemplate(int object, int template_id) const {
  {
    std::lock_guard<std::mutex> lock(verify_cache_mutex_);
    auto it = verify_cache_.find({object, template_id});
    if (it != verify_cache_.end()) return it->second;
  }
  const TemplatePyramid& pyramid = *pyramids_[object];
  const PyramidTemplate& pt = pyramid.templates[template_id];
  int reach = 0;
  for (int v : {pt.min_dx, pt.max_dx, pt.min_dy, pt.max_dy}) reach = std::max(reach, std::abs(v));
  auto t = RenderVerifyTemplate(pyramid.obj_id, template_id, pt.cam_from_model, reach, pt.radius,
                                pyramid.camera);
  std::lock_guard<std::mutex> lock(verify_cache_mutex_);
  verify_cache_[{object, template_id}] = t;
  return t;
}

void Detector::SetEdgelets(std::shared_ptr<const EdgeletCodebook> codebook) {
  CASCADE_CHECK(codebook != nullptr, "SetEdgelets: null codebook");
  for (const EdgeletObject& o : codebook->objects) {
    bool in_db = false;
    for (size_t k = 0; k < db_->objects.size(); ++k)
      if (db_->objects[k].obj_id == o.obj_id && object_enabled_[k]) in_db = true;
    if (!in_db) continue;  // objects of the codebook not in the DB (or not enabled) are skipped
    CASCADE_INPUT_CHECK(Model(o.obj_id) != nullptr, "edgelet candidates need the mesh of object "
                                                        << o.obj_id << " (give --models)");
  }
  edgelets_ = std::move(codebook);
}

std::vector<Candidate> Detector::EdgeletCandidates(const RgbdFrame& frame,
                                                   const SceneFeatures& scene,
                                                   StageStats* stats) const {
  CASCADE_INPUT_CHECK(edgelets_ != nullptr, "candidates edgelets: no codebook (give --edgelets)");
  const TemplateDb& db = *db_;
  Timer timer;
  EdgeletDetectOptions eo = options_.edgelets;
  if (eo.objects.empty())
    for (size_t k = 0; k < db.objects.size(); ++k)
      if (object_enabled_[k] && edgelets_->FindObject(db.objects[k].obj_id))
        eo.objects.push_back(db.objects[k].obj_id);
  if (eo.objects.empty()) return {};
  EdgeletSummary summary;
  const std::vector<EdgeletDetection> found =
      DetectEdgelets(*edgelets_, frame.rgb, frame.camera, eo, &summary);
  stats->windows = summary.tracing.constellations;
  stats->after_prefilter = stats->after_depth_gate = summary.clusters;
  stats->candidates = static_cast<long long>(found.size());
  stats->hashing_ms = timer.ElapsedMs();

  // Each 2D hypothesis is verified by tests I-VI with a template rendered at its coarse pose on
  // the optical axis, placed so that the object's centre falls on its anchor.
  timer.Restart();
  std::vector<std::shared_ptr<const Template>> templates(found.size());
#pragma omp parallel for schedule(dynamic, 1)
  for (size_t i = 0; i < found.size(); ++i) {
    const EdgeletDetection& d = found[i];
    const Rigid3d& posed = d.cam_from_model;
    // The same pose moved onto the optical axis (turned back with the viewing ray).
    const Eigen::Vector3d ray = posed.translation.normalized();
    const Eigen::Matrix3d back =
        Eigen::Quaterniond::FromTwoVectors(ray, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Rigid3d centred(back * posed.rotation, Eigen::Vector3d(0, 0, posed.translation.norm()));
    const int reach = static_cast<int>(std::ceil(0.5 * std::hypot(d.bbox.width, d.bbox.height)));
    templates[i] = RenderVerifyTemplate(d.obj_id, d.view, centred, reach, centred.translation.z(),
                                        frame.camera);
  }
  std::vector<Candidate> all;
  for (size_t i = 0; i < found.size(); ++i) {
    const Template& t = *templates[i];
    const ObjectEntry* object = db.FindObject(found[i].obj_id);
    WindowPlacement placement;
    placement.spread = SpreadFor(options_.scales, options_.verify.neighbourhood, 1.0);
    placement.x0 = static_cast<int>(std::lround(found[i].anchor.x - t.center.x));
    placement.y0 = static_cast<int>(std::lround(found[i].anchor.y - t.center.y));
    const VerifyResult r = VerifyCandidate(scene, t, object->diameter, placement, options_.verify);
    if (!r.passed) {
      ++stats->rejected[r.failed_test];
      continue;
    }
    all.push_back(
        MakeCandidate(t, object->obj_id, static_cast<uint32_t>(found[i].view), placement, r));
    all.back().verify_template = templates[i];
  }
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

std::vector<Candidate> Detector::PyramidCandidates(const RgbdFrame& frame,
                                                   const SceneFeatures& scene,
                                                   StageStats* stats) const {
  const TemplateDb& db = *db_;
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
    search.max_results = options_.pyramid_max_results;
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

  // Each match is verified with a template rendered at its grid pose, placed so that the
  // object's centre falls on the matched anchor.
  timer.Restart();
  std::vector<std::shared_ptr<const Template>> templates(matches.size());
  for (size_t i = 0; i < matches.size(); ++i)
    templates[i] = PyramidVerifyTemplate(matches[i].object, matches[i].match.template_id);
  std::vector<Candidate> all;
  for (size_t i = 0; i < matches.size(); ++i) {
    const Template& t = *templates[i];
    const ObjectEntry& object = db.objects[matches[i].object];
    WindowPlacement placement;
    placement.spread = SpreadFor(options_.scales, options_.verify.neighbourhood, 1.0);
    placement.x0 = static_cast<int>(std::lround(matches[i].match.position.x - t.center.x));
    placement.y0 = static_cast<int>(std::lround(matches[i].match.position.y - t.center.y));
    const VerifyResult r = VerifyCandidate(scene, t, object.diameter, placement, options_.verify);
    if (!r.passed) {
      ++stats->rejected[r.failed_test];
      continue;
    }
    all.push_back(MakeCandidate(t, object.obj_id,
                                static_cast<uint32_t>(matches[i].match.template_id), placement, r));
    all.back().verify_template = templates[i];
  }
  stats->verified = static_cast<long long>(all.size());
  stats->verify_ms = timer.ElapsedMs();
  return all;
}

std::vector<double> Detector::ScalesFor(const RgbdFrame& frame) const {
  const double ratio = FocalRatio(frame.camera, db_->camera);
  std::vector<double> z_t;
  for (size_t k = 0; k < db_->objects.size(); ++k)
    if (object_enabled_[k]) z_t.push_back(db_->objects[k].z_t * ratio);
  return ScanScales(options_.scales, frame, db_->training.template_size, z_t);
}

Detector::ScanPlan Detector::PlanScan(const RgbdFrame& frame) const {
  ScanPlan plan;
  // The pyramid's templates are matched at the scale they were rendered at (its radius
  // dimension covers the distances).
  plan.scales = options_.candidates == CandidateSource::kHashing ? ScalesFor(frame)
                                                                 : std::vector<double>{1.0};
  plan.levels = ScanLevels(options_.scales, plan.scales, db_->training.template_size,
                           options_.verify.neighbourhood);
  plan.focal_ratio = FocalRatio(frame.camera, db_->camera);
  return plan;
}

Detector::PreparedScene Detector::PrepareScene(const RgbdFrame& frame, const ScanPlan& plan) const {
  const TemplateDb& db = *db_;
  std::vector<int> spreads;
  for (const ScanLevel& level : plan.levels) spreads.push_back(level.spread);
  PreparedScene scene;
  scene.features =
      ComputeSceneFeatures(frame, db.training.normals, db.training.gradients, spreads,
                           options_.vote.normal_probe_margin, options_.normals_along_rays);
  // Per scale, only the edge pixels at a distance where some loaded object of that scale can be
  // (its Z_e band in the working range, widened by the object's diameter) count.
  std::vector<DepthBand> bands;
  for (const double s : plan.scales) {
    DepthBand band{1e30, 0};
    for (size_t k = 0; k < db.objects.size(); ++k) {
      if (!object_enabled_[k]) continue;
      double lo = 0, hi = 0;
      if (!ObjectDistances(plan.focal_ratio * db.objects[k].z_t / s, options_.scales, &lo, &hi))
        continue;
      band.lo = std::min(band.lo, lo - db.objects[k].diameter);
      band.hi = std::max(band.hi, hi + db.objects[k].diameter);
    }
    bands.push_back(band);
  }
  scene.prefilter = PreparePrefilter(scene.features.depth, db.theta_e, bands, options_.prefilter);
  if (options_.verify.test_silhouette)
    AddSilhouetteEdges(scene.prefilter.depth, options_.verify.silhouette_edge,
                       options_.prefilter.reference_depth, &scene.features);
  return scene;
}

std::vector<Window> Detector::ScanAndPrefilter(const RgbdFrame& frame, const ScanPlan& plan,
                                               const PrefilterFrame& prefilter,
                                               StageStats* stats) const {
  std::vector<double> min_edges;
  for (const double s : plan.scales)
    min_edges.push_back(MinWindowEdges(min_template_edges_, s, options_.prefilter));
  std::vector<Window> windows =
      PrefilterWindows(prefilter, plan.levels, min_edges,
                       cv::Size(frame.camera.width, frame.camera.height), &stats->windows);
  stats->after_prefilter = static_cast<long long>(windows.size());
  return windows;
}

namespace {

// The depth gate of one object at one scale: the window's central depth must lie in [lo, hi],
// and its edge count must reach the object's own pre-filter threshold.
struct GateBand {
  int object;
  float lo, hi;
  double needed_edges;
};

// The template id ranges of the allowed objects, neighbours merged, into *ranges.
void AllowedRanges(const TemplateDb& db, const std::vector<GateBand>& bands,
                   const std::vector<uint8_t>& allowed,
                   std::vector<std::pair<uint32_t, uint32_t>>* ranges) {
  ranges->clear();
  for (const GateBand& band : bands) {
    if (!allowed[band.object]) continue;
    const ObjectEntry& e = db.objects[band.object];
    const uint32_t first = e.first_template, end = e.first_template + e.num_templates;
    if (!ranges->empty() && ranges->back().second == first) {
      ranges->back().second = end;
    } else {
      ranges->emplace_back(first, end);
    }
  }
}

}  // namespace

std::vector<Detector::WindowVotes> Detector::GateAndVote(const SceneFeatures& scene,
                                                         const std::vector<Window>& windows,
                                                         const ScanPlan& plan,
                                                         StageStats* stats) const {
  const TemplateDb& db = *db_;
  const int grid_size = db.training.grid_size;
  const std::vector<cv::Point> grid_points = GridPoints(db.training.template_size, grid_size);
  // At scale s an object centred in the window lies at Z_e = Z_t / s within the factor sqrt f of
  // test I (cut to the working range), so its surface at the window's centre is within its
  // bounding radius R of that band.
  std::vector<std::vector<GateBand>> bands(plan.scales.size());
  for (size_t si = 0; si < plan.scales.size(); ++si) {
    for (size_t k = 0; k < db.objects.size(); ++k) {
      if (!object_enabled_[k]) continue;
      const ObjectEntry& e = db.objects[k];
      double lo = 0, hi = 0;
      if (!ObjectDistances(plan.focal_ratio * e.z_t / plan.scales[si], options_.scales, &lo, &hi))
        continue;
      const double slack = options_.vote.depth_gate * e.bounding_radius;
      bands[si].push_back(
          {static_cast<int>(k), static_cast<float>(lo - slack), static_cast<float>(hi + slack),
           MinWindowEdges(e.min_depth_edge_count, plan.scales[si], options_.prefilter)});
    }
  }
  const std::vector<int> central = CentralGridPoints(grid_size);
  std::vector<WindowVotes> votes(windows.size());
  long long candidate_count = 0, gated = 0;
#pragma omp parallel reduction(+ : candidate_count, gated)
  {
    VoteScratch scratch;
    std::vector<GridSample> grid(grid_points.size());
    std::vector<uint8_t> allowed(db.objects.size(), 0);
    std::vector<std::pair<uint32_t, uint32_t>> ranges;
    ranges.reserve(db.objects.size());
    std::vector<int> objects;
    objects.reserve(db.objects.size());
    VoteFilter filter{template_object_.data(), allowed.data()};
    if (!object_bins_.empty()) filter.bins = &object_bins_;
#pragma omp for schedule(dynamic, 16)
    for (long long w = 0; w < static_cast<long long>(windows.size()); ++w) {
      const Window& win = windows[w];
      const WindowPlacement placement{win.x0, win.y0, plan.scales[win.level], plan.focal_ratio, 0};
      SampleWindowGrid(scene, placement, grid_points, grid_size, &grid);
      const bool gate = options_.vote.depth_gate > 0;
      const float mid = gate ? CentralDepth(grid, central) : 0.0f;
      bool any = false;
      for (const GateBand& band : bands[win.level]) {
        allowed[band.object] = (!gate || (mid > 0 && mid >= band.lo && mid <= band.hi)) &&
                               win.edges >= band.needed_edges;
        any |= allowed[band.object] != 0;
      }
      if (!any) continue;
      if (filter.bins != nullptr) {
        objects.clear();
        for (const GateBand& band : bands[win.level])
          if (allowed[band.object]) objects.push_back(band.object);
        filter.objects = objects.data();
        filter.num_objects = static_cast<int>(objects.size());
      } else {
        AllowedRanges(db, bands[win.level], allowed, &ranges);
        filter.ranges = ranges.data();
        filter.num_ranges = static_cast<int>(ranges.size());
      }
      ++gated;
      votes[w] = Vote(db.tables, grid, options_.vote, &scratch, &filter);
      candidate_count += static_cast<long long>(votes[w].size());
    }
  }
  stats->after_depth_gate = gated;
  stats->candidates = candidate_count;
  return votes;
}

std::vector<Candidate> Detector::VerifyVotes(const SceneFeatures& scene,
                                             const std::vector<Window>& windows,
                                             const std::vector<WindowVotes>& votes,
                                             const ScanPlan& plan, StageStats* stats) const {
  const TemplateDb& db = *db_;
  std::vector<std::vector<Candidate>> verified(windows.size());
#pragma omp parallel
  {
    RejectionCounts rejected;
#pragma omp for schedule(dynamic, 8)
    for (long long w = 0; w < static_cast<long long>(windows.size()); ++w) {
      const Window& win = windows[w];
      const ScanLevel& level = plan.levels[win.level];
      const WindowPlacement placement{win.x0, win.y0, level.scale, plan.focal_ratio, level.spread};
      for (const VoteCandidate& vc : votes[w]) {
        const Template& t = db.templates[vc.template_id];
        const ObjectEntry& object = db.objects[template_object_[vc.template_id]];
        const VerifyResult r =
            VerifyCandidate(scene, t, object.diameter, placement, options_.verify);
        if (r.passed) {
          verified[w].push_back(MakeCandidate(t, object.obj_id, vc.template_id, placement, r));
        } else {
          ++rejected[r.failed_test];
        }
      }
    }
#pragma omp critical
    stats->rejected += rejected;
  }
  std::vector<Candidate> all;
  for (auto& v : verified) all.insert(all.end(), v.begin(), v.end());
  stats->verified = static_cast<long long>(all.size());
  return all;
}

std::vector<std::pair<std::string, double>> ScoreParts(const Detection& d) {
  std::vector<std::pair<std::string, double>> parts = {{"verify", d.verify_score}};
  if (!d.final) return parts;
  const FinalScores& p = *d.final;
  const int visible = p.known - p.occluded;
  parts.insert(parts.end(), {{"agreement", p.agreement},
                             {"depth", p.depth},
                             {"silhouette", p.silhouette},
                             {"penetration", p.penetration},
                             {"flush", p.flush},
                             {"normals", p.normals},
                             {"colour", p.color},
                             {"visible", p.visible},
                             {"violations", p.violations},
                             {"violation_share",
                              visible > 0 ? static_cast<double>(p.violations) / visible : 0.0},
                             {"polished", d.refine && d.refine->polished ? 1.0 : 0.0}});
  return parts;
}

std::vector<int> ChooseAlternatives(const Eigen::Matrix3d& first,
                                    const std::vector<Eigen::Matrix3d>& rotations,
                                    const std::vector<double>& scores, bool inherited,
                                    const HypothesisOptions& options) {
  CASCADE_CHECK(scores.size() == rotations.size(), "ChooseAlternatives: one score per rotation");
  const int most = inherited ? 1 : options.per_place;
  std::vector<int> order(rotations.size());
  std::iota(order.begin(), order.end(), 0);
  if (options.best_m_first)
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return scores[a] > scores[b]; });
  std::vector<Eigen::Matrix3d> taken{first};
  std::vector<int> out;
  for (const int k : order) {
    if (static_cast<int>(taken.size()) >= most) break;
    bool distinct = true;
    for (const Eigen::Matrix3d& r : taken)
      distinct &= RotationAngleBetween(r, rotations[k]) >= options.min_rotation;
    if (!distinct) continue;
    taken.push_back(rotations[k]);
    out.push_back(k);
  }
  return out;
}

std::vector<int> ChooseFallbacks(const std::vector<double>& scores, int first,
                                 const std::vector<int>& alternatives, int count) {
  std::vector<int> order(scores.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return scores[a] > scores[b]; });
  std::vector<int> out;
  for (const int k : order) {
    if (static_cast<int>(out.size()) >= count) break;
    if (k == first || std::find(alternatives.begin(), alternatives.end(), k) != alternatives.end())
      continue;
    out.push_back(k);
  }
  return out;
}

int FirstRefined(const std::function<double(int)>& initial_score, int num_fallbacks, double screen,
                 double fallback_screen, int* screened) {
  if (screen <= 0) return 0;
  if (initial_score(0) >= screen) return 0;
  ++*screened;
  for (int k = 1; k <= num_fallbacks; ++k) {
    if (initial_score(k) >= std::max(screen, fallback_screen)) return k;
    ++*screened;
  }
  return -1;
}

Rigid3d Detector::InitialPoseOf(const Candidate& c, const RgbdFrame& frame) const {
  const Template& t = c.verify_template ? *c.verify_template : db_->templates[c.template_id];
  return InitialPose(t, db_->FindObject(c.obj_id)->center, c.placement, c.measured_distance,
                     frame.camera);
}

std::vector<Detection> Detector::SuppressAndPose(std::vector<Candidate> candidates,
                                                 const RgbdFrame& frame, StageStats* stats) const {
  // Deterministic: candidates are in window order, ties broken by template id.
  const bool alternatives = options_.hypotheses.per_place > 1 &&
                            options_.refine != RefineMode::kNone && options_.final_verify.enabled;
  std::vector<NmsPlace> places =
      SuppressToPlaces(std::move(candidates), options_.min_score, options_.nms, alternatives,
                       options_.hypotheses.by_verify_score);
  if (options_.max_detections > 0 && static_cast<int>(places.size()) > options_.max_detections)
    places.resize(options_.max_detections);
  stats->after_nms = static_cast<long long>(places.size());
  auto pose_of = [&](const Candidate& c) { return InitialPoseOf(c, frame); };
  std::vector<Detection> detections;
  for (const NmsPlace& place : places) {
    // A place's first hypothesis is its best verified candidate (the NMS winner has the best
    // m a s, which favours large views over the right rotation); with by_verify_score the
    // members are in that order already.
    size_t best_m = 0;
    for (size_t k = 1; k < place.members.size(); ++k)
      if (place.members[k].score > place.members[best_m].score) best_m = k;
    const Candidate& c = place.members.empty()                 ? place.winner
                         : options_.hypotheses.best_m_first    ? place.members[best_m]
                         : options_.hypotheses.by_verify_score ? place.members.front()
                                                               : place.winner;
    Detection d;
    d.obj_id = c.obj_id;
    d.score = d.verify_score = c.score;
    d.nms_score = c.nms_score;
    d.bbox = c.bbox;
    d.template_id = c.template_id;
    d.scale = c.placement.scale;
    d.window = c.placement;
    d.initial_cam_from_model = pose_of(c);
    d.cam_from_model = d.initial_cam_from_model;
    d.inherited = place.inherited;
    std::vector<Rigid3d> poses;
    std::vector<Eigen::Matrix3d> rotations;
    std::vector<double> scores;
    for (const Candidate& a : place.members) {
      poses.push_back(pose_of(a));
      rotations.push_back(poses.back().rotation);
      scores.push_back(a.score);
    }
    const std::vector<int> alternatives = ChooseAlternatives(
        d.initial_cam_from_model.rotation, rotations, scores, place.inherited, options_.hypotheses);
    for (const int k : alternatives) {
      const Candidate& a = place.members[k];
      d.alternatives.push_back({a.template_id, a.score, a.placement, poses[k]});
    }
    // The first hypothesis among the members (the winner is the first member).
    const int first = place.members.empty()              ? -1
                      : options_.hypotheses.best_m_first ? static_cast<int>(best_m)
                                                         : 0;
    for (const int k :
         ChooseFallbacks(scores, first, alternatives, options_.hypotheses.fallbacks)) {
      const Candidate& a = place.members[k];
      d.fallbacks.push_back({a.template_id, a.score, a.placement, poses[k]});
    }
    detections.push_back(d);
  }
  return detections;
}

void Detector::Refine(const cv::Mat& hsv, const RefineScene& scene,
                      std::vector<Detection>* detections, StageStats* stats) const {
  if (options_.refine == RefineMode::kNone || detections->empty()) return;
  Timer timer;
  const bool polish = options_.refine == RefineMode::kPsoCeres;
  const FinalScene final_scene{&scene, hsv};
  // A screen above the final threshold would drop hypotheses the threshold keeps.
  const double screen =
      options_.final_verify.enabled
          ? std::min(options_.hypotheses.min_initial_score, options_.final_verify.min_score)
          : 0.0;
  const double inherited_screen = options_.final_verify.enabled
                                      ? std::min(options_.hypotheses.inherited_min_initial_score,
                                                 options_.final_verify.min_score)
                                      : 0.0;
  // In parallel over the places, each refinement on one thread: a PSO generation is too little
  // work to share between threads (their wake-ups would cost more than its renders).
  for (const Detection& d : *detections)
    CASCADE_CHECK(Model(d.obj_id) != nullptr, "no model for object " << d.obj_id);
  std::vector<int> screened(detections->size(), 0);
  std::exception_ptr error;
#pragma omp parallel for schedule(dynamic, 1)
  for (int i = 0; i < static_cast<int>(detections->size()); ++i) {
    try {
      RefinePlace(final_scene, scene, polish,
                  (*detections)[i].inherited ? inherited_screen : screen, &(*detections)[i],
                  &screened[i]);
    } catch (...) {
#pragma omp critical(refine_error)
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
  for (const Detection& d : *detections) {
    stats->hypotheses_refined += d.hypotheses_refined;
    stats->hypotheses_abandoned += d.hypotheses_abandoned;
  }
  for (const int n : screened) stats->hypotheses_screened += n;
  stats->refine_ms = timer.ElapsedMs();
}

void Detector::RefinePlace(const FinalScene& final_scene, const RefineScene& scene, bool polish,
                           double screen, Detection* detection, int* screened) const {
  Detection& d = *detection;
  const bool verify = options_.final_verify.enabled;
  const ObjectModel* model = Model(d.obj_id);
  const int index = RenderIndex(d.obj_id);
  // At a polished pose the hypothesis must not be seen through the scene either.
  auto final_score = [&](const Rigid3d& pose, double verify_score, FinalScores* scores,
                         bool polished = false) {
    *scores = FinalVerify(final_scene, *renderer_, index, *model, pose, options_.final_verify,
                          options_.verify);
    return scores->passed && !(polished && scores->seen_through) ? verify_score * scores->agreement
                                                                 : 0.0;
  };
  // The refinement budget: a hypothesis scoring below the screen at its initial pose is not
  // refined (its initial scores stand for it).
  auto screened_out = [&](const Rigid3d& initial, double verify_score, FinalScores* scores) {
    if (screen <= 0) return false;
    const bool out = final_score(initial, verify_score, scores) < screen;
    *screened += out;
    return out;
  };
  // A refinement whose coarse stage ends below the coarse screen is abandoned there.
  const double coarse_screen =
      verify ? std::min(options_.hypotheses.min_coarse_score, options_.final_verify.min_score)
             : 0.0;
  auto coarse_check = [&](double verify_score) -> RefineStageCheck {
    if (coarse_screen <= 0) return {};
    return [&, verify_score](const Rigid3d& pose) {
      FinalScores scores;
      return final_score(pose, verify_score, &scores) >= coarse_screen;
    };
  };
  // The first hypothesis, or in its stead the first fallback that passes their screen; an
  // alternative replaces it when its final score is higher.
  FinalScores best_scores;
  double best = -1.0;
  const double fallback_screen = verify ? std::min(options_.hypotheses.fallback_min_initial_score,
                                                   options_.final_verify.min_score)
                                        : 0.0;
  auto initial_score = [&](int k) {
    if (k == 0) return final_score(d.initial_cam_from_model, d.verify_score, &best_scores);
    FinalScores scores;
    const Hypothesis& h = d.fallbacks[k - 1];
    return final_score(h.initial_cam_from_model, h.verify_score, &scores);
  };
  // The detection takes on a hypothesis's template, window and initial pose.
  auto take = [&](const Hypothesis& h) {
    d.template_id = h.template_id;
    d.verify_score = h.verify_score;
    d.window = h.window;
    d.scale = h.window.scale;
    d.initial_cam_from_model = h.initial_cam_from_model;
  };
  const int chosen = FirstRefined(initial_score, static_cast<int>(d.fallbacks.size()), screen,
                                  fallback_screen, screened);
  if (chosen > 0) take(d.fallbacks[chosen - 1]);
  const bool first_out = chosen < 0;
  if (first_out) {
    d.final = best_scores;
  } else {
    RefineResult r = RefinePose(scene, *renderer_, index, *model, d.initial_cam_from_model,
                                options_.pso, polish, coarse_check(d.verify_score));
    d.cam_from_model = r.cam_from_model;
    d.hypotheses_abandoned = r.termination == RefineTermination::kAbandoned;
    d.refine = std::move(r);
    d.hypotheses_refined = 1;
    if (d.alternatives.empty() || !verify) return;
    best = final_score(d.cam_from_model, d.verify_score, &best_scores, d.refine->polished);
    d.final = best_scores;
  }
  for (size_t k = 0; k < d.alternatives.size() && best < options_.hypotheses.stop_score; ++k) {
    const Hypothesis& h = d.alternatives[k];
    FinalScores scores;
    if (screened_out(h.initial_cam_from_model, h.verify_score, &scores)) continue;
    RefineResult alt = RefinePose(scene, *renderer_, index, *model, h.initial_cam_from_model,
                                  options_.pso, polish, coarse_check(h.verify_score));
    ++d.hypotheses_refined;
    d.hypotheses_abandoned += alt.termination == RefineTermination::kAbandoned;
    const double score = final_score(alt.cam_from_model, h.verify_score, &scores, alt.polished);
    if (score <= best) continue;
    best = score;
    d.hypothesis = static_cast<int>(k) + 1;
    take(h);
    d.cam_from_model = alt.cam_from_model;
    d.refine = std::move(alt);
    d.final = scores;
  }
}

void Detector::FinalVerification(const cv::Mat& hsv, const RefineScene& scene,
                                 std::vector<Detection>* detections, StageStats* stats) const {
  Timer timer;
  const FinalVerifyOptions& o = options_.final_verify;
  const FinalScene final_scene{&scene, hsv};
  std::vector<Detection> kept;
  for (Detection& d : *detections) {
    const ObjectModel* model = Model(d.obj_id);
    CASCADE_CHECK(model != nullptr, "no model for object " << d.obj_id);
    // Refine already scored the hypotheses it compared.
    if (!d.final)
      d.final = FinalVerify(final_scene, *renderer_, RenderIndex(d.obj_id), *model,
                            d.cam_from_model, o, options_.verify);
    d.score = d.verify_score * d.final->agreement;
    const bool polished = d.refine && d.refine->polished;
    if (!d.final->passed || (polished && d.final->seen_through) || d.score < o.min_score) continue;
    d.bbox = d.final->box;
    kept.push_back(std::move(d));
  }
  // NMS across objects on the final score (stable: ties keep the cascade's order).
  std::vector<const FinalScores*> hypotheses;
  std::vector<double> scores;
  for (const Detection& d : kept) hypotheses.push_back(&*d.final), scores.push_back(d.score);
  std::vector<Detection> out;
  for (const int i : SuppressAcrossObjects(hypotheses, scores, scene.depth.size(), o))
    out.push_back(std::move(kept[i]));
  *detections = std::move(out);
  stats->final_ms = timer.ElapsedMs();
}

DetectionOutput Detector::Detect(const RgbdFrame& frame) const {
  Timer total;
  DetectionOutput out;
  frame.Check();
  if (!frame.HasDepth() || cv::countNonZero(frame.depth > 0) == 0) {
    out.warnings.push_back(frame.name + ": no valid depth; nothing can be detected");
    out.stats.total_ms = total.ElapsedMs();
    return out;
  }
  StageStats& stats = out.stats;
  stats.source = ToString(options_.candidates);
  const ScanPlan plan = PlanScan(frame);
  out.scales = plan.scales;
  stats.scales = static_cast<int>(plan.scales.size());
  Timer timer;
  const PreparedScene scene = PrepareScene(frame, plan);
  stats.features_ms = timer.ElapsedMs();

  std::vector<Candidate> verified;
  if (options_.candidates == CandidateSource::kHashing) {
    timer.Restart();
    const std::vector<Window> windows = ScanAndPrefilter(frame, plan, scene.prefilter, &stats);
    stats.prefilter_ms = timer.ElapsedMs();
    timer.Restart();
    const std::vector<WindowVotes> votes = GateAndVote(scene.features, windows, plan, &stats);
    stats.hashing_ms = timer.ElapsedMs();
    timer.Restart();
    verified = VerifyVotes(scene.features, windows, votes, plan, &stats);
    stats.verify_ms = timer.ElapsedMs();
  } else if (options_.candidates == CandidateSource::kEdgelets) {
    verified = EdgeletCandidates(frame, scene.features, &stats);
  } else {
    verified = PyramidCandidates(frame, scene.features, &stats);
  }
  timer.Restart();
  if (options_.keep_verified) {
    out.verified.reserve(verified.size());
    for (const Candidate& c : verified)
      out.verified.push_back({c.obj_id, c.score, InitialPoseOf(c, frame)});
  }
  out.detections = SuppressAndPose(std::move(verified), frame, &stats);
  stats.nms_ms = timer.ElapsedMs();
  if (!out.detections.empty() && options_.refine != RefineMode::kNone) {
    timer.Restart();
    const RefineScene refine_scene = PrepareRefineScene(frame, options_.pso);
    const double prepare_ms = timer.ElapsedMs();
    Refine(scene.features.hsv, refine_scene, &out.detections, &stats);
    stats.refine_ms += prepare_ms;
    if (options_.final_verify.enabled)
      FinalVerification(scene.features.hsv, refine_scene, &out.detections, &stats);
  }
  stats.after_final = static_cast<long long>(out.detections.size());
  stats.total_ms = total.ElapsedMs();
  return out;
}

}  // namespace cascade

// configs/default.yaml documents every option: it must hold only known keys and exactly the
// defaults of the Options structs.
#include <gtest/gtest.h>

#include "core/errors.h"
#include "io/config.h"
#include "options/options.h"

namespace cascade {
namespace {

// The config applied through the one binder to the given structs (null: not kept).
void Apply(const Config& config, TrainingOptions* t, HashingOptions* h, DetectorOptions* d,
           SynthOptions* s, EvalOptions* e = nullptr, PyramidOptions* p = nullptr) {
  CascadeOptions o;
  if (t) o.training = *t;
  if (h) o.hashing = *h;
  if (d) o.detector = *d;
  if (s) o.synth = *s;
  if (e) o.eval = *e;
  if (p) o.pyramid = *p;
  ApplyConfig(config, &o);
  if (t) *t = o.training;
  if (h) *h = o.hashing;
  if (d) *d = o.detector;
  if (s) *s = o.synth;
  if (e) *e = o.eval;
  if (p) *p = o.pyramid;
}

TEST(DefaultConfig, AllKeysKnownAndEqualToTheDefaults) {
  const Config config = Config::Load(CASCADE_DEFAULT_CONFIG);
  TrainingOptions t;
  HashingOptions h;
  DetectorOptions d;
  SynthOptions s;
  // Start from values that differ from the defaults, so a key missing from the file shows.
  t.template_size = 1;
  t.min_feature_spacing = 9;
  t.viewpoints.azimuth_step = 1;
  t.viewpoints.inplane_min = 1;
  t.gradients.blur_size = 99;
  t.gradients.magnitude_threshold = -1;
  t.normals.radius = 99;
  h.num_tables = 1;
  h.entry_depth_margin = -1;
  d.scales.factor = 9;
  d.scales.min_step = 99;
  d.prefilter.reference_depth = -1;
  d.verify.theta_c = -1;
  d.verify.depth_k = -1;
  d.nms.iou_threshold = -1;
  d.nms.weak_across_objects = true;
  d.min_score = -1;
  d.vote.min_votes = 99;
  d.vote.max_candidates = 1;
  d.vote.normal_probe_margin = -1;
  d.vote.depth_gate = -1;
  d.vote.votes_per_table = -1;
  d.pyramid_levels = 99;
  d.pyramid_max_results = 1;
  d.normals_along_rays = true;
  d.candidates = CandidateSource::kExhaustive;
  d.verify.silhouette_fraction = -1;
  d.verify.silhouette_edge = -1;
  d.verify.test_silhouette = false;
  d.pso.swarm.particles = 1;
  d.pso.rotation_range = -1;
  d.pso.grid_samples = {};
  d.pso.polish.loss_scale = -1;
  d.final_verify.enabled = false;
  d.final_verify.depth_k = -1;
  d.final_verify.min_depth_tolerance = -1;
  d.final_verify.edge_distance = -1;
  d.final_verify.normal_angle = -1;
  d.final_verify.min_visible_fraction = -1;
  d.final_verify.min_silhouette = -1;
  d.final_verify.min_score = -1;
  d.final_verify.stride = -1;
  d.final_verify.iou_threshold = -1;
  s.frames_per_scene = 99;
  s.noise.axial_b_mm = -1;
  s.noise.random_dropout = -1;
  EvalOptions e;
  e.km = {};
  e.km_highlight = -1;
  e.max_model_points = 1;
  e.vsd_taus = {};
  e.vsd_delta = -1;
  e.vsd_thresholds = {};
  e.compute_vsd = false;
  e.mssd_thresholds = {};
  e.mspd_thresholds = {};
  e.false_positive_km = -1;
  PyramidOptions p;
  p.max_levels = 1;
  p.grid.latitude_step = 1;
  p.grid.radius_max = 1;
  p.features.num_gradient_features = 1;
  p.features.edges = EdgeMode::kThick;
  p.features.gradients.blur_size = 99;
  p.search.spread = {};
  p.search.track_radius = 1;
  Apply(config, &t, &h, &d, &s, &e, &p);
  EXPECT_NO_THROW(config.CheckAllKeysUsed());
  const PyramidOptions p0;
  EXPECT_EQ(p.max_levels, p0.max_levels);
  EXPECT_NEAR(p.grid.latitude_step, p0.grid.latitude_step, 1e-12);
  EXPECT_DOUBLE_EQ(p.grid.radius_max, p0.grid.radius_max);
  EXPECT_EQ(p.features.num_gradient_features, p0.features.num_gradient_features);
  EXPECT_TRUE(p.features.edges == p0.features.edges);
  EXPECT_EQ(p.features.gradients.blur_size, p0.features.gradients.blur_size);
  EXPECT_EQ(p.search.spread, p0.search.spread);
  EXPECT_EQ(p.search.track_radius, p0.search.track_radius);
  EXPECT_NO_THROW(p.Check());

  const TrainingOptions t0;
  EXPECT_EQ(t.template_size, t0.template_size);
  EXPECT_NEAR(t.min_feature_spacing, t0.min_feature_spacing, 1e-9);
  EXPECT_EQ(t.grid_size, t0.grid_size);
  EXPECT_EQ(t.num_normal_features, t0.num_normal_features);
  EXPECT_DOUBLE_EQ(t.depth_edge_fraction, t0.depth_edge_fraction);
  EXPECT_NEAR(t.viewpoints.azimuth_step, t0.viewpoints.azimuth_step, 1e-12);
  EXPECT_NEAR(t.viewpoints.inplane_min, t0.viewpoints.inplane_min, 1e-12);
  EXPECT_NEAR(t.viewpoints.elevation_max, t0.viewpoints.elevation_max, 1e-12);
  EXPECT_NEAR(t.viewpoints.elevation_min, t0.viewpoints.elevation_min, 1e-12);
  EXPECT_NEAR(t.viewpoints.inplane_max, t0.viewpoints.inplane_max, 1e-12);
  EXPECT_NEAR(t.viewpoints.view_step, t0.viewpoints.view_step, 1e-12);
  EXPECT_EQ(t.viewpoints.sampler, t0.viewpoints.sampler);
  EXPECT_EQ(t.viewpoints.use_symmetries, t0.viewpoints.use_symmetries);
  EXPECT_EQ(t.normals.radius, t0.normals.radius);
  EXPECT_EQ(t.gradients.blur_size, t0.gradients.blur_size);
  EXPECT_DOUBLE_EQ(t.gradients.magnitude_threshold, t0.gradients.magnitude_threshold);
  const HashingOptions h0;
  EXPECT_EQ(h.num_tables, h0.num_tables);
  EXPECT_EQ(h.num_candidates, h0.num_candidates);
  EXPECT_DOUBLE_EQ(h.entry_depth_margin, h0.entry_depth_margin);
  EXPECT_EQ(h.min_tables_per_template, h0.min_tables_per_template);
  EXPECT_EQ(h.max_coverage_tables, h0.max_coverage_tables);
  const DetectorOptions d0;
  EXPECT_DOUBLE_EQ(d.scales.factor, d0.scales.factor);
  EXPECT_EQ(d.scales.min_step, d0.scales.min_step);
  EXPECT_EQ(d.scales.auto_range, d0.scales.auto_range);
  EXPECT_DOUBLE_EQ(d.prefilter.reference_depth, d0.prefilter.reference_depth);
  EXPECT_DOUBLE_EQ(d.verify.theta_c, d0.verify.theta_c);
  EXPECT_DOUBLE_EQ(d.verify.depth_k, d0.verify.depth_k);
  EXPECT_DOUBLE_EQ(d.nms.iou_threshold, d0.nms.iou_threshold);
  EXPECT_DOUBLE_EQ(d.min_score, d0.min_score);
  EXPECT_EQ(d.vote.min_votes, d0.vote.min_votes);
  EXPECT_EQ(d.vote.max_candidates, d0.vote.max_candidates);
  EXPECT_NEAR(d.vote.normal_probe_margin, d0.vote.normal_probe_margin, 1e-12);
  EXPECT_DOUBLE_EQ(d.vote.depth_probe_margin, d0.vote.depth_probe_margin);
  EXPECT_DOUBLE_EQ(d.vote.max_bin_fraction, d0.vote.max_bin_fraction);
  EXPECT_EQ(d.vote.min_capped_bin, d0.vote.min_capped_bin);
  EXPECT_EQ(d.hypotheses.per_place, d0.hypotheses.per_place);
  EXPECT_DOUBLE_EQ(d.hypotheses.inherited_min_initial_score,
                   d0.hypotheses.inherited_min_initial_score);
  EXPECT_DOUBLE_EQ(d.hypotheses.min_coarse_score, d0.hypotheses.min_coarse_score);
  EXPECT_EQ(d.hypotheses.fallbacks, d0.hypotheses.fallbacks);
  EXPECT_DOUBLE_EQ(d.hypotheses.fallback_min_initial_score,
                   d0.hypotheses.fallback_min_initial_score);
  EXPECT_EQ(d.verify.dim_value, d0.verify.dim_value);
  EXPECT_NEAR(d.hypotheses.min_rotation, d0.hypotheses.min_rotation, 1e-12);
  EXPECT_DOUBLE_EQ(d.hypotheses.stop_score, d0.hypotheses.stop_score);
  EXPECT_DOUBLE_EQ(d.vote.depth_gate, d0.vote.depth_gate);
  EXPECT_DOUBLE_EQ(d.vote.votes_per_table, d0.vote.votes_per_table);
  EXPECT_EQ(d.pyramid_levels, d0.pyramid_levels);
  EXPECT_EQ(d.pyramid_max_results, d0.pyramid_max_results);
  EXPECT_EQ(d.nms.weak_across_objects, d0.nms.weak_across_objects);
  EXPECT_EQ(d.normals_along_rays, d0.normals_along_rays);
  EXPECT_TRUE(d.candidates == d0.candidates);
  EXPECT_DOUBLE_EQ(d.verify.silhouette_fraction, d0.verify.silhouette_fraction);
  EXPECT_DOUBLE_EQ(d.verify.silhouette_edge, d0.verify.silhouette_edge);
  EXPECT_EQ(d.verify.test_silhouette, d0.verify.test_silhouette);
  EXPECT_TRUE(d.refine == d0.refine);
  EXPECT_EQ(d.pso.swarm.particles, d0.pso.swarm.particles);
  EXPECT_EQ(d.pso.swarm.generations, d0.pso.swarm.generations);
  EXPECT_NEAR(d.pso.rotation_range, d0.pso.rotation_range, 1e-6);
  EXPECT_EQ(d.pso.grid_samples, d0.pso.grid_samples);
  EXPECT_EQ(d.pso.strides, d0.pso.strides);
  EXPECT_EQ(d.pso.swarm.stall_generations, d0.pso.swarm.stall_generations);
  EXPECT_DOUBLE_EQ(d.pso.swarm.stall_tolerance, d0.pso.swarm.stall_tolerance);
  EXPECT_DOUBLE_EQ(d.pso.polish.loss_scale, d0.pso.polish.loss_scale);
  EXPECT_DOUBLE_EQ(d.pso.polish.max_translation, d0.pso.polish.max_translation);
  EXPECT_NEAR(d.pso.polish.max_rotation, d0.pso.polish.max_rotation, 1e-9);
  const FinalVerifyOptions& f = d.final_verify;
  const FinalVerifyOptions& f0 = d0.final_verify;
  EXPECT_EQ(f.enabled, f0.enabled);
  EXPECT_DOUBLE_EQ(f.depth_k, f0.depth_k);
  EXPECT_DOUBLE_EQ(f.min_depth_tolerance, f0.min_depth_tolerance);
  EXPECT_EQ(f.edge_distance, f0.edge_distance);
  EXPECT_NEAR(f.normal_angle, f0.normal_angle, 1e-12);
  EXPECT_DOUBLE_EQ(f.max_violations, f0.max_violations);
  EXPECT_DOUBLE_EQ(f.min_visible_fraction, f0.min_visible_fraction);
  EXPECT_DOUBLE_EQ(f.min_silhouette, f0.min_silhouette);
  EXPECT_DOUBLE_EQ(f.min_score, f0.min_score);
  EXPECT_EQ(f.stride, f0.stride);
  EXPECT_DOUBLE_EQ(f.iou_threshold, f0.iou_threshold);
  const SynthOptions s0;
  EXPECT_EQ(s.frames_per_scene, s0.frames_per_scene);
  EXPECT_EQ(s.targets_per_scene, s0.targets_per_scene);
  EXPECT_DOUBLE_EQ(s.max_occlusion, s0.max_occlusion);
  EXPECT_DOUBLE_EQ(s.camera_distance_max_mm, s0.camera_distance_max_mm);
  EXPECT_DOUBLE_EQ(s.noise.axial_b_mm, s0.noise.axial_b_mm);
  EXPECT_DOUBLE_EQ(s.noise.random_dropout, s0.noise.random_dropout);
  EXPECT_DOUBLE_EQ(s.noise.rgb_blur_sigma_px, s0.noise.rgb_blur_sigma_px);
  // Every EvalOptions field (lists compared element by element).
  const EvalOptions e0;
  const auto expect_list = [](const std::vector<double>& got, const std::vector<double>& want,
                              const char* key) {
    ASSERT_EQ(got.size(), want.size()) << "eval." << key;
    for (size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want[i], 1e-12) << "eval." << key;
  };
  expect_list(e.km, e0.km, "km");
  EXPECT_DOUBLE_EQ(e.km_highlight, e0.km_highlight);
  EXPECT_EQ(e.max_model_points, e0.max_model_points);
  expect_list(e.vsd_taus, e0.vsd_taus, "vsd_taus");
  EXPECT_DOUBLE_EQ(e.vsd_delta, e0.vsd_delta);
  expect_list(e.vsd_thresholds, e0.vsd_thresholds, "vsd_thresholds");
  EXPECT_EQ(e.compute_vsd, e0.compute_vsd);
  expect_list(e.mssd_thresholds, e0.mssd_thresholds, "mssd_thresholds");
  expect_list(e.mspd_thresholds, e0.mspd_thresholds, "mspd_thresholds");
  EXPECT_DOUBLE_EQ(e.false_positive_km, e0.false_positive_km);
  EXPECT_NO_THROW(d.Check());
  EXPECT_NO_THROW(t.Check());
  EXPECT_NO_THROW(s.Check());
  EXPECT_NO_THROW(e.Check());
}

TEST(DefaultConfig, FastConfigLoadsAndOnlyTrainsTheHemisphere) {
  const Config config = Config::Load(CASCADE_FAST_CONFIG);
  TrainingOptions t;
  HashingOptions h;
  DetectorOptions d;
  SynthOptions s;
  EvalOptions e;
  Apply(config, &t, &h, &d, &s, &e);
  EXPECT_NO_THROW(config.CheckAllKeysUsed());
  EXPECT_NO_THROW(d.Check());
  EXPECT_EQ(t.viewpoints.sampler, ViewSampler::kGrid);
  EXPECT_DOUBLE_EQ(t.viewpoints.elevation_min, ViewpointOptions::Hemisphere().elevation_min);
  EXPECT_DOUBLE_EQ(t.viewpoints.inplane_max, ViewpointOptions::Hemisphere().inplane_max);
  EXPECT_EQ(d.vote.max_candidates, DetectorOptions().vote.max_candidates);
  EXPECT_EQ(d.vote.min_votes, DetectorOptions().vote.min_votes);
}

TEST(DefaultConfig, MisspeltKeyIsRejected) {
  const Config config = Config::FromString("training:\n  template_sise: 100\n", "typo.yaml");
  TrainingOptions t;
  HashingOptions h;
  DetectorOptions d;
  SynthOptions s;
  Apply(config, &t, &h, &d, &s, nullptr);
  try {
    config.CheckAllKeysUsed();
    FAIL() << "typo accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("training.template_sise"), std::string::npos) << e.what();
  }
}

TEST(DefaultConfig, MisspeltEvalKeyIsRejected) {
  const Config config = Config::FromString("eval:\n  km_higlight: 0.1\n", "typo.yaml");
  TrainingOptions t;
  HashingOptions h;
  DetectorOptions d;
  SynthOptions s;
  EvalOptions e;
  Apply(config, &t, &h, &d, &s, &e);
  try {
    config.CheckAllKeysUsed();
    FAIL() << "typo accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("eval.km_higlight"), std::string::npos)
        << error.what();
  }
}

TEST(DefaultConfig, OutOfRangeValueFailsCheck) {
  const Config config = Config::FromString("verify:\n  theta_c: 1.7\n", "range.yaml");
  DetectorOptions d;
  Apply(config, nullptr, nullptr, &d, nullptr, nullptr);
  EXPECT_THROW(d.Check(), InputError);
  EvalOptions e;
  Apply(Config::FromString("eval:\n  vsd_delta: -1\n", "range.yaml"), nullptr, nullptr, nullptr,
        nullptr, &e);
  EXPECT_THROW(e.Check(), InputError);
}

TEST(DefaultConfig, EveryStageIsBoundInOnePlace) {
  const Config config = Config::FromString(
      "eval: {vsd_delta: 5, km: [0.1, 0.2]}\n"
      "pyramid: {features: {edges: thick}, search: {num_levels: 2}}\n"
      "hashing: {num_tables: 50, min_votes: 4}\n"
      "pso: {particles: 8, polish: {rounds: 2}}\n"
      "hypotheses: {by_verify_score: true}\n",
      "all.yaml");
  CascadeOptions o;
  ApplyConfig(config, &o);
  EXPECT_NO_THROW(config.CheckAllKeysUsed());
  EXPECT_EQ(o.eval.vsd_delta, 5);
  EXPECT_EQ(o.eval.km.size(), 2u);
  EXPECT_TRUE(o.pyramid.features.edges == EdgeMode::kThick);
  EXPECT_EQ(o.pyramid.search.num_levels, 2);
  EXPECT_EQ(o.hashing.num_tables, 50);      // trained
  EXPECT_EQ(o.detector.vote.min_votes, 4);  // detection time, same section
  EXPECT_EQ(o.detector.pso.swarm.particles, 8);
  EXPECT_EQ(o.detector.pso.polish.rounds, 2);
  EXPECT_TRUE(o.detector.hypotheses.by_verify_score);
  EXPECT_NO_THROW(o.Check());
  // A bad enumerated value names its key.
  try {
    ApplyConfig(Config::FromString("pyramid: {features: {edges: wide}}", "bad.yaml"), &o);
    FAIL() << "edges: wide accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("pyramid.features.edges"), std::string::npos) << e.what();
  }
}

TEST(DefaultConfig, EdgeletAndInspectSectionsEqualTheDefaults) {
  const Config config = Config::Load(CASCADE_DEFAULT_CONFIG);
  CascadeOptions o;
  // Values that differ from the defaults, so a key missing from the file shows.
  o.edgelets.views.view_step = 1;
  o.edgelets.object_sizes = {1};
  o.edgelets.edgelets.length = 1;
  o.edgelets.tracing.path = {1, 2};
  o.edgelets.tracing.stripe_width = 1;
  o.edgelets.descriptor.phi_bins = 3;
  o.edgelet_detect.tolerance = 9;
  o.edgelet_detect.clutter_weight = 0;
  o.detector.edgelets.min_score = 0.9;
  o.inspect.tolerance = 1;
  o.inspect.match.truncation = 1;
  o.inspect.match.num_best = 1;
  o.inspect.tree.branching = 2;
  o.inspect.templates.max_points = 11;
  o.inspect.templates.crease_angle = 1;
  ApplyConfig(config, &o);
  const EdgeletTrainOptions t;
  EXPECT_NEAR(o.edgelets.views.view_step, t.views.view_step, 1e-12);
  EXPECT_EQ(o.edgelets.object_sizes, t.object_sizes);
  EXPECT_EQ(o.edgelets.edgelets.length, t.edgelets.length);
  ASSERT_EQ(o.edgelets.tracing.path.size(), t.tracing.path.size());
  for (size_t k = 0; k < t.tracing.path.size(); ++k)
    EXPECT_NEAR(o.edgelets.tracing.path[k], t.tracing.path[k], 1e-7);
  EXPECT_EQ(o.edgelets.tracing.stripe_width, t.tracing.stripe_width);
  EXPECT_EQ(o.edgelets.descriptor.phi_bins, t.descriptor.phi_bins);
  const EdgeletDetectOptions d;
  EXPECT_EQ(o.edgelet_detect.tolerance, d.tolerance);
  EXPECT_EQ(o.edgelet_detect.clutter_weight, d.clutter_weight);
  EXPECT_EQ(o.edgelet_detect.min_score, d.min_score);
  // The detector's candidates: the detect section, with their own threshold.
  EXPECT_EQ(o.detector.edgelets.min_score, EdgeletCandidateDefaults().min_score);
  EXPECT_EQ(o.detector.edgelets.tolerance, d.tolerance);
  EXPECT_NO_THROW(o.Check());
  // The inspect section.
  const InspectOptions i;
  EXPECT_NEAR(o.inspect.tolerance, i.tolerance, 1e-12);
  EXPECT_EQ(o.inspect.match.truncation, i.match.truncation);
  EXPECT_EQ(o.inspect.match.num_best, i.match.num_best);
  EXPECT_EQ(o.inspect.tree.branching, i.tree.branching);
  EXPECT_EQ(o.inspect.templates.max_points, i.templates.max_points);
  EXPECT_NEAR(o.inspect.templates.crease_angle, i.templates.crease_angle, 1e-12);
  // A bad value fails the check.
  ApplyConfig(Config::FromString("edgelets: {tracing: {path_deg: [10]}}", "bad.yaml"), &o);
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace cascade

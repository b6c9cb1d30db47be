#include "options/options.h"

#include "core/errors.h"
#include "io/config.h"

namespace cascade {
namespace {

void BindNormals(const ConfigSection& n, NormalEstimationOptions* o) {
  n.Get("radius", &o->radius);
  n.Get("max_depth_difference", &o->max_depth_difference);
  n.Get("min_valid", &o->min_valid);
}

void BindGradients(const ConfigSection& g, GradientOptions* o) {
  g.Get("magnitude_threshold", &o->magnitude_threshold);
  g.Get("blur_size", &o->blur_size);
}

// `training` (templates/templates.h TrainingOptions).
void BindTraining(const Config& config, TrainingOptions* o) {
  const ConfigSection s = config.Section("training");
  s.Get("template_size", &o->template_size);
  s.Get("grid_size", &o->grid_size);
  s.Get("entry_grid_scale", &o->entry_grid_scale);
  s.Get("num_normal_features", &o->num_normal_features);
  s.Get("num_gradient_features", &o->num_gradient_features);
  s.Get("min_feature_spacing", &o->min_feature_spacing);
  s.Get("spacing_shrink", &o->spacing_shrink);
  s.Get("normal_min_edge_distance", &o->normal_min_edge_distance);
  s.Get("contour_band", &o->contour_band);
  s.Get("strong_gradient", &o->strong_gradient);
  s.Get("depth_edge_fraction", &o->depth_edge_fraction);
  s.Get("batch_size", &o->batch_size);
  const ConfigSection v = s.Section("viewpoints");
  std::string sampler;
  v.Get("sampler", &sampler);
  std::string preset;
  v.Get("views", &preset);
  if (!preset.empty()) {
    const bool use_symmetries = o->viewpoints.use_symmetries;
    o->viewpoints = ParseViewPreset(preset, config.name() + ": " + v.Path("views"));
    o->viewpoints.use_symmetries = use_symmetries;
  }
  if (!sampler.empty())
    o->viewpoints.sampler = ParseViewSampler(sampler, config.name() + ": " + v.Path("sampler"));
  v.GetDegrees("view_step_deg", &o->viewpoints.view_step);
  v.Get("use_symmetries", &o->viewpoints.use_symmetries);
  v.GetDegrees("azimuth_step_deg", &o->viewpoints.azimuth_step);
  v.GetDegrees("elevation_min_deg", &o->viewpoints.elevation_min);
  v.GetDegrees("elevation_max_deg", &o->viewpoints.elevation_max);
  v.GetDegrees("elevation_step_deg", &o->viewpoints.elevation_step);
  v.GetDegrees("inplane_min_deg", &o->viewpoints.inplane_min);
  v.GetDegrees("inplane_max_deg", &o->viewpoints.inplane_max);
  v.GetDegrees("inplane_step_deg", &o->viewpoints.inplane_step);
  v.Get("icosphere_subdivisions", &o->viewpoints.icosphere_subdivisions);
  BindNormals(s.Section("normals"), &o->normals);
  BindGradients(s.Section("gradients"), &o->gradients);
}

// `hashing`: the trained keys (hashing/tables.h HashingOptions); the detection-time keys of the
// same section are bound by BindDetector.
void BindHashing(const Config& config, HashingOptions* o) {
  const ConfigSection hs = config.Section("hashing");
  hs.Get("num_candidates", &o->num_candidates);
  hs.Get("num_tables", &o->num_tables);
  hs.Get("depth_bins", &o->depth_bins);
  hs.Get("selection_templates", &o->selection_templates);
  hs.Get("saturation_bits", &o->saturation_bits);
  hs.Get("seed", &o->seed);
  hs.Get("entry_depth_margin", &o->entry_depth_margin);
  hs.GetDegrees("entry_normal_margin_deg", &o->entry_normal_margin);
  hs.Get("min_tables_per_template", &o->min_tables_per_template);
  hs.Get("max_coverage_tables", &o->max_coverage_tables);
  hs.Get("scaled_entry_bin_fraction", &o->scaled_entry_bin_fraction);
}

// `pyramid` (pyramid/pyramid.h PyramidOptions, stored in each pyramid file).
void BindPyramid(const Config& config, PyramidOptions* o) {
  const ConfigSection p = config.Section("pyramid");
  p.Get("max_levels", &o->max_levels);
  p.Get("batch_size", &o->batch_size);
  const ConfigSection g = p.Section("grid");
  g.GetDegrees("latitude_min_deg", &o->grid.latitude_min);
  g.GetDegrees("latitude_max_deg", &o->grid.latitude_max);
  g.GetDegrees("latitude_step_deg", &o->grid.latitude_step);
  g.GetDegrees("longitude_step_deg", &o->grid.longitude_step);
  g.Get("radius_min", &o->grid.radius_min);
  g.Get("radius_max", &o->grid.radius_max);
  g.Get("radius_step", &o->grid.radius_step);
  g.GetDegrees("inplane_min_deg", &o->grid.inplane_min);
  g.GetDegrees("inplane_max_deg", &o->grid.inplane_max);
  g.GetDegrees("inplane_step_deg", &o->grid.inplane_step);
  const ConfigSection f = p.Section("features");
  f.Get("num_gradient_features", &o->features.num_gradient_features);
  f.Get("use_normals", &o->features.use_normals);
  f.Get("num_normal_features", &o->features.num_normal_features);
  f.Get("normal_min_contour_distance", &o->features.normal_min_contour_distance);
  f.Get("min_feature_spacing", &o->features.min_feature_spacing);
  f.Get("spacing_shrink", &o->features.spacing_shrink);
  std::string edges = o->features.edges == EdgeMode::kCanny ? "canny" : "thick";
  f.Get("edges", &edges);
  CASCADE_INPUT_CHECK(edges == "canny" || edges == "thick",
                      config.name() << ": key '" << f.Path("edges")
                                    << "': expected canny or thick, got '" << edges << "'");
  o->features.edges = edges == "canny" ? EdgeMode::kCanny : EdgeMode::kThick;
  f.Get("canny_low", &o->features.canny_low);
  f.Get("canny_high", &o->features.canny_high);
  BindGradients(f.Section("gradients"), &o->features.gradients);
  BindNormals(f.Section("normals"), &o->features.normals);
  const ConfigSection s = p.Section("search");
  s.Get("num_levels", &o->search.num_levels);
  s.Get("spread", &o->search.spread);
  s.Get("thresholds", &o->search.thresholds);
  s.Get("num_tracked", &o->search.num_tracked);
  s.Get("window_step", &o->search.window_step);
  s.Get("track_radius", &o->search.track_radius);
  s.Get("max_results", &o->search.max_results);
}

// `scales`, `prefilter`, the detection-time keys of `hashing`, `verify`, `nms`, `detect`, `pso`
// (pipeline/pipeline.h DetectorOptions).
void BindDetector(const Config& config, DetectorOptions* o) {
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
  scales.Get("border_overhang", &o->scales.border_overhang);
  config.Section("prefilter").Get("min_edge_fraction", &o->prefilter.min_edge_fraction);
  config.Section("prefilter").Get("reference_depth", &o->prefilter.reference_depth);
  const ConfigSection hashing = config.Section("hashing");
  hashing.Get("min_votes", &o->vote.min_votes);
  hashing.Get("max_candidates", &o->vote.max_candidates);
  hashing.Get("min_vote_ratio", &o->vote.min_vote_ratio);
  hashing.GetDegrees("normal_probe_margin_deg", &o->vote.normal_probe_margin);
  hashing.Get("depth_probe_margin", &o->vote.depth_probe_margin);
  hashing.Get("max_bin_fraction", &o->vote.max_bin_fraction);
  hashing.Get("min_capped_bin", &o->vote.min_capped_bin);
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
  verify.Get("dim_value", &o->verify.dim_value);
  verify.Get("silhouette_fraction", &o->verify.silhouette_fraction);
  verify.Get("silhouette_edge", &o->verify.silhouette_edge);
  verify.Get("sequential_z", &o->verify.sequential_z);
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
  nms.Get("weak_across_objects", &o->nms.weak_across_objects);
  const ConfigSection detect = config.Section("detect");
  detect.Get("min_score", &o->min_score);
  detect.Get("max_detections", &o->max_detections);
  detect.Get("objects", &o->objects);
  detect.Get("pyramid_levels", &o->pyramid_levels);
  detect.Get("pyramid_max_results", &o->pyramid_max_results);
  detect.Get("normals_along_rays", &o->normals_along_rays);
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
  const ConfigSection hypotheses = config.Section("hypotheses");
  hypotheses.Get("per_place", &o->hypotheses.per_place);
  hypotheses.GetDegrees("min_rotation_deg", &o->hypotheses.min_rotation);
  hypotheses.Get("stop_score", &o->hypotheses.stop_score);
  hypotheses.Get("min_initial_score", &o->hypotheses.min_initial_score);
  hypotheses.Get("inherited_min_initial_score", &o->hypotheses.inherited_min_initial_score);
  hypotheses.Get("fallbacks", &o->hypotheses.fallbacks);
  hypotheses.Get("fallback_min_initial_score", &o->hypotheses.fallback_min_initial_score);
  hypotheses.Get("min_coarse_score", &o->hypotheses.min_coarse_score);
  hypotheses.Get("by_verify_score", &o->hypotheses.by_verify_score);
  hypotheses.Get("best_m_first", &o->hypotheses.best_m_first);
  const ConfigSection final_verify = config.Section("final");
  FinalVerifyOptions& f = o->final_verify;
  final_verify.Get("enabled", &f.enabled);
  final_verify.Get("depth_k", &f.depth_k);
  final_verify.Get("min_depth_tolerance", &f.min_depth_tolerance);
  final_verify.Get("edge_distance", &f.edge_distance);
  final_verify.GetDegrees("normal_angle_deg", &f.normal_angle);
  final_verify.Get("min_visible_fraction", &f.min_visible_fraction);
  final_verify.Get("min_silhouette", &f.min_silhouette);
  final_verify.Get("max_violations", &f.max_violations);
  final_verify.Get("surround_ring_from", &f.surround_ring_from);
  final_verify.Get("surround_ring_to", &f.surround_ring_to);
  final_verify.Get("surround_plane_tolerance", &f.surround_plane_tolerance);
  final_verify.Get("surround_min_share", &f.surround_min_share);
  final_verify.Get("penetration_depth_k", &f.penetration_depth_k);
  final_verify.Get("min_penetration_depth", &f.min_penetration_depth);
  final_verify.Get("max_penetration", &f.max_penetration);
  final_verify.Get("min_score", &f.min_score);
  final_verify.Get("stride", &f.stride);
  final_verify.Get("iou_threshold", &f.iou_threshold);
  final_verify.Get("max_explained", &f.max_explained);
  const ConfigSection pso = config.Section("pso");
  pso.Get("particles", &o->pso.swarm.particles);
  pso.Get("generations", &o->pso.swarm.generations);
  pso.Get("inertia", &o->pso.swarm.inertia);
  pso.Get("cognitive", &o->pso.swarm.cognitive);
  pso.Get("social", &o->pso.swarm.social);
  pso.Get("velocity_clamp", &o->pso.swarm.velocity_clamp);
  pso.Get("translation_range", &o->pso.translation_range);
  pso.GetDegrees("rotation_range_deg", &o->pso.rotation_range);
  pso.Get("depth_threshold", &o->pso.depth_threshold);
  pso.Get("box_inflation", &o->pso.box_inflation);
  pso.Get("obb_margin", &o->pso.obb_margin);
  pso.Get("median_kernel", &o->pso.median_kernel);
  pso.Get("edge_threshold", &o->pso.edge_threshold);
  pso.Get("strides", &o->pso.strides);
  pso.Get("grid_samples", &o->pso.grid_samples);
  pso.Get("stall_generations", &o->pso.swarm.stall_generations);
  pso.Get("stall_tolerance", &o->pso.swarm.stall_tolerance);
  pso.Get("convergence_radius", &o->pso.swarm.convergence_radius);
  const ConfigSection polish = config.Section("pso").Section("polish");
  polish.Get("rounds", &o->pso.polish.rounds);
  polish.Get("solver_iterations", &o->pso.polish.solver_iterations);
  polish.Get("loss_scale", &o->pso.polish.loss_scale);
  polish.Get("max_distance", &o->pso.polish.max_distance);
  polish.Get("max_translation", &o->pso.polish.max_translation);
  polish.GetDegrees("max_rotation_deg", &o->pso.polish.max_rotation);
}

// `synth` and `noise` (synth/synth.h SynthOptions, NoiseOptions).
void BindSynth(const Config& config, SynthOptions* o) {
  const ConfigSection s = config.Section("synth");
  s.Get("num_scenes", &o->num_scenes);
  s.Get("frames_per_scene", &o->frames_per_scene);
  unsigned seed = static_cast<unsigned>(o->seed);
  s.Get("seed", &seed);
  o->seed = seed;
  std::string models = o->models_dir.string();
  s.Get("models_dir", &models);
  o->models_dir = models;
  s.Get("object_ids", &o->object_ids);
  s.Get("targets_per_scene", &o->targets_per_scene);
  s.Get("instances_per_target", &o->instances_per_target);
  s.Get("upright", &o->upright);
  s.Get("distractor_parts", &o->distractor_parts);
  s.Get("distractor_boxes", &o->distractor_boxes);
  s.Get("distractor_cylinders", &o->distractor_cylinders);
  s.Get("clutter_size_min_mm", &o->clutter_size_min_mm);
  s.Get("clutter_size_max_mm", &o->clutter_size_max_mm);
  s.Get("walls", &o->walls);
  s.Get("wall_height_min_mm", &o->wall_height_min_mm);
  s.Get("wall_height_max_mm", &o->wall_height_max_mm);
  s.Get("wall_gap_max_mm", &o->wall_gap_max_mm);
  s.Get("wall_thickness_mm", &o->wall_thickness_mm);
  s.Get("large_boxes", &o->large_boxes);
  s.Get("large_box_min_mm", &o->large_box_min_mm);
  s.Get("large_box_max_mm", &o->large_box_max_mm);
  s.Get("object_gap_mm", &o->object_gap_mm);
  s.Get("max_occlusion", &o->max_occlusion);
  s.Get("max_camera_tries", &o->max_camera_tries);
  s.Get("camera_distance_min_mm", &o->camera_distance_min_mm);
  s.Get("camera_distance_max_mm", &o->camera_distance_max_mm);
  s.Get("camera_elevation_min_deg", &o->camera_elevation_min_deg);
  s.Get("camera_elevation_max_deg", &o->camera_elevation_max_deg);
  s.Get("camera_roll_max_deg", &o->camera_roll_max_deg);
  s.Get("principal_point_jitter_px", &o->principal_point_jitter_px);
  s.Get("look_at_jitter_mm", &o->look_at_jitter_mm);
  s.Get("light_cone_deg", &o->light_cone_deg);
  s.Get("light_min", &o->light_min);
  s.Get("light_max", &o->light_max);
  s.Get("ambient_min", &o->ambient_min);
  s.Get("ambient_max", &o->ambient_max);
  s.Get("texture_contrast", &o->texture_contrast);
  s.Get("plane_texture_cell_mm", &o->plane_texture_cell_mm);
  s.Get("background_texture_cell_px", &o->background_texture_cell_px);
  const ConfigSection n = config.Section("noise");
  NoiseOptions& z = o->noise;
  n.Get("enabled", &z.enabled);
  n.Get("axial_a_mm", &z.axial_a_mm);
  n.Get("axial_b_mm", &z.axial_b_mm);
  n.Get("axial_z0_m", &z.axial_z0_m);
  n.Get("axial_grazing_mm", &z.axial_grazing_mm);
  n.Get("lateral_sigma_px", &z.lateral_sigma_px);
  n.Get("discontinuity_min_mm", &z.discontinuity_min_mm);
  n.Get("discontinuity_relative", &z.discontinuity_relative);
  n.Get("edge_band_px", &z.edge_band_px);
  n.Get("edge_dropout", &z.edge_dropout);
  n.Get("projector_shadow", &z.projector_shadow);
  n.Get("projector_baseline_mm", &z.projector_baseline_mm);
  n.Get("quantize_disparity", &z.quantize_disparity);
  n.Get("disparity_subpixel", &z.disparity_subpixel);
  n.Get("max_incidence_deg", &z.max_incidence_deg);
  n.Get("random_dropout", &z.random_dropout);
  n.Get("dark_value", &z.dark_value);
  n.Get("dark_dropout", &z.dark_dropout);
  n.Get("min_depth_mm", &z.min_depth_mm);
  n.Get("max_depth_mm", &z.max_depth_mm);
  n.Get("rgb_noise_sigma", &z.rgb_noise_sigma);
  n.Get("rgb_blur_sigma_px", &z.rgb_blur_sigma_px);
}

// `eval` (eval/eval.h EvalOptions).
void BindEval(const Config& config, EvalOptions* o) {
  const ConfigSection s = config.Section("eval");
  s.Get("km", &o->km);
  s.Get("km_highlight", &o->km_highlight);
  s.Get("max_model_points", &o->max_model_points);
  s.Get("vsd_taus", &o->vsd_taus);
  s.Get("vsd_delta", &o->vsd_delta);
  s.Get("vsd_thresholds", &o->vsd_thresholds);
  s.Get("compute_vsd", &o->compute_vsd);
  s.Get("mssd_thresholds", &o->mssd_thresholds);
  s.Get("mspd_thresholds", &o->mspd_thresholds);
  s.Get("false_positive_km", &o->false_positive_km);
}

// `edgelets` (edgelets/edgelets.h; Appendix B's parameters, px at 320x240).
void BindEdgeletDetect(const ConfigSection& d, EdgeletDetectOptions* o) {
  d.Get("cluster_cell_px", &o->cluster_cell);
  d.Get("cluster_scale", &o->cluster_scale);
  d.GetDegrees("cluster_angle_deg", &o->cluster_angle);
  d.Get("max_screened", &o->max_screened);
  d.Get("max_verified", &o->max_verified);
  d.Get("min_votes", &o->min_votes);
  d.Get("tolerance_px", &o->tolerance);
  d.Get("refine_rounds", &o->refine_rounds);
  d.Get("clutter_weight", &o->clutter_weight);
  d.Get("colour_weight", &o->colour_weight);
  d.GetDegrees("colour_hue_tolerance_deg", &o->colour_hue_tolerance);
  d.Get("min_score", &o->min_score);
  d.Get("nms_iou", &o->nms_iou);
  d.Get("nms_iou_objects", &o->nms_iou_objects);
  d.Get("min_scale", &o->min_scale);
  d.Get("max_scale", &o->max_scale);
  d.Get("max_detections", &o->max_detections);
}

void BindEdgelets(const Config& config, EdgeletTrainOptions* t, EdgeletDetectOptions* rgb,
                  EdgeletDetectOptions* candidates) {
  const ConfigSection e = config.Section("edgelets");
  e.GetDegrees("view_step_deg", &t->views.view_step);
  e.Get("object_sizes_px", &t->object_sizes);
  e.GetDegrees("crease_angle_deg", &t->view_edges.crease_angle);
  e.Get("depth_jump_mm", &t->view_edges.depth_jump);
  e.Get("verify_points", &t->verify_points);
  e.Get("interior_points", &t->interior_points);
  e.Get("interior_margin_px", &t->interior_margin);
  e.Get("max_bucket", &t->max_bucket);
  const ConfigSection x = e.Section("edges");
  x.Get("blur_sigma", &t->edgelets.canny.blur_sigma);
  x.Get("canny_low", &t->edgelets.canny.canny_low);
  x.Get("canny_high", &t->edgelets.canny.canny_high);
  x.Get("structured_model", &t->edgelets.structured_model);
  x.Get("structured_threshold", &t->edgelets.structured_threshold);
  x.Get("length_px", &t->edgelets.length);
  x.Get("min_support", &t->edgelets.min_support);
  x.Get("max_rms_px", &t->edgelets.max_rms);
  x.Get("max_edgelets", &t->edgelets.max_edgelets);
  const ConfigSection tr = e.Section("tracing");
  std::vector<double> path_deg;
  for (double a : t->tracing.path) path_deg.push_back(a * 180 / M_PI);
  tr.Get("path_deg", &path_deg);
  t->tracing.path.clear();
  for (double a : path_deg) t->tracing.path.push_back(a * M_PI / 180);
  tr.Get("stripe_width_px", &t->tracing.stripe_width);
  tr.Get("min_distance_px", &t->tracing.min_distance);
  tr.Get("max_distance_px", &t->tracing.max_distance);
  tr.GetDegrees("alpha_step_deg", &t->tracing.alpha_step);
  tr.Get("r_step_px", &t->tracing.r_step);
  tr.Get("bounce", &t->tracing.bounce);
  tr.Get("detect_bounce", &t->tracing.detect_bounce);
  tr.Get("traces", &t->tracing.traces);
  tr.Get("hough", &t->tracing.hough);
  const ConfigSection ds = e.Section("descriptor");
  ds.Get("phi_bins", &t->descriptor.phi_bins);
  ds.Get("delta_log_step", &t->descriptor.delta_log_step);
  ds.Get("delta_log_max", &t->descriptor.delta_log_max);
  BindEdgeletDetect(e.Section("detect"), rgb);
  // The candidates keep their own threshold and count (the depth tests follow).
  const double min_score = candidates->min_score;
  const int max_detections = candidates->max_detections;
  BindEdgeletDetect(e.Section("detect"), candidates);
  candidates->min_score = min_score;
  candidates->max_detections = max_detections;
  const ConfigSection c = e.Section("candidates");
  c.Get("min_score", &candidates->min_score);
  c.Get("max_detections", &candidates->max_detections);
}

// `inspect` (chamfer/chamfer.h InspectOptions; von Bank, Wöhler et al.).
void BindInspect(const Config& config, InspectOptions* o) {
  const ConfigSection s = config.Section("inspect");
  s.GetDegrees("tolerance_deg", &o->tolerance);
  s.Get("tolerance_mm", &o->tolerance_mm);
  const ConfigSection t = s.Section("templates");
  t.GetDegrees("crease_angle_deg", &o->templates.crease_angle);
  t.Get("depth_jump_mm", &o->templates.depth_jump);
  t.Get("texture_edges", &o->templates.texture_edges);
  t.Get("texture_canny_low", &o->templates.texture_canny_low);
  t.Get("texture_canny_high", &o->templates.texture_canny_high);
  t.Get("max_points", &o->templates.max_points);
  t.Get("min_points", &o->templates.min_points);
  const ConfigSection r = s.Section("tree");
  r.Get("branching", &o->tree.branching);
  r.Get("max_top_nodes", &o->tree.max_top_nodes);
  r.Get("annealing_moves_per_node", &o->tree.annealing_moves_per_node);
  r.Get("initial_temperature", &o->tree.initial_temperature);
  r.Get("cooling", &o->tree.cooling);
  r.Get("seed", &o->tree.seed);
  const ConfigSection m = s.Section("match");
  m.Get("truncation_px", &o->match.truncation);
  m.Get("search_radius_mm", &o->match.search_radius_mm);
  m.Get("distance_tolerance", &o->match.distance_tolerance);
  m.Get("top_step_px", &o->match.top_step_px);
  m.Get("num_best", &o->match.num_best);
  m.Get("weight_power", &o->match.weight_power);
  m.Get("max_distance_px", &o->match.max_distance);
  m.Get("prune_factor", &o->match.prune_factor);
  const ConfigSection e = m.Section("edges");
  e.Get("blur_sigma", &o->match.edges.blur_sigma);
  e.Get("canny_low", &o->match.edges.canny_low);
  e.Get("canny_high", &o->match.edges.canny_high);
}

}  // namespace

void CascadeOptions::Check() const {
  training.Check();
  hashing.Check();
  pyramid.Check();
  detector.Check();
  edgelets.Check();
  edgelet_detect.Check();
  inspect.Check();
  synth.Check();
  eval.Check();
}

void ApplyConfig(const Config& config, CascadeOptions* options) {
  BindTraining(config, &options->training);
  BindHashing(config, &options->hashing);
  BindPyramid(config, &options->pyramid);
  BindDetector(config, &options->detector);
  BindEdgelets(config, &options->edgelets, &options->edgelet_detect, &options->detector.edgelets);
  BindInspect(config, &options->inspect);
  BindSynth(config, &options->synth);
  BindEval(config, &options->eval);
}

void LoadOptions(const std::filesystem::path& path, CascadeOptions* options) {
  const Config config = Config::Load(path);
  ApplyConfig(config, options);
  config.CheckAllKeysUsed();
}

}  // namespace cascade

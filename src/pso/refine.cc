// Options, per-frame preparation and the refinement driver.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/progress.h"
#include "pso/pso.h"

namespace cascade {

void PolishOptions::Check() const {
  CASCADE_INPUT_CHECK(rounds >= 1, "pso.polish.rounds must be >= 1 (got " << rounds << ")");
  CASCADE_INPUT_CHECK(solver_iterations >= 1, "pso.polish.solver_iterations must be >= 1 (got "
                                                  << solver_iterations << ")");
  CASCADE_INPUT_CHECK(stride >= 1, "pso.polish.stride must be >= 1 (got " << stride << ")");
  CASCADE_INPUT_CHECK(std::isfinite(loss_scale) && loss_scale > 0,
                      "pso.polish.loss_scale must be > 0 mm (got " << loss_scale << ")");
  CASCADE_INPUT_CHECK(std::isfinite(max_distance) && max_distance > 0,
                      "pso.polish.max_distance must be > 0 mm (got " << max_distance << ")");
  CASCADE_INPUT_CHECK(min_correspondences >= 6, "pso.polish.min_correspondences must be >= 6 (got "
                                                    << min_correspondences << ")");
  CASCADE_INPUT_CHECK(std::isfinite(max_translation) && max_translation >= 0,
                      "pso.polish.max_translation must be >= 0 mm (got " << max_translation << ")");
  CASCADE_INPUT_CHECK(
      std::isfinite(max_rotation) && max_rotation >= 0,
      "pso.polish.max_rotation_deg must be >= 0 (got " << max_rotation * 180 / M_PI << ")");
}

SwarmOptions PsoOptions::Swarm() const {
  SwarmOptions s = swarm;
  s.stages = static_cast<int>(grid_samples.empty() ? strides.size() : grid_samples.size());
  return s;
}

void PsoOptions::Check() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  swarm.Check("pso");
  CASCADE_INPUT_CHECK(std::isfinite(translation_range) && translation_range >= 0,
                      "pso.translation_range must be >= 0 mm (got " << translation_range << ")");
  CASCADE_INPUT_CHECK(
      std::isfinite(rotation_range) && rotation_range >= 0 && rotation_range <= M_PI,
      "pso.rotation_range must be in [0, pi] rad (got " << rotation_range << ")");
  CASCADE_INPUT_CHECK(positive(depth_threshold),
                      "pso.depth_threshold must be > 0 mm (got " << depth_threshold << ")");
  CASCADE_INPUT_CHECK(std::isfinite(box_inflation) && box_inflation >= 0,
                      "pso.box_inflation must be >= 0 (got " << box_inflation << ")");
  CASCADE_INPUT_CHECK(std::isfinite(obb_margin) && obb_margin >= 0,
                      "pso.obb_margin must be >= 0 mm (got " << obb_margin << ")");
  CASCADE_INPUT_CHECK(
      positive(render_edge_threshold),
      "pso.render_edge_threshold must be > 0 mm (got " << render_edge_threshold << ")");
  CASCADE_INPUT_CHECK(median_kernel == 1 || median_kernel == 3 || median_kernel == 5,
                      "pso.median_kernel must be 1, 3 or 5 (got " << median_kernel << ")");
  CASCADE_INPUT_CHECK(positive(edge_threshold),
                      "pso.edge_threshold must be > 0 mm (got " << edge_threshold << ")");
  normals.Check();
  CASCADE_INPUT_CHECK(!strides.empty(), "pso.strides must list at least one stride");
  for (int s : strides)
    CASCADE_INPUT_CHECK(s >= 1 && s <= 16,
                        "pso.strides entries must be in [1, 16] (got " << s << ")");
  for (int s : grid_samples)
    CASCADE_INPUT_CHECK(s >= 2, "pso.grid_samples entries must be >= 2 (got " << s << ")");
  CASCADE_INPUT_CHECK(
      min_inside_fraction >= 0 && min_inside_fraction <= 1,
      "pso.min_inside_fraction must be in [0, 1] (got " << min_inside_fraction << ")");
  CASCADE_INPUT_CHECK(min_valid_pixels >= 0,
                      "pso.min_valid_pixels must be >= 0 (got " << min_valid_pixels << ")");
  CASCADE_INPUT_CHECK(
      min_valid_fraction >= 0 && min_valid_fraction <= 1,
      "pso.min_valid_fraction must be in [0, 1] (got " << min_valid_fraction << ")");
  polish.Check();
}

PsoOptions PsoOptions::Fast() {
  PsoOptions o;
  o.swarm.particles = 16;
  o.swarm.generations = 24;
  o.grid_samples = {10, 20};
  o.swarm.stall_generations = 5;
  o.swarm.stall_tolerance = 2e-3;
  return o;
}

std::string ToString(RefineTermination termination) {
  switch (termination) {
    case RefineTermination::kConverged:
      return "converged";
    case RefineTermination::kMaxGenerations:
      return "max_generations";
    case RefineTermination::kInsufficientData:
      return "insufficient_data";
    case RefineTermination::kAbandoned:
      return "abandoned";
  }
  return "unknown";
}

RefineScene PrepareRefineScene(const RgbdFrame& frame, const PsoOptions& options) {
  options.Check();
  CASCADE_INPUT_CHECK(frame.HasDepth(), frame.name << ": pose refinement needs a depth image");
  frame.camera.Check(frame.name + ": camera");
  CASCADE_INPUT_CHECK(frame.depth.type() == CV_32F && frame.depth.cols == frame.camera.width &&
                          frame.depth.rows == frame.camera.height,
                      frame.name << ": depth must be CV_32F of the camera's size "
                                 << frame.camera.width << "x" << frame.camera.height);
  RefineScene scene;
  scene.camera = frame.camera;
  if (options.median_kernel > 1) {
    cv::medianBlur(frame.depth, scene.depth, options.median_kernel);
  } else {
    scene.depth = frame.depth.clone();
  }
  scene.normals = EstimateNormals(scene.depth, scene.camera, options.normals);
  scene.edges = DepthEdges(scene.depth, options.edge_threshold);
  cv::Mat not_edge = scene.edges == 0;
  cv::distanceTransform(not_edge, scene.distance, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  return scene;
}

RefineResult RefinePose(const RefineScene& scene, const Renderer& renderer, int model_index,
                        const ObjectModel& model, const Rigid3d& initial_cam_from_model,
                        const PsoOptions& options, bool polish,
                        const RefineStageCheck& stage_check) {
  options.Check();
  const Timer timer;
  RefineResult result;
  result.cam_from_model = initial_cam_from_model;
  result.pso_cam_from_model = initial_cam_from_model;
  result.termination = RefineTermination::kInsufficientData;

  const PoseObjective objective(scene, renderer, model_index, model, initial_cam_from_model,
                                options);
  result.box = objective.box();
  const std::vector<int> strides = objective.StageStrides();
  const int finest = strides.back();
  auto finish = [&]() {
    result.time_ms = timer.ElapsedMs();
    return result;
  };
  if (objective.box().empty() || objective.inside_fraction() < options.min_inside_fraction)
    return finish();
  const PoseObjective::Terms initial = objective.Evaluate(initial_cam_from_model, finest);
  result.initial_objective = result.final_objective = initial.value();
  result.evaluations = 1;
  const double known_full = static_cast<double>(initial.known) * finest * finest;
  if (initial.rendered == 0 || known_full < options.min_valid_pixels ||
      initial.known < options.min_valid_fraction * initial.rendered || initial.close_pairs == 0)
    return finish();

  const Vector6d half_width = (Vector6d() << Eigen::Vector3d::Constant(options.translation_range),
                               Eigen::Vector3d::Constant(options.rotation_range))
                                  .finished();
  const SwarmObjective f = [&](int stage, const std::vector<Vector6d>& points,
                               std::vector<double>& values) {
    const int stride = strides[stage];
    const int n = static_cast<int>(points.size());
#pragma omp parallel for schedule(dynamic, 1)
    for (int i = 0; i < n; ++i) values[i] = objective.Value(points[i], stride);
  };
  SwarmStageCheck swarm_check;
  if (stage_check)
    swarm_check = [&](int, const Vector6d& best) {
      return stage_check(ApplyPoseOffset(initial_cam_from_model, objective.centroid_cam(), best));
    };
  const SwarmResult swarm = MinimizeSwarm(f, half_width, options.Swarm(), swarm_check);
  result.generations = swarm.generations;
  result.evaluations += swarm.evaluations;
  if (swarm.abandoned) {
    // The stage's best, on its coarser grid: not comparable with the initial objective.
    result.termination = RefineTermination::kAbandoned;
    result.pso_cam_from_model = result.cam_from_model =
        ApplyPoseOffset(initial_cam_from_model, objective.centroid_cam(), swarm.best);
    return finish();
  }
  result.termination =
      swarm.converged ? RefineTermination::kConverged : RefineTermination::kMaxGenerations;
  if (swarm.best_value < result.initial_objective) {
    result.final_objective = swarm.best_value;
    result.pso_cam_from_model =
        ApplyPoseOffset(initial_cam_from_model, objective.centroid_cam(), swarm.best);
  }
  result.cam_from_model = result.pso_cam_from_model;

  if (polish) {
    int correspondences = 0;
    const Rigid3d polished =
        PolishPose(scene, renderer, model_index, model, result.pso_cam_from_model, objective.box(),
                   options.polish, &correspondences);
    result.polish_correspondences = correspondences;
    result.polished = correspondences > 0;
    result.cam_from_model = polished;
  }
  return finish();
}

}  // namespace cascade

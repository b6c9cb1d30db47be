// Fine 3D pose refinement (paper Appendix A, §IV): particle swarm optimisation of a pose
// around an initial estimate, each particle scored on an Embree depth rendering compared with
// the scene's depth, normals and depth edges (o = -d * e * u, Eqs. (2)-(4)), optionally followed
// by a Ceres point-to-plane polish.
//
// Three layers, usable on their own:
//   MinimizeSwarm     generic PSO of a function of a 6-vector inside a box (unit-testable);
//   PoseObjective     the objective of Eqs. (1)-(4) for one detection (scene data cached once);
//   RefinePose        the whole refinement of one detection (PSO, then optional polish).
// Per-frame data (median-filtered depth D, normals N, edges E, distance transform T) is built
// once by PrepareRefineScene and shared by all detections of the frame.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/frame.h"
#include "core/image_ops.h"
#include "core/object_model.h"
#include "core/rigid3.h"
#include "render/render.h"

namespace cascade {

using Vector6d = Eigen::Matrix<double, 6, 1>;

// ---------------------------------------------------------------------------------------
// Generic particle swarm optimisation.

struct SwarmOptions {
  int particles = 100;
  int generations = 100;
  // Clerc & Kennedy (2002) constriction: chi = 0.7298 with c1 = c2 = 2.05, written as the
  // equivalent inertia form w = chi, c_cognitive = c_social = chi * 2.05 = 1.49618.
  double inertia = 0.7298;
  double cognitive = 1.49618;
  double social = 1.49618;
  // Largest |velocity| per dimension, as a fraction of the box half-width (> 0).
  double velocity_clamp = 0.5;
  // Objective stages (e.g. coarse-to-fine strides): stage k may run at most
  // generations / stages generations; personal bests are re-scored when a stage starts.
  int stages = 1;
  // A stage ends early when the global best improved by less than stall_tolerance (relative)
  // during the last stall_generations generations (0 = never); ending the last stage this way
  // is "converged".
  int stall_generations = 0;
  double stall_tolerance = 1e-3;
  // The swarm has converged when every particle lies within convergence_radius (fraction of
  // the half-width) of the global best in every dimension (0 = never checked).
  double convergence_radius = 0.0;
  uint64_t seed = 0;

  // Messages name the keys `key_prefix`.particles etc.
  void Check(const std::string& key_prefix = "swarm") const;
};

// Evaluates `points` (offsets from the box centre) at objective stage `stage`, writing one
// value per point into `values` (already sized). It may evaluate in parallel.
using SwarmObjective = std::function<void(int stage, const std::vector<Vector6d>& points,
                                          std::vector<double>& values)>;

struct SwarmResult {
  Vector6d best = Vector6d::Zero();  // offset from the centre
  double best_value = 0.0;           // at the last stage run
  double initial_value = 0.0;        // value at the centre, stage 0
  int generations = 0;               // generations run (initial evaluation not counted)
  int stages_run = 0;
  long long evaluations = 0;
  bool converged = false;  // false: stopped at the generation limit
  bool abandoned = false;  // the stage check stopped it before the last stage
};

// Called when a stage other than the last ends, with that stage's index and global best (offset
// from the centre): false abandons the search there (SwarmResult::abandoned).
using SwarmStageCheck = std::function<bool(int stage, const Vector6d& best)>;

// Minimises f over the box |x_k| <= half_width_k. Particle 0 starts at the centre, the others
// uniformly in the box; all random numbers come from `options.seed` in a fixed order, so the
// result is deterministic when f is.
SwarmResult MinimizeSwarm(const SwarmObjective& f, const Vector6d& half_width,
                          const SwarmOptions& options, const SwarmStageCheck& stage_check = {});

// ---------------------------------------------------------------------------------------
// Options of the pose refinement.

struct PolishOptions {
  int rounds = 3;                // re-association rounds (render, associate, solve)
  int solver_iterations = 5;     // Levenberg-Marquardt iterations per round
  int stride = 2;                // px, grid of the rendered model points used
  double loss_scale = 5.0;       // mm, Cauchy loss on the point-to-plane residual
  double max_distance = 20.0;    // mm, associations farther apart are dropped
  int min_correspondences = 30;  // fewer: the polish is skipped
  // The polish is rejected when it moves the pose farther than this from the PSO result
  // (0 = no limit: the final verification judges the polished pose).
  double max_translation = 20.0;  // mm
  double max_rotation = 0.2;      // rad

  void Check() const;
};

struct PsoOptions {
  // The swarm (paper: 100 particles x 100 generations); its stages come from `strides` or
  // `grid_samples`, and its seed makes the refinement deterministic.
  SwarmOptions swarm;

  // Search box around the initial pose (Eq. (1)): translation t_i per camera axis and the
  // Euler angles (theta, phi, omega) of R_i = R_x R_y R_z about the model centroid.
  double translation_range = 25.0;  // mm, half-size per axis
  double rotation_range = 0.26;     // rad (~15 deg), half-size per angle

  // Objective (Eqs. (2)-(4)).
  double depth_threshold = 20.0;  // d_T, mm: larger depth differences count as infinite
  // b: the initial projection's axis-aligned box grown by this fraction of its width / height
  // on each side; as the box shrinks with distance, the margin stays a fixed metric fraction
  // of the object (the paper inflates "proportionally to the distance").
  double box_inflation = 0.25;
  // Scene points farther than this outside the hypothesis' oriented box B_i are ignored (mm;
  // a margin absorbs sensor noise on faces aligned with the box).
  double obb_margin = 10.0;
  // A rendered pixel is an edgel when a 4-neighbour on the render grid is empty or differs in
  // depth by more than this (mm).
  double render_edge_threshold = 20.0;

  // Scene preparation (PrepareRefineScene).
  int median_kernel = 5;  // px, 3 or 5 (paper: 5)
  // E = DepthEdges(D, edge_threshold) (core/image_ops.h): Sobel magnitude of D read as the
  // step in mm between neighbouring pixels, thresholded; valid pixels next to unknown ones too.
  double edge_threshold = 10.0;     // mm
  NormalEstimationOptions normals;  // N = EstimateNormals(D) (core/image_ops.h)

  // Speed: the render grid strides, coarse to fine, one PSO stage each (generations split
  // evenly); stall-based early stop per stage and swarm-convergence stop (see SwarmOptions).
  std::vector<int> strides = {1};
  // When not empty, replaces `strides`: stage k renders with the stride that puts about
  // grid_samples[k] samples across the longer side of the initial pose's projection (so the
  // cost per render does not grow with the object's image size); at least 1 px.
  std::vector<int> grid_samples;

  // Insufficient data: the initial pose is returned untouched when less than
  // min_inside_fraction of its unclipped projected box lies inside the image, or when, at the
  // initial pose, fewer than min_valid_pixels rendered pixels (counted at full resolution)
  // have a known scene depth, or those are fewer than min_valid_fraction of the silhouette.
  double min_inside_fraction = 0.6;
  int min_valid_pixels = 150;
  double min_valid_fraction = 0.25;

  PolishOptions polish;

  // The fast configuration (measured in bench/bench_pso.cc, see docs/DECISIONS.md): 16
  // particles, at most 24 generations, two stages rendering about 10 then 20 samples across
  // the object, stall stop after 5 generations without a 0.2 % gain.
  static PsoOptions Fast();

  void Check() const;
  // The swarm options with one stage per stride (or grid_samples entry).
  SwarmOptions Swarm() const;
};

// ---------------------------------------------------------------------------------------
// Per-frame preparation.

struct RefineScene {
  Camera camera;
  cv::Mat depth;     // D: CV_32F, mm, median filtered, 0 = unknown
  cv::Mat normals;   // N: CV_32FC3, unit camera-frame normals facing the camera, 0 = unknown
  cv::Mat edges;     // E: CV_8U, 255 on depth edges
  cv::Mat distance;  // T: CV_32F, px from the nearest edge pixel of E
};

// Throws InputError when the frame has no depth or disagrees with its camera.
RefineScene PrepareRefineScene(const RgbdFrame& frame, const PsoOptions& options);

// ---------------------------------------------------------------------------------------
// Pose parametrisation (Eq. (1)).

// The candidate pose for offsets x = (t_x, t_y, t_z [mm], theta, phi, omega [rad]):
// x_cam = R_i (R_0 x_model + t_0 - c) + c + t_i, with c the model centroid in the camera
// frame at the initial pose and R_i = R_x(theta) R_y(phi) R_z(omega).
Rigid3d ApplyPoseOffset(const Rigid3d& initial_cam_from_model, const Eigen::Vector3d& centroid,
                        const Vector6d& x);

// ---------------------------------------------------------------------------------------
// The objective for one detection.

class PoseObjective {
 public:
  // Caches the scene-side data of the box b (inflated projection of the initial pose).
  // `model_index` is the model's index in `renderer`. The references must outlive this.
  PoseObjective(const RefineScene& scene, const Renderer& renderer, int model_index,
                const ObjectModel& model, const Rigid3d& initial_cam_from_model,
                const PsoOptions& options);
  ~PoseObjective();
  PoseObjective(const PoseObjective&) = delete;
  PoseObjective& operator=(const PoseObjective&) = delete;

  struct Terms {
    double d = 0.0, e = 0.0, u = 0.0;  // Eqs. (2), (4), (3)
    int pairs = 0;                     // n: pixel pairs compared (scene point in B_i)
    int close_pairs = 0;               // pairs with |delta| <= d_T
    int edgels = 0;                    // m
    int rendered = 0;                  // rendered (hit) pixels on the grid
    int known = 0;                     // rendered pixels with a known scene depth
    double value() const { return -d * e * u; }
  };

  // o(i) for a pose rendered on the grid of `stride` px inside b. Thread-safe.
  Terms Evaluate(const Rigid3d& cam_from_model, int stride) const;
  double Value(const Vector6d& offset, int stride) const;

  // b (clipped to the image) and the fraction of the unclipped b inside the image.
  const cv::Rect& box() const;
  double inside_fraction() const;
  // Longer side of the initial pose's projected box (before inflation, unclipped), px.
  double projected_size() const;
  // The render stride of each PSO stage (from strides or grid_samples).
  std::vector<int> StageStrides() const;
  const Eigen::Vector3d& centroid_cam() const;  // c of Eq. (1)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---------------------------------------------------------------------------------------
// Refinement of one detection.

enum class RefineTermination { kConverged, kMaxGenerations, kInsufficientData, kAbandoned };
// "converged", "max_generations", "insufficient_data", "abandoned".
std::string ToString(RefineTermination termination);

struct RefineResult {
  Rigid3d cam_from_model;          // refined (the initial pose when data was insufficient)
  Rigid3d pso_cam_from_model;      // after PSO, before the polish
  double initial_objective = 0.0;  // o at the initial pose (finest stride)
  double final_objective = 0.0;    // o at the PSO result (finest stride)
  int generations = 0;
  long long evaluations = 0;  // objective evaluations (renders)
  RefineTermination termination = RefineTermination::kMaxGenerations;
  double time_ms = 0.0;   // wall time of the whole refinement
  cv::Rect box;           // b
  bool polished = false;  // the Ceres polish ran and was kept
  int polish_correspondences = 0;
};

// Called with the pose at the end of each PSO stage but the last: false abandons the
// refinement there (RefineTermination::kAbandoned; the result holds that stage's pose, and the
// polish does not run).
using RefineStageCheck = std::function<bool(const Rigid3d& cam_from_model)>;

// Refines `initial_cam_from_model` of `model` (index `model_index` in `renderer`).
// With `polish`, the Ceres polish runs after the swarm.
RefineResult RefinePose(const RefineScene& scene, const Renderer& renderer, int model_index,
                        const ObjectModel& model, const Rigid3d& initial_cam_from_model,
                        const PsoOptions& options, bool polish = false,
                        const RefineStageCheck& stage_check = {});

// The Ceres point-to-plane polish alone: rendered visible model points at `cam_from_model`
// (inside `box`) aligned to the scene points of D at the same pixels, along the scene normals,
// with a Cauchy loss. Returns the pose (unchanged when skipped or rejected) and sets
// `*correspondences` (when given) to the number used in the last round (0 when skipped or
// rejected).
Rigid3d PolishPose(const RefineScene& scene, const Renderer& renderer, int model_index,
                   const ObjectModel& model, const Rigid3d& cam_from_model, const cv::Rect& box,
                   const PolishOptions& options, int* correspondences = nullptr);

}  // namespace cascade

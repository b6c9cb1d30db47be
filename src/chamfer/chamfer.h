// Inspection of an assembled part by hierarchical oriented chamfer matching: von Bank, Wöhler et
// al., "A Visual Quality Inspection System Based on a Hierarchical 3D Pose Estimation Algorithm"
// (§2, §3), with the template hierarchy of Gavrila & Philomin 1999 (the paper's [10]).
//
// A known part at a known reference pose and distance is measured from one grey or colour image:
// edge templates (silhouette and crease edges with their orientation) are rendered from the CAD
// mesh over ranges of the three pose angles around the reference (§2, Table 1), grouped bottom-up
// into a tree of prototypes with distance parameters, and matched coarse to fine against the
// oriented distance transform of the image's edges over 3 angles and 2 image coordinates (the
// distance is known, §2). The pose angles are interpolated between the n_b best solutions, and
// the deviation from the reference gives the verdict ok / fault / not found (§3).
//
// Pose angles (radians in code, degrees in the CLI and configs):
// - relative (the default): R = Rx(eps) * Ry(lambda) * Rz(rho) * R_ref, rotations about the
//   camera's axes through the part's origin: rho about the optical axis, eps about the camera's x
//   axis (the part's top tilts towards or away from the camera), lambda about its y axis.
// - absolute (Table 1's hierarchy 1): R = LookAtRotation(rho, eps, lambda): rho turns the part
//   about its model +z axis, eps is the camera's elevation above the model's xy plane, lambda the
//   roll about the optical axis.
// Deviations are always reported as relative angles (Δrho, Δeps, Δlambda) from the reference.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/object_model.h"
#include "core/progress.h"
#include "core/rigid3.h"
#include "render/render.h"

namespace cascade {

// One degree in radians.
inline constexpr double kChamferDegree = 0.017453292519943295;

// ---------------------------------------------------------------------------------------
// Pose angles

struct AngleRange {
  double from = 0.0;  // rad
  double to = 0.0;    // rad, >= from
  double step = 0.0;  // rad, > 0 (ignored when from == to)

  int Count() const;  // samples from, from + step, ... <= to (+ a rounding guard)
  double Value(int i) const { return from + i * step; }
};

struct PoseRanges {
  // The paper's rho (rotation), eps (elevation) and lambda (latitude), Table 1.
  AngleRange rho{-12.0 * kChamferDegree, 12.0 * kChamferDegree, 2.0 * kChamferDegree};
  AngleRange eps{-12.0 * kChamferDegree, 12.0 * kChamferDegree, 2.0 * kChamferDegree};
  AngleRange lambda{-12.0 * kChamferDegree, 12.0 * kChamferDegree, 2.0 * kChamferDegree};
  // false: offsets from the reference pose; true: absolute angles (see the header comment).
  bool absolute = false;

  int NumTemplates() const { return rho.Count() * eps.Count() * lambda.Count(); }
  void Check() const;
};

// "rho:-12:12:2,eps:-12:12:2,lambda:-12:12:2" (degrees: from:to:step per angle, any order, all
// three needed), with a leading "abs," for absolute angles. Throws InputError naming `where`.
PoseRanges ParsePoseRanges(const std::string& text, const std::string& where);
std::string FormatPoseRanges(const PoseRanges& ranges);

// The rotation of pose angles (rho, eps, lambda) under `ranges`' convention.
Eigen::Matrix3d PoseAnglesRotation(const Eigen::Vector3d& angles, bool absolute,
                                   const Eigen::Matrix3d& reference_rotation);
// The relative angles (rho, eps, lambda) of `rotation` from `reference_rotation`
// (rotation = Rx(eps) Ry(lambda) Rz(rho) reference_rotation).
Eigen::Vector3d RelativePoseAngles(const Eigen::Matrix3d& rotation,
                                   const Eigen::Matrix3d& reference_rotation);

// ---------------------------------------------------------------------------------------
// Edge templates (§2: "edge templates are computed for each view")

// Number of edge-orientation channels over [0, pi).
inline constexpr int kChamferOrientations = 8;

struct EdgePoint {
  int16_t x = 0;  // px, relative to the template's anchor
  int16_t y = 0;
  uint8_t orientation = 0;  // 0 .. kChamferOrientations - 1, gradient direction modulo pi
};

struct ChamferTemplateOptions {
  // A crease: neighbouring rendered normals differ by more than this (rad).
  double crease_angle = 30.0 * kChamferDegree;
  // A self-occlusion edge inside the silhouette: neighbouring depths differ by more (mm).
  double depth_jump = 10.0;
  // Texture edges: Canny edges of the mesh's vertex colours (albedo) inside the silhouette.
  bool texture_edges = false;
  double texture_canny_low = 30.0;
  double texture_canny_high = 70.0;
  // Edge points kept per template, spread evenly (a cell grid over the edge pixels).
  int max_points = 200;
  int min_points = 20;  // fewer: the view is refused (the part is not seen)

  void Check() const;
};

struct ChamferTemplate {
  Eigen::Vector3d angles = Eigen::Vector3d::Zero();  // (rho, eps, lambda) in the ranges' convention
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // cam_from_model at the reference spot
  std::vector<EdgePoint> points;
  cv::Rect extent;          // bounding box of the points, relative to the anchor
  double radius = 0.0;      // px, mean distance of the points from the anchor
  int grid[3] = {0, 0, 0};  // index of the angles in the ranges' grid
};

// The oriented edge points of one rendering (depth, normals and mask), anchored at `anchor`
// (image coordinates rounded to whole pixels).
std::vector<EdgePoint> ExtractTemplateEdges(const Rendering& rendering, const cv::Point& anchor,
                                            const ChamferTemplateOptions& options);

// Renders the templates of every pose angle in `ranges` at the reference translation
// (`reference.translation`) and returns them in grid order (lambda fastest). The anchor is the
// projection of the model origin at the reference.
std::vector<ChamferTemplate> RenderChamferTemplates(const Renderer& renderer, int model,
                                                    const Camera& camera, const Rigid3d& reference,
                                                    const PoseRanges& ranges,
                                                    const ChamferTemplateOptions& options,
                                                    ProgressBar* progress = nullptr);

// ---------------------------------------------------------------------------------------
// The template hierarchy (§2, after [10])

struct ChamferTreeOptions {
  // Children per node: each level has about 1 / branching as many nodes as the one below.
  int branching = 8;
  // The top level has at most this many nodes.
  int max_top_nodes = 64;
  // Simulated annealing of each level's partition (Gavrila's objective: the sum over clusters of
  // the largest prototype-to-member distance). Moves per node and the cooling schedule.
  int annealing_moves_per_node = 40;
  double initial_temperature = 0.5;  // px of the objective
  double cooling = 0.95;             // per sweep of the nodes
  unsigned seed = 1;

  void Check() const;
};

struct ChamferNode {
  int prototype = -1;         // template index
  std::vector<int> children;  // node indices at the level below (empty for leaves)
  std::vector<int> leaves;    // template indices under this node
  // The distance parameter: the largest oriented chamfer distance from the prototype's points to
  // a template under this node (px).
  double distance = 0.0;
  int level = 0;  // 0 = leaves (one per template)
};

struct ChamferTree {
  std::vector<ChamferTemplate> templates;
  std::vector<ChamferNode> nodes;  // leaves first (node i = template i), then level by level
  std::vector<int> top;            // the nodes of the top level
  int levels = 0;                  // including the leaf level
  cv::Point anchor;                // the reference anchor in the image (px)
  Eigen::Vector2d anchor_subpixel = Eigen::Vector2d::Zero();  // the exact projection
  Rigid3d reference;
  PoseRanges ranges;
  Camera camera;
  // The part's symmetries (model_from_model, the identity first): a measured pose is reported as
  // its symmetric equivalent nearest the reference.
  std::vector<Rigid3d> symmetries;
};

// Directed oriented chamfer distance from the points of `a` to the points of `b` (both
// anchored alike), truncated at `truncation` px.
double TemplateChamferDistance(const ChamferTemplate& a, const ChamferTemplate& b,
                               double truncation);

struct ChamferTreeSummary {
  int levels = 0;
  std::vector<int> nodes_per_level;  // leaves first
  double build_ms = 0.0;
  double mean_distance = 0.0;  // px, mean distance parameter of the internal nodes
};

ChamferTree BuildChamferTree(std::vector<ChamferTemplate> templates,
                             const ChamferTreeOptions& options, double truncation,
                             ChamferTreeSummary* summary = nullptr);

// ---------------------------------------------------------------------------------------
// Matching (§2)

struct SceneEdgeOptions {
  // Canny on the Gaussian-blurred image (each colour channel, OR-ed); thresholds on the Sobel
  // magnitude (L2).
  double blur_sigma = 1.0;  // px
  double canny_low = 40.0;
  double canny_high = 90.0;

  void Check() const;
};

// The image's edges, split by orientation, as truncated distance transforms over a region.
struct OrientedDistance {
  cv::Rect roi;  // in image coordinates
  // Per orientation channel: CV_32F over roi, the exact Euclidean distance (px) to the nearest
  // edge pixel whose orientation lies in the channel or one of its two neighbours, truncated.
  std::vector<cv::Mat> channels;
  cv::Mat edges;  // CV_8U over roi, 255 on edge pixels
  // CV_8U over roi: the orientation channel (0 .. kChamferOrientations - 1) of each edge pixel,
  // 255 elsewhere.
  cv::Mat orientation;
  double truncation = 0.0;
};

OrientedDistance ComputeOrientedDistance(const cv::Mat& bgr, const cv::Rect& roi,
                                         const SceneEdgeOptions& options, double truncation);
// The distance channels of given edges: `orientation` as OrientedDistance::orientation.
std::vector<cv::Mat> OrientedDistanceChannels(const cv::Mat& orientation, double truncation);

struct ChamferMatchOptions {
  SceneEdgeOptions edges;
  // Robustness to clutter: distances are truncated here (px).
  double truncation = 12.0;
  // The search over image position: the part lies within this radius of the reference spot
  // (mm, converted at the reference distance). The paper's parts are placed to about 1 cm.
  double search_radius_mm = 10.0;
  // The distance to the part is known to this fraction (§2: "better than 3 percent"); it is
  // searched by scaling the templates.
  double distance_tolerance = 0.03;
  // Position grid of the top level (px); each level below halves it, down to 1 px.
  int top_step_px = 4;
  // Pose interpolation between the n_b best solutions (§2: n_b = 30), weighted by their
  // dissimilarity.
  int num_best = 30;
  // Their weights: 1 / distance^weight_power (0: the plain mean).
  double weight_power = 2.0;
  // Not found: the best solution's distance exceeds this (px).
  double max_distance = 4.0;
  // Pruning: a sub-tree is searched while its prototype's distance <= the current n_b-th best
  // leaf distance + prune_factor * (the node's distance parameter + the grid and scale slack).
  double prune_factor = 1.0;

  void Check() const;
};

struct ChamferSolution {
  int template_id = -1;
  cv::Point2d position;   // anchor in the image (px)
  double scale = 1.0;     // image scale relative to the reference distance
  double distance = 0.0;  // oriented chamfer distance (px)
};

struct ChamferMatchSummary {
  long long evaluations = 0;       // (template, position, scale) distances computed
  long long flat_evaluations = 0;  // what the flat search over the same grid would compute
  int templates_matched = 0;       // distinct templates evaluated at least once
  int leaves_reached = 0;
  double edges_ms = 0.0;
  double match_ms = 0.0;
};

// The n_b best solutions, best first, one per template. `flat` evaluates every template at every
// position (the baseline of bench_inspect).
std::vector<ChamferSolution> MatchChamferTree(const ChamferTree& tree, const cv::Mat& bgr,
                                              const ChamferMatchOptions& options, bool flat,
                                              ChamferMatchSummary* summary);

// ---------------------------------------------------------------------------------------
// Inspection (§3)

enum class InspectionVerdict { kOk, kFault, kNotFound };
std::string ToString(InspectionVerdict verdict);

struct InspectOptions {
  ChamferTemplateOptions templates;
  ChamferTreeOptions tree;
  ChamferMatchOptions match;
  // Tolerances of the verdict: every relative angle within tolerance_deg and the x and y
  // position within tolerance_mm of the reference (z is fixed by the known distance and only
  // reported).
  double tolerance = 1.5 * kChamferDegree;  // rad
  double tolerance_mm = 2.0;

  void Check() const;
};

struct InspectionResult {
  InspectionVerdict verdict = InspectionVerdict::kNotFound;
  Rigid3d cam_from_model;
  double score = 0.0;     // 1 - best distance / truncation, in [0, 1]
  double distance = 0.0;  // px, the best solution's
  Eigen::Vector3d angles_deviation = Eigen::Vector3d::Zero();       // rad, (Δrho, Δeps, Δlambda)
  double rotation_deviation = 0.0;                                  // rad, the angle of R_ref^T R
  Eigen::Vector3d translation_deviation = Eigen::Vector3d::Zero();  // mm, camera frame
  std::vector<ChamferSolution> best;                                // the n_b best, best first
  ChamferMatchSummary match;
  double time_ms = 0.0;
};

// Builds the templates and the tree of one part for `reference` (the slow, off-line step), with a
// progress bar over the templates when `show_progress`; RenderChamferTemplates' `progress`
// advances by one per template.
ChamferTree BuildInspectionTree(const ObjectModel& model, const Camera& camera,
                                const Rigid3d& reference, const PoseRanges& ranges,
                                const InspectOptions& options,
                                ChamferTreeSummary* summary = nullptr, bool show_progress = false);

// Matches the tree in the image (BGR, or grey as three equal channels), interpolates the pose and
// judges it against the tree's reference pose.
InspectionResult Inspect(const ChamferTree& tree, const cv::Mat& bgr, const InspectOptions& options,
                         bool flat = false);

// The verdict of a deviation under the tolerances (used by Inspect, and by ROC sweeps).
InspectionVerdict JudgeDeviation(const Eigen::Vector3d& angles_deviation,
                                 const Eigen::Vector3d& translation_deviation,
                                 const InspectOptions& options);

// ---------------------------------------------------------------------------------------
// The tree cache (--tree FILE)

// A key of everything the tree depends on: the mesh, the camera, the reference pose, the ranges
// and the template and tree options.
uint64_t InspectionTreeKey(const ObjectModel& model, const Camera& camera, const Rigid3d& reference,
                           const PoseRanges& ranges, const InspectOptions& options);
void WriteChamferTree(const std::filesystem::path& path, const ChamferTree& tree, uint64_t key);
// Throws InputError naming the file when it is not a readable tree file; `key` is the stored key.
ChamferTree ReadChamferTree(const std::filesystem::path& path, uint64_t* key);

}  // namespace cascade

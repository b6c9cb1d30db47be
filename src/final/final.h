// Final verification of refined hypotheses: the object is rendered with Embree at its refined
// pose (inside its projected box only) and compared with the scene, as the hypothesis
// verification of Vidal et al. (2018) and the cascade's tests II-V (Hodan et al. 2015,
// Sec. III-C) do on the template, but at the pose that will be output:
// - depth: of the rendered pixels with a known scene depth, those where the scene lies clearly
//   in front are occluded (they cut the visible fraction, they are not errors); of the others,
//   the visible surface, the fraction within the tolerance agrees, and those where the scene
//   lies clearly behind are violations (the model would be seen through the scene);
// - silhouette: of the visible rendered contour where the scene beyond it is known, the fraction
//   beyond which the scene steps back: a true object stands out of its surroundings, a part of
//   a larger surface that mimics it does not;
// - penetration: planes are fitted to the scene around the silhouette (a desk, a wall, a larger
//   object's face); where the visible surface lies flush with one, the penetration is the share
//   of the model behind it: a real object rests on or stands out of its surroundings, while a
//   patch of a surface that the refinement fitted the model into leaves the model's body sunk
//   into it;
// - normals: the fraction of the agreeing pixels whose scene normal is close to the rendered one;
// - colour: the fraction of the agreeing pixels whose scene colour matches the mesh's by test V.
// Their product, the agreement at the output pose, multiplies the cascade's verification score
// into the final score (pipeline/pipeline.h); the visible and silhouette fractions and the
// penetration gate it (an object resting on a support is flush with it along part of its contour,
// so the silhouette is a minimum rather than a factor).
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/frame.h"
#include "core/object_model.h"
#include "core/rigid3.h"
#include "pso/pso.h"
#include "render/render.h"
#include "verify/verify.h"

namespace cascade {

struct FinalVerifyOptions {
  bool enabled = true;
  // Depth agreement: |scene - rendered| < depth_k * diameter (test IV's k, paper: 0.05), at least
  // min_depth_tolerance.
  double depth_k = 0.05;
  double min_depth_tolerance = 5.0;  // mm
  // Silhouette: a contour pixel stands out when the scene this many px beyond the rendered
  // contour (past the grid step) is farther than the rendered depth plus the depth tolerance.
  int edge_distance = 2;  // px
  // Normals agree within this angle.
  double normal_angle = 30.0 * M_PI / 180;  // rad
  // Hypotheses whose visible fraction (unoccluded share of the rendered pixels with known scene
  // depth) is below this are rejected.
  double min_visible_fraction = 0.3;
  // Hypotheses whose silhouette fraction is below this are rejected (a patch of a larger
  // surface).
  double min_silhouette = 0.2;
  // Penetration: the scene in a ring from surround_ring_from to surround_ring_to px beyond the
  // rendered silhouette is fitted by up to two planes (RANSAC, inliers within
  // surround_plane_tolerance at 1 m, growing with the square of the ring's median depth beyond),
  // each holding at least surround_min_share of the ring. A plane is flush with the visible
  // surface when the median distance of the agreeing scene points to it is within the depth
  // tolerance. A model vertex is behind a flush plane when farther behind it than
  // penetration_depth_k times the object's least box extent (at least min_penetration_depth and
  // twice the plane tolerance); hypotheses with a larger share of their vertices behind one such
  // plane than max_penetration are rejected.
  int surround_ring_from = 4;             // px
  int surround_ring_to = 16;              // px
  double surround_plane_tolerance = 4.0;  // mm at 1 m
  double surround_min_share = 0.2;
  double penetration_depth_k = 0.2;
  double min_penetration_depth = 5.0;  // mm
  double max_penetration = 0.3;
  // Polished hypotheses (refine pso+ceres) with a larger share of violations (scene clearly
  // behind the rendered surface) among the visible rendered pixels than this are rejected: the
  // model would be seen through the scene (FinalScores::seen_through; 1 = off).
  double max_violations = 0.15;
  // Detections whose final score (the cascade's m / 4 times the agreement at the output pose)
  // is below this are dropped (detect --min-score with --refine).
  double min_score = 0.4;
  // Rendered pixels scored on a grid of this stride (px).
  int stride = 2;
  // The second NMS, always across objects, on the final score: a kept detection removes those
  // whose box overlaps it by this IoU, and those of which at least max_explained of the agreeing
  // pixels agree with a kept detection too (the scene there is already explained).
  double iou_threshold = 0.5;
  double max_explained = 0.5;

  void Check() const;
};

// The per-frame data of the final verification: the refinement's scene (median-filtered depth
// and normals).
struct FinalScene {
  const RefineScene* refine = nullptr;
  cv::Mat hsv;  // CV_8UC3, the frame's colour (test V's space: SceneFeatures::hsv)
};

// The parts of the final score of one hypothesis.
struct FinalScores {
  int rendered = 0;           // rendered pixels on the grid
  int known = 0;              // of those, with a known scene depth
  int occluded = 0;           // scene clearly in front
  int violations = 0;         // scene clearly behind
  int agreeing = 0;           // within the depth tolerance
  double visible = 0.0;       // (known - occluded) / known
  double depth = 0.0;         // agreeing / (known - occluded)
  double silhouette = 0.0;    // standing-out / visible contour pixels with known scene beyond
  double normals = 0.0;       // agreeing pixels with agreeing normals / agreeing
  double color = 0.0;         // agreeing pixels whose colour matches / agreeing
  double flush = 0.0;         // ring points on planes flush with the visible surface / ring points
  double penetration = 0.0;   // model vertices behind a flush plane / vertices (the larger of two)
  double agreement = 0.0;     // depth * normals * color
  bool passed = false;        // visible and silhouette at least, penetration at most their limits
  bool seen_through = false;  // violations over max_violations of the visible pixels
  cv::Rect box;               // bounding box of the rendered silhouette, frame px
  std::vector<cv::Point> agreeing_pixels;  // the agreeing grid pixels, frame px

  std::string Summary() const;  // "agreement 0.71 (depth 0.93, normals 0.80, colour ...)"
};

// Scores `model` (index `model_index` in `renderer`) at `cam_from_model` against the scene;
// colours are compared by test V's rule with the thresholds of `color` (every colour agrees when
// its test_color is off).
FinalScores FinalVerify(const FinalScene& scene, const Renderer& renderer, int model_index,
                        const ObjectModel& model, const Rigid3d& cam_from_model,
                        const FinalVerifyOptions& options, const VerifyOptions& color);

// The NMS across objects on the final scores `scores` of the hypotheses `hypotheses` (in a frame
// of `frame_size`): best first (ties in the given order), a hypothesis is removed when its box
// overlaps a kept one's by iou_threshold, or when max_explained of its agreeing pixels lie in
// the grid cells of a kept one's. Returns the kept indices, best first.
std::vector<int> SuppressAcrossObjects(const std::vector<const FinalScores*>& hypotheses,
                                       const std::vector<double>& scores, cv::Size frame_size,
                                       const FinalVerifyOptions& options);

}  // namespace cascade

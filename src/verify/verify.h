// Hypothesis verification (Hodan et al. 2015, Sec. III-C) and non-maxima suppression
// (Sec. III-D).
//
// Scene features are computed once per frame (SceneFeatures). A candidate is a template
// placed in a sliding window of scale s: the window's side is template_size * s px of the
// frame, template pixel (x, y) maps to frame pixel (x0 + (x + 0.5) s - 0.5, y0 + (y + 0.5) s
// - 0.5), and the object is expected at the distance Z_e = Z_t / s. (The paper scans an
// image pyramid; its level factor s_paper is 1 / s, so its Z_e = Z_t s_paper and its NMS
// score r = m a / s_paper are the same quantities as here.) Features are looked up at the
// original resolution; the tolerance neighbourhood and the scan step scale with s, so they
// are the paper's 5x5 px and 5 px in template pixels at every scale.
//
// Tests, each with early exit: I object size vs measured distance, II surface normals,
// III colour gradients, IV depth, V colour. A test passes when at least theta_c of its feature
// points match within the neighbourhood; the score is m = c_II + c_III + c_IV + c_V (fractions of
// matching points), reported normalised as m / 4. They run in the order of least expected cost per
// rejected candidate: III, I, II, VI, IV, V. The paper orders by cost alone (I first), but III
// rejects 99.9 % of the hashing candidates on cluttered frames and stops after 41 of its 100
// points, while I reads all 100 normal features; which candidates pass, and their scores, do not
// depend on the order.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "core/camera.h"
#include "core/frame.h"
#include "core/image_ops.h"
#include "core/rigid3.h"
#include "templates/templates.h"

namespace cascade {

struct VerifyOptions {
  double theta_c = 0.6;   // fraction of feature points that must match (paper: 60 %)
  int neighbourhood = 5;  // px in template pixels, odd (paper: 5x5)
  double depth_k = 0.05;  // test IV: |d - d_m| < k D, D the object diameter (paper: 0.05)
  // Test I: the measured distance must lie in [Z_e / sqrt(f), Z_e sqrt(f)], f the scale
  // factor of the scan (paper: 1.2); the pipeline sets it from its scale options.
  double scale_factor = 1.2;
  // Test V, HSV as Hinterstoisser et al. (ACCV 2012): a chromatic point (S >= min_saturation
  // and V >= min_value, 8-bit HSV) matches a chromatic scene pixel whose hue differs by less
  // than hue_tolerance (OpenCV hue units, 0..180 = 0..360 deg); an achromatic point matches
  // an achromatic scene pixel, except that black and white do not match (Hinterstoisser et al.
  // give them different hues): an achromatic point or pixel is dark below min_value and light
  // from achromatic_light on, and a dark one does not match a light one. Between the two, shading
  // may make a grey surface either, so it matches both. 256 = every achromatic pair matches.
  double hue_tolerance = 15.0;
  int min_saturation = 60;
  int min_value = 40;
  int achromatic_light = 120;
  // Test VI, silhouette (not in the paper): the template's contour points (its gradient features)
  // must lie on depth discontinuities of the scene, within the tolerance neighbourhood, for at
  // least silhouette_fraction of them. A true object stands out of its surroundings along most of
  // its outline (not where it rests on the support); a part of a larger surface (a face of a
  // bigger box, a side of another object) that mimics a template's normals and gradients does not.
  // Scene edges: DepthEdges at silhouette_edge mm per pixel step, scaled with the depth beyond
  // the pre-filter's reference depth, on the pre-filter's smoothed depth. Not added to the score.
  double silhouette_fraction = 0.1;
  double silhouette_edge = 6.0;  // mm
  // Each test can be switched off (it then neither rejects nor adds to the score).
  bool test_silhouette = true;
  bool test_size = true;
  bool test_normals = true;
  bool test_gradients = true;
  bool test_depth = true;
  bool test_color = true;

  void Check() const;
};

// Scene features of one frame, shared by all windows and scales.
struct SceneFeatures {
  Camera camera;
  cv::Mat depth;            // CV_32F mm, 0 unknown
  cv::Mat normal_bins;      // CV_8U, QuantizeNormals of EstimateNormals(depth)
  cv::Mat normal_alt_bins;  // CV_8U, NeighbourNormalBins (multi-probe hashing)
  cv::Mat gradient_bins;    // CV_8U, ComputeColorGradients orientation
  cv::Mat hsv;              // CV_8UC3
  // Orientation bits (1 << bin) OR-ed over a T x T neighbourhood, for each odd T used.
  std::vector<int> spread_sizes;
  std::vector<cv::Mat> spread_normals;    // CV_8U each
  std::vector<cv::Mat> spread_gradients;  // CV_8U each
  // Depth discontinuities dilated over each neighbourhood of spread_sizes (test VI); empty when
  // not prepared (AddSilhouetteEdges), and test VI is then skipped.
  std::vector<cv::Mat> spread_edges;  // CV_8U each, 255 near an edge

  // The spread images for neighbourhood T (must be one of spread_sizes).
  const cv::Mat& SpreadNormals(int t) const;
  const cv::Mat& SpreadGradients(int t) const;
  const cv::Mat& SpreadEdges(int t) const;
};

// Prepares test VI: DepthEdges(depth, threshold, reference_depth) dilated over each
// neighbourhood of scene->spread_sizes. `depth`: CV_32F mm, the frame's size (e.g. the
// pre-filter's hole-filled, median-filtered depth).
void AddSilhouetteEdges(const cv::Mat& depth, double threshold, double reference_depth,
                        SceneFeatures* scene);

// Bit image (1 << bin, 0 for kInvalidBin) OR-ed over a t x t neighbourhood centred on each
// pixel (t odd, clipped at the border).
cv::Mat SpreadOrientations(const cv::Mat& bins, int t);

// The odd neighbourhood size in frame pixels for a window of scale s (>= 1).
int SpreadSizeForScale(int neighbourhood, double scale);

// Computes the scene features; `spread_sizes` lists the neighbourhoods to prepare;
// normal_probe_margin (rad) sets normal_alt_bins (0: none).
SceneFeatures ComputeSceneFeatures(const RgbdFrame& frame, const NormalEstimationOptions& normals,
                                   const GradientOptions& gradients,
                                   const std::vector<int>& spread_sizes,
                                   double normal_probe_margin = 0.0);

// A template placed in a window.
struct WindowPlacement {
  int x0 = 0, y0 = 0;  // window's top-left corner, frame px
  double scale = 1.0;  // window side = template_size * scale
  // Focal length of the frame over that of the templates' camera: an object at distance Z
  // appears at scale focal_ratio * Z_t / Z, so Z_e = focal_ratio * Z_t / scale.
  double focal_ratio = 1.0;
  double ExpectedDistance(double z_t) const { return focal_ratio * z_t / scale; }
  // Neighbourhood (odd, frame px) of tests II-V; 0 = SpreadSizeForScale(neighbourhood, scale).
  int spread = 0;
  cv::Point2d Map(double tx, double ty) const {
    return {x0 + (tx + 0.5) * scale - 0.5, y0 + (ty + 0.5) * scale - 0.5};
  }
};

struct VerifyResult {
  bool passed = false;
  int failed_test = 0;                 // 1..6 = I..VI when not passed, 0 when passed
  double fractions[4] = {0, 0, 0, 0};  // c_II .. c_V (of the tests run)
  double score = 0.0;                  // m / 4 in [0, 1]
  double measured_distance = 0.0;      // Z_w, mm: distance of the object centre
  double silhouette_fraction = 0.0;    // test VI's fraction of contour points on edges (if run)
};

// Whether the median of `values` (element n / 2 of the sorted values, n > 0) lies in [lo, hi],
// without sorting: fewer than n / 2 + 1 values lie below lo and fewer than n - n / 2 above hi. Test
// I's band check.
bool MedianWithin(const std::vector<float>& values, float lo, float hi);

// The hashing grid of a window: `grid_points` = GridPoints(template_size, grid_size) (row-major,
// grid_size distinct x and y values), mapped by `placement` and read from the scene's depth,
// normal bins and multi-probe bins (invalid where the depth or the normal is unknown). Each of
// the grid_size columns and rows is rounded once. `grid` is resized.
void SampleWindowGrid(const SceneFeatures& scene, const WindowPlacement& placement,
                      const std::vector<cv::Point>& grid_points, int grid_size,
                      std::vector<GridSample>* grid);

// Runs tests I-V for template `t` (of an object of `diameter` mm) at `placement`.
VerifyResult VerifyCandidate(const SceneFeatures& scene, const Template& t, double diameter,
                             const WindowPlacement& placement, const VerifyOptions& options);

// A verified candidate before and after non-maxima suppression.
struct Candidate {
  int obj_id = 0;
  uint32_t template_id = 0;
  WindowPlacement placement;
  cv::Rect bbox;           // the template's mask box mapped into the frame
  double score = 0.0;      // m / 4
  double nms_score = 0.0;  // r = m a s (a: template mask area)
  double measured_distance = 0.0;
  // The verified template when it is not one of the DB's (the pyramid's grid poses).
  std::shared_ptr<const Template> verify_template;
};

struct NmsOptions {
  double iou_threshold = 0.5;  // a kept detection removes those overlapping it this much
  bool across_objects = true;  // false: only detections of the same object suppress each other
  // A kept detection also removes the detections of its own object whose box and its box
  // overlap by this fraction of the smaller box (intersection over the smaller area; not in the
  // paper): a view of a part of the object found inside the whole, or the whole around a part,
  // which IoU lets through when the sizes differ. 0 = off.
  double containment = 0.5;

  void Check() const;
};

double BoxIoU(const cv::Rect& a, const cv::Rect& b);

// Greedy NMS by nms_score, highest first. Returns the kept candidates in that order.
std::vector<Candidate> NonMaximaSuppression(std::vector<Candidate> candidates,
                                            const NmsOptions& options);

// Initial 6D pose of a verified candidate (Sec. III-D): the template's rotation turned by the
// rotation that takes the optical axis onto the viewing ray of the object centre, and the centre
// placed on that ray at the measured distance (a depth: camera z).
Rigid3d InitialPose(const Template& t, const Eigen::Vector3d& model_center,
                    const WindowPlacement& placement, double measured_distance,
                    const Camera& camera);

}  // namespace cascade

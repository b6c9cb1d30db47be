// Per-frame scene features and the sliding-window geometry of the detection cascade (Hodan et
// al. 2015, Sec. III and III-C): surface normals and their quantised orientations, colour
// gradients, HSV, spread response maps over the tolerance neighbourhood, silhouette edges; the
// scales scanned, the window placement of a template in the frame and the hashing grid of a
// window.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "core/camera.h"
#include "core/frame.h"
#include "core/image_ops.h"
#include "templates/templates.h"

namespace cascade {

// The scales of the window scan: window side = template_size * s px, objects expected at
// Z_t / s. The paper scans 9 scales, 4 larger and 4 smaller with factor 1.2. With auto_range the
// scales are s = factor^k for every integer k whose distance range [Z_t / s / sqrt(f),
// Z_t / s * sqrt(f)] meets the frame's depth range (its valid depths, 1st to 99th percentile,
// within [min_depth, max_depth]) for some loaded object; the detector then looks for each object
// at a scale only where its distance range there meets [min_depth, max_depth].
struct ScaleOptions {
  int num_larger = 4;         // fixed set: scales factor^1 .. factor^num_larger
  int num_smaller = 4;        // fixed set: scales factor^-1 .. factor^-num_smaller
  double factor = 1.2;        // f, ratio of neighbouring scales (paper: 1.2)
  bool auto_range = true;     // derive the scales from Z_t and the frame's depths
  double min_depth = 300.0;   // mm, nearest distance considered (auto_range)
  double max_depth = 2500.0;  // mm, farthest distance considered (auto_range)
  double min_window = 24.0;   // px, smallest window side scanned
  int step = 5;               // px in template pixels between windows (paper: 5 px)
  // px: windows are at least this far apart at small scales; the tolerance neighbourhood of the
  // tests then grows to cover the step.
  int min_step = 2;
  // Windows may reach beyond the image border by up to this fraction of their side (rounded down
  // to whole steps), so that an object near the border, whose window holds a margin around it,
  // is still scanned; their grid points outside the image are invalid (not in the paper: 0).
  double border_overhang = 0.25;

  void Check() const;
};

// Focal length of the frame over that of the templates' camera (mean of x and y).
double FocalRatio(const Camera& frame, const Camera& templates);

// The scales scanned in `frame` for templates of side `template_size` px whose objects have
// the training distances `z_t` (mm, already multiplied by the focal ratio), ascending.
std::vector<double> ScanScales(const ScaleOptions& options, const RgbdFrame& frame,
                               int template_size, const std::vector<double>& z_t);

// Window step (frame px) at scale s.
int WindowStep(const ScaleOptions& options, double s);

// The odd neighbourhood size in frame pixels for a window of scale s (>= 1).
int SpreadSizeForScale(int neighbourhood, double scale);

// The tolerance neighbourhood (odd, frame px) of the tests at scale s: the neighbourhood of
// `neighbourhood` template px, at least the window step.
int SpreadFor(const ScaleOptions& options, int neighbourhood, double s);

// One scale of the scan.
struct ScanLevel {
  double scale = 1.0;
  int side = 0;      // window side, frame px
  int step = 0;      // between windows, frame px
  int spread = 0;    // tolerance neighbourhood of the tests, frame px
  int overhang = 0;  // px a window may reach beyond each image border (a multiple of step)
};

std::vector<ScanLevel> ScanLevels(const ScaleOptions& options, const std::vector<double>& scales,
                                  int template_size, int neighbourhood);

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

// Computes the scene features; `spread_sizes` lists the neighbourhoods to prepare;
// normal_probe_margin (rad) sets normal_alt_bins (0: none). With normals_along_rays each normal is
// turned with its pixel's viewing ray (TurnNormalsToRays) before it is quantised.
SceneFeatures ComputeSceneFeatures(const RgbdFrame& frame, const NormalEstimationOptions& normals,
                                   const GradientOptions& gradients,
                                   const std::vector<int>& spread_sizes,
                                   double normal_probe_margin = 0.0,
                                   bool normals_along_rays = false);

// Prepares test VI: DepthEdges(depth, threshold, reference_depth) dilated over each
// neighbourhood of scene->spread_sizes. `depth`: CV_32F mm, the frame's size (e.g. the
// pre-filter's hole-filled, median-filtered depth).
void AddSilhouetteEdges(const cv::Mat& depth, double threshold, double reference_depth,
                        SceneFeatures* scene);

// Bit image (1 << bin, 0 for kInvalidBin) OR-ed over a t x t neighbourhood centred on each
// pixel (t odd, clipped at the border).
cv::Mat SpreadOrientations(const cv::Mat& bins, int t);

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
  // Template pixel (tx, ty) in the frame.
  cv::Point2d Map(double tx, double ty) const {
    return {x0 + (tx + 0.5) * scale - 0.5, y0 + (ty + 0.5) * scale - 0.5};
  }
};

// The hashing grid of a window: `grid_points` = GridPoints(template_size, grid_size) (row-major,
// grid_size distinct x and y values), mapped by `placement` and read from the scene's depth,
// normal bins and multi-probe bins (invalid where the depth or the normal is unknown). Each of
// the grid_size columns and rows is rounded once. `grid` is resized.
void SampleWindowGrid(const SceneFeatures& scene, const WindowPlacement& placement,
                      const std::vector<cv::Point>& grid_points, int grid_size,
                      std::vector<GridSample>* grid);

}  // namespace cascade

// Image operations that template training and scene detection must compute identically:
// surface normals from depth, quantised normal orientations, quantised colour gradients,
// depth-discontinuity edges and HSV colour.
//
// Orientation bins are indices 0..7 (CV_8U) with kInvalidBin where there is no valid
// measurement; response maps and bitwise tests use the bit 1 << bin.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

#include "core/camera.h"

namespace cascade {

constexpr uint8_t kInvalidBin = 255;
constexpr int kNumOrientationBins = 8;

struct NormalEstimationOptions {
  // Half size of the square neighbourhood of the least-squares fit: 2 = 5x5 pixels.
  int radius = 2;
  // Discontinuity guard: a neighbour whose depth differs from the centre pixel's by more
  // than this is not used in the fit (mm).
  double max_depth_difference = 20.0;
  // Fewer valid neighbours (centre included) than this give no normal.
  int min_valid = 6;

  void Check() const;
};

// Surface normals by local least-squares plane fitting on the depth image: for each pixel
// with valid depth (> 0) the depth is fitted as z(u, v) = z0 + a (u - u0) + b (v - v0) over
// the neighbours that pass the discontinuity guard, and the normal of the back-projected
// surface at the pixel follows from the gradient (a, b) and the intrinsics.
// depth: CV_32F in mm (0 = unknown), of the size of the image `camera` describes, or a crop
// of it when `camera` has the crop's principal point. Returns CV_32FC3 unit camera-frame
// normals facing the camera (n . p < 0 for the surface point p), (0, 0, 0) where no normal could be
// estimated.
cv::Mat EstimateNormals(const cv::Mat& depth, const Camera& camera,
                        const NormalEstimationOptions& options = {});

// Turns each pixel's normal (CV_32FC3, camera frame; zero = none) by the smallest rotation that
// takes the pixel's viewing ray onto the optical axis, the inverse of the turn that carries a
// template from the axis onto the ray (InitialPose): an object seen off the axis then has the
// normals of its view along the axis, where its templates were rendered.
void TurnNormalsToRays(const Camera& camera, cv::Mat* normals);

// Quantises one normal into 8 bins of its orientation around the optical axis (the angle of
// its (x, y) component, 45 degree sectors starting at +x): the LINEMOD scheme of 8 reference
// normals on a cone around the viewing direction, of which the nearest is taken.
// Returns kInvalidBin for a zero normal.
uint8_t QuantizeNormal(float nx, float ny, float nz);
// Per pixel QuantizeNormal of a CV_32FC3 normal image; CV_8U result.
cv::Mat QuantizeNormals(const cv::Mat& normals);
// The neighbouring bin of QuantizeNormal when the normal's orientation lies within `margin`
// (rad) of the boundary to it, else kInvalidBin (also for a zero normal).
uint8_t NeighbourNormalBin(float nx, float ny, float nz, double margin);
// Per pixel NeighbourNormalBin; CV_8U result.
cv::Mat NeighbourNormalBins(const cv::Mat& normals, double margin);
// The orientation of a normal around the optical axis (the angle QuantizeNormal bins) in 1/256
// of a turn, 0 for a zero normal. Its bin is turn / 32 but for rounding at a boundary.
uint8_t NormalTurn(float nx, float ny, float nz);
// The neighbouring bin of `bin` when an orientation of `turn` (NormalTurn of a normal in `bin`)
// lies within `margin` (rad) of the boundary to it, else kInvalidBin (also for an invalid bin).
uint8_t NeighbourBinOfTurn(uint8_t bin, uint8_t turn, double margin);
// QuantizeNormals and NeighbourNormalBins in one pass (one orientation per pixel); the same
// results. margin <= 0: *alt_bins is all kInvalidBin.
void QuantizeNormals(const cv::Mat& normals, double margin, cv::Mat* bins, cv::Mat* alt_bins);

struct GradientOptions {
  // Pixels whose gradient magnitude is below this get kInvalidBin (Sobel 3x3 magnitude on
  // 8-bit channels; a step of 1 grey level gives 4): above blurred sensor noise, below object
  // contours (docs/DECISIONS.md).
  double magnitude_threshold = 20.0;
  // Gaussian smoothing before the Sobel operator (kernel size, odd; 0 or 1 = none), as LINEMOD
  // smooths before its colour gradients.
  int blur_size = 5;

  void Check() const;
};

struct ColorGradients {
  cv::Mat magnitude;    // CV_32F, magnitude of the channel with the largest gradient
  cv::Mat orientation;  // CV_8U bins 0..7 of the orientation in [0, pi), kInvalidBin below
                        // the threshold
};

// Colour gradients of a BGR image (CV_8UC3): per pixel the channel with the largest Sobel
// gradient magnitude is kept (Hinterstoisser et al.), its orientation taken modulo pi (the
// sign of the contrast is ignored) and quantised into 8 bins of 22.5 degrees.
ColorGradients ComputeColorGradients(const cv::Mat& bgr, const GradientOptions& options = {});
// The orientation of ComputeColorGradients alone.
cv::Mat ColorGradientBins(const cv::Mat& bgr, const GradientOptions& options = {});
// The orientation bin of a gradient (gx, gy) (any magnitude > 0).
uint8_t QuantizeGradient(float gx, float gy);

// Depth-discontinuity edges: CV_8U, 255 where the Sobel gradient magnitude of the depth
// image, divided by 4 so that a step of D mm between neighbouring pixels reads D, is above
// `threshold` (mm). Only pixels with valid depth can be edges; a valid pixel next to an
// unknown one (depth 0: background in a rendering, a hole in a sensor image) is an edge.
// With reference_depth > 0 the threshold at a pixel of depth z is threshold * max(1, z /
// reference_depth) (the scene pre-filter's depth-scaled threshold, prefilter/prefilter.h).
cv::Mat DepthEdges(const cv::Mat& depth, double threshold, double reference_depth = 0.0);

// HSV colour of a BGR image (OpenCV's 8-bit convention: H in [0, 180), S and V in [0, 255]).
cv::Mat BgrToHsv(const cv::Mat& bgr);

// Intersection over union of two boxes; 0 when either is empty.
double BoxIoU(const cv::Rect& a, const cv::Rect& b);

}  // namespace cascade

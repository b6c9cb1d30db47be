// Pre-filtering of sliding-window locations (Hodan et al. 2015, Sec. III-A): a window is kept
// when it holds enough depth-discontinuity edges, counted in O(1) with an integral image. This
// module prepares the frame's edges (hole filling, median filter, depth edges, one integral image
// per scale over the depths its objects can be at) and scans the windows.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "scene/scene.h"

namespace cascade {

struct PrefilterOptions {
  // A window passes when its depth-edge count is at least this fraction of the least
  // depth-edge count over all templates, scaled to the window's scale (paper: 30 %).
  double min_edge_fraction = 0.3;
  // mm: the paper's theta_e (30 % of the smallest diameter) holds up to this distance; farther
  // away it is theta_e * z / reference_depth, since the step between neighbouring pixels of a
  // slanted surface grows with the distance. 0 = the paper's constant threshold.
  double reference_depth = 1000.0;

  void Check() const;
};

// Counts of depth-edge pixels over rectangles of one edge image.
class EdgeCounter {
 public:
  EdgeCounter() = default;
  // edges: CV_8U, non-zero on depth edges (core/image_ops.h DepthEdges).
  explicit EdgeCounter(const cv::Mat& edges);

  // Edge pixels inside `rect` (clipped to the image).
  int Count(const cv::Rect& rect) const;
  int Total() const;
  cv::Size size() const { return size_; }

 private:
  cv::Mat integral_;  // CV_32S, (rows + 1) x (cols + 1)
  cv::Size size_;
};

// The least edge count a window of scale `scale` (side template_size * scale px) needs. Edges
// are contours, so counts grow linearly with the window's scale.
double MinWindowEdges(int min_template_edges, double scale, const PrefilterOptions& options);

// Depth for the pre-filter's edges: unknown pixels take the largest (farthest) known depth of
// their 5 x 5 neighbourhood (isolated dropouts do not read as discontinuities, a projector shadow
// beside an object still gives the step to the background; larger holes stay unknown), then a
// 5 x 5 median. `depth`: CV_32F mm, 0 unknown.
cv::Mat PrefilterDepth(const cv::Mat& depth);

// The depths (mm) at which some object of a scale can be.
struct DepthBand {
  double lo = 0.0, hi = 0.0;
};

// The pre-filter's view of one frame.
struct PrefilterFrame {
  cv::Mat depth;  // PrefilterDepth of the frame
  cv::Mat edges;  // DepthEdges(depth, theta_e, reference_depth)
  // Per scan level: the edge pixels whose depth lies in that level's band.
  std::vector<EdgeCounter> counters;
};

// Prepares the edges and one counter per band (in parallel over the bands).
PrefilterFrame PreparePrefilter(const cv::Mat& depth, double theta_e,
                                const std::vector<DepthBand>& bands,
                                const PrefilterOptions& options);

// A window that passed the pre-filter.
struct Window {
  int x0 = 0, y0 = 0;  // top-left corner, frame px
  int level = 0;       // index into the scan levels
  int edges = 0;       // depth-edge pixels in the window
};

// Scans every window of every level inside `frame_size`, or reaching up to the level's overhang
// beyond its borders (edges counted inside the frame), and keeps those with at least
// min_edges[level] edges, in level, row, column order. *scanned counts all windows.
std::vector<Window> PrefilterWindows(const PrefilterFrame& prefilter,
                                     const std::vector<ScanLevel>& levels,
                                     const std::vector<double>& min_edges, cv::Size frame_size,
                                     long long* scanned);

}  // namespace cascade

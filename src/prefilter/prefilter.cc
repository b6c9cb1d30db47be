#include "prefilter/prefilter.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/image_ops.h"

namespace cascade {

void PrefilterOptions::Check() const {
  CASCADE_INPUT_CHECK(
      min_edge_fraction >= 0 && min_edge_fraction <= 1,
      "prefilter.min_edge_fraction must be in [0, 1] (got " << min_edge_fraction << ")");
  CASCADE_INPUT_CHECK(reference_depth >= 0,
                      "prefilter.reference_depth must be >= 0 mm (got " << reference_depth << ")");
}

EdgeCounter::EdgeCounter(const cv::Mat& edges) : size_(edges.size()) {
  CASCADE_CHECK(edges.type() == CV_8U, "edge image must be CV_8U");
  cv::Mat binary = edges != 0;  // 255 / 0
  binary /= 255;
  cv::integral(binary, integral_, CV_32S);
}

int EdgeCounter::Count(const cv::Rect& rect) const {
  const cv::Rect r = rect & cv::Rect(0, 0, size_.width, size_.height);
  if (r.empty()) return 0;
  const int x0 = r.x, y0 = r.y, x1 = r.x + r.width, y1 = r.y + r.height;
  return integral_.at<int>(y1, x1) - integral_.at<int>(y0, x1) - integral_.at<int>(y1, x0) +
         integral_.at<int>(y0, x0);
}

int EdgeCounter::Total() const {
  return integral_.empty() ? 0 : integral_.at<int>(size_.height, size_.width);
}

double MinWindowEdges(int min_template_edges, double scale, const PrefilterOptions& options) {
  return options.min_edge_fraction * min_template_edges * scale;
}

}  // namespace cascade

namespace cascade {

cv::Mat PrefilterDepth(const cv::Mat& depth) {
  cv::Mat dilated;
  cv::dilate(depth, dilated, cv::Mat::ones(5, 5, CV_8U));
  cv::Mat filled = depth.clone();
  dilated.copyTo(filled, depth <= 0);
  cv::Mat out;
  cv::medianBlur(filled, out, 5);
  return out;
}

PrefilterFrame PreparePrefilter(const cv::Mat& depth, double theta_e,
                                const std::vector<DepthBand>& bands,
                                const PrefilterOptions& options) {
  PrefilterFrame p;
  p.depth = PrefilterDepth(depth);
  p.edges = DepthEdges(p.depth, theta_e, options.reference_depth);
  p.counters.resize(bands.size());
#pragma omp parallel for schedule(dynamic)
  for (int i = 0; i < static_cast<int>(bands.size()); ++i) {
    const cv::Mat in_band = p.edges & (p.depth >= bands[i].lo) & (p.depth <= bands[i].hi);
    p.counters[i] = EdgeCounter(in_band);
  }
  return p;
}

std::vector<Window> PrefilterWindows(const PrefilterFrame& prefilter,
                                     const std::vector<ScanLevel>& levels,
                                     const std::vector<double>& min_edges, cv::Size frame_size,
                                     long long* scanned) {
  CASCADE_CHECK(levels.size() == prefilter.counters.size() && levels.size() == min_edges.size(),
                "PrefilterWindows: one counter and one threshold per level");
  std::vector<Window> windows;
  for (size_t li = 0; li < levels.size(); ++li) {
    const ScanLevel& level = levels[li];
    // Windows over the border reach at most level.overhang beyond it (the count is clipped).
    const int o = level.overhang;
    for (int y0 = -o; y0 + level.side <= frame_size.height + o; y0 += level.step) {
      for (int x0 = -o; x0 + level.side <= frame_size.width + o; x0 += level.step) {
        ++*scanned;
        const int edges = prefilter.counters[li].Count(cv::Rect(x0, y0, level.side, level.side));
        if (edges >= min_edges[li]) windows.push_back({x0, y0, static_cast<int>(li), edges});
      }
    }
  }
  return windows;
}

}  // namespace cascade

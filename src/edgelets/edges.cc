// Edges and edgelets (Appendix B, §3.1-3.2).
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/structured_edge_detection.hpp>

#include "core/errors.h"
#include "edgelets/edgelets.h"

namespace cascade {

double EdgeletImageScale(const cv::Size& image) {
  return std::hypot(image.width, image.height) / kEdgeletReferenceDiagonal;
}

void EdgeletOptions::Check() const {
  canny.Check();
  CASCADE_INPUT_CHECK(structured_threshold > 0 && structured_threshold < 1,
                      "edgelets.structured_threshold must lie in (0, 1)");
  CASCADE_INPUT_CHECK(length >= 3 && length <= 64, "edgelets.length_px must lie in [3, 64]");
  CASCADE_INPUT_CHECK(min_support > 0 && min_support <= 1,
                      "edgelets.min_support must lie in (0, 1]");
  CASCADE_INPUT_CHECK(max_rms > 0, "edgelets.max_rms_px must be positive");
  CASCADE_INPUT_CHECK(max_edgelets >= 10 && max_edgelets <= 1000000,
                      "edgelets.max_edgelets must lie in [10, 1000000]");
}

std::vector<Edgelet> SampleEdgelets(const OrientedEdges& edges, double length, double min_support,
                                    double max_rms, int max_edgelets) {
  CASCADE_CHECK(edges.edges.type() == CV_8U && edges.orientation.type() == CV_8U &&
                    edges.edges.size() == edges.orientation.size(),
                "SampleEdgelets: edges and orientation must be CV_8U of one size");
  const int w = edges.edges.cols, h = edges.edges.rows;
  const double radius = 0.5 * length;
  const int reach = static_cast<int>(std::ceil(radius));
  const double r2 = radius * radius;
  const int need = std::max(2, static_cast<int>(std::ceil(min_support * length)));
  // consumed: pixels of an edgelet; tried: seeds that gave none (they still support others, so
  // that a chain yields its first edgelet once half a length of it lies behind the seed).
  cv::Mat consumed(h, w, CV_8U, cv::Scalar(0)), tried(h, w, CV_8U, cv::Scalar(0));
  std::vector<Edgelet> out;
  std::vector<cv::Point> support;
  auto near_bin = [](int a, int b) {
    const int d = std::abs(a - b);
    return std::min(d, kChamferOrientations - d) <= 1;
  };
  for (int y = 0; y < h && static_cast<int>(out.size()) < max_edgelets; ++y) {
    const uint8_t* e = edges.edges.ptr<uint8_t>(y);
    const uint8_t* o = edges.orientation.ptr<uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      if (!e[x] || consumed.at<uint8_t>(y, x) || tried.at<uint8_t>(y, x)) continue;
      const int bin = o[x];
      support.clear();
      double sx = 0, sy = 0;
      for (int v = std::max(0, y - reach); v <= std::min(h - 1, y + reach); ++v) {
        const uint8_t* ev = edges.edges.ptr<uint8_t>(v);
        const uint8_t* ov = edges.orientation.ptr<uint8_t>(v);
        const uint8_t* cv_ = consumed.ptr<uint8_t>(v);
        for (int u = std::max(0, x - reach); u <= std::min(w - 1, x + reach); ++u) {
          if (!ev[u] || cv_[u] || !near_bin(ov[u], bin)) continue;
          if ((u - x) * (u - x) + (v - y) * (v - y) > r2) continue;
          support.push_back({u, v});
          sx += u;
          sy += v;
        }
      }
      tried.at<uint8_t>(y, x) = 1;
      if (static_cast<int>(support.size()) < need) continue;
      const double n = static_cast<double>(support.size());
      const double mx = sx / n, my = sy / n;
      double cxx = 0, cxy = 0, cyy = 0;
      for (const cv::Point& p : support) {
        const double dx = p.x - mx, dy = p.y - my;
        cxx += dx * dx;
        cxy += dx * dy;
        cyy += dy * dy;
      }
      // Principal direction of the pixels; the smaller eigenvalue is the mean squared distance
      // from the line.
      const double angle = 0.5 * std::atan2(2 * cxy, cxx - cyy);
      const double tr = cxx + cyy, det = cxx * cyy - cxy * cxy;
      const double small = 0.5 * tr - std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
      if (small / n > max_rms * max_rms) continue;
      for (const cv::Point& p : support) consumed.at<uint8_t>(p) = 1;
      Edgelet edgelet;
      edgelet.mid = cv::Point2f(static_cast<float>(mx), static_cast<float>(my));
      double a = angle < 0 ? angle + M_PI : angle;
      if (a >= M_PI) a -= M_PI;
      edgelet.angle = static_cast<float>(a);
      out.push_back(edgelet);
      if (static_cast<int>(out.size()) >= max_edgelets) break;
    }
  }
  return out;
}

namespace {

// Structured edges: probability, orientation, non-maximum suppression and threshold; the
// orientation (of the edge normal, OpenCV's convention) binned as the Canny path's.
OrientedEdges StructuredEdges(const cv::Mat& bgr, const EdgeletOptions& options) {
  static thread_local std::string loaded;
  static thread_local cv::Ptr<cv::ximgproc::StructuredEdgeDetection> detector;
  if (!detector || loaded != options.structured_model) {
    try {
      detector = cv::ximgproc::createStructuredEdgeDetection(options.structured_model);
    } catch (const cv::Exception& e) {
      throw InputError(options.structured_model +
                       ": cannot load the structured edge model (expected OpenCV contrib's "
                       "model.yml.gz): " +
                       e.what());
    }
    loaded = options.structured_model;
  }
  cv::Mat rgb, input, probability, orientation, thin;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(input, CV_32FC3, 1.0 / 255.0);
  detector->detectEdges(input, probability);
  detector->computeOrientation(probability, orientation);
  detector->edgesNms(probability, orientation, thin, 2, 0, 1, true);
  OrientedEdges out;
  out.edges = thin > options.structured_threshold;
  out.orientation = cv::Mat(bgr.size(), CV_8U, cv::Scalar(255));
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      if (!out.edges.at<uint8_t>(y, x)) continue;
      double a = std::fmod(orientation.at<float>(y, x), M_PI);
      if (a < 0) a += M_PI;
      int bin = static_cast<int>(a / (M_PI / kChamferOrientations));
      out.orientation.at<uint8_t>(y, x) =
          static_cast<uint8_t>(std::min(bin, kChamferOrientations - 1));
    }
  return out;
}

}  // namespace

EdgeletImage ExtractEdgeletImage(const cv::Mat& bgr, const EdgeletOptions& options,
                                 double truncation) {
  CASCADE_CHECK(bgr.type() == CV_8UC3, "ExtractEdgeletImage needs a CV_8UC3 image");
  EdgeletImage out;
  out.scale = EdgeletImageScale(bgr.size());
  const cv::Rect all(0, 0, bgr.cols, bgr.rows);
  if (options.structured_model.empty()) {
    out.distance = ComputeOrientedDistance(bgr, all, options.canny, truncation);
    out.edges.edges = out.distance.edges;
    out.edges.orientation = out.distance.orientation;
  } else {
    out.edges = StructuredEdges(bgr, options);
    out.distance.roi = all;
    out.distance.truncation = truncation;
    out.distance.edges = out.edges.edges;
    out.distance.orientation = out.edges.orientation;
    out.distance.channels = OrientedDistanceChannels(out.edges.orientation, truncation);
  }
  out.edgelets = SampleEdgelets(out.edges, options.length * out.scale, options.min_support,
                                options.max_rms * out.scale, options.max_edgelets);
  return out;
}

}  // namespace cascade

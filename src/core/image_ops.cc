#include "core/image_ops.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"

namespace cascade {

void NormalEstimationOptions::Check() const {
  CASCADE_INPUT_CHECK(radius >= 1 && radius <= 10,
                      "normals.radius must be in [1, 10] pixels (got " << radius << ")");
  CASCADE_INPUT_CHECK(max_depth_difference > 0,
                      "normals.max_depth_difference must be > 0 mm (got "
                          << max_depth_difference << ")");
  CASCADE_INPUT_CHECK(min_valid >= 3, "normals.min_valid must be >= 3 (got " << min_valid << ")");
}

void GradientOptions::Check() const {
  CASCADE_INPUT_CHECK(magnitude_threshold >= 0,
                      "gradients.magnitude_threshold must be >= 0 (got " << magnitude_threshold
                                                                         << ")");
  CASCADE_INPUT_CHECK(blur_size >= 0 && (blur_size <= 1 || blur_size % 2 == 1),
                      "gradients.blur_size must be 0, 1 or an odd kernel size (got " << blur_size
                                                                                     << ")");
}

cv::Mat EstimateNormals(const cv::Mat& depth, const Camera& camera,
                        const NormalEstimationOptions& options) {
  CASCADE_CHECK(depth.type() == CV_32F, "EstimateNormals needs a CV_32F depth image");
  const int rows = depth.rows, cols = depth.cols, r = options.radius;
  const double fx = camera.fx(), fy = camera.fy(), cx = camera.cx(), cy = camera.cy();
  const float max_diff = static_cast<float>(options.max_depth_difference);
  cv::Mat normals(rows, cols, CV_32FC3, cv::Scalar::all(0));
#pragma omp parallel for schedule(static) if (rows * cols > 40000)
  for (int v = 0; v < rows; ++v) {
    const float* drow = depth.ptr<float>(v);
    cv::Vec3f* nrow = normals.ptr<cv::Vec3f>(v);
    for (int u = 0; u < cols; ++u) {
      const float z0 = drow[u];
      if (!(z0 > 0)) continue;
      // Sums for the least-squares fit of dz = a du + b dv + c.
      double n = 0, su = 0, sv = 0, sz = 0, suu = 0, svv = 0, suv = 0, suz = 0, svz = 0;
      const int v0 = std::max(0, v - r), v1 = std::min(rows - 1, v + r);
      const int u0 = std::max(0, u - r), u1 = std::min(cols - 1, u + r);
      for (int y = v0; y <= v1; ++y) {
        const float* row = depth.ptr<float>(y);
        const double dv = y - v;
        for (int x = u0; x <= u1; ++x) {
          const float z = row[x];
          if (!(z > 0) || std::abs(z - z0) > max_diff) continue;
          const double du = x - u, dz = z - z0;
          n += 1;
          su += du;
          sv += dv;
          sz += dz;
          suu += du * du;
          svv += dv * dv;
          suv += du * dv;
          suz += du * dz;
          svz += dv * dz;
        }
      }
      if (n < options.min_valid) continue;
      // Centred normal equations for (a, b).
      const double cuu = suu - su * su / n, cvv = svv - sv * sv / n, cuv = suv - su * sv / n;
      const double cuz = suz - su * sz / n, cvz = svz - sv * sz / n;
      const double det = cuu * cvv - cuv * cuv;
      if (!(det > 1e-9)) continue;
      const double a = (cuz * cvv - cvz * cuv) / det;  // dz/du
      const double b = (cvz * cuu - cuz * cuv) / det;  // dz/dv
      const double z = z0 + (sz - a * su - b * sv) / n;  // fitted depth at the pixel
      if (!(z > 0)) continue;
      const double xu = u - cx, yv = v - cy;
      // Tangents of X(u, v) = ((u - cx) z / fx, (v - cy) z / fy, z).
      const double tu0 = (z + xu * a) / fx, tu1 = yv * a / fy, tu2 = a;
      const double tv0 = xu * b / fx, tv1 = (z + yv * b) / fy, tv2 = b;
      double nx = tu1 * tv2 - tu2 * tv1;
      double ny = tu2 * tv0 - tu0 * tv2;
      double nz = tu0 * tv1 - tu1 * tv0;
      const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
      if (!(len > 0)) continue;
      nx /= len;
      ny /= len;
      nz /= len;
      // Face the camera: n . p < 0 for the surface point p.
      if (nx * xu / fx + ny * yv / fy + nz > 0) {
        nx = -nx;
        ny = -ny;
        nz = -nz;
      }
      nrow[u] = cv::Vec3f(static_cast<float>(nx), static_cast<float>(ny), static_cast<float>(nz));
    }
  }
  return normals;
}

namespace {

// Bin of a normal's orientation around the optical axis (the angle of its (x, y) component in
// [0, 2 pi), returned in *angle), kInvalidBin for a zero normal. A normal exactly along the
// optical axis has no orientation; it goes to bin 0.
inline uint8_t NormalBin(float nx, float ny, float nz, double* angle) {
  if (nx == 0 && ny == 0 && nz == 0) return kInvalidBin;
  *angle = std::atan2(static_cast<double>(ny), static_cast<double>(nx));
  if (*angle < 0) *angle += 2 * M_PI;
  const int bin = static_cast<int>(*angle / (2 * M_PI / kNumOrientationBins));
  return static_cast<uint8_t>(std::min(bin, kNumOrientationBins - 1));
}

// The neighbouring bin for an orientation `angle` that lies in `bin` (valid), kInvalidBin when
// the angle is not within `margin` of either boundary.
inline uint8_t NeighbourOfAngle(double angle, int bin, double margin) {
  const double width = 2 * M_PI / kNumOrientationBins;
  const double offset = angle - bin * width;
  if (offset < margin)
    return static_cast<uint8_t>((bin + kNumOrientationBins - 1) % kNumOrientationBins);
  if (offset > width - margin) return static_cast<uint8_t>((bin + 1) % kNumOrientationBins);
  return kInvalidBin;
}

}  // namespace

uint8_t QuantizeNormal(float nx, float ny, float nz) {
  double angle = 0;
  return NormalBin(nx, ny, nz, &angle);
}

uint8_t NeighbourNormalBin(float nx, float ny, float nz, double margin) {
  double angle = 0;
  const uint8_t bin = NormalBin(nx, ny, nz, &angle);
  return bin == kInvalidBin ? kInvalidBin : NeighbourOfAngle(angle, bin, margin);
}

uint8_t NormalTurn(float nx, float ny, float nz) {
  double angle = 0;
  if (NormalBin(nx, ny, nz, &angle) == kInvalidBin) return 0;
  return static_cast<uint8_t>(std::min(255.0, std::floor(angle * 256 / (2 * M_PI))));
}

uint8_t NeighbourBinOfTurn(uint8_t bin, uint8_t turn, double margin) {
  if (bin >= kNumOrientationBins) return kInvalidBin;
  // The turn's centre, kept inside the bin where rounding put it across the boundary.
  constexpr double kTurn = 2 * M_PI / 256, kWidth = 2 * M_PI / kNumOrientationBins;
  const double angle = std::clamp((turn + 0.5) * kTurn, bin * kWidth, (bin + 1) * kWidth);
  return NeighbourOfAngle(angle, bin, margin);
}

void QuantizeNormals(const cv::Mat& normals, double margin, cv::Mat* bins, cv::Mat* alt_bins) {
  CASCADE_CHECK(normals.type() == CV_32FC3, "QuantizeNormals needs a CV_32FC3 image");
  bins->create(normals.size(), CV_8U);
  alt_bins->create(normals.size(), CV_8U);
#pragma omp parallel for schedule(static) if (normals.rows * normals.cols > 40000)
  for (int v = 0; v < normals.rows; ++v) {
    const cv::Vec3f* n = normals.ptr<cv::Vec3f>(v);
    uint8_t* b = bins->ptr<uint8_t>(v);
    uint8_t* a = alt_bins->ptr<uint8_t>(v);
    for (int u = 0; u < normals.cols; ++u) {
      double angle = 0;
      b[u] = NormalBin(n[u][0], n[u][1], n[u][2], &angle);
      a[u] = b[u] == kInvalidBin ? kInvalidBin : NeighbourOfAngle(angle, b[u], margin);
    }
  }
}

cv::Mat QuantizeNormals(const cv::Mat& normals) {
  cv::Mat bins, alt_bins;
  QuantizeNormals(normals, 0.0, &bins, &alt_bins);
  return bins;
}

cv::Mat NeighbourNormalBins(const cv::Mat& normals, double margin) {
  cv::Mat bins, alt_bins;
  QuantizeNormals(normals, margin, &bins, &alt_bins);
  return alt_bins;
}

uint8_t QuantizeGradient(float gx, float gy) {
  double angle = std::atan2(static_cast<double>(gy), static_cast<double>(gx));
  if (angle < 0) angle += M_PI;
  if (angle >= M_PI) angle -= M_PI;
  const int bin = static_cast<int>(angle / (M_PI / kNumOrientationBins));
  return static_cast<uint8_t>(std::min(bin, kNumOrientationBins - 1));
}

ColorGradients ComputeColorGradients(const cv::Mat& bgr, const GradientOptions& options) {
  CASCADE_CHECK(bgr.type() == CV_8UC3, "ComputeColorGradients needs a CV_8UC3 image");
  // The blur goes into a buffer of its own: `smoothed = bgr` would share the caller's pixels and
  // GaussianBlur would then overwrite the input image. The intermediate images are kept per
  // thread between calls: a VGA frame's Sobel images take 7 MB, and fresh allocations of that size
  // are fresh pages (page faults and zeroing) on every frame.
  // (Thread-local, so the parallel loop below reads them through the local headers gx and gy.)
  thread_local cv::Mat blurred, gx_buffer, gy_buffer;
  cv::Mat smoothed;
  if (options.blur_size > 1) {
    cv::GaussianBlur(bgr, blurred, cv::Size(options.blur_size, options.blur_size), 0, 0,
                     cv::BORDER_REPLICATE);
    smoothed = blurred;
  } else {
    smoothed = bgr;
  }
  cv::Sobel(smoothed, gx_buffer, CV_32F, 1, 0, 3, 1.0, 0.0, cv::BORDER_REPLICATE);
  cv::Sobel(smoothed, gy_buffer, CV_32F, 0, 1, 3, 1.0, 0.0, cv::BORDER_REPLICATE);
  const cv::Mat gx = gx_buffer, gy = gy_buffer;
  ColorGradients out;
  out.magnitude.create(bgr.size(), CV_32F);
  out.orientation.create(bgr.size(), CV_8U);
  const float threshold_sq =
      static_cast<float>(options.magnitude_threshold * options.magnitude_threshold);
#pragma omp parallel for schedule(static) if (bgr.rows * bgr.cols > 40000)
  for (int v = 0; v < bgr.rows; ++v) {
    const cv::Vec3f* x = gx.ptr<cv::Vec3f>(v);
    const cv::Vec3f* y = gy.ptr<cv::Vec3f>(v);
    float* mag = out.magnitude.ptr<float>(v);
    uint8_t* ori = out.orientation.ptr<uint8_t>(v);
    for (int u = 0; u < bgr.cols; ++u) {
      int best = 0;
      float best_sq = -1.0f;
      for (int c = 0; c < 3; ++c) {
        const float sq = x[u][c] * x[u][c] + y[u][c] * y[u][c];
        if (sq > best_sq) {
          best_sq = sq;
          best = c;
        }
      }
      mag[u] = std::sqrt(best_sq);
      ori[u] = (best_sq >= threshold_sq && best_sq > 0) ? QuantizeGradient(x[u][best], y[u][best])
                                                         : kInvalidBin;
    }
  }
  return out;
}

cv::Mat DepthEdges(const cv::Mat& depth, double threshold, double reference_depth) {
  CASCADE_CHECK(depth.type() == CV_32F, "DepthEdges needs a CV_32F depth image");
  const int rows = depth.rows, cols = depth.cols;
  cv::Mat edges(rows, cols, CV_8U, cv::Scalar(0));
  const double threshold_sq = threshold * threshold;
  const double inv_ref = reference_depth > 0 ? 1.0 / reference_depth : 0.0;
#pragma omp parallel for schedule(static) if (rows * cols > 40000)
  for (int v = 0; v < rows; ++v) {
    uint8_t* e = edges.ptr<uint8_t>(v);
    const float* rows3[3] = {depth.ptr<float>(std::max(v - 1, 0)), depth.ptr<float>(v),
                             depth.ptr<float>(std::min(v + 1, rows - 1))};
    for (int u = 0; u < cols; ++u) {
      if (!(rows3[1][u] > 0)) continue;
      const int xs[3] = {std::max(u - 1, 0), u, std::min(u + 1, cols - 1)};
      float z[3][3];
      bool hole = false;
      for (int j = 0; j < 3; ++j) {
        for (int i = 0; i < 3; ++i) {
          z[j][i] = rows3[j][xs[i]];
          if (!(z[j][i] > 0)) hole = true;
        }
      }
      if (hole) {
        e[u] = 255;
        continue;
      }
      const double gx = ((z[0][2] - z[0][0]) + 2 * (z[1][2] - z[1][0]) + (z[2][2] - z[2][0])) / 4.0;
      const double gy = ((z[2][0] - z[0][0]) + 2 * (z[2][1] - z[0][1]) + (z[2][2] - z[0][2])) / 4.0;
      const double scale = std::max(1.0, rows3[1][u] * inv_ref);
      if (gx * gx + gy * gy > threshold_sq * scale * scale) e[u] = 255;
    }
  }
  return edges;
}

cv::Mat BgrToHsv(const cv::Mat& bgr) {
  CASCADE_CHECK(bgr.type() == CV_8UC3, "BgrToHsv needs a CV_8UC3 image");
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  return hsv;
}

}  // namespace cascade

#include "core/image_ops.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"

namespace cascade {

void NormalEstimationOptions::Check() const {
  CASCADE_INPUT_CHECK(radius >= 1 && radius <= 10,
                      "normals.radius must be in [1, 10] pixels (got " << radius << ")");
  CASCADE_INPUT_CHECK(max_depth_difference > 0, "normals.max_depth_difference must be > 0 mm (got "
                                                    << max_depth_difference << ")");
  CASCADE_INPUT_CHECK(min_valid >= 3, "normals.min_valid must be >= 3 (got " << min_valid << ")");
}

void GradientOptions::Check() const {
  CASCADE_INPUT_CHECK(magnitude_threshold >= 0, "gradients.magnitude_threshold must be >= 0 (got "
                                                    << magnitude_threshold << ")");
  CASCADE_INPUT_CHECK(
      blur_size >= 0 && (blur_size <= 1 || blur_size % 2 == 1),
      "gradients.blur_size must be 0, 1 or an odd kernel size (got " << blur_size << ")");
}

namespace {

// The normal of the surface z(u, v) fitted at pixel (u, v) with depth gradient (a, b) = (dz/du,
// dz/dv) and fitted depth z, facing the camera; false when degenerate.
inline bool NormalFromFit(double a, double b, double z, int u, int v, double fx, double fy,
                          double cx, double cy, cv::Vec3f* out) {
  if (!(z > 0)) return false;
  const double xu = u - cx, yv = v - cy;
  // Tangents of X(u, v) = ((u - cx) z / fx, (v - cy) z / fy, z).
  const double tu0 = (z + xu * a) / fx, tu1 = yv * a / fy, tu2 = a;
  const double tv0 = xu * b / fx, tv1 = (z + yv * b) / fy, tv2 = b;
  double nx = tu1 * tv2 - tu2 * tv1;
  double ny = tu2 * tv0 - tu0 * tv2;
  double nz = tu0 * tv1 - tu1 * tv0;
  const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
  if (!(len > 0)) return false;
  double sign = 1.0 / len;
  // Face the camera: n . p < 0 for the surface point p.
  if (nx * xu / fx + ny * yv / fy + nz > 0) sign = -sign;
  *out = cv::Vec3f(static_cast<float>(nx * sign), static_cast<float>(ny * sign),
                   static_cast<float>(nz * sign));
  return true;
}

// The guarded least-squares fit at one pixel over its clipped neighbourhood.
inline void FitNormalAt(const cv::Mat& depth, int u, int v, int r, float max_diff, int min_valid,
                        double fx, double fy, double cx, double cy, cv::Vec3f* out) {
  const int rows = depth.rows, cols = depth.cols;
  const float z0 = depth.ptr<float>(v)[u];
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
  if (n < min_valid) return;
  // Centred normal equations for (a, b).
  const double cuu = suu - su * su / n, cvv = svv - sv * sv / n, cuv = suv - su * sv / n;
  const double cuz = suz - su * sz / n, cvz = svz - sv * sz / n;
  const double det = cuu * cvv - cuv * cuv;
  if (!(det > 1e-9)) return;
  const double a = (cuz * cvv - cvz * cuv) / det;    // dz/du
  const double b = (cvz * cuu - cuz * cuv) / det;    // dz/dv
  const double z = z0 + (sz - a * su - b * sv) / n;  // fitted depth at the pixel
  NormalFromFit(a, b, z, u, v, fx, fy, cx, cy, out);
}

}  // namespace

cv::Mat EstimateNormals(const cv::Mat& depth, const Camera& camera,
                        const NormalEstimationOptions& options) {
  CASCADE_CHECK(depth.type() == CV_32F, "EstimateNormals needs a CV_32F depth image");
  const int rows = depth.rows, cols = depth.cols, r = options.radius, side = 2 * r + 1;
  const double fx = camera.fx(), fy = camera.fy(), cx = camera.cx(), cy = camera.cy();
  const float max_diff = static_cast<float>(options.max_depth_difference);
  cv::Mat normals(rows, cols, CV_32FC3, cv::Scalar::all(0));
  if (rows == 0 || cols == 0) return normals;
  // Where the whole neighbourhood lies inside the image, is valid and within max_diff of the
  // centre, the guard drops no neighbour: the fit's sums are then box filters (du and dv sum to
  // zero, their squares to a constant), a = sum(du z) / S, b = sum(dv z) / S and the fitted depth
  // is the mean. Every other pixel gets the per-pixel fit.
  const bool fast = side * side >= options.min_valid && rows > 2 * r && cols > 2 * r;
  cv::Mat z_min, z_max, sum_uz, sum_vz, mean_z;
  if (fast) {
    const cv::Mat box = cv::Mat::ones(side, side, CV_8U);
    cv::erode(depth, z_min, box, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
    cv::dilate(depth, z_max, box, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
    cv::Mat ramp(1, side, CV_32F), ones(1, side, CV_32F, cv::Scalar(1.0f));
    for (int i = 0; i < side; ++i) ramp.at<float>(i) = static_cast<float>(i - r);
    // cv::sepFilter2D correlates: out(u) = sum_i kernel(i) in(u + i - r).
    cv::sepFilter2D(depth, sum_uz, CV_32F, ramp, ones, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
    cv::sepFilter2D(depth, sum_vz, CV_32F, ones, ramp, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
    cv::boxFilter(depth, mean_z, CV_32F, cv::Size(side, side), cv::Point(-1, -1), true,
                  cv::BORDER_REPLICATE);
  }
  // sum over the square of du^2 (= that of dv^2).
  const double s2 = static_cast<double>(side) * r * (r + 1) * side / 3.0;
#pragma omp parallel for schedule(static) if (rows * cols > 40000)
  for (int v = 0; v < rows; ++v) {
    const float* drow = depth.ptr<float>(v);
    cv::Vec3f* nrow = normals.ptr<cv::Vec3f>(v);
    const bool interior_row = fast && v >= r && v < rows - r;
    const float* lo = interior_row ? z_min.ptr<float>(v) : nullptr;
    const float* hi = interior_row ? z_max.ptr<float>(v) : nullptr;
    const float* suz = interior_row ? sum_uz.ptr<float>(v) : nullptr;
    const float* svz = interior_row ? sum_vz.ptr<float>(v) : nullptr;
    const float* mz = interior_row ? mean_z.ptr<float>(v) : nullptr;
    for (int u = 0; u < cols; ++u) {
      const float z0 = drow[u];
      if (!(z0 > 0)) continue;
      if (interior_row && u >= r && u < cols - r && lo[u] > 0 && hi[u] - z0 <= max_diff &&
          z0 - lo[u] <= max_diff) {
        NormalFromFit(suz[u] / s2, svz[u] / s2, mz[u], u, v, fx, fy, cx, cy, &nrow[u]);
      } else {
        FitNormalAt(depth, u, v, r, max_diff, options.min_valid, fx, fy, cx, cy, &nrow[u]);
      }
    }
  }
  return normals;
}

namespace {

// The octant of a normal's orientation around the optical axis (the angle of its (x, y)
// component in [0, 2 pi), 45 degree sectors starting at +x), found without trigonometry: the
// quadrant, then the sign of y' - x' in that quadrant's frame. *w and *u are min and max of
// |x'| and |y'|, so the angle from the nearest multiple of 90 degrees is atan(w / u). A normal
// along the optical axis has no orientation; it goes to bin 0 with w = u = 0.
inline uint8_t NormalOctant(float nx, float ny, float* w, float* u) {
  float x, y;
  int quadrant;
  if (ny >= 0 && nx > 0) {
    quadrant = 0, x = nx, y = ny;
  } else if (ny > 0) {  // nx <= 0
    quadrant = 1, x = ny, y = -nx;
  } else if (nx < 0) {  // ny <= 0
    quadrant = 2, x = -nx, y = -ny;
  } else if (ny < 0) {  // nx >= 0
    quadrant = 3, x = -ny, y = nx;
  } else {
    *w = *u = 0;
    return 0;
  }
  const bool upper = y >= x;
  *w = upper ? x : y;
  *u = upper ? y : x;
  return static_cast<uint8_t>(2 * quadrant + (upper ? 1 : 0));
}

// Tangents of the multi-probe margin m: tan m and tan(45 deg - m).
struct MarginTangents {
  explicit MarginTangents(double margin)
      : enabled(margin > 0),
        low(margin >= M_PI / 2 ? std::numeric_limits<float>::infinity()
                               : static_cast<float>(std::tan(margin))),
        high(static_cast<float>(std::tan(std::max(M_PI / 4 - margin, -M_PI / 4)))) {}
  bool enabled;
  float low, high;
};

// The neighbouring bin of a normal in octant `bin` (valid) with min / max coordinates w, u
// (NormalOctant) when its orientation lies within the margin of the boundary to it, else
// kInvalidBin. In an even octant the offset from the bin's lower boundary is atan(w / u), in an
// odd one 45 degrees minus that.
inline uint8_t NeighbourOfOctant(uint8_t bin, float w, float u, const MarginTangents& m) {
  if (!m.enabled) return kInvalidBin;
  const uint8_t lower = static_cast<uint8_t>((bin + kNumOrientationBins - 1) % kNumOrientationBins);
  const uint8_t upper = static_cast<uint8_t>((bin + 1) % kNumOrientationBins);
  if (u == 0) return lower;  // along the optical axis: at the lower boundary of bin 0
  // atan(w / u) below m, and above 45 degrees - m.
  const bool near_axis = w<u * m.low, near_diagonal = w> u * m.high;
  // The lower boundary is tested first, as NeighbourOfAngle does.
  if (bin % 2 == 0) return near_axis ? lower : near_diagonal ? upper : kInvalidBin;
  return near_diagonal ? lower : near_axis ? upper : kInvalidBin;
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

void TurnNormalsToRays(const Camera& camera, cv::Mat* normals) {
  CASCADE_CHECK(normals->type() == CV_32FC3, "TurnNormalsToRays needs a CV_32FC3 image");
  const double fx = camera.fx(), fy = camera.fy(), cx = camera.cx(), cy = camera.cy();
#pragma omp parallel for schedule(static) if (normals->rows * normals->cols > 40000)
  for (int v = 0; v < normals->rows; ++v) {
    cv::Vec3f* row = normals->ptr<cv::Vec3f>(v);
    const float y = static_cast<float>((v - cy) / fy);
    for (int u = 0; u < normals->cols; ++u) {
      cv::Vec3f& n = row[u];
      if (n[0] == 0 && n[1] == 0 && n[2] == 0) continue;
      const float x = static_cast<float>((u - cx) / fx);
      const float inv = 1.0f / std::sqrt(x * x + y * y + 1.0f);
      const float dx = x * inv, dy = y * inv, dz = inv;
      // Rodrigues for the rotation taking d onto z: n + w x n + w x (w x n) / (1 + d.z), with
      // w = d x z = (dy, -dx, 0).
      const float wx = dy, wy = -dx;
      const float cx1 = wy * n[2], cy1 = -wx * n[2], cz1 = wx * n[1] - wy * n[0];
      const float cx2 = wy * cz1, cy2 = -wx * cz1, cz2 = wx * cy1 - wy * cx1;
      const float k = 1.0f / (1.0f + dz);
      n = cv::Vec3f(n[0] + cx1 + k * cx2, n[1] + cy1 + k * cy2, n[2] + cz1 + k * cz2);
    }
  }
}

uint8_t QuantizeNormal(float nx, float ny, float nz) {
  if (nx == 0 && ny == 0 && nz == 0) return kInvalidBin;
  float w, u;
  return NormalOctant(nx, ny, &w, &u);
}

uint8_t NeighbourNormalBin(float nx, float ny, float nz, double margin) {
  if (nx == 0 && ny == 0 && nz == 0) return kInvalidBin;
  float w, u;
  const uint8_t bin = NormalOctant(nx, ny, &w, &u);
  return NeighbourOfOctant(bin, w, u, MarginTangents(margin));
}

uint8_t NormalTurn(float nx, float ny, float nz) {
  if (nx == 0 && ny == 0 && nz == 0) return 0;
  double angle = std::atan2(static_cast<double>(ny), static_cast<double>(nx));
  if (angle < 0) angle += 2 * M_PI;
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
  const MarginTangents tangents(margin);
#pragma omp parallel for schedule(static) if (normals.rows * normals.cols > 40000)
  for (int v = 0; v < normals.rows; ++v) {
    const cv::Vec3f* n = normals.ptr<cv::Vec3f>(v);
    uint8_t* b = bins->ptr<uint8_t>(v);
    uint8_t* a = alt_bins->ptr<uint8_t>(v);
    for (int u = 0; u < normals.cols; ++u) {
      if (n[u][0] == 0 && n[u][1] == 0 && n[u][2] == 0) {
        b[u] = a[u] = kInvalidBin;
        continue;
      }
      float w, m;
      b[u] = NormalOctant(n[u][0], n[u][1], &w, &m);
      a[u] = NeighbourOfOctant(b[u], w, m, tangents);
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

namespace {

// The orientation bin of a gradient without trigonometry: folded into [0, pi) (the sign of the
// contrast is ignored), the half-plane, then the tangent of the angle within it against
// tan(22.5), tan(45) and tan(67.5 degrees). (0, 0) goes to bin 0.
template <typename T>
inline uint8_t GradientBin(T gx, T gy) {
  if (gy < 0 || (gy == 0 && gx < 0)) {
    gx = -gx;
    gy = -gy;
  }
  int half = 0;
  float x = static_cast<float>(gx), y = static_cast<float>(gy);
  if (!(gx > 0)) {
    if (!(gy > 0)) return 0;
    half = 1;
    x = static_cast<float>(gy);
    y = static_cast<float>(-gx);
  }
  constexpr float kTan22 = 0.41421356237f, kTan67 = 2.41421356237f;
  const int sub = y < x * kTan22 ? 0 : y < x ? 1 : y < x * kTan67 ? 2 : 3;
  return static_cast<uint8_t>(4 * half + sub);
}

// Per pixel the channel of the largest Sobel magnitude: its orientation bin (kInvalidBin below
// the threshold) and, when `magnitude` is given, its magnitude.
void GradientsOfColor(const cv::Mat& bgr, const GradientOptions& options, cv::Mat* orientation,
                      cv::Mat* magnitude) {
  CASCADE_CHECK(bgr.type() == CV_8UC3, "ComputeColorGradients needs a CV_8UC3 image");
  // The blur goes into a buffer of its own: `smoothed = bgr` would share the caller's pixels and
  // GaussianBlur would then overwrite the input image. The intermediate images are kept per
  // thread between calls: fresh allocations of a VGA frame's size are fresh pages (page faults
  // and zeroing) on every frame. 16-bit Sobel responses of 8-bit channels are exact (|g| <= 1020).
  thread_local cv::Mat blurred, gx_buffer, gy_buffer;
  cv::Mat smoothed;
  if (options.blur_size > 1) {
    cv::GaussianBlur(bgr, blurred, cv::Size(options.blur_size, options.blur_size), 0, 0,
                     cv::BORDER_REPLICATE);
    smoothed = blurred;
  } else {
    smoothed = bgr;
  }
  cv::Sobel(smoothed, gx_buffer, CV_16S, 1, 0, 3, 1.0, 0.0, cv::BORDER_REPLICATE);
  cv::Sobel(smoothed, gy_buffer, CV_16S, 0, 1, 3, 1.0, 0.0, cv::BORDER_REPLICATE);
  const cv::Mat gx = gx_buffer, gy = gy_buffer;
  orientation->create(bgr.size(), CV_8U);
  if (magnitude != nullptr) magnitude->create(bgr.size(), CV_32F);
  // Squared magnitudes are integers; the threshold compares with the least integer above it.
  const double t = options.magnitude_threshold;
  const int threshold_sq = std::max(1, static_cast<int>(std::ceil(t * t)));
#pragma omp parallel for schedule(static) if (bgr.rows * bgr.cols > 40000)
  for (int v = 0; v < bgr.rows; ++v) {
    const int16_t* x = gx.ptr<int16_t>(v);
    const int16_t* y = gy.ptr<int16_t>(v);
    float* mag = magnitude != nullptr ? magnitude->ptr<float>(v) : nullptr;
    uint8_t* ori = orientation->ptr<uint8_t>(v);
    for (int u = 0; u < bgr.cols; ++u) {
      const int16_t* xu = x + 3 * u;
      const int16_t* yu = y + 3 * u;
      int best = 0, best_sq = -1;
      for (int c = 0; c < 3; ++c) {
        const int sq = xu[c] * xu[c] + yu[c] * yu[c];
        if (sq > best_sq) {
          best_sq = sq;
          best = c;
        }
      }
      if (mag != nullptr) mag[u] = std::sqrt(static_cast<float>(best_sq));
      ori[u] = best_sq >= threshold_sq ? GradientBin<int>(xu[best], yu[best]) : kInvalidBin;
    }
  }
}

}  // namespace

uint8_t QuantizeGradient(float gx, float gy) { return GradientBin<float>(gx, gy); }

ColorGradients ComputeColorGradients(const cv::Mat& bgr, const GradientOptions& options) {
  ColorGradients out;
  GradientsOfColor(bgr, options, &out.orientation, &out.magnitude);
  return out;
}

cv::Mat ColorGradientBins(const cv::Mat& bgr, const GradientOptions& options) {
  cv::Mat orientation;
  GradientsOfColor(bgr, options, &orientation, nullptr);
  return orientation;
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

double BoxIoU(const cv::Rect& a, const cv::Rect& b) {
  if (a.empty() || b.empty()) return 0.0;
  const double inter = static_cast<double>((a & b).area());
  const double uni = static_cast<double>(a.area()) + static_cast<double>(b.area()) - inter;
  return uni > 0 ? inter / uni : 0.0;
}

}  // namespace cascade

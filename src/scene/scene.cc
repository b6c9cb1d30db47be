#include "scene/scene.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"

namespace cascade {

void ScaleOptions::Check() const {
  CASCADE_INPUT_CHECK(num_larger >= 0 && num_larger <= 20,
                      "scales.num_larger must be in [0, 20] (got " << num_larger << ")");
  CASCADE_INPUT_CHECK(num_smaller >= 0 && num_smaller <= 20,
                      "scales.num_smaller must be in [0, 20] (got " << num_smaller << ")");
  CASCADE_INPUT_CHECK(factor > 1.01 && factor <= 2,
                      "scales.factor must be in (1.01, 2] (got " << factor << ")");
  CASCADE_INPUT_CHECK(min_depth > 0 && max_depth > min_depth,
                      "scales.min_depth and scales.max_depth must satisfy 0 < min < max (got "
                          << min_depth << ", " << max_depth << ")");
  CASCADE_INPUT_CHECK(min_window >= 8,
                      "scales.min_window must be >= 8 px (got " << min_window << ")");
  CASCADE_INPUT_CHECK(step >= 1 && step <= 54,
                      "scales.step must be in [1, 54] px (got " << step << ")");
  CASCADE_INPUT_CHECK(min_step >= 1 && min_step <= 54,
                      "scales.min_step must be in [1, 54] px (got " << min_step << ")");
  CASCADE_INPUT_CHECK(border_overhang >= 0 && border_overhang <= 0.5,
                      "scales.border_overhang must be in [0, 0.5] (got " << border_overhang << ")");
}

double FocalRatio(const Camera& frame, const Camera& templates) {
  return 0.5 * (frame.fx() / templates.fx() + frame.fy() / templates.fy());
}

namespace {

// Percentile of the valid depths (sampled on a grid for speed).
std::pair<double, double> DepthRange(const cv::Mat& depth) {
  std::vector<float> values;
  for (int y = 0; y < depth.rows; y += 4) {
    const float* row = depth.ptr<float>(y);
    for (int x = 0; x < depth.cols; x += 4)
      if (row[x] > 0) values.push_back(row[x]);
  }
  if (values.size() < 10) return {0, 0};
  std::sort(values.begin(), values.end());
  return {values[values.size() / 100], values[values.size() * 99 / 100]};
}

}  // namespace

std::vector<double> ScanScales(const ScaleOptions& o, const RgbdFrame& frame, int template_size,
                               const std::vector<double>& z_t) {
  const double max_scale =
      std::min(frame.camera.width, frame.camera.height) / static_cast<double>(template_size);
  const double min_scale = o.min_window / template_size;
  std::vector<double> scales;
  if (!o.auto_range) {
    for (int k = -o.num_smaller; k <= o.num_larger; ++k) scales.push_back(std::pow(o.factor, k));
  } else {
    double lo = o.min_depth, hi = o.max_depth;
    if (frame.HasDepth()) {
      const auto [d_lo, d_hi] = DepthRange(frame.depth);
      if (d_hi > 0) {
        lo = std::max(lo, d_lo);
        hi = std::min(hi, d_hi);
      }
    }
    if (hi < lo) std::swap(lo, hi);
    const double sqrt_f = std::sqrt(o.factor);
    std::map<int, bool> ks;
    for (const double z : z_t) {
      // Scale s covers distances [z / sqrt f, z sqrt f] with z = Z_t / s.
      const double s_lo = z / (hi * sqrt_f), s_hi = z * sqrt_f / lo;
      const int k_lo = static_cast<int>(std::ceil(std::log(s_lo) / std::log(o.factor) - 0.5));
      const int k_hi = static_cast<int>(std::floor(std::log(s_hi) / std::log(o.factor) + 0.5));
      for (int i = k_lo; i <= k_hi; ++i) ks[i] = true;
    }
    for (const auto& [k, unused] : ks) scales.push_back(std::pow(o.factor, k));
  }
  std::vector<double> out;
  for (double s : scales)
    if (s >= min_scale - 1e-9 && s <= max_scale + 1e-9) out.push_back(s);
  return out;
}

int WindowStep(const ScaleOptions& options, double s) {
  return std::max(options.min_step, static_cast<int>(std::lround(options.step * s)));
}

int SpreadFor(const ScaleOptions& options, int neighbourhood, double s) {
  return std::max(SpreadSizeForScale(neighbourhood, s), WindowStep(options, s) | 1);
}

std::vector<ScanLevel> ScanLevels(const ScaleOptions& options, const std::vector<double>& scales,
                                  int template_size, int neighbourhood) {
  std::vector<ScanLevel> levels;
  for (const double s : scales) {
    const int side = static_cast<int>(std::lround(template_size * s));
    const int step = WindowStep(options, s);
    const int overhang = static_cast<int>(std::floor(options.border_overhang * side / step)) * step;
    levels.push_back({s, side, step, SpreadFor(options, neighbourhood, s), overhang});
  }
  return levels;
}

namespace {

// One byte per pixel, 1 << bin (0 for kInvalidBin).
cv::Mat OrientationBits(const cv::Mat& bins) {
  CASCADE_CHECK(bins.type() == CV_8U, "orientation bins must be CV_8U");
  cv::Mat bits(bins.size(), CV_8U);
  for (int y = 0; y < bins.rows; ++y) {
    const uint8_t* src = bins.ptr<uint8_t>(y);
    uint8_t* dst = bits.ptr<uint8_t>(y);
    for (int x = 0; x < bins.cols; ++x)
      dst[x] = src[x] < 8 ? static_cast<uint8_t>(1u << src[x]) : 0;
  }
  return bits;
}

// OR of n elements spaced `stride` apart over the window [i - r, i + r] clipped to [0, n):
// `lines` lines of `width` contiguous bytes (a row is one element of width `width` for the
// vertical pass, a pixel one of width 1 for the horizontal one). Runs of length L = 1, 2, 4, ...
// are OR-ed by doubling until 2L > 2r + 1; a window is then the OR of two runs, one from each
// end (windows shorter than L at the border are OR-ed element by element).
void SpreadLine(const uint8_t* src, int n, int width, int r, uint8_t* out, uint8_t* buf_a,
                uint8_t* buf_b) {
  const int t = 2 * r + 1;
  const size_t stride = static_cast<size_t>(width);
  std::copy(src, src + n * stride, buf_a);
  const uint8_t* run = buf_a;
  int length = 1;
  while (2 * length <= t && length < n) {
    uint8_t* next = run == buf_a ? buf_b : buf_a;
    const size_t shifted = static_cast<size_t>(n - length) * stride;
    const uint8_t* __restrict lo = run;
    const uint8_t* __restrict hi = run + length * stride;
    uint8_t* __restrict dst = next;
    for (size_t k = 0; k < shifted; ++k) dst[k] = lo[k] | hi[k];
    std::copy(run + shifted, run + n * stride, next + shifted);  // runs clipped at the end
    run = next;
    length *= 2;
  }
  for (int i = 0; i < n; ++i) {
    const int a = std::max(0, i - r), b = std::min(n - 1, i + r);
    uint8_t* __restrict dst = out + i * stride;
    if (b - a + 1 >= length) {
      const uint8_t* __restrict first = run + a * stride;
      const uint8_t* __restrict last = run + (b - length + 1) * stride;
      for (int k = 0; k < width; ++k) dst[k] = first[k] | last[k];
    } else {
      std::fill(dst, dst + width, 0);
      for (int j = a; j <= b; ++j) {
        const uint8_t* __restrict s = src + j * stride;
        for (int k = 0; k < width; ++k) dst[k] |= s[k];
      }
    }
  }
}

// The t x t OR spread of a bit image (CV_8U, t odd).
cv::Mat SpreadBits(const cv::Mat& bits, int t) {
  CASCADE_CHECK(t >= 1 && t % 2 == 1, "spread size must be odd");
  const int rows = bits.rows, cols = bits.cols, r = t / 2;
  if (r == 0 || rows == 0 || cols == 0) return bits.clone();
  const cv::Mat in = bits.isContinuous() ? bits : bits.clone();
  cv::Mat horizontal(bits.size(), CV_8U), out(bits.size(), CV_8U);
  std::vector<uint8_t> a(std::max(rows, cols) * static_cast<size_t>(cols)), b(a.size());
  for (int y = 0; y < rows; ++y)
    SpreadLine(in.ptr<uint8_t>(y), cols, 1, r, horizontal.ptr<uint8_t>(y), a.data(), b.data());
  SpreadLine(horizontal.ptr<uint8_t>(), rows, cols, r, out.ptr<uint8_t>(), a.data(), b.data());
  return out;
}

}  // namespace

cv::Mat SpreadOrientations(const cv::Mat& bins, int t) {
  CASCADE_CHECK(t >= 1 && t % 2 == 1, "spread size must be odd");
  return SpreadBits(OrientationBits(bins), t);
}

int SpreadSizeForScale(int neighbourhood, double scale) {
  int t = static_cast<int>(std::lround(neighbourhood * scale));
  if (t % 2 == 0) ++t;
  return std::max(1, t);
}

const cv::Mat& SceneFeatures::SpreadNormals(int t) const {
  for (size_t i = 0; i < spread_sizes.size(); ++i)
    if (spread_sizes[i] == t) return spread_normals[i];
  CASCADE_CHECK(false, "no spread image of size " << t);
}

const cv::Mat& SceneFeatures::SpreadGradients(int t) const {
  for (size_t i = 0; i < spread_sizes.size(); ++i)
    if (spread_sizes[i] == t) return spread_gradients[i];
  CASCADE_CHECK(false, "no spread image of size " << t);
}

const cv::Mat& SceneFeatures::SpreadEdges(int t) const {
  static const cv::Mat kEmpty;
  if (spread_edges.size() != spread_sizes.size()) return kEmpty;
  for (size_t i = 0; i < spread_sizes.size(); ++i)
    if (spread_sizes[i] == t) return spread_edges[i];
  CASCADE_CHECK(false, "no spread image of size " << t);
}

void AddSilhouetteEdges(const cv::Mat& depth, double threshold, double reference_depth,
                        SceneFeatures* scene) {
  const cv::Mat edges = DepthEdges(depth, threshold, reference_depth);
  scene->spread_edges.resize(scene->spread_sizes.size());
#pragma omp parallel for schedule(dynamic)
  for (int i = 0; i < static_cast<int>(scene->spread_sizes.size()); ++i) {
    const int t = scene->spread_sizes[i];
    cv::dilate(edges, scene->spread_edges[i], cv::Mat::ones(t, t, CV_8U));
  }
}

SceneFeatures ComputeSceneFeatures(const RgbdFrame& frame, const NormalEstimationOptions& normals,
                                   const GradientOptions& gradients,
                                   const std::vector<int>& spread_sizes, double normal_probe_margin,
                                   bool normals_along_rays) {
  SceneFeatures f;
  f.camera = frame.camera;
  f.depth = frame.depth.empty() ? cv::Mat(frame.rgb.size(), CV_32F, cv::Scalar(0)) : frame.depth;
  cv::Mat n = EstimateNormals(f.depth, frame.camera, normals);
  if (normals_along_rays) TurnNormalsToRays(frame.camera, &n);
  QuantizeNormals(n, normal_probe_margin, &f.normal_bins, &f.normal_alt_bins);
  f.gradient_bins = ColorGradientBins(frame.rgb, gradients);
  f.hsv = BgrToHsv(frame.rgb);
  std::vector<int> sizes = spread_sizes;
  std::sort(sizes.begin(), sizes.end());
  sizes.erase(std::unique(sizes.begin(), sizes.end()), sizes.end());
  f.spread_sizes = sizes;
  f.spread_normals.resize(sizes.size());
  f.spread_gradients.resize(sizes.size());
  const cv::Mat normal_bits = OrientationBits(f.normal_bins);
  const cv::Mat gradient_bits = OrientationBits(f.gradient_bins);
#pragma omp parallel for schedule(dynamic)
  for (int i = 0; i < static_cast<int>(2 * sizes.size()); ++i) {
    const int k = i / 2;
    if (i % 2 == 0) {
      f.spread_normals[k] = SpreadBits(normal_bits, sizes[k]);
    } else {
      f.spread_gradients[k] = SpreadBits(gradient_bits, sizes[k]);
    }
  }
  return f;
}

void SampleWindowGrid(const SceneFeatures& scene, const WindowPlacement& placement,
                      const std::vector<cv::Point>& grid_points, int grid_size,
                      std::vector<GridSample>* grid) {
  CASCADE_CHECK(static_cast<int>(grid_points.size()) == grid_size * grid_size,
                "SampleWindowGrid: " << grid_points.size() << " points for grid " << grid_size);
  int columns[256], rows[256];
  CASCADE_CHECK(grid_size <= 256, "SampleWindowGrid: grid " << grid_size << " too large");
  for (int i = 0; i < grid_size; ++i) {
    const cv::Point2d p = placement.Map(grid_points[i].x, grid_points[i * grid_size].y);
    columns[i] = static_cast<int>(std::lround(p.x));
    rows[i] = static_cast<int>(std::lround(p.y));
  }
  grid->resize(grid_points.size());
  GridSample* sample = grid->data();
  for (int r = 0; r < grid_size; ++r) {
    const int v = rows[r];
    const bool row_inside = v >= 0 && v < scene.depth.rows;
    const float* depth = row_inside ? scene.depth.ptr<float>(v) : nullptr;
    const uint8_t* bins = row_inside ? scene.normal_bins.ptr<uint8_t>(v) : nullptr;
    const uint8_t* alt_bins = row_inside ? scene.normal_alt_bins.ptr<uint8_t>(v) : nullptr;
    for (int c = 0; c < grid_size; ++c, ++sample) {
      const int u = columns[c];
      if (!row_inside || u < 0 || u >= scene.depth.cols) {
        *sample = GridSample();  // outside the image (a window over the border): invalid
        continue;
      }
      sample->depth = depth[u];
      sample->normal_bin = bins[u];
      sample->alt_normal_bin = alt_bins[u];
      sample->valid = sample->depth > 0 && sample->normal_bin != kInvalidBin;
      if (!sample->valid) sample->depth = 0;
    }
  }
}

}  // namespace cascade

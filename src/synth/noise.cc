// Kinect-v1-like sensor model applied to noiseless renders.
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "synth/internal/rng.h"
#include "synth/synth.h"

namespace cascade {

using synth_internal::Rng;

void NoiseOptions::Check() const {
  auto finite_nonneg = [](double x) { return std::isfinite(x) && x >= 0; };
  CASCADE_INPUT_CHECK(finite_nonneg(axial_a_mm),
                      "noise.axial_a_mm must be >= 0 mm, got " << axial_a_mm);
  CASCADE_INPUT_CHECK(finite_nonneg(axial_b_mm),
                      "noise.axial_b_mm must be >= 0 mm/m^2, got " << axial_b_mm);
  CASCADE_INPUT_CHECK(finite_nonneg(axial_z0_m),
                      "noise.axial_z0_m must be >= 0 m, got " << axial_z0_m);
  CASCADE_INPUT_CHECK(finite_nonneg(axial_grazing_mm),
                      "noise.axial_grazing_mm must be >= 0 mm, got " << axial_grazing_mm);
  CASCADE_INPUT_CHECK(finite_nonneg(lateral_sigma_px) && lateral_sigma_px <= 10,
                      "noise.lateral_sigma_px must be in [0, 10] px, got " << lateral_sigma_px);
  CASCADE_INPUT_CHECK(finite_nonneg(discontinuity_min_mm) && discontinuity_min_mm > 0,
                      "noise.discontinuity_min_mm must be > 0 mm, got " << discontinuity_min_mm);
  CASCADE_INPUT_CHECK(finite_nonneg(discontinuity_relative),
                      "noise.discontinuity_relative must be >= 0, got " << discontinuity_relative);
  CASCADE_INPUT_CHECK(edge_band_px >= 0 && edge_band_px <= 20,
                      "noise.edge_band_px must be in [0, 20] px, got " << edge_band_px);
  CASCADE_INPUT_CHECK(edge_dropout >= 0 && edge_dropout <= 1,
                      "noise.edge_dropout must be a probability in [0, 1], got " << edge_dropout);
  CASCADE_INPUT_CHECK(std::isfinite(projector_baseline_mm) && projector_baseline_mm > 0,
                      "noise.projector_baseline_mm must be > 0 mm, got " << projector_baseline_mm);
  CASCADE_INPUT_CHECK(std::isfinite(disparity_subpixel) && disparity_subpixel > 0,
                      "noise.disparity_subpixel must be > 0, got " << disparity_subpixel);
  CASCADE_INPUT_CHECK(
      std::isfinite(max_incidence_deg) && max_incidence_deg > 0,
      "noise.max_incidence_deg must be > 0 deg (>= 90 disables), got " << max_incidence_deg);
  CASCADE_INPUT_CHECK(dark_dropout >= 0 && dark_dropout <= 1,
                      "noise.dark_dropout must be a probability in [0, 1], got " << dark_dropout);
  CASCADE_INPUT_CHECK(std::isfinite(dark_value) && dark_value >= 0 && dark_value <= 255,
                      "noise.dark_value must be a grey value in [0, 255], got " << dark_value);
  CASCADE_INPUT_CHECK(
      random_dropout >= 0 && random_dropout <= 1,
      "noise.random_dropout must be a probability in [0, 1], got " << random_dropout);
  CASCADE_INPUT_CHECK(finite_nonneg(min_depth_mm) && max_depth_mm > min_depth_mm,
                      "noise.min_depth_mm / noise.max_depth_mm must satisfy 0 <= min < max, got "
                          << min_depth_mm << ", " << max_depth_mm);
  CASCADE_INPUT_CHECK(finite_nonneg(rgb_noise_sigma) && rgb_noise_sigma <= 100,
                      "noise.rgb_noise_sigma must be in [0, 100] levels, got " << rgb_noise_sigma);
  CASCADE_INPUT_CHECK(finite_nonneg(rgb_blur_sigma_px) && rgb_blur_sigma_px <= 10,
                      "noise.rgb_blur_sigma_px must be in [0, 10] px, got " << rgb_blur_sigma_px);
}

NoiseOptions NoiseOptions::Off() {
  NoiseOptions o;
  o.enabled = false;
  o.axial_a_mm = o.axial_b_mm = o.axial_grazing_mm = 0;
  o.lateral_sigma_px = 0;
  o.edge_dropout = 0;
  o.projector_shadow = false;
  o.quantize_disparity = false;
  o.max_incidence_deg = 90;
  o.random_dropout = 0;
  o.dark_dropout = 0;
  o.min_depth_mm = 0;
  o.max_depth_mm = 1e9;
  o.rgb_noise_sigma = 0;
  o.rgb_blur_sigma_px = 0;
  return o;
}

double AxialSigmaMm(const NoiseOptions& o, double z_mm, double incidence_rad) {
  const double z = z_mm * 1e-3;
  double sigma = o.axial_a_mm + o.axial_b_mm * (z - o.axial_z0_m) * (z - o.axial_z0_m);
  if (o.axial_grazing_mm > 0 && incidence_rad > 0) {
    const double t = std::min(incidence_rad, M_PI / 2 - 1e-3);
    sigma += o.axial_grazing_mm * std::pow(z, 1.5) * t * t / ((M_PI / 2 - t) * (M_PI / 2 - t));
  }
  return sigma;
}

cv::Mat DepthDiscontinuityBand(const cv::Mat& depth_mm, const NoiseOptions& o) {
  CASCADE_CHECK(depth_mm.type() == CV_32F, "depth must be CV_32F");
  cv::Mat edge = cv::Mat::zeros(depth_mm.size(), CV_8U);
  auto jump = [&](float a, float b) {
    if ((a > 0) != (b > 0)) return true;
    if (a <= 0) return false;
    return std::abs(a - b) >
           std::max(o.discontinuity_min_mm, o.discontinuity_relative * std::min(a, b));
  };
  for (int v = 0; v < depth_mm.rows; ++v) {
    const float* row = depth_mm.ptr<float>(v);
    const float* next = v + 1 < depth_mm.rows ? depth_mm.ptr<float>(v + 1) : nullptr;
    uint8_t* e = edge.ptr<uint8_t>(v);
    uint8_t* e_next = next ? edge.ptr<uint8_t>(v + 1) : nullptr;
    for (int u = 0; u < depth_mm.cols; ++u) {
      if (u + 1 < depth_mm.cols && jump(row[u], row[u + 1])) {
        if (row[u] > 0) e[u] = 255;
        if (row[u + 1] > 0) e[u + 1] = 255;
      }
      if (next && jump(row[u], next[u])) {
        if (row[u] > 0) e[u] = 255;
        if (next[u] > 0) e_next[u] = 255;
      }
    }
  }
  if (o.edge_band_px > 0) {
    const int k = 2 * o.edge_band_px + 1;
    cv::dilate(edge, edge, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
    edge.setTo(0, depth_mm <= 0);
  }
  return edge;
}

cv::Mat ProjectorShadowMask(const cv::Mat& depth_mm, const Camera& camera, double baseline_mm) {
  CASCADE_CHECK(depth_mm.type() == CV_32F, "depth must be CV_32F");
  cv::Mat shadow = cv::Mat::zeros(depth_mm.size(), CV_8U);
  const double fb = camera.fx() * baseline_mm;
  for (int v = 0; v < depth_mm.rows; ++v) {
    const float* row = depth_mm.ptr<float>(v);
    uint8_t* s = shadow.ptr<uint8_t>(v);
    // The projector column of pixel u is u - f b / z. Seen from the projector, the order
    // along a row is kept for mutually visible points; a point that projects to the right
    // of a point further right in the image is hidden behind it.
    double min_column = std::numeric_limits<double>::infinity();
    for (int u = depth_mm.cols - 1; u >= 0; --u) {
      if (row[u] <= 0) continue;
      const double column = u - fb / row[u];
      if (column > min_column) {
        s[u] = 255;
      } else {
        min_column = column;
      }
    }
  }
  return shadow;
}

cv::Mat SimulateSensorDepth(const cv::Mat& depth_mm, const cv::Mat& normals, const Camera& camera,
                            const NoiseOptions& o, uint64_t seed) {
  CASCADE_CHECK(depth_mm.type() == CV_32F, "depth must be CV_32F");
  CASCADE_CHECK(
      normals.empty() || (normals.type() == CV_32FC3 && normals.size() == depth_mm.size()),
      "normals must be CV_32FC3 of the depth's size");
  if (!o.enabled) return depth_mm.clone();
  const bool need_band = o.lateral_sigma_px > 0 || o.edge_dropout > 0;
  const cv::Mat band = need_band ? DepthDiscontinuityBand(depth_mm, o) : cv::Mat();
  const cv::Mat shadow = o.projector_shadow
                             ? ProjectorShadowMask(depth_mm, camera, o.projector_baseline_mm)
                             : cv::Mat();
  const double max_theta = o.max_incidence_deg * M_PI / 180.0;
  const double fb = camera.fx() * o.projector_baseline_mm;
  Rng rng(seed);
  cv::Mat out = cv::Mat::zeros(depth_mm.size(), CV_32F);
  const int w = depth_mm.cols, h = depth_mm.rows;
  for (int v = 0; v < h; ++v) {
    float* dst = out.ptr<float>(v);
    for (int u = 0; u < w; ++u) {
      float z = depth_mm.at<float>(v, u);
      if (z <= 0) continue;
      int su = u, sv = v;
      const bool in_band = need_band && band.at<uint8_t>(v, u);
      if (in_band && o.lateral_sigma_px > 0) {
        su = std::clamp(u + static_cast<int>(std::lround(o.lateral_sigma_px * rng.Normal())), 0,
                        w - 1);
        sv = std::clamp(v + static_cast<int>(std::lround(o.lateral_sigma_px * rng.Normal())), 0,
                        h - 1);
        z = depth_mm.at<float>(sv, su);
        if (z <= 0) continue;
      }
      double theta = 0;
      if (!normals.empty()) {
        const cv::Vec3f n = normals.at<cv::Vec3f>(sv, su);
        const Eigen::Vector3d ray =
            Eigen::Vector3d((su - camera.cx()) / camera.fx(), (sv - camera.cy()) / camera.fy(), 1.0)
                .normalized();
        const double c = std::abs(n[0] * ray.x() + n[1] * ray.y() + n[2] * ray.z());
        theta = std::acos(std::min(1.0, c));
      }
      if (o.max_incidence_deg < 90 && theta > max_theta) continue;
      double zn = z;
      const double sigma = AxialSigmaMm(o, z, theta);
      if (sigma > 0) zn += sigma * rng.Normal();
      if (o.quantize_disparity && zn > 0) {
        const double d = std::round(fb / zn * o.disparity_subpixel) / o.disparity_subpixel;
        zn = d > 0 ? fb / d : 0.0;
      }
      if (!shadow.empty() && shadow.at<uint8_t>(v, u)) continue;
      if (in_band && o.edge_dropout > 0 && rng.Uniform() < o.edge_dropout) continue;
      if (o.random_dropout > 0 && rng.Uniform() < o.random_dropout) continue;
      if (zn < o.min_depth_mm || zn > o.max_depth_mm) continue;
      dst[u] = static_cast<float>(zn);
    }
  }
  return out;
}

void DropDarkDepth(const cv::Mat& bgr, const NoiseOptions& o, uint64_t seed, cv::Mat* depth) {
  CASCADE_CHECK(depth && depth->type() == CV_32F, "depth must be CV_32F");
  CASCADE_CHECK(bgr.type() == CV_8UC3 && bgr.size() == depth->size(),
                "DropDarkDepth: colour must be CV_8UC3 of the depth's size");
  if (!o.enabled || o.dark_dropout <= 0) return;
  Rng rng(seed);
  for (int v = 0; v < depth->rows; ++v) {
    const cv::Vec3b* c = bgr.ptr<cv::Vec3b>(v);
    float* z = depth->ptr<float>(v);
    for (int u = 0; u < depth->cols; ++u) {
      if (z[u] <= 0) continue;
      const double grey = 0.114 * c[u][0] + 0.587 * c[u][1] + 0.299 * c[u][2];
      if (grey < o.dark_value && rng.Uniform() < o.dark_dropout) z[u] = 0.0f;
    }
  }
}

void SimulateSensorRgb(cv::Mat* bgr, const NoiseOptions& o, uint64_t seed) {
  CASCADE_CHECK(bgr && bgr->type() == CV_8UC3, "rgb must be CV_8UC3");
  if (!o.enabled) return;
  if (o.rgb_blur_sigma_px > 0) cv::GaussianBlur(*bgr, *bgr, cv::Size(0, 0), o.rgb_blur_sigma_px);
  if (o.rgb_noise_sigma > 0) {
    // OpenCV's generator is seeded explicitly, so the noise is a function of `seed`.
    cv::RNG rng(seed);
    cv::Mat noise(bgr->size(), CV_32FC3);
    rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(o.rgb_noise_sigma));
    cv::Mat f;
    bgr->convertTo(f, CV_32FC3);
    f += noise;
    f.convertTo(*bgr, CV_8UC3);
  }
}

}  // namespace cascade

#include "verify/verify.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"

namespace cascade {

void VerifyOptions::Check() const {
  CASCADE_INPUT_CHECK(
      silhouette_fraction >= 0 && silhouette_fraction <= 1,
      "verify.silhouette_fraction must be in [0, 1] (got " << silhouette_fraction << ")");
  CASCADE_INPUT_CHECK(silhouette_edge > 0,
                      "verify.silhouette_edge must be > 0 mm (got " << silhouette_edge << ")");
  CASCADE_INPUT_CHECK(theta_c > 0 && theta_c <= 1,
                      "verify.theta_c must be in (0, 1] (got " << theta_c << ")");
  CASCADE_INPUT_CHECK(neighbourhood >= 1 && neighbourhood % 2 == 1 && neighbourhood <= 31,
                      "verify.neighbourhood must be an odd number of pixels in [1, 31] (got "
                          << neighbourhood << ")");
  CASCADE_INPUT_CHECK(depth_k > 0 && depth_k < 1,
                      "verify.depth_k must be in (0, 1) (got " << depth_k << ")");
  CASCADE_INPUT_CHECK(scale_factor > 1,
                      "verify.scale_factor must be > 1 (got " << scale_factor << ")");
  CASCADE_INPUT_CHECK(hue_tolerance > 0 && hue_tolerance <= 90,
                      "verify.hue_tolerance must be in (0, 90] (got " << hue_tolerance << ")");
  CASCADE_INPUT_CHECK(min_saturation >= 0 && min_saturation <= 255,
                      "verify.min_saturation must be in [0, 255]");
  CASCADE_INPUT_CHECK(min_value >= 0 && min_value <= 255, "verify.min_value must be in [0, 255]");
  CASCADE_INPUT_CHECK(achromatic_light >= min_value && achromatic_light <= 256,
                      "verify.achromatic_light must be in [verify.min_value, 256] (got "
                          << achromatic_light << ", min_value " << min_value << ")");
}

void NmsOptions::Check() const {
  CASCADE_INPUT_CHECK(iou_threshold > 0 && iou_threshold <= 1,
                      "nms.iou_threshold must be in (0, 1] (got " << iou_threshold << ")");
  CASCADE_INPUT_CHECK(containment >= 0 && containment <= 1,
                      "nms.containment must be in [0, 1] (got " << containment << ")");
}

// ---------------------------------------------------------------------------------------
// Scene features

cv::Mat SpreadOrientations(const cv::Mat& bins, int t) {
  CASCADE_CHECK(bins.type() == CV_8U, "orientation bins must be CV_8U");
  CASCADE_CHECK(t >= 1 && t % 2 == 1, "spread size must be odd");
  const int rows = bins.rows, cols = bins.cols, r = t / 2;
  cv::Mat bits(bins.size(), CV_8U);
  for (int y = 0; y < rows; ++y) {
    const uint8_t* src = bins.ptr<uint8_t>(y);
    uint8_t* dst = bits.ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) dst[x] = src[x] < 8 ? static_cast<uint8_t>(1u << src[x]) : 0;
  }
  if (r == 0) return bits;
  // Separable OR: rows, then columns.
  cv::Mat horizontal(bins.size(), CV_8U);
  for (int y = 0; y < rows; ++y) {
    const uint8_t* src = bits.ptr<uint8_t>(y);
    uint8_t* dst = horizontal.ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      uint8_t v = 0;
      const int a = std::max(0, x - r), b = std::min(cols - 1, x + r);
      for (int k = a; k <= b; ++k) v |= src[k];
      dst[x] = v;
    }
  }
  cv::Mat out(bins.size(), CV_8U);
  for (int y = 0; y < rows; ++y) {
    uint8_t* dst = out.ptr<uint8_t>(y);
    std::fill(dst, dst + cols, 0);
    const int a = std::max(0, y - r), b = std::min(rows - 1, y + r);
    for (int k = a; k <= b; ++k) {
      const uint8_t* src = horizontal.ptr<uint8_t>(k);
      for (int x = 0; x < cols; ++x) dst[x] |= src[x];
    }
  }
  return out;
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
                                   const std::vector<int>& spread_sizes,
                                   double normal_probe_margin) {
  SceneFeatures f;
  f.camera = frame.camera;
  f.depth = frame.depth.empty() ? cv::Mat(frame.rgb.size(), CV_32F, cv::Scalar(0)) : frame.depth;
  const cv::Mat n = EstimateNormals(f.depth, frame.camera, normals);
  QuantizeNormals(n, normal_probe_margin, &f.normal_bins, &f.normal_alt_bins);
  f.gradient_bins = ComputeColorGradients(frame.rgb, gradients).orientation;
  f.hsv = BgrToHsv(frame.rgb);
  std::vector<int> sizes = spread_sizes;
  std::sort(sizes.begin(), sizes.end());
  sizes.erase(std::unique(sizes.begin(), sizes.end()), sizes.end());
  f.spread_sizes = sizes;
  f.spread_normals.resize(sizes.size());
  f.spread_gradients.resize(sizes.size());
#pragma omp parallel for schedule(dynamic)
  for (int i = 0; i < static_cast<int>(2 * sizes.size()); ++i) {
    const int k = i / 2;
    if (i % 2 == 0) {
      f.spread_normals[k] = SpreadOrientations(f.normal_bins, sizes[k]);
    } else {
      f.spread_gradients[k] = SpreadOrientations(f.gradient_bins, sizes[k]);
    }
  }
  return f;
}

// ---------------------------------------------------------------------------------------
// Verification

namespace {

struct MappedPoint {
  int u, v;
  bool inside;
};

inline MappedPoint MapPoint(const WindowPlacement& p, int tx, int ty, int cols, int rows) {
  const cv::Point2d q = p.Map(tx, ty);
  const int u = static_cast<int>(std::lround(q.x)), v = static_cast<int>(std::lround(q.y));
  return {u, v, u >= 0 && v >= 0 && u < cols && v < rows};
}

// MapPoint through per-axis tables: the candidates of one window share its placement, so the
// rounding is done once per window (for template coordinates inside the template) instead of twice
// per feature point. Same results as MapPoint.
class PlacementLut {
 public:
  static constexpr int kLutSize = 256;
  // `extent`: template coordinates [0, extent) are tabulated (the template's side; only those
  // are rounded, the rest take MapPoint).
  void Update(const WindowPlacement& p, int cols, int rows, int extent) {
    extent = std::clamp(extent, 0, kLutSize);
    if (valid_ && p.x0 == x0_ && p.y0 == y0_ && p.scale == scale_ && cols == cols_ &&
        rows == rows_ && extent <= extent_)
      return;
    extent_ = extent;
    for (int i = 0; i < extent; ++i) {
      const cv::Point2d q = p.Map(i, i);
      u_[i] = static_cast<int>(std::lround(q.x));
      v_[i] = static_cast<int>(std::lround(q.y));
    }
    x0_ = p.x0, y0_ = p.y0, scale_ = p.scale, cols_ = cols, rows_ = rows;
    valid_ = true;
  }
  MappedPoint Map(const WindowPlacement& p, int tx, int ty) const {
    if (tx < 0 || ty < 0 || tx >= extent_ || ty >= extent_)
      return MapPoint(p, tx, ty, cols_, rows_);
    const int u = u_[tx], v = v_[ty];
    return {u, v, u >= 0 && v >= 0 && u < cols_ && v < rows_};
  }

 private:
  bool valid_ = false;
  int x0_ = 0, y0_ = 0, cols_ = 0, rows_ = 0, extent_ = 0;
  double scale_ = 0;
  int u_[kLutSize], v_[kLutSize];
};

// Offsets of the neighbourhood probes of tests IV and V: the centre first, then a 3x3 pattern
// spanning the neighbourhood.
std::vector<cv::Point> ProbeOffsets(int t) {
  const int r = t / 2;
  std::vector<cv::Point> probes = {{0, 0}};
  if (r == 0) return probes;
  for (int dy : {-r, 0, r})
    for (int dx : {-r, 0, r})
      if (dx || dy) probes.push_back({dx, dy});
  return probes;
}

inline bool HueClose(int h1, int h2, double tolerance) {
  int d = std::abs(h1 - h2);
  d = std::min(d, 180 - d);
  return d < tolerance;
}

double Median(std::vector<float>& values) {
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  return values[mid];
}

}  // namespace

bool MedianWithin(const std::vector<float>& values, float lo, float hi) {
  const int n = static_cast<int>(values.size());
  if (n == 0) return false;
  int below = 0, above = 0;
  for (float d : values) {
    below += d < lo;
    above += d > hi;
  }
  // The median is element n / 2 of the sorted values (as Median() picks it).
  return below <= n / 2 && above <= n - 1 - n / 2;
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
    columns[i] = std::clamp(static_cast<int>(std::lround(p.x)), 0, scene.depth.cols - 1);
    rows[i] = std::clamp(static_cast<int>(std::lround(p.y)), 0, scene.depth.rows - 1);
  }
  grid->resize(grid_points.size());
  for (size_t g = 0; g < grid_points.size(); ++g) {
    const int u = columns[g % grid_size], v = rows[g / grid_size];
    GridSample& sample = (*grid)[g];
    sample.depth = scene.depth.at<float>(v, u);
    sample.normal_bin = scene.normal_bins.at<uint8_t>(v, u);
    sample.alt_normal_bin = scene.normal_alt_bins.at<uint8_t>(v, u);
    sample.valid = sample.depth > 0 && sample.normal_bin != kInvalidBin;
    if (!sample.valid) sample.depth = 0;
  }
}

VerifyResult VerifyCandidate(const SceneFeatures& scene, const Template& t, double diameter,
                             const WindowPlacement& placement, const VerifyOptions& options) {
  VerifyResult result;
  const int cols = scene.depth.cols, rows = scene.depth.rows;
  const int spread = placement.spread > 0
                         ? placement.spread
                         : SpreadSizeForScale(options.neighbourhood, placement.scale);
  const int n_normals = static_cast<int>(t.normal_features.size());
  const int n_gradients = static_cast<int>(t.gradient_features.size());
  if (n_normals == 0) {
    result.failed_test = 1;
    return result;
  }

  thread_local PlacementLut lut;
  lut.Update(placement, cols, rows,
             t.size.empty() ? PlacementLut::kLutSize : std::max(t.size.width, t.size.height));
  double sum = 0.0;
  int tests_run = 0;
  // Tests III and VI: the gradient (contour) features for which `match` holds at their frame
  // position (inside the frame), counted until more than allowed_misses have failed.
  auto count_gradient_matches = [&](int allowed_misses, auto match) {
    int matched = 0, missed = 0;
    for (int i = 0; i < n_gradients && missed <= allowed_misses; ++i) {
      const FeaturePoint& g = t.gradient_features[i];
      const MappedPoint m = lut.Map(placement, g.x, g.y);
      (m.inside && match(g, m)) ? ++matched : ++missed;
    }
    return std::pair<int, int>{matched, missed};
  };
  // Test III runs first. Whether a candidate passes does not depend on the order (it must pass
  // every test, and the score sums them all), only the cost does: on the cluttered frames of
  // bench_detect III rejects nearly every candidate that passes I and II, and it exits after 41
  // of its 100 points, while I always maps and reads all 100 normal features.
  // III: colour gradients.
  if (options.test_gradients && n_gradients > 0) {
    const cv::Mat& spread_g = scene.SpreadGradients(spread);
    const int needed = static_cast<int>(std::ceil(options.theta_c * n_gradients));
    const int allowed_misses = n_gradients - needed;
    const auto [matched, missed] = count_gradient_matches(
        allowed_misses, [&](const FeaturePoint& g, const MappedPoint& m) {
          return g.bin < 8 && (spread_g.at<uint8_t>(m.v, m.u) & (1u << g.bin));
        });
    if (missed > allowed_misses) {
      result.failed_test = 3;
      return result;
    }
    result.fractions[1] = static_cast<double>(matched) / n_gradients;
    sum += result.fractions[1];
    ++tests_run;
  }
  // Frame positions of the normal features (used by tests I, II, IV, V).
  thread_local std::vector<MappedPoint> mapped;
  mapped.resize(n_normals);
  for (int i = 0; i < n_normals; ++i)
    mapped[i] = lut.Map(placement, t.normal_features[i].x, t.normal_features[i].y);

  // I: the distance of the object centre, measured as the median over the normal features of the
  // scene depth minus the template's relief (d_t - Z_t), against Z_e = Z_t / s. The band test needs
  // no median: the median lies in [lo, hi] exactly when fewer than half of the values lie below lo
  // and fewer than half above hi. The median itself (the measured distance, and test IV's d_m) is
  // computed only for candidates that reach test IV.
  thread_local std::vector<float> distances;
  distances.clear();
  for (int i = 0; i < n_normals; ++i) {
    if (!mapped[i].inside) continue;
    const float d = scene.depth.at<float>(mapped[i].v, mapped[i].u);
    if (d > 0) distances.push_back(d - (t.normal_features[i].depth - static_cast<float>(t.z_t)));
  }
  const int needed_normals = static_cast<int>(std::ceil(options.theta_c * n_normals));
  const int n_distances = static_cast<int>(distances.size());
  if (n_distances < std::max(3, needed_normals / 2)) {
    result.failed_test = 1;
    return result;
  }
  if (options.test_size) {
    const double z_e = placement.ExpectedDistance(t.z_t);
    const double sqrt_f = std::sqrt(options.scale_factor);
    if (!MedianWithin(distances, static_cast<float>(z_e / sqrt_f),
                      static_cast<float>(z_e * sqrt_f))) {
      result.failed_test = 1;
      return result;
    }
  }
  bool have_median = false;
  auto measured = [&]() {
    if (!have_median) {
      result.measured_distance = Median(distances);
      have_median = true;
    }
    return result.measured_distance;
  };

  // II: normals.
  if (options.test_normals) {
    const cv::Mat& spread_n = scene.SpreadNormals(spread);
    const int allowed_misses = n_normals - needed_normals;
    int matched = 0, missed = 0;
    for (int i = 0; i < n_normals && missed <= allowed_misses; ++i) {
      const uint8_t bin = t.normal_features[i].bin;
      if (mapped[i].inside && bin < 8 &&
          (spread_n.at<uint8_t>(mapped[i].v, mapped[i].u) & (1u << bin))) {
        ++matched;
      } else {
        ++missed;
      }
    }
    if (missed > allowed_misses) {
      result.failed_test = 2;
      return result;
    }
    result.fractions[0] = static_cast<double>(matched) / n_normals;
    sum += result.fractions[0];
    ++tests_run;
  }
  // VI: silhouette on depth discontinuities.
  const cv::Mat& spread_e = scene.SpreadEdges(spread);
  if (options.test_silhouette && n_gradients > 0 && !spread_e.empty()) {
    const int needed = static_cast<int>(std::ceil(options.silhouette_fraction * n_gradients));
    const int allowed_misses = n_gradients - needed;
    const auto [matched, missed] =
        count_gradient_matches(allowed_misses, [&](const FeaturePoint&, const MappedPoint& m) {
          return spread_e.at<uint8_t>(m.v, m.u) != 0;
        });
    result.silhouette_fraction = static_cast<double>(matched) / n_gradients;
    if (missed > allowed_misses) {
      result.failed_test = 6;
      return result;
    }
  }
  const std::vector<cv::Point> probes = ProbeOffsets(spread);
  // IV: depth. d_i = scene depth - template depth; matched when some probe of the
  // neighbourhood has |d - d_m| < k D, d_m the median of the d_i.
  if (options.test_depth) {
    // d_i = (scene depth - relief) - Z_t over the same points as test I, so d_m is the measured
    // distance minus Z_t.
    const double d_m = measured() - t.z_t;
    const double tolerance = options.depth_k * diameter;
    const int allowed_misses = n_normals - needed_normals;
    int matched = 0, missed = 0;
    for (int i = 0; i < n_normals && missed <= allowed_misses; ++i) {
      bool ok = false;
      for (const cv::Point& o : probes) {
        const int u = mapped[i].u + o.x, v = mapped[i].v + o.y;
        if (u < 0 || v < 0 || u >= cols || v >= rows) continue;
        const float d = scene.depth.at<float>(v, u);
        if (d > 0 && std::abs(d - t.normal_features[i].depth - d_m) < tolerance) {
          ok = true;
          break;
        }
      }
      ok ? ++matched : ++missed;
    }
    if (missed > allowed_misses) {
      result.failed_test = 4;
      return result;
    }
    result.fractions[2] = static_cast<double>(matched) / n_normals;
    sum += result.fractions[2];
    ++tests_run;
  }
  // V: colour in HSV.
  if (options.test_color) {
    const int allowed_misses = n_normals - needed_normals;
    int matched = 0, missed = 0;
    for (int i = 0; i < n_normals && missed <= allowed_misses; ++i) {
      const cv::Vec3b& c = t.normal_features[i].hsv;
      const bool chromatic = c[1] >= options.min_saturation && c[2] >= options.min_value;
      // An achromatic point: the scene values (V) it must not meet, black against white.
      const bool dark = c[2] < options.min_value, light = c[2] >= options.achromatic_light;
      bool ok = false;
      for (const cv::Point& o : probes) {
        const int u = mapped[i].u + o.x, v = mapped[i].v + o.y;
        if (u < 0 || v < 0 || u >= cols || v >= rows) continue;
        const cv::Vec3b& s = scene.hsv.at<cv::Vec3b>(v, u);
        const bool scene_chromatic = s[1] >= options.min_saturation && s[2] >= options.min_value;
        if (chromatic ? (scene_chromatic && HueClose(c[0], s[0], options.hue_tolerance))
                      : (!scene_chromatic && !(dark && s[2] >= options.achromatic_light) &&
                         !(light && s[2] < options.min_value))) {
          ok = true;
          break;
        }
      }
      ok ? ++matched : ++missed;
    }
    if (missed > allowed_misses) {
      result.failed_test = 5;
      return result;
    }
    result.fractions[3] = static_cast<double>(matched) / n_normals;
    sum += result.fractions[3];
    ++tests_run;
  }
  measured();
  result.passed = true;
  result.score = tests_run > 0 ? sum / tests_run : 0.0;
  return result;
}

// ---------------------------------------------------------------------------------------
// NMS and pose

double BoxIoU(const cv::Rect& a, const cv::Rect& b) {
  const double inter = (a & b).area();
  const double uni = static_cast<double>(a.area()) + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

std::vector<Candidate> NonMaximaSuppression(std::vector<Candidate> candidates,
                                            const NmsOptions& options) {
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) {
                     if (a.nms_score != b.nms_score) return a.nms_score > b.nms_score;
                     return a.template_id < b.template_id;
                   });
  std::vector<Candidate> kept;
  std::vector<bool> removed(candidates.size(), false);
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (removed[i]) continue;
    kept.push_back(candidates[i]);
    for (size_t j = i + 1; j < candidates.size(); ++j) {
      if (removed[j]) continue;
      if (!options.across_objects && candidates[j].obj_id != candidates[i].obj_id) continue;
      const cv::Rect& a = candidates[i].bbox;
      const cv::Rect& b = candidates[j].bbox;
      if (BoxIoU(a, b) >= options.iou_threshold ||
          (options.containment > 0 && candidates[j].obj_id == candidates[i].obj_id &&
           (a & b).area() >= options.containment * std::min(a.area(), b.area())))
        removed[j] = true;
    }
  }
  return kept;
}

Rigid3d InitialPose(const Template& t, const Eigen::Vector3d& model_center,
                    const WindowPlacement& placement, double measured_distance,
                    const Camera& camera) {
  const cv::Point2d c = placement.Map(t.center.x, t.center.y);
  // The measured distance is a depth (camera z): the scene depths minus the template's relief along
  // the optical axis. The centre is the point of that depth on the ray.
  const Eigen::Vector3d center = camera.Backproject(c.x, c.y, measured_distance);
  const Eigen::Matrix3d ray_from_axis =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), center.normalized())
          .toRotationMatrix();
  Rigid3d pose;
  pose.rotation = ray_from_axis * t.cam_from_model.rotation;
  pose.translation = center - pose.rotation * model_center;
  return pose;
}

}  // namespace cascade

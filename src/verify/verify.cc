#include "verify/verify.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"

namespace cascade {

void VerifyOptions::Check() const {
  CASCADE_INPUT_CHECK(
      silhouette_fraction >= 0 && silhouette_fraction <= 1,
      "verify.silhouette_fraction must be in [0, 1] (got " << silhouette_fraction << ")");
  CASCADE_INPUT_CHECK(silhouette_edge > 0,
                      "verify.silhouette_edge must be > 0 mm (got " << silhouette_edge << ")");
  CASCADE_INPUT_CHECK(sequential_z >= 0,
                      "verify.sequential_z must be >= 0 (got " << sequential_z << ")");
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
  CASCADE_INPUT_CHECK(dim_value >= 0 && dim_value <= 256,
                      "verify.dim_value must be in [0, 256] (got " << dim_value << ")");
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
// Verification

namespace {

struct MappedPoint {
  int u, v;
  bool inside;
};

// std::lround for the coordinates here (|q| < 2^31), without the library call: half away from
// zero.
inline int RoundToInt(double q) { return static_cast<int>(q < 0 ? q - 0.5 : q + 0.5); }

inline MappedPoint MapPoint(const WindowPlacement& p, int tx, int ty, int cols, int rows) {
  const cv::Point2d q = p.Map(tx, ty);
  const int u = RoundToInt(q.x), v = RoundToInt(q.y);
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
      u_[i] = RoundToInt(q.x);
      v_[i] = RoundToInt(q.y);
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

namespace {

// What the tests of one candidate share: the template, where its points fall in the frame, and
// the tolerance neighbourhood.
struct CandidateView {
  const SceneFeatures& scene;
  const Template& t;
  const WindowPlacement& placement;
  const VerifyOptions& options;
  const PlacementLut& lut;
  int spread = 0;
  int n_normals = 0, n_gradients = 0;
  int needed_normals = 0;                      // ceil(theta_c * n_normals)
  std::vector<MappedPoint>* mapped = nullptr;  // frame positions of the normal features
};

// The gradient (contour) features for which `match` holds at their frame position (inside the
// frame), counted until more than allowed_misses have failed: {matched, missed}.
template <typename Match>
std::pair<int, int> CountGradientMatches(const CandidateView& c, int allowed_misses, Match match) {
  int matched = 0, missed = 0;
  for (int i = 0; i < c.n_gradients && missed <= allowed_misses; ++i) {
    const FeaturePoint& g = c.t.gradient_features[i];
    const MappedPoint m = c.lut.Map(c.placement, g.x, g.y);
    (m.inside && match(g, m)) ? ++matched : ++missed;
  }
  return {matched, missed};
}

// The normal features for which `match(i)` holds, counted until more than the misses theta_c
// allows have failed; the fraction matched, or -1 when the test fails.
template <typename Match>
double CountNormalMatches(const CandidateView& c, Match match) {
  const int allowed_misses = c.n_normals - c.needed_normals;
  int matched = 0, missed = 0;
  for (int i = 0; i < c.n_normals && missed <= allowed_misses; ++i) match(i) ? ++matched : ++missed;
  return missed > allowed_misses ? -1.0 : static_cast<double>(matched) / c.n_normals;
}

}  // namespace

const SequentialPlan& SequentialPlanFor(int n, int needed, double z) {
  CASCADE_CHECK(n >= 1 && n <= 65535 && needed >= 0 && needed <= n && z >= 0,
                "SequentialPlanFor: " << needed << " of " << n << " features, z " << z);
  // One plan per n and thread, built on first use and rebuilt when needed or z change.
  thread_local std::vector<std::unique_ptr<SequentialPlan>> plans;
  thread_local std::vector<std::pair<int, double>> keys;
  if (plans.size() <= static_cast<size_t>(n)) {
    plans.resize(n + 1);
    keys.resize(n + 1, {-1, -1.0});
  }
  if (!plans[n]) plans[n] = std::make_unique<SequentialPlan>();
  SequentialPlan& plan = *plans[n];
  if (keys[n] == std::make_pair(needed, z)) return plan;
  keys[n] = {needed, z};
  plan.order.resize(n);
  std::iota(plan.order.begin(), plan.order.end(), 0);
  // Fisher-Yates with splitmix64 from a fixed seed: the same order on every platform.
  uint64_t state = 0x9e3779b97f4a7c15ull * static_cast<uint64_t>(n + 1);
  for (int i = n - 1; i > 0; --i) {
    state += 0x9e3779b97f4a7c15ull;
    uint64_t x = state;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    x ^= x >> 31;
    std::swap(plan.order[i], plan.order[x % static_cast<uint64_t>(i + 1)]);
  }
  plan.least.clear();
  const double p = static_cast<double>(needed) / n;
  for (int k = SequentialPlan::kEvery; k < n && z > 0; k += SequentialPlan::kEvery) {
    const double sd = std::sqrt(k * p * (1.0 - p) * (n - k) / std::max(1, n - 1));
    plan.least.push_back(static_cast<int>(std::ceil(k * p - z * sd)));
  }
  return plan;
}

namespace {

// III: colour gradients. The fraction matched, or -1 when the test fails.
double TestGradients(const CandidateView& c) {
  const cv::Mat& spread_g = c.scene.SpreadGradients(c.spread);
  const int n = c.n_gradients;
  const int needed = static_cast<int>(std::ceil(c.options.theta_c * n));
  const int allowed_misses = n - needed;
  auto match_at = [&](const FeaturePoint& g, const MappedPoint& m) {
    return m.inside && g.bin < 8 && (spread_g.at<uint8_t>(m.v, m.u) & (1u << g.bin));
  };
  if (c.options.sequential_z <= 0) {
    const auto [matched, missed] = CountGradientMatches(c, allowed_misses, match_at);
    return missed > allowed_misses ? -1.0 : static_cast<double>(matched) / n;
  }
  auto match = [&](const FeaturePoint& g) { return match_at(g, c.lut.Map(c.placement, g.x, g.y)); };
  const SequentialPlan& plan = SequentialPlanFor(n, needed, c.options.sequential_z);
  int matched = 0, read = 0;
  for (const int least : plan.least) {
    for (const int end = read + SequentialPlan::kEvery; read < end; ++read)
      matched += match(c.t.gradient_features[plan.order[read]]);
    if (matched < least || read - matched > allowed_misses) return -1.0;
  }
  for (; read < n; ++read) {
    matched += match(c.t.gradient_features[plan.order[read]]);
    if (read + 1 - matched > allowed_misses) return -1.0;
  }
  return static_cast<double>(matched) / n;
}

// I: the distance of the object centre, measured over the normal features as the scene depth
// minus the template's relief (d_t - Z_t), into *distances. False when too few are known.
bool MeasureDistances(const CandidateView& c, std::vector<float>* distances) {
  distances->clear();
  const std::vector<MappedPoint>& mapped = *c.mapped;
  for (int i = 0; i < c.n_normals; ++i) {
    if (!mapped[i].inside) continue;
    const float d = c.scene.depth.at<float>(mapped[i].v, mapped[i].u);
    if (d > 0)
      distances->push_back(d - (c.t.normal_features[i].depth - static_cast<float>(c.t.z_t)));
  }
  return static_cast<int>(distances->size()) >= std::max(3, c.needed_normals / 2);
}

// I: the median measured distance within [Z_e / sqrt f, Z_e sqrt f] (without computing it).
bool TestSize(const CandidateView& c, const std::vector<float>& distances) {
  const double z_e = c.placement.ExpectedDistance(c.t.z_t);
  const double sqrt_f = std::sqrt(c.options.scale_factor);
  return MedianWithin(distances, static_cast<float>(z_e / sqrt_f),
                      static_cast<float>(z_e * sqrt_f));
}

// II: normals.
double TestNormals(const CandidateView& c) {
  const cv::Mat& spread_n = c.scene.SpreadNormals(c.spread);
  const std::vector<MappedPoint>& mapped = *c.mapped;
  return CountNormalMatches(c, [&](int i) {
    const uint8_t bin = c.t.normal_features[i].bin;
    return mapped[i].inside && bin < 8 &&
           (spread_n.at<uint8_t>(mapped[i].v, mapped[i].u) & (1u << bin));
  });
}

// VI: the contour on depth discontinuities. Sets *fraction; false when the test fails.
bool TestSilhouette(const CandidateView& c, const cv::Mat& spread_e, double* fraction) {
  const int needed = static_cast<int>(std::ceil(c.options.silhouette_fraction * c.n_gradients));
  const int allowed_misses = c.n_gradients - needed;
  const auto [matched, missed] =
      CountGradientMatches(c, allowed_misses, [&](const FeaturePoint&, const MappedPoint& m) {
        return spread_e.at<uint8_t>(m.v, m.u) != 0;
      });
  *fraction = static_cast<double>(matched) / c.n_gradients;
  return missed <= allowed_misses;
}

// Whether `ok(u, v)` holds at some probe of normal feature i's neighbourhood (inside the frame).
template <typename Ok>
bool AnyProbe(const CandidateView& c, const std::vector<cv::Point>& probes, int i, Ok ok) {
  const MappedPoint& m = (*c.mapped)[i];
  for (const cv::Point& o : probes) {
    const int u = m.u + o.x, v = m.v + o.y;
    if (u < 0 || v < 0 || u >= c.scene.depth.cols || v >= c.scene.depth.rows) continue;
    if (ok(u, v)) return true;
  }
  return false;
}

// IV: depth. d_i = scene depth - template depth; matched when some probe of the neighbourhood
// has |d - d_m| < k D, d_m the median of the d_i (the measured distance minus Z_t).
double TestDepth(const CandidateView& c, const std::vector<cv::Point>& probes, double d_m,
                 double diameter) {
  const double tolerance = c.options.depth_k * diameter;
  return CountNormalMatches(c, [&](int i) {
    return AnyProbe(c, probes, i, [&](int u, int v) {
      const float d = c.scene.depth.at<float>(v, u);
      return d > 0 && std::abs(d - c.t.normal_features[i].depth - d_m) < tolerance;
    });
  });
}

// V: colour in HSV. A chromatic point matches a chromatic pixel of close hue; an achromatic one
// an achromatic pixel, except black against white.
double TestColor(const CandidateView& c, const std::vector<cv::Point>& probes) {
  return CountNormalMatches(c, [&](int i) {
    return AnyProbe(c, probes, i, [&](int u, int v) {
      return ColorsMatch(c.t.normal_features[i].hsv, c.scene.hsv.at<cv::Vec3b>(v, u), c.options);
    });
  });
}

}  // namespace

bool ColorsMatch(const cv::Vec3b& p, const cv::Vec3b& s, const VerifyOptions& o) {
  const bool chromatic = p[1] >= o.min_saturation && p[2] >= o.min_value;
  const bool scene_chromatic = s[1] >= o.min_saturation && s[2] >= o.min_value;
  if (chromatic)
    return (scene_chromatic || (s[1] >= o.min_saturation && s[2] >= o.dim_value)) &&
           HueClose(p[0], s[0], o.hue_tolerance);
  // Achromatic: dark below min_value, light from achromatic_light; dark and light do not match.
  const bool dark = p[2] < o.min_value, light = p[2] >= o.achromatic_light;
  return !scene_chromatic && !(dark && s[2] >= o.achromatic_light) &&
         !(light && s[2] < o.min_value);
}

const char* ToString(VerifyTest test) {
  switch (test) {
    case VerifyTest::kNone:
      return "passed";
    case VerifyTest::kSize:
      return "I";
    case VerifyTest::kNormals:
      return "II";
    case VerifyTest::kGradients:
      return "III";
    case VerifyTest::kDepth:
      return "IV";
    case VerifyTest::kColor:
      return "V";
    case VerifyTest::kSilhouette:
      return "VI";
  }
  return "?";
}

RejectionCounts& RejectionCounts::operator+=(const RejectionCounts& other) {
  for (int i = 0; i < kNumVerifyTests; ++i) counts[i] += other.counts[i];
  return *this;
}

// The tests run in the order of least expected cost per rejected candidate (III first, whose
// early exit rejects most candidates cheaply); which candidates pass, and their scores, do not
// depend on the order.
VerifyResult VerifyCandidate(const SceneFeatures& scene, const Template& t, double diameter,
                             const WindowPlacement& placement, const VerifyOptions& options) {
  VerifyResult result;
  auto fail = [&](VerifyTest test) {
    result.failed_test = test;
    return result;
  };
  const int n_normals = static_cast<int>(t.normal_features.size());
  if (n_normals == 0) return fail(VerifyTest::kSize);
  thread_local PlacementLut lut;
  lut.Update(placement, scene.depth.cols, scene.depth.rows,
             t.size.empty() ? PlacementLut::kLutSize : std::max(t.size.width, t.size.height));
  thread_local std::vector<MappedPoint> mapped;
  const CandidateView c{scene,
                        t,
                        placement,
                        options,
                        lut,
                        placement.spread > 0
                            ? placement.spread
                            : SpreadSizeForScale(options.neighbourhood, placement.scale),
                        n_normals,
                        static_cast<int>(t.gradient_features.size()),
                        static_cast<int>(std::ceil(options.theta_c * n_normals)),
                        &mapped};
  double sum = 0.0;
  int tests_run = 0;
  // Adds the fraction of test c_II .. c_V (index 0 .. 3) to the score.
  auto add = [&](int index, double fraction) {
    result.fractions[index] = fraction;
    sum += fraction;
    ++tests_run;
  };
  if (options.test_gradients && c.n_gradients > 0) {
    const double f = TestGradients(c);
    if (f < 0) return fail(VerifyTest::kGradients);
    add(1, f);
  }
  mapped.resize(n_normals);
  for (int i = 0; i < n_normals; ++i)
    mapped[i] = lut.Map(placement, t.normal_features[i].x, t.normal_features[i].y);
  thread_local std::vector<float> distances;
  if (!MeasureDistances(c, &distances)) return fail(VerifyTest::kSize);
  if (options.test_size && !TestSize(c, distances)) return fail(VerifyTest::kSize);
  if (options.test_normals) {
    const double f = TestNormals(c);
    if (f < 0) return fail(VerifyTest::kNormals);
    add(0, f);
  }
  const cv::Mat& spread_e = scene.SpreadEdges(c.spread);
  if (options.test_silhouette && c.n_gradients > 0 && !spread_e.empty() &&
      !TestSilhouette(c, spread_e, &result.silhouette_fraction))
    return fail(VerifyTest::kSilhouette);
  // The median measured distance (test IV's d_m + Z_t), computed only for candidates that get
  // this far.
  result.measured_distance = Median(distances);
  const std::vector<cv::Point> probes = ProbeOffsets(c.spread);
  if (options.test_depth) {
    const double f = TestDepth(c, probes, result.measured_distance - t.z_t, diameter);
    if (f < 0) return fail(VerifyTest::kDepth);
    add(2, f);
  }
  if (options.test_color) {
    const double f = TestColor(c, probes);
    if (f < 0) return fail(VerifyTest::kColor);
    add(3, f);
  }
  result.passed = true;
  result.score = tests_run > 0 ? sum / tests_run : 0.0;
  return result;
}

// ---------------------------------------------------------------------------------------
// NMS and pose

Candidate MakeCandidate(const Template& t, int obj_id, uint32_t template_id,
                        const WindowPlacement& placement, const VerifyResult& r) {
  Candidate c;
  c.obj_id = obj_id;
  c.template_id = template_id;
  c.placement = placement;
  const cv::Point2d tl = placement.Map(t.mask_box.x - 0.5, t.mask_box.y - 0.5);
  const cv::Point2d br =
      placement.Map(t.mask_box.x + t.mask_box.width - 0.5, t.mask_box.y + t.mask_box.height - 0.5);
  c.bbox = cv::Rect(cv::Point(static_cast<int>(std::lround(tl.x + 0.5)),
                              static_cast<int>(std::lround(tl.y + 0.5))),
                    cv::Point(static_cast<int>(std::lround(br.x + 0.5)),
                              static_cast<int>(std::lround(br.y + 0.5))));
  c.score = r.score;
  c.nms_score = r.score * t.area * placement.scale;
  c.measured_distance = r.measured_distance;
  return c;
}

bool Suppresses(const Candidate& kept, const Candidate& other, const NmsOptions& options) {
  const bool same_object = kept.obj_id == other.obj_id;
  if (!options.across_objects && !same_object) return false;
  const cv::Rect& a = kept.bbox;
  const cv::Rect& b = other.bbox;
  return BoxIoU(a, b) >= options.iou_threshold ||
         (options.containment > 0 && same_object &&
          (a & b).area() >= options.containment * std::min(a.area(), b.area()));
}

std::vector<Candidate> NonMaximaSuppression(std::vector<Candidate> candidates,
                                            const NmsOptions& options, double strong_score) {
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
    const bool strong = candidates[i].score >= strong_score;
    for (size_t j = i + 1; j < candidates.size(); ++j) {
      if (removed[j] || (!strong && candidates[j].obj_id != candidates[i].obj_id)) continue;
      if (Suppresses(candidates[i], candidates[j], options)) removed[j] = true;
    }
  }
  return kept;
}

std::vector<NmsPlace> SuppressToPlaces(std::vector<Candidate> candidates, double min_score,
                                       const NmsOptions& options, bool with_members,
                                       bool by_verify_score) {
  if (by_verify_score)
    candidates.erase(std::remove_if(candidates.begin(), candidates.end(),
                                    [&](const Candidate& c) { return c.score < min_score; }),
                     candidates.end());
  // The candidates above the threshold, best first: the members of the places, and the heirs of
  // winners below the threshold.
  std::vector<Candidate> all;
  for (const Candidate& c : candidates)
    if (c.score >= min_score) all.push_back(c);
  std::stable_sort(all.begin(), all.end(), [&](const Candidate& a, const Candidate& b) {
    if (by_verify_score && a.score != b.score) return a.score > b.score;
    return a.nms_score > b.nms_score;
  });
  std::vector<bool> inherited(all.size(), false);
  std::vector<NmsPlace> places;
  const double strong = options.weak_across_objects ? -1.0 : min_score;
  for (Candidate& winner : NonMaximaSuppression(std::move(candidates), options, strong)) {
    const bool inherited_place = winner.score < min_score;
    if (inherited_place) {
      // A winner below the threshold hands its place to its best-m candidate above it (the
      // candidates it suppressed are not lost with it; among equal m the best NMS score); a
      // place without one is dropped.
      size_t heir = all.size();
      for (size_t i = 0; i < all.size(); ++i)
        if (!inherited[i] && all[i].obj_id == winner.obj_id &&
            Suppresses(winner, all[i], options) &&
            (heir == all.size() || all[i].score > all[heir].score))
          heir = i;
      if (heir == all.size()) continue;
      inherited[heir] = true;
      winner = all[heir];
    }
    NmsPlace place;
    // The winner is among its members (a box has IoU 1 with itself).
    if (with_members)
      for (const Candidate& c : all)
        if (c.obj_id == winner.obj_id && Suppresses(winner, c, options)) place.members.push_back(c);
    place.inherited = inherited_place;
    place.winner = std::move(winner);
    places.push_back(std::move(place));
  }
  // An heir that a place of its object already covers (the NMS would remove it there) adds
  // nothing but a second refinement of the same object: the places that won the NMS themselves
  // are kept, then each inherited one unless a kept place removes its heir.
  std::vector<bool> keep(places.size());
  std::vector<const Candidate*> kept;
  for (size_t i = 0; i < places.size(); ++i) {
    if (places[i].inherited) continue;
    keep[i] = true;
    kept.push_back(&places[i].winner);
  }
  for (size_t i = 0; i < places.size(); ++i) {
    if (keep[i]) continue;
    const Candidate& heir = places[i].winner;
    keep[i] = std::none_of(kept.begin(), kept.end(), [&](const Candidate* k) {
      return k->obj_id == heir.obj_id && Suppresses(*k, heir, options);
    });
    if (keep[i]) kept.push_back(&heir);
  }
  std::vector<NmsPlace> out;
  for (size_t i = 0; i < places.size(); ++i)
    if (keep[i]) out.push_back(std::move(places[i]));
  return out;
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

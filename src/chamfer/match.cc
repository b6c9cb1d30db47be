// The image's oriented distance transform, the coarse-to-fine traversal of the template tree,
// pose interpolation between the best solutions, and the verdict.
#include <omp.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <unordered_map>
#include <unordered_set>

#include "chamfer/chamfer.h"
#include "chamfer/internal.h"
#include "core/errors.h"
#include "core/progress.h"

namespace cascade {

void SceneEdgeOptions::Check() const {
  CASCADE_INPUT_CHECK(blur_sigma >= 0 && blur_sigma <= 10,
                      "inspect.match.edges.blur_sigma must lie in [0, 10] px");
  CASCADE_INPUT_CHECK(canny_low > 0 && canny_low <= canny_high,
                      "inspect.match.edges Canny thresholds must satisfy 0 < low <= high");
}

void ChamferMatchOptions::Check() const {
  edges.Check();
  CASCADE_INPUT_CHECK(truncation >= 1 && truncation <= 100,
                      "inspect.match.truncation must lie in [1, 100] px");
  CASCADE_INPUT_CHECK(search_radius_mm >= 0 && search_radius_mm <= 1000,
                      "inspect.match.search_radius_mm must lie in [0, 1000]");
  CASCADE_INPUT_CHECK(distance_tolerance >= 0 && distance_tolerance <= 0.3,
                      "--distance-tolerance must lie in [0, 0.3]");
  CASCADE_INPUT_CHECK(top_step_px >= 1 && top_step_px <= 64,
                      "inspect.match.top_step_px must lie in [1, 64]");
  CASCADE_INPUT_CHECK(num_best >= 1 && num_best <= 1000,
                      "inspect.match.num_best must lie in [1, 1000]");
  CASCADE_INPUT_CHECK(max_distance > 0, "inspect.match.max_distance must be positive");
  CASCADE_INPUT_CHECK(prune_factor >= 0, "inspect.match.prune_factor must be >= 0");
  CASCADE_INPUT_CHECK(weight_power >= 0 && weight_power <= 16,
                      "inspect.match.weight_power must lie in [0, 16]");
}

void InspectOptions::Check() const {
  templates.Check();
  tree.Check();
  match.Check();
  CASCADE_INPUT_CHECK(tolerance > 0, "--tolerance-deg must be positive");
  CASCADE_INPUT_CHECK(tolerance_mm > 0, "--tolerance-mm must be positive");
}

std::string ToString(InspectionVerdict verdict) {
  switch (verdict) {
    case InspectionVerdict::kOk:
      return "ok";
    case InspectionVerdict::kFault:
      return "fault";
    case InspectionVerdict::kNotFound:
      return "not found";
  }
  return "?";
}

OrientedDistance ComputeOrientedDistance(const cv::Mat& bgr, const cv::Rect& roi,
                                         const SceneEdgeOptions& options, double truncation) {
  CASCADE_CHECK(bgr.type() == CV_8UC3, "ComputeOrientedDistance needs a CV_8UC3 image");
  OrientedDistance out;
  out.roi = roi;
  out.truncation = truncation;
  // Edges over the part of the region inside the image (with a margin for the blur and Sobel),
  // distances over the whole region: outside the image there are no edges.
  const cv::Rect image(0, 0, bgr.cols, bgr.rows);
  const int margin = 4 + static_cast<int>(std::ceil(3 * options.blur_sigma));
  const cv::Rect inner = roi & image;
  const cv::Rect padded = cv::Rect(inner.x - margin, inner.y - margin, inner.width + 2 * margin,
                                   inner.height + 2 * margin) &
                          image;
  std::vector<cv::Mat> bins(kChamferOrientations);
  for (auto& b : bins) b = cv::Mat(roi.size(), CV_8U, cv::Scalar(255));
  out.edges = cv::Mat(roi.size(), CV_8U, cv::Scalar(0));
  out.orientation = cv::Mat(roi.size(), CV_8U, cv::Scalar(255));
  if (inner.area() > 0) {
    cv::Mat crop = bgr(padded), blurred;
    if (options.blur_sigma > 0)
      cv::GaussianBlur(crop, blurred, cv::Size(0, 0), options.blur_sigma);
    else
      blurred = crop.clone();
    cv::Mat dx, dy, edges;
    cv::Sobel(blurred, dx, CV_16S, 1, 0, 3);
    cv::Sobel(blurred, dy, CV_16S, 0, 1, 3);
    cv::Canny(dx, dy, edges, options.canny_low, options.canny_high, /*L2gradient=*/true);
    for (int y = inner.y; y < inner.br().y; ++y) {
      const int py = y - padded.y;
      const uint8_t* e = edges.ptr<uint8_t>(py);
      const cv::Vec3s* gx = dx.ptr<cv::Vec3s>(py);
      const cv::Vec3s* gy = dy.ptr<cv::Vec3s>(py);
      for (int x = inner.x; x < inner.br().x; ++x) {
        const int px = x - padded.x;
        if (!e[px]) continue;
        // The orientation of the channel with the strongest gradient (as Canny's magnitude).
        int best = 0;
        int mag = -1;
        for (int c = 0; c < 3; ++c) {
          const int m = gx[px][c] * gx[px][c] + gy[px][c] * gy[px][c];
          if (m > mag) mag = m, best = c;
        }
        double theta = std::atan2(static_cast<double>(gy[px][best]), gx[px][best]);
        if (theta < 0) theta += M_PI;
        int bin = static_cast<int>(theta / (M_PI / kChamferOrientations));
        bin = std::min(bin, kChamferOrientations - 1);
        bins[bin].at<uint8_t>(y - roi.y, x - roi.x) = 0;
        out.edges.at<uint8_t>(y - roi.y, x - roi.x) = 255;
        out.orientation.at<uint8_t>(y - roi.y, x - roi.x) = static_cast<uint8_t>(bin);
      }
    }
  }
  out.channels = chamfer_internal::OrientedDistances(bins, truncation);
  return out;
}

std::vector<cv::Mat> OrientedDistanceChannels(const cv::Mat& orientation, double truncation) {
  CASCADE_CHECK(orientation.type() == CV_8U, "OrientedDistanceChannels needs CV_8U bins");
  std::vector<cv::Mat> bins(kChamferOrientations);
  for (int o = 0; o < kChamferOrientations; ++o) bins[o] = (orientation != o);
  return chamfer_internal::OrientedDistances(bins, truncation);
}

namespace chamfer_internal {

std::vector<cv::Mat> OrientedDistances(const std::vector<cv::Mat>& bins, double truncation) {
  std::vector<cv::Mat> channels(kChamferOrientations);
  for (int o = 0; o < kChamferOrientations; ++o) {
    cv::Mat free;
    cv::min(bins[o], bins[(o + 1) % kChamferOrientations], free);
    cv::min(free, bins[(o + kChamferOrientations - 1) % kChamferOrientations], free);
    cv::distanceTransform(free, channels[o], cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    cv::min(channels[o], truncation, channels[o]);
  }
  return channels;
}

}  // namespace chamfer_internal

namespace {

// The search space of one image: positions (shifts of the anchor) and scales.
struct SearchSpace {
  int radius = 0;              // px, |dx|, |dy| <= radius
  std::vector<double> scales;  // image scales, the middle one 1
  int unit_scale = 0;          // index of scale 1
  double tolerance = 0;        // relative scale slack of a unit-scale evaluation
};

SearchSpace MakeSearchSpace(const ChamferTree& tree, const ChamferMatchOptions& options) {
  SearchSpace s;
  const double z = tree.reference.translation.z();
  s.radius = static_cast<int>(std::ceil(options.search_radius_mm * tree.camera.fx() / z));
  double max_radius = 0;
  for (const ChamferTemplate& t : tree.templates) max_radius = std::max(max_radius, t.radius);
  const double tol = options.distance_tolerance;
  // Scales spaced so that a point at the mean template radius moves by at most 1 px between two.
  const int k = std::min(4, static_cast<int>(std::ceil(tol * max_radius - 1e-9)));
  for (int j = -k; j <= k; ++j) s.scales.push_back(1.0 + (k ? tol * j / k : 0.0));
  s.unit_scale = k;
  s.tolerance = tol;
  return s;
}

// Distances of templates in one OrientedDistance: the 8 channels in one buffer, and each
// template's points as offsets into it, per scale.
class Scorer {
 public:
  Scorer(const ChamferTree& tree, const OrientedDistance& od, const SearchSpace& space)
      : space_(space), truncation_(od.truncation) {
    const cv::Rect roi = od.roi;
    width_ = roi.width;
    plane_ = static_cast<size_t>(roi.width) * roi.height;
    buffer_.resize(plane_ * kChamferOrientations);
    for (int o = 0; o < kChamferOrientations; ++o)
      for (int y = 0; y < roi.height; ++y)
        std::copy_n(od.channels[o].ptr<float>(y), roi.width,
                    buffer_.data() + o * plane_ + static_cast<size_t>(y) * roi.width);
    origin_x_ = tree.anchor.x - roi.x;
    origin_y_ = tree.anchor.y - roi.y;
    const int n = static_cast<int>(tree.templates.size());
    const int ns = static_cast<int>(space.scales.size());
    offsets_.assign(static_cast<size_t>(n) * ns, {});
#pragma omp parallel for schedule(dynamic, 16)
    for (int t = 0; t < n; ++t)
      for (int s = 0; s < ns; ++s) {
        std::vector<int>& off = offsets_[static_cast<size_t>(t) * ns + s];
        const double f = space.scales[s];
        for (const EdgePoint& p : tree.templates[t].points) {
          const int x = static_cast<int>(std::lround(f * p.x));
          const int y = static_cast<int>(std::lround(f * p.y));
          off.push_back(static_cast<int>(p.orientation * plane_) + y * width_ + x);
        }
      }
  }

  // The mean truncated distance of template t shifted by (dx, dy) at scale s. The region is
  // made large enough (SearchRegion) that every point lands inside it.
  double Score(int t, int dx, int dy, int s) const {
    const std::vector<int>& off = offsets_[static_cast<size_t>(t) * space_.scales.size() + s];
    if (off.empty()) return truncation_;
    const float* base = buffer_.data() + (origin_y_ + dy) * width_ + (origin_x_ + dx);
    float sum = 0;
    for (int o : off) sum += base[o];
    return sum / off.size();
  }

 private:
  const SearchSpace& space_;
  double truncation_;
  int width_ = 0;
  size_t plane_ = 0;
  int origin_x_ = 0, origin_y_ = 0;
  std::vector<float> buffer_;
  std::vector<std::vector<int>> offsets_;
};

// The region every template lands in at every shift and scale (image coordinates).
cv::Rect SearchRegion(const ChamferTree& tree, const SearchSpace& space) {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  const double f = space.scales.back();
  for (const ChamferTemplate& t : tree.templates) {
    x0 = std::min(x0, static_cast<int>(std::floor(f * t.extent.x)) - 1);
    y0 = std::min(y0, static_cast<int>(std::floor(f * t.extent.y)) - 1);
    x1 = std::max(x1, static_cast<int>(std::ceil(f * (t.extent.x + t.extent.width))) + 1);
    y1 = std::max(y1, static_cast<int>(std::ceil(f * (t.extent.y + t.extent.height))) + 1);
  }
  const int r = space.radius + 1;
  return cv::Rect(tree.anchor.x + x0 - r, tree.anchor.y + y0 - r, x1 - x0 + 2 * r + 1,
                  y1 - y0 + 2 * r + 1);
}

// The n_b best solutions, one per template.
class BestList {
 public:
  explicit BestList(int n, int capacity) : best_(n), capacity_(capacity) {}
  void Offer(const ChamferSolution& s) {
    ChamferSolution& b = best_[s.template_id];
    if (b.template_id >= 0 && b.distance <= s.distance) return;
    const bool listed = b.template_id >= 0 && b.distance <= Threshold();
    b = s;
    if (!listed && s.distance > Threshold()) return;
    auto it = std::find_if(top_.begin(), top_.end(), [&](const ChamferSolution& x) {
      return x.template_id == s.template_id;
    });
    if (it != top_.end()) top_.erase(it);
    top_.insert(std::upper_bound(top_.begin(), top_.end(), s,
                                 [](const ChamferSolution& a, const ChamferSolution& c) {
                                   return a.distance < c.distance;
                                 }),
                s);
    if (static_cast<int>(top_.size()) > capacity_) top_.pop_back();
  }
  // The distance a solution must beat to enter the list.
  double Threshold() const {
    return static_cast<int>(top_.size()) < capacity_ ? 1e30 : top_.back().distance;
  }
  const std::vector<ChamferSolution>& Top() const { return top_; }

 private:
  std::vector<ChamferSolution> best_;
  std::vector<ChamferSolution> top_;
  int capacity_;
};

}  // namespace

std::vector<ChamferSolution> MatchChamferTree(const ChamferTree& tree, const cv::Mat& bgr,
                                              const ChamferMatchOptions& options, bool flat,
                                              ChamferMatchSummary* summary) {
  options.Check();
  ChamferMatchSummary local;
  ChamferMatchSummary& sum = summary ? *summary : local;
  sum = {};
  Timer timer;
  const SearchSpace space = MakeSearchSpace(tree, options);
  const OrientedDistance od =
      ComputeOrientedDistance(bgr, SearchRegion(tree, space), options.edges, options.truncation);
  const Scorer scorer(tree, od, space);
  sum.edges_ms = timer.ElapsedMs();
  Timer match_timer;
  const int n = static_cast<int>(tree.templates.size());
  const int ns = static_cast<int>(space.scales.size());
  const int r = space.radius;
  sum.flat_evaluations = static_cast<long long>(n) * (2 * r + 1) * (2 * r + 1) * ns;
  BestList best(n, options.num_best);
  std::vector<uint8_t> touched(n, 0);

  // A leaf at one position: the best over the scales.
  auto score_leaf = [&](int t, int dx, int dy) {
    ChamferSolution s;
    s.template_id = t;
    s.distance = 1e30;
    for (int k = 0; k < ns; ++k) {
      const double d = scorer.Score(t, dx, dy, k);
      if (d < s.distance) {
        s.distance = d;
        s.scale = space.scales[k];
        s.position = {static_cast<double>(dx), static_cast<double>(dy)};
      }
    }
    return s;
  };

  if (flat) {
    std::vector<ChamferSolution> per(n);
#pragma omp parallel for schedule(dynamic, 4)
    for (int t = 0; t < n; ++t) {
      per[t].distance = 1e30;
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          const ChamferSolution s = score_leaf(t, dx, dy);
          if (s.distance < per[t].distance) per[t] = s;
        }
    }
    for (const ChamferSolution& s : per) best.Offer(s);
    sum.evaluations = sum.flat_evaluations;
    sum.templates_matched = n;
    sum.leaves_reached = n;
  } else {
    // Level by level, coarse to fine (Gavrila): the top level on its grid, then the children of
    // every (node, position) whose prototype distance is within the node's threshold
    // theta_p = theta + prune_factor * (distance parameter + grid slack + scale slack), on the
    // finer grid of their level. theta is the n_b-th best distance found so far: prototypes are
    // templates, so every evaluation is a solution and theta is known from the top level on.
    const int top_level = tree.levels - 1;
    auto step_of = [&](int level) {
      return std::max(1, options.top_step_px >> std::max(0, top_level - level));
    };
    struct Job {
      int node;
      int dx, dy;
      ChamferSolution solution;
    };
    std::vector<Job> jobs;
    const int top_step = step_of(top_level);
    for (int node : tree.top)
      for (int dy = -(r / top_step) * top_step; dy <= r; dy += top_step)
        for (int dx = -(r / top_step) * top_step; dx <= r; dx += top_step)
          jobs.push_back({node, dx, dy, {}});
    long long evaluations = 0;
    std::unordered_set<uint64_t> seen;
    while (!jobs.empty()) {
#pragma omp parallel for schedule(dynamic, 16)
      for (size_t j = 0; j < jobs.size(); ++j) {
        Job& job = jobs[j];
        const ChamferNode& nd = tree.nodes[job.node];
        if (nd.children.empty()) {
          job.solution = score_leaf(nd.prototype, job.dx, job.dy);
        } else {
          job.solution.template_id = nd.prototype;
          job.solution.distance = scorer.Score(nd.prototype, job.dx, job.dy, space.unit_scale);
          job.solution.position = {static_cast<double>(job.dx), static_cast<double>(job.dy)};
        }
      }
      for (const Job& job : jobs) {
        const ChamferNode& nd = tree.nodes[job.node];
        touched[nd.prototype] = 1;
        evaluations += nd.children.empty() ? ns : 1;
        if (nd.children.empty()) ++sum.leaves_reached;
        best.Offer(job.solution);
      }
      // Until n_b templates have been seen (the top level may have fewer nodes), the worst of
      // those seen.
      const double theta = best.Top().empty() ? 1e30 : best.Top().back().distance;
      std::vector<Job> next;
      // Only positions where the prototype's distance is a local minimum on its grid are
      // expanded: the distance transform is smooth, so the neighbours of a minimum only repeat
      // its children at shifted positions.
      auto key_of = [](int node, int dx, int dy) {
        return (static_cast<uint64_t>(node) << 24) ^ (static_cast<uint64_t>(dx + 2048) << 12) ^
               static_cast<uint64_t>(dy + 2048);
      };
      std::unordered_map<uint64_t, double> cost;
      cost.reserve(jobs.size() * 2);
      for (const Job& job : jobs) cost[key_of(job.node, job.dx, job.dy)] = job.solution.distance;
      seen.clear();
      for (const Job& job : jobs) {
        const ChamferNode& nd = tree.nodes[job.node];
        if (nd.children.empty()) continue;
        const int step = step_of(nd.level);
        bool minimum = true;
        for (int oy = -step; oy <= step && minimum; oy += step)
          for (int ox = -step; ox <= step; ox += step) {
            if (!ox && !oy) continue;
            auto it = cost.find(key_of(job.node, job.dx + ox, job.dy + oy));
            if (it != cost.end() &&
                (it->second < job.solution.distance ||
                 (it->second == job.solution.distance && (oy < 0 || (oy == 0 && ox < 0))))) {
              minimum = false;
              break;
            }
          }
        if (!minimum) continue;
        const double scale_slack = space.tolerance * tree.templates[nd.prototype].radius;
        const double theta_p =
            theta + options.prune_factor * (nd.distance + step / std::sqrt(2.0) + scale_slack);
        if (job.solution.distance > theta_p) continue;
        const int cstep = nd.level - 1 == 0 ? 1 : step_of(nd.level - 1);
        const int reach = step / 2;
        for (int c : nd.children)
          for (int oy = -(reach / cstep) * cstep; oy <= reach; oy += cstep)
            for (int ox = -(reach / cstep) * cstep; ox <= reach; ox += cstep) {
              const int dx = job.dx + ox, dy = job.dy + oy;
              if (std::abs(dx) > r || std::abs(dy) > r) continue;
              if (seen.insert(key_of(c, dx, dy)).second) next.push_back({c, dx, dy, {}});
            }
      }
      jobs = std::move(next);
    }
    sum.evaluations = evaluations;
    sum.templates_matched = static_cast<int>(std::count(touched.begin(), touched.end(), 1));
  }
  sum.match_ms = match_timer.ElapsedMs();
  std::vector<ChamferSolution> out = best.Top();
  for (ChamferSolution& s : out)
    s.position += cv::Point2d(tree.anchor_subpixel.x(), tree.anchor_subpixel.y());
  return out;
}

InspectionVerdict JudgeDeviation(const Eigen::Vector3d& angles_deviation,
                                 const Eigen::Vector3d& translation_deviation,
                                 const InspectOptions& options) {
  const bool angles_ok = angles_deviation.cwiseAbs().maxCoeff() <= options.tolerance;
  const bool position_ok = std::abs(translation_deviation.x()) <= options.tolerance_mm &&
                           std::abs(translation_deviation.y()) <= options.tolerance_mm;
  return angles_ok && position_ok ? InspectionVerdict::kOk : InspectionVerdict::kFault;
}

ChamferTree BuildInspectionTree(const ObjectModel& model, const Camera& camera,
                                const Rigid3d& reference, const PoseRanges& ranges,
                                const InspectOptions& options, ChamferTreeSummary* summary,
                                bool show_progress) {
  options.Check();
  Renderer renderer;
  const int id = renderer.AddModel(model);
  ProgressBar progress("rendering templates", ranges.NumTemplates(), show_progress);
  std::vector<ChamferTemplate> templates =
      RenderChamferTemplates(renderer, id, camera, reference, ranges, options.templates, &progress);
  ChamferTree tree =
      BuildChamferTree(std::move(templates), options.tree, options.match.truncation, summary);
  tree.reference = reference;
  tree.ranges = ranges;
  tree.camera = camera;
  tree.symmetries = model.symmetries;
  if (tree.symmetries.empty()) tree.symmetries = {Rigid3d::Identity()};
  const Eigen::Vector2d a = camera.Project(reference.translation);
  tree.anchor_subpixel = a;
  tree.anchor =
      cv::Point(static_cast<int>(std::lround(a.x())), static_cast<int>(std::lround(a.y())));
  return tree;
}

InspectionResult Inspect(const ChamferTree& tree, const cv::Mat& bgr, const InspectOptions& options,
                         bool flat) {
  options.Check();
  CASCADE_INPUT_CHECK(bgr.cols == tree.camera.width && bgr.rows == tree.camera.height,
                      "image: " << bgr.cols << "x" << bgr.rows << " px, but the camera is "
                                << tree.camera.width << "x" << tree.camera.height);
  Timer timer;
  InspectionResult result;
  result.best = MatchChamferTree(tree, bgr, options.match, flat, &result.match);
  result.cam_from_model = tree.reference;
  if (result.best.empty()) {
    result.time_ms = timer.ElapsedMs();
    return result;
  }
  const ChamferSolution& first = result.best.front();
  result.distance = first.distance;
  result.score = std::clamp(1.0 - first.distance / options.match.truncation, 0.0, 1.0);
  // Interpolation between the n_b best (§2), weighted by their dissimilarity: w = 1 / d^p;
  // angles are averaged as offsets from the best one, so that a periodic range does not wrap.
  const Eigen::Vector3d a0 = tree.templates[first.template_id].angles;
  Eigen::Vector3d angle_sum = Eigen::Vector3d::Zero();
  Eigen::Vector2d position_sum = Eigen::Vector2d::Zero();
  double scale_sum = 0, weight_sum = 0;
  for (const ChamferSolution& s : result.best) {
    const double w = std::pow(std::max(s.distance, 0.05), -options.match.weight_power);
    Eigen::Vector3d da = tree.templates[s.template_id].angles - a0;
    for (int k = 0; k < 3; ++k) da[k] = std::remainder(da[k], 2 * M_PI);
    angle_sum += w * da;
    position_sum += w * Eigen::Vector2d(s.position.x, s.position.y);
    scale_sum += w * s.scale;
    weight_sum += w;
  }
  const Eigen::Vector3d angles = a0 + angle_sum / weight_sum;
  const Eigen::Vector2d uv = position_sum / weight_sum;
  const double scale = scale_sum / weight_sum;
  const Rigid3d& ref = tree.reference;
  const Eigen::Matrix3d r_template = PoseAnglesRotation(angles, tree.ranges.absolute, ref.rotation);
  const Eigen::Vector3d t = tree.camera.Backproject(uv.x(), uv.y(), ref.translation.z() / scale);
  // A template shifted in the image shows the part turned with the viewing ray: the rotation
  // that takes the reference ray to the found one.
  const Eigen::Matrix3d q =
      Eigen::Quaterniond::FromTwoVectors(ref.translation.normalized(), t.normalized())
          .toRotationMatrix();
  result.cam_from_model = Rigid3d(NearestRotation(q * r_template), t);
  // A symmetric part looks the same under its symmetries: report the equivalent pose nearest the
  // reference, so that a turn about a symmetry axis is neither a deviation nor a fault.
  double nearest = 1e9;
  Rigid3d equivalent = result.cam_from_model;
  for (const Rigid3d& s : tree.symmetries) {
    const Rigid3d candidate = result.cam_from_model * s;
    const double angle = RotationAngleBetween(candidate.rotation, ref.rotation);
    if (angle < nearest) nearest = angle, equivalent = candidate;
  }
  result.cam_from_model = equivalent;
  result.angles_deviation = RelativePoseAngles(result.cam_from_model.rotation, ref.rotation);
  result.rotation_deviation = RotationAngleBetween(result.cam_from_model.rotation, ref.rotation);
  result.translation_deviation = result.cam_from_model.translation - ref.translation;
  result.verdict =
      first.distance > options.match.max_distance
          ? InspectionVerdict::kNotFound
          : JudgeDeviation(result.angles_deviation, result.translation_deviation, options);
  result.time_ms = timer.ElapsedMs();
  return result;
}

}  // namespace cascade

// Detection: constellations looked up in the codebook, similarity hypotheses clustered,
// verified by the oriented distance transform and suppressed by NMS over boxes.
#include <omp.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <complex>
#include <opencv2/imgproc.hpp>
#include <unordered_map>

#include "core/errors.h"
#include "core/image_ops.h"
#include "core/progress.h"
#include "edgelets/edgelets.h"

namespace cascade {

void EdgeletDetectOptions::Check() const {
  CASCADE_INPUT_CHECK(cluster_cell > 0 && cluster_scale > 0 && cluster_angle > 0,
                      "edgelets.detect: cluster_cell_px, cluster_scale and cluster_angle_deg "
                      "must be positive");
  CASCADE_INPUT_CHECK(max_verified >= 1 && max_screened >= max_verified,
                      "edgelets.detect: 1 <= max_verified <= max_screened");
  CASCADE_INPUT_CHECK(min_votes >= 1, "edgelets.detect.min_votes must be at least 1");
  CASCADE_INPUT_CHECK(tolerance > 0, "edgelets.detect.tolerance_px must be positive");
  CASCADE_INPUT_CHECK(colour_weight >= 0 && colour_weight <= 1 && colour_hue_tolerance > 0,
                      "edgelets.detect: colour_weight in [0, 1], colour_hue_tolerance_deg > 0");
  CASCADE_INPUT_CHECK(clutter_weight >= 0 && clutter_weight <= 1,
                      "edgelets.detect.clutter_weight must lie in [0, 1]");
  CASCADE_INPUT_CHECK(refine_rounds >= 0 && refine_rounds <= 100,
                      "edgelets.detect.refine_rounds must lie in [0, 100]");
  CASCADE_INPUT_CHECK(min_score >= 0 && min_score <= 1,
                      "edgelets.detect.min_score must lie in [0, 1]");
  CASCADE_INPUT_CHECK(nms_iou > 0 && nms_iou <= 1 && nms_iou_objects > 0 && nms_iou_objects <= 1,
                      "edgelets.detect: NMS overlaps must lie in (0, 1]");
  CASCADE_INPUT_CHECK(min_scale > 0 && min_scale < max_scale,
                      "edgelets.detect: 0 < min_scale < max_scale");
  CASCADE_INPUT_CHECK(max_detections >= 0, "edgelets.detect.max_detections must be >= 0");
}

Rigid3d EdgeletPose(const EdgeletCodebook& codebook, int object, int view,
                    const cv::Point2f& anchor, double scale, double rotation,
                    const Camera& camera) {
  const EdgeletObject& o = codebook.objects.at(object);
  const double range = o.views.at(view).distance * (camera.fx() / codebook.camera.fx()) / scale;
  const Eigen::Vector3d ray = Eigen::Vector3d((anchor.x - camera.cx()) / camera.fx(),
                                              (anchor.y - camera.cy()) / camera.fy(), 1.0)
                                  .normalized();
  const Eigen::Matrix3d turn_ray =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ray).toRotationMatrix();
  const Eigen::Matrix3d inplane =
      Eigen::AngleAxisd(rotation, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return Rigid3d(turn_ray * inplane * o.views.at(view).rotation, ray * range);
}

void DrawEdgeletContour(cv::Mat& bgr, const EdgeletCodebook& codebook, const EdgeletDetection& d,
                        const cv::Scalar& color) {
  const EdgeletObject* object = codebook.FindObject(d.obj_id);
  if (!object || d.view < 0 || d.view >= static_cast<int>(object->views.size())) return;
  const double c = d.scale * std::cos(d.rotation), s = d.scale * std::sin(d.rotation);
  for (const EdgePoint& p : object->views[d.view].points) {
    const cv::Point q(static_cast<int>(std::lround(d.anchor.x + c * p.x - s * p.y)),
                      static_cast<int>(std::lround(d.anchor.y + s * p.x + c * p.y)));
    cv::circle(bgr, q, 1, color, cv::FILLED);
  }
}

namespace {

using Complex = std::complex<double>;

// The local search's tolerance, as a multiple of the verification's.
constexpr double kSearchWidening = 3.0;
// Fixed-point units of the vote sums (per px, per unit of ln(scale), cos and sin).
constexpr double kFixed = 65536.0;
// A colour with saturation and value at least these (8-bit HSV) has a hue to compare.
constexpr int kSaturated = 64;
constexpr int kBright = 40;

struct ClusterKey {
  uint64_t value;
  bool operator==(const ClusterKey& o) const { return value == o.value; }
};
struct ClusterHash {
  size_t operator()(const ClusterKey& k) const { return std::hash<uint64_t>()(k.value); }
};

// The votes of one place (object, anchor, scale, rotation cell) from any of its views: the views
// of the neighbourhood agree on the similarity, so they vote together; the one of them that
// scores best at the screening is verified.
struct Cluster {
  int object = 0;
  int votes = 0;
  // Sums of the votes' anchor, ln(scale), cos and sin of the rotation in fixed point (kFixed
  // units), so that they do not depend on the order the threads add them in.
  int64_t sx = 0, sy = 0, slog = 0, scos = 0, ssin = 0;

  double X() const { return static_cast<double>(sx) / kFixed / votes; }
  double Y() const { return static_cast<double>(sy) / kFixed / votes; }
  double Scale() const { return std::exp(static_cast<double>(slog) / kFixed / votes); }
  double Rotation() const {
    return std::atan2(static_cast<double>(ssin), static_cast<double>(scos));
  }
  std::vector<std::pair<int, int>> views;  // (view, votes)
  int chosen = -1;  // the view verified (screening's best), -1 before screening

  void AddView(int view, int n) {
    for (auto& v : views)
      if (v.first == view) {
        v.second += n;
        return;
      }
    views.push_back({view, n});
  }
};

// The mean point score of a view under a similarity: each point 1 - d / tol on the distance
// transform of its orientation, 0 outside the image.
double PointScore(const EdgeletView& view, const EdgeletImage& image, double ax, double ay,
                  double rotation, double scale, double tol) {
  const double bin_width = M_PI / kChamferOrientations;
  const double c = scale * std::cos(rotation), s = scale * std::sin(rotation);
  int shift = static_cast<int>(std::lround(rotation / bin_width));
  shift = ((shift % kChamferOrientations) + kChamferOrientations) % kChamferOrientations;
  const int w = image.distance.channels[0].cols, h = image.distance.channels[0].rows;
  double score = 0;
  for (const EdgePoint& p : view.points) {
    const int xi = static_cast<int>(std::lround(ax + c * p.x - s * p.y));
    const int yi = static_cast<int>(std::lround(ay + s * p.x + c * p.y));
    if (xi < 0 || yi < 0 || xi >= w || yi >= h) continue;
    const int bin = (p.orientation + shift) % kChamferOrientations;
    score += std::max(0.0, 1.0 - image.distance.channels[bin].at<float>(yi, xi) / tol);
  }
  return view.points.empty() ? 0.0 : score / view.points.size();
}

// The interior points of a view under a similarity: the fraction on scene edges (within `tol`)
// and the fraction whose image colour agrees with the model's.
struct InteriorScores {
  double clutter = 0.0, colour = 0.0;
};
InteriorScores ScoreInterior(const EdgeletView& view, const cv::Mat& hsv, const cv::Mat& any_edge,
                             double ax, double ay, double rotation, double scale, double tol,
                             int hue_tolerance) {
  const double c = scale * std::cos(rotation), s = scale * std::sin(rotation);
  int on_edge = 0, inside = 0, agree = 0;
  for (size_t k = 0; k < view.interior.size(); ++k) {
    const EdgePoint& p = view.interior[k];
    const int xi = static_cast<int>(std::lround(ax + c * p.x - s * p.y));
    const int yi = static_cast<int>(std::lround(ay + s * p.x + c * p.y));
    if (xi < 0 || yi < 0 || xi >= hsv.cols || yi >= hsv.rows) continue;
    ++inside;
    on_edge += any_edge.at<float>(yi, xi) <= tol;
    const HsvColor& model = view.interior_color[k];
    const cv::Vec3b& seen = hsv.at<cv::Vec3b>(yi, xi);
    if (model.s >= kSaturated && model.v >= kBright) {
      const int dh = std::abs(static_cast<int>(seen[0]) - model.h);
      agree += seen[1] >= kSaturated / 2 && std::min(dh, 180 - dh) <= hue_tolerance;
    } else {
      agree += seen[1] < kSaturated || seen[2] < kBright;
    }
  }
  InteriorScores out;
  if (inside) {
    out.clutter = static_cast<double>(on_edge) / inside;
    out.colour = static_cast<double>(agree) / inside;
  }
  return out;
}

}  // namespace

std::vector<EdgeletDetection> DetectEdgelets(const EdgeletCodebook& codebook, const cv::Mat& bgr,
                                             const Camera& camera,
                                             const EdgeletDetectOptions& options,
                                             EdgeletSummary* summary) {
  options.Check();
  CASCADE_INPUT_CHECK(bgr.type() == CV_8UC3 && !bgr.empty(),
                      "edgelet detection needs a colour image (8-bit, 3 channels)");
  EdgeletSummary local;
  EdgeletSummary& sum = summary ? *summary : local;
  sum = {};
  Timer total, timer;
  const EdgeletTrainOptions& trained = codebook.options;
  const cv::Size size = bgr.size();
  const double scale = EdgeletImageScale(size);
  const double tolerance = options.tolerance * scale;
  const EdgeletImage image =
      ExtractEdgeletImage(bgr, trained.edgelets, kSearchWidening * tolerance + 1.0);
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  const int hue_tolerance =
      static_cast<int>(std::lround(options.colour_hue_tolerance * 90 / M_PI));  // 0-179 units
  // Distance to any scene edge, for the interior test.
  cv::Mat any_edge;
  cv::distanceTransform(~image.edges.edges, any_edge, cv::DIST_L2, cv::DIST_MASK_3, CV_32F);
  sum.edgelets = static_cast<int>(image.edgelets.size());
  sum.edges_ms = timer.ElapsedMs();

  timer.Restart();
  const std::vector<Constellation> constellations =
      TraceConstellations(image.edgelets, size, scale, trained.tracing, /*enumerate=*/false,
                          options.seed, &sum.tracing);
  sum.trace_ms = timer.ElapsedMs();

  // Objects enabled, and the similarity's scale relative to the training image.
  std::vector<uint8_t> enabled(codebook.objects.size(), options.objects.empty() ? 1 : 0);
  for (int id : options.objects)
    for (size_t k = 0; k < codebook.objects.size(); ++k)
      if (codebook.objects[k].obj_id == id) enabled[k] = 1;

  // Votes: each codebook entry of a matched key gives the similarity (complex least squares over
  // the m midpoints) that takes its view onto the image.
  timer.Restart();
  const int m = trained.tracing.Size();
  const double cell = options.cluster_cell * scale;
  const double fit_tolerance = 0.5 * trained.tracing.stripe_width * scale;
  const int threads = std::max(1, omp_get_max_threads());
  std::vector<std::unordered_map<ClusterKey, Cluster, ClusterHash>> maps(threads);
  std::vector<long long> matches(threads, 0), hypotheses(threads, 0);
#pragma omp parallel
  {
    const int tid = omp_get_thread_num();
    auto& map = maps[tid];
#pragma omp for schedule(dynamic, 64)
    for (size_t c = 0; c < constellations.size(); ++c) {
      const Constellation& con = constellations[c];
      const auto [begin, end] =
          codebook.Lookup(ConstellationKey(image.edgelets, con, trained.descriptor));
      if (begin == end) continue;
      ++matches[tid];
      Complex q[kMaxConstellation];
      Complex qc = 0;
      for (int j = 0; j < m; ++j) {
        const cv::Point2f& p = image.edgelets[con.index[j]].mid;
        q[j] = Complex(p.x, p.y);
        qc += q[j];
      }
      qc /= m;
      for (uint32_t e = begin; e < end; ++e) {
        const CodebookEntry& entry = codebook.entries[e];
        if (!enabled[entry.object]) continue;
        Complex p[kMaxConstellation];
        Complex pc = 0;
        for (int j = 0; j < m; ++j) {
          p[j] = Complex(0.25 * entry.mid[2 * j], 0.25 * entry.mid[2 * j + 1]);
          pc += p[j];
        }
        pc /= m;
        Complex num = 0;
        double den = 0;
        for (int j = 0; j < m; ++j) {
          num += std::conj(p[j] - pc) * (q[j] - qc);
          den += std::norm(p[j] - pc);
        }
        if (den <= 0) continue;
        const Complex z = num / den;
        const double s = std::abs(z);
        if (s < options.min_scale || s > options.max_scale) continue;
        double residual = 0;
        for (int j = 0; j < m; ++j) residual += std::norm(q[j] - qc - z * (p[j] - pc));
        if (std::sqrt(residual / m) > fit_tolerance) continue;
        ++hypotheses[tid];
        const Complex a = qc - z * pc;  // where the view's anchor goes
        const double angle = std::arg(z);
        const int64_t kx = static_cast<int64_t>(std::floor(a.real() / cell));
        const int64_t ky = static_cast<int64_t>(std::floor(a.imag() / cell));
        const int64_t ks = static_cast<int64_t>(std::floor(std::log(s) / options.cluster_scale));
        const int64_t ka = static_cast<int64_t>(std::floor((angle + M_PI) / options.cluster_angle));
        uint64_t key = entry.object;
        key = key * 4096 + static_cast<uint64_t>(kx + 2048);
        key = key * 4096 + static_cast<uint64_t>(ky + 2048);
        key = key * 64 + static_cast<uint64_t>(ks + 32);
        key = key * 64 + static_cast<uint64_t>(ka);
        Cluster& cl = map[{key}];
        cl.object = entry.object;
        cl.AddView(entry.view, 1);
        ++cl.votes;
        cl.sx += std::llround(a.real() * kFixed);
        cl.sy += std::llround(a.imag() * kFixed);
        cl.slog += std::llround(std::log(s) * kFixed);
        cl.scos += std::llround(std::cos(angle) * kFixed);
        cl.ssin += std::llround(std::sin(angle) * kFixed);
      }
    }
  }
  std::unordered_map<ClusterKey, Cluster, ClusterHash> merged = std::move(maps[0]);
  for (int t = 1; t < threads; ++t)
    for (auto& [key, cl] : maps[t]) {
      Cluster& into = merged[key];
      into.object = cl.object;
      for (const auto& v : cl.views) into.AddView(v.first, v.second);
      into.votes += cl.votes;
      into.sx += cl.sx;
      into.sy += cl.sy;
      into.slog += cl.slog;
      into.scos += cl.scos;
      into.ssin += cl.ssin;
    }
  for (int t = 0; t < threads; ++t) {
    sum.matches += matches[t];
    sum.hypotheses += hypotheses[t];
  }
  sum.clusters = static_cast<long long>(merged.size());
  std::vector<std::pair<uint64_t, Cluster>> ranked;
  ranked.reserve(merged.size());
  for (auto& [key, cl] : merged)
    if (cl.votes >= options.min_votes) ranked.push_back({key.value, cl});
  // The places of most votes are screened by their point score at the mean similarity (on the
  // search's wide tolerance), and the best max_verified of those verified.
  const size_t screen = std::min<size_t>(ranked.size(), options.max_screened);
  std::partial_sort(ranked.begin(), ranked.begin() + screen, ranked.end(),
                    [](const auto& a, const auto& b) {
                      return a.second.votes != b.second.votes ? a.second.votes > b.second.votes
                                                              : a.first < b.first;
                    });
  ranked.resize(screen);
  const double wide = kSearchWidening * tolerance;
  std::vector<std::pair<double, size_t>> screened(ranked.size());
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < ranked.size(); ++i) {
    // Each view that voted for the place (at most the 8 of most votes) at the mean similarity,
    // its point score times its colour agreement; the best one is verified.
    Cluster& cl = ranked[i].second;
    std::vector<std::pair<int, int>> views = cl.views;
    std::sort(views.begin(), views.end(), [](const auto& a, const auto& b) {
      return a.second != b.second ? a.second > b.second : a.first < b.first;
    });
    if (views.size() > 8) views.resize(8);
    double best = -1;
    const double ax = cl.X(), ay = cl.Y(), rot = cl.Rotation(), sc = cl.Scale();
    for (const auto& [v, n] : views) {
      const EdgeletView& view = codebook.objects[cl.object].views[v];
      double score = PointScore(view, image, ax, ay, rot, sc, wide);
      if (options.colour_weight > 0)
        score *=
            1.0 -
            options.colour_weight *
                (1.0 -
                 ScoreInterior(view, hsv, any_edge, ax, ay, rot, sc, wide, hue_tolerance).colour);
      if (score > best) best = score, cl.chosen = v;
    }
    screened[i] = {-best, i};
  }
  const size_t keep = std::min<size_t>(screened.size(), options.max_verified);
  std::partial_sort(screened.begin(), screened.begin() + keep, screened.end());
  {
    std::vector<std::pair<uint64_t, Cluster>> kept;
    for (size_t k = 0; k < keep; ++k) kept.push_back(std::move(ranked[screened[k].second]));
    ranked = std::move(kept);
  }
  sum.vote_ms = timer.ElapsedMs();

  // Verification: the view's edge points under the cluster's mean similarity on the oriented
  // distance transform.
  timer.Restart();
  std::vector<EdgeletDetection> found(ranked.size());
#pragma omp parallel for schedule(dynamic, 8)
  for (size_t i = 0; i < ranked.size(); ++i) {
    const Cluster& cl = ranked[i].second;
    const EdgeletView& view = codebook.objects[cl.object].views[cl.chosen];
    EdgeletDetection& d = found[i];
    d.obj_id = codebook.objects[cl.object].obj_id;
    d.view = cl.chosen;
    d.votes = cl.votes;
    d.anchor = cv::Point2f(static_cast<float>(cl.X()), static_cast<float>(cl.Y()));
    d.scale = cl.Scale();
    d.rotation = cl.Rotation();
    // The score of a similarity, then a local search from the cluster's mean (the views are
    // view_step apart and the votes quantised): coordinate steps in position, rotation and scale,
    // halved when none improves.
    auto score_at = [&](double x, double y, double r, double sc, double tol) {
      return PointScore(view, image, x, y, r, sc, tol);
    };
    double ax = d.anchor.x, ay = d.anchor.y, rot = d.rotation, sc = d.scale;
    // The search scores on a wider tolerance (a basin that reaches hypotheses a few px off), the
    // result on the tolerance.
    double best = score_at(ax, ay, rot, sc, wide);
    double step_xy = 2 * tolerance, step_rot = 0.5 * options.cluster_angle,
           step_scale = 0.5 * options.cluster_scale;
    for (int round = 0; round < options.refine_rounds; ++round) {
      bool moved = false;
      for (int k = 0; k < 8; ++k) {
        const double sign = (k & 1) ? -1.0 : 1.0;
        double tx = ax, ty = ay, tr = rot, ts = sc;
        if (k < 2)
          tx += sign * step_xy;
        else if (k < 4)
          ty += sign * step_xy;
        else if (k < 6)
          tr += sign * step_rot;
        else
          ts *= std::exp(sign * step_scale);
        const double v = score_at(tx, ty, tr, ts, wide);
        if (v > best + 1e-9) best = v, ax = tx, ay = ty, rot = tr, sc = ts, moved = true;
      }
      if (!moved) step_xy *= 0.5, step_rot *= 0.5, step_scale *= 0.5;
    }
    d.anchor = cv::Point2f(static_cast<float>(ax), static_cast<float>(ay));
    d.rotation = rot;
    d.scale = sc;
    d.coverage = score_at(ax, ay, rot, sc, tolerance);
    const double c = sc * std::cos(rot), s = sc * std::sin(rot);
    const InteriorScores interior =
        ScoreInterior(view, hsv, any_edge, ax, ay, rot, sc, tolerance, hue_tolerance);
    d.clutter = interior.clutter;
    d.colour = interior.colour;
    d.score = d.coverage * std::max(0.0, 1.0 - options.clutter_weight * d.clutter) *
              (1.0 - options.colour_weight * (1.0 - d.colour));

    // The box: of the view's edge points (the silhouette's among them) under the similarity.
    double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
    for (const EdgePoint& p : view.points) {
      const double x = d.anchor.x + c * p.x - s * p.y, y = d.anchor.y + s * p.x + c * p.y;
      x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
    }
    const cv::Rect box(static_cast<int>(std::floor(x0)), static_cast<int>(std::floor(y0)),
                       static_cast<int>(std::ceil(x1 - x0)) + 1,
                       static_cast<int>(std::ceil(y1 - y0)) + 1);
    d.bbox = box & cv::Rect(0, 0, size.width, size.height);
    d.cam_from_model =
        EdgeletPose(codebook, cl.object, d.view, d.anchor, d.scale, d.rotation, camera);
  }
  sum.verified = static_cast<long long>(found.size());
  sum.verify_ms = timer.ElapsedMs();

  // NMS over boxes: within an object at nms_iou, across objects at nms_iou_objects.
  timer.Restart();
  std::vector<EdgeletDetection> passed;
  for (EdgeletDetection& d : found)
    if (d.score >= options.min_score && d.bbox.area() > 0) passed.push_back(d);
  sum.passed = static_cast<long long>(passed.size());
  std::stable_sort(
      passed.begin(), passed.end(),
      [](const EdgeletDetection& a, const EdgeletDetection& b) { return a.score > b.score; });
  std::vector<EdgeletDetection> out;
  for (const EdgeletDetection& d : passed) {
    bool suppressed = false;
    for (const EdgeletDetection& k : out) {
      const double iou = BoxIoU(d.bbox, k.bbox);
      if (iou > (k.obj_id == d.obj_id ? options.nms_iou : options.nms_iou_objects)) {
        suppressed = true;
        break;
      }
    }
    if (!suppressed) out.push_back(d);
    if (options.max_detections > 0 && static_cast<int>(out.size()) >= options.max_detections) break;
  }
  sum.detections = static_cast<long long>(out.size());
  sum.nms_ms = timer.ElapsedMs();
  sum.total_ms = total.ElapsedMs();
  return out;
}

}  // namespace cascade

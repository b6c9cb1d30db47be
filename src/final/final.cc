#include "final/final.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/image_ops.h"

namespace cascade {

void FinalVerifyOptions::Check() const {
  CASCADE_INPUT_CHECK(depth_k > 0 && depth_k < 1,
                      "final.depth_k must be in (0, 1) (got " << depth_k << ")");
  CASCADE_INPUT_CHECK(
      std::isfinite(min_depth_tolerance) && min_depth_tolerance >= 0,
      "final.min_depth_tolerance must be >= 0 mm (got " << min_depth_tolerance << ")");
  CASCADE_INPUT_CHECK(edge_distance >= 0 && edge_distance <= 20,
                      "final.edge_distance must be in [0, 20] px (got " << edge_distance << ")");
  CASCADE_INPUT_CHECK(normal_angle > 0 && normal_angle <= M_PI / 2,
                      "final.normal_angle_deg must be in (0, 90] degrees (got "
                          << normal_angle * 180 / M_PI << ")");
  CASCADE_INPUT_CHECK(
      min_visible_fraction >= 0 && min_visible_fraction <= 1,
      "final.min_visible_fraction must be in [0, 1] (got " << min_visible_fraction << ")");
  CASCADE_INPUT_CHECK(max_violations >= 0 && max_violations <= 1,
                      "final.max_violations must be in [0, 1] (got " << max_violations << ")");
  CASCADE_INPUT_CHECK(min_silhouette >= 0 && min_silhouette <= 1,
                      "final.min_silhouette must be in [0, 1] (got " << min_silhouette << ")");
  CASCADE_INPUT_CHECK(
      surround_ring_from >= 1 && surround_ring_to > surround_ring_from && surround_ring_to <= 64,
      "final.surround_ring_from and surround_ring_to must satisfy 1 <= from < to <= "
      "64 px (got "
          << surround_ring_from << ", " << surround_ring_to << ")");
  CASCADE_INPUT_CHECK(
      std::isfinite(surround_plane_tolerance) && surround_plane_tolerance > 0,
      "final.surround_plane_tolerance must be > 0 mm (got " << surround_plane_tolerance << ")");
  CASCADE_INPUT_CHECK(
      surround_min_share > 0 && surround_min_share <= 1,
      "final.surround_min_share must be in (0, 1] (got " << surround_min_share << ")");
  CASCADE_INPUT_CHECK(
      penetration_depth_k >= 0 && penetration_depth_k <= 1,
      "final.penetration_depth_k must be in [0, 1] (got " << penetration_depth_k << ")");
  CASCADE_INPUT_CHECK(
      std::isfinite(min_penetration_depth) && min_penetration_depth >= 0,
      "final.min_penetration_depth must be >= 0 mm (got " << min_penetration_depth << ")");
  CASCADE_INPUT_CHECK(max_penetration >= 0 && max_penetration <= 1,
                      "final.max_penetration must be in [0, 1] (got " << max_penetration << ")");
  CASCADE_INPUT_CHECK(min_score >= 0 && min_score <= 1,
                      "final.min_score must be in [0, 1] (got " << min_score << ")");
  CASCADE_INPUT_CHECK(stride >= 1 && stride <= 8,
                      "final.stride must be in [1, 8] px (got " << stride << ")");
  CASCADE_INPUT_CHECK(max_explained > 0 && max_explained <= 1,
                      "final.max_explained must be in (0, 1] (got " << max_explained << ")");
  CASCADE_INPUT_CHECK(iou_threshold > 0 && iou_threshold <= 1,
                      "final.iou_threshold must be in (0, 1] (got " << iou_threshold << ")");
}

std::string FinalScores::Summary() const {
  char text[240];
  std::snprintf(
      text, sizeof(text),
      "agreement %.2f (depth %.2f, normals %.2f, colour %.2f; silhouette %.2f, penetration "
      "%.2f (flush with %.2f of the surroundings), visible %.2f, violations %d of %d)",
      agreement, depth, normals, color, silhouette, penetration, flush, visible, violations,
      known - occluded);
  return text;
}

namespace {

// Whether grid pixel (i, j) of a rendering is on its silhouette's contour and, if so, whether
// the scene stands back beyond it: looking `offset` px beyond the contour in each direction
// where the grid neighbour is empty (or outside the rendered region), the scene is farther than
// the rendered depth `dr` + `step`. Returns kInside, kFlush (the scene is known there and not
// farther), kStandsOut, or kUnknown (the scene beyond is unknown or outside the image in every
// such direction: a sensor shadow or the image border, which tell nothing).
enum ContourState { kInside, kFlush, kStandsOut, kUnknown };
ContourState Contour(const cv::Mat& rendered, int i, int j, const cv::Mat& scene_depth, int u,
                     int v, float dr, double step, int offset) {
  static const int kDirections[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
  ContourState state = kInside;
  for (const auto& d : kDirections) {
    const int ni = i + d[0], nj = j + d[1];
    const bool empty = ni < 0 || nj < 0 || ni >= rendered.cols || nj >= rendered.rows ||
                       rendered.at<float>(nj, ni) <= 0;
    if (!empty) continue;
    if (state == kInside) state = kUnknown;
    const int su = u + d[0] * offset, sv = v + d[1] * offset;
    if (su < 0 || sv < 0 || su >= scene_depth.cols || sv >= scene_depth.rows) continue;
    const float ds = scene_depth.at<float>(sv, su);
    if (ds <= 0) continue;
    if (ds > dr + step) return kStandsOut;
    state = kFlush;
  }
  return state;
}

// The scene point at pixel (u, v) and depth z (mm), camera frame.
Eigen::Vector3d Backproject(const Camera& camera, int u, int v, float z) {
  return {(u - camera.cx()) * z / camera.fx(), (v - camera.cy()) * z / camera.fy(), z};
}

// The plane through most of `points` (inliers within `tolerance`), by RANSAC over a fixed
// deterministic sequence of triples; returns the plane as a unit normal and offset
// (n.x + offset = 0) and sets `inliers` (the points within `tolerance`; none when no triple
// spans a plane).
void FitPlane(const std::vector<Eigen::Vector3d>& points, double tolerance, Eigen::Vector3d* normal,
              double* offset, std::vector<bool>* inliers) {
  const int n = static_cast<int>(points.size());
  int best = 0;
  uint32_t state = 0x9e3779b9u;
  auto next = [&]() {
    state = state * 1664525u + 1013904223u;
    return static_cast<int>((state >> 8) % static_cast<uint32_t>(n));
  };
  for (int iteration = 0; iteration < 64; ++iteration) {
    const Eigen::Vector3d& a = points[next()];
    const Eigen::Vector3d& b = points[next()];
    const Eigen::Vector3d& c = points[next()];
    Eigen::Vector3d nv = (b - a).cross(c - a);
    const double norm = nv.norm();
    if (norm < 1e-6) continue;
    nv /= norm;
    const double d = -nv.dot(a);
    int count = 0;
    for (const Eigen::Vector3d& p : points) count += std::abs(nv.dot(p) + d) <= tolerance;
    if (count > best) best = count, *normal = nv, *offset = d;
  }
  inliers->assign(n, false);
  if (best == 0) return;
  for (int k = 0; k < n; ++k)
    (*inliers)[k] = std::abs(normal->dot(points[k]) + *offset) <= tolerance;
}

// The penetration part (see FinalScores): `rendered` is the grid rendering of the ROI at `roi`,
// `agreeing` the scene points of the agreeing pixels, `flush_tolerance` the depth tolerance. The
// surroundings are modelled by up to two planes (a desk and a wall, or a neighbour's face), each
// holding at least a share of the ring.
void Penetration(const cv::Mat& rendered, const cv::Rect& roi, const RefineScene& scene,
                 const ObjectModel& model, const Rigid3d& cam_from_model,
                 const std::vector<Eigen::Vector3d>& agreeing, double flush_tolerance,
                 const FinalVerifyOptions& options, FinalScores* s) {
  const int stride = options.stride;
  const int from = (options.surround_ring_from + stride - 1) / stride;  // grid cells
  const int to = (options.surround_ring_to + stride - 1) / stride;
  cv::Mat mask = cv::Mat::zeros(rendered.rows + 2 * to, rendered.cols + 2 * to, CV_8U);
  mask(cv::Rect(to, to, rendered.cols, rendered.rows)).setTo(255, rendered > 0);
  cv::Mat near, far;
  cv::dilate(mask, near,
             cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * from + 1, 2 * from + 1}));
  cv::dilate(mask, far, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * to + 1, 2 * to + 1}));
  std::vector<Eigen::Vector3d> ring;
  for (int j = 0; j < mask.rows; ++j) {
    for (int i = 0; i < mask.cols; ++i) {
      if (!far.at<uchar>(j, i) || near.at<uchar>(j, i)) continue;
      const int u = roi.x + (i - to) * stride, v = roi.y + (j - to) * stride;
      if (u < 0 || v < 0 || u >= scene.depth.cols || v >= scene.depth.rows) continue;
      const float z = scene.depth.at<float>(v, u);
      if (z > 0) ring.push_back(Backproject(scene.camera, u, v, z));
    }
  }
  constexpr int kMinPoints = 16;
  if (static_cast<int>(ring.size()) < kMinPoints || agreeing.empty()) return;
  // The sensor's depth noise grows with the square of the distance (Khoshelham and Elberink
  // 2012), and so does the plane tolerance.
  std::vector<double> depths;
  depths.reserve(ring.size());
  for (const Eigen::Vector3d& p : ring) depths.push_back(p.z());
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  const double metres = depths[depths.size() / 2] / 1000.0;
  const double tolerance = options.surround_plane_tolerance * std::max(1.0, metres * metres);
  const double height =
      std::max({options.min_penetration_depth, 2 * tolerance,
                options.penetration_depth_k * 2 * model.oriented_box.half_extents.minCoeff()});
  const std::vector<Eigen::Vector3f>& vertices = model.mesh.vertices;
  const size_t step = std::max<size_t>(1, vertices.size() / 1000);
  const Eigen::Matrix3d rotation = cam_from_model.rotation;
  const Eigen::Vector3d translation = cam_from_model.translation;
  std::vector<Eigen::Vector3d> rest = ring;
  int on_flush = 0;
  for (int k = 0; k < 2 && static_cast<int>(rest.size()) >= kMinPoints; ++k) {
    Eigen::Vector3d normal;
    double offset = 0.0;
    std::vector<bool> inliers;
    FitPlane(rest, tolerance, &normal, &offset, &inliers);
    const int count = static_cast<int>(std::count(inliers.begin(), inliers.end(), true));
    if (count < kMinPoints || count < options.surround_min_share * ring.size()) break;
    std::vector<Eigen::Vector3d> outliers;
    for (size_t q = 0; q < rest.size(); ++q)
      if (!inliers[q]) outliers.push_back(rest[q]);
    rest = std::move(outliers);
    if (offset < 0) normal = -normal, offset = -offset;  // the camera on the positive side
    // The plane counts when the visible surface lies on it (flush with the surroundings): not
    // behind (an occluder's face) nor in front (a neighbour's face the object rises above).
    std::vector<double> distances;
    distances.reserve(agreeing.size());
    for (const Eigen::Vector3d& p : agreeing) distances.push_back(normal.dot(p) + offset);
    std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
    if (std::abs(distances[distances.size() / 2]) > flush_tolerance) continue;
    on_flush += count;
    int behind = 0, total = 0;
    for (size_t q = 0; q < vertices.size(); q += step, ++total)
      behind += normal.dot(rotation * vertices[q].cast<double>() + translation) + offset < -height;
    if (total > 0) s->penetration = std::max(s->penetration, static_cast<double>(behind) / total);
  }
  s->flush = static_cast<double>(on_flush) / ring.size();
}

}  // namespace

FinalScores FinalVerify(const FinalScene& scene, const Renderer& renderer, int model_index,
                        const ObjectModel& model, const Rigid3d& cam_from_model,
                        const FinalVerifyOptions& options, const VerifyOptions& color) {
  const RefineScene& r = *scene.refine;
  FinalScores s;
  cv::Rect box = ProjectedBox(model.mesh, cam_from_model, r.camera);
  if (box.empty()) return s;
  const int margin = 2 * options.stride;
  box = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin) &
        cv::Rect(0, 0, r.camera.width, r.camera.height);
  RenderOptions render_options;
  render_options.outputs = kRenderDepth | kRenderNormals | kRenderColor;
  render_options.ambient = 1.0;  // the mesh's own colours, unshaded
  render_options.diffuse = 0.0;
  const Rendering ren =
      renderer.Render(model_index, cam_from_model, r.camera, {box, options.stride}, render_options);
  const cv::Mat model_hsv = BgrToHsv(ren.color);

  const double tolerance = std::max(options.min_depth_tolerance, options.depth_k * model.diameter);
  const float cos_angle = static_cast<float>(std::cos(options.normal_angle));
  int normals_ok = 0, colors_ok = 0, contour = 0, contour_on_edge = 0;
  int u_min = r.camera.width, v_min = r.camera.height, u_max = -1, v_max = -1;
  std::vector<Eigen::Vector3d> agreeing;
  for (int j = 0; j < ren.depth.rows; ++j) {
    for (int i = 0; i < ren.depth.cols; ++i) {
      const float dr = ren.depth.at<float>(j, i);
      if (dr <= 0) continue;
      const int u = ren.roi.x + i * options.stride, v = ren.roi.y + j * options.stride;
      ++s.rendered;
      u_min = std::min(u_min, u), u_max = std::max(u_max, u);
      v_min = std::min(v_min, v), v_max = std::max(v_max, v);
      const float ds = r.depth.at<float>(v, u);
      const bool occluded = ds > 0 && ds < dr - tolerance;
      if (!occluded) {
        const ContourState state = Contour(ren.depth, i, j, r.depth, u, v, dr, tolerance,
                                           options.stride + options.edge_distance);
        contour += state == kFlush || state == kStandsOut;
        contour_on_edge += state == kStandsOut;
      }
      if (ds <= 0) continue;
      ++s.known;
      if (occluded) {
        ++s.occluded;
      } else if (ds > dr + tolerance) {
        ++s.violations;
      } else {
        ++s.agreeing;
        agreeing.push_back(Backproject(r.camera, u, v, ds));
        s.agreeing_pixels.emplace_back(u, v);
        const cv::Vec3f& ns = r.normals.at<cv::Vec3f>(v, u);
        const cv::Vec3f& nr = ren.normals.at<cv::Vec3f>(j, i);
        normals_ok += ns.dot(nr) >= cos_angle;
        colors_ok += !color.test_color || ColorsMatch(model_hsv.at<cv::Vec3b>(j, i),
                                                      scene.hsv.at<cv::Vec3b>(v, u), color);
      }
    }
  }
  if (s.rendered > 0)
    s.box = cv::Rect(u_min, v_min, u_max - u_min + options.stride, v_max - v_min + options.stride) &
            cv::Rect(0, 0, r.camera.width, r.camera.height);
  const int visible = s.known - s.occluded;
  s.visible = s.known > 0 ? static_cast<double>(visible) / s.known : 0.0;
  s.depth = visible > 0 ? static_cast<double>(s.agreeing) / visible : 0.0;
  s.silhouette = contour > 0 ? static_cast<double>(contour_on_edge) / contour : 0.0;
  s.normals = s.agreeing > 0 ? static_cast<double>(normals_ok) / s.agreeing : 0.0;
  s.color = s.agreeing > 0 ? static_cast<double>(colors_ok) / s.agreeing : 0.0;
  s.agreement = s.depth * s.normals * s.color;
  Penetration(ren.depth, ren.roi, r, model, cam_from_model, agreeing, tolerance, options, &s);
  s.passed = s.known > 0 && s.visible >= options.min_visible_fraction &&
             s.silhouette >= options.min_silhouette && s.penetration <= options.max_penetration;
  s.seen_through = s.violations > options.max_violations * visible;
  return s;
}

std::vector<int> SuppressAcrossObjects(const std::vector<const FinalScores*>& hypotheses,
                                       const std::vector<double>& scores, cv::Size frame_size,
                                       const FinalVerifyOptions& options) {
  CASCADE_CHECK(hypotheses.size() == scores.size(), "one score per hypothesis");
  std::vector<int> order(hypotheses.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return scores[a] > scores[b]; });
  std::vector<int> kept;
  cv::Mat explained = cv::Mat::zeros(frame_size, CV_8U);
  const cv::Rect frame(0, 0, frame_size.width, frame_size.height);
  for (const int i : order) {
    const FinalScores& h = *hypotheses[i];
    bool suppressed = false;
    for (const int k : kept)
      suppressed |= BoxIoU(h.box, hypotheses[k]->box) >= options.iou_threshold;
    int shared = 0;
    for (const cv::Point& p : h.agreeing_pixels)
      shared += frame.contains(p) && explained.at<uint8_t>(p) != 0;
    suppressed |=
        !h.agreeing_pixels.empty() && shared >= options.max_explained * h.agreeing_pixels.size();
    if (suppressed) continue;
    kept.push_back(i);
    // Each grid pixel stands for its stride x stride cell (the grids of two renders differ).
    for (const cv::Point& p : h.agreeing_pixels)
      explained(cv::Rect(p.x, p.y, options.stride, options.stride) & frame).setTo(1);
  }
  return kept;
}

}  // namespace cascade

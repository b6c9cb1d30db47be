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
  CASCADE_INPUT_CHECK(min_silhouette >= 0 && min_silhouette <= 1,
                      "final.min_silhouette must be in [0, 1] (got " << min_silhouette << ")");
  CASCADE_INPUT_CHECK(min_score >= 0 && min_score <= 1,
                      "final.min_score must be in [0, 1] (got " << min_score << ")");
  CASCADE_INPUT_CHECK(stride >= 1 && stride <= 8,
                      "final.stride must be in [1, 8] px (got " << stride << ")");
  CASCADE_INPUT_CHECK(iou_threshold > 0 && iou_threshold <= 1,
                      "final.iou_threshold must be in (0, 1] (got " << iou_threshold << ")");
}

std::string FinalScores::Summary() const {
  char text[200];
  std::snprintf(text, sizeof(text),
                "agreement %.2f (depth %.2f, normals %.2f, colour %.2f; silhouette %.2f, visible "
                "%.2f, violations %d of %d)",
                agreement, depth, normals, color, silhouette, visible, violations,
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
  s.passed = s.known > 0 && s.visible >= options.min_visible_fraction &&
             s.silhouette >= options.min_silhouette;
  return s;
}

}  // namespace cascade

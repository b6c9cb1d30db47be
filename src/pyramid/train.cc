// Template rendering and LINE2D feature extraction at every pose of the grid.
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "pyramid/pyramid.h"
#include "render/render.h"
#include "templates/templates.h"

namespace cascade {
namespace {

struct Candidate {
  float score;
  int x, y;
};

// Greedy spread-out selection (Hinterstoisser et al. 2012): candidates in decreasing score
// are taken when no taken one is closer than the spacing, which starts at
// sqrt(#candidates / count) and shrinks until `count` are found or it reaches min_spacing.
std::vector<Candidate> SelectSpread(std::vector<Candidate> candidates, int count,
                                    double min_spacing, double shrink) {
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  std::vector<Candidate> best;
  if (candidates.empty()) return best;
  double spacing = std::max(min_spacing, std::sqrt(static_cast<double>(candidates.size()) / count));
  while (true) {
    std::vector<Candidate> taken;
    const double s2 = spacing * spacing - 1e-9;
    for (const Candidate& c : candidates) {
      bool free = true;
      for (const Candidate& t : taken) {
        const double dx = c.x - t.x, dy = c.y - t.y;
        if (dx * dx + dy * dy < s2) {
          free = false;
          break;
        }
      }
      if (!free) continue;
      taken.push_back(c);
      if (static_cast<int>(taken.size()) == count) break;
    }
    if (taken.size() > best.size()) best = taken;
    if (static_cast<int>(best.size()) >= count || spacing <= min_spacing + 1e-9) break;
    spacing = std::max(min_spacing, spacing * shrink);
  }
  return best;
}

// Features of one rendered view; the anchor is at (ax, ay) in the rendering's coordinates.
void ExtractFeatures(const Rendering& r, const Camera& roi_camera, const cv::Point& anchor,
                     const PyramidFeatureOptions& options, PyramidTemplate* t) {
  t->features.clear();
  const cv::Mat& mask = r.mask;
  const int rows = mask.rows, cols = mask.cols;
  auto inside = [&](int x, int y) {
    return x >= 0 && y >= 0 && x < cols && y < rows && mask.at<uint8_t>(y, x) != 0;
  };
  // Colour gradients on the silhouette contour: pixels on either side of the mask border.
  const ColorGradients g = ComputeColorGradients(r.color, options.gradients);
  std::vector<Candidate> contour;
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      const bool in = inside(x, y);
      if (in == inside(x + 1, y) && in == inside(x - 1, y) && in == inside(x, y + 1) &&
          in == inside(x, y - 1)) {
        continue;
      }
      if (g.orientation.at<uint8_t>(y, x) == kInvalidBin) continue;
      contour.push_back({g.magnitude.at<float>(y, x), x, y});
    }
  }
  for (const Candidate& c : SelectSpread(contour, options.num_gradient_features,
                                         options.min_feature_spacing, options.spacing_shrink)) {
    t->features.push_back({static_cast<int16_t>(c.x - anchor.x),
                           static_cast<int16_t>(c.y - anchor.y),
                           g.orientation.at<uint8_t>(c.y, c.x), 0});
  }
  if (options.use_normals && !r.depth.empty()) {
    const cv::Mat bins = QuantizeNormals(EstimateNormals(r.depth, roi_camera, options.normals));
    cv::Mat dist;
    cv::distanceTransform(mask, dist, cv::DIST_L2, 3);
    std::vector<Candidate> interior;
    for (int y = 0; y < rows; ++y) {
      for (int x = 0; x < cols; ++x) {
        const float d = dist.at<float>(y, x);
        if (d <= 0 || d < options.normal_min_contour_distance) continue;
        if (bins.at<uint8_t>(y, x) == kInvalidBin) continue;
        interior.push_back({d, x, y});
      }
    }
    for (const Candidate& c : SelectSpread(interior, options.num_normal_features,
                                           options.min_feature_spacing, options.spacing_shrink)) {
      t->features.push_back({static_cast<int16_t>(c.x - anchor.x),
                             static_cast<int16_t>(c.y - anchor.y), bins.at<uint8_t>(c.y, c.x), 1});
    }
  }
  if (t->features.empty()) return;
  t->min_dx = t->max_dx = t->features[0].dx;
  t->min_dy = t->max_dy = t->features[0].dy;
  for (const PyramidFeature& f : t->features) {
    t->min_dx = std::min(t->min_dx, f.dx);
    t->max_dx = std::max(t->max_dx, f.dx);
    t->min_dy = std::min(t->min_dy, f.dy);
    t->max_dy = std::max(t->max_dy, f.dy);
  }
}

}  // namespace

TemplatePyramid BuildTemplatePyramid(const ObjectModel& model, const Renderer& renderer,
                                     int render_model, const Camera& camera,
                                     const PyramidOptions& options,
                                     const std::function<void(size_t)>& progress) {
  options.Check();
  camera.Check("pyramid camera");
  TemplatePyramid pyramid;
  pyramid.obj_id = model.id;
  pyramid.obj_name = model.name;
  pyramid.model_center = model.box.Center();
  pyramid.camera = camera;
  pyramid.options = options;
  pyramid.levels = BuildPyramidLevels(options.grid, options.max_levels);

  const auto values = GridValues(options.grid);
  const auto& dims = pyramid.levels[0].dims;
  const int n = pyramid.levels[0].size();
  pyramid.templates.resize(n);
  for (int id = 0; id < n; ++id) {
    PyramidTemplate& t = pyramid.templates[id];
    t.id = id;
    int rest = id;
    for (int d = 3; d >= 0; --d) {
      t.grid[d] = rest % dims[d];
      rest /= dims[d];
    }
    t.latitude = values[0][t.grid[0]];
    t.longitude = values[1][t.grid[1]];
    t.radius = values[2][t.grid[2]];
    t.inplane = values[3][t.grid[3]];
    Viewpoint view;
    view.azimuth = t.longitude;
    view.elevation = t.latitude;
    view.inplane = t.inplane;
    view.rotation = LookAtRotation(t.longitude, t.latitude, t.inplane);
    t.cam_from_model = TemplatePose(model, view, t.radius);
  }

  RenderOptions render_options;
  render_options.outputs = kRenderMask | kRenderColor;
  if (options.features.use_normals) render_options.outputs |= kRenderDepth;
  // The anchor: the pixel nearest to where the bounding-box centre projects.
  const cv::Point anchor_image(static_cast<int>(std::lround(camera.cx())),
                               static_cast<int>(std::lround(camera.cy())));
  for (int begin = 0; begin < n; begin += options.batch_size) {
    const int end = std::min(n, begin + options.batch_size);
#pragma omp parallel for schedule(dynamic, 4)
    for (int id = begin; id < end; ++id) {
      PyramidTemplate& t = pyramid.templates[id];
      cv::Rect roi = ProjectedBox(model.mesh, t.cam_from_model, camera);
      // A margin for the blur and the gradient kernel around the silhouette.
      const int margin = 3 + options.features.gradients.blur_size;
      roi = cv::Rect(roi.x - margin, roi.y - margin, roi.width + 2 * margin,
                     roi.height + 2 * margin) &
            cv::Rect(0, 0, camera.width, camera.height);
      if (roi.empty()) continue;
      RenderRegion region;
      region.roi = roi;
      const Rendering r =
          renderer.Render(render_model, t.cam_from_model, camera, region, render_options);
      const Camera roi_camera(camera.fx(), camera.fy(), camera.cx() - roi.x, camera.cy() - roi.y,
                              roi.width, roi.height, camera.depth_scale);
      ExtractFeatures(r, roi_camera, anchor_image - roi.tl(), options.features, &t);
    }
    if (progress) progress(static_cast<size_t>(end - begin));
  }
  return pyramid;
}

}  // namespace cascade

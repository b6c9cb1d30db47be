#include "templates/templates.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/progress.h"
#include "render/render.h"

namespace cascade {
namespace {

struct Candidate {
  float score;
  int index;  // y * cols + x
};

// Greedy spread-out selection (Hinterstoisser et al. 2012): candidates in decreasing score
// are taken when no taken point is closer than `spacing`; the spacing starts at
// sqrt(#candidates / count) and shrinks until `count` points are found or it reaches
// `min_spacing`.
std::vector<int> SelectSpread(std::vector<Candidate> candidates, int cols, int rows, int count,
                              double min_spacing, double shrink) {
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  std::vector<int> best;
  if (candidates.empty() || count <= 0) return best;
  double spacing = std::max(min_spacing, std::sqrt(static_cast<double>(candidates.size()) / count));
  std::vector<uint8_t> blocked(static_cast<size_t>(rows) * cols);
  while (true) {
    std::fill(blocked.begin(), blocked.end(), 0);
    std::vector<int> taken;
    const int r = static_cast<int>(std::ceil(spacing));
    const double spacing_sq = spacing * spacing;
    for (const Candidate& c : candidates) {
      if (blocked[c.index]) continue;
      taken.push_back(c.index);
      if (static_cast<int>(taken.size()) == count) break;
      const int cx = c.index % cols, cy = c.index / cols;
      for (int y = std::max(0, cy - r); y <= std::min(rows - 1, cy + r); ++y) {
        for (int x = std::max(0, cx - r); x <= std::min(cols - 1, cx + r); ++x) {
          const double d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
          if (d2 < spacing_sq - 1e-9) blocked[y * cols + x] = 1;
        }
      }
    }
    if (taken.size() > best.size()) best = taken;
    if (static_cast<int>(best.size()) >= count || spacing <= min_spacing + 1e-9) break;
    spacing = std::max(min_spacing, spacing * shrink);
  }
  return best;
}

}  // namespace

void TrainingOptions::Check() const {
  viewpoints.Check();
  normals.Check();
  gradients.Check();
  CASCADE_INPUT_CHECK(
      template_size >= 16 && template_size <= 1024,
      "training.template_size must be in [16, 1024] px (got " << template_size << ")");
  CASCADE_INPUT_CHECK(grid_size >= 2 && grid_size <= template_size,
                      "training.grid_size must be in [2, template_size] (got " << grid_size << ")");
  CASCADE_INPUT_CHECK(num_normal_features >= 1 && num_normal_features <= 10000,
                      "training.num_normal_features must be in [1, 10000]");
  CASCADE_INPUT_CHECK(num_gradient_features >= 1 && num_gradient_features <= 10000,
                      "training.num_gradient_features must be in [1, 10000]");
  CASCADE_INPUT_CHECK(
      min_feature_spacing >= 1.0,
      "training.min_feature_spacing must be >= 1 px (got " << min_feature_spacing << ")");
  CASCADE_INPUT_CHECK(spacing_shrink > 0.0 && spacing_shrink < 1.0,
                      "training.spacing_shrink must be in (0, 1)");
  CASCADE_INPUT_CHECK(normal_min_edge_distance >= 0,
                      "training.normal_min_edge_distance must be >= 0 px");
  CASCADE_INPUT_CHECK(contour_band >= 1.0, "training.contour_band must be >= 1 px");
  CASCADE_INPUT_CHECK(strong_gradient >= 0, "training.strong_gradient must be >= 0");
  CASCADE_INPUT_CHECK(depth_edge_fraction > 0 && depth_edge_fraction <= 10,
                      "training.depth_edge_fraction must be in (0, 10]");
  CASCADE_INPUT_CHECK(batch_size >= 1, "training.batch_size must be >= 1");
  CASCADE_INPUT_CHECK(
      entry_grid_scale >= 1.0 && entry_grid_scale <= 1.5,
      "training.entry_grid_scale must be in [1, 1.5] (got " << entry_grid_scale << ")");
}

double BoundingRadius(const ObjectModel& model) {
  const Eigen::Vector3f c = model.box.Center().cast<float>();
  float r2 = 0.0f;
  for (const auto& v : model.mesh.vertices) r2 = std::max(r2, (v - c).squaredNorm());
  return std::sqrt(static_cast<double>(r2));
}

double TrainingDistance(const ObjectModel& model, const Camera& camera, int template_size,
                        const std::vector<Viewpoint>& views) {
  const double r = BoundingRadius(model);
  CASCADE_INPUT_CHECK(r > 0, "object " << model.id << ": empty or degenerate mesh");
  const double half = template_size / 2.0 - 1.0;  // one pixel of margin on each side
  if (views.empty()) {
    const double k = std::max(camera.fx(), camera.fy()) / half;
    return r * std::sqrt(1.0 + k * k);
  }
  const Eigen::Vector3d c = model.box.Center();
  const double ax = camera.fx() / half, ay = camera.fy() / half;
  double z_t = 0.0;
#pragma omp parallel for reduction(max : z_t) schedule(static)
  for (long i = 0; i < static_cast<long>(views.size()); ++i) {
    const Eigen::Matrix3d& rot = views[i].rotation;
    for (const Eigen::Vector3f& v : model.mesh.vertices) {
      const Eigen::Vector3d p = rot * (v.cast<double>() - c);
      // fx |x| / (Z + z) <= half  <=>  Z >= fx |x| / half - z.
      z_t = std::max(z_t, std::max(ax * std::abs(p.x()), ay * std::abs(p.y())) - p.z());
    }
  }
  // Never closer than the bounding sphere allows (the camera must stay outside the object).
  return std::max(z_t, 1.05 * r);
}

Rigid3d TemplatePose(const ObjectModel& model, const Viewpoint& view, double z_t) {
  const Eigen::Vector3d c = model.box.Center();
  return Rigid3d(view.rotation, Eigen::Vector3d(0, 0, z_t) - view.rotation * c);
}

Camera TemplateCamera(const Camera& camera, int template_size, cv::Point* offset) {
  // The principal point lands within half a pixel of the template's centre (size - 1) / 2.
  const double half = (template_size - 1) / 2.0;
  const cv::Point off(static_cast<int>(std::lround(camera.cx() - half)),
                      static_cast<int>(std::lround(camera.cy() - half)));
  if (offset) *offset = off;
  return Camera(camera.fx(), camera.fy(), camera.cx() - off.x, camera.cy() - off.y, template_size,
                template_size, camera.depth_scale);
}

std::vector<cv::Point> GridPoints(int window_size, int grid_size) {
  std::vector<cv::Point> points;
  points.reserve(grid_size * grid_size);
  const double cell = static_cast<double>(window_size) / grid_size;
  for (int j = 0; j < grid_size; ++j) {
    for (int i = 0; i < grid_size; ++i) {
      points.emplace_back(static_cast<int>(std::lround((i + 0.5) * cell - 0.5)),
                          static_cast<int>(std::lround((j + 0.5) * cell - 0.5)));
    }
  }
  return points;
}

std::vector<cv::Point> ScaledGridPoints(int window_size, int grid_size, double scale) {
  std::vector<cv::Point> points;
  points.reserve(grid_size * grid_size);
  const double cell = static_cast<double>(window_size) / grid_size;
  const double centre = (window_size - 1) / 2.0;
  auto at = [&](int i) {
    return static_cast<int>(std::lround(centre + ((i + 0.5) * cell - 0.5 - centre) * scale));
  };
  for (int j = 0; j < grid_size; ++j)
    for (int i = 0; i < grid_size; ++i) points.emplace_back(at(i), at(j));
  return points;
}

namespace {

// The median depth of the mask's pixels (0 for an empty mask).
float MedianMaskDepth(const cv::Mat& depth, const cv::Mat& mask, int area) {
  std::vector<float> depths;
  depths.reserve(area);
  for (int y = 0; y < depth.rows; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    const float* d = depth.ptr<float>(y);
    for (int x = 0; x < depth.cols; ++x) {
      if (m[x]) depths.push_back(d[x]);
    }
  }
  if (depths.empty()) return 0.0f;
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  return depths[depths.size() / 2];
}

// Normal features: far from the mask border and depth edges, stable quantised normal (the same
// bin in the 3 x 3 neighbourhood); unstable ones only when too few are stable.
std::vector<NormalFeature> SelectNormalFeatures(const cv::Mat& depth, const cv::Mat& mask,
                                                const cv::Mat& edges, const cv::Mat& nbins,
                                                const cv::Mat& hsv,
                                                const TrainingOptions& options) {
  const int rows = depth.rows, cols = depth.cols;
  cv::Mat free_space = mask.clone();
  free_space.setTo(0, edges);
  cv::Mat edge_distance;
  cv::distanceTransform(free_space, edge_distance, cv::DIST_L2, 3);
  std::vector<Candidate> stable, unstable;
  for (int y = 0; y < rows; ++y) {
    const float* dist = edge_distance.ptr<float>(y);
    const uint8_t* b = nbins.ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      if (b[x] == kInvalidBin || dist[x] < options.normal_min_edge_distance || dist[x] <= 0) {
        continue;
      }
      bool same = true;
      for (int dy = -1; dy <= 1 && same; ++dy) {
        for (int dx = -1; dx <= 1 && same; ++dx) {
          const int yy = y + dy, xx = x + dx;
          if (yy < 0 || xx < 0 || yy >= rows || xx >= cols || nbins.at<uint8_t>(yy, xx) != b[x]) {
            same = false;
          }
        }
      }
      (same ? stable : unstable).push_back({dist[x], y * cols + x});
    }
  }
  std::vector<Candidate> candidates = stable;
  if (static_cast<int>(stable.size()) < options.num_normal_features) {
    // Not enough stable points (small or strongly curved views): the others rank after them.
    for (Candidate c : unstable) {
      c.score -= 1e6f;
      candidates.push_back(c);
    }
  }
  std::vector<NormalFeature> features;
  for (int index : SelectSpread(candidates, cols, rows, options.num_normal_features,
                                options.min_feature_spacing, options.spacing_shrink)) {
    NormalFeature f;
    f.x = static_cast<int16_t>(index % cols);
    f.y = static_cast<int16_t>(index / cols);
    f.bin = nbins.at<uint8_t>(f.y, f.x);
    f.depth = depth.at<float>(f.y, f.x);
    f.hsv = hsv.at<cv::Vec3b>(f.y, f.x);
    features.push_back(f);
  }
  return features;
}

// Gradient features: strong colour gradients in a band along either side of the contour; weak
// ones only when too few are strong.
std::vector<FeaturePoint> SelectGradientFeatures(const cv::Mat& color, const cv::Mat& mask,
                                                 const TrainingOptions& options) {
  const int rows = mask.rows, cols = mask.cols;
  const ColorGradients gradients = ComputeColorGradients(color, options.gradients);
  // Distance to the contour from either side: inside pixels to the nearest background
  // pixel, outside pixels to the nearest object pixel.
  cv::Mat inside_distance, outside_distance;
  cv::distanceTransform(mask, inside_distance, cv::DIST_L2, 3);
  cv::distanceTransform(255 - mask, outside_distance, cv::DIST_L2, 3);
  cv::Mat border_distance = inside_distance + outside_distance;
  std::vector<Candidate> candidates;
  std::vector<Candidate> weak;
  for (int y = 0; y < rows; ++y) {
    const float* dist = border_distance.ptr<float>(y);
    const float* mag = gradients.magnitude.ptr<float>(y);
    const uint8_t* ori = gradients.orientation.ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      if (dist[x] <= 0 || dist[x] > options.contour_band || ori[x] == kInvalidBin) continue;
      (mag[x] >= options.strong_gradient ? candidates : weak).push_back({mag[x], y * cols + x});
    }
  }
  if (static_cast<int>(candidates.size()) < options.num_gradient_features) {
    for (Candidate c : weak) {
      c.score -= 1e6f;
      candidates.push_back(c);
    }
  }
  std::vector<FeaturePoint> features;
  for (int index : SelectSpread(candidates, cols, rows, options.num_gradient_features,
                                options.min_feature_spacing, options.spacing_shrink)) {
    FeaturePoint f;
    f.x = static_cast<int16_t>(index % cols);
    f.y = static_cast<int16_t>(index / cols);
    f.bin = gradients.orientation.at<uint8_t>(f.y, f.x);
    features.push_back(f);
  }
  return features;
}

// The hashing grid: depth, normal bin and turn at each grid point inside the mask.
std::vector<GridSample> SampleTemplateGrid(const cv::Mat& depth, const cv::Mat& mask,
                                           const cv::Mat& normals, const cv::Mat& nbins,
                                           const std::vector<cv::Point>& points) {
  const cv::Rect inside(0, 0, depth.cols, depth.rows);
  std::vector<GridSample> grid;
  for (const cv::Point& p : points) {
    GridSample s;
    const uint8_t bin = inside.contains(p) ? nbins.at<uint8_t>(p) : kInvalidBin;
    if (bin != kInvalidBin && mask.at<uint8_t>(p)) {
      s.depth = depth.at<float>(p);
      s.normal_bin = bin;
      const cv::Vec3f& n = normals.at<cv::Vec3f>(p);
      s.normal_turn = NormalTurn(n[0], n[1], n[2]);
      s.valid = true;
    }
    grid.push_back(s);
  }
  return grid;
}

}  // namespace

void ExtractTemplateFeatures(const TemplateImage& image, const Camera& crop_camera,
                             const TrainingOptions& options, double theta_e, Template* out) {
  const cv::Mat& depth = image.depth;
  CASCADE_CHECK(image.mask.size() == depth.size() && image.color.size() == depth.size(),
                "template images differ in size");
  cv::Mat mask = image.mask.clone();
  mask.setTo(0, depth <= 0);
  out->mask = mask;
  out->size = mask.size();
  out->area = cv::countNonZero(mask);
  out->mask_box = out->area > 0 ? cv::boundingRect(mask) : cv::Rect();
  const cv::Mat edges = DepthEdges(depth, theta_e);
  out->depth_edge_count = cv::countNonZero(edges);
  out->median_depth = MedianMaskDepth(depth, mask, out->area);
  const cv::Mat normals = EstimateNormals(depth, crop_camera, options.normals);
  const cv::Mat nbins = QuantizeNormals(normals);
  out->normal_features =
      SelectNormalFeatures(depth, mask, edges, nbins, BgrToHsv(image.color), options);
  out->gradient_features = SelectGradientFeatures(image.color, mask, options);
  out->grid =
      SampleTemplateGrid(depth, mask, normals, nbins, GridPoints(depth.cols, options.grid_size));
  out->scaled_grids.clear();
  if (options.entry_grid_scale > 1.0) {
    for (const double k : {1.0 / options.entry_grid_scale, options.entry_grid_scale}) {
      out->scaled_grids.push_back(SampleTemplateGrid(
          depth, mask, normals, nbins, ScaledGridPoints(depth.cols, options.grid_size, k)));
    }
  }
}

bool LooksSymmetric(const ObjectModel& model, const Renderer& renderer, int render_model,
                    const Camera& camera, const std::vector<Rigid3d>& poses) {
  constexpr double kSymmetryMinIoU = 0.945, kSymmetryMaxColor = 25.0;
  std::vector<Rigid3d> symmetries = model.symmetries_discrete;
  for (const ContinuousSymmetry& c : model.symmetries_continuous) {
    for (const double a : {0.5 * M_PI, M_PI, 1.5 * M_PI}) {
      const Eigen::Matrix3d r = Eigen::AngleAxisd(a, c.axis.normalized()).toRotationMatrix();
      symmetries.push_back(Rigid3d(r, c.offset - r * c.offset));
    }
  }
  if (symmetries.empty() || poses.empty()) return true;
  std::vector<Rigid3d> all;
  for (const Rigid3d& p : poses) {
    all.push_back(p);
    for (const Rigid3d& s : symmetries) all.push_back(p * s);
  }
  RenderOptions options;
  options.outputs = kRenderMask | kRenderColor;
  const std::vector<Rendering> r =
      renderer.RenderBatch(render_model, all, camera, RenderRegion::Full(), options);
  const size_t per = symmetries.size() + 1;
  double iou_sum = 0, diff_sum = 0;
  int pairs = 0;
  for (size_t p = 0; p < poses.size(); ++p) {
    const Rendering& a = r[p * per];
    for (size_t k = 1; k < per; ++k) {
      const Rendering& b = r[p * per + k];
      long both = 0, either = 0;
      double diff = 0;
      for (int y = 0; y < a.mask.rows; ++y) {
        for (int x = 0; x < a.mask.cols; ++x) {
          const bool in_a = a.mask.at<uint8_t>(y, x) != 0, in_b = b.mask.at<uint8_t>(y, x) != 0;
          either += in_a || in_b;
          if (!(in_a && in_b)) continue;
          ++both;
          const cv::Vec3b ca = a.color.at<cv::Vec3b>(y, x), cb = b.color.at<cv::Vec3b>(y, x);
          for (int c = 0; c < 3; ++c) diff += std::abs(static_cast<int>(ca[c]) - cb[c]) / 3.0;
        }
      }
      if (either == 0 || both == 0) continue;
      iou_sum += static_cast<double>(both) / either;
      diff_sum += diff / both;
      ++pairs;
    }
  }
  return pairs == 0 ||
         (iou_sum / pairs >= kSymmetryMinIoU && diff_sum / pairs <= kSymmetryMaxColor);
}

std::vector<Viewpoint> TrainingViews(const ObjectModel& model, const Renderer& renderer,
                                     int render_model, const Camera& camera,
                                     const TrainingOptions& options, bool* views_cut) {
  std::vector<Viewpoint> views = SampleObjectViewpoints(options.viewpoints, model);
  bool cut = model.IsSymmetric() && options.viewpoints.use_symmetries;
  if (cut) {
    // A declared symmetry that the object's looks break would lose the views it cut.
    const std::vector<Viewpoint> all = SampleViewpoints(options.viewpoints);
    const double z_t = TrainingDistance(model, camera, options.template_size, views);
    const Camera crop = TemplateCamera(camera, options.template_size, nullptr);
    std::vector<Rigid3d> probes;
    for (size_t i = 0; i < all.size(); i += std::max<size_t>(1, all.size() / 8)) {
      probes.push_back(TemplatePose(model, all[i], z_t));
    }
    if (!LooksSymmetric(model, renderer, render_model, crop, probes)) {
      views = all;
      cut = false;
    }
  }
  if (views_cut) *views_cut = cut;
  return views;
}

std::vector<Template> TrainObjectTemplates(const ObjectModel& model, const Renderer& renderer,
                                           int render_model, const Camera& camera,
                                           const TrainingOptions& options, double theta_e,
                                           const std::function<void(size_t)>& progress,
                                           TrainingTimes* times) {
  options.Check();
  CASCADE_INPUT_CHECK(theta_e > 0, "training: the depth-edge threshold must be > 0 mm");
  bool views_cut = false;
  const std::vector<Viewpoint> views =
      TrainingViews(model, renderer, render_model, camera, options, &views_cut);
  const double z_t = TrainingDistance(model, camera, options.template_size, views);
  cv::Point offset;
  const Camera crop = TemplateCamera(camera, options.template_size, &offset);
  if (times) times->views_cut = views_cut;
  RenderOptions render_options;
  render_options.outputs = kRenderDepth | kRenderMask | kRenderColor;

  std::vector<Template> templates(views.size());
  for (size_t begin = 0; begin < views.size(); begin += options.batch_size) {
    const size_t end = std::min(views.size(), begin + static_cast<size_t>(options.batch_size));
    std::vector<Rigid3d> poses;
    for (size_t i = begin; i < end; ++i) poses.push_back(TemplatePose(model, views[i], z_t));
    Timer render_timer;
    const std::vector<Rendering> renderings =
        renderer.RenderBatch(render_model, poses, crop, RenderRegion::Full(), render_options);
    if (times) times->render_ms += render_timer.ElapsedMs();
    Timer feature_timer;
#pragma omp parallel for schedule(dynamic, 4)
    for (size_t i = begin; i < end; ++i) {
      const Rendering& r = renderings[i - begin];
      Template& t = templates[i];
      t.obj_id = model.id;
      t.view_index = static_cast<int>(i);
      t.view = views[i];
      t.cam_from_model = poses[i - begin];
      t.z_t = z_t;
      t.center = cv::Point2f(static_cast<float>(crop.cx()), static_cast<float>(crop.cy()));
      t.offset = offset;
      ExtractTemplateFeatures({r.depth, r.mask, r.color}, crop, options, theta_e, &t);
    }
    if (times) times->features_ms += feature_timer.ElapsedMs();
    if (progress) progress(end - begin);
  }
  return templates;
}

namespace {
bool SameMat(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  if (a.empty()) return true;
  for (int y = 0; y < a.rows; ++y) {
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0) return false;
  }
  return true;
}
}  // namespace

bool Template::operator==(const Template& o) const {
  auto same_features = [](const FeaturePoint& a, const FeaturePoint& b) {
    return a.x == b.x && a.y == b.y && a.bin == b.bin;
  };
  if (obj_id != o.obj_id || view_index != o.view_index || z_t != o.z_t || center != o.center ||
      offset != o.offset || size != o.size || area != o.area || mask_box != o.mask_box ||
      depth_edge_count != o.depth_edge_count || median_depth != o.median_depth) {
    return false;
  }
  if (view.azimuth != o.view.azimuth || view.elevation != o.view.elevation ||
      view.inplane != o.view.inplane || view.rotation != o.view.rotation) {
    return false;
  }
  if (cam_from_model.rotation != o.cam_from_model.rotation ||
      cam_from_model.translation != o.cam_from_model.translation) {
    return false;
  }
  if (!SameMat(mask, o.mask)) return false;
  if (normal_features.size() != o.normal_features.size() ||
      gradient_features.size() != o.gradient_features.size() || grid.size() != o.grid.size()) {
    return false;
  }
  for (size_t i = 0; i < normal_features.size(); ++i) {
    const NormalFeature &a = normal_features[i], &b = o.normal_features[i];
    if (!same_features(a, b) || a.depth != b.depth || a.hsv != b.hsv) return false;
  }
  for (size_t i = 0; i < gradient_features.size(); ++i) {
    if (!same_features(gradient_features[i], o.gradient_features[i])) return false;
  }
  for (size_t i = 0; i < grid.size(); ++i) {
    const GridSample &a = grid[i], &b = o.grid[i];
    if (a.depth != b.depth || a.normal_bin != b.normal_bin || a.valid != b.valid ||
        a.normal_turn != b.normal_turn) {
      return false;
    }
  }
  return true;
}

}  // namespace cascade

// Pose errors: ADD, ADI (closest points through a uniform grid), MSSD, MSPD, rotation and
// translation errors, VSD on Embree depth renders.
#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "eval/eval.h"
#include "render/render.h"

namespace cascade {

namespace {

void CheckSteps(const std::vector<double>& values, const char* field, bool positive) {
  CASCADE_INPUT_CHECK(!values.empty(), "eval." << field << ": give at least one value");
  for (double v : values)
    CASCADE_INPUT_CHECK(
        std::isfinite(v) && (positive ? v > 0 : v >= 0),
        "eval." << field << ": values must be " << (positive ? "> 0" : ">= 0") << ", got " << v);
}

}  // namespace

void EvalOptions::Check() const {
  CheckSteps(km, "km", true);
  CASCADE_INPUT_CHECK(km_highlight > 0, "eval.km_highlight must be > 0, got " << km_highlight);
  CASCADE_INPUT_CHECK(max_model_points >= 10,
                      "eval.max_model_points must be >= 10, got " << max_model_points);
  CheckSteps(vsd_taus, "vsd_taus", true);
  CASCADE_INPUT_CHECK(vsd_delta > 0, "eval.vsd_delta must be > 0 mm, got " << vsd_delta);
  CheckSteps(vsd_thresholds, "vsd_thresholds", true);
  CheckSteps(mssd_thresholds, "mssd_thresholds", true);
  CheckSteps(mspd_thresholds, "mspd_thresholds", true);
  CASCADE_INPUT_CHECK(false_positive_km > 0,
                      "eval.false_positive_km must be > 0, got " << false_positive_km);
}

// ---------------------------------------------------------------------------------------
// Closest-point grid

// Points bucketed into cubic cells over their bounding box. A query visits the cells in growing
// Chebyshev shells around its (clamped) cell and stops when the best distance found is no larger
// than the distance to the part of the grid not yet visited.
struct EvalModel::Grid {
  Eigen::Vector3d origin;
  double cell = 1.0;
  Eigen::Vector3i dims;
  std::vector<int> start;  // per cell, into order (size cells + 1)
  std::vector<int> order;  // point indices, grouped by cell

  int Index(int x, int y, int z) const { return (z * dims.y() + y) * dims.x() + x; }
  Eigen::Vector3i CellOf(const Eigen::Vector3d& p) const {
    Eigen::Vector3i c;
    for (int a = 0; a < 3; ++a) {
      const int i = static_cast<int>(std::floor((p[a] - origin[a]) / cell));
      c[a] = std::clamp(i, 0, dims[a] - 1);
    }
    return c;
  }

  void Build(const std::vector<Eigen::Vector3d>& points) {
    Eigen::Vector3d lo = points[0], hi = points[0];
    for (const auto& p : points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const Eigen::Vector3d size = (hi - lo).cwiseMax(1e-6);
    // About two points per cell for a surface-like set: cells ~ n / 2 in total.
    const double volume = size.x() * size.y() * size.z();
    const double target_cells = std::max(1.0, points.size() / 2.0);
    cell = std::cbrt(volume / target_cells);
    cell = std::max(cell, size.maxCoeff() / 256.0);
    origin = lo;
    for (int a = 0; a < 3; ++a) dims[a] = std::max(1, static_cast<int>(std::ceil(size[a] / cell)));
    const int cells = dims.prod();
    std::vector<int> cell_of(points.size());
    start.assign(cells + 1, 0);
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3i c = CellOf(points[i]);
      cell_of[i] = Index(c.x(), c.y(), c.z());
      ++start[cell_of[i] + 1];
    }
    for (int i = 0; i < cells; ++i) start[i + 1] += start[i];
    order.resize(points.size());
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (size_t i = 0; i < points.size(); ++i) order[fill[cell_of[i]]++] = static_cast<int>(i);
  }

  double Closest(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& q) const {
    const Eigen::Vector3i c = CellOf(q);
    double best2 = std::numeric_limits<double>::infinity();
    const int max_r = dims.maxCoeff();
    for (int r = 0; r <= max_r; ++r) {
      const Eigen::Vector3i lo = (c.array() - r).max(0).matrix();
      const Eigen::Vector3i hi = (c.array() + r).min(dims.array() - 1).matrix();
      for (int z = lo.z(); z <= hi.z(); ++z) {
        for (int y = lo.y(); y <= hi.y(); ++y) {
          const bool inner_zy = std::abs(z - c.z()) < r && std::abs(y - c.y()) < r;
          for (int x = lo.x(); x <= hi.x(); ++x) {
            // Only the shell at Chebyshev distance r (inner cells were visited before).
            if (inner_zy && std::abs(x - c.x()) < r) {
              x = std::min(hi.x(), c.x() + r - 1);
              continue;
            }
            const int cell_index = Index(x, y, z);
            for (int k = start[cell_index]; k < start[cell_index + 1]; ++k)
              best2 = std::min(best2, (points[order[k]] - q).squaredNorm());
          }
        }
      }
      // Distance from q to the unvisited cells: beyond each face of the visited block that is not
      // the grid's own border.
      double bound = std::numeric_limits<double>::infinity();
      for (int a = 0; a < 3; ++a) {
        if (lo[a] > 0) bound = std::min(bound, q[a] - (origin[a] + lo[a] * cell));
        if (hi[a] < dims[a] - 1) bound = std::min(bound, origin[a] + (hi[a] + 1) * cell - q[a]);
      }
      if (!std::isfinite(bound)) break;  // the whole grid was visited
      if (bound > 0 && best2 <= bound * bound) break;
    }
    return std::sqrt(best2);
  }
};

EvalModel::EvalModel(const ObjectModel& model, int max_points)
    : id_(model.id),
      diameter_(model.diameter),
      symmetric_(model.IsSymmetric()),
      symmetries_(model.symmetries),
      grid_(std::make_unique<Grid>()) {
  const auto& v = model.mesh.vertices;
  CASCADE_INPUT_CHECK(!v.empty(), "object " << model.id << ": empty mesh");
  const size_t stride = (v.size() + max_points - 1) / std::max(1, max_points);
  for (size_t i = 0; i < v.size(); i += std::max<size_t>(1, stride))
    points_.push_back(v[i].cast<double>());
  if (symmetries_.empty()) symmetries_ = {Rigid3d::Identity()};
  if (diameter_ <= 0) diameter_ = ComputeDiameter(v);
  grid_->Build(points_);
}

EvalModel::~EvalModel() = default;
EvalModel::EvalModel(EvalModel&&) noexcept = default;
EvalModel& EvalModel::operator=(EvalModel&&) noexcept = default;

double EvalModel::ClosestPointDistance(const Eigen::Vector3d& query) const {
  return grid_->Closest(points_, query);
}

// ---------------------------------------------------------------------------------------
// Point-based errors

double AddError(const EvalModel& model, const Rigid3d& estimate, const Rigid3d& truth) {
  // |R_e x + t_e - R_t x - t_t| = |(R_e - R_t) x + (t_e - t_t)|.
  const Eigen::Matrix3d dr = estimate.rotation - truth.rotation;
  const Eigen::Vector3d dt = estimate.translation - truth.translation;
  double sum = 0;
  for (const auto& x : model.points()) sum += (dr * x + dt).norm();
  return sum / model.points().size();
}

double AdiError(const EvalModel& model, const Rigid3d& estimate, const Rigid3d& truth) {
  // min_j |T_t x_i - T_e x_j| = min_j |T_e^-1 T_t x_i - x_j|: query the model's own grid.
  const Rigid3d est_from_truth = estimate.Inverse() * truth;
  double sum = 0;
  for (const auto& x : model.points()) sum += model.ClosestPointDistance(est_from_truth * x);
  return sum / model.points().size();
}

double PoseError(const EvalModel& model, const Rigid3d& estimate, const Rigid3d& truth) {
  return model.symmetric() ? AdiError(model, estimate, truth) : AddError(model, estimate, truth);
}

double MssdError(const EvalModel& model, const Rigid3d& estimate, const Rigid3d& truth) {
  double best = std::numeric_limits<double>::infinity();
  for (const Rigid3d& s : model.symmetries()) {
    const Rigid3d t = truth * s;
    const Eigen::Matrix3d dr = estimate.rotation - t.rotation;
    const Eigen::Vector3d dt = estimate.translation - t.translation;
    const double best2 = best * best;
    double worst2 = 0;
    for (const auto& x : model.points()) {
      worst2 = std::max(worst2, (dr * x + dt).squaredNorm());
      if (worst2 >= best2) break;  // cannot beat the best symmetry any more
    }
    best = std::min(best, std::sqrt(worst2));
  }
  return best;
}

double MspdError(const EvalModel& model, const Rigid3d& estimate, const Rigid3d& truth,
                 const Camera& camera) {
  std::vector<Eigen::Vector2d> projected;
  projected.reserve(model.points().size());
  for (const auto& x : model.points()) projected.push_back(camera.Project(estimate * x));
  double best = std::numeric_limits<double>::infinity();
  for (const Rigid3d& s : model.symmetries()) {
    const Rigid3d t = truth * s;
    const double best2 = best * best;
    double worst2 = 0;
    for (size_t i = 0; i < projected.size(); ++i) {
      worst2 =
          std::max(worst2, (projected[i] - camera.Project(t * model.points()[i])).squaredNorm());
      if (worst2 >= best2) break;
    }
    best = std::min(best, std::sqrt(worst2));
  }
  return best;
}

RtError RotationTranslationError(const EvalModel& model, const Rigid3d& estimate,
                                 const Rigid3d& truth) {
  RtError best{std::numeric_limits<double>::infinity(), 0};
  for (const Rigid3d& s : model.symmetries()) {
    const Rigid3d t = truth * s;
    const double angle = RotationAngleBetween(estimate.rotation, t.rotation);
    if (angle < best.rotation) best = {angle, (estimate.translation - t.translation).norm()};
  }
  return best;
}

// --------------------------------------------------------------------------------------- VSD

namespace {

// Distance from the camera centre of the pixels of `depth` (CV_32F z in mm) inside `roi`.
cv::Mat DistanceImage(const cv::Mat& depth, const cv::Rect& roi, const Camera& camera) {
  cv::Mat dist(depth.size(), CV_32F);
  for (int y = 0; y < depth.rows; ++y) {
    const double dy = (roi.y + y - camera.cy()) / camera.fy();
    const float* d = depth.ptr<float>(y);
    float* out = dist.ptr<float>(y);
    for (int x = 0; x < depth.cols; ++x) {
      const double dx = (roi.x + x - camera.cx()) / camera.fx();
      out[x] = static_cast<float>(d[x] * std::sqrt(dx * dx + dy * dy + 1.0));
    }
  }
  return dist;
}

// The image region covered by the model points at any of `poses`, grown by a few pixels (the points
// are a subsample of the vertices); the whole image when a point is behind the camera; empty when
// nothing projects into the image.
cv::Rect ProjectedRegion(const EvalModel& model, const std::vector<Rigid3d>& poses,
                         const Camera& camera) {
  const cv::Rect image(0, 0, camera.width, camera.height);
  double u0 = 1e30, v0 = 1e30, u1 = -1e30, v1 = -1e30;
  for (const Rigid3d& pose : poses) {
    for (const auto& x : model.points()) {
      const Eigen::Vector3d p = pose * x;
      if (p.z() <= 1e-3) return image;
      const Eigen::Vector2d uv = camera.Project(p);
      u0 = std::min(u0, uv.x());
      v0 = std::min(v0, uv.y());
      u1 = std::max(u1, uv.x());
      v1 = std::max(v1, uv.y());
    }
  }
  const int margin = 4;
  const int x0 = static_cast<int>(std::floor(std::max(u0, -1.0))) - margin;
  const int y0 = static_cast<int>(std::floor(std::max(v0, -1.0))) - margin;
  const int x1 = static_cast<int>(std::ceil(std::min(u1, camera.width + 1.0))) + margin;
  const int y1 = static_cast<int>(std::ceil(std::min(v1, camera.height + 1.0))) + margin;
  return cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1) & image;
}

}  // namespace

std::vector<double> VsdErrors(const Renderer& renderer, int render_index, const EvalModel& model,
                              const Rigid3d& estimate, const Rigid3d& truth,
                              const cv::Mat& scene_depth, const Camera& camera,
                              const EvalOptions& options) {
  CASCADE_CHECK(scene_depth.type() == CV_32F && scene_depth.cols == camera.width &&
                    scene_depth.rows == camera.height,
                "VSD needs a CV_32F scene depth of the camera's size");
  const cv::Rect roi = ProjectedRegion(model, {estimate, truth}, camera);
  std::vector<double> errors(options.vsd_taus.size(), 1.0);
  if (roi.empty()) return errors;
  RenderOptions ro;
  ro.outputs = kRenderDepth;
  const RenderRegion region{roi, 1};
  const Rendering e = renderer.Render(render_index, estimate, camera, region, ro);
  const Rendering t = renderer.Render(render_index, truth, camera, region, ro);
  const cv::Rect r = e.roi;
  const cv::Mat dist_test = DistanceImage(scene_depth(r), r, camera);
  const cv::Mat dist_est = DistanceImage(e.depth, r, camera);
  const cv::Mat dist_gt = DistanceImage(t.depth, r, camera);
  long long union_count = 0, inter_count = 0;
  std::vector<float> dists;
  const float delta = static_cast<float>(options.vsd_delta);
  for (int y = 0; y < r.height; ++y) {
    const float* ds = dist_test.ptr<float>(y);
    const float* de = dist_est.ptr<float>(y);
    const float* dg = dist_gt.ptr<float>(y);
    for (int x = 0; x < r.width; ++x) {
      const bool gt_visible = dg[x] > 0 && (ds[x] == 0 || dg[x] - ds[x] <= delta);
      const bool est_visible =
          (de[x] > 0 && (ds[x] == 0 || de[x] - ds[x] <= delta)) || (gt_visible && de[x] > 0);
      if (gt_visible || est_visible) ++union_count;
      if (gt_visible && est_visible) {
        ++inter_count;
        dists.push_back(std::abs(dg[x] - de[x]));
      }
    }
  }
  if (union_count == 0) return errors;
  const long long complement = union_count - inter_count;
  for (size_t k = 0; k < options.vsd_taus.size(); ++k) {
    long long costs = 0;
    for (float d : dists) costs += d >= options.vsd_taus[k];
    errors[k] = static_cast<double>(costs + complement) / union_count;
  }
  return errors;
}

// --------------------------------------------------------------------------------------- Model set

EvalModelSet::EvalModelSet(const std::vector<ObjectModel>& models, const EvalOptions& options)
    : renderer_(std::make_unique<Renderer>()) {
  for (const ObjectModel& m : models) {
    if (Find(m.id)) continue;
    models_.emplace_back(m, options.max_model_points);
    render_index_.push_back(renderer_->AddModel(m));
  }
}

EvalModelSet::~EvalModelSet() = default;

const EvalModel* EvalModelSet::Find(int obj_id) const {
  for (const EvalModel& m : models_)
    if (m.id() == obj_id) return &m;
  return nullptr;
}

int EvalModelSet::RenderIndex(int obj_id) const {
  for (size_t i = 0; i < models_.size(); ++i)
    if (models_[i].id() == obj_id) return render_index_[i];
  return -1;
}

}  // namespace cascade

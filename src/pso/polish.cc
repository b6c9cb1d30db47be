// Ceres point-to-plane polish after PSO: rendered visible model points associated with the
// scene points at the same pixels (projective association), residual along the scene normal,
// Cauchy loss, a few re-association rounds.
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cmath>
#include <vector>

#include "core/errors.h"
#include "pso/pso.h"

namespace cascade {
namespace {

// Residual n_s . (exp(w) (q - c) + c + tau - p_s) for a camera-frame model point q at the
// current pose; parameters x = (w [3], tau [3]) relative to the current pose, rotation about c.
struct PointToPlane {
  PointToPlane(const Eigen::Vector3d& q, const Eigen::Vector3d& p, const Eigen::Vector3d& n,
               const Eigen::Vector3d& c)
      : q_(q - c), p_(p - c), n_(n) {}

  template <typename T>
  bool operator()(const T* x, T* residual) const {
    const T q[3] = {T(q_.x()), T(q_.y()), T(q_.z())};
    T r[3];
    ceres::AngleAxisRotatePoint(x, q, r);
    residual[0] = T(n_.x()) * (r[0] + x[3] - T(p_.x())) + T(n_.y()) * (r[1] + x[4] - T(p_.y())) +
                  T(n_.z()) * (r[2] + x[5] - T(p_.z()));
    return true;
  }

  Eigen::Vector3d q_, p_, n_;
};

}  // namespace

Rigid3d PolishPose(const RefineScene& scene, const Renderer& renderer, int model_index,
                   const ObjectModel& model, const Rigid3d& cam_from_model, const cv::Rect& box,
                   const PolishOptions& options, int* correspondences) {
  options.Check();
  if (correspondences) *correspondences = 0;
  if (box.empty()) return cam_from_model;
  const Camera& camera = scene.camera;
  Rigid3d pose = cam_from_model;
  RenderOptions render_options;
  render_options.outputs = kRenderDepth;
  RenderRegion region;
  region.roi = box;
  region.stride = options.stride;
  Rendering rendering;
  int used = 0;
  for (int round = 0; round < options.rounds; ++round) {
    renderer.RenderInto(model_index, pose, camera, region, render_options, rendering);
    const Eigen::Vector3d c = pose * model.centroid;
    ceres::Problem problem;
    double x[6] = {0, 0, 0, 0, 0, 0};
    used = 0;
    for (int j = 0; j < rendering.depth.rows; ++j) {
      const int v = rendering.roi.y + j * rendering.stride;
      const float* s = rendering.depth.ptr<float>(j);
      const float* d = scene.depth.ptr<float>(v);
      const cv::Vec3f* n = scene.normals.ptr<cv::Vec3f>(v);
      for (int i = 0; i < rendering.depth.cols; ++i) {
        const int u = rendering.roi.x + i * rendering.stride;
        if (s[i] <= 0 || d[u] <= 0 || n[u][2] == 0) continue;
        if (std::abs(d[u] - s[i]) > options.max_distance) continue;
        const Eigen::Vector3d q = camera.Backproject(u, v, s[i]);
        const Eigen::Vector3d p = camera.Backproject(u, v, d[u]);
        const Eigen::Vector3d normal(n[u][0], n[u][1], n[u][2]);
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<PointToPlane, 1, 6>(new PointToPlane(q, p, normal, c)),
            new ceres::CauchyLoss(options.loss_scale), x);
        ++used;
      }
    }
    if (used < options.min_correspondences) {
      used = 0;
      break;
    }
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::DENSE_QR;
    solver.max_num_iterations = options.solver_iterations;
    solver.num_threads = 1;
    solver.logging_type = ceres::SILENT;
    solver.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    const Eigen::Vector3d w(x[0], x[1], x[2]);
    const double angle = w.norm();
    const Eigen::Matrix3d r = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                                        : Eigen::Matrix3d::Identity();
    // x_new = r (x_cam - c) + c + tau.
    pose = Rigid3d(r * pose.rotation,
                   r * (pose.translation - c) + c + Eigen::Vector3d(x[3], x[4], x[5]));
  }
  if (used == 0) return cam_from_model;
  const double moved = (pose.translation - cam_from_model.translation).norm();
  const double turned = RotationAngleBetween(pose.rotation, cam_from_model.rotation);
  if ((options.max_translation > 0 && !(moved <= options.max_translation)) ||
      (options.max_rotation > 0 && !(turned <= options.max_rotation))) {
    return cam_from_model;
  }
  if (correspondences) *correspondences = used;
  return pose;
}

}  // namespace cascade

#include "synth/pose_trials.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "core/camera.h"
#include "synth/synth.h"

namespace cascade {
namespace pose_trials {
namespace {

// Axis-aligned box centred at `center` with flat faces (own vertices per face).
void AppendBox(Mesh* mesh, const Eigen::Vector3f& center, const Eigen::Vector3f& size) {
  const Eigen::Vector3f h = 0.5f * size;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign = -1; sign <= 1; sign += 2) {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      const int base = static_cast<int>(mesh->vertices.size());
      for (int k = 0; k < 4; ++k) {
        Eigen::Vector3f p = Eigen::Vector3f::Zero();
        p[axis] = sign * h[axis];
        p[a] = ((k == 1 || k == 2) ? 1 : -1) * h[a];
        p[b] = (k >= 2 ? 1 : -1) * h[b];
        mesh->vertices.push_back(center + p);
      }
      // Counter-clockwise seen from outside.
      if (sign > 0) {
        mesh->triangles.push_back({base, base + 1, base + 2});
        mesh->triangles.push_back({base, base + 2, base + 3});
      } else {
        mesh->triangles.push_back({base, base + 2, base + 1});
        mesh->triangles.push_back({base, base + 3, base + 2});
      }
    }
  }
}

// A uniformly random rotation (normalised Gaussian quaternion).
Eigen::Matrix3d RandomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
}

// The kSimple depth noise (see the header).
cv::Mat AddKinectNoise(const cv::Mat& depth, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> gauss(0, 1);
  std::uniform_real_distribution<float> uni(0, 1);
  cv::Mat out = depth.clone();
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const float z = depth.at<float>(v, u);
      const float noise = gauss(rng);
      const float drop = uni(rng);
      if (z <= 0) continue;
      bool edge = false;
      for (int dv = -1; dv <= 1; ++dv)
        for (int du = -1; du <= 1; ++du) {
          const int uu = std::clamp(u + du, 0, depth.cols - 1);
          const int vv = std::clamp(v + dv, 0, depth.rows - 1);
          const float zz = depth.at<float>(vv, uu);
          if (zz <= 0 || std::abs(zz - z) > 15.0f) edge = true;
        }
      if ((edge && drop < 0.3f) || drop > 0.997f) {
        out.at<float>(v, u) = 0;
        continue;
      }
      const float zm = z / 1000.0f - 0.4f;
      const float sigma = 1.2f + 1.9f * zm * zm;
      out.at<float>(v, u) = std::round(z + sigma * noise);
    }
  }
  return out;
}

}  // namespace

ObjectModel MakeBracket() {
  ObjectModel model;
  model.id = 1;
  model.name = "bracket";
  AppendBox(&model.mesh, {0, 0, 0}, {90, 60, 12});
  AppendBox(&model.mesh, {-39, 0, 30}, {12, 60, 48});
  AppendBox(&model.mesh, {20, 22, 16}, {30, 16, 20});
  // Subdivide nothing: Embree traces triangles exactly; normals per face vertex.
  model.ComputeGeometry();
  return model;
}

Mesh MakePlane(double size) {
  Mesh mesh;
  AppendBox(&mesh, {0, 0, -1}, {static_cast<float>(size), static_cast<float>(size), 2});
  mesh.ComputeVertexNormals();
  return mesh;
}

Rigid3d Perturb(const Rigid3d& cam_from_model, const Eigen::Vector3d& centroid_model,
                double max_translation, double max_angle, std::mt19937_64& rng, bool exact_angle) {
  std::uniform_real_distribution<double> uni(-1, 1);
  std::normal_distribution<double> n(0, 1);
  const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  const double angle = exact_angle ? max_angle : max_angle * std::abs(uni(rng));
  const Eigen::Matrix3d r = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  const Eigen::Vector3d c = cam_from_model * centroid_model;
  const Eigen::Vector3d dt(uni(rng) * max_translation, uni(rng) * max_translation,
                           uni(rng) * max_translation);
  return Rigid3d(r * cam_from_model.rotation, r * (cam_from_model.translation - c) + c + dt);
}

Detection MakeDetection(const Renderer& renderer, int model_index, int plane_index,
                        const ObjectModel& model, uint64_t seed, double max_translation,
                        double max_angle, Noise noise, bool exact_angle) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0, 1);
  Detection det;
  det.frame.camera = Camera::KinectV1();
  det.frame.name = "synthetic";
  const Camera& camera = det.frame.camera;
  const double z = 600 + 400 * uni(rng);
  const double u = 200 + 240 * uni(rng), v = 150 + 180 * uni(rng);
  const Eigen::Vector3d centre = camera.Backproject(u, v, z);
  const Eigen::Matrix3d r = RandomRotation(rng);
  det.gt = Rigid3d(r, centre - r * model.centroid);
  // Plane normal towards the camera, tilted 20-60 degrees from the optical axis.
  const double tilt = (20 + 40 * uni(rng)) * kPi / 180, az = 2 * kPi * uni(rng);
  const Eigen::Vector3d normal(std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az),
                               -std::cos(tilt));
  double lowest = 1e18;
  for (const auto& p : model.mesh.vertices)
    lowest = std::min(lowest, normal.dot(det.gt * p.cast<double>()));
  const Eigen::Matrix3d plane_r =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), normal).toRotationMatrix();
  const Eigen::Vector3d plane_t = centre + (lowest - normal.dot(centre)) * normal;
  std::vector<RenderInstance> instances(2);
  instances[0].model = model_index;
  instances[0].cam_from_model = det.gt;
  instances[1].model = plane_index;
  instances[1].cam_from_model = Rigid3d(plane_r, plane_t);
  RenderOptions options;
  options.outputs = kRenderDepth | kRenderNormals;
  const Rendering rendering = renderer.RenderScene(instances, camera, {}, options);
  switch (noise) {
    case Noise::kNone:
      det.frame.depth = rendering.depth.clone();
      break;
    case Noise::kSimple:
      det.frame.depth = AddKinectNoise(rendering.depth, seed * 7919 + 1);
      break;
    case Noise::kSensor:
      det.frame.depth = SimulateSensorDepth(rendering.depth, rendering.normals, camera,
                                            NoiseOptions(), seed * 7919 + 1);
      break;
  }
  det.frame.rgb = cv::Mat(camera.height, camera.width, CV_8UC3, cv::Scalar(128, 128, 128));
  det.initial = Perturb(det.gt, model.centroid, max_translation, max_angle, rng, exact_angle);
  return det;
}

double Add(const Mesh& mesh, const Rigid3d& a, const Rigid3d& b) {
  double sum = 0;
  for (const auto& p : mesh.vertices) sum += (a * p.cast<double>() - b * p.cast<double>()).norm();
  return mesh.vertices.empty() ? 0.0 : sum / mesh.vertices.size();
}

double Adi(const Mesh& mesh, const Rigid3d& a, const Rigid3d& b, size_t max_points) {
  const size_t n = mesh.vertices.size();
  const size_t step = std::max<size_t>(1, n / max_points);
  std::vector<Eigen::Vector3d> pb;
  for (size_t i = 0; i < n; i += step) pb.push_back(b * mesh.vertices[i].cast<double>());
  double sum = 0;
  size_t count = 0;
  for (size_t i = 0; i < n; i += step) {
    const Eigen::Vector3d pa = a * mesh.vertices[i].cast<double>();
    double best = 1e300;
    for (const auto& q : pb) best = std::min(best, (pa - q).squaredNorm());
    sum += std::sqrt(best);
    ++count;
  }
  return count ? sum / count : 0.0;
}

}  // namespace pose_trials
}  // namespace cascade

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "core/errors.h"
#include "core/mesh.h"
#include "templates/templates.h"

namespace cascade {
namespace {

constexpr double kEps = 1e-9;

int StepCount(double min, double max, double step) {
  return static_cast<int>(std::floor((max - min) / step + kEps)) + 1;
}

int AzimuthCount(double step) { return static_cast<int>(std::ceil(2 * M_PI / step - 1e-6)); }

// Unit vertices of an icosahedron subdivided `levels` times.
std::vector<Eigen::Vector3d> Icosphere(int levels) {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  SubdividedIcosahedron(levels, &vertices, &triangles);
  return vertices;
}

}  // namespace

void ViewpointOptions::Check() const {
  CASCADE_INPUT_CHECK(sampler == ViewSampler::kGrid || sampler == ViewSampler::kIcosphere,
                      "viewpoints.sampler must be grid or icosphere");
  CASCADE_INPUT_CHECK(azimuth_step > 0 && azimuth_step <= 2 * M_PI,
                      "viewpoints.azimuth_step must be in (0, 360] deg");
  CASCADE_INPUT_CHECK(elevation_step > 0, "viewpoints.elevation_step must be > 0");
  CASCADE_INPUT_CHECK(elevation_min >= -M_PI / 2 - kEps && elevation_max <= M_PI / 2 + kEps &&
                          elevation_min <= elevation_max + kEps,
                      "viewpoints.elevation_min/elevation_max must satisfy -90 <= min <= max "
                      "<= 90 deg");
  CASCADE_INPUT_CHECK(inplane_step > 0, "viewpoints.inplane_step must be > 0");
  CASCADE_INPUT_CHECK(inplane_min <= inplane_max + kEps && inplane_min >= -M_PI - kEps &&
                          inplane_max <= M_PI + kEps,
                      "viewpoints.inplane_min/inplane_max must satisfy -180 <= min <= max <= 180 "
                      "deg");
  CASCADE_INPUT_CHECK(icosphere_subdivisions >= 0 && icosphere_subdivisions <= 6,
                      "viewpoints.icosphere_subdivisions must be in [0, 6]");
}

Eigen::Matrix3d LookAtRotation(double azimuth, double elevation, double inplane) {
  const Eigen::Vector3d dir(std::cos(elevation) * std::cos(azimuth),
                            std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  const Eigen::Vector3d z = -dir;  // optical axis, towards the object centre
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  // At the poles the model's z axis is along the optical axis; its y axis is up then.
  if (std::abs(up.dot(z)) > 1.0 - 1e-9) up = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d y = -(up - up.dot(z) * z).normalized();  // image y points down
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d view;
  view.row(0) = x.transpose();
  view.row(1) = y.transpose();
  view.row(2) = z.transpose();
  const Eigen::Matrix3d roll = Eigen::AngleAxisd(inplane, Eigen::Vector3d::UnitZ()).matrix();
  return roll * view;
}

int NumInplaneRotations(const ViewpointOptions& o) {
  return StepCount(o.inplane_min, o.inplane_max, o.inplane_step);
}

int NumViewDirections(const ViewpointOptions& o) {
  if (o.sampler == ViewSampler::kGrid) {
    return AzimuthCount(o.azimuth_step) * StepCount(o.elevation_min, o.elevation_max,
                                                    o.elevation_step);
  }
  int n = 0;
  for (const auto& p : Icosphere(o.icosphere_subdivisions)) {
    const double el = std::asin(std::clamp(p.z(), -1.0, 1.0));
    if (el >= o.elevation_min - 1e-6 && el <= o.elevation_max + 1e-6) ++n;
  }
  return n;
}

std::vector<Viewpoint> SampleViewpoints(const ViewpointOptions& o) {
  o.Check();
  std::vector<std::pair<double, double>> directions;  // (azimuth, elevation)
  if (o.sampler == ViewSampler::kGrid) {
    const int n_el = StepCount(o.elevation_min, o.elevation_max, o.elevation_step);
    const int n_az = AzimuthCount(o.azimuth_step);
    for (int e = 0; e < n_el; ++e) {
      for (int a = 0; a < n_az; ++a) {
        directions.emplace_back(a * o.azimuth_step, o.elevation_min + e * o.elevation_step);
      }
    }
  } else {
    for (const auto& p : Icosphere(o.icosphere_subdivisions)) {
      const double el = std::asin(std::clamp(p.z(), -1.0, 1.0));
      if (el < o.elevation_min - 1e-6 || el > o.elevation_max + 1e-6) continue;
      double az = std::atan2(p.y(), p.x());
      if (az < 0) az += 2 * M_PI;
      directions.emplace_back(az, el);
    }
    std::sort(directions.begin(), directions.end(), [](const auto& a, const auto& b) {
      return a.second != b.second ? a.second < b.second : a.first < b.first;
    });
  }
  const int n_in = NumInplaneRotations(o);
  std::vector<Viewpoint> views;
  views.reserve(directions.size() * n_in);
  for (const auto& [az, el] : directions) {
    for (int i = 0; i < n_in; ++i) {
      Viewpoint v;
      v.azimuth = az;
      v.elevation = el;
      v.inplane = o.inplane_min + i * o.inplane_step;
      v.rotation = LookAtRotation(az, el, v.inplane);
      views.push_back(v);
    }
  }
  return views;
}

ViewSampler ParseViewSampler(const std::string& name, const std::string& where) {
  if (name == "grid") return ViewSampler::kGrid;
  if (name == "icosphere") return ViewSampler::kIcosphere;
  throw InputError(where + ": expected 'grid' or 'icosphere', got '" + name + "'");
}

}  // namespace cascade

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <random>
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

bool FullCircle(double min, double max) { return max - min >= 2 * M_PI - 1e-6; }

// Directions of a spherical Fibonacci lattice whose neighbours lie about `step` apart: in a
// hexagonal packing each direction covers (sqrt 3 / 2) step^2 of the sphere's 4 pi.
std::vector<Eigen::Vector3d> FibonacciSphere(double step) {
  const int n =
      std::max(2, static_cast<int>(std::lround(4 * M_PI / (0.5 * std::sqrt(3.0) * step * step))));
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  std::vector<Eigen::Vector3d> points(n);
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / n;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    points[i] = Eigen::Vector3d(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return points;
}

std::vector<double> InplaneAngles(const ViewpointOptions& o) {
  std::vector<double> angles;
  const int n = FullCircle(o.inplane_min, o.inplane_max)
                    ? AzimuthCount(o.inplane_step)
                    : StepCount(o.inplane_min, o.inplane_max, o.inplane_step);
  for (int i = 0; i < n; ++i) angles.push_back(o.inplane_min + i * o.inplane_step);
  return angles;
}

// (azimuth, elevation) of unit directions within the elevation range, sorted by elevation
// then azimuth.
std::vector<std::pair<double, double>> DirectionsInRange(const std::vector<Eigen::Vector3d>& ps,
                                                         const ViewpointOptions& o) {
  std::vector<std::pair<double, double>> directions;
  for (const auto& p : ps) {
    const double el = std::asin(std::clamp(p.z(), -1.0, 1.0));
    if (el < o.elevation_min - 1e-6 || el > o.elevation_max + 1e-6) continue;
    double az = std::atan2(p.y(), p.x());
    if (az < 0) az += 2 * M_PI;
    directions.emplace_back(az, el);
  }
  std::sort(directions.begin(), directions.end(), [](const auto& a, const auto& b) {
    return a.second != b.second ? a.second < b.second : a.first < b.first;
  });
  return directions;
}

std::vector<std::pair<double, double>> ViewDirections(const ViewpointOptions& o) {
  if (o.sampler == ViewSampler::kGrid) {
    std::vector<std::pair<double, double>> directions;
    const int n_el = StepCount(o.elevation_min, o.elevation_max, o.elevation_step);
    const int n_az = AzimuthCount(o.azimuth_step);
    for (int e = 0; e < n_el; ++e) {
      for (int a = 0; a < n_az; ++a) {
        directions.emplace_back(a * o.azimuth_step, o.elevation_min + e * o.elevation_step);
      }
    }
    return directions;
  }
  if (o.sampler == ViewSampler::kSphere) return DirectionsInRange(FibonacciSphere(o.view_step), o);
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  SubdividedIcosahedron(o.icosphere_subdivisions, &vertices, &triangles);
  return DirectionsInRange(vertices, o);
}

// Rotation angle of a rotation matrix (rad).
double AngleOf(const Eigen::Matrix3d& r) {
  return std::acos(std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0));
}

// model_from_aligned: a rotation taking +z to `axis` (unit).
Eigen::Matrix3d AxisFrame(const Eigen::Vector3d& axis) {
  return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis.normalized())
      .toRotationMatrix();
}

}  // namespace

void ViewpointOptions::Check() const {
  CASCADE_INPUT_CHECK(sampler == ViewSampler::kGrid || sampler == ViewSampler::kIcosphere ||
                          sampler == ViewSampler::kSphere,
                      "viewpoints.sampler must be sphere, grid or icosphere");
  CASCADE_INPUT_CHECK(view_step >= 0.5 * M_PI / 180 && view_step <= M_PI,
                      "training.viewpoints.view_step_deg must be in [0.5, 180] (got "
                          << view_step * 180 / M_PI << ")");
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

ViewpointOptions ViewpointOptions::Sphere() { return ViewpointOptions(); }

ViewpointOptions ViewpointOptions::Hemisphere() {
  ViewpointOptions o;
  o.sampler = ViewSampler::kGrid;
  o.elevation_min = 0.0;
  o.elevation_max = 80.0 * M_PI / 180;
  o.inplane_min = -40.0 * M_PI / 180;
  o.inplane_max = 40.0 * M_PI / 180;
  return o;
}

int NumInplaneRotations(const ViewpointOptions& o) {
  return static_cast<int>(InplaneAngles(o).size());
}

int NumViewDirections(const ViewpointOptions& o) {
  return static_cast<int>(ViewDirections(o).size());
}

std::vector<Viewpoint> SampleViewpoints(const ViewpointOptions& o) {
  o.Check();
  const std::vector<std::pair<double, double>> directions = ViewDirections(o);
  const std::vector<double> inplane = InplaneAngles(o);
  std::vector<Viewpoint> views;
  views.reserve(directions.size() * inplane.size());
  for (const auto& [az, el] : directions) {
    for (const double r : inplane) {
      Viewpoint v;
      v.azimuth = az;
      v.elevation = el;
      v.inplane = r;
      v.rotation = LookAtRotation(az, el, v.inplane);
      views.push_back(v);
    }
  }
  return views;
}

namespace {

// Whether the options sample every pose: the whole sphere and the full circle in-plane.
bool SamplesEveryPose(const ViewpointOptions& o) {
  return o.elevation_min <= -M_PI / 2 + 1e-6 && o.elevation_max >= M_PI / 2 - 1e-6 &&
         FullCircle(o.inplane_min, o.inplane_max);
}

// Whether a cam_from_model rotation lies, to within `margin`, in the sampled elevation and
// in-plane ranges (azimuth always covers the circle): its viewing direction and its roll
// against LookAtRotation's upright view of that direction.
bool InSampledRange(const ViewpointOptions& o, const Eigen::Matrix3d& rotation, double margin) {
  const Eigen::Vector3d dir = -rotation.row(2).transpose();
  const double el = std::asin(std::clamp(dir.z(), -1.0, 1.0));
  if (el < o.elevation_min - margin || el > o.elevation_max + margin) return false;
  if (FullCircle(o.inplane_min, o.inplane_max)) return true;
  const double az = std::atan2(dir.y(), dir.x());
  const Eigen::Matrix3d roll = rotation * LookAtRotation(az, el, 0.0).transpose();
  const double inplane = std::atan2(roll(1, 0), roll(0, 0));
  return inplane >= o.inplane_min - margin && inplane <= o.inplane_max + margin;
}

// The meridian views of a continuous symmetry about `axis`: azimuth 0 of a sphere whose pole
// is the axis, elevations in [lowest, elevation_max] in about view_step steps, all in-plane
// rotations but one at a pole (there the in-plane rotation is a turn about the axis).
std::vector<Viewpoint> MeridianViews(const ViewpointOptions& o, const Eigen::Vector3d& axis,
                                     bool axis_flips) {
  const Eigen::Matrix3d aligned_from_model = AxisFrame(axis).transpose();
  const double lo = axis_flips ? std::max(0.0, o.elevation_min) : o.elevation_min;
  const double hi = o.elevation_max;
  const double step = o.sampler == ViewSampler::kGrid ? o.elevation_step : o.view_step;
  const int n = hi > lo ? static_cast<int>(std::ceil((hi - lo) / step - 1e-6)) + 1 : 1;
  const std::vector<double> inplane = InplaneAngles(o);
  std::vector<Viewpoint> views;
  for (int e = 0; e < n; ++e) {
    const double el = n == 1 ? lo : lo + e * (hi - lo) / (n - 1);
    const bool pole = std::abs(std::abs(el) - M_PI / 2) < 1e-6;
    for (size_t i = 0; i < (pole ? 1 : inplane.size()); ++i) {
      Viewpoint v;
      v.elevation = el;
      v.inplane = pole ? 0.0 : inplane[i];
      v.rotation = LookAtRotation(0.0, el, v.inplane) * aligned_from_model;
      views.push_back(v);
    }
  }
  return views;
}

}  // namespace

std::vector<Viewpoint> SampleObjectViewpoints(const ViewpointOptions& o, const ObjectModel& model) {
  if (!o.use_symmetries || !model.IsSymmetric()) return SampleViewpoints(o);
  if (!model.symmetries_continuous.empty()) {
    const Eigen::Vector3d axis = model.symmetries_continuous.front().axis.normalized();
    // The meridian reads the ranges in the axis' frame: right for every pose, or for a
    // restricted range about the model's +z; otherwise the views are not cut.
    if (!SamplesEveryPose(o) && axis.z() < 1.0 - 1e-6) return SampleViewpoints(o);
    bool flips = false;
    for (const Rigid3d& s : model.symmetries_discrete) flips |= (s.rotation * axis).dot(axis) < 0;
    return MeridianViews(o, axis, flips);
  }
  // Discrete group: the model's symmetry transforms (ExpandSymmetries; a group that is not
  // closed under composition only keeps more views).
  std::vector<Eigen::Matrix3d> group;
  for (const Rigid3d& s : model.symmetries) {
    if (AngleOf(s.rotation) > 1e-6) group.push_back(s.rotation);
  }
  if (group.empty()) {
    for (const Rigid3d& s : model.symmetries_discrete) group.push_back(s.rotation);
  }
  const double margin = 0.5 * (o.sampler == ViewSampler::kSphere
                                   ? std::max(o.view_step, o.inplane_step)
                                   : std::max({o.azimuth_step, o.elevation_step, o.inplane_step}));
  std::vector<Viewpoint> kept;
  for (const Viewpoint& v : SampleViewpoints(o)) {
    const double own = AngleOf(v.rotation);
    bool keep = true;
    for (const Eigen::Matrix3d& s : group) {
      // R goes only where its nearer equivalent R S is itself sampled (a restricted range may
      // not hold it: a flip of a hemisphere view lies below the object).
      const Eigen::Matrix3d rs = v.rotation * s;
      if (AngleOf(rs) + margin < own && InSampledRange(o, rs, margin)) {
        keep = false;
        break;
      }
    }
    if (keep) kept.push_back(v);
  }
  return kept;
}

ViewCoverage MeasureViewCoverage(const std::vector<Eigen::Matrix3d>& template_rotations,
                                 const std::vector<Eigen::Matrix3d>& symmetries, int samples,
                                 unsigned seed) {
  ViewCoverage c;
  if (template_rotations.empty() || samples <= 0) return c;
  std::vector<Eigen::Vector4d> templates;
  templates.reserve(template_rotations.size());
  for (const Eigen::Matrix3d& r : template_rotations) {
    templates.push_back(Eigen::Quaterniond(r).normalized().coeffs());
  }
  std::vector<Eigen::Matrix3d> group = symmetries;
  if (group.empty()) group.push_back(Eigen::Matrix3d::Identity());
  std::vector<Eigen::Matrix3d> queries(samples);
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (Eigen::Matrix3d& q : queries) {
    const double w = normal(rng), x = normal(rng), y = normal(rng), z = normal(rng);
    Eigen::Quaterniond u(w, x, y, z);
    q = u.normalized().toRotationMatrix();
  }
  std::vector<double> angles(samples);
#pragma omp parallel for schedule(dynamic, 16)
  for (int i = 0; i < samples; ++i) {
    double best = 0.0;  // largest |<q, t>|
    for (const Eigen::Matrix3d& s : group) {
      const Eigen::Vector4d q = Eigen::Quaterniond(queries[i] * s).normalized().coeffs();
      for (const Eigen::Vector4d& t : templates) best = std::max(best, std::abs(q.dot(t)));
    }
    angles[i] = 2.0 * std::acos(std::min(1.0, best));
  }
  std::sort(angles.begin(), angles.end());
  c.samples = samples;
  c.median = angles[samples / 2];
  c.p95 = angles[std::min(samples - 1, static_cast<int>(0.95 * samples))];
  c.max = angles.back();
  return c;
}

ViewSampler ParseViewSampler(const std::string& name, const std::string& where) {
  if (name == "sphere") return ViewSampler::kSphere;
  if (name == "grid") return ViewSampler::kGrid;
  if (name == "icosphere") return ViewSampler::kIcosphere;
  throw InputError(where + ": expected 'sphere', 'grid' or 'icosphere', got '" + name + "'");
}

ViewpointOptions ParseViewPreset(const std::string& name, const std::string& where) {
  if (name == "sphere") return ViewpointOptions::Sphere();
  if (name == "hemisphere") return ViewpointOptions::Hemisphere();
  throw InputError(where + ": expected 'sphere' or 'hemisphere', got '" + name + "'");
}

}  // namespace cascade

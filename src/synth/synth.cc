// BOP-style scene synthesis: placement on a support plane, camera sampling with an
// occlusion bound, shading, textures, sensor noise and exact ground truth.
#include "synth/synth.h"

#include <omp.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <map>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <set>

#include "core/errors.h"
#include "core/frame.h"
#include "core/progress.h"
#include "synth/internal/rng.h"

namespace cascade {

using synth_internal::DeriveSeed;
using synth_internal::Rng;
using synth_internal::SplitMix64;

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr int kCoarseStride = 4;           // pixel stride of the occlusion pre-check
constexpr double kCoarseMargin = 0.03;     // extra visible fraction asked of the pre-check
constexpr double kPlaneHalfSize = 3000.0;  // mm

// Seeds of the independent random streams.
enum Stream : uint64_t {
  kSceneStream = 1,
  kFrameStream = 2,
  kDepthStream = 3,
  kRgbStream = 4,
  kCameraStream = 5,
  kDarkStream = 6,
  kPlaneStream = 7
};

// Camera of an image three times as large with the original in its centre.
Camera EnlargedCamera(const Camera& c) {
  Camera big = c;
  big.width = 3 * c.width;
  big.height = 3 * c.height;
  big.K(0, 2) += c.width;
  big.K(1, 2) += c.height;
  return big;
}

// Image rectangle that holds the projection of a model-frame box (whole image when a corner
// is behind the camera), grown by 2 px and clipped.
cv::Rect BoxRoi(const AlignedBox& box, const Rigid3d& cam_from_model, const Camera& camera) {
  const cv::Rect image(0, 0, camera.width, camera.height);
  double u0 = 1e30, v0 = 1e30, u1 = -1e30, v1 = -1e30;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d p((i & 1) ? box.max.x() : box.min.x(),
                            (i & 2) ? box.max.y() : box.min.y(),
                            (i & 4) ? box.max.z() : box.min.z());
    const Eigen::Vector3d q = cam_from_model * p;
    if (q.z() < 1.0) return image;
    const Eigen::Vector2d uv = camera.Project(q);
    u0 = std::min(u0, uv.x());
    v0 = std::min(v0, uv.y());
    u1 = std::max(u1, uv.x());
    v1 = std::max(v1, uv.y());
  }
  u0 = std::max(u0, -1e6);
  v0 = std::max(v0, -1e6);
  u1 = std::min(u1, 1e6);
  v1 = std::min(v1, 1e6);
  const cv::Rect r(static_cast<int>(std::floor(u0)) - 2, static_cast<int>(std::floor(v0)) - 2,
                   static_cast<int>(std::ceil(u1 - u0)) + 5,
                   static_cast<int>(std::ceil(v1 - v0)) + 5);
  return r & image;
}

cv::Rect MaskBox(const cv::Mat& mask) {
  if (cv::countNonZero(mask) == 0) return cv::Rect(-1, -1, -1, -1);
  return cv::boundingRect(mask);
}

// Visible fractions of the `which` instances, sampled every `stride` pixels (the pre-check)
// or exactly (stride 1, then also the full GtInfo).
std::vector<GtInfo> GtInfoImpl(const Renderer& renderer, const std::vector<AlignedBox>& boxes,
                               const std::vector<RenderInstance>& instances,
                               const std::vector<int>& which, const Camera& camera,
                               const cv::Mat& scene_instance, int stride,
                               const cv::Mat& sensor_depth, std::vector<cv::Mat>* masks) {
  const Camera big = EnlargedCamera(camera);
  RenderOptions ro;
  ro.outputs = kRenderMask;
  std::vector<GtInfo> out(which.size());
  if (masks) masks->assign(which.size(), cv::Mat());
  for (size_t w = 0; w < which.size(); ++w) {
    const int k = which[w];
    CASCADE_CHECK(k >= 0 && k < static_cast<int>(instances.size()), "instance index " << k);
    const RenderInstance& inst = instances[k];
    CASCADE_CHECK(inst.model >= 0 && inst.model < static_cast<int>(boxes.size()),
                  "no box for model " << inst.model);
    GtInfo& info = out[w];
    cv::Rect roi = BoxRoi(boxes[inst.model], inst.cam_from_model, big);
    if (stride > 1) {  // align the samples with the scene's strided grid
      const int x = camera.width +
                    stride * static_cast<int>(std::floor((roi.x - camera.width) / double(stride)));
      const int y = camera.height +
                    stride * static_cast<int>(std::floor((roi.y - camera.height) / double(stride)));
      roi = cv::Rect(x, y, roi.x + roi.width - x, roi.y + roi.height - y) &
            cv::Rect(0, 0, big.width, big.height);
    }
    // Pixels of the object rendered alone (whole silhouette, also outside the image).
    cv::Mat alone_in_image;  // stride 1: the silhouette restricted to the image
    if (!roi.empty()) {
      const Rendering r = renderer.Render(inst.model, inst.cam_from_model, big, {roi, stride}, ro);
      info.px_count_all = cv::countNonZero(r.mask);
      if (stride == 1 && info.px_count_all > 0) {
        const cv::Rect b = cv::boundingRect(r.mask);
        info.bbox_obj =
            cv::Rect(b.x + roi.x - camera.width, b.y + roi.y - camera.height, b.width, b.height);
        alone_in_image = cv::Mat::zeros(camera.height, camera.width, CV_8U);
        const cv::Rect in_big =
            roi & cv::Rect(camera.width, camera.height, camera.width, camera.height);
        if (!in_big.empty()) {
          r.mask(in_big - roi.tl())
              .copyTo(alone_in_image(in_big - cv::Point(camera.width, camera.height)));
        }
      }
    }
    if (info.px_count_all == 0) info.bbox_obj = cv::Rect(-1, -1, -1, -1);
    const cv::Mat visible = scene_instance == k;
    info.px_count_visib = cv::countNonZero(visible);
    info.visib_fract =
        info.px_count_all > 0
            ? std::min(1.0, static_cast<double>(info.px_count_visib) / info.px_count_all)
            : 0.0;
    if (stride == 1) {
      info.bbox_visib = MaskBox(visible);
      if (!sensor_depth.empty() && !alone_in_image.empty()) {
        info.px_count_valid = cv::countNonZero(alone_in_image & (sensor_depth > 0));
      } else {
        info.px_count_valid = info.px_count_visib;
      }
      if (masks) (*masks)[w] = visible;
    }
  }
  return out;
}

// Value noise in [-1, 1] on an integer lattice with smooth interpolation, two octaves.
class ValueNoise {
 public:
  explicit ValueNoise(uint64_t seed) : seed_(seed) {}
  double operator()(double x, double y) const {
    return (Octave(x, y) + 0.5 * Octave(2.03 * x + 17.0, 2.03 * y - 11.0)) / 1.5;
  }

 private:
  double Lattice(long long i, long long j) const {
    const uint64_t h = SplitMix64(
        seed_ ^ SplitMix64(static_cast<uint64_t>(i) * 0x9E3779B1ULL + static_cast<uint64_t>(j)));
    return static_cast<double>(h >> 11) * 0x1.0p-52 - 1.0;
  }
  double Octave(double x, double y) const {
    const double fx = std::floor(x), fy = std::floor(y);
    const long long i = static_cast<long long>(fx), j = static_cast<long long>(fy);
    double tx = x - fx, ty = y - fy;
    tx = tx * tx * (3 - 2 * tx);
    ty = ty * ty * (3 - 2 * ty);
    const double a = Lattice(i, j), b = Lattice(i + 1, j), c = Lattice(i, j + 1),
                 d = Lattice(i + 1, j + 1);
    return (a * (1 - tx) + b * tx) * (1 - ty) + (c * (1 - tx) + d * tx) * ty;
  }
  uint64_t seed_;
};

Eigen::Vector3d RandomColor(Rng& rng, double lo, double hi) {
  return Eigen::Vector3d(rng.Uniform(lo, hi), rng.Uniform(lo, hi), rng.Uniform(lo, hi));
}

// A stable resting pose: one face of the model's aligned box down (chosen with probability
// proportional to its area; the model's -z face when `upright`), a random rotation about the
// plane normal; the lowest vertex touches z = 0. Returns world_from_model with zero x, y and
// the footprint radius.
Rigid3d RestingPose(const Mesh& mesh, const AlignedBox& box, bool upright, Rng& rng,
                    double* radius) {
  const Eigen::Vector3d s = box.Size();
  const double areas[3] = {s.y() * s.z(), s.x() * s.z(), s.x() * s.y()};
  const double total = 2.0 * (areas[0] + areas[1] + areas[2]);
  double pick = rng.Uniform() * total;
  int axis = 2, sign = -1;
  for (int f = 0; f < 6; ++f) {
    pick -= areas[f / 2];
    if (pick <= 0 || f == 5) {
      axis = f / 2;
      sign = (f % 2) ? 1 : -1;
      break;
    }
  }
  if (upright) {
    axis = 2;
    sign = -1;
  }
  Eigen::Vector3d down_axis = Eigen::Vector3d::Zero();
  down_axis[axis] = sign;
  // Rotation taking the model's down axis to world -z.
  const Eigen::Matrix3d align =
      Eigen::Quaterniond::FromTwoVectors(down_axis, -Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d yaw =
      Eigen::AngleAxisd(rng.Uniform(0, 2 * M_PI), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d r = yaw * align;
  double min_z = 1e30, r2 = 0;
  for (const auto& v : mesh.vertices) {
    const Eigen::Vector3d p = r * v.cast<double>();
    min_z = std::min(min_z, p.z());
    r2 = std::max(r2, p.x() * p.x() + p.y() * p.y());
  }
  *radius = std::sqrt(r2);
  return Rigid3d(r, Eigen::Vector3d(0, 0, -min_z));
}

// A camera looking at the scene centre (jittered) from a random distance, elevation, azimuth
// and roll.
Rigid3d RandomCameraPose(const SynthOptions& o, const Eigen::Vector3d& center, Rng* rng) {
  const double dist = rng->Uniform(o.camera_distance_min_mm, o.camera_distance_max_mm);
  const double el = rng->Uniform(o.camera_elevation_min_deg, o.camera_elevation_max_deg) * kDeg;
  const double az = rng->Uniform(0, 2 * M_PI);
  const double roll = rng->Uniform(-o.camera_roll_max_deg, o.camera_roll_max_deg) * kDeg;
  const double jr = o.look_at_jitter_mm * std::sqrt(rng->Uniform());
  const double ja = rng->Uniform(0, 2 * M_PI);
  const Eigen::Vector3d look = center + Eigen::Vector3d(jr * std::cos(ja), jr * std::sin(ja), 0);
  const Eigen::Vector3d eye =
      look + dist * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                    std::sin(el));
  const Eigen::Vector3d z = (look - eye).normalized();
  const Eigen::Vector3d x0 = Eigen::Vector3d(0, 0, -1).cross(z).normalized();
  const Eigen::Vector3d y0 = z.cross(x0);
  Eigen::Matrix3d world_from_cam_r;
  world_from_cam_r.col(0) = std::cos(roll) * x0 + std::sin(roll) * y0;
  world_from_cam_r.col(1) = -std::sin(roll) * x0 + std::cos(roll) * y0;
  world_from_cam_r.col(2) = z;
  return Rigid3d(world_from_cam_r, eye).Inverse();
}

// The support plane of a real frame, camera frame: n . x + c = 0 with the camera on the positive
// side (c > 0), n a unit vector; the depth tolerance of a point on it grows with its distance.
struct SupportPlane {
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  double c = 0.0;
  double Distance(const Eigen::Vector3d& x) const { return n.dot(x) + c; }
  static double Tolerance(double z_mm) { return std::max(6.0, 0.012 * z_mm); }
};

// RANSAC over every fourth pixel with depth: the plane with the most points within tolerance
// among those seen at less than 80 degrees from their normal; then refit to its inliers.
SupportPlane FitSupportPlane(const RgbdFrame& frame, uint64_t seed) {
  std::vector<Eigen::Vector3d> points;
  for (int v = 0; v < frame.depth.rows; v += 4) {
    const float* d = frame.depth.ptr<float>(v);
    for (int u = 0; u < frame.depth.cols; u += 4)
      if (d[u] > 0) points.push_back(frame.camera.Backproject(u, v, d[u]));
  }
  CASCADE_INPUT_CHECK(points.size() >= 100, frame.name
                                                << ": too little depth to find a support plane ("
                                                << points.size() << " points on a 4 px grid)");
  Rng rng(seed);
  SupportPlane best;
  int best_count = -1;
  const double max_angle = std::cos(80.0 * kDeg);
  for (int iteration = 0; iteration < 400; ++iteration) {
    const Eigen::Vector3d& a = points[rng.Index(static_cast<int>(points.size()))];
    const Eigen::Vector3d& b = points[rng.Index(static_cast<int>(points.size()))];
    const Eigen::Vector3d& p = points[rng.Index(static_cast<int>(points.size()))];
    Eigen::Vector3d n = (b - a).cross(p - a);
    if (n.norm() < 1e-6) continue;
    n.normalize();
    double c = -n.dot(a);
    if (c < 0) {
      n = -n;
      c = -c;
    }
    if (n.dot(-a.normalized()) < max_angle) continue;
    int count = 0;
    for (const Eigen::Vector3d& x : points)
      count += std::abs(n.dot(x) + c) < SupportPlane::Tolerance(x.z());
    if (count > best_count) {
      best_count = count;
      best.n = n;
      best.c = c;
    }
  }
  CASCADE_INPUT_CHECK(best_count > 0, frame.name << ": no support plane facing the camera");
  // Least squares on the inliers.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> in;
  for (const Eigen::Vector3d& x : points)
    if (std::abs(best.Distance(x)) < SupportPlane::Tolerance(x.z())) in.push_back(x);
  for (const Eigen::Vector3d& x : in) mean += x;
  mean /= static_cast<double>(in.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& x : in) cov += (x - mean) * (x - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Vector3d n = eig.eigenvectors().col(0);
  double c = -n.dot(mean);
  if (c < 0) {
    n = -n;
    c = -c;
  }
  best.n = n;
  best.c = c;
  return best;
}

// A random light inside the cone around the optical axis, with random diffuse and ambient
// strengths.
void RandomLight(const SynthOptions& o, Rng* rng, RenderOptions* ro) {
  const double cone = o.light_cone_deg * kDeg;
  const double alpha = std::acos(1.0 - rng->Uniform() * (1.0 - std::cos(cone)));
  const double phi = rng->Uniform(0, 2 * M_PI);
  ro->light_direction_cam = Eigen::Vector3d(std::sin(alpha) * std::cos(phi),
                                            std::sin(alpha) * std::sin(phi), -std::cos(alpha));
  ro->diffuse = rng->Uniform(o.light_min, o.light_max);
  ro->ambient = rng->Uniform(o.ambient_min, o.ambient_max);
  ro->smooth_normals = true;
}

// Value-noise textures on the support plane (in world mm) and on the background (in px).
void PaintTextures(const SynthOptions& o, const SynthScene& scene, int im_id, const Camera& camera,
                   const Rendering& r, int plane_index, const Rigid3d& world_from_cam,
                   cv::Mat* rgb) {
  const ValueNoise plane_noise(DeriveSeed(o.seed, scene.scene_id, 0, 11));
  const ValueNoise back_noise(DeriveSeed(o.seed, scene.scene_id, im_id + 1, 12));
  const Eigen::Vector3d bg = scene.background_color;
  for (int v = 0; v < camera.height; ++v) {
    const int* id = r.instance.ptr<int>(v);
    const float* d = r.depth.ptr<float>(v);
    cv::Vec3b* px = rgb->ptr<cv::Vec3b>(v);
    for (int u = 0; u < camera.width; ++u) {
      if (id[u] == plane_index && o.texture_contrast > 0) {
        const Eigen::Vector3d p = world_from_cam * camera.Backproject(u, v, d[u]);
        const double f = 1.0 + o.texture_contrast * plane_noise(p.x() / o.plane_texture_cell_mm,
                                                                p.y() / o.plane_texture_cell_mm);
        for (int c = 0; c < 3; ++c) px[u][c] = cv::saturate_cast<uint8_t>(px[u][c] * f);
      } else if (id[u] < 0) {
        const double f = 1.0 + o.texture_contrast * back_noise(u / o.background_texture_cell_px,
                                                               v / o.background_texture_cell_px);
        px[u] = cv::Vec3b(cv::saturate_cast<uint8_t>(255 * bg.z() * f),
                          cv::saturate_cast<uint8_t>(255 * bg.y() * f),
                          cv::saturate_cast<uint8_t>(255 * bg.x() * f));
      }
    }
  }
}

}  // namespace

std::vector<GtInfo> ComputeGtInfo(const Renderer& renderer,
                                  const std::vector<AlignedBox>& model_boxes,
                                  const std::vector<RenderInstance>& instances,
                                  const std::vector<int>& which, const Camera& camera,
                                  const cv::Mat& scene_instance, const cv::Mat& sensor_depth,
                                  std::vector<cv::Mat>* visible_masks) {
  CASCADE_CHECK(scene_instance.type() == CV_32S && scene_instance.rows == camera.height &&
                    scene_instance.cols == camera.width,
                "scene instance map must be CV_32S of the camera's size");
  return GtInfoImpl(renderer, model_boxes, instances, which, camera, scene_instance, 1,
                    sensor_depth, visible_masks);
}

void UseRealSurroundings(SynthOptions* o) {
  o->walls = 2;
  o->large_boxes = 1;
  o->distractor_parts = 5;
  o->distractor_boxes = 4;
  o->distractor_cylinders = 3;
}

void SynthOptions::Check() const {
  CASCADE_INPUT_CHECK(num_scenes >= 1 && num_scenes <= 999999,
                      "synth.num_scenes must be in [1, 999999], got " << num_scenes);
  CASCADE_INPUT_CHECK(frames_per_scene >= 1 && frames_per_scene <= 999999,
                      "synth.frames_per_scene must be in [1, 999999], got " << frames_per_scene);
  CASCADE_INPUT_CHECK(principal_point_jitter_px >= 0 &&
                          principal_point_jitter_px <= 0.25 * std::min(camera.width, camera.height),
                      "synth.principal_point_jitter_px must be in [0, a quarter of the image], got "
                          << principal_point_jitter_px);
  CASCADE_INPUT_CHECK(targets_per_scene >= 1,
                      "synth.targets_per_scene must be >= 1, got " << targets_per_scene);
  CASCADE_INPUT_CHECK(
      instances_per_target >= 1 && instances_per_target <= 20,
      "synth.instances_per_target must be in [1, 20], got " << instances_per_target);
  CASCADE_INPUT_CHECK(
      distractor_parts >= 0 && distractor_boxes >= 0 && distractor_cylinders >= 0,
      "synth.distractor_parts / distractor_boxes / distractor_cylinders must be >= 0");
  CASCADE_INPUT_CHECK(
      clutter_size_min_mm > 0 && clutter_size_max_mm >= clutter_size_min_mm,
      "synth.clutter_size_min_mm / clutter_size_max_mm must satisfy 0 < min <= max, got "
          << clutter_size_min_mm << ", " << clutter_size_max_mm);
  for (const fs::path& b : backgrounds)
    CASCADE_INPUT_CHECK(fs::is_directory(b),
                        "synth.backgrounds: " << b.string() << " is not a frame folder");
  CASCADE_INPUT_CHECK(backgrounds.empty() || (walls == 0 && large_boxes == 0),
                      "synth.walls / synth.large_boxes (--surroundings real) cannot be used with "
                      "backgrounds: the real frame is the surroundings");
  CASCADE_INPUT_CHECK(walls >= 0 && walls <= 4, "synth.walls must be in [0, 4], got " << walls);
  CASCADE_INPUT_CHECK(
      wall_height_min_mm > 0 && wall_height_max_mm >= wall_height_min_mm,
      "synth.wall_height_min_mm / wall_height_max_mm must satisfy 0 < min <= max, got "
          << wall_height_min_mm << ", " << wall_height_max_mm);
  CASCADE_INPUT_CHECK(wall_gap_max_mm >= 0,
                      "synth.wall_gap_max_mm must be >= 0 mm, got " << wall_gap_max_mm);
  CASCADE_INPUT_CHECK(wall_thickness_mm > 0,
                      "synth.wall_thickness_mm must be > 0 mm, got " << wall_thickness_mm);
  CASCADE_INPUT_CHECK(large_boxes >= 0 && large_boxes <= 20,
                      "synth.large_boxes must be in [0, 20], got " << large_boxes);
  CASCADE_INPUT_CHECK(large_box_min_mm > 0 && large_box_max_mm >= large_box_min_mm,
                      "synth.large_box_min_mm / large_box_max_mm must satisfy 0 < min <= max, got "
                          << large_box_min_mm << ", " << large_box_max_mm);
  CASCADE_INPUT_CHECK(object_gap_mm >= 0,
                      "synth.object_gap_mm must be >= 0 mm, got " << object_gap_mm);
  CASCADE_INPUT_CHECK(max_occlusion >= 0 && max_occlusion <= 1,
                      "synth.max_occlusion must be in [0, 1], got " << max_occlusion);
  CASCADE_INPUT_CHECK(max_camera_tries >= 1,
                      "synth.max_camera_tries must be >= 1, got " << max_camera_tries);
  camera.Check("synth.camera");
  CASCADE_INPUT_CHECK(
      camera_distance_min_mm > 0 && camera_distance_max_mm >= camera_distance_min_mm,
      "synth.camera_distance_min_mm / camera_distance_max_mm must satisfy 0 < min <= max, got "
          << camera_distance_min_mm << ", " << camera_distance_max_mm);
  CASCADE_INPUT_CHECK(camera_elevation_min_deg > 0 && camera_elevation_max_deg <= 85 &&
                          camera_elevation_min_deg <= camera_elevation_max_deg,
                      "synth.camera_elevation_min_deg / camera_elevation_max_deg must satisfy "
                      "0 < min <= max <= 85 deg, got "
                          << camera_elevation_min_deg << ", " << camera_elevation_max_deg);
  CASCADE_INPUT_CHECK(camera_roll_max_deg >= 0 && camera_roll_max_deg <= 180,
                      "synth.camera_roll_max_deg must be in [0, 180], got " << camera_roll_max_deg);
  CASCADE_INPUT_CHECK(look_at_jitter_mm >= 0,
                      "synth.look_at_jitter_mm must be >= 0 mm, got " << look_at_jitter_mm);
  CASCADE_INPUT_CHECK(light_cone_deg >= 0 && light_cone_deg <= 90,
                      "synth.light_cone_deg must be in [0, 90], got " << light_cone_deg);
  CASCADE_INPUT_CHECK(light_min >= 0 && light_max <= 1 && light_min <= light_max,
                      "synth.light_min / light_max must satisfy 0 <= min <= max <= 1");
  CASCADE_INPUT_CHECK(ambient_min >= 0 && ambient_max <= 1 && ambient_min <= ambient_max,
                      "synth.ambient_min / ambient_max must satisfy 0 <= min <= max <= 1");
  CASCADE_INPUT_CHECK(texture_contrast >= 0 && texture_contrast <= 1,
                      "synth.texture_contrast must be in [0, 1], got " << texture_contrast);
  CASCADE_INPUT_CHECK(
      plane_texture_cell_mm > 0 && background_texture_cell_px > 0,
      "synth.plane_texture_cell_mm and synth.background_texture_cell_px must be > 0");
  noise.Check();
}

struct Synthesizer::Background {
  RgbdFrame frame;
  SupportPlane plane;
  cv::Mat on_plane;             // CV_8U, 1 where the depth lies on the plane
  std::vector<cv::Point> free;  // those pixels, 8 px or more from the border
};

Synthesizer::Synthesizer(SynthOptions options) : options_(std::move(options)) {
  options_.Check();
  std::vector<ObjectModel> defaults = DefaultParts();
  std::vector<ObjectModel> all;
  const bool external = !options_.models_dir.empty();
  if (external) {
    all = LoadObjectModels(options_.models_dir, options_.object_ids);
  } else {
    all = defaults;
  }
  std::set<int> wanted(options_.object_ids.begin(), options_.object_ids.end());
  std::set<int> found;
  for (ObjectModel& m : all) {
    if (wanted.empty() || wanted.count(m.id)) {
      found.insert(m.id);
      targets_.push_back(std::move(m));
    } else if (!external) {
      clutter_parts_.push_back(std::move(m));
    }
  }
  for (int id : wanted)
    CASCADE_INPUT_CHECK(found.count(id), "synth: object id "
                                             << id << " is not in "
                                             << (external ? options_.models_dir.string()
                                                          : std::string("the default parts")));
  CASCADE_INPUT_CHECK(!targets_.empty(), "synth: no target objects");
  if (external) clutter_parts_ = std::move(defaults);
  for (const ObjectModel& m : targets_) {
    target_models_.push_back(renderer_.AddModel(m));
    model_boxes_.push_back(m.box);
  }
  for (const ObjectModel& m : clutter_parts_) {
    clutter_models_.push_back(renderer_.AddModel(m));
    model_boxes_.push_back(m.box);
  }
  for (size_t b = 0; b < options_.backgrounds.size(); ++b) {
    Background bg;
    bg.frame = ReadFrameFolder(options_.backgrounds[b]);
    CASCADE_INPUT_CHECK(bg.frame.HasDepth(), options_.backgrounds[b].string()
                                                 << ": a background needs depth.png");
    bg.plane = FitSupportPlane(bg.frame, DeriveSeed(options_.seed, b, 0, kPlaneStream));
    const cv::Mat& d = bg.frame.depth;
    bg.on_plane = cv::Mat::zeros(d.size(), CV_8U);
    for (int v = 0; v < d.rows; ++v) {
      for (int u = 0; u < d.cols; ++u) {
        const float z = d.at<float>(v, u);
        if (z <= 0) continue;
        const Eigen::Vector3d x = bg.frame.camera.Backproject(u, v, z);
        if (std::abs(bg.plane.Distance(x)) >= SupportPlane::Tolerance(z)) continue;
        bg.on_plane.at<uint8_t>(v, u) = 1;
        if (u >= 8 && v >= 8 && u < d.cols - 8 && v < d.rows - 8) bg.free.emplace_back(u, v);
      }
    }
    CASCADE_INPUT_CHECK(bg.free.size() >= 1000,
                        options_.backgrounds[b].string()
                            << ": its support plane is seen at only " << bg.free.size()
                            << " pixels (1,000 needed to place objects on it)");
    backgrounds_.push_back(std::move(bg));
  }
  Mesh plane = MakeBoxMesh(Eigen::Vector3d(2 * kPlaneHalfSize, 2 * kPlaneHalfSize, 10.0),
                           Eigen::Vector3f(1, 1, 1));
  for (auto& v : plane.vertices) v.z() -= 5.0f;  // top face at z = 0
  plane_model_ = renderer_.AddMesh(plane);
  model_boxes_.push_back({Eigen::Vector3d(-kPlaneHalfSize, -kPlaneHalfSize, -10),
                          Eigen::Vector3d(kPlaneHalfSize, kPlaneHalfSize, 0)});
}

Synthesizer::~Synthesizer() = default;

SynthScene Synthesizer::MakeScene(int scene_id) {
  const SynthOptions& o = options_;
  Rng rng(DeriveSeed(o.seed, static_cast<uint64_t>(scene_id), 0, kSceneStream));
  SynthScene scene;
  scene.scene_id = scene_id;

  struct Item {
    SynthObject object;
    const Mesh* mesh;
    AlignedBox box;
    Mesh owned;
  };
  std::vector<Item> items;
  // Targets: a random subset, each instances_per_target times.
  std::vector<int> order(targets_.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  const int n_targets = std::min<int>(o.targets_per_scene, static_cast<int>(order.size()));
  for (int i = 0; i < n_targets; ++i)
    std::swap(order[i], order[i + rng.Index(static_cast<int>(order.size()) - i)]);
  std::sort(order.begin(), order.begin() + n_targets);
  for (int i = 0; i < n_targets; ++i) {
    for (int c = 0; c < o.instances_per_target; ++c) {
      Item it;
      it.object.model = target_models_[order[i]];
      it.object.obj_id = targets_[order[i]].id;
      it.object.target = true;
      it.mesh = &targets_[order[i]].mesh;
      it.box = targets_[order[i]].box;
      items.push_back(std::move(it));
    }
  }
  if (!backgrounds_.empty()) {
    // On a real background: the targets alone, placed per frame (CompositeFrame).
    scene.background = (scene_id - 1) % static_cast<int>(backgrounds_.size());
    for (Item& it : items) scene.objects.push_back(it.object);
    return scene;
  }
  // Clutter parts.
  std::vector<int> clutter(clutter_parts_.size());
  for (size_t i = 0; i < clutter.size(); ++i) clutter[i] = static_cast<int>(i);
  const int n_clutter = std::min<int>(o.distractor_parts, static_cast<int>(clutter.size()));
  for (int i = 0; i < n_clutter; ++i)
    std::swap(clutter[i], clutter[i + rng.Index(static_cast<int>(clutter.size()) - i)]);
  for (int i = 0; i < n_clutter; ++i) {
    Item it;
    it.object.model = clutter_models_[clutter[i]];
    it.mesh = &clutter_parts_[clutter[i]].mesh;
    it.box = clutter_parts_[clutter[i]].box;
    items.push_back(std::move(it));
  }
  // Boxes and cylinders of random size and colour, then the large boxes.
  const int small = o.distractor_boxes + o.distractor_cylinders;
  for (int i = 0; i < small + o.large_boxes; ++i) {
    Item it;
    const bool box = i < o.distractor_boxes || i >= small;
    const double lo = i < small ? o.clutter_size_min_mm : o.large_box_min_mm;
    const double hi = i < small ? o.clutter_size_max_mm : o.large_box_max_mm;
    const double a = rng.Uniform(lo, hi);
    const double b = rng.Uniform(lo, hi);
    const double c = rng.Uniform(lo, hi);
    const Eigen::Vector3f color = RandomColor(rng, 0.1, 0.9).cast<float>();
    it.owned = box ? MakeBoxMesh(Eigen::Vector3d(a, b, c), color)
                   : MakeCylinderMesh(0.5 * a, c, 32, color);
    it.box = ComputeAlignedBox(it.owned.vertices);
    it.object.model = renderer_.AddMesh(it.owned);
    model_boxes_.push_back(it.box);
    items.push_back(std::move(it));
  }
  for (Item& it : items)
    if (!it.owned.vertices.empty()) it.mesh = &it.owned;

  // Resting poses and footprints; place the largest first, rejecting overlapping circles.
  std::vector<double> radius(items.size());
  double area = 0;
  for (size_t i = 0; i < items.size(); ++i) {
    items[i].object.world_from_model = RestingPose(
        *items[i].mesh, items[i].box, o.upright && items[i].object.target, rng, &radius[i]);
    area += (radius[i] + o.object_gap_mm) * (radius[i] + o.object_gap_mm);
  }
  std::vector<int> place(items.size());
  for (size_t i = 0; i < place.size(); ++i) place[i] = static_cast<int>(i);
  std::stable_sort(place.begin(), place.end(), [&](int a, int b) { return radius[a] > radius[b]; });
  double disc = std::sqrt(area * 1.6);
  std::vector<Eigen::Vector2d> pos(items.size());
  std::vector<bool> placed(items.size(), false);
  for (int i : place) {
    bool ok = false;
    while (!ok) {
      for (int attempt = 0; attempt < 200 && !ok; ++attempt) {
        const double rr = std::max(0.0, disc - radius[i]) * std::sqrt(rng.Uniform());
        const double phi = rng.Uniform(0, 2 * M_PI);
        const Eigen::Vector2d p(rr * std::cos(phi), rr * std::sin(phi));
        ok = true;
        for (size_t j = 0; j < items.size() && ok; ++j)
          if (placed[j] && (p - pos[j]).norm() < radius[i] + radius[j] + o.object_gap_mm)
            ok = false;
        if (ok) pos[i] = p;
      }
      if (!ok) disc *= 1.1;
    }
    placed[i] = true;
  }
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < items.size(); ++i) centre += pos[i];
  centre /= static_cast<double>(std::max<size_t>(1, items.size()));
  scene.radius = 0;
  for (size_t i = 0; i < items.size(); ++i) {
    items[i].object.world_from_model.translation.head<2>() = pos[i];
    scene.radius = std::max(scene.radius, (pos[i] - centre).norm() + radius[i]);
  }
  scene.center = Eigen::Vector3d(centre.x(), centre.y(), 0);
  for (Item& it : items) scene.objects.push_back(it.object);
  // Walls on consecutive sides of the placement area, each as long as the square around it.
  if (o.walls > 0) {
    const double first = rng.Uniform(0, 2 * M_PI);
    for (int k = 0; k < o.walls; ++k) {
      const double phi = first + k * M_PI / 2;
      const double gap = rng.Uniform(0, o.wall_gap_max_mm);
      const double height = rng.Uniform(o.wall_height_min_mm, o.wall_height_max_mm);
      const double inner = scene.radius + gap;
      const double length = 2 * (inner + o.wall_thickness_mm);
      const Eigen::Vector3f color = RandomColor(rng, 0.2, 0.85).cast<float>();
      const Mesh wall = MakeBoxMesh(Eigen::Vector3d(o.wall_thickness_mm, length, height), color);
      SynthObject w;
      w.model = renderer_.AddMesh(wall);
      model_boxes_.push_back(ComputeAlignedBox(wall.vertices));
      const double d = inner + 0.5 * o.wall_thickness_mm;
      w.world_from_model =
          Rigid3d(Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                  Eigen::Vector3d(centre.x() + d * std::cos(phi), centre.y() + d * std::sin(phi),
                                  0.5 * height));
      scene.objects.push_back(w);
    }
  }
  scene.plane_color = RandomColor(rng, 0.2, 0.85);
  scene.background_color = RandomColor(rng, 0.15, 0.8);
  return scene;
}

SynthFrame Synthesizer::RenderFrame(const SynthScene& scene, int im_id) const {
  if (scene.background >= 0) return CompositeFrame(scene, im_id);
  const SynthOptions& o = options_;
  Rng rng(DeriveSeed(o.seed, static_cast<uint64_t>(scene.scene_id),
                     static_cast<uint64_t>(im_id) + 1, kFrameStream));
  Camera camera = o.camera;
  if (o.principal_point_jitter_px > 0) {
    // Its own stream: the rest of the frame is the same with and without the jitter.
    Rng camera_rng(DeriveSeed(o.seed, static_cast<uint64_t>(scene.scene_id),
                              static_cast<uint64_t>(im_id) + 1, kCameraStream));
    const double j = o.principal_point_jitter_px;
    const double dx = camera_rng.Uniform(-j, j), dy = camera_rng.Uniform(-j, j);
    camera = Camera(o.camera.fx(), o.camera.fy(), o.camera.cx() + dx, o.camera.cy() + dy,
                    o.camera.width, o.camera.height, o.camera.depth_scale);
  }
  SynthFrame frame;
  frame.scene_id = scene.scene_id;
  frame.im_id = im_id;
  frame.camera = camera;

  std::vector<int> targets;
  for (size_t i = 0; i < scene.objects.size(); ++i)
    if (scene.objects[i].target) targets.push_back(static_cast<int>(i));

  auto instances_for = [&](const Rigid3d& cam_from_world) {
    std::vector<RenderInstance> inst;
    for (const SynthObject& obj : scene.objects)
      inst.push_back({obj.model, cam_from_world * obj.world_from_model, obj.color});
    inst.push_back({plane_model_, cam_from_world, scene.plane_color});
    return inst;
  };

  // Camera sampling with the occlusion bound, checked on a strided render first.
  const double min_visib = 1.0 - o.max_occlusion;
  Rigid3d best_pose;
  double best_score = -1;
  RenderOptions coarse_options;
  coarse_options.outputs = kRenderInstance;
  for (int attempt = 0; attempt < o.max_camera_tries; ++attempt) {
    frame.camera_tries = attempt + 1;
    const Rigid3d cam_from_world = RandomCameraPose(o, scene.center, &rng);
    if (o.max_occlusion >= 1.0 || targets.empty()) {
      best_pose = cam_from_world;
      break;
    }
    const std::vector<RenderInstance> inst = instances_for(cam_from_world);
    const Rendering coarse =
        renderer_.RenderScene(inst, camera, {cv::Rect(), kCoarseStride}, coarse_options);
    const std::vector<GtInfo> info = GtInfoImpl(renderer_, model_boxes_, inst, targets, camera,
                                                coarse.instance, kCoarseStride, cv::Mat(), nullptr);
    double worst = 1.0;
    for (const GtInfo& g : info)
      worst = std::min(worst, g.px_count_visib > 0 ? g.visib_fract : 0.0);
    if (worst > best_score) {
      best_score = worst;
      best_pose = cam_from_world;
    }
    if (worst >= std::min(1.0, min_visib + kCoarseMargin)) break;
  }
  frame.cam_from_world = best_pose;

  // Full render with random light.
  const std::vector<RenderInstance> inst = instances_for(best_pose);
  RenderOptions ro;
  ro.outputs = kRenderDepth | kRenderNormals | kRenderColor | kRenderInstance;
  RandomLight(o, &rng, &ro);
  const Rendering r = renderer_.RenderScene(inst, camera, {}, ro);
  frame.clean_depth = r.depth;

  // Plane and background textures.
  frame.rgb = r.color.clone();
  PaintTextures(o, scene, im_id, camera, r, static_cast<int>(inst.size()) - 1, best_pose.Inverse(),
                &frame.rgb);

  // Sensor model.
  frame.depth = SimulateSensorDepth(r.depth, r.normals, camera, o.noise,
                                    DeriveSeed(o.seed, scene.scene_id, im_id + 1, kDepthStream));
  DropDarkDepth(frame.rgb, o.noise, DeriveSeed(o.seed, scene.scene_id, im_id + 1, kDarkStream),
                &frame.depth);
  SimulateSensorRgb(&frame.rgb, o.noise, DeriveSeed(o.seed, scene.scene_id, im_id + 1, kRgbStream));

  // Ground truth from the noiseless render.
  frame.gt_info = ComputeGtInfo(renderer_, model_boxes_, inst, targets, camera, r.instance,
                                frame.depth, &frame.visible_masks);
  for (size_t t = 0; t < targets.size(); ++t) {
    const SynthObject& obj = scene.objects[targets[t]];
    frame.gt.push_back({obj.obj_id, inst[targets[t]].cam_from_model});
    frame.is_target.push_back(frame.gt_info[t].px_count_visib > 0 &&
                              frame.gt_info[t].visib_fract >= min_visib - 1e-9);
  }
  return frame;
}

SynthFrame Synthesizer::CompositeFrame(const SynthScene& scene, int im_id) const {
  const SynthOptions& o = options_;
  const Background& bg = backgrounds_.at(static_cast<size_t>(scene.background));
  const Camera& camera = bg.frame.camera;
  Rng rng(DeriveSeed(o.seed, static_cast<uint64_t>(scene.scene_id),
                     static_cast<uint64_t>(im_id) + 1, kFrameStream));
  SynthFrame frame;
  frame.scene_id = scene.scene_id;
  frame.im_id = im_id;
  frame.camera = camera;
  // The plane's frame: z along its normal (towards the camera), origin at the plane's point
  // nearest the camera.
  const Eigen::Vector3d n = bg.plane.n;
  const Eigen::Vector3d origin = -bg.plane.c * n;
  const Eigen::Vector3d e1 =
      (std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY())
          .cross(n)
          .normalized();
  const Eigen::Vector3d e2 = n.cross(e1);
  Eigen::Matrix3d r;
  r << e1, e2, n;
  const Rigid3d cam_from_world(r, origin);
  const Rigid3d world_from_cam = cam_from_world.Inverse();
  frame.cam_from_world = cam_from_world;

  // Each target where its footprint (16 points on its bounding circle) lies on visible, free
  // plane pixels and keeps the gap to those placed before; a target with no such place in 200
  // tries is left out of this frame.
  auto on_free_plane = [&](const Eigen::Vector3d& world) {
    const Eigen::Vector3d x = cam_from_world * world;
    if (x.z() <= 0) return false;
    const Eigen::Vector2d uv = camera.Project(x);
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) return false;
    return bg.on_plane.at<uint8_t>(v, u) != 0;
  };
  std::vector<RenderInstance> inst;
  std::vector<int> placed_obj;
  std::vector<Eigen::Vector2d> centres;
  std::vector<double> radii;
  for (const SynthObject& obj : scene.objects) {
    if (!obj.target) continue;
    const int t =
        static_cast<int>(std::find(target_models_.begin(), target_models_.end(), obj.model) -
                         target_models_.begin());
    double radius = 0;
    Rigid3d pose = RestingPose(targets_[t].mesh, targets_[t].box, o.upright, rng, &radius);
    bool ok = false;
    for (int attempt = 0; attempt < 200 && !ok; ++attempt) {
      const cv::Point& px = bg.free[rng.Index(static_cast<int>(bg.free.size()))];
      const Eigen::Vector3d x =
          camera.Backproject(px.x, px.y, bg.frame.depth.at<float>(px.y, px.x));
      const Eigen::Vector3d w = world_from_cam * x;
      const Eigen::Vector2d c(w.x(), w.y());
      ok = true;
      for (size_t k = 0; k < centres.size() && ok; ++k)
        ok = (c - centres[k]).norm() >= radius + radii[k] + o.object_gap_mm;
      for (int k = 0; k < 16 && ok; ++k) {
        const double a = 2 * M_PI * k / 16;
        ok = on_free_plane(
            Eigen::Vector3d(c.x() + radius * std::cos(a), c.y() + radius * std::sin(a), 0));
      }
      if (ok) {
        pose.translation.head<2>() = c;
        centres.push_back(c);
        radii.push_back(radius);
      }
    }
    if (!ok) continue;
    inst.push_back({obj.model, cam_from_world * pose, obj.color});
    placed_obj.push_back(obj.obj_id);
  }

  // The targets rendered alone, then into the real frame where the real scene is not in front.
  frame.rgb = bg.frame.rgb.clone();
  frame.depth = bg.frame.depth.clone();
  frame.clean_depth = bg.frame.depth.clone();
  std::vector<int> which(inst.size());
  for (size_t k = 0; k < inst.size(); ++k) which[k] = static_cast<int>(k);
  if (inst.empty()) return frame;
  RenderOptions ro;
  ro.outputs = kRenderDepth | kRenderNormals | kRenderColor | kRenderInstance;
  RandomLight(o, &rng, &ro);
  const Rendering rendered = renderer_.RenderScene(inst, camera, {}, ro);
  const cv::Mat object_depth =
      SimulateSensorDepth(rendered.depth, rendered.normals, camera, o.noise,
                          DeriveSeed(o.seed, scene.scene_id, im_id + 1, kDepthStream));
  cv::Mat object_rgb = rendered.color.clone();
  NoiseOptions rgb_noise = o.noise;
  rgb_noise.rgb_blur_sigma_px = 0;  // a blur would darken the objects' rims with the empty render
  SimulateSensorRgb(&object_rgb, rgb_noise,
                    DeriveSeed(o.seed, scene.scene_id, im_id + 1, kRgbStream));
  cv::Mat instance = rendered.instance.clone();
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      int& id = instance.at<int>(v, u);
      if (id < 0) continue;
      const float z = rendered.depth.at<float>(v, u);
      const float real = bg.frame.depth.at<float>(v, u);
      if (real > 0 && z > real + SupportPlane::Tolerance(real)) {
        id = -1;  // the real scene is in front
        continue;
      }
      frame.rgb.at<cv::Vec3b>(v, u) = object_rgb.at<cv::Vec3b>(v, u);
      frame.depth.at<float>(v, u) = object_depth.at<float>(v, u);
      frame.clean_depth.at<float>(v, u) = z;
    }
  }
  frame.gt_info = ComputeGtInfo(renderer_, model_boxes_, inst, which, camera, instance, frame.depth,
                                &frame.visible_masks);
  const double min_visib = 1.0 - o.max_occlusion;
  for (size_t k = 0; k < inst.size(); ++k) {
    frame.gt.push_back({placed_obj[k], inst[k].cam_from_model});
    frame.is_target.push_back(frame.gt_info[k].px_count_visib > 0 &&
                              frame.gt_info[k].visib_fract >= min_visib - 1e-9);
  }
  return frame;
}

void WriteSynthFrame(const fs::path& scene_dir, const SynthFrame& frame) {
  char name[64];
  std::snprintf(name, sizeof(name), "%06d.png", frame.im_id);
  WriteImage(scene_dir / "rgb" / name, frame.rgb);
  WriteImage(scene_dir / "depth" / name,
             DepthFromMillimetres(frame.depth, frame.camera.depth_scale));
  for (size_t g = 0; g < frame.visible_masks.size(); ++g) {
    std::snprintf(name, sizeof(name), "%06d_%06zu.png", frame.im_id, g);
    WriteImage(scene_dir / "mask_visib" / name, frame.visible_masks[g]);
  }
}

int Synthesizer::WriteDataset(const fs::path& out_dir) {
  const SynthOptions& o = options_;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  CASCADE_INPUT_CHECK(fs::is_directory(out_dir), out_dir.string()
                                                     << ": cannot create the output folder");
  WriteCameraJson(out_dir / "camera.json", o.camera);
  WriteModelsFolder(out_dir / "models", targets_);

  std::vector<SynthScene> scenes;
  const BopDataset layout(out_dir, "test");
  for (int s = 0; s < o.num_scenes; ++s) {
    scenes.push_back(MakeScene(s + 1));
    const fs::path dir = layout.SceneDir(s + 1);
    for (const char* sub : {"rgb", "depth", "mask_visib"}) fs::create_directories(dir / sub, ec);
    CASCADE_INPUT_CHECK(fs::is_directory(dir / "mask_visib"),
                        dir.string() << ": cannot create the scene folder");
  }

  struct Record {
    Camera camera;
    std::vector<GtInstance> gt;
    std::vector<GtInfo> info;
    std::vector<bool> is_target;
  };
  const int total = o.num_scenes * o.frames_per_scene;
  std::vector<Record> records(total);
  ProgressBar progress("synth", static_cast<size_t>(total), o.progress);
  std::exception_ptr failure;
  std::mutex failure_mutex;
#pragma omp parallel for schedule(dynamic, 1)
  for (int i = 0; i < total; ++i) {
    {
      std::lock_guard<std::mutex> lock(failure_mutex);
      if (failure) continue;
    }
    try {
      const SynthScene& scene = scenes[i / o.frames_per_scene];
      SynthFrame frame = RenderFrame(scene, i % o.frames_per_scene);
      WriteSynthFrame(layout.SceneDir(scene.scene_id), frame);
      records[i] = {frame.camera, std::move(frame.gt), std::move(frame.gt_info),
                    std::move(frame.is_target)};
      progress.Advance();
    } catch (...) {
      std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
    }
  }
  progress.Finish();
  if (failure) std::rethrow_exception(failure);

  std::vector<Target> targets;
  for (int s = 0; s < o.num_scenes; ++s) {
    std::map<int, Camera> cameras;
    std::map<int, std::vector<GtInstance>> gt;
    std::map<int, std::vector<GtInfo>> info;
    for (int f = 0; f < o.frames_per_scene; ++f) {
      Record& rec = records[s * o.frames_per_scene + f];
      cameras[f] = rec.camera;
      std::map<int, int> count;
      for (size_t g = 0; g < rec.gt.size(); ++g)
        if (rec.is_target[g]) ++count[rec.gt[g].obj_id];
      for (const auto& [obj_id, n] : count) targets.push_back({s + 1, f, obj_id, n});
      gt[f] = std::move(rec.gt);
      info[f] = std::move(rec.info);
    }
    const fs::path dir = layout.SceneDir(s + 1);
    WriteSceneCamera(dir / "scene_camera.json", cameras);
    WriteSceneGt(dir / "scene_gt.json", gt);
    WriteSceneGtInfo(dir / "scene_gt_info.json", info);
  }
  WriteTargets(out_dir / "test_targets_bop19.json", targets);
  return total;
}

}  // namespace cascade

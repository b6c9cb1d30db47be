#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>
#include <random>

#include "core/camera.h"
#include "core/errors.h"
#include "core/mesh.h"
#include "render/render.h"

namespace cascade {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Icosahedron subdivided `levels` times and projected to a sphere of `radius` (mm) about
// the origin, triangles counter-clockwise seen from outside.
Mesh MakeIcosphere(double radius, int levels) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  SubdividedIcosahedron(levels, &v, &f);
  Mesh mesh;
  for (const auto& x : v) {
    mesh.vertices.push_back((x * radius).cast<float>());
    mesh.normals.push_back(x.cast<float>());
    // A colour that varies over the surface, for the colour comparisons.
    mesh.colors.push_back(Eigen::Vector3f(0.5f + 0.5f * static_cast<float>(x.x()),
                                          0.5f + 0.5f * static_cast<float>(x.y()),
                                          0.5f + 0.5f * static_cast<float>(x.z())));
  }
  mesh.triangles = f;
  return mesh;
}

// Axis-aligned box of the given side lengths centred at the origin.
Mesh MakeBox(const Eigen::Vector3d& size) {
  Mesh mesh;
  const Eigen::Vector3d h = size / 2;
  for (int i = 0; i < 8; ++i)
    mesh.vertices.push_back(Eigen::Vector3f(static_cast<float>((i & 1) ? h.x() : -h.x()),
                                            static_cast<float>((i & 2) ? h.y() : -h.y()),
                                            static_cast<float>((i & 4) ? h.z() : -h.z())));
  // Two triangles per face, counter-clockwise from outside.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    mesh.triangles.push_back({q[0], q[1], q[2]});
    mesh.triangles.push_back({q[0], q[2], q[3]});
  }
  return mesh;
}

// A square of side `size` in the model's z = 0 plane, subdivided n x n, normal +z.
Mesh MakePlane(double size, int n) {
  Mesh mesh;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i)
      mesh.vertices.push_back(Eigen::Vector3f(static_cast<float>(size * (i / double(n) - 0.5)),
                                              static_cast<float>(size * (j / double(n) - 0.5)),
                                              0.0f));
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      mesh.triangles.push_back({a, b, d});
      mesh.triangles.push_back({a, d, c});
    }
  mesh.ComputeVertexNormals();
  return mesh;
}

// An irregular closed mesh (a sphere with bumps), for the exactness comparisons.
Mesh MakeBumpy() {
  Mesh mesh = MakeIcosphere(40.0, 4);
  for (auto& x : mesh.vertices) {
    const Eigen::Vector3f d = x.normalized();
    const float bump = 1.0f + 0.15f * std::sin(5.0f * d.x()) * std::cos(4.0f * d.y() + d.z());
    x = d * 40.0f * bump;
  }
  mesh.ComputeVertexNormals();
  return mesh;
}

Rigid3d Pose(const Eigen::Vector3d& axis_angle, const Eigen::Vector3d& t) {
  const double angle = axis_angle.norm();
  const Eigen::Matrix3d r =
      angle > 0 ? Eigen::AngleAxisd(angle, axis_angle / angle).toRotationMatrix()
                : Eigen::Matrix3d::Identity();
  return Rigid3d(r, t);
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / kPi;
}

bool SameImage(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  if (a.empty()) return true;
  const size_t row_bytes = a.cols * a.elemSize();
  for (int r = 0; r < a.rows; ++r)
    if (std::memcmp(a.ptr(r), b.ptr(r), row_bytes) != 0) return false;
  return true;
}

// The pixels of `full` that region (roi, stride) selects.
cv::Mat Subsample(const cv::Mat& full, const cv::Rect& roi, int stride) {
  const int cols = (roi.width + stride - 1) / stride, rows = (roi.height + stride - 1) / stride;
  cv::Mat out(rows, cols, full.type());
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i)
      std::memcpy(out.ptr(j, i), full.ptr(roi.y + j * stride, roi.x + i * stride),
                  full.elemSize());
  return out;
}

void ExpectSameRendering(const Rendering& a, const Rendering& b, const std::string& what) {
  EXPECT_TRUE(SameImage(a.depth, b.depth)) << what << ": depth differs";
  EXPECT_TRUE(SameImage(a.normals, b.normals)) << what << ": normals differ";
  EXPECT_TRUE(SameImage(a.mask, b.mask)) << what << ": mask differs";
  EXPECT_TRUE(SameImage(a.color, b.color)) << what << ": colour differs";
  EXPECT_TRUE(SameImage(a.instance, b.instance)) << what << ": instance differs";
}

TEST(Renderer, SphereDepthAndNormalsMatchAnalytic) {
  const double radius = 50.0;
  Renderer renderer;
  const int id = renderer.AddMesh(MakeIcosphere(radius, 6));
  const Camera camera = Camera::KinectV1();
  const Eigen::Vector3d center(15.0, -10.0, 600.0);
  // The pose's rotation must not matter for a sphere; use a non-trivial one.
  const Rigid3d pose = Pose(Eigen::Vector3d(0.3, -0.7, 0.2), center);
  RenderOptions options;
  options.outputs = kRenderAll;
  const Rendering r = renderer.Render(id, pose, camera, {}, options);
  ASSERT_EQ(r.depth.size(), cv::Size(640, 480));
  int checked = 0, analytic_hits = 0, rendered_hits = 0;
  double max_depth_err = 0, max_normal_err = 0, max_face_err = 0;
  options.smooth_normals = false;
  const Rendering flat = renderer.Render(id, pose, camera, {}, options);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d d((u - camera.cx()) / camera.fx(), (v - camera.cy()) / camera.fy(),
                              1.0);
      const double b = d.dot(center), c = center.squaredNorm() - radius * radius;
      const double disc = b * b - d.squaredNorm() * c;
      const bool hit = r.mask.at<uchar>(v, u) == 255;
      rendered_hits += hit;
      if (disc <= 0) continue;
      ++analytic_hits;
      const double t = (b - std::sqrt(disc)) / d.squaredNorm();
      const Eigen::Vector3d normal = (t * d - center) / radius;
      // Away from the silhouette, where the faceting error of depth is bounded.
      if (AngleDeg(normal, -d) > 70.0) continue;
      ASSERT_TRUE(hit) << u << "," << v;
      ++checked;
      max_depth_err = std::max(max_depth_err, std::abs(r.depth.at<float>(v, u) - t));
      const cv::Vec3f n = r.normals.at<cv::Vec3f>(v, u);
      max_normal_err = std::max(max_normal_err, AngleDeg(Eigen::Vector3d(n[0], n[1], n[2]), normal));
      const cv::Vec3f nf = flat.normals.at<cv::Vec3f>(v, u);
      max_face_err = std::max(max_face_err, AngleDeg(Eigen::Vector3d(nf[0], nf[1], nf[2]), normal));
      EXPECT_NEAR(cv::norm(n), 1.0, 1e-5);
      EXPECT_EQ(r.instance.at<int>(v, u), 0);
    }
  }
  EXPECT_GT(checked, 5500);  // of ~7100 pixels on the sphere
  EXPECT_LT(max_depth_err, 0.5);
  EXPECT_LT(max_normal_err, 1.0);
  EXPECT_LT(max_face_err, 2.0);  // facets of a 6-times subdivided icosahedron
  EXPECT_NEAR(rendered_hits, analytic_hits, 0.01 * analytic_hits);
  EXPECT_EQ(r.HitCount(), rendered_hits);
  // Background is 0 / -1.
  EXPECT_EQ(r.depth.at<float>(0, 0), 0.0f);
  EXPECT_EQ(r.instance.at<int>(0, 0), -1);
  EXPECT_EQ(r.color.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
}

TEST(Renderer, PlaneDepthAndNormalsMatchAnalytic) {
  Renderer renderer;
  const int id = renderer.AddMesh(MakePlane(4000.0, 8));
  const Camera camera = Camera::KinectV1();
  for (const double tilt_deg : {0.0, 35.0, -60.0}) {
    const double tilt = tilt_deg * kPi / 180.0;
    const Eigen::Vector3d p0(30.0, -20.0, 800.0);
    // Model +z points towards the camera-ish (flipped plane), tilted about an oblique axis.
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(tilt, Eigen::Vector3d(1, 0.5, 0).normalized()).toRotationMatrix() *
        Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
    const Rigid3d pose(r, p0);
    const Eigen::Vector3d n = r.col(2);
    const Rendering out = renderer.Render(id, pose, camera);
    int checked = 0;
    double max_depth_err = 0, max_normal_err = 0;
    for (int v = 0; v < camera.height; v += 3) {
      for (int u = 0; u < camera.width; u += 3) {
        const Eigen::Vector3d d((u - camera.cx()) / camera.fx(),
                                (v - camera.cy()) / camera.fy(), 1.0);
        const double t = n.dot(p0) / n.dot(d);
        // Only where the analytic ray meets the plane's square well inside its edges.
        const Eigen::Vector3d local = r.transpose() * (t * d - p0);
        if (t <= 0 || local.cwiseAbs().maxCoeff() > 1900.0) continue;
        ASSERT_EQ(out.mask.at<uchar>(v, u), 255) << tilt_deg << " " << u << "," << v;
        ++checked;
        max_depth_err = std::max(max_depth_err, std::abs(out.depth.at<float>(v, u) - t));
        const cv::Vec3f m = out.normals.at<cv::Vec3f>(v, u);
        const Eigen::Vector3d expected = n.dot(d) < 0 ? n : Eigen::Vector3d(-n);
        max_normal_err =
            std::max(max_normal_err, AngleDeg(Eigen::Vector3d(m[0], m[1], m[2]), expected));
      }
    }
    EXPECT_GT(checked, 20000);
    EXPECT_LT(max_depth_err, 0.5) << "tilt " << tilt_deg;
    EXPECT_LT(max_normal_err, 1.0) << "tilt " << tilt_deg;
  }
}

TEST(Renderer, CubeSilhouetteAreaMatchesProjection) {
  Renderer renderer;
  const Mesh cube = MakeBox(Eigen::Vector3d(60, 60, 60));
  const int id = renderer.AddMesh(cube);
  const Camera camera = Camera::KinectV1();
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 5; ++trial) {
    const Rigid3d pose = Pose(Eigen::Vector3d(n(rng), n(rng), n(rng)),
                              Eigen::Vector3d(40 * n(rng), 40 * n(rng), 450 + 50 * n(rng)));
    RenderOptions options;
    options.outputs = kRenderMask;
    const Rendering out = renderer.Render(id, pose, camera, {}, options);
    std::vector<cv::Point2f> corners;
    for (const auto& x : cube.vertices) {
      const Eigen::Vector2d uv = camera.Project(pose * x.cast<double>());
      corners.emplace_back(static_cast<float>(uv.x()), static_cast<float>(uv.y()));
    }
    std::vector<cv::Point2f> hull;
    cv::convexHull(corners, hull);
    const double area = cv::contourArea(hull);
    EXPECT_GT(area, 5000);
    EXPECT_NEAR(out.HitCount(), area, 0.015 * area) << "trial " << trial;
    // The projected box of the vertices contains the mask.
    const cv::Rect box = ProjectedBox(cube, pose, camera);
    const cv::Rect mask_box = cv::boundingRect(out.mask);
    EXPECT_EQ((mask_box & box), mask_box);
    EXPECT_LE(std::abs(mask_box.width - box.width), 2);
    EXPECT_LE(std::abs(mask_box.height - box.height), 2);
  }
}

TEST(Renderer, RoiAndStrideEqualFullRender) {
  Renderer renderer;
  const int id = renderer.AddMesh(MakeBumpy());
  const Camera camera = Camera::KinectV1();
  RenderOptions options;
  options.outputs = kRenderAll;
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 4; ++trial) {
    const Rigid3d pose = Pose(Eigen::Vector3d(n(rng), n(rng), n(rng)),
                              Eigen::Vector3d(20 * n(rng), 20 * n(rng), 350 + 30 * trial));
    options.smooth_normals = trial % 2 == 0;
    const Rendering full = renderer.Render(id, pose, camera, {}, options);
    ASSERT_GT(full.HitCount(), 1000);
    const cv::Rect box = ProjectedBox(MakeBumpy(), pose, camera);
    const std::vector<RenderRegion> regions = {
        {cv::Rect(box.x - 3, box.y - 5, 108, 108), 1},
        {cv::Rect(box.x + 1, box.y + 2, 97, 61), 1},
        {cv::Rect(box.x - 2, box.y - 1, 121, 117), 2},
        {cv::Rect(box.x + 3, box.y, 100, 101), 3},
        {cv::Rect(), 2},
        {cv::Rect(), 5},
        {cv::Rect(-20, -30, 700, 300), 1},  // partly outside: clipped
        {cv::Rect(601, 451, 70, 70), 4},
    };
    for (const RenderRegion& region : regions) {
      const Rendering part = renderer.Render(id, pose, camera, region, options);
      const cv::Rect roi = region.Resolve(camera);
      ASSERT_EQ(part.roi, roi);
      ASSERT_EQ(part.depth.size(), region.OutputSize(camera));
      Rendering expected;
      expected.depth = Subsample(full.depth, roi, region.stride);
      expected.normals = Subsample(full.normals, roi, region.stride);
      expected.mask = Subsample(full.mask, roi, region.stride);
      expected.color = Subsample(full.color, roi, region.stride);
      expected.instance = Subsample(full.instance, roi, region.stride);
      std::ostringstream what;
      what << "trial " << trial << " roi " << region.roi << " stride " << region.stride;
      ExpectSameRendering(part, expected, what.str());
    }
  }
  // Sizes of clipped and strided regions.
  const RenderRegion region{cv::Rect(600, 470, 100, 100), 3};
  EXPECT_EQ(region.Resolve(camera), cv::Rect(600, 470, 40, 10));
  EXPECT_EQ(region.OutputSize(camera), cv::Size(14, 4));
}

TEST(Renderer, BatchAndConcurrentRendersAgree) {
  Renderer renderer;
  const int id = renderer.AddMesh(MakeBumpy());
  const Camera camera = Camera::KinectV1();
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 1);
  std::vector<Rigid3d> poses;
  for (int i = 0; i < 24; ++i)
    poses.push_back(Pose(Eigen::Vector3d(n(rng), n(rng), n(rng)),
                         Eigen::Vector3d(10 * n(rng), 10 * n(rng), 500 + 10 * n(rng))));
  const RenderRegion region{cv::Rect(270, 190, 108, 108), 1};
  RenderOptions options;
  options.outputs = kRenderAll;
  const std::vector<Rendering> batch = renderer.RenderBatch(id, poses, camera, region, options);
  ASSERT_EQ(batch.size(), poses.size());
  std::vector<Rendering> concurrent(poses.size());
#pragma omp parallel for num_threads(4) schedule(static, 1)
  for (int i = 0; i < static_cast<int>(poses.size()); ++i)
    concurrent[i] = renderer.Render(id, poses[i], camera, region, options);
  Rendering reused;
  for (size_t i = 0; i < poses.size(); ++i) {
    const Rendering single = renderer.Render(id, poses[i], camera, region, options);
    EXPECT_GT(single.HitCount(), 500);
    ExpectSameRendering(batch[i], single, "batch " + std::to_string(i));
    ExpectSameRendering(concurrent[i], single, "concurrent " + std::to_string(i));
    renderer.RenderInto(id, poses[i], camera, region, options, reused);
    ExpectSameRendering(reused, single, "reused " + std::to_string(i));
  }
  EXPECT_TRUE(renderer.RenderBatch(id, {}, camera, region, options).empty());
  // Reused batch output: same pixels after rendering other poses into it first.
  std::vector<Rendering> reused_batch;
  std::vector<Rigid3d> reversed(poses.rbegin(), poses.rend());
  renderer.RenderBatchInto(id, reversed, camera, region, options, reused_batch);
  renderer.RenderBatchInto(id, poses, camera, region, options, reused_batch);
  ASSERT_EQ(reused_batch.size(), poses.size());
  for (size_t i = 0; i < poses.size(); ++i)
    ExpectSameRendering(reused_batch[i], batch[i], "reused batch " + std::to_string(i));
}

TEST(Renderer, SceneNearerObjectWins) {
  Renderer renderer;
  const int sphere = renderer.AddMesh(MakeIcosphere(50.0, 4));
  const int cube = renderer.AddMesh(MakeBox(Eigen::Vector3d(50, 50, 50)));
  const Camera camera = Camera::KinectV1();
  const Rigid3d sphere_pose = Pose(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 600));
  const Rigid3d cube_pose =
      Pose(Eigen::Vector3d(0.4, 0.3, 0.1), Eigen::Vector3d(30, 10, 500));
  RenderOptions options;
  options.outputs = kRenderAll;
  std::vector<RenderInstance> instances(2);
  instances[0].model = sphere;
  instances[0].cam_from_model = sphere_pose;
  instances[1].model = cube;
  instances[1].cam_from_model = cube_pose;
  instances[1].color = Eigen::Vector3d(1.0, 0.0, 0.0);
  const Rendering scene = renderer.RenderScene(instances, camera, {}, options);
  const Rendering rs = renderer.Render(sphere, sphere_pose, camera, {}, options);
  const Rendering rc = renderer.Render(cube, cube_pose, camera, {}, options);
  int both = 0, only_sphere = 0, only_cube = 0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const bool hs = rs.mask.at<uchar>(v, u) != 0, hc = rc.mask.at<uchar>(v, u) != 0;
      const int inst = scene.instance.at<int>(v, u);
      const float z = scene.depth.at<float>(v, u);
      if (hc) {
        // The cube is in front wherever it is seen (occluded sphere pixels included).
        ASSERT_EQ(inst, 1) << u << "," << v;
        ASSERT_NEAR(z, rc.depth.at<float>(v, u), 0.01);
        both += hs;
        only_cube += !hs;
        const cv::Vec3b c = scene.color.at<cv::Vec3b>(v, u);
        ASSERT_EQ(c[0], 0);
        ASSERT_EQ(c[1], 0);
        ASSERT_GT(c[2], 0);
      } else if (hs) {
        ASSERT_EQ(inst, 0) << u << "," << v;
        ASSERT_NEAR(z, rs.depth.at<float>(v, u), 0.01);
        const cv::Vec3f a = scene.normals.at<cv::Vec3f>(v, u), b = rs.normals.at<cv::Vec3f>(v, u);
        ASSERT_LT(cv::norm(a - b), 1e-4);
        ++only_sphere;
      } else {
        ASSERT_EQ(inst, -1);
        ASSERT_EQ(z, 0.0f);
        ASSERT_EQ(scene.mask.at<uchar>(v, u), 0);
      }
    }
  }
  EXPECT_GT(both, 1000);  // the objects really overlap
  EXPECT_GT(only_sphere, 1000);
  EXPECT_GT(only_cube, 100);

  // A region of the scene equals the full scene's pixels.
  const RenderRegion region{cv::Rect(250, 180, 108, 108), 2};
  const Rendering part = renderer.RenderScene(instances, camera, region, options);
  const cv::Rect roi = region.Resolve(camera);
  EXPECT_TRUE(SameImage(part.instance, Subsample(scene.instance, roi, 2)));
  EXPECT_TRUE(SameImage(part.depth, Subsample(scene.depth, roi, 2)));

  // Fifteen objects in a row: each pixel's id is the object whose own render is nearest there.
  std::vector<RenderInstance> many;
  for (int i = 0; i < 15; ++i) {
    RenderInstance inst;
    inst.model = i % 2 ? cube : sphere;
    inst.cam_from_model = Pose(Eigen::Vector3d(0.1 * i, 0.2, 0),
                               Eigen::Vector3d(-280 + 40 * i, 20 * std::sin(i), 700 - 10 * i));
    many.push_back(inst);
  }
  options.outputs = kRenderDepth | kRenderInstance;
  const Rendering crowd = renderer.RenderScene(many, camera, {}, options);
  cv::Mat nearest(camera.height, camera.width, CV_32F, cv::Scalar(0));
  cv::Mat nearest_id(camera.height, camera.width, CV_32S, cv::Scalar(-1));
  for (int i = 0; i < 15; ++i) {
    const Rendering one = renderer.Render(many[i].model, many[i].cam_from_model, camera, {}, options);
    for (int v = 0; v < camera.height; ++v)
      for (int u = 0; u < camera.width; ++u) {
        const float z = one.depth.at<float>(v, u);
        if (z > 0 && (nearest.at<float>(v, u) == 0 || z < nearest.at<float>(v, u))) {
          nearest.at<float>(v, u) = z;
          nearest_id.at<int>(v, u) = i;
        }
      }
  }
  int mismatched = 0;
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u)
      mismatched += crowd.instance.at<int>(v, u) != nearest_id.at<int>(v, u);
  EXPECT_LT(mismatched, 20);  // allow for ties at touching silhouettes
  EXPECT_GT(cv::countNonZero(crowd.instance >= 0), 10000);
}

TEST(Renderer, ColourShading) {
  Renderer renderer;
  Mesh sphere = MakeIcosphere(50.0, 4);
  sphere.colors.clear();
  const int id = renderer.AddMesh(sphere);
  const Camera camera = Camera::KinectV1();
  RenderOptions options;
  options.outputs = kRenderColor | kRenderNormals;
  options.default_color = Eigen::Vector3d(0.2, 0.4, 0.8);
  // The pixel looking at the sphere's centre sees a normal pointing at the camera, lit fully.
  const Eigen::Vector3d center = camera.Backproject(320, 240, 600);
  const Rendering r = renderer.Render(id, Pose(Eigen::Vector3d::Zero(), center), camera, {},
                                      options);
  const cv::Vec3b c = r.color.at<cv::Vec3b>(240, 320);
  EXPECT_NEAR(c[0], 0.8 * 255, 1.5);
  EXPECT_NEAR(c[1], 0.4 * 255, 1.5);
  EXPECT_NEAR(c[2], 0.2 * 255, 1.5);
  EXPECT_TRUE(r.depth.empty());
  EXPECT_TRUE(r.mask.empty());
  // Light from the side: the lit side is brighter than the other.
  options.light_direction_cam = Eigen::Vector3d(1, 0, -0.2);
  const Rendering side = renderer.Render(id, Pose(Eigen::Vector3d::Zero(), center), camera, {},
                                         options);
  const int left = side.color.at<cv::Vec3b>(240, 320 - 35)[0];
  const int right = side.color.at<cv::Vec3b>(240, 320 + 35)[0];
  EXPECT_GT(right, left + 50);
  EXPECT_NEAR(left, 0.8 * 255 * 0.3, 20);  // ambient only on the dark side
}

TEST(RenderOptions, CheckRejectsBadValues) {
  EXPECT_NO_THROW(RenderOptions().Check());
  RenderOptions o;
  o.ambient = -0.1;
  EXPECT_THROW(o.Check(), InputError);
  try {
    o.Check();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ambient"), std::string::npos);
  }
  o = RenderOptions();
  o.diffuse = 1.5;
  EXPECT_THROW(o.Check(), InputError);
  o = RenderOptions();
  o.light_direction_cam = Eigen::Vector3d::Zero();
  EXPECT_THROW(o.Check(), InputError);
  o = RenderOptions();
  o.default_color = Eigen::Vector3d(0.5, 2.0, 0.5);
  EXPECT_THROW(o.Check(), InputError);

  Renderer renderer;
  EXPECT_THROW(renderer.AddMesh(Mesh()), InputError);
  const int id = renderer.AddMesh(MakeBox(Eigen::Vector3d(10, 10, 10)));
  const Camera camera = Camera::KinectV1();
  const Rigid3d pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 300));
  EXPECT_THROW(renderer.Render(id + 1, pose, camera), InputError);
  EXPECT_THROW(renderer.Render(id, pose, camera, RenderRegion{cv::Rect(), 0}), InputError);
  o = RenderOptions();
  o.ambient = 2.0;
  EXPECT_THROW(renderer.Render(id, pose, camera, {}, o), InputError);
  EXPECT_THROW(renderer.RenderBatch(id, {pose}, camera, {}, o), InputError);
  EXPECT_EQ(renderer.NumModels(), 1);
  EXPECT_TRUE(renderer.PacketSize() == 8 || renderer.PacketSize() == 16);
}

TEST(Renderer, BehindCameraAndOutsideGiveEmptyRenders) {
  Renderer renderer;
  const Mesh box = MakeBox(Eigen::Vector3d(40, 40, 40));
  const int id = renderer.AddMesh(box);
  const Camera camera = Camera::KinectV1();
  const Rigid3d behind(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -300));
  EXPECT_EQ(renderer.Render(id, behind, camera).HitCount(), 0);
  EXPECT_TRUE(ProjectedBox(box, behind, camera).empty());
  const Rigid3d aside(Eigen::Matrix3d::Identity(), Eigen::Vector3d(2000, 0, 300));
  EXPECT_EQ(renderer.Render(id, aside, camera).HitCount(), 0);
  EXPECT_TRUE(ProjectedBox(box, aside, camera).empty());
  // A region fully outside the image renders nothing, with empty images.
  const Rendering none =
      renderer.Render(id, aside, camera, RenderRegion{cv::Rect(700, 10, 20, 20), 1});
  EXPECT_EQ(none.depth.total(), 0u);
}

TEST(DrawPoseContour, DrawsOnTheSilhouette) {
  Renderer renderer;
  const int id = renderer.AddMesh(MakeIcosphere(50.0, 4));
  const Camera camera = Camera::KinectV1();
  const Rigid3d pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 600));
  cv::Mat image(camera.height, camera.width, CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Rect box =
      DrawPoseContour(image, renderer, id, pose, camera, cv::Scalar(0, 255, 0), "sphere");
  RenderOptions options;
  options.outputs = kRenderMask;
  const cv::Mat mask = renderer.Render(id, pose, camera, {}, options).mask;
  EXPECT_EQ(box, cv::boundingRect(mask));
  // Green on the silhouette's edge, nothing in the middle of the object or far away.
  cv::Mat green;
  cv::inRange(image, cv::Scalar(0, 100, 0), cv::Scalar(60, 255, 60), green);
  cv::Mat edge;
  cv::morphologyEx(mask, edge, cv::MORPH_GRADIENT, cv::Mat::ones(3, 3, CV_8U));
  EXPECT_GT(cv::countNonZero(green & edge), 0.8 * cv::countNonZero(edge));
  EXPECT_EQ(image.at<cv::Vec3b>(242, 325), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(image.at<cv::Vec3b>(470, 630), cv::Vec3b(0, 0, 0));
  // The label lies near the box.
  cv::Mat any;
  cv::cvtColor(image, any, cv::COLOR_BGR2GRAY);
  const cv::Rect drawn = cv::boundingRect(any);
  EXPECT_LT(box.y - drawn.y, 30);
  EXPECT_GT(box.y - drawn.y, 5);
  cv::Mat wrong(10, 10, CV_8UC3);
  EXPECT_THROW(DrawPoseContour(wrong, renderer, id, pose, camera, cv::Scalar(0, 255, 0), ""),
               InputError);
}

}  // namespace
}  // namespace cascade

#include "core/image_ops.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/camera.h"
#include "core/errors.h"

namespace cascade {
namespace {

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / M_PI;
}

// Depth image of the plane n . x = d seen by `camera`.
cv::Mat PlaneDepth(const Camera& camera, const Eigen::Vector3d& n, double d) {
  cv::Mat depth(camera.height, camera.width, CV_32F);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d ray((u - camera.cx()) / camera.fx(), (v - camera.cy()) / camera.fy(),
                                1);
      depth.at<float>(v, u) = static_cast<float>(d / n.dot(ray));
    }
  }
  return depth;
}

TEST(ImageOps, OptionsCheck) {
  EXPECT_NO_THROW(NormalEstimationOptions().Check());
  EXPECT_NO_THROW(GradientOptions().Check());
  NormalEstimationOptions n;
  n.radius = 0;
  EXPECT_THROW(n.Check(), InputError);
  GradientOptions g;
  g.blur_size = 4;
  try {
    g.Check();
    FAIL() << "blur_size 4 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("blur_size"), std::string::npos);
  }
}

TEST(ImageOps, NormalsOfATiltedPlane) {
  const Camera camera(570, 570, 80, 60, 160, 120);
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.4, -1.0).normalized();  // faces the camera
  const cv::Mat depth = PlaneDepth(camera, n, n.dot(Eigen::Vector3d(0, 0, 600)));
  const cv::Mat normals = EstimateNormals(depth, camera);
  double worst = 0;
  int valid = 0;
  for (int v = 2; v < camera.height - 2; v += 3) {
    for (int u = 2; u < camera.width - 2; u += 3) {
      const cv::Vec3f e = normals.at<cv::Vec3f>(v, u);
      ASSERT_GT(cv::norm(e), 0.5) << u << "," << v;
      worst = std::max(worst, AngleDeg({e[0], e[1], e[2]}, n));
      ++valid;
    }
  }
  EXPECT_GT(valid, 1000);
  EXPECT_LT(worst, 1.0);
}

TEST(ImageOps, NormalsOfASphere) {
  const Camera camera(570, 570, 64, 64, 128, 128);
  const Eigen::Vector3d c(0, 0, 500);
  const double r = 50;
  cv::Mat depth(128, 128, CV_32F, cv::Scalar(0));
  for (int v = 0; v < 128; ++v) {
    for (int u = 0; u < 128; ++u) {
      const Eigen::Vector3d ray =
          Eigen::Vector3d((u - camera.cx()) / camera.fx(), (v - camera.cy()) / camera.fy(), 1)
              .normalized();
      const double b = ray.dot(c), disc = b * b - (c.squaredNorm() - r * r);
      if (disc < 0) continue;
      const double t = b - std::sqrt(disc);
      depth.at<float>(v, u) = static_cast<float>(t * ray.z());
    }
  }
  const cv::Mat normals = EstimateNormals(depth, camera);
  const cv::Mat bins = QuantizeNormals(normals);
  int checked = 0;
  double worst = 0;
  int bins_seen = 0;
  std::array<int, 8> per_bin{};
  for (int v = 0; v < 128; ++v) {
    for (int u = 0; u < 128; ++u) {
      const float z = depth.at<float>(v, u);
      if (!(z > 0)) continue;
      const Eigen::Vector3d p = camera.Backproject(u, v, z);
      if (std::hypot(u - 64.0, v - 64.0) > 40) continue;  // away from the rim
      const cv::Vec3f e = normals.at<cv::Vec3f>(v, u);
      ASSERT_GT(cv::norm(e), 0.5);
      worst = std::max(worst, AngleDeg({e[0], e[1], e[2]}, p - c));
      ++checked;
      if (std::hypot(u - 64.0, v - 64.0) > 10) ++per_bin[bins.at<uint8_t>(v, u)];
    }
  }
  for (int count : per_bin) bins_seen += count > 0;
  EXPECT_GT(checked, 3000);
  EXPECT_LT(worst, 3.0);
  EXPECT_EQ(bins_seen, 8);                         // a sphere shows every orientation
  EXPECT_EQ(bins.at<uint8_t>(0, 0), kInvalidBin);  // background
}

TEST(ImageOps, NormalsIgnoreADepthDiscontinuity) {
  // Two fronto-parallel planes at 500 and 700 mm side by side: the guard keeps the normals
  // next to the step fronto-parallel.
  const Camera camera(570, 570, 32, 32, 64, 64);
  cv::Mat depth(64, 64, CV_32F, cv::Scalar(500));
  depth(cv::Rect(32, 0, 32, 64)).setTo(700);
  const cv::Mat normals = EstimateNormals(depth, camera);
  for (int u : {30, 31, 32, 33}) {
    const cv::Vec3f e = normals.at<cv::Vec3f>(20, u);
    const Eigen::Vector3d p = camera.Backproject(u, 20, depth.at<float>(20, u));
    // A fronto-parallel plane's normal is (0, 0, -1).
    EXPECT_LT(AngleDeg({e[0], e[1], e[2]}, {0, 0, -1}), 0.5) << "u = " << u << " p " << p.x();
  }
}

// The box-filter path of EstimateNormals (clean neighbourhoods) gives the per-pixel guarded fit:
// a reference fit written out here, on a slanted, curved surface with holes, steps and borders.
TEST(ImageOps, NormalsMatchTheGuardedFitEverywhere) {
  const Camera camera = Camera::KinectV1();
  cv::Mat depth(120, 160, CV_32F);
  cv::RNG rng(3);
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) {
      float z = 800.0f + 0.8f * u + 0.3f * v + 0.004f * (u - 80) * (u - 80);
      if (u > 100) z += 60.0f;                     // a step beyond the guard
      if (v > 70 && v < 75) z += 12.0f;            // a ridge within the guard
      z += static_cast<float>(rng.gaussian(0.5));  // sensor noise
      if ((u * 7 + v * 13) % 53 == 0 || (u > 40 && u < 46 && v > 20 && v < 30)) z = 0;  // holes
      depth.at<float>(v, u) = z;
    }
  NormalEstimationOptions options;
  const cv::Mat normals = EstimateNormals(depth, camera, options);
  const int r = options.radius;
  int compared = 0;
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) {
      const float z0 = depth.at<float>(v, u);
      const cv::Vec3f got = normals.at<cv::Vec3f>(v, u);
      if (!(z0 > 0)) {
        EXPECT_EQ(got, cv::Vec3f(0, 0, 0));
        continue;
      }
      double n = 0, su = 0, sv = 0, sz = 0, suu = 0, svv = 0, suv = 0, suz = 0, svz = 0;
      for (int y = std::max(0, v - r); y <= std::min(depth.rows - 1, v + r); ++y)
        for (int x = std::max(0, u - r); x <= std::min(depth.cols - 1, u + r); ++x) {
          const float z = depth.at<float>(y, x);
          if (!(z > 0) || std::abs(z - z0) > options.max_depth_difference) continue;
          const double du = x - u, dv = y - v, dz = z - z0;
          n += 1, su += du, sv += dv, sz += dz, suu += du * du, svv += dv * dv, suv += du * dv;
          suz += du * dz, svz += dv * dz;
        }
      if (n < options.min_valid) continue;
      const double cuu = suu - su * su / n, cvv = svv - sv * sv / n, cuv = suv - su * sv / n;
      const double cuz = suz - su * sz / n, cvz = svz - sv * sz / n;
      const double det = cuu * cvv - cuv * cuv;
      const double a = (cuz * cvv - cvz * cuv) / det, b = (cvz * cuu - cuz * cuv) / det;
      const double z = z0 + (sz - a * su - b * sv) / n;
      const double xu = u - camera.cx(), yv = v - camera.cy();
      const Eigen::Vector3d tu((z + xu * a) / camera.fx(), yv * a / camera.fy(), a);
      const Eigen::Vector3d tv(xu * b / camera.fx(), (z + yv * b) / camera.fy(), b);
      Eigen::Vector3d expected = tu.cross(tv).normalized();
      if (expected.dot(Eigen::Vector3d(xu / camera.fx(), yv / camera.fy(), 1)) > 0)
        expected = -expected;
      const Eigen::Vector3d g(got[0], got[1], got[2]);
      ASSERT_GT(g.dot(expected), 1 - 1e-5) << "at " << u << "," << v;
      ++compared;
    }
  EXPECT_GT(compared, 15000);
}

TEST(ImageOps, NormalQuantisationBins) {
  EXPECT_EQ(QuantizeNormal(0, 0, 0), kInvalidBin);
  for (int k = 0; k < 8; ++k) {
    const double a = (k + 0.5) * M_PI / 4;  // centre of sector k
    EXPECT_EQ(QuantizeNormal(static_cast<float>(0.5 * std::cos(a)),
                             static_cast<float>(0.5 * std::sin(a)), -0.8f),
              k);
  }
}

// Each normal is turned by the smallest rotation taking its pixel's ray onto the optical axis:
// unchanged at the principal point, the ray's own reverse becomes -z, lengths are kept and zero
// normals (none) stay zero.
TEST(ImageOps, NormalsTurnedWithTheirViewingRays) {
  const Camera camera = Camera::KinectV1();
  cv::Mat normals(camera.height, camera.width, CV_32FC3, cv::Scalar::all(0));
  cv::RNG rng(4);
  for (int v = 0; v < normals.rows; ++v)
    for (int u = 0; u < normals.cols; ++u) {
      if ((u + v) % 7 == 0) continue;  // no normal
      Eigen::Vector3f n(rng.uniform(-1.f, 1.f), rng.uniform(-1.f, 1.f), rng.uniform(-1.f, 0.f));
      n.normalize();
      normals.at<cv::Vec3f>(v, u) = cv::Vec3f(n.x(), n.y(), n.z());
    }
  const int cu = static_cast<int>(camera.cx()), cv_ = static_cast<int>(camera.cy());
  const Eigen::Vector3d ray_c((cu - camera.cx()) / camera.fx(), (cv_ - camera.cy()) / camera.fy(),
                              1);
  // The reverse of the ray at a corner pixel.
  const Eigen::Vector3d corner =
      -Eigen::Vector3d((5 - camera.cx()) / camera.fx(), (470 - camera.cy()) / camera.fy(), 1)
           .normalized();
  normals.at<cv::Vec3f>(470, 5) = cv::Vec3f(corner.x(), corner.y(), corner.z());
  cv::Mat turned = normals.clone();
  TurnNormalsToRays(camera, &turned);
  int checked = 0;
  for (int v = 0; v < normals.rows; v += 13)
    for (int u = 0; u < normals.cols; u += 11) {
      const cv::Vec3f a = normals.at<cv::Vec3f>(v, u), b = turned.at<cv::Vec3f>(v, u);
      if (a == cv::Vec3f(0, 0, 0)) {
        EXPECT_EQ(b, cv::Vec3f(0, 0, 0));
        continue;
      }
      const Eigen::Vector3d ray((u - camera.cx()) / camera.fx(), (v - camera.cy()) / camera.fy(),
                                1);
      const Eigen::Vector3d expected =
          Eigen::Quaterniond::FromTwoVectors(ray, Eigen::Vector3d::UnitZ()) *
          Eigen::Vector3d(a[0], a[1], a[2]);
      EXPECT_LT(AngleDeg(Eigen::Vector3d(b[0], b[1], b[2]), expected), 0.01) << u << "," << v;
      EXPECT_NEAR(cv::norm(b), 1.0, 1e-5);
      ++checked;
    }
  EXPECT_GT(checked, 1500);
  const cv::Vec3f c = turned.at<cv::Vec3f>(470, 5);
  EXPECT_LT(AngleDeg(Eigen::Vector3d(c[0], c[1], c[2]), -Eigen::Vector3d::UnitZ()), 0.01);
  const cv::Vec3f p = normals.at<cv::Vec3f>(cv_, cu), q = turned.at<cv::Vec3f>(cv_, cu);
  EXPECT_LT(cv::norm(p - q), 1e-3 + 1e-3 * ray_c.head<2>().norm());
  cv::Mat wrong(4, 4, CV_32F);
  EXPECT_THROW(TurnNormalsToRays(camera, &wrong), std::exception);
}

// A normal's turn (1/256 of a turn) lies in its bin, and the neighbouring bin found from the turn
// is the one found from the exact angle wherever the angle is more than a turn from the margin.
TEST(ImageOps, NeighbourBinsFromTurnsMatchTheExactOnes) {
  cv::RNG rng(9);
  const double margin = 12.0 * M_PI / 180, turn = 2 * M_PI / 256, width = M_PI / 4;
  int checked = 0, alternatives = 0;
  for (int i = 0; i < 20000; ++i) {
    const float nx = rng.uniform(-1.f, 1.f), ny = rng.uniform(-1.f, 1.f);
    const uint8_t bin = QuantizeNormal(nx, ny, -0.5f);
    const uint8_t t = NormalTurn(nx, ny, -0.5f);
    double angle = std::atan2(ny, nx);
    if (angle < 0) angle += 2 * M_PI;
    const double offset = angle - bin * width;
    EXPECT_LE(std::abs(t / 32 - bin) % 7, 1);  // same bin, or across a boundary by rounding
    if (std::abs(offset - margin) < turn || std::abs(width - offset - margin) < turn) continue;
    const uint8_t exact = NeighbourNormalBin(nx, ny, -0.5f, margin);
    EXPECT_EQ(NeighbourBinOfTurn(bin, t, margin), exact) << "angle " << angle;
    ++checked;
    alternatives += exact != kInvalidBin;
  }
  EXPECT_GT(checked, 17000);  // an eighth lies within a turn of the margin
  EXPECT_GT(alternatives, 5000);
  EXPECT_EQ(NeighbourBinOfTurn(kInvalidBin, 0, margin), kInvalidBin);
  EXPECT_EQ(NeighbourBinOfTurn(3, 3 * 32 + 16, 0.0), kInvalidBin);
  EXPECT_EQ(NormalTurn(0, 0, 0), 0);
}

// The one-pass quantisation of the scene features (bins and multi-probe neighbour bins) must give
// exactly what the per-pixel functions give, zero normals and bin boundaries included, at a size
// where it runs in parallel.
TEST(ImageOps, OnePassNormalQuantisationMatchesThePerPixelOne) {
  cv::Mat normals(240, 320, CV_32FC3);
  cv::RNG rng(5);
  for (int v = 0; v < normals.rows; ++v) {
    for (int u = 0; u < normals.cols; ++u) {
      cv::Vec3f& n = normals.at<cv::Vec3f>(v, u);
      if ((u + v) % 17 == 0) {
        n = cv::Vec3f(0, 0, 0);
      } else if ((u + 3 * v) % 29 == 0) {
        const double a = (u % 8) * M_PI / 4;  // on a bin boundary
        n = cv::Vec3f(static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)), -1.0f);
      } else {
        n = cv::Vec3f(rng.uniform(-1.f, 1.f), rng.uniform(-1.f, 1.f), -rng.uniform(0.1f, 1.f));
      }
    }
  }
  const double margin = 8.0 * M_PI / 180;
  cv::Mat bins, alt;
  QuantizeNormals(normals, margin, &bins, &alt);
  EXPECT_EQ(cv::countNonZero(bins != QuantizeNormals(normals)), 0);
  EXPECT_EQ(cv::countNonZero(alt != NeighbourNormalBins(normals, margin)), 0);
  EXPECT_GT(cv::countNonZero(alt != kInvalidBin), 1000);  // the margin is exercised
  QuantizeNormals(normals, 0.0, &bins, &alt);
  EXPECT_EQ(cv::countNonZero(alt != kInvalidBin), 0);
}

TEST(ImageOps, GradientQuantisationIgnoresPolarity) {
  for (int k = 0; k < 8; ++k) {
    const double a = (k + 0.5) * M_PI / 8;
    const float gx = static_cast<float>(std::cos(a)), gy = static_cast<float>(std::sin(a));
    EXPECT_EQ(QuantizeGradient(gx, gy), k);
    EXPECT_EQ(QuantizeGradient(-gx, -gy), k);
  }
}

TEST(ImageOps, ColorGradientsUseTheStrongestChannel) {
  // A vertical edge in the red channel only, a weak horizontal edge in blue.
  cv::Mat bgr(32, 32, CV_8UC3, cv::Scalar(0, 0, 0));
  bgr(cv::Rect(16, 0, 16, 32)).setTo(cv::Scalar(0, 0, 200));
  for (int y = 16; y < 32; ++y) {
    for (int x = 0; x < 32; ++x) bgr.at<cv::Vec3b>(y, x)[0] = 20;
  }
  // Exact magnitudes need the unsmoothed image (the default blurs first).
  GradientOptions raw;
  raw.blur_size = 0;
  raw.magnitude_threshold = 10;
  const ColorGradients g = ComputeColorGradients(bgr, raw);
  // At the red edge the gradient is horizontal: bin 0 (orientation 0 .. 22.5 deg).
  EXPECT_EQ(g.orientation.at<uint8_t>(8, 16), 0);
  EXPECT_NEAR(g.magnitude.at<float>(8, 16), 4 * 200, 1e-3);
  // The weak blue edge (Sobel 80) away from the red one is vertical: bin 4 (90 deg).
  EXPECT_EQ(g.orientation.at<uint8_t>(16, 4), 4);
  // Flat regions have no orientation.
  EXPECT_EQ(g.orientation.at<uint8_t>(4, 4), kInvalidBin);
  GradientOptions strict = raw;
  strict.magnitude_threshold = 100;
  EXPECT_EQ(ComputeColorGradients(bgr, strict).orientation.at<uint8_t>(16, 4), kInvalidBin);
}

TEST(ImageOps, ColorGradientsLeaveTheInputUntouched) {
  cv::Mat bgr(32, 32, CV_8UC3, cv::Scalar(10, 20, 30));
  bgr(cv::Rect(12, 8, 10, 14)).setTo(cv::Scalar(200, 150, 40));
  const cv::Mat original = bgr.clone();
  const GradientOptions blurred;  // the default blurs before the Sobel filters
  ASSERT_GT(blurred.blur_size, 1);
  const ColorGradients a = ComputeColorGradients(bgr, blurred);
  EXPECT_EQ(cv::norm(bgr, original, cv::NORM_INF), 0.0) << "the input image was modified";
  const ColorGradients b = ComputeColorGradients(bgr, blurred);
  EXPECT_EQ(cv::norm(a.magnitude, b.magnitude, cv::NORM_INF), 0.0);
}

TEST(ImageOps, DepthEdgesAtStepsAndHoles) {
  cv::Mat depth(20, 20, CV_32F, cv::Scalar(500));
  depth(cv::Rect(10, 0, 10, 20)).setTo(540);  // a 40 mm step
  depth.at<float>(15, 3) = 0;                 // a hole
  const cv::Mat edges30 = DepthEdges(depth, 30);
  const cv::Mat edges50 = DepthEdges(depth, 50);
  EXPECT_EQ(edges30.at<uint8_t>(5, 9), 255);
  EXPECT_EQ(edges30.at<uint8_t>(5, 10), 255);
  EXPECT_EQ(edges30.at<uint8_t>(5, 8), 0);
  EXPECT_EQ(edges50.at<uint8_t>(5, 9), 0);
  EXPECT_EQ(edges30.at<uint8_t>(15, 3), 0);    // the hole itself has no depth
  EXPECT_EQ(edges50.at<uint8_t>(15, 4), 255);  // its valid neighbours are edges
  EXPECT_EQ(cv::countNonZero(edges30), 2 * 20 + 8);
}

}  // namespace
}  // namespace cascade

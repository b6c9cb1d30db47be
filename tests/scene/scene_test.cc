// Unit tests of the scene features and the window geometry: spread response images, the
// scales scanned, the scan levels and the hashing grid of a window.
#include "scene/scene.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "core/errors.h"
#include "core/image_ops.h"

namespace cascade {
namespace {

TEST(Scene, SpreadOrientationsMatchesBruteForce) {
  std::mt19937 rng(5);
  cv::Mat bins(23, 31, CV_8U);
  for (int y = 0; y < bins.rows; ++y)
    for (int x = 0; x < bins.cols; ++x)
      bins.at<uint8_t>(y, x) = rng() % 10 == 0 ? kInvalidBin : static_cast<uint8_t>(rng() % 8);
  // Sizes up to beyond the image (31 > 23 rows): doubled runs, clipped windows at the borders.
  for (int t : {1, 3, 5, 7, 9, 11, 13, 15, 21, 25, 31, 47, 63}) {
    const cv::Mat spread = SpreadOrientations(bins, t);
    for (int y = 0; y < bins.rows; ++y)
      for (int x = 0; x < bins.cols; ++x) {
        uint8_t expected = 0;
        for (int dy = -t / 2; dy <= t / 2; ++dy)
          for (int dx = -t / 2; dx <= t / 2; ++dx) {
            const int u = x + dx, v = y + dy;
            if (u < 0 || v < 0 || u >= bins.cols || v >= bins.rows) continue;
            const uint8_t b = bins.at<uint8_t>(v, u);
            if (b < 8) expected |= static_cast<uint8_t>(1u << b);
          }
        ASSERT_EQ(spread.at<uint8_t>(y, x), expected) << "t " << t << " at " << x << "," << y;
      }
  }
}

TEST(Scene, OptionsCheckNamesTheKey) {
  EXPECT_NO_THROW(ScaleOptions().Check());
  ScaleOptions o;
  o.factor = 1.0;
  try {
    o.Check();
    ADD_FAILURE() << "factor 1 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scales.factor"), std::string::npos) << e.what();
  }
}

RgbdFrame Flat(double depth_mm) {
  RgbdFrame frame;
  frame.camera = Camera::KinectV1();
  frame.rgb = cv::Mat(480, 640, CV_8UC3, cv::Scalar(90, 90, 90));
  frame.depth = cv::Mat(480, 640, CV_32F, cv::Scalar(depth_mm));
  return frame;
}

// A plane seen off the optical axis, whose normal in the frame of its viewing ray is n_t: with the
// normals turned along the rays its bin is n_t's (the bin of the same view on the axis, as a
// template has it); in the camera frame it is another.
TEST(Scene, NormalsAlongRaysBinAnOffAxisViewAsOnTheAxis) {
  RgbdFrame frame = Flat(0);
  const Camera& camera = frame.camera;
  const int pu = 560, pv = 400;  // about 25 degrees off the axis
  const Eigen::Vector3d ray =
      Eigen::Vector3d((pu - camera.cx()) / camera.fx(), (pv - camera.cy()) / camera.fy(), 1)
          .normalized();
  const double tilt = 30 * M_PI / 180, azimuth = 120 * M_PI / 180;  // camera frame: 159 deg
  const Eigen::Vector3d n_t(std::sin(tilt) * std::cos(azimuth), std::sin(tilt) * std::sin(azimuth),
                            -std::cos(tilt));
  const Eigen::Vector3d n = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ray) * n_t;
  const Eigen::Vector3d point = 800.0 * ray;
  for (int v = 0; v < frame.depth.rows; ++v)
    for (int u = 0; u < frame.depth.cols; ++u) {
      const Eigen::Vector3d r((u - camera.cx()) / camera.fx(), (v - camera.cy()) / camera.fy(), 1);
      const double z = n.dot(point) / n.dot(r);
      frame.depth.at<float>(v, u) = z > 300 && z < 3000 ? static_cast<float>(z) : 0.0f;
    }
  const uint8_t view_bin = QuantizeNormal(static_cast<float>(n_t.x()), static_cast<float>(n_t.y()),
                                          static_cast<float>(n_t.z()));
  const uint8_t camera_bin = QuantizeNormal(static_cast<float>(n.x()), static_cast<float>(n.y()),
                                            static_cast<float>(n.z()));
  ASSERT_NE(view_bin, camera_bin);
  const SceneFeatures turned = ComputeSceneFeatures(frame, {}, {}, {5}, 0.0, true);
  const SceneFeatures plain = ComputeSceneFeatures(frame, {}, {}, {5}, 0.0, false);
  EXPECT_EQ(turned.normal_bins.at<uint8_t>(pv, pu), view_bin);
  EXPECT_EQ(plain.normal_bins.at<uint8_t>(pv, pu), camera_bin);
  // At the principal point the two agree.
  const int cu = static_cast<int>(camera.cx()), cv_ = static_cast<int>(camera.cy());
  EXPECT_EQ(turned.normal_bins.at<uint8_t>(cv_, cu), plain.normal_bins.at<uint8_t>(cv_, cu));
}

TEST(Scene, FixedScalesAreThePapersNine) {
  ScaleOptions o;
  o.auto_range = false;
  const std::vector<double> scales = ScanScales(o, Flat(800), 108, {800});
  // 1.2^-4 * 108 = 52 px >= min_window; 1.2^4 * 108 = 224 px fits the frame.
  ASSERT_EQ(scales.size(), 9u);
  for (int k = -4; k <= 4; ++k) EXPECT_NEAR(scales[k + 4], std::pow(1.2, k), 1e-12);
}

TEST(Scene, AutoRangeCoversTheFramesDepths) {
  // Z_t = 800 mm: a frame whose every depth is 1000 mm needs the scale s with 800 / s within
  // sqrt(1.2) of 1000 mm, and only scales of neighbouring powers of 1.2 besides.
  const std::vector<double> scales = ScanScales(ScaleOptions(), Flat(1000), 108, {800});
  ASSERT_FALSE(scales.empty());
  bool covered = false;
  for (const double s : scales) {
    const double z = 800 / s;
    covered |= z >= 1000 / std::sqrt(1.2) && z <= 1000 * std::sqrt(1.2);
    EXPECT_NEAR(std::log(s) / std::log(1.2), std::round(std::log(s) / std::log(1.2)), 1e-9);
  }
  EXPECT_TRUE(covered);
  EXPECT_LE(scales.size(), 3u);
  // A second object at another training distance adds its own scales.
  EXPECT_GT(ScanScales(ScaleOptions(), Flat(1000), 108, {800, 400}).size(), scales.size());
}

TEST(Scene, ScanLevelsStepAndSpreadGrowWithTheScale) {
  const ScaleOptions o;
  const std::vector<ScanLevel> levels = ScanLevels(o, {0.5, 1.0, 2.0}, 108, 5);
  ASSERT_EQ(levels.size(), 3u);
  EXPECT_EQ(levels[1].side, 108);
  EXPECT_EQ(levels[1].step, 5);
  EXPECT_EQ(levels[1].spread, 5);
  EXPECT_EQ(levels[2].side, 216);
  EXPECT_EQ(levels[2].step, 10);
  EXPECT_EQ(levels[2].spread, 11);  // odd, at least the step
  EXPECT_EQ(levels[0].step, std::max(o.min_step, 3));
  for (const ScanLevel& l : levels) EXPECT_EQ(l.spread % 2, 1);
  EXPECT_DOUBLE_EQ(FocalRatio(Camera::KinectV1(), Camera::KinectV1()), 1.0);
  // The overhang over the border: a quarter of the side, in whole steps; none when off.
  EXPECT_EQ(levels[1].overhang, 25);
  EXPECT_EQ(levels[2].overhang, 50);
  for (const ScanLevel& l : levels) EXPECT_EQ(l.overhang % l.step, 0);
  ScaleOptions inside;
  inside.border_overhang = 0;
  for (const ScanLevel& l : ScanLevels(inside, {0.5, 1.0, 2.0}, 108, 5)) EXPECT_EQ(l.overhang, 0);
  inside.border_overhang = 0.6;
  EXPECT_THROW(inside.Check(), InputError);
}

TEST(Scene, WindowGridReadsTheMappedPixels) {
  RgbdFrame frame = Flat(0);
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) frame.depth.at<float>(y, x) = 500.0f + x + 1000.0f * (y > 300);
  const SceneFeatures scene = ComputeSceneFeatures(frame, {}, {}, {5});
  const std::vector<cv::Point> points = GridPoints(108, 12);
  WindowPlacement p;
  p.x0 = 40;
  p.y0 = 20;
  p.scale = 2.0;
  std::vector<GridSample> grid;
  SampleWindowGrid(scene, p, points, 12, &grid);
  ASSERT_EQ(grid.size(), 144u);
  int valid = 0;
  for (size_t g = 0; g < grid.size(); ++g) {
    const cv::Point2d q = p.Map(points[g].x, points[g].y);
    const int u = static_cast<int>(std::lround(q.x)), v = static_cast<int>(std::lround(q.y));
    if (!grid[g].valid) {
      EXPECT_EQ(grid[g].depth, 0.0f);
      continue;
    }
    ++valid;
    EXPECT_FLOAT_EQ(grid[g].depth, frame.depth.at<float>(v, u)) << g;
  }
  EXPECT_GT(valid, 100);  // the plane's normals are known away from the depth step

  // A window over the left and top borders: its points outside the image are invalid.
  p.x0 = -60;
  p.y0 = -30;
  p.scale = 1.0;
  SampleWindowGrid(scene, p, points, 12, &grid);
  int outside = 0, inside = 0;
  for (size_t g = 0; g < grid.size(); ++g) {
    const cv::Point2d q = p.Map(points[g].x, points[g].y);
    const int u = static_cast<int>(std::lround(q.x)), v = static_cast<int>(std::lround(q.y));
    if (u < 0 || v < 0) {
      ++outside;
      EXPECT_FALSE(grid[g].valid) << g;
      EXPECT_EQ(grid[g].depth, 0.0f);
    } else if (grid[g].valid) {
      ++inside;
      EXPECT_FLOAT_EQ(grid[g].depth, frame.depth.at<float>(v, u)) << g;
    }
  }
  EXPECT_GT(outside, 40);
  EXPECT_GT(inside, 20);
}

}  // namespace
}  // namespace cascade

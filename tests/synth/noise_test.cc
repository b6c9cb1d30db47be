#include <gtest/gtest.h>

#include <cmath>

#include "core/errors.h"
#include "synth/synth.h"

namespace cascade {
namespace {

NoiseOptions OnlyEnabled() {
  NoiseOptions o = NoiseOptions::Off();
  o.enabled = true;
  return o;
}

cv::Mat Plane(double z_mm, const Camera& c) {
  return cv::Mat(c.height, c.width, CV_32F, cv::Scalar(z_mm));
}
cv::Mat FacingNormals(const Camera& c) {
  return cv::Mat(c.height, c.width, CV_32FC3, cv::Scalar(0, 0, -1));
}

// A plane at 1000 mm with a square at 800 mm in the middle.
cv::Mat StepScene(const Camera& c, cv::Rect* square) {
  cv::Mat d = Plane(1000, c);
  *square = cv::Rect(c.width / 2 - 60, c.height / 2 - 60, 120, 120);
  d(*square).setTo(800);
  return d;
}

void MeanStd(const cv::Mat& d, const cv::Mat& mask, double* mean, double* std) {
  cv::Scalar m, s;
  cv::meanStdDev(d, m, s, mask);
  *mean = m[0];
  *std = s[0];
}

TEST(NoiseOptions, DefaultsPassAndBadValuesNameTheField) {
  EXPECT_NO_THROW(NoiseOptions().Check());
  EXPECT_NO_THROW(NoiseOptions::Off().Check());
  NoiseOptions o;
  o.edge_dropout = 1.5;
  try {
    o.Check();
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("edge_dropout"), std::string::npos);
  }
  o = NoiseOptions();
  o.axial_a_mm = -1;
  EXPECT_THROW(o.Check(), InputError);
  o = NoiseOptions();
  o.min_depth_mm = 5000;
  EXPECT_THROW(o.Check(), InputError);
}

TEST(SensorNoise, FrontoParallelPlaneStdMatchesNguyenModel) {
  const Camera c = Camera::KinectV1();
  NoiseOptions o = OnlyEnabled();
  o.axial_a_mm = 1.2;
  o.axial_b_mm = 1.9;
  o.axial_grazing_mm = 0.1;
  const double model = 1.2 + 1.9 * 0.6 * 0.6;
  EXPECT_NEAR(AxialSigmaMm(o, 1000, 0), model, 1e-12);
  EXPECT_GT(AxialSigmaMm(o, 1000, 70 * M_PI / 180), 1.5 * model) << "grows at grazing angles";
  const cv::Mat out = SimulateSensorDepth(Plane(1000, c), FacingNormals(c), c, o, 7);
  double mean, std;
  MeanStd(out, out > 0, &mean, &std);
  EXPECT_NEAR(mean, 1000, 0.1);
  EXPECT_NEAR(std, model, 0.2 * model);
  EXPECT_EQ(cv::countNonZero(out > 0), c.width * c.height);

  // With disparity quantisation the values lie on the disparity grid and the spread stays
  // within 20 % of the model.
  o.quantize_disparity = true;
  const cv::Mat q = SimulateSensorDepth(Plane(1000, c), FacingNormals(c), c, o, 7);
  MeanStd(q, q > 0, &mean, &std);
  EXPECT_NEAR(std, model, 0.2 * model);
  const double fb = c.fx() * o.projector_baseline_mm;
  for (int i = 0; i < 200; ++i) {
    const double z = q.at<float>(i, 3 * i);
    const double steps = fb / z * o.disparity_subpixel;
    EXPECT_NEAR(steps, std::round(steps), 1e-3);
  }
}

TEST(SensorNoise, MissingFractionNearDiscontinuitiesAsConfigured) {
  const Camera c = Camera::KinectV1();
  cv::Rect square;
  const cv::Mat clean = StepScene(c, &square);
  NoiseOptions o = OnlyEnabled();
  o.edge_dropout = 0.3;
  o.edge_band_px = 2;
  const cv::Mat band = DepthDiscontinuityBand(clean, o);
  // The band: pixels within 2 px of the edge pixels on both sides of the square's outline,
  // a ring 3 + 3 px wide (126^2 - 114^2 pixels less the cut outer corners).
  EXPECT_LE(cv::countNonZero(band), 126 * 126 - 114 * 114);
  EXPECT_GE(cv::countNonZero(band), 126 * 126 - 114 * 114 - 40);
  const cv::Mat out = SimulateSensorDepth(clean, FacingNormals(c), c, o, 11);
  const cv::Mat missing = out == 0;
  const double in_band =
      static_cast<double>(cv::countNonZero(missing & band)) / cv::countNonZero(band);
  EXPECT_NEAR(in_band, 0.3, 0.03);
  EXPECT_EQ(cv::countNonZero(missing & ~band), 0);
  // Unchanged elsewhere (no other effect on).
  cv::Mat diff;
  cv::absdiff(out, clean, diff);
  diff.setTo(0, missing);
  double max_diff;
  cv::minMaxLoc(diff, nullptr, &max_diff);
  EXPECT_EQ(max_diff, 0.0);

  // Random dropouts away from edges at the configured rate.
  o.edge_dropout = 0;
  o.random_dropout = 0.02;
  const cv::Mat r = SimulateSensorDepth(clean, FacingNormals(c), c, o, 12);
  EXPECT_NEAR(static_cast<double>(cv::countNonZero(r == 0)) / (c.width * c.height), 0.02, 0.003);
}

TEST(SensorNoise, ProjectorShadowLeftOfNearObject) {
  const Camera c = Camera::KinectV1();
  cv::Rect square;
  const cv::Mat clean = StepScene(c, &square);
  const cv::Mat shadow = ProjectorShadowMask(clean, c, 75.0);
  // Expected width f b (1/z_near - 1/z_far) px, on the left of the near square.
  const double width = c.fx() * 75.0 * (1.0 / 800 - 1.0 / 1000);
  for (int v = square.y; v < square.y + square.height; v += 7) {
    int count = 0;
    for (int u = 0; u < c.width; ++u) {
      if (!shadow.at<uint8_t>(v, u)) continue;
      ++count;
      EXPECT_LT(u, square.x) << "shadow must be left of the near square";
      EXPECT_GE(u, square.x - std::ceil(width));
    }
    EXPECT_NEAR(count, width, 1.0);
  }
  for (int v = 0; v < square.y; ++v) EXPECT_EQ(cv::countNonZero(shadow.row(v)), 0);
  NoiseOptions o = OnlyEnabled();
  o.projector_shadow = true;
  const cv::Mat out = SimulateSensorDepth(clean, FacingNormals(c), c, o, 1);
  EXPECT_EQ(cv::countNonZero(out == 0), cv::countNonZero(shadow));
}

TEST(SensorNoise, GrazingDropoutLateralJitterAndDeterminism) {
  const Camera c = Camera::KinectV1();
  cv::Rect square;
  const cv::Mat clean = StepScene(c, &square);
  // Normals at 80 degrees to the optical axis on the left half: dropped with max 78 deg.
  cv::Mat normals = FacingNormals(c);
  const double t = 80 * M_PI / 180;
  for (int v = 0; v < c.height; ++v) {
    for (int u = 0; u < 100; ++u) {
      const Eigen::Vector3d ray =
          Eigen::Vector3d((u - c.cx()) / c.fx(), (v - c.cy()) / c.fy(), 1).normalized();
      const Eigen::Vector3d perp = ray.cross(Eigen::Vector3d::UnitY()).normalized();
      const Eigen::Vector3d n = -std::cos(t) * ray + std::sin(t) * perp;
      normals.at<cv::Vec3f>(v, u) = cv::Vec3f(n.x(), n.y(), n.z());
    }
  }
  NoiseOptions o = OnlyEnabled();
  o.max_incidence_deg = 78;
  const cv::Mat g = SimulateSensorDepth(clean, normals, c, o, 1);
  EXPECT_GT(cv::countNonZero(g(cv::Rect(0, 0, 60, c.height)) == 0), 60 * c.height * 9 / 10);
  EXPECT_EQ(cv::countNonZero(g(cv::Rect(200, 0, 60, 60)) == 0), 0);

  o = OnlyEnabled();
  o.lateral_sigma_px = 1.0;
  const cv::Mat l = SimulateSensorDepth(clean, FacingNormals(c), c, o, 1);
  const cv::Mat band = DepthDiscontinuityBand(clean, o);
  const cv::Mat changed = l != clean;
  EXPECT_GT(cv::countNonZero(changed & band), cv::countNonZero(band) / 10);
  EXPECT_EQ(cv::countNonZero(changed & ~band), 0);

  const NoiseOptions def;
  const cv::Mat a = SimulateSensorDepth(clean, FacingNormals(c), c, def, 5);
  const cv::Mat b = SimulateSensorDepth(clean, FacingNormals(c), c, def, 5);
  const cv::Mat d = SimulateSensorDepth(clean, FacingNormals(c), c, def, 6);
  EXPECT_EQ(cv::countNonZero(a != b), 0);
  EXPECT_GT(cv::countNonZero(a != d), c.width * c.height / 2);

  NoiseOptions off = NoiseOptions();
  off.enabled = false;
  EXPECT_EQ(cv::countNonZero(SimulateSensorDepth(clean, FacingNormals(c), c, off, 5) != clean), 0);
}

TEST(SensorNoise, DarkSurfacesLoseDepthWithTheirProbability) {
  NoiseOptions o = OnlyEnabled();
  const Camera c = Camera::KinectV1();
  cv::Mat bgr(c.height, c.width, CV_8UC3, cv::Scalar(200, 200, 200));
  bgr.colRange(0, c.width / 2).setTo(cv::Scalar(20, 20, 20));  // dark left half
  const cv::Mat depth = Plane(1000, c);
  auto dropped = [&](const cv::Mat& d, int x0, int x1) {
    return cv::countNonZero(d.colRange(x0, x1) == 0) / static_cast<double>(c.height * (x1 - x0));
  };
  cv::Mat off = depth.clone();
  DropDarkDepth(bgr, o, 1, &off);  // dark_dropout 0: unchanged
  EXPECT_EQ(cv::countNonZero(off == 0), 0);
  o.dark_dropout = 0.5;
  cv::Mat a = depth.clone(), b = depth.clone();
  DropDarkDepth(bgr, o, 7, &a);
  DropDarkDepth(bgr, o, 7, &b);
  EXPECT_NEAR(dropped(a, 0, c.width / 2), 0.5, 0.02);
  EXPECT_EQ(dropped(a, c.width / 2, c.width), 0.0);  // light pixels keep their depth
  EXPECT_EQ(cv::countNonZero(a != b), 0);            // same seed, same holes
  o.dark_value = 10;                                 // grey 20 is no longer dark
  cv::Mat none = depth.clone();
  DropDarkDepth(bgr, o, 7, &none);
  EXPECT_EQ(cv::countNonZero(none == 0), 0);
  o.dark_dropout = 1.5;
  EXPECT_THROW(o.Check(), InputError);
}

TEST(SensorNoise, RgbNoiseAndBlur) {
  cv::Mat img(100, 100, CV_8UC3, cv::Scalar(100, 120, 140));
  img(cv::Rect(50, 0, 50, 100)).setTo(cv::Scalar(200, 200, 200));
  NoiseOptions o = OnlyEnabled();
  o.rgb_noise_sigma = 4.0;
  cv::Mat noisy = img.clone();
  SimulateSensorRgb(&noisy, o, 3);
  cv::Scalar m, s;
  cv::meanStdDev(noisy(cv::Rect(0, 0, 40, 100)), m, s);
  EXPECT_NEAR(s[0], 4.0, 0.5);
  EXPECT_NEAR(m[0], 100, 0.5);
  o.rgb_noise_sigma = 0;
  o.rgb_blur_sigma_px = 1.0;
  cv::Mat blurred = img.clone();
  SimulateSensorRgb(&blurred, o, 3);
  const int edge = blurred.at<cv::Vec3b>(50, 49)[0];
  EXPECT_GT(edge, 100);
  EXPECT_LT(edge, 200);
  EXPECT_EQ(blurred.at<cv::Vec3b>(50, 10)[0], 100);
}

}  // namespace
}  // namespace cascade

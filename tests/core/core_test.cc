#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/binary_io.h"
#include "core/camera.h"
#include "core/errors.h"
#include "core/frame.h"
#include "core/object_model.h"
#include "core/rigid3.h"

namespace cascade {
namespace {

Rigid3d RandomPose(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  const Eigen::Quaterniond q = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
  return Rigid3d(q.toRotationMatrix(), Eigen::Vector3d(n(rng), n(rng), n(rng)) * 100.0);
}

TEST(Rigid3d, ComposeInverseApply) {
  std::mt19937 rng(3);
  const Rigid3d b_from_a = RandomPose(rng), c_from_b = RandomPose(rng);
  const Eigen::Vector3d x(10, -20, 30);
  EXPECT_TRUE(((c_from_b * b_from_a) * x).isApprox(c_from_b * (b_from_a * x), 1e-12));
  EXPECT_TRUE((b_from_a.Inverse() * (b_from_a * x)).isApprox(x, 1e-12));
  const Rigid3d id = b_from_a * b_from_a.Inverse();
  EXPECT_TRUE(id.rotation.isIdentity(1e-12));
  EXPECT_LT(id.translation.norm(), 1e-9);
  const Rigid3d back = Rigid3d::FromRowMajor(
      b_from_a.RotationRowMajor(),
      {b_from_a.translation.x(), b_from_a.translation.y(), b_from_a.translation.z()});
  EXPECT_TRUE(back.rotation.isApprox(b_from_a.rotation));
  // Row-major: element 1 is R(0, 1).
  EXPECT_DOUBLE_EQ(b_from_a.RotationRowMajor()[1], b_from_a.rotation(0, 1));
  EXPECT_NEAR(RotationAngleBetween(Eigen::Matrix3d::Identity(),
                                   Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).matrix()),
              0.3, 1e-12);
}

TEST(Camera, ProjectBackprojectAndCheck) {
  const Camera cam = Camera::KinectV1();
  EXPECT_NO_THROW(cam.Check());
  const Eigen::Vector3d p(30, -40, 700);
  const Eigen::Vector2d uv = cam.Project(p);
  EXPECT_TRUE(cam.Backproject(uv.x(), uv.y(), 700).isApprox(p, 1e-12));
  Camera bad = cam;
  bad.K(0, 0) = -1;
  EXPECT_THROW(bad.Check(), InputError);
  bad = cam;
  bad.K(2, 2) = 2;
  EXPECT_THROW(bad.Check(), InputError);
  bad = cam;
  bad.width = 0;
  EXPECT_THROW(bad.Check(), InputError);
  bad = cam;
  bad.depth_scale = 0;
  EXPECT_THROW(bad.Check(), InputError);
  const Camera half = cam.Scaled(0.5);
  EXPECT_EQ(half.width, 320);
  EXPECT_NEAR(half.fx(), cam.fx() / 2, 1e-12);
}

// The container of the project's binary files (the template DB and the pyramid use it): a round
// trip of payload and camera, and each kind of damage refused with its own message naming the file.
TEST(BinaryFile, RoundTripAndDamagedFiles) {
  namespace fs = std::filesystem;
  fs::create_directories(CASCADE_TEST_OUTPUT_DIR);
  const fs::path path = fs::path(CASCADE_TEST_OUTPUT_DIR) / "container.bin";
  const BinaryFormat format{"CSCDTST", 7, "test file", "the test", "write it again"};
  BinaryWriter w;
  const Camera camera(500.5, 501.25, 320.5, 240.25, 640, 480, 0.1);
  WriteCamera(w, camera);
  w.String("payload");
  WriteBinaryFile(path, format, w.buffer());
  {
    const BinaryPayload payload = ReadBinaryFile(path, format);
    EXPECT_EQ(payload.size(), w.buffer().size());
    BinaryReader r = payload.Reader();
    const Camera back = ReadCamera(r);
    EXPECT_EQ(back.K, camera.K);
    EXPECT_EQ(back.width, 640);
    EXPECT_EQ(back.height, 480);
    EXPECT_EQ(back.depth_scale, 0.1);
    EXPECT_EQ(r.String(), "payload");
    EXPECT_TRUE(r.AtEnd());
  }
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const fs::path damaged = fs::path(CASCADE_TEST_OUTPUT_DIR) / "container_damaged.bin";
  auto error = [&](const std::string& content) -> std::string {
    {
      std::ofstream out(damaged, std::ios::binary | std::ios::trunc);
      out << content;
    }
    try {
      ReadBinaryFile(damaged, format);
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(damaged.string()), std::string::npos) << e.what();
      return e.what();
    }
    return "accepted";
  };
  std::string other = bytes;
  other[3] = 'X';
  EXPECT_NE(error(other).find("not a test file (wrong magic number"), std::string::npos);
  EXPECT_NE(error("").find("not a test file"), std::string::npos);
  EXPECT_NE(error(bytes.substr(0, 12)).find("truncated test file"), std::string::npos);
  EXPECT_NE(error(bytes.substr(0, bytes.size() - 1)).find("truncated test file"),
            std::string::npos);
  EXPECT_NE(error(bytes + "x").find("after the end"), std::string::npos);
  other = bytes;
  other[kBinaryHeaderSize + 2] ^= 0x10;
  EXPECT_NE(error(other).find("corrupted test file (checksum mismatch)"), std::string::npos);
  other = bytes;
  other[8] = 6;
  EXPECT_NE(error(other).find("test file format version 6, this build reads version 7; write it "
                              "again"),
            std::string::npos);
  EXPECT_THROW(ReadBinaryFile(damaged.string() + ".missing", format), InputError);
}

TEST(ObjectModel, DiameterIsExactMaximumDistance) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-50, 50);
  std::vector<Eigen::Vector3f> pts(1500);
  for (auto& p : pts) p = Eigen::Vector3f(u(rng), 0.4f * u(rng), 0.2f * u(rng));
  double brute = 0;
  for (size_t i = 0; i < pts.size(); ++i)
    for (size_t j = i + 1; j < pts.size(); ++j)
      brute = std::max(brute, static_cast<double>((pts[i] - pts[j]).norm()));
  EXPECT_NEAR(ComputeDiameter(pts), brute, 1e-4);
}

TEST(ObjectModel, OrientedBoxFollowsPrincipalAxes) {
  // A 100 x 20 x 10 box of points rotated by 30 degrees about z.
  const Eigen::Matrix3f r = Eigen::AngleAxisf(0.5236f, Eigen::Vector3f::UnitZ()).matrix();
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i <= 20; ++i)
    for (int j = 0; j <= 4; ++j)
      for (int k = 0; k <= 2; ++k)
        pts.push_back(r * Eigen::Vector3f(-50 + 5 * i, -10 + 5 * j, -5 + 5 * k) +
                      Eigen::Vector3f(1, 2, 3));
  const OrientedBox obb = ComputeOrientedBox(pts);
  EXPECT_NEAR(obb.half_extents.x(), 50, 1e-3);
  EXPECT_NEAR(obb.half_extents.y(), 10, 1e-3);
  EXPECT_NEAR(obb.half_extents.z(), 5, 1e-3);
  EXPECT_NEAR(std::abs(obb.axes.col(0).dot(r.col(0).cast<double>())), 1.0, 1e-6);
  EXPECT_TRUE(obb.center.isApprox(Eigen::Vector3d(1, 2, 3), 1e-4));
  EXPECT_GT(obb.axes.determinant(), 0);
  for (const auto& p : pts) EXPECT_TRUE(obb.Contains(p.cast<double>(), 1e-3));
  EXPECT_FALSE(obb.Contains(Eigen::Vector3d(1, 2, 30)));
}

TEST(ObjectModel, SymmetryExpansionMatchesBopToolkit) {
  // No symmetry: the identity only.
  EXPECT_EQ(ExpandSymmetries({}, {}).size(), 1u);
  // Two discrete (180 deg about z): identity + 1.
  const Rigid3d flip(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).matrix(),
                     Eigen::Vector3d(0, 0, 5));
  const auto disc = ExpandSymmetries({flip}, {});
  ASSERT_EQ(disc.size(), 2u);
  EXPECT_TRUE(disc[0].rotation.isIdentity());
  // Continuous about z with step 0.01: ceil(pi / 0.01) = 315 rotations, combined with each
  // discrete one.
  ContinuousSymmetry c;
  c.axis = Eigen::Vector3d::UnitZ();
  c.offset = Eigen::Vector3d(10, 0, 0);
  const auto cont = ExpandSymmetries({flip}, {c}, 0.01);
  ASSERT_EQ(cont.size(), 2u * 315u);
  EXPECT_TRUE(cont[0].rotation.isIdentity(1e-12));
  // Rotations about an axis through `offset` keep the offset point fixed.
  for (const auto& s : ExpandSymmetries({}, {c}, 0.01))
    EXPECT_LT((s * c.offset - c.offset).norm(), 1e-9);
}

TEST(Frame, DepthConversionRoundTrip) {
  cv::Mat raw(2, 3, CV_16U);
  raw.at<uint16_t>(0, 0) = 0;
  raw.at<uint16_t>(0, 1) = 12345;
  raw.at<uint16_t>(1, 1) = 65534;
  raw.at<uint16_t>(1, 2) = 65535;  // saturated: no measurement
  const cv::Mat mm = DepthToMillimetres(raw, 0.1);
  EXPECT_FLOAT_EQ(mm.at<float>(0, 1), 1234.5f);
  EXPECT_FLOAT_EQ(mm.at<float>(0, 0), 0.f);
  EXPECT_FLOAT_EQ(mm.at<float>(1, 2), 0.f);
  const cv::Mat back = DepthFromMillimetres(mm, 0.1);
  cv::Mat expected = raw.clone();
  expected.at<uint16_t>(1, 2) = 0;
  EXPECT_EQ(cv::norm(back, expected, cv::NORM_INF), 0.0);
  // Depth beyond the 16-bit range is stored as unknown, never as the saturated code.
  EXPECT_EQ(DepthFromMillimetres(cv::Mat(1, 1, CV_32F, cv::Scalar(6553.5)), 0.1).at<uint16_t>(0, 0),
            0);
}

TEST(Frame, CheckNamesTheProblem) {
  RgbdFrame f;
  f.name = "frames/a";
  f.camera = Camera::KinectV1();
  f.rgb = cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(0));
  f.depth = cv::Mat(480, 640, CV_32F, cv::Scalar(0));
  EXPECT_NO_THROW(f.Check());
  f.depth = cv::Mat(240, 320, CV_32F, cv::Scalar(0));
  try {
    f.Check();
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frames/a"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("320x240"), std::string::npos);
  }
}

}  // namespace
}  // namespace cascade

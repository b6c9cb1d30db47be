// Pinhole camera: intrinsic matrix K, image size and the depth scale of its depth images.
// Pixel centres are at integer coordinates: a camera point (x, y, z) projects to
// u = fx * x / z + cx, v = fy * y / z + cy (the BOP convention).
#pragma once

#include <Eigen/Core>
#include <string>

namespace cascade {

struct Camera {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  int width = 0;
  int height = 0;
  // A stored depth value times depth_scale is millimetres (BOP: 1.0 for LM, 0.1 for T-LESS).
  double depth_scale = 1.0;

  Camera() = default;
  Camera(double fx, double fy, double cx, double cy, int width, int height,
         double depth_scale = 1.0);

  // Kinect v1 intrinsics of the LINEMOD / LM-O datasets (640x480).
  static Camera KinectV1();

  double fx() const { return K(0, 0); }
  double fy() const { return K(1, 1); }
  double cx() const { return K(0, 2); }
  double cy() const { return K(1, 2); }

  Eigen::Vector2d Project(const Eigen::Vector3d& point_cam) const {
    return {fx() * point_cam.x() / point_cam.z() + cx(),
            fy() * point_cam.y() / point_cam.z() + cy()};
  }
  // Camera point at pixel (u, v) with camera-z `depth` (mm).
  Eigen::Vector3d Backproject(double u, double v, double depth) const {
    return {(u - cx()) / fx() * depth, (v - cy()) / fy() * depth, depth};
  }
  bool Contains(double u, double v) const {
    return u >= 0 && v >= 0 && u <= width - 1 && v <= height - 1;
  }

  // The camera of an image resampled by `factor` (factor 0.5 halves the image).
  Camera Scaled(double factor) const;

  // Throws InputError naming `where` unless K is a valid intrinsic matrix (positive focal
  // lengths, zero skew, last row 0 0 1), the size is positive and depth_scale > 0.
  void Check(const std::string& where = "camera") const;
  // Check() and the limits of a sensor image read from a file: at most kMaxImageSide px per side,
  // the principal point inside the image, depth_scale in [kMinDepthScale, kMaxDepthScale] (mm per
  // unit of the 16-bit depth image).
  void CheckSensor(const std::string& where) const;
  static constexpr int kMaxImageSide = 4096;
  static constexpr double kMinDepthScale = 1e-4, kMaxDepthScale = 100.0;
};

}  // namespace cascade

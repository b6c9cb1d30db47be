#include "core/camera.h"

#include <cmath>

#include "core/errors.h"

namespace cascade {

Camera::Camera(double fx, double fy, double cx, double cy, int w, int h, double scale)
    : width(w), height(h), depth_scale(scale) {
  K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
}

Camera Camera::KinectV1() {
  return Camera(572.4114, 573.57043, 325.2611, 242.04899, 640, 480, 1.0);
}

Camera Camera::Scaled(double factor) const {
  Camera out = *this;
  // With pixel centres at integer coordinates, u' + 0.5 = factor * (u + 0.5).
  out.K(0, 0) *= factor;
  out.K(1, 1) *= factor;
  out.K(0, 2) = factor * (cx() + 0.5) - 0.5;
  out.K(1, 2) = factor * (cy() + 0.5) - 0.5;
  out.width = static_cast<int>(std::lround(width * factor));
  out.height = static_cast<int>(std::lround(height * factor));
  return out;
}

void Camera::Check(const std::string& where) const {
  const bool finite = K.allFinite();
  CASCADE_INPUT_CHECK(finite, where << ": cam_K has non-finite entries");
  CASCADE_INPUT_CHECK(K(0, 0) > 0 && K(1, 1) > 0,
                      where << ": cam_K must have positive focal lengths fx, fy (got " << K(0, 0)
                            << ", " << K(1, 1) << ")");
  CASCADE_INPUT_CHECK(std::abs(K(0, 1)) < 1e-9 && std::abs(K(1, 0)) < 1e-9,
                      where << ": cam_K must have zero skew and K[1][0] = 0");
  CASCADE_INPUT_CHECK(
      std::abs(K(2, 0)) < 1e-9 && std::abs(K(2, 1)) < 1e-9 && std::abs(K(2, 2) - 1.0) < 1e-9,
      where << ": cam_K must end with the row 0 0 1");
  CASCADE_INPUT_CHECK(width > 0 && height > 0, where << ": image size must be positive (got "
                                                     << width << "x" << height << ")");
  CASCADE_INPUT_CHECK(depth_scale > 0 && std::isfinite(depth_scale),
                      where << ": depth_scale must be positive (got " << depth_scale << ")");
}

void Camera::CheckSensor(const std::string& where) const {
  Check(where);
  CASCADE_INPUT_CHECK(width <= kMaxImageSide && height <= kMaxImageSide,
                      where << ": image " << width << "x" << height << " is larger than "
                            << kMaxImageSide << "x" << kMaxImageSide);
  CASCADE_INPUT_CHECK(cx() >= 0 && cx() <= width && cy() >= 0 && cy() <= height,
                      where << ": cam_K's principal point (" << cx() << ", " << cy()
                            << ") must lie inside the " << width << "x" << height << " image");
  CASCADE_INPUT_CHECK(depth_scale >= kMinDepthScale && depth_scale <= kMaxDepthScale,
                      where << ": depth_scale must be in [" << kMinDepthScale << ", "
                            << kMaxDepthScale << "] mm per unit (got " << depth_scale << ")");
}

}  // namespace cascade

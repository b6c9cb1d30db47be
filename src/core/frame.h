// One RGB-D observation.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

#include "core/camera.h"

namespace cascade {

struct RgbdFrame {
  cv::Mat rgb;    // CV_8UC3, OpenCV's BGR channel order, camera.height x camera.width
  cv::Mat depth;  // CV_32F, millimetres (stored value x depth_scale), 0 = unknown
  Camera camera;
  std::string name;  // where it came from, for messages and reports

  bool HasDepth() const { return !depth.empty(); }
  // Throws InputError naming `name` when the images disagree with the camera or each other.
  void Check() const;
};

// The 16-bit code sensors write where the depth saturates or has no return: no measurement.
inline constexpr uint16_t kSaturatedDepth = 65535;

// Converts a 16-bit depth image (CV_16U) to millimetres as CV_32F (0 and kSaturatedDepth give
// 0: no measurement).
cv::Mat DepthToMillimetres(const cv::Mat& depth_u16, double depth_scale);
// Converts millimetres back to a 16-bit image: round(mm / depth_scale), 0 where unknown;
// values from kSaturatedDepth up are stored as 0 (unknown).
cv::Mat DepthFromMillimetres(const cv::Mat& depth_mm, double depth_scale);

}  // namespace cascade

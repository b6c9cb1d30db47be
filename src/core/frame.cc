#include "core/frame.h"

#include <cmath>

#include "core/errors.h"

namespace cascade {

void RgbdFrame::Check() const {
  const std::string where = name.empty() ? std::string("frame") : name;
  camera.Check(where);
  CASCADE_INPUT_CHECK(!rgb.empty(), where << ": no RGB image");
  CASCADE_INPUT_CHECK(rgb.type() == CV_8UC3, where << ": RGB image must be 8-bit with 3 channels");
  CASCADE_INPUT_CHECK(rgb.cols == camera.width && rgb.rows == camera.height,
                      where << ": RGB image is " << rgb.cols << "x" << rgb.rows
                            << " but the camera is " << camera.width << "x" << camera.height);
  if (!depth.empty()) {
    CASCADE_INPUT_CHECK(depth.type() == CV_32F, where << ": depth must be CV_32F millimetres");
    CASCADE_INPUT_CHECK(depth.cols == camera.width && depth.rows == camera.height,
                        where << ": depth image is " << depth.cols << "x" << depth.rows
                              << " but the camera is " << camera.width << "x" << camera.height);
  }
}

cv::Mat DepthToMillimetres(const cv::Mat& depth_u16, double depth_scale) {
  CASCADE_CHECK(depth_u16.type() == CV_16U, "expected a 16-bit depth image");
  cv::Mat out;
  depth_u16.convertTo(out, CV_32F, depth_scale);
  out.setTo(0.0f, depth_u16 == kSaturatedDepth);
  return out;
}

cv::Mat DepthFromMillimetres(const cv::Mat& depth_mm, double depth_scale) {
  CASCADE_CHECK(depth_mm.type() == CV_32F, "expected CV_32F depth in millimetres");
  cv::Mat out(depth_mm.size(), CV_16U);
  for (int y = 0; y < depth_mm.rows; ++y) {
    const float* src = depth_mm.ptr<float>(y);
    uint16_t* dst = out.ptr<uint16_t>(y);
    for (int x = 0; x < depth_mm.cols; ++x) {
      const double v = std::round(src[x] / depth_scale);
      dst[x] = (std::isfinite(v) && v > 0 && v < kSaturatedDepth) ? static_cast<uint16_t>(v) : 0;
    }
  }
  return out;
}

}  // namespace cascade

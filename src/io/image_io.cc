// Images (PNG/JPG through OpenCV) and frame folders.
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <system_error>

#include "core/errors.h"
#include "io/io.h"
#include "io/io_internal.h"

namespace cascade {
namespace {

const char* DepthName(int cv_depth) {
  switch (cv_depth) {
    case CV_8U:
      return "8-bit";
    case CV_16U:
      return "16-bit";
    case CV_8S:
      return "signed 8-bit";
    case CV_16S:
      return "signed 16-bit";
    case CV_32S:
      return "32-bit integer";
    case CV_32F:
      return "32-bit float";
    case CV_64F:
      return "64-bit float";
    default:
      return "unknown-depth";
  }
}

}  // namespace

cv::Mat ReadImage(const fs::path& path, int channels, int cv_depth) {
  const std::string name = path.string();
  std::error_code ec;
  CASCADE_INPUT_CHECK(fs::exists(path, ec), name << ": image file not found");
  CASCADE_INPUT_CHECK(fs::is_regular_file(path, ec), name << ": not a regular file");
  cv::Mat image;
  try {
    image = cv::imread(name, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw InputError(name + ": cannot decode image (" + e.what() + ")");
  }
  CASCADE_INPUT_CHECK(!image.empty(), name << ": cannot decode image (corrupt or not a PNG/JPG)");
  // An RGBA colour image is accepted as colour; its alpha channel is dropped. An 8-bit greyscale
  // image is accepted as colour with three equal channels (BOP's ITODD is greyscale).
  if (channels == 3 && image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
  if (channels == 3 && image.channels() == 1 && image.depth() == CV_8U)
    cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
  CASCADE_INPUT_CHECK(image.channels() == channels, name << ": expected " << channels
                                                         << " channel(s), the image has "
                                                         << image.channels());
  CASCADE_INPUT_CHECK(image.depth() == cv_depth, name << ": expected a " << DepthName(cv_depth)
                                                      << " image, got "
                                                      << DepthName(image.depth()));
  return image;
}

void WriteImage(const fs::path& path, const cv::Mat& image) {
  const std::string name = path.string();
  CASCADE_INPUT_CHECK(!image.empty(), name << ": refusing to write an empty image");
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  // The temporary file keeps the extension so that OpenCV picks the same encoder.
  fs::path temp = io_internal::TempPathFor(path);
  temp += path.extension().empty() ? fs::path(".png") : path.extension();
  bool ok = false;
  std::string detail;
  try {
    ok = cv::imwrite(temp.string(), image);
  } catch (const cv::Exception& e) {
    detail = std::string(" (") + e.what() + ")";
  }
  if (!ok) {
    fs::remove(temp, ec);
    throw InputError(name + ": cannot write image" + detail);
  }
  io_internal::CommitTemp(temp, path);
}

RgbdFrame ReadFrameFolder(const fs::path& dir) {
  std::error_code ec;
  CASCADE_INPUT_CHECK(fs::is_directory(dir, ec), dir.string() << ": frame folder not found");
  RgbdFrame frame;
  frame.name = dir.string();
  const fs::path camera_path = dir / "camera.json";
  frame.camera = ReadCameraJson(camera_path);
  fs::path rgb_path = dir / "rgb.png";
  if (!fs::exists(rgb_path, ec) && fs::exists(dir / "rgb.jpg", ec)) rgb_path = dir / "rgb.jpg";
  frame.rgb = ReadImage(rgb_path, 3, CV_8U);
  if (frame.camera.width == 0 && frame.camera.height == 0) {
    frame.camera.width = frame.rgb.cols;
    frame.camera.height = frame.rgb.rows;
  }
  frame.camera.CheckSensor(camera_path.string());
  CASCADE_INPUT_CHECK(frame.rgb.cols == frame.camera.width && frame.rgb.rows == frame.camera.height,
                      rgb_path.string() << ": image is " << frame.rgb.cols << "x" << frame.rgb.rows
                                        << " but camera.json says " << frame.camera.width << "x"
                                        << frame.camera.height);
  const fs::path depth_path = dir / "depth.png";
  if (fs::exists(depth_path, ec)) {
    const cv::Mat raw = ReadImage(depth_path, 1, CV_16U);
    CASCADE_INPUT_CHECK(raw.cols == frame.camera.width && raw.rows == frame.camera.height,
                        depth_path.string() << ": image is " << raw.cols << "x" << raw.rows
                                            << " but camera.json says " << frame.camera.width << "x"
                                            << frame.camera.height);
    frame.depth = DepthToMillimetres(raw, frame.camera.depth_scale);
    if (cv::countNonZero(frame.depth) == 0)
      std::fprintf(stderr,
                   "warning: %s: no valid depth pixel (every pixel is 0 or %d); nothing "
                   "can be detected in this frame\n",
                   depth_path.string().c_str(), kSaturatedDepth);
  }
  frame.Check();
  return frame;
}

void WriteFrameFolder(const fs::path& dir, const RgbdFrame& frame) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  CASCADE_INPUT_CHECK(fs::is_directory(dir, ec), dir.string() << ": cannot create folder");
  WriteImage(dir / "rgb.png", frame.rgb);
  if (frame.HasDepth()) {
    WriteImage(dir / "depth.png", DepthFromMillimetres(frame.depth, frame.camera.depth_scale));
  } else {
    fs::remove(dir / "depth.png", ec);  // no stale depth from an earlier frame
  }
  WriteCameraJson(dir / "camera.json", frame.camera);
}

}  // namespace cascade

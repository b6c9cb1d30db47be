// Synthetic inspection images: one part over a cluttered background under one of two lightings.
#include <opencv2/imgproc.hpp>

#include "synth/internal/rng.h"
#include "synth/synth.h"

namespace cascade {

cv::Mat RenderInspectionImage(const Renderer& renderer, int model, const Rigid3d& cam_from_model,
                              const Camera& camera, InspectionLighting lighting, uint64_t seed) {
  synth_internal::Rng rng(synth_internal::DeriveSeed(seed, 0x1d5));
  auto unit = [&](synth_internal::Rng& r) { return r.Uniform(); };
  const int w = camera.width, h = camera.height;
  // Background: value noise (a coarse random grid, cubic upsampling) in a random colour.
  cv::Mat coarse(h / 16 + 2, w / 16 + 2, CV_32F);
  for (int y = 0; y < coarse.rows; ++y)
    for (int x = 0; x < coarse.cols; ++x) coarse.at<float>(y, x) = static_cast<float>(unit(rng));
  cv::Mat noise;
  cv::resize(coarse, noise, cv::Size(w, h), 0, 0, cv::INTER_CUBIC);
  const cv::Vec3d base(40 + 150 * unit(rng), 40 + 150 * unit(rng), 40 + 150 * unit(rng));
  cv::Mat bgr(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double f = 0.6 + 0.8 * noise.at<float>(y, x);
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uint8_t>(base[0] * f),
                                          cv::saturate_cast<uint8_t>(base[1] * f),
                                          cv::saturate_cast<uint8_t>(base[2] * f));
    }
  // Clutter: shapes in random colours, of 10-160 px.
  auto colour = [&]() { return cv::Scalar(255 * unit(rng), 255 * unit(rng), 255 * unit(rng)); };
  for (int k = 0; k < 60; ++k) {
    const cv::Point c(static_cast<int>(w * unit(rng)), static_cast<int>(h * unit(rng)));
    const int a = 5 + static_cast<int>(75 * unit(rng)), b = 5 + static_cast<int>(75 * unit(rng));
    switch (k % 3) {
      case 0:
        cv::rectangle(bgr, cv::Rect(c.x - a, c.y - b, 2 * a, 2 * b), colour(), cv::FILLED);
        break;
      case 1:
        cv::ellipse(bgr, c, cv::Size(a, b), 180 * unit(rng), 0, 360, colour(), cv::FILLED);
        break;
      default:
        cv::line(bgr, c, c + cv::Point(2 * a - 80, 2 * b - 80), colour(),
                 1 + static_cast<int>(4 * unit(rng)));
    }
  }
  // The part: a ring light about the lens (light along the optical axis), or that and a spot
  // from the upper left that brightens one side.
  RenderOptions ro;
  ro.outputs = kRenderColor | kRenderMask;
  if (lighting == InspectionLighting::kRing) {
    ro.light_direction_cam = Eigen::Vector3d(0, 0, -1);
    ro.ambient = 0.25;
    ro.diffuse = 0.75;
  } else {
    ro.light_direction_cam = Eigen::Vector3d(-0.6, -0.5, -0.62).normalized();
    ro.ambient = 0.35;
    ro.diffuse = 0.85;
  }
  const Rendering part = renderer.Render(model, cam_from_model, camera, {}, ro);
  part.color.copyTo(bgr, part.mask);
  NoiseOptions noise_options;
  SimulateSensorRgb(&bgr, noise_options, synth_internal::DeriveSeed(seed, 0x1d6));
  return bgr;
}

}  // namespace cascade

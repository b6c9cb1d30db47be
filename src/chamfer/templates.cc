// Pose angles, their ranges, and the oriented edge templates rendered over them.
#include "templates/templates.h"

#include <omp.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "chamfer/chamfer.h"
#include "core/errors.h"

namespace cascade {

int AngleRange::Count() const {
  if (to <= from || step <= 0) return 1;
  return static_cast<int>(std::floor((to - from) / step + 1e-6)) + 1;
}

void PoseRanges::Check() const {
  const std::pair<const char*, const AngleRange*> all[] = {
      {"rho", &rho}, {"eps", &eps}, {"lambda", &lambda}};
  for (const auto& [name, r] : all) {
    CASCADE_INPUT_CHECK(std::isfinite(r->from) && std::isfinite(r->to) && std::isfinite(r->step),
                        "ranges: " << name << " must be finite");
    CASCADE_INPUT_CHECK(r->to >= r->from, "ranges: " << name << " needs from <= to");
    CASCADE_INPUT_CHECK(r->to == r->from || r->step >= 0.05 * kChamferDegree,
                        "ranges: " << name << " needs a step of at least 0.05 deg");
    CASCADE_INPUT_CHECK(r->to - r->from <= 360.0 * kChamferDegree,
                        "ranges: " << name << " spans more than 360 deg");
  }
  CASCADE_INPUT_CHECK(absolute || (std::abs(eps.from) < 80 * kChamferDegree &&
                                   std::abs(eps.to) < 80 * kChamferDegree &&
                                   std::abs(lambda.from) < 80 * kChamferDegree &&
                                   std::abs(lambda.to) < 80 * kChamferDegree),
                      "ranges: relative eps and lambda offsets must lie within +-80 deg");
  CASCADE_INPUT_CHECK(
      NumTemplates() <= 200000,
      "ranges: " << NumTemplates() << " templates; at most 200000 (use larger steps)");
}

PoseRanges ParsePoseRanges(const std::string& text, const std::string& where) {
  PoseRanges r;
  std::stringstream ss(text);
  std::string item;
  bool seen[3] = {false, false, false};
  bool first = true;
  while (std::getline(ss, item, ',')) {
    if (first && item == "abs") {
      r.absolute = true;
      first = false;
      continue;
    }
    first = false;
    std::vector<std::string> parts;
    std::stringstream is(item);
    std::string part;
    while (std::getline(is, part, ':')) parts.push_back(part);
    CASCADE_INPUT_CHECK(parts.size() == 4,
                        where << ": '" << item << "' is not NAME:FROM:TO:STEP (degrees)");
    int k = parts[0] == "rho" ? 0 : parts[0] == "eps" ? 1 : parts[0] == "lambda" ? 2 : -1;
    CASCADE_INPUT_CHECK(
        k >= 0, where << ": unknown angle '" << parts[0] << "' (expected rho, eps or lambda)");
    CASCADE_INPUT_CHECK(!seen[k], where << ": " << parts[0] << " given twice");
    seen[k] = true;
    double v[3];
    for (int i = 0; i < 3; ++i) {
      size_t used = 0;
      try {
        v[i] = std::stod(parts[i + 1], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      CASCADE_INPUT_CHECK(
          used == parts[i + 1].size() && used > 0 && std::isfinite(v[i]),
          where << ": '" << parts[i + 1] << "' in '" << item << "' is not a number (degrees)");
    }
    AngleRange& a = k == 0 ? r.rho : k == 1 ? r.eps : r.lambda;
    a = {v[0] * kChamferDegree, v[1] * kChamferDegree, v[2] * kChamferDegree};
    CASCADE_INPUT_CHECK(v[1] >= v[0], where << ": " << parts[0] << " needs FROM <= TO");
    CASCADE_INPUT_CHECK(v[1] == v[0] || v[2] > 0,
                        where << ": " << parts[0] << " needs a positive STEP");
  }
  CASCADE_INPUT_CHECK(seen[0] && seen[1] && seen[2],
                      where << ": give all three angles, e.g. rho:-12:12:2,eps:-12:12:2,"
                               "lambda:-12:12:2");
  try {
    r.Check();
  } catch (const InputError& e) {
    throw InputError(where + ": " + e.what());
  }
  return r;
}

std::string FormatPoseRanges(const PoseRanges& r) {
  std::ostringstream s;
  auto one = [&](const char* name, const AngleRange& a) {
    s << name << ':' << a.from / kChamferDegree << ':' << a.to / kChamferDegree << ':'
      << a.step / kChamferDegree;
  };
  if (r.absolute) s << "abs,";
  one("rho", r.rho);
  s << ',';
  one("eps", r.eps);
  s << ',';
  one("lambda", r.lambda);
  return s.str();
}

Eigen::Matrix3d PoseAnglesRotation(const Eigen::Vector3d& a, bool absolute,
                                   const Eigen::Matrix3d& reference_rotation) {
  if (absolute) return LookAtRotation(a[0], a[1], a[2]);
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(a[1], Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(a[2], Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(a[0], Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  return r * reference_rotation;
}

Eigen::Vector3d RelativePoseAngles(const Eigen::Matrix3d& rotation,
                                   const Eigen::Matrix3d& reference_rotation) {
  // M = Rx(e) Ry(l) Rz(r): M02 = sin l, M12 = -sin e cos l, M22 = cos e cos l,
  // M01 = -cos l sin r, M00 = cos l cos r.
  const Eigen::Matrix3d m = rotation * reference_rotation.transpose();
  const double l = std::asin(std::clamp(m(0, 2), -1.0, 1.0));
  const double e = std::atan2(-m(1, 2), m(2, 2));
  const double r = std::atan2(-m(0, 1), m(0, 0));
  return {r, e, l};
}

void ChamferTemplateOptions::Check() const {
  CASCADE_INPUT_CHECK(crease_angle > 0 && crease_angle < M_PI,
                      "inspect.templates.crease_angle_deg must lie in (0, 180)");
  CASCADE_INPUT_CHECK(depth_jump > 0, "inspect.templates.depth_jump_mm must be positive");
  CASCADE_INPUT_CHECK(texture_canny_low > 0 && texture_canny_low <= texture_canny_high,
                      "inspect.templates texture Canny thresholds must satisfy 0 < low <= high");
  CASCADE_INPUT_CHECK(max_points >= 10 && max_points <= 5000,
                      "inspect.templates.max_points must lie in [10, 5000]");
  CASCADE_INPUT_CHECK(min_points >= 1 && min_points <= max_points,
                      "inspect.templates.min_points must lie in [1, max_points]");
}

namespace {

uint8_t OrientationBin(double gx, double gy) {
  double theta = std::atan2(gy, gx);
  if (theta < 0) theta += M_PI;
  if (theta >= M_PI) theta -= M_PI;
  const int bin = static_cast<int>(theta / (M_PI / kChamferOrientations));
  return static_cast<uint8_t>(std::min(bin, kChamferOrientations - 1));
}

}  // namespace

std::vector<EdgePoint> ExtractTemplateEdges(const Rendering& rendering, const cv::Point& anchor,
                                            const ChamferTemplateOptions& options) {
  const cv::Mat& mask = rendering.mask;
  const cv::Mat& depth = rendering.depth;
  const cv::Mat& normals = rendering.normals;
  CASCADE_CHECK(!mask.empty() && !depth.empty() && !normals.empty() && rendering.stride == 1,
                "ExtractTemplateEdges needs depth, normals and mask at stride 1");
  const int w = mask.cols, h = mask.rows;
  const float cos_crease = static_cast<float>(std::cos(options.crease_angle));
  cv::Mat edge(h, w, CV_8U, cv::Scalar(0));
  for (int y = 0; y < h; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      if (!m[x]) continue;
      // Silhouette: a hit pixel with a missed 4-neighbour (or on the region's border).
      bool on = x == 0 || y == 0 || x == w - 1 || y == h - 1 || !m[x - 1] || !m[x + 1] ||
                !mask.ptr<uint8_t>(y - 1)[x] || !mask.ptr<uint8_t>(y + 1)[x];
      if (!on) {
        const cv::Vec3f n = normals.at<cv::Vec3f>(y, x);
        const float z = depth.at<float>(y, x);
        const cv::Point nb[2] = {{x + 1, y}, {x, y + 1}};
        for (const cv::Point& q : nb) {
          const cv::Vec3f nq = normals.at<cv::Vec3f>(q);
          if (n.dot(nq) < cos_crease || std::abs(depth.at<float>(q) - z) > options.depth_jump)
            on = true;
        }
      }
      if (on) edge.at<uint8_t>(y, x) = 255;
    }
  }
  // Texture: Canny edges of the albedo (vertex colours) at least 2 px inside the silhouette.
  cv::Mat albedo_grey;
  if (options.texture_edges && !rendering.color.empty()) {
    cv::cvtColor(rendering.color, albedo_grey, cv::COLOR_BGR2GRAY);
    cv::Mat texture, inner;
    cv::GaussianBlur(albedo_grey, albedo_grey, cv::Size(0, 0), 1.0);
    cv::Canny(albedo_grey, texture, options.texture_canny_low, options.texture_canny_high, 3, true);
    cv::erode(mask, inner, cv::Mat(), cv::Point(-1, -1), 2);
    texture &= inner;
    edge |= texture;
  }
  // Orientation: the structure tensor of the mask, the normals and the albedo (Sobel), whose
  // principal direction is the gradient's across the edge.
  cv::Mat channels[5];
  mask.convertTo(channels[0], CV_32F, 1.0 / 255.0);
  cv::GaussianBlur(channels[0], channels[0], cv::Size(3, 3), 0.8);
  cv::Mat n3[3];
  cv::split(normals, n3);
  for (int c = 0; c < 3; ++c) channels[c + 1] = n3[c];
  int num_channels = 4;
  if (!albedo_grey.empty()) albedo_grey.convertTo(channels[num_channels++], CV_32F, 1.0 / 255.0);
  cv::Mat jxx(h, w, CV_32F, cv::Scalar(0)), jxy = jxx.clone(), jyy = jxx.clone();
  for (int c = 0; c < num_channels; ++c) {
    cv::Mat gx, gy;
    cv::Sobel(channels[c], gx, CV_32F, 1, 0, 3);
    cv::Sobel(channels[c], gy, CV_32F, 0, 1, 3);
    jxx += gx.mul(gx);
    jxy += gx.mul(gy);
    jyy += gy.mul(gy);
  }
  std::vector<cv::Point> pixels;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (edge.at<uint8_t>(y, x)) pixels.push_back({x, y});
  // An even spread of at most max_points: one pixel per cell of a square grid, the cell the
  // smallest that keeps the count within the limit.
  std::vector<cv::Point> kept = pixels;
  for (int cell = 2; static_cast<int>(kept.size()) > options.max_points; ++cell) {
    kept.clear();
    const int gw = (w + cell - 1) / cell;
    std::vector<uint8_t> used(static_cast<size_t>(gw) * ((h + cell - 1) / cell), 0);
    for (const cv::Point& p : pixels) {
      uint8_t& u = used[static_cast<size_t>(p.y / cell) * gw + p.x / cell];
      if (u) continue;
      u = 1;
      kept.push_back(p);
    }
  }
  std::vector<EdgePoint> points;
  points.reserve(kept.size());
  for (const cv::Point& p : kept) {
    const double a = jxx.at<float>(p), b = jxy.at<float>(p), c = jyy.at<float>(p);
    // Principal eigenvector angle of [[a b][b c]]: 0.5 atan2(2b, a - c).
    const double theta = 0.5 * std::atan2(2 * b, a - c);
    EdgePoint e;
    e.x = static_cast<int16_t>(p.x + rendering.roi.x - anchor.x);
    e.y = static_cast<int16_t>(p.y + rendering.roi.y - anchor.y);
    e.orientation = OrientationBin(std::cos(theta), std::sin(theta));
    points.push_back(e);
  }
  return points;
}

std::vector<ChamferTemplate> RenderChamferTemplates(const Renderer& renderer, int model,
                                                    const Camera& camera, const Rigid3d& reference,
                                                    const PoseRanges& ranges,
                                                    const ChamferTemplateOptions& options,
                                                    ProgressBar* progress) {
  ranges.Check();
  options.Check();
  CASCADE_INPUT_CHECK(reference.translation.z() > 0,
                      "reference pose: t must place the part in front of the camera (z > 0)");
  const Eigen::Vector2d a = camera.Project(reference.translation);
  const cv::Point anchor(static_cast<int>(std::lround(a.x())),
                         static_cast<int>(std::lround(a.y())));
  const int nr = ranges.rho.Count(), ne = ranges.eps.Count(), nl = ranges.lambda.Count();
  const int n = nr * ne * nl;
  std::vector<ChamferTemplate> out(n);
  RenderOptions ro;
  ro.outputs = kRenderDepth | kRenderNormals | kRenderMask;
  if (options.texture_edges) {
    // Albedo only: the vertex colours without shading.
    ro.outputs |= kRenderColor;
    ro.ambient = 1.0;
    ro.diffuse = 0.0;
  }
  ro.smooth_normals = false;
#pragma omp parallel for schedule(dynamic, 4)
  for (int i = 0; i < n; ++i) {
    ChamferTemplate& t = out[i];
    t.grid[0] = i / (ne * nl);
    t.grid[1] = (i / nl) % ne;
    t.grid[2] = i % nl;
    t.angles = {ranges.rho.Value(t.grid[0]), ranges.eps.Value(t.grid[1]),
                ranges.lambda.Value(t.grid[2])};
    t.rotation = PoseAnglesRotation(t.angles, ranges.absolute, reference.rotation);
    // A region around the anchor, doubled until the silhouette no longer touches its border.
    int half = 64;
    Rendering r;
    for (;;) {
      RenderRegion region;
      region.roi = cv::Rect(anchor.x - half, anchor.y - half, 2 * half + 1, 2 * half + 1) &
                   cv::Rect(0, 0, camera.width, camera.height);
      r = renderer.Render(model, Rigid3d(t.rotation, reference.translation), camera, region, ro);
      cv::Rect box = cv::boundingRect(r.mask);
      const bool touches =
          box.area() > 0 &&
          (box.x == 0 || box.y == 0 || box.br().x == r.mask.cols || box.br().y == r.mask.rows);
      const bool at_image = region.roi.width < 2 * half + 1 || region.roi.height < 2 * half + 1;
      if (!touches || at_image || half >= 2048) break;
      half *= 2;
    }
    t.points = ExtractTemplateEdges(r, anchor, options);
    double sum = 0;
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    for (size_t k = 0; k < t.points.size(); ++k) {
      const EdgePoint& p = t.points[k];
      sum += std::hypot(p.x, p.y);
      if (k == 0 || p.x < x0) x0 = p.x;
      if (k == 0 || p.y < y0) y0 = p.y;
      if (k == 0 || p.x > x1) x1 = p.x;
      if (k == 0 || p.y > y1) y1 = p.y;
    }
    t.radius = t.points.empty() ? 0.0 : sum / t.points.size();
    t.extent = cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
    if (progress) progress->Advance();
  }
  if (progress) progress->Finish();
  int too_few = 0;
  for (const ChamferTemplate& t : out)
    if (static_cast<int>(t.points.size()) < options.min_points) ++too_few;
  CASCADE_INPUT_CHECK(
      too_few == 0, "reference pose: the part shows fewer than "
                        << options.min_points << " edge pixels in " << too_few << " of " << n
                        << " views of the ranges (is it in the image, and at the right distance?)");
  return out;
}

}  // namespace cascade

// 2D detection: box matching, DR/FPPI curves, COCO AP, their CSV file and plot.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "core/errors.h"
#include "core/image_ops.h"
#include "eval/eval.h"
#include "eval/internal.h"

namespace cascade {

using eval_internal::DrawBottomTickLabel;
using eval_internal::DrawLeftTickLabel;
using eval_internal::DrawLegendEntry;
using eval_internal::DrawPlotLine;
using eval_internal::DrawVerticalLabel;
using eval_internal::Format;
using eval_internal::ObjectName;
using eval_internal::PlotColor;

void Detection2dOptions::Check() const {
  CASCADE_INPUT_CHECK(iou > 0 && iou <= 1, "detection2d.iou must be in (0, 1], got " << iou);
  CASCADE_INPUT_CHECK(min_visib_fract >= 0 && min_visib_fract <= 1,
                      "detection2d.min_visib_fract must be in [0, 1], got " << min_visib_fract);
}

namespace {

enum class Outcome { kTrue, kFalse, kIgnored };

bool Ignored(const GtBox2d& gt, const Detection2dOptions& options) {
  return gt.bbox_visib.empty() || gt.visib_fract < options.min_visib_fract;
}

// Indices of `detections`, best score first (ties in input order).
std::vector<size_t> ByScore(const std::vector<Detection2d>& detections) {
  std::vector<size_t> order(detections.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return detections[a].score > detections[b].score; });
  return order;
}

// The outcome of each detection at IoU threshold `iou` (the matching of eval.h).
std::vector<Outcome> Match(const std::vector<GtBox2d>& gts,
                           const std::vector<Detection2d>& detections, double iou,
                           const Detection2dOptions& options) {
  // Per (image, object): the instances, non-ignored first.
  std::map<std::pair<int, int>, std::vector<size_t>> instances;
  for (size_t g = 0; g < gts.size(); ++g) instances[{gts[g].im_key, gts[g].obj_id}].push_back(g);
  for (auto& [key, list] : instances)
    std::stable_partition(list.begin(), list.end(),
                          [&](size_t g) { return !Ignored(gts[g], options); });
  std::vector<bool> taken(gts.size(), false);
  std::vector<Outcome> outcome(detections.size(), Outcome::kFalse);
  for (size_t d : ByScore(detections)) {
    const auto it = instances.find({detections[d].im_key, detections[d].obj_id});
    if (it == instances.end()) continue;
    int best = -1;
    double best_iou = 0.0;
    for (size_t g : it->second) {
      // A non-ignored match found: the ignored instances (after it) are not looked at.
      if (best >= 0 && !Ignored(gts[best], options) && Ignored(gts[g], options)) break;
      if (taken[g]) continue;
      const double v = BoxIoU(detections[d].bbox, gts[g].bbox_visib);
      if (v >= iou && (best < 0 || v > best_iou)) {
        best = static_cast<int>(g);
        best_iou = v;
      }
    }
    if (best < 0) continue;
    taken[best] = true;
    outcome[d] = Ignored(gts[best], options) ? Outcome::kIgnored : Outcome::kTrue;
  }
  return outcome;
}

// The non-ignored detections of `obj_id` (0: all), best score first.
std::vector<size_t> Judged(const std::vector<Detection2d>& detections,
                           const std::vector<Outcome>& outcome, int obj_id) {
  std::vector<size_t> out;
  for (size_t d : ByScore(detections))
    if (outcome[d] != Outcome::kIgnored && (obj_id == 0 || detections[d].obj_id == obj_id))
      out.push_back(d);
  return out;
}

int Positives(const std::vector<GtBox2d>& gts, int obj_id, const Detection2dOptions& options) {
  int n = 0;
  for (const GtBox2d& g : gts) n += !Ignored(g, options) && (obj_id == 0 || g.obj_id == obj_id);
  return n;
}

std::vector<DrFppiPoint> Curve(const std::vector<GtBox2d>& gts,
                               const std::vector<Detection2d>& detections,
                               const std::vector<Outcome>& outcome, int obj_id, int num_images,
                               const Detection2dOptions& options) {
  const std::vector<size_t> judged = Judged(detections, outcome, obj_id);
  const int positives = Positives(gts, obj_id, options);
  std::vector<DrFppiPoint> curve;
  int tp = 0, fp = 0;
  for (size_t i = 0; i < judged.size(); ++i) {
    const Detection2d& d = detections[judged[i]];
    (outcome[judged[i]] == Outcome::kTrue ? tp : fp)++;
    // One point per distinct score: after the last detection of that score.
    if (i + 1 < judged.size() && detections[judged[i + 1]].score == d.score) continue;
    curve.push_back({d.score, positives > 0 ? static_cast<double>(tp) / positives : 0.0,
                     static_cast<double>(fp) / num_images});
  }
  return curve;
}

void CheckInputs(int num_images, const Detection2dOptions& options) {
  options.Check();
  CASCADE_INPUT_CHECK(num_images >= 1, "DR/FPPI needs at least one image, got " << num_images);
}

}  // namespace

std::vector<DrFppiPoint> DrFppiCurve(const std::vector<GtBox2d>& gts,
                                     const std::vector<Detection2d>& detections, int num_images,
                                     const Detection2dOptions& options) {
  CheckInputs(num_images, options);
  return Curve(gts, detections, Match(gts, detections, options.iou, options), 0, num_images,
               options);
}

std::map<int, std::vector<DrFppiPoint>> DrFppiCurvesPerObject(
    const std::vector<GtBox2d>& gts, const std::vector<Detection2d>& detections, int num_images,
    const Detection2dOptions& options) {
  CheckInputs(num_images, options);
  const std::vector<Outcome> outcome = Match(gts, detections, options.iou, options);
  std::map<int, std::vector<DrFppiPoint>> curves;
  for (const GtBox2d& g : gts) curves[g.obj_id];
  for (const Detection2d& d : detections) curves[d.obj_id];
  for (auto& [obj_id, curve] : curves)
    curve = Curve(gts, detections, outcome, obj_id, num_images, options);
  return curves;
}

double DetectionRateAtFppi(const std::vector<DrFppiPoint>& curve, double fppi) {
  double best = 0.0;
  for (const DrFppiPoint& p : curve)
    if (p.fppi <= fppi) best = std::max(best, p.detection_rate);
  return best;
}

Ap2d AveragePrecisionCoco(const std::vector<GtBox2d>& gts,
                          const std::vector<Detection2d>& detections,
                          const Detection2dOptions& options) {
  options.Check();
  // The thresholds as pycocotools' np.linspace computes them.
  constexpr int kIous = 10, kRecalls = 101;
  std::vector<double> ious(kIous), recalls(kRecalls);
  for (int t = 0; t < kIous; ++t) ious[t] = 0.5 + t * ((0.95 - 0.5) / (kIous - 1));
  ious.back() = 0.95;
  for (int r = 0; r < kRecalls; ++r) recalls[r] = r * (1.0 / (kRecalls - 1));
  recalls.back() = 1.0;

  std::map<int, int> positives;  // objects with a non-ignored instance
  for (const GtBox2d& g : gts)
    if (!Ignored(g, options)) ++positives[g.obj_id];
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Ap2d out;
  out.ap = out.ap50 = out.ap75 = nan;
  if (positives.empty()) return out;
  std::vector<double> per_iou(kIous, 0.0);
  for (int t = 0; t < kIous; ++t) {
    const std::vector<Outcome> outcome = Match(gts, detections, ious[t], options);
    for (const auto& [obj_id, n] : positives) {
      std::vector<double> recall, precision;
      int tp = 0, fp = 0;
      for (size_t d : Judged(detections, outcome, obj_id)) {
        (outcome[d] == Outcome::kTrue ? tp : fp)++;
        recall.push_back(static_cast<double>(tp) / n);
        precision.push_back(static_cast<double>(tp) / (tp + fp));
      }
      for (size_t i = precision.size(); i-- > 1;)
        precision[i - 1] = std::max(precision[i - 1], precision[i]);
      double sum = 0.0;
      for (double r : recalls) {
        const size_t i = std::lower_bound(recall.begin(), recall.end(), r) - recall.begin();
        if (i < precision.size()) sum += precision[i];
      }
      const double ap = sum / kRecalls;
      per_iou[t] += ap / positives.size();
      out.per_object[obj_id] += ap / kIous;
    }
  }
  out.ap = std::accumulate(per_iou.begin(), per_iou.end(), 0.0) / kIous;
  out.ap50 = per_iou[0];
  out.ap75 = per_iou[5];
  return out;
}

void WriteDrFppiCsv(const std::filesystem::path& path, const std::vector<DrFppiPoint>& overall,
                    const std::map<int, std::vector<DrFppiPoint>>& per_object) {
  std::string text = "obj_id,threshold,detection_rate,fppi\n";
  const auto rows = [&](int obj_id, const std::vector<DrFppiPoint>& curve) {
    for (const DrFppiPoint& p : curve) {
      char line[128];
      std::snprintf(line, sizeof(line), "%d,%.7g,%.6f,%.6f\n", obj_id, p.threshold,
                    p.detection_rate, p.fppi);
      text += line;
    }
  };
  for (const auto& [obj_id, curve] : per_object) rows(obj_id, curve);
  rows(0, overall);
  WriteTextAtomic(path, text);
}

cv::Mat DrawDrFppiPlot(const std::vector<DrFppiPoint>& overall,
                       const std::map<int, std::vector<DrFppiPoint>>& per_object,
                       const std::map<int, std::string>& names) {
  const int width = 900, height = 600, left = 80, right = 230, top = 50, bottom = 70;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int pw = width - left - right, ph = height - top - bottom;
  const double x_min = 0.01, x_max = 10.0;
  const double decades = std::log10(x_max / x_min);
  const auto px = [&](double fppi, double rate) {
    const double u = std::log10(std::clamp(fppi, x_min, x_max) / x_min) / decades;
    return cv::Point2d(left + u * pw, top + (1.0 - rate) * ph);
  };
  const cv::Scalar black(0, 0, 0), grey(215, 215, 215), light(238, 238, 238);
  const int font = cv::FONT_HERSHEY_SIMPLEX;

  // Grid: detection rate every 0.1; FPPI at 1, 2, ..., 9 times each power of ten, labelled at the
  // powers.
  for (int i = 0; i <= 10; ++i) {
    const double rate = i / 10.0;
    cv::line(img, px(x_min, rate), px(x_max, rate), grey, 1, cv::LINE_AA);
    DrawLeftTickLabel(img, Format("%.1f", rate), px(x_min, rate));
  }
  for (double decade = x_min; decade < x_max * 1.001; decade *= 10) {
    for (int m = 2; m <= 9 && decade * m < x_max * 1.001; ++m)
      cv::line(img, px(decade * m, 0), px(decade * m, 1), light, 1, cv::LINE_AA);
    cv::line(img, px(decade, 0), px(decade, 1), grey, 1, cv::LINE_AA);
    DrawBottomTickLabel(img, Format("%g", decade), px(decade, 0));
  }
  cv::rectangle(img, cv::Point(left, top), cv::Point(left + pw, top + ph), black, 1);
  cv::putText(img, "false positives per image (log)", cv::Point(left + pw / 2 - 130, height - 20),
              font, 0.55, black, 1, cv::LINE_AA);
  DrawVerticalLabel(img, "detection rate", 12, top + ph / 2);
  cv::putText(img, "Detection rate vs FPPI", cv::Point(left, 32), font, 0.7, black, 2, cv::LINE_AA);

  // Curves, cut where the FPPI leaves the axis (interpolated in log FPPI).
  const auto curve = [&](const std::vector<DrFppiPoint>& points, const cv::Scalar& color,
                         int thickness) {
    for (size_t i = 0; i + 1 < points.size(); ++i) {
      const DrFppiPoint &a = points[i], &b = points[i + 1];
      if (a.fppi > x_max) break;
      double rate = b.detection_rate, fppi = b.fppi;
      if (b.fppi > x_max) {
        const double la = std::log10(std::max(a.fppi, x_min)), lb = std::log10(b.fppi);
        const double t = (std::log10(x_max) - la) / (lb - la);
        rate = a.detection_rate + t * (b.detection_rate - a.detection_rate);
        fppi = x_max;
      }
      DrawPlotLine(img, px(a.fppi, a.detection_rate), px(fppi, rate), color, thickness, false);
    }
    if (points.size() == 1 && points[0].fppi <= x_max)
      cv::circle(img, px(points[0].fppi, points[0].detection_rate), thickness + 1, color,
                 cv::FILLED, cv::LINE_AA);
  };
  size_t index = 0;
  for (const auto& [obj_id, points] : per_object) curve(points, PlotColor(index++), 2);
  curve(overall, black, 4);

  // Legend on the right.
  int y = top + 10;
  const int lx = left + pw + 15;
  index = 0;
  for (const auto& [obj_id, points] : per_object) {
    std::string label = ObjectName(obj_id, names);
    if (label.size() > 22) label = label.substr(0, 22);
    DrawLegendEntry(img, lx, y, label, PlotColor(index++), 2, false);
    y += 22;
  }
  DrawLegendEntry(img, lx, y, "all objects", black, 4, false);
  return img;
}

}  // namespace cascade

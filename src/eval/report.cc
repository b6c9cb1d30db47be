// Recognition tables (CSV, Markdown), the report plots and the drawing helpers of eval/internal.h.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "eval/eval.h"
#include "eval/internal.h"

namespace cascade {

namespace eval_internal {

std::string Format(const char* format, double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, v);
  return buffer;
}

std::string ObjectName(int obj_id, const std::map<int, std::string>& names) {
  const auto it = names.find(obj_id);
  std::string s = "obj " + std::to_string(obj_id);
  if (it != names.end() && !it->second.empty()) s += std::string(" ") + it->second;
  return s;
}

cv::Scalar PlotColor(size_t i) {
  static const cv::Scalar kColors[] = {
      {180, 119, 31}, {14, 127, 255},  {44, 160, 44},   {40, 39, 214},  {189, 103, 148},
      {75, 86, 140},  {194, 119, 227}, {127, 127, 127}, {34, 189, 188}, {207, 190, 23}};
  return kColors[i % 10];
}

void DrawPlotLine(cv::Mat& img, cv::Point2d a, cv::Point2d b, const cv::Scalar& color,
                  int thickness, bool dashed) {
  if (!dashed) {
    cv::line(img, a, b, color, thickness, cv::LINE_AA);
    return;
  }
  const double len = cv::norm(b - a);
  const int dashes = std::max(1, static_cast<int>(len / 8));
  for (int d = 0; d < dashes; d += 2) {
    const cv::Point2d p = a + (b - a) * (static_cast<double>(d) / dashes);
    const cv::Point2d q = a + (b - a) * (std::min(d + 1.0, 1.0 * dashes) / dashes);
    cv::line(img, p, q, color, thickness, cv::LINE_AA);
  }
}

void DrawLeftTickLabel(cv::Mat& img, const std::string& label, cv::Point2d at) {
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  int base = 0;
  const cv::Size s = cv::getTextSize(label, font, 0.45, 1, &base);
  cv::putText(
      img, label,
      cv::Point(static_cast<int>(at.x) - 8 - s.width, static_cast<int>(at.y) + s.height / 2), font,
      0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
}

void DrawBottomTickLabel(cv::Mat& img, const std::string& label, cv::Point2d at) {
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  int base = 0;
  const cv::Size s = cv::getTextSize(label, font, 0.45, 1, &base);
  cv::putText(
      img, label,
      cv::Point(static_cast<int>(at.x) - s.width / 2, static_cast<int>(at.y) + s.height + 8), font,
      0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
}

void DrawVerticalLabel(cv::Mat& img, const std::string& label, int x, int center_y) {
  // Drawn horizontally, then rotated.
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  int base = 0;
  const cv::Size s = cv::getTextSize(label, font, 0.55, 1, &base);
  cv::Mat text(s.height + base + 4, s.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(text, label, cv::Point(2, s.height + 1), font, 0.55, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  cv::Mat rotated;
  cv::rotate(text, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  const int y = center_y - rotated.rows / 2;
  if (y >= 0 && y + rotated.rows <= img.rows && x >= 0 && x + rotated.cols <= img.cols)
    rotated.copyTo(img(cv::Rect(x, y, rotated.cols, rotated.rows)));
}

void DrawLegendEntry(cv::Mat& img, int x, int y, const std::string& label, const cv::Scalar& color,
                     int thickness, bool dashed) {
  if (dashed) {
    cv::line(img, cv::Point(x, y), cv::Point(x + 10, y), color, thickness, cv::LINE_AA);
    cv::line(img, cv::Point(x + 18, y), cv::Point(x + 28, y), color, thickness, cv::LINE_AA);
  } else {
    cv::line(img, cv::Point(x, y), cv::Point(x + 28, y), color, thickness, cv::LINE_AA);
  }
  cv::putText(img, label, cv::Point(x + 36, y + 5), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
}

}  // namespace eval_internal

using eval_internal::Format;
using eval_internal::ObjectName;

void WriteRecognitionCsv(const std::filesystem::path& path, const RecognitionTable& table) {
  std::string text = "obj_id,targets";
  for (double k : table.km) text += Format(",km_%.2f", k);
  text += "\n";
  const auto row = [&](int id, int targets, const std::vector<double>& rate) {
    text += std::to_string(id) + "," + std::to_string(targets);
    for (double r : rate) text += Format(",%.2f", 100.0 * r);
    text += "\n";
  };
  for (const RecognitionRow& r : table.objects) row(r.obj_id, r.targets, r.rate);
  row(0, table.pooled.targets, table.average);
  row(-1, table.pooled.targets, table.pooled.rate);
  WriteTextAtomic(path, text);
}

std::string RecognitionMarkdown(const RecognitionTable& table, double km_highlight,
                                const std::map<int, std::string>& names) {
  const int h = table.KmIndex(km_highlight);
  std::string md;
  md += "| object | targets |";
  if (h >= 0) md += std::string(" **k_m = ") + Format("%.2f", table.km[h]) + "** |";
  for (size_t i = 0; i < table.km.size(); ++i)
    if (static_cast<int>(i) != h) md += std::string(" ") + Format("%.2f", table.km[i]) + " |";
  md += "\n|---|---:|";
  for (size_t i = 0; i < table.km.size(); ++i) md += "---:|";
  md += "\n";
  const auto row = [&](const std::string& name, int targets, const std::vector<double>& rate,
                       bool bold) {
    const std::string b = bold ? "**" : "";
    md += std::string("| ") + b + name + b + " | " + std::to_string(targets) + " |";
    if (h >= 0) md += std::string(" **") + Format("%.1f", 100.0 * rate[h]) + "** |";
    for (size_t i = 0; i < rate.size(); ++i)
      if (static_cast<int>(i) != h) md += std::string(" ") + Format("%.1f", 100.0 * rate[i]) + " |";
    md += "\n";
  };
  for (const RecognitionRow& r : table.objects)
    row(ObjectName(r.obj_id, names), r.targets, r.rate, false);
  if (!table.km.empty()) {
    row("Average (of objects)", table.pooled.targets, table.average, true);
    row("All targets (pooled)", table.pooled.targets, table.pooled.rate, false);
  }
  return md;
}

cv::Mat DrawRecognitionPlot(const RecognitionTable& table,
                            const std::map<int, std::string>& names) {
  const int width = 900, height = 600;
  const int left = 80, right = 230, top = 50, bottom = 70;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int pw = width - left - right, ph = height - top - bottom;
  const double x_max = table.km.empty() ? 0.5 : std::max(0.5, table.km.back());
  const auto px = [&](double k, double rate) {
    return cv::Point2d(left + k / x_max * pw, top + (1.0 - rate) * ph);
  };
  const cv::Scalar black(0, 0, 0), grey(215, 215, 215);
  const int font = cv::FONT_HERSHEY_SIMPLEX;

  // Grid, ticks and labels.
  for (int i = 0; i <= 10; ++i) {
    const double rate = i / 10.0;
    const cv::Point2d a = px(0, rate), b = px(x_max, rate);
    cv::line(img, a, b, grey, 1, cv::LINE_AA);
    eval_internal::DrawLeftTickLabel(img, std::to_string(i * 10), a);
  }
  const int x_ticks = static_cast<int>(std::round(x_max / 0.05));
  for (int i = 0; i <= x_ticks; ++i) {
    const double k = i * 0.05;
    const cv::Point2d a = px(k, 0), b = px(k, 1);
    cv::line(img, a, b, grey, 1, cv::LINE_AA);
    if (i % 2 == 0 || x_ticks <= 10) eval_internal::DrawBottomTickLabel(img, Format("%.2f", k), a);
  }
  cv::rectangle(img, cv::Point(left, top), cv::Point(left + pw, top + ph), black, 1);
  cv::putText(img, "k_m (fraction of the object diameter)",
              cv::Point(left + pw / 2 - 150, height - 20), font, 0.55, black, 1, cv::LINE_AA);
  eval_internal::DrawVerticalLabel(img, "recognition rate [%]", 12, top + ph / 2);
  cv::putText(img, "Recognition rate vs k_m", cv::Point(left, 32), font, 0.7, black, 2,
              cv::LINE_AA);

  // Curves: one colour per object, the average thick and dashed.
  const auto curve = [&](const std::vector<double>& rate, const cv::Scalar& color, int thickness,
                         bool dashed) {
    for (size_t i = 0; i + 1 < rate.size(); ++i) {
      eval_internal::DrawPlotLine(img, px(table.km[i], rate[i]), px(table.km[i + 1], rate[i + 1]),
                                  color, thickness, dashed);
    }
    for (size_t i = 0; i < rate.size(); ++i)
      cv::circle(img, px(table.km[i], rate[i]), thickness + 1, color, cv::FILLED, cv::LINE_AA);
  };
  for (size_t i = 0; i < table.objects.size(); ++i)
    curve(table.objects[i].rate, eval_internal::PlotColor(i), 2, false);
  if (!table.km.empty()) curve(table.average, black, 3, true);

  // Legend on the right.
  int y = top + 10;
  const int lx = left + pw + 15;
  const auto legend = [&](const std::string& label, const cv::Scalar& color, int thickness,
                          bool dashed) {
    eval_internal::DrawLegendEntry(img, lx, y, label, color, thickness, dashed);
    y += 22;
  };
  for (size_t i = 0; i < table.objects.size(); ++i) {
    std::string label = ObjectName(table.objects[i].obj_id, names);
    if (label.size() > 22) label = label.substr(0, 22);
    legend(label, eval_internal::PlotColor(i), 2, false);
  }
  if (!table.km.empty()) legend("average", black, 3, true);
  return img;
}

std::vector<PrecisionRecallPoint> PrecisionRecall(std::vector<ScoredDetection> detections,
                                                  int instances) {
  std::stable_sort(
      detections.begin(), detections.end(),
      [](const ScoredDetection& a, const ScoredDetection& b) { return a.score > b.score; });
  std::vector<PrecisionRecallPoint> curve;
  int all = 0, good = 0;
  for (size_t i = 0; i < detections.size(); ++i) {
    ++all;
    good += detections[i].true_positive;
    // One point per distinct score: after the last detection of that score.
    if (i + 1 < detections.size() && detections[i + 1].score == detections[i].score) continue;
    curve.push_back({detections[i].score, static_cast<double>(good) / all,
                     instances > 0 ? std::min(1.0, static_cast<double>(good) / instances) : 0.0});
  }
  return curve;
}

cv::Mat DrawPrecisionRecallPlot(const std::vector<PrecisionRecallPoint>& curve, double threshold) {
  const int width = 700, height = 600, left = 80, right = 30, top = 50, bottom = 70;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int pw = width - left - right, ph = height - top - bottom;
  const auto px = [&](double recall, double precision) {
    return cv::Point2d(left + recall * pw, top + (1.0 - precision) * ph);
  };
  const cv::Scalar black(0, 0, 0), grey(215, 215, 215), blue(180, 119, 31), red(40, 39, 214);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  for (int i = 0; i <= 10; ++i) {
    const double v = i / 10.0;
    cv::line(img, px(0, v), px(1, v), grey, 1, cv::LINE_AA);
    cv::line(img, px(v, 0), px(v, 1), grey, 1, cv::LINE_AA);
    eval_internal::DrawLeftTickLabel(img, std::to_string(i * 10), px(0, v));
    eval_internal::DrawBottomTickLabel(img, std::to_string(i * 10), px(v, 0));
  }
  cv::rectangle(img, cv::Point(left, top), cv::Point(left + pw, top + ph), black, 1);
  cv::putText(img, "recall [%] (true detections / target instances)",
              cv::Point(left + pw / 2 - 190, height - 20), font, 0.55, black, 1, cv::LINE_AA);
  cv::putText(img, "precision [%]", cv::Point(8, top - 12), font, 0.5, black, 1, cv::LINE_AA);
  cv::putText(img, "Precision vs recall of the output score", cv::Point(left + 110, 30), font, 0.7,
              black, 2, cv::LINE_AA);
  for (size_t i = 0; i + 1 < curve.size(); ++i) {
    cv::line(img, px(curve[i].recall, curve[i].precision),
             px(curve[i + 1].recall, curve[i + 1].precision), blue, 2, cv::LINE_AA);
  }
  // The operating point: the lowest score still output, i.e. the whole curve's end.
  if (!curve.empty()) {
    const PrecisionRecallPoint& p = curve.back();
    cv::circle(img, px(p.recall, p.precision), 6, red, cv::FILLED, cv::LINE_AA);
    char label[96];
    std::snprintf(label, sizeof(label), "threshold %.2f: precision %.1f %%, recall %.1f %%",
                  threshold, 100 * p.precision, 100 * p.recall);
    cv::putText(img, label, cv::Point(left + 10, top + ph - 12), font, 0.5, red, 1, cv::LINE_AA);
  }
  return img;
}

cv::Mat DrawScalingPlot(const std::vector<ScalingPoint>& points, double km) {
  const int width = 760, height = 560, left = 80, right = 80, top = 60, bottom = 70;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int pw = width - left - right, ph = height - top - bottom;
  const cv::Scalar black(0, 0, 0), grey(215, 215, 215), blue(180, 119, 31), red(40, 39, 214);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  int max_objects = 1;
  double max_ms = 1.0;
  for (const ScalingPoint& p : points) {
    max_objects = std::max(max_objects, p.objects);
    max_ms = std::max(max_ms, p.mean_ms);
  }
  // Round the time axis up to a multiple of a power of ten's 1, 2 or 5.
  double step = std::pow(10.0, std::floor(std::log10(max_ms / 5)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (max_ms / (step * m) <= 6) {
      step *= m;
      break;
    }
  const double ms_top = step * std::ceil(max_ms / step);
  const auto px = [&](double objects, double fraction) {
    return cv::Point2d(left + objects / max_objects * pw, top + (1.0 - fraction) * ph);
  };
  for (double v = 0; v <= ms_top + 1e-9; v += step) {
    const double f = v / ms_top;
    cv::line(img, px(0, f), px(max_objects, f), grey, 1, cv::LINE_AA);
    char label[32];
    std::snprintf(label, sizeof(label), "%.0f", v);
    int base = 0;
    const cv::Size s = cv::getTextSize(label, font, 0.45, 1, &base);
    cv::putText(img, label, cv::Point(left - 8 - s.width, static_cast<int>(px(0, f).y) + 5), font,
                0.45, blue, 1, cv::LINE_AA);
  }
  for (int i = 0; i <= 10; i += 2) {
    const std::string label = std::to_string(i * 10);
    cv::putText(img, label, cv::Point(left + pw + 8, static_cast<int>(px(0, i / 10.0).y) + 5), font,
                0.45, red, 1, cv::LINE_AA);
  }
  for (const ScalingPoint& p : points) {
    const std::string label = std::to_string(p.objects);
    int base = 0;
    const cv::Size s = cv::getTextSize(label, font, 0.45, 1, &base);
    cv::line(img, px(p.objects, 0), px(p.objects, 1), grey, 1, cv::LINE_AA);
    cv::putText(img, label,
                cv::Point(static_cast<int>(px(p.objects, 0).x) - s.width / 2, top + ph + 20), font,
                0.45, black, 1, cv::LINE_AA);
  }
  cv::rectangle(img, cv::Point(left, top), cv::Point(left + pw, top + ph), black, 1);
  cv::putText(img, "objects loaded", cv::Point(left + pw / 2 - 60, height - 22), font, 0.55, black,
              1, cv::LINE_AA);
  cv::putText(img, "time per frame [ms]", cv::Point(8, top - 14), font, 0.5, blue, 1, cv::LINE_AA);
  char recall_label[64];
  std::snprintf(recall_label, sizeof(recall_label), "recall at k_m %.2f [%%]", km);
  cv::putText(img, recall_label, cv::Point(width - 230, top - 14), font, 0.5, red, 1, cv::LINE_AA);
  cv::putText(img, "Time and recall vs objects loaded", cv::Point(left + 130, 28), font, 0.7, black,
              2, cv::LINE_AA);
  for (size_t i = 0; i < points.size(); ++i) {
    const ScalingPoint& p = points[i];
    const cv::Point2d t = px(p.objects, p.mean_ms / ms_top), r = px(p.objects, p.recall);
    if (i + 1 < points.size()) {
      const ScalingPoint& q = points[i + 1];
      cv::line(img, t, px(q.objects, q.mean_ms / ms_top), blue, 2, cv::LINE_AA);
      cv::line(img, r, px(q.objects, q.recall), red, 2, cv::LINE_AA);
    }
    cv::circle(img, t, 5, blue, cv::FILLED, cv::LINE_AA);
    cv::circle(img, r, 5, red, cv::FILLED, cv::LINE_AA);
    char label[48];
    std::snprintf(label, sizeof(label), "%.0f ms (%.2fx)", p.mean_ms,
                  points.front().mean_ms > 0 ? p.mean_ms / points.front().mean_ms : 0.0);
    int base = 0;
    const cv::Size s = cv::getTextSize(label, font, 0.42, 1, &base);
    // Right of the point, or left of it near the right edge.
    const int x = t.x + 8 + s.width > left + pw ? static_cast<int>(t.x) - 8 - s.width
                                                : static_cast<int>(t.x) + 8;
    cv::putText(img, label, cv::Point(x, static_cast<int>(t.y) - 8), font, 0.42, blue, 1,
                cv::LINE_AA);
  }
  return img;
}

}  // namespace cascade

// Implementation detail of the eval module: the text and drawing helpers its plots share (defined
// in report.cc).
#pragma once

#include <map>
#include <opencv2/core.hpp>
#include <string>

namespace cascade::eval_internal {

// snprintf of one number.
std::string Format(const char* format, double v);
// "obj <id>", followed by the name when `names` has one.
std::string ObjectName(int obj_id, const std::map<int, std::string>& names);
// The colour of the i-th curve (ten, then repeated). BGR.
cv::Scalar PlotColor(size_t i);
// A line from a to b, solid or dashed.
void DrawPlotLine(cv::Mat& img, cv::Point2d a, cv::Point2d b, const cv::Scalar& color,
                  int thickness, bool dashed);
// A tick label ending 8 px left of `at`, centred on its row.
void DrawLeftTickLabel(cv::Mat& img, const std::string& label, cv::Point2d at);
// A tick label centred below `at`.
void DrawBottomTickLabel(cv::Mat& img, const std::string& label, cv::Point2d at);
// An axis label reading upwards, its left at column x, centred on row center_y.
void DrawVerticalLabel(cv::Mat& img, const std::string& label, int x, int center_y);
// A legend row at (x, y): a line sample, then the label.
void DrawLegendEntry(cv::Mat& img, int x, int y, const std::string& label, const cv::Scalar& color,
                     int thickness, bool dashed);

}  // namespace cascade::eval_internal

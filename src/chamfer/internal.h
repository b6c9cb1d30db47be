// Implementation detail of the chamfer module, shared by its .cc files.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace cascade::chamfer_internal {

// Per orientation channel, the exact Euclidean distance (px) to the nearest edge pixel of that
// channel or of its two neighbours, truncated. `bins` holds one CV_8U image per channel, 0 on the
// channel's edge pixels and 255 elsewhere.
std::vector<cv::Mat> OrientedDistances(const std::vector<cv::Mat>& bins, double truncation);

}  // namespace cascade::chamfer_internal

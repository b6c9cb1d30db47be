#include "prefilter/prefilter.h"

#include <gtest/gtest.h>

#include <random>

#include "core/errors.h"
#include "core/image_ops.h"

namespace cascade {
namespace {

TEST(Prefilter, OptionsCheck) {
  EXPECT_NO_THROW(PrefilterOptions().Check());
  PrefilterOptions o;
  o.min_edge_fraction = 1.5;
  EXPECT_THROW(o.Check(), InputError);
  o = PrefilterOptions();
  o.reference_depth = -1;
  EXPECT_THROW(o.Check(), InputError);
}

TEST(Prefilter, EdgeCounterMatchesBruteForce) {
  std::mt19937 rng(7);
  cv::Mat edges(60, 80, CV_8U);
  for (int y = 0; y < edges.rows; ++y)
    for (int x = 0; x < edges.cols; ++x) edges.at<uint8_t>(y, x) = (rng() % 5 == 0) ? 255 : 0;
  const EdgeCounter counter(edges);
  EXPECT_EQ(counter.Total(), cv::countNonZero(edges));
  for (const cv::Rect r : {cv::Rect(0, 0, 80, 60), cv::Rect(10, 5, 20, 30),
                           cv::Rect(70, 50, 30, 30), cv::Rect(-5, -5, 10, 10)}) {
    const cv::Rect clipped = r & cv::Rect(0, 0, 80, 60);
    EXPECT_EQ(counter.Count(r), cv::countNonZero(edges(clipped))) << r;
  }
  EXPECT_EQ(counter.Count(cv::Rect(100, 100, 5, 5)), 0);
}

TEST(Prefilter, WindowThresholdScalesLinearly) {
  PrefilterOptions o;
  EXPECT_DOUBLE_EQ(MinWindowEdges(200, 1.0, o), 60.0);
  EXPECT_DOUBLE_EQ(MinWindowEdges(200, 2.0, o), 120.0);
}

TEST(Prefilter, DepthScaledThresholdIgnoresFarSlopes) {
  // A 20 mm step between columns: an edge at 800 mm, not at 2400 mm when theta_e = 15 mm
  // holds at 1 m (threshold 36 mm there); with reference_depth 0 both are edges.
  cv::Mat near(10, 10, CV_32F), far(10, 10, CV_32F);
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 10; ++x) {
      near.at<float>(y, x) = 800 + (x >= 5 ? 20 : 0);
      far.at<float>(y, x) = 2400 + (x >= 5 ? 20 : 0);
    }
  EXPECT_EQ(DepthEdges(near, 15, 1000).at<uint8_t>(5, 5), 255);
  EXPECT_EQ(DepthEdges(far, 15, 1000).at<uint8_t>(5, 5), 0);
  EXPECT_EQ(DepthEdges(far, 15, 0).at<uint8_t>(5, 5), 255);
}

TEST(Prefilter, DepthFillsIsolatedDropoutsWithTheFartherNeighbour) {
  cv::Mat depth(40, 40, CV_32F, cv::Scalar(800));
  depth(cv::Rect(20, 0, 20, 40)).setTo(1200);
  depth.at<float>(10, 10) = 0;               // a dropout on the near side
  depth.at<float>(10, 20) = 0;               // on the step: takes the far side
  depth(cv::Rect(25, 25, 12, 12)).setTo(0);  // a hole larger than 5 x 5 stays unknown inside
  const cv::Mat d = PrefilterDepth(depth);
  EXPECT_FLOAT_EQ(d.at<float>(10, 10), 800);
  EXPECT_FLOAT_EQ(d.at<float>(10, 21), 1200);
  EXPECT_FLOAT_EQ(d.at<float>(31, 31), 0);
}

TEST(Prefilter, WindowsAreThoseWithEnoughEdgesInTheirLevelsBand) {
  // Two vertical depth steps: one at 800 mm, one at 1600 mm.
  cv::Mat depth(120, 160, CV_32F, cv::Scalar(800));
  depth(cv::Rect(40, 0, 40, 120)).setTo(850);
  depth(cv::Rect(80, 0, 80, 120)).setTo(1600);
  depth(cv::Rect(120, 0, 40, 120)).setTo(1700);
  const PrefilterOptions options;
  const PrefilterFrame frame = PreparePrefilter(depth, 15, {{700, 900}, {1500, 1800}}, options);
  ASSERT_EQ(frame.counters.size(), 2u);
  const std::vector<ScanLevel> levels = {{1.0, 40, 10, 5}, {1.0, 40, 10, 5}};
  long long scanned = 0;
  const std::vector<Window> windows =
      PrefilterWindows(frame, levels, {20, 20}, cv::Size(160, 120), &scanned);
  EXPECT_EQ(scanned, 2 * 13 * 9);
  int per_level[2] = {0, 0};
  for (const Window& w : windows) {
    ++per_level[w.level];
    const int count = frame.counters[w.level].Count(cv::Rect(w.x0, w.y0, 40, 40));
    EXPECT_EQ(count, w.edges);
    EXPECT_GE(w.edges, 20);
    // Level 0 counts only edge pixels at 800-850 mm (x < 80), level 1 only those at
    // 1600-1700 mm (x >= 80).
    if (w.level == 0) {
      EXPECT_LT(w.x0, 80);
    }
    if (w.level == 1) {
      EXPECT_GT(w.x0 + 40, 80);
    }
  }
  EXPECT_GT(per_level[0], 0);
  EXPECT_GT(per_level[1], 0);
  // No window is lost: brute force over the same grid.
  int expected = 0;
  for (int l = 0; l < 2; ++l)
    for (int y = 0; y + 40 <= 120; y += 10)
      for (int x = 0; x + 40 <= 160; x += 10)
        expected += frame.counters[l].Count(cv::Rect(x, y, 40, 40)) >= 20;
  EXPECT_EQ(static_cast<int>(windows.size()), expected);

  // Windows over the border: up to the overhang beyond each side, edges counted inside.
  const std::vector<ScanLevel> over = {{1.0, 40, 10, 5, 10}, {1.0, 40, 10, 5, 10}};
  scanned = 0;
  const std::vector<Window> all =
      PrefilterWindows(frame, over, {0, 20}, cv::Size(160, 120), &scanned);
  EXPECT_EQ(scanned, 2 * 15 * 11);
  int beyond = 0, level1 = 0;
  for (const Window& w : all) {
    EXPECT_GE(w.x0, -10);
    EXPECT_GE(w.y0, -10);
    EXPECT_LE(w.x0 + 40, 170);
    EXPECT_LE(w.y0 + 40, 130);
    EXPECT_EQ(w.edges, frame.counters[w.level].Count(cv::Rect(w.x0, w.y0, 40, 40)));
    beyond += w.x0 < 0 || w.y0 < 0 || w.x0 + 40 > 160 || w.y0 + 40 > 120;
    level1 += w.level == 1;
  }
  EXPECT_EQ(static_cast<int>(all.size()) - level1, 15 * 11);  // threshold 0: every window
  EXPECT_GT(beyond, 0);
  int expected1 = 0;
  for (int y = -10; y + 40 <= 130; y += 10)
    for (int x = -10; x + 40 <= 170; x += 10)
      expected1 += frame.counters[1].Count(cv::Rect(x, y, 40, 40)) >= 20;
  EXPECT_EQ(level1, expected1);
}

}  // namespace
}  // namespace cascade

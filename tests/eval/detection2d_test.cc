// 2D detection metrics (box IoU, matching with ignored instances, DR/FPPI, COCO AP, the CSV file
// and the plot) on hand-made cases with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/errors.h"
#include "eval/eval.h"

#include "core/image_ops.h"

namespace cascade {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::path(CASCADE_TEST_OUTPUT_DIR) / "eval_detection2d" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

GtBox2d Gt(int im_key, int obj_id, cv::Rect box, double visib_fract = 1.0) {
  return {im_key, obj_id, box, visib_fract};
}

Detection2d Det(int im_key, int obj_id, double score, cv::Rect box) {
  return {im_key, obj_id, score, box};
}

// Two images, two objects, three visible instances. Best score first: obj 2 false (on obj 1's box
// in image 1), obj 1 true, obj 1 false (image 2's box, but in image 1), obj 1 true, obj 2 true.
struct HandCase {
  std::vector<GtBox2d> gts = {Gt(1, 1, {10, 10, 40, 40}), Gt(2, 1, {100, 50, 30, 60}),
                              Gt(1, 2, {200, 200, 50, 50})};
  std::vector<Detection2d> detections = {
      Det(1, 2, 0.95, {10, 10, 40, 40}), Det(1, 1, 0.9, {10, 10, 40, 40}),
      Det(1, 1, 0.8, {100, 50, 30, 60}), Det(2, 1, 0.7, {100, 50, 30, 60}),
      Det(1, 2, 0.6, {200, 200, 50, 50})};
};

void ExpectPoint(const DrFppiPoint& p, double threshold, double dr, double fppi) {
  EXPECT_DOUBLE_EQ(p.threshold, threshold);
  EXPECT_NEAR(p.detection_rate, dr, 1e-12) << "at threshold " << threshold;
  EXPECT_NEAR(p.fppi, fppi, 1e-12) << "at threshold " << threshold;
}

TEST(BoxIoU, KnownBoxes) {
  EXPECT_DOUBLE_EQ(BoxIoU({0, 0, 10, 10}, {0, 0, 10, 10}), 1.0);
  EXPECT_DOUBLE_EQ(BoxIoU({0, 0, 10, 10}, {5, 0, 10, 10}), 50.0 / 150.0);
  EXPECT_DOUBLE_EQ(BoxIoU({0, 0, 10, 10}, {0, 0, 5, 10}), 0.5);
  EXPECT_DOUBLE_EQ(BoxIoU({0, 0, 10, 10}, {20, 20, 5, 5}), 0.0);
  EXPECT_DOUBLE_EQ(BoxIoU({0, 0, 10, 10}, {-1, -1, -1, -1}), 0.0);  // BOP's empty box
  EXPECT_DOUBLE_EQ(BoxIoU({0, 0, 0, 0}, {0, 0, 0, 0}), 0.0);
}

TEST(Detection2dOptions, DefaultsPassAndBadValuesFail) {
  EXPECT_NO_THROW(Detection2dOptions().Check());
  Detection2dOptions o;
  o.iou = 0;
  EXPECT_THROW(o.Check(), InputError);
  o.iou = 1.2;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.min_visib_fract = -0.1;
  EXPECT_THROW(o.Check(), InputError);
  o.min_visib_fract = 1.5;
  EXPECT_THROW(o.Check(), InputError);
  EXPECT_THROW(DrFppiCurve({}, {}, 0, {}), InputError);
}

TEST(DrFppi, PerfectDetectorHasFullRateAtZeroFppiAndApOne) {
  std::vector<GtBox2d> gts;
  std::vector<Detection2d> detections;
  for (int im = 0; im < 3; ++im) {
    for (int obj = 1; obj <= 2; ++obj) {
      const cv::Rect box(20 * im + 5, 30 * obj, 25 + im, 20 + obj);
      gts.push_back(Gt(im, obj, box));
      detections.push_back(Det(im, obj, 0.5 + 0.1 * im + 0.01 * obj, box));
    }
  }
  const std::vector<DrFppiPoint> curve = DrFppiCurve(gts, detections, 3, {});
  ASSERT_EQ(curve.size(), 6u);
  for (const DrFppiPoint& p : curve) EXPECT_EQ(p.fppi, 0.0);
  EXPECT_DOUBLE_EQ(curve.back().detection_rate, 1.0);
  EXPECT_DOUBLE_EQ(DetectionRateAtFppi(curve, 0.0), 1.0);
  const Ap2d ap = AveragePrecisionCoco(gts, detections, {});
  EXPECT_DOUBLE_EQ(ap.ap, 1.0);
  EXPECT_DOUBLE_EQ(ap.ap50, 1.0);
  EXPECT_DOUBLE_EQ(ap.ap75, 1.0);
  ASSERT_EQ(ap.per_object.size(), 2u);
  for (const auto& [obj_id, v] : ap.per_object) EXPECT_DOUBLE_EQ(v, 1.0) << obj_id;
}

TEST(DrFppi, DetectionOnIgnoredInstanceIsNeitherTrueNorFalse) {
  // Visible instance A, instance B 30 % visible, instance C with an empty box (not visible).
  const std::vector<GtBox2d> gts = {Gt(1, 1, {0, 0, 40, 40}, 0.9), Gt(1, 1, {100, 0, 40, 40}, 0.3),
                                    Gt(1, 1, {-1, -1, -1, -1}, 0.8)};
  const std::vector<Detection2d> detections = {Det(1, 1, 0.9, {0, 0, 40, 40}),
                                               Det(1, 1, 0.8, {100, 0, 40, 40})};
  const std::vector<DrFppiPoint> curve = DrFppiCurve(gts, detections, 1, {});
  // B's detection left out: one point, A the only instance counted.
  ASSERT_EQ(curve.size(), 1u);
  ExpectPoint(curve[0], 0.9, 1.0, 0.0);
  EXPECT_DOUBLE_EQ(AveragePrecisionCoco(gts, detections, {}).ap, 1.0);

  // With the visibility limit below 30 %, B counts: the detection on it is true.
  Detection2dOptions lenient;
  lenient.min_visib_fract = 0.2;
  const std::vector<DrFppiPoint> all = DrFppiCurve(gts, detections, 1, lenient);
  ASSERT_EQ(all.size(), 2u);
  ExpectPoint(all[1], 0.8, 1.0, 0.0);

  // A second detection on B is a duplicate, hence false.
  std::vector<Detection2d> twice = detections;
  twice.push_back(Det(1, 1, 0.7, {101, 1, 40, 40}));
  const std::vector<DrFppiPoint> dup = DrFppiCurve(gts, twice, 1, {});
  ASSERT_EQ(dup.size(), 2u);
  ExpectPoint(dup[1], 0.7, 1.0, 1.0);
}

TEST(DrFppi, NonIgnoredInstanceIsPreferred) {
  // The detection overlaps the ignored instance more (IoU 0.8) than the visible one (0.6): it is
  // still matched to the visible one, so it is true.
  const std::vector<GtBox2d> gts = {Gt(1, 1, {0, 0, 100, 80}, 0.1), Gt(1, 1, {0, 0, 100, 60}, 1)};
  const std::vector<Detection2d> detections = {Det(1, 1, 0.9, {0, 0, 100, 100})};
  ASSERT_DOUBLE_EQ(BoxIoU(detections[0].bbox, gts[0].bbox_visib), 0.8);
  ASSERT_DOUBLE_EQ(BoxIoU(detections[0].bbox, gts[1].bbox_visib), 0.6);
  const std::vector<DrFppiPoint> curve = DrFppiCurve(gts, detections, 1, {});
  ASSERT_EQ(curve.size(), 1u);
  ExpectPoint(curve[0], 0.9, 1.0, 0.0);
}

TEST(DrFppi, DuplicateDetectionsAreFalse) {
  const std::vector<GtBox2d> gts = {Gt(1, 1, {0, 0, 50, 50})};
  const std::vector<Detection2d> detections = {Det(1, 1, 0.8, {2, 2, 50, 50}),
                                               Det(1, 1, 0.9, {0, 0, 50, 50})};
  const std::vector<DrFppiPoint> curve = DrFppiCurve(gts, detections, 2, {});
  ASSERT_EQ(curve.size(), 2u);
  ExpectPoint(curve[0], 0.9, 1.0, 0.0);
  ExpectPoint(curve[1], 0.8, 1.0, 0.5);
  // Full recall is reached before the duplicate: AP stays 1.
  EXPECT_DOUBLE_EQ(AveragePrecisionCoco(gts, detections, {}).ap, 1.0);
}

TEST(DrFppi, HandCaseCurvesAndRateAtFppi) {
  const HandCase c;
  const std::vector<DrFppiPoint> curve = DrFppiCurve(c.gts, c.detections, 2, {});
  ASSERT_EQ(curve.size(), 5u);
  ExpectPoint(curve[0], 0.95, 0.0, 0.5);
  ExpectPoint(curve[1], 0.9, 1.0 / 3, 0.5);
  ExpectPoint(curve[2], 0.8, 1.0 / 3, 1.0);
  ExpectPoint(curve[3], 0.7, 2.0 / 3, 1.0);
  ExpectPoint(curve[4], 0.6, 1.0, 1.0);
  EXPECT_DOUBLE_EQ(DetectionRateAtFppi(curve, 0.4), 0.0);
  EXPECT_DOUBLE_EQ(DetectionRateAtFppi(curve, 0.5), 1.0 / 3);
  EXPECT_DOUBLE_EQ(DetectionRateAtFppi(curve, 0.99), 1.0 / 3);
  EXPECT_DOUBLE_EQ(DetectionRateAtFppi(curve, 1.0), 1.0);
  EXPECT_DOUBLE_EQ(DetectionRateAtFppi({}, 10.0), 0.0);

  const auto per_object = DrFppiCurvesPerObject(c.gts, c.detections, 2, {});
  ASSERT_EQ(per_object.size(), 2u);
  const std::vector<DrFppiPoint>& one = per_object.at(1);
  ASSERT_EQ(one.size(), 3u);
  ExpectPoint(one[0], 0.9, 0.5, 0.0);
  ExpectPoint(one[1], 0.8, 0.5, 0.5);
  ExpectPoint(one[2], 0.7, 1.0, 0.5);
  const std::vector<DrFppiPoint>& two = per_object.at(2);
  ASSERT_EQ(two.size(), 2u);
  ExpectPoint(two[0], 0.95, 0.0, 0.5);
  ExpectPoint(two[1], 0.6, 1.0, 0.5);
}

TEST(DrFppi, TiedScoresGiveOnePoint) {
  const std::vector<GtBox2d> gts = {Gt(1, 1, {0, 0, 10, 10}), Gt(1, 1, {50, 0, 10, 10})};
  const std::vector<Detection2d> detections = {Det(1, 1, 0.5, {0, 0, 10, 10}),
                                               Det(1, 1, 0.5, {90, 0, 10, 10}),
                                               Det(1, 1, 0.5, {50, 0, 10, 10})};
  const std::vector<DrFppiPoint> curve = DrFppiCurve(gts, detections, 4, {});
  ASSERT_EQ(curve.size(), 1u);
  ExpectPoint(curve[0], 0.5, 1.0, 0.25);
}

TEST(AveragePrecisionCoco, HandCase) {
  // Object 1 (2 instances): true, false, true -> recall 0.5, 0.5, 1; precision 1, 1/2, 2/3, made
  // non-increasing 1, 2/3, 2/3: recalls 0..0.50 (51 samples) give 1, 0.51..1 (50) give 2/3.
  // Object 2 (1 instance): false, true -> precision 0, 1/2 -> 1/2 everywhere. Exact boxes: the same
  // at every IoU threshold.
  const HandCase c;
  const Ap2d ap = AveragePrecisionCoco(c.gts, c.detections, {});
  const double one = (51 * 1.0 + 50 * 2.0 / 3) / 101, two = 0.5;
  ASSERT_EQ(ap.per_object.size(), 2u);
  EXPECT_NEAR(ap.per_object.at(1), one, 1e-12);
  EXPECT_NEAR(ap.per_object.at(2), two, 1e-12);
  EXPECT_NEAR(ap.ap, (one + two) / 2, 1e-12);
  EXPECT_NEAR(ap.ap50, (one + two) / 2, 1e-12);
  EXPECT_NEAR(ap.ap75, (one + two) / 2, 1e-12);
}

TEST(AveragePrecisionCoco, IouThresholds) {
  // IoU 0.72: true at 0.50 .. 0.70 (5 thresholds), false at 0.75 .. 0.95.
  const std::vector<GtBox2d> gts = {Gt(1, 3, {0, 0, 100, 100})};
  const std::vector<Detection2d> detections = {Det(1, 3, 0.9, {0, 0, 100, 72})};
  const Ap2d ap = AveragePrecisionCoco(gts, detections, {});
  EXPECT_NEAR(ap.ap, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(ap.ap50, 1.0);
  EXPECT_DOUBLE_EQ(ap.ap75, 0.0);
  // Objects without a non-ignored instance are left out; none at all: NaN.
  const Ap2d ghost = AveragePrecisionCoco(gts, {Det(1, 4, 0.9, {0, 0, 100, 100})}, {});
  EXPECT_EQ(ghost.per_object.count(4), 0u);
  EXPECT_DOUBLE_EQ(ghost.ap, 0.0);
  EXPECT_TRUE(std::isnan(AveragePrecisionCoco({Gt(1, 3, {0, 0, 9, 9}, 0.2)}, detections, {}).ap));
}

TEST(DrFppiCsv, HeaderAndRows) {
  const HandCase c;
  const auto overall = DrFppiCurve(c.gts, c.detections, 2, {});
  const auto per_object = DrFppiCurvesPerObject(c.gts, c.detections, 2, {});
  const fs::path path = TempDir("csv") / "dr_fppi.csv";
  WriteDrFppiCsv(path, overall, per_object);
  std::ifstream in(path);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "obj_id,threshold,detection_rate,fppi");
  std::vector<std::string> rows;
  while (std::getline(in, line)) rows.push_back(line);
  ASSERT_EQ(rows.size(), 3u + 2u + 5u);
  EXPECT_EQ(rows[0], "1,0.9,0.500000,0.000000");
  EXPECT_EQ(rows[3], "2,0.95,0.000000,0.500000");
  EXPECT_EQ(rows[9], "0,0.6,1.000000,1.000000");
  // Written through a temporary file: nothing else is left in the folder.
  EXPECT_EQ(std::distance(fs::directory_iterator(path.parent_path()), fs::directory_iterator()), 1);
}

TEST(DrFppiPlot, NonEmptyColourImage) {
  const HandCase c;
  const auto overall = DrFppiCurve(c.gts, c.detections, 2, {});
  const auto per_object = DrFppiCurvesPerObject(c.gts, c.detections, 2, {});
  const cv::Mat img = DrawDrFppiPlot(overall, per_object, {{1, "nut"}});
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.type(), CV_8UC3);
  cv::Mat grey;
  cv::extractChannel(img, grey, 0);
  // Axes, labels and curves: well more than a few non-white pixels.
  EXPECT_GT(cv::countNonZero(grey < 128), 1000);
  // The same plot without curves draws fewer dark pixels.
  const cv::Mat bare = DrawDrFppiPlot({}, {});
  ASSERT_EQ(bare.type(), CV_8UC3);
  cv::Mat bare_grey;
  cv::extractChannel(bare, bare_grey, 0);
  EXPECT_LT(cv::countNonZero(bare_grey < 128), cv::countNonZero(grey < 128));
}

}  // namespace
}  // namespace cascade

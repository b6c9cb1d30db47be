// A template DB of the test blob (templates/test_object.h) on a coarse view grid (450
// templates), trained once per test suite; the hashing and the template DB tests share it.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "../templates/test_object.h"
#include "templatedb/templatedb.h"

namespace cascade::testing {

inline TrainingOptions CoarseTraining() {
  constexpr double kDeg = M_PI / 180;
  TrainingOptions o;
  o.viewpoints = ViewpointOptions::Hemisphere();
  o.viewpoints.azimuth_step = 20 * kDeg;
  o.viewpoints.elevation_step = 20 * kDeg;
  o.viewpoints.inplane_step = 20 * kDeg;
  return o;
}

class TrainedDb : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    db_ = new TemplateDb(TrainTemplateDb({MakeTestBlob(1)}, Camera::KinectV1(), CoarseTraining(),
                                         HashingOptions(), {}, &report_));
  }
  static void TearDownTestSuite() {
    delete db_;
    db_ = nullptr;
  }
  static std::vector<const Template*> All() {
    std::vector<const Template*> all;
    for (const Template& t : db_->templates) all.push_back(&t);
    return all;
  }
  static inline TemplateDb* db_ = nullptr;
  static inline TrainReport report_;
};

}  // namespace cascade::testing

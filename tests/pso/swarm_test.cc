// The generic PSO on analytic functions, the options' checks and the pose parametrisation.
#include <gtest/gtest.h>

#include <cmath>

#include "core/errors.h"
#include "pso/pso.h"

namespace cascade {
namespace {

constexpr double kPi = 3.14159265358979323846;

SwarmObjective Sphere(const Vector6d& minimum, long long* calls = nullptr) {
  return [minimum, calls](int, const std::vector<Vector6d>& x, std::vector<double>& values) {
    for (size_t i = 0; i < x.size(); ++i) values[i] = (x[i] - minimum).squaredNorm();
    if (calls) *calls += static_cast<long long>(x.size());
  };
}

// Rastrigin shifted to `minimum`: many local minima, global minimum 0 at `minimum`.
SwarmObjective Rastrigin(const Vector6d& minimum) {
  return [minimum](int, const std::vector<Vector6d>& x, std::vector<double>& values) {
    for (size_t i = 0; i < x.size(); ++i) {
      double s = 60.0;
      for (int k = 0; k < 6; ++k) {
        const double y = x[i][k] - minimum[k];
        s += y * y - 10.0 * std::cos(2 * kPi * y);
      }
      values[i] = s;
    }
  };
}

TEST(SwarmOptions, DefaultsPassAndBadValuesNameTheField) {
  EXPECT_NO_THROW(SwarmOptions().Check());
  SwarmOptions o;
  o.particles = 0;
  try {
    o.Check();
    FAIL() << "particles = 0 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("particles"), std::string::npos);
  }
  o = SwarmOptions();
  o.inertia = 1.5;
  EXPECT_THROW(o.Check(), InputError);
  o = SwarmOptions();
  o.velocity_clamp = 0;
  EXPECT_THROW(o.Check(), InputError);
}

TEST(PsoOptions, DefaultsAndFastPassAndBadValuesNameTheField) {
  EXPECT_NO_THROW(PsoOptions().Check());
  EXPECT_NO_THROW(PsoOptions::Fast().Check());
  EXPECT_EQ(PsoOptions().swarm.particles, 100);
  EXPECT_EQ(PsoOptions().swarm.generations, 100);
  EXPECT_DOUBLE_EQ(PsoOptions().depth_threshold, 20.0);
  auto expect_field = [](PsoOptions o, const std::string& field) {
    try {
      o.Check();
      ADD_FAILURE() << field << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  PsoOptions o;
  o.strides = {};
  expect_field(o, "strides");
  o = PsoOptions();
  o.strides = {2, 0};
  expect_field(o, "strides");
  o = PsoOptions();
  o.depth_threshold = -1;
  expect_field(o, "depth_threshold");
  o = PsoOptions();
  o.median_kernel = 4;
  expect_field(o, "median_kernel");
  o = PsoOptions();
  o.polish.loss_scale = 0;
  expect_field(o, "polish.loss_scale");
  o = PsoOptions();
  o.rotation_range = 4;
  expect_field(o, "rotation_range");
  // The embedded swarm's fields are named by their config keys.
  o = PsoOptions();
  o.swarm.particles = 0;
  expect_field(o, "pso.particles");
  o = PsoOptions();
  o.swarm.stall_tolerance = -1;
  expect_field(o, "pso.stall_tolerance");
}

TEST(PsoOptions, SwarmHasOneStagePerStrideOrGridSampleCount) {
  PsoOptions o;
  o.swarm.particles = 7;
  o.strides = {4, 2, 1};
  EXPECT_EQ(o.Swarm().stages, 3);
  EXPECT_EQ(o.Swarm().particles, 7);
  o.grid_samples = {10, 20};
  EXPECT_EQ(o.Swarm().stages, 2);
}

TEST(MinimizeSwarm, FindsTheMinimumOfAShiftedSphere) {
  const Vector6d minimum = (Vector6d() << 3, -2, 1, 0.1, -0.05, 0.2).finished();
  const Vector6d half = (Vector6d() << 10, 10, 10, 0.5, 0.5, 0.5).finished();
  SwarmOptions o;
  o.particles = 30;
  o.generations = 100;
  long long calls = 0;
  const SwarmResult r = MinimizeSwarm(Sphere(minimum, &calls), half, o);
  EXPECT_LT((r.best - minimum).norm(), 1e-3);
  EXPECT_LT(r.best_value, 1e-6);
  EXPECT_DOUBLE_EQ(r.initial_value, minimum.squaredNorm());
  EXPECT_EQ(r.generations, 100);
  EXPECT_EQ(r.evaluations, 30LL * 101);
  EXPECT_EQ(calls, r.evaluations);
  EXPECT_FALSE(r.converged);
  EXPECT_TRUE((r.best.cwiseAbs().array() <= half.array()).all());
}

TEST(MinimizeSwarm, MinimumOutsideTheBoxEndsOnTheBoundary) {
  const Vector6d minimum = Vector6d::Constant(5.0);
  const Vector6d half = Vector6d::Constant(1.0);
  SwarmOptions o;
  o.particles = 20;
  o.generations = 60;
  const SwarmResult r = MinimizeSwarm(Sphere(minimum), half, o);
  EXPECT_LT((r.best - half).norm(), 1e-6);
}

TEST(MinimizeSwarm, EscapesLocalMinimaOfRastrigin) {
  const Vector6d minimum = (Vector6d() << 0.7, -1.3, 0.4, -0.2, 1.1, -0.9).finished();
  SwarmOptions o;
  o.particles = 100;
  o.generations = 200;
  int solved = 0;
  for (uint64_t seed = 0; seed < 5; ++seed) {
    o.seed = seed;
    const SwarmResult r = MinimizeSwarm(Rastrigin(minimum), Vector6d::Constant(3.0), o);
    if (r.best_value < 1.5) ++solved;  // the nearest local minimum is ~1 away
  }
  EXPECT_GE(solved, 3);
}

TEST(MinimizeSwarm, SameSeedSameResultDifferentSeedDifferentPath) {
  const Vector6d minimum = (Vector6d() << 0.7, -1.3, 0.4, -0.2, 1.1, -0.9).finished();
  SwarmOptions o;
  o.particles = 20;
  o.generations = 15;
  o.seed = 42;
  const SwarmResult a = MinimizeSwarm(Rastrigin(minimum), Vector6d::Constant(3.0), o);
  const SwarmResult b = MinimizeSwarm(Rastrigin(minimum), Vector6d::Constant(3.0), o);
  EXPECT_EQ(a.best, b.best);
  EXPECT_EQ(a.best_value, b.best_value);
  o.seed = 43;
  const SwarmResult c = MinimizeSwarm(Rastrigin(minimum), Vector6d::Constant(3.0), o);
  EXPECT_NE(a.best, c.best);
}

TEST(MinimizeSwarm, StallStopsEarlyAsConverged) {
  const Vector6d minimum = Vector6d::Constant(0.3);
  SwarmOptions o;
  o.particles = 20;
  o.generations = 500;
  o.stall_generations = 5;
  o.stall_tolerance = 1e-3;
  const SwarmResult r = MinimizeSwarm(Sphere(minimum), Vector6d::Constant(1.0), o);
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.generations, 500);
  EXPECT_LT(r.best_value, 1e-2);
}

TEST(MinimizeSwarm, ConvergenceRadiusStops) {
  SwarmOptions o;
  o.particles = 10;
  o.generations = 1000;
  o.convergence_radius = 1e-3;
  const SwarmResult r = MinimizeSwarm(Sphere(Vector6d::Zero()), Vector6d::Constant(1.0), o);
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.generations, 1000);
}

TEST(MinimizeSwarm, StagesRescorePersonalBestsAndEndOnTheLastStage) {
  // Stage k adds 100 * (1 - k) to every value: a best kept from stage 0 without re-scoring
  // would look 100 better than anything at stage 1.
  const Vector6d minimum = Vector6d::Constant(0.2);
  std::vector<int> stages_seen;
  const SwarmObjective f = [&](int stage, const std::vector<Vector6d>& x,
                               std::vector<double>& values) {
    stages_seen.push_back(stage);
    for (size_t i = 0; i < x.size(); ++i)
      values[i] = (x[i] - minimum).squaredNorm() + 100.0 * (1 - stage);
  };
  SwarmOptions o;
  o.particles = 20;
  o.generations = 40;
  o.stages = 2;
  const SwarmResult r = MinimizeSwarm(f, Vector6d::Constant(1.0), o);
  EXPECT_EQ(r.stages_run, 2);
  EXPECT_EQ(stages_seen.back(), 1);
  EXPECT_LT(r.best_value, 1e-3);  // a stage-1 value
  EXPECT_EQ(r.evaluations, 20LL * (1 + 40 + 1));
}

TEST(MinimizeSwarm, StageCheckAbandonsAfterTheCoarseStage) {
  std::vector<int> stages_seen;
  const SwarmObjective f = [&](int stage, const std::vector<Vector6d>& x,
                               std::vector<double>& values) {
    stages_seen.push_back(stage);
    for (size_t i = 0; i < x.size(); ++i) values[i] = x[i].squaredNorm();
  };
  SwarmOptions o;
  o.particles = 10;
  o.generations = 20;
  o.stages = 2;
  int checks = 0;
  const SwarmResult stopped =
      MinimizeSwarm(f, Vector6d::Constant(1.0), o, [&](int stage, const Vector6d&) {
        EXPECT_EQ(stage, 0);
        ++checks;
        return false;
      });
  EXPECT_EQ(checks, 1);
  EXPECT_TRUE(stopped.abandoned);
  EXPECT_FALSE(stopped.converged);
  EXPECT_EQ(stopped.stages_run, 1);
  EXPECT_EQ(stopped.generations, 10);  // the first stage's share only
  EXPECT_EQ(stages_seen.back(), 0);
  // A check that lets it go on changes nothing.
  const SwarmResult plain = MinimizeSwarm(f, Vector6d::Constant(1.0), o);
  const SwarmResult passed =
      MinimizeSwarm(f, Vector6d::Constant(1.0), o, [](int, const Vector6d&) { return true; });
  EXPECT_FALSE(passed.abandoned);
  EXPECT_EQ(passed.stages_run, 2);
  EXPECT_EQ(passed.best, plain.best);
  EXPECT_EQ(passed.evaluations, plain.evaluations);
}

TEST(ApplyPoseOffset, ZeroIsIdentityAndRotationKeepsTheCentroid) {
  const Rigid3d initial(
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
      Eigen::Vector3d(10, -20, 800));
  const Eigen::Vector3d centroid_model(5, 6, 7);
  const Eigen::Vector3d c = initial * centroid_model;
  const Rigid3d same = ApplyPoseOffset(initial, c, Vector6d::Zero());
  EXPECT_TRUE(same.rotation.isApprox(initial.rotation, 1e-12));
  EXPECT_TRUE(same.translation.isApprox(initial.translation, 1e-12));

  Vector6d x = Vector6d::Zero();
  x << 1, 2, 3, 0.1, -0.2, 0.3;
  const Rigid3d moved = ApplyPoseOffset(initial, c, x);
  // Eq. (1): the centroid moves by the translation only.
  EXPECT_TRUE((moved * centroid_model).isApprox(c + Eigen::Vector3d(1, 2, 3), 1e-9));
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  EXPECT_TRUE(moved.rotation.isApprox(r * initial.rotation, 1e-12));
  const Eigen::Vector3d p(30, -40, 50);
  EXPECT_TRUE((moved * p).isApprox(r * (initial * p - c) + c + Eigen::Vector3d(1, 2, 3), 1e-9));
}

TEST(RefineTermination, Names) {
  EXPECT_EQ(ToString(RefineTermination::kConverged), "converged");
  EXPECT_EQ(ToString(RefineTermination::kMaxGenerations), "max_generations");
  EXPECT_EQ(ToString(RefineTermination::kInsufficientData), "insufficient_data");
  EXPECT_EQ(ToString(RefineTermination::kAbandoned), "abandoned");
}

}  // namespace
}  // namespace cascade

// Generic particle swarm optimisation in a box (global-best topology, inertia form of the
// Clerc-Kennedy constriction, velocity clamping, positions clamped to the box).
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "core/errors.h"
#include "pso/pso.h"

namespace cascade {

void SwarmOptions::Check(const std::string& p) const {
  CASCADE_INPUT_CHECK(particles >= 1, p << ".particles must be >= 1 (got " << particles << ")");
  CASCADE_INPUT_CHECK(generations >= 0,
                      p << ".generations must be >= 0 (got " << generations << ")");
  CASCADE_INPUT_CHECK(std::isfinite(inertia) && inertia >= 0 && inertia < 1,
                      p << ".inertia must be in [0, 1) (got " << inertia << ")");
  CASCADE_INPUT_CHECK(std::isfinite(cognitive) && cognitive >= 0,
                      p << ".cognitive must be >= 0 (got " << cognitive << ")");
  CASCADE_INPUT_CHECK(std::isfinite(social) && social >= 0,
                      p << ".social must be >= 0 (got " << social << ")");
  CASCADE_INPUT_CHECK(std::isfinite(velocity_clamp) && velocity_clamp > 0,
                      p << ".velocity_clamp must be > 0 (got " << velocity_clamp << ")");
  CASCADE_INPUT_CHECK(stages >= 1, p << ".stages must be >= 1 (got " << stages << ")");
  CASCADE_INPUT_CHECK(stall_generations >= 0,
                      p << ".stall_generations must be >= 0 (got " << stall_generations << ")");
  CASCADE_INPUT_CHECK(std::isfinite(stall_tolerance) && stall_tolerance >= 0,
                      p << ".stall_tolerance must be >= 0 (got " << stall_tolerance << ")");
  CASCADE_INPUT_CHECK(std::isfinite(convergence_radius) && convergence_radius >= 0,
                      p << ".convergence_radius must be >= 0 (got " << convergence_radius << ")");
}

namespace {

// Relative improvement test that also works around zero.
bool Improved(double old_value, double new_value, double tolerance) {
  return old_value - new_value > tolerance * std::max(std::abs(old_value), 1e-12);
}

}  // namespace

SwarmResult MinimizeSwarm(const SwarmObjective& f, const Vector6d& half_width,
                          const SwarmOptions& options, const SwarmStageCheck& stage_check) {
  options.Check();
  CASCADE_INPUT_CHECK((half_width.array() >= 0).all() && half_width.allFinite(),
                      "swarm half_width must be finite and >= 0");
  const int n = options.particles;
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Vector6d vmax = options.velocity_clamp * half_width;

  std::vector<Vector6d> position(n), velocity(n), best_position(n);
  std::vector<double> value(n), best_value(n);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 6; ++k) {
      const double x = (2.0 * unit(rng) - 1.0) * half_width[k];
      const double v = (2.0 * unit(rng) - 1.0) * vmax[k];
      position[i][k] = i == 0 ? 0.0 : x;
      velocity[i][k] = i == 0 ? 0.0 : v;
    }
  }

  SwarmResult result;
  int stage = 0;
  f(stage, position, value);
  result.evaluations += n;
  result.stages_run = 1;
  result.initial_value = value[0];
  best_position = position;
  best_value = value;
  int global =
      static_cast<int>(std::min_element(best_value.begin(), best_value.end()) - best_value.begin());

  const int per_stage = std::max(1, options.generations / options.stages);
  int stage_generation = 0;     // generations run in the current stage
  std::vector<double> history;  // global best value per generation of the current stage
  history.push_back(best_value[global]);

  // Ends the current stage; false when the stage check abandons the search.
  auto advance_stage = [&]() {
    if (stage_check && !stage_check(stage, best_position[global])) {
      result.abandoned = true;
      return false;
    }
    ++stage;
    ++result.stages_run;
    stage_generation = 0;
    f(stage, best_position, best_value);
    result.evaluations += n;
    global = static_cast<int>(std::min_element(best_value.begin(), best_value.end()) -
                              best_value.begin());
    history.assign(1, best_value[global]);
    return true;
  };

  for (int g = 0; g < options.generations; ++g) {
    // Stage boundaries by generation budget.
    if (stage + 1 < options.stages && stage_generation >= per_stage && !advance_stage()) break;

    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < 6; ++k) {
        const double r1 = unit(rng), r2 = unit(rng);
        double v = options.inertia * velocity[i][k] +
                   options.cognitive * r1 * (best_position[i][k] - position[i][k]) +
                   options.social * r2 * (best_position[global][k] - position[i][k]);
        v = std::clamp(v, -vmax[k], vmax[k]);
        double x = position[i][k] + v;
        if (x > half_width[k] || x < -half_width[k]) {
          x = std::clamp(x, -half_width[k], half_width[k]);
          v = 0.0;
        }
        position[i][k] = x;
        velocity[i][k] = v;
      }
    }
    f(stage, position, value);
    result.evaluations += n;
    for (int i = 0; i < n; ++i) {
      if (value[i] < best_value[i]) {
        best_value[i] = value[i];
        best_position[i] = position[i];
      }
    }
    global = static_cast<int>(std::min_element(best_value.begin(), best_value.end()) -
                              best_value.begin());
    ++result.generations;
    ++stage_generation;
    history.push_back(best_value[global]);

    if (options.convergence_radius > 0) {
      bool all_close = true;
      for (int i = 0; i < n && all_close; ++i) {
        const Vector6d diff = (position[i] - best_position[global]).cwiseAbs();
        all_close = (diff.array() <= options.convergence_radius * half_width.array()).all();
      }
      if (all_close) {
        if (stage + 1 < options.stages) {
          if (!advance_stage()) break;
          continue;
        }
        result.converged = true;
        break;
      }
    }
    const int s = options.stall_generations;
    if (s > 0 && static_cast<int>(history.size()) > s &&
        !Improved(history[history.size() - 1 - s], history.back(), options.stall_tolerance)) {
      if (stage + 1 < options.stages) {
        if (!advance_stage()) break;
        continue;
      }
      result.converged = true;
      break;
    }
  }
  // Always finish at the last stage, so the reported value is on the finest objective.
  if (!result.converged && !result.abandoned) {
    while (stage + 1 < options.stages && advance_stage()) {
    }
  }
  result.best = best_position[global];
  result.best_value = best_value[global];
  return result;
}

}  // namespace cascade

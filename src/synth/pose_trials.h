// Synthetic pose-refinement trials for the PSO tests and bench/bench_pso.cc: an object resting on
// a plane, rendered with the Renderer, with Kinect-like depth noise, and a perturbed initial pose.
//
// Noise models: kSensor is the Kinect v1 sensor model of this module (SimulateSensorDepth with its
// defaults: axial and lateral noise, edge dropouts, projector shadow, disparity quantisation);
// kSimple is a plain one kept for comparison: axial Gaussian noise sigma = 1.2 + 1.9 (z - 0.4)^2
// mm (z in m; Nguyen, Izadi & Lovell 2012), depth rounded to 1 mm, pixels next to a depth
// discontinuity dropped with probability 0.3 and random dropouts of 0.3 %.
#pragma once

#include <cstddef>
#include <cstdint>
#include <random>

#include "core/frame.h"
#include "core/mesh.h"
#include "core/object_model.h"
#include "core/rigid3.h"
#include "render/render.h"

namespace cascade {
namespace pose_trials {

constexpr double kPi = 3.14159265358979323846;

// An asymmetric bracket of about 110 mm: a base plate, an upright and a side block.
ObjectModel MakeBracket();

// A square slab of side `size` (mm) whose top face is the plane z = 0.
Mesh MakePlane(double size);

// Rotation of `max_angle` (exactly, with `exact_angle`; else uniform in [0, max_angle]) about a
// random axis, times a translation of at most `max_translation` per axis (uniform), applied about
// the model centroid.
Rigid3d Perturb(const Rigid3d& cam_from_model, const Eigen::Vector3d& centroid_model,
                double max_translation, double max_angle, std::mt19937_64& rng,
                bool exact_angle = false);

enum class Noise { kNone, kSimple, kSensor };

struct Detection {
  RgbdFrame frame;
  Rigid3d gt;
  Rigid3d initial;
};

// Renders `model_index` at a random pose at 600-1000 mm resting on a plane tilted towards the
// camera (plane_index: a plane mesh in the renderer), then perturbs the pose.
Detection MakeDetection(const Renderer& renderer, int model_index, int plane_index,
                        const ObjectModel& model, uint64_t seed, double max_translation,
                        double max_angle, Noise noise = Noise::kSensor, bool exact_angle = false);

// ADD (mean distance of corresponding vertices, mm).
double Add(const Mesh& mesh, const Rigid3d& a, const Rigid3d& b);

// ADI (mean distance to the closest transformed vertex, mm), on at most `max_points` vertices.
double Adi(const Mesh& mesh, const Rigid3d& a, const Rigid3d& b, size_t max_points = 1000);

}  // namespace pose_trials
}  // namespace cascade

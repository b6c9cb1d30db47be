// Scene presets shared by the benchmarks and the tests.
#include <utility>

#include "synth/synth.h"

namespace cascade {

SynthOptions BenchScenePreset(std::vector<int> object_ids, uint64_t seed, int boxes, int cylinders,
                              double max_occlusion, const CameraRange& camera) {
  SynthOptions o;
  o.object_ids = std::move(object_ids);
  o.targets_per_scene = static_cast<int>(o.object_ids.size());
  o.upright = true;
  o.distractor_parts = 0;
  o.distractor_boxes = boxes;
  o.distractor_cylinders = cylinders;
  o.max_occlusion = max_occlusion;
  o.camera_distance_min_mm = camera.distance_min_mm;
  o.camera_distance_max_mm = camera.distance_max_mm;
  o.camera_elevation_min_deg = camera.elevation_min_deg;
  o.camera_elevation_max_deg = camera.elevation_max_deg;
  o.seed = seed;
  o.progress = false;
  return o;
}

SynthOptions IsolatedObjectPreset(int object_id, double texture_contrast) {
  SynthOptions o;
  o.object_ids = {object_id};
  o.targets_per_scene = 1;
  o.distractor_parts = o.distractor_boxes = o.distractor_cylinders = 0;
  o.upright = true;
  o.camera_distance_min_mm = 500;
  o.camera_distance_max_mm = 680;
  o.camera_elevation_min_deg = 20;
  o.camera_elevation_max_deg = 80;
  o.camera_roll_max_deg = 0;
  o.look_at_jitter_mm = 0;
  o.texture_contrast = texture_contrast;
  o.progress = false;
  return o;
}

}  // namespace cascade

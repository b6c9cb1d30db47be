// Reading TrainingOptions and HashingOptions (the trained settings) from a YAML configuration.
#include "io/config.h"

#include "core/errors.h"
#include "templatedb/templatedb.h"

namespace cascade {

ViewSampler ParseViewSampler(const std::string& name, const std::string& where) {
  if (name == "grid") return ViewSampler::kGrid;
  if (name == "icosphere") return ViewSampler::kIcosphere;
  throw InputError(where + ": expected 'grid' or 'icosphere', got '" + name + "'");
}

void ApplyConfig(const Config& config, TrainingOptions* t, HashingOptions* h) {
  const ConfigSection s = config.Section("training");
  s.Get("template_size", &t->template_size);
  s.Get("grid_size", &t->grid_size);
  s.Get("num_normal_features", &t->num_normal_features);
  s.Get("num_gradient_features", &t->num_gradient_features);
  s.Get("min_feature_spacing", &t->min_feature_spacing);
  s.Get("spacing_shrink", &t->spacing_shrink);
  s.Get("normal_min_edge_distance", &t->normal_min_edge_distance);
  s.Get("contour_band", &t->contour_band);
  s.Get("strong_gradient", &t->strong_gradient);
  s.Get("depth_edge_fraction", &t->depth_edge_fraction);
  s.Get("batch_size", &t->batch_size);
  const ConfigSection v = s.Section("viewpoints");
  std::string sampler;
  v.Get("sampler", &sampler);
  if (!sampler.empty())
    t->viewpoints.sampler = ParseViewSampler(sampler, config.name() + ": " + v.Path("sampler"));
  v.GetDegrees("azimuth_step_deg", &t->viewpoints.azimuth_step);
  v.GetDegrees("elevation_min_deg", &t->viewpoints.elevation_min);
  v.GetDegrees("elevation_max_deg", &t->viewpoints.elevation_max);
  v.GetDegrees("elevation_step_deg", &t->viewpoints.elevation_step);
  v.GetDegrees("inplane_min_deg", &t->viewpoints.inplane_min);
  v.GetDegrees("inplane_max_deg", &t->viewpoints.inplane_max);
  v.GetDegrees("inplane_step_deg", &t->viewpoints.inplane_step);
  v.Get("icosphere_subdivisions", &t->viewpoints.icosphere_subdivisions);
  const ConfigSection n = s.Section("normals");
  n.Get("radius", &t->normals.radius);
  n.Get("max_depth_difference", &t->normals.max_depth_difference);
  n.Get("min_valid", &t->normals.min_valid);
  const ConfigSection g = s.Section("gradients");
  g.Get("magnitude_threshold", &t->gradients.magnitude_threshold);
  g.Get("blur_size", &t->gradients.blur_size);
  const ConfigSection hs = config.Section("hashing");
  hs.Get("num_candidates", &h->num_candidates);
  hs.Get("num_tables", &h->num_tables);
  hs.Get("depth_bins", &h->depth_bins);
  hs.Get("selection_templates", &h->selection_templates);
  hs.Get("saturation_bits", &h->saturation_bits);
  hs.Get("seed", &h->seed);
  hs.Get("entry_depth_margin", &h->entry_depth_margin);
  hs.GetDegrees("entry_normal_margin_deg", &h->entry_normal_margin);
}

}  // namespace cascade

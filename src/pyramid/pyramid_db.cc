// Pyramid DB file: magic, version, payload size, payload, FNV-1a 64 checksum of the payload.
#include "core/binary_io.h"
#include "core/errors.h"
#include "pyramid/pyramid.h"

namespace cascade {
namespace fs = std::filesystem;
namespace {

constexpr BinaryFormat kFormat{"CSCDPYR", kTemplatePyramidVersion, "template pyramid",
                               "`cascade train --pyramid`", "build it again"};
using Writer = BinaryWriter;
using Reader = BinaryReader;

void WriteOptions(Writer& w, const PyramidOptions& o) {
  const PoseGridOptions& g = o.grid;
  for (double x : {g.latitude_min, g.latitude_max, g.latitude_step, g.longitude_step, g.radius_min,
                   g.radius_max, g.radius_step, g.inplane_min, g.inplane_max, g.inplane_step}) {
    w.Pod<double>(x);
  }
  const PyramidFeatureOptions& f = o.features;
  w.Pod<int32_t>(f.num_gradient_features);
  w.Pod<uint8_t>(f.use_normals ? 1 : 0);
  w.Pod<int32_t>(f.num_normal_features);
  for (double x : {f.normal_min_contour_distance, f.min_feature_spacing, f.spacing_shrink,
                   f.gradients.magnitude_threshold, f.normals.max_depth_difference, f.canny_low,
                   f.canny_high}) {
    w.Pod<double>(x);
  }
  for (int x :
       {f.gradients.blur_size, f.normals.radius, f.normals.min_valid, static_cast<int>(f.edges)}) {
    w.Pod<int32_t>(x);
  }
  const PyramidSearchOptions& s = o.search;
  w.Pod<int32_t>(s.num_levels);
  w.Vector(s.spread);
  w.Vector(s.thresholds);
  for (int x :
       {s.num_tracked, s.window_step, s.track_radius, s.max_results, o.max_levels, o.batch_size}) {
    w.Pod<int32_t>(x);
  }
}

PyramidOptions ReadOptions(Reader& r) {
  PyramidOptions o;
  PoseGridOptions& g = o.grid;
  for (double* x :
       {&g.latitude_min, &g.latitude_max, &g.latitude_step, &g.longitude_step, &g.radius_min,
        &g.radius_max, &g.radius_step, &g.inplane_min, &g.inplane_max, &g.inplane_step}) {
    *x = r.Pod<double>();
  }
  PyramidFeatureOptions& f = o.features;
  f.num_gradient_features = r.Pod<int32_t>();
  f.use_normals = r.Pod<uint8_t>() != 0;
  f.num_normal_features = r.Pod<int32_t>();
  for (double* x : {&f.normal_min_contour_distance, &f.min_feature_spacing, &f.spacing_shrink,
                    &f.gradients.magnitude_threshold, &f.normals.max_depth_difference, &f.canny_low,
                    &f.canny_high}) {
    *x = r.Pod<double>();
  }
  f.gradients.blur_size = r.Pod<int32_t>();
  f.normals.radius = r.Pod<int32_t>();
  f.normals.min_valid = r.Pod<int32_t>();
  f.edges = static_cast<EdgeMode>(r.Pod<int32_t>());
  PyramidSearchOptions& s = o.search;
  s.num_levels = r.Pod<int32_t>();
  s.spread = r.Vector<int>(64);
  s.thresholds = r.Vector<double>(64);
  for (int* x : {&s.num_tracked, &s.window_step, &s.track_radius, &s.max_results, &o.max_levels,
                 &o.batch_size}) {
    *x = r.Pod<int32_t>();
  }
  return o;
}

}  // namespace

void SaveTemplatePyramid(const fs::path& path, const TemplatePyramid& p) {
  Writer w;
  WriteOptions(w, p.options);
  WriteCamera(w, p.camera);
  w.Pod<int32_t>(p.obj_id);
  w.String(p.obj_name);
  for (int i = 0; i < 3; ++i) w.Pod<double>(p.model_center[i]);
  w.Pod<uint64_t>(p.templates.size());
  for (const PyramidTemplate& t : p.templates) {
    for (int i = 0; i < 4; ++i) w.Pod<int32_t>(t.grid[i]);
    for (double x : {t.latitude, t.longitude, t.radius, t.inplane}) w.Pod<double>(x);
    for (int i = 0; i < 9; ++i) w.Pod<double>(t.cam_from_model.rotation(i / 3, i % 3));
    for (int i = 0; i < 3; ++i) w.Pod<double>(t.cam_from_model.translation[i]);
    w.Vector(t.features);
    for (int16_t x : {t.min_dx, t.min_dy, t.max_dx, t.max_dy}) w.Pod<int16_t>(x);
  }
  w.Pod<uint32_t>(static_cast<uint32_t>(p.levels.size()));
  for (const PyramidLevel& l : p.levels) {
    for (int d : l.dims) w.Pod<int32_t>(d);
    w.Vector(l.templates);
    w.Vector(l.child_offsets);
    w.Vector(l.child_ids);
  }
  WriteBinaryFile(path, kFormat, w.buffer());
}

TemplatePyramid LoadTemplatePyramid(const fs::path& path) {
  const BinaryPayload payload = ReadBinaryFile(path, kFormat);
  Reader r = payload.Reader();
  TemplatePyramid p;
  p.options = ReadOptions(r);
  p.camera = ReadCamera(r);
  p.obj_id = r.Pod<int32_t>();
  p.obj_name = r.String();
  for (int i = 0; i < 3; ++i) p.model_center[i] = r.Pod<double>();
  const uint64_t n = r.Pod<uint64_t>();
  // A stored template takes at least 160 bytes (grid index, angles, pose, feature count, box),
  // which bounds the count before anything is allocated for it.
  if (n > 100000000 || n > payload.size() / 160) r.Fail("template count out of range");
  p.templates.resize(n);
  for (uint64_t id = 0; id < n; ++id) {
    PyramidTemplate& t = p.templates[id];
    t.id = static_cast<int>(id);
    for (int i = 0; i < 4; ++i) t.grid[i] = r.Pod<int32_t>();
    for (double* x : {&t.latitude, &t.longitude, &t.radius, &t.inplane}) *x = r.Pod<double>();
    for (int i = 0; i < 9; ++i) t.cam_from_model.rotation(i / 3, i % 3) = r.Pod<double>();
    for (int i = 0; i < 3; ++i) t.cam_from_model.translation[i] = r.Pod<double>();
    t.features = r.Vector<PyramidFeature>(256);
    for (int16_t* x : {&t.min_dx, &t.min_dy, &t.max_dx, &t.max_dy}) *x = r.Pod<int16_t>();
    for (const PyramidFeature& f : t.features) {
      if (f.bin > 7 || f.modality > 1) r.Fail("bad feature");
    }
  }
  const uint32_t num_levels = r.Pod<uint32_t>();
  if (num_levels < 1 || num_levels > 16) r.Fail("level count out of range");
  p.levels.resize(num_levels);
  for (uint32_t k = 0; k < num_levels; ++k) {
    PyramidLevel& l = p.levels[k];
    for (int& d : l.dims) d = r.Pod<int32_t>();
    l.templates = r.Vector<int>(n);
    l.child_offsets = r.Vector<int>(n + 1);
    l.child_ids = r.Vector<int>(81 * n);
    for (int t : l.templates) {
      if (t < 0 || static_cast<uint64_t>(t) >= n) r.Fail("template id out of range");
    }
    if (k > 0) {
      const int below = p.levels[k - 1].size();
      if (l.child_offsets.size() != l.templates.size() + 1 || l.child_offsets.front() != 0 ||
          l.child_offsets.back() != static_cast<int>(l.child_ids.size())) {
        r.Fail("bad child lists");
      }
      for (size_t i = 1; i < l.child_offsets.size(); ++i) {
        if (l.child_offsets[i] < l.child_offsets[i - 1]) r.Fail("bad child lists");
      }
      for (int c : l.child_ids) {
        if (c < 0 || c >= below) r.Fail("child id out of range");
      }
    }
  }
  if (!r.AtEnd()) r.Fail("bytes left after the levels");
  p.options.Check();
  return p;
}

}  // namespace cascade

// The template DB file: its payload, in the container of core/binary_io.h.
#include <sys/mman.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <set>

#include "core/binary_io.h"
#include "core/errors.h"
#include "templatedb/templatedb.h"

namespace cascade {
namespace fs = std::filesystem;
namespace {

constexpr BinaryFormat kFormat{"CSCDTDB",
                               kTemplateDbVersion,
                               "template DB",
                               "`cascade train`",
                               "retrain it with `cascade train`",
                               /*word_checksum=*/true};

// The bulk arrays are stored as they lie in memory (read in place), each 64-byte aligned in the
// file. Their layout is recorded in the file and must match this build's.
constexpr size_t kBulkAlignment = 64;
static_assert(std::endian::native == std::endian::little, "the DB's bulk arrays are little-endian");

template <typename T, typename C, typename M>
uint32_t OffsetOf(M C::*member) {
  const T probe{};
  return static_cast<uint32_t>(reinterpret_cast<const char*>(&(probe.*member)) -
                               reinterpret_cast<const char*>(&probe));
}

// sizeof and the field offsets of the three bulk element types.
std::vector<uint32_t> BulkLayout() {
  return {sizeof(NormalFeature),
          OffsetOf<NormalFeature>(&NormalFeature::x),
          OffsetOf<NormalFeature>(&NormalFeature::y),
          OffsetOf<NormalFeature>(&NormalFeature::bin),
          OffsetOf<NormalFeature>(&NormalFeature::depth),
          OffsetOf<NormalFeature>(&NormalFeature::hsv),
          sizeof(FeaturePoint),
          OffsetOf<FeaturePoint>(&FeaturePoint::x),
          OffsetOf<FeaturePoint>(&FeaturePoint::y),
          OffsetOf<FeaturePoint>(&FeaturePoint::bin),
          sizeof(GridSample),
          OffsetOf<GridSample>(&GridSample::depth),
          OffsetOf<GridSample>(&GridSample::normal_bin),
          OffsetOf<GridSample>(&GridSample::valid),
          OffsetOf<GridSample>(&GridSample::alt_normal_bin),
          OffsetOf<GridSample>(&GridSample::normal_turn)};
}

// One element's bytes as it lies in memory, padding zeroed (so the file does not depend on
// what the padding held).
template <typename T, typename F>
void PutRecord(std::string& out, const F& fill) {
  char bytes[sizeof(T)] = {};
  fill(bytes);
  out.append(bytes, sizeof(T));
}
template <typename T, typename C, typename M>
void PutField(char* bytes, M C::*member, const M& value) {
  std::memcpy(bytes + OffsetOf<T>(member), &value, sizeof(M));
}
using Writer = BinaryWriter;
using Reader = BinaryReader;

void WriteOptions(Writer& w, const TrainingOptions& o) {
  const ViewpointOptions& v = o.viewpoints;
  w.Pod<int32_t>(static_cast<int32_t>(v.sampler));
  for (double x : {v.azimuth_step, v.elevation_min, v.elevation_max, v.elevation_step,
                   v.inplane_min, v.inplane_max, v.inplane_step}) {
    w.Pod<double>(x);
  }
  w.Pod<int32_t>(v.icosphere_subdivisions);
  w.Pod<double>(v.view_step);
  w.Pod<uint8_t>(v.use_symmetries ? 1 : 0);
  for (int x : {o.template_size, o.grid_size, o.num_normal_features, o.num_gradient_features}) {
    w.Pod<int32_t>(x);
  }
  for (double x : {o.min_feature_spacing, o.spacing_shrink, o.normal_min_edge_distance,
                   o.contour_band, o.strong_gradient}) {
    w.Pod<double>(x);
  }
  w.Pod<int32_t>(o.normals.radius);
  w.Pod<double>(o.normals.max_depth_difference);
  w.Pod<int32_t>(o.normals.min_valid);
  w.Pod<double>(o.gradients.magnitude_threshold);
  w.Pod<int32_t>(o.gradients.blur_size);
  w.Pod<double>(o.depth_edge_fraction);
  w.Pod<int32_t>(o.batch_size);
  w.Pod<double>(o.entry_grid_scale);
}

TrainingOptions ReadTrainingOptions(Reader& r) {
  TrainingOptions o;
  ViewpointOptions& v = o.viewpoints;
  v.sampler = static_cast<ViewSampler>(r.Pod<int32_t>());
  for (double* x : {&v.azimuth_step, &v.elevation_min, &v.elevation_max, &v.elevation_step,
                    &v.inplane_min, &v.inplane_max, &v.inplane_step}) {
    *x = r.Pod<double>();
  }
  v.icosphere_subdivisions = r.Pod<int32_t>();
  v.view_step = r.Pod<double>();
  v.use_symmetries = r.Pod<uint8_t>() != 0;
  for (int* x :
       {&o.template_size, &o.grid_size, &o.num_normal_features, &o.num_gradient_features}) {
    *x = r.Pod<int32_t>();
  }
  for (double* x : {&o.min_feature_spacing, &o.spacing_shrink, &o.normal_min_edge_distance,
                    &o.contour_band, &o.strong_gradient}) {
    *x = r.Pod<double>();
  }
  o.normals.radius = r.Pod<int32_t>();
  o.normals.max_depth_difference = r.Pod<double>();
  o.normals.min_valid = r.Pod<int32_t>();
  o.gradients.magnitude_threshold = r.Pod<double>();
  o.gradients.blur_size = r.Pod<int32_t>();
  o.depth_edge_fraction = r.Pod<double>();
  o.batch_size = r.Pod<int32_t>();
  o.entry_grid_scale = r.Pod<double>();
  return o;
}

void WriteOptions(Writer& w, const HashingOptions& o) {
  for (int x : {o.num_candidates, o.num_tables, o.depth_bins, o.selection_templates}) {
    w.Pod<int32_t>(x);
  }
  w.Pod<double>(o.saturation_bits);
  w.Pod<uint32_t>(o.seed);
  w.Pod<double>(o.entry_depth_margin);
  w.Pod<double>(o.entry_normal_margin);
  w.Pod<int32_t>(o.min_tables_per_template);
  w.Pod<int32_t>(o.max_coverage_tables);
  w.Pod<double>(o.scaled_entry_bin_fraction);
}

HashingOptions ReadHashingOptions(Reader& r) {
  HashingOptions o;
  for (int* x : {&o.num_candidates, &o.num_tables, &o.depth_bins, &o.selection_templates}) {
    *x = r.Pod<int32_t>();
  }
  o.saturation_bits = r.Pod<double>();
  o.seed = r.Pod<uint32_t>();
  o.entry_depth_margin = r.Pod<double>();
  o.entry_normal_margin = r.Pod<double>();
  o.min_tables_per_template = r.Pod<int32_t>();
  o.max_coverage_tables = r.Pod<int32_t>();
  o.scaled_entry_bin_fraction = r.Pod<double>();
  return o;
}

// Run lengths of a CV_8U mask in row-major order, alternating 0 and 255, starting with 0.
std::vector<uint32_t> EncodeMask(const cv::Mat& mask) {
  std::vector<uint32_t> runs;
  if (mask.empty()) return runs;
  CASCADE_CHECK(mask.isContinuous() && mask.type() == CV_8U, "mask must be continuous CV_8U");
  bool on = false;
  uint32_t run = 0;
  const uint8_t* p = mask.ptr<uint8_t>();
  for (size_t i = 0; i < mask.total(); ++i) {
    if ((p[i] != 0) != on) {
      runs.push_back(run);
      run = 0;
      on = !on;
    }
    ++run;
  }
  runs.push_back(run);
  return runs;
}

void WriteTemplate(Writer& w, const Template& t) {
  w.Pod<int32_t>(t.obj_id);
  w.Pod<int32_t>(t.view_index);
  w.Pod<double>(t.view.azimuth);
  w.Pod<double>(t.view.elevation);
  w.Pod<double>(t.view.inplane);
  w.Matrix3(t.view.rotation);
  w.Matrix3(t.cam_from_model.rotation);
  w.Vector3(t.cam_from_model.translation);
  w.Pod<double>(t.z_t);
  w.Pod<float>(t.center.x);
  w.Pod<float>(t.center.y);
  w.Pod<int32_t>(t.offset.x);
  w.Pod<int32_t>(t.offset.y);
  w.Pod<int32_t>(t.mask.cols);
  w.Pod<int32_t>(t.mask.rows);
  w.Vector(EncodeMask(t.mask));
  w.Pod<int32_t>(t.area);
  for (int x : {t.mask_box.x, t.mask_box.y, t.mask_box.width, t.mask_box.height}) {
    w.Pod<int32_t>(x);
  }
  w.Pod<int32_t>(t.depth_edge_count);
  w.Pod<float>(t.median_depth);
  // The arrays follow all templates (WriteBulk); here their lengths.
  w.Pod<uint32_t>(static_cast<uint32_t>(t.normal_features.size()));
  w.Pod<uint32_t>(static_cast<uint32_t>(t.gradient_features.size()));
  w.Pod<uint32_t>(static_cast<uint32_t>(t.grid.size()));
}

// Every template's normal features, then gradient features, then grid samples, each array
// aligned, as they lie in memory.
void WriteBulk(Writer& w, const std::vector<Template>& templates) {
  std::string& out = w.buffer();
  w.Align(kBulkAlignment);
  for (const Template& t : templates)
    for (const NormalFeature& f : t.normal_features)
      PutRecord<NormalFeature>(out, [&](char* b) {
        PutField<NormalFeature>(b, &NormalFeature::x, f.x);
        PutField<NormalFeature>(b, &NormalFeature::y, f.y);
        PutField<NormalFeature>(b, &NormalFeature::bin, f.bin);
        PutField<NormalFeature>(b, &NormalFeature::depth, f.depth);
        PutField<NormalFeature>(b, &NormalFeature::hsv, f.hsv);
      });
  w.Align(kBulkAlignment);
  for (const Template& t : templates)
    for (const FeaturePoint& f : t.gradient_features)
      PutRecord<FeaturePoint>(out, [&](char* b) {
        PutField<FeaturePoint>(b, &FeaturePoint::x, f.x);
        PutField<FeaturePoint>(b, &FeaturePoint::y, f.y);
        PutField<FeaturePoint>(b, &FeaturePoint::bin, f.bin);
      });
  w.Align(kBulkAlignment);
  for (const Template& t : templates)
    for (const GridSample& g : t.grid)
      PutRecord<GridSample>(out, [&](char* b) {
        PutField<GridSample>(b, &GridSample::depth, g.depth);
        PutField<GridSample>(b, &GridSample::normal_bin, g.normal_bin);
        const uint8_t valid = g.valid ? 1 : 0;
        std::memcpy(b + OffsetOf<GridSample>(&GridSample::valid), &valid, 1);
        PutField<GridSample>(b, &GridSample::alt_normal_bin, kInvalidBin);
        PutField<GridSample>(b, &GridSample::normal_turn, g.normal_turn);
      });
}

// Masks of all templates are decoded into one large image (one allocation, backed by huge
// pages where the kernel allows); each template's mask is a row range of it.
class MaskStorage {
 public:
  MaskStorage(size_t count, int rows, int cols) : rows_(rows) {
    if (count == 0 || rows <= 0 || cols <= 0) return;
    all_.create(static_cast<int>(count) * rows, cols, CV_8U);
    const size_t huge = size_t{2} << 20;
    const uintptr_t begin = (reinterpret_cast<uintptr_t>(all_.datastart) + huge - 1) & ~(huge - 1);
    const uintptr_t end = reinterpret_cast<uintptr_t>(all_.dataend) & ~(huge - 1);
    if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
  }
  // The mask of template i if it has the common size, else a fresh image.
  cv::Mat Get(size_t i, int rows, int cols) {
    if (!all_.empty() && rows == rows_ && cols == all_.cols) {
      return all_.rowRange(static_cast<int>(i) * rows_, static_cast<int>(i + 1) * rows_);
    }
    return cv::Mat(rows, cols, CV_8U);
  }

 private:
  int rows_ = 0;
  cv::Mat all_;
};

void ReadTemplate(Reader& r, Template& t, bool with_masks, MaskStorage& storage, size_t index,
                  uint32_t counts[3]) {
  t.obj_id = r.Pod<int32_t>();
  t.view_index = r.Pod<int32_t>();
  t.view.azimuth = r.Pod<double>();
  t.view.elevation = r.Pod<double>();
  t.view.inplane = r.Pod<double>();
  t.view.rotation = r.Matrix3();
  t.cam_from_model.rotation = r.Matrix3();
  t.cam_from_model.translation = r.Vector3();
  t.z_t = r.Pod<double>();
  t.center.x = r.Pod<float>();
  t.center.y = r.Pod<float>();
  t.offset.x = r.Pod<int32_t>();
  t.offset.y = r.Pod<int32_t>();
  const int cols = r.Pod<int32_t>(), rows = r.Pod<int32_t>();
  if (cols < 0 || rows < 0 || cols > 4096 || rows > 4096) r.Fail("bad mask size");
  t.size = cv::Size(cols, rows);
  if (!with_masks) {
    // The mask's runs are skipped, not copied (most of a template record's bytes).
    const uint64_t num_runs = r.Pod<uint64_t>();
    if (num_runs > (uint64_t{1} << 40)) r.Fail("array length out of range");
    r.Skip(num_runs * sizeof(uint32_t));
  }
  const std::vector<uint32_t> runs = with_masks ? r.Vector<uint32_t>() : std::vector<uint32_t>();
  if (with_masks && cols > 0 && rows > 0) {
    t.mask = storage.Get(index, rows, cols);
    uint8_t* p = t.mask.ptr<uint8_t>();
    size_t pos = 0;
    const size_t total = t.mask.total();
    bool on = false;
    for (uint32_t run : runs) {
      if (run > total - pos) r.Fail("mask runs exceed the mask");
      std::memset(p + pos, on ? 255 : 0, run);
      pos += run;
      on = !on;
    }
    if (pos != total) r.Fail("mask runs do not cover the mask");
  } else {
    t.mask.release();
  }
  t.area = r.Pod<int32_t>();
  t.mask_box.x = r.Pod<int32_t>();
  t.mask_box.y = r.Pod<int32_t>();
  t.mask_box.width = r.Pod<int32_t>();
  t.mask_box.height = r.Pod<int32_t>();
  t.depth_edge_count = r.Pod<int32_t>();
  t.median_depth = r.Pod<float>();
  for (int k = 0; k < 3; ++k) {
    counts[k] = r.Pod<uint32_t>();
    if (counts[k] > 100000) r.Fail("feature count out of range");
  }
}

// Views of the bulk arrays (WriteBulk) for every template, after checking the layout and the
// bytes that must hold a bool.
void ReadBulk(Reader& r, std::vector<Template>& templates,
              const std::vector<std::array<uint32_t, 3>>& counts,
              const std::shared_ptr<const void>& storage) {
  uint64_t total[3] = {0, 0, 0};
  for (const auto& c : counts)
    for (int k = 0; k < 3; ++k) total[k] += c[k];
  r.Align(kBulkAlignment);
  const NormalFeature* normals = r.View<NormalFeature>(total[0]);
  r.Align(kBulkAlignment);
  const FeaturePoint* gradients = r.View<FeaturePoint>(total[1]);
  r.Align(kBulkAlignment);
  const GridSample* grid = r.View<GridSample>(total[2]);
  const size_t valid_at = OffsetOf<GridSample>(&GridSample::valid);
  for (uint64_t i = 0; i < total[2]; ++i)
    if (reinterpret_cast<const uint8_t*>(grid + i)[valid_at] > 1) r.Fail("grid flag out of range");
  for (size_t i = 0; i < templates.size(); ++i) {
    Template& t = templates[i];
    t.normal_features = SharedArray<NormalFeature>::View(normals, counts[i][0]);
    t.gradient_features = SharedArray<FeaturePoint>::View(gradients, counts[i][1]);
    t.grid = SharedArray<GridSample>::View(grid, counts[i][2]);
    t.storage = storage;
    normals += counts[i][0];
    gradients += counts[i][1];
    grid += counts[i][2];
  }
}

// Bytes a stored template takes at least (its fixed fields), which bounds the count a payload
// can declare before anything is allocated for it.
constexpr size_t kMinTemplateBytes = 200;
constexpr int kMaxGridSize = 64;

bool Finite(double v) { return std::isfinite(v); }

// What the consumers of a loaded DB index with, checked so that a corrupted file (one with a
// valid checksum but inconsistent content) is refused rather than read out of bounds later.
void CheckOptions(const Reader& r, const TemplateDb& db) {
  try {
    db.training.Check();
    db.hashing.Check();
    db.camera.Check();
  } catch (const InputError& e) {
    r.Fail(std::string("stored options: ") + e.what());
  }
  if (!Finite(db.theta_e) || db.theta_e < 0) r.Fail("depth-edge threshold out of range");
  if (db.training.grid_size > kMaxGridSize) r.Fail("grid size out of range");
  if (db.training.template_size > 4096) r.Fail("template size out of range");
}

void CheckTemplates(const Reader& r, const TemplateDb& db) {
  std::set<int> ids;
  uint64_t next = 0;
  for (const ObjectEntry& o : db.objects) {
    if (!ids.insert(o.obj_id).second) r.Fail("object " + std::to_string(o.obj_id) + " twice");
    if (!(Finite(o.diameter) && o.diameter > 0 && Finite(o.z_t) && o.z_t > 0 &&
          Finite(o.bounding_radius) && o.bounding_radius >= 0 && o.center.allFinite()))
      r.Fail("object " + std::to_string(o.obj_id) + ": geometry out of range");
    if (o.first_template != next ||
        uint64_t{o.first_template} + o.num_templates > db.templates.size())
      r.Fail("object " + std::to_string(o.obj_id) + ": template range out of range");
    next = uint64_t{o.first_template} + o.num_templates;
    for (const Eigen::Matrix3d& m : o.symmetries_discrete)
      if (!m.allFinite()) r.Fail("symmetry not finite");
    for (const Eigen::Vector3d& a : o.symmetry_axes)
      if (!a.allFinite() || a.norm() < 1e-9) r.Fail("symmetry axis out of range");
  }
  if (next != db.templates.size()) r.Fail("templates not covered by the objects");
  const int cells = db.training.grid_size * db.training.grid_size;
  for (const ObjectEntry& o : db.objects) {
    for (uint32_t i = o.first_template; i < o.first_template + o.num_templates; ++i) {
      const Template& t = db.templates[i];
      auto fail = [&](const char* what) { r.Fail("template " + std::to_string(i) + ": " + what); };
      if (t.obj_id != o.obj_id) fail("object id differs from its object's");
      if (!(Finite(t.z_t) && t.z_t > 0 && t.cam_from_model.rotation.allFinite() &&
            t.cam_from_model.translation.allFinite() && t.view.rotation.allFinite() &&
            Finite(t.center.x) && Finite(t.center.y) && Finite(t.median_depth)))
        fail("pose out of range");
      if (t.size.width <= 0 || t.size.height <= 0) fail("empty template");
      const cv::Rect inside(0, 0, t.size.width, t.size.height);
      // Sizes first: the area of an arbitrary box overflows an int.
      if (t.mask_box.width < 0 || t.mask_box.height < 0 || t.mask_box.width > t.size.width ||
          t.mask_box.height > t.size.height || t.mask_box.x < 0 || t.mask_box.y < 0 ||
          t.mask_box.x > t.size.width || t.mask_box.y > t.size.height ||
          (t.mask_box.area() > 0 && (t.mask_box & inside) != t.mask_box))
        fail("mask box outside the template");
      if (t.area < 0 || t.area > t.size.area()) fail("mask area out of range");
      auto check_point = [&](const FeaturePoint& f, bool normal) {
        if (f.x < 0 || f.y < 0 || f.x >= t.size.width || f.y >= t.size.height)
          fail("feature outside the template");
        if (f.bin >= (normal ? kHashNormalBins : 8)) fail("feature bin out of range");
      };
      for (const NormalFeature& f : t.normal_features) {
        check_point(f, true);
        if (!Finite(f.depth)) fail("feature depth not finite");
      }
      for (const FeaturePoint& f : t.gradient_features) check_point(f, false);
      if (static_cast<int>(t.grid.size()) != cells) fail("grid size differs");
      for (const GridSample& g : t.grid) {
        if (!Finite(g.depth)) fail("grid depth not finite");
        if (g.valid && g.normal_bin >= kHashNormalBins) fail("grid bin out of range");
      }
    }
  }
}

void CheckTables(const Reader& r, const TemplateDb& db, int grid_size, int depth_bins,
                 uint32_t table_templates, const std::vector<HashTable>& tables) {
  if (grid_size != db.training.grid_size) r.Fail("table grid size differs from the training's");
  if (table_templates != db.templates.size()) r.Fail("table template count differs");
  for (const HashTable& h : tables) {
    for (const std::vector<float>* bounds : {&h.spec.bounds2, &h.spec.bounds3}) {
      if (static_cast<int>(bounds->size()) != depth_bins - 1)
        r.Fail("depth bin bounds inconsistent");
      for (size_t k = 0; k < bounds->size(); ++k)
        if (!Finite((*bounds)[k]) || (k > 0 && (*bounds)[k] < (*bounds)[k - 1]))
          r.Fail("depth bin bounds not ascending");
    }
    if (h.offsets.front() != 0) r.Fail("hash table offsets inconsistent");
    for (size_t k = 0; k + 1 < h.offsets.size(); ++k)
      if (h.offsets[k + 1] < h.offsets[k]) r.Fail("hash table offsets not ascending");
    for (size_t k = 0; k + 1 < h.offsets.size(); ++k) {
      for (uint32_t i = h.offsets[k]; i < h.offsets[k + 1]; ++i) {
        if (h.ids[i] >= table_templates) r.Fail("template id out of range in a hash table");
        if (i > h.offsets[k] && h.ids[i - 1] >= h.ids[i]) r.Fail("hash table bin not sorted");
      }
    }
  }
}

}  // namespace

int TemplateDb::MinDepthEdgeCount() const {
  int best = std::numeric_limits<int>::max();
  for (const Template& t : templates) best = std::min(best, t.depth_edge_count);
  return templates.empty() ? 0 : best;
}

const ObjectEntry* TemplateDb::FindObject(int obj_id) const {
  for (const ObjectEntry& o : objects) {
    if (o.obj_id == obj_id) return &o;
  }
  return nullptr;
}

bool TrainedWith(const TemplateDb& db, const TrainingOptions& training,
                 const HashingOptions& hashing) {
  TrainingOptions wanted_training = training;
  wanted_training.batch_size = db.training.batch_size;  // renders in other batches, same DB
  Writer a, b;
  WriteOptions(a, db.training);
  WriteOptions(a, db.hashing);
  WriteOptions(b, wanted_training);
  WriteOptions(b, hashing);
  return a.buffer() == b.buffer();
}

void SaveTemplateDb(const fs::path& path, const TemplateDb& db) {
  Writer w;
  size_t estimate = 4096;
  for (const Template& t : db.templates) {
    estimate += 512 + sizeof(NormalFeature) * t.normal_features.size() +
                sizeof(FeaturePoint) * t.gradient_features.size() +
                sizeof(GridSample) * t.grid.size() + 8 * static_cast<size_t>(t.mask.rows);
  }
  for (const HashTable& h : db.tables.tables())
    estimate += 4 * (h.offsets.size() + h.ids.size()) + 64;
  w.buffer().reserve(estimate);
  WriteOptions(w, db.training);
  WriteOptions(w, db.hashing);
  WriteCamera(w, db.camera);
  w.Pod<double>(db.theta_e);
  w.Pod<uint32_t>(static_cast<uint32_t>(db.objects.size()));
  for (const ObjectEntry& o : db.objects) {
    w.Pod<int32_t>(o.obj_id);
    w.String(o.name);
    w.Pod<double>(o.diameter);
    w.Pod<double>(o.z_t);
    w.Pod<double>(o.bounding_radius);
    w.Vector3(o.center);
    w.Pod<uint8_t>(o.symmetric ? 1 : 0);
    w.Pod<uint32_t>(static_cast<uint32_t>(o.symmetries_discrete.size()));
    for (const Eigen::Matrix3d& m : o.symmetries_discrete) w.Matrix3(m);
    w.Pod<uint32_t>(static_cast<uint32_t>(o.symmetry_axes.size()));
    for (const Eigen::Vector3d& a : o.symmetry_axes) w.Vector3(a);
    w.Pod<uint8_t>(o.views_cut ? 1 : 0);
    w.Pod<uint32_t>(o.first_template);
    w.Pod<uint32_t>(o.num_templates);
    w.Pod<int32_t>(o.min_depth_edge_count);
  }
  w.Pod<uint64_t>(db.templates.size());
  for (uint32_t x : BulkLayout()) w.Pod<uint32_t>(x);
  for (const Template& t : db.templates) WriteTemplate(w, t);
  WriteBulk(w, db.templates);
  w.Pod<int32_t>(db.tables.grid_size());
  w.Pod<int32_t>(db.tables.depth_bins());
  w.Pod<uint32_t>(db.tables.num_templates());
  w.Pod<uint32_t>(static_cast<uint32_t>(db.tables.size()));
  for (const HashTable& h : db.tables.tables()) {
    for (int p : h.spec.points) w.Pod<int32_t>(p);
    w.Vector(h.spec.bounds2);
    w.Vector(h.spec.bounds3);
    // Offsets and ids as they lie in memory (read in place).
    for (const SharedArray<uint32_t>* a : {&h.offsets, &h.ids}) {
      w.Pod<uint64_t>(a->size());
      w.Align(kBulkAlignment);
      w.Bytes(a->data(), a->size() * sizeof(uint32_t));
    }
  }
  WriteBinaryFile(path, kFormat, w.buffer());
}

namespace {

// The DB in `payload` (its checksum not yet known).
TemplateDb ParseTemplateDb(const std::shared_ptr<const BinaryPayload>& payload, bool with_masks) {
  const size_t payload_size = payload->size();
  Reader r = payload->Reader();
  TemplateDb db;
  db.training = ReadTrainingOptions(r);
  db.hashing = ReadHashingOptions(r);
  db.camera = ReadCamera(r);
  db.theta_e = r.Pod<double>();
  CheckOptions(r, db);
  const uint32_t num_objects = r.Pod<uint32_t>();
  if (num_objects > 100000) r.Fail("object count out of range");
  db.objects.resize(num_objects);
  for (ObjectEntry& o : db.objects) {
    o.obj_id = r.Pod<int32_t>();
    o.name = r.String();
    o.diameter = r.Pod<double>();
    o.z_t = r.Pod<double>();
    o.bounding_radius = r.Pod<double>();
    o.center = r.Vector3();
    o.symmetric = r.Pod<uint8_t>() != 0;
    const uint32_t num_discrete = r.Pod<uint32_t>();
    if (num_discrete > 10000) r.Fail("symmetry count out of range");
    for (uint32_t k = 0; k < num_discrete; ++k) o.symmetries_discrete.push_back(r.Matrix3());
    const uint32_t num_axes = r.Pod<uint32_t>();
    if (num_axes > 3) r.Fail("continuous symmetry count out of range");
    for (uint32_t k = 0; k < num_axes; ++k) o.symmetry_axes.push_back(r.Vector3());
    o.views_cut = r.Pod<uint8_t>() != 0;
    o.first_template = r.Pod<uint32_t>();
    o.num_templates = r.Pod<uint32_t>();
    o.min_depth_edge_count = r.Pod<int32_t>();
  }
  const uint64_t num_templates = r.Pod<uint64_t>();
  if (num_templates > payload_size / kMinTemplateBytes || num_templates > kMaxTemplates)
    r.Fail("template count out of range");
  for (uint32_t x : BulkLayout())
    if (r.Pod<uint32_t>() != x)
      r.Fail("its arrays have another memory layout (written on another platform); retrain it");
  db.templates.resize(num_templates);
  const int mask_size = db.training.template_size;
  MaskStorage storage(with_masks ? num_templates : 0, mask_size, mask_size);
  std::vector<std::array<uint32_t, 3>> counts(num_templates);
  for (size_t i = 0; i < db.templates.size(); ++i) {
    ReadTemplate(r, db.templates[i], with_masks, storage, i, counts[i].data());
  }
  ReadBulk(r, db.templates, counts, payload);
  const int grid_size = r.Pod<int32_t>(), depth_bins = r.Pod<int32_t>();
  const uint32_t table_templates = r.Pod<uint32_t>();
  const uint32_t num_tables = r.Pod<uint32_t>();
  if (num_tables > 100000 || depth_bins < 1 || depth_bins > kMaxDepthBins || grid_size < 1 ||
      grid_size > kMaxGridSize)
    r.Fail("bad table header");
  CheckTemplates(r, db);
  std::vector<HashTable> tables(num_tables);
  const uint32_t num_bins = depth_bins * depth_bins * kNormalTriples;
  for (HashTable& h : tables) {
    for (int& p : h.spec.points) {
      p = r.Pod<int32_t>();
      if (p < 0 || p >= grid_size * grid_size) r.Fail("grid point out of range");
    }
    h.spec.bounds2 = r.Vector<float>();
    h.spec.bounds3 = r.Vector<float>();
    for (SharedArray<uint32_t>* a : {&h.offsets, &h.ids}) {
      const uint64_t n = r.Pod<uint64_t>();
      r.Align(kBulkAlignment);
      *a = SharedArray<uint32_t>::View(r.View<uint32_t>(n), n);
    }
    h.storage = payload;
    if (h.offsets.size() != num_bins + 1 || h.offsets.back() != h.ids.size()) {
      r.Fail("hash table offsets inconsistent");
    }
  }
  if (!r.AtEnd()) r.Fail("unread bytes at the end of the payload");
  CheckTables(r, db, grid_size, depth_bins, table_templates, tables);
  db.tables = HashTables(grid_size, depth_bins, std::move(tables), table_templates,
                         /*check_sorted=*/false);  // CheckTables did
  return db;
}

}  // namespace

TemplateDb LoadTemplateDb(const fs::path& path, bool with_masks) {
  // The mapping stays alive with the DB: the bulk arrays are read in place. The checksum runs on
  // a thread of its own meanwhile; a corrupted file is reported as corrupted even when the parse
  // fails first.
  const auto payload = std::make_shared<const BinaryPayload>(
      ReadBinaryFile(path, kFormat, /*verify_checksum=*/false));
  PendingChecksum checksum(payload, kFormat);
  TemplateDb db;
  try {
    db = ParseTemplateDb(payload, with_masks);
  } catch (const InputError&) {
    checksum.Verify();
    throw;
  }
  checksum.Verify();
  return db;
}

}  // namespace cascade

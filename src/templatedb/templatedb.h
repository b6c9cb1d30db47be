// The template DB (Hodan et al. 2015, Sec. III-A and III-B): the templates of every object,
// rendered for one camera, with the hash tables built over all of them, and the settings they
// were trained with. Training (TrainTemplateDb), its binary file (SaveTemplateDb /
// LoadTemplateDb) and the check whether a DB was trained with given settings (TrainedWith).
//
// File layout (little-endian, core/binary_io.h): magic "CSCDTDB\0" (8 bytes), uint32 format
// version, uint32 0, uint64 payload size, payload, uint64 word checksum (WordChecksum64) of the
// payload. The payload holds the training and hashing options, the camera, theta_e, the objects,
// the bulk records' layout, the templates (masks run-length encoded), then the features, grids
// and hash tables as they lie in memory, 64-byte aligned. Written to a temporary file and
// renamed; loaded zero-copy: the arrays are views into the file's mapping, which the DB keeps.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/object_model.h"
#include "hashing/tables.h"
#include "templates/templates.h"

namespace cascade {

// Version 6: the training option entry_grid_scale and the hashing option
// scaled_entry_bin_fraction. Version 5: the features, grids and hash tables stored as they lie in
// memory, aligned, and read in place from the mapped file (zero-copy: processes that load one DB
// share its pages); a word checksum. Version 4: the viewpoint options' view_step and
// use_symmetries, the hashing options' reachability settings, the objects' symmetries.
constexpr uint32_t kTemplateDbVersion = 6;
// The most templates one DB holds (T-LESS's 30 objects at the default sphere: 0.5 M); training
// and loading refuse more.
constexpr size_t kMaxTemplates = 1'000'000;

struct ObjectEntry {
  int obj_id = 0;
  std::string name;
  double diameter = 0.0;                             // mm
  double z_t = 0.0;                                  // training distance, mm
  double bounding_radius = 0.0;                      // mm, around the bounding-box centre
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // bounding-box centre, model frame, mm
  bool symmetric = false;
  std::vector<Eigen::Matrix3d> symmetries_discrete;  // rotations as declared (no identity)
  std::vector<Eigen::Vector3d> symmetry_axes;        // continuous symmetries' axes, model frame
  bool views_cut = false;       // its views were cut by the symmetries (TrainingTimes::views_cut)
  uint32_t first_template = 0;  // templates [first, first + count) in TemplateDb::templates
  uint32_t num_templates = 0;
  int min_depth_edge_count = 0;
};

// The object's symmetry rotations, the identity first: the discrete ones, each combined with
// turns about the first continuous axis in steps of `continuous_step` (rad).
std::vector<Eigen::Matrix3d> SymmetryRotations(const ObjectEntry& object,
                                               double continuous_step = M_PI / 180);

struct TemplateDb {
  TrainingOptions training;
  HashingOptions hashing;
  Camera camera;         // the test camera the templates were rendered for
  double theta_e = 0.0;  // depth-edge threshold used for the templates, mm
  std::vector<ObjectEntry> objects;
  std::vector<Template> templates;
  HashTables tables;

  // Least depth-edge count over all templates (the pre-filter's reference).
  int MinDepthEdgeCount() const;
  const ObjectEntry* FindObject(int obj_id) const;
};

void SaveTemplateDb(const std::filesystem::path& path, const TemplateDb& db);
// Throws InputError naming the file when it is missing, not a template DB (magic), from
// another format version, truncated or corrupted (checksum). with_masks = false skips
// decoding the template masks (Template::mask stays empty; area and mask_box are kept).
TemplateDb LoadTemplateDb(const std::filesystem::path& path, bool with_masks = true);
// Whether `db` was trained with these options: every field the DB stores, except the render
// batch size (which does not change what is trained).
bool TrainedWith(const TemplateDb& db, const TrainingOptions& training,
                 const HashingOptions& hashing);

struct TrainReport {
  double render_ms = 0.0;
  double features_ms = 0.0;
  double hashing_ms = 0.0;
  HashingStats hashing;
};

// The number of templates TrainTemplateDb will render for these models (TrainingViews of each):
// the total of a progress bar.
size_t CountTrainingViews(const std::vector<ObjectModel>& models, const Camera& camera,
                          const TrainingOptions& training);

// Throws InputError when the models' templates would exceed kMaxTemplates (cheaply: the count
// before the symmetries first). TrainTemplateDb calls it.
void CheckTrainingSize(const std::vector<ObjectModel>& models, const Camera& camera,
                       const TrainingOptions& training);

// Trains templates of every model (rendered for `camera`) and builds the hash tables over
// all of them. theta_e = training.depth_edge_fraction * smallest diameter. `progress` gets
// the number of templates finished (total: CountTrainingViews).
TemplateDb TrainTemplateDb(const std::vector<ObjectModel>& models, const Camera& camera,
                           const TrainingOptions& training, const HashingOptions& hashing,
                           const std::function<void(size_t)>& progress = {},
                           TrainReport* report = nullptr);

}  // namespace cascade

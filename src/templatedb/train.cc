// Training of the template DB: the templates of every object, then the hash tables over all.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/errors.h"
#include "core/progress.h"
#include "render/render.h"
#include "templatedb/templatedb.h"

namespace cascade {

void CheckTrainingSize(const std::vector<ObjectModel>& models, const Camera& camera,
                       const TrainingOptions& training) {
  auto refuse = [&](size_t views, const char* what) {
    throw InputError("train: " + std::to_string(views) + " templates" + what +
                     " exceed the limit of " + std::to_string(kMaxTemplates) +
                     " (about 12 GB while training); take a larger step (--step-deg, "
                     "training.viewpoints) or fewer objects");
  };
  // Before the symmetries cut them (counted without sampling a single view): far beyond the
  // limit, the exact count is not worth sampling millions of views for.
  const size_t raw = models.size() * static_cast<size_t>(NumViewDirections(training.viewpoints)) *
                     static_cast<size_t>(NumInplaneRotations(training.viewpoints));
  if (raw > 16 * kMaxTemplates) refuse(raw, " (before symmetries)");
  if (raw <= kMaxTemplates) return;
  const size_t views = CountTrainingViews(models, camera, training);
  if (views > kMaxTemplates) refuse(views, "");
}

TemplateDb TrainTemplateDb(const std::vector<ObjectModel>& models, const Camera& camera,
                           const TrainingOptions& training, const HashingOptions& hashing,
                           const std::function<void(size_t)>& progress, TrainReport* report) {
  training.Check();
  hashing.Check();
  camera.Check("training camera");
  CASCADE_INPUT_CHECK(!models.empty(), "train: no object models given");
  CheckTrainingSize(models, camera, training);
  TemplateDb db;
  db.training = training;
  db.hashing = hashing;
  db.camera = camera;
  double min_diameter = std::numeric_limits<double>::max();
  for (const ObjectModel& m : models) min_diameter = std::min(min_diameter, m.diameter);
  CASCADE_INPUT_CHECK(min_diameter > 0, "train: an object has diameter 0");
  db.theta_e = training.depth_edge_fraction * min_diameter;

  Renderer renderer;
  TrainingTimes times;
  for (const ObjectModel& m : models) {
    const int index = renderer.AddModel(m);
    std::vector<Template> templates =
        TrainObjectTemplates(m, renderer, index, camera, training, db.theta_e, progress, &times);
    ObjectEntry e;
    e.obj_id = m.id;
    e.name = m.name;
    e.diameter = m.diameter;
    e.z_t = templates.empty() ? 0.0 : templates.front().z_t;
    e.bounding_radius = BoundingRadius(m);
    e.center = m.box.Center();
    e.symmetric = m.IsSymmetric();
    e.views_cut = times.views_cut;
    for (const Rigid3d& s : m.symmetries_discrete) e.symmetries_discrete.push_back(s.rotation);
    for (const ContinuousSymmetry& c : m.symmetries_continuous) {
      e.symmetry_axes.push_back(c.axis.normalized());
    }
    e.first_template = static_cast<uint32_t>(db.templates.size());
    e.num_templates = static_cast<uint32_t>(templates.size());
    e.min_depth_edge_count = std::numeric_limits<int>::max();
    for (const Template& t : templates) {
      e.min_depth_edge_count = std::min(e.min_depth_edge_count, t.depth_edge_count);
    }
    if (templates.empty()) e.min_depth_edge_count = 0;
    db.objects.push_back(e);
    for (Template& t : templates) db.templates.push_back(std::move(t));
  }
  Timer hashing_timer;
  HashingStats stats;
  db.tables = BuildHashTables(db.templates, training.grid_size, hashing, &stats);
  // The scaled grids have served the tables (2 x 144 samples per template).
  for (Template& t : db.templates) std::vector<std::vector<GridSample>>().swap(t.scaled_grids);
  if (report) {
    report->render_ms = times.render_ms;
    report->features_ms = times.features_ms;
    report->hashing_ms = hashing_timer.ElapsedMs();
    report->hashing = stats;
  }
  return db;
}

size_t CountTrainingViews(const std::vector<ObjectModel>& models, const Camera& camera,
                          const TrainingOptions& training) {
  Renderer renderer;
  size_t total = 0;
  for (const ObjectModel& m : models) {
    if (!m.IsSymmetric() || !training.viewpoints.use_symmetries) {
      total += SampleViewpoints(training.viewpoints).size();
      continue;
    }
    total += TrainingViews(m, renderer, renderer.AddModel(m), camera, training).size();
  }
  return total;
}

std::vector<Eigen::Matrix3d> SymmetryRotations(const ObjectEntry& object, double continuous_step) {
  std::vector<Eigen::Matrix3d> discrete{Eigen::Matrix3d::Identity()};
  for (const Eigen::Matrix3d& m : object.symmetries_discrete) discrete.push_back(m);
  if (object.symmetry_axes.empty()) return discrete;
  const int n = std::max(1, static_cast<int>(std::ceil(2 * M_PI / continuous_step)));
  std::vector<Eigen::Matrix3d> all;
  for (const Eigen::Matrix3d& d : discrete) {
    for (int k = 0; k < n; ++k) {
      all.push_back(
          d * Eigen::AngleAxisd(2 * M_PI * k / n, object.symmetry_axes.front()).toRotationMatrix());
    }
  }
  return all;
}

}  // namespace cascade

// cascade info: checks and summarises a frame folder, a BOP dataset, a models folder or a
// template DB.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "commands.h"
#include "core/errors.h"
#include "hashing/vote.h"
#include "io/io.h"
#include "templatedb/templatedb.h"

namespace cascade::tools {
namespace {

struct InfoFlags {
  std::string rgbd;
  std::string dataset;
  std::string split = "test";
  std::string models;
  std::string templates;
  CommonFlags common;
};

void RunInfo(const InfoFlags& f) {
  ApplyCommonFlags(f.common);
  CASCADE_INPUT_CHECK(
      !f.rgbd.empty() || !f.dataset.empty() || !f.models.empty() || !f.templates.empty(),
      "info: give --rgbd, --dataset, --models or --templates");
  if (!f.rgbd.empty()) {
    const RgbdFrame frame = ReadFrameFolder(f.rgbd);
    int valid = frame.HasDepth() ? cv::countNonZero(frame.depth > 0) : 0;
    std::printf(
        "frame %s: %dx%d, fx %.2f fy %.2f cx %.2f cy %.2f, depth_scale %g, %s\n", f.rgbd.c_str(),
        frame.camera.width, frame.camera.height, frame.camera.fx(), frame.camera.fy(),
        frame.camera.cx(), frame.camera.cy(), frame.camera.depth_scale,
        frame.HasDepth() ? (std::to_string(valid) + " valid depth pixels").c_str() : "no depth");
  }
  if (!f.models.empty()) {
    for (const ObjectModel& m : LoadObjectModels(f.models)) {
      std::printf("obj %2d: %7zu vertices %7zu faces, diameter %.2f mm, %zu symmetries%s\n", m.id,
                  m.mesh.vertices.size(), m.mesh.triangles.size(), m.diameter, m.symmetries.size(),
                  m.IsSymmetric() ? " (symmetric)" : "");
    }
  }
  if (!f.templates.empty()) {
    const TemplateDb db = LoadTemplateDb(f.templates, /*with_masks=*/false);
    std::printf(
        "templates %s: %zu templates of %zu objects, %dx%d px, grid %d, %zu tables "
        "(multi-entry margins %.1f mm, %.1f deg), theta_e %.2f mm, camera fx %.2f fy %.2f\n",
        f.templates.c_str(), db.templates.size(), db.objects.size(), db.training.template_size,
        db.training.template_size, db.training.grid_size, db.tables.size(),
        db.hashing.entry_depth_margin, db.hashing.entry_normal_margin * 180 / M_PI, db.theta_e,
        db.camera.fx(), db.camera.fy());
    // Tables each template is entered in (all three points of the table's triplet on it), and
    // the bins it is in over them (more than the tables with multi-entry).
    const std::vector<uint16_t>& tables_in = db.tables.tables_per_template();
    std::vector<int> entries(db.templates.size(), 0);
    for (const HashTable& table : db.tables.tables())
      for (uint32_t id : table.ids) ++entries[id];
    // Tables in which the template is in a bin that votes: bins longer than the vote's cap
    // (VoteOptions::max_bin_fraction, the default) are skipped.
    const VoteOptions vote;
    const size_t cap = MaxVotingBin(vote, db.tables.num_templates());
    std::vector<int> voting(db.templates.size(), 0), capped(db.templates.size(), 0);
    std::vector<uint32_t> last(db.templates.size(), 0);
    for (uint32_t h = 0; h < db.tables.size(); ++h) {
      const HashTable& table = db.tables.tables()[h];
      for (size_t k = 0; k + 1 < table.offsets.size(); ++k) {
        if (table.offsets[k + 1] - table.offsets[k] > cap) {
          for (uint32_t i = table.offsets[k]; i < table.offsets[k + 1]; ++i) ++capped[table.ids[i]];
          continue;
        }
        for (uint32_t i = table.offsets[k]; i < table.offsets[k + 1]; ++i) {
          const uint32_t id = table.ids[i];
          if (last[id] != h + 1) last[id] = h + 1, ++voting[id];
        }
      }
    }
    for (const ObjectEntry& e : db.objects) {
      double tables_sum = 0, entries_sum = 0;
      int tables_min = static_cast<int>(db.tables.size()), max_edges = 0;
      for (uint32_t i = e.first_template; i < e.first_template + e.num_templates; ++i) {
        tables_sum += tables_in[i];
        entries_sum += entries[i];
        tables_min = std::min<int>(tables_min, tables_in[i]);
        max_edges = std::max(max_edges, db.templates[i].depth_edge_count);
      }
      std::printf(
          "obj %2d: %5u templates, diameter %.2f mm, Z_t %.1f mm, bounding radius %.2f mm, "
          "depth edges %d..%d px, in %.1f tables (least %d), %.2f bins per table%s\n",
          e.obj_id, e.num_templates, e.diameter, e.z_t, e.bounding_radius, e.min_depth_edge_count,
          max_edges, e.num_templates ? tables_sum / e.num_templates : 0.0, tables_min,
          tables_sum > 0 ? entries_sum / tables_sum : 0.0, e.symmetric ? " (symmetric)" : "");
      double voting_sum = 0, capped_sum = 0;
      int voting_min = static_cast<int>(db.tables.size()), short_of = 0;
      for (uint32_t i = e.first_template; i < e.first_template + e.num_templates; ++i) {
        voting_sum += voting[i];
        capped_sum += capped[i];
        voting_min = std::min(voting_min, voting[i]);
        short_of += voting[i] < MinVotesFor(vote, tables_in[i]);
      }
      std::printf(
          "        voting (bins of at most %zu ids): in %.1f tables (least %d); %d templates "
          "(%.1f %%) in fewer than their vote threshold; %.1f %% of the entries in longer bins\n",
          cap, e.num_templates ? voting_sum / e.num_templates : 0.0, voting_min, short_of,
          e.num_templates ? 100.0 * short_of / e.num_templates : 0.0,
          entries_sum > 0 ? 100.0 * capped_sum / entries_sum : 0.0);
      // Coverage: how far a random rotation lies from its nearest template, modulo the
      // object's symmetries.
      std::vector<Eigen::Matrix3d> rotations;
      for (uint32_t i = e.first_template; i < e.first_template + e.num_templates; ++i) {
        rotations.push_back(db.templates[i].cam_from_model.rotation);
      }
      const ViewCoverage c = MeasureViewCoverage(rotations, SymmetryRotations(e));
      std::printf(
          "        coverage: random rotation to nearest template median %.1f deg, "
          "95th percentile %.1f deg, max %.1f deg (%d samples)\n",
          c.median * 180 / M_PI, c.p95 * 180 / M_PI, c.max * 180 / M_PI, c.samples);
    }
  }
  if (!f.dataset.empty()) {
    const BopDataset dataset(f.dataset, f.split);
    const std::vector<int> scenes = dataset.SceneIds();
    size_t images = 0, instances = 0;
    for (int scene_id : scenes) {
      const SceneData scene = dataset.ReadScene(scene_id);
      images += scene.cameras.size();
      for (const auto& [im_id, gt] : scene.gt) instances += gt.size();
    }
    std::printf(
        "dataset %s (%s): %zu scenes, %zu images, %zu ground-truth instances, %zu targets\n",
        f.dataset.c_str(), f.split.c_str(), scenes.size(), images, instances,
        dataset.ReadTargets().size());
  }
}

}  // namespace

CASCADE_REGISTER_COMMAND(info, 70) {
  auto flags = std::make_shared<InfoFlags>();
  CLI::App* sub = app.add_subcommand(
      "info",
      "Check and summarise a frame folder, a BOP dataset, a models folder or a template DB");
  sub->add_option("--rgbd", flags->rgbd, "frame folder (rgb.png, depth.png, camera.json)");
  sub->add_option("--dataset", flags->dataset, "BOP dataset folder");
  sub->add_option("--split", flags->split, "split of --dataset")->capture_default_str();
  sub->add_option("--models", flags->models, "BOP models folder (models_info.json, obj_*.ply)");
  sub->add_option("--templates", flags->templates, "template DB written by cascade train");
  AddCommonFlags(sub, &flags->common);
  sub->callback([flags] { RunInfo(*flags); });
}

}  // namespace cascade::tools

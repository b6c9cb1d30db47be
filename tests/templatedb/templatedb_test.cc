// The template DB file (templatedb/templatedb.h): round trip, TrainedWith, and the refusal of
// damaged, foreign and old files.
#include "templatedb/templatedb.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>

#include "core/binary_io.h"
#include "core/errors.h"
#include "pyramid/pyramid.h"
#include "support/trained_db.h"

namespace cascade {
namespace {

namespace fs = std::filesystem;

class DbFile : public testing::TrainedDb {
 protected:
  fs::path Path(const std::string& name) {
    fs::create_directories(CASCADE_TEST_OUTPUT_DIR);
    return fs::path(CASCADE_TEST_OUTPUT_DIR) / name;
  }
  static std::string Read(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  static void Write(const fs::path& p, const std::string& s) {
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out << s;
  }
  static std::string LoadError(const fs::path& p) {
    try {
      LoadTemplateDb(p);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
};

// The objects' symmetries and the viewpoint and reachability settings survive the file.
TEST_F(DbFile, SymmetriesAndViewSettingsRoundTrip) {
  TemplateDb db = *db_;
  db.objects[0].symmetries_discrete = {
      Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix()};
  db.objects[0].symmetry_axes = {Eigen::Vector3d(0, 0.6, 0.8)};
  db.training.viewpoints.view_step = 0.2;
  db.training.viewpoints.use_symmetries = false;
  db.hashing.min_tables_per_template = 7;
  const fs::path path = Path("symmetries.tdb");
  SaveTemplateDb(path, db);
  const TemplateDb loaded = LoadTemplateDb(path, /*with_masks=*/false);
  ASSERT_EQ(loaded.objects[0].symmetries_discrete.size(), 1u);
  EXPECT_TRUE(loaded.objects[0].symmetries_discrete[0].isApprox(
      db.objects[0].symmetries_discrete[0], 1e-12));
  ASSERT_EQ(loaded.objects[0].symmetry_axes.size(), 1u);
  EXPECT_TRUE(loaded.objects[0].symmetry_axes[0].isApprox(db.objects[0].symmetry_axes[0]));
  EXPECT_EQ(loaded.training.viewpoints.view_step, 0.2);
  EXPECT_FALSE(loaded.training.viewpoints.use_symmetries);
  EXPECT_EQ(loaded.hashing.min_tables_per_template, 7);
  EXPECT_FALSE(TrainedWith(loaded, db_->training, db_->hashing));
  // Discrete x continuous (1 deg steps): 2 x 360 rotations, the identity first.
  const std::vector<Eigen::Matrix3d> all = SymmetryRotations(loaded.objects[0]);
  ASSERT_EQ(all.size(), 720u);
  EXPECT_TRUE(all[0].isApprox(Eigen::Matrix3d::Identity()));
}

TEST_F(DbFile, RoundTripIsIdentical) {
  const fs::path path = Path("roundtrip.tdb");
  SaveTemplateDb(path, *db_);
  EXPECT_FALSE(fs::exists(path.string() + ".tmp." + std::to_string(::getpid())));
  const TemplateDb loaded = LoadTemplateDb(path);
  ASSERT_EQ(loaded.templates.size(), db_->templates.size());
  for (size_t i = 0; i < loaded.templates.size(); ++i) {
    ASSERT_TRUE(loaded.templates[i] == db_->templates[i]) << "template " << i;
  }
  EXPECT_TRUE(loaded.tables == db_->tables);
  ASSERT_EQ(loaded.objects.size(), 1u);
  EXPECT_EQ(loaded.objects[0].obj_id, db_->objects[0].obj_id);
  EXPECT_EQ(loaded.objects[0].diameter, db_->objects[0].diameter);
  EXPECT_EQ(loaded.objects[0].z_t, db_->objects[0].z_t);
  EXPECT_EQ(loaded.objects[0].center, db_->objects[0].center);
  EXPECT_EQ(loaded.objects[0].symmetric, db_->objects[0].symmetric);
  EXPECT_EQ(loaded.objects[0].name, db_->objects[0].name);
  EXPECT_EQ(loaded.camera.K, db_->camera.K);
  EXPECT_EQ(loaded.theta_e, db_->theta_e);
  EXPECT_EQ(loaded.training.viewpoints.azimuth_step, db_->training.viewpoints.azimuth_step);
  EXPECT_EQ(loaded.training.min_feature_spacing, db_->training.min_feature_spacing);
  EXPECT_EQ(loaded.hashing.num_candidates, db_->hashing.num_candidates);
  EXPECT_EQ(loaded.hashing.seed, db_->hashing.seed);
  EXPECT_EQ(loaded.hashing.entry_depth_margin, db_->hashing.entry_depth_margin);
  EXPECT_EQ(loaded.hashing.entry_normal_margin, db_->hashing.entry_normal_margin);
  EXPECT_EQ(loaded.templates[3].grid[70].normal_turn, db_->templates[3].grid[70].normal_turn);
  EXPECT_TRUE(TrainedWith(loaded, db_->training, db_->hashing));
  HashingOptions other = db_->hashing;
  other.entry_normal_margin = 0;
  EXPECT_FALSE(TrainedWith(loaded, db_->training, other));
  TrainingOptions batched = db_->training;
  batched.batch_size = 7;  // renders in other batches: same DB
  EXPECT_TRUE(TrainedWith(loaded, batched, db_->hashing));
  TrainingOptions coarser = db_->training;
  coarser.grid_size = 10;
  EXPECT_FALSE(TrainedWith(loaded, coarser, db_->hashing));
  // Saving the loaded DB gives the same bytes.
  const fs::path again = Path("roundtrip2.tdb");
  SaveTemplateDb(again, loaded);
  EXPECT_EQ(Read(path), Read(again));
  // Without masks: everything else is kept.
  const TemplateDb light = LoadTemplateDb(path, false);
  EXPECT_TRUE(light.templates[3].mask.empty());
  EXPECT_EQ(light.templates[3].area, db_->templates[3].area);
  EXPECT_TRUE(light.tables == db_->tables);
}

TEST_F(DbFile, DamagedFilesAreRefusedWithTheirOwnMessage) {
  const fs::path good = Path("good.tdb");
  SaveTemplateDb(good, *db_);
  const std::string bytes = Read(good);

  const fs::path truncated = Path("truncated.tdb");
  Write(truncated, bytes.substr(0, bytes.size() / 2));
  const std::string e1 = LoadError(truncated);
  EXPECT_NE(e1.find("truncated"), std::string::npos) << e1;
  EXPECT_NE(e1.find(truncated.string()), std::string::npos) << e1;
  Write(truncated, bytes.substr(0, 12));
  EXPECT_NE(LoadError(truncated).find("truncated"), std::string::npos);

  const fs::path corrupted = Path("corrupted.tdb");
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x20;
  Write(corrupted, flipped);
  const std::string e2 = LoadError(corrupted);
  EXPECT_NE(e2.find("corrupted"), std::string::npos) << e2;
  EXPECT_NE(e2.find("checksum"), std::string::npos) << e2;
  EXPECT_NE(e2.find(corrupted.string()), std::string::npos) << e2;
  // Damage the parse trips over first (the training options at the payload's start) is still
  // reported as a checksum mismatch: the checksum runs beside the parse.
  for (const size_t at : {kBinaryHeaderSize + 1, kBinaryHeaderSize + 9, bytes.size() - 20}) {
    std::string early = bytes;
    early[at] ^= 0x7f;
    Write(corrupted, early);
    const std::string e = LoadError(corrupted);
    EXPECT_NE(e.find("checksum"), std::string::npos) << "byte " << at << ": " << e;
  }

  const fs::path foreign = Path("foreign.tdb");
  Write(foreign, "ply\nformat binary_little_endian 1.0\nelement vertex 3\n" + bytes);
  const std::string e3 = LoadError(foreign);
  EXPECT_NE(e3.find("not a template DB"), std::string::npos) << e3;
  EXPECT_NE(e3.find(foreign.string()), std::string::npos) << e3;

  const fs::path version = Path("version.tdb");
  std::string other = bytes;
  other[8] = static_cast<char>(kTemplateDbVersion + 1);
  Write(version, other);
  const std::string e4 = LoadError(version);
  EXPECT_NE(e4.find("format version " + std::to_string(kTemplateDbVersion + 1)), std::string::npos)
      << e4;
  EXPECT_NE(e4.find(version.string()), std::string::npos) << e4;

  const std::string e5 = LoadError(Path("does_not_exist.tdb"));
  EXPECT_NE(e5.find("cannot open"), std::string::npos) << e5;

  // A pyramid is not a template DB, nor a template DB a pyramid (the shared container checks the
  // magic of each).
  const fs::path pyramid_magic = Path("pyramid_magic.tdb");
  Write(pyramid_magic, std::string("CSCDPYR\0", 8) + bytes.substr(8));
  EXPECT_NE(LoadError(pyramid_magic).find("not a template DB"), std::string::npos);
  try {
    LoadTemplatePyramid(good);
    ADD_FAILURE() << "template DB read as a pyramid";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a template pyramid"), std::string::npos) << e.what();
  }

  // Five different messages.
  std::set<std::string> kinds;
  for (const std::string& e : {e1, e2, e3, e4, e5}) kinds.insert(e.substr(e.find(": ")));
  EXPECT_EQ(kinds.size(), 5u);
  EXPECT_NO_THROW(LoadTemplateDb(good));
}

// A DB of format version 2 (which stored the voting fields) is refused with the version message,
// before its payload is read.
// The progress bar's total is what training renders: a declared symmetry that the shape breaks
// (the test blocks) adds back the views it would have cut, a true one (a centred box) cuts them.
TEST(CountTrainingViews, IsWhatTrainingRenders) {
  const Rigid3d half_turn(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                          Eigen::Vector3d::Zero());
  ObjectModel blocks = testing::MakeTestObject(1);
  blocks.symmetries_discrete = {half_turn};
  blocks.ComputeGeometry();
  ObjectModel box;
  box.id = 2;
  testing::AddBox(box.mesh, {-40, -25, -15}, {40, 25, 15}, {0.7f, 0.7f, 0.7f});
  box.symmetries_discrete = {half_turn};
  box.ComputeGeometry();
  TrainingOptions training;
  training.viewpoints.view_step = training.viewpoints.inplane_step = 40 * M_PI / 180;
  const Camera camera = Camera::KinectV1();
  const size_t all = SampleViewpoints(training.viewpoints).size();
  const size_t expected = CountTrainingViews({blocks, box}, camera, training);
  size_t progressed = 0;
  const TemplateDb db = TrainTemplateDb({blocks, box}, camera, training, HashingOptions(),
                                        [&](size_t n) { progressed += n; });
  EXPECT_EQ(db.templates.size(), expected);
  EXPECT_EQ(progressed, expected);
  ASSERT_EQ(db.objects.size(), 2u);
  EXPECT_EQ(db.objects[0].num_templates, all);
  EXPECT_FALSE(db.objects[0].views_cut);
  EXPECT_LT(db.objects[1].num_templates, all);
  EXPECT_TRUE(db.objects[1].views_cut);
}

TEST_F(DbFile, Version4IsRefused) {
  const fs::path path = Path("version4.tdb");
  SaveTemplateDb(path, *db_);
  std::string bytes = Read(path);
  ASSERT_EQ(kTemplateDbVersion, 6u);
  const uint32_t four = 4;
  std::memcpy(&bytes[8], &four, 4);
  Write(path, bytes);
  const std::string e = LoadError(path);
  EXPECT_NE(e.find(path.string() + ": template DB format version 4, this build reads version 6; "
                                   "retrain it with `cascade train`"),
            std::string::npos)
      << e;
}

// The loaded DB reads its features, grids and hash tables in place from the file's mapping
// (zero-copy), identical to what was saved; a copy of a template keeps the mapping alive after
// the DB is gone, and writing to a loaded array copies it first.
TEST_F(DbFile, BulkArraysAreReadInPlaceAndOutliveTheDb) {
  const fs::path path = Path("in_place.tdb");
  SaveTemplateDb(path, *db_);
  Template kept;
  {
    const TemplateDb loaded = LoadTemplateDb(path);
    ASSERT_EQ(loaded.templates.size(), db_->templates.size());
    for (const Template& t : loaded.templates) {
      EXPECT_TRUE(t.normal_features.is_view());
      EXPECT_TRUE(t.gradient_features.is_view());
      EXPECT_TRUE(t.grid.is_view());
      EXPECT_NE(t.storage, nullptr);
    }
    for (const HashTable& h : loaded.tables.tables()) {
      EXPECT_TRUE(h.ids.is_view());
      EXPECT_TRUE(h.offsets.is_view());
      EXPECT_EQ(reinterpret_cast<uintptr_t>(h.ids.data()) % alignof(uint32_t), 0u);
    }
    EXPECT_TRUE(loaded.tables == db_->tables);
    kept = loaded.templates[5];
  }
  EXPECT_TRUE(kept == db_->templates[5]);  // the mapping is still there
  SharedArray<GridSample> grid = kept.grid;
  GridSample changed = grid[0];
  changed.depth += 1.0f;
  grid.Set(0, changed);
  EXPECT_FALSE(grid.is_view());
  EXPECT_FLOAT_EQ(grid[0].depth, kept.grid[0].depth + 1.0f);  // the view is untouched
  EXPECT_EQ(grid.size(), kept.grid.size());
}

// The file does not depend on what the padding of the in-memory records held: two saves of
// one DB are byte-identical.
TEST_F(DbFile, SavesAreByteIdentical) {
  const fs::path a = Path("a.tdb"), b = Path("b.tdb");
  SaveTemplateDb(a, *db_);
  SaveTemplateDb(b, LoadTemplateDb(a));
  EXPECT_EQ(Read(a), Read(b));
}

}  // namespace
}  // namespace cascade

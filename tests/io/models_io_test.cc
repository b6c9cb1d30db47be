#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/errors.h"
#include "io/io.h"
#include "test_util.h"

namespace cascade {
namespace {

using testing_io::LmoDir;
using testing_io::TestDir;

// "element vertex N" / "element face N" from a PLY header.
std::pair<size_t, size_t> PlyHeaderCounts(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  size_t vertices = 0, faces = 0;
  while (std::getline(in, line) && line.rfind("end_header", 0) != 0) {
    std::istringstream ls(line);
    std::string word, element;
    size_t n = 0;
    if (ls >> word >> element >> n && word == "element") {
      if (element == "vertex") vertices = n;
      if (element == "face") faces = n;
    }
  }
  return {vertices, faces};
}

TEST(ModelFileNameTest, BopPattern) {
  EXPECT_EQ(ModelFileName(1), "obj_000001.ply");
  EXPECT_EQ(ModelFileName(123456), "obj_123456.ply");
}

TEST(LoadObjectModelsTest, RealLmoModels) {
  CASCADE_SKIP_WITHOUT_LMO();
  const fs::path models_dir = LmoDir() / "models";
  const std::map<int, ModelInfo> info = ReadModelsInfo(models_dir / "models_info.json");
  const std::vector<ObjectModel> models = LoadObjectModels(models_dir);
  ASSERT_EQ(models.size(), 8u);
  const std::vector<int> expected_ids = {1, 5, 6, 8, 9, 10, 11, 12};
  for (size_t i = 0; i < models.size(); ++i) {
    const ObjectModel& m = models[i];
    EXPECT_EQ(m.id, expected_ids[i]);
    EXPECT_EQ(m.name,
              "obj_" + std::string(6 - std::to_string(m.id).size(), '0') + std::to_string(m.id));
    const auto [vertices, faces] = PlyHeaderCounts(models_dir / ModelFileName(m.id));
    ASSERT_GT(vertices, 0u);
    EXPECT_EQ(m.mesh.vertices.size(), vertices) << "object " << m.id;
    EXPECT_EQ(m.mesh.triangles.size(), faces) << "object " << m.id;
    EXPECT_TRUE(m.mesh.HasNormals());
    EXPECT_TRUE(m.mesh.HasColors());
    EXPECT_NEAR(m.diameter, info.at(m.id).diameter, 0.5) << "object " << m.id;
    // The aligned box agrees with models_info.json's min and size.
    EXPECT_TRUE(m.box.min.isApprox(info.at(m.id).min, 1e-3)) << "object " << m.id;
    EXPECT_TRUE(m.box.Size().isApprox(info.at(m.id).size, 1e-3)) << "object " << m.id;
    m.mesh.Validate();
  }
  // Ape: the README's counts.
  EXPECT_EQ(models[0].mesh.vertices.size(), 5841u);
  EXPECT_EQ(models[0].mesh.triangles.size(), 11678u);
  // Eggbox (10) and glue (11) are symmetric; the others are not.
  for (const ObjectModel& m : models) {
    if (m.id == 10 || m.id == 11) {
      EXPECT_TRUE(m.IsSymmetric());
      EXPECT_EQ(m.symmetries_discrete.size(), 1u);
      EXPECT_GT(m.symmetries.size(), 1u) << "object " << m.id;
      // The declared symmetry is a near 180 degree turn about z.
      EXPECT_NEAR(m.symmetries_discrete[0].rotation(2, 2), 1.0, 1e-3);
      EXPECT_NEAR(m.symmetries_discrete[0].rotation(0, 0), -1.0, 1e-3);
    } else {
      EXPECT_FALSE(m.IsSymmetric()) << "object " << m.id;
      EXPECT_EQ(m.symmetries.size(), 1u) << "object " << m.id;
    }
  }
}

TEST(LoadObjectModelsTest, SubsetOfIds) {
  CASCADE_SKIP_WITHOUT_LMO();
  const std::vector<ObjectModel> models = LoadObjectModels(LmoDir() / "models", {11, 1});
  ASSERT_EQ(models.size(), 2u);
  EXPECT_EQ(models[0].id, 11);
  EXPECT_EQ(models[1].id, 1);
  EXPECT_THROW(LoadObjectModels(LmoDir() / "models", {2}), InputError);  // not in LM-O
}

// A declared diameter that disagrees with the mesh is reported on stderr, not fatal.
TEST(LoadObjectModelsTest, WarnsWhenDeclaredDiameterDiffers) {
  const fs::path dir = TestDir("diameter_warning");
  Mesh cube;
  for (int i = 0; i < 8; ++i)
    cube.vertices.emplace_back(i & 1 ? 10.f : -10.f, i & 2 ? 10.f : -10.f, i & 4 ? 10.f : -10.f);
  cube.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                    {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  WritePly(dir / ModelFileName(3), cube);
  WritePly(dir / ModelFileName(4), cube);
  std::map<int, ModelInfo> info;
  info[3].id = 3;
  info[3].diameter = 20.0 * std::sqrt(3.0) + 0.5;  // within 1 mm: silent
  info[4].id = 4;
  info[4].diameter = 36.0;  // 1.4 mm (4 %) off: a warning
  info[5].id = 5;
  info[5].diameter = 50.0;  // 44 % off: another mesh, refused
  WritePly(dir / ModelFileName(5), cube);
  WriteModelsInfo(dir / "models_info.json", info);
  try {
    LoadObjectModels(dir, {5});
    ADD_FAILURE() << "a diameter 44 % off was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'diameter' 50"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(ModelFileName(5)), std::string::npos) << e.what();
  }
  ::testing::internal::CaptureStderr();
  const std::vector<ObjectModel> models = LoadObjectModels(dir, {3, 4});
  const std::string err = ::testing::internal::GetCapturedStderr();
  ASSERT_EQ(models.size(), 2u);
  EXPECT_NEAR(models[0].diameter, 20.0 * std::sqrt(3.0), 1e-4);  // computed, not declared
  EXPECT_NEAR(models[1].diameter, 20.0 * std::sqrt(3.0), 1e-4);
  EXPECT_EQ(err.find("object 3"), std::string::npos) << err;
  EXPECT_NE(err.find("object 4"), std::string::npos) << err;
  EXPECT_NE(err.find("models_info.json"), std::string::npos) << err;
}

TEST(ModelsInfoTest, WriteReadRoundTrip) {
  std::map<int, ModelInfo> info;
  ModelInfo a;
  a.id = 3;
  a.diameter = 123.456789012345;
  a.min = Eigen::Vector3d(-1.5, -2.25, -3.125);
  a.size = Eigen::Vector3d(3, 4.5, 6.25);
  Eigen::Matrix3d r;
  r << -1, 0, 0, 0, -1, 0, 0, 0, 1;
  a.symmetries_discrete.push_back(Rigid3d(r, Eigen::Vector3d(0.1, -0.2, 0.3)));
  ContinuousSymmetry c;
  c.axis = Eigen::Vector3d(0, 0, 1);
  c.offset = Eigen::Vector3d(0, 0, 1.5);
  a.symmetries_continuous.push_back(c);
  info[3] = a;
  ModelInfo b;
  b.id = 12;
  b.diameter = 10;
  info[12] = b;
  const fs::path path = TestDir("models_info") / "models_info.json";
  WriteModelsInfo(path, info);
  const std::map<int, ModelInfo> back = ReadModelsInfo(path);
  ASSERT_EQ(back.size(), 2u);
  const ModelInfo& a2 = back.at(3);
  EXPECT_EQ(a2.id, 3);
  EXPECT_EQ(a2.diameter, a.diameter);
  EXPECT_EQ(a2.min, a.min);
  EXPECT_EQ(a2.size, a.size);
  ASSERT_EQ(a2.symmetries_discrete.size(), 1u);
  EXPECT_EQ(a2.symmetries_discrete[0].rotation, r);
  EXPECT_EQ(a2.symmetries_discrete[0].translation, Eigen::Vector3d(0.1, -0.2, 0.3));
  ASSERT_EQ(a2.symmetries_continuous.size(), 1u);
  EXPECT_EQ(a2.symmetries_continuous[0].axis, c.axis);
  EXPECT_EQ(a2.symmetries_continuous[0].offset, c.offset);
  EXPECT_TRUE(back.at(12).symmetries_discrete.empty());
  // Deterministic: writing again gives the same bytes.
  const fs::path path2 = path.parent_path() / "again.json";
  WriteModelsInfo(path2, back);
  std::ifstream f1(path), f2(path2);
  std::stringstream s1, s2;
  s1 << f1.rdbuf();
  s2 << f2.rdbuf();
  EXPECT_EQ(s1.str(), s2.str());
}

}  // namespace
}  // namespace cascade

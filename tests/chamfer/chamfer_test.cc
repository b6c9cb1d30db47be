// The chamfer inspection stage: pose angles and ranges, edge templates, the tree and its file,
// matching against the flat search, inspection of synthetic scenes with known poses, and a real
// LM-O frame.
#include "chamfer/chamfer.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/errors.h"
#include "io/io.h"
#include "render/render.h"
#include "synth/synth.h"
#include "templates/templates.h"

namespace cascade {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = kChamferDegree;

fs::path OutDir(const std::string& name) {
  const fs::path dir = fs::path(CASCADE_TEST_OUTPUT_DIR) / "chamfer" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(PoseAngles, RelativeAnglesInvertTheirRotation) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  const Eigen::Matrix3d ref = LookAtRotation(0.3, 0.8, 0.1);
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector3d a(u(rng), u(rng), u(rng));
    const Eigen::Matrix3d r = PoseAnglesRotation(a, false, ref);
    EXPECT_NEAR((RelativePoseAngles(r, ref) - a).norm(), 0.0, 1e-9);
  }
  // Each angle turns about its own camera axis.
  const Eigen::Matrix3d rz = PoseAnglesRotation({0.2, 0, 0}, false, Eigen::Matrix3d::Identity());
  EXPECT_NEAR(
      RotationAngleBetween(rz, Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix()),
      0, 1e-12);
  const Eigen::Matrix3d rx = PoseAnglesRotation({0, 0.2, 0}, false, Eigen::Matrix3d::Identity());
  EXPECT_NEAR(
      RotationAngleBetween(rx, Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()).toRotationMatrix()),
      0, 1e-12);
  // Absolute angles are the look-at convention.
  EXPECT_NEAR(RotationAngleBetween(PoseAnglesRotation({0.4, 0.6, 0.1}, true, ref),
                                   LookAtRotation(0.4, 0.6, 0.1)),
              0, 1e-12);
}

TEST(PoseRanges, ParsesTheDefaultAndTable1) {
  const PoseRanges d = ParsePoseRanges("rho:-12:12:2,eps:-12:12:2,lambda:-12:12:2", "--ranges");
  EXPECT_FALSE(d.absolute);
  EXPECT_EQ(d.rho.Count(), 13);
  EXPECT_EQ(d.NumTemplates(), 2197);
  const PoseRanges h1 = ParsePoseRanges("abs,rho:0:180:2,eps:18:72:6,lambda:-12:12:6", "--ranges");
  EXPECT_TRUE(h1.absolute);
  EXPECT_EQ(h1.NumTemplates(), 4550);  // Table 1, hierarchy 1
  const PoseRanges h2 = ParsePoseRanges("abs,rho:0:20:2,eps:30:50:2,lambda:-10:10:2", "--ranges");
  EXPECT_EQ(h2.NumTemplates(), 1331);  // hierarchy 2
  EXPECT_EQ(ParsePoseRanges(FormatPoseRanges(h1), "x").NumTemplates(), 4550);
}

TEST(PoseRanges, RefusesBadText) {
  for (const char* bad :
       {"rho:-12:12:2,eps:-12:12:2", "rho:-12:12:2,eps:-12:12:2,phi:0:1:1",
        "rho:-12:12,eps:-12:12:2,lambda:-12:12:2", "rho:12:-12:2,eps:-12:12:2,lambda:-12:12:2",
        "rho:-12:12:0,eps:-12:12:2,lambda:-12:12:2", "rho:-12:12:x,eps:-12:12:2,lambda:-12:12:2",
        "rho:-12:12:2,rho:-12:12:2,lambda:-12:12:2",
        "rho:0:360:0.05,eps:-12:12:0.05,lambda:-12:12:0.05"}) {
    try {
      ParsePoseRanges(bad, "--ranges");
      ADD_FAILURE() << bad << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--ranges"), std::string::npos) << e.what();
    }
  }
}

// A box seen head-on: its silhouette is a rectangle, whose vertical sides have horizontal
// gradients (orientation bin 0 or 7) and horizontal sides vertical ones (bins 3 and 4).
TEST(TemplateEdges, SilhouetteOfABoxHasItsOrientations) {
  ObjectModel box;
  box.mesh = MakeBoxMesh({60, 40, 30}, {0.7f, 0.7f, 0.7f});
  box.ComputeGeometry();
  Renderer renderer;
  const int id = renderer.AddModel(box);
  const Camera camera = Camera::KinectV1();
  const Rigid3d pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 500));
  RenderOptions ro;
  ro.smooth_normals = false;
  const Rendering r = renderer.Render(id, pose, camera, {cv::Rect(250, 180, 150, 130), 1}, ro);
  const Eigen::Vector2d a = camera.Project(pose.translation);
  ChamferTemplateOptions options;
  const std::vector<EdgePoint> points =
      ExtractTemplateEdges(r, cv::Point(std::lround(a.x()), std::lround(a.y())), options);
  ASSERT_GT(points.size(), 50u);
  EXPECT_LE(static_cast<int>(points.size()), options.max_points);
  const double half_w = 30.0 * camera.fx() / 485.0;  // the front face at z = 485 mm
  int vertical = 0, vertical_ok = 0;
  for (const EdgePoint& p : points) {
    if (std::abs(std::abs(p.x) - half_w) < 2 && std::abs(p.y) < 15) {
      ++vertical;
      vertical_ok += p.orientation == 0 || p.orientation == 7;
    }
  }
  EXPECT_GT(vertical, 5);
  EXPECT_EQ(vertical_ok, vertical);
}

class ChamferTreeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new ObjectModel(DefaultParts().at(8));  // the L-bracket with holes
    camera_ = Camera::KinectV1();
    reference_ = Rigid3d(LookAtRotation(0.7, 50 * kDeg, 0.0), Eigen::Vector3d(20, -10, 500));
    ranges_ = ParsePoseRanges("rho:-6:6:2,eps:-6:6:2,lambda:-6:6:2", "test");
    tree_ = new ChamferTree(
        BuildInspectionTree(*model_, camera_, reference_, ranges_, InspectOptions(), &summary_));
  }
  static void TearDownTestSuite() {
    delete tree_;
    delete model_;
  }
  static cv::Mat Image(const Rigid3d& pose, InspectionLighting lighting, uint64_t seed) {
    Renderer renderer;
    const int id = renderer.AddModel(*model_);
    return RenderInspectionImage(renderer, id, pose, camera_, lighting, seed);
  }
  static inline ObjectModel* model_ = nullptr;
  static inline Camera camera_;
  static inline Rigid3d reference_;
  static inline PoseRanges ranges_;
  static inline ChamferTree* tree_ = nullptr;
  static inline ChamferTreeSummary summary_;
};

TEST_F(ChamferTreeTest, EveryTemplateIsUnderOneTopNodeAndPrototypesAreMembers) {
  const ChamferTree& t = *tree_;
  ASSERT_EQ(t.templates.size(), 343u);
  EXPECT_GE(t.levels, 2);
  std::vector<int> under(t.templates.size(), 0);
  for (int top : t.top)
    for (int leaf : t.nodes[top].leaves) ++under[leaf];
  for (int u : under) EXPECT_EQ(u, 1);
  for (size_t k = t.templates.size(); k < t.nodes.size(); ++k) {
    const ChamferNode& n = t.nodes[k];
    EXPECT_FALSE(n.children.empty());
    EXPECT_NE(std::find(n.leaves.begin(), n.leaves.end(), n.prototype), n.leaves.end());
    EXPECT_GE(n.distance, 0.0);
    // The distance parameter bounds the prototype's distance to every template under it.
    for (int leaf : n.leaves)
      EXPECT_LE(TemplateChamferDistance(t.templates[n.prototype], t.templates[leaf], 12.0),
                n.distance + 1e-6);
  }
  EXPECT_DOUBLE_EQ(TemplateChamferDistance(t.templates[5], t.templates[5], 12.0), 0.0);
  EXPECT_GT(TemplateChamferDistance(t.templates[0], t.templates[342], 12.0), 0.5);
}

TEST_F(ChamferTreeTest, FileRoundTripsAndRefusesDamage) {
  const fs::path dir = OutDir("tree_file");
  const fs::path path = dir / "part.tree";
  WriteChamferTree(path, *tree_, 1234);
  uint64_t key = 0;
  const ChamferTree back = ReadChamferTree(path, &key);
  EXPECT_EQ(key, 1234u);
  ASSERT_EQ(back.templates.size(), tree_->templates.size());
  ASSERT_EQ(back.nodes.size(), tree_->nodes.size());
  EXPECT_EQ(back.levels, tree_->levels);
  EXPECT_EQ(back.top, tree_->top);
  EXPECT_EQ(back.anchor, tree_->anchor);
  for (size_t k = 0; k < back.templates.size(); ++k)
    ASSERT_EQ(back.templates[k].points.size(), tree_->templates[k].points.size());
  // The same image gives the same result from the file.
  const cv::Mat image = Image(reference_, InspectionLighting::kRing, 5);
  EXPECT_EQ(Inspect(back, image, InspectOptions()).best.front().template_id,
            Inspect(*tree_, image, InspectOptions()).best.front().template_id);
  // A changed input changes the key.
  InspectOptions other;
  other.templates.max_points = 150;
  EXPECT_NE(InspectionTreeKey(*model_, camera_, reference_, ranges_, InspectOptions()),
            InspectionTreeKey(*model_, camera_, reference_, ranges_, other));
  // A flipped byte, a truncated file and another file are refused, naming the file.
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  for (int variant = 0; variant < 3; ++variant) {
    std::string b = bytes;
    if (variant == 0) b[b.size() / 2] ^= 0x40;
    if (variant == 1) b.resize(b.size() / 3);
    if (variant == 2) b = "not a tree";
    const fs::path bad = dir / ("bad" + std::to_string(variant) + ".tree");
    std::ofstream(bad, std::ios::binary) << b;
    try {
      ReadChamferTree(bad, &key);
      ADD_FAILURE() << "variant " << variant << " was read";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(bad.string()), std::string::npos) << e.what();
    }
  }
}

TEST_F(ChamferTreeTest, TreeFindsWhatTheFlatSearchFinds) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int same = 0;
  for (int k = 0; k < 4; ++k) {
    Rigid3d pose(PoseAnglesRotation({4 * kDeg * u(rng), 4 * kDeg * u(rng), 4 * kDeg * u(rng)},
                                    false, reference_.rotation),
                 reference_.translation + Eigen::Vector3d(4 * u(rng), 4 * u(rng), 4 * u(rng)));
    const cv::Mat image = Image(pose, InspectionLighting::kRing, 20 + k);
    ChamferMatchSummary ts, fs_;
    const auto tree = MatchChamferTree(*tree_, image, ChamferMatchOptions(), false, &ts);
    const auto flat = MatchChamferTree(*tree_, image, ChamferMatchOptions(), true, &fs_);
    ASSERT_FALSE(tree.empty());
    ASSERT_FALSE(flat.empty());
    EXPECT_LE(tree.front().distance, flat.front().distance + 0.15);
    same += tree.front().template_id == flat.front().template_id;
    EXPECT_LT(ts.evaluations * 3, fs_.evaluations) << "the tree should prune";
    EXPECT_EQ(fs_.evaluations, fs_.flat_evaluations);
  }
  EXPECT_GE(same, 3);
}

// The paper's experiment in small: the part at its reference (jittered within a 1 cm cube) is
// measured to within 2 deg per angle (bench_inspect gives the distribution), and the fault (0, 2.5,
// -3.5) deg is measured and judged a fault, under both lightings.
TEST_F(ChamferTreeTest, MeasuresTheReferenceAndTheFault) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  InspectOptions options;
  options.tolerance_mm = 6.0;  // the jitter is not a fault here
  options.tolerance = 2.0 * kDeg;
  const Eigen::Vector3d fault(0, 2.5 * kDeg, -3.5 * kDeg);
  for (int lighting = 0; lighting < 2; ++lighting)
    for (int is_fault = 0; is_fault < 2; ++is_fault) {
      const Eigen::Vector3d truth = is_fault ? fault : Eigen::Vector3d::Zero();
      Rigid3d pose(PoseAnglesRotation(truth, false, reference_.rotation),
                   reference_.translation + Eigen::Vector3d(u(rng), u(rng), u(rng)));
      const cv::Mat image =
          Image(pose, lighting ? InspectionLighting::kRingAndSpot : InspectionLighting::kRing,
                40 + lighting * 2 + is_fault);
      const InspectionResult res = Inspect(*tree_, image, options);
      const Eigen::Vector3d expected = RelativePoseAngles(pose.rotation, reference_.rotation);
      SCOPED_TRACE("lighting " + std::to_string(lighting) + " fault " + std::to_string(is_fault));
      EXPECT_LT((res.angles_deviation - expected).cwiseAbs().maxCoeff(), 2.0 * kDeg)
          << res.angles_deviation.transpose() / kDeg;
      EXPECT_LT((res.cam_from_model.translation - pose.translation).head<2>().norm(), 1.5);
      EXPECT_EQ(res.verdict, is_fault ? InspectionVerdict::kFault : InspectionVerdict::kOk);
      EXPECT_GT(res.score, 0.7);
    }
}

TEST_F(ChamferTreeTest, AnImageWithoutThePartIsNotFound) {
  cv::Mat image(camera_.height, camera_.width, CV_8UC3, cv::Scalar(90, 100, 110));
  cv::randn(image, cv::Scalar(100, 100, 100), cv::Scalar(2, 2, 2));
  const InspectionResult res = Inspect(*tree_, image, InspectOptions());
  EXPECT_EQ(res.verdict, InspectionVerdict::kNotFound);
  EXPECT_THROW(Inspect(*tree_, cv::Mat(100, 100, CV_8UC3, cv::Scalar(0)), InspectOptions()),
               InputError);
}

// A real LM-O frame (no depth): the driller, 99 % visible, found from a reference 6 deg and
// 5 mm off its ground truth.
TEST(ChamferReal, LmoDrillerFromAPerturbedReference) {
  const fs::path root = fs::path(CASCADE_SHARED_DATA_DIR) / "lmo";
  if (!fs::exists(root / "test")) GTEST_SKIP() << "no LM-O data under " << root;
  BopDataset data(root);
  const SceneData scene = data.ReadScene(2);
  const RgbdFrame frame = data.LoadFrame(2, 8, scene);
  const std::vector<ObjectModel> models = LoadObjectModels(data.ModelsDir(), {8});
  Rigid3d gt;
  for (const GtInstance& g : scene.gt.at(8))
    if (g.obj_id == 8) gt = g.cam_from_model;
  const Rigid3d reference(
      Eigen::AngleAxisd(6 * kDeg, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix() *
          gt.rotation,
      gt.translation + Eigen::Vector3d(4, -3, 0));
  const InspectOptions options;
  const ChamferTree tree =
      BuildInspectionTree(models[0], frame.camera, reference, PoseRanges(), options);
  const InspectionResult res = Inspect(tree, frame.rgb, options);
  EXPECT_NE(res.verdict, InspectionVerdict::kNotFound);
  const double error = RotationAngleBetween(res.cam_from_model.rotation, gt.rotation) / kDeg;
  EXPECT_LT(error, 5.0);
  EXPECT_LT((res.cam_from_model.translation - gt.translation).head<2>().norm(), 5.0);
  EXPECT_EQ(res.verdict, InspectionVerdict::kFault);  // the reference is 6 deg off
}

}  // namespace
}  // namespace cascade

#include "synth/synth.h"

#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Geometry>
#include <fstream>
#include <sstream>

#include "core/errors.h"
#include "io/io.h"
#include "render/render.h"

namespace cascade {
namespace {

fs::path OutDir(const std::string& name) {
  const fs::path dir = fs::path(CASCADE_TEST_OUTPUT_DIR) / ("synth_" + name);
  fs::remove_all(dir);
  return dir;
}

// A small, fast configuration: half-size Kinect images, few objects.
SynthOptions SmallOptions() {
  SynthOptions o;
  o.camera = Camera::KinectV1().Scaled(0.5);
  o.num_scenes = 1;
  o.frames_per_scene = 2;
  o.targets_per_scene = 5;
  o.distractor_parts = 2;
  o.distractor_boxes = 2;
  o.distractor_cylinders = 1;
  o.progress = false;
  return o;
}

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Eigen::Matrix3d Rot(double angle, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

TEST(SynthOptions, DefaultsPassAndBadValuesNameTheField) {
  EXPECT_NO_THROW(SynthOptions().Check());
  SynthOptions o;
  o.max_occlusion = 1.5;
  try {
    o.Check();
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("max_occlusion"), std::string::npos);
  }
  o = SynthOptions();
  o.camera_distance_min_mm = 2000;
  EXPECT_THROW(o.Check(), InputError);
  o = SynthOptions();
  o.noise.random_dropout = -0.1;
  EXPECT_THROW(o.Check(), InputError);
  o = SynthOptions();
  o.walls = 5;
  EXPECT_THROW(o.Check(), InputError);
  o = SynthOptions();
  o.wall_height_max_mm = 10;
  EXPECT_THROW(o.Check(), InputError);
  o = SynthOptions();
  o.large_box_min_mm = 0;
  EXPECT_THROW(o.Check(), InputError);
  o = SynthOptions();
  o.object_ids = {99};
  EXPECT_THROW(Synthesizer{o}, InputError);
}

// A box half hidden behind a plate has visib_fract ~ 0.5.
TEST(GroundTruth, HalfHiddenBoxHasHalfVisibleFraction) {
  const Camera camera = Camera::KinectV1();
  Renderer renderer;
  const Mesh back = MakeBoxMesh({100, 100, 50}, {0.5f, 0.5f, 0.5f});
  const Mesh front = MakeBoxMesh({200, 300, 10}, {0.8f, 0.2f, 0.2f});
  std::vector<AlignedBox> boxes = {ComputeAlignedBox(back.vertices),
                                   ComputeAlignedBox(front.vertices)};
  const int b = renderer.AddMesh(back), f = renderer.AddMesh(front);
  // The back box is centred on the optical axis; the plate's right edge (x = 0) is on it.
  const Eigen::Vector3d c(camera.cx(), camera.cy(), 0);
  const double z_back = 1000, z_front = 800;
  const Eigen::Vector3d back_t = camera.Backproject(camera.cx(), camera.cy(), z_back);
  const Eigen::Vector3d front_t =
      camera.Backproject(camera.cx(), camera.cy(), z_front) + Eigen::Vector3d(-100, 0, 0);
  std::vector<RenderInstance> inst = {{b, Rigid3d(Eigen::Matrix3d::Identity(), back_t)},
                                      {f, Rigid3d(Eigen::Matrix3d::Identity(), front_t)}};
  RenderOptions ro;
  ro.outputs = kRenderDepth | kRenderInstance;
  const Rendering scene = renderer.RenderScene(inst, camera, {}, ro);
  std::vector<cv::Mat> masks;
  const std::vector<GtInfo> info =
      ComputeGtInfo(renderer, boxes, inst, {0, 1}, camera, scene.instance, scene.depth, &masks);
  ASSERT_EQ(info.size(), 2u);
  EXPECT_NEAR(info[0].visib_fract, 0.5, 0.02);
  EXPECT_NEAR(info[1].visib_fract, 1.0, 1e-9);
  EXPECT_NEAR(info[0].bbox_visib.width, 0.5 * info[0].bbox_obj.width, 2);
  EXPECT_EQ(info[0].bbox_visib.height, info[0].bbox_obj.height);
  EXPECT_EQ(cv::countNonZero(masks[0]), info[0].px_count_visib);
  EXPECT_EQ(info[0].px_count_valid, info[0].px_count_all)
      << "every silhouette pixel has a depth (the plate's on the hidden half)";
  // Truncation by the image border counts as occlusion (the BOP toolkit's convention).
  std::vector<RenderInstance> shifted = {
      {b, Rigid3d(Eigen::Matrix3d::Identity(),
                  camera.Backproject(0, camera.cy(), z_back) + Eigen::Vector3d(0, 0, 0))}};
  const Rendering s2 = renderer.RenderScene(shifted, camera, {}, ro);
  const std::vector<GtInfo> i2 =
      ComputeGtInfo(renderer, boxes, shifted, {0}, camera, s2.instance, cv::Mat(), nullptr);
  EXPECT_NEAR(i2[0].visib_fract, 0.5, 0.03);
  EXPECT_LT(i2[0].bbox_obj.x, 0);
}

// Each declared symmetry of a default part renders to the same depth image.
TEST(DefaultParts, SymmetricPartsRenderIdenticallyUnderDeclaredSymmetries) {
  const Camera camera = Camera::KinectV1().Scaled(0.5);
  const std::vector<ObjectModel> parts = DefaultParts();
  Renderer renderer;
  for (const ObjectModel& m : parts) renderer.AddModel(m);
  const Rigid3d pose(Rot(0.7, {1, 0.4, 0.2}), Eigen::Vector3d(5, -3, 350));
  RenderOptions ro;
  ro.outputs = kRenderDepth | kRenderMask;
  auto compare = [&](int model, const Rigid3d& a, const Rigid3d& b, double* mask_diff,
                     double* mean_depth_diff) {
    const Rendering ra = renderer.Render(model, a, camera, {}, ro);
    const Rendering rb = renderer.Render(model, b, camera, {}, ro);
    const int n = std::max(1, ra.HitCount());
    *mask_diff = static_cast<double>(cv::countNonZero(ra.mask != rb.mask)) / n;
    cv::Mat both = ra.mask & rb.mask, diff;
    cv::absdiff(ra.depth, rb.depth, diff);
    *mean_depth_diff = cv::mean(diff, both)[0];
  };
  int checked = 0;
  for (size_t i = 0; i < parts.size(); ++i) {
    const ObjectModel& m = parts[i];
    SCOPED_TRACE(m.name);
    double mask_diff, depth_diff;
    for (const Rigid3d& s : m.symmetries_discrete) {
      compare(static_cast<int>(i), pose, pose * s, &mask_diff, &depth_diff);
      EXPECT_LT(mask_diff, 0.003);
      EXPECT_LT(depth_diff, 0.01);
      ++checked;
    }
    for (const ContinuousSymmetry& c : m.symmetries_continuous) {
      for (double angle : {0.37, 2.1, 4.0}) {
        const Eigen::Matrix3d r = Rot(angle, c.axis);
        compare(static_cast<int>(i), pose, pose * Rigid3d(r, c.offset - r * c.offset), &mask_diff,
                &depth_diff);
        EXPECT_LT(mask_diff, 0.01);
        EXPECT_LT(depth_diff, 0.05);
        ++checked;
      }
    }
    if (!m.IsSymmetric()) {  // the comparison does detect a non-symmetry
      compare(static_cast<int>(i), pose,
              pose * Rigid3d(Rot(M_PI, {0, 0, 1}), Eigen::Vector3d::Zero()), &mask_diff,
              &depth_diff);
      EXPECT_GT(mask_diff + depth_diff, 0.05);
    }
  }
  EXPECT_GT(checked, 30);
}

// The dataset reads back through the BOP reader, and the ground-truth poses re-rendered give
// the written (noiseless) depth on the visible pixels.
// T-LESS style: depth in 0.1 mm units and a camera per image (the principal point moved within
// +-6 px per frame); the ground truth renders at each image's own camera onto its depth.
TEST(Synthesizer, GroundTruthMatchesWrittenNoiselessDepth) {
  SynthOptions o = SmallOptions();
  o.noise = NoiseOptions::Off();
  o.camera.depth_scale = 0.1;
  o.principal_point_jitter_px = 6;
  const fs::path dir = OutDir("gt");
  Synthesizer synth(o);
  ASSERT_EQ(synth.WriteDataset(dir), 2);

  const BopDataset dataset(dir, "test");
  ASSERT_EQ(dataset.SceneIds(), std::vector<int>{1});
  const SceneData scene = dataset.ReadScene(1);
  ASSERT_EQ(scene.cameras.size(), 2u);
  const std::vector<ObjectModel> models = LoadObjectModels(dataset.ModelsDir());
  ASSERT_EQ(models.size(), static_cast<size_t>(kNumDefaultParts));
  Renderer renderer;
  std::map<int, int> model_index;
  for (const ObjectModel& m : models) model_index[m.id] = renderer.AddModel(m);
  const std::vector<Target> targets = dataset.ReadTargets();
  EXPECT_FALSE(targets.empty());
  int instances = 0;
  for (const auto& [im_id, gt] : scene.gt) {
    const RgbdFrame frame = dataset.LoadFrame(1, im_id, scene);
    ASSERT_TRUE(frame.HasDepth());
    EXPECT_EQ(frame.camera.width, o.camera.width);
    EXPECT_DOUBLE_EQ(frame.camera.depth_scale, 0.1);
    EXPECT_LE(std::abs(frame.camera.cx() - o.camera.cx()), 6.0);
    EXPECT_LE(std::abs(frame.camera.cy() - o.camera.cy()), 6.0);
    EXPECT_EQ(frame.camera.fx(), o.camera.fx());
    EXPECT_EQ(gt.size(), 5u);
    const std::vector<GtInfo>& info = scene.gt_info.at(im_id);
    for (size_t g = 0; g < gt.size(); ++g) {
      SCOPED_TRACE("im " + std::to_string(im_id) + " gt " + std::to_string(g));
      const cv::Mat mask = dataset.LoadVisibleMask(1, im_id, static_cast<int>(g));
      EXPECT_EQ(cv::countNonZero(mask), info[g].px_count_visib);
      const Rendering r =
          renderer.Render(model_index.at(gt[g].obj_id), gt[g].cam_from_model, frame.camera, {}, {});
      EXPECT_EQ(cv::countNonZero(mask & ~r.mask), 0) << "visible pixels inside the silhouette";
      cv::Mat diff;
      cv::absdiff(r.depth, frame.depth, diff);
      double max_diff = 0;
      cv::minMaxLoc(diff, nullptr, &max_diff, nullptr, nullptr, mask);
      if (info[g].px_count_visib > 0) {
        EXPECT_LE(max_diff, 0.51);
      }
      EXPECT_NEAR(info[g].visib_fract,
                  info[g].px_count_all ? double(info[g].px_count_visib) / info[g].px_count_all : 0,
                  1e-6);
      ++instances;
    }
  }
  EXPECT_EQ(instances, 10);
  EXPECT_NE(scene.cameras.at(0).cx(), scene.cameras.at(1).cx()) << "one camera per image";
}

// Every listed target respects the occlusion bound and most instances qualify.
TEST(Synthesizer, OcclusionBoundHolds) {
  SynthOptions o = SmallOptions();
  o.max_occlusion = 0.2;
  o.frames_per_scene = 3;
  const fs::path dir = OutDir("occlusion");
  Synthesizer synth(o);
  synth.WriteDataset(dir);
  const BopDataset dataset(dir, "test");
  const SceneData scene = dataset.ReadScene(1);
  int qualified = 0, total = 0;
  for (const auto& [im_id, info] : scene.gt_info) {
    for (const GtInfo& g : info) {
      ++total;
      if (g.visib_fract >= 0.8) ++qualified;
    }
  }
  int listed = 0;
  for (const Target& t : dataset.ReadTargets()) {
    listed += t.inst_count;
    const std::vector<GtInstance>& gt = scene.gt.at(t.im_id);
    const std::vector<GtInfo>& info = scene.gt_info.at(t.im_id);
    int ok = 0;
    for (size_t g = 0; g < gt.size(); ++g)
      if (gt[g].obj_id == t.obj_id && info[g].visib_fract >= 0.8) ++ok;
    EXPECT_EQ(ok, t.inst_count);
  }
  EXPECT_EQ(listed, qualified);
  EXPECT_GE(qualified, total * 8 / 10);
}

// Real surroundings: walls outside the placement disc, standing on the plane, seen in the frame
// with depth; large boxes among the objects; the occlusion bound still holds for the targets.
TEST(Synthesizer, WallsStandBesideThePlacementAreaAndLargeBoxesAmongTheObjects) {
  SynthOptions plain = SmallOptions();
  SynthOptions o = plain;
  UseRealSurroundings(&o);
  EXPECT_EQ(o.walls, 2);
  EXPECT_EQ(o.large_boxes, 1);
  o.distractor_parts = plain.distractor_parts;
  o.distractor_boxes = plain.distractor_boxes;
  o.distractor_cylinders = plain.distractor_cylinders;
  o.walls = 4;
  o.wall_height_min_mm = o.wall_height_max_mm = 150;
  o.max_occlusion = 0.3;
  Synthesizer with(o), without(plain);
  const SynthScene scene = with.MakeScene(0);
  const SynthScene base = without.MakeScene(0);
  ASSERT_EQ(scene.objects.size(), base.objects.size() + 1 + 4);
  std::vector<double> angles;
  for (size_t i = base.objects.size() + 1; i < scene.objects.size(); ++i) {
    const SynthObject& wall = scene.objects[i];
    EXPECT_FALSE(wall.target);
    const Eigen::Vector3d p = wall.world_from_model.translation;
    EXPECT_NEAR(p.z(), 75.0, 1e-9);  // half its height: it stands on the plane
    const double d = (p.head<2>() - scene.center.head<2>()).norm();
    EXPECT_GE(d, scene.radius);
    EXPECT_LE(d, scene.radius + o.wall_gap_max_mm + o.wall_thickness_mm);
    angles.push_back(std::atan2(p.y() - scene.center.y(), p.x() - scene.center.x()));
  }
  // On four consecutive sides.
  for (size_t k = 1; k < angles.size(); ++k)
    EXPECT_NEAR(std::cos(angles[k] - angles[k - 1]), 0.0, 1e-9);
  const SynthFrame f = with.RenderFrame(scene, 0);
  for (size_t t = 0; t < f.gt_info.size(); ++t) {
    if (f.is_target[t]) {
      EXPECT_GE(f.gt_info[t].visib_fract, 0.7 - 1e-9);
    }
  }
  // The walls render: along the ray to a point of a wall's faces nothing lies beyond it, and
  // some wall is seen at its point.
  int seen = 0;
  for (int frame = 0; frame < 3; ++frame) {
    const SynthFrame h = frame == 0 ? f : with.RenderFrame(scene, frame);
    for (size_t i = base.objects.size() + 1; i < scene.objects.size(); ++i) {
      const Rigid3d& w = scene.objects[i].world_from_model;
      for (const double side : {-0.5, 0.5}) {
        const Eigen::Vector3d p =
            h.cam_from_world * (w * Eigen::Vector3d(side * o.wall_thickness_mm, 0, 0));
        if (p.z() <= 0) continue;
        const Eigen::Vector2d uv = h.camera.Project(p);
        const int u = static_cast<int>(std::lround(uv.x())),
                  v = static_cast<int>(std::lround(uv.y()));
        if (u < 0 || v < 0 || u >= h.camera.width || v >= h.camera.height) continue;
        const float z = h.clean_depth.at<float>(v, u);
        EXPECT_GT(z, 0.0f);
        EXPECT_LE(z, 1.01 * p.z());  // the pixel's centre is off the point: 1 %
        seen += std::abs(z - p.z()) < 0.01 * p.z();
      }
    }
  }
  EXPECT_GT(seen, 0);
}

// A background frame folder: a desk plane seen at 45 degrees from 800 mm, a board standing on it
// in the middle (rendered, noiseless): the real scene in front of whatever stands behind it.
fs::path WriteBackground(const std::string& name, const Camera& camera) {
  const fs::path dir = OutDir(name);
  fs::create_directories(dir);
  Renderer renderer;
  const int plane =
      renderer.AddMesh(MakeBoxMesh(Eigen::Vector3d(3000, 3000, 10), {0.6f, 0.5f, 0.4f}));
  const int box = renderer.AddMesh(MakeBoxMesh(Eigen::Vector3d(300, 40, 400), {0.2f, 0.3f, 0.8f}));
  const Eigen::Matrix3d tilt = Rot(M_PI - M_PI / 4, Eigen::Vector3d::UnitX());
  const Rigid3d cam_from_world(tilt, Eigen::Vector3d(0, 0, 800));
  std::vector<RenderInstance> inst = {
      {plane, cam_from_world * Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -5)),
       Eigen::Vector3d::Constant(-1)},
      {box, cam_from_world * Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 100)),
       Eigen::Vector3d::Constant(-1)}};
  RenderOptions ro;
  ro.outputs = kRenderDepth | kRenderColor;
  const Rendering r = renderer.RenderScene(inst, camera, {}, ro);
  WriteImage(dir / "rgb.png", r.color);
  WriteImage(dir / "depth.png", DepthFromMillimetres(r.depth, camera.depth_scale));
  WriteCameraJson(dir / "camera.json", camera);
  return dir;
}

// Targets composited onto a real-style background: they rest on its plane, their pixels carry
// the rendered depth, the background's pixels stay as they were, and where the background is in
// front of a target the target is hidden (its visible mask excludes those pixels).
TEST(Synthesizer, TargetsCompositedOntoABackgroundRestOnItsPlaneBehindWhatIsInFront) {
  SynthOptions o = SmallOptions();
  o.noise = NoiseOptions::Off();
  o.frames_per_scene = 8;
  o.backgrounds = {WriteBackground("background", o.camera)};
  const RgbdFrame bg = ReadFrameFolder(o.backgrounds[0]);
  Synthesizer synth(o);
  const SynthScene scene = synth.MakeScene(1);
  EXPECT_EQ(scene.background, 0);
  for (const SynthObject& obj : scene.objects) EXPECT_TRUE(obj.target);  // no synthetic clutter
  int placed = 0, hidden_pixels = 0;
  for (int im = 0; im < o.frames_per_scene; ++im) {
    const SynthFrame f = synth.RenderFrame(scene, im);
    EXPECT_EQ(f.camera.fx(), bg.camera.fx());
    placed += static_cast<int>(f.gt.size());
    cv::Mat any_visible = cv::Mat::zeros(bg.depth.size(), CV_8U);
    for (size_t g = 0; g < f.gt.size(); ++g) {
      // Resting on the plane: the lowest vertex in the plane's frame at height 0.
      const ObjectModel& model =
          *std::find_if(synth.targets().begin(), synth.targets().end(),
                        [&](const ObjectModel& m) { return m.id == f.gt[g].obj_id; });
      const Rigid3d world_from_model = f.cam_from_world.Inverse() * f.gt[g].cam_from_model;
      double lowest = 1e30;
      for (const Eigen::Vector3f& v : model.mesh.vertices)
        lowest = std::min(lowest, (world_from_model * v.cast<double>()).z());
      EXPECT_NEAR(lowest, 0.0, 3.0) << "object " << f.gt[g].obj_id;
      any_visible |= f.visible_masks[g];
    }
    // Off the targets the frame is the background; on their visible pixels it is nearer.
    cv::Mat same = (f.depth == bg.depth) | (any_visible != 0);
    EXPECT_EQ(cv::countNonZero(same), same.rows * same.cols);
    cv::Mat nearer = (f.depth <= bg.depth + 12) & (any_visible != 0);
    EXPECT_EQ(cv::countNonZero(nearer), cv::countNonZero(any_visible));
    for (size_t g = 0; g < f.gt.size(); ++g)
      hidden_pixels += f.gt_info[g].px_count_all - f.gt_info[g].px_count_visib;
  }
  EXPECT_GE(placed, 2 * o.frames_per_scene);
  EXPECT_GT(hidden_pixels, 0) << "no target was ever behind the board";
  // Deterministic in the seed.
  const SynthFrame a = synth.RenderFrame(scene, 1), b = synth.RenderFrame(scene, 1);
  EXPECT_EQ(cv::countNonZero(a.depth != b.depth), 0);
  // A folder that is not a frame folder is refused by name.
  SynthOptions bad = o;
  bad.backgrounds = {OutDir("no_background")};
  EXPECT_THROW(Synthesizer{bad}, InputError);
  // Synthetic surroundings on a real background are refused, not ignored.
  SynthOptions walls = o;
  UseRealSurroundings(&walls);
  EXPECT_THROW(walls.Check(), InputError);
}

// Same seed: byte-identical files, whatever the thread count; another seed: other scenes.
TEST(Synthesizer, SameSeedIdenticalFilesDifferentSeedDifferentScenes) {
  SynthOptions o = SmallOptions();
  const fs::path a = OutDir("seed_a"), b = OutDir("seed_b"), c = OutDir("seed_c");
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  Synthesizer(o).WriteDataset(a);
  omp_set_num_threads(std::max(2, threads));
  Synthesizer(o).WriteDataset(b);
  o.seed = 2;
  Synthesizer(o).WriteDataset(c);
  omp_set_num_threads(threads);
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(a)) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), a);
    ASSERT_TRUE(fs::exists(b / rel)) << rel;
    EXPECT_EQ(ReadFile(entry.path()), ReadFile(b / rel)) << rel;
    ++files;
  }
  EXPECT_GT(files, 20);
  EXPECT_NE(ReadFile(a / "test/000001/scene_gt.json"), ReadFile(c / "test/000001/scene_gt.json"));
  EXPECT_NE(ReadFile(a / "test/000001/rgb/000000.png"), ReadFile(c / "test/000001/rgb/000000.png"));
  EXPECT_NE(ReadFile(a / "test/000001/depth/000001.png"),
            ReadFile(c / "test/000001/depth/000001.png"));
}

// Targets from a real BOP models folder (LM-O) go through the same code and read back.
TEST(Synthesizer, LmoModelsAsTargets) {
  const fs::path models = fs::path(CASCADE_SHARED_DATA_DIR) / "lmo" / "models";
  if (!fs::exists(models / "models_info.json")) GTEST_SKIP() << "no LM-O models at " << models;
  SynthOptions o = SmallOptions();
  o.models_dir = models;
  o.object_ids = {1, 5, 6};
  o.frames_per_scene = 1;
  const fs::path dir = OutDir("lmo");
  Synthesizer synth(o);
  synth.WriteDataset(dir);
  const BopDataset dataset(dir, "test");
  const SceneData scene = dataset.ReadScene(1);
  ASSERT_EQ(scene.gt.at(0).size(), 3u);
  std::set<int> ids;
  for (const GtInstance& g : scene.gt.at(0)) ids.insert(g.obj_id);
  EXPECT_EQ(ids, (std::set<int>{1, 5, 6}));
  const std::map<int, ModelInfo> info = ReadModelsInfo(dataset.ModelsDir() / "models_info.json");
  const std::map<int, ModelInfo> original = ReadModelsInfo(models / "models_info.json");
  ASSERT_EQ(info.size(), 3u);
  for (const auto& [id, mi] : info) EXPECT_NEAR(mi.diameter, original.at(id).diameter, 0.5);
  const RgbdFrame frame = dataset.LoadFrame(1, 0, scene);
  EXPECT_GT(cv::countNonZero(frame.depth > 0), frame.depth.total() / 2);

  // The real LM-O sample goes through the same reader calls.
  const BopDataset real(models.parent_path(), "test");
  const std::vector<int> real_scenes = real.SceneIds();
  ASSERT_FALSE(real_scenes.empty());
  const SceneData real_scene = real.ReadScene(real_scenes[0]);
  ASSERT_FALSE(real_scene.gt.empty());
  const int im_id = real_scene.gt.begin()->first;
  const RgbdFrame real_frame = real.LoadFrame(real_scenes[0], im_id, real_scene);
  EXPECT_EQ(real_frame.rgb.cols, frame.rgb.cols * 2) << "the synthetic test uses half size";
  EXPECT_FALSE(real.ReadTargets().empty());
}

}  // namespace
}  // namespace cascade

namespace cascade {
namespace {

// Targets rest on the plane (lowest vertex at z = 0, upright on a box face) and their
// footprints do not overlap.
TEST(Synthesizer, TargetsRestOnThePlaneWithoutOverlap) {
  SynthOptions o = SmallOptions();
  o.targets_per_scene = kNumDefaultParts;
  o.instances_per_target = 2;
  Synthesizer synth(o);
  std::map<int, const ObjectModel*> by_id;
  for (const ObjectModel& m : synth.targets()) by_id[m.id] = &m;
  for (int s = 1; s <= 3; ++s) {
    const SynthScene scene = synth.MakeScene(s);
    std::vector<Eigen::Vector2d> centre;
    std::vector<double> radius;
    for (const SynthObject& obj : scene.objects) {
      if (!obj.target) continue;
      const Mesh& mesh = by_id.at(obj.obj_id)->mesh;
      double min_z = 1e30, r = 0;
      for (const auto& v : mesh.vertices) {
        const Eigen::Vector3d p = obj.world_from_model * v.cast<double>();
        min_z = std::min(min_z, p.z());
        r = std::max(r, (p.head<2>() - obj.world_from_model.translation.head<2>()).norm());
      }
      EXPECT_NEAR(min_z, 0.0, 1e-6);
      // One model axis is vertical.
      const Eigen::Vector3d up =
          obj.world_from_model.rotation.transpose() * Eigen::Vector3d::UnitZ();
      EXPECT_NEAR(up.cwiseAbs().maxCoeff(), 1.0, 1e-9);
      centre.push_back(obj.world_from_model.translation.head<2>());
      radius.push_back(r);
    }
    ASSERT_EQ(centre.size(), static_cast<size_t>(2 * kNumDefaultParts));
    for (size_t i = 0; i < centre.size(); ++i)
      for (size_t j = i + 1; j < centre.size(); ++j)
        EXPECT_GE((centre[i] - centre[j]).norm(), radius[i] + radius[j] + o.object_gap_mm - 1e-6);
  }
}

}  // namespace
}  // namespace cascade

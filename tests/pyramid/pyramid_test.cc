// Template pyramid: options, level counts of the paper's grid, the parent/children geometry,
// the DB file, and pyramid search against exhaustive LINE2D on synthetic frames.
#include "pyramid/pyramid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "core/errors.h"
#include "render/render.h"
#include "synth/synth.h"

namespace cascade {
namespace {

namespace fs = std::filesystem;

constexpr double kDeg = M_PI / 180;

GridIndex Unflatten(const PyramidLevel& level1, int id) {
  GridIndex g{};
  for (int d = 3; d >= 0; --d) {
    g[d] = id % level1.dims[d];
    id /= level1.dims[d];
  }
  return g;
}

TEST(PyramidOptionsTest, DefaultsPassCheckAndBadValuesFail) {
  PyramidOptions o;
  EXPECT_NO_THROW(o.Check());
  EXPECT_EQ(o.features.num_gradient_features, 63);
  EXPECT_EQ(o.search.spread, (std::vector<int>{7, 11, 15, 15, 15}));
  EXPECT_EQ(o.search.thresholds, (std::vector<double>{0.80, 0.75, 0.60, 0.50, 0.50}));
  EXPECT_EQ(o.search.num_tracked, 4);
  PyramidOptions bad = o;
  bad.grid.longitude_step = 7 * kDeg;  // does not divide 360 deg
  EXPECT_THROW(bad.Check(), InputError);
  bad = o;
  bad.search.thresholds = {1.5};
  EXPECT_THROW(bad.Check(), InputError);
  bad = o;
  bad.search.num_levels = 6;  // more than max_levels
  EXPECT_THROW(bad.Check(), InputError);
  bad = o;
  bad.features.num_gradient_features = 0;
  EXPECT_THROW(bad.Check(), InputError);
  bad = o;
  bad.grid.radius_step = 0;
  EXPECT_THROW(bad.Check(), InputError);
}

TEST(PyramidLevelsTest, PaperGridCounts) {
  const PoseGridOptions grid;
  const auto values = GridValues(grid);
  EXPECT_EQ(values[0].size(), 30u);  // latitude 0..87 deg
  EXPECT_EQ(values[1].size(), 72u);  // longitude 0..355 deg
  EXPECT_EQ(values[2].size(), 7u);   // radius 500..680 mm
  EXPECT_EQ(values[3].size(), 1u);   // no in-plane rotation
  EXPECT_NEAR(values[0].back(), 87 * kDeg, 1e-12);
  EXPECT_NEAR(values[2].back(), 680, 1e-9);
  const std::vector<PyramidLevel> levels = BuildPyramidLevels(grid, 5);
  ASSERT_EQ(levels.size(), 5u);
  const std::vector<int> expected = {15120, 1620, 126, 27, 4};
  for (int k = 0; k < 5; ++k) EXPECT_EQ(levels[k].size(), expected[k]) << "level " << k + 1;
  EXPECT_EQ(levels[1].dims, (std::array<int, 4>{15, 36, 3, 1}));
  EXPECT_EQ(levels[2].dims, (std::array<int, 4>{7, 18, 1, 1}));
  EXPECT_EQ(levels[3].dims, (std::array<int, 4>{3, 9, 1, 1}));
  EXPECT_EQ(levels[4].dims, (std::array<int, 4>{1, 4, 1, 1}));
  // The paper's 3-level search: 126 + 4 x 27 + 4 x 27 = 342 (an interior parent has 27).
  int max_children = 0;
  for (size_t i = 0; i + 1 < levels[2].child_offsets.size(); ++i) {
    max_children =
        std::max(max_children, levels[2].child_offsets[i + 1] - levels[2].child_offsets[i]);
  }
  EXPECT_EQ(max_children, 27);
}

// Every parent is the centre of its children's cube: per dimension its children lie at -s, 0,
// +s of it (s: the grid step of the level below in level-1 indices), the centre among them,
// wrapping in longitude, cut only at the border of a non-cyclic dimension; and every point of
// the level below is somebody's child.
void CheckParentsAreCentres(const PoseGridOptions& grid, int max_levels) {
  const std::vector<PyramidLevel> levels = BuildPyramidLevels(grid, max_levels);
  const PyramidLevel& l1 = levels[0];
  for (size_t k = 1; k < levels.size(); ++k) {
    const PyramidLevel& level = levels[k];
    const PyramidLevel& below = levels[k - 1];
    std::vector<int> covered(below.size(), 0);
    for (int p = 0; p < level.size(); ++p) {
      const GridIndex pg = Unflatten(l1, level.templates[p]);
      const int begin = level.child_offsets[p], end = level.child_offsets[p + 1];
      int expected_children = 1;
      for (int d = 0; d < 4; ++d) {
        const int n = l1.dims[d];
        const bool cyclic = GridDimensionCyclic(grid, d);
        // Step of the level below in level-1 indices along d (1 when it has one point).
        int step = 1;
        for (size_t j = 1; j < k; ++j) step *= levels[j - 1].dims[d] == 1 ? 1 : 2;
        std::set<int> offsets;
        for (int c = begin; c < end; ++c) {
          const GridIndex cg = Unflatten(l1, below.templates[level.child_ids[c]]);
          int off = cg[d] - pg[d];
          if (cyclic && off > n / 2) off -= n;
          if (cyclic && off < -n / 2) off += n;
          offsets.insert(off);
        }
        if (below.dims[d] == 1) {
          EXPECT_EQ(offsets, (std::set<int>{0}));
          continue;
        }
        EXPECT_TRUE(offsets.count(0)) << "the parent is one of its children";
        EXPECT_TRUE(offsets.count(-step)) << "level " << k + 1 << " dim " << d;
        for (int off : offsets) EXPECT_TRUE(off == -step || off == 0 || off == step);
        // The +step child is missing only beyond the border of a non-cyclic dimension.
        const bool has_plus = offsets.count(step) > 0;
        if (!has_plus) {
          EXPECT_FALSE(cyclic) << "dim " << d;
          EXPECT_GE(pg[d] + step, n);
        }
        expected_children *= static_cast<int>(offsets.size());
      }
      EXPECT_EQ(end - begin, expected_children);
      for (int c = begin; c < end; ++c) ++covered[level.child_ids[c]];
    }
    for (int i = 0; i < below.size(); ++i) EXPECT_GE(covered[i], 1) << "point " << i;
  }
}

TEST(PyramidLevelsTest, EveryParentIsTheCentreOfItsChildrenCube) {
  CheckParentsAreCentres(PoseGridOptions(), 5);
}

TEST(PyramidLevelsTest, InPlaneAsFourthDimension) {
  PoseGridOptions grid;
  grid.latitude_step = 10 * kDeg;   // 9 values
  grid.longitude_step = 20 * kDeg;  // 18 values
  grid.inplane_min = -40 * kDeg;
  grid.inplane_max = 40 * kDeg;  // 9 values, not cyclic
  const auto levels = BuildPyramidLevels(grid, 3);
  EXPECT_EQ(levels[0].dims, (std::array<int, 4>{9, 18, 7, 9}));
  EXPECT_EQ(levels[1].dims, (std::array<int, 4>{4, 9, 3, 4}));
  int max_children = 0;
  for (size_t i = 0; i + 1 < levels[1].child_offsets.size(); ++i) {
    max_children =
        std::max(max_children, levels[1].child_offsets[i + 1] - levels[1].child_offsets[i]);
  }
  EXPECT_EQ(max_children, 81);
  CheckParentsAreCentres(grid, 3);
  // A full in-plane circle is cyclic.
  grid.inplane_min = 0;
  grid.inplane_max = 330 * kDeg;
  grid.inplane_step = 30 * kDeg;
  EXPECT_TRUE(GridDimensionCyclic(grid, 3));
  CheckParentsAreCentres(grid, 3);
}

// A reduced grid for the matching tests: the paper's angular steps over latitude 18-78 deg
// (21 values) and all longitudes (72), radius 500-680 mm in 3 steps of 90 mm: 4,536 templates;
// levels (21, 72, 3) -> (10, 36, 1) -> (5, 18, 1) = 90.
PyramidOptions ReducedOptions() {
  PyramidOptions o;
  o.grid.latitude_min = 18 * kDeg;
  o.grid.latitude_max = 81 * kDeg;
  o.grid.radius_step = 90;
  o.max_levels = 3;
  return o;
}

ObjectModel TestPart() {
  for (const ObjectModel& m : DefaultParts()) {
    if (m.id == 9) return m;  // L-bracket: asymmetric, distinct silhouette
  }
  return {};
}

const TemplatePyramid& ReducedPyramid() {
  static const TemplatePyramid pyramid = [] {
    Renderer renderer;
    const ObjectModel part = TestPart();
    const int index = renderer.AddModel(part);
    return BuildTemplatePyramid(part, renderer, index, Camera::KinectV1(), ReducedOptions());
  }();
  return pyramid;
}

TEST(PyramidDbTest, RoundTripAndDamagedFiles) {
  PyramidOptions o = ReducedOptions();
  o.grid.longitude_step = 60 * kDeg;
  o.grid.latitude_step = 30 * kDeg;
  o.grid.radius_step = 60;
  Renderer renderer;
  const ObjectModel part = TestPart();
  const int index = renderer.AddModel(part);
  const TemplatePyramid p = BuildTemplatePyramid(part, renderer, index, Camera::KinectV1(), o);
  ASSERT_FALSE(p.templates.empty());
  fs::create_directories(CASCADE_TEST_OUTPUT_DIR);
  const fs::path path = fs::path(CASCADE_TEST_OUTPUT_DIR) / "pyramid_roundtrip.pyr";
  SaveTemplatePyramid(path, p);
  const TemplatePyramid q = LoadTemplatePyramid(path);
  ASSERT_EQ(q.templates.size(), p.templates.size());
  ASSERT_EQ(q.levels.size(), p.levels.size());
  for (size_t i = 0; i < p.templates.size(); ++i) {
    const PyramidTemplate &a = p.templates[i], &b = q.templates[i];
    EXPECT_EQ(a.grid, b.grid);
    EXPECT_EQ(a.features.size(), b.features.size());
    for (size_t f = 0; f < a.features.size(); ++f) {
      EXPECT_EQ(a.features[f].dx, b.features[f].dx);
      EXPECT_EQ(a.features[f].dy, b.features[f].dy);
      EXPECT_EQ(a.features[f].bin, b.features[f].bin);
    }
    EXPECT_EQ(a.cam_from_model.translation, b.cam_from_model.translation);
  }
  for (size_t k = 0; k < p.levels.size(); ++k) {
    EXPECT_EQ(p.levels[k].templates, q.levels[k].templates);
    EXPECT_EQ(p.levels[k].child_ids, q.levels[k].child_ids);
  }
  EXPECT_EQ(q.obj_id, p.obj_id);
  EXPECT_EQ(q.camera.fx(), p.camera.fx());

  // A flipped payload byte, a wrong magic and a truncated file are refused.
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  auto write = [&](const std::string& s) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(s.data(), s.size());
  };
  auto message = [&]() -> std::string {
    try {
      LoadTemplatePyramid(path);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  std::string damaged = bytes;
  damaged[bytes.size() / 2] ^= 0x40;
  write(damaged);
  EXPECT_NE(message().find("checksum"), std::string::npos);
  damaged = bytes;
  damaged[0] = 'X';
  write(damaged);
  EXPECT_NE(message().find("magic"), std::string::npos);
  write(bytes.substr(0, bytes.size() - 10));
  EXPECT_NE(message().find("truncated"), std::string::npos);
  damaged = bytes;
  damaged[8] = 99;  // version
  write(damaged);
  EXPECT_NE(message().find("version"), std::string::npos);
}

TEST(PyramidMatchTest, TemplateFindsItselfInItsOwnRendering) {
  const TemplatePyramid& p = ReducedPyramid();
  Renderer renderer;
  const ObjectModel part = TestPart();
  const int index = renderer.AddModel(part);
  RenderOptions ro;
  ro.outputs = kRenderColor | kRenderMask | kRenderDepth;
  const int id = p.levels[0].size() / 2;
  const PyramidTemplate& t = p.templates[id];
  const Rendering r = renderer.Render(index, t.cam_from_model, p.camera, {}, ro);
  RgbdFrame frame;
  frame.rgb = r.color;
  frame.depth = r.depth;
  frame.camera = p.camera;
  PyramidSearchOptions search = p.options.search;
  search.window_step = 1;
  const std::vector<PyramidMatch> flat = MatchExhaustive(p, frame, search);
  ASSERT_FALSE(flat.empty());
  EXPECT_GE(flat[0].score, 0.99);
  EXPECT_LE(std::abs(flat[0].position.x - std::lround(p.camera.cx())), 2);
  EXPECT_LE(std::abs(flat[0].position.y - std::lround(p.camera.cy())), 2);
  // The rendered template itself is among the best (ties are common: with T = 7 a contour
  // within 3 px of the true one at every feature scores 1).
  bool listed = false;
  for (const PyramidMatch& m : flat) {
    if (m.template_id == id) {
      listed = true;
      EXPECT_GE(m.score, flat[0].score - 0.01);
    }
  }
  EXPECT_TRUE(listed);
  // The exact template at the exact place scores (almost) 1: Canny may keep the edge pixel
  // beside a feature, whose orientation bin can differ by one.
  const PyramidScene scene = ComputePyramidScene(frame, p, search, true);
  EXPECT_GE(ScoreTemplateAt(t, scene, 1, static_cast<int>(std::lround(p.camera.cx())) + t.min_dx,
                            static_cast<int>(std::lround(p.camera.cy())) + t.min_dy),
            0.99);
}

// The scene features leave the frame as it was: the gradients' blur and Canny's blur used to
// write into the caller's image, so a second scene of the same frame (another pyramid height,
// another object) saw a twice-blurred image and matched worse.
TEST(PyramidMatchTest, SceneLeavesTheFrameUntouchedAndIsRepeatable) {
  const TemplatePyramid& p = ReducedPyramid();
  Renderer renderer;
  const int index = renderer.AddModel(TestPart());
  RenderOptions ro;
  ro.outputs = kRenderColor | kRenderDepth;
  const Rendering r =
      renderer.Render(index, p.templates[p.levels[0].size() / 3].cam_from_model, p.camera, {}, ro);
  RgbdFrame frame;
  frame.rgb = r.color;
  frame.depth = r.depth;
  frame.camera = p.camera;
  const cv::Mat original = frame.rgb.clone();
  for (EdgeMode edges : {EdgeMode::kCanny, EdgeMode::kThick}) {
    TemplatePyramid q = p;
    q.options.features.edges = edges;
    const PyramidScene a = ComputePyramidScene(frame, q, q.options.search, true);
    EXPECT_EQ(cv::norm(frame.rgb, original, cv::NORM_INF), 0.0) << "the frame's image changed";
    const PyramidScene b = ComputePyramidScene(frame, q, q.options.search, true);
    EXPECT_EQ(cv::norm(a.gradient_bits, b.gradient_bits, cv::NORM_INF), 0.0);
    EXPECT_GT(cv::countNonZero(a.gradient_bits), 100);
  }
}

struct Agreement {
  int frames = 0;
  int exhaustive_found = 0;  // frames where exhaustive search has a template >= S_1
  int near_truth = 0;        // ... whose anchor is within 15 px of the true centre
  int agree = 0;             // pyramid within one step of one of exhaustive search's best
  int agree_first = 0;       // ... of its first (lowest-id) best template
};

// The 3-level pyramid against exhaustive search on 30 synthetic frames: the L-bracket alone on
// a weakly textured plane (Kinect noise, camera 500-680 mm away at 20-80 deg elevation, no
// roll). Exhaustive search's best templates are those within 0.005 of its best score: spread
// LINE2D scores plateau (every view whose contour lies within T/2 px of the scene's edges at
// all 63 features scores ~1), so several templates, often more than one grid step apart, tie.
Agreement MeasureAgreement(EdgeMode edges) {
  TemplatePyramid p = ReducedPyramid();  // a copy: the edge mode is a scene-side option
  p.options.features.edges = edges;
  // LINE2D's spread orientations match anything on strong texture (the paper's images have
  // no clutter either): a weakly textured plane.
  SynthOptions so = IsolatedObjectPreset(9, /*texture_contrast=*/0.1);
  so.num_scenes = 6;
  so.frames_per_scene = 5;
  Synthesizer synth(so);
  Agreement a;
  PyramidSearchOptions search = p.options.search;
  search.num_levels = 3;
  PyramidSearchOptions flat_search = search;
  flat_search.max_results = 100000;
  for (int s = 1; s <= so.num_scenes; ++s) {
    const SynthScene scene = synth.MakeScene(s);
    for (int f = 0; f < so.frames_per_scene; ++f) {
      const SynthFrame sf = synth.RenderFrame(scene, f);
      const RgbdFrame frame{sf.rgb, sf.depth, sf.camera, "synthetic"};
      ++a.frames;
      const std::vector<PyramidMatch> flat = MatchExhaustive(p, frame, flat_search);
      const std::vector<PyramidMatch> pyr = MatchPyramid(p, frame, search);
      if (flat.empty()) {
        std::printf("frame %2d: exhaustive search finds nothing >= S_1\n", a.frames);
        continue;
      }
      ++a.exhaustive_found;
      const Eigen::Vector2d c = sf.camera.Project(sf.gt[0].cam_from_model * p.model_center);
      if (std::hypot(flat[0].position.x - c.x(), flat[0].position.y - c.y()) < 15) ++a.near_truth;
      int steps = -1;
      if (!pyr.empty()) {
        for (const PyramidMatch& m : flat) {
          if (m.score < flat[0].score - 0.005) break;
          const int d = GridDistance(p, m.template_id, pyr[0].template_id);
          if (steps < 0 || d < steps) steps = d;
        }
        if (GridDistance(p, flat[0].template_id, pyr[0].template_id) <= 1) ++a.agree_first;
      }
      if (steps >= 0 && steps <= 1) ++a.agree;
      std::printf(
          "frame %2d: exhaustive %4d (%.3f) at (%d, %d), truth (%.0f, %.0f); pyramid %4d "
          "(%.3f), %d steps from a best template\n",
          a.frames, flat[0].template_id, flat[0].score, flat[0].position.x, flat[0].position.y,
          c.x(), c.y(), pyr.empty() ? -1 : pyr[0].template_id, pyr.empty() ? 0.0 : pyr[0].score,
          steps);
    }
  }
  std::printf(
      "%d of %d frames with an exhaustive result: pyramid within one step of a best "
      "template (%d of the first one)\n",
      a.agree, a.exhaustive_found, a.agree_first);
  return a;
}

// LINE2D's thick edges: the pyramid agrees with exhaustive search in >= 90 % of the frames
// (measured: 30 of 30).
TEST(PyramidMatchTest, PyramidAgreesWithExhaustiveSearchThickEdges) {
  const TemplatePyramid& p = ReducedPyramid();
  ASSERT_EQ(p.levels.size(), 3u);
  EXPECT_EQ(p.levels[0].size(), 21 * 72 * 3);
  EXPECT_EQ(p.levels[2].size(), 90);
  const Agreement a = MeasureAgreement(EdgeMode::kThick);
  EXPECT_GE(a.exhaustive_found, 0.9 * a.frames);
  EXPECT_GE(a.near_truth, 0.9 * a.exhaustive_found) << "exhaustive search finds the object";
  EXPECT_GE(a.agree, 0.9 * a.exhaustive_found);
}

// The paper's thin (Canny) edges: the same bound (measured: 29 of 29 frames; in one frame
// exhaustive search finds nothing >= S_1).
TEST(PyramidMatchTest, PyramidAgreesWithExhaustiveSearchCannyEdges) {
  const Agreement a = MeasureAgreement(EdgeMode::kCanny);
  EXPECT_GE(a.exhaustive_found, 0.9 * a.frames);
  EXPECT_GE(a.near_truth, 0.9 * a.exhaustive_found) << "exhaustive search finds the object";
  EXPECT_GE(a.agree, 0.9 * a.exhaustive_found);
}

}  // namespace
}  // namespace cascade

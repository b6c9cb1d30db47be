#include "templates/templates.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "render/render.h"
#include "test_object.h"

namespace cascade {
namespace {

constexpr double kDeg = M_PI / 180;

TEST(Viewpoints, HemisphereGridHas2916) {
  const ViewpointOptions options = ViewpointOptions::Hemisphere();
  EXPECT_EQ(NumViewDirections(options), 36 * 9);
  EXPECT_EQ(NumInplaneRotations(options), 9);
  const std::vector<Viewpoint> views = SampleViewpoints(options);
  ASSERT_EQ(views.size(), 2916u);
  double max_el = 0, min_el = 1;
  for (const Viewpoint& v : views) {
    max_el = std::max(max_el, v.elevation);
    min_el = std::min(min_el, v.elevation);
  }
  EXPECT_NEAR(min_el, 0.0, 1e-12);
  EXPECT_NEAR(max_el, 80 * kDeg, 1e-9);
  EXPECT_NEAR(views.front().inplane, -40 * kDeg, 1e-12);
  EXPECT_NEAR(views[8].inplane, 40 * kDeg, 1e-12);
}

// The default covers every pose: 476 evenly spread directions over the whole sphere (both
// poles' caps included) times 36 in-plane rotations, -180 once and 180 not at all.
TEST(Viewpoints, DefaultSphereCoversEveryPose) {
  const ViewpointOptions options;
  EXPECT_EQ(options.sampler, ViewSampler::kSphere);
  EXPECT_EQ(NumViewDirections(options), 476);
  EXPECT_EQ(NumInplaneRotations(options), 36);
  const std::vector<Viewpoint> views = SampleViewpoints(options);
  ASSERT_EQ(views.size(), 476u * 36);
  double max_el = -1, min_el = 1, max_in = -10, min_in = 10;
  int below = 0;
  for (const Viewpoint& v : views) {
    max_el = std::max(max_el, v.elevation);
    min_el = std::min(min_el, v.elevation);
    max_in = std::max(max_in, v.inplane);
    min_in = std::min(min_in, v.inplane);
    below += v.elevation < 0;
    EXPECT_NEAR(v.rotation.determinant(), 1.0, 1e-9);
  }
  EXPECT_GT(max_el, 85 * kDeg);
  EXPECT_LT(min_el, -85 * kDeg);
  EXPECT_NEAR(below, static_cast<int>(views.size()) / 2, 36);
  EXPECT_NEAR(min_in, -180 * kDeg, 1e-12);
  EXPECT_NEAR(max_in, 170 * kDeg, 1e-9);
  // Every rotation lies near a template: median about half the 10 deg step.
  std::vector<Eigen::Matrix3d> rotations;
  for (const Viewpoint& v : views) rotations.push_back(v.rotation);
  const ViewCoverage c = MeasureViewCoverage(rotations, {}, 500, 3);
  EXPECT_LT(c.median, 5.5 * kDeg);
  EXPECT_LT(c.max, 8.5 * kDeg);
  EXPECT_EQ(ParseViewSampler("sphere", "x"), ViewSampler::kSphere);
  EXPECT_EQ(ParseViewPreset("hemisphere", "x").sampler, ViewSampler::kGrid);
  EXPECT_THROW(ParseViewPreset("upper", "--views"), InputError);
}

ObjectModel SymmetricBox(std::vector<Rigid3d> discrete, std::vector<ContinuousSymmetry> cont) {
  ObjectModel m = testing::MakeTestObject();
  m.symmetries_discrete = std::move(discrete);
  m.symmetries_continuous = std::move(cont);
  m.symmetries = ExpandSymmetries(m.symmetries_discrete, m.symmetries_continuous);
  return m;
}

Rigid3d RotZ(double a) {
  return Rigid3d(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                 Eigen::Vector3d::Zero());
}

// Symmetries cut the views: a 2-fold and a 4-fold axis keep about 1/2 and 1/4 of them (plus
// the half-step margin at the domain's border), and the coverage modulo the symmetries stays
// that of the full set.
TEST(Viewpoints, DiscreteSymmetriesKeepAFractionAndTheCoverage) {
  const ViewpointOptions options;
  const size_t all = SampleViewpoints(options).size();
  for (int n : {2, 4}) {
    std::vector<Rigid3d> group;
    for (int k = 1; k < n; ++k) group.push_back(RotZ(2 * M_PI * k / n));
    const ObjectModel m = SymmetricBox(group, {});
    const std::vector<Viewpoint> views = SampleObjectViewpoints(options, m);
    EXPECT_GT(views.size(), all / n) << n;
    EXPECT_LT(views.size(), 1.4 * all / n) << n;
    std::vector<Eigen::Matrix3d> rotations, symmetries{Eigen::Matrix3d::Identity()};
    for (const Viewpoint& v : views) rotations.push_back(v.rotation);
    for (const Rigid3d& s : group) symmetries.push_back(s.rotation);
    const ViewCoverage c = MeasureViewCoverage(rotations, symmetries, 500, 5);
    EXPECT_LT(c.median, 5.5 * kDeg) << n;
    EXPECT_LT(c.max, 8.5 * kDeg) << n;
  }
  ViewpointOptions off;
  off.use_symmetries = false;
  EXPECT_EQ(SampleObjectViewpoints(off, SymmetricBox({RotZ(M_PI)}, {})).size(), all);
}

// On the hemisphere a flip (a half turn about x) maps every view below the object, where nothing
// is sampled: no view may go. A half turn about z keeps the views in the range: half of them go.
// A continuous symmetry about another axis than +z cuts nothing there.
TEST(Viewpoints, RestrictedRangesKeepViewsWhoseEquivalentsAreNotSampled) {
  const ViewpointOptions hemisphere = ViewpointOptions::Hemisphere();
  const size_t all = SampleViewpoints(hemisphere).size();
  const Rigid3d flip(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix(),
                     Eigen::Vector3d::Zero());
  EXPECT_EQ(SampleObjectViewpoints(hemisphere, SymmetricBox({flip}, {})).size(), all);
  const size_t half = SampleObjectViewpoints(hemisphere, SymmetricBox({RotZ(M_PI)}, {})).size();
  EXPECT_GE(half, all / 2);
  EXPECT_LT(half, 0.6 * all);
  EXPECT_EQ(
      SampleObjectViewpoints(hemisphere, SymmetricBox({}, {{-Eigen::Vector3d::UnitZ(), {0, 0, 0}}}))
          .size(),
      all);
  // About +z the meridian of the hemisphere: 9 elevations x 9 in-plane rotations.
  EXPECT_EQ(
      SampleObjectViewpoints(hemisphere, SymmetricBox({}, {{Eigen::Vector3d::UnitZ(), {0, 0, 0}}}))
          .size(),
      81u);
}

// A continuous symmetry about a tilted axis: one meridian of a sphere aligned to the axis
// (19 elevations, one in-plane rotation at each pole), the upper half when a discrete
// symmetry turns the axis over; every rotation still lies near a template modulo the symmetry.
TEST(Viewpoints, ContinuousSymmetryNeedsOneMeridian) {
  const ViewpointOptions options;
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 0, 1).normalized();
  const ObjectModel m = SymmetricBox({}, {{axis, Eigen::Vector3d::Zero()}});
  const std::vector<Viewpoint> views = SampleObjectViewpoints(options, m);
  EXPECT_EQ(views.size(), 17u * 36 + 2);
  std::vector<Eigen::Matrix3d> rotations, symmetries;
  for (const Viewpoint& v : views) rotations.push_back(v.rotation);
  for (int k = 0; k < 360; ++k)
    symmetries.push_back(Eigen::AngleAxisd(k * kDeg, axis).toRotationMatrix());
  const ViewCoverage c = MeasureViewCoverage(rotations, symmetries, 300, 7);
  EXPECT_LT(c.median, 5.5 * kDeg);
  EXPECT_LT(c.max, 8.5 * kDeg);
  // The view at elevation 90 deg looks along -axis.
  EXPECT_NEAR((views.back().rotation.transpose() * Eigen::Vector3d::UnitZ()).dot(-axis), 1.0, 1e-9);
  const Rigid3d flip(Eigen::AngleAxisd(M_PI, Eigen::Vector3d(1, 0, -1).normalized()).matrix(),
                     Eigen::Vector3d::Zero());
  const ObjectModel fuse = SymmetricBox({flip}, {{axis, Eigen::Vector3d::Zero()}});
  EXPECT_EQ(SampleObjectViewpoints(options, fuse).size(), 9u * 36 + 1);
}

// The appearance check of declared symmetries: a centred box under a half turn about z looks the
// same; painted in two colours, or the asymmetric test blocks, it does not, and training then
// keeps every view.
TEST(Viewpoints, DeclaredSymmetriesAreCheckedOnRenders) {
  auto box = [](bool two_colours) {
    ObjectModel m;
    m.id = 3;
    testing::AddBox(m.mesh, {-40, -25, -15}, {0, 25, 15}, {0.7f, 0.7f, 0.7f});
    testing::AddBox(
        m.mesh, {0, -25, -15}, {40, 25, 15},
        two_colours ? Eigen::Vector3f(0.9f, 0.1f, 0.1f) : Eigen::Vector3f(0.7f, 0.7f, 0.7f));
    m.symmetries_discrete = {RotZ(M_PI)};
    m.ComputeGeometry();
    return m;
  };
  ObjectModel blocks = testing::MakeTestObject();
  blocks.symmetries_discrete = {RotZ(M_PI)};
  blocks.ComputeGeometry();
  const ObjectModel plain = box(false), painted = box(true);
  Renderer renderer;
  const int plain_index = renderer.AddModel(plain), painted_index = renderer.AddModel(painted),
            blocks_index = renderer.AddModel(blocks);
  const Camera camera = TemplateCamera(Camera::KinectV1(), 108, nullptr);
  std::vector<Rigid3d> poses;
  for (const Viewpoint& v : SampleViewpoints(ViewpointOptions()))
    if (poses.size() < 6 && v.inplane == 0) poses.push_back(TemplatePose(plain, v, 700));
  EXPECT_TRUE(LooksSymmetric(plain, renderer, plain_index, camera, poses));
  EXPECT_FALSE(LooksSymmetric(painted, renderer, painted_index, camera, poses));
  EXPECT_FALSE(LooksSymmetric(blocks, renderer, blocks_index, camera, poses));
  TrainingOptions options;
  options.viewpoints.view_step = options.viewpoints.inplane_step = 40 * kDeg;
  TrainingTimes times;
  const size_t all = SampleViewpoints(options.viewpoints).size();
  EXPECT_LT(TrainObjectTemplates(plain, renderer, plain_index, Camera::KinectV1(), options, 20, {},
                                 &times)
                .size(),
            all);
  EXPECT_TRUE(times.views_cut);
  EXPECT_EQ(TrainObjectTemplates(painted, renderer, painted_index, Camera::KinectV1(), options, 20,
                                 {}, &times)
                .size(),
            all);
  EXPECT_FALSE(times.views_cut);
}

TEST(Viewpoints, OtherSettings) {
  ViewpointOptions o = ViewpointOptions::Hemisphere();
  o.azimuth_step = 30 * kDeg;
  o.elevation_step = 30 * kDeg;
  o.inplane_step = 30 * kDeg;
  EXPECT_EQ(SampleViewpoints(o).size(), 12u * 3 * 3);  // el 0,30,60; in-plane -40,-10,20
  o.elevation_min = -80 * kDeg;                        // full sphere
  EXPECT_EQ(NumViewDirections(o), 12 * 6);             // el -80,-50,-20,10,40,70
  ViewpointOptions full = ViewpointOptions::Hemisphere();
  full.elevation_min = -80 * kDeg;
  EXPECT_EQ(SampleViewpoints(full).size(), 36u * 17 * 9);
  ViewpointOptions no_inplane = ViewpointOptions::Hemisphere();
  no_inplane.inplane_min = no_inplane.inplane_max = 0;
  EXPECT_EQ(SampleViewpoints(no_inplane).size(), 324u);
  ViewpointOptions ico;
  ico.sampler = ViewSampler::kIcosphere;
  ico.icosphere_subdivisions = 1;  // 42 vertices
  ico.elevation_min = -90 * kDeg;
  ico.elevation_max = 90 * kDeg;
  ico.inplane_min = ico.inplane_max = 0;
  EXPECT_EQ(SampleViewpoints(ico).size(), 42u);
  ico.icosphere_subdivisions = 2;  // 162 vertices
  EXPECT_EQ(NumViewDirections(ico), 162);
  ico.elevation_min = 0;  // upper hemisphere: more than a third, less than two thirds
  const int upper = NumViewDirections(ico);
  EXPECT_GT(upper, 54);
  EXPECT_LT(upper, 108);
  ViewpointOptions bad;
  bad.elevation_step = 0;
  EXPECT_THROW(bad.Check(), InputError);
  bad = ViewpointOptions();
  bad.elevation_max = 100 * kDeg;
  EXPECT_THROW(bad.Check(), InputError);
  bad = ViewpointOptions();
  bad.view_step = 0;
  EXPECT_THROW(bad.Check(), InputError);
}

TEST(Viewpoints, CameraLooksAtTheCentreWithModelZUp) {
  for (double az : {0.0, 1.0, 3.0}) {
    for (double el : {0.0, 0.5, 1.2, M_PI / 2}) {
      const Eigen::Matrix3d r = LookAtRotation(az, el, 0.0);
      EXPECT_NEAR((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
      EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
      const Eigen::Vector3d dir(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                std::sin(el));
      // The camera centre sits along dir: a point on that ray maps onto the optical axis
      // in front of the camera.
      const Rigid3d pose(r, Eigen::Vector3d(0, 0, 500));
      const Eigen::Vector3d cam = pose * Eigen::Vector3d(-dir * 100);
      EXPECT_NEAR(cam.x(), 0, 1e-9);
      EXPECT_NEAR(cam.y(), 0, 1e-9);
      EXPECT_NEAR(cam.z(), 600, 1e-9);
      if (el < 1.5) {
        // Model +z points up in the image (negative camera y).
        EXPECT_LT((r * Eigen::Vector3d::UnitZ()).y(), 0);
      }
    }
  }
  // In-plane rotation rotates about the optical axis only.
  const Eigen::Matrix3d a = LookAtRotation(0.3, 0.4, 0.0);
  const Eigen::Matrix3d b = LookAtRotation(0.3, 0.4, 20 * kDeg);
  EXPECT_NEAR(RotationAngleBetween(a, b), 20 * kDeg, 1e-9);
  EXPECT_NEAR((a.row(2) - b.row(2)).norm(), 0, 1e-12);
}

TEST(Templates, OptionsCheck) {
  EXPECT_NO_THROW(TrainingOptions().Check());
  TrainingOptions o;
  o.num_normal_features = 0;
  try {
    o.Check();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("num_normal_features"), std::string::npos);
  }
  for (const double k : {0.95, 1.6}) {
    o = TrainingOptions();
    o.entry_grid_scale = k;
    try {
      o.Check();
      FAIL() << k;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("training.entry_grid_scale"), std::string::npos);
    }
  }
}

TEST(Templates, GridPoints) {
  const std::vector<cv::Point> points = GridPoints(108, 12);
  ASSERT_EQ(points.size(), 144u);
  EXPECT_EQ(points[0], cv::Point(4, 4));
  EXPECT_EQ(points[11], cv::Point(103, 4));
  EXPECT_EQ(points[143], cv::Point(103, 103));
}

// Scaled grid points: scale 1 is the grid itself; otherwise each point's offset from the centre
// (53.5, 53.5) grows by the scale, to within rounding, so the outer points move outwards.
TEST(Templates, ScaledGridPoints) {
  EXPECT_EQ(ScaledGridPoints(108, 12, 1.0), GridPoints(108, 12));
  const std::vector<cv::Point> grid = GridPoints(108, 12);
  for (const double k : {1 / 1.063, 1.063, 1.2}) {
    const std::vector<cv::Point> scaled = ScaledGridPoints(108, 12, k);
    ASSERT_EQ(scaled.size(), grid.size());
    for (size_t i = 0; i < grid.size(); ++i) {
      EXPECT_NEAR(scaled[i].x - 53.5, (grid[i].x - 53.5) * k, 0.5 + 0.5 * k) << i;
      EXPECT_NEAR(scaled[i].y - 53.5, (grid[i].y - 53.5) * k, 0.5 + 0.5 * k) << i;
    }
    EXPECT_EQ(scaled[0].x<grid[0].x, k> 1);
  }
  EXPECT_EQ(ScaledGridPoints(108, 12, 1.2)[0], cv::Point(-6, -6));  // off the template
}

class TrainedTemplates : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new ObjectModel(testing::MakeTestObject());
    renderer_ = new Renderer();
    const int index = renderer_->AddModel(*model_);
    options_.viewpoints = ViewpointOptions::Hemisphere();
    options_.viewpoints.azimuth_step = 30 * kDeg;
    options_.viewpoints.elevation_step = 30 * kDeg;
    options_.viewpoints.inplane_step = 30 * kDeg;
    templates_ = new std::vector<Template>(TrainObjectTemplates(
        *model_, *renderer_, index, Camera::KinectV1(), options_, 0.3 * model_->diameter));
  }
  static void TearDownTestSuite() {
    delete templates_;
    delete renderer_;
    delete model_;
  }
  static ObjectModel* model_;
  static Renderer* renderer_;
  static TrainingOptions options_;
  static std::vector<Template>* templates_;
};
ObjectModel* TrainedTemplates::model_ = nullptr;
Renderer* TrainedTemplates::renderer_ = nullptr;
TrainingOptions TrainedTemplates::options_;
std::vector<Template>* TrainedTemplates::templates_ = nullptr;

// The render batch size changes how views are grouped, not the templates (the template DB
// cache relies on it, TrainedWith).
TEST_F(TrainedTemplates, BatchSizeDoesNotChangeTheTemplates) {
  TrainingOptions small = options_;
  small.batch_size = 7;
  ASSERT_GT(templates_->size(), 2u * small.batch_size);
  const std::vector<Template> again = TrainObjectTemplates(
      *model_, *renderer_, 0, Camera::KinectV1(), small, 0.3 * model_->diameter);
  ASSERT_EQ(again.size(), templates_->size());
  for (size_t i = 0; i < again.size(); ++i)
    EXPECT_TRUE(again[i] == (*templates_)[i]) << "template " << i;
}

TEST_F(TrainedTemplates, CountsAndPoses) {
  ASSERT_EQ(templates_->size(), 108u);
  const Camera camera = Camera::KinectV1();
  const double z_t = TrainingDistance(*model_, camera, 108, SampleViewpoints(options_.viewpoints));
  // At most the bound for any rotation, and about f * diameter / 108.
  EXPECT_LE(z_t, TrainingDistance(*model_, camera, 108));
  EXPECT_GT(z_t, camera.fx() * model_->diameter / 108 * 0.8);
  EXPECT_LT(z_t, camera.fy() * model_->diameter / 108 * 1.2);
  // The object fills the template: in some view it reaches within 2 px of the border.
  int widest = 0;
  for (const Template& t : *templates_) {
    widest = std::max({widest, t.mask_box.width, t.mask_box.height});
  }
  EXPECT_GE(widest, 104);
  for (const Template& t : *templates_) {
    EXPECT_EQ(t.obj_id, model_->id);
    EXPECT_DOUBLE_EQ(t.z_t, z_t);
    // The bounding-box centre lies on the optical axis at Z_t.
    const Eigen::Vector3d c = t.cam_from_model * model_->box.Center();
    EXPECT_NEAR(c.x(), 0, 1e-9);
    EXPECT_NEAR(c.y(), 0, 1e-9);
    EXPECT_NEAR(c.z(), z_t, 1e-9);
    EXPECT_NEAR(t.center.x + t.offset.x, camera.cx(), 1e-3);
    EXPECT_NEAR(t.center.y + t.offset.y, camera.cy(), 1e-3);
    ASSERT_EQ(t.mask.size(), cv::Size(108, 108));
    EXPECT_EQ(t.area, cv::countNonZero(t.mask));
    EXPECT_GT(t.area, 1500);
    // The object fits: its mask does not touch the template border.
    EXPECT_GE(t.mask_box.x, 1);
    EXPECT_GE(t.mask_box.y, 1);
    EXPECT_LE(t.mask_box.br().x, 107);
    EXPECT_LE(t.mask_box.br().y, 107);
    EXPECT_GT(t.depth_edge_count, 0);
    EXPECT_NEAR(t.median_depth, z_t, model_->diameter / 2);
    EXPECT_EQ(t.grid.size(), 144u);
  }
}

TEST_F(TrainedTemplates, FeaturePointsInMaskOnContourAndSpread) {
  for (const Template& t : *templates_) {
    EXPECT_EQ(t.normal_features.size(), 100u) << "view " << t.view_index;
    EXPECT_EQ(t.gradient_features.size(), 100u) << "view " << t.view_index;
    cv::Mat background_distance;
    cv::distanceTransform(t.mask, background_distance, cv::DIST_L2, 3);
    for (const NormalFeature& f : t.normal_features) {
      ASSERT_EQ(t.mask.at<uint8_t>(f.y, f.x), 255);
      EXPECT_GE(background_distance.at<float>(f.y, f.x), options_.normal_min_edge_distance);
      EXPECT_LT(f.bin, 8);
      EXPECT_NEAR(f.depth, t.z_t, model_->diameter);
    }
    cv::Mat object_distance;
    cv::distanceTransform(255 - t.mask, object_distance, cv::DIST_L2, 3);
    for (const FeaturePoint& f : t.gradient_features) {
      // On the contour: within contour_band of it, inside or outside the mask.
      const float d = t.mask.at<uint8_t>(f.y, f.x) ? background_distance.at<float>(f.y, f.x)
                                                   : object_distance.at<float>(f.y, f.x);
      EXPECT_LE(d, options_.contour_band + 1e-3);
      EXPECT_LT(f.bin, 8);
    }
    auto min_spacing = [](const auto& features) {
      double best = 1e9;
      for (size_t i = 0; i < features.size(); ++i) {
        for (size_t j = i + 1; j < features.size(); ++j) {
          best = std::min(best,
                          std::hypot(features[i].x - features[j].x, features[i].y - features[j].y));
        }
      }
      return best;
    };
    EXPECT_GE(min_spacing(t.normal_features), options_.min_feature_spacing - 1e-9);
    EXPECT_GE(min_spacing(t.gradient_features), options_.min_feature_spacing - 1e-9);
  }
}

TEST_F(TrainedTemplates, NormalFeaturesAreSpreadOverTheObject) {
  // The features cover the mask rather than clustering: their bounding box spans most of
  // the mask's.
  for (const Template& t : *templates_) {
    std::vector<cv::Point> points;
    for (const NormalFeature& f : t.normal_features) points.emplace_back(f.x, f.y);
    const cv::Rect box = cv::boundingRect(points);
    EXPECT_GT(box.area(), 0.4 * t.mask_box.area()) << "view " << t.view_index;
  }
}

TEST_F(TrainedTemplates, GridSamplesMatchTheMask) {
  const std::vector<cv::Point> points = GridPoints(108, 12);
  for (const Template& t : *templates_) {
    int valid = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      const GridSample& s = t.grid[i];
      if (s.valid) {
        ++valid;
        EXPECT_EQ(t.mask.at<uint8_t>(points[i]), 255);
        EXPECT_GT(s.depth, 0);
        EXPECT_LT(s.normal_bin, 8);
      } else {
        EXPECT_EQ(s.normal_bin, kInvalidBin);
      }
    }
    EXPECT_GT(valid, 10);
  }
}

// Every template carries its grid sampled at 1 / k and k (training only): the samples of points
// that lie on the object as in the unscaled grid, and none of points off the template.
TEST_F(TrainedTemplates, ScaledGridsSampleTheScaledPoints) {
  const double k = options_.entry_grid_scale;
  ASSERT_GT(k, 1.0);
  int differing = 0;
  for (const Template& t : *templates_) {
    ASSERT_EQ(t.scaled_grids.size(), 2u);
    for (int s = 0; s < 2; ++s) {
      const std::vector<cv::Point> points = ScaledGridPoints(108, 12, s == 0 ? 1 / k : k);
      const std::vector<GridSample>& g = t.scaled_grids[s];
      ASSERT_EQ(g.size(), 144u);
      for (size_t i = 0; i < g.size(); ++i) {
        const bool inside = cv::Rect(0, 0, 108, 108).contains(points[i]);
        EXPECT_EQ(g[i].valid, inside && t.mask.at<uint8_t>(points[i]) == 255 && g[i].normal_bin < 8)
            << i;
        differing += g[i].valid != t.grid[i].valid || g[i].normal_bin != t.grid[i].normal_bin;
      }
    }
  }
  EXPECT_GT(differing, 0);
  // Off (k = 1): no scaled grids.
  TrainingOptions off = options_;
  off.entry_grid_scale = 1.0;
  const int index = renderer_->AddModel(*model_);
  const std::vector<Template> plain = TrainObjectTemplates(
      *model_, *renderer_, index, Camera::KinectV1(), off, 0.3 * model_->diameter);
  ASSERT_EQ(plain.size(), templates_->size());
  for (size_t i = 0; i < plain.size(); ++i) {
    EXPECT_TRUE(plain[i].scaled_grids.empty());
    EXPECT_TRUE(plain[i] == (*templates_)[i]);
  }
}

TEST_F(TrainedTemplates, Deterministic) {
  const int index = renderer_->AddModel(*model_);
  const std::vector<Template> again = TrainObjectTemplates(
      *model_, *renderer_, index, Camera::KinectV1(), options_, 0.3 * model_->diameter);
  ASSERT_EQ(again.size(), templates_->size());
  for (size_t i = 0; i < again.size(); ++i) EXPECT_TRUE(again[i] == (*templates_)[i]) << i;
}

}  // namespace
}  // namespace cascade

namespace cascade {
namespace {

TEST_F(TrainedTemplates, NormalFeaturesKeepAWideSpacingOnLargeViews) {
  // On views with a large area the spacing stays well above the minimum: the mean distance
  // to the nearest other feature is at least 3 px.
  int checked = 0;
  for (const Template& t : *templates_) {
    if (t.area < 3000) continue;
    double sum = 0;
    for (size_t i = 0; i < t.normal_features.size(); ++i) {
      double best = 1e9;
      for (size_t j = 0; j < t.normal_features.size(); ++j) {
        if (i == j) continue;
        best = std::min(best, std::hypot(t.normal_features[i].x - t.normal_features[j].x,
                                         t.normal_features[i].y - t.normal_features[j].y));
      }
      sum += best;
    }
    EXPECT_GT(sum / t.normal_features.size(), 3.0) << "view " << t.view_index;
    ++checked;
  }
  EXPECT_GT(checked, 10);
  // A picture of one template with its features, for inspection.
  const Template& t = (*templates_)[40];
  cv::Mat picture;
  cv::cvtColor(t.mask, picture, cv::COLOR_GRAY2BGR);
  picture *= 0.3;
  for (const NormalFeature& f : t.normal_features) picture.at<cv::Vec3b>(f.y, f.x) = {0, 255, 0};
  for (const FeaturePoint& f : t.gradient_features) picture.at<cv::Vec3b>(f.y, f.x) = {0, 0, 255};
  cv::resize(picture, picture, {}, 4, 4, cv::INTER_NEAREST);
  std::filesystem::create_directories(CASCADE_TEST_OUTPUT_DIR);
  cv::imwrite(std::string(CASCADE_TEST_OUTPUT_DIR) + "/template_features.png", picture);
}

}  // namespace
}  // namespace cascade

#include "io/io.h"

namespace cascade {
namespace {

TEST(TemplatesLmo, ApeTemplatesFitAndHaveAllFeatures) {
  const std::filesystem::path models =
      std::filesystem::path(CASCADE_SHARED_DATA_DIR) / "lmo/models";
  if (!std::filesystem::exists(models)) GTEST_SKIP() << "LM-O models not found at " << models;
  const std::vector<ObjectModel> ape = LoadObjectModels(models, {1});
  Renderer renderer;
  const int index = renderer.AddModel(ape[0]);
  TrainingOptions options;
  options.viewpoints = ViewpointOptions::Hemisphere();
  options.viewpoints.azimuth_step = 45 * kDeg;
  options.viewpoints.elevation_step = 40 * kDeg;
  options.viewpoints.inplane_min = options.viewpoints.inplane_max = 0;
  const Camera camera = Camera::KinectV1();
  const std::vector<Template> templates =
      TrainObjectTemplates(ape[0], renderer, index, camera, options, 0.3 * ape[0].diameter);
  ASSERT_EQ(templates.size(), 8u * 3);
  // Not closer than f * diameter / 108 = 540 mm: the ape reaches up to ~60 mm from its
  // bounding-box centre, so some views need ~650 mm to fit.
  EXPECT_GT(templates[0].z_t, 0.95 * camera.fx() * ape[0].diameter / 108);
  EXPECT_LT(templates[0].z_t, TrainingDistance(ape[0], camera, 108));
  for (const Template& t : templates) {
    EXPECT_EQ(t.normal_features.size(), 100u);
    EXPECT_EQ(t.gradient_features.size(), 100u);
    EXPECT_GE(t.mask_box.x, 1);
    EXPECT_LE(t.mask_box.br().x, 107);
    EXPECT_GT(t.area, 2000);
  }
}

}  // namespace
}  // namespace cascade

// Template training from CAD models: viewpoint sampling, RGB-D template rendering at the
// object's training distance, feature-point extraction (Hinterstoisser et al. ACCV 2012) and
// the 12x12 grid samples used for hashing (Hodan et al. 2015, Sec. III).
//
// A template is a 108x108 px RGB-D view of one object. The object's bounding-box centre lies
// on the optical axis at the object's training distance Z_t, so it projects to the camera's
// principal point, and the template is the 108x108 crop around it.
//
// Templates are rendered as depth, mask and shaded colour; the renderer's normals are not
// used: normals (features and grid) come from the rendered depth through EstimateNormals,
// the same estimator the detector runs on the scene depth, so both see the same kind of
// normals. Gradients come from the shaded colour image (object on black) through
// ComputeColorGradients.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/image_ops.h"
#include "core/object_model.h"
#include "core/rigid3.h"
#include "core/shared_array.h"

namespace cascade {

class Renderer;

// ---------------------------------------------------------------------------------------
// Viewpoints

enum class ViewSampler : int {
  // Azimuth x elevation grid with fixed angular steps (the paper's setting).
  kGrid = 0,
  // Vertices of a subdivided icosahedron (Hinterstoisser et al.), restricted to the
  // elevation range.
  kIcosphere = 1,
  // Evenly spread directions (a spherical Fibonacci lattice, equal area per direction) whose
  // neighbours lie `view_step` apart, restricted to the elevation range.
  kSphere = 2,
};

// Viewing directions are given in the model frame: the camera sits at elevation `el` above
// the model's x-y plane and azimuth `az` from its +x axis (towards +y), on the ray
// (cos el cos az, cos el sin az, sin el) from the object centre, looking at the centre with
// the model's +z axis pointing up in the image; the in-plane rotation then rotates the
// camera about its optical axis. An in-plane range of the whole circle (max - min = 360 deg)
// holds max once: -180, -170, ..., 170 deg.
//
// Default (Sphere()): the whole view sphere at 10 deg between neighbouring directions (476
// directions) times the full circle of in-plane rotation in 10 deg steps (36): 17,136
// templates per object before the symmetries cut them. Hemisphere() is the paper's LINEMOD
// setting: azimuth 0, 10, ..., 350 deg (36), elevation 0, 10, ..., 80 deg (9; the pole at 90
// deg, where azimuth is degenerate, is left out), in-plane -40, -30, ..., 40 deg (9): 2,916.
struct ViewpointOptions {
  ViewSampler sampler = ViewSampler::kSphere;
  double view_step = 10.0 * M_PI / 180;       // rad, kSphere: between neighbouring directions
  double azimuth_step = 10.0 * M_PI / 180;    // rad, kGrid; azimuths 0, step, ... < 2 pi
  double elevation_min = -M_PI / 2;           // rad, inclusive
  double elevation_max = M_PI / 2;            // rad, inclusive
  double elevation_step = 10.0 * M_PI / 180;  // rad, kGrid
  double inplane_min = -M_PI;                 // rad, inclusive
  double inplane_max = M_PI;                  // rad, inclusive (once on the whole circle)
  double inplane_step = 10.0 * M_PI / 180;    // rad
  int icosphere_subdivisions = 3;             // kIcosphere: 0 = the 12 icosahedron vertices
  // Views equivalent under the object's declared symmetries are trained once (see
  // SampleObjectViewpoints).
  bool use_symmetries = true;

  static ViewpointOptions Sphere();
  static ViewpointOptions Hemisphere();
  void Check() const;
};

struct Viewpoint {
  double azimuth = 0.0;    // rad
  double elevation = 0.0;  // rad
  double inplane = 0.0;    // rad, rotation about the optical axis
  // Rotation of cam_from_model: the camera looks at the model along the viewing direction,
  // rotated in-plane.
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
};

// All viewpoints (viewing directions x in-plane rotations), in-plane rotation fastest,
// without regard to symmetries.
std::vector<Viewpoint> SampleViewpoints(const ViewpointOptions& options = {});
// The viewpoints an object is trained from: SampleViewpoints, cut by the object's declared
// symmetries when options.use_symmetries is set.
// - A continuous symmetry (kSphere): the directions lie on one meridian of a sphere whose
//   pole is the symmetry axis (azimuth and elevation then refer to that frame), elevation in
//   steps of about view_step, one in-plane rotation at the poles; only the upper half when a
//   discrete symmetry turns the axis over.
// - Discrete symmetries: a view R is kept when it is, to within half a step, the member of
//   its orbit {R S} nearest the identity among those in the sampled range (a Dirichlet domain
//   with a margin, so that no pose near the domain's border is left uncovered): 1/n of the
//   views for an n-element group on the whole sphere.
// - A continuous symmetry whose axis is not the model's +z cuts nothing unless every pose is
//   sampled.
std::vector<Viewpoint> SampleObjectViewpoints(const ViewpointOptions& options,
                                              const ObjectModel& model);
// "sphere", "grid" or "icosphere"; throws InputError naming `where` otherwise.
ViewSampler ParseViewSampler(const std::string& name, const std::string& where);
// "sphere" (ViewpointOptions::Sphere()) or "hemisphere" (Hemisphere()); InputError otherwise.
ViewpointOptions ParseViewPreset(const std::string& name, const std::string& where);
// Number of viewing directions and of in-plane rotations SampleViewpoints produces.
int NumViewDirections(const ViewpointOptions& options);
int NumInplaneRotations(const ViewpointOptions& options);

// How densely a set of template rotations covers SO(3), modulo an object's symmetries: the
// angle from random rotations (uniform, seeded) to the nearest template rotation R, the
// smallest over the symmetries S (model_from_model rotations, the identity included) of
// angle(Q S, R).
struct ViewCoverage {
  double median = 0.0;  // rad
  double p95 = 0.0;     // rad
  double max = 0.0;     // rad
  int samples = 0;
};
ViewCoverage MeasureViewCoverage(const std::vector<Eigen::Matrix3d>& template_rotations,
                                 const std::vector<Eigen::Matrix3d>& symmetries, int samples = 2000,
                                 unsigned seed = 1);

// cam_from_model rotation of a camera at (azimuth, elevation) looking at the model centre,
// model +z up in the image, rotated by `inplane` about the optical axis.
Eigen::Matrix3d LookAtRotation(double azimuth, double elevation, double inplane);

// ---------------------------------------------------------------------------------------
// Templates

struct TrainingOptions {
  ViewpointOptions viewpoints;
  int template_size = 108;  // px, square
  int grid_size = 12;       // grid points per side for hashing
  // Scale-tolerant hash entries (not in the paper): the grid is also sampled with its points'
  // offsets from the template centre scaled by 1 / k and k (Template::scaled_grids), and the hash
  // tables enter those grids' keys as well (HashingOptions::scaled_entry_bin_fraction). A window
  // lies on the scale ladder up to sqrt f (scales.factor) off the object's scale; k = f^(1/3)
  // leaves at most f^(1/6). 1 = off.
  double entry_grid_scale = 1.063;
  int num_normal_features = 100;  // surface-normal feature points per template
  int num_gradient_features = 100;
  // Feature points keep a minimum distance from each other; it starts at
  // sqrt(#candidate pixels / count) and shrinks by `spacing_shrink` until enough are found,
  // never below min_feature_spacing (px; sqrt 2: no two features are 4-neighbours, so that
  // 100 gradient features fit on the contour of small views).
  double min_feature_spacing = 1.4142135623730951;
  double spacing_shrink = 0.8;
  // Normal features: at least this far (px) from the mask border and from depth edges.
  double normal_min_edge_distance = 2.0;
  // Gradient features: pixels within this distance (px) of the contour, either side.
  double contour_band = 2.0;
  // Gradient features need at least this magnitude first (Sobel on 8-bit channels); when
  // too few pixels have it, weaker contour pixels are taken as well.
  double strong_gradient = 40.0;
  NormalEstimationOptions normals;
  GradientOptions gradients;
  // theta_e of the pre-filter's depth edges: this fraction of the smallest trained object's
  // diameter (mm per pixel step, see DepthEdges).
  double depth_edge_fraction = 0.3;
  // Templates rendered per batch (bounds memory; rendering and features run in parallel).
  int batch_size = 256;

  void Check() const;
};

struct FeaturePoint {
  int16_t x = 0;  // px in the template
  int16_t y = 0;
  uint8_t bin = kInvalidBin;  // quantised orientation 0..7
};

struct NormalFeature : FeaturePoint {
  float depth = 0.0f;      // rendered depth at the point, mm (object at Z_t)
  cv::Vec3b hsv{0, 0, 0};  // HSV of the rendered colour (BgrToHsv convention)
};

struct GridSample {
  float depth = 0.0f;  // mm, 0 when invalid
  uint8_t normal_bin = kInvalidBin;
  bool valid = false;  // inside the mask with a valid normal
  // Scene windows only (never stored): the neighbouring bin when the normal lies close to a
  // bin boundary, probed as well by multi-probe voting; kInvalidBin otherwise.
  uint8_t alt_normal_bin = kInvalidBin;
  // Templates only (stored): the normal's NormalTurn, from which the hash tables' multi-entry
  // finds the templates whose normal lies close to a bin boundary.
  uint8_t normal_turn = 0;
};

struct Template {
  int obj_id = 0;
  int view_index = 0;  // index into TrainingViews(model, ...)
  Viewpoint view;
  // Pose of the template: object centre at (0, 0, Z_t) in the camera frame.
  Rigid3d cam_from_model;
  double z_t = 0.0;  // training distance, mm
  // Where the object's bounding-box centre projects inside the template (px).
  cv::Point2f center;
  // Offset of the template's top-left corner in the full camera image (px).
  cv::Point offset;
  cv::Mat mask;               // CV_8U template_size^2, 255 on the object
  cv::Size size;              // of the template image (px); known also when the mask is not loaded
  int area = 0;               // mask pixels
  cv::Rect mask_box;          // bounding box of the mask in the template
  int depth_edge_count = 0;   // DepthEdges pixels at theta_e
  float median_depth = 0.0f;  // median rendered depth over the mask, mm
  // Owned when trained; views into the file mapping when loaded from a DB (`storage` keeps it
  // alive, shared by every template of the DB).
  SharedArray<NormalFeature> normal_features;
  SharedArray<FeaturePoint> gradient_features;
  SharedArray<GridSample> grid;  // grid_size^2, row-major
  // Training only (never stored; TrainTemplateDb drops them once the tables are filled): the grid
  // sampled at 1 / k and k times its offsets from the template centre
  // (TrainingOptions::entry_grid_scale k); empty when k is 1.
  std::vector<std::vector<GridSample>> scaled_grids;
  std::shared_ptr<const void> storage;

  // Identical content (for round-trip tests).
  bool operator==(const Template& other) const;
};

// One rendered RGB-D template image (what features are extracted from).
struct TemplateImage {
  cv::Mat depth;  // CV_32F mm, 0 off the object
  cv::Mat mask;   // CV_8U
  cv::Mat color;  // CV_8UC3 BGR
};

// Training distance of an object: the smallest distance of its bounding-box centre at which
// the object fits into the template in every one of `views` (with one pixel to spare on each
// side: |fx x / (Z + z)| and |fy y / (Z + z)| <= template_size / 2 - 1 for every vertex
// (x, y, z) = R (v - centre)), so that it fills the template as fully as the views allow
// (about f * diameter / template_size; the ape of LM-O gets 647 mm with the Kinect
// intrinsics and the default views: f * diameter / 108 = 540 mm would cut off the views in
// which it reaches ~60 mm from its bounding-box centre). With no views, the bound for any rotation:
// the sphere around the centre that holds every vertex (radius r) has image radius f r / sqrt(Z^2 -
// r^2) = template_size / 2 - 1 with f = max(fx, fy).
double TrainingDistance(const ObjectModel& model, const Camera& camera, int template_size,
                        const std::vector<Viewpoint>& views = {});
// Radius of the sphere around the bounding-box centre that holds all vertices (mm).
double BoundingRadius(const ObjectModel& model);

// The template pose for a viewpoint: rotation from the viewpoint, the bounding-box centre
// at (0, 0, z_t).
Rigid3d TemplatePose(const ObjectModel& model, const Viewpoint& view, double z_t);

// Extracts a template's content (mask, area, edge count, features, grid) from its rendered
// image. `camera` is the template's crop camera (principal point inside the template).
// theta_e: depth-edge threshold (mm). Fields describing the pose are left to the caller.
void ExtractTemplateFeatures(const TemplateImage& image, const Camera& crop_camera,
                             const TrainingOptions& options, double theta_e, Template* out);

// The grid of `grid_size`^2 sample points over a square window of `window_size` px at
// (x0, y0): point (i, j) is at x0 + (i + 0.5) * window_size / grid_size - 0.5 (rounded).
std::vector<cv::Point> GridPoints(int window_size, int grid_size);
// The same points with their offsets from the window centre ((window_size - 1) / 2) scaled by
// `scale` (rounded; points outside the window are returned as they are, for the caller to skip).
std::vector<cv::Point> ScaledGridPoints(int window_size, int grid_size, double scale);

// Camera of the template crop (principal point moved by the crop offset, which puts it
// within half a pixel of the template centre (size - 1) / 2).
Camera TemplateCamera(const Camera& camera, int template_size, cv::Point* offset = nullptr);

struct TrainingTimes {
  double render_ms = 0.0;
  double features_ms = 0.0;
  // Whether the object's declared symmetries cut its views (ViewpointOptions::use_symmetries
  // and LooksSymmetric); false for an asymmetric object.
  bool views_cut = false;
};

// Whether the object looks the same under its declared symmetries: rendered (colour and mask) at
// `poses` and at each pose times each symmetry (the discrete ones, and turns of 90, 180 and 270
// deg about each continuous axis), the pairs' masks overlap by at least 0.945 (IoU) and their
// colours differ by at most 25 (absolute BGR difference, 0-255, on the common pixels), both
// averaged over the pairs.
// Declared symmetries are geometric (BOP's models_info.json is written for the pose error); a
// label or a coloured part breaks them for a detector that matches colour, and views cut by them
// are then missed.
bool LooksSymmetric(const ObjectModel& model, const Renderer& renderer, int render_model,
                    const Camera& camera, const std::vector<Rigid3d>& poses);
// The views an object is trained from: SampleObjectViewpoints, or every view of
// SampleViewpoints when the object does not look the same under its declared symmetries
// (LooksSymmetric on 8 or 9 of them, evenly spaced, rendered for `camera`'s template crop).
// `views_cut`: whether the symmetries cut them.
std::vector<Viewpoint> TrainingViews(const ObjectModel& model, const Renderer& renderer,
                                     int render_model, const Camera& camera,
                                     const TrainingOptions& options, bool* views_cut = nullptr);

// Renders and extracts all templates of one object (model index `render_model` in
// `renderer`). Parallel with OpenMP. `progress` (if set) is called with the number of
// templates finished since the last call.
std::vector<Template> TrainObjectTemplates(const ObjectModel& model, const Renderer& renderer,
                                           int render_model, const Camera& camera,
                                           const TrainingOptions& options, double theta_e,
                                           const std::function<void(size_t)>& progress = {},
                                           TrainingTimes* times = nullptr);

}  // namespace cascade

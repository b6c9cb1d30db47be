// Hierarchical template pyramid over a regular pose grid and LINE2D matching through it ("Fast
// Hierarchical Template Matching Strategy for Real-Time Pose Estimation of Texture-Less
// Objects"), with flat LINE2D over all templates as the baseline.
//
// Pose grid. A template is a view of one object from a camera at latitude alpha (elevation
// above the model's x-y plane), longitude beta (azimuth from the model's +x axis) and radius r
// (distance of the camera from the object's bounding-box centre), optionally rotated in-plane
// by psi about the optical axis (the 4th dimension); see LookAtRotation in templates.h for
// the rotation convention. Each dimension is a list of values min, min + step, ...:
//   alpha: [latitude_min, latitude_max)  half-open: 0, 3, ..., 87 deg = 30 values; the pole
//          (90 deg), where longitude is degenerate, is left out as in the project's default
//          viewpoints.
//   beta:  [0, 360) deg, cyclic: 0, 5, ..., 355 = 72 values.
//   r:     [radius_min, radius_max] closed: 500, 530, ..., 680 mm = 7 values.
//   psi:   [inplane_min, inplane_max] closed; a single value 0 by default (the paper's grid).
//          Cyclic when the values cover the full circle (max - min + step = 360 deg).
// Level 1 holds every grid point: 30 x 72 x 7 x 1 = 15,120 templates, flattened with psi
// fastest, then r, then beta, then alpha.
//
// Levels. Level k + 1 keeps, per dimension, the points of odd index 1, 3, 5, ... < n_k of
// level k (n_k points), so n_{k+1} = floor(n_k / 2); a dimension with a single point stays as
// it is. Every kept point is the centre of the 3x3x3(x3) cube of level-k points around it,
// index i - 1, i, i + 1 per dimension, and those are its children (27 for three dimensions).
// Neighbouring cubes share their faces (stride 2): this is what reproduces the paper's counts
// -- 15,120 / 1,620 / 126 / 27 / 4 from (30, 72, 7) / (15, 36, 3) / (7, 18, 1) / (3, 9, 1) /
// (1, 4, 1) points in (alpha, beta, r) -- whereas disjoint cubes (stride 3) would give
// 10 x 24 x 2 = 480 at level 2. Borders: a cyclic dimension (beta) wraps, so the last kept
// point of an even n (index n - 1) has the children n - 2, n - 1 and 0; in a non-cyclic one
// (alpha, r, a partial psi range) the cube is cut at the border: the last kept point of an
// even n (alpha 29 of 30) has only the children n - 2 and n - 1, and grid points beyond the
// last kept centre of an odd n never occur (n odd: index n - 1 is the child of n - 2). A
// point of level k + 1 is the same pose (the same template) as its centre child at level k.
//
// Templates. Each grid pose is rendered with the project's Embree renderer and the given
// camera (the Kinect v1 intrinsics by default), the object's bounding-box centre on the
// optical axis at distance r, so it projects to the principal point, the template's anchor.
// Features are 63 colour-gradient orientations (ComputeColorGradients, quantised into 8 bins
// modulo 180 deg) on the silhouette contour, strongest first and spread out (the selection of
// Hinterstoisser et al. 2012), stored as offsets from the anchor; optionally 63 surface-normal
// features inside the silhouette (EstimateNormals on the rendered depth, QuantizeNormal bins)
// as a second modality.
//
// Matching. LINE2D's similarity (Eqs. 2-3): for a template at anchor position c, the mean over
// its features of max_{t in R(c + r)} |cos(ori(O, r) - ori(I, t))|, R a T x T neighbourhood,
// computed as LINEMOD does with response maps: the scene's quantised orientations are spread
// (OR of the bits 1 << bin over the T x T neighbourhood centred on each pixel) and, per
// template orientation, a 256-entry table gives the best |cos| among the bits of a pixel
// (scaled to 0..255). Templates are evaluated at top-left positions on a lattice of
// `window_step` px over the whole image; the score is in [0, 1]. Normal features, when used,
// score cos of the angle between the normal bins' directions (clamped at 0) the same way and
// count as features of the same mean.
//
// Hierarchical search with height L: the level-L templates are evaluated over the whole
// image with the level's spread T_L; per template its best position counts; those at or above
// S_L, best first, at most `num_tracked` of them, are the candidates. At each lower level k
// the children of every candidate are evaluated with T_k at the lattice positions within
// `track_radius` px of the position the parent matched at (children see the object at about
// the same place: their anchor is the same 3D point), and again the best `num_tracked` at or
// above S_k go on. Level 1's evaluated templates at or above S_1 are the result. Height 1 is
// the flat search: every level-1 template over the whole image (MatchExhaustive).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/frame.h"
#include "core/image_ops.h"
#include "core/object_model.h"
#include "core/rigid3.h"

namespace cascade {

class Renderer;

// ---------------------------------------------------------------------------------------
// Options

struct PoseGridOptions {
  double latitude_min = 0.0;                 // rad, inclusive
  double latitude_max = 90.0 * M_PI / 180;   // rad, exclusive (the pole is left out)
  double latitude_step = 3.0 * M_PI / 180;   // rad
  double longitude_step = 5.0 * M_PI / 180;  // rad; longitudes 0, step, ... < 2 pi, cyclic
  double radius_min = 500.0;                 // mm, inclusive
  double radius_max = 680.0;                 // mm, inclusive
  double radius_step = 30.0;                 // mm
  double inplane_min = 0.0;                  // rad, inclusive
  double inplane_max = 0.0;                  // rad, inclusive (min = max: no 4th dimension)
  double inplane_step = 10.0 * M_PI / 180;   // rad

  void Check() const;
};

// Which scene pixels carry a gradient orientation.
enum class EdgeMode : int {
  // The paper's thin edges: Canny edge pixels (Canny on each blurred colour channel, OR-ed)
  // whose colour gradient passes the magnitude threshold (Eqs. 4-5).
  kCanny = 0,
  // LINE2D's thick edges: every pixel whose colour gradient passes the magnitude threshold.
  kThick = 1,
};

struct PyramidFeatureOptions {
  int num_gradient_features = 63;  // per template, on the silhouette contour (the paper: 63)
  // Surface normals as a second modality (needs depth in the scene); off = LINE2D.
  bool use_normals = false;
  int num_normal_features = 63;  // per template, inside the silhouette
  // Normal features keep at least this distance (px) from the silhouette contour.
  double normal_min_contour_distance = 3.0;
  // Feature spacing starts at sqrt(#candidates / count) px and shrinks by this factor until
  // enough are found, never below min_feature_spacing (px).
  double min_feature_spacing = 1.0;
  double spacing_shrink = 0.8;
  // Colour gradients of templates and scene (magnitude threshold, blur).
  GradientOptions gradients;
  NormalEstimationOptions normals;
  EdgeMode edges = EdgeMode::kCanny;
  // Canny hysteresis thresholds on the L2 Sobel magnitude of the blurred 8-bit channels (the
  // units of GradientOptions::magnitude_threshold).
  double canny_low = 20.0;
  double canny_high = 50.0;

  void Check() const;
};

struct PyramidSearchOptions {
  // Pyramid height used by MatchPyramid: 1 = flat LINE2D over all level-1 templates.
  int num_levels = 3;
  // Per level 1, 2, ...: spread neighbourhood T (px) and score threshold S_i (fraction). The
  // paper: T = 7, 11, 15, 15, 15 and S = 80, 75, 60, 50, 50 %. Levels beyond the lists use
  // their last entry.
  std::vector<int> spread = {7, 11, 15, 15, 15};
  std::vector<double> thresholds = {0.80, 0.75, 0.60, 0.50, 0.50};
  // Candidates tracked from one level to the next (the paper: top 4, one object per image).
  int num_tracked = 4;
  // Lattice of template positions (px), as LINEMOD's step T.
  int window_step = 4;
  // Children are evaluated at lattice positions within this distance (px, per axis) of the
  // position their parent matched at.
  int track_radius = 12;
  // At most this many level-1 results are returned (best first).
  int max_results = 100;

  void Check() const;
  int SpreadAt(int level) const;        // level 1-based
  double ThresholdAt(int level) const;  // level 1-based
};

struct PyramidOptions {
  PoseGridOptions grid;
  PyramidFeatureOptions features;
  PyramidSearchOptions search;
  // Levels built (the search may use any height up to this).
  int max_levels = 5;
  // Templates rendered per batch (bounds memory; parallel with OpenMP).
  int batch_size = 256;

  void Check() const;
};

// ---------------------------------------------------------------------------------------
// Pose grid and levels

// Index of a grid point in its level: alpha, beta, r, psi.
using GridIndex = std::array<int, 4>;

struct PyramidLevel {
  std::array<int, 4> dims{};  // points per dimension (alpha, beta, r, psi)
  // Level-1 template id of each point (flattened index of the level, psi fastest).
  std::vector<int> templates;
  // Children of point i at the level below: child_ids[child_offsets[i] ... child_offsets[i+1])
  // are point indices of level k - 1. Empty for level 1.
  std::vector<int> child_offsets;
  std::vector<int> child_ids;

  int size() const { return static_cast<int>(templates.size()); }
};

// The values of each dimension of the grid (alpha, beta, r, psi), rad and mm.
std::array<std::vector<double>, 4> GridValues(const PoseGridOptions& grid);
// Whether dimension d (0..3) wraps around.
bool GridDimensionCyclic(const PoseGridOptions& grid, int d);
// Levels 1..max_levels of the grid (fewer when a level would be empty). levels[0] = level 1.
std::vector<PyramidLevel> BuildPyramidLevels(const PoseGridOptions& grid, int max_levels);

// ---------------------------------------------------------------------------------------
// Templates and the pyramid

struct PyramidFeature {
  int16_t dx = 0;  // px from the template's anchor (the projected bounding-box centre)
  int16_t dy = 0;
  uint8_t bin = 0;       // orientation bin 0..7
  uint8_t modality = 0;  // 0 = colour gradient, 1 = surface normal
};

struct PyramidTemplate {
  int id = 0;             // level-1 index
  GridIndex grid{};       // level-1 grid index
  double latitude = 0.0;  // rad
  double longitude = 0.0;
  double radius = 0.0;   // mm
  double inplane = 0.0;  // rad
  // Object centre on the optical axis at distance `radius`: cam_from_model.
  Rigid3d cam_from_model;
  std::vector<PyramidFeature> features;
  // Bounding box of the features' offsets (min inclusive, max inclusive), px.
  int16_t min_dx = 0, min_dy = 0, max_dx = 0, max_dy = 0;
};

struct TemplatePyramid {
  int obj_id = 0;
  std::string obj_name;
  Eigen::Vector3d model_center = Eigen::Vector3d::Zero();  // bounding-box centre, model frame
  Camera camera;  // the camera the templates were rendered with
  PyramidOptions options;
  std::vector<PyramidTemplate> templates;  // level-1 templates, by id
  std::vector<PyramidLevel> levels;        // levels[0] = level 1
};

// Renders and extracts the templates of every grid pose of `model` (renderer model index
// `render_model`) and builds the levels. Parallel with OpenMP. `progress` (if set) is called
// with the number of templates finished since the last call.
TemplatePyramid BuildTemplatePyramid(const ObjectModel& model, const Renderer& renderer,
                                     int render_model, const Camera& camera,
                                     const PyramidOptions& options,
                                     const std::function<void(size_t)>& progress = {});

// Writes the pyramid as one binary file: 8-byte magic "CSCDPYR\0", format version, payload
// size, the payload (options, camera, object, templates, levels) and its FNV-1a 64 checksum;
// written to a temporary file and renamed. LoadTemplatePyramid refuses a file with another
// magic, version, size or checksum with an InputError that says which.
void SaveTemplatePyramid(const std::filesystem::path& path, const TemplatePyramid& pyramid);
TemplatePyramid LoadTemplatePyramid(const std::filesystem::path& path);
inline constexpr uint32_t kTemplatePyramidVersion = 1;

// ---------------------------------------------------------------------------------------
// Scene and matching

// The frame's quantised orientations (and normal bins) and the spread images for levels
// 1..num_levels, plus the linearised response maps of the level searched over the whole image.
// Build it once per frame and search option set; the frame needs rgb (depth too when the
// pyramid uses normals). The frame's intrinsics should equal the pyramid's camera: templates
// are matched at the scale they were rendered at (the radius dimension covers 500-680 mm).
struct PyramidScene {
  int width = 0, height = 0;
  int window_step = 4;
  Camera camera;
  cv::Mat gradient_bits;  // CV_8U, 1 << bin at edge pixels, 0 elsewhere
  cv::Mat normal_bits;    // CV_8U, empty without normals
  // Per level 1..n: spread bits with that level's T (gradient, normal).
  std::vector<cv::Mat> spread_gradient;
  std::vector<cv::Mat> spread_normal;
  // Linearised response maps of `full_level` (1-based): for modality m, orientation o and
  // lattice phase (i, j), the responses at pixels (y' step + i, x' step + j), row-major over
  // (y', x'); lin_cols x lin_rows lattice positions.
  int full_level = 1;
  int lin_cols = 0, lin_rows = 0;
  std::vector<std::vector<uint8_t>> linear;  // index ((m * 8 + o) * step + i) * step + j
  double compute_ms = 0.0;                   // time to build this scene
};

// Scene features for a search of `search.num_levels` levels (exhaustive: 1 level).
PyramidScene ComputePyramidScene(const RgbdFrame& frame, const TemplatePyramid& pyramid,
                                 const PyramidSearchOptions& search, bool exhaustive = false);

// One matched template: its pose on the grid, where it matched and how well.
struct PyramidMatch {
  int template_id = 0;  // level-1 id, index into TemplatePyramid::templates
  // Image position of the template's anchor, i.e. where the object's bounding-box centre
  // projects (px), and the template's box (top-left at a lattice position; the features'
  // extent, i.e. roughly the silhouette's bounding box).
  cv::Point2i position;
  cv::Rect box;
  double score = 0.0;  // Eq. 3, in [0, 1]
  // The template pose moved to `position`: the object centre at distance r along the ray
  // through the anchor pixel, rotated with the ray so the view relative to it is the
  // template's (an initial pose for refinement).
  Rigid3d cam_from_model;
};

struct PyramidMatchStats {
  std::vector<int> matched_per_level;  // templates evaluated per level, [0] = level 1
  int templates_matched = 0;           // sum over levels
  double scene_ms = 0.0;               // scene features (ComputePyramidScene)
  double match_ms = 0.0;               // template evaluation and candidate tracking
};

// Hierarchical search with height scene's levels (= search.num_levels when the scene was built
// for it). Level-1 results at or above S_1, best first, at most search.max_results.
std::vector<PyramidMatch> MatchPyramid(const TemplatePyramid& pyramid, const PyramidScene& scene,
                                       const PyramidSearchOptions& search,
                                       PyramidMatchStats* stats = nullptr);
// Flat LINE2D: every level-1 template over the whole image with T_1; results at or above S_1,
// best first, at most search.max_results (the best position of each template).
std::vector<PyramidMatch> MatchExhaustive(const TemplatePyramid& pyramid, const PyramidScene& scene,
                                          const PyramidSearchOptions& search,
                                          PyramidMatchStats* stats = nullptr);

// Convenience: scene features and search in one call (the scene time goes into stats).
std::vector<PyramidMatch> MatchPyramid(const TemplatePyramid& pyramid, const RgbdFrame& frame,
                                       const PyramidSearchOptions& search,
                                       PyramidMatchStats* stats = nullptr);
std::vector<PyramidMatch> MatchExhaustive(const TemplatePyramid& pyramid, const RgbdFrame& frame,
                                          const PyramidSearchOptions& search,
                                          PyramidMatchStats* stats = nullptr);

// Score of one template with its top-left at image position (x, y), with the spread bits of
// `level` (1-based) of the scene (no lattice restriction; -1 when a feature falls outside).
double ScoreTemplateAt(const PyramidTemplate& t, const PyramidScene& scene, int level, int x,
                       int y);

// Largest per-dimension index distance between two level-1 templates (cyclic dimensions
// wrap): 0 = the same template, 1 = a single grid step away.
int GridDistance(const TemplatePyramid& pyramid, int template_a, int template_b);

}  // namespace cascade

// RGB-only detection of texture-less objects by edgelet constellations: Hodan et al. 2015,
// Appendix B ("Efficient Texture-less Object Detection for Augmented Reality Guidance"), after the
// Bristol Multi-Object Detector of Damen et al. 2012 (the appendix's [5]).
//
// Edgelets of fixed length are sampled on the image's edges (Canny, or the structured edge
// detector of OpenCV contrib with a model file, §3.2). Constellations of m edgelets are traced
// along a fixed path of angles (§3.1) through a stripe of fixed width (§3.3), the edgelets of a
// stripe retrieved from a Hough-based index of edgelets by line (alpha, r) with lists sorted by
// position (§3.4). A constellation's similarity-invariant descriptor (relative orientations phi_k,
// distance ratios delta_k) is looked up in a codebook of the constellations of views rendered from
// CAD over the view sphere; a match gives object, view and a 2D similarity, hence a box and a
// coarse 6D pose. Hypotheses are verified by the oriented distance transform and suppressed by NMS
// over boxes (§4). Lengths in px are given at the paper's 320x240 and scale with the image
// diagonal.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "chamfer/chamfer.h"
#include "core/camera.h"
#include "core/object_model.h"
#include "core/progress.h"
#include "core/rigid3.h"
#include "templates/templates.h"

namespace cascade {

// The image diagonal the paper's px lengths refer to (320x240).
inline constexpr double kEdgeletReferenceDiagonal = 400.0;
// Edgelets per constellation the fixed path allows at most.
inline constexpr int kMaxConstellation = 8;

// Px lengths of the options are at 320x240; an image of diagonal D uses them times this.
double EdgeletImageScale(const cv::Size& image);

// ---------------------------------------------------------------------------------------
// Edges and edgelets (§3.1, §3.2)

struct Edgelet {
  cv::Point2f mid;  // px, image coordinates
  float angle = 0;  // rad in [0, pi): the direction of the edge
};

struct EdgeletOptions {
  // Canny (MOD v1.2: thresholds 0.05 and 0.2 of the normalised gradient; here on the Sobel
  // magnitude of 8-bit colour channels, as the inspection's scene edges).
  SceneEdgeOptions canny;
  // The structured edge detector (Dollar & Zitnick 2013) when a model file is given (OpenCV
  // contrib's format, .yml.gz; Debian ships none): edge probability, non-maximum suppression,
  // threshold (the paper: 0.05).
  std::string structured_model;
  double structured_threshold = 0.05;
  double length = 8.0;  // px at 320x240 (the paper's edgelet length)
  // An edgelet needs this fraction of its length in edge pixels of one orientation (+-1 of the 8
  // bins of SceneEdgeOptions) and a straight fit: rms distance from its line at most max_rms px.
  double min_support = 0.6;
  double max_rms = 1.0;     // px at 320x240
  int max_edgelets = 6000;  // per image; more edge pixels than this covers are left out

  void Check() const;
};

// Oriented edge pixels: the input of the edgelet sampler (scene edges or a rendered view's).
struct OrientedEdges {
  cv::Mat edges;        // CV_8U, 255 on edge pixels
  cv::Mat orientation;  // CV_8U, 0 .. kChamferOrientations - 1 on edge pixels (gradient mod pi)
};

// Samples edgelets of `length` px along the edge pixels in raster order: each unconsumed pixel
// seeds one, from the pixels of a similar orientation within length / 2, kept when they are
// enough and straight; their pixels are then consumed. The result is in raster order of seeds
// (about sorted by y, then x, which keeps the Hough lists nearly sorted, §3.4).
std::vector<Edgelet> SampleEdgelets(const OrientedEdges& edges, double length, double min_support,
                                    double max_rms, int max_edgelets);

// The edges of a colour image (CV_8UC3, BGR) and their truncated oriented distance transform
// (for the verification), Canny or structured edges as `options` say.
struct EdgeletImage {
  OrientedEdges edges;
  OrientedDistance distance;  // over the whole image
  std::vector<Edgelet> edgelets;
  double scale = 1.0;  // EdgeletImageScale of the image
};
EdgeletImage ExtractEdgeletImage(const cv::Mat& bgr, const EdgeletOptions& options,
                                 double truncation);

// ---------------------------------------------------------------------------------------
// The Hough-based index (§3.4) and the tracing section (§3.3)

// Edgelets by line: column alpha_i (the direction of the lines' normal, alpha_step apart over
// [0, pi)) holds every edgelet once, in the bin r = n_i . p (r_step wide), lists sorted by the
// signed position d = t_i . p along the line (insertion sort: the input is about sorted).
class HoughIndex {
 public:
  HoughIndex(const std::vector<Edgelet>& edgelets, const cv::Size& image, double alpha_step,
             double r_step);

  // The edgelets whose midpoint q lies in the stripe from `from` in `direction` (rad, image
  // coordinates): |n . (q - from)| <= half_width and min_distance <= u . (q - from) <=
  // max_distance, with u the direction; appended to `out` as (distance along, index).
  void Stripe(const cv::Point2f& from, double direction, double half_width, double min_distance,
              double max_distance, std::vector<std::pair<float, int>>* out) const;

  int columns() const { return columns_; }
  long long entries() const { return static_cast<long long>(position_.size()); }

 private:
  const std::vector<Edgelet>* edgelets_;
  int columns_ = 0, rows_ = 0;
  double alpha_step_ = 0, r_step_ = 0, r_min_ = 0;
  std::vector<uint32_t> start_;  // per (column, row) bin: first entry; columns_ * rows_ + 1
  std::vector<float> position_;  // d of each entry
  std::vector<int> index_;       // edgelet of each entry
};

// The same stripe by testing every edgelet (the original method's exhaustive search).
void StripeExhaustive(const std::vector<Edgelet>& edgelets, const cv::Point2f& from,
                      double direction, double half_width, double min_distance, double max_distance,
                      std::vector<std::pair<float, int>>* out);

struct TracingOptions {
  // The fixed path Theta = (theta_0, ..., theta_{m-2}) (rad; MOD v1.2's, as in the paper's §4):
  // theta_0 relative to the first edgelet's direction (both senses are traced), theta_j relative
  // to the direction of the step before.
  std::vector<double> path = {-0.807, -2.173, 2.868, 2.737};
  double stripe_width = 9.0;             // px at 320x240 (4 px each side of the ray)
  double min_distance = 5.0;             // px at 320x240, between consecutive edgelets
  double max_distance = 150.0;           // px at 320x240
  double alpha_step = 0.5 * M_PI / 180;  // rad, Hough column width (360 columns)
  double r_step = 1.0;                   // px at 320x240, Hough row height
  // Each step bounces on one of the `bounce` closest edgelets in the stripe. Training enumerates
  // every choice (bounce^(m-1) per start); detection picks `detect_bounce` closest and, per
  // start and sense, traces `traces` random choices (the paper: k = 5, one picked at random).
  int bounce = 2;
  int detect_bounce = 2;
  int traces = 4;
  bool hough = true;  // false: the exhaustive search (for comparison)

  int Size() const { return static_cast<int>(path.size()) + 1; }  // m
  void Check() const;
};

// A traced constellation: the edgelet indices, in path order.
struct Constellation {
  std::array<int, kMaxConstellation> index{};
  int size = 0;
};

// Summary of a tracing run.
struct TracingSummary {
  long long starts = 0;          // (edgelet, sense) pairs tried
  long long stripe_queries = 0;  // stripe searches
  long long constellations = 0;  // complete constellations
  double ms = 0.0;
};

// Every constellation of the path from every edgelet (both senses), enumerating the `bounce`
// closest at each step (training), or `traces` random choices among the `detect_bounce` closest
// (detection, seeded). `scale`: EdgeletImageScale.
std::vector<Constellation> TraceConstellations(const std::vector<Edgelet>& edgelets,
                                               const cv::Size& image, double scale,
                                               const TracingOptions& options, bool enumerate,
                                               uint64_t seed, TracingSummary* summary = nullptr);

// The descriptor f(C) = (phi_1..phi_{m-1}, delta_1..delta_{m-2}) quantised into one key.
struct DescriptorOptions {
  int phi_bins = 8;             // over [0, pi)
  double delta_log_step = 0.4;  // ln(delta) bin width
  double delta_log_max = 2.0;   // |ln(delta)| clamped here

  void Check() const;
};
uint64_t ConstellationKey(const std::vector<Edgelet>& edgelets, const Constellation& c,
                          const DescriptorOptions& options);

// ---------------------------------------------------------------------------------------
// The codebook (training from CAD)

// One codebook entry: a constellation of one view, its midpoints relative to the view's anchor
// (the projection of the model origin), from which a matched constellation gives the similarity.
struct CodebookEntry {
  uint16_t object = 0;                               // index into EdgeletCodebook::objects
  uint16_t view = 0;                                 // index into the object's views
  std::array<int16_t, 2 * kMaxConstellation> mid{};  // x, y per edgelet, px * 4 (quarter px)
};

// A colour as OpenCV's 8-bit HSV (hue 0-179).
struct HsvColor {
  uint8_t h = 0, s = 0, v = 0;
};

struct EdgeletView {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // cam_from_model, model on the axis
  double distance = 0.0;          // mm, the model origin's camera z (one per training size)
  std::vector<EdgePoint> points;  // verification points (relative to the anchor)
  // Points inside the silhouette away from every model edge (relative to the anchor): where a
  // texture-less object shows no edge, and clutter does.
  std::vector<EdgePoint> interior;
  std::vector<HsvColor> interior_color;  // the model's colour (albedo) at each interior point
  int edgelets = 0;
};

struct EdgeletObject {
  int obj_id = 0;
  double diameter = 0.0;           // mm
  std::vector<EdgeletView> views;  // every direction at each training size, size slowest
};

struct EdgeletTrainOptions {
  // View directions over the sphere; the in-plane rotation is the similarity's, so one per
  // direction (inplane range 0).
  ViewpointOptions views = DefaultViews();
  // The diameter's projections at training (px at 640x480): every view direction once per size,
  // since edgelets of a fixed length sample a small and a large view differently.
  std::vector<double> object_sizes = {100.0, 260.0};
  ChamferTemplateOptions view_edges = DefaultViewEdges();  // silhouette, creases, depth jumps
  EdgeletOptions edgelets;
  TracingOptions tracing;
  DescriptorOptions descriptor;
  int verify_points = 150;       // per view
  int interior_points = 100;     // per view, at least interior_margin px from the model's edges
  double interior_margin = 3.0;  // px at 320x240
  // Keys with more entries than this are dropped (they match everywhere: near-parallel lines).
  int max_bucket = 4000;

  static ViewpointOptions DefaultViews();
  static ChamferTemplateOptions DefaultViewEdges();
  void Check() const;
};

struct EdgeletCodebook {
  Camera camera;  // the training camera
  EdgeletTrainOptions options;
  std::vector<EdgeletObject> objects;
  // The table: keys ascending, entries of keys[i] at entries[offsets[i] .. offsets[i + 1]).
  std::vector<uint64_t> keys;
  std::vector<uint32_t> offsets;
  std::vector<CodebookEntry> entries;

  // The entries of `key` as [begin, end) indices into entries (empty when absent).
  std::pair<uint32_t, uint32_t> Lookup(uint64_t key) const;
  const EdgeletObject* FindObject(int obj_id) const;
};

struct EdgeletTrainSummary {
  int views = 0;
  long long edgelets = 0;
  long long constellations = 0;
  long long entries = 0;
  long long keys = 0;
  long long dropped_keys = 0;  // over max_bucket
  double ms = 0.0;
};

// Renders every view of every model with the Embree renderer, samples its edgelets and traces
// its constellations. Deterministic.
EdgeletCodebook TrainEdgeletCodebook(const std::vector<ObjectModel>& models, const Camera& camera,
                                     const EdgeletTrainOptions& options,
                                     EdgeletTrainSummary* summary = nullptr,
                                     ProgressBar* progress = nullptr);

// The codebook file (magic CSCEDGEL): written atomically; the reader checks the container
// (magic, version, checksum) and every index.
void WriteEdgeletCodebook(const std::filesystem::path& path, const EdgeletCodebook& codebook);
EdgeletCodebook ReadEdgeletCodebook(const std::filesystem::path& path);

// ---------------------------------------------------------------------------------------
// Detection (§3.1, §4)

struct EdgeletDetectOptions {
  // Hypotheses of one (object, view) within cluster_cell px (at 320x240) of anchor, cluster_scale
  // in ln(scale) and cluster_angle in rotation vote together. The max_screened places of most
  // votes are screened by their point score and colour agreement at the mean similarity, and the
  // max_verified best of those verified.
  double cluster_cell = 6.0;
  double cluster_scale = 0.15;
  double cluster_angle = 15.0 * M_PI / 180;
  int max_screened = 8000;
  int max_verified = 600;
  int min_votes = 2;
  // Verification: the view's points moved by the similarity, each scored 1 - d / tolerance on the
  // distance transform of its orientation (+-1 bin), 0 beyond; the score is their mean.
  double tolerance = 2.0;  // px at 320x240
  // Rounds of the local search of each verified hypothesis (position, rotation, scale).
  int refine_rounds = 12;
  // The score: the mean point score times (1 - clutter_weight x the fraction of the interior
  // points with a scene edge within the tolerance).
  double clutter_weight = 0.5;
  // And times (1 - colour_weight x the fraction of interior points whose image colour disagrees
  // with the model's: hue within colour_hue_tolerance where the model is saturated, unsaturated
  // where it is not; the cascade's test V on the RGB).
  double colour_weight = 0.5;
  double colour_hue_tolerance = 20.0 * M_PI / 180;  // rad
  double min_score = 0.5;                           // detections below are dropped
  double nms_iou = 0.5;  // boxes of one object overlapping more are suppressed
  // Boxes of different objects overlapping more than this: the lower score is suppressed.
  double nms_iou_objects = 0.8;
  double min_scale = 0.25, max_scale = 4.0;  // of the training size
  int max_detections = 0;                    // 0 = all
  std::vector<int> objects;                  // obj_ids (empty = all in the codebook)
  uint64_t seed = 0;

  void Check() const;
};

struct EdgeletDetection {
  int obj_id = 0;
  int view = 0;
  double score = 0.0;     // verification, [0, 1]
  double coverage = 0.0;  // mean point score of the view's edge points
  double clutter = 0.0;   // fraction of the interior points on scene edges
  double colour = 0.0;    // fraction of the interior points whose colour agrees
  int votes = 0;
  cv::Rect bbox;           // px
  cv::Point2f anchor;      // where the model origin projects
  double scale = 1.0;      // of the training size
  double rotation = 0.0;   // rad, in-plane (image coordinates)
  Rigid3d cam_from_model;  // coarse: the view turned in-plane, at training distance / scale
};

struct EdgeletSummary {
  int edgelets = 0;
  TracingSummary tracing;
  long long matches = 0;     // constellations found in the codebook
  long long hypotheses = 0;  // codebook entries they gave
  long long clusters = 0;
  long long verified = 0;
  long long passed = 0;  // score >= min_score
  long long detections = 0;
  double edges_ms = 0, trace_ms = 0, vote_ms = 0, verify_ms = 0, nms_ms = 0, total_ms = 0;
};

// Detects the codebook's objects in a colour image (CV_8UC3, BGR) seen by `camera` (for the
// coarse pose; any size). Detections best first.
std::vector<EdgeletDetection> DetectEdgelets(const EdgeletCodebook& codebook, const cv::Mat& bgr,
                                             const Camera& camera,
                                             const EdgeletDetectOptions& options,
                                             EdgeletSummary* summary = nullptr);

// The coarse pose of a similarity hypothesis: view rotation turned in-plane by `rotation`, turned
// with the viewing ray through `anchor`, at distance / scale.
// Draws the matched view's edge points under a detection's similarity (its contour and creases)
// into `bgr` (overlays).
void DrawEdgeletContour(cv::Mat& bgr, const EdgeletCodebook& codebook, const EdgeletDetection& d,
                        const cv::Scalar& color);

// `object` indexes codebook.objects; the distance follows the focal lengths of both cameras.
Rigid3d EdgeletPose(const EdgeletCodebook& codebook, int object, int view,
                    const cv::Point2f& anchor, double scale, double rotation, const Camera& camera);

}  // namespace cascade

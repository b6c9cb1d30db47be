// Evaluation of 6D pose estimates on BOP-style datasets (Hodan et al. 2015, Sec. V-A, and the
// BOP'19 challenge): pose errors, matching of estimates to ground truth, recognition rate versus
// k_m, BOP recalls and AR, false detections and reports. The batch runner behind `cascade eval`
// (detection on a whole split, then this evaluation) is in src/app.
//
// Errors (lengths in mm, angles in radians; the CSV and report columns named *_deg hold degrees):
// - ADD: mean distance between the model points under the estimated and the true pose.
// - ADI: mean distance from each point under the true pose to the closest point under the estimated
//   pose (for objects with declared symmetries, as the paper does for its symmetric objects). "Pose
//   error" below is ADI for symmetric objects and ADD otherwise.
// - MSSD / MSPD: maximum 3D / 2D (projected, px) point distance, minimised over the object's
//   symmetries (ObjectModel::symmetries, the BOP expansion).
// - VSD: visible surface discrepancy at each tolerance tau, from depth renders of the model at both
//   poses and the scene depth, with BOP'19 visibility masks.
//
// Matching (as in the paper and the BOP toolkit): for a target (image, object, inst_count n) the n
// best-scoring estimates of that object are taken, best first, and each is matched to the not yet
// matched ground-truth instance of the object with the lowest error. The matching is done per error
// type and does not depend on the threshold (the BOP toolkit matches per threshold; the two agree
// unless an estimate's closest instance is above the threshold while a later estimate would have
// matched it). A target instance without an estimate counts as an error of infinity.
//
// Recognition rate at k_m: the fraction of target instances whose pose error is below k_m *
// diameter (the paper writes <=; the difference is of measure zero). Per object, and on average
// over objects (the paper's Table I averages over objects).
//
// False detections: every detection the detector returns for an image (after its score threshold)
// is matched, best score first, to the not yet matched ground-truth instance of its object with the
// lowest pose error. It is a true positive when that error is below false_positive_km * diameter,
// otherwise (no instance of its object in the image, every instance already taken, or all too far)
// a false positive. Precision = TP / (TP + FP).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/frame.h"
#include "core/object_model.h"
#include "core/rigid3.h"
#include "io/io.h"

namespace cascade {

class Renderer;

struct EvalOptions {
  // Recognition rate thresholds k_m (fractions of the diameter) and the one shown as the paper's
  // Table I.
  std::vector<double> km = {0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50};
  double km_highlight = 0.10;
  // Model points used by ADD, ADI, MSSD and MSPD: the mesh vertices, subsampled with a fixed stride
  // to at most this many (the BOP toolkit uses decimated models).
  int max_model_points = 8000;
  // VSD (BOP'19): misalignment tolerances tau (mm), visibility tolerance delta (mm) and the
  // correctness thresholds on the VSD error.
  std::vector<double> vsd_taus = {5, 10, 15, 20, 25, 30, 35, 40, 45, 50};
  double vsd_delta = 15.0;
  std::vector<double> vsd_thresholds = {0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50};
  bool compute_vsd = true;  // needs the scene depth and two renders per pair
  // MSSD thresholds (fractions of the diameter) and MSPD thresholds (px at 640 px image width;
  // scaled by width / 640).
  std::vector<double> mssd_thresholds = {0.05, 0.10, 0.15, 0.20, 0.25,
                                         0.30, 0.35, 0.40, 0.45, 0.50};
  std::vector<double> mspd_thresholds = {5, 10, 15, 20, 25, 30, 35, 40, 45, 50};
  // A detection farther than this fraction of the diameter (pose error) from every instance of its
  // object is a false positive.
  double false_positive_km = 0.10;

  // Throws InputError naming the bad field.
  void Check() const;
};

// --------------------------------------------------------------------------------------- Pose
// errors

// An object prepared for error computation: subsampled points, symmetries and a uniform grid over
// the points for closest-point queries.
class EvalModel {
 public:
  EvalModel(const ObjectModel& model, int max_points);
  ~EvalModel();
  EvalModel(EvalModel&&) noexcept;
  EvalModel& operator=(EvalModel&&) noexcept;

  int id() const { return id_; }
  double diameter() const { return diameter_; }
  bool symmetric() const { return symmetric_; }
  const std::vector<Eigen::Vector3d>& points() const { return points_; }
  // model_from_model symmetry transforms, identity first.
  const std::vector<Rigid3d>& symmetries() const { return symmetries_; }
  // Distance from `query` (model frame, mm) to the closest of points() (exact).
  double ClosestPointDistance(const Eigen::Vector3d& query) const;

 private:
  struct Grid;
  int id_ = 0;
  double diameter_ = 0.0;
  bool symmetric_ = false;
  std::vector<Eigen::Vector3d> points_;
  std::vector<Rigid3d> symmetries_;
  std::unique_ptr<Grid> grid_;
};

double AddError(const EvalModel& model, const Rigid3d& estimate, const Rigid3d& truth);
double AdiError(const EvalModel& model, const Rigid3d& estimate, const Rigid3d& truth);
// The paper's error: ADI for symmetric objects, ADD otherwise.
double PoseError(const EvalModel& model, const Rigid3d& estimate, const Rigid3d& truth);
double MssdError(const EvalModel& model, const Rigid3d& estimate, const Rigid3d& truth);
double MspdError(const EvalModel& model, const Rigid3d& estimate, const Rigid3d& truth,
                 const Camera& camera);

// Rotation error (rad) and translation error (mm) to the symmetric copy of the true pose (truth * S
// over the model's symmetries) closest in rotation; for an asymmetric object the plain angle of R_e
// R_t^T and |t_e - t_t|.
struct RtError {
  double rotation = 0.0;     // rad
  double translation = 0.0;  // mm
};
RtError RotationTranslationError(const EvalModel& model, const Rigid3d& estimate,
                                 const Rigid3d& truth);

// VSD at each of options.vsd_taus. `render_index`: the model in `renderer` (`model` bounds the
// rendered region); `scene_depth`: CV_32F mm of the camera's size (0 = unknown). Distances are
// along the viewing rays (the BOP toolkit's distance images); visibility: a model pixel is visible
// when its distance is at most delta behind the scene or the scene is unknown there, and an
// estimate pixel also where the true pose's object is visible (BOP'19 mode). 1 when neither pose is
// visible.
std::vector<double> VsdErrors(const Renderer& renderer, int render_index, const EvalModel& model,
                              const Rigid3d& estimate, const Rigid3d& truth,
                              const cv::Mat& scene_depth, const Camera& camera,
                              const EvalOptions& options);

// The evaluated objects and the renderer VSD uses.
class EvalModelSet {
 public:
  EvalModelSet(const std::vector<ObjectModel>& models, const EvalOptions& options);
  ~EvalModelSet();
  // nullptr when obj_id is not in the set.
  const EvalModel* Find(int obj_id) const;
  int RenderIndex(int obj_id) const;
  const Renderer& renderer() const { return *renderer_; }

 private:
  std::vector<EvalModel> models_;
  std::vector<int> render_index_;
  std::unique_ptr<Renderer> renderer_;
};

// --------------------------------------------------------------------------------------- Matching
// and per-image evaluation

// errors[e][g]: error of estimate e (best score first) to ground truth g. Each estimate in turn
// takes the unmatched ground truth with the lowest error; entries above max_error never match.
// Returns the ground-truth index per estimate (-1: none).
std::vector<int> GreedyMatch(const std::vector<std::vector<double>>& errors,
                             double max_error = std::numeric_limits<double>::infinity());

inline constexpr double kNoError = std::numeric_limits<double>::infinity();

// One target instance (a row of errors.csv). Errors of an undetected instance are kNoError (empty
// in the CSV).
struct TargetRecord {
  int scene_id = 0;
  int im_id = 0;
  int obj_id = 0;
  int instance = 0;           // 0 .. inst_count-1, best estimate first
  int gt_index = -1;          // index into the image's scene_gt.json list (pose-error matching)
  double visib_fract = -1.0;  // of that instance (-1 unknown)
  double diameter = 0.0;      // mm
  int image_width = 640;      // px, for the MSPD thresholds
  bool symmetric = false;     // pose_error is ADI (else ADD)
  bool detected = false;
  double score = 0.0;
  double pose_error = kNoError;         // mm, ADD or ADI
  double rotation_error = kNoError;     // rad
  double translation_error = kNoError;  // mm
  double mssd = kNoError;               // mm
  double mspd = kNoError;               // px
  std::vector<double> vsd;              // per tau; empty when not computed
  std::string failure;                  // why the image could not be evaluated
};

// One output detection of an image, judged as a true or a false positive (within
// false_positive_km x diameter of an instance of its object not taken by a better one).
struct ScoredDetection {
  int scene_id = 0;
  int im_id = 0;
  int obj_id = 0;
  double score = 0.0;
  bool true_positive = false;
  // The parts of its score named in ScoredParts() (from PoseEstimate::score_parts), NaN where the
  // detector gave none; written after true_positive in detections.csv.
  std::vector<double> parts;
};
// The score parts detections.csv has a column for, in order.
inline const std::vector<std::string>& ScoredParts() {
  static const std::vector<std::string> names = {
      "verify",     "agreement", "depth",           "normals",     "colour",
      "silhouette", "visible",   "violation_share", "penetration", "polished"};
  return names;
}

struct ImageEvaluation {
  std::vector<TargetRecord> targets;
  std::vector<ScoredDetection> scored;  // every estimate, best first
  int detections = 0;
  int true_positives = 0;
  int false_positives = 0;
};

// Evaluates the estimates of one image (any objects, any order) against its ground truth.
// `targets`: the image's targets; gt_info may be empty; `scene_depth` (CV_32F mm) may be empty,
// then VSD is not computed. Targets whose object is not in `models` are skipped.
ImageEvaluation EvaluateImage(const std::vector<Target>& targets, const std::vector<GtInstance>& gt,
                              const std::vector<GtInfo>& gt_info,
                              const std::vector<PoseEstimate>& estimates,
                              const cv::Mat& scene_depth, const Camera& camera,
                              const EvalModelSet& models, const EvalOptions& options);

// --------------------------------------------------------------------------------------- Misses

// Why a target was missed (`cascade eval --explain`), judged from the verified candidates of its
// image at their initial poses (before the NMS, refinement and the final verification):
// none of its object lies within near_fraction x diameter of it (translation, modulo the
// symmetries); candidates are near but none is turned less than max_rotation from it; the right
// ones all score below min_score (detect.min_score); the best-scoring candidate near it is a
// wrong one; else the right candidate was there and best, and the NMS (a larger view below the
// threshold, by default), refinement or the final score lost it.
enum class MissCause { kNoCandidate, kWrongRotation, kBelowThreshold, kNotBest, kLater };
inline constexpr int kNumMissCauses = 5;
// "no candidate", "wrong rotation", "below threshold", "not best", "lost after verification"
// (in the NMS, the refinement or the final verification); none holds a comma (misses.csv).
std::string ToString(MissCause cause);

struct CandidatePose {
  int obj_id = 0;
  double score = 0.0;  // m / 4
  Rigid3d cam_from_model;
};

struct MissOptions {
  double near_fraction = 0.25;            // of the diameter
  double max_rotation = 15 * M_PI / 180;  // rad
  double min_score = 0.8;                 // detect.min_score
};

// A missed target and why (misses.csv).
struct MissRecord {
  int scene_id = 0;
  int im_id = 0;
  int obj_id = 0;
  int gt_index = -1;
  double visib_fract = -1.0;
  MissCause cause = MissCause::kNoCandidate;
};
// Appends rows to misses.csv (scene_id, im_id, obj_id, gt_index, visib_fract, cause), with the
// header when the file is new.
void AppendMissesCsv(const std::filesystem::path& path, const std::vector<MissRecord>& rows);

// `candidates`: the image's verified candidates (any objects; those of other objects are ignored).
MissCause ExplainMiss(const EvalModel& model, const Rigid3d& truth,
                      const std::vector<CandidatePose>& candidates, const MissOptions& options);

// --------------------------------------------------------------------------------------- Scores

struct RecognitionRow {
  int obj_id = 0;  // 0 for the average row
  int targets = 0;
  std::vector<int> correct;  // per k_m
  std::vector<double> rate;  // per k_m, [0, 1]
};

struct RecognitionTable {
  std::vector<double> km;
  std::vector<RecognitionRow> objects;  // ascending obj_id
  // Mean of the per-object rates (the paper's "Average"), and the pooled rate over all target
  // instances.
  std::vector<double> average;
  RecognitionRow pooled;

  // Index of k into km (nearest); -1 when km is empty.
  int KmIndex(double k) const;
};

RecognitionTable ComputeRecognition(const std::vector<TargetRecord>& records,
                                    const std::vector<double>& km);

struct BopScores {
  // NaN when not available (VSD without depth).
  double recall_vsd = 0.0;
  double recall_mssd = 0.0;
  double recall_mspd = 0.0;
  double ar = 0.0;  // mean of the three recalls (NaN when one is NaN)
  int targets = 0;
};

BopScores ComputeBopScores(const std::vector<TargetRecord>& records, const EvalOptions& options);

// --------------------------------------------------------------------------------------- Per-image
// records (timing.csv) and CSV files

struct ImageRecord {
  int scene_id = 0;
  int im_id = 0;
  bool ok = true;  // false: the image failed (see errors.csv)
  int targets = 0;
  int detections = 0;
  int true_positives = 0;
  int false_positives = 0;
  int scales = 0;
  long long windows = 0, after_prefilter = 0, after_depth_gate = 0, candidates = 0, verified = 0,
            after_nms = 0;
  double load_ms = 0, features_ms = 0, prefilter_ms = 0, hashing_ms = 0, verify_ms = 0, nms_ms = 0,
         refine_ms = 0, detect_ms = 0, eval_ms = 0;
};

// errors.csv: a header then one row per target instance; `taus` names the VSD columns. Append
// writes the header when the file is new and flushes.
void AppendErrorsCsv(const std::filesystem::path& path, const std::vector<TargetRecord>& rows,
                     const std::vector<double>& taus);
std::vector<TargetRecord> ReadErrorsCsv(const std::filesystem::path& path);
void AppendTimingCsv(const std::filesystem::path& path, const std::vector<ImageRecord>& rows);
std::vector<ImageRecord> ReadTimingCsv(const std::filesystem::path& path);

// detections.csv: scene_id,im_id,obj_id,score,true_positive (0/1); Append writes the header when
// the file is new and flushes.
void AppendScoredCsv(const std::filesystem::path& path, const std::vector<ScoredDetection>& rows);
std::vector<ScoredDetection> ReadScoredCsv(const std::filesystem::path& path);

// --------------------------------------------------------------------------------------- Reports

// The precision-recall curve of the detections' scores: one point per distinct score, highest
// first (precision = true / all detections at or above it, recall = true / `instances`, at most
// 1: a true detection may match an annotated instance that is not a target, e.g. one too
// occluded).
struct PrecisionRecallPoint {
  double threshold = 0.0;
  double precision = 0.0;
  double recall = 0.0;
};
std::vector<PrecisionRecallPoint> PrecisionRecall(std::vector<ScoredDetection> detections,
                                                  int instances);
// The curve as a PNG: recall on x, precision on y, the detector's threshold `threshold` marked.
cv::Mat DrawPrecisionRecallPlot(const std::vector<PrecisionRecallPoint>& curve, double threshold);

// One count of a loaded-objects study: time per frame and recall with `objects` objects'
// templates loaded.
struct ScalingPoint {
  int objects = 0;
  size_t templates = 0;
  double mean_ms = 0.0;
  double recall = 0.0;  // [0, 1]
};
// scaling.png: time per frame (left axis, ms) and recall (right axis, %) against the number of
// objects loaded, with the time relative to the fewest objects' at each point.
cv::Mat DrawScalingPlot(const std::vector<ScalingPoint>& points, double km);

// recognition.csv: obj_id (0 = average of objects, -1 = pooled), targets, one column per k_m (rate
// in %).
void WriteRecognitionCsv(const std::filesystem::path& path, const RecognitionTable& table);
// A Markdown table (objects x k_m, the highlighted k_m first and in bold) and the Table I style
// column at km_highlight; `names` maps obj_id to a display name (optional).
std::string RecognitionMarkdown(const RecognitionTable& table, double km_highlight,
                                const std::map<int, std::string>& names = {});
// Fig. 6 (top) style plot: recognition rate (%) against k_m, one curve per object and the average
// (thick, dashed), with axes, grid and a legend. BGR, CV_8UC3.
cv::Mat DrawRecognitionPlot(const RecognitionTable& table,
                            const std::map<int, std::string>& names = {});

// ------------------------------------------------------------------------------ 2D detection

// The 2D detection metrics: COCO-style AP (the BOP 2D detection task) and the detection rate
// against false positives per image (DR/FPPI, Damen et al. 2012). Boxes are px (x, y, width,
// height), as BOP's bbox_visib.
//
// Matching, per IoU threshold, image and object (as pycocotools): detections best score first
// (ties in input order) each take the not yet matched ground-truth box of their object with the
// highest IoU >= the threshold, a non-ignored box before an ignored one. An instance is ignored
// when its visib_fract is below min_visib_fract or its bbox_visib is empty: a detection matched to
// it is neither true nor false and is left out. Every instance takes one detection only: a second
// one on it (a duplicate) is false.

struct GtBox2d {
  int im_key = 0;  // any integer naming the image, e.g. scene_id * 100000 + im_id
  int obj_id = 0;
  cv::Rect bbox_visib;
  double visib_fract = 1.0;
};

struct Detection2d {
  int im_key = 0;
  int obj_id = 0;
  double score = 0.0;
  cv::Rect bbox;
};

struct Detection2dOptions {
  double iou = 0.5;  // the DR/FPPI match threshold (AP uses 0.50:0.05:0.95)
  double min_visib_fract = 0.5;

  // Throws InputError naming the bad field.
  void Check() const;
};

struct DrFppiPoint {
  double threshold = 0.0;
  double detection_rate = 0.0;  // true detections / non-ignored instances, [0, 1]
  double fppi = 0.0;            // false detections / images
};

// The DR/FPPI curve at options.iou: one point per distinct score, highest first (the detections at
// or above it). `num_images` (>= 1): the evaluated images, with or without instances.
std::vector<DrFppiPoint> DrFppiCurve(const std::vector<GtBox2d>& gts,
                                     const std::vector<Detection2d>& detections, int num_images,
                                     const Detection2dOptions& options);
// One curve per obj_id of `gts` or `detections`, from that object's instances and false detections
// only (still divided by all `num_images`).
std::map<int, std::vector<DrFppiPoint>> DrFppiCurvesPerObject(
    const std::vector<GtBox2d>& gts, const std::vector<Detection2d>& detections, int num_images,
    const Detection2dOptions& options);
// The best detection rate among the points with fppi <= `fppi`; 0 when there are none.
double DetectionRateAtFppi(const std::vector<DrFppiPoint>& curve, double fppi);

// NaN where no object has a non-ignored instance.
struct Ap2d {
  double ap = 0.0;  // mean over IoU 0.50:0.05:0.95 and over objects
  double ap50 = 0.0;
  double ap75 = 0.0;
  std::map<int, double> per_object;  // mean over the IoU thresholds; objects with an instance
};

// COCO AP (pycocotools' bbox evaluation, without its area ranges and its cap of 100 detections per
// image): per IoU threshold and object, the precision made non-increasing and sampled at recalls
// 0:0.01:1 (0 beyond the highest recall), averaged; then the mean over the objects with a
// non-ignored instance. options.iou is not used.
Ap2d AveragePrecisionCoco(const std::vector<GtBox2d>& gts,
                          const std::vector<Detection2d>& detections,
                          const Detection2dOptions& options);

// dr_fppi.csv: obj_id (0 = all objects),threshold,detection_rate,fppi; the per-object curves
// (ascending obj_id) then the overall one.
void WriteDrFppiCsv(const std::filesystem::path& path, const std::vector<DrFppiPoint>& overall,
                    const std::map<int, std::vector<DrFppiPoint>>& per_object);
// Detection rate against FPPI (log axis, 0.01 to 10: lower FPPI drawn at 0.01, curves cut at 10),
// one curve per object and the overall one (thick), with axes, grid and a legend. BGR, CV_8UC3.
cv::Mat DrawDrFppiPlot(const std::vector<DrFppiPoint>& overall,
                       const std::map<int, std::vector<DrFppiPoint>>& per_object,
                       const std::map<int, std::string>& names = {});

}  // namespace cascade

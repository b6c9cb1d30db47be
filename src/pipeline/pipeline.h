// The detector (Hodan et al. 2015, Fig. 2): a frame goes through named stages, each a function
// with typed input and output: prepare the scene -> scan windows -> pre-filter -> gate and vote
// -> verify -> NMS and initial pose -> refine -> final verification and NMS across objects. The
// template pyramid can replace the window scan and the vote as candidate generator. Per-stage
// counts and timings are reported for every frame.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/frame.h"
#include "core/object_model.h"
#include "core/rigid3.h"
#include "edgelets/edgelets.h"
#include "final/final.h"
#include "hashing/vote.h"
#include "prefilter/prefilter.h"
#include "pso/pso.h"
#include "pyramid/pyramid.h"
#include "scene/scene.h"
#include "templatedb/templatedb.h"
#include "verify/verify.h"

namespace cascade {

// Where the candidates of verification come from: the hashing vote over sliding windows (the
// paper), the hierarchical template pyramid of pyramid/pyramid.h, flat LINE2D over all of its
// level-1 templates (the baseline), or the RGB-only edgelet constellations of
// edgelets/edgelets.h (their 2D hypotheses at a coarse pose). "hashing", "pyramid",
// "exhaustive", "edgelets".
enum class CandidateSource { kHashing, kPyramid, kExhaustive, kEdgelets };
std::string ToString(CandidateSource source);
CandidateSource ParseCandidateSource(const std::string& text);

enum class RefineMode { kNone, kPso, kPsoCeres };
// "none", "pso", "pso+ceres"; ParseRefineMode throws InputError for anything else.
std::string ToString(RefineMode mode);
RefineMode ParseRefineMode(const std::string& text);

// Several hypotheses per place (with refinement and the final verification): where a wrong
// rotation wins the NMS, PSO from that one template cannot fix it. Besides the NMS winner, up to
// per_place - 1 of the candidates it suppressed (same object, IoU with its box) are refined, best
// NMS score first, each turned at least min_rotation from those before (different views, not
// neighbours); the one of the best final score is kept. With by_verify_score, detect.min_score
// runs before the NMS, a place is what its winner suppressed (verify.h SuppressToPlaces,
// containment too) and its candidates are refined best verification score first: more right
// rotations on synthetic frames, more false detections on real clutter (docs/DECISIONS.md).
// Refinement stops at the first hypothesis whose final score reaches stop_score. A hypothesis whose
// final score at its initial pose (the template's, before refinement) is below min_initial_score is
// not refined (refinement budget).
struct HypothesisOptions {
  int per_place = 3;                      // 1 = the NMS winner only (the paper)
  double min_rotation = 20 * M_PI / 180;  // rad
  double stop_score = 0.85;               // final score (m / 4 x agreement) that ends the search
  double min_initial_score = 0.2;  // final.min_score when lower; 0 = every hypothesis refined
  // The same at an inherited place (its NMS winner was below detect.min_score and handed it to
  // its best candidate above: verify.h SuppressToPlaces), weaker evidence.
  double inherited_min_initial_score = 0.4;
  // When a place's first hypothesis scores below its screen at its initial pose, up to
  // `fallbacks` other members of the place (best m / 4 first, its alternatives excepted) are
  // screened in turn, and the first whose final score at its initial pose reaches
  // fallback_min_initial_score (final.min_score when lower) is refined in its stead. 0 = none.
  int fallbacks = 3;
  double fallback_min_initial_score = 0.4;
  // A refinement is abandoned after its coarse PSO stage when the final score there is below this
  // (final.min_score when lower; 0 = every refinement runs to the end).
  double min_coarse_score = 0.0;
  bool by_verify_score = false;
  // A place's hypotheses best m / 4 first: its first hypothesis is its best-scored member and
  // the alternatives are taken in that order; false: the NMS winner (best m a s) first and the
  // members in NMS order.
  bool best_m_first = true;

  void Check() const;
};

// The alternatives of a place whose first hypothesis has rotation `first`: indices into its
// members' initial rotations `rotations` (scored m / 4 `scores`), in the order they are refined,
// each at least min_rotation from the first and those chosen before, up to per_place hypotheses
// in all; none at an inherited place (its NMS winner was below detect.min_score: weaker
// evidence, refined from its heir alone). Members are taken best score first with
// best_m_first (ties: in order), in order without it.
std::vector<int> ChooseAlternatives(const Eigen::Matrix3d& first,
                                    const std::vector<Eigen::Matrix3d>& rotations,
                                    const std::vector<double>& scores, bool inherited,
                                    const HypothesisOptions& options);
// The fallbacks of a place (HypothesisOptions::fallbacks): indices into its members' m / 4
// `scores`, best first (ties: in order), neither the first hypothesis `first` (-1 when it is not
// a member) nor one of `alternatives`, up to `count`.
std::vector<int> ChooseFallbacks(const std::vector<double>& scores, int first,
                                 const std::vector<int>& alternatives, int count);
// Which hypothesis of a place is refined first: 0 when `screen` is off (<= 0) or the first
// hypothesis's final score at its initial pose, initial_score(0), reaches it; else the first
// fallback k in 1 .. num_fallbacks whose initial_score(k) reaches max(screen, fallback_screen);
// -1 when none does. Scores are asked for in that order and no further; *screened counts those
// below their screen.
int FirstRefined(const std::function<double(int)>& initial_score, int num_fallbacks, double screen,
                 double fallback_screen, int* screened);

// The edgelet options of candidates edgelets: a lower score threshold (0.3) and at most 100
// hypotheses, the depth tests deciding.
EdgeletDetectOptions EdgeletCandidateDefaults();

struct DetectorOptions {
  ScaleOptions scales;
  PrefilterOptions prefilter;
  // The hashing vote and its depth gate (hashing/vote.h); the DB's table layout is used as
  // trained. Each probe margin must be 0 when the DB has the same part of the key multi-entered
  // (HashingOptions::entry_*, on by default).
  VoteOptions vote;
  VerifyOptions verify;
  NmsOptions nms;
  // Detections after NMS below this normalised verification score (m / 4) are dropped before
  // refinement (the paper gives no value; chosen between true and false detections' scores on
  // synthetic frames).
  double min_score = 0.8;
  int max_detections = 0;    // 0 = all; else the best ones after NMS
  std::vector<int> objects;  // obj_ids to detect (empty = all in the DB)
  // Candidate generation. With the pyramid (or exhaustive LINE2D) every enabled object needs a
  // pyramid (Detector::SetPyramids) and its mesh: each match is verified by tests I-VI with a
  // template rendered at the matched grid pose (cached), then NMS and refinement as usual.
  CandidateSource candidates = CandidateSource::kHashing;
  int pyramid_levels = 3;        // search height (the paper's set-up: 3)
  int pyramid_max_results = 20;  // matches per object and frame kept by the pyramid search
  // Scene normals turned with their viewing rays before hashing and test II (not in the paper):
  // the templates are views along the optical axis, and an object off the axis is matched as the
  // same view turned with its ray. Off by default (docs/DECISIONS.md).
  bool normals_along_rays = false;
  // Candidates from the edgelets (Detector::SetEdgelets): its detections, each verified by tests
  // I-VI with a template rendered at its coarse pose. Its min_score is lower than RGB-only
  // detection's, since the depth tests follow.
  EdgeletDetectOptions edgelets = EdgeletCandidateDefaults();
  RefineMode refine = RefineMode::kNone;
  PsoOptions pso = PsoOptions::Fast();
  // The final verification at the refined pose; it runs only with refinement (refine pso or
  // pso+ceres), without it the output score is m / 4.
  FinalVerifyOptions final_verify;
  HypothesisOptions hypotheses;
  // Keep every verified candidate's initial pose in DetectionOutput::verified (for explaining
  // misses: `cascade eval --explain`).
  bool keep_verified = false;

  void Check() const;
};

// A further hypothesis at a detection's place: a suppressed candidate of another view.
struct Hypothesis {
  uint32_t template_id = 0;
  double verify_score = 0.0;
  WindowPlacement window;
  Rigid3d initial_cam_from_model;
};

struct Detection {
  int obj_id = 0;
  // The final score when the final verification ran (verify_score * final->agreement), else
  // verify_score.
  double score = 0.0;
  double verify_score = 0.0;  // m / 4 of the cascade's verification, [0, 1]
  double nms_score = 0.0;
  cv::Rect bbox;  // frame px
  uint32_t template_id = 0;
  double scale = 1.0;
  WindowPlacement window;  // the sliding window it was verified in (x0, y0, scale; frame px)
  Rigid3d initial_cam_from_model;  // from the template (Sec. III-D)
  Rigid3d cam_from_model;          // refined, or the initial pose without refinement
  std::optional<RefineResult> refine;
  std::optional<FinalScores> final;  // the parts of the final score
  // The other hypotheses at its place, best first (HypothesisOptions); after refinement, which
  // of them (0 = the first: the place's best verified candidate, or without best_m_first the NMS
  // winner; k = alternatives[k - 1]) gave the detection, and how many ran.
  std::vector<Hypothesis> alternatives;
  // Members of its place that stand in for the first hypothesis, in order, when it is screened
  // out at its initial pose (HypothesisOptions::fallbacks); the one refined in its stead is then
  // hypothesis 0 (template_id and window say which).
  std::vector<Hypothesis> fallbacks;
  bool inherited = false;  // its place's NMS winner was below detect.min_score (SuppressToPlaces)
  int hypothesis = 0;
  int hypotheses_refined = 0;
  int hypotheses_abandoned = 0;  // of those, stopped after the coarse stage (min_coarse_score)
};

// The parts of a detection's score, named as in the detections JSON and eval's detections.csv:
// verify (m / 4), and with the final verification agreement, depth, silhouette, penetration,
// flush, normals, colour, visible, violations (a count), violation_share (of the visible
// rendered pixels) and polished (1 when the Ceres polish ran and was kept).
std::vector<std::pair<std::string, double>> ScoreParts(const Detection& d);

struct StageStats {
  std::string source = "hashing";  // the candidate generator (ToString(CandidateSource))
  long long windows = 0;  // hashing: windows scanned; pyramid: templates matched; edgelets:
                          // constellations traced
  long long after_prefilter = 0;
  long long after_depth_gate = 0;  // windows that vote for at least one object
  long long candidates = 0;        // (window, template) pairs voted
  RejectionCounts rejected;        // candidates rejected, per test
  long long verified = 0;
  long long after_nms = 0;
  long long hypotheses_refined = 0;    // refinements run (several per place: HypothesisOptions)
  long long hypotheses_screened = 0;   // not refined: their final score at the initial pose was low
  long long hypotheses_abandoned = 0;  // of those refined, stopped after the coarse PSO stage
  long long after_final = 0;  // detections output (after the final verification and its NMS)
  int scales = 0;
  double features_ms = 0, prefilter_ms = 0, hashing_ms = 0, verify_ms = 0, nms_ms = 0,
         refine_ms = 0, final_ms = 0, total_ms = 0;

  double RejectedFraction() const {
    return windows ? 1.0 - static_cast<double>(after_prefilter) / windows : 0.0;
  }
  // Adds up the counts and times of several frames.
  StageStats& operator+=(const StageStats& other);
  // A table, one row per stage: name, count, ms (each divided by `frames`: per-frame means of a
  // sum), and the rejections per test in the order they run. The refine row only when it ran.
  std::string Summary(double frames = 1) const;
};

// A verified candidate at its initial pose (DetectorOptions::keep_verified).
struct VerifiedPose {
  int obj_id = 0;
  double verify_score = 0.0;  // m / 4
  Rigid3d cam_from_model;
};

struct DetectionOutput {
  std::vector<Detection> detections;   // best first
  std::vector<VerifiedPose> verified;  // keep_verified: every verified candidate, before the NMS
  StageStats stats;
  std::vector<double> scales;         // the scales scanned
  std::vector<std::string> warnings;  // e.g. a frame without valid depth
};

class Detector {
 public:
  // `models`: the meshes of the DB's objects (any order; needed for refinement and
  // overlays; may be empty when refine is none). Throws InputError when options are bad or
  // a needed model is missing.
  Detector(std::shared_ptr<const TemplateDb> db, std::vector<ObjectModel> models,
           DetectorOptions options);
  ~Detector();
  Detector(const Detector&) = delete;
  Detector& operator=(const Detector&) = delete;

  DetectionOutput Detect(const RgbdFrame& frame) const;

  // Pyramids for candidates pyramid / exhaustive, one per object of the DB (TemplatePyramid::
  // obj_id; a second one for an object replaces the first). Throws InputError for an object not
  // in the DB or without its mesh.
  void SetPyramids(std::vector<std::shared_ptr<const TemplatePyramid>> pyramids);
  // The edgelet codebook for candidates edgelets. Throws InputError when an enabled object of
  // the DB in the codebook has no mesh.
  void SetEdgelets(std::shared_ptr<const EdgeletCodebook> codebook);

  const TemplateDb& db() const { return *db_; }
  const DetectorOptions& options() const { return options_; }
  // The model of obj_id (nullptr when not given), its renderer index and the renderer.
  const ObjectModel* Model(int obj_id) const;
  int RenderIndex(int obj_id) const;
  const Renderer& renderer() const;

  // The scales for a frame (see ScaleOptions).
  std::vector<double> ScalesFor(const RgbdFrame& frame) const;

 private:
  std::shared_ptr<const TemplateDb> db_;
  std::vector<ObjectModel> models_;
  DetectorOptions options_;
  std::unique_ptr<Renderer> renderer_;
  std::vector<int> render_index_;          // per models_ entry
  std::vector<bool> object_enabled_;       // per db object
  std::vector<uint16_t> template_object_;  // db object index per template
  ObjectBins object_bins_;                 // the tables' bins split by object (several objects)
  int min_template_edges_ = 0;
  std::vector<std::shared_ptr<const TemplatePyramid>> pyramids_;  // per db object, may be null
  std::shared_ptr<const EdgeletCodebook> edgelets_;
  // Verification templates of pyramid grid poses, rendered on first use: (object, template id).
  mutable std::mutex verify_cache_mutex_;
  mutable std::map<std::pair<int, int>, std::shared_ptr<const Template>> verify_cache_;

  // The stages of Detect, in order.
  struct ScanPlan {
    std::vector<double> scales;
    std::vector<ScanLevel> levels;
    double focal_ratio = 1.0;  // frame over templates
  };
  struct PreparedScene {
    SceneFeatures features;
    PrefilterFrame prefilter;  // its depth also serves test VI on the pyramid path
  };
  // The votes of one window: at most max_candidates templates.
  using WindowVotes = std::vector<VoteCandidate>;

  ScanPlan PlanScan(const RgbdFrame& frame) const;
  PreparedScene PrepareScene(const RgbdFrame& frame, const ScanPlan& plan) const;
  std::vector<Window> ScanAndPrefilter(const RgbdFrame& frame, const ScanPlan& plan,
                                       const PrefilterFrame& prefilter, StageStats* stats) const;
  std::vector<WindowVotes> GateAndVote(const SceneFeatures& scene,
                                       const std::vector<Window>& windows, const ScanPlan& plan,
                                       StageStats* stats) const;
  std::vector<Candidate> VerifyVotes(const SceneFeatures& scene, const std::vector<Window>& windows,
                                     const std::vector<WindowVotes>& votes, const ScanPlan& plan,
                                     StageStats* stats) const;
  // The pyramid's (or flat LINE2D's) matches of every object, verified.
  std::vector<Candidate> PyramidCandidates(const RgbdFrame& frame, const SceneFeatures& scene,
                                           StageStats* stats) const;
  std::shared_ptr<const Template> PyramidVerifyTemplate(int object, int template_id) const;
  // A verification template of obj_id at cam_from_model (the object on the optical axis of
  // `camera`), its features within `reach` px of the centre.
  std::shared_ptr<const Template> RenderVerifyTemplate(int obj_id, int view_index,
                                                       const Rigid3d& cam_from_model, int reach,
                                                       double z_t, const Camera& camera) const;
  // The edgelets' hypotheses, verified.
  std::vector<Candidate> EdgeletCandidates(const RgbdFrame& frame, const SceneFeatures& scene,
                                           StageStats* stats) const;
  // NMS, the score threshold and the initial pose of each kept candidate.
  // The initial pose of a candidate.
  Rigid3d InitialPoseOf(const Candidate& c, const RgbdFrame& frame) const;
  std::vector<Detection> SuppressAndPose(std::vector<Candidate> candidates, const RgbdFrame& frame,
                                         StageStats* stats) const;
  // Refines each detection; with the final verification on, also its alternatives (best final
  // score kept, `hsv` as for FinalVerification), else the NMS winner only.
  void Refine(const cv::Mat& hsv, const RefineScene& scene, std::vector<Detection>* detections,
              StageStats* stats) const;
  // The hypotheses of one place (the first and its alternatives), screened, refined and
  // compared; *screened counts those screened out.
  void RefinePlace(const FinalScene& final_scene, const RefineScene& scene, bool polish,
                   double screen, Detection* detection, int* screened) const;
  // Final scores, the final threshold and the NMS across objects on the final score.
  // `hsv`: the frame's colour, as the scene features hold it.
  void FinalVerification(const cv::Mat& hsv, const RefineScene& scene,
                         std::vector<Detection>* detections, StageStats* stats) const;
};

}  // namespace cascade

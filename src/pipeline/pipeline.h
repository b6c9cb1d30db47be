// The detector: scene features -> sliding windows over scales -> pre-filter -> hashing votes
// -> verification I-V -> NMS -> initial 6D pose -> optional PSO refinement (Hodan et al.
// 2015, Fig. 2). Per-stage counts and timings are reported for every frame.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/frame.h"
#include "core/object_model.h"
#include "core/rigid3.h"
#include "hashing/vote.h"
#include "prefilter/prefilter.h"
#include "pso/pso.h"
#include "pyramid/pyramid.h"
#include "templatedb/templatedb.h"
#include "verify/verify.h"

namespace cascade {

class Config;

// The scales of the window scan: window side = template_size * s px, objects expected at
// Z_t / s. The paper scans 9 scales, 4 larger and 4 smaller with factor 1.2. Templates are
// trained at one distance per object, so a fixed set only covers Z_t / 2.07 ... Z_t / 0.48;
// with auto_range the scales are s = factor^k for every integer k whose distance range
// [Z_t / s / sqrt(f), Z_t / s * sqrt(f)] meets the depth range of the frame (its valid
// depths, 1st to 99th percentile, within [min_depth, max_depth]) for some loaded object.
struct ScaleOptions {
  int num_larger = 4;         // fixed set: scales factor^1 .. factor^num_larger
  int num_smaller = 4;        // fixed set: scales factor^-1 .. factor^-num_smaller
  double factor = 1.2;        // f, ratio of neighbouring scales (paper: 1.2)
  bool auto_range = true;     // derive the scales from Z_t and the frame's depths
  double min_depth = 300.0;   // mm, nearest distance considered (auto_range)
  double max_depth = 2500.0;  // mm, farthest distance considered (auto_range)
  double min_window = 24.0;   // px, smallest window side scanned
  int step = 5;               // px in template pixels between windows (paper: 5 px)
  // Windows are at least this many frame px apart at small scales; the tolerance
  // neighbourhood of the tests then grows to cover the step.
  int min_step = 2;

  void Check() const;
};

// Where the candidates of verification come from: the hashing vote over sliding windows (the
// paper), the hierarchical template pyramid of pyramid/pyramid.h, or flat LINE2D over all of
// its level-1 templates (the baseline). "hashing", "pyramid", "exhaustive".
enum class CandidateSource { kHashing, kPyramid, kExhaustive };
std::string ToString(CandidateSource source);
CandidateSource ParseCandidateSource(const std::string& text);

enum class RefineMode { kNone, kPso, kPsoCeres };
// "none", "pso", "pso+ceres"; ParseRefineMode throws InputError for anything else.
std::string ToString(RefineMode mode);
RefineMode ParseRefineMode(const std::string& text);

struct DetectorOptions {
  ScaleOptions scales;
  PrefilterOptions prefilter;
  // The hashing vote and its depth gate (hashing/vote.h); the DB's table layout is used as
  // trained. Each probe margin must be 0 when the DB has the same part of the key multi-entered
  // (HashingOptions::entry_*, on by default).
  VoteOptions vote;
  VerifyOptions verify;
  NmsOptions nms;
  // Detections after NMS below this normalised score (m / 4) are dropped. Verification
  // already requires theta_c = 60 % on every test; on the synthetic Kinect-like scenes true
  // detections score 0.83-0.97 and most false ones 0.67-0.80, hence 0.8 (the paper gives no
  // value).
  double min_score = 0.8;
  int max_detections = 0;    // 0 = all; else the best ones after NMS
  std::vector<int> objects;  // obj_ids to detect (empty = all in the DB)
  // Candidate generation. With the pyramid (or exhaustive LINE2D) every enabled object needs a
  // pyramid (Detector::SetPyramids) and its mesh: each match is verified by tests I-VI with a
  // template rendered at the matched grid pose (cached), then NMS and refinement as usual.
  CandidateSource candidates = CandidateSource::kHashing;
  int pyramid_levels = 3;  // search height (the paper's set-up: 3)
  RefineMode refine = RefineMode::kNone;
  PsoOptions pso = PsoOptions::Fast();

  void Check() const;
};

// Reads the sections scales, prefilter, hashing (the vote's keys), verify, nms,
// detect (min_score, max_detections, refine) and pso of a config into `options`.
void ApplyConfig(const Config& config, DetectorOptions* options);

struct Detection {
  int obj_id = 0;
  double score = 0.0;  // m / 4 of the verification, [0, 1]
  double nms_score = 0.0;
  cv::Rect bbox;  // frame px
  uint32_t template_id = 0;
  double scale = 1.0;
  WindowPlacement window;  // the sliding window it was verified in (x0, y0, scale; frame px)
  Rigid3d initial_cam_from_model;  // from the template (Sec. III-D)
  Rigid3d cam_from_model;          // refined, or the initial pose without refinement
  std::optional<RefineResult> refine;
};

struct StageStats {
  long long windows = 0;
  long long after_prefilter = 0;
  long long after_depth_gate = 0;            // windows that vote for at least one object
  long long candidates = 0;                  // (window, template) pairs voted
  long long failed[6] = {0, 0, 0, 0, 0, 0};  // candidates rejected by test I .. VI
  long long verified = 0;
  long long after_nms = 0;
  int scales = 0;
  double features_ms = 0, prefilter_ms = 0, hashing_ms = 0, verify_ms = 0, nms_ms = 0,
         refine_ms = 0, total_ms = 0;
  double RejectedFraction() const {
    return windows ? 1.0 - static_cast<double>(after_prefilter) / windows : 0.0;
  }
};

struct DetectionOutput {
  std::vector<Detection> detections;  // best first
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

  const TemplateDb& db() const { return *db_; }
  const DetectorOptions& options() const { return options_; }
  // The model of obj_id (nullptr when not given), its renderer index and the renderer.
  const ObjectModel* Model(int obj_id) const;
  int RenderIndex(int obj_id) const;
  const Renderer& renderer() const;

  // The scales for a frame (see ScaleOptions).
  std::vector<double> ScalesFor(const RgbdFrame& frame) const;
  // Window step and tolerance neighbourhood (frame px) at scale s.
  int WindowStep(double s) const;
  int SpreadFor(double s) const;

 private:
  std::shared_ptr<const TemplateDb> db_;
  std::vector<ObjectModel> models_;
  DetectorOptions options_;
  std::unique_ptr<Renderer> renderer_;
  std::vector<int> render_index_;          // per models_ entry
  std::vector<bool> object_enabled_;       // per db object
  std::vector<uint16_t> template_object_;  // db object index per template
  int min_template_edges_ = 0;
  std::vector<std::shared_ptr<const TemplatePyramid>> pyramids_;  // per db object, may be null
  // Verification templates of pyramid grid poses, rendered on first use: (object, template id).
  mutable std::mutex verify_cache_mutex_;
  mutable std::map<std::pair<int, int>, std::shared_ptr<const Template>> verify_cache_;

  std::shared_ptr<const Template> PyramidVerifyTemplate(int object, int template_id) const;
  // The pyramid path of Detect: verified candidates from the pyramid matches of every object.
  std::vector<Candidate> PyramidCandidates(const RgbdFrame& frame, const SceneFeatures& scene,
                                           StageStats* stats) const;
};

}  // namespace cascade

// Hypothesis verification (Hodan et al. 2015, Sec. III-C), the initial pose and non-maxima
// suppression (Sec. III-D).
//
// A candidate is a template placed in a sliding window of scale s (scene/scene.h): template
// pixel (x, y) maps to frame pixel (x0 + (x + 0.5) s - 0.5, y0 + (y + 0.5) s - 0.5), and the
// object is expected at Z_e = Z_t / s (the paper's image-pyramid factor is 1 / s). Tests, each
// with early exit: I object size vs measured distance, II surface normals, III colour gradients,
// IV depth, V colour, VI silhouette on depth edges (not in the paper). A test passes when at
// least theta_c of its points match within the tolerance neighbourhood; the score is
// m = c_II + c_III + c_IV + c_V, reported as m / 4. They run cheapest rejection first (III, I,
// II, VI, IV, V); which candidates pass, and their scores, do not depend on the order.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "core/camera.h"
#include "core/frame.h"
#include "core/image_ops.h"
#include "core/rigid3.h"
#include "scene/scene.h"
#include "templates/templates.h"

namespace cascade {

struct VerifyOptions {
  double theta_c = 0.6;   // fraction of feature points that must match (paper: 60 %)
  int neighbourhood = 5;  // px in template pixels, odd (paper: 5x5)
  double depth_k = 0.05;  // test IV: |d - d_m| < k D, D the object diameter (paper: 0.05)
  // Test I: the measured distance must lie in [Z_e / sqrt(f), Z_e sqrt(f)], f the scale
  // factor of the scan (paper: 1.2); the pipeline sets it from its scale options.
  double scale_factor = 1.2;
  // Test V, HSV as Hinterstoisser et al. (ACCV 2012): a chromatic point (S >= min_saturation
  // and V >= min_value, 8-bit HSV) matches a chromatic scene pixel whose hue differs by less
  // than hue_tolerance (OpenCV hue units, 0..180 = 0..360 deg); an achromatic point matches
  // an achromatic scene pixel, except that black and white do not match (Hinterstoisser et al.
  // give them different hues): an achromatic point or pixel is dark below min_value and light
  // from achromatic_light on, and a dark one does not match a light one. Between the two, shading
  // may make a grey surface either, so it matches both. 256 = every achromatic pair matches.
  // A chromatic point also matches a saturated scene pixel of close hue dimmer than min_value,
  // down to dim_value (its surface in shadow; not in the paper; 256 = off).
  double hue_tolerance = 15.0;
  int min_saturation = 60;
  int min_value = 40;
  int achromatic_light = 120;
  int dim_value = 20;
  // Test VI, silhouette (not in the paper): the template's contour points (its gradient features)
  // must lie on depth discontinuities of the scene, within the tolerance neighbourhood, for at
  // least silhouette_fraction of them. A true object stands out of its surroundings along most of
  // its outline (not where it rests on the support); a part of a larger surface (a face of a
  // bigger box, a side of another object) that mimics a template's normals and gradients does not.
  // Scene edges: DepthEdges at silhouette_edge mm per pixel step, scaled with the depth beyond
  // the pre-filter's reference depth, on the pre-filter's smoothed depth. Not added to the score.
  double silhouette_fraction = 0.1;
  double silhouette_edge = 6.0;  // mm
  // Sequential rejection in test III (not in the paper): the gradient features are read in a
  // fixed pseudo-random order and, every 10 of them, a candidate is rejected whose matches fall
  // more than this many standard deviations below those of one that just reaches theta_c
  // (hypergeometric: k of n read, theta_c n of them matching). 0 = off (the exact exit only).
  double sequential_z = 3.5;
  // Each test can be switched off (it then neither rejects nor adds to the score).
  bool test_silhouette = true;
  bool test_size = true;
  bool test_normals = true;
  bool test_gradients = true;
  bool test_depth = true;
  bool test_color = true;

  void Check() const;
};

// Test III's reading order and sequential bounds for templates of n gradient features, `needed`
// of which must match (see VerifyOptions::sequential_z). The reference stays valid on the calling
// thread until a call with the same n and another `needed` or z.
struct SequentialPlan {
  static constexpr int kEvery = 10;  // features read between two checks
  std::vector<uint16_t> order;       // a fixed permutation of 0 .. n - 1, the same everywhere
  // least[j]: after kEvery (j + 1) features, a candidate with fewer matches is rejected (empty
  // when z is 0).
  std::vector<int> least;
};
const SequentialPlan& SequentialPlanFor(int n, int needed, double z);

// The tests, numbered as in the paper (VI, silhouette, is not in the paper).
enum class VerifyTest : int {
  kNone = 0,       // passed
  kSize = 1,       // I: object size against the measured distance
  kNormals = 2,    // II: surface normals
  kGradients = 3,  // III: colour gradients
  kDepth = 4,      // IV: depth
  kColor = 5,      // V: colour
  kSilhouette = 6  // VI: contour on depth discontinuities
};
constexpr int kNumVerifyTests = 6;
// The tests in the order they run.
constexpr VerifyTest kVerifyTestOrder[kNumVerifyTests] = {
    VerifyTest::kGradients,  VerifyTest::kSize,  VerifyTest::kNormals,
    VerifyTest::kSilhouette, VerifyTest::kDepth, VerifyTest::kColor};
// "I" .. "VI".
const char* ToString(VerifyTest test);

// Candidates rejected per test.
struct RejectionCounts {
  std::array<long long, kNumVerifyTests> counts{};
  long long& operator[](VerifyTest test) { return counts[static_cast<int>(test) - 1]; }
  long long operator[](VerifyTest test) const { return counts[static_cast<int>(test) - 1]; }
  RejectionCounts& operator+=(const RejectionCounts& other);
  bool operator==(const RejectionCounts& other) const = default;
};

struct VerifyResult {
  bool passed = false;
  VerifyTest failed_test = VerifyTest::kNone;
  double fractions[4] = {0, 0, 0, 0};  // c_II .. c_V (of the tests run)
  double score = 0.0;                  // m / 4 in [0, 1]
  double measured_distance = 0.0;      // Z_w, mm: distance of the object centre
  double silhouette_fraction = 0.0;    // test VI's fraction of contour points on edges (if run)
};

// Whether the median of `values` (element n / 2 of the sorted values, n > 0) lies in [lo, hi],
// without sorting: fewer than n / 2 + 1 values lie below lo and fewer than n - n / 2 above hi. Test
// I's band check.
bool MedianWithin(const std::vector<float>& values, float lo, float hi);

// Test V's rule for one point: a chromatic model colour (HSV, 8-bit) matches a chromatic scene
// colour of close hue; an achromatic one an achromatic scene colour, except dark against light.
bool ColorsMatch(const cv::Vec3b& model_hsv, const cv::Vec3b& scene_hsv,
                 const VerifyOptions& options);

// Runs tests I-VI for template `t` (of an object of `diameter` mm) at `placement`.
VerifyResult VerifyCandidate(const SceneFeatures& scene, const Template& t, double diameter,
                             const WindowPlacement& placement, const VerifyOptions& options);

// A verified candidate before and after non-maxima suppression.
struct Candidate {
  int obj_id = 0;
  uint32_t template_id = 0;
  WindowPlacement placement;
  cv::Rect bbox;           // the template's mask box mapped into the frame
  double score = 0.0;      // m / 4
  double nms_score = 0.0;  // r = m a s (a: template mask area)
  double measured_distance = 0.0;
  // The verified template when it is not one of the DB's (the pyramid's grid poses).
  std::shared_ptr<const Template> verify_template;
};

// The candidate of a template `t` (of object obj_id, DB id template_id) that passed
// verification `r` at `placement`: its box is the template's mask box mapped into the frame, its
// NMS score r = m a s (a: the template's mask area).
Candidate MakeCandidate(const Template& t, int obj_id, uint32_t template_id,
                        const WindowPlacement& placement, const VerifyResult& r);

struct NmsOptions {
  double iou_threshold = 0.5;  // a kept detection removes those overlapping it this much
  bool across_objects = true;  // false: only detections of the same object suppress each other
  // A kept detection also removes the detections of its own object whose box and its box
  // overlap by this fraction of the smaller box (intersection over the smaller area; not in the
  // paper): a view of a part of the object found inside the whole, or the whole around a part,
  // which IoU lets through when the sizes differ. 0 = off.
  double containment = 0.5;
  // Whether a candidate below the score threshold (detect.min_score) removes candidates of other
  // objects (the paper's order: NMS over every candidate). false: it removes only its own
  // object's, so that a weak view of one object cannot erase another object found there.
  bool weak_across_objects = false;

  void Check() const;
};

// Whether NMS removes `other` for `kept`: boxes overlapping by IoU >= iou_threshold (objects
// alike unless !across_objects), or, of one object, by containment.
bool Suppresses(const Candidate& kept, const Candidate& other, const NmsOptions& options);

// Greedy NMS by nms_score, highest first. Returns the kept candidates in that order. A kept
// candidate scoring below `strong_score` (m / 4) removes only candidates of its own object.
std::vector<Candidate> NonMaximaSuppression(std::vector<Candidate> candidates,
                                            const NmsOptions& options, double strong_score = -1.0);

// Initial 6D pose of a verified candidate (Sec. III-D): the template's rotation turned by the
// rotation that takes the optical axis onto the viewing ray of the object centre, and the centre
// placed on that ray at the measured distance (a depth: camera z).
// A place of the NMS: its winner and, with members, the winner itself and the candidates of its
// object it suppressed that reach the score threshold, in the order they are refined.
struct NmsPlace {
  Candidate winner;
  std::vector<Candidate> members;
  bool inherited = false;  // the winner inherited the place from one below the threshold
};

// The places of NMS and score threshold (min_score, m / 4). By default the paper's order: NMS
// over every candidate, then the threshold on the winners (a winner below min_score removes
// other objects' candidates only with options.weak_across_objects); a winner below min_score hands
// its place to the best-m candidate of its object above it that it removed (Suppresses: IoU or
// containment; one not already an heir; among equal m the best NMS score), and the place is
// dropped when there is none, or when a place of its object that won the NMS (or an earlier heir)
// removes the heir (Suppresses). Members are the candidates of its object above the threshold that
// the (new) winner removes (Suppresses), best NMS score first. With by_verify_score the threshold
// runs first (none below it suppresses one above) and members are best m / 4 first (ties: best
// NMS score). `with_members`: members are filled in.
std::vector<NmsPlace> SuppressToPlaces(std::vector<Candidate> candidates, double min_score,
                                       const NmsOptions& options, bool with_members,
                                       bool by_verify_score);

Rigid3d InitialPose(const Template& t, const Eigen::Vector3d& model_center,
                    const WindowPlacement& placement, double measured_distance,
                    const Camera& camera);

}  // namespace cascade

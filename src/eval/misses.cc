// Why a target was missed: its image's verified candidates against its ground-truth pose.
#include "eval/eval.h"

namespace cascade {

std::string ToString(MissCause cause) {
  switch (cause) {
    case MissCause::kNoCandidate:
      return "no candidate";
    case MissCause::kWrongRotation:
      return "wrong rotation";
    case MissCause::kBelowThreshold:
      return "below threshold";
    case MissCause::kNotBest:
      return "not best";
    case MissCause::kLater:
      return "lost after verification";
  }
  return "?";
}

MissCause ExplainMiss(const EvalModel& model, const Rigid3d& truth,
                      const std::vector<CandidatePose>& candidates, const MissOptions& options) {
  bool near = false, right = false, right_above = false;
  double best_score = -1.0;
  bool best_right = false;
  for (const CandidatePose& c : candidates) {
    if (c.obj_id != model.id()) continue;
    const RtError e = RotationTranslationError(model, c.cam_from_model, truth);
    if (!(e.translation <= options.near_fraction * model.diameter())) continue;
    near = true;
    const bool turned_right = e.rotation <= options.max_rotation;
    right |= turned_right;
    if (c.score < options.min_score) continue;
    right_above |= turned_right;
    if (c.score > best_score) {
      best_score = c.score;
      best_right = turned_right;
    }
  }
  if (!near) return MissCause::kNoCandidate;
  if (!right) return MissCause::kWrongRotation;
  if (!right_above) return MissCause::kBelowThreshold;
  if (!best_right) return MissCause::kNotBest;
  return MissCause::kLater;
}

}  // namespace cascade

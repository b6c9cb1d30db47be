// Matching of estimates to ground truth, per-image evaluation, recognition rates and BOP recalls.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/errors.h"
#include "eval/eval.h"

namespace cascade {

std::vector<int> GreedyMatch(const std::vector<std::vector<double>>& errors, double max_error) {
  std::vector<int> match(errors.size(), -1);
  std::vector<bool> taken;
  for (size_t e = 0; e < errors.size(); ++e) {
    if (taken.size() < errors[e].size()) taken.resize(errors[e].size(), false);
    double best = std::numeric_limits<double>::infinity();
    int best_g = -1;
    for (size_t g = 0; g < errors[e].size(); ++g) {
      const double err = errors[e][g];
      if (taken[g] || !(err <= max_error)) continue;
      // Ties (and infinite errors) go to the first instance.
      if (best_g < 0 || err < best) {
        best = err;
        best_g = static_cast<int>(g);
      }
    }
    if (best_g >= 0) {
      match[e] = best_g;
      taken[best_g] = true;
    }
  }
  return match;
}

namespace {

std::vector<size_t> ByScore(const std::vector<PoseEstimate>& estimates) {
  std::vector<size_t> order(estimates.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return estimates[a].score > estimates[b].score; });
  return order;
}

double Mean(const std::vector<double>& v) {
  if (v.empty()) return kNoError;
  double s = 0;
  for (double x : v) s += x;
  return s / v.size();
}

}  // namespace

ImageEvaluation EvaluateImage(const std::vector<Target>& targets, const std::vector<GtInstance>& gt,
                              const std::vector<GtInfo>& gt_info,
                              const std::vector<PoseEstimate>& estimates,
                              const cv::Mat& scene_depth, const Camera& camera,
                              const EvalModelSet& models, const EvalOptions& options) {
  ImageEvaluation out;
  const std::vector<size_t> order = ByScore(estimates);
  const bool with_vsd = options.compute_vsd && !scene_depth.empty();

  // False detections: every estimate, best first, against the instances of its object.
  {
    std::map<int, std::vector<bool>> taken;  // obj_id -> per gt entry
    for (size_t i : order) {
      const PoseEstimate& e = estimates[i];
      ++out.detections;
      out.scored.push_back({e.scene_id, e.im_id, e.obj_id, e.score, false, {}});
      for (const std::string& name : ScoredParts()) {
        double v = std::numeric_limits<double>::quiet_NaN();
        for (const auto& [part, value] : e.score_parts)
          if (part == name) v = value;
        out.scored.back().parts.push_back(v);
      }
      const EvalModel* model = models.Find(e.obj_id);
      int best_g = -1;
      double best = kNoError;
      if (model) {
        std::vector<bool>& used = taken[e.obj_id];
        used.resize(gt.size(), false);
        for (size_t g = 0; g < gt.size(); ++g) {
          if (gt[g].obj_id != e.obj_id || used[g]) continue;
          const double err = PoseError(*model, e.cam_from_model, gt[g].cam_from_model);
          if (err < best) {
            best = err;
            best_g = static_cast<int>(g);
          }
        }
        if (best_g >= 0 && best < options.false_positive_km * model->diameter()) {
          used[best_g] = true;
          ++out.true_positives;
          out.scored.back().true_positive = true;
          continue;
        }
      }
      ++out.false_positives;
    }
  }

  for (const Target& target : targets) {
    const EvalModel* model = models.Find(target.obj_id);
    if (!model) continue;
    std::vector<int> gts;
    for (size_t g = 0; g < gt.size(); ++g)
      if (gt[g].obj_id == target.obj_id) gts.push_back(static_cast<int>(g));
    std::vector<size_t> ests;
    for (size_t i : order)
      if (estimates[i].obj_id == target.obj_id && static_cast<int>(ests.size()) < target.inst_count)
        ests.push_back(i);

    // Error matrices, estimates (best first) x instances of the object.
    const size_t ne = ests.size(), ng = gts.size();
    std::vector<std::vector<double>> e_pose(ne, std::vector<double>(ng)),
        e_mssd = e_pose, e_mspd = e_pose, e_vsd = e_pose;
    std::vector<std::vector<std::vector<double>>> vsd(ne, std::vector<std::vector<double>>(ng));
    for (size_t a = 0; a < ne; ++a) {
      const Rigid3d& est = estimates[ests[a]].cam_from_model;
      for (size_t b = 0; b < ng; ++b) {
        const Rigid3d& truth = gt[gts[b]].cam_from_model;
        e_pose[a][b] = PoseError(*model, est, truth);
        e_mssd[a][b] = MssdError(*model, est, truth);
        e_mspd[a][b] = MspdError(*model, est, truth, camera);
        if (with_vsd) {
          vsd[a][b] = VsdErrors(models.renderer(), models.RenderIndex(target.obj_id), *model, est,
                                truth, scene_depth, camera, options);
          e_vsd[a][b] = Mean(vsd[a][b]);
        }
      }
    }
    const std::vector<int> m_pose = GreedyMatch(e_pose);
    const std::vector<int> m_mssd = GreedyMatch(e_mssd);
    const std::vector<int> m_mspd = GreedyMatch(e_mspd);
    const std::vector<int> m_vsd = with_vsd ? GreedyMatch(e_vsd) : std::vector<int>(ne, -1);
    // Instances left for the undetected rows, in ground-truth order.
    std::vector<int> unmatched;
    for (size_t b = 0; b < ng; ++b)
      if (std::find(m_pose.begin(), m_pose.end(), static_cast<int>(b)) == m_pose.end())
        unmatched.push_back(static_cast<int>(b));

    for (int k = 0; k < target.inst_count; ++k) {
      TargetRecord r;
      r.scene_id = target.scene_id;
      r.im_id = target.im_id;
      r.obj_id = target.obj_id;
      r.instance = k;
      r.diameter = model->diameter();
      r.image_width = camera.width;
      r.symmetric = model->symmetric();
      int b = -1;
      if (k < static_cast<int>(ne) && m_pose[k] >= 0) {
        const PoseEstimate& e = estimates[ests[k]];
        b = m_pose[k];
        r.detected = true;
        r.score = e.score;
        r.pose_error = e_pose[k][b];
        const RtError rt =
            RotationTranslationError(*model, e.cam_from_model, gt[gts[b]].cam_from_model);
        r.rotation_error = rt.rotation;
        r.translation_error = rt.translation;
        if (m_mssd[k] >= 0) r.mssd = e_mssd[k][m_mssd[k]];
        if (m_mspd[k] >= 0) r.mspd = e_mspd[k][m_mspd[k]];
        if (with_vsd && m_vsd[k] >= 0) r.vsd = vsd[k][m_vsd[k]];
      } else if (!unmatched.empty()) {
        b = unmatched.front();
        unmatched.erase(unmatched.begin());
      }
      if (with_vsd && r.vsd.empty()) r.vsd.assign(options.vsd_taus.size(), kNoError);
      if (b >= 0) {
        r.gt_index = gts[b];
        if (r.gt_index < static_cast<int>(gt_info.size()))
          r.visib_fract = gt_info[r.gt_index].visib_fract;
      } else {
        r.failure = "no ground-truth instance of this object in the image";
      }
      out.targets.push_back(r);
    }
  }
  return out;
}

// --------------------------------------------------------------------------------------- Scores

int RecognitionTable::KmIndex(double k) const {
  int best = -1;
  for (size_t i = 0; i < km.size(); ++i)
    if (best < 0 || std::abs(km[i] - k) < std::abs(km[best] - k)) best = static_cast<int>(i);
  return best;
}

RecognitionTable ComputeRecognition(const std::vector<TargetRecord>& records,
                                    const std::vector<double>& km) {
  RecognitionTable table;
  table.km = km;
  std::map<int, RecognitionRow> rows;
  RecognitionRow pooled;
  pooled.obj_id = -1;
  pooled.correct.assign(km.size(), 0);
  for (const TargetRecord& r : records) {
    RecognitionRow& row = rows[r.obj_id];
    row.obj_id = r.obj_id;
    row.correct.resize(km.size(), 0);
    ++row.targets;
    ++pooled.targets;
    for (size_t i = 0; i < km.size(); ++i) {
      // Undetected instances have an infinite error and never count.
      if (r.detected && r.pose_error < km[i] * r.diameter) {
        ++row.correct[i];
        ++pooled.correct[i];
      }
    }
  }
  const auto rates = [&](RecognitionRow& row) {
    row.rate.assign(km.size(), 0.0);
    for (size_t i = 0; i < km.size(); ++i)
      row.rate[i] = row.targets ? static_cast<double>(row.correct[i]) / row.targets : 0.0;
  };
  table.average.assign(km.size(), 0.0);
  for (auto& [id, row] : rows) {
    rates(row);
    for (size_t i = 0; i < km.size(); ++i) table.average[i] += row.rate[i] / rows.size();
    table.objects.push_back(row);
  }
  rates(pooled);
  table.pooled = pooled;
  return table;
}

BopScores ComputeBopScores(const std::vector<TargetRecord>& records, const EvalOptions& o) {
  BopScores s;
  s.targets = static_cast<int>(records.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (records.empty()) {
    s.recall_vsd = s.recall_mssd = s.recall_mspd = s.ar = nan;
    return s;
  }
  double mssd = 0, mspd = 0, vsd = 0;
  bool vsd_available = true;
  for (const TargetRecord& r : records) {
    for (double th : o.mssd_thresholds) mssd += r.mssd < th * r.diameter;
    for (double th : o.mspd_thresholds) mspd += r.mspd < th * r.image_width / 640.0;
    if (r.vsd.size() != o.vsd_taus.size()) {
      vsd_available = false;
      continue;
    }
    for (double e : r.vsd)
      for (double th : o.vsd_thresholds) vsd += e < th;
  }
  const double n = records.size();
  s.recall_mssd = mssd / (n * o.mssd_thresholds.size());
  s.recall_mspd = mspd / (n * o.mspd_thresholds.size());
  s.recall_vsd = vsd_available ? vsd / (n * o.vsd_taus.size() * o.vsd_thresholds.size()) : nan;
  s.ar = (s.recall_vsd + s.recall_mssd + s.recall_mspd) / 3.0;
  return s;
}

}  // namespace cascade

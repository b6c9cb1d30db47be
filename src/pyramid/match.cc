// Scene orientation images, LINE2D response maps and the flat and hierarchical searches.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/progress.h"
#include "pyramid/pyramid.h"

namespace cascade {
namespace {

constexpr int kMaxResponse = 255;

// Similarity tables: kLut[m][o][bits] = 255 x the best similarity between a template feature
// of modality m and orientation bin o and any of the bins set in `bits`. Gradients (bins of
// 22.5 deg modulo 180 deg): |cos| of the angle between the bins; normals (bins of 45 deg
// around the optical axis): cos of the angle, clamped at 0.
struct SimilarityTables {
  uint8_t lut[2][8][256];
  SimilarityTables() {
    for (int m = 0; m < 2; ++m) {
      for (int o = 0; o < 8; ++o) {
        for (int bits = 0; bits < 256; ++bits) {
          double best = 0.0;
          for (int b = 0; b < 8; ++b) {
            if (!(bits & (1 << b))) continue;
            int k = std::abs(o - b);
            k = std::min(k, 8 - k);
            const double s =
                m == 0 ? std::abs(std::cos(k * M_PI / 8)) : std::max(0.0, std::cos(k * M_PI / 4));
            best = std::max(best, s);
          }
          lut[m][o][bits] = static_cast<uint8_t>(std::lround(kMaxResponse * best));
        }
      }
    }
  }
};

const SimilarityTables& Tables() {
  static const SimilarityTables tables;
  return tables;
}

// OR of the bits over the T x T neighbourhood centred on each pixel (offsets -(T-1)/2 ..
// T/2), separable: rows, then columns.
cv::Mat Spread(const cv::Mat& bits, int t) {
  const int lo = (t - 1) / 2, hi = t / 2;
  const int rows = bits.rows, cols = bits.cols;
  cv::Mat tmp = cv::Mat::zeros(rows, cols, CV_8U), out = cv::Mat::zeros(rows, cols, CV_8U);
  for (int y = 0; y < rows; ++y) {
    const uint8_t* s = bits.ptr<uint8_t>(y);
    uint8_t* d = tmp.ptr<uint8_t>(y);
    for (int o = -lo; o <= hi; ++o) {
      const int x0 = std::max(0, -o), x1 = std::min(cols, cols - o);
      for (int x = x0; x < x1; ++x) d[x] |= s[x + o];
    }
  }
  for (int y = 0; y < rows; ++y) {
    uint8_t* d = out.ptr<uint8_t>(y);
    for (int o = -lo; o <= hi; ++o) {
      const int yy = y + o;
      if (yy < 0 || yy >= rows) continue;
      const uint8_t* s = tmp.ptr<uint8_t>(yy);
      for (int x = 0; x < cols; ++x) d[x] |= s[x];
    }
  }
  return out;
}

// Bits 1 << bin of a CV_8U bin image (kInvalidBin -> 0), where `keep` (if not empty) is set.
cv::Mat BinBits(const cv::Mat& bins, const cv::Mat& keep) {
  cv::Mat bits(bins.size(), CV_8U);
  for (int y = 0; y < bins.rows; ++y) {
    const uint8_t* b = bins.ptr<uint8_t>(y);
    const uint8_t* k = keep.empty() ? nullptr : keep.ptr<uint8_t>(y);
    uint8_t* o = bits.ptr<uint8_t>(y);
    for (int x = 0; x < bins.cols; ++x) {
      o[x] = (b[x] < 8 && (!k || k[x])) ? static_cast<uint8_t>(1u << b[x]) : 0;
    }
  }
  return bits;
}

// acc[k] += src[k]: the inner loop of the linearised evaluation (vectorised; an AVX2 clone
// where the CPU has it).
__attribute__((target_clones("avx2", "default"))) void AddResponses(uint16_t* __restrict acc,
                                                                    const uint8_t* __restrict src,
                                                                    int n) {
  for (int k = 0; k < n; ++k) acc[k] = static_cast<uint16_t>(acc[k] + src[k]);
}

// Lattice extent of template positions: top-left lattice x' in [0, vx], y' in [0, vy].
bool LatticeRange(const PyramidTemplate& t, const PyramidScene& s, int* vx, int* vy) {
  if (t.features.empty()) return false;
  const int step = s.window_step;
  *vx = s.lin_cols - 1 - (t.max_dx - t.min_dx) / step;
  *vy = s.lin_rows - 1 - (t.max_dy - t.min_dy) / step;
  return *vx >= 0 && *vy >= 0;
}

struct Evaluation {
  int sum = -1;      // sum of the responses, -1 when not evaluated
  int x = 0, y = 0;  // top-left, px (a lattice position)
};

// Among the lattice positions with the maximal sum, the one nearest to their mean: a spread
// template scores the same over a plateau of positions around the true one (up to T px wide),
// and the first one in scan order would be biased to the top left.
class TieBreak {
 public:
  explicit TieBreak(int max) : max_(max) {}
  void Add(int sum, int x, int y) {
    if (sum != max_) return;
    sx_ += x;
    sy_ += y;
    ++n_;
  }
  Evaluation Best(const uint16_t* sums, int stride, int vx, int vy, int step) const {
    Evaluation e;
    if (n_ == 0) return e;
    const double mx = static_cast<double>(sx_) / n_, my = static_cast<double>(sy_) / n_;
    double best = 1e300;
    for (int y = 0; y <= vy; ++y) {
      for (int x = 0; x <= vx; ++x) {
        if (sums[y * stride + x] != max_) continue;
        const double d = (x - mx) * (x - mx) + (y - my) * (y - my);
        if (d < best) {
          best = d;
          e.x = x * step;
          e.y = y * step;
        }
      }
    }
    e.sum = max_;
    return e;
  }

 private:
  int max_;
  long sx_ = 0, sy_ = 0, n_ = 0;
};

// Best position of `t` over the whole image with the linearised response maps.
Evaluation EvaluateFull(const PyramidTemplate& t, const PyramidScene& s,
                        std::vector<uint16_t>& acc) {
  Evaluation best;
  int vx, vy;
  if (!LatticeRange(t, s, &vx, &vy)) return best;
  const int step = s.window_step, lc = s.lin_cols;
  const int n = (vy + 1) * lc;
  acc.assign(n, 0);
  for (const PyramidFeature& f : t.features) {
    const int fx = f.dx - t.min_dx, fy = f.dy - t.min_dy;
    const std::vector<uint8_t>& lin =
        s.linear[((f.modality * 8 + f.bin) * step + fy % step) * step + fx % step];
    if (lin.empty()) continue;
    AddResponses(acc.data(), lin.data() + (fy / step) * lc + fx / step, n);
  }
  int max = -1;
  for (int y = 0; y <= vy; ++y) {
    const uint16_t* a = acc.data() + y * lc;
    for (int x = 0; x <= vx; ++x) max = std::max<int>(max, a[x]);
  }
  TieBreak ties(max);
  for (int y = 0; y <= vy; ++y) {
    const uint16_t* a = acc.data() + y * lc;
    for (int x = 0; x <= vx; ++x) ties.Add(a[x], x, y);
  }
  return ties.Best(acc.data(), lc, vx, vy, step);
}

// Sum of the responses of `t` with its top-left at (x, y), from the spread bits directly.
int SumAt(const PyramidTemplate& t, const cv::Mat& grad, const cv::Mat& normal, int x, int y) {
  const SimilarityTables& tables = Tables();
  int sum = 0;
  for (const PyramidFeature& f : t.features) {
    const cv::Mat& bits = f.modality == 0 ? grad : normal;
    if (bits.empty()) continue;
    const uint8_t b = bits.at<uint8_t>(y + f.dy - t.min_dy, x + f.dx - t.min_dx);
    sum += tables.lut[f.modality][f.bin][b];
  }
  return sum;
}

int FloorDiv(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
int CeilDiv(int a, int b) { return -FloorDiv(-a, b); }

// Best lattice position of `t` at `level` within `radius` of the top-left (px, py).
Evaluation EvaluateLocal(const PyramidTemplate& t, const PyramidScene& s, int level, int px, int py,
                         int radius) {
  Evaluation best;
  int vx, vy;
  if (!LatticeRange(t, s, &vx, &vy)) return best;
  const int step = s.window_step;
  // Lattice indices l with |l step - v| <= radius.
  auto lattice_lo = [&](int v) { return std::max(0, CeilDiv(v - radius, step)); };
  auto lattice_hi = [&](int v) { return FloorDiv(v + radius, step); };
  const int x0 = lattice_lo(px), x1 = std::min(vx, lattice_hi(px));
  const int y0 = lattice_lo(py), y1 = std::min(vy, lattice_hi(py));
  const cv::Mat& g = s.spread_gradient[level - 1];
  const cv::Mat& nm = s.spread_normal.empty() ? cv::Mat() : s.spread_normal[level - 1];
  if (x1 < x0 || y1 < y0) return best;
  const int w = x1 - x0 + 1, h = y1 - y0 + 1;
  std::vector<uint16_t> sums(static_cast<size_t>(w) * h);
  int max = -1;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int sum = SumAt(t, g, nm, (x0 + x) * step, (y0 + y) * step);
      sums[y * w + x] = static_cast<uint16_t>(sum);
      max = std::max(max, sum);
    }
  }
  TieBreak ties(max);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) ties.Add(sums[y * w + x], x, y);
  }
  best = ties.Best(sums.data(), w, w - 1, h - 1, step);
  best.x += x0 * step;
  best.y += y0 * step;
  return best;
}

double ScoreOf(const PyramidTemplate& t, int sum) {
  return t.features.empty() ? 0.0 : static_cast<double>(sum) / (kMaxResponse * t.features.size());
}

PyramidMatch MakeMatch(const TemplatePyramid& p, int id, const Evaluation& e) {
  const PyramidTemplate& t = p.templates[id];
  PyramidMatch m;
  m.template_id = id;
  m.position = cv::Point(e.x - t.min_dx, e.y - t.min_dy);
  m.box = cv::Rect(e.x, e.y, t.max_dx - t.min_dx + 1, t.max_dy - t.min_dy + 1);
  m.score = ScoreOf(t, e.sum);
  // Rotate the template pose so that its optical axis goes through the anchor pixel.
  const Camera& c = p.camera;
  const Eigen::Vector3d ray =
      Eigen::Vector3d((m.position.x - c.cx()) / c.fx(), (m.position.y - c.cy()) / c.fy(), 1.0)
          .normalized();
  const Eigen::Matrix3d r_ray =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ray).toRotationMatrix();
  m.cam_from_model = Rigid3d(r_ray, Eigen::Vector3d::Zero()) * t.cam_from_model;
  return m;
}

void SortAndCap(std::vector<PyramidMatch>* matches, int max_results) {
  std::stable_sort(matches->begin(), matches->end(),
                   [](const PyramidMatch& a, const PyramidMatch& b) { return a.score > b.score; });
  if (static_cast<int>(matches->size()) > max_results) matches->resize(max_results);
}

}  // namespace

PyramidScene ComputePyramidScene(const RgbdFrame& frame, const TemplatePyramid& pyramid,
                                 const PyramidSearchOptions& search, bool exhaustive) {
  search.Check();
  Timer timer;
  const PyramidFeatureOptions& fo = pyramid.options.features;
  CASCADE_INPUT_CHECK(!frame.rgb.empty() && frame.rgb.type() == CV_8UC3,
                      frame.name << ": the pyramid search needs an 8-bit colour image");
  const int levels = exhaustive ? 1 : search.num_levels;
  CASCADE_INPUT_CHECK(levels <= static_cast<int>(pyramid.levels.size()),
                      "pyramid.search.num_levels (" << levels << ") exceeds the "
                                                    << pyramid.levels.size()
                                                    << " levels of the pyramid");
  PyramidScene s;
  s.width = frame.rgb.cols;
  s.height = frame.rgb.rows;
  s.window_step = search.window_step;
  s.camera = frame.camera;

  const ColorGradients g = ComputeColorGradients(frame.rgb, fo.gradients);
  cv::Mat keep;
  if (fo.edges == EdgeMode::kCanny) {
    cv::Mat blurred;  // a buffer of its own: never blur the caller's image in place
    if (fo.gradients.blur_size > 1) {
      cv::GaussianBlur(frame.rgb, blurred, cv::Size(fo.gradients.blur_size, fo.gradients.blur_size),
                       0);
    } else {
      blurred = frame.rgb;
    }
    std::vector<cv::Mat> channels;
    cv::split(blurred, channels);
    keep = cv::Mat::zeros(frame.rgb.size(), CV_8U);
    for (const cv::Mat& c : channels) {
      cv::Mat e;
      cv::Canny(c, e, fo.canny_low, fo.canny_high, 3, true);
      keep |= e;
    }
  }
  s.gradient_bits = BinBits(g.orientation, keep);
  if (fo.use_normals && frame.HasDepth()) {
    s.normal_bits =
        BinBits(QuantizeNormals(EstimateNormals(frame.depth, frame.camera, fo.normals)), {});
  }
  for (int level = 1; level <= levels; ++level) {
    s.spread_gradient.push_back(Spread(s.gradient_bits, search.SpreadAt(level)));
    if (!s.normal_bits.empty()) {
      s.spread_normal.push_back(Spread(s.normal_bits, search.SpreadAt(level)));
    }
  }

  // Linearised response maps of the level searched over the whole image.
  s.full_level = levels;
  const int step = s.window_step;
  s.lin_cols = s.width / step;
  s.lin_rows = s.height / step;
  const SimilarityTables& tables = Tables();
  s.linear.assign(2 * 8 * step * step, {});
  const size_t size = static_cast<size_t>(s.lin_cols) * s.lin_rows + s.lin_cols;  // + padding
  for (int m = 0; m < 2; ++m) {
    const cv::Mat* spread =
        m == 0 ? &s.spread_gradient[levels - 1]
               : (s.spread_normal.empty() ? nullptr : &s.spread_normal[levels - 1]);
    if (!spread) continue;
    for (int o = 0; o < 8; ++o) {
      const uint8_t* lut = tables.lut[m][o];
      for (int i = 0; i < step; ++i) {
        for (int j = 0; j < step; ++j) {
          std::vector<uint8_t>& lin = s.linear[((m * 8 + o) * step + i) * step + j];
          lin.assign(size, 0);
          for (int y = 0; y < s.lin_rows; ++y) {
            const uint8_t* row = spread->ptr<uint8_t>(y * step + i);
            uint8_t* out = lin.data() + static_cast<size_t>(y) * s.lin_cols;
            for (int x = 0; x < s.lin_cols; ++x) out[x] = lut[row[x * step + j]];
          }
        }
      }
    }
  }
  s.compute_ms = timer.ElapsedMs();
  return s;
}

double ScoreTemplateAt(const PyramidTemplate& t, const PyramidScene& scene, int level, int x,
                       int y) {
  CASCADE_CHECK(level >= 1 && level <= static_cast<int>(scene.spread_gradient.size()),
                "scene has no spread image for level " << level);
  if (t.features.empty()) return -1.0;
  if (x < 0 || y < 0 || x + t.max_dx - t.min_dx >= scene.width ||
      y + t.max_dy - t.min_dy >= scene.height) {
    return -1.0;
  }
  const cv::Mat& nm = scene.spread_normal.empty() ? cv::Mat() : scene.spread_normal[level - 1];
  return ScoreOf(t, SumAt(t, scene.spread_gradient[level - 1], nm, x, y));
}

std::vector<PyramidMatch> MatchExhaustive(const TemplatePyramid& pyramid, const PyramidScene& scene,
                                          const PyramidSearchOptions& search,
                                          PyramidMatchStats* stats) {
  search.Check();
  CASCADE_INPUT_CHECK(scene.full_level == 1 && scene.window_step == search.window_step,
                      "the exhaustive search needs a scene computed for it (exhaustive = true)");
  Timer timer;
  std::vector<PyramidMatch> out;
  std::vector<uint16_t> acc;
  const double threshold = search.ThresholdAt(1);
  int matched = 0;
  for (const PyramidTemplate& t : pyramid.templates) {
    const Evaluation e = EvaluateFull(t, scene, acc);
    if (e.sum < 0) continue;
    ++matched;
    if (ScoreOf(t, e.sum) >= threshold) out.push_back(MakeMatch(pyramid, t.id, e));
  }
  SortAndCap(&out, search.max_results);
  if (stats) {
    stats->matched_per_level = {matched};
    stats->templates_matched = matched;
    stats->scene_ms = scene.compute_ms;
    stats->match_ms = timer.ElapsedMs();
  }
  return out;
}

std::vector<PyramidMatch> MatchPyramid(const TemplatePyramid& pyramid, const PyramidScene& scene,
                                       const PyramidSearchOptions& search,
                                       PyramidMatchStats* stats) {
  search.Check();
  const int levels = search.num_levels;
  if (levels == 1) return MatchExhaustive(pyramid, scene, search, stats);
  CASCADE_INPUT_CHECK(levels <= static_cast<int>(pyramid.levels.size()),
                      "pyramid.search.num_levels (" << levels << ") exceeds the "
                                                    << pyramid.levels.size()
                                                    << " levels of the pyramid");
  CASCADE_INPUT_CHECK(scene.full_level == levels && scene.window_step == search.window_step,
                      "the scene was computed for another search (num_levels or window_step)");
  Timer timer;
  std::vector<int> matched(levels, 0);

  // Candidates: point index at their level and where they matched.
  struct Candidate {
    int point;
    Evaluation eval;
    double score;
  };
  auto keep_best = [&](std::vector<Candidate>* c, int level) {
    const double threshold = search.ThresholdAt(level);
    c->erase(std::remove_if(c->begin(), c->end(),
                            [&](const Candidate& x) { return x.score < threshold; }),
             c->end());
    std::stable_sort(c->begin(), c->end(),
                     [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  };

  // Top level over the whole image.
  std::vector<Candidate> candidates;
  std::vector<uint16_t> acc;
  const PyramidLevel& top = pyramid.levels[levels - 1];
  for (int p = 0; p < top.size(); ++p) {
    const PyramidTemplate& t = pyramid.templates[top.templates[p]];
    const Evaluation e = EvaluateFull(t, scene, acc);
    if (e.sum < 0) continue;
    ++matched[levels - 1];
    candidates.push_back({p, e, ScoreOf(t, e.sum)});
  }
  keep_best(&candidates, levels);
  if (static_cast<int>(candidates.size()) > search.num_tracked) {
    candidates.resize(search.num_tracked);
  }

  // Track down: the children of each candidate near where it matched.
  for (int level = levels - 1; level >= 1 && !candidates.empty(); --level) {
    const PyramidLevel& parent_level = pyramid.levels[level];  // level + 1 (1-based)
    const PyramidLevel& child_level = pyramid.levels[level - 1];
    std::map<int, Evaluation> evals;
    for (const Candidate& c : candidates) {
      const PyramidTemplate& parent = pyramid.templates[parent_level.templates[c.point]];
      const int ax = c.eval.x - parent.min_dx, ay = c.eval.y - parent.min_dy;  // anchor
      for (int k = parent_level.child_offsets[c.point]; k < parent_level.child_offsets[c.point + 1];
           ++k) {
        const int child = parent_level.child_ids[k];
        const PyramidTemplate& t = pyramid.templates[child_level.templates[child]];
        const Evaluation e =
            EvaluateLocal(t, scene, level, ax + t.min_dx, ay + t.min_dy, search.track_radius);
        auto [it, inserted] = evals.emplace(child, e);
        if (!inserted && e.sum > it->second.sum) it->second = e;
      }
    }
    std::vector<Candidate> next;
    for (const auto& [child, e] : evals) {
      if (e.sum < 0) continue;
      ++matched[level - 1];
      next.push_back({child, e, ScoreOf(pyramid.templates[child_level.templates[child]], e.sum)});
    }
    keep_best(&next, level);
    if (level > 1 && static_cast<int>(next.size()) > search.num_tracked) {
      next.resize(search.num_tracked);
    }
    candidates = std::move(next);
  }
  std::vector<PyramidMatch> out;
  // After the loop, `candidates` holds level-1 points (level-1 point index = template id) if
  // the search reached level 1, else it is empty.
  for (const Candidate& c : candidates) out.push_back(MakeMatch(pyramid, c.point, c.eval));
  SortAndCap(&out, search.max_results);
  if (stats) {
    stats->matched_per_level = matched;
    stats->templates_matched = 0;
    for (int m : matched) stats->templates_matched += m;
    stats->scene_ms = scene.compute_ms;
    stats->match_ms = timer.ElapsedMs();
  }
  return out;
}

std::vector<PyramidMatch> MatchPyramid(const TemplatePyramid& pyramid, const RgbdFrame& frame,
                                       const PyramidSearchOptions& search,
                                       PyramidMatchStats* stats) {
  const PyramidScene scene = ComputePyramidScene(frame, pyramid, search, false);
  return MatchPyramid(pyramid, scene, search, stats);
}

std::vector<PyramidMatch> MatchExhaustive(const TemplatePyramid& pyramid, const RgbdFrame& frame,
                                          const PyramidSearchOptions& search,
                                          PyramidMatchStats* stats) {
  const PyramidScene scene = ComputePyramidScene(frame, pyramid, search, true);
  return MatchExhaustive(pyramid, scene, search, stats);
}

}  // namespace cascade

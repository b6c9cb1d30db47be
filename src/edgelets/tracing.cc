// The Hough-based index of edgelets (§3.4), stripes (§3.3), constellation tracing along the fixed
// path and the quantised descriptor (§3.1).
#include <omp.h>

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "core/progress.h"
#include "edgelets/edgelets.h"

namespace cascade {

namespace {

double WrapPi(double a) {  // [0, pi)
  a = std::fmod(a, M_PI);
  if (a < 0) a += M_PI;
  return a >= M_PI ? 0.0 : a;
}

uint64_t SplitMix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

}  // namespace

HoughIndex::HoughIndex(const std::vector<Edgelet>& edgelets, const cv::Size& image,
                       double alpha_step, double r_step)
    : edgelets_(&edgelets), alpha_step_(alpha_step), r_step_(r_step) {
  CASCADE_CHECK(alpha_step > 0 && r_step > 0, "HoughIndex: steps must be positive");
  columns_ = std::max(1, static_cast<int>(std::lround(M_PI / alpha_step)));
  alpha_step_ = M_PI / columns_;
  const double diagonal = std::hypot(image.width, image.height) + 1;
  r_min_ = -diagonal;
  rows_ = static_cast<int>(std::ceil(2 * diagonal / r_step_)) + 1;
  const size_t n = edgelets.size();
  const size_t bins = static_cast<size_t>(columns_) * rows_;
  std::vector<uint32_t> row_of(n * columns_);
  std::vector<float> d_of(n * columns_);
  start_.assign(bins + 1, 0);
  for (int c = 0; c < columns_; ++c) {
    const double a = c * alpha_step_;
    const double nx = std::cos(a), ny = std::sin(a);
    for (size_t i = 0; i < n; ++i) {
      const cv::Point2f& p = edgelets[i].mid;
      const double r = nx * p.x + ny * p.y;
      int row = static_cast<int>((r - r_min_) / r_step_);
      row = std::clamp(row, 0, rows_ - 1);
      row_of[c * n + i] = static_cast<uint32_t>(row);
      d_of[c * n + i] = static_cast<float>(-ny * p.x + nx * p.y);
      ++start_[static_cast<size_t>(c) * rows_ + row + 1];
    }
  }
  for (size_t b = 0; b < bins; ++b) start_[b + 1] += start_[b];
  position_.resize(n * columns_);
  index_.resize(n * columns_);
  std::vector<uint32_t> fill(start_.begin(), start_.end() - 1);
  for (int c = 0; c < columns_; ++c)
    for (size_t i = 0; i < n; ++i) {
      const size_t b = static_cast<size_t>(c) * rows_ + row_of[c * n + i];
      const uint32_t k = fill[b]++;
      position_[k] = d_of[c * n + i];
      index_[k] = static_cast<int>(i);
    }
  // Insertion sort per list: edgelets come about sorted by y, then x, so each entry lies close to
  // its place (§3.4).
  for (size_t b = 0; b < bins; ++b) {
    for (uint32_t k = start_[b] + 1; k < start_[b + 1]; ++k) {
      const float d = position_[k];
      const int idx = index_[k];
      uint32_t j = k;
      while (j > start_[b] && position_[j - 1] > d) {
        position_[j] = position_[j - 1];
        index_[j] = index_[j - 1];
        --j;
      }
      position_[j] = d;
      index_[j] = idx;
    }
  }
}

void HoughIndex::Stripe(const cv::Point2f& from, double direction, double half_width,
                        double min_distance, double max_distance,
                        std::vector<std::pair<float, int>>* out) const {
  const double ux = std::cos(direction), uy = std::sin(direction);
  // Lines along u have their normal at direction + pi/2.
  int c = static_cast<int>(std::lround(WrapPi(direction + M_PI / 2) / alpha_step_));
  if (c >= columns_) c -= columns_;
  const double a = c * alpha_step_;
  const double nx = std::cos(a), ny = std::sin(a);
  const double tx = -ny, ty = nx;
  const double sense = tx * ux + ty * uy >= 0 ? 1.0 : -1.0;
  // The column's lines are off the ray's direction by up to half a column: widen the rows.
  const double slack = max_distance * std::sin(0.5 * alpha_step_) + 0.5;
  const double r0 = nx * from.x + ny * from.y;
  const double d0 = tx * from.x + ty * from.y;
  const int row0 = std::max(0, static_cast<int>((r0 - half_width - slack - r_min_) / r_step_));
  const int row1 =
      std::min(rows_ - 1, static_cast<int>((r0 + half_width + slack - r_min_) / r_step_));
  const float lo = static_cast<float>(sense > 0 ? d0 + min_distance - slack : d0 - max_distance);
  const float hi = static_cast<float>(sense > 0 ? d0 + max_distance : d0 - min_distance + slack);
  const std::vector<Edgelet>& e = *edgelets_;
  for (int row = row0; row <= row1; ++row) {
    const size_t b = static_cast<size_t>(c) * rows_ + row;
    const float* begin = position_.data() + start_[b];
    const float* end = position_.data() + start_[b + 1];
    const float* it = std::lower_bound(begin, end, lo);
    for (; it != end && *it <= hi; ++it) {
      const int i = index_[it - position_.data()];
      const double qx = e[i].mid.x - from.x, qy = e[i].mid.y - from.y;
      const double along = ux * qx + uy * qy;
      const double across = std::abs(-uy * qx + ux * qy);
      if (across <= half_width && along >= min_distance && along <= max_distance)
        out->push_back({static_cast<float>(along), i});
    }
  }
}

void StripeExhaustive(const std::vector<Edgelet>& edgelets, const cv::Point2f& from,
                      double direction, double half_width, double min_distance, double max_distance,
                      std::vector<std::pair<float, int>>* out) {
  const double ux = std::cos(direction), uy = std::sin(direction);
  for (size_t i = 0; i < edgelets.size(); ++i) {
    const double qx = edgelets[i].mid.x - from.x, qy = edgelets[i].mid.y - from.y;
    const double along = ux * qx + uy * qy;
    if (along < min_distance || along > max_distance) continue;
    if (std::abs(-uy * qx + ux * qy) <= half_width)
      out->push_back({static_cast<float>(along), static_cast<int>(i)});
  }
}

void TracingOptions::Check() const {
  CASCADE_INPUT_CHECK(
      path.size() >= 2 && path.size() + 1 <= kMaxConstellation,
      "edgelets.tracing.path_deg must hold 2 to " << kMaxConstellation - 1 << " angles");
  for (double a : path)
    CASCADE_INPUT_CHECK(std::isfinite(a) && std::abs(a) <= 2 * M_PI,
                        "edgelets.tracing.path_deg: angles must lie in [-360, 360]");
  CASCADE_INPUT_CHECK(stripe_width > 0, "edgelets.tracing.stripe_width_px must be positive");
  CASCADE_INPUT_CHECK(min_distance > 0 && min_distance < max_distance,
                      "edgelets.tracing: 0 < min_distance_px < max_distance_px");
  CASCADE_INPUT_CHECK(alpha_step > 0 && alpha_step <= M_PI / 8,
                      "edgelets.tracing.alpha_step_deg must lie in (0, 22.5]");
  CASCADE_INPUT_CHECK(r_step > 0, "edgelets.tracing.r_step_px must be positive");
  CASCADE_INPUT_CHECK(bounce >= 1 && bounce <= 8, "edgelets.tracing.bounce must lie in [1, 8]");
  CASCADE_INPUT_CHECK(detect_bounce >= 1 && detect_bounce <= 16,
                      "edgelets.tracing.detect_bounce must lie in [1, 16]");
  CASCADE_INPUT_CHECK(traces >= 1 && traces <= 64, "edgelets.tracing.traces must lie in [1, 64]");
}

std::vector<Constellation> TraceConstellations(const std::vector<Edgelet>& edgelets,
                                               const cv::Size& image, double scale,
                                               const TracingOptions& options, bool enumerate,
                                               uint64_t seed, TracingSummary* summary) {
  Timer timer;
  const int m = options.Size();
  const double half_width = 0.5 * options.stripe_width * scale;
  const double dmin = options.min_distance * scale, dmax = options.max_distance * scale;
  std::unique_ptr<HoughIndex> index;
  if (options.hough)
    index =
        std::make_unique<HoughIndex>(edgelets, image, options.alpha_step, options.r_step * scale);
  const int n = static_cast<int>(edgelets.size());
  const int threads = std::max(1, omp_get_max_threads());
  std::vector<std::vector<std::vector<Constellation>>> per_start(n);
  std::vector<long long> queries(threads, 0);

  auto stripe = [&](const cv::Point2f& from, double direction, const Constellation& c, int take,
                    std::vector<std::pair<float, int>>* found) {
    found->clear();
    if (index)
      index->Stripe(from, direction, half_width, dmin, dmax, found);
    else
      StripeExhaustive(edgelets, from, direction, half_width, dmin, dmax, found);
    // Not an edgelet of the constellation already.
    found->erase(std::remove_if(found->begin(), found->end(),
                                [&](const std::pair<float, int>& f) {
                                  for (int k = 0; k < c.size; ++k)
                                    if (c.index[k] == f.second) return true;
                                  return false;
                                }),
                 found->end());
    const int keep = std::min<int>(take, static_cast<int>(found->size()));
    std::partial_sort(found->begin(), found->begin() + keep, found->end());
    found->resize(keep);
  };
  auto step_direction = [&](const Constellation& c) {
    const cv::Point2f& a = edgelets[c.index[c.size - 2]].mid;
    const cv::Point2f& b = edgelets[c.index[c.size - 1]].mid;
    return std::atan2(b.y - a.y, b.x - a.x) + options.path[c.size - 1];
  };

#pragma omp parallel
  {
    const int tid = omp_get_thread_num();
    std::vector<std::pair<float, int>> found;
    std::vector<std::vector<std::pair<float, int>>> level(m);
#pragma omp for schedule(dynamic, 16)
    for (int i = 0; i < n; ++i) {
      std::vector<Constellation>& mine = per_start[i].emplace_back();
      for (int sense = 0; sense < 2; ++sense) {
        Constellation c;
        c.index[0] = i;
        c.size = 1;
        const double first = edgelets[i].angle + options.path[0] + sense * M_PI;
        if (enumerate) {
          // Depth-first over the `bounce` closest at each step.
          std::vector<int> choice(m, 0);
          stripe(edgelets[i].mid, first, c, options.bounce, &level[1]);
          ++queries[tid];
          int depth = 1;  // level[depth] holds the choices for edgelet `depth`
          while (depth >= 1) {
            if (choice[depth] >= static_cast<int>(level[depth].size())) {
              choice[depth] = 0;
              --depth;
              c.size = depth;
              if (depth >= 1) ++choice[depth];
              continue;
            }
            c.index[depth] = level[depth][choice[depth]].second;
            c.size = depth + 1;
            if (c.size == m) {
              mine.push_back(c);
              ++choice[depth];
              continue;
            }
            stripe(edgelets[c.index[depth]].mid, step_direction(c), c, options.bounce,
                   &level[depth + 1]);
            ++queries[tid];
            ++depth;
            choice[depth] = 0;
          }
        } else {
          uint64_t state = SplitMix(seed ^ SplitMix(2 * static_cast<uint64_t>(i) + sense));
          const size_t before = mine.size();
          for (int t = 0; t < options.traces; ++t) {
            c.size = 1;
            double direction = first;
            while (c.size < m) {
              stripe(edgelets[c.index[c.size - 1]].mid, direction, c, options.detect_bounce,
                     &found);
              ++queries[tid];
              if (found.empty()) break;
              state = SplitMix(state);
              c.index[c.size] = found[state % found.size()].second;
              ++c.size;
              if (c.size < m) direction = step_direction(c);
            }
            if (c.size == 1) break;  // no second edgelet: the same for every trace
            if (c.size < m) continue;
            bool seen = false;
            for (size_t k = before; k < mine.size() && !seen; ++k)
              seen = std::equal(c.index.begin(), c.index.begin() + m, mine[k].index.begin());
            if (!seen) mine.push_back(c);
          }
        }
      }
    }
  }
  std::vector<Constellation> out;
  for (auto& s : per_start)
    for (auto& v : s) out.insert(out.end(), v.begin(), v.end());
  if (summary) {
    summary->starts += 2LL * n;
    for (long long q : queries) summary->stripe_queries += q;
    summary->constellations += static_cast<long long>(out.size());
    summary->ms += timer.ElapsedMs();
  }
  return out;
}

void DescriptorOptions::Check() const {
  CASCADE_INPUT_CHECK(phi_bins >= 2 && phi_bins <= 64,
                      "edgelets.descriptor.phi_bins must lie in [2, 64]");
  CASCADE_INPUT_CHECK(
      delta_log_step > 0.01 && delta_log_max > 0 && delta_log_max / delta_log_step <= 64,
      "edgelets.descriptor: delta_log_step in (0.01, ...) and at most 64 bins "
      "up to delta_log_max");
}

uint64_t ConstellationKey(const std::vector<Edgelet>& edgelets, const Constellation& c,
                          const DescriptorOptions& options) {
  const int delta_bins =
      2 * static_cast<int>(std::ceil(options.delta_log_max / options.delta_log_step)) + 1;
  uint64_t key = static_cast<uint64_t>(c.size);
  for (int k = 0; k + 1 < c.size; ++k) {
    const double phi = WrapPi(edgelets[c.index[k + 1]].angle - edgelets[c.index[k]].angle);
    const int bin =
        std::min(options.phi_bins - 1, static_cast<int>(phi / (M_PI / options.phi_bins)));
    key = key * options.phi_bins + bin;
  }
  auto gap = [&](int k) {
    const cv::Point2f d = edgelets[c.index[k + 1]].mid - edgelets[c.index[k]].mid;
    return std::max(1e-3, static_cast<double>(std::hypot(d.x, d.y)));
  };
  for (int k = 0; k + 2 < c.size; ++k) {
    double l = std::log(gap(k + 1) / gap(k));
    l = std::clamp(l, -options.delta_log_max, options.delta_log_max);
    const int bin = std::clamp(
        static_cast<int>(std::floor((l + options.delta_log_max) / options.delta_log_step)), 0,
        delta_bins - 1);
    key = key * delta_bins + bin;
  }
  return key;
}

}  // namespace cascade

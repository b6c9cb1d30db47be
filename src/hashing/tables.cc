#include "hashing/tables.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <random>
#include <set>
#include <unordered_map>

#include "core/errors.h"
#include "core/progress.h"

namespace cascade {
namespace {

// n log2 n for integer counts.
inline double NLogN(uint32_t n) { return n > 1 ? n * std::log2(static_cast<double>(n)) : 0.0; }

// Entropy (bits) of a histogram over n samples given sum of c log2 c.
inline double EntropyFromSum(double n, double sum_nlogn) {
  return n > 0 ? std::log2(n) - sum_nlogn / n : 0.0;
}

// Keys of every spec (rows) for every template (columns).
std::vector<uint16_t> KeyMatrix(const std::vector<TableSpec>& specs, int depth_bins,
                                const std::vector<const Template*>& templates) {
  const size_t n = templates.size();
  std::vector<uint16_t> keys(specs.size() * n);
#pragma omp parallel for schedule(static)
  for (long c = 0; c < static_cast<long>(specs.size()); ++c) {
    for (size_t t = 0; t < n; ++t) {
      keys[c * n + t] = HashKey(specs[c], depth_bins, templates[t]->grid.data());
    }
  }
  return keys;
}

// Symbol index of a key for counting arrays: the invalid key goes last.
inline uint32_t Symbol(uint16_t key, uint32_t num_bins) {
  return key == kInvalidKey ? num_bins : key;
}

double KeysEntropy(const uint16_t* keys, size_t n, uint32_t num_bins,
                   std::vector<uint32_t>& counts) {
  if (counts.size() != num_bins + 1) counts.assign(num_bins + 1, 0);
  for (size_t t = 0; t < n; ++t) ++counts[Symbol(keys[t], num_bins)];
  double sum = 0;
  for (size_t t = 0; t < n; ++t) {
    uint32_t& c = counts[Symbol(keys[t], num_bins)];
    sum += NLogN(c);
    c = 0;  // leaves the array zeroed for the next call
  }
  return EntropyFromSum(static_cast<double>(n), sum);
}

// Partition of the templates by their joint key so far.
struct Groups {
  std::vector<uint32_t> id;  // per template
  uint32_t count = 1;

  explicit Groups(size_t n) : id(n, 0) {}
  void Reset() {
    std::fill(id.begin(), id.end(), 0);
    count = 1;
  }
  // Refines the partition by one table's keys; returns the joint entropy afterwards.
  double Refine(const uint16_t* keys) {
    std::unordered_map<uint64_t, uint32_t> next;
    next.reserve(id.size() * 2);
    std::vector<uint32_t> sizes;
    for (size_t t = 0; t < id.size(); ++t) {
      const uint64_t pair = (static_cast<uint64_t>(id[t]) << 16) | keys[t];
      auto [it, inserted] = next.emplace(pair, static_cast<uint32_t>(sizes.size()));
      if (inserted) sizes.push_back(0);
      ++sizes[it->second];
      id[t] = it->second;
    }
    count = static_cast<uint32_t>(sizes.size());
    double sum = 0;
    for (uint32_t s : sizes) sum += NLogN(s);
    return EntropyFromSum(static_cast<double>(id.size()), sum);
  }
};

}  // namespace

void HashingOptions::Check() const {
  CASCADE_INPUT_CHECK(num_tables >= 1 && num_tables <= 65535,
                      "hashing.num_tables must be in [1, 65535] (got " << num_tables << ")");
  CASCADE_INPUT_CHECK(num_candidates >= num_tables,
                      "hashing.num_candidates must be >= hashing.num_tables (got "
                          << num_candidates << " < " << num_tables << ")");
  CASCADE_INPUT_CHECK(depth_bins >= 1 && depth_bins <= kMaxDepthBins,
                      "hashing.depth_bins must be in [1, "
                          << kMaxDepthBins << "] (got " << depth_bins << "; hash keys are 16-bit)");
  CASCADE_INPUT_CHECK(selection_templates >= 16, "hashing.selection_templates must be >= 16 (got "
                                                     << selection_templates << ")");
  CASCADE_INPUT_CHECK(saturation_bits >= 0, "hashing.saturation_bits must be >= 0");
  CASCADE_INPUT_CHECK(
      entry_depth_margin >= 0 && entry_depth_margin <= 100,
      "hashing.entry_depth_margin must be in [0, 100] mm (got " << entry_depth_margin << ")");
  CASCADE_INPUT_CHECK(entry_normal_margin >= 0 && entry_normal_margin < M_PI / 8,
                      "hashing.entry_normal_margin_deg must be in [0, 22.5) degrees (got "
                          << entry_normal_margin * 180 / M_PI << ")");
  CASCADE_INPUT_CHECK(min_tables_per_template >= 0 && min_tables_per_template <= num_tables,
                      "hashing.min_tables_per_template must be in [0, hashing.num_tables] (got "
                          << min_tables_per_template << ")");
  CASCADE_INPUT_CHECK(max_coverage_tables >= 0 && max_coverage_tables <= num_tables,
                      "hashing.max_coverage_tables must be in [0, hashing.num_tables] (got "
                          << max_coverage_tables << ")");
  CASCADE_INPUT_CHECK(scaled_entry_bin_fraction >= 0 && scaled_entry_bin_fraction <= 1,
                      "hashing.scaled_entry_bin_fraction must be in [0, 1] (got "
                          << scaled_entry_bin_fraction << ")");
}

HashTables::HashTables(int grid_size, int depth_bins, std::vector<HashTable> tables,
                       uint32_t num_templates, bool check_sorted)
    : grid_size_(grid_size),
      depth_bins_(depth_bins),
      num_templates_(num_templates),
      tables_(std::move(tables)) {
  for (const HashTable& table : tables_) {
    if (!check_sorted) break;
    const size_t bins = table.offsets.empty() ? 0 : table.offsets.size() - 1;
    for (size_t k = 0; k < bins; ++k)
      for (uint32_t i = table.offsets[k] + 1; i < table.offsets[k + 1]; ++i)
        CASCADE_CHECK(table.ids[i - 1] < table.ids[i], "hash table bin " << k << " is not sorted");
  }
  // A template entered in several bins of a table (multi-entry) counts once for the table.
  tables_per_template_.assign(num_templates_, 0);
  std::vector<uint32_t> last_table(num_templates_, 0);
  for (uint32_t h = 0; h < tables_.size(); ++h)
    for (uint32_t id : tables_[h].ids)
      if (id < num_templates_ && last_table[id] != h + 1) {
        last_table[id] = h + 1;
        ++tables_per_template_[id];
      }
}

bool HashTables::operator==(const HashTables& o) const {
  if (grid_size_ != o.grid_size_ || depth_bins_ != o.depth_bins_ ||
      num_templates_ != o.num_templates_ || tables_.size() != o.tables_.size()) {
    return false;
  }
  for (size_t i = 0; i < tables_.size(); ++i) {
    const HashTable &a = tables_[i], &b = o.tables_[i];
    if (a.spec.points != b.spec.points || a.spec.bounds2 != b.spec.bounds2 ||
        a.spec.bounds3 != b.spec.bounds3 || a.offsets != b.offsets || a.ids != b.ids) {
      return false;
    }
  }
  return true;
}

std::vector<float> EqualFrequencyBounds(std::vector<float>& values, int bins) {
  std::vector<float> bounds;
  if (values.empty()) return std::vector<float>(bins - 1, 0.0f);
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  for (int k = 1; k < bins; ++k) {
    // The k-th quantile; when it falls into a run of equal values (planar faces give exactly
    // equal depth differences in many views), the boundary goes before or after the run,
    // whichever leaves the count below it closer to k n / bins. Boundaries lie halfway
    // between neighbouring distinct values.
    const size_t target = std::min(n - 1, k * n / bins);
    const float x = values[target];
    const size_t lo = std::lower_bound(values.begin(), values.end(), x) - values.begin();
    const size_t hi = std::upper_bound(values.begin(), values.end(), x) - values.begin();
    const double want = static_cast<double>(k) * n / bins;
    float bound;
    if (std::abs(lo - want) <= std::abs(hi - want) || hi == n) {
      bound = lo > 0 ? 0.5f * (values[lo - 1] + x) : x;
    } else {
      bound = 0.5f * (x + values[hi]);
    }
    if (!bounds.empty()) bound = std::max(bound, bounds.back());
    bounds.push_back(bound);
  }
  return bounds;
}

std::vector<std::array<int, 3>> RandomTriplets(int count, int grid_points, unsigned seed) {
  CASCADE_CHECK(grid_points >= 3, "need at least 3 grid points");
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> pick(0, grid_points - 1);
  std::set<std::array<int, 3>> seen;
  std::vector<std::array<int, 3>> triplets;
  const long long possible =
      static_cast<long long>(grid_points) * (grid_points - 1) * (grid_points - 2) / 6;
  while (static_cast<int>(triplets.size()) < count &&
         static_cast<long long>(seen.size()) < possible) {
    std::array<int, 3> t{pick(rng), pick(rng), pick(rng)};
    if (t[0] == t[1] || t[0] == t[2] || t[1] == t[2]) continue;
    std::array<int, 3> sorted = t;
    std::sort(sorted.begin(), sorted.end());
    if (!seen.insert(sorted).second) continue;
    triplets.push_back(t);
  }
  return triplets;
}

std::vector<TableSpec> LearnTableSpecs(const std::vector<std::array<int, 3>>& triplets,
                                       const std::vector<const Template*>& templates,
                                       int depth_bins) {
  std::vector<TableSpec> specs(triplets.size());
#pragma omp parallel for schedule(dynamic, 16)
  for (long i = 0; i < static_cast<long>(triplets.size()); ++i) {
    TableSpec& s = specs[i];
    s.points = triplets[i];
    std::vector<float> d2, d3;
    d2.reserve(templates.size());
    d3.reserve(templates.size());
    for (const Template* t : templates) {
      const GridSample& a = t->grid[s.points[0]];
      const GridSample& b = t->grid[s.points[1]];
      const GridSample& c = t->grid[s.points[2]];
      if (!a.valid || !b.valid || !c.valid) continue;
      d2.push_back(b.depth - a.depth);
      d3.push_back(c.depth - a.depth);
    }
    s.bounds2 = EqualFrequencyBounds(d2, depth_bins);
    s.bounds3 = EqualFrequencyBounds(d3, depth_bins);
  }
  return specs;
}

double TableEntropy(const TableSpec& spec, int depth_bins,
                    const std::vector<const Template*>& templates) {
  const std::vector<uint16_t> keys = KeyMatrix({spec}, depth_bins, templates);
  std::vector<uint32_t> counts;
  const uint32_t bins = depth_bins * depth_bins * kNormalTriples;
  return KeysEntropy(keys.data(), keys.size(), bins, counts);
}

double JointEntropy(const std::vector<TableSpec>& specs, int depth_bins,
                    const std::vector<const Template*>& templates) {
  const size_t n = templates.size();
  if (n == 0) return 0.0;
  const std::vector<uint16_t> keys = KeyMatrix(specs, depth_bins, templates);
  Groups groups(n);
  double h = 0.0;
  for (size_t c = 0; c < specs.size(); ++c) h = groups.Refine(&keys[c * n]);
  return h;
}

double GroupedJointEntropy(const std::vector<TableSpec>& specs, int depth_bins,
                           const std::vector<const Template*>& templates, double saturation_bits) {
  const size_t n = templates.size();
  if (n == 0 || specs.empty()) return 0.0;
  const std::vector<uint16_t> keys = KeyMatrix(specs, depth_bins, templates);
  double total = 0.0, current = 0.0;
  int in_group = 0;
  Groups groups(n);
  for (size_t c = 0; c < specs.size(); ++c) {
    Groups trial = groups;
    const double h = trial.Refine(&keys[c * n]);
    if (in_group > 0 && h - current < saturation_bits) {
      total += current;
      groups.Reset();
      current = groups.Refine(&keys[c * n]);
      in_group = 1;
    } else {
      groups = std::move(trial);
      current = h;
      ++in_group;
    }
  }
  return total + current;
}

std::vector<TableSpec> SelectTables(const std::vector<TableSpec>& candidates, int depth_bins,
                                    const std::vector<const Template*>& templates,
                                    const HashingOptions& options) {
  const size_t n = templates.size(), m = candidates.size();
  const int wanted = std::min<int>(options.num_tables, static_cast<int>(m));
  const uint32_t num_bins = depth_bins * depth_bins * kNormalTriples;
  const std::vector<uint16_t> keys = KeyMatrix(candidates, depth_bins, templates);

  std::vector<double> own(m);
#pragma omp parallel
  {
    std::vector<uint32_t> counts;
#pragma omp for schedule(static)
    for (long c = 0; c < static_cast<long>(m); ++c) {
      own[c] = KeysEntropy(&keys[c * n], n, num_bins, counts);
    }
  }

  std::vector<double> nlogn(n + 1);
  for (size_t i = 0; i <= n; ++i) nlogn[i] = NLogN(static_cast<uint32_t>(i));

  std::vector<char> used(m, 0);
  std::vector<TableSpec> selected;
  Groups groups(n);
  double current = 0.0;
  int in_group = 0;
  // Templates ordered by group, for the groups with more than one member.
  std::vector<uint32_t> order;
  std::vector<std::pair<uint32_t, uint32_t>> spans;  // [begin, end) in `order`

  auto best_own = [&]() {
    long best = -1;
    for (size_t c = 0; c < m; ++c) {
      if (!used[c] && (best < 0 || own[c] > own[best])) best = static_cast<long>(c);
    }
    return best;
  };
  auto rebuild_spans = [&]() {
    order.resize(n);
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t a, uint32_t b) { return groups.id[a] < groups.id[b]; });
    spans.clear();
    for (size_t i = 0; i < n;) {
      size_t j = i + 1;
      while (j < n && groups.id[order[j]] == groups.id[order[i]]) ++j;
      if (j - i > 1) spans.emplace_back(static_cast<uint32_t>(i), static_cast<uint32_t>(j));
      i = j;
    }
  };

  while (static_cast<int>(selected.size()) < wanted) {
    long choice = -1;
    if (in_group > 0) {
      // Joint entropy after adding c: log2 n - (sum over groups and keys of k log2 k) / n.
      std::vector<double> score(m, std::numeric_limits<double>::infinity());
#pragma omp parallel
      {
        std::vector<uint32_t> counts(num_bins + 1, 0);
        std::vector<uint32_t> touched;
#pragma omp for schedule(dynamic, 32)
        for (long c = 0; c < static_cast<long>(m); ++c) {
          if (used[c]) continue;
          const uint16_t* k = &keys[c * n];
          double sum = 0;
          for (const auto& [begin, end] : spans) {
            touched.clear();
            for (uint32_t i = begin; i < end; ++i) {
              const uint32_t s = Symbol(k[order[i]], num_bins);
              if (counts[s]++ == 0) touched.push_back(s);
            }
            for (uint32_t s : touched) {
              sum += nlogn[counts[s]];
              counts[s] = 0;
            }
          }
          score[c] = sum;
        }
      }
      long best = -1;
      for (size_t c = 0; c < m; ++c) {
        if (used[c]) continue;
        if (best < 0 || score[c] < score[best] - 1e-9 ||
            (std::abs(score[c] - score[best]) <= 1e-9 && own[c] > own[best])) {
          best = static_cast<long>(c);
        }
      }
      const double h = best >= 0 ? EntropyFromSum(static_cast<double>(n), score[best]) : 0.0;
      if (best >= 0 && h - current >= options.saturation_bits) choice = best;
    }
    if (choice < 0) {
      // New group: the remaining candidate with the largest own entropy.
      groups.Reset();
      in_group = 0;
      choice = best_own();
      if (choice < 0) break;
    }
    used[choice] = 1;
    selected.push_back(candidates[choice]);
    current = groups.Refine(&keys[choice * n]);
    ++in_group;
    rebuild_spans();
  }
  return selected;
}

int DepthProbes(const std::vector<float>& bounds, float value, float margin, int* out) {
  const int q = DepthBin(bounds, value);
  int n = 0;
  out[n++] = q;
  if (margin > 0) {
    if (q > 0 && value - bounds[q - 1] < margin) out[n++] = q - 1;
    if (q < static_cast<int>(bounds.size()) && bounds[q] - value <= margin) out[n++] = q + 1;
  }
  return n;
}

int NeighbourKeys(const TableSpec& spec, int depth_bins, const GridSample& a, const GridSample& b,
                  const GridSample& c, const uint8_t alt[3], float depth_margin, uint16_t* keys) {
  int q2[3], q3[3];
  const int n2 = DepthProbes(spec.bounds2, b.depth - a.depth, depth_margin, q2);
  const int n3 = DepthProbes(spec.bounds3, c.depth - a.depth, depth_margin, q3);
  const uint8_t na[2] = {a.normal_bin, alt[0]};
  const uint8_t nb[2] = {b.normal_bin, alt[1]};
  const uint8_t nc[2] = {c.normal_bin, alt[2]};
  const int ka = alt[0] < kHashNormalBins ? 2 : 1;
  const int kb = alt[1] < kHashNormalBins ? 2 : 1;
  const int kc = alt[2] < kHashNormalBins ? 2 : 1;
  int n = 0;
  for (int i2 = 0; i2 < n2; ++i2)
    for (int i3 = 0; i3 < n3; ++i3)
      for (int ia = 0; ia < ka; ++ia)
        for (int ib = 0; ib < kb; ++ib)
          for (int ic = 0; ic < kc; ++ic)
            keys[n++] = ComposeKey(depth_bins, q2[i2], q3[i3], na[ia], nb[ib], nc[ic]);
  return n;
}

int EntryKeys(const TableSpec& spec, int depth_bins, const GridSample* grid, double depth_margin,
              double normal_margin, uint16_t* keys) {
  const GridSample& a = grid[spec.points[0]];
  const GridSample& b = grid[spec.points[1]];
  const GridSample& c = grid[spec.points[2]];
  if (!a.valid || !b.valid || !c.valid) return 0;
  const uint8_t alt[3] = {NeighbourBinOfTurn(a.normal_bin, a.normal_turn, normal_margin),
                          NeighbourBinOfTurn(b.normal_bin, b.normal_turn, normal_margin),
                          NeighbourBinOfTurn(c.normal_bin, c.normal_turn, normal_margin)};
  return NeighbourKeys(spec, depth_bins, a, b, c, alt, static_cast<float>(depth_margin), keys);
}

HashTables FillHashTables(const std::vector<TableSpec>& specs,
                          const std::vector<Template>& templates, int grid_size, int depth_bins,
                          double entry_depth_margin, double entry_normal_margin,
                          size_t scaled_entry_cap) {
  const uint32_t num_bins = depth_bins * depth_bins * kNormalTriples;
  std::vector<HashTable> tables(specs.size());
#pragma omp parallel for schedule(dynamic, 1)
  for (long h = 0; h < static_cast<long>(specs.size()); ++h) {
    HashTable& table = tables[h];
    table.spec = specs[h];
    // Keys of template t: keys[first[t] .. first[t + 1]); those from its scaled grids (not
    // already among its own) are flagged in `scaled`.
    std::vector<uint16_t> keys;
    std::vector<uint8_t> scaled;
    std::vector<uint32_t> first(templates.size() + 1, 0);
    std::vector<uint32_t> own_count(num_bins, 0), scaled_count(num_bins, 0);
    uint16_t own[kMaxKeysPerTable], more[kMaxKeysPerTable];
    for (size_t t = 0; t < templates.size(); ++t) {
      const int n = EntryKeys(table.spec, depth_bins, templates[t].grid.data(), entry_depth_margin,
                              entry_normal_margin, own);
      const size_t begin = keys.size();
      for (int i = 0; i < n; ++i) {
        keys.push_back(own[i]);
        scaled.push_back(0);
        ++own_count[own[i]];
      }
      for (const auto& g : templates[t].scaled_grids) {
        const int m = EntryKeys(table.spec, depth_bins, g.data(), entry_depth_margin,
                                entry_normal_margin, more);
        for (int i = 0; i < m; ++i) {
          if (std::find(keys.begin() + begin, keys.end(), more[i]) != keys.end()) continue;
          keys.push_back(more[i]);
          scaled.push_back(1);
          ++scaled_count[more[i]];
        }
      }
      first[t + 1] = static_cast<uint32_t>(keys.size());
    }
    // A bin takes its scaled entries only while they keep it within the cap.
    std::vector<uint8_t> takes_scaled(num_bins);
    std::vector<uint32_t> offsets(num_bins + 1, 0);
    for (uint32_t k = 0; k < num_bins; ++k) {
      takes_scaled[k] = own_count[k] + scaled_count[k] <= scaled_entry_cap;
      offsets[k + 1] = offsets[k] + own_count[k] + (takes_scaled[k] ? scaled_count[k] : 0);
    }
    std::vector<uint32_t> ids(offsets[num_bins]);
    std::vector<uint32_t> fill(offsets.begin(), offsets.end() - 1);
    for (size_t t = 0; t < templates.size(); ++t)
      for (uint32_t i = first[t]; i < first[t + 1]; ++i)
        if (!scaled[i] || takes_scaled[keys[i]]) ids[fill[keys[i]]++] = static_cast<uint32_t>(t);
    table.offsets = std::move(offsets);
    table.ids = std::move(ids);
  }
  return HashTables(grid_size, depth_bins, std::move(tables),
                    static_cast<uint32_t>(templates.size()));
}

std::string HashingStats::Summary() const {
  char buf[1024];
  std::snprintf(buf, sizeof(buf),
                "%d tables over %u templates: %.1f %% of templates entered per table, "
                "in %.2f bins each, %.0f non-empty bins per table, bin length mean %.2f max %u; "
                "table entropy %.2f bits, grouped joint entropy %.1f bits; "
                "%d tables replaced for reachability, every reachable template in >= %u tables "
                "(%u below the target, %u with < 3 grid points) "
                "(selection %.0f ms, fill %.0f ms)",
                num_tables, num_templates, 100.0 * mean_valid_fraction, mean_bins_per_entry,
                mean_nonempty_bins, mean_bin_length, max_bin_length, mean_table_entropy,
                grouped_joint_entropy, coverage_tables, min_tables_per_template, below_min_tables,
                unreachable, selection_ms, fill_ms);
  return buf;
}

namespace {

// Valid grid points of each template as a bit set (words per template: ceil(points / 64)).
struct ValidSets {
  int words = 0;
  std::vector<uint64_t> bits;
  std::vector<int> counts;  // valid points per template

  ValidSets(const std::vector<Template>& templates, int grid_points)
      : words((grid_points + 63) / 64),
        bits(templates.size() * words, 0),
        counts(templates.size(), 0) {
    for (size_t t = 0; t < templates.size(); ++t) {
      for (int p = 0; p < grid_points; ++p) {
        if (!templates[t].grid[p].valid) continue;
        bits[t * words + p / 64] |= uint64_t{1} << (p % 64);
        ++counts[t];
      }
    }
  }
  bool Has(size_t t, int p) const { return (bits[t * words + p / 64] >> (p % 64)) & 1; }
  bool Covers(size_t t, const std::array<int, 3>& q) const {
    return Has(t, q[0]) && Has(t, q[1]) && Has(t, q[2]);
  }
};

}  // namespace

int EnsureTemplateCoverage(const std::vector<Template>& templates, int grid_points,
                           const HashingOptions& options,
                           std::vector<std::array<int, 3>>* triplets) {
  const int target = options.min_tables_per_template;
  if (target <= 0 || options.max_coverage_tables <= 0 || triplets->empty()) return 0;
  const ValidSets valid(templates, grid_points);
  const size_t n = templates.size();
  const size_t h = triplets->size();
  std::vector<int> count(n, 0);
  std::vector<char> is_coverage(h, 0);
  auto recount = [&] {
#pragma omp parallel for schedule(static)
    for (long t = 0; t < static_cast<long>(n); ++t) {
      int c = 0;
      for (const auto& q : *triplets) c += valid.Covers(t, q);
      count[t] = c;
    }
  };
  // What a template below the target would still gain from one more table.
  auto need = [&](size_t t) { return valid.counts[t] >= 3 ? std::max(0, target - count[t]) : 0; };
  std::mt19937_64 rng(options.seed + 104729u);
  int replaced = 0;
  recount();
  while (replaced < options.max_coverage_tables) {
    long worst = -1;
    for (size_t t = 0; t < n; ++t) {
      if (need(t) > 0 && (worst < 0 || count[t] < count[worst])) worst = static_cast<long>(t);
    }
    if (worst < 0) break;
    // Candidates: random triplets on the least-entered template's valid points.
    std::vector<int> points;
    for (int p = 0; p < grid_points; ++p)
      if (valid.Has(worst, p)) points.push_back(p);
    std::uniform_int_distribution<size_t> pick(0, points.size() - 1);
    std::vector<std::array<int, 3>> candidates;
    for (int k = 0; k < 256; ++k) {
      std::array<int, 3> q{points[pick(rng)], points[pick(rng)], points[pick(rng)]};
      if (q[0] == q[1] || q[0] == q[2] || q[1] == q[2]) continue;
      candidates.push_back(q);
    }
    if (candidates.empty()) break;
    std::vector<double> gain(candidates.size(), 0.0);
#pragma omp parallel for schedule(dynamic, 8)
    for (long c = 0; c < static_cast<long>(candidates.size()); ++c) {
      double g = 0;
      for (size_t t = 0; t < n; ++t)
        if (need(t) > 0 && valid.Covers(t, candidates[c])) g += need(t);
      gain[c] = g;
    }
    const size_t best = std::max_element(gain.begin(), gain.end()) - gain.begin();
    // The table to give up: the one whose loss leaves the least new shortfall, the latest
    // selected among equals (the greedy selection's last tables add the least entropy).
    std::vector<double> cost(h, 0.0);
#pragma omp parallel for schedule(dynamic, 4)
    for (long j = 0; j < static_cast<long>(h); ++j) {
      if (is_coverage[j]) {
        cost[j] = std::numeric_limits<double>::max();
        continue;
      }
      double c = 0;
      for (size_t t = 0; t < n; ++t)
        if (valid.counts[t] >= 3 && count[t] <= target && valid.Covers(t, (*triplets)[j])) ++c;
      cost[j] = c;
    }
    size_t give_up = h;
    for (size_t j = h; j-- > 0;) {
      if (!is_coverage[j] && (give_up == h || cost[j] < cost[give_up])) give_up = j;
    }
    if (give_up == h || gain[best] <= cost[give_up]) break;
    (*triplets)[give_up] = candidates[best];
    is_coverage[give_up] = 1;
    ++replaced;
    recount();
  }
  return replaced;
}

HashTables BuildHashTables(const std::vector<Template>& templates, int grid_size,
                           const HashingOptions& options, HashingStats* stats) {
  options.Check();
  CASCADE_INPUT_CHECK(!templates.empty(), "hashing: no templates to build tables from");
  const int grid_points = grid_size * grid_size;
  for (const Template& t : templates) {
    CASCADE_CHECK(static_cast<int>(t.grid.size()) == grid_points,
                  "template grid has " << t.grid.size() << " samples, expected " << grid_points);
  }
  Timer selection_timer;
  std::vector<const Template*> all(templates.size());
  for (size_t i = 0; i < templates.size(); ++i) all[i] = &templates[i];
  std::vector<const Template*> subset = all;
  if (static_cast<int>(subset.size()) > options.selection_templates) {
    std::mt19937_64 rng(options.seed + 7919u);
    std::shuffle(subset.begin(), subset.end(), rng);
    subset.resize(options.selection_templates);
  }
  const auto triplets = RandomTriplets(options.num_candidates, grid_points, options.seed);
  const std::vector<TableSpec> candidates = LearnTableSpecs(triplets, subset, options.depth_bins);
  const std::vector<TableSpec> chosen =
      SelectTables(candidates, options.depth_bins, subset, options);
  std::vector<std::array<int, 3>> chosen_triplets;
  for (const TableSpec& s : chosen) chosen_triplets.push_back(s.points);
  const int coverage_tables =
      EnsureTemplateCoverage(templates, grid_points, options, &chosen_triplets);
  // Final boundaries from all training templates.
  const std::vector<TableSpec> final_specs =
      LearnTableSpecs(chosen_triplets, all, options.depth_bins);
  const double selection_ms = selection_timer.ElapsedMs();

  Timer fill_timer;
  const size_t scaled_entry_cap = static_cast<size_t>(options.scaled_entry_bin_fraction *
                                                      static_cast<double>(templates.size()));
  HashTables tables =
      FillHashTables(final_specs, templates, grid_size, options.depth_bins,
                     options.entry_depth_margin, options.entry_normal_margin, scaled_entry_cap);
  if (stats) {
    *stats = HashingStats();
    stats->selection_ms = selection_ms;
    stats->fill_ms = fill_timer.ElapsedMs();
    stats->num_tables = static_cast<int>(tables.size());
    stats->num_templates = tables.num_templates();
    stats->coverage_tables = coverage_tables;
    const ValidSets valid(templates, grid_points);
    stats->min_tables_per_template = std::numeric_limits<uint32_t>::max();
    for (size_t t = 0; t < templates.size(); ++t) {
      const uint32_t in = tables.tables_per_template()[t];
      if (valid.counts[t] < 3) {
        ++stats->unreachable;
        continue;
      }
      stats->min_tables_per_template = std::min(stats->min_tables_per_template, in);
      if (static_cast<int>(in) < options.min_tables_per_template) {
        ++stats->below_min_tables;
      }
    }
    if (stats->min_tables_per_template == std::numeric_limits<uint32_t>::max())
      stats->min_tables_per_template = 0;
    double entries = 0, nonempty = 0;
    for (const HashTable& t : tables.tables()) {
      entries += t.ids.size();
      for (size_t k = 0; k + 1 < t.offsets.size(); ++k) {
        const uint32_t len = t.offsets[k + 1] - t.offsets[k];
        if (len > 0) ++nonempty;
        stats->max_bin_length = std::max(stats->max_bin_length, len);
      }
    }
    const double nt = std::max<size_t>(1, tables.size());
    double entered = 0;
    for (uint16_t n : tables.tables_per_template()) entered += n;
    stats->mean_valid_fraction = entered / (nt * templates.size());
    stats->mean_bins_per_entry = entered > 0 ? entries / entered : 0.0;
    stats->mean_nonempty_bins = nonempty / nt;
    stats->mean_bin_length = nonempty > 0 ? entries / nonempty : 0.0;
    double own = 0;
    for (const TableSpec& s : final_specs) own += TableEntropy(s, options.depth_bins, subset);
    stats->mean_table_entropy = own / nt;
    stats->grouped_joint_entropy =
        GroupedJointEntropy(final_specs, options.depth_bins, subset, options.saturation_bits);
  }
  return tables;
}

}  // namespace cascade

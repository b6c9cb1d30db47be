#include "hashing/vote.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"

namespace cascade {

void VoteOptions::Check() const {
  CASCADE_INPUT_CHECK(min_votes >= 1, "hashing.min_votes must be >= 1 (got " << min_votes << ")");
  CASCADE_INPUT_CHECK(min_vote_ratio >= 0 && min_vote_ratio <= 1,
                      "hashing.min_vote_ratio must be in [0, 1] (got " << min_vote_ratio << ")");
  CASCADE_INPUT_CHECK(max_candidates >= 1,
                      "hashing.max_candidates must be >= 1 (got " << max_candidates << ")");
  CASCADE_INPUT_CHECK(depth_probe_margin >= 0, "hashing.depth_probe_margin must be >= 0 mm (got "
                                                   << depth_probe_margin << ")");
  CASCADE_INPUT_CHECK(
      max_bin_fraction > 0 && max_bin_fraction <= 1,
      "hashing.max_bin_fraction must be in (0, 1] (got " << max_bin_fraction << ")");
  CASCADE_INPUT_CHECK(min_capped_bin >= 0,
                      "hashing.min_capped_bin must be >= 0 (got " << min_capped_bin << ")");
  CASCADE_INPUT_CHECK(votes_per_table >= 0 && votes_per_table <= 1,
                      "hashing.votes_per_table must be in [0, 1] (got " << votes_per_table << ")");
  CASCADE_INPUT_CHECK(normal_probe_margin >= 0 && normal_probe_margin < M_PI / 8,
                      "hashing.normal_probe_margin_deg must be in [0, 22.5) degrees");
  CASCADE_INPUT_CHECK(depth_gate >= 0 && depth_gate <= 3,
                      "hashing.depth_gate must be in [0, 3] (got " << depth_gate << ")");
}

void CheckProbeMargins(const VoteOptions& vote, const HashingOptions& trained) {
  CASCADE_INPUT_CHECK(vote.depth_probe_margin == 0 || trained.entry_depth_margin == 0,
                      "hashing.depth_probe_margin must be 0 with a template DB trained with "
                      "multi-entry depths (entry_depth_margin "
                          << trained.entry_depth_margin
                          << " mm): a template would get two votes from one table");
  CASCADE_INPUT_CHECK(vote.normal_probe_margin == 0 || trained.entry_normal_margin == 0,
                      "hashing.normal_probe_margin_deg must be 0 with a template DB trained with "
                      "multi-entry normals (entry_normal_margin_deg "
                          << trained.entry_normal_margin * 180 / M_PI
                          << "): a template would get two votes from one table");
}

namespace {

// std::lower_bound without branches on the comparisons (conditional moves): the ids of a bin are
// random from one window to the next, so a branching search mispredicts half of its steps.
inline const uint32_t* LowerBound(const uint32_t* first, const uint32_t* last, uint32_t value) {
  ptrdiff_t n = last - first;
  if (n <= 0) return first;
  while (n > 1) {
    const ptrdiff_t half = n / 2;
    first = first[half - 1] < value ? first + half : first;
    n -= half;
  }
  return first + (*first < value);
}

}  // namespace

ObjectBins MakeObjectBins(const HashTables& tables, const std::vector<uint32_t>& object_first) {
  CASCADE_CHECK(object_first.size() >= 2 && object_first.back() == tables.num_templates(),
                "MakeObjectBins: object starts must end with the number of templates");
  ObjectBins out;
  out.num_objects = static_cast<int>(object_first.size()) - 1;
  const int num_bins = tables.NumBins();
  const size_t entries = static_cast<size_t>(out.num_objects) + 1;
  out.row_stride = 1;
  while (out.row_stride < entries && out.row_stride < 16) out.row_stride *= 2;
  if (out.row_stride < entries) out.row_stride = (entries + 15) / 16 * 16;
  out.bins_per_table = static_cast<size_t>(num_bins);
  const size_t count = tables.size() * out.bins_per_table * out.row_stride;
  if (count == 0) return out;
  const size_t bytes = (count * sizeof(uint32_t) + 63) / 64 * 64;
  out.bounds.reset(static_cast<uint32_t*>(std::aligned_alloc(64, bytes)));
  CASCADE_CHECK(out.bounds != nullptr, "MakeObjectBins: cannot allocate " << bytes << " bytes");
#pragma omp parallel for schedule(dynamic)
  for (int t = 0; t < static_cast<int>(tables.size()); ++t) {
    const HashTable& table = tables.tables()[t];
    for (int k = 0; k < num_bins; ++k) {
      const uint32_t* ids = table.ids.data();
      const uint32_t* begin_id = ids + table.offsets[k];
      const uint32_t* end_id = ids + table.offsets[k + 1];
      const uint32_t* p = begin_id;
      uint32_t* row = out.bounds.get() + (t * out.bins_per_table + k) * out.row_stride;
      for (int o = 0; o < out.num_objects; ++o) {
        while (p < end_id && *p < object_first[o]) ++p;
        row[o] = static_cast<uint32_t>(p - ids);
      }
      row[out.num_objects] = table.offsets[k + 1];
    }
  }
  return out;
}

int MinVotesFor(const VoteOptions& options, int tables_entered) {
  return std::max(options.min_votes,
                  static_cast<int>(std::lround(options.votes_per_table * tables_entered)));
}

size_t MaxVotingBin(const VoteOptions& options, uint32_t num_templates) {
  if (options.max_bin_fraction >= 1.0) return num_templates;
  return std::max<size_t>(static_cast<size_t>(options.min_capped_bin),
                          static_cast<size_t>(options.max_bin_fraction * num_templates));
}

std::vector<VoteCandidate> Vote(const HashTables& tables, std::span<const GridSample> grid,
                                const VoteOptions& options, VoteScratch* scratch,
                                const VoteFilter* filter) {
  CASCADE_CHECK(static_cast<int>(grid.size()) == tables.grid_size() * tables.grid_size(),
                "Vote: grid has " << grid.size() << " samples");
  VoteScratch local;
  VoteScratch& s = scratch ? *scratch : local;
  if (s.counts.size() != tables.num_templates() || s.stamp == 0xffff) {
    s.counts.assign(tables.num_templates(), 0);
    s.stamp = 0;
  }
  ++s.stamp;
  const int depth_bins = tables.depth_bins();
  const float margin = static_cast<float>(options.depth_probe_margin);
  const size_t max_bin = MaxVotingBin(options, tables.num_templates());
  const std::pair<uint32_t, uint32_t>* ranges =
      filter != nullptr && filter->num_ranges > 0 ? filter->ranges : nullptr;
  const int num_ranges = ranges ? filter->num_ranges : 0;
  // A template is written to `reached` when its count reaches min_votes, without a branch: at
  // most every template once, and one slot to overwrite.
  const size_t room = tables.num_templates() + 1;
  if (s.reached.size() < room) s.reached.resize(room);
  uint32_t* reached = s.reached.data();
  size_t num_reached = 0;
  uint32_t* counts = s.counts.data();
  const uint32_t stamp = s.stamp << 16;
  const uint32_t reach = stamp | static_cast<uint32_t>(options.min_votes);
  auto count_ids = [&](const uint32_t* p, const uint32_t* end) {
    for (; p < end; ++p) {
      const uint32_t id = *p;
      const uint32_t c = counts[id];
      const uint32_t next = (c & 0xffff0000u) == stamp ? c + 1 : stamp + 1;
      counts[id] = next;
      reached[num_reached] = id;
      num_reached += next == reach;
    }
  };
  // Counts the ids of one bin, only those in the allowed ranges when there are ranges.
  auto count_bin = [&](const uint32_t* begin, const uint32_t* end) {
    if (static_cast<size_t>(end - begin) > max_bin || begin == end) return;
    if (ranges == nullptr ||
        (num_ranges == 1 && *begin >= ranges[0].first && end[-1] < ranges[0].second)) {
      count_ids(begin, end);
      return;
    }
    const uint32_t* p = begin;
    for (int r = 0; r < num_ranges && p < end; ++r) {
      // Short bins are scanned (sequential reads), long ones searched.
      if (end - p > kScanBin) {
        p = LowerBound(p, end, ranges[r].first);
      } else {
        while (p < end && *p < ranges[r].first) ++p;
      }
      const uint32_t* q = end - p > kScanBin ? LowerBound(p, end, ranges[r].second) : p;
      while (q < end && *q < ranges[r].second) ++q;
      count_ids(p, q);
      p = q;
    }
  };
  // Counts bin `key` of table t: only the allowed objects' parts with ObjectBins.
  const ObjectBins* object_bins =
      filter != nullptr && filter->bins != nullptr && filter->objects != nullptr ? filter->bins
                                                                                 : nullptr;
  const int stride = object_bins ? object_bins->num_objects + 1 : 0;
  auto count_key = [&](size_t t, uint16_t key) {
    const uint32_t* ids = tables.tables()[t].ids.data();
    if (object_bins == nullptr) {
      const SharedArray<uint32_t>& offsets = tables.tables()[t].offsets;
      count_bin(ids + offsets[key], ids + offsets[key + 1]);
      return;
    }
    const uint32_t* row = object_bins->Row(t, key);
    if (row[stride - 1] - row[0] > max_bin) return;
    for (int i = 0; i < filter->num_objects; ++i) {
      const int o = filter->objects[i];
      count_ids(ids + row[o], ids + row[o + 1]);
    }
  };
  // Without multi-probe (no depth margin, no alternative normal bins) each table has one key.
  bool single_probe = margin == 0;
  for (const GridSample& g : grid) single_probe &= !g.valid || g.alt_normal_bin >= kHashNormalBins;
  const std::vector<HashTable>& all_tables = tables.tables();
  if (single_probe) {  // the default with multi-entry tables: the paper's one key per table
    // Three passes so that the memory reads of the tables overlap: the keys (prefetching their
    // bin offsets), the bins (prefetching their first ids), then the counting.
    const size_t n = all_tables.size();
    s.keys.resize(n);
    s.bins.resize(n);
    for (size_t t = 0; t < n; ++t) {
      const uint16_t key = HashKey(all_tables[t].spec, depth_bins, grid.data());
      s.keys[t] = key;
      if (key == kInvalidKey) continue;
      if (object_bins != nullptr) {
        __builtin_prefetch(object_bins->Row(t, key));
      } else {
        __builtin_prefetch(all_tables[t].offsets.data() + key);
      }
    }
    if (object_bins != nullptr) {
      if (filter->num_objects > 0) {
        for (size_t t = 0; t < n; ++t) {
          if (s.keys[t] == kInvalidKey) continue;
          const uint32_t* row = object_bins->Row(t, s.keys[t]);
          __builtin_prefetch(all_tables[t].ids.data() + row[filter->objects[0]]);
        }
      }
      for (size_t t = 0; t < n; ++t)
        if (s.keys[t] != kInvalidKey) count_key(t, s.keys[t]);
    } else {
      for (size_t t = 0; t < n; ++t) {
        const uint16_t key = s.keys[t];
        if (key == kInvalidKey) {
          s.bins[t] = {0, 0};
          continue;
        }
        const HashTable& table = all_tables[t];
        s.bins[t] = {table.offsets[key], table.offsets[key + 1]};
        __builtin_prefetch(table.ids.data() + s.bins[t].first);
      }
      for (size_t t = 0; t < n; ++t) {
        const uint32_t* ids = all_tables[t].ids.data();
        count_bin(ids + s.bins[t].first, ids + s.bins[t].second);
      }
    }
  } else {
    for (size_t t = 0; t < all_tables.size(); ++t) {
      const HashTable& table = all_tables[t];
      const GridSample& a = grid[table.spec.points[0]];
      const GridSample& b = grid[table.spec.points[1]];
      const GridSample& c = grid[table.spec.points[2]];
      if (!a.valid || !b.valid || !c.valid) continue;
      uint16_t keys[kMaxKeysPerTable];
      const uint8_t alt[3] = {a.alt_normal_bin, b.alt_normal_bin, c.alt_normal_bin};
      const int num_keys = NeighbourKeys(table.spec, depth_bins, a, b, c, alt, margin, keys);
      for (int i = 0; i < num_keys; ++i) count_key(t, keys[i]);
    }
  }
  std::vector<VoteCandidate> out;
  const bool filtered = filter != nullptr && filter->template_object && filter->object_allowed;
  const std::vector<uint16_t>& entered = tables.tables_per_template();
  // Thresholds by tables entered: HashTables counts a template once per table, so at most the
  // number of tables.
  if (s.least_votes_min != options.min_votes || s.least_votes_slope != options.votes_per_table ||
      s.least_votes.size() != all_tables.size() + 1) {
    s.least_votes.resize(all_tables.size() + 1);
    for (size_t n = 0; n < s.least_votes.size(); ++n)
      s.least_votes[n] = MinVotesFor(options, static_cast<int>(n));
    s.least_votes_min = options.min_votes;
    s.least_votes_slope = options.votes_per_table;
  }
  const int* least_votes = s.least_votes.data();
  for (size_t i = 0; i < num_reached; ++i) {
    const uint32_t id = reached[i];
    const int votes = static_cast<int>(counts[id] & 0xffffu);
    if (votes >= least_votes[entered[id]] &&
        (!filtered || filter->object_allowed[filter->template_object[id]]))
      out.push_back({id, votes});
  }
  if (options.min_vote_ratio > 0 && !out.empty()) {
    int most = 0;
    for (const VoteCandidate& c : out) most = std::max(most, c.votes);
    const double least = options.min_vote_ratio * most;
    out.erase(std::remove_if(out.begin(), out.end(),
                             [&](const VoteCandidate& c) { return c.votes < least; }),
              out.end());
  }
  auto better = [](const VoteCandidate& a, const VoteCandidate& b) {
    return a.votes != b.votes ? a.votes > b.votes : a.template_id < b.template_id;
  };
  if (static_cast<int>(out.size()) > options.max_candidates) {
    std::partial_sort(out.begin(), out.begin() + options.max_candidates, out.end(), better);
    out.resize(options.max_candidates);
  } else {
    std::sort(out.begin(), out.end(), better);
  }
  return out;
}

VoteBreakdown& VoteBreakdown::operator+=(const VoteBreakdown& o) {
  tables += o.tables;
  window_valid += o.window_valid;
  depth2_misses += o.depth2_misses;
  depth3_misses += o.depth3_misses;
  normal_misses += o.normal_misses;
  votes += o.votes;
  points += o.points;
  point_normal_misses += o.point_normal_misses;
  return *this;
}

VoteBreakdown ExplainVote(const HashTables& tables, std::span<const GridSample> window,
                          std::span<const GridSample> templ, const HashingOptions& trained,
                          const VoteOptions& options) {
  const size_t points = static_cast<size_t>(tables.grid_size()) * tables.grid_size();
  CASCADE_CHECK(window.size() == points && templ.size() == points,
                "ExplainVote: grids of " << window.size() << " and " << templ.size()
                                         << " samples, expected " << points);
  const float margin = static_cast<float>(options.depth_probe_margin);
  const float entry_margin = static_cast<float>(trained.entry_depth_margin);
  VoteBreakdown out;
  for (const HashTable& table : tables.tables()) {
    const auto& p = table.spec.points;
    const GridSample* t[3] = {&templ[p[0]], &templ[p[1]], &templ[p[2]]};
    if (!t[0]->valid || !t[1]->valid || !t[2]->valid) continue;
    ++out.tables;
    const GridSample* w[3] = {&window[p[0]], &window[p[1]], &window[p[2]]};
    if (!w[0]->valid || !w[1]->valid || !w[2]->valid) continue;
    ++out.window_valid;
    // The window's probed bins against the template's entered bins (multi-probe, multi-entry).
    auto depth_agrees = [&](const std::vector<float>& bounds, int k) {
      int probes[3], entries[3];
      const int n = DepthProbes(bounds, w[k]->depth - w[0]->depth, margin, probes);
      const int m = DepthProbes(bounds, t[k]->depth - t[0]->depth, entry_margin, entries);
      for (int i = 0; i < m; ++i)
        if (std::find(probes, probes + n, entries[i]) != probes + n) return true;
      return false;
    };
    const bool d2 = depth_agrees(table.spec.bounds2, 1);
    const bool d3 = depth_agrees(table.spec.bounds3, 2);
    bool normals = true;
    for (int k = 0; k < 3; ++k) {
      ++out.points;
      const uint8_t entered[2] = {
          t[k]->normal_bin,
          NeighbourBinOfTurn(t[k]->normal_bin, t[k]->normal_turn, trained.entry_normal_margin)};
      bool agrees = false;
      for (uint8_t bin : entered)
        agrees |= bin < kHashNormalBins && (bin == w[k]->normal_bin || bin == w[k]->alt_normal_bin);
      if (!agrees) {
        ++out.point_normal_misses;
        normals = false;
      }
    }
    out.depth2_misses += !d2;
    out.depth3_misses += !d3;
    out.normal_misses += !normals;
    out.votes += d2 && d3 && normals;
  }
  return out;
}

}  // namespace cascade

// The hash tables (hashing/tables.h) and the vote (hashing/vote.h), on tables built by hand and
// on those of a trained DB.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <set>

#include "core/errors.h"
#include "hashing/tables.h"
#include "hashing/vote.h"
#include "support/trained_db.h"

namespace cascade {
namespace {

constexpr double kDeg = M_PI / 180;

class TrainedDb : public testing::TrainedDb {
 protected:
  // Every vote reported: no threshold, no candidate limit, no bin cap.
  static VoteOptions EveryVote() {
    VoteOptions vote;
    vote.min_votes = 1;
    vote.votes_per_table = 0;
    vote.max_candidates = 1 << 20;
    vote.max_bin_fraction = 1.0;
    vote.min_vote_ratio = 0;
    return vote;
  }
};

TEST(Hashing, OptionsCheck) {
  EXPECT_NO_THROW(HashingOptions().Check());
  // Check() refuses `o` with a message naming `key`.
  auto expect_refused = [](const HashingOptions& o, const std::string& key) {
    try {
      o.Check();
      ADD_FAILURE() << key << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  HashingOptions o;
  o.scaled_entry_bin_fraction = -0.1;
  expect_refused(o, "hashing.scaled_entry_bin_fraction");
  o = HashingOptions();
  o.num_candidates = 50;  // fewer than num_tables
  expect_refused(o, "num_candidates");
  // Every key of the largest allowed depth_bins fits the 16-bit keys; one more does not.
  o = HashingOptions();
  o.depth_bins = kMaxDepthBins;
  EXPECT_NO_THROW(o.Check());
  EXPECT_LT(kMaxDepthBins * kMaxDepthBins * kNormalTriples, kInvalidKey);
  o.depth_bins = kMaxDepthBins + 1;
  EXPECT_GE(o.depth_bins * o.depth_bins * kNormalTriples, kInvalidKey);
  EXPECT_THROW(o.Check(), InputError);
  o = HashingOptions();
  o.entry_normal_margin = 25 * kDeg;  // more than half a 45-degree bin
  EXPECT_THROW(o.Check(), InputError);
  o.entry_normal_margin = 0;
  o.entry_depth_margin = -1;
  EXPECT_THROW(o.Check(), InputError);
}

// Each out-of-range vote setting is refused with a message naming its config key.
TEST(Hashing, VoteOptionsCheckNamesTheKey) {
  EXPECT_NO_THROW(VoteOptions().Check());
  const std::vector<std::pair<std::string, void (*)(VoteOptions&)>> bad = {
      {"hashing.min_votes", [](VoteOptions& o) { o.min_votes = 0; }},
      {"hashing.max_candidates", [](VoteOptions& o) { o.max_candidates = 0; }},
      {"hashing.min_vote_ratio", [](VoteOptions& o) { o.min_vote_ratio = 1.5; }},
      {"hashing.depth_probe_margin", [](VoteOptions& o) { o.depth_probe_margin = -1; }},
      {"hashing.max_bin_fraction", [](VoteOptions& o) { o.max_bin_fraction = 0; }},
      {"hashing.max_bin_fraction", [](VoteOptions& o) { o.max_bin_fraction = 1.5; }},
      {"hashing.votes_per_table", [](VoteOptions& o) { o.votes_per_table = -0.1; }},
      {"hashing.votes_per_table", [](VoteOptions& o) { o.votes_per_table = 1.5; }},
      {"hashing.normal_probe_margin_deg", [](VoteOptions& o) { o.normal_probe_margin = -0.1; }},
      {"hashing.normal_probe_margin_deg",
       [](VoteOptions& o) { o.normal_probe_margin = 23 * kDeg; }},
      {"hashing.depth_gate", [](VoteOptions& o) { o.depth_gate = -1; }},
      {"hashing.depth_gate", [](VoteOptions& o) { o.depth_gate = 4; }}};
  for (const auto& [key, spoil] : bad) {
    VoteOptions o;
    spoil(o);
    try {
      o.Check();
      ADD_FAILURE() << key << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
}

// Multi-probe on a multi-entry DB would count a template twice in a table: a probe margin is
// refused on the part of the key that the tables have multi-entered, and only there.
TEST(Hashing, ProbeMarginsAreRefusedOnMultiEnteredKeys) {
  const HashingOptions trained;  // both parts multi-entered
  ASSERT_GT(trained.entry_depth_margin, 0);
  ASSERT_GT(trained.entry_normal_margin, 0);
  EXPECT_NO_THROW(CheckProbeMargins(VoteOptions(), trained));
  auto refusal = [](const VoteOptions& vote, const HashingOptions& trained) -> std::string {
    try {
      CheckProbeMargins(vote, trained);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  VoteOptions depth;
  depth.depth_probe_margin = 3;
  EXPECT_NE(refusal(depth, trained).find("hashing.depth_probe_margin"), std::string::npos);
  EXPECT_NE(refusal(depth, trained).find("multi-entry depths"), std::string::npos);
  VoteOptions normals;
  normals.normal_probe_margin = 8 * kDeg;
  EXPECT_NE(refusal(normals, trained).find("hashing.normal_probe_margin_deg"), std::string::npos);
  EXPECT_NE(refusal(normals, trained).find("multi-entry normals"), std::string::npos);
  HashingOptions normals_entered = trained;
  normals_entered.entry_depth_margin = 0;  // depths probed, normals entered: one vote per table
  EXPECT_NO_THROW(CheckProbeMargins(depth, normals_entered));
  EXPECT_THROW(CheckProbeMargins(normals, normals_entered), InputError);
  HashingOptions depths_entered = trained;
  depths_entered.entry_normal_margin = 0;
  EXPECT_NO_THROW(CheckProbeMargins(normals, depths_entered));
  EXPECT_THROW(CheckProbeMargins(depth, depths_entered), InputError);
}

TEST(Hashing, RandomTripletsAreDistinctAndDeterministic) {
  const auto a = RandomTriplets(5000, 144, 7);
  const auto b = RandomTriplets(5000, 144, 7);
  const auto c = RandomTriplets(5000, 144, 8);
  ASSERT_EQ(a.size(), 5000u);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  std::set<std::array<int, 3>> seen;
  for (auto t : a) {
    EXPECT_TRUE(t[0] != t[1] && t[0] != t[2] && t[1] != t[2]);
    for (int p : t) EXPECT_TRUE(p >= 0 && p < 144);
    std::sort(t.begin(), t.end());
    EXPECT_TRUE(seen.insert(t).second);
  }
}

TEST(Hashing, KeyLayout) {
  std::vector<GridSample> grid(144);
  TableSpec spec;
  spec.points = {0, 1, 2};
  spec.bounds2 = {-10, -1, 1, 10};
  spec.bounds3 = {-10, -1, 1, 10};
  grid[0] = {500, 1, true};
  grid[1] = {505, 2, true};  // d2 - d1 = 5: bin 3
  grid[2] = {480, 7, true};  // d3 - d1 = -20: bin 0
  EXPECT_EQ(HashKey(spec, 5, grid.data()), ((3 * 5 + 0) * 8 + 1) * 64 + 2 * 8 + 7);
  grid[2].valid = false;
  EXPECT_EQ(HashKey(spec, 5, grid.data()), kInvalidKey);
  HashTables tables;
  EXPECT_EQ(tables.NumBins(), 12800);
}

TEST_F(TrainedDb, CountsAndFillStatistics) {
  ASSERT_EQ(db_->templates.size(), 18u * 5 * 5);
  ASSERT_EQ(db_->objects.size(), 1u);
  EXPECT_EQ(db_->objects[0].num_templates, 450u);
  EXPECT_EQ(db_->tables.size(), 100u);
  EXPECT_EQ(db_->tables.num_templates(), 450u);
  const HashingStats& s = report_.hashing;
  EXPECT_EQ(s.num_tables, 100);
  EXPECT_GT(s.mean_valid_fraction, 0.5);
  EXPECT_GE(s.mean_bin_length, 1.0);
  EXPECT_GE(s.max_bin_length, 1u);
  EXPECT_LE(s.max_bin_length, 450u);
  std::printf("%s\n", s.Summary().c_str());
  for (const HashTable& t : db_->tables.tables()) {
    ASSERT_EQ(t.offsets.size(), 12801u);
    EXPECT_EQ(t.offsets.back(), t.ids.size());
  }
  EXPECT_GT(db_->MinDepthEdgeCount(), 0);
  EXPECT_EQ(db_->objects[0].min_depth_edge_count, db_->MinDepthEdgeCount());
  EXPECT_NEAR(db_->theta_e, 0.3 * db_->objects[0].diameter, 1e-9);
}

// Each template is in exactly the bins of its EntryKeys (multi-entry, the default margins) and in
// none of a table whose three points are not all in its mask; a table counts once in
// tables_per_template however many of its bins hold the template.
TEST_F(TrainedDb, EachTemplateIsInTheBinsOfItsEntryKeysOnly) {
  ASSERT_GT(db_->hashing.entry_depth_margin, 0);
  ASSERT_GT(db_->hashing.entry_normal_margin, 0);
  std::vector<int> tables_in(db_->templates.size(), 0);
  int multi = 0;
  for (const HashTable& t : db_->tables.tables()) {
    std::vector<int> entered(db_->templates.size(), 0);
    for (uint32_t id : t.ids) ++entered[id];
    for (size_t i = 0; i < db_->templates.size(); ++i) {
      const auto& g = db_->templates[i].grid;
      const bool valid =
          g[t.spec.points[0]].valid && g[t.spec.points[1]].valid && g[t.spec.points[2]].valid;
      uint16_t keys[kMaxKeysPerTable];
      const int n =
          EntryKeys(t.spec, db_->tables.depth_bins(), g.data(), db_->hashing.entry_depth_margin,
                    db_->hashing.entry_normal_margin, keys);
      EXPECT_EQ(n > 0, valid);
      ASSERT_EQ(entered[i], n) << "template " << i;
      if (n > 0) {
        EXPECT_EQ(keys[0], HashKey(t.spec, db_->tables.depth_bins(), g.data()));
        ++tables_in[i];
      }
      multi += n > 1;
      for (int k = 0; k < n; ++k) {
        const uint32_t* begin = t.ids.data() + t.offsets[keys[k]];
        const uint32_t* end = t.ids.data() + t.offsets[keys[k] + 1];
        EXPECT_TRUE(std::binary_search(begin, end, static_cast<uint32_t>(i)));
      }
    }
  }
  EXPECT_GT(multi, 0);
  for (size_t i = 0; i < db_->templates.size(); ++i)
    EXPECT_EQ(db_->tables.tables_per_template()[i], tables_in[i]);
}

// Multi-entry: a template value within the margin of a bin boundary is entered on both sides, so
// that a window measuring just across the boundary votes for it with one probe per table.
TEST(Hashing, MultiEntryMatchesValuesAcrossABoundary) {
  constexpr int kDepthBins = 5;
  TableSpec spec;
  spec.points = {0, 5, 77};
  spec.bounds2 = spec.bounds3 = {-20, -5, 5, 20};
  auto grid_with = [](float d2, uint8_t bin0, uint8_t turn0) {
    std::vector<GridSample> g(144);
    for (GridSample& s : g) {
      s.depth = 500;
      s.normal_bin = 2;
      s.normal_turn = 2 * 32 + 16;  // mid-bin
      s.valid = true;
    }
    g[5].depth = 500 + d2;
    g[0].normal_bin = bin0;
    g[0].normal_turn = turn0;
    return g;
  };
  std::vector<Template> templates(2);
  templates[0].grid = grid_with(4.0f, 2, 2 * 32 + 16);   // d2 1 mm below the boundary at 5 mm
  templates[1].grid = grid_with(-10.0f, 2, 3 * 32 - 4);  // point 0: 4.9 degrees below bin 3
  uint16_t keys[kMaxKeysPerTable];
  EXPECT_EQ(EntryKeys(spec, kDepthBins, templates[0].grid.data(), 0, 0, keys), 1);
  EXPECT_EQ(keys[0], HashKey(spec, kDepthBins, templates[0].grid.data()));
  EXPECT_EQ(EntryKeys(spec, kDepthBins, templates[0].grid.data(), 3.0, 12 * kDeg, keys), 2);
  EXPECT_EQ(EntryKeys(spec, kDepthBins, templates[1].grid.data(), 3.0, 12 * kDeg, keys), 2);
  EXPECT_EQ(EntryKeys(spec, kDepthBins, templates[1].grid.data(), 3.0, 3 * kDeg, keys), 1);

  VoteOptions vote;
  vote.min_votes = 1;
  vote.votes_per_table = 0;
  vote.max_bin_fraction = 1.0;
  auto votes = [&](const HashTables& tables, std::span<const GridSample> window) {
    std::vector<int> out(2, 0);
    for (const VoteCandidate& c : Vote(tables, window, vote)) out[c.template_id] = c.votes;
    return out;
  };
  const std::vector<GridSample> deeper = grid_with(6.0f, 2, 2 * 32 + 16);   // d2 in bin 3
  const std::vector<GridSample> turned = grid_with(-10.0f, 3, 3 * 32 + 2);  // normal in bin 3
  const HashTables single = FillHashTables({spec}, templates, 12, kDepthBins);
  EXPECT_EQ(votes(single, deeper), (std::vector<int>{0, 0}));
  EXPECT_EQ(votes(single, turned), (std::vector<int>{0, 0}));
  const HashTables multi = FillHashTables({spec}, templates, 12, kDepthBins, 3.0, 12 * kDeg);
  EXPECT_EQ(multi.tables().front().ids.size(), 4u);
  EXPECT_EQ(multi.tables_per_template(), (std::vector<uint16_t>{1, 1}));
  EXPECT_EQ(votes(multi, deeper), (std::vector<int>{1, 0}));
  EXPECT_EQ(votes(multi, turned), (std::vector<int>{0, 1}));
  // Each template's own grid still gets its one vote, not two.
  EXPECT_EQ(votes(multi, templates[0].grid), (std::vector<int>{1, 0}));
  EXPECT_EQ(votes(multi, templates[1].grid), (std::vector<int>{0, 1}));
  // Probing depths while only the normals are multi-entered still gives one vote per table.
  const HashTables normals_only = FillHashTables({spec}, templates, 12, kDepthBins, 0.0, 12 * kDeg);
  vote.depth_probe_margin = 3.0;
  EXPECT_EQ(votes(normals_only, deeper), (std::vector<int>{1, 0}));  // by the depth probe
  EXPECT_EQ(votes(normals_only, turned), (std::vector<int>{0, 1}));  // by the normal entry
  EXPECT_EQ(votes(normals_only, templates[0].grid), (std::vector<int>{1, 0}));
}

// Scale-tolerant entries: the keys of a template's scaled grids enter the bins its own grid does
// not, once per bin, and only while the bin stays within the cap; the template's own entries stay
// whatever the cap.
TEST(Hashing, ScaledGridKeysEnterBinsWithinTheCap) {
  constexpr int kDepthBins = 5;
  TableSpec spec;
  spec.points = {0, 5, 77};
  spec.bounds2 = spec.bounds3 = {-20, -5, 5, 20};
  auto grid_with = [](uint8_t bin0) {
    std::vector<GridSample> g(144);
    for (GridSample& s : g) {
      s.depth = 500;
      s.normal_bin = 2;
      s.normal_turn = 2 * 32 + 16;  // mid-bin
      s.valid = true;
    }
    g[0].normal_bin = bin0;
    g[0].normal_turn = bin0 * 32 + 16;
    return g;
  };
  // Template 0: own key with point 0 in normal bin 2; its scaled grids see bin 4 and bin 2 (the
  // latter its own key again). Template 1: own key with bin 4.
  std::vector<Template> templates(2);
  templates[0].grid = grid_with(2);
  templates[0].scaled_grids = {grid_with(4), grid_with(2)};
  templates[1].grid = grid_with(4);
  const uint16_t own0 = HashKey(spec, kDepthBins, templates[0].grid.data());
  const uint16_t own1 = HashKey(spec, kDepthBins, templates[1].grid.data());
  ASSERT_NE(own0, own1);
  auto bin = [](const HashTables& tables, uint16_t key) {
    const HashTable& t = tables.tables().front();
    return std::vector<uint32_t>(t.ids.data() + t.offsets[key], t.ids.data() + t.offsets[key + 1]);
  };
  const HashTables wide = FillHashTables({spec}, templates, 12, kDepthBins, 0, 0, 2);
  EXPECT_EQ(bin(wide, own0), (std::vector<uint32_t>{0}));
  EXPECT_EQ(bin(wide, own1), (std::vector<uint32_t>{0, 1}));
  EXPECT_EQ(wide.tables_per_template(), (std::vector<uint16_t>{1, 1}));
  // Bin own1 would hold 2 > 1 ids with template 0's scaled entry: it keeps template 1 only.
  const HashTables tight = FillHashTables({spec}, templates, 12, kDepthBins, 0, 0, 1);
  EXPECT_EQ(bin(tight, own0), (std::vector<uint32_t>{0}));
  EXPECT_EQ(bin(tight, own1), (std::vector<uint32_t>{1}));
  // Without scaled grids, or with a cap of 0, the tables are those of the own grids alone.
  std::vector<Template> plain = templates;
  plain[0].scaled_grids.clear();
  const HashTables own = FillHashTables({spec}, plain, 12, kDepthBins);
  EXPECT_TRUE(FillHashTables({spec}, templates, 12, kDepthBins) == own);
  EXPECT_TRUE(tight == own);
  // A window that sees template 0 at the scaled grid's scale votes for it.
  VoteOptions vote;
  vote.min_votes = 1;
  vote.votes_per_table = 0;
  vote.max_bin_fraction = 1.0;
  vote.min_vote_ratio = 0;
  std::vector<int> votes(2, 0);
  for (const VoteCandidate& c : Vote(wide, grid_with(4), vote)) votes[c.template_id] = c.votes;
  EXPECT_EQ(votes, (std::vector<int>{1, 1}));
}

TEST_F(TrainedDb, EqualFrequencyDepthBins) {
  for (const HashTable& t : db_->tables.tables()) {
    std::array<int, 5> bins2{}, bins3{};
    int n = 0;
    for (const Template& tp : db_->templates) {
      const GridSample& a = tp.grid[t.spec.points[0]];
      const GridSample& b = tp.grid[t.spec.points[1]];
      const GridSample& c = tp.grid[t.spec.points[2]];
      if (!a.valid || !b.valid || !c.valid) continue;
      ++n;
      ++bins2[DepthBin(t.spec.bounds2, b.depth - a.depth)];
      ++bins3[DepthBin(t.spec.bounds3, c.depth - a.depth)];
    }
    ASSERT_GT(n, 100);
    for (int k = 0; k < 5; ++k) {
      EXPECT_NEAR(static_cast<double>(bins2[k]) / n, 0.2, 0.02) << "bin " << k;
      EXPECT_NEAR(static_cast<double>(bins3[k]) / n, 0.2, 0.02) << "bin " << k;
    }
  }
}

TEST_F(TrainedDb, OwnGridVotesForItsTemplate) {
  VoteOptions vote;
  vote.max_candidates = 100;
  vote.max_bin_fraction = 1.0;  // every bin votes (LargeBinsDoNotVote tests the cap)
  VoteScratch scratch;
  for (size_t i = 0; i < db_->templates.size(); ++i) {
    const Template& t = db_->templates[i];
    int valid_tables = 0;
    for (const HashTable& h : db_->tables.tables()) {
      valid_tables += HashKey(h.spec, db_->tables.depth_bins(), t.grid.data()) != kInvalidKey;
    }
    const std::vector<VoteCandidate> candidates = Vote(db_->tables, t.grid, vote, &scratch);
    ASSERT_FALSE(candidates.empty());
    // All valid tables agree, and no template gets more votes than the template itself.
    auto it = std::find_if(candidates.begin(), candidates.end(),
                           [&](const VoteCandidate& c) { return c.template_id == i; });
    ASSERT_NE(it, candidates.end()) << "template " << i;
    EXPECT_EQ(it->votes, valid_tables);
    EXPECT_EQ(candidates.front().votes, valid_tables);
    for (size_t k = 1; k < candidates.size(); ++k) {
      EXPECT_GE(candidates[k - 1].votes, candidates[k].votes);
    }
  }
}

// ExplainVote's table-by-table account matches the votes Vote counts, on the template's own grid
// (every table it is in votes) and on a perturbed one (depths shifted, some normals turned to a
// neighbouring bin, some points lost).
TEST_F(TrainedDb, ExplainVoteAccountsForEveryVote) {
  const VoteOptions vote = EveryVote();
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0.0f, 4.0f);
  int explained = 0;
  for (size_t i = 0; i < db_->templates.size(); i += 37) {
    const Template& t = db_->templates[i];
    const VoteBreakdown own = ExplainVote(db_->tables, t.grid, t.grid, db_->hashing, vote);
    EXPECT_EQ(own.tables, db_->tables.tables_per_template()[i]);
    EXPECT_EQ(own.window_valid, own.tables);
    EXPECT_EQ(own.votes, own.tables);
    EXPECT_EQ(own.point_normal_misses, 0);
    std::vector<GridSample> window = t.grid.ToVector();
    for (size_t g = 0; g < window.size(); ++g) {
      if (!window[g].valid) continue;
      window[g].depth += noise(rng);
      if (g % 5 == 0) window[g].normal_bin = (window[g].normal_bin + 1) % kHashNormalBins;
      if (g % 11 == 0) window[g].valid = false;
    }
    const VoteBreakdown b = ExplainVote(db_->tables, window, t.grid, db_->hashing, vote);
    int counted = 0;
    for (const VoteCandidate& c : Vote(db_->tables, window, vote))
      if (c.template_id == i) counted = c.votes;
    EXPECT_EQ(b.votes, counted) << "template " << i;
    EXPECT_LE(b.votes, b.window_valid);
    EXPECT_LE(b.window_valid, b.tables);
    EXPECT_EQ(b.points, 3 * b.window_valid);
    explained += b.votes > 0;
  }
  EXPECT_GT(explained, 0);
}

// A vote restricted to template id ranges counts exactly the unrestricted votes of the ids in
// the ranges, whether a bin lies inside one range, is cut by several, is scanned (at most
// kScanBin ids) or searched (longer).
TEST_F(TrainedDb, FilteredVoteCountsTheIdsOfTheAllowedRangesOnly) {
  const VoteOptions vote = EveryVote();
  const uint32_t n = db_->tables.num_templates();
  ASSERT_GT(n, 100u);
  const std::vector<uint16_t> object(n, 0);
  const uint8_t allowed = 1;
  const std::vector<std::vector<std::pair<uint32_t, uint32_t>>> range_sets = {
      {{0, n}},
      {{0, n / 2}},
      {{n / 3, n}},
      {{5, 17}, {n / 4, n / 2}, {n - 9, n}},
      {{n / 2, n / 2 + 1}}};
  int short_bins = 0, long_bins = 0;
  VoteScratch scratch;
  for (size_t i = 0; i < db_->templates.size(); i += 29) {
    const SharedArray<GridSample>& grid = db_->templates[i].grid;
    for (const HashTable& h : db_->tables.tables()) {
      const uint16_t key = HashKey(h.spec, db_->tables.depth_bins(), grid.data());
      if (key == kInvalidKey) continue;
      const uint32_t length = h.offsets[key + 1] - h.offsets[key];
      (length > kScanBin ? long_bins : short_bins) += length > 0;
    }
    std::vector<int> all(n, 0);
    for (const VoteCandidate& c : Vote(db_->tables, grid, vote, &scratch))
      all[c.template_id] = c.votes;
    for (const auto& ranges : range_sets) {
      const VoteFilter filter{object.data(), &allowed, ranges.data(),
                              static_cast<int>(ranges.size())};
      std::vector<int> expected(n, 0), got(n, 0);
      for (const auto& [first, end] : ranges)
        for (uint32_t id = first; id < end; ++id) expected[id] = all[id];
      for (const VoteCandidate& c : Vote(db_->tables, grid, vote, &scratch, &filter))
        got[c.template_id] = c.votes;
      EXPECT_EQ(got, expected) << "template " << i << ", " << ranges.size() << " ranges";
    }
  }
  // Both ways of finding a range in a bin were used.
  EXPECT_GT(short_bins, 0);
  EXPECT_GT(long_bins, 0);
}

// Bins split by object (ObjectBins): a vote for some of the objects gives exactly the votes of
// the unfiltered vote for their templates, whether the objects are split at bin boundaries or
// inside bins, with every object allowed, some, or one.
TEST_F(TrainedDb, ObjectBinsVoteCountsTheAllowedObjectsOnly) {
  const VoteOptions vote = EveryVote();
  const uint32_t n = db_->tables.num_templates();
  ASSERT_GT(n, 100u);
  // Five pretend objects of unequal id ranges.
  const std::vector<uint32_t> first = {0, 7, n / 3, n / 3 + 1, n / 2, n};
  const int num_objects = static_cast<int>(first.size()) - 1;
  std::vector<uint16_t> object(n, 0);
  for (int o = 0; o < num_objects; ++o)
    for (uint32_t id = first[o]; id < first[o + 1]; ++id) object[id] = static_cast<uint16_t>(o);
  const ObjectBins bins = MakeObjectBins(db_->tables, first);
  ASSERT_FALSE(bins.empty());
  ASSERT_EQ(bins.bins_per_table, static_cast<size_t>(db_->tables.NumBins()));
  // Each row ends at its bin's end and starts at its bin's start.
  for (size_t t = 0; t < db_->tables.size(); ++t) {
    const HashTable& table = db_->tables.tables()[t];
    for (int k = 0; k < db_->tables.NumBins(); k += 97) {
      const uint32_t* row = bins.Row(t, static_cast<uint16_t>(k));
      EXPECT_EQ(row[num_objects], table.offsets[k + 1]);
      EXPECT_GE(row[0], table.offsets[k]);
    }
  }
  const std::vector<std::vector<int>> allowed_sets = {{0, 1, 2, 3, 4}, {1, 3}, {4}, {0}, {2, 4}};
  VoteScratch scratch;
  int compared = 0;
  for (size_t i = 0; i < db_->templates.size(); i += 23) {
    const SharedArray<GridSample>& grid = db_->templates[i].grid;
    std::vector<int> all(n, 0);
    for (const VoteCandidate& c : Vote(db_->tables, grid, vote, &scratch))
      all[c.template_id] = c.votes;
    for (const std::vector<int>& objects : allowed_sets) {
      std::vector<uint8_t> allowed(num_objects, 0);
      for (int o : objects) allowed[o] = 1;
      VoteFilter filter{object.data(), allowed.data()};
      filter.bins = &bins;
      filter.objects = objects.data();
      filter.num_objects = static_cast<int>(objects.size());
      std::vector<int> expected(n, 0), got(n, 0);
      for (uint32_t id = 0; id < n; ++id)
        if (allowed[object[id]]) expected[id] = all[id];
      for (const VoteCandidate& c : Vote(db_->tables, grid, vote, &scratch, &filter))
        got[c.template_id] = c.votes;
      EXPECT_EQ(got, expected) << "template " << i << ", " << objects.size() << " objects";
      compared += std::count_if(got.begin(), got.end(), [](int v) { return v > 0; });
    }
  }
  EXPECT_GT(compared, 100);
}

// hashing.min_vote_ratio: exactly the candidates of at least that fraction of the window's most
// votes remain, in the same order.
TEST_F(TrainedDb, CandidatesBelowTheVoteRatioAreDropped) {
  VoteOptions all = EveryVote();
  VoteOptions ratio = all;
  ratio.min_vote_ratio = 0.6;
  VoteScratch scratch;
  int dropped = 0, kept = 0;
  for (size_t i = 0; i < db_->templates.size(); i += 31) {
    const SharedArray<GridSample>& grid = db_->templates[i].grid;
    const std::vector<VoteCandidate> full = Vote(db_->tables, grid, all, &scratch);
    if (full.empty()) continue;
    std::vector<VoteCandidate> expected;
    for (const VoteCandidate& c : full)
      if (c.votes >= 0.6 * full.front().votes) expected.push_back(c);
    const std::vector<VoteCandidate> got = Vote(db_->tables, grid, ratio, &scratch);
    ASSERT_EQ(got.size(), expected.size()) << "template " << i;
    for (size_t k = 0; k < got.size(); ++k) {
      EXPECT_EQ(got[k].template_id, expected[k].template_id);
      EXPECT_EQ(got[k].votes, expected[k].votes);
    }
    dropped += static_cast<int>(full.size() - got.size());
    kept += static_cast<int>(got.size());
  }
  EXPECT_GT(dropped, 0);
  EXPECT_GT(kept, 0);
}

TEST_F(TrainedDb, VoteRespectsMinVotesAndMaxCandidates) {
  VoteOptions vote;
  vote.min_votes = 3;
  vote.max_candidates = 5;
  const auto candidates = Vote(db_->tables, db_->templates[7].grid, vote);
  EXPECT_LE(candidates.size(), 5u);
  for (const auto& c : candidates) EXPECT_GE(c.votes, 3);
  std::vector<GridSample> empty(144);
  EXPECT_TRUE(Vote(db_->tables, empty, vote).empty());
}

// Bins that hold more than max_bin_fraction of the templates (and more than min_capped_bin) do
// not vote. Three tables over the same triplet, 100 templates; the grid's key holds templates
// 0-39 in table 0, 0-9 in table 1 and 50-65 (min_capped_bin = 16 of them) in table 2.
TEST(Hashing, LargeBinsDoNotVote) {
  constexpr int kDepthBins = 5;
  std::vector<GridSample> grid(144);
  for (GridSample& g : grid) {
    g.depth = 500;
    g.normal_bin = 2;
    g.valid = true;
  }
  std::vector<HashTable> tables(3);
  auto ids = [](uint32_t first, size_t n) {
    std::vector<uint32_t> v(n);
    std::iota(v.begin(), v.end(), first);
    return v;
  };
  constexpr int kFloor = 16;
  const std::vector<std::vector<uint32_t>> bins = {ids(0, 40), ids(0, 10), ids(50, kFloor)};
  for (int k = 0; k < 3; ++k) {
    HashTable& h = tables[k];
    h.spec.points = {0, 5, 77};
    h.spec.bounds2 = h.spec.bounds3 = {-20, -5, 5, 20};
    const uint16_t key = HashKey(h.spec, kDepthBins, grid.data());
    ASSERT_NE(key, kInvalidKey);
    const int num_bins =
        kDepthBins * kDepthBins * kHashNormalBins * kHashNormalBins * kHashNormalBins;
    h.offsets.assign(num_bins + 1, 0);
    for (int b = key + 1; b <= num_bins; ++b)
      h.offsets.Set(b, static_cast<uint32_t>(bins[k].size()));
    h.ids = bins[k];
  }
  const HashTables db(12, kDepthBins, tables, 100);
  VoteOptions vote;
  vote.depth_probe_margin = 0;
  vote.min_votes = 1;
  vote.max_candidates = 100;
  vote.min_vote_ratio = 0;
  vote.min_capped_bin = kFloor;
  // The cap: the fraction of the templates, at least the floor; none at fraction 1.
  vote.max_bin_fraction = 0.2;
  EXPECT_EQ(MaxVotingBin(vote, 100), static_cast<size_t>(kFloor) + 4);
  vote.max_bin_fraction = 0.01;
  EXPECT_EQ(MaxVotingBin(vote, 100), static_cast<size_t>(kFloor));
  vote.max_bin_fraction = 1.0;
  EXPECT_EQ(MaxVotingBin(vote, 100), 100u);
  auto votes = [&](double fraction) {
    vote.max_bin_fraction = fraction;
    std::vector<int> out(100, 0);
    for (const VoteCandidate& c : Vote(db, grid, vote)) out[c.template_id] = c.votes;
    return out;
  };
  const std::vector<int> all = votes(1.0);  // off
  EXPECT_EQ(all[0], 2);
  EXPECT_EQ(all[20], 1);
  EXPECT_EQ(all[50], 1);
  const std::vector<int> capped = votes(0.2);  // bins of more than 20 templates are skipped
  EXPECT_EQ(capped[0], 1);
  EXPECT_EQ(capped[20], 0);
  EXPECT_EQ(capped[50], 1);
  const std::vector<int> floor = votes(0.01);  // 1 template, raised to min_capped_bin
  EXPECT_EQ(floor[0], 1);
  EXPECT_EQ(floor[20], 0);
  EXPECT_EQ(floor[50], 1) << "a bin of min_capped_bin templates always votes";
  vote.max_bin_fraction = 0;
  EXPECT_THROW(vote.Check(), InputError);
}

// The vote threshold grows with the number of tables a template is entered in. 40 tables over
// the same triplet: template 0 is in all of them, template 1 in 5; the grid's key holds both in
// tables 0-2, and template 0 sits in another bin of the other 37 tables.
TEST(Hashing, TemplatesInManyTablesNeedMoreVotes) {
  constexpr int kDepthBins = 5, kTables = 40;
  std::vector<GridSample> grid(144);
  for (GridSample& g : grid) {
    g.depth = 500;
    g.normal_bin = 2;
    g.valid = true;
  }
  const int num_bins =
      kDepthBins * kDepthBins * kHashNormalBins * kHashNormalBins * kHashNormalBins;
  std::vector<HashTable> tables(kTables);
  for (int k = 0; k < kTables; ++k) {
    HashTable& h = tables[k];
    h.spec.points = {0, 5, 77};
    h.spec.bounds2 = h.spec.bounds3 = {-20, -5, 5, 20};
    const uint16_t key = HashKey(h.spec, kDepthBins, grid.data());
    ASSERT_NE(key, kInvalidKey);
    ASSERT_LT(key + 1, num_bins);
    h.offsets.assign(num_bins + 1, 0);
    if (k < 3) {
      h.ids = std::vector<uint32_t>{0, 1};
      for (int b = key + 1; b <= num_bins; ++b) h.offsets.Set(b, 2);
    } else {
      // Template 0 in bin key + 1; template 1 (tables 3 and 4 only) in bin key + 1 too.
      h.ids = k < 5 ? std::vector<uint32_t>{0, 1} : std::vector<uint32_t>{0};
      for (int b = key + 2; b <= num_bins; ++b)
        h.offsets.Set(b, static_cast<uint32_t>(h.ids.size()));
    }
  }
  const HashTables db(12, kDepthBins, tables, 2);
  ASSERT_EQ(db.tables_per_template()[0], kTables);
  ASSERT_EQ(db.tables_per_template()[1], 5);
  VoteOptions vote;
  vote.depth_probe_margin = 0;
  vote.max_bin_fraction = 1.0;
  vote.min_votes = 3;
  vote.votes_per_table = 0.1;
  EXPECT_EQ(MinVotesFor(vote, 40), 4);
  EXPECT_EQ(MinVotesFor(vote, 5), 3);
  auto returned = [&](double votes_per_table) {
    vote.votes_per_table = votes_per_table;
    std::vector<int> out(2, 0);
    for (const VoteCandidate& c : Vote(db, grid, vote)) out[c.template_id] = c.votes;
    return out;
  };
  const std::vector<int> fixed = returned(0.0);  // the paper's fixed v = 3
  EXPECT_EQ(fixed[0], 3);
  EXPECT_EQ(fixed[1], 3);
  const std::vector<int> scaled = returned(0.1);  // template 0 needs round(0.1 x 40) = 4
  EXPECT_EQ(scaled[0], 0);
  EXPECT_EQ(scaled[1], 3);
  vote.votes_per_table = 1.5;
  EXPECT_THROW(vote.Check(), InputError);
}

TEST_F(TrainedDb, EntropySelectionBeatsRandomTriplets) {
  const auto all = All();
  const int depth_bins = db_->tables.depth_bins();
  std::vector<TableSpec> selected;
  for (const HashTable& h : db_->tables.tables()) selected.push_back(h.spec);
  const std::vector<TableSpec> random =
      LearnTableSpecs(RandomTriplets(100, 144, 12345), all, depth_bins);
  const double selected_grouped = GroupedJointEntropy(selected, depth_bins, all);
  const double random_grouped = GroupedJointEntropy(random, depth_bins, all);
  std::printf("grouped joint entropy: selected %.1f bits, random %.1f bits\n", selected_grouped,
              random_grouped);
  EXPECT_GT(selected_grouped, random_grouped * 1.05);
  // Before the joint entropy saturates at log2(#templates), the first tables are jointly
  // more informative than random ones.
  for (size_t k : {1, 2}) {
    const std::vector<TableSpec> s(selected.begin(), selected.begin() + k);
    const std::vector<TableSpec> r(random.begin(), random.begin() + k);
    const double hs = JointEntropy(s, depth_bins, all), hr = JointEntropy(r, depth_bins, all);
    std::printf("joint entropy of %zu tables: selected %.2f bits, random %.2f bits\n", k, hs, hr);
    EXPECT_GT(hs, hr);
  }
  EXPECT_GE(JointEntropy(selected, depth_bins, all), JointEntropy(random, depth_bins, all));
  double own_selected = 0, own_random = 0;
  for (const auto& s : selected) own_selected += TableEntropy(s, depth_bins, all);
  for (const auto& r : random) own_random += TableEntropy(r, depth_bins, all);
  EXPECT_GT(own_selected, own_random);
}

}  // namespace
}  // namespace cascade

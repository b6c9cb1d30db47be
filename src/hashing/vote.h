// The hashing vote of hypothesis generation (Hodan et al. 2015, Sec. III-B): a sliding window's
// grid is hashed into every table (hashing/tables.h) and the templates in the probed bins collect
// one vote per table; those with at least v votes, at most N of them, become the candidates of
// verification. VoteOptions holds the detection-time settings (the DB does not store them).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "hashing/tables.h"

namespace cascade {

struct VoteOptions {
  // At least `min_votes` votes (v), at most `max_candidates` (N) per window (paper: 3 and 100;
  // 10 here, see docs/DECISIONS.md).
  int min_votes = 3;
  int max_candidates = 10;
  // Candidates with fewer votes than this fraction of the window's most voted template are
  // dropped before verification (not in the paper; 0 = off).
  double min_vote_ratio = 0.6;
  // Multi-probe voting (not in the paper): scene normals within normal_probe_margin (rad) of a
  // normal-bin boundary also probe the neighbouring bin (the scene's GridSample::alt_normal_bin),
  // relative depths within depth_probe_margin (mm) of a depth-bin boundary the neighbouring depth
  // bin. A template then still gets at most one vote per table as long as no part of the key has
  // both an entry (HashingOptions::entry_*) and a probe margin; CheckProbeMargins refuses that.
  // 0 and 0 = the paper's single probe.
  double normal_probe_margin = 0.0;  // rad, below 22.5 degrees
  double depth_probe_margin = 0.0;   // mm
  // Uninformative bins (not in the paper): a probed bin that holds more than this fraction of all
  // templates is skipped. Its key is one that many views share, so its votes are mostly chance
  // agreements, and it costs the most to count. Bins of up to min_capped_bin templates always
  // vote (in a small DB every bin is informative). 1 = off (the paper).
  double max_bin_fraction = 0.002;
  int min_capped_bin = 100;
  // Vote threshold per template (not in the paper): a template entered in n of the tables needs
  // max(min_votes, round(votes_per_table * n)) votes. Templates differ widely in n (a thin part's
  // views are valid in few triplets, a bulky one's in most), and the chance agreements a wrong
  // template collects grow with n, so one fixed v either lets bulky views flood the N slots or
  // loses thin ones. 0 = the paper's fixed v.
  double votes_per_table = 0.07;
  // Depth gate before voting (test I moved to the window; not in the paper): at scale s an object
  // centred in the window lies at Z_e = Z_t / s within the factor sqrt f of test I, so its surface
  // at the window's centre is within its bounding radius R of that band. A window votes only for
  // the objects for which the median depth of the central grid points (the middle half of the grid
  // in each direction) lies in [Z_e / sqrt f - g R, Z_e sqrt f + g R], g = depth_gate; windows with
  // no such object are skipped. Applied by the Detector. 0 = off (every window votes).
  double depth_gate = 0.5;

  // Throws InputError naming the config key (hashing.min_votes, ...) of a value out of range.
  void Check() const;
};

// Throws InputError unless `vote` can run on tables trained with `trained`: a probe margin on a
// part of the key (depths, normals) that the tables have multi-entered would give a template two
// votes from one table.
void CheckProbeMargins(const VoteOptions& vote, const HashingOptions& trained);

// Vote scans bins of at most this many ids for an allowed id range and searches longer ones.
constexpr ptrdiff_t kScanBin = 32;

struct VoteCandidate {
  uint32_t template_id = 0;
  int votes = 0;
};

// Reusable buffers of Vote (one per thread).
struct VoteScratch {
  // Per template: the vote's stamp (high 16 bits) and its count in that vote (low 16): a count
  // of another stamp reads as 0, so nothing is cleared between votes.
  std::vector<uint32_t> counts;
  uint32_t stamp = 0;
  std::vector<uint32_t> reached;  // the templates that reached min_votes in this vote
  std::vector<uint16_t> keys;     // per table
  std::vector<std::pair<uint32_t, uint32_t>> bins;  // per table: its probed bin's id range
  // MinVotesFor by the number of tables entered, for the options below.
  std::vector<int> least_votes;
  int least_votes_min = -1;
  double least_votes_slope = -1.0;
};

// Restricts a vote to some objects. Template t may be returned only when
// object_allowed[template_object[t]] is non-zero. With `ranges` (template id ranges [first, end)
// of the allowed objects, ascending and disjoint), only those ids of each probed bin are counted
// at all (ids in a bin are ascending: a bin inside the one range is counted whole, otherwise each
// range is found by a scan in short bins, by binary search in long ones): the vote then costs in
// proportion to the templates of the allowed objects, not to all templates. All arrays are owned
// by the caller.
// With `bins` (ObjectBins of the same tables), the allowed objects' part of each probed bin is
// read directly and `objects` (the allowed object indices, ascending) replaces `ranges`.
struct ObjectBins;
struct VoteFilter {
  const uint16_t* template_object = nullptr;  // per template: its object's index
  const uint8_t* object_allowed = nullptr;    // per object index
  const std::pair<uint32_t, uint32_t>* ranges = nullptr;
  int num_ranges = 0;
  const ObjectBins* bins = nullptr;
  const int* objects = nullptr;
  int num_objects = 0;
};

// Each table's bins split by object: the ids of a bin are ascending and each object's templates
// are one contiguous id range, so object o's part of bin k of table t is ids[b[k (O + 1) + o] ..
// b[k (O + 1) + o + 1]) with b = bounds[t] and O objects (b[k (O + 1)] and b[k (O + 1) + O] are
// the bin's offsets). A filtered vote then reads only the allowed objects' ids, with no search.
struct ObjectBins {
  int num_objects = 0;
  size_t bins_per_table = 0;
  // Entries per row: num_objects + 1 padded to a power of two up to 16, or to a multiple of 16,
  // so that a row (64-byte aligned storage) never straddles two cache lines.
  size_t row_stride = 0;
  // Every table's rows, table after table: NumBins() rows of row_stride entries each.
  std::unique_ptr<uint32_t[], void (*)(uint32_t*)> bounds{nullptr,
                                                          [](uint32_t* p) { std::free(p); }};

  bool empty() const { return bounds == nullptr; }
  const uint32_t* Row(size_t table, uint16_t key) const {
    return bounds.get() + (table * bins_per_table + key) * row_stride;
  }
};
// `object_first`: the first template id of each object, ascending, and the end (num_templates)
// last. Runs in parallel over the tables.
ObjectBins MakeObjectBins(const HashTables& tables, const std::vector<uint32_t>& object_first);

// The votes a template entered in `tables_entered` tables needs (see votes_per_table).
int MinVotesFor(const VoteOptions& options, int tables_entered);
// The longest bin that votes in tables over `num_templates` templates (see max_bin_fraction).
size_t MaxVotingBin(const VoteOptions& options, uint32_t num_templates);

// Hashes a window's grid samples (grid_size^2, row-major) into every table, probing the
// neighbouring bins of options.depth_probe_margin and of the grid's alt_normal_bin, and returns
// up to options.max_candidates templates with at least MinVotesFor(options, tables it is in)
// votes, most votes first (ties: lower id first); with a filter, only templates of allowed
// objects compete.
std::vector<VoteCandidate> Vote(const HashTables& tables, std::span<const GridSample> grid,
                                const VoteOptions& options, VoteScratch* scratch = nullptr,
                                const VoteFilter* filter = nullptr);

// Why a template gets the votes it gets from a window: per table, the outcome of comparing the
// window's probed keys with the template's key. Counts over the tables; `tables` >= window_valid
// >= votes, and votes equals the votes Vote counts for the template from its own grid's entries
// (before the bin cap and the threshold). A table where the window's key differs can miss in
// several parts at once.
struct VoteBreakdown {
  int tables = 0;         // tables the template is entered in
  int window_valid = 0;   // of those, tables whose three window points are valid
  int depth2_misses = 0;  // of those: d2 - d1 probes none of the template's entered depth bins
  int depth3_misses = 0;  // d3 - d1 likewise
  int normal_misses = 0;  // some point's probed normal bins miss the template's entered ones
  int votes = 0;          // one of the template's keys is among the probed keys
  int points = 0;         // grid points of the window_valid tables (3 each)
  int point_normal_misses = 0;  // of them, probed and entered normal bins disjoint

  VoteBreakdown& operator+=(const VoteBreakdown& o);
};
// `trained`: the tables' training settings (the entry margins say which bins hold the template).
// It accounts for the entries of the template's own grid; the scaled grids' entries
// (TrainingOptions::entry_grid_scale) are training-only, so a vote may count more.
VoteBreakdown ExplainVote(const HashTables& tables, std::span<const GridSample> window,
                          std::span<const GridSample> templ, const HashingOptions& trained,
                          const VoteOptions& options);

}  // namespace cascade

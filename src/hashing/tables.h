// Hash tables of hypothesis generation (Hodan et al. 2015, Sec. III-B): the triplet keys of a
// grid, the selection of the tables by joint entropy, and their filling with template ids. The
// vote over them is hashing/vote.h; the template DB that stores them is templatedb/templatedb.h.
//
// A 12x12 grid of reference points lies over a template or a sliding window; each point has
// a depth and a quantised normal. A hash table is indexed by a triplet of grid points
// (p1, p2, p3): its key quantises d2 - d1 and d3 - d1 into `depth_bins` equal-frequency bins
// each (boundaries learned per table from all training templates) and the three normals
// into 8 bins each: 5^2 * 8^3 = 12,800 bins; a bin lists template ids. A template is entered
// into a table only when all three points lie in its mask (valid grid samples).
//
// Table selection: m random triplets are generated and |H| kept by greedy forward selection
// of the largest joint entropy of their quantised keys over the training templates (the
// joint key of a set of tables is its tuple of keys, the invalid key included as a symbol).
// The plug-in joint entropy over T templates cannot exceed log2 T, and two or three good
// tables already separate almost every template; once no candidate adds more than
// `saturation_bits`, the selected tables form a group and the greedy starts a new group
// (whose first table is the remaining candidate of largest own entropy). The objective is
// thus the sum of the groups' joint entropies (GroupedJointEntropy), which keeps rewarding
// uniformly filled, complementary tables after saturation. The selection runs on at most
// `selection_templates` templates (a fixed-seed subsample); the final depth boundaries and
// the tables use all templates.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/shared_array.h"
#include "templates/templates.h"

namespace cascade {

// The settings training builds the tables with; the DB stores them (TemplateDb::hashing). The
// detection-time settings of the vote are VoteOptions (hashing/vote.h).
struct HashingOptions {
  int num_candidates = 5000;       // m, random triplets generated
  int num_tables = 100;            // |H|, tables kept
  int depth_bins = 5;              // equal-frequency bins per relative depth
  int selection_templates = 4096;  // templates the selection's entropies are computed on
  double saturation_bits = 1e-3;   // joint-entropy gain below which a new group starts
  unsigned seed = 1;
  // Multi-entry (not in the paper): a template whose relative depth lies within
  // entry_depth_margin (mm) of a depth-bin boundary, or whose grid normal lies within
  // entry_normal_margin (rad) of a normal-bin boundary, is entered in the neighbouring bin as
  // well (in up to 3 x 3 x 2 x 2 x 2 bins of a table), so that a scene measurement just across
  // the boundary still finds it with the one probe per table of the paper. A scene value and a
  // template value that a boundary separates by less than the margin are matched whichever of
  // the two lies nearer the boundary (multi-probe, VoteOptions, covers the same pairs when the
  // scene value does), in less vote time than multi-probe. 0 and 0 = the paper.
  double entry_depth_margin = 3.0;                 // mm
  double entry_normal_margin = 12.0 * M_PI / 180;  // rad, below 22.5 degrees (half a bin)
  // Reachability (not in the paper): a template is entered in a table only when the table's
  // three points lie on it, so random triplets miss thin or small views. After the entropy
  // selection, tables are replaced, one at a time, by a triplet drawn from the grid points of
  // the least-entered template, while templates remain in fewer than min_tables_per_template
  // tables and a replacement gains more than it costs (EnsureTemplateCoverage); at most
  // max_coverage_tables of them.
  int min_tables_per_template = 12;
  int max_coverage_tables = 40;
  // Scale-tolerant entries (not in the paper): the keys of a template's scaled grids
  // (TrainingOptions::entry_grid_scale) that its own grid does not give are entered only in bins
  // that then hold at most this fraction of all templates, so that they never push a bin past the
  // vote's cap (VoteOptions::max_bin_fraction), which would silence the bin for every template.
  double scaled_entry_bin_fraction = 0.002;

  void Check() const;
};

constexpr int kHashNormalBins = 8;
constexpr int kNormalTriples = kHashNormalBins * kHashNormalBins * kHashNormalBins;
// Keys are 16-bit with kInvalidKey reserved: a table's depth_bins^2 * kNormalTriples bins must
// stay below it.
constexpr int kMaxDepthBins = 11;
static_assert(kMaxDepthBins * kMaxDepthBins * kNormalTriples < 0xffff);
constexpr uint16_t kInvalidKey = 0xffff;

struct TableSpec {
  std::array<int, 3> points{0, 0, 0};  // grid indices (row-major)
  // Depth bin boundaries (mm), depth_bins - 1 each, ascending: d2 - d1 and d3 - d1.
  std::vector<float> bounds2;
  std::vector<float> bounds3;
};

struct HashTable {
  TableSpec spec;
  // Bin k holds ids[offsets[k] .. offsets[k + 1]). Owned when trained; views into the file
  // mapping when loaded from a DB (`storage` keeps it alive).
  SharedArray<uint32_t> offsets;
  SharedArray<uint32_t> ids;
  std::shared_ptr<const void> storage;
};

// Template ids within each bin are ascending (FillHashTables and the DB loader keep that order;
// the constructor checks it unless the caller has: the DB loader's checks include it).
class HashTables {
 public:
  HashTables() = default;
  HashTables(int grid_size, int depth_bins, std::vector<HashTable> tables, uint32_t num_templates,
             bool check_sorted = true);

  int grid_size() const { return grid_size_; }
  int depth_bins() const { return depth_bins_; }
  int NumBins() const { return depth_bins_ * depth_bins_ * kNormalTriples; }
  uint32_t num_templates() const { return num_templates_; }
  const std::vector<HashTable>& tables() const { return tables_; }
  // Per template: the number of tables it is entered in (derived from the tables).
  const std::vector<uint16_t>& tables_per_template() const { return tables_per_template_; }
  size_t size() const { return tables_.size(); }

  bool operator==(const HashTables& other) const;

 private:
  int grid_size_ = 12;
  int depth_bins_ = 5;
  uint32_t num_templates_ = 0;
  std::vector<HashTable> tables_;
  std::vector<uint16_t> tables_per_template_;
};

// Index of `value` among equal-frequency bins with these (ascending) boundaries: the number of
// boundaries <= value, i.e. std::upper_bound's index. Inline and without branches on the values:
// it runs twice per table and window, over depth_bins - 1 (4) boundaries.
inline int DepthBin(const std::vector<float>& bounds, float value) {
  int q = 0;
  for (const float b : bounds) q += !(value < b);
  return q;
}

// The key of a table's bin: the two relative depths' bins and the three points' normal bins.
inline uint16_t ComposeKey(int depth_bins, int q2, int q3, int na, int nb, int nc) {
  return static_cast<uint16_t>(
      (((q2 * depth_bins + q3) * kHashNormalBins + na) * kHashNormalBins + nb) * kHashNormalBins +
      nc);
}

// The key of a grid (grid_size^2 samples) in a table, kInvalidKey when a point is invalid.
inline uint16_t HashKey(const TableSpec& spec, int depth_bins, const GridSample* grid) {
  const GridSample& a = grid[spec.points[0]];
  const GridSample& b = grid[spec.points[1]];
  const GridSample& c = grid[spec.points[2]];
  if (!a.valid || !b.valid || !c.valid) return kInvalidKey;
  const int q2 = DepthBin(spec.bounds2, b.depth - a.depth);
  const int q3 = DepthBin(spec.bounds3, c.depth - a.depth);
  return ComposeKey(depth_bins, q2, q3, a.normal_bin, b.normal_bin, c.normal_bin);
}
// The most keys one grid has in a table under multi-entry or multi-probe (3 x 3 x 2 x 2 x 2).
constexpr int kMaxKeysPerTable = 72;
// The keys of a template's grid in a table under multi-entry (HashingOptions::entry_depth_margin
// and entry_normal_margin, from the normals' GridSample::normal_turn): its own key and those of
// the neighbouring bins within the margins, distinct, in *keys (kMaxKeysPerTable room). Returns
// their number, 0 when a point is invalid.
int EntryKeys(const TableSpec& spec, int depth_bins, const GridSample* grid, double depth_margin,
              double normal_margin, uint16_t* keys);
// The depth bins of a relative depth: its own and, within `margin` (mm) of a boundary, the
// neighbouring one. Returns their number (1-3) in out[].
int DepthProbes(const std::vector<float>& bounds, float value, float margin, int* out);
// The keys of three grid points in a table, each point's normal in its bin or (when valid) its
// alternative bin alt[] and each relative depth in its DepthProbes bins; distinct, in keys[]
// (kMaxKeysPerTable room). Returns their number. Multi-entry (EntryKeys) and multi-probe (the
// vote) both enumerate their bins with it.
int NeighbourKeys(const TableSpec& spec, int depth_bins, const GridSample& a, const GridSample& b,
                  const GridSample& c, const uint8_t alt[3], float depth_margin, uint16_t* keys);
// Equal-frequency boundaries (bins - 1) of `values` (reordered).
std::vector<float> EqualFrequencyBounds(std::vector<float>& values, int bins);

// m random distinct triplets of grid points (deterministic for a seed).
std::vector<std::array<int, 3>> RandomTriplets(int count, int grid_points, unsigned seed);
// Specs for triplets with depth boundaries learned from `templates`.
std::vector<TableSpec> LearnTableSpecs(const std::vector<std::array<int, 3>>& triplets,
                                       const std::vector<const Template*>& templates,
                                       int depth_bins);

// Entropy (bits) of one table's keys over the templates (the invalid key is a symbol).
double TableEntropy(const TableSpec& spec, int depth_bins,
                    const std::vector<const Template*>& templates);
// Joint entropy (bits) of the tuple of the tables' keys over the templates.
double JointEntropy(const std::vector<TableSpec>& specs, int depth_bins,
                    const std::vector<const Template*>& templates);
// The selection objective: the tables in order are split into groups, a new group starting
// when a table adds less than saturation_bits to the current group's joint entropy; the
// sum of the groups' joint entropies.
double GroupedJointEntropy(const std::vector<TableSpec>& specs, int depth_bins,
                           const std::vector<const Template*>& templates,
                           double saturation_bits = 1e-3);

// Greedy joint-entropy selection of options.num_tables specs from `candidates`, in the
// order selected.
std::vector<TableSpec> SelectTables(const std::vector<TableSpec>& candidates, int depth_bins,
                                    const std::vector<const Template*>& templates,
                                    const HashingOptions& options);

struct HashingStats {
  int num_tables = 0;
  uint32_t num_templates = 0;
  double mean_valid_fraction = 0.0;  // templates entered per table / templates
  double mean_bins_per_entry = 0.0;  // bins a template entered in a table is in (multi-entry)
  double mean_bin_length = 0.0;      // over non-empty bins, all tables
  uint32_t max_bin_length = 0;
  double mean_nonempty_bins = 0.0;       // per table
  double mean_table_entropy = 0.0;       // bits, selection subsample
  double grouped_joint_entropy = 0.0;    // bits, selection subsample
  int coverage_tables = 0;               // tables replaced for reachability
  uint32_t min_tables_per_template = 0;  // least tables a reachable template is entered in
  uint32_t below_min_tables = 0;         // templates in fewer than min_tables_per_template
  uint32_t unreachable = 0;              // templates with fewer than 3 valid grid points
  double selection_ms = 0.0;
  double fill_ms = 0.0;

  std::string Summary() const;
};

// The reachability step (HashingOptions::min_tables_per_template): replaces entries of
// `triplets` by triplets on the least-entered templates. Each round draws 256 triplets from the
// valid grid points of the template in fewest tables and takes the one of largest gain (the
// shortfalls below the target of the templates it covers, summed); it gives up the table of
// least cost (the templates at or below the target that it covers; the latest selected among
// equals) while the gain exceeds the cost. Returns the number replaced; `triplets` is updated in
// place.
int EnsureTemplateCoverage(const std::vector<Template>& templates, int grid_points,
                           const HashingOptions& options,
                           std::vector<std::array<int, 3>>* triplets);

// Generates candidates, selects and fills the tables; template ids index `templates`.
HashTables BuildHashTables(const std::vector<Template>& templates, int grid_size,
                           const HashingOptions& options, HashingStats* stats = nullptr);
// Fills tables for given specs, each template under its EntryKeys (margins 0: its one key), and
// under those of its scaled grids (Template::scaled_grids) in the bins that then hold at most
// `scaled_entry_cap` ids.
HashTables FillHashTables(const std::vector<TableSpec>& specs,
                          const std::vector<Template>& templates, int grid_size, int depth_bins,
                          double entry_depth_margin = 0.0, double entry_normal_margin = 0.0,
                          size_t scaled_entry_cap = 0);

}  // namespace cascade

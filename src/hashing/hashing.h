// Hypothesis generation by hashing (Hodan et al. 2015, Sec. III-B) and the template DB.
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
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "core/binary_io.h"
#include "core/camera.h"
#include "core/object_model.h"
#include "templates/templates.h"

namespace cascade {

struct HashingOptions {
  int num_candidates = 5000;       // m, random triplets generated
  int num_tables = 100;            // |H|, tables kept
  int depth_bins = 5;              // equal-frequency bins per relative depth
  int selection_templates = 4096;  // templates the selection's entropies are computed on
  double saturation_bits = 1e-3;   // joint-entropy gain below which a new group starts
  unsigned seed = 1;
  // Voting (detection): at least `min_votes` votes (v), at most `max_candidates` (N).
  int min_votes = 3;
  int max_candidates = 100;
  // Multi-entry (training, stored in the DB; not in the paper): a template whose relative depth
  // lies within entry_depth_margin (mm) of a depth-bin boundary, or whose grid normal lies within
  // entry_normal_margin (rad) of a normal-bin boundary, is entered in the neighbouring bin as
  // well (in up to 3 x 3 x 2 x 2 x 2 bins of a table), so that a scene measurement just across
  // the boundary still finds it with the one probe per table of the paper. A scene value and a
  // template value that a boundary separates by less than the margin are matched whichever of
  // the two lies nearer the boundary (multi-probe, below, covers the same pairs when the scene
  // value does), in about 40 % of multi-probe's vote time (bench_detect, parts, 1 and 8
  // objects). 0 and 0 = the paper.
  double entry_depth_margin = 3.0;                // mm
  double entry_normal_margin = 12.0 * M_PI / 180;  // rad, below 22.5 degrees (half a bin)
  // Multi-probe voting (detection only, not stored in the DB): a relative depth within this
  // distance (mm) of a bin boundary also probes the neighbouring depth bin, and a grid point
  // with an alt_normal_bin also probes that normal bin. A template then still gets at most one
  // vote per table as long as no part of the key has both an entry and a probe margin (the
  // probed and the entered bins then share one bin at most); depth_probe_margin with
  // entry_depth_margin is refused here, the normal margins by the Detector. 0 and no alt bins =
  // the paper.
  double depth_probe_margin = 0.0;
  // Uninformative bins (detection only, not stored in the DB; not in the paper): a probed bin
  // that holds more than this fraction of all templates is skipped. Its key is one that many
  // views share, so its votes are mostly chance agreements, and it costs the most to count.
  // Bins of up to kMinCappedBin templates always vote (in a small DB every bin is informative).
  // 1 = off (the paper).
  double max_bin_fraction = 0.005;
  // Vote threshold per template (detection only, not stored in the DB; not in the paper): a
  // template entered in n of the tables needs max(min_votes, round(votes_per_table * n)) votes.
  // Templates differ widely in n (a thin part's views are valid in few triplets, a bulky one's
  // in most: 6-77 of 100 on the parts and LM-O meshes), and the chance agreements a wrong
  // template collects grow with n, so one fixed v either lets bulky views flood the N slots or
  // loses thin ones. 0 = the paper's fixed v.
  double votes_per_table = 0.07;

  void Check() const;
};

constexpr int kHashNormalBins = 8;
constexpr int kNormalTriples = kHashNormalBins * kHashNormalBins * kHashNormalBins;
// Keys are 16-bit with kInvalidKey reserved: a table's depth_bins^2 * kNormalTriples bins must
// stay below it.
constexpr int kMaxDepthBins = 11;
static_assert(kMaxDepthBins * kMaxDepthBins * kNormalTriples < 0xffff);
constexpr size_t kMinCappedBin = 16;  // see HashingOptions::max_bin_fraction
// Vote scans bins of at most this many ids for an allowed id range and searches longer ones.
constexpr ptrdiff_t kScanBin = 32;
constexpr uint16_t kInvalidKey = 0xffff;

struct TableSpec {
  std::array<int, 3> points{0, 0, 0};  // grid indices (row-major)
  // Depth bin boundaries (mm), depth_bins - 1 each, ascending: d2 - d1 and d3 - d1.
  std::vector<float> bounds2;
  std::vector<float> bounds3;
};

struct HashTable {
  TableSpec spec;
  // Bin k holds ids[offsets[k] .. offsets[k + 1]).
  std::vector<uint32_t> offsets;
  std::vector<uint32_t> ids;
};

// Template ids within each bin are ascending (FillHashTables and the DB loader keep that order;
// the constructor checks it).
class HashTables {
 public:
  HashTables() = default;
  HashTables(int grid_size, int depth_bins, std::vector<HashTable> tables, uint32_t num_templates);

  int grid_size() const { return grid_size_; }
  int depth_bins() const { return depth_bins_; }
  int NumBins() const {
    return depth_bins_ * depth_bins_ * kNormalTriples;
  }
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
  double mean_nonempty_bins = 0.0;     // per table
  double mean_table_entropy = 0.0;     // bits, selection subsample
  double grouped_joint_entropy = 0.0;  // bits, selection subsample
  double selection_ms = 0.0;
  double fill_ms = 0.0;

  std::string Summary() const;
};

// Generates candidates, selects and fills the tables; template ids index `templates`.
HashTables BuildHashTables(const std::vector<Template>& templates, int grid_size,
                           const HashingOptions& options, HashingStats* stats = nullptr);
// Fills tables for given specs, each template under its EntryKeys (margins 0: its one key).
HashTables FillHashTables(const std::vector<TableSpec>& specs,
                          const std::vector<Template>& templates, int grid_size, int depth_bins,
                          double entry_depth_margin = 0.0, double entry_normal_margin = 0.0);

// ---------------------------------------------------------------------------------------
// Voting

struct VoteCandidate {
  uint32_t template_id = 0;
  int votes = 0;
};

// Reusable buffers of Vote (one per thread).
struct VoteScratch {
  std::vector<uint16_t> counts;
  std::vector<uint32_t> touched;
  std::vector<uint16_t> keys;                       // per table
  std::vector<std::pair<uint32_t, uint32_t>> bins;  // per table: its probed bin's id range
};

// Restricts a vote to some objects. Template t may be returned only when
// object_allowed[template_object[t]] is non-zero. With `ranges` (template id ranges [first, end)
// of the allowed objects, ascending and disjoint), only those ids of each probed bin are counted
// at all (ids in a bin are ascending: a bin inside the one range is counted whole, otherwise each
// range is found by a scan in short bins, by binary search in long ones): the vote then costs in
// proportion to the templates of the allowed objects, not to all templates. All arrays are owned
// by the caller.
struct VoteFilter {
  const uint16_t* template_object = nullptr;  // per template: its object's index
  const uint8_t* object_allowed = nullptr;    // per object index
  const std::pair<uint32_t, uint32_t>* ranges = nullptr;
  int num_ranges = 0;
};

// The votes a template entered in `tables_entered` tables needs (see votes_per_table).
int MinVotesFor(const HashingOptions& options, int tables_entered);

// Hashes a window's grid samples (grid_size^2, row-major) into every table and returns up to
// options.max_candidates templates with at least MinVotesFor(options, tables it is in) votes, most
// votes first (ties: lower id first); with a filter, only templates of allowed objects compete.
std::vector<VoteCandidate> Vote(const HashTables& tables, const std::vector<GridSample>& grid,
                                const HashingOptions& options, VoteScratch* scratch = nullptr,
                                const VoteFilter* filter = nullptr);

// Why a template gets the votes it gets from a window: per table, the outcome of comparing the
// window's probed keys with the template's key. Counts over the tables; `tables` >= window_valid
// >= votes, and votes equals the votes Vote counts for the template (before the bin cap and the
// threshold). A table where the window's key differs can miss in several parts at once.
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
VoteBreakdown ExplainVote(const HashTables& tables, const std::vector<GridSample>& window,
                          const std::vector<GridSample>& templ, const HashingOptions& options);

// ---------------------------------------------------------------------------------------
// Template DB: one binary file.
//
// Layout (little-endian): magic "CSCDTDB\0" (8 bytes), uint32 format version, uint32 0,
// uint64 payload size, payload, uint64 FNV-1a (64-bit) checksum of the payload. The payload
// holds the training and hashing options, the camera, theta_e, the objects, the templates
// (masks run-length encoded) and the hash tables. Written to a temporary file and renamed.

constexpr uint32_t kTemplateDbVersion = 2;

struct ObjectEntry {
  int obj_id = 0;
  std::string name;
  double diameter = 0.0;                             // mm
  double z_t = 0.0;                                  // training distance, mm
  double bounding_radius = 0.0;                      // mm, around the bounding-box centre
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // bounding-box centre, model frame, mm
  bool symmetric = false;
  uint32_t first_template = 0;  // templates [first, first + count) in TemplateDb::templates
  uint32_t num_templates = 0;
  int min_depth_edge_count = 0;
};

struct TemplateDb {
  TrainingOptions training;
  HashingOptions hashing;
  Camera camera;         // the test camera the templates were rendered for
  double theta_e = 0.0;  // depth-edge threshold used for the templates, mm
  std::vector<ObjectEntry> objects;
  std::vector<Template> templates;
  HashTables tables;

  // Least depth-edge count over all templates (the pre-filter's reference).
  int MinDepthEdgeCount() const;
  const ObjectEntry* FindObject(int obj_id) const;
};

void SaveTemplateDb(const std::filesystem::path& path, const TemplateDb& db);
// Throws InputError naming the file when it is missing, not a template DB (magic), from
// another format version, truncated or corrupted (checksum). with_masks = false skips
// decoding the template masks (Template::mask stays empty; area and mask_box are kept).
TemplateDb LoadTemplateDb(const std::filesystem::path& path, bool with_masks = true);
// Whether `db` was trained with these options: every field the DB stores, except the voting
// fields that detection sets (min_votes, max_candidates) and the render batch size (which does
// not change what is trained).
bool TrainedWith(const TemplateDb& db, const TrainingOptions& training,
                 const HashingOptions& hashing);

class Config;

// "grid" or "icosphere"; throws InputError naming `where` otherwise.
ViewSampler ParseViewSampler(const std::string& name, const std::string& where);
// Reads the `training` (with its `viewpoints`, `normals` and `gradients` subsections) and
// `hashing` sections of a configuration: keys are the Options fields, angles with a _deg
// suffix in degrees. Absent keys keep their values.
void ApplyConfig(const Config& config, TrainingOptions* training, HashingOptions* hashing);

struct TrainReport {
  double render_ms = 0.0;
  double features_ms = 0.0;
  double hashing_ms = 0.0;
  HashingStats hashing;
};

// Trains templates of every model (rendered for `camera`) and builds the hash tables over
// all of them. theta_e = training.depth_edge_fraction * smallest diameter. `progress` gets
// the number of templates finished (total: models x viewpoints).
TemplateDb TrainTemplateDb(const std::vector<ObjectModel>& models, const Camera& camera,
                           const TrainingOptions& training, const HashingOptions& hashing,
                           const std::function<void(size_t)>& progress = {},
                           TrainReport* report = nullptr);

}  // namespace cascade

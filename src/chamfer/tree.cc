// The template hierarchy: prototypes with distance parameters, built bottom-up level by level by
// a partition refined with simulated annealing (Gavrila & Philomin 1999), and its cache file.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <random>
#include <unordered_map>

#include "chamfer/chamfer.h"
#include "chamfer/internal.h"
#include "core/binary_io.h"
#include "core/errors.h"
#include "core/progress.h"

namespace cascade {

namespace {

// The oriented distance transform of one template's points over their extent plus a margin,
// truncated: the counterpart of the scene's OrientedDistance.
struct TemplateDistance {
  cv::Rect box;  // relative to the anchor
  std::vector<cv::Mat> channels;
  double truncation = 0;

  double At(int ch, int x, int y) const {
    x -= box.x;
    y -= box.y;
    if (x < 0 || y < 0 || x >= box.width || y >= box.height) return truncation;
    return channels[ch].at<float>(y, x);
  }
};

TemplateDistance MakeTemplateDistance(const ChamferTemplate& t, double truncation) {
  TemplateDistance d;
  const int m = static_cast<int>(std::ceil(truncation)) + 1;
  d.box = cv::Rect(t.extent.x - m, t.extent.y - m, t.extent.width + 2 * m, t.extent.height + 2 * m);
  d.truncation = truncation;
  std::vector<cv::Mat> bins(kChamferOrientations);
  for (auto& b : bins) b = cv::Mat(d.box.size(), CV_8U, cv::Scalar(255));
  for (const EdgePoint& p : t.points)
    bins[p.orientation].at<uint8_t>(p.y - d.box.y, p.x - d.box.x) = 0;
  d.channels = chamfer_internal::OrientedDistances(bins, truncation);
  return d;
}

double DistanceTo(const ChamferTemplate& a, const TemplateDistance& b) {
  if (a.points.empty()) return b.truncation;
  double sum = 0;
  for (const EdgePoint& p : a.points) sum += b.At(p.orientation, p.x, p.y);
  return sum / a.points.size();
}

// One level of the bottom-up construction: nodes (by their prototype template) and their
// coordinates in the level's block grid.
struct LevelNode {
  int node = 0;
  int prototype = 0;
  int block[3] = {0, 0, 0};
};

}  // namespace

double TemplateChamferDistance(const ChamferTemplate& a, const ChamferTemplate& b,
                               double truncation) {
  return DistanceTo(a, MakeTemplateDistance(b, truncation));
}

void ChamferTreeOptions::Check() const {
  CASCADE_INPUT_CHECK(branching >= 2 && branching <= 64,
                      "inspect.tree.branching must lie in [2, 64]");
  CASCADE_INPUT_CHECK(max_top_nodes >= 1, "inspect.tree.max_top_nodes must be positive");
  CASCADE_INPUT_CHECK(annealing_moves_per_node >= 0,
                      "inspect.tree.annealing_moves_per_node must be >= 0");
  CASCADE_INPUT_CHECK(initial_temperature >= 0, "inspect.tree.initial_temperature must be >= 0");
  CASCADE_INPUT_CHECK(cooling > 0 && cooling < 1, "inspect.tree.cooling must lie in (0, 1)");
}

ChamferTree BuildChamferTree(std::vector<ChamferTemplate> templates,
                             const ChamferTreeOptions& options, double truncation,
                             ChamferTreeSummary* summary) {
  options.Check();
  Timer timer;
  CASCADE_CHECK(!templates.empty(), "BuildChamferTree needs templates");
  ChamferTree tree;
  tree.templates = std::move(templates);
  const int n = static_cast<int>(tree.templates.size());
  for (int i = 0; i < n; ++i) {
    ChamferNode leaf;
    leaf.prototype = i;
    leaf.leaves = {i};
    tree.nodes.push_back(leaf);
  }
  std::vector<LevelNode> level(n);
  for (int i = 0; i < n; ++i) {
    level[i].node = level[i].prototype = i;
    for (int k = 0; k < 3; ++k) level[i].block[k] = tree.templates[i].grid[k];
  }
  std::mt19937 rng(options.seed);
  int depth = 0;
  std::vector<int> per_level = {n};
  while (static_cast<int>(level.size()) > options.max_top_nodes) {
    ++depth;
    const int m = static_cast<int>(level.size());
    // The initial partition: blocks of the level's grid, halved per axis while the blocks hold
    // fewer than `branching` nodes on average.
    int shift[3] = {0, 0, 0};
    int extent[3] = {0, 0, 0};
    for (const LevelNode& v : level)
      for (int k = 0; k < 3; ++k) extent[k] = std::max(extent[k], v.block[k] + 1);
    auto blocks_of = [&](const int s[3]) {
      long long c = 1;
      for (int k = 0; k < 3; ++k) c *= ((extent[k] - 1) >> s[k]) + 1;
      return c;
    };
    while (m / static_cast<double>(blocks_of(shift)) < options.branching) {
      // Halve the axis with the most blocks.
      int best = -1;
      for (int k = 0; k < 3; ++k)
        if (((extent[k] - 1) >> shift[k]) > 0 &&
            (best < 0 || ((extent[k] - 1) >> shift[k]) > ((extent[best] - 1) >> shift[best])))
          best = k;
      if (best < 0) break;
      ++shift[best];
    }
    std::unordered_map<long long, int> cluster_of_block;
    std::vector<int> cluster(m);
    std::vector<std::array<int, 3>> cluster_block;
    for (int i = 0; i < m; ++i) {
      const int b0 = level[i].block[0] >> shift[0], b1 = level[i].block[1] >> shift[1],
                b2 = level[i].block[2] >> shift[2];
      const long long key = (static_cast<long long>(b0) * 100003 + b1) * 100003 + b2;
      auto [it, fresh] = cluster_of_block.emplace(key, static_cast<int>(cluster_block.size()));
      if (fresh) cluster_block.push_back({b0, b1, b2});
      cluster[i] = it->second;
    }
    int num_clusters = static_cast<int>(cluster_block.size());
    // Neighbours (for moves and distances): nodes whose blocks at this level lie within one
    // block of the node's initial cluster block.
    std::vector<std::vector<int>> neighbours(m);
    {
      std::unordered_map<long long, std::vector<int>> by_cluster_block;
      for (int i = 0; i < m; ++i) {
        const auto& b = cluster_block[cluster[i]];
        by_cluster_block[(static_cast<long long>(b[0]) * 100003 + b[1]) * 100003 + b[2]].push_back(
            i);
      }
      for (int i = 0; i < m; ++i) {
        const auto b = cluster_block[cluster[i]];
        for (int d0 = -1; d0 <= 1; ++d0)
          for (int d1 = -1; d1 <= 1; ++d1)
            for (int d2 = -1; d2 <= 1; ++d2) {
              const long long key =
                  (static_cast<long long>(b[0] + d0) * 100003 + (b[1] + d1)) * 100003 + b[2] + d2;
              auto it = by_cluster_block.find(key);
              if (it == by_cluster_block.end()) continue;
              for (int j : it->second)
                if (j != i) neighbours[i].push_back(j);
            }
      }
    }
    // Directed distances between the prototypes of neighbouring nodes: D(i -> j) is the mean
    // distance of i's points in j's distance transform.
    std::vector<std::unordered_map<int, float>> dist(m);  // dist[j][i] = D(i -> j)
#pragma omp parallel for schedule(dynamic, 8)
    for (int j = 0; j < m; ++j) {
      const TemplateDistance dj =
          MakeTemplateDistance(tree.templates[level[j].prototype], truncation);
      for (int i : neighbours[j])
        dist[j][i] = static_cast<float>(DistanceTo(tree.templates[level[i].prototype], dj));
      dist[j][j] = static_cast<float>(DistanceTo(tree.templates[level[j].prototype], dj));
    }
    auto d = [&](int from, int to) -> double {
      auto it = dist[to].find(from);
      return it == dist[to].end() ? 1e9 : it->second;
    };
    std::vector<std::vector<int>> members(num_clusters);
    for (int i = 0; i < m; ++i) members[cluster[i]].push_back(i);
    // The cost of a cluster: its minimax prototype's largest distance to a member.
    auto cluster_cost = [&](const std::vector<int>& mem, int* proto) {
      double best = 1e18;
      int arg = mem.empty() ? -1 : mem[0];
      for (int p : mem) {
        double worst = 0;
        for (int q : mem) worst = std::max(worst, d(p, q));
        if (worst < best) best = worst, arg = p;
      }
      if (proto) *proto = arg;
      return mem.empty() ? 0.0 : best;
    };
    std::vector<double> cost(num_clusters);
    for (int c = 0; c < num_clusters; ++c) cost[c] = cluster_cost(members[c], nullptr);
    // Simulated annealing: move a node into a neighbour's cluster, keep moves that lower the
    // objective and worse ones with probability exp(-increase / temperature).
    double temperature = options.initial_temperature;
    const long long moves = static_cast<long long>(options.annealing_moves_per_node) * m;
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (long long k = 0; k < moves; ++k) {
      if (k > 0 && k % m == 0) temperature *= options.cooling;
      const int i = static_cast<int>(rng() % m);
      if (neighbours[i].empty()) continue;
      const int j = neighbours[i][rng() % neighbours[i].size()];
      const int from = cluster[i], to = cluster[j];
      if (from == to || static_cast<int>(members[to].size()) >= 2 * options.branching) continue;
      std::vector<int> a = members[from], b = members[to];
      a.erase(std::find(a.begin(), a.end(), i));
      b.push_back(i);
      const double ca = cluster_cost(a, nullptr), cb = cluster_cost(b, nullptr);
      const double delta = ca + cb - cost[from] - cost[to];
      if (delta <= 0 || (temperature > 0 && unit(rng) < std::exp(-delta / temperature))) {
        members[from] = std::move(a);
        members[to] = std::move(b);
        cost[from] = ca;
        cost[to] = cb;
        cluster[i] = to;
      }
    }
    // The new level: one node per non-empty cluster.
    const size_t nodes_before = tree.nodes.size();
    std::vector<LevelNode> next;
    for (int c = 0; c < num_clusters; ++c) {
      if (members[c].empty()) continue;
      int proto = -1;
      cluster_cost(members[c], &proto);
      ChamferNode node;
      node.level = depth;
      node.prototype = level[proto].prototype;
      for (int i : members[c]) {
        node.children.push_back(level[i].node);
        const auto& leaves = tree.nodes[level[i].node].leaves;
        node.leaves.insert(node.leaves.end(), leaves.begin(), leaves.end());
      }
      LevelNode v;
      v.node = static_cast<int>(tree.nodes.size());
      v.prototype = node.prototype;
      for (int k = 0; k < 3; ++k) v.block[k] = cluster_block[c][k];
      tree.nodes.push_back(std::move(node));
      next.push_back(v);
    }
    if (next.size() == level.size()) {  // no grouping possible any more
      tree.nodes.resize(nodes_before);
      --depth;
      break;
    }
    const bool shrank_little = next.size() * 4 > level.size() * 3;
    level = std::move(next);
    per_level.push_back(static_cast<int>(level.size()));
    if (shrank_little) break;
  }
  for (const LevelNode& v : level) tree.top.push_back(v.node);
  tree.levels = depth + 1;
  // Distance parameters: the largest distance from a node's prototype to a template under it.
  std::vector<std::vector<int>> ancestors(n);
  for (int k = n; k < static_cast<int>(tree.nodes.size()); ++k)
    for (int leaf : tree.nodes[k].leaves) ancestors[leaf].push_back(k);
  std::vector<std::vector<double>> found(n);
#pragma omp parallel for schedule(dynamic, 8)
  for (int t = 0; t < n; ++t) {
    if (ancestors[t].empty()) continue;
    const TemplateDistance dt = MakeTemplateDistance(tree.templates[t], truncation);
    for (int k : ancestors[t])
      found[t].push_back(DistanceTo(tree.templates[tree.nodes[k].prototype], dt));
  }
  double sum = 0;
  int internal = 0;
  for (int t = 0; t < n; ++t)
    for (size_t a = 0; a < ancestors[t].size(); ++a) {
      ChamferNode& node = tree.nodes[ancestors[t][a]];
      node.distance = std::max(node.distance, found[t][a]);
    }
  for (int k = n; k < static_cast<int>(tree.nodes.size()); ++k, ++internal)
    sum += tree.nodes[k].distance;
  if (summary) {
    summary->levels = tree.levels;
    summary->nodes_per_level = per_level;
    summary->build_ms = timer.ElapsedMs();
    summary->mean_distance = internal ? sum / internal : 0.0;
  }
  return tree;
}

// ---------------------------------------------------------------------------------------
// The cache file

namespace {

const BinaryFormat kTreeFormat{"CSCHTREE", 1, "inspection tree", "`cascade inspect --tree`",
                               "delete it; `cascade inspect --tree` builds it again"};

constexpr uint64_t kMaxTreeTemplates = 200000;
constexpr uint64_t kMaxTreePoints = 5000;

void HashBytes(uint64_t& h, const void* data, size_t n) { h = Fnv1a64(data, n, h); }
template <typename T>
void HashPod(uint64_t& h, const T& v) {
  HashBytes(h, &v, sizeof(T));
}

}  // namespace

uint64_t InspectionTreeKey(const ObjectModel& model, const Camera& camera, const Rigid3d& reference,
                           const PoseRanges& ranges, const InspectOptions& options) {
  uint64_t h = 0xcbf29ce484222325ull;
  const Mesh& mesh = model.mesh;
  if (!mesh.vertices.empty())
    HashBytes(h, mesh.vertices.data(), mesh.vertices.size() * sizeof(mesh.vertices[0]));
  if (!mesh.triangles.empty())
    HashBytes(h, mesh.triangles.data(), mesh.triangles.size() * sizeof(mesh.triangles[0]));
  for (const Rigid3d& s : model.symmetries) {
    for (int i = 0; i < 9; ++i) HashPod(h, s.rotation(i / 3, i % 3));
    for (int i = 0; i < 3; ++i) HashPod(h, s.translation[i]);
  }
  for (int i = 0; i < 9; ++i) HashPod(h, camera.K(i / 3, i % 3));
  HashPod(h, camera.width);
  HashPod(h, camera.height);
  for (int i = 0; i < 9; ++i) HashPod(h, reference.rotation(i / 3, i % 3));
  for (int i = 0; i < 3; ++i) HashPod(h, reference.translation[i]);
  for (const AngleRange* a : {&ranges.rho, &ranges.eps, &ranges.lambda}) {
    HashPod(h, a->from);
    HashPod(h, a->to);
    HashPod(h, a->step);
  }
  HashPod(h, ranges.absolute);
  const ChamferTemplateOptions& t = options.templates;
  HashPod(h, t.crease_angle);
  HashPod(h, t.depth_jump);
  HashPod(h, t.texture_edges);
  HashPod(h, t.texture_canny_low);
  HashPod(h, t.texture_canny_high);
  HashPod(h, t.max_points);
  HashPod(h, t.min_points);
  const ChamferTreeOptions& r = options.tree;
  HashPod(h, r.branching);
  HashPod(h, r.max_top_nodes);
  HashPod(h, r.annealing_moves_per_node);
  HashPod(h, r.initial_temperature);
  HashPod(h, r.cooling);
  HashPod(h, r.seed);
  HashPod(h, options.match.truncation);
  return h;
}

void WriteChamferTree(const std::filesystem::path& path, const ChamferTree& tree, uint64_t key) {
  BinaryWriter w;
  w.Pod<uint64_t>(key);
  WriteCamera(w, tree.camera);
  w.Matrix3(tree.reference.rotation);
  w.Vector3(tree.reference.translation);
  for (const AngleRange* a : {&tree.ranges.rho, &tree.ranges.eps, &tree.ranges.lambda}) {
    w.Pod(a->from);
    w.Pod(a->to);
    w.Pod(a->step);
  }
  w.Pod<uint8_t>(tree.ranges.absolute);
  w.Pod<int32_t>(tree.anchor.x);
  w.Pod<int32_t>(tree.anchor.y);
  w.Pod(tree.anchor_subpixel.x());
  w.Pod(tree.anchor_subpixel.y());
  w.Pod<int32_t>(tree.levels);
  w.Pod<uint64_t>(tree.templates.size());
  for (const ChamferTemplate& t : tree.templates) {
    w.Vector3(t.angles);
    w.Matrix3(t.rotation);
    for (int k = 0; k < 3; ++k) w.Pod<int32_t>(t.grid[k]);
    w.Pod(t.radius);
    w.Pod<int32_t>(t.extent.x);
    w.Pod<int32_t>(t.extent.y);
    w.Pod<int32_t>(t.extent.width);
    w.Pod<int32_t>(t.extent.height);
    w.Vector(t.points);
  }
  w.Pod<uint64_t>(tree.nodes.size());
  for (const ChamferNode& node : tree.nodes) {
    w.Pod<int32_t>(node.prototype);
    w.Pod<int32_t>(node.level);
    w.Pod(node.distance);
    w.Vector(node.children);
  }
  w.Vector(tree.top);
  w.Pod<uint64_t>(tree.symmetries.size());
  for (const Rigid3d& s : tree.symmetries) {
    w.Matrix3(s.rotation);
    w.Vector3(s.translation);
  }
  WriteBinaryFile(path, kTreeFormat, w.buffer());
}

ChamferTree ReadChamferTree(const std::filesystem::path& path, uint64_t* key) {
  const BinaryPayload payload = ReadBinaryFile(path, kTreeFormat);
  BinaryReader r = payload.Reader();
  ChamferTree tree;
  *key = r.Pod<uint64_t>();
  tree.camera = ReadCamera(r);
  tree.reference.rotation = r.Matrix3();
  tree.reference.translation = r.Vector3();
  for (AngleRange* a : {&tree.ranges.rho, &tree.ranges.eps, &tree.ranges.lambda}) {
    a->from = r.Pod<double>();
    a->to = r.Pod<double>();
    a->step = r.Pod<double>();
  }
  tree.ranges.absolute = r.Pod<uint8_t>() != 0;
  tree.anchor.x = r.Pod<int32_t>();
  tree.anchor.y = r.Pod<int32_t>();
  tree.anchor_subpixel.x() = r.Pod<double>();
  tree.anchor_subpixel.y() = r.Pod<double>();
  tree.levels = r.Pod<int32_t>();
  const uint64_t nt = r.Pod<uint64_t>();
  if (nt == 0 || nt > kMaxTreeTemplates) r.Fail("template count out of range");
  tree.templates.resize(nt);
  for (ChamferTemplate& t : tree.templates) {
    t.angles = r.Vector3();
    t.rotation = r.Matrix3();
    for (int k = 0; k < 3; ++k) t.grid[k] = r.Pod<int32_t>();
    t.radius = r.Pod<double>();
    t.extent.x = r.Pod<int32_t>();
    t.extent.y = r.Pod<int32_t>();
    t.extent.width = r.Pod<int32_t>();
    t.extent.height = r.Pod<int32_t>();
    t.points = r.Vector<EdgePoint>(kMaxTreePoints);
    if (!t.angles.allFinite() || !t.rotation.allFinite() || !std::isfinite(t.radius))
      r.Fail("non-finite template pose");
    if (t.extent.width <= 0 || t.extent.height <= 0 || t.extent.width > 8192 ||
        t.extent.height > 8192 || std::abs(t.extent.x) > 8192 || std::abs(t.extent.y) > 8192)
      r.Fail("template extent out of range");
    for (const EdgePoint& p : t.points)
      if (p.orientation >= kChamferOrientations || p.x < t.extent.x || p.y < t.extent.y ||
          p.x >= t.extent.x + t.extent.width || p.y >= t.extent.y + t.extent.height)
        r.Fail("edge point out of range");
  }
  const uint64_t nn = r.Pod<uint64_t>();
  if (nn < nt || nn > 64 * nt) r.Fail("node count out of range");
  tree.nodes.resize(nn);
  for (size_t k = 0; k < nn; ++k) {
    ChamferNode& node = tree.nodes[k];
    node.prototype = r.Pod<int32_t>();
    node.level = r.Pod<int32_t>();
    node.distance = r.Pod<double>();
    node.children = r.Vector<int>(nn);
    if (node.prototype < 0 || static_cast<uint64_t>(node.prototype) >= nt)
      r.Fail("prototype out of range");
    if (!std::isfinite(node.distance) || node.distance < 0) r.Fail("bad distance parameter");
    if ((k < nt) != node.children.empty()) r.Fail("leaf or inner node out of place");
    for (int c : node.children)
      if (c < 0 || static_cast<size_t>(c) >= k) r.Fail("child out of order");
  }
  tree.top = r.Vector<int>(nn);
  if (tree.top.empty()) r.Fail("no top level");
  for (int t : tree.top)
    if (t < 0 || static_cast<uint64_t>(t) >= nn) r.Fail("top node out of range");
  const uint64_t ns = r.Pod<uint64_t>();
  if (ns == 0 || ns > 100000) r.Fail("symmetry count out of range");
  tree.symmetries.resize(ns);
  for (Rigid3d& s : tree.symmetries) {
    s.rotation = r.Matrix3();
    s.translation = r.Vector3();
    if (!s.rotation.allFinite() || !s.translation.allFinite() ||
        (s.rotation.transpose() * s.rotation - Eigen::Matrix3d::Identity()).norm() > 1e-3)
      r.Fail("a symmetry is not a rigid transform");
  }
  if (!r.AtEnd()) r.Fail("trailing bytes");
  // The leaves under each node, and a check that every template is under exactly one top node.
  std::vector<int> under(nt, 0);
  for (size_t k = 0; k < nn; ++k) {
    ChamferNode& node = tree.nodes[k];
    if (k < nt) {
      node.leaves = {static_cast<int>(k)};
      continue;
    }
    for (int c : node.children) {
      const auto& l = tree.nodes[c].leaves;
      node.leaves.insert(node.leaves.end(), l.begin(), l.end());
      if (node.leaves.size() > nt) r.Fail("a template under a node twice");
    }
  }
  for (int t : tree.top)
    for (int l : tree.nodes[t].leaves) ++under[l];
  for (uint64_t t = 0; t < nt; ++t)
    if (under[t] != 1) r.Fail("a template not under exactly one top node");
  return tree;
}

}  // namespace cascade

// Options, the pose grid and the pyramid levels (see pyramid.h for the construction).
#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "pyramid/pyramid.h"

namespace cascade {
namespace {

constexpr double kEps = 1e-9;

bool IsFullCircle(double span) { return std::abs(span - 2 * M_PI) < 1e-6; }

}  // namespace

void PoseGridOptions::Check() const {
  CASCADE_INPUT_CHECK(latitude_step > 0, "pyramid.grid.latitude_step must be > 0");
  CASCADE_INPUT_CHECK(latitude_min >= -M_PI / 2 - kEps && latitude_max <= M_PI / 2 + kEps &&
                          latitude_min < latitude_max,
                      "pyramid.grid latitudes must satisfy -90 <= min < max <= 90 deg");
  CASCADE_INPUT_CHECK(longitude_step > 0 && longitude_step <= 2 * M_PI,
                      "pyramid.grid.longitude_step must be in (0, 360] deg");
  const double n = 2 * M_PI / longitude_step;
  CASCADE_INPUT_CHECK(std::abs(n - std::round(n)) < 1e-6,
                      "pyramid.grid.longitude_step must divide 360 deg (longitude wraps around)");
  CASCADE_INPUT_CHECK(radius_min > 0 && radius_max >= radius_min && radius_step > 0,
                      "pyramid.grid radii must satisfy 0 < min <= max and step > 0 mm");
  CASCADE_INPUT_CHECK(inplane_step > 0 && inplane_max >= inplane_min,
                      "pyramid.grid in-plane range must satisfy min <= max and step > 0");
  CASCADE_INPUT_CHECK(inplane_max - inplane_min < 2 * M_PI + kEps,
                      "pyramid.grid in-plane range must not exceed 360 deg");
}

void PyramidFeatureOptions::Check() const {
  gradients.Check();
  normals.Check();
  CASCADE_INPUT_CHECK(num_gradient_features >= 1 && num_gradient_features <= 255,
                      "pyramid.features.num_gradient_features must be in [1, 255]");
  CASCADE_INPUT_CHECK(num_normal_features >= 1 && num_normal_features <= 255,
                      "pyramid.features.num_normal_features must be in [1, 255]");
  CASCADE_INPUT_CHECK(!use_normals || num_gradient_features + num_normal_features <= 256,
                      "pyramid.features: at most 256 features per template in all");
  CASCADE_INPUT_CHECK(normal_min_contour_distance >= 0,
                      "pyramid.features.normal_min_contour_distance must be >= 0 px");
  CASCADE_INPUT_CHECK(min_feature_spacing >= 1.0,
                      "pyramid.features.min_feature_spacing must be >= 1 px");
  CASCADE_INPUT_CHECK(spacing_shrink > 0 && spacing_shrink < 1,
                      "pyramid.features.spacing_shrink must be in (0, 1)");
  CASCADE_INPUT_CHECK(edges == EdgeMode::kCanny || edges == EdgeMode::kThick,
                      "pyramid.features.edges must be canny or thick");
  CASCADE_INPUT_CHECK(canny_low > 0 && canny_high >= canny_low,
                      "pyramid.features Canny thresholds must satisfy 0 < low <= high");
}

void PyramidSearchOptions::Check() const {
  CASCADE_INPUT_CHECK(num_levels >= 1 && num_levels <= 16,
                      "pyramid.search.num_levels must be in [1, 16]");
  CASCADE_INPUT_CHECK(!spread.empty() && !thresholds.empty(),
                      "pyramid.search.spread and thresholds must not be empty");
  for (int t : spread) {
    CASCADE_INPUT_CHECK(t >= 1 && t <= 63, "pyramid.search.spread values must be in [1, 63] px");
  }
  for (double s : thresholds) {
    CASCADE_INPUT_CHECK(s >= 0 && s <= 1, "pyramid.search.thresholds must be in [0, 1]");
  }
  CASCADE_INPUT_CHECK(num_tracked >= 1, "pyramid.search.num_tracked must be >= 1");
  CASCADE_INPUT_CHECK(window_step >= 1 && window_step <= 16,
                      "pyramid.search.window_step must be in [1, 16] px");
  CASCADE_INPUT_CHECK(track_radius >= 0, "pyramid.search.track_radius must be >= 0 px");
  CASCADE_INPUT_CHECK(max_results >= 1, "pyramid.search.max_results must be >= 1");
}

int PyramidSearchOptions::SpreadAt(int level) const {
  return spread[std::min<size_t>(std::max(level, 1) - 1, spread.size() - 1)];
}

double PyramidSearchOptions::ThresholdAt(int level) const {
  return thresholds[std::min<size_t>(std::max(level, 1) - 1, thresholds.size() - 1)];
}

void PyramidOptions::Check() const {
  grid.Check();
  features.Check();
  search.Check();
  CASCADE_INPUT_CHECK(max_levels >= 1 && max_levels <= 16, "pyramid.max_levels must be in [1, 16]");
  CASCADE_INPUT_CHECK(search.num_levels <= max_levels,
                      "pyramid.search.num_levels must not exceed pyramid.max_levels");
  CASCADE_INPUT_CHECK(batch_size >= 1, "pyramid.batch_size must be >= 1");
}

std::array<std::vector<double>, 4> GridValues(const PoseGridOptions& g) {
  std::array<std::vector<double>, 4> v;
  // Latitude: half-open [min, max).
  for (int i = 0;; ++i) {
    const double a = g.latitude_min + i * g.latitude_step;
    if (a >= g.latitude_max - kEps) break;
    v[0].push_back(a);
  }
  const int nb = static_cast<int>(std::lround(2 * M_PI / g.longitude_step));
  for (int i = 0; i < nb; ++i) v[1].push_back(i * g.longitude_step);
  // Radius and in-plane angle: closed [min, max].
  const int nr = static_cast<int>(std::floor((g.radius_max - g.radius_min) / g.radius_step + kEps));
  for (int i = 0; i <= nr; ++i) v[2].push_back(g.radius_min + i * g.radius_step);
  const int np =
      static_cast<int>(std::floor((g.inplane_max - g.inplane_min) / g.inplane_step + kEps));
  for (int i = 0; i <= np; ++i) v[3].push_back(g.inplane_min + i * g.inplane_step);
  // A full in-plane circle would repeat its first value as the last one.
  if (v[3].size() > 1 && IsFullCircle(v[3].back() - v[3].front())) v[3].pop_back();
  return v;
}

bool GridDimensionCyclic(const PoseGridOptions& g, int d) {
  if (d == 1) return true;
  if (d == 3) {
    const auto v = GridValues(g);
    return v[3].size() > 1 && IsFullCircle(v[3].size() * g.inplane_step);
  }
  return false;
}

std::vector<PyramidLevel> BuildPyramidLevels(const PoseGridOptions& grid, int max_levels) {
  grid.Check();
  const auto values = GridValues(grid);
  std::array<bool, 4> cyclic{};
  PyramidLevel first;
  for (int d = 0; d < 4; ++d) {
    first.dims[d] = static_cast<int>(values[d].size());
    cyclic[d] = GridDimensionCyclic(grid, d);
  }
  CASCADE_INPUT_CHECK(first.dims[0] >= 1 && first.dims[2] >= 1 && first.dims[3] >= 1,
                      "pyramid.grid: an empty dimension");
  const int n1 = first.dims[0] * first.dims[1] * first.dims[2] * first.dims[3];
  first.templates.resize(n1);
  for (int i = 0; i < n1; ++i) first.templates[i] = i;
  std::vector<PyramidLevel> levels{first};

  for (int k = 1; k < max_levels; ++k) {
    const PyramidLevel& below = levels.back();
    PyramidLevel level;
    for (int d = 0; d < 4; ++d) level.dims[d] = below.dims[d] == 1 ? 1 : below.dims[d] / 2;
    const auto& bd = below.dims;
    auto flat = [](const std::array<int, 4>& dims, const std::array<int, 4>& i) {
      return ((i[0] * dims[1] + i[1]) * dims[2] + i[2]) * dims[3] + i[3];
    };
    level.child_offsets.push_back(0);
    std::array<int, 4> j{};
    for (j[0] = 0; j[0] < level.dims[0]; ++j[0]) {
      for (j[1] = 0; j[1] < level.dims[1]; ++j[1]) {
        for (j[2] = 0; j[2] < level.dims[2]; ++j[2]) {
          for (j[3] = 0; j[3] < level.dims[3]; ++j[3]) {
            // Centre at the level below and the neighbours per dimension.
            std::array<int, 4> centre{};
            std::array<std::vector<int>, 4> nb;
            for (int d = 0; d < 4; ++d) {
              if (bd[d] == 1) {
                centre[d] = 0;
                nb[d] = {0};
                continue;
              }
              centre[d] = 2 * j[d] + 1;
              for (int o = -1; o <= 1; ++o) {
                int i = centre[d] + o;
                if (i >= bd[d]) {
                  if (!cyclic[d]) continue;
                  i -= bd[d];
                }
                nb[d].push_back(i);
              }
            }
            level.templates.push_back(below.templates[flat(bd, centre)]);
            std::array<int, 4> c{};
            for (int a : nb[0]) {
              for (int b : nb[1]) {
                for (int r : nb[2]) {
                  for (int p : nb[3]) {
                    c = {a, b, r, p};
                    level.child_ids.push_back(flat(bd, c));
                  }
                }
              }
            }
            level.child_offsets.push_back(static_cast<int>(level.child_ids.size()));
          }
        }
      }
    }
    levels.push_back(std::move(level));
  }
  return levels;
}

int GridDistance(const TemplatePyramid& pyramid, int a, int b) {
  const PyramidLevel& l = pyramid.levels.at(0);
  const GridIndex& ia = pyramid.templates.at(a).grid;
  const GridIndex& ib = pyramid.templates.at(b).grid;
  int dist = 0;
  for (int d = 0; d < 4; ++d) {
    int diff = std::abs(ia[d] - ib[d]);
    if (GridDimensionCyclic(pyramid.options.grid, d)) diff = std::min(diff, l.dims[d] - diff);
    dist = std::max(dist, diff);
  }
  return dist;
}

}  // namespace cascade

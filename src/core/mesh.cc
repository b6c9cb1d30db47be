#include "core/mesh.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "core/errors.h"

namespace cascade {

void Mesh::ComputeVertexNormals() {
  normals.assign(vertices.size(), Eigen::Vector3f::Zero());
  for (const Eigen::Vector3i& tri : triangles) {
    const Eigen::Vector3f& a = vertices[tri[0]];
    const Eigen::Vector3f& b = vertices[tri[1]];
    const Eigen::Vector3f& c = vertices[tri[2]];
    const Eigen::Vector3f n = (b - a).cross(c - a);  // length = 2 * area
    for (int k = 0; k < 3; ++k) normals[tri[k]] += n;
  }
  for (Eigen::Vector3f& n : normals) {
    const float len = n.norm();
    n = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f(0, 0, 1);
  }
}

void Mesh::Append(const Mesh& other) {
  const int offset = static_cast<int>(vertices.size());
  const bool keep_normals = (HasNormals() || vertices.empty()) && other.HasNormals();
  const bool keep_colors = (HasColors() || vertices.empty()) && other.HasColors();
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const Eigen::Vector3i& t : other.triangles)
    triangles.push_back(t + Eigen::Vector3i::Constant(offset));
  if (keep_normals) {
    normals.insert(normals.end(), other.normals.begin(), other.normals.end());
  } else {
    normals.clear();
  }
  if (keep_colors) {
    colors.insert(colors.end(), other.colors.begin(), other.colors.end());
  } else {
    colors.clear();
  }
}

void Mesh::Validate() const {
  const int n = static_cast<int>(vertices.size());
  for (const Eigen::Vector3i& t : triangles)
    for (int k = 0; k < 3; ++k)
      CASCADE_CHECK(t[k] >= 0 && t[k] < n,
                    "triangle index " << t[k] << " out of range [0, " << n << ")");
  CASCADE_CHECK(normals.empty() || normals.size() == vertices.size(), "normals/vertices mismatch");
  CASCADE_CHECK(colors.empty() || colors.size() == vertices.size(), "colors/vertices mismatch");
}

void SubdividedIcosahedron(int levels, std::vector<Eigen::Vector3d>* vertices,
                           std::vector<Eigen::Vector3i>* triangles) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d>& v = *vertices;
  v = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
       {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<Eigen::Vector3i>& faces = *triangles;
  faces = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
           {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
           {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<int, int>, int> midpoints;
    auto midpoint = [&](int a, int b) {
      const std::pair<int, int> key(std::min(a, b), std::max(a, b));
      auto it = midpoints.find(key);
      if (it != midpoints.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      midpoints[key] = static_cast<int>(v.size()) - 1;
      return static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    next.reserve(faces.size() * 4);
    for (const auto& f : faces) {
      const int ab = midpoint(f[0], f[1]), bc = midpoint(f[1], f[2]), ca = midpoint(f[2], f[0]);
      next.push_back({f[0], ab, ca});
      next.push_back({f[1], bc, ab});
      next.push_back({f[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    faces = std::move(next);
  }
}

}  // namespace cascade

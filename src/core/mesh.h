// Triangle mesh in model coordinates (millimetres).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace cascade {

struct Mesh {
  std::vector<Eigen::Vector3f> vertices;   // mm
  std::vector<Eigen::Vector3i> triangles;  // vertex indices, counter-clockwise = outside
  std::vector<Eigen::Vector3f> normals;    // unit, per vertex; empty until computed
  std::vector<Eigen::Vector3f> colors;     // RGB in [0, 1], per vertex; empty = uniform grey

  bool empty() const { return vertices.empty() || triangles.empty(); }
  bool HasNormals() const { return normals.size() == vertices.size() && !vertices.empty(); }
  bool HasColors() const { return colors.size() == vertices.size() && !vertices.empty(); }

  // Area-weighted vertex normals from the triangles (replaces existing normals).
  void ComputeVertexNormals();

  // Appends another mesh (used to build composite procedural parts and scenes).
  void Append(const Mesh& other);

  // Throws InternalError when indices are out of range or arrays disagree in size.
  void Validate() const;
};

// An icosahedron about the origin subdivided `levels` times (each triangle into four, the new
// vertices projected onto the unit sphere): unit vertices (the 12 of the icosahedron first, then
// the midpoints in the order they are made) and triangles counter-clockwise seen from outside.
void SubdividedIcosahedron(int levels, std::vector<Eigen::Vector3d>* vertices,
                           std::vector<Eigen::Vector3i>* triangles);

}  // namespace cascade

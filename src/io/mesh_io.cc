// Mesh loading through assimp and binary PLY writing.
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>

#include "core/errors.h"
#include "io/io.h"
#include "io/io_internal.h"
#include "io/obj_reader.h"
#include "io/ply_check.h"

namespace cascade {
namespace {

std::string LowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// Final checks shared by every format.
// An STL file is binary when its size is that of the facet count in its header (84 + 50 n
// bytes), else ASCII, which starts with "solid". Refuses anything else before assimp sees it.
void CheckStlFile(const fs::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  const uintmax_t size = fs::file_size(path, ec);
  CASCADE_INPUT_CHECK(!ec, name << ": cannot read the file size");
  std::ifstream in(path, std::ios::binary);
  char head[84] = {};
  in.read(head, sizeof(head));
  uint32_t facets = 0;
  std::memcpy(&facets, head + 80, 4);
  if (size >= 84 && size == 84 + 50ull * facets) {
    CASCADE_INPUT_CHECK(facets > 0, name << ": binary STL has no facets");
    CASCADE_INPUT_CHECK(facets <= kMaxMeshFaces, name << ": STL of " << facets
                                                      << " facets exceeds the limit of "
                                                      << kMaxMeshFaces);
    return;
  }
  size_t i = 0;
  while (i < sizeof(head) && std::isspace(static_cast<unsigned char>(head[i]))) ++i;
  CASCADE_INPUT_CHECK(
      std::string_view(head + i, std::min<size_t>(5, sizeof(head) - i)) == "solid",
      name << ": not an STL file: not ASCII (no 'solid') and not binary (its header declares "
           << facets << " facets, " << 84 + 50ull * facets << " bytes; the file has " << size
           << ")");
  CASCADE_INPUT_CHECK(size / 50 <= static_cast<uintmax_t>(kMaxMeshFaces),
                      name << ": STL file exceeds the mesh size limit");
}

void FinishMesh(Mesh& mesh, const std::string& name) {
  CASCADE_INPUT_CHECK(!mesh.vertices.empty(), name << ": mesh has no vertices");
  CASCADE_INPUT_CHECK(static_cast<long long>(mesh.vertices.size()) <= kMaxMeshVertices &&
                          static_cast<long long>(mesh.triangles.size()) <= kMaxMeshFaces,
                      name << ": mesh of " << mesh.vertices.size() << " vertices and "
                           << mesh.triangles.size() << " triangles exceeds the limits ("
                           << kMaxMeshVertices << " vertices, " << kMaxMeshFaces << " faces)");
  CASCADE_INPUT_CHECK(!mesh.triangles.empty(), name << ": mesh has no triangles");
  for (const Eigen::Vector3f& v : mesh.vertices)
    CASCADE_INPUT_CHECK(v.allFinite(), name << ": mesh has non-finite vertex coordinates");
  if (!mesh.HasNormals()) mesh.ComputeVertexNormals();
}

}  // namespace

Mesh LoadMesh(const fs::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  CASCADE_INPUT_CHECK(fs::exists(path, ec), name << ": mesh file not found");
  CASCADE_INPUT_CHECK(fs::is_regular_file(path, ec),
                      name << ": not a regular file, expected a mesh (PLY, OBJ or STL)");
  if (LowerExtension(path) == ".obj") {
    Mesh mesh = io_internal::ReadObj(path);
    FinishMesh(mesh, name);
    return mesh;
  }
  if (LowerExtension(path) == ".ply") io_internal::CheckPlyFile(path);
  if (LowerExtension(path) == ".stl") CheckStlFile(path);

  Assimp::Importer importer;
  // Drop points and lines (they are not surfaces); keep the vertices exactly as stored.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(name, aiProcess_Triangulate);
  CASCADE_INPUT_CHECK(scene != nullptr,
                      name << ": cannot read mesh (assimp: " << importer.GetErrorString() << ")");
  CASCADE_INPUT_CHECK(
      !(scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE),
      name << ": mesh file is incomplete (assimp: " << importer.GetErrorString() << ")");

  Mesh mesh;
  bool all_normals = scene->mNumMeshes > 0;
  bool all_colors = scene->mNumMeshes > 0;
  size_t total_vertices = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    total_vertices += am->mNumVertices;
    all_normals = all_normals && am->HasNormals();
    all_colors = all_colors && am->HasVertexColors(0);
  }
  mesh.vertices.reserve(total_vertices);
  if (all_normals) mesh.normals.reserve(total_vertices);
  if (all_colors) mesh.colors.reserve(total_vertices);

  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    const int offset = static_cast<int>(mesh.vertices.size());
    for (unsigned i = 0; i < am->mNumVertices; ++i) {
      const aiVector3D& v = am->mVertices[i];
      mesh.vertices.emplace_back(v.x, v.y, v.z);
      if (all_normals) {
        const aiVector3D& n = am->mNormals[i];
        Eigen::Vector3f normal(n.x, n.y, n.z);
        const float len = normal.norm();
        mesh.normals.push_back(len > 0 && std::isfinite(len) ? Eigen::Vector3f(normal / len)
                                                             : Eigen::Vector3f(0, 0, 1));
      }
      if (all_colors) {
        const aiColor4D& c = am->mColors[0][i];
        mesh.colors.emplace_back(std::clamp(c.r, 0.0f, 1.0f), std::clamp(c.g, 0.0f, 1.0f),
                                 std::clamp(c.b, 0.0f, 1.0f));
      }
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points or lines
      Eigen::Vector3i tri(face.mIndices[0], face.mIndices[1], face.mIndices[2]);
      for (int k = 0; k < 3; ++k)
        CASCADE_INPUT_CHECK(tri[k] >= 0 && tri[k] < static_cast<int>(am->mNumVertices),
                            name << ": face " << f << " has vertex index " << tri[k]
                                 << " out of range [0, " << am->mNumVertices << ")");
      mesh.triangles.push_back(tri + Eigen::Vector3i::Constant(offset));
    }
  }
  FinishMesh(mesh, name);
  return mesh;
}

namespace {

template <typename T>
void AppendRaw(std::string& out, T value) {
  static_assert(std::is_trivially_copyable_v<T>);
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

}  // namespace

void WritePly(const fs::path& path, const Mesh& mesh) {
  mesh.Validate();
  const bool normals = mesh.HasNormals();
  const bool colors = mesh.HasColors();
  std::string out;
  out += "ply\nformat binary_little_endian 1.0\n";
  out += "element vertex " + std::to_string(mesh.vertices.size()) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  if (normals) out += "property float nx\nproperty float ny\nproperty float nz\n";
  if (colors) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out += "element face " + std::to_string(mesh.triangles.size()) + "\n";
  out += "property list uchar int vertex_indices\nend_header\n";
  const size_t vertex_bytes = 12 + (normals ? 12 : 0) + (colors ? 3 : 0);
  out.reserve(out.size() + mesh.vertices.size() * vertex_bytes + mesh.triangles.size() * 13);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    for (int k = 0; k < 3; ++k) AppendRaw<float>(out, mesh.vertices[i][k]);
    if (normals)
      for (int k = 0; k < 3; ++k) AppendRaw<float>(out, mesh.normals[i][k]);
    if (colors)
      for (int k = 0; k < 3; ++k) {
        const float c = std::clamp(mesh.colors[i][k], 0.0f, 1.0f);
        AppendRaw<uint8_t>(out, static_cast<uint8_t>(std::lround(c * 255.0f)));
      }
  }
  for (const Eigen::Vector3i& t : mesh.triangles) {
    AppendRaw<uint8_t>(out, 3);
    for (int k = 0; k < 3; ++k) AppendRaw<int32_t>(out, t[k]);
  }
  WriteTextAtomic(path, out);
}

}  // namespace cascade

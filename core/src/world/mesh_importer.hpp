#pragma once
// The mesh importer process's side (mesh_importer.cpp) and what it shares with the host's
// side (mesh_loader.cpp): a mesh as the file holds it, and the frames they exchange.

#include <algorithm>
#include <array>
#include <cstdint>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "vantage/error.hpp"
#include "vantage/mesh_import.hpp"
#include "vantage/sdk/types.hpp"

namespace vantage::core::mesh_import {

using Triangle = std::array<std::uint32_t, 3>;
using sdk::Vec3;

// A mesh as the file holds it: unscaled, in the file's frame.
struct RawMesh {
  std::vector<Vec3> vertices;
  std::vector<Triangle> triangles;
  unsigned depth = 0;  // of the node tree
};

// Checks a mesh read earlier against this import's limits (a cached mesh met another's).
inline void checkLimits(const std::string& path, const RawMesh& mesh, const MeshLimits& limits) {
  if (mesh.depth > limits.max_nesting)
    throw InputError(path, 0, "mesh nodes nest deeper than " + std::to_string(limits.max_nesting) + " levels (meshes.max_nesting)");
  if (mesh.vertices.size() > limits.max_vertices)
    throw InputError(path, 0, "mesh has more than " + std::to_string(limits.max_vertices) + " vertices (meshes.max_vertices)");
  if (mesh.triangles.size() > limits.max_triangles)
    throw InputError(path, 0, "mesh has more than " + std::to_string(limits.max_triangles) + " triangles (meshes.max_triangles)");
}

inline std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

inline std::string formatList(const std::set<std::string>& formats) {
  std::string out;
  for (const auto& f : formats) out += (out.empty() ? "" : ", ") + f;
  return out;
}

// An import that ran out of memory (assimp caught the allocation failure and gave up): the
// importer process ends after it, as it would had the failure reached it.
struct ImportOutOfMemory : InputError {
  using InputError::InputError;
};

// The importer process and the host speak in frames over a socket pair. A request: the
// path's length and bytes, then the limits one import checks. An answer: a tag, whether the
// process ends after it, then the mesh (counts, coordinates, triangles) or the error's
// length and text.
inline constexpr char kMeshTag = 'M';
inline constexpr char kErrorTag = 'E';
inline constexpr char kAcceptedTag = 'A';  // a URDF the parser read without complaint
// What a request asks: a mesh file imported, or a URDF's text parsed.
inline constexpr char kImportMesh = 'm';
inline constexpr char kParseUrdf = 'u';
inline constexpr std::size_t kMostUrdfBytes = std::size_t{64} << 20;
inline constexpr std::size_t kAnswerHeader = 2;  // the tag, then 1 when the process ends after this answer
inline constexpr std::size_t kMostErrorBytes = 1 << 16;
inline constexpr std::size_t kMostPathBytes = 1 << 16;
inline constexpr std::uint64_t kMostCount = std::uint64_t{1} << 40;  // of vertices or triangles: sizes stay far from overflow

struct ImportRequest {
  char kind = kImportMesh;
  std::string path;  // of the mesh; of a URDF, its text
  MeshLimits limits;
};

// The import itself, in this process: assimp with validation, the node tree walked without
// recursion, every limit checked. Throws InputError naming the file (ImportOutOfMemory when
// the allocation failed).
RawMesh importWithAssimp(const std::string& path, const MeshLimits& limits);

// A request's frame.
std::string encodeRequest(char kind, const std::string& path, const MeshLimits& limits);

// The importer process's life: requests read from @p requests until the host closes its
// end, answers written to @p answers, the process's growth bounded by @p memory_bytes.
void serveImports(int requests, int answers, std::uint64_t memory_bytes);

}  // namespace vantage::core::mesh_import

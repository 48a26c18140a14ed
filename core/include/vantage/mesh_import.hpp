#pragma once
/// @file mesh_import.hpp
/// @brief What mesh import accepts (`meshes:` in a deployment): formats, sizes, and the
/// child process it runs in, so that no mesh file can take the host down.

#include <cstdint>
#include <set>
#include <string>

namespace vantage {

/// Limits of mesh import. A file outside them is an InputError naming it.
struct MeshLimits {
  /// Lower-case file extensions imported. PLY, OFF and assimp's other readers are off unless
  /// listed here.
  std::set<std::string> formats{"stl", "obj", "dae", "gltf", "glb"};
  std::uint64_t max_file_bytes = 256ull << 20;
  std::uint64_t max_vertices = 5'000'000;
  std::uint64_t max_triangles = 5'000'000;
  /// Depth of the file's node tree (COLLADA and glTF nest parts in nodes).
  unsigned max_nesting = 64;
  /// CPU time of one import, seconds; the wall-clock deadline is twice that plus 5 s.
  double cpu_seconds = 30;
  /// Memory the import may allocate beyond what the host had mapped, bytes.
  std::uint64_t memory_bytes = 2ull << 30;
  /// Import in a child process (true), so that a crash, a hang or an allocation storm in the
  /// importer ends that process alone; or in the host (false: a debugging aid).
  bool isolated = true;
};

}  // namespace vantage

#pragma once
// Loads triangle meshes through assimp, in an importer process with limits (vantage/mesh_import.hpp).

#include <cstdint>
#include <string>

#include "vantage/mesh_import.hpp"
#include "vantage/sdk/types.hpp"

namespace vantage::core {

// Reads @p path, scales it, and returns its triangles in the file's frame. Throws
// InputError naming the file when it is missing, of a format not in @p limits, larger than
// they allow, unreadable, corrupt, has no triangles, or when the importer crashed, hung or
// ran out of memory. A file's content is imported once per process (cached by digest).
sdk::MeshShape loadMesh(const std::string& path, double scale, const MeshLimits& limits = {});

// Has the importer process parse @p text, the URDF read from @p path, before the host parses
// it: a parser that crashes or runs away ends that process, and this throws InputError
// naming the file; so does a parser error, with what the parser said.
void checkUrdfInImporter(const std::string& path, const std::string& text, const MeshLimits& limits);

// How many imports this process has run (cache misses), for tests and the bench.
std::uint64_t meshImports();
// How many importer processes this process has started: one serves every import until it
// crashes, overruns a limit or is given another memory budget.
std::uint64_t meshImporterStarts();
// How many importer processes were found stuck (no CPU used for 5 s while an answer was due)
// and replaced, their request asked again of a new one.
std::uint64_t meshImportersReplaced();
// For tests: the next importer process started waits forever before reading its first
// request, as one forked while another thread held a lock it needs would.
void stallNextMeshImporter();
// Reads one complete answer of the importer process, as the host does: the mesh, or an
// InputError naming @p path (the importer's own error, or "the importer's answer is
// inconsistent" / "larger than the mesh limits allow" for bytes that break the protocol).
// For tests and the fuzzer: what the host trusts of whatever the process sends.
sdk::MeshShape decodeImporterAnswer(const std::string& path, const MeshLimits& limits, const std::string& answer);
// The most meshes the import cache holds (10,000 unless set; tests set fewer).
void setMeshCacheEntries(std::size_t entries);

}  // namespace vantage::core

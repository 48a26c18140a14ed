#pragma once
// Mesh import: each default format read from distinct files (so that the content cache
// does not answer), in the host's own process, through the kept importer process, and
// through a fresh process per file.

#include <sstream>
#include <string>

namespace vantage::bench {

// Imports @p files distinct files of each format whose seed lives in @p mesh_dir (the test
// meshes: cube.stl, cube.obj, cube.dae, cube.gltf). Prints a line per format and writes a
// Markdown table to @p md. Returns false when an import failed.
bool runMeshBench(const std::string& mesh_dir, int files, std::ostringstream& md);

}  // namespace vantage::bench

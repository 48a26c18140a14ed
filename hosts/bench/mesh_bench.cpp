#include "mesh_bench.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <iterator>
#include <vector>

#include "vantage/error.hpp"
#include "support/mesh_import.hpp"

namespace vantage::bench {
namespace {

using Clock = std::chrono::steady_clock;

std::string readAll(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The seed's text with a mark that makes the file's content its own (each format's way of
// saying nothing: a comment, a solid's name, a generator string).
std::string marked(const std::string& format, const std::string& seed, const std::string& mark) {
  if (format == "obj") return "# " + mark + "\n" + seed;
  if (format == "dae") {
    const auto at = seed.find("?>");
    return at == std::string::npos ? "<!-- " + mark + " -->\n" + seed : seed.substr(0, at + 2) + "<!-- " + mark + " -->" + seed.substr(at + 2);
  }
  if (format == "stl") {
    const auto end = seed.find('\n');
    return "solid " + mark + seed.substr(end);
  }
  const auto at = seed.find("\"version\"");  // gltf
  return seed.substr(0, at) + "\"generator\": \"" + mark + "\", " + seed.substr(at);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

std::string fmt(double v) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(2) << v;
  return o.str();
}

}  // namespace

bool runMeshBench(const std::string& mesh_dir, int files, std::ostringstream& md) {
  const auto dir = std::filesystem::temp_directory_path() / ("vantage-bench-meshes-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  md << "| format | in the host, ms | importer process, ms | a process per file, ms | kept / host | per file / kept |\n"
     << "| --- | --- | --- | --- | --- | --- |\n";
  bool ok = true;
  int serial = 0;
  for (const std::string format : {"stl", "obj", "dae", "gltf"}) {
    const std::string seed = readAll(std::filesystem::path(mesh_dir) / ("cube." + format));
    // One way of importing: the median of @p files imports of fresh content.
    auto measure = [&](auto&& limits_for) {
      std::vector<double> ms;
      for (int i = 0; i < files; ++i) {
        const auto path = dir / ("m." + format);
        std::ofstream(path, std::ios::binary | std::ios::trunc) << marked(format, seed, "bench " + std::to_string(++serial));
        const MeshLimits limits = limits_for(i);
        const auto t0 = Clock::now();
        try {
          support::importMesh(path.string(), 1.0, limits);
        } catch (const InputError& e) {
          std::cerr << "vantage-bench: " << e.what() << "\n";
          ok = false;
        }
        ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      }
      return median(ms);
    };
    const double host = measure([](int) {
      MeshLimits l;
      l.isolated = false;
      return l;
    });
    const double kept = measure([](int) { return MeshLimits{}; });
    // Another memory budget is another process: a fresh one for every file.
    const double fresh = measure([](int i) {
      MeshLimits l;
      l.memory_bytes += 4096u * static_cast<unsigned>(i + 1);
      return l;
    });
    std::cout << "meshes " << format << ": in the host " << fmt(host) << " ms, importer process " << fmt(kept)
              << " ms, a process per file " << fmt(fresh) << " ms (medians of " << files << ")\n";
    md << "| " << format << " | " << fmt(host) << " | " << fmt(kept) << " | " << fmt(fresh) << " | " << fmt(kept / host)
       << " | " << fmt(fresh / kept) << " |\n";
  }
  std::filesystem::remove_all(dir);
  return ok;
}

}  // namespace vantage::bench

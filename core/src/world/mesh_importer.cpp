// The mesh importer process: assimp runs here, in a process forked from the host, under CPU
// and memory limits; it reads requests (a mesh file to import, a URDF's text to parse) and
// answers with the mesh or the error (mesh_importer.hpp has the frames).
#include "world/mesh_importer.hpp"

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <signal.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <assimp/Importer.hpp>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <optional>

#include "process/child.hpp"
#include "world/urdf_check.hpp"

namespace vantage::core::mesh_import {

// The import itself: assimp with validation, the node tree walked without recursion, every
// limit checked. Throws InputError naming the file.
RawMesh importWithAssimp(const std::string& path, const MeshLimits& limits) {
  Assimp::Importer importer;
  // Geometry is taken in the file's own axes, as URDF and scenario poses expect: assimp would
  // otherwise turn a Z-up COLLADA file into its Y-up convention.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  // The extension picks the reader (it is on the allow-list): never a guess by content.
  const aiScene* scene = importer.ReadFile(path, aiProcess_ValidateDataStructure | aiProcess_Triangulate |
                                                     aiProcess_JoinIdenticalVertices | aiProcess_SortByPType);
  if (scene == nullptr || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) || scene->mRootNode == nullptr) {
    const std::string why = importer.GetErrorString();
    // Validation refuses a mesh without faces: an empty file, said plainly.
    if (why.find("contains no faces") != std::string::npos || why.find("no vertices") != std::string::npos)
      throw InputError(path, 0, "mesh has no triangles (" + why + ")");
    if (why.find("bad_alloc") != std::string::npos)
      throw ImportOutOfMemory(path, 0, "cannot read mesh: the import ran out of its memory limit (meshes.import_memory_mib)");
    throw InputError(path, 0, "cannot read mesh: " + why);
  }

  RawMesh mesh;
  struct Pending {
    const aiNode* node;
    aiMatrix4x4 parent;
    unsigned depth;
  };
  // COLLADA and glTF place parts with node transforms: each mesh gets its node's.
  std::vector<Pending> stack{{scene->mRootNode, aiMatrix4x4{}, 1}};
  while (!stack.empty()) {
    const Pending p = stack.back();
    stack.pop_back();
    if (p.depth > limits.max_nesting)
      throw InputError(path, 0, "mesh nodes nest deeper than " + std::to_string(limits.max_nesting) +
                                    " levels (meshes.max_nesting)");
    mesh.depth = std::max(mesh.depth, p.depth);
    const aiMatrix4x4 transform = p.parent * p.node->mTransformation;
    for (unsigned i = 0; i < p.node->mNumMeshes; ++i) {
      if (p.node->mMeshes[i] >= scene->mNumMeshes) throw InputError(path, 0, "a node names a mesh the file does not have");
      const aiMesh* m = scene->mMeshes[p.node->mMeshes[i]];
      if (!(m->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
      if (mesh.vertices.size() + m->mNumVertices > limits.max_vertices)
        throw InputError(path, 0, "mesh has more than " + std::to_string(limits.max_vertices) + " vertices (meshes.max_vertices)");
      const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
      for (unsigned v = 0; v < m->mNumVertices; ++v) {
        const aiVector3D q = transform * m->mVertices[v];
        mesh.vertices.emplace_back(q.x, q.y, q.z);
      }
      for (unsigned f = 0; f < m->mNumFaces; ++f) {
        const aiFace& face = m->mFaces[f];
        if (face.mNumIndices != 3) continue;
        for (unsigned k = 0; k < 3; ++k)
          if (face.mIndices[k] >= m->mNumVertices) throw InputError(path, 0, "a face names a vertex the mesh does not have");
        if (mesh.triangles.size() >= limits.max_triangles)
          throw InputError(path, 0, "mesh has more than " + std::to_string(limits.max_triangles) + " triangles (meshes.max_triangles)");
        mesh.triangles.push_back({base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
      }
    }
    for (unsigned c = 0; c < p.node->mNumChildren; ++c) stack.push_back({p.node->mChildren[c], transform, p.depth + 1});
  }
  if (mesh.triangles.empty()) throw InputError(path, 0, "mesh has no triangles");
  for (const auto& v : mesh.vertices)
    if (!v.allFinite()) throw InputError(path, 0, "mesh has a vertex that is not a finite number");
  return mesh;
}


std::string encodeRequest(char kind, const std::string& path, const MeshLimits& limits) {
  const std::uint64_t numbers[4] = {path.size(), limits.max_vertices, limits.max_triangles, limits.max_nesting};
  std::string out(1, kind);
  out.append(reinterpret_cast<const char*>(numbers), sizeof(numbers));
  out.append(reinterpret_cast<const char*>(&limits.cpu_seconds), sizeof(double));
  return out + path;
}

namespace {

std::optional<ImportRequest> readRequest(int fd) {
  char kind = 0;
  std::uint64_t numbers[4];
  double cpu = 0;
  if (!readExactly(fd, &kind, 1) || !readExactly(fd, numbers, sizeof(numbers)) || !readExactly(fd, &cpu, sizeof(cpu)))
    return std::nullopt;
  if ((kind != kImportMesh && kind != kParseUrdf) || numbers[0] > (kind == kParseUrdf ? kMostUrdfBytes : kMostPathBytes))
    return std::nullopt;
  ImportRequest r;
  r.kind = kind;
  r.path.resize(numbers[0]);
  if (!readExactly(fd, r.path.data(), r.path.size())) return std::nullopt;
  r.limits.max_vertices = numbers[1];
  r.limits.max_triangles = numbers[2];
  r.limits.max_nesting = static_cast<unsigned>(numbers[3]);
  r.limits.cpu_seconds = cpu;
  return r;
}

// Gives the next import @p seconds of CPU time from now: a timer on the process's CPU clock
// (to the microsecond) raises SIGXCPU past it, which ends the process; the soft RLIMIT_CPU,
// moved with the process's use, is the backstop in whole seconds.
void allowCpuSeconds(double seconds, timer_t* cpu_timer) {
  if (!(seconds > 0)) return;
  if (cpu_timer != nullptr) {
    itimerspec when{};
    const double whole = std::floor(seconds);
    when.it_value.tv_sec = static_cast<time_t>(whole);
    when.it_value.tv_nsec = std::max(1L, static_cast<long>((seconds - whole) * 1e9));
    ::timer_settime(*cpu_timer, 0, &when, nullptr);
  }
  rusage used{};
  ::getrusage(RUSAGE_SELF, &used);
  const double spent = static_cast<double>(used.ru_utime.tv_sec + used.ru_stime.tv_sec) +
                       1e-6 * static_cast<double>(used.ru_utime.tv_usec + used.ru_stime.tv_usec);
  rlimit cpu{};
  ::getrlimit(RLIMIT_CPU, &cpu);
  cpu.rlim_cur = static_cast<rlim_t>(std::ceil(spent + std::max(1.0, seconds)));
  if (cpu.rlim_max != RLIM_INFINITY) cpu.rlim_cur = std::min(cpu.rlim_cur, cpu.rlim_max);
  ::setrlimit(RLIMIT_CPU, &cpu);
}

// Imports one file and writes the answer. Returns false when the process ends after it: an
// allocation failed, or what it maps has grown by more than @p most_growth since @p
// mapped_at_start (assimp leaks on some malformed files, and a long-lived process must not
// carry that into every later import).
bool answerRequest(int fd, const ImportRequest& request, std::uint64_t mapped_at_start, std::uint64_t most_growth) {
  auto grown = [&] { return mappedBytes() > mapped_at_start + most_growth; };
  std::string error;
  bool last = false;
  if (request.kind == kParseUrdf) {
    try {
      error = urdfParserProblem(request.path);
    } catch (const std::bad_alloc&) {
      error = "the URDF parser ran out of its memory limit (meshes.import_memory_mib)";
      last = true;
    }
    if (error.empty()) {
      last = grown();
      const char header[kAnswerHeader] = {kAcceptedTag, last ? '\1' : '\0'};
      return writeAll(fd, header, sizeof(header)) && !last;
    }
    error = "not a valid URDF: " + error;
  } else try {
    const RawMesh mesh = importWithAssimp(request.path, request.limits);
    const std::uint64_t counts[3] = {mesh.vertices.size(), mesh.triangles.size(), mesh.depth};
    std::vector<double> coordinates;
    coordinates.reserve(3 * mesh.vertices.size());
    for (const auto& v : mesh.vertices) coordinates.insert(coordinates.end(), {v.x(), v.y(), v.z()});
    last = grown();
    const char header[kAnswerHeader] = {kMeshTag, last ? '\1' : '\0'};
    return writeAll(fd, header, sizeof(header)) && writeAll(fd, counts, sizeof(counts)) &&
           writeAll(fd, coordinates.data(), coordinates.size() * sizeof(double)) &&
           writeAll(fd, mesh.triangles.data(), mesh.triangles.size() * sizeof(Triangle)) && !last;
  } catch (const InputError& e) {
    last = dynamic_cast<const ImportOutOfMemory*>(&e) != nullptr;
    error = e.what();
    const std::string prefix = request.path + ": ";
    if (error.rfind(prefix, 0) == 0) error.erase(0, prefix.size());
  } catch (const std::bad_alloc&) {
    error = "the import ran out of its memory limit (meshes.import_memory_mib)";
    last = true;
  } catch (const std::exception& e) {
    error = std::string("cannot read mesh: ") + e.what();
  }
  error.resize(std::min(error.size(), kMostErrorBytes));
  last = last || grown();
  const char header[kAnswerHeader] = {kErrorTag, last ? '\1' : '\0'};
  const std::uint64_t size = error.size();
  return writeAll(fd, header, sizeof(header)) && writeAll(fd, &size, sizeof(size)) &&
         writeAll(fd, error.data(), error.size()) && !last;
}

// Requests until the host closes its end, or until one leaves the process larger by a
// quarter of its memory budget.
}  // namespace

void serveImports(int requests, int answers, std::uint64_t memory_bytes) {
  // Only its two channels: the host's sockets, journal and other children's pipes stay the
  // host's (a listening port must close when the host closes it).
  const int low = std::min(requests, answers), high = std::max(requests, answers);
  if (low > 3) ::close_range(3, static_cast<unsigned>(low - 1), 0);
  if (high > low + 1) ::close_range(static_cast<unsigned>(low + 1), static_cast<unsigned>(high - 1), 0);
  ::close_range(static_cast<unsigned>(high + 1), ~0u, 0);
  ::signal(SIGXCPU, SIG_DFL);
  ::signal(SIGPIPE, SIG_DFL);
  sigset_t cpu_signal;
  sigemptyset(&cpu_signal);
  sigaddset(&cpu_signal, SIGXCPU);
  ::pthread_sigmask(SIG_UNBLOCK, &cpu_signal, nullptr);  // the forking thread may have blocked it
  sigevent on_expiry{};
  on_expiry.sigev_notify = SIGEV_SIGNAL;
  on_expiry.sigev_signo = SIGXCPU;
  timer_t cpu_timer{};
  const bool timed = ::timer_create(CLOCK_PROCESS_CPUTIME_ID, &on_expiry, &cpu_timer) == 0;
  const std::uint64_t mapped_at_start = mappedBytes();
  const std::uint64_t most_growth = memory_bytes > 0 ? memory_bytes / 4 : std::uint64_t{512} << 20;
  while (const auto request = readRequest(requests)) {
    allowCpuSeconds(request->limits.cpu_seconds, timed ? &cpu_timer : nullptr);
    const bool more = answerRequest(answers, *request, mapped_at_start, most_growth);
    if (timed) {
      const itimerspec disarmed{};
      ::timer_settime(cpu_timer, 0, &disarmed, nullptr);
    }
    if (!more) return;
  }
}


}  // namespace vantage::core::mesh_import

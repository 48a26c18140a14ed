#include "world/mesh_loader.hpp"

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <assimp/Importer.hpp>
#include <boost/uuid/detail/sha1.hpp>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <system_error>
#include <vector>

#include "process/child.hpp"
#include "world/urdf_check.hpp"
#include "vantage/error.hpp"

namespace vantage::core {
namespace {

using Triangle = std::array<std::uint32_t, 3>;
using sdk::Vec3;

// A mesh as the file holds it: unscaled, in the file's frame.
struct RawMesh {
  std::vector<Vec3> vertices;
  std::vector<Triangle> triangles;
  unsigned depth = 0;  // of the node tree
};

// Checks a mesh read earlier against this import's limits (a cached mesh met another's).
void checkLimits(const std::string& path, const RawMesh& mesh, const MeshLimits& limits) {
  if (mesh.depth > limits.max_nesting)
    throw InputError(path, 0, "mesh nodes nest deeper than " + std::to_string(limits.max_nesting) + " levels (meshes.max_nesting)");
  if (mesh.vertices.size() > limits.max_vertices)
    throw InputError(path, 0, "mesh has more than " + std::to_string(limits.max_vertices) + " vertices (meshes.max_vertices)");
  if (mesh.triangles.size() > limits.max_triangles)
    throw InputError(path, 0, "mesh has more than " + std::to_string(limits.max_triangles) + " triangles (meshes.max_triangles)");
}

std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

std::string formatList(const std::set<std::string>& formats) {
  std::string out;
  for (const auto& f : formats) out += (out.empty() ? "" : ", ") + f;
  return out;
}

// An import that ran out of memory (assimp caught the allocation failure and gave up): the
// importer process ends after it, as it would had the failure reached it.
struct ImportOutOfMemory : InputError {
  using InputError::InputError;
};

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

// The importer process and the host speak in frames over a socket pair. A request: the
// path's length and bytes, then the limits one import checks. An answer: a tag, whether the
// process ends after it, then the mesh (counts, coordinates, triangles) or the error's
// length and text.
constexpr char kMeshTag = 'M';
constexpr char kErrorTag = 'E';
constexpr char kAcceptedTag = 'A';  // a URDF the parser read without complaint
// What a request asks: a mesh file imported, or a URDF's text parsed.
constexpr char kImportMesh = 'm';
constexpr char kParseUrdf = 'u';
constexpr std::size_t kMostUrdfBytes = std::size_t{64} << 20;
constexpr std::size_t kAnswerHeader = 2;  // the tag, then 1 when the process ends after this answer
constexpr std::size_t kMostErrorBytes = 1 << 16;
constexpr std::size_t kMostPathBytes = 1 << 16;
constexpr std::uint64_t kMostCount = std::uint64_t{1} << 40;  // of vertices or triangles: sizes stay far from overflow

struct ImportRequest {
  char kind = kImportMesh;
  std::string path;  // of the mesh; of a URDF, its text
  MeshLimits limits;
};

std::string encodeRequest(char kind, const std::string& path, const MeshLimits& limits) {
  const std::uint64_t numbers[4] = {path.size(), limits.max_vertices, limits.max_triangles, limits.max_nesting};
  std::string out(1, kind);
  out.append(reinterpret_cast<const char*>(numbers), sizeof(numbers));
  out.append(reinterpret_cast<const char*>(&limits.cpu_seconds), sizeof(double));
  return out + path;
}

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

// The importer process's life: requests until the host closes its end, or until one leaves
// the process larger by a quarter of its memory budget.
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

std::string describeEnd(int status) {
  if (Child::ranOutOfCpu(status)) return "the import used up its CPU time (meshes.import_cpu_seconds)";
  if (WIFSIGNALED(status)) return "the importer crashed (signal " + std::to_string(WTERMSIG(status)) + ": " + ::strsignal(WTERMSIG(status)) + ")";
  if (WIFEXITED(status)) return "the importer ended (exit " + std::to_string(WEXITSTATUS(status)) + ") without an answer";
  return "the importer ended without an answer";
}

// How many bytes the answer in @p answer takes once complete: 0 while its header is not all
// there. Throws InputError when the header already breaks the protocol or the limits.
std::size_t answerSize(const std::string& path, const MeshLimits& limits, const std::string& answer) {
  if (answer.size() < kAnswerHeader) return 0;
  const char tag = answer[0];
  if ((tag != kErrorTag && tag != kMeshTag && tag != kAcceptedTag) || (answer[1] != 0 && answer[1] != 1))
    throw InputError(path, 0, "cannot read mesh: the importer's answer is inconsistent");
  if (tag == kAcceptedTag) return kAnswerHeader;
  if (tag == kErrorTag) {
    std::uint64_t size = 0;
    if (answer.size() < kAnswerHeader + sizeof(size)) return 0;
    std::memcpy(&size, answer.data() + kAnswerHeader, sizeof(size));
    if (size > kMostErrorBytes) throw InputError(path, 0, "cannot read mesh: the importer's answer is inconsistent");
    return kAnswerHeader + sizeof(size) + size;
  }
  std::uint64_t counts[3];
  if (answer.size() < kAnswerHeader + sizeof(counts)) return 0;
  std::memcpy(counts, answer.data() + kAnswerHeader, sizeof(counts));
  if (counts[0] > limits.max_vertices || counts[1] > limits.max_triangles || counts[2] > limits.max_nesting)
    throw InputError(path, 0, "cannot read mesh: the importer's answer is larger than the mesh limits allow");
  if (counts[0] > kMostCount || counts[1] > kMostCount)  // limits set that high through the API
    throw InputError(path, 0, "cannot read mesh: the importer's answer is inconsistent");
  return kAnswerHeader + sizeof(counts) + counts[0] * 3 * sizeof(double) + counts[1] * sizeof(Triangle);
}

// The mesh or the error in a complete answer of answerSize() bytes.
RawMesh decodeAnswer(const std::string& path, const std::string& answer) {
  if (answer[0] == kErrorTag) throw InputError(path, 0, answer.substr(kAnswerHeader + sizeof(std::uint64_t)));
  if (answer[0] == kAcceptedTag) return {};
  std::uint64_t counts[3];
  std::memcpy(counts, answer.data() + kAnswerHeader, sizeof(counts));
  std::size_t at = kAnswerHeader + sizeof(counts);
  RawMesh mesh;
  mesh.depth = static_cast<unsigned>(counts[2]);
  mesh.vertices.resize(counts[0]);
  for (auto& v : mesh.vertices) {
    double xyz[3];
    std::memcpy(xyz, answer.data() + at, sizeof(xyz));
    at += sizeof(xyz);
    v = Vec3(xyz[0], xyz[1], xyz[2]);
  }
  mesh.triangles.resize(counts[1]);
  if (!mesh.triangles.empty()) std::memcpy(mesh.triangles.data(), answer.data() + at, mesh.triangles.size() * sizeof(Triangle));
  for (const auto& t : mesh.triangles)
    for (auto i : t)
      if (i >= mesh.vertices.size()) throw InputError(path, 0, "cannot read mesh: the importer's answer is inconsistent");
  for (const auto& v : mesh.vertices)
    if (!v.allFinite()) throw InputError(path, 0, "cannot read mesh: the importer's answer is inconsistent");
  return mesh;
}

std::atomic<std::uint64_t> importer_starts{0};
std::atomic<std::uint64_t> importers_replaced{0};
std::atomic<bool> stall_next_importer{false};

// How long an importer may use no CPU while its answer is due before it counts as stuck.
constexpr std::chrono::seconds kStuckAfter{5};

// One importer process, forked at the first import and kept for the next ones: a fork and a
// fresh heap per file cost more than most imports (assimp's OBJ reader fills a 16 MiB line
// buffer, which a new process must fault in page by page). Whatever the importer does
// (crash, loop, allocate without end) ends that process; the host reads a clean error and
// starts another at the next import. A fork, not a helper executable: the core is a library
// embedded in programs that ship no helper, and the process has its host's build
// (sanitizers included). Imports are taken one at a time.
class ImportProcess {
 public:
  ~ImportProcess() { stop(); }

  RawMesh import(const std::string& path, const MeshLimits& limits) { return ask(kImportMesh, path, path, limits); }

  // Has the importer parse a URDF's text; throws InputError naming @p path with what the
  // parser said, or that it crashed or overran its limits.
  void parseUrdf(const std::string& path, const std::string& text, const MeshLimits& limits) {
    ask(kParseUrdf, path, text, limits);  // an accepted URDF answers with no mesh
  }

 private:
  RawMesh ask(char kind, const std::string& path, const std::string& payload, const MeshLimits& limits) {
    std::lock_guard lock(mutex_);
    if (child_ && (memory_bytes_ != limits.memory_bytes || !child_->running())) stop();
    const std::string request = encodeRequest(kind, payload, limits);
    const std::string doing = kind == kParseUrdf ? "cannot read URDF: " : "cannot read mesh: ";
    if (!child_ || !send(request)) {
      stop();
      start(path, limits);
      if (!send(request)) {
        stop();
        throw InputError(path, 0, "cannot start the mesh importer: it ended before reading the request");
      }
    }
    const double seconds = 2 * limits.cpu_seconds + 5;
    const auto budget = std::chrono::duration_cast<Child::Clock::duration>(std::chrono::duration<double>(seconds));
    auto deadline = Child::Clock::now() + budget;
    // A process that uses no CPU at all while its answer is due is stuck, not slow (one forked
    // while another of the host's threads held a lock it needs, say): it is replaced once, and
    // the request asked again. A slow import uses CPU, and its own limit ends it.
    bool replaced = false;
    double cpu_seen = child_->cpuSeconds();
    auto cpu_moved = Child::Clock::now();
    std::string answer;
    std::size_t size = 0;
    try {
      while (size == 0 || answer.size() < size) {
        const auto now = Child::Clock::now();
        const Child::Read read = child_->readSome(answer, std::min(deadline, now + std::chrono::seconds(1)));
        if (read == Child::Read::Late) {
          if (Child::Clock::now() >= deadline)
            throw InputError(path, 0, doing + "the import did not finish in " + std::to_string(static_cast<int>(seconds)) + " s");
          const double cpu = child_->cpuSeconds();
          if (cpu < 0 || cpu != cpu_seen) {
            cpu_seen = cpu;
            cpu_moved = Child::Clock::now();
          } else if (!replaced && answer.empty() && Child::Clock::now() - cpu_moved >= kStuckAfter) {
            stop();
            start(path, limits);
            if (!send(request)) throw InputError(path, 0, "cannot start the mesh importer: it ended before reading the request");
            ++importers_replaced;
            replaced = true;
            deadline = Child::Clock::now() + budget;
            cpu_seen = child_->cpuSeconds();
            cpu_moved = Child::Clock::now();
          }
          continue;
        }
        if (read == Child::Read::Closed) throw InputError(path, 0, doing + describeEnd(child_->finish(false)));
        size = answerSize(path, limits, answer);
      }
      if (answer.size() > size) throw InputError(path, 0, "cannot read mesh: the importer's answer is inconsistent");
    } catch (const InputError&) {
      stop();  // a process that broke off, overran or broke the protocol is not asked again
      throw;
    }
    if (answer[1] == 1) stop();  // it ends after this answer: reaped now, not mistaken later for a crash
    return decodeAnswer(path, answer);
  }

  void start(const std::string& path, const MeshLimits& limits) {
    int channel[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, channel) != 0)
      throw InputError(path, 0, std::string("cannot start the mesh importer: ") + std::strerror(errno));
    ChildLimits child_limits;  // CPU time is given per import
    child_limits.memory_bytes = limits.memory_bytes;
    try {
      const int requests = channel[1];
      const std::uint64_t budget = limits.memory_bytes;
      const bool stall = stall_next_importer.exchange(false);
      child_.emplace(
          [requests, budget, stall](int answers) {
            while (stall) ::pause();
            serveImports(requests, answers, budget);
          },
          child_limits);
    } catch (const std::system_error& e) {
      ::close(channel[0]);
      ::close(channel[1]);
      throw InputError(path, 0, std::string("cannot start the mesh importer: ") + e.what());
    }
    ::close(channel[1]);
    requests_ = channel[0];
    memory_bytes_ = limits.memory_bytes;
    ++importer_starts;
  }

  void stop() {
    if (requests_ >= 0) ::close(requests_);
    requests_ = -1;
    child_.reset();  // kills and reaps a process still running
  }

  // Writes a request; false when the process is gone (no SIGPIPE: a socket, MSG_NOSIGNAL).
  bool send(const std::string& request) {
    std::size_t done = 0;
    while (done < request.size()) {
      const ssize_t n = ::send(requests_, request.data() + done, request.size() - done, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return false;
      done += static_cast<std::size_t>(n);
    }
    return true;
  }

  std::mutex mutex_;
  std::optional<Child> child_;
  int requests_ = -1;
  std::uint64_t memory_bytes_ = 0;  // the budget the running process was given
};

ImportProcess& importProcess() {
  static ImportProcess instance;
  return instance;
}

// Meshes already read, by their content's SHA-1 (with the format that read them): a file is
// imported once however many links or objects use it. Bounded in bytes and in entries (empty
// meshes weigh nothing): the oldest go first.
class MeshCache {
 public:
  std::shared_ptr<const RawMesh> find(const std::string& key) {
    std::lock_guard lock(mutex_);
    auto it = meshes_.find(key);
    return it == meshes_.end() ? nullptr : it->second;
  }
  void setMaxEntries(std::size_t entries) {
    std::lock_guard lock(mutex_);
    max_entries_ = std::max<std::size_t>(1, entries);
  }
  void add(const std::string& key, std::shared_ptr<const RawMesh> mesh) {
    std::lock_guard lock(mutex_);
    if (meshes_.count(key)) return;
    bytes_ += size(*mesh);
    meshes_.emplace(key, std::move(mesh));
    order_.push_back(key);
    while ((bytes_ > kMaxBytes || order_.size() > max_entries_) && order_.size() > 1) {
      auto oldest = meshes_.find(order_.front());
      bytes_ -= size(*oldest->second);
      meshes_.erase(oldest);
      order_.pop_front();
    }
  }

 private:
  static std::size_t size(const RawMesh& m) { return m.vertices.size() * sizeof(Vec3) + m.triangles.size() * sizeof(Triangle); }
  static constexpr std::size_t kMaxBytes = 512u << 20;
  std::size_t max_entries_ = 10000;
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<const RawMesh>> meshes_;
  std::deque<std::string> order_;
  std::size_t bytes_ = 0;
};

std::atomic<std::uint64_t> imports{0};

MeshCache& cache() {
  static MeshCache instance;
  return instance;
}

std::string digest(const std::string& bytes) {
  boost::uuids::detail::sha1 sha;
  sha.process_bytes(bytes.data(), bytes.size());
  boost::uuids::detail::sha1::digest_type words;
  sha.get_digest(words);
  std::ostringstream out;
  out << std::hex;
  for (unsigned w : words) out << w << '.';
  return out.str();
}

}  // namespace

std::uint64_t meshImports() { return imports.load(); }

std::uint64_t meshImporterStarts() { return importer_starts.load(); }

std::uint64_t meshImportersReplaced() { return importers_replaced.load(); }

void stallNextMeshImporter() { stall_next_importer = true; }

sdk::MeshShape decodeImporterAnswer(const std::string& path, const MeshLimits& limits, const std::string& answer) {
  const std::size_t size = answerSize(path, limits, answer);
  if (size == 0 || answer.size() != size) throw InputError(path, 0, "cannot read mesh: the importer's answer is inconsistent");
  RawMesh raw = decodeAnswer(path, answer);
  sdk::MeshShape mesh;
  mesh.path = path;
  mesh.scale = 1.0;
  mesh.vertices = std::move(raw.vertices);
  mesh.triangles = std::move(raw.triangles);
  return mesh;
}

void setMeshCacheEntries(std::size_t entries) { cache().setMaxEntries(entries); }

void checkUrdfInImporter(const std::string& path, const std::string& text, const MeshLimits& limits) {
  importProcess().parseUrdf(path, text, limits);
}

sdk::MeshShape loadMesh(const std::string& path, double scale, const MeshLimits& limits) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path, 0, "mesh file not found");
  if (!fs::is_regular_file(path, ec)) throw InputError(path, 0, "mesh path is not a regular file");
  if (!(scale > 0.0) || !std::isfinite(scale)) throw InputError(path, 0, "mesh scale must be a positive number");
  const std::string format = lowerExtension(path);
  if (!limits.formats.count(format))
    throw InputError(path, 0, "mesh format '" + format.substr(0, 16) + "' is not imported (meshes.formats: " +
                                  formatList(limits.formats) + ")");
  const auto bytes = fs::file_size(path, ec);
  if (ec) throw InputError(path, 0, "cannot read mesh: " + ec.message());
  if (bytes > limits.max_file_bytes)
    throw InputError(path, 0, "mesh file is " + std::to_string(bytes >> 20) + " MiB, more than meshes.max_file_mib (" +
                                  std::to_string(limits.max_file_bytes >> 20) + ")");

  std::string content;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, 0, "cannot open mesh file");
    content.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::string key = format + ":" + digest(content);
  std::shared_ptr<const RawMesh> raw = cache().find(key);
  if (!raw) {
    ++imports;
    raw = std::make_shared<const RawMesh>(limits.isolated ? importProcess().import(path, limits) : importWithAssimp(path, limits));
    cache().add(key, raw);
  } else {
    checkLimits(path, *raw, limits);
  }

  sdk::MeshShape mesh;
  mesh.path = path;
  mesh.scale = scale;
  mesh.vertices.reserve(raw->vertices.size());
  for (const auto& v : raw->vertices) mesh.vertices.push_back(scale * v);
  mesh.triangles = raw->triangles;
  return mesh;
}

}  // namespace vantage::core

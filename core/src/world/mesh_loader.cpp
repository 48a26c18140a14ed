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
#include "world/mesh_importer.hpp"
#include "world/urdf_check.hpp"
#include "vantage/error.hpp"

namespace vantage::core {
namespace {

using namespace mesh_import;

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

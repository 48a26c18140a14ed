// Mesh import under attack: only allow-listed formats, an importer process (crashes, loops,
// floods, stalls end or replace it, never the host), caps from the deployment, the cache,
// and what the host trusts of an answer. The files are committed under tests/data/hardening/.
#include <catch2/catch.hpp>

#include "test_support.hpp"
#include "vantage/error.hpp"
#include "world/mesh_loader.hpp"

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

using namespace vantage;

namespace {
const std::string kData = std::string(VANTAGE_TEST_DATA_DIR) + "/hardening/";
}

namespace {
const std::string kMeshes = kData + "meshes/";

// What loading @p file with @p limits says; "" when it loads.
std::string meshError(const std::string& file, const MeshLimits& limits = {}) {
  try {
    core::loadMesh(kMeshes + file, 1.0, limits);
    return "";
  } catch (const InputError& e) {
    CHECK(e.file() == kMeshes + file);  // always named
    return e.what();
  }
}

MeshLimits with(std::initializer_list<const char*> formats) {
  MeshLimits limits;
  for (const char* f : formats) limits.formats.insert(f);
  limits.cpu_seconds = 2;
  return limits;
}
}  // namespace

TEST_CASE("hardening: only the allow-listed mesh formats are imported", "[hardening][meshes]") {
  // OFF and PLY are off by default: assimp's other readers are never reached.
  CHECK_THAT(meshError("truncated.off"), Catch::Contains("mesh format 'off' is not imported") &&
                                             Catch::Contains("meshes.formats: dae, glb, gltf, obj, stl"));
  CHECK_THAT(meshError("face_index_out_of_range.ply"), Catch::Contains("mesh format 'ply' is not imported"));
  // The extension picks the reader, in any case; content named otherwise is not guessed at.
  const std::string renamed = (std::filesystem::temp_directory_path() / "vantage_hardening_box.OBJ").string();
  std::filesystem::copy_file(std::string(VANTAGE_EXAMPLES_DIR) + "/meshes/open_box.obj", renamed,
                             std::filesystem::copy_options::overwrite_existing);
  CHECK_NOTHROW(core::loadMesh(renamed, 1.0));
  const std::string disguised = (std::filesystem::temp_directory_path() / "vantage_hardening_box.stl").string();
  std::filesystem::copy_file(renamed, disguised, std::filesystem::copy_options::overwrite_existing);
  CHECK_THROWS_WITH(core::loadMesh(disguised, 1.0), Catch::Contains("vantage_hardening_box.stl"));
  std::filesystem::remove(renamed);
  std::filesystem::remove(disguised);
}

TEST_CASE("hardening: a mesh that crashes, loops or floods the importer ends its child process", "[hardening][meshes]") {
  // Enabled by the deployment, each reader's failure is a clean error naming the file.
  CHECK_THAT(meshError("face_index_out_of_range.ply", with({"ply"})), Catch::Contains("cannot read mesh"));
  CHECK_THAT(meshError("short_header.ply", with({"ply"})), Catch::Contains("cannot read mesh") ||
                                                               Catch::Contains("mesh has no triangles"));
  CHECK_THAT(meshError("truncated.off", with({"off"})), Catch::Contains("cannot read mesh") ||
                                                            Catch::Contains("mesh has no triangles"));
  // 20,000 nested nodes: the reader's recursion overflows the child's stack, or the nesting cap stops it.
  CHECK_THAT(meshError("nested_nodes.dae"), Catch::Contains("cannot read mesh") || Catch::Contains("nest deeper"));
  // An array that claims 4e9 floats: the child's memory budget or the reader's own check stops it.
  MeshLimits small = with({});
  small.memory_bytes = 256ull << 20;
  CHECK_THAT(meshError("huge_count.dae", small), Catch::Contains("cannot read mesh") ||
                                                     Catch::Contains("memory limit"));
  // The host goes on: a good mesh still loads after each.
  CHECK(core::loadMesh(kMeshes + "nested_40.dae", 2.0).triangles.size() == 1);
}

TEST_CASE("hardening: mesh caps are deployment settings with defaults", "[hardening][meshes]") {
  CHECK(meshError("nested_40.dae").empty());
  CHECK_THAT(meshError("nested_70.dae"), Catch::Contains("nest deeper than 64 levels (meshes.max_nesting)"));
  MeshLimits deep;
  deep.max_nesting = 100;
  CHECK(meshError("nested_70.dae", deep).empty());
  MeshLimits tiny;
  tiny.max_file_bytes = 1000;
  CHECK_THAT(meshError("nested_70.dae", tiny), Catch::Contains("more than meshes.max_file_mib"));
  MeshLimits few;
  few.max_vertices = 2;
  CHECK_THAT(meshError("nested_40.dae", few), Catch::Contains("more than 2 vertices (meshes.max_vertices)"));
  // In the host's process (import_in: host) the same checks hold.
  MeshLimits host;
  host.isolated = false;
  CHECK_THAT(meshError("nested_70.dae", host), Catch::Contains("nest deeper than 64 levels"));

  // From a deployment, each written key at its line.
  const auto dir = std::filesystem::temp_directory_path() / "vantage_hardening_meshes";
  std::filesystem::create_directories(dir);
  auto write = [&](const std::string& text) {
    std::ofstream(dir / "deploy.yaml") << text;
    return (dir / "deploy.yaml").string();
  };
  const Deployment d = loadDeployment(write("meshes:\n  formats: [stl, ply]\n  max_vertices: 1000\n  import_in: host\n"));
  const MeshLimits l = d.meshLimits();
  CHECK(l.formats == std::set<std::string>{"stl", "ply"});
  CHECK(l.max_vertices == 1000);
  CHECK_FALSE(l.isolated);
  CHECK(l.max_triangles == MeshLimits{}.max_triangles);
  CHECK_THROWS_WITH(loadDeployment(write("meshes:\n  formats: [stl, xyz]\n")),
                    Catch::Contains("deploy.yaml:2") && Catch::Contains("'xyz' is not a mesh format"));
  CHECK_THROWS_WITH(loadDeployment(write("meshes:\n  max_nesting: 0\n")),
                    Catch::Contains("deploy.yaml:2") && Catch::Contains("meshes.max_nesting"));
  CHECK_THROWS_WITH(loadDeployment(write("meshes:\n  import_in: thread\n")),
                    Catch::Contains("expected 'child_process' or 'host'"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("hardening: a mesh's content is imported once, and a changed file is read again", "[hardening][meshes]") {
  const auto dir = std::filesystem::temp_directory_path() / "vantage_hardening_cache";
  std::filesystem::create_directories(dir);
  const auto a = dir / "a.dae", b = dir / "b.dae";
  std::filesystem::copy_file(kMeshes + "nested_40.dae", a, std::filesystem::copy_options::overwrite_existing);
  std::filesystem::copy_file(kMeshes + "nested_40.dae", b, std::filesystem::copy_options::overwrite_existing);
  const std::uint64_t before = core::meshImports();
  CHECK(core::loadMesh(a.string(), 1.0).triangles.size() == 1);
  CHECK(core::loadMesh(b.string(), 3.0).vertices[1].x() == Approx(3.0));  // same content, other scale
  CHECK(core::meshImports() - before <= 1);  // 0 when an earlier case read the same bytes
  // The same path with other bytes: read anew, not served from the cache.
  std::ofstream(b) << "not a COLLADA file";
  CHECK_THROWS_WITH(core::loadMesh(b.string(), 1.0), Catch::Contains("b.dae") && Catch::Contains("cannot read mesh"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("hardening: the mesh cache holds a bounded number of meshes, however small", "[hardening][meshes]") {
  const auto dir = std::filesystem::temp_directory_path() / ("vantage_hardening_many_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  MeshLimits limits;
  limits.isolated = false;  // ten thousand forks would only make the test slow
  const std::string path = (dir / "t.obj").string();
  core::setMeshCacheEntries(50);  // the default is 10,000: the same rule, fewer imports
  // One triangle each, each at its own place: 51 distinct contents of 84 bytes.
  auto load = [&](int i) {
    std::ofstream(path, std::ios::trunc) << "v " << i << " 0 0\nv " << i << " 1 0\nv " << i << " 0 1\nf 1 2 3\n";
    return core::loadMesh(path, 1.0, limits);
  };
  constexpr int kMeshes = 51;
  for (int i = 0; i < kMeshes; ++i) REQUIRE(load(i).triangles.size() == 1);
  const std::uint64_t before = core::meshImports();
  CHECK(load(kMeshes - 1).vertices[0].x() == kMeshes - 1);
  CHECK(core::meshImports() == before);  // the newest is held
  CHECK(load(0).vertices[0].x() == 0);
  CHECK(core::meshImports() == before + 1);  // the oldest went
  core::setMeshCacheEntries(10000);
  std::filesystem::remove_all(dir);
}

namespace {
// A one-triangle OBJ of content no other case imports (the cache would answer it).
std::string freshMesh(const std::filesystem::path& dir, int i) {
  static int made = 0;
  const auto path = dir / ("m" + std::to_string(i) + ".obj");
  std::ofstream(path) << "# " << ::getpid() << " " << ++made << "\nv 0 0 0\nv 1 0 0\nv 0 " << i + 1 << " 0\nf 1 2 3\n";
  return path.string();
}

// CPU time of this process's children that have ended and been reaped, seconds.
double childrenCpuSeconds() {
  rusage used{};
  ::getrusage(RUSAGE_CHILDREN, &used);
  return static_cast<double>(used.ru_utime.tv_sec + used.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(used.ru_utime.tv_usec + used.ru_stime.tv_usec);
}

// A TCP port listened on at 127.0.0.1, chosen by the system; -1 when binding failed.
int listenOn(int port, int& fd) {
  fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof(address);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0 || ::listen(fd, 1) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) != 0) {
    ::close(fd);
    return -1;
  }
  return ntohs(address.sin_port);
}
}  // namespace

TEST_CASE("hardening: an importer process stuck before its first answer is replaced once, and the import goes on", "[hardening][meshes]") {
  const auto dir = std::filesystem::temp_directory_path() / ("vantage_hardening_stuck_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  MeshLimits limits = with({"ply"});
  limits.memory_bytes = (1ull << 30) + 3;  // a budget of its own: the first import here starts a process
  const std::uint64_t starts = core::meshImporterStarts(), replaced = core::meshImportersReplaced();
  core::stallNextMeshImporter();
  CHECK(core::loadMesh(freshMesh(dir, 0), 1.0, limits).vertices[2].y() == 1);
  CHECK(core::meshImportersReplaced() == replaced + 1);
  CHECK(core::meshImporterStarts() == starts + 2);
  // The replacement serves the next imports as any importer does.
  CHECK(core::loadMesh(freshMesh(dir, 1), 1.0, limits).vertices[2].y() == 2);
  CHECK(core::meshImporterStarts() == starts + 2);
  // A slow import is not stuck: one that spins until its CPU limit is ended by that limit,
  // not replaced.
  MeshLimits brief = limits;
  brief.cpu_seconds = 0.3;
  CHECK_THAT(meshError("slow_triangles.dae", brief), Catch::Contains("used up its CPU time"));
  CHECK(core::meshImportersReplaced() == replaced + 1);
  std::filesystem::remove_all(dir);
}

TEST_CASE("hardening: one importer process serves imports until one of them ends it", "[hardening][meshes]") {
  const auto dir = std::filesystem::temp_directory_path() / ("vantage_hardening_importer_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  MeshLimits limits = with({"ply"});
  limits.cpu_seconds = 1;
  limits.memory_bytes = (1ull << 30) + 1;  // a budget of its own: the first import here starts a process
  const std::uint64_t before = core::meshImporterStarts();
  for (int i = 0; i < 3; ++i) CHECK(core::loadMesh(freshMesh(dir, i), 1.0, limits).vertices[2].y() == i + 1);
  CHECK(core::meshImporterStarts() == before + 1);

  // An import that overruns its CPU time ends the process; the next import starts another.
  CHECK_THAT(meshError("short_header.ply", limits), Catch::Contains("used up its CPU time (meshes.import_cpu_seconds)"));
  CHECK(core::loadMesh(freshMesh(dir, 3), 1.0, limits).triangles.size() == 1);
  CHECK(core::meshImporterStarts() == before + 2);
  // The limit is kept to a fraction of a second (a CPU-clock timer, not RLIMIT_CPU's whole
  // seconds): the reaped process used 0.3 s and some, not 1 s.
  MeshLimits brief = limits;
  brief.cpu_seconds = 0.3;
  const double children_before = childrenCpuSeconds();
  CHECK_THAT(meshError("short_header.ply", brief), Catch::Contains("used up its CPU time"));
  const double used = childrenCpuSeconds() - children_before;
  CHECK(used >= 0.3);
  CHECK(used < 0.9);
  CHECK(core::loadMesh(freshMesh(dir, 7), 1.0, limits).triangles.size() == 1);
  CHECK(core::meshImporterStarts() == before + 3);
  // A mutated COLLADA file (from the mesh fuzz campaign) that assimp reads for minutes is
  // stopped by the same limit.
  CHECK_THAT(meshError("slow_triangles.dae", brief), Catch::Contains("used up its CPU time"));
  CHECK(core::loadMesh(freshMesh(dir, 8), 1.0, limits).triangles.size() == 1);
  CHECK(core::meshImporterStarts() == before + 4);
  // So does one that crashes it (20,000 nested nodes overflow the reader's stack).
  const std::string crashed = meshError("nested_nodes.dae", limits);
  CHECK_THAT(crashed, Catch::Contains("cannot read mesh"));
  CHECK(core::loadMesh(freshMesh(dir, 4), 1.0, limits).triangles.size() == 1);
  const std::uint64_t after_crash = before + 4 + (crashed.find("crashed") != std::string::npos ? 1 : 0);
  CHECK(core::meshImporterStarts() == after_crash);
  // An allocation that fails ends it after its answer (4e9 floats claimed), and the next
  // starts another. (AddressSanitizer's allocator aborts the process instead: the same end.)
  MeshLimits small = limits;
  small.memory_bytes = 256ull << 20;
  CHECK_THAT(meshError("huge_count.dae", small),
             Catch::Contains("ran out of its memory limit") || Catch::Contains("importer crashed (signal 6"));
  CHECK(core::loadMesh(freshMesh(dir, 6), 1.0, small).triangles.size() == 1);
  CHECK(core::meshImporterStarts() == after_crash + 2);
  // Another memory budget is another process's (the budget is that process's address space).
  limits.memory_bytes += 1;
  CHECK(core::loadMesh(freshMesh(dir, 5), 1.0, limits).triangles.size() == 1);
  CHECK(core::meshImporterStarts() == after_crash + 3);
  std::filesystem::remove_all(dir);
}

namespace {
// An importer answer as the process writes it: tag, end flag, then the body.
template <class T>
void append(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(value));
}
std::string meshAnswer(const std::vector<std::array<double, 3>>& vertices, const std::vector<std::array<std::uint32_t, 3>>& triangles,
                       std::uint64_t depth = 1) {
  std::string out{'M', '\0'};
  append(out, std::uint64_t{vertices.size()});
  append(out, std::uint64_t{triangles.size()});
  append(out, depth);
  for (const auto& v : vertices) append(out, v);
  for (const auto& t : triangles) append(out, t);
  return out;
}
std::string errorAnswer(const std::string& text, std::uint64_t claimed) {
  std::string out{'E', '\0'};
  append(out, claimed);
  return out + text;
}
// What the host says of @p answer: "" when it reads a mesh.
std::string answerError(const std::string& answer, const MeshLimits& limits = {}) {
  try {
    core::decodeImporterAnswer("m.obj", limits, answer);
    return "";
  } catch (const InputError& e) {
    CHECK(e.file() == "m.obj");
    return e.what();
  }
}
}  // namespace

TEST_CASE("hardening: the host trusts nothing of the importer's answer it has not checked", "[hardening][meshes]") {
  const std::vector<std::array<double, 3>> three{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const std::string good = meshAnswer(three, {{0, 1, 2}});
  const auto mesh = core::decodeImporterAnswer("m.obj", {}, good);
  CHECK(mesh.triangles.size() == 1);
  CHECK(mesh.vertices[1].x() == 1.0);
  CHECK(answerError(errorAnswer("mesh has no triangles", 21)) == "m.obj: mesh has no triangles");

  const std::string inconsistent = "the importer's answer is inconsistent";
  CHECK_THAT(answerError(""), Catch::Contains(inconsistent));
  CHECK_THAT(answerError(good.substr(0, good.size() - 1)), Catch::Contains(inconsistent));  // cut short
  CHECK_THAT(answerError(good + "x"), Catch::Contains(inconsistent));                       // more than one answer
  CHECK_THAT(answerError(good.substr(0, 1)), Catch::Contains(inconsistent));                // a header cut short
  std::string tagged = good;
  tagged[0] = 'X';
  CHECK_THAT(answerError(tagged), Catch::Contains(inconsistent));
  std::string flagged = good;
  flagged[1] = 7;
  CHECK_THAT(answerError(flagged), Catch::Contains(inconsistent));
  CHECK_THAT(answerError(meshAnswer(three, {{0, 1, 3}})), Catch::Contains(inconsistent));  // a vertex it does not have
  CHECK_THAT(answerError(meshAnswer({{0, 0, 0}, {1, 0, 0}, {0, std::nan(""), 0}}, {{0, 1, 2}})), Catch::Contains(inconsistent));
  CHECK_THAT(answerError(errorAnswer("short", 6)), Catch::Contains(inconsistent));           // claims more text than sent
  CHECK_THAT(answerError(errorAnswer("", std::uint64_t{1} << 40)), Catch::Contains(inconsistent));
  // Counts beyond the limits are refused before any of the body is read.
  MeshLimits few;
  few.max_vertices = 2;
  CHECK_THAT(answerError(good, few), Catch::Contains("larger than the mesh limits allow"));
  MeshLimits shallow;
  shallow.max_nesting = 1;
  CHECK_THAT(answerError(meshAnswer(three, {{0, 1, 2}}, 2), shallow), Catch::Contains("larger than the mesh limits allow"));
  // Limits raised through the API as far as they go: sizes that would overflow are refused.
  MeshLimits unbounded;
  unbounded.max_vertices = unbounded.max_triangles = ~std::uint64_t{0};
  std::string huge{'M', '\0'};
  append(huge, std::uint64_t{1} << 61);  // 24 bytes each: 3 * 2^64, which wraps to 0
  append(huge, std::uint64_t{0});
  append(huge, std::uint64_t{1});
  CHECK_THAT(answerError(huge, unbounded), Catch::Contains(inconsistent));
}

TEST_CASE("hardening: the importer process keeps none of the host's files or sockets open", "[hardening][meshes]") {
  const auto dir = std::filesystem::temp_directory_path() / ("vantage_hardening_fds_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  int listener = -1;
  const int port = listenOn(0, listener);
  REQUIRE(port > 0);
  MeshLimits limits;
  limits.memory_bytes = (1ull << 30) + 3;  // a process started now, while the host listens
  const std::uint64_t before = core::meshImporterStarts();
  CHECK(core::loadMesh(freshMesh(dir, 0), 1.0, limits).triangles.size() == 1);
  CHECK(core::meshImporterStarts() == before + 1);
  // The host closes its port: it is free at once, as if no importer had been forked.
  ::close(listener);
  int again = -1;
  CHECK(listenOn(port, again) == port);
  if (again >= 0) ::close(again);
  std::filesystem::remove_all(dir);
}

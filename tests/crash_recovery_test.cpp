// Crash recovery: `vantage run --journal` is killed (SIGKILL) at seeded random moments (after
// a random number of acknowledged updates, plus a random delay of up to 4 ms) and
// restarted on its journal until the scenario is done. Every change it acknowledged (printed
// after its update committed) must be in the journal, in order, once; the journal must have
// no gap; it must equal the journal of a run that was never interrupted; and every change it
// committed must have been printed at least once (again, marked replayed, after a restart).
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <thread>
#include <tuple>

#include "vantage/journal.hpp"

extern char** environ;

namespace fs = std::filesystem;
using vantage::FactChange;
using vantage::Journal;

namespace {

// A long scenario: objects moved between a table, a shelf and each other, with a
// reachability question now and then.
std::string longScenario(int steps, unsigned seed, std::uint64_t snapshot_every) {
  std::mt19937 rng(seed);
  std::ostringstream y;
  y << "format: vantage-scenario/1\nname: crash-test\n";
  if (snapshot_every > 0) y << "settings:\n  history:\n    snapshot_every: " << snapshot_every << "\n";
  y
    << "agents:\n"
    << "  - {id: ACHILE, kind: human, pose: {xyz: [1.2, 0, 0], rpy: [0, 0, 180]}}\n"
    << "  - {id: JIDO, kind: robot, pose: {xyz: [-1.2, 0, 0]}, camera: {pose: {xyz: [0, 0, 1.4], rpy: [0, 25, 0]}}}\n"
    << "objects:\n"
    << "  - {id: TABLE, shape: {box: [1.2, 0.8, 0.05]}, pose: {xyz: [0, 0, 0.725]}, movable: false}\n"
    << "  - {id: SHELF, shape: {box: [0.4, 0.8, 0.04]}, pose: {xyz: [0, 1.2, 1.0]}, movable: false}\n";
  const int objects = 6;
  for (int i = 0; i < objects; ++i)
    y << "  - {id: BOX" << i << ", shape: {box: [0.1, 0.1, 0.1]}, pose: {xyz: [" << -0.45 + 0.18 * i
      << ", -0.25, 0.8]}}\n";
  y << "steps:\n";
  std::uniform_int_distribution<int> which(0, objects - 1), where(0, 2);
  std::uniform_real_distribution<double> along(-0.45, 0.45);
  for (int s = 0; s < steps; ++s) {
    y << "  - at: " << s * 0.1 << "\n    label: \"s" << s << "\"\n";
    if (s == 0) continue;
    const int box = which(rng);
    y << "    move: {BOX" << box << ": {xyz: ";
    switch (where(rng)) {
      case 0: y << "[" << along(rng) << ", " << along(rng) * 0.6 << ", 0.8]"; break;  // on the table
      case 1: y << "[" << along(rng) * 0.3 << ", " << 1.2 + along(rng) * 0.6 << ", 1.07]"; break;  // on the shelf
      default: y << "[" << along(rng) << ", " << along(rng) * 0.6 << ", 1.3]"; break;  // held up
    }
    y << "}}\n";
    if (s % 7 == 0) y << "    query:\n      - {relation: reachable, agent: ACHILE, object: BOX" << which(rng) << "}\n";
  }
  return y.str();
}

struct Writer {
  pid_t pid = -1;
  int out = -1;
};

Writer spawn(const std::string& scenario, const std::string& journal) {
  int pipefd[2];
  REQUIRE(::pipe(pipefd) == 0);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipefd[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, pipefd[0]);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  std::vector<std::string> args{VANTAGE_TEST_CLI, "--plugin-path", VANTAGE_TEST_PLUGIN_DIR, "run", scenario,
                                "--format", "jsonl", "--journal", journal};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  Writer w;
  REQUIRE(posix_spawn(&w.pid, VANTAGE_TEST_CLI, &actions, nullptr, argv.data(), environ) == 0);
  posix_spawn_file_actions_destroy(&actions);
  ::close(pipefd[1]);
  w.out = pipefd[0];
  return w;
}

// Reads what the writer prints. With @p kill_after > 0, kills it @p delay after it has
// acknowledged that many updates (so kills land both between and inside transactions);
// else reads until it exits. Returns the complete lines: a line cut by the kill was never
// acknowledged.
std::vector<std::string> readAll(Writer& w, int kill_after, std::chrono::microseconds delay, bool& killed,
                                 int& status) {
  std::string buffer;
  std::vector<std::string> lines;
  std::set<std::uint64_t> updates;
  char chunk[65536];
  killed = false;
  std::optional<std::chrono::steady_clock::time_point> deadline;
  while (true) {
    const auto now = std::chrono::steady_clock::now();
    if (deadline && now >= *deadline && !killed) {
      ::kill(w.pid, SIGKILL);
      killed = true;
    }
    int wait_ms = 1000;
    if (deadline && !killed)
      wait_ms = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(*deadline - now).count());
    pollfd p{w.out, POLLIN, 0};
    if (::poll(&p, 1, wait_ms) > 0) {
      const ssize_t n = ::read(w.out, chunk, sizeof chunk);
      if (n <= 0) break;  // the writer is gone (exited or killed) and its output drained
      buffer.append(chunk, static_cast<std::size_t>(n));
      for (std::size_t nl; (nl = buffer.find('\n')) != std::string::npos; buffer.erase(0, nl + 1)) {
        lines.push_back(buffer.substr(0, nl));
        updates.insert(nlohmann::json::parse(lines.back()).at("update").get<std::uint64_t>());
      }
      if (kill_after > 0 && !deadline && static_cast<int>(updates.size()) >= kill_after)
        deadline = std::chrono::steady_clock::now() + delay;
    }
  }
  ::close(w.out);
  ::waitpid(w.pid, &status, 0);
  return lines;
}

std::string key(const FactChange& c) {
  const auto& f = c.fact;
  std::ostringstream out;
  out << (c.op == FactChange::Op::Add ? "add" : "remove") << " " << f.model << " " << f.subject << " " << f.predicate
      << " " << f.object << " t=" << c.time;
  return out.str();
}

std::string key(const nlohmann::json& j) {
  std::ostringstream out;
  out << j.at("op").get<std::string>() << " " << j.at("model").get<std::string>() << " "
      << j.at("subject").get<std::string>() << " " << j.at("predicate").get<std::string>() << " "
      << j.at("object").get<std::string>() << " t=" << j.at("t").get<double>();
  return out.str();
}

// Every period in which each fact held, from a stream of changes: (model subject predicate
// object, from, to or -1 while it holds).
std::set<std::tuple<std::string, double, double>> periodsOf(const std::vector<FactChange>& changes) {
  std::map<std::string, double> open;
  std::set<std::tuple<std::string, double, double>> out;
  for (const auto& c : changes) {
    const auto& f = c.fact;
    const std::string fact = f.model + " " + f.subject + " " + f.predicate + " " + f.object;
    if (c.op == FactChange::Op::Add) {
      open[fact] = c.time;
    } else if (auto it = open.find(fact); it != open.end()) {
      if (it->second != c.time) out.insert({fact, it->second, c.time});
      open.erase(it);
    }
  }
  for (const auto& [fact, from] : open) out.insert({fact, from, -1.0});
  return out;
}

}  // namespace

namespace {

// Runs the kills and restarts on a scenario whose journal is compacted every
// @p snapshot_every updates (0: never), and checks what the file holds after each restart.
void killAndRestart(std::uint64_t snapshot_every) {
  const fs::path dir = fs::temp_directory_path() / ("vantage-crash-" + std::to_string(::getpid()) + "-" +
                                                    std::to_string(snapshot_every));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const unsigned seed = 20261214;
  const std::string scenario = (dir / "long.yaml").string();
#ifdef VANTAGE_SANITIZED_BUILD
  // Every restart replays what came before it; sanitizers make that slow, so a shorter run
  // with kills closer together (still at least 20 of them).
  const int steps = 70, most_updates_between_kills = 3;
#else
  const int steps = 160, most_updates_between_kills = 8;
#endif
  std::ofstream(scenario) << longScenario(steps, seed, snapshot_every);

  // The reference: one run to the end, never interrupted.
  const std::string clean = (dir / "clean.db").string();
  const auto started = std::chrono::steady_clock::now();
  {
    Writer w = spawn(scenario, clean);
    bool killed = false;
    int status = 0;
    readAll(w, 0, {}, killed, status);
    REQUIRE(WIFEXITED(status));
    REQUIRE(WEXITSTATUS(status) == 0);
  }
  const double clean_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  const Journal reference(clean);
  REQUIRE(reference.lastSeq() > 100);

  // Kill, restart, kill... at moments spread over a whole run, until it finishes.
  const std::string journal = (dir / "crashed.db").string();
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> updates_until_kill(1, most_updates_between_kills);
  std::uniform_int_distribution<int> delay_us(0, 4000);
  std::map<std::uint64_t, std::string> acknowledged;  // seq -> change
  int kills = 0, runs = 0, replayed = 0;
  std::uint64_t updates_before = 0;
  bool finished = false;
  while (!finished) {
    REQUIRE(runs < 200);
    ++runs;
    Writer w = spawn(scenario, journal);
    const int kill_after = kills < 24 ? updates_until_kill(rng) : 0;
    const auto delay = std::chrono::microseconds(delay_us(rng));
    bool killed = false;
    int status = 0;
    const auto lines = readAll(w, kill_after, delay, killed, status);
    std::uint64_t last_acknowledged_update = updates_before;
    for (const auto& line : lines) {
      const auto j = nlohmann::json::parse(line);
      const auto seq = j.at("seq").get<std::uint64_t>();
      INFO("run " << runs << ": " << line);
      if (j.value("replayed", false)) {
        // Committed by the run before, perhaps not printed by it: printed again, the same.
        if (acknowledged.count(seq)) CHECK(acknowledged.at(seq) == key(j));
        ++replayed;
      } else {
        CHECK(acknowledged.count(seq) == 0);  // never acknowledged twice unless marked
      }
      acknowledged[seq] = key(j);
      last_acknowledged_update = std::max(last_acknowledged_update, j.at("update").get<std::uint64_t>());
    }
    if (killed && WIFSIGNALED(status)) {
      ++kills;
    } else {
      REQUIRE(WIFEXITED(status));
      REQUIRE(WEXITSTATUS(status) == 0);
      finished = true;
    }
    // Between restarts, what was acknowledged is in the journal, exactly: in its updates, or
    // folded into its snapshot.
    const Journal now(journal);
    std::map<std::uint64_t, std::string> held;  // seq -> change, of the updates after the snapshot
    for (const auto& u : now.updates())
      for (std::size_t i = 0; i < u.changes.size(); ++i) held[u.first_seq + i] = key(u.changes[i]);
    const std::uint64_t folded = now.snapshot().last_seq;
    REQUIRE(held.size() == now.lastSeq() - folded);  // seq folded+1..N, no gap
    if (!held.empty()) CHECK(held.begin()->first == folded + 1);
    for (const auto& [seq, text] : acknowledged) {
      REQUIRE(seq <= now.lastSeq());
      if (seq > folded) CHECK(held.at(seq) == text);
    }
    // At most the update in flight at the kill was committed without being acknowledged (an
    // update that changed nothing prints no line, so it is never acknowledged).
    std::size_t unacknowledged = 0;
    for (const auto& u : now.updates())
      if (u.number > last_acknowledged_update && !u.changes.empty()) ++unacknowledged;
    CHECK(unacknowledged <= 1);
    updates_before = now.lastUpdate();
  }
  std::cout << "crash recovery: " << kills << " kills in " << runs << " runs; " << acknowledged.size() << " of "
            << reference.lastSeq() << " changes printed (" << replayed << " lines printed again, marked replayed); "
            << "an uninterrupted run takes " << clean_ms << " ms\n";
  CHECK(kills >= 20);
  // The output stream has every change the journal committed, at least once.
  CHECK(acknowledged.size() == reference.lastSeq());

  const Journal crashed(journal);
  CHECK(crashed.lastUpdate() == reference.lastUpdate());
  CHECK(crashed.lastSeq() == reference.lastSeq());
  if (snapshot_every == 0) {
    // The same file as the uninterrupted run's.
    const auto got = crashed.changes(), want = reference.changes();
    REQUIRE(got.size() == want.size());
    for (std::size_t i = 0; i < got.size(); ++i) CHECK(key(got[i]) == key(want[i]));
    REQUIRE(crashed.updates().size() == reference.updates().size());
    for (std::size_t i = 0; i < crashed.updates().size(); ++i)
      CHECK(crashed.updates()[i].tag == reference.updates()[i].tag);
  } else {
    // A run killed between an update and its compaction compacts at the next update, so the
    // files may fold different updates; what they hold is the same: every period of every
    // fact, and the same updates where both still have them.
    CHECK(reference.snapshot().through > 0);
    CHECK(crashed.snapshot().through > 0);
    CHECK(periodsOf(crashed.changes()) == periodsOf(reference.changes()));
    std::map<std::uint64_t, std::string> tags;
    for (const auto& u : reference.updates()) tags[u.number] = u.tag;
    for (const auto& u : crashed.updates())
      if (tags.count(u.number)) CHECK(u.tag == tags.at(u.number));
  }
  fs::remove_all(dir);
}

}  // namespace

TEST_CASE("crash recovery: kill -9 at seeded random moments loses no acknowledged change", "[journal][crash]") {
  killAndRestart(0);
}

TEST_CASE("crash recovery: kill -9 around journal compactions loses no acknowledged change", "[journal][crash][snapshot]") {
  // Compacted every 4 updates: kills land before, inside and after compactions.
  killAndRestart(4);
}

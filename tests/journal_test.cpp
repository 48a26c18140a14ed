// The journal: what is appended is recovered exactly; damage is never "repaired" away (the
// file is refused for writing and left as it was, inspection lists what is readable);
// what is not a journal is refused; an engine restarted on its journal gets its models back
// and publishes again what may not have been delivered.
#include <catch2/catch.hpp>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>

#include "test_support.hpp"
#include "vantage/error.hpp"
#include "vantage/journal.hpp"
#include "vantage/host/replay.hpp"

using namespace vantage;
namespace fs = std::filesystem;
using Op = FactChange::Op;

namespace {
struct TempDir : testing::TempDir {
  TempDir() : testing::TempDir("vantage-journal") {}
};

FactChange change(Op op, std::string s, std::string p, std::string o, std::string model, double t) {
  FactChange c;
  c.op = op;
  c.time = t;
  c.fact.model = std::move(model);
  c.fact.subject = std::move(s);
  c.fact.predicate = std::move(p);
  c.fact.object = std::move(o);
  c.fact.source = "isOn";
  c.fact.since = t;
  c.fact.measurement = {{"ratio", 0.1 + t}, {"seen", true}, {"reason", std::string("occluded")},
                        {"occluders", std::vector<std::string>{"BOX", "TABLE"}}};
  return c;
}

FactUpdate update(std::uint64_t n, std::size_t changes) {
  FactUpdate u;
  u.number = n;
  u.time = 0.5 * static_cast<double>(n);
  u.tag = "step " + std::to_string(n);
  for (std::size_t i = 0; i < changes; ++i)
    u.changes.push_back(change(i % 2 ? Op::Remove : Op::Add, "OBJ" + std::to_string(i), "isOn", "TABLE",
                               i % 3 ? "JIDO" : "ACHILE", u.time));
  if (!u.changes.empty()) {
    u.changes.back().fact.inferred = true;
    u.changes.back().fact.source = "contains";
    u.changes.back().fact.premises = {"OBJ isIn TABLE"};
  }
  return u;
}

// A closed journal of @p updates updates of @p changes changes each.
void writeJournal(const std::string& path, std::uint64_t updates, std::size_t changes) {
  Journal j(path);
  for (std::uint64_t n = 1; n <= updates; ++n) j.append(update(n, changes));
}

void sameChange(const FactChange& a, const FactChange& b) {
  CHECK(a.op == b.op);
  CHECK(a.time == b.time);
  CHECK(a.fact.model == b.fact.model);
  CHECK(a.fact.subject == b.fact.subject);
  CHECK(a.fact.predicate == b.fact.predicate);
  CHECK(a.fact.object == b.fact.object);
  CHECK(a.fact.inferred == b.fact.inferred);
  CHECK(a.fact.source == b.fact.source);
  CHECK(a.fact.premises == b.fact.premises);
  CHECK(a.fact.measurement == b.fact.measurement);
  CHECK(a.fact.since == b.fact.since);
}

void sql(const std::string& db, const std::string& statement) {
  sqlite3* h = nullptr;
  REQUIRE(sqlite3_open(db.c_str(), &h) == SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(h, statement.c_str(), nullptr, nullptr, &err);
  INFO((err ? err : ""));
  sqlite3_free(err);
  sqlite3_close(h);
  REQUIRE(rc == SQLITE_OK);
}

// The integer a one-value statement returns.
std::int64_t pragma(const std::string& db, const std::string& statement) {
  sqlite3* h = nullptr;
  REQUIRE(sqlite3_open(db.c_str(), &h) == SQLITE_OK);
  sqlite3_stmt* q = nullptr;
  REQUIRE(sqlite3_prepare_v2(h, statement.c_str(), -1, &q, nullptr) == SQLITE_OK);
  const std::int64_t value = sqlite3_step(q) == SQLITE_ROW ? sqlite3_column_int64(q, 0) : -1;
  sqlite3_finalize(q);
  sqlite3_close(h);
  return value;
}

std::vector<std::string> describe(const std::vector<FactRecord>& facts) {
  std::vector<std::string> out;
  for (const auto& f : facts)
    out.push_back(f.model + " " + f.subject + " " + f.predicate + " " + f.object + " " + f.source + " " +
                  std::to_string(f.since) + (f.inferred ? " inferred" : ""));
  return out;
}
}  // namespace

TEST_CASE("journal: every appended update is recovered exactly", "[journal]") {
  TempDir dir;
  const std::string path = dir.file("j.db");
  {
    Journal j(path);
    CHECK(j.lastUpdate() == 0);
    j.append(update(1, 5));
    j.append(update(2, 0));  // an update without change is still one
    j.append(update(3, 7));
    CHECK(j.lastSeq() == 12);
  }
  Journal j(path);
  CHECK(j.recovery().damage.empty());
  CHECK(j.recovery().delivered == 0);  // nobody said these reached a subscriber
  CHECK(j.recovery().updates == 3);
  CHECK(j.recovery().changes == 12);
  REQUIRE(j.updates().size() == 3);
  for (std::uint64_t n = 1; n <= 3; ++n) {
    const FactUpdate expected = update(n, n == 1 ? 5 : n == 2 ? 0 : 7);
    const FactUpdate& got = j.updates()[n - 1];
    CHECK(got.number == n);
    CHECK(got.tag == expected.tag);
    CHECK(got.time == expected.time);
    REQUIRE(got.changes.size() == expected.changes.size());
    for (std::size_t i = 0; i < got.changes.size(); ++i) sameChange(got.changes[i], expected.changes[i]);
  }
  CHECK(j.updates()[2].first_seq == 6);
  // The next update follows on; one out of order is refused and changes nothing.
  CHECK_THROWS_WITH(j.append(update(5, 1)), Catch::Contains("does not follow 3"));
  j.append(update(4, 1));
  CHECK(j.lastSeq() == 13);
}

namespace {
// The file's bytes, to show that nothing wrote to it.
std::string bytesOf(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}
}  // namespace

TEST_CASE("journal: a committed update that fails its checks is damage: refused, never dropped", "[journal][damage]") {
  TempDir dir;
  const std::string path = dir.file("j.db");
  writeJournal(path, 3, 4);
  std::string what;
  SECTION("a change missing") {
    sql(path, "DELETE FROM changes WHERE seq = 12;");
    what = "update 3 has 3 of its 4 changes";
  }
  SECTION("a changed field") {
    sql(path, "UPDATE changes SET object = 'BOOK' WHERE seq = 10;");
    what = "change 10 of update 3 fails its checksum";
  }
  SECTION("an update record without its changes") {
    sql(path, "DELETE FROM changes WHERE update_number = 3;");
    what = "update 3 has 0 of its 4 changes";
  }
  SECTION("changes without their update record") {
    sql(path, "DELETE FROM updates WHERE number = 3;");
    what = "belong to no complete update";
  }
  const std::string before = bytesOf(path);
  CHECK_THROWS_WITH(Journal(path), Catch::Contains(path) && Catch::Contains("damaged journal") && Catch::Contains(what) &&
                                       Catch::Contains("the 2 update(s) before it are readable") &&
                                       Catch::Contains("nothing was changed"));
  CHECK(bytesOf(path) == before);  // nothing dropped: the same error again
  CHECK_THROWS_WITH(Journal(path), Catch::Contains(what));
  // Inspection reads what is sound and says where the damage is.
  Journal seen(path, JournalSync::Full, JournalAccess::Inspect);
  CHECK(seen.recovery().updates == 2);
  CHECK_THAT(seen.recovery().damage, Catch::Contains(what));
  for (const auto& c : seen.changes()) CHECK(c.fact.object == "TABLE");
  CHECK_THROWS_WITH(seen.append(update(3, 1)), Catch::Contains("inspection only"));
  CHECK(bytesOf(path) == before);
}

TEST_CASE("journal: inspection never writes, even to a journal that opening for writing would change", "[journal][damage]") {
  TempDir dir;
  const std::string path = dir.file("j.db");
  writeJournal(path, 4, 3);
  sql(path, "UPDATE changes SET subject = 'X' WHERE seq = 4;");
  const std::string before = bytesOf(path);
  // Damage before the last update: the two after it are committed too, and never dropped.
  CHECK_THROWS_WITH(Journal(path), Catch::Contains("change 4 of update 2 fails its checksum") &&
                                       Catch::Contains("the 1 update(s) before it are readable"));
  CHECK(bytesOf(path) == before);
  {
    Journal seen(path, JournalSync::Full, JournalAccess::Inspect);
    CHECK(seen.recovery().updates == 1);
    CHECK_THAT(seen.recovery().damage, Catch::Contains("change 4 of update 2 fails its checksum"));
  }
  CHECK(bytesOf(path) == before);
  CHECK_FALSE(fs::exists(path + "-wal"));
  // Two bytes of one page changed: SQLite cannot read the page; the file stays as it was.
  const std::string pages = dir.file("pages.db");
  writeJournal(pages, 30, 20);
  std::string bytes = bytesOf(pages);
  REQUIRE(bytes.size() > 3 * 4096);
  bytes[2 * 4096 + 0] = '\x7f';  // the page's type: none SQLite knows
  bytes[2 * 4096 + 1] = '\x7f';
  std::ofstream(pages, std::ios::binary | std::ios::trunc) << bytes;
  const std::string damaged = bytesOf(pages);
  bool refused = false;
  try {
    Journal j(pages);
  } catch (const InputError& e) {
    refused = true;
    CHECK_THAT(e.what(), Catch::Contains(pages));
  }
  CHECK(refused);
  try {
    Journal read(pages, JournalSync::Full, JournalAccess::Inspect);
    CHECK_FALSE(read.recovery().damage.empty());
    CHECK(read.recovery().updates < 30);
  } catch (const InputError& e) {
    CHECK_THAT(e.what(), Catch::Contains(pages));  // the damage hit the schema itself
  }
  CHECK(bytesOf(pages) == damaged);
}

TEST_CASE("journal: a torn write in the WAL loses only the unfinished transaction", "[journal][torn][wal]") {
  TempDir dir;
  const std::string path = dir.file("j.db"), copy = dir.file("crash.db");
  Journal j(path, JournalSync::Normal);
  for (std::uint64_t n = 1; n <= 6; ++n) j.append(update(n, 20));
  // The files as a crash would leave them, with the journal still open: all in the WAL.
  REQUIRE(fs::exists(path + "-wal"));
  fs::copy_file(path, copy);
  fs::copy_file(path + "-wal", copy + "-wal");
  const auto size = fs::file_size(copy + "-wal");
  SECTION("the last frame cut short") { fs::resize_file(copy + "-wal", size - 100); }
  SECTION("the last frame's bytes garbled") {
    std::fstream f(copy + "-wal", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(size - 50));
    f.write("garbage!garbage!", 16);
  }
  Journal recovered(copy);
  CHECK(recovered.lastUpdate() == 5);
  REQUIRE(recovered.changes().size() == 100);
  const auto original = j.changes();
  for (std::size_t i = 0; i < 100; ++i) sameChange(recovered.changes()[i], original[i]);
}

TEST_CASE("journal: what is not a journal is refused, naming the file", "[journal][errors]") {
  TempDir dir;
  const std::string text = dir.file("notes.txt");
  std::ofstream(text) << "this is not a database\n";
  CHECK_THROWS_AS(Journal(text), InputError);
  CHECK_THROWS_WITH(Journal(text), Catch::Contains(text) && Catch::Contains("not a journal"));
  const std::string other = dir.file("other.db");
  { Journal j(other); }
  sql(other, "UPDATE meta SET value = 'something-else/9' WHERE key = 'format';");
  CHECK_THROWS_WITH(Journal(other), Catch::Contains("something-else/9"));
  CHECK_THROWS_WITH(Journal(dir.file("missing/dir/j.db")), Catch::Contains("cannot open"));
  // An empty file, and an SQLite database of something else, are left as they are.
  const std::string empty = dir.file("empty.db");
  std::ofstream{empty};
  CHECK_THROWS_WITH(Journal(empty), Catch::Contains(empty) && Catch::Contains("the file is empty"));
  CHECK(fs::file_size(empty) == 0);
  const std::string app = dir.file("app.db");
  sql(app, "CREATE TABLE notes (text TEXT); INSERT INTO notes VALUES ('keep me');");
  const std::string app_bytes = bytesOf(app);
  CHECK_THROWS_WITH(Journal(app), Catch::Contains(app) && Catch::Contains("not a Vantage journal"));
  CHECK_THROWS_WITH(Journal(app, JournalSync::Full, JournalAccess::Inspect), Catch::Contains("not a Vantage journal"));
  CHECK(bytesOf(app) == app_bytes);
  sql(app, "PRAGMA application_id = 1234;");
  CHECK_THROWS_WITH(Journal(app), Catch::Contains("application id 0x4d2"));
  // A journal of a newer schema is not read.
  const std::string newer = dir.file("newer.db");
  { Journal j(newer); }
  sql(newer, "PRAGMA user_version = 7;");
  CHECK_THROWS_WITH(Journal(newer), Catch::Contains("journal schema 7 is newer"));
}

TEST_CASE("journal: updates committed but perhaps not delivered are published again, marked", "[journal][engine]") {
  TempDir dir;
  EngineOptions options = testing::realPlugins();
  options.journal_path = dir.file("robot.db");
  auto scene = [](Engine& e) {
    e.addAgent(testing::robot("JIDO", {-1.0, 0, 0}));
    e.addObject(testing::box("TABLE", {1.2, 0.8, 0.05}, {0, 0, 0.725}, false));
    e.addObject(testing::box("CUP", {0.08, 0.08, 0.1}, {0, 0, 0.8}));
  };
  std::vector<FactChange> second;
  {
    Engine first(Deployment{}, options);
    scene(first);
    first.step(0.0);
    first.move("CUP", sdk::testing::poseAt({0.3, 0, 0.8}));
    second = first.step(1.0);
  }
  REQUIRE_FALSE(second.empty());
  {
    // A clean close records the delivery: nothing is published again.
    Engine again(Deployment{}, options);
    CHECK(again.journal()->recovery().delivered == 2);
  }
  // As a crash after update 2's commit and before its delivery would leave it.
  sql(options.journal_path, "UPDATE meta SET value = '1' WHERE key = 'delivered';");
  Engine engine(Deployment{}, options);
  CHECK(engine.journal()->recovery().delivered == 1);
  std::vector<FactUpdate> heard;
  engine.subscribeUpdates([&](const FactUpdate& u) { heard.push_back(u); });
  CHECK(engine.entityCount() == 3);  // the scene is restored: nothing is added again
  engine.move("CUP", sdk::testing::poseAt({0.3, 0, 0.8}));
  engine.step(5.0);
  REQUIRE(heard.size() == 2);
  CHECK(heard[0].number == 2);
  CHECK(heard[0].replayed);
  REQUIRE(heard[0].changes.size() == second.size());
  for (std::size_t i = 0; i < second.size(); ++i) sameChange(heard[0].changes[i], second[i]);
  CHECK(heard[1].number == 3);
  CHECK_FALSE(heard[1].replayed);
}

TEST_CASE("journal: a restarted engine recovers its models and history", "[journal][engine]") {
  TempDir dir;
  EngineOptions options = testing::realPlugins();
  options.journal_path = dir.file("robot.db");
  auto scene = [](Engine& e, Vec3 cup) {
    e.addAgent(testing::human("ACHILE", {1.2, 0, 0}, 180));
    e.addAgent(testing::robot("JIDO", {-1.0, 0, 0}));
    e.addObject(testing::box("TABLE", {1.2, 0.8, 0.05}, {0, 0, 0.725}, false));
    e.addObject(testing::box("BOOK", {0.2, 0.15, 0.04}, {0.1, 0.2, 0.77}));
    e.addObject(testing::box("CUP", {0.08, 0.08, 0.1}, cup));
  };
  std::map<std::string, std::vector<std::string>> before;
  std::vector<FactInterval> cup_history;
  {
    Engine first(Deployment{}, options);
    scene(first, {-0.2, -0.2, 0.8});
    first.step(0.0);
    first.move("CUP", sdk::testing::poseAt({0.1, 0.2, 0.84}));  // onto the book
    first.step(1.0);
    for (const auto& m : first.models()) before[m] = describe(first.facts(m));
    cup_history = first.history("JIDO", {"CUP", "isOn", "?x"});
  }
  REQUIRE(cup_history.size() == 2);
  REQUIRE_FALSE(before.at("JIDO").empty());

  Engine engine(Deployment{}, options);  // a new process: the journal, and nothing perceived yet
  CHECK(engine.journal()->recovery().updates == 2);
  // The scene as it was at the last update, from the perception the journal recorded.
  REQUIRE(engine.restoredScene());
  CHECK(engine.restoredScene()->through == 2);
  CHECK(engine.restoredScene()->steps == 2);
  CHECK(engine.restoredScene()->entities == 5);
  REQUIRE(engine.poseOf("CUP"));
  CHECK(engine.poseOf("CUP")->translation().isApprox(Vec3(0.1, 0.2, 0.84)));
  CHECK(engine.kindOf("ACHILE") == EntityKind::Human);
  for (const auto& [m, facts] : before) CHECK(describe(engine.facts(m)) == facts);
  const auto history = engine.history("JIDO", {"CUP", "isOn", "?x"});
  REQUIRE(history.size() == 2);
  CHECK(history[0].fact.object == "TABLE");
  CHECK(history[0].to == 1.0);
  CHECK(history[1].fact.object == "BOOK");
  CHECK_FALSE(history[1].to);
  AskOptions then;
  then.at = 0.5;
  then.model = "JIDO";
  CHECK(engine.ask(parseQuery("CUP isOn TABLE"), then).size() == 1);

  // Re-adding what is there is refused: the restored scene holds it.
  CHECK_THROWS_WITH(scene(engine, {0.1, 0.2, 0.84}), Catch::Contains("'ACHILE' is already in the scene"));
  // The first update evaluates the restored scene: it changes nothing, and every fact keeps
  // its since time.
  CHECK(engine.step(5.0).empty());
  for (const auto& [m, facts] : before) CHECK(describe(engine.facts(m)) == facts);
  // From then on it is a live engine, journaling after what it recovered.
  engine.move("CUP", sdk::testing::poseAt({-0.2, -0.2, 0.8}));
  const auto changes = engine.step(6.0);
  CHECK(testing::changed(changes, Op::Remove, "JIDO", "CUP", "isOn", "BOOK"));
  CHECK(testing::changed(changes, Op::Add, "JIDO", "CUP", "isOn", "TABLE"));
  CHECK(engine.journal()->lastUpdate() == 4);
}

TEST_CASE("journal: a restart that perceives a changed scene journals the difference", "[journal][engine]") {
  TempDir dir;
  EngineOptions options = testing::realPlugins();
  options.journal_path = dir.file("robot.db");
  {
    Engine first(Deployment{}, options);
    first.addAgent(testing::robot("JIDO", {-1.0, 0, 0}));
    first.addObject(testing::box("TABLE", {1.2, 0.8, 0.05}, {0, 0, 0.725}, false));
    first.addObject(testing::box("CUP", {0.08, 0.08, 0.1}, {0, 0, 0.8}));
    first.step(0.0);
  }
  Engine engine(Deployment{}, options);
  // The cup is gone while the robot was down: perception says so.
  engine.remove("CUP");
  const auto changes = engine.step(3.0);
  CHECK(testing::changed(changes, Op::Remove, "JIDO", "CUP", "isOn", "TABLE"));
  CHECK(std::none_of(changes.begin(), changes.end(), [](const FactChange& c) { return c.op == Op::Add; }));
  const auto facts = engine.facts("JIDO");
  CHECK_FALSE(facts.empty());
  CHECK(std::none_of(facts.begin(), facts.end(), [](const FactRecord& f) { return f.subject == "CUP"; }));
  CHECK(engine.journal()->lastUpdate() == 2);
  CHECK(engine.journal()->updates().back().changes.size() == changes.size());
}

TEST_CASE("journal: a replay resumed from its journal writes what an uninterrupted one does", "[journal][engine]") {
  TempDir dir;
  const Scenario scenario = loadScenario(std::string(VANTAGE_EXAMPLES_DIR) + "/paper_fig6.yaml");
  auto journaled = [&](const std::string& file) {
    EngineOptions o = testing::realPlugins();
    o.journal_path = file;
    o.resume = EngineOptions::Resume::Replay;
    return o;
  };
  { ScenarioReplay(scenario, journaled(dir.file("clean.db"))).runAll(); }
  for (std::size_t stop = 1; stop < 4; ++stop) {
    const std::string file = dir.file("resumed" + std::to_string(stop) + ".db");
    {
      ScenarioReplay first(scenario, journaled(file));
      for (std::size_t i = 0; i < stop; ++i) first.run(i);
    }
    ScenarioReplay resumed(scenario, journaled(file));
    CHECK(resumed.engine().journal()->recovery().updates > 0);
    std::size_t printed = 0;
    for (auto& outcome : resumed.runAll())
      if (outcome.step->label <= scenario.steps[stop - 1].label) printed += outcome.changes.size();
    CHECK(printed == 0);  // what was journaled is not announced again
    const Journal clean(dir.file("clean.db")), got(file);
    REQUIRE(got.changes().size() == clean.changes().size());
    for (std::size_t i = 0; i < got.changes().size(); ++i) sameChange(got.changes()[i], clean.changes()[i]);
  }
  // Another scenario's journal is refused, naming the update that differs.
  const Scenario other = loadScenario(std::string(VANTAGE_EXAMPLES_DIR) + "/tabletop.yaml");
  ScenarioReplay wrong(other, journaled(dir.file("clean.db")));
  CHECK_THROWS_WITH(wrong.run(0), Catch::Contains("written by another run"));
}

namespace {
// A change of the state a snapshot holds: a fact period's start or end.
FactChange period(Op op, const std::string& subject, double t) {
  FactChange c = change(op, subject, "isOn", "TABLE", "JIDO", t);
  c.fact.since = op == Op::Add ? t : c.fact.since;
  return c;
}
}  // namespace

TEST_CASE("journal: a compacted journal holds its snapshot and the updates after it, numbered on", "[journal][snapshot]") {
  TempDir dir;
  const std::string path = dir.file("j.db");
  const std::vector<FactChange> state = {period(Op::Add, "CUP", 0.5), period(Op::Add, "BOOK", 1.0),
                                         period(Op::Remove, "CUP", 2.0), period(Op::Add, "CUP", 2.5)};
  {
    Journal j(path);
    for (std::uint64_t n = 1; n <= 10; ++n) j.append(update(n, 3));
    // Only delivered updates are folded: the file is unchanged by the refusal.
    j.markDelivered(9);
    CHECK_THROWS_WITH(j.compact(state, 1.5), Catch::Contains("update 10 is not delivered"));
    j.markDelivered(10);
    j.compact(state, 1.5);
    CHECK(j.snapshot().through == 10);
    CHECK(j.updatesSinceSnapshot() == 0);
    CHECK(j.updates().size() == 10);  // memory keeps what it held
    j.append(update(11, 2));
    j.append(update(12, 0));
    j.append(update(13, 1));
  }
  // A new journal gives the pages a compaction frees back to the file system.
  CHECK(pragma(path, "PRAGMA auto_vacuum") == 2);  // incremental
  Journal j(path);
  const JournalRecovery& r = j.recovery();
  CHECK(r.damage.empty());
  CHECK(r.updates == 13);
  CHECK(r.snapshot == 10);
  CHECK(r.changes == 3);
  CHECK(r.delivered == 10);  // 11 to 13 were never said to be delivered
  CHECK(j.lastUpdate() == 13);
  CHECK(j.lastSeq() == 33);
  CHECK(j.firstInMemory() == 11);
  CHECK(j.lastChangeBeforeMemory() == 10);
  const JournalSnapshot& s = j.snapshot();
  CHECK(s.through == 10);
  CHECK(s.time == 5.0);
  CHECK(s.last_seq == 30);
  CHECK(s.last_change == 10);
  CHECK(s.facts == 3);
  REQUIRE(s.history_kept_from);
  CHECK(*s.history_kept_from == 1.5);
  REQUIRE(s.state.size() == state.size());
  for (std::size_t i = 0; i < state.size(); ++i) sameChange(s.state[i], state[i]);
  REQUIRE(j.updates().size() == 3);
  CHECK(j.updates()[0].number == 11);
  CHECK(j.updates()[0].first_seq == 31);
  CHECK(j.updates()[2].first_seq == 33);
  // At open, changes() is what rebuilds the knowledge base: the state, then the updates.
  const auto all = j.changes();
  REQUIRE(all.size() == state.size() + 3);
  sameChange(all[3], state[3]);
  sameChange(all[4], update(11, 2).changes[0]);
  // Numbering goes on; a number the snapshot folded in is refused.
  CHECK_THROWS_WITH(j.append(update(10, 1)), Catch::Contains("does not follow 13"));
  j.append(update(14, 1));
  CHECK(j.lastSeq() == 34);
  CHECK(j.snapshot().state.empty());  // released once the journal goes on
  CHECK(j.snapshot().facts == 3);
}

TEST_CASE("journal: a damaged snapshot is refused for writing and reported by inspection, the file unchanged", "[journal][snapshot][damage]") {
  TempDir dir;
  const std::string path = dir.file("j.db");
  {
    Journal j(path, JournalSync::Full);
    for (std::uint64_t n = 1; n <= 4; ++n) j.append(update(n, 2));
    j.markDelivered(4);
    j.compact({period(Op::Add, "CUP", 0.5), period(Op::Add, "BOOK", 1.0)}, std::nullopt);
    j.append(update(5, 2));
  }
  SECTION("a changed record") { sql(path, "UPDATE snapshot_changes SET subject = 'PLATE' WHERE idx = 2"); }
  SECTION("a missing record") { sql(path, "DELETE FROM snapshot_changes WHERE idx = 1"); }
  SECTION("a changed extent") { sql(path, "UPDATE snapshot SET through = 3"); }
  SECTION("an update the snapshot folded in, still present") {
    sql(path, "INSERT INTO updates (number, time, tag, first_seq, count, checksum) VALUES (2, 1.0, 'step 2', 3, 0, 0)");
  }
  sql(path, "PRAGMA wal_checkpoint(TRUNCATE)");
  const std::string before = bytesOf(path);
  CHECK_THROWS_WITH(Journal(path), Catch::Contains("damaged journal") && Catch::Contains("nothing was changed"));
  CHECK(bytesOf(path) == before);
  Journal inspected(path, JournalSync::Full, JournalAccess::Inspect);
  CHECK_FALSE(inspected.recovery().damage.empty());
  CHECK(bytesOf(path) == before);
}

TEST_CASE("journal: a journal written before snapshots existed is read, and compacted on", "[journal][snapshot]") {
  TempDir dir;
  const std::string path = dir.file("j.db");
  writeJournal(path, 3, 2);
  // As the first schema left it: no snapshot tables, user_version 1.
  sql(path, "DROP TABLE snapshot; DROP TABLE snapshot_changes; PRAGMA user_version = 1;");
  {
    Journal j(path);
    CHECK(j.recovery().updates == 3);
    CHECK(j.recovery().snapshot == 0);
    j.markDelivered(3);
    j.compact({period(Op::Add, "CUP", 0.5)}, std::nullopt);
  }
  Journal j(path, JournalSync::Full, JournalAccess::Inspect);
  CHECK(j.recovery().updates == 3);
  CHECK(j.snapshot().through == 3);
  CHECK(j.updates().empty());
  CHECK(j.lastUpdate() == 3);
  CHECK(j.firstInMemory() == 4);
  CHECK(j.lastTime() == 1.5);
}

namespace {
// The robot's table scene; the cup goes from the table to the book, up in the air, and back,
// one place per second, @p steps times from @p first.
void tabletopMoves(Engine& e, int first, int steps, bool place) {
  if (place) {
    e.addAgent(testing::human("ACHILE", {1.2, 0, 0}, 180));
    e.addAgent(testing::robot("JIDO", {-1.0, 0, 0}));
    e.addObject(testing::box("TABLE", {1.2, 0.8, 0.05}, {0, 0, 0.725}, false));
    e.addObject(testing::box("BOOK", {0.2, 0.15, 0.04}, {0.1, 0.2, 0.77}));
    e.addObject(testing::box("CUP", {0.08, 0.08, 0.1}, {-0.2, -0.2, 0.8}));
  }
  const std::vector<Vec3> places = {{-0.2, -0.2, 0.8}, {0.1, 0.2, 0.84}, {0.1, 0.2, 1.6}, {0.3, -0.2, 0.8}};
  for (int t = first; t < first + steps; ++t) {
    e.move("CUP", sdk::testing::poseAt(places[static_cast<std::size_t>(t) % places.size()]));
    e.step(t);
  }
}

// What the knowledge base holds, as text: every model's facts now, at some past times, and
// every period of the cup's and the book's facts.
std::vector<std::string> knowledgeOf(const Engine& e, int last) {
  std::vector<std::string> out;
  for (const auto& m : e.models()) {
    for (const auto& f : describe(e.facts(m))) out.push_back("now " + f);
    for (int t = last - 8; t <= last; t += 3)
      for (const auto& f : describe(e.factsAt(m, t + 0.5))) out.push_back("at " + std::to_string(t) + " " + f);
    for (const char* subject : {"CUP", "BOOK"})
      for (const auto& p : e.history(m, {subject, "?p", "?o"}))
        out.push_back("period " + m + " " + subject + " " + p.fact.predicate + " " + p.fact.object + " " +
                      std::to_string(p.from) + " " + (p.to ? std::to_string(*p.to) : "on"));
  }
  return out;
}
}  // namespace

TEST_CASE("journal: compaction keeps facts, history and numbering across a restart, and bounds the file", "[journal][snapshot][engine]") {
  TempDir dir;
  auto deployment = [](std::uint64_t snapshot_every) {
    Deployment d;
    d.history = HistorySetting{};
    d.history->keep_seconds = 12;  // some history is dropped: when from is carried over
    d.history->snapshot_every = snapshot_every;
    return d;
  };
  auto journaled = [&](const std::string& name) {
    EngineOptions o = testing::realPlugins();
    o.journal_path = dir.file(name);
    return o;
  };
  constexpr int kSteps = 56;  // the last update is folded: what is kept comes from the snapshot alone
  std::vector<std::string> reference;
  std::optional<double> reference_kept_from;
  {
    Engine whole(deployment(0), journaled("whole.db"));  // never compacted
    Engine compacted(deployment(7), journaled("compacted.db"));
    tabletopMoves(whole, 0, kSteps, true);
    tabletopMoves(compacted, 0, kSteps, true);
    reference = knowledgeOf(whole, kSteps - 1);
    reference_kept_from = whole.historyKeptFrom();
    CHECK(knowledgeOf(compacted, kSteps - 1) == reference);
    CHECK(compacted.journal()->snapshot().through == 56);
    CHECK(whole.journal()->snapshot().through == 0);
  }
  REQUIRE(reference_kept_from);
  REQUIRE(reference.size() > 20);
  // The compacted file holds a snapshot of what is kept; the other all 56 updates.
  CHECK(fs::file_size(dir.file("compacted.db")) < fs::file_size(dir.file("whole.db")));
  {
    Journal file(dir.file("compacted.db"), JournalSync::Full, JournalAccess::Inspect);
    CHECK(file.recovery().updates == kSteps);
    CHECK(file.recovery().snapshot == 56);
    CHECK(file.updates().empty());
  }

  // Restarted on each file: the same knowledge, the same numbering, and the same changes
  // from then on.
  Engine whole(deployment(0), journaled("whole.db"));
  Engine compacted(deployment(7), journaled("compacted.db"));
  CHECK(knowledgeOf(compacted, kSteps - 1) == reference);
  CHECK(knowledgeOf(whole, kSteps - 1) == reference);
  CHECK(compacted.historyKeptFrom() == reference_kept_from);
  CHECK(compacted.updateCount() == kSteps);
  std::vector<std::vector<std::string>> changes_whole, changes_compacted;
  auto record = [](std::vector<std::vector<std::string>>& into) {
    return [&into](const FactUpdate& u) {
      std::vector<std::string> lines{std::to_string(u.number) + " first seq " + std::to_string(u.first_seq)};
      for (const auto& c : u.changes)
        lines.push_back((c.op == Op::Add ? "+ " : "- ") + describe({c.fact}).front());
      into.push_back(lines);
    };
  };
  whole.subscribeUpdates(record(changes_whole));
  compacted.subscribeUpdates(record(changes_compacted));
  // The scene comes back from each file too (compaction keeps the recorded perception).
  CHECK(whole.entityCount() == 5);
  CHECK(compacted.entityCount() == 5);
  tabletopMoves(whole, kSteps, 10, false);
  tabletopMoves(compacted, kSteps, 10, false);
  REQUIRE(changes_compacted.size() == 10);
  CHECK(changes_compacted == changes_whole);
  CHECK(changes_compacted.front().front().rfind(std::to_string(kSteps + 1) + " ", 0) == 0);
  CHECK(knowledgeOf(compacted, kSteps + 9) == knowledgeOf(whole, kSteps + 9));
  CHECK(compacted.journal()->snapshot().through == 63);
}

TEST_CASE("journal: a replay resumed from a compacted journal prints what was not printed, once", "[journal][snapshot][engine]") {
  TempDir dir;
  Scenario scenario = loadScenario(std::string(VANTAGE_EXAMPLES_DIR) + "/paper_fig6.yaml");
  scenario.deployment.history = HistorySetting{};
  scenario.deployment.history->snapshot_every = 2;
  auto journaled = [&](const std::string& file) {
    EngineOptions o = testing::realPlugins();
    o.journal_path = file;
    o.resume = EngineOptions::Resume::Replay;
    return o;
  };
  std::vector<std::string> clean_facts;
  std::size_t clean_printed = 0;
  {
    ScenarioReplay clean(scenario, journaled(dir.file("clean.db")));
    for (auto& outcome : clean.runAll()) clean_printed += outcome.changes.size();
    for (const auto& m : clean.engine().models()) for (const auto& f : describe(clean.engine().facts(m))) clean_facts.push_back(f);
  }
  REQUIRE(scenario.steps.size() >= 4);
  for (std::size_t stop = 1; stop <= scenario.steps.size(); ++stop) {
    const std::string file = dir.file("resumed" + std::to_string(stop) + ".db");
    std::size_t printed = 0;
    {
      ScenarioReplay first(scenario, journaled(file));
      for (std::size_t i = 0; i < stop; ++i) printed += first.run(i).changes.size();
    }
    ScenarioReplay resumed(scenario, journaled(file));
    const JournalRecovery& r = resumed.engine().journal()->recovery();
    CHECK(r.updates - r.snapshot < 2);
    if (stop >= 2) CHECK(r.snapshot > 0);
    for (auto& outcome : resumed.runAll()) printed += outcome.changes.size();
    CHECK(printed == clean_printed);  // every change once: none again, none lost
    std::vector<std::string> facts;
    for (const auto& m : resumed.engine().models()) for (const auto& f : describe(resumed.engine().facts(m))) facts.push_back(f);
    CHECK(facts == clean_facts);
  }
}

TEST_CASE("journal: truncated after an update, it keeps every update up to it exactly, never into its snapshot", "[journal][truncate]") {
  TempDir dir;
  const std::string path = dir.file("j.db");
  writeJournal(path, 8, 3);
  CHECK(Journal::truncateAfter(path, 8) == 0);  // nothing after the last
  CHECK(Journal::truncateAfter(path, 5) == 3);
  {
    Journal j(path, JournalSync::Full, JournalAccess::Inspect);
    CHECK(j.recovery().damage.empty());
    REQUIRE(j.updates().size() == 5);
    for (std::uint64_t n = 1; n <= 5; ++n) {
      const FactUpdate want = update(n, 3);
      const FactUpdate& got = j.updates()[n - 1];
      CHECK(got.number == n);
      CHECK(got.time == want.time);
      REQUIRE(got.changes.size() == want.changes.size());
      for (std::size_t i = 0; i < want.changes.size(); ++i) sameChange(got.changes[i], want.changes[i]);
    }
  }
  // Appending goes on from update 6, as if the others had never been.
  {
    Journal j(path);
    CHECK(j.lastUpdate() == 5);
    j.append(update(6, 1));
  }
  // Folded into a snapshot, updates cannot be taken apart: refused, the file unchanged.
  {
    Journal j(path);
    j.markDelivered(6);
    j.compact({period(Op::Add, "CUP", 0.5)}, std::nullopt);
    j.append(update(7, 2));
  }
  CHECK_THROWS_WITH(Journal::truncateAfter(path, 3), Catch::Contains(path) && Catch::Contains("snapshot"));
  CHECK(Journal(path, JournalSync::Full, JournalAccess::Inspect).lastUpdate() == 7);
  CHECK(Journal::truncateAfter(path, 6) == 1);
  CHECK(Journal(path, JournalSync::Full, JournalAccess::Inspect).lastUpdate() == 6);
  // Never a journal where there was none.
  CHECK_THROWS_WITH(Journal::truncateAfter(dir.file("none.db"), 1), Catch::Contains("no such journal"));
  CHECK_FALSE(std::filesystem::exists(dir.file("none.db")));
}

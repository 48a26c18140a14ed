// The journal: what is appended is recovered exactly; damage is never "repaired" away (the
// file is refused for writing and left as it was, inspection lists what is readable);
// what is not a journal is refused; an engine restarted on its journal gets its models back
// and publishes again what may not have been delivered.
#include <catch2/catch.hpp>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>

#include "journal_support.hpp"
#include "test_support.hpp"
#include "vantage/error.hpp"
#include "vantage/journal.hpp"
#include "vantage/host/replay.hpp"

using namespace vantage;

using namespace vantage::journal_testing;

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



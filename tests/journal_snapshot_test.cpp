// The journal's snapshot: compaction folds updates into it (facts, history and numbering
// kept across restarts, the file bounded), a damaged one is refused, an old journal is read
// and compacted on, and truncation never cuts into it.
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

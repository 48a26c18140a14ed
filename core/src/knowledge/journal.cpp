#include "vantage/journal.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <boost/crc.hpp>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>
#include <stdexcept>

#include "knowledge/journal_records.hpp"
#include "vantage/measurement_json.hpp"
#include "vantage/error.hpp"

namespace vantage {

using namespace journal_records;

Journal::Journal(const std::string& path, JournalSync sync, JournalAccess access)
    : db_(std::make_unique<Db>()), path_(path), access_(access) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const bool exists = fs::exists(path, ec);
  const bool inspect = access == JournalAccess::Inspect;
  if (inspect && !exists) throw InputError(path, 0, "no such journal");
  if (exists && !fs::is_regular_file(path, ec)) throw InputError(path, 0, "not a journal: not a regular file");
  // SQLite would take an empty file for an empty database and give it the schema.
  if (exists && fs::file_size(path, ec) == 0 && !(fs::exists(path + "-wal", ec) && fs::file_size(path + "-wal", ec) > 0))
    throw InputError(path, 0, "not a journal: the file is empty (nothing was changed; delete it, or start anew with vantage run --journal-reset)");
  int flags = inspect ? SQLITE_OPEN_READONLY : (SQLITE_OPEN_READWRITE | (exists ? 0 : SQLITE_OPEN_CREATE));
  std::string name = path;
  if (inspect && !fs::exists(path + "-wal", ec)) {
    // Without a WAL, everything is in the file: opened immutable, SQLite creates no -wal or
    // -shm beside it (a read-only connection otherwise leaves both behind).
    std::ostringstream uri;
    uri << "file:";
    for (unsigned char c : fs::absolute(path, ec).string()) {
      if (std::isalnum(c) || c == '/' || c == '.' || c == '_' || c == '-') uri << c;
      else uri << '%' << std::hex << std::uppercase << (c >> 4) << (c & 15) << std::dec;
    }
    uri << "?immutable=1";
    name = uri.str();
    flags |= SQLITE_OPEN_URI;
  }
  if (sqlite3_open_v2(name.c_str(), &db_->handle, flags, nullptr) != SQLITE_OK)
    throw InputError(path, 0, std::string("cannot open the journal: ") + sqlite3_errmsg(db_->handle));
  bool fresh = !exists;
  try {
    // What the file is, read before anything is written to it.
    // Each statement is finished before the next: an open one holds a read transaction,
    // and the journal mode cannot change inside one.
    auto integer = [&](const char* sql) {
      Statement q(db_->handle, sql);
      return q.step() ? q.integer(0) : std::int64_t{0};
    };
    const std::int64_t application = integer("PRAGMA application_id");
    const std::int64_t schema = integer("PRAGMA user_version");
    if (exists && application != kApplicationId) {
      const std::int64_t objects = integer("SELECT COUNT(*) FROM sqlite_master");
      if (application != 0) {
        std::ostringstream hex;
        hex << std::hex << application;
        throw InputError(path, 0, "not a Vantage journal: an SQLite database of another application (application id 0x" +
                                      hex.str() + "); nothing was changed");
      }
      // A journal from before the application id, or an empty database this process made.
      bool earlier_journal = false;
      if (objects > 0) {
        if (integer("SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = 'meta'") > 0)
          earlier_journal = meta("format") == kFormat;
      }
      if (!earlier_journal && objects > 0)
        throw InputError(path, 0, "not a Vantage journal: an SQLite database of another application; nothing was changed");
      if (!earlier_journal && inspect) throw InputError(path, 0, "not a Vantage journal: an empty SQLite database");
      fresh = !earlier_journal;
    }
    if (schema > kSchemaVersion)
      throw InputError(path, 0, "journal schema " + std::to_string(schema) + " is newer than this Vantage reads (" +
                                    std::to_string(kSchemaVersion) + "); nothing was changed");
    if (!inspect) {
      // Pages a compaction frees are given back to the file system: set on a new file
      // before anything is written to it (the WAL mode writes its header).
      if (fresh) db_->exec("PRAGMA auto_vacuum = INCREMENTAL;");
      db_->exec("PRAGMA journal_mode=WAL;");
      db_->exec(sync == JournalSync::Full ? "PRAGMA synchronous=FULL;" : "PRAGMA synchronous=NORMAL;");
      // A journal that has them is not written to before its records are checked.
      if (fresh || application != kApplicationId) {
        db_->exec("BEGIN IMMEDIATE;");
        db_->exec(kSchema);
        db_->exec(kSnapshotSchema);
        db_->exec(kSceneSchema);
        db_->exec("PRAGMA application_id = " + std::to_string(kApplicationId) + ";");
        db_->exec("PRAGMA user_version = " + std::to_string(kSchemaVersion) + ";");
        if (fresh) setMeta("format", kFormat);
        db_->exec("COMMIT;");
      }
    }
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path, 0, std::string("not a journal: ") + e.what());
  }
  std::string format;
  try {
    format = meta("format");
  } catch (const std::exception& e) {
    throw InputError(path, 0, std::string("damaged journal: its header cannot be read (") + e.what() + "); nothing was changed");
  }
  if (format != kFormat) throw InputError(path, 0, "journal format is '" + format + "', expected " + kFormat);
  recover();
}

Journal::~Journal() {
  // A clean close records the last delivery, so that a later run replays nothing.
  if (access_ != JournalAccess::Write || delivered_ == written_delivered_ || !db_->handle) return;
  try {
    setMeta("delivered", std::to_string(delivered_));
  } catch (const std::exception&) {
    // The next run publishes the last update again, marked replayed: at least once.
  }
}

std::string Journal::meta(const std::string& key) const {
  Statement q(db_->handle, "SELECT value FROM meta WHERE key = ?");
  q.bind(1, key);
  return q.step() ? q.text(0) : std::string();
}

void Journal::setMeta(const std::string& key, const std::string& value) {
  Statement q(db_->handle, "INSERT INTO meta (key, value) VALUES (?, ?) ON CONFLICT(key) DO UPDATE SET value = excluded.value");
  q.bind(1, key).bind(2, value).run();
}

void Journal::recover() {
  std::vector<FactUpdate> found;
  // What is wrong with the snapshot or the update being read, if anything.
  std::string problem = recoverSnapshot();
  std::uint64_t expected_number = snapshot_.through + 1, expected_seq = snapshot_.last_seq + 1;
  try {
  Statement updates(db_->handle, "SELECT number, time, tag, first_seq, count, checksum FROM updates ORDER BY number");
  Statement rows(db_->handle,
                 "SELECT seq, update_number, op, model, subject, predicate, object, inferred, source, premises, "
                 "measurement, since, checksum FROM changes WHERE update_number = ? ORDER BY seq");
  while (problem.empty() && updates.step()) {
    FactUpdate u;
    u.number = static_cast<std::uint64_t>(updates.integer(0));
    u.time = updates.real(1);
    u.tag = updates.text(2);
    u.first_seq = static_cast<std::uint64_t>(updates.integer(3));
    const auto count = static_cast<std::uint64_t>(updates.integer(4));
    const std::int64_t checksum = updates.integer(5);
    if (u.number < expected_number) {
      problem = "update " + std::to_string(u.number) + " is still in the file, but the snapshot folds in every update up to " +
                std::to_string(snapshot_.through);
      break;
    }
    if (u.number != expected_number) {
      problem = "update " + std::to_string(expected_number) + " is missing (found " + std::to_string(u.number) + ")";
      break;
    }
    if (u.first_seq != expected_seq) {
      problem = "update " + std::to_string(u.number) + " starts at change " + std::to_string(u.first_seq) +
                ", expected " + std::to_string(expected_seq);
      break;
    }
    std::vector<std::int64_t> sums;
    rows.bind(1, u.number);
    while (rows.step() && problem.empty()) {
      std::int64_t stored = 0;
      const Row r = readRow(rows, static_cast<std::uint64_t>(rows.integer(1)), stored);
      if (r.seq != u.first_seq + sums.size()) {
        problem = "change " + std::to_string(u.first_seq + sums.size()) + " of update " + std::to_string(u.number) + " is missing";
      } else if (r.checksum() != stored || (r.op != "add" && r.op != "remove")) {
        problem = "change " + std::to_string(r.seq) + " of update " + std::to_string(u.number) + " fails its checksum";
      } else {
        try {
          u.changes.push_back(fromRow(r, u.time));
        } catch (const std::exception& e) {
          problem = "change " + std::to_string(r.seq) + " cannot be read: " + e.what();
        }
      }
      sums.push_back(stored);
    }
    rows.reset();
    if (problem.empty() && sums.size() != count)
      problem = "update " + std::to_string(u.number) + " has " + std::to_string(sums.size()) + " of its " +
                std::to_string(count) + " changes";
    if (problem.empty() && updateChecksum(u.number, u.time, u.tag, u.first_seq, count, sums) != checksum)
      problem = "update " + std::to_string(u.number) + " fails its checksum";
    if (!problem.empty()) break;
    expected_seq += count;
    ++expected_number;
    found.push_back(std::move(u));
  }
  updates.reset();

  // Changes beyond the last good update's: written by an update whose record is gone.
  if (problem.empty()) {
    Statement stray(db_->handle, "SELECT COUNT(*) FROM changes WHERE seq >= ?");
    stray.bind(1, expected_seq);
    if (stray.step() && stray.integer(0) > 0)
      problem = std::to_string(stray.integer(0)) + " change(s) after change " + std::to_string(expected_seq - 1) +
                " belong to no complete update";
  }
  } catch (const std::exception& e) {
    // SQLite could not read a page: the records before it are what is readable.
    problem = std::string("a page cannot be read (") + e.what() + ")";
  }
  if (!problem.empty()) {
    // Each update was one committed transaction: a record that fails is damage, never a
    // torn write (SQLite rolls those back itself). Nothing is removed.
    if (access_ == JournalAccess::Write)
      throw InputError(path_, 0, "damaged journal: " + problem + "; the " + std::to_string(snapshot_.through + found.size()) +
                                     " update(s) before it are readable (vantage journal lists them); nothing was "
                                     "changed: keep the file, or start anew (vantage run --journal-reset)");
    recovery_.damage = problem;
  }
  updates_ = std::move(found);
  try {
    const std::string delivered = meta("delivered");
    recovery_.delivered = delivered.empty() ? lastUpdate() : std::min<std::uint64_t>(std::stoull(delivered), lastUpdate());
  } catch (const std::exception&) {
    recovery_.delivered = 0;  // unknown: every update is published again
  }
  // A snapshot is taken of delivered updates only.
  recovery_.delivered = std::max(recovery_.delivered, snapshot_.through);
  delivered_ = written_delivered_ = recovery_.delivered;
  recovery_.updates = lastUpdate();
  recovery_.snapshot = snapshot_.through;
  last_change_dropped_ = last_change_ = snapshot_.last_change;
  for (const auto& u : updates_) {
    recovery_.changes += u.changes.size();
    if (!u.changes.empty()) last_change_ = u.number;
  }
  last_seq_ = expected_seq - 1;
}

std::string Journal::recoverSnapshot() {
  JournalSnapshot found;
  try {
    Statement has(db_->handle, "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = 'snapshot'");
    if (!has.step() || has.integer(0) == 0) return "";  // a journal never compacted
    Statement head(db_->handle,
                   "SELECT through, time, last_seq, last_change, kept_from, count, checksum FROM snapshot WHERE id = 1");
    if (!head.step()) {
      Statement rows(db_->handle, "SELECT COUNT(*) FROM snapshot_changes");
      if (rows.step() && rows.integer(0) > 0) return "the snapshot's record is missing, its changes are not";
      return "";
    }
    found.through = static_cast<std::uint64_t>(head.integer(0));
    found.time = head.real(1);
    found.last_seq = static_cast<std::uint64_t>(head.integer(2));
    found.last_change = static_cast<std::uint64_t>(head.integer(3));
    if (!head.isNull(4)) found.history_kept_from = head.real(4);
    const auto count = static_cast<std::uint64_t>(head.integer(5));
    const std::int64_t checksum = head.integer(6);
    Statement rows(db_->handle,
                   "SELECT idx, time, op, model, subject, predicate, object, inferred, source, premises, measurement, "
                   "since, checksum FROM snapshot_changes ORDER BY idx");
    std::vector<std::int64_t> sums;
    while (rows.step()) {
      std::int64_t stored = 0;
      const Row record = readRow(rows, found.through, stored);
      const double time = rows.real(1);
      if (record.seq != sums.size() + 1) return "change " + std::to_string(sums.size() + 1) + " of the snapshot is missing";
      if (snapshotRowChecksum(record, time) != stored || (record.op != "add" && record.op != "remove"))
        return "change " + std::to_string(record.seq) + " of the snapshot fails its checksum";
      try {
        found.state.push_back(fromRow(record, time));
      } catch (const std::exception& e) {
        return "change " + std::to_string(record.seq) + " of the snapshot cannot be read: " + e.what();
      }
      if (record.op == "add") ++found.facts;
      sums.push_back(stored);
    }
    if (sums.size() != count)
      return "the snapshot has " + std::to_string(sums.size()) + " of its " + std::to_string(count) + " changes";
    if (snapshotChecksum(found, count, sums) != checksum) return "the snapshot fails its checksum";
  } catch (const std::exception& e) {
    return std::string("a page of the snapshot cannot be read (") + e.what() + ")";
  }
  snapshot_ = std::move(found);
  return "";
}

void Journal::append(const FactUpdate& update, const SceneRecord& scene) {
  if (access_ != JournalAccess::Write) throw std::runtime_error("journal " + path_ + " is open for inspection only");
  if (update.number != lastUpdate() + 1)
    throw std::runtime_error("journal " + path_ + ": update " + std::to_string(update.number) + " does not follow " +
                             std::to_string(lastUpdate()));
  FactUpdate stored = update;
  stored.first_seq = last_seq_ + 1;
  db_->exec("BEGIN IMMEDIATE;");
  try {
    Statement insert(db_->handle,
                     "INSERT INTO changes (seq, update_number, op, model, subject, predicate, object, inferred, source, "
                     "premises, measurement, since, checksum) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?)");
    std::vector<std::int64_t> sums;
    std::uint64_t seq = stored.first_seq;
    for (const auto& c : update.changes) {
      const Row r = toRow(c, seq++, update.number);
      sums.push_back(r.checksum());
      insertRow(insert, r, r.update, sums.back());
    }
    Statement record(db_->handle,
                     "INSERT INTO updates (number, time, tag, first_seq, count, checksum) VALUES (?,?,?,?,?,?)");
    const std::uint64_t count = update.changes.size();
    record.bind(1, update.number).bind(2, update.time).bind(3, update.tag).bind(4, stored.first_seq).bind(5, count)
        .bind(6, updateChecksum(update.number, update.time, update.tag, stored.first_seq, count, sums));
    record.run();
    if (!scene.perception.empty() || !scene.beliefs.empty()) {
      if (!scene_tables_) {
        db_->exec(kSceneSchema);
        db_->exec("PRAGMA user_version = " + std::to_string(kSchemaVersion) + ";");
        scene_tables_ = true;
      }
      if (!scene.perception.empty()) {
        Statement step(db_->handle, "INSERT INTO perception (update_number, step, checksum) VALUES (?,?,?)");
        step.bind(1, update.number).bind(2, scene.perception).bind(3, perceptionChecksum(update.number, scene.perception));
        step.run();
      }
      Statement belief(db_->handle,
                       "INSERT INTO beliefs (update_number, agent, object, record, checksum) VALUES (?,?,?,?,?)");
      for (const auto& b : scene.beliefs)
        belief.bind(1, update.number).bind(2, b.agent).bind(3, b.object).bind(4, b.record)
            .bind(5, beliefChecksum(update.number, b.agent, b.object, b.record)).run();
    }
    Statement delivered(db_->handle, "INSERT INTO meta (key, value) VALUES ('delivered', ?) ON CONFLICT(key) DO UPDATE SET value = excluded.value");
    delivered.bind(1, std::to_string(delivered_)).run();
    db_->exec("COMMIT;");
    written_delivered_ = delivered_;
  } catch (...) {
    sqlite3_exec(db_->handle, "ROLLBACK;", nullptr, nullptr, nullptr);
    throw;
  }
  last_seq_ += update.changes.size();
  if (!update.changes.empty()) last_change_ = update.number;
  snapshot_.state = {};  // restored from at open; not needed again
  for (auto& c : stored.changes) c.time = update.time;
  updates_.push_back(std::move(stored));
  // Trimmed in batches, so that holding a window costs O(1) per update.
  if (keep_in_memory_ > 0 && updates_.size() > keep_in_memory_ + keep_in_memory_ / 4) {
    const auto drop = static_cast<std::ptrdiff_t>(updates_.size() - keep_in_memory_);
    for (auto it = updates_.begin(); it != updates_.begin() + drop; ++it)
      if (!it->changes.empty()) last_change_dropped_ = it->number;
    updates_.erase(updates_.begin(), updates_.begin() + drop);
  }
}

void Journal::compact(std::vector<FactChange> state, std::optional<double> history_kept_from) {
  if (access_ != JournalAccess::Write) throw std::runtime_error("journal " + path_ + " is open for inspection only");
  if (delivered_ < lastUpdate())
    throw std::runtime_error("journal " + path_ + ": update " + std::to_string(delivered_ + 1) +
                             " is not delivered yet; a snapshot folds in delivered updates only");
  JournalSnapshot next;
  next.through = lastUpdate();
  next.time = lastTime();
  next.last_seq = last_seq_;
  next.last_change = last_change_;
  next.history_kept_from = history_kept_from;
  db_->exec("BEGIN IMMEDIATE;");
  try {
    db_->exec(kSnapshotSchema);
    db_->exec("DELETE FROM snapshot_changes; DELETE FROM snapshot;");
    Statement insert(db_->handle,
                     "INSERT INTO snapshot_changes (idx, time, op, model, subject, predicate, object, inferred, source, "
                     "premises, measurement, since, checksum) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?)");
    std::vector<std::int64_t> sums;
    sums.reserve(state.size());
    std::uint64_t idx = 1;
    for (const auto& c : state) {
      const Row r = toRow(c, idx++, next.through);
      sums.push_back(snapshotRowChecksum(r, c.time));
      insertRow(insert, r, c.time, sums.back());
      if (c.op == FactChange::Op::Add) ++next.facts;
    }
    Statement head(db_->handle,
                   "INSERT INTO snapshot (id, through, time, last_seq, last_change, kept_from, count, checksum) "
                   "VALUES (1,?,?,?,?,?,?,?)");
    head.bind(1, next.through).bind(2, next.time).bind(3, next.last_seq).bind(4, next.last_change);
    if (next.history_kept_from) head.bind(5, *next.history_kept_from);
    else head.bindNull(5);
    const std::uint64_t count = state.size();
    head.bind(6, count).bind(7, snapshotChecksum(next, count, sums));
    head.run();
    Statement drop_changes(db_->handle, "DELETE FROM changes WHERE seq <= ?");
    drop_changes.bind(1, next.last_seq).run();
    Statement drop_updates(db_->handle, "DELETE FROM updates WHERE number <= ?");
    drop_updates.bind(1, next.through).run();
    // A belief a later folded update replaced is no state any truncation can go back to.
    db_->exec(kSceneSchema);
    scene_tables_ = true;
    Statement drop_beliefs(db_->handle,
                           "DELETE FROM beliefs WHERE update_number <= ?1 AND EXISTS (SELECT 1 FROM beliefs AS later "
                           "WHERE later.agent = beliefs.agent AND later.object = beliefs.object AND later.id > beliefs.id "
                           "AND later.update_number <= ?1)");
    drop_beliefs.bind(1, next.through).run();
    Statement drop_gone(db_->handle, "DELETE FROM beliefs WHERE update_number <= ? AND record = ''");
    drop_gone.bind(1, next.through).run();
    Statement delivered(db_->handle, "INSERT INTO meta (key, value) VALUES ('delivered', ?) ON CONFLICT(key) DO UPDATE SET value = excluded.value");
    delivered.bind(1, std::to_string(delivered_)).run();
    db_->exec("PRAGMA user_version = " + std::to_string(kSchemaVersion) + ";");
    db_->exec("COMMIT;");
    written_delivered_ = delivered_;
  } catch (...) {
    sqlite3_exec(db_->handle, "ROLLBACK;", nullptr, nullptr, nullptr);
    throw;
  }
  snapshot_ = std::move(next);
  // The freed pages go back to the file system (journals created with incremental
  // auto-vacuum; others reuse them), and the WAL is emptied. Neither is needed for
  // correctness: a failure leaves the file larger, not wrong.
  sqlite3_exec(db_->handle, "PRAGMA incremental_vacuum;", nullptr, nullptr, nullptr);
  sqlite3_exec(db_->handle, "PRAGMA wal_checkpoint(TRUNCATE);", nullptr, nullptr, nullptr);
}

std::uint64_t Journal::truncateAfter(const std::string& path, std::uint64_t keep_through) {
  // Never created here; opened for writing, a damaged or foreign file is refused before
  // anything is written.
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path, 0, "no such journal");
  Journal journal(path, JournalSync::Full, JournalAccess::Write);
  const std::uint64_t last = journal.lastUpdate();
  if (keep_through >= last) return 0;
  if (keep_through < journal.snapshot_.through)
    throw InputError(path, 0, "updates 1 to " + std::to_string(journal.snapshot_.through) +
                               " are folded into the journal's snapshot: it can be truncated after update " +
                               std::to_string(journal.snapshot_.through) + " at the earliest, not " +
                               std::to_string(keep_through));
  Db& db = *journal.db_;
  db.exec("BEGIN IMMEDIATE;");
  try {
    Statement drop_changes(db.handle, "DELETE FROM changes WHERE update_number > ?");
    drop_changes.bind(1, keep_through).run();
    Statement drop_updates(db.handle, "DELETE FROM updates WHERE number > ?");
    drop_updates.bind(1, keep_through).run();
    if (journal.hasSceneTables()) {
      Statement drop_steps(db.handle, "DELETE FROM perception WHERE update_number > ?");
      drop_steps.bind(1, keep_through).run();
      Statement drop_beliefs(db.handle, "DELETE FROM beliefs WHERE update_number > ?");
      drop_beliefs.bind(1, keep_through).run();
    }
    Statement delivered(db.handle, "INSERT INTO meta (key, value) VALUES ('delivered', ?) ON CONFLICT(key) DO UPDATE SET value = excluded.value");
    delivered.bind(1, std::to_string(std::min(journal.delivered_, keep_through))).run();
    db.exec("COMMIT;");
  } catch (...) {
    sqlite3_exec(db.handle, "ROLLBACK;", nullptr, nullptr, nullptr);
    throw;
  }
  sqlite3_exec(db.handle, "PRAGMA wal_checkpoint(TRUNCATE);", nullptr, nullptr, nullptr);
  return last - keep_through;
}

bool Journal::hasSceneTables() const {
  if (scene_tables_) return true;
  Statement q(db_->handle, "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = 'perception'");
  return q.step() && q.integer(0) > 0;
}

std::vector<RecordedStep> Journal::recordedPerception() const {
  std::vector<RecordedStep> out;
  if (!hasSceneTables()) return out;
  Statement q(db_->handle, "SELECT update_number, step, checksum FROM perception WHERE update_number <= ? ORDER BY update_number");
  q.bind(1, lastUpdate());
  while (q.step()) {
    RecordedStep r;
    r.update = static_cast<std::uint64_t>(q.integer(0));
    r.step = q.text(1);
    if (perceptionChecksum(r.update, r.step) != q.integer(2))
      throw InputError(path_, 0, "damaged journal: the perception recorded with update " + std::to_string(r.update) +
                                     " fails its checksum");
    out.push_back(std::move(r));
  }
  // Each step carries its update's time (`at`): folded updates are no longer in the file.
  for (auto& r : out)
    if (auto j = nlohmann::json::parse(r.step, nullptr, false); j.is_object() && j.contains("at") && j["at"].is_number())
      r.time = j["at"].get<double>();
  return out;
}

std::vector<SceneRecord::Belief> Journal::recordedBeliefs() const {
  std::vector<SceneRecord::Belief> out;
  if (!hasSceneTables()) return out;
  // The last row of each pair, in the order they were written.
  Statement q(db_->handle,
              "SELECT update_number, agent, object, record, checksum FROM beliefs WHERE id IN (SELECT MAX(id) FROM "
              "beliefs WHERE update_number <= ? GROUP BY agent, object) ORDER BY id");
  q.bind(1, lastUpdate());
  while (q.step()) {
    const auto update = static_cast<std::uint64_t>(q.integer(0));
    SceneRecord::Belief b{q.text(1), q.text(2), q.text(3)};
    if (beliefChecksum(update, b.agent, b.object, b.record) != q.integer(4))
      throw InputError(path_, 0, "damaged journal: a belief recorded with update " + std::to_string(update) +
                                     " fails its checksum");
    if (!b.record.empty()) out.push_back(std::move(b));
  }
  return out;
}

std::vector<FactChange> Journal::changes() const {
  std::vector<FactChange> out = snapshot_.state;
  for (const auto& u : updates_) out.insert(out.end(), u.changes.begin(), u.changes.end());
  return out;
}

}  // namespace vantage

#pragma once
// The journal's SQLite records: the schema, a change as a row and back, the checksums that
// find a damaged record, and the statement wrapper (journal.cpp writes and recovers them).

#include <sqlite3.h>

#include <boost/crc.hpp>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "vantage/error.hpp"
#include "vantage/journal.hpp"
#include "vantage/measurement_json.hpp"

namespace vantage {
namespace journal_records {


inline constexpr const char* kFormat = "vantage-journal/1";
// SQLite's header fields that say what a database file is: "VTJL", and the schema's version.
// Version 2 adds the snapshot; a version 1 file becomes version 2 when first compacted.
// Version 3 adds the scene's records (perception and beliefs), made at the first append.
inline constexpr std::int64_t kApplicationId = 0x56544a4c;
inline constexpr std::int64_t kSchemaVersion = 3;

inline constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS updates (
  number INTEGER PRIMARY KEY, time REAL NOT NULL, tag TEXT NOT NULL,
  first_seq INTEGER NOT NULL, count INTEGER NOT NULL, checksum INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS changes (
  seq INTEGER PRIMARY KEY, update_number INTEGER NOT NULL, op TEXT NOT NULL,
  model TEXT NOT NULL, subject TEXT NOT NULL, predicate TEXT NOT NULL, object TEXT NOT NULL,
  inferred INTEGER NOT NULL, source TEXT NOT NULL, premises TEXT NOT NULL,
  measurement TEXT NOT NULL, since REAL NOT NULL, checksum INTEGER NOT NULL);
CREATE INDEX IF NOT EXISTS changes_by_update ON changes (update_number, seq);
)sql";

// The updates folded by Journal::compact(): one row of what it covers, and the knowledge
// base's state as changes, each record checksummed like the changes of an update.
inline constexpr const char* kSnapshotSchema = R"sql(
CREATE TABLE IF NOT EXISTS snapshot (
  id INTEGER PRIMARY KEY CHECK (id = 1), through INTEGER NOT NULL, time REAL NOT NULL,
  last_seq INTEGER NOT NULL, last_change INTEGER NOT NULL, kept_from REAL,
  count INTEGER NOT NULL, checksum INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS snapshot_changes (
  idx INTEGER PRIMARY KEY, time REAL NOT NULL, op TEXT NOT NULL,
  model TEXT NOT NULL, subject TEXT NOT NULL, predicate TEXT NOT NULL, object TEXT NOT NULL,
  inferred INTEGER NOT NULL, source TEXT NOT NULL, premises TEXT NOT NULL,
  measurement TEXT NOT NULL, since REAL NOT NULL, checksum INTEGER NOT NULL);
)sql";

// What each update records of the scene (SceneRecord): kept whole by compaction but for the
// beliefs later ones replaced.
inline constexpr const char* kSceneSchema = R"sql(
CREATE TABLE IF NOT EXISTS perception (
  update_number INTEGER PRIMARY KEY, step TEXT NOT NULL, checksum INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS beliefs (
  id INTEGER PRIMARY KEY, update_number INTEGER NOT NULL, agent TEXT NOT NULL, object TEXT NOT NULL,
  record TEXT NOT NULL, checksum INTEGER NOT NULL);
CREATE INDEX IF NOT EXISTS beliefs_by_pair ON beliefs (agent, object, id);
)sql";

// The text a record's checksum covers: every field, length-prefixed so that no two
// records share a text.
struct Crc {
  boost::crc_32_type crc;
  Crc& add(const std::string& s) {
    const std::uint64_t n = s.size();
    crc.process_bytes(&n, sizeof n);
    crc.process_bytes(s.data(), s.size());
    return *this;
  }
  Crc& add(std::uint64_t v) {
    crc.process_bytes(&v, sizeof v);
    return *this;
  }
  Crc& add(double v) {
    crc.process_bytes(&v, sizeof v);
    return *this;
  }
  std::int64_t value() const { return static_cast<std::int64_t>(crc.checksum()); }
};

struct Row {
  std::uint64_t seq = 0, update = 0;
  std::string op, model, subject, predicate, object, source, premises, measurement;
  std::uint64_t inferred = 0;
  double since = 0.0;
  std::int64_t checksum() const {
    return Crc()
        .add(seq).add(update).add(op).add(model).add(subject).add(predicate).add(object)
        .add(inferred).add(source).add(premises).add(measurement).add(since)
        .value();
  }
};

inline Row toRow(const FactChange& c, std::uint64_t seq, std::uint64_t update) {
  const FactRecord& f = c.fact;
  Row r;
  r.seq = seq;
  r.update = update;
  r.op = c.op == FactChange::Op::Add ? "add" : "remove";
  r.model = f.model;
  r.subject = f.subject;
  r.predicate = f.predicate;
  r.object = f.object;
  r.inferred = f.inferred ? 1 : 0;
  r.source = f.source;
  r.premises = nlohmann::json(f.premises).dump();
  r.measurement = fact_json::measurement(f.measurement).dump();
  r.since = f.since;
  return r;
}

inline FactChange fromRow(const Row& r, double time) {
  FactChange c;
  c.op = r.op == "add" ? FactChange::Op::Add : FactChange::Op::Remove;
  c.time = time;
  FactRecord& f = c.fact;
  f.model = r.model;
  f.subject = r.subject;
  f.predicate = r.predicate;
  f.object = r.object;
  f.inferred = r.inferred != 0;
  f.source = r.source;
  f.premises = nlohmann::json::parse(r.premises).get<std::vector<std::string>>();
  f.measurement = fact_json::readMeasurement(nlohmann::ordered_json::parse(r.measurement));
  f.since = r.since;
  f.measured_at = time;  // a change's measurement is taken at the change
  return c;
}

// A snapshot record's checksum also covers its time (an update's changes take theirs from
// the update).
inline std::int64_t snapshotRowChecksum(const Row& r, double time) {
  return Crc().add(static_cast<std::uint64_t>(r.checksum())).add(time).value();
}

inline std::int64_t snapshotChecksum(const JournalSnapshot& s, std::uint64_t count, const std::vector<std::int64_t>& rows) {
  Crc crc;
  crc.add(s.through).add(s.time).add(s.last_seq).add(s.last_change);
  crc.add(std::uint64_t{s.history_kept_from ? 1u : 0u}).add(s.history_kept_from.value_or(0.0)).add(count);
  for (auto c : rows) crc.add(static_cast<std::uint64_t>(c));
  return crc.value();
}

inline std::int64_t updateChecksum(std::uint64_t number, double time, const std::string& tag, std::uint64_t first_seq,
                            std::uint64_t count, const std::vector<std::int64_t>& row_checksums) {
  Crc crc;
  crc.add(number).add(time).add(tag).add(first_seq).add(count);
  for (auto c : row_checksums) crc.add(static_cast<std::uint64_t>(c));
  return crc.value();
}

inline std::int64_t perceptionChecksum(std::uint64_t update, const std::string& step) {
  return Crc().add(update).add(step).value();
}

inline std::int64_t beliefChecksum(std::uint64_t update, const std::string& agent, const std::string& object,
                            const std::string& record) {
  return Crc().add(update).add(agent).add(object).add(record).value();
}

class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK)
      throw std::runtime_error(std::string("journal: ") + sqlite3_errmsg(db));
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  Statement& bind(int i, const std::string& s) {
    sqlite3_bind_text(stmt_, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& bind(int i, std::int64_t v) {
    sqlite3_bind_int64(stmt_, i, v);
    return *this;
  }
  Statement& bind(int i, std::uint64_t v) { return bind(i, static_cast<std::int64_t>(v)); }
  Statement& bind(int i, double v) {
    sqlite3_bind_double(stmt_, i, v);
    return *this;
  }
  // True while there is a row.
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw std::runtime_error(std::string("journal: ") + sqlite3_errmsg(db_));
  }
  void run() {
    step();
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  void reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  std::string text(int i) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, i));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, i))) : std::string();
  }
  std::int64_t integer(int i) const { return sqlite3_column_int64(stmt_, i); }
  bool isNull(int i) const { return sqlite3_column_type(stmt_, i) == SQLITE_NULL; }
  Statement& bindNull(int i) {
    sqlite3_bind_null(stmt_, i);
    return *this;
  }
  double real(int i) const { return sqlite3_column_double(stmt_, i); }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

// A change record from a row of `changes` or `snapshot_changes`, selected as: seq (idx),
// update_number (time), op, model, subject, predicate, object, inferred, source, premises,
// measurement, since, checksum. Its stored checksum is returned in @p stored.
inline Row readRow(const Statement& q, std::uint64_t update, std::int64_t& stored) {
  Row r;
  r.seq = static_cast<std::uint64_t>(q.integer(0));
  r.update = update;
  r.op = q.text(2);
  r.model = q.text(3);
  r.subject = q.text(4);
  r.predicate = q.text(5);
  r.object = q.text(6);
  r.inferred = static_cast<std::uint64_t>(q.integer(7));
  r.source = q.text(8);
  r.premises = q.text(9);
  r.measurement = q.text(10);
  r.since = q.real(11);
  stored = q.integer(12);
  return r;
}

// Writes @p r as a row of `changes` (@p second: its update's number) or of
// `snapshot_changes` (@p second: its time), in readRow()'s column order.
template <class Second>
inline void insertRow(Statement& insert, const Row& r, Second second, std::int64_t checksum) {
  insert.bind(1, r.seq).bind(2, second).bind(3, r.op).bind(4, r.model).bind(5, r.subject).bind(6, r.predicate)
      .bind(7, r.object).bind(8, r.inferred).bind(9, r.source).bind(10, r.premises).bind(11, r.measurement)
      .bind(12, r.since).bind(13, checksum);
  insert.run();
}

}  // namespace journal_records

struct Journal::Db {
  sqlite3* handle = nullptr;
  ~Db() { sqlite3_close(handle); }
  void exec(const std::string& sql) {
    char* err = nullptr;
    if (sqlite3_exec(handle, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
      std::string msg = err ? err : sqlite3_errmsg(handle);
      sqlite3_free(err);
      throw std::runtime_error("journal: " + msg);
    }
  }
};

}  // namespace vantage

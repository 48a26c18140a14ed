#include "vantage/journal.hpp"

#include <sqlite3.h>

#include <boost/crc.hpp>
#include <cstring>
#include <stdexcept>

#include "knowledge/fact_json.hpp"
#include "vantage/error.hpp"

namespace vantage {
namespace {

constexpr const char* kFormat = "vantage-journal/1";

constexpr const char* kSchema = R"sql(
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

Row toRow(const FactChange& c, std::uint64_t seq, std::uint64_t update) {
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
  r.measurement = core::measurementToJson(f.measurement).dump();
  r.since = f.since;
  return r;
}

FactChange fromRow(const Row& r, double time) {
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
  f.measurement = core::measurementFromJson(nlohmann::ordered_json::parse(r.measurement));
  f.since = r.since;
  return c;
}

std::int64_t updateChecksum(std::uint64_t number, double time, const std::string& tag, std::uint64_t first_seq,
                            std::uint64_t count, const std::vector<std::int64_t>& row_checksums) {
  Crc crc;
  crc.add(number).add(time).add(tag).add(first_seq).add(count);
  for (auto c : row_checksums) crc.add(static_cast<std::uint64_t>(c));
  return crc.value();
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
  double real(int i) const { return sqlite3_column_double(stmt_, i); }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

}  // namespace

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

Journal::Journal(const std::string& path, JournalSync sync) : db_(std::make_unique<Db>()), path_(path) {
  if (sqlite3_open_v2(path.c_str(), &db_->handle, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) != SQLITE_OK)
    throw InputError(path, 0, std::string("cannot open the journal: ") + sqlite3_errmsg(db_->handle));
  try {
    db_->exec("PRAGMA journal_mode=WAL;");
    db_->exec(sync == JournalSync::Full ? "PRAGMA synchronous=FULL;" : "PRAGMA synchronous=NORMAL;");
    db_->exec(kSchema);
  } catch (const std::exception& e) {
    throw InputError(path, 0, std::string("not a journal: ") + e.what());
  }
  const std::string format = meta("format");
  if (format.empty()) setMeta("format", kFormat);
  else if (format != kFormat) throw InputError(path, 0, "journal format is '" + format + "', expected " + kFormat);
  recover();
}

Journal::~Journal() = default;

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
  std::string problem;  // what is wrong with the update being read, if anything
  Statement updates(db_->handle, "SELECT number, time, tag, first_seq, count, checksum FROM updates ORDER BY number");
  Statement rows(db_->handle,
                 "SELECT seq, update_number, op, model, subject, predicate, object, inferred, source, premises, "
                 "measurement, since, checksum FROM changes WHERE update_number = ? ORDER BY seq");
  std::uint64_t expected_number = 1, expected_seq = 1;
  while (updates.step()) {
    FactUpdate u;
    u.number = static_cast<std::uint64_t>(updates.integer(0));
    u.time = updates.real(1);
    u.tag = updates.text(2);
    u.first_seq = static_cast<std::uint64_t>(updates.integer(3));
    const auto count = static_cast<std::uint64_t>(updates.integer(4));
    const std::int64_t checksum = updates.integer(5);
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
      Row r;
      r.seq = static_cast<std::uint64_t>(rows.integer(0));
      r.update = static_cast<std::uint64_t>(rows.integer(1));
      r.op = rows.text(2);
      r.model = rows.text(3);
      r.subject = rows.text(4);
      r.predicate = rows.text(5);
      r.object = rows.text(6);
      r.inferred = static_cast<std::uint64_t>(rows.integer(7));
      r.source = rows.text(8);
      r.premises = rows.text(9);
      r.measurement = rows.text(10);
      r.since = rows.real(11);
      const std::int64_t stored = rows.integer(12);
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
  if (!problem.empty()) {
    // Only the last update may be torn; anything after a bad record means corruption.
    Statement later(db_->handle, "SELECT COUNT(*) FROM updates WHERE number > ?");
    later.bind(1, expected_number);
    if (later.step() && later.integer(0) > 0)
      throw InputError(path_, 0, "corrupt journal: " + problem + ", and " + std::to_string(later.integer(0)) +
                                     " later update(s) depend on it; not opened (nothing was changed)");
    db_->exec("BEGIN IMMEDIATE;");
    Statement drop_rows(db_->handle, "DELETE FROM changes WHERE seq >= ? OR update_number >= ?");
    drop_rows.bind(1, expected_seq).bind(2, expected_number).run();
    Statement drop_update(db_->handle, "DELETE FROM updates WHERE number >= ?");
    drop_update.bind(1, expected_number).run();
    db_->exec("COMMIT;");
    recovery_.dropped_torn = true;
    recovery_.dropped = problem;
  }
  updates_ = std::move(found);
  recovery_.updates = updates_.size();
  for (const auto& u : updates_) recovery_.changes += u.changes.size();
  last_seq_ = expected_seq - 1;
}

void Journal::append(const FactUpdate& update) {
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
      insert.bind(1, r.seq).bind(2, r.update).bind(3, r.op).bind(4, r.model).bind(5, r.subject).bind(6, r.predicate)
          .bind(7, r.object).bind(8, r.inferred).bind(9, r.source).bind(10, r.premises).bind(11, r.measurement)
          .bind(12, r.since).bind(13, sums.back());
      insert.run();
    }
    Statement record(db_->handle,
                     "INSERT INTO updates (number, time, tag, first_seq, count, checksum) VALUES (?,?,?,?,?,?)");
    const std::uint64_t count = update.changes.size();
    record.bind(1, update.number).bind(2, update.time).bind(3, update.tag).bind(4, stored.first_seq).bind(5, count)
        .bind(6, updateChecksum(update.number, update.time, update.tag, stored.first_seq, count, sums));
    record.run();
    db_->exec("COMMIT;");
  } catch (...) {
    sqlite3_exec(db_->handle, "ROLLBACK;", nullptr, nullptr, nullptr);
    throw;
  }
  last_seq_ += update.changes.size();
  for (auto& c : stored.changes) c.time = update.time;
  updates_.push_back(std::move(stored));
}

std::vector<FactChange> Journal::changes() const {
  std::vector<FactChange> out;
  for (const auto& u : updates_) out.insert(out.end(), u.changes.begin(), u.changes.end());
  return out;
}

}  // namespace vantage

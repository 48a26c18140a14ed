#pragma once
/// @file journal.hpp
/// @brief The durable journal of fact changes: SQLite in WAL mode, one transaction per
/// knowledge-base update, every record checksummed.
///
/// An update is *acknowledged* once append() has returned: it survives a crash of the
/// process (kill -9) and, with `synchronous = FULL`, of the machine. Opening a journal checks
/// every record; an incomplete or corrupt last update (a torn write) is dropped and reported,
/// a corrupt update before the last is an error, since what followed it cannot be trusted.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vantage/knowledge.hpp"

namespace vantage {

/// One knowledge-base update: every model's changes at one time, as one transaction.
struct FactUpdate {
  std::uint64_t number = 0;   ///< 1, 2, 3... in the order they were applied
  double time = 0.0;          ///< scene time of the update
  std::string tag;            ///< what the host said it was (a scenario step, "query"...)
  std::uint64_t first_seq = 0;  ///< journal sequence number of its first change
  std::vector<FactChange> changes;
};

/// What opening a journal found.
struct JournalRecovery {
  std::uint64_t updates = 0;  ///< complete updates recovered
  std::uint64_t changes = 0;  ///< fact changes in them
  bool dropped_torn = false;  ///< the last update was incomplete or corrupt and was dropped
  std::string dropped;        ///< what was wrong with it
};

/// How hard a commit waits for the disk.
enum class JournalSync {
  Normal,  ///< survives a crash of the process (SQLite WAL + synchronous=NORMAL)
  Full,    ///< survives a crash of the machine too (synchronous=FULL)
};

/// A journal file. Not thread-safe.
class Journal {
 public:
  /// Opens @p path, creating it when absent, and recovers what it holds. Throws InputError
  /// naming the file when it is not a journal, or when a record before the last update is
  /// corrupt.
  explicit Journal(const std::string& path, JournalSync sync = JournalSync::Full);
  ~Journal();
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;

  /// Writes @p update as one transaction; when it returns, the update is durable. Its
  /// number must follow the last one. Throws std::runtime_error when the write fails (the
  /// journal is then unchanged).
  void append(const FactUpdate& update);

  /// Every update recovered at open and appended since, oldest first.
  const std::vector<FactUpdate>& updates() const { return updates_; }
  /// Every change, oldest first.
  std::vector<FactChange> changes() const;
  const JournalRecovery& recovery() const { return recovery_; }
  const std::string& path() const { return path_; }
  /// Number of the last update (0 for an empty journal).
  std::uint64_t lastUpdate() const { return updates_.empty() ? 0 : updates_.back().number; }
  /// Sequence number of the last change (0 for none).
  std::uint64_t lastSeq() const { return last_seq_; }

  /// A value kept with the journal (e.g. what wrote it), "" when unset.
  std::string meta(const std::string& key) const;
  void setMeta(const std::string& key, const std::string& value);

 private:
  struct Db;
  std::unique_ptr<Db> db_;
  std::string path_;
  std::vector<FactUpdate> updates_;
  JournalRecovery recovery_;
  std::uint64_t last_seq_ = 0;

  void recover();
};

}  // namespace vantage

#pragma once
/// @file journal.hpp
/// @brief The durable journal of fact changes: SQLite in WAL mode, one transaction per
/// knowledge-base update, every record checksummed.
///
/// An update is *acknowledged* once append() has returned: it survives a crash of the
/// process (kill -9) and, with `synchronous = FULL`, of the machine. A crash in the middle of
/// append() leaves an incomplete transaction, which SQLite itself rolls back at the next open;
/// nothing else is ever removed, but by compact(), which folds updates into a snapshot.
/// Opening a journal checks every record: a record that fails its checksum, or a page
/// SQLite cannot read, is damage, and the journal is refused for
/// writing with the file left as it was; opened for inspection, it reports what is still
/// readable. A file that is not a Vantage journal (another SQLite database, an empty file)
/// is refused, never given the schema.
///
/// A journal does not grow without bound: compact() folds every update so far into a
/// snapshot of the knowledge base (its facts and the history it keeps, as a stream of
/// changes) and removes them, in one transaction. Recovery restores the snapshot, then the
/// updates after it; numbering goes on where it was.

#include <cstdint>
#include <memory>
#include <optional>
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
  /// Published again after a restart: the journal committed it, but it may not have reached
  /// the subscribers before the previous process ended.
  bool replayed = false;
  /// Under a frame budget (Engine::stepWithin, Engine::catchUp), when some relation's facts
  /// are not current: the relations this update evaluated, and those whose evaluations for
  /// the scene as it is now are still pending (their facts follow in later updates). Both
  /// empty when every relation is up to date. Not kept by the journal.
  std::vector<std::string> relations;
  std::vector<std::string> pending;
  /// A catch-up (Engine::catchUp): the number of the update whose perception it goes on
  /// evaluating; 0 for an update with perception of its own.
  std::uint64_t catches_up = 0;
};

/// What an update records of the scene besides its facts: the perception applied before it,
/// as one scenario step, and the beliefs it changed. A restart applies them again, so the
/// scene comes back with its facts; `vantage journal export-scenario` writes the steps out.
struct SceneRecord {
  /// The perception applied since the update before, as a `vantage-scenario/1` step written
  /// in JSON; "" when none was.
  std::string perception;
  struct Belief {
    std::string agent, object;
    std::string record;  ///< the belief, as the engine writes it; "" once it is gone
  };
  std::vector<Belief> beliefs;  ///< the beliefs the update changed
};

/// A step of the perception a journal recorded (SceneRecord::perception).
struct RecordedStep {
  std::uint64_t update = 0;  ///< the number of the update it came before
  double time = 0.0;         ///< that update's scene time
  std::string step;
};

/// The state a journal's updates up to one were folded into (see Journal::compact()).
struct JournalSnapshot {
  std::uint64_t through = 0;      ///< number of the last update it folds in (0: no snapshot)
  double time = 0.0;              ///< scene time of that update
  std::uint64_t last_seq = 0;     ///< sequence number of the last change it folds in
  std::uint64_t last_change = 0;  ///< number of the last update with changes among those (0: none)
  /// The scene time from which the history it holds is complete (what retention had dropped
  /// before it was taken); empty while nothing was.
  std::optional<double> history_kept_from;
  /// The knowledge base's models and history as changes, oldest first: each period of a
  /// fact an addition at its start and, when it ended, a removal at its end. Restoring them,
  /// then the updates after the snapshot, rebuilds the knowledge base.
  std::vector<FactChange> state;
  std::uint64_t facts = 0;  ///< number of periods in `state` (kept when `state` is released)
};

/// What opening a journal found.
struct JournalRecovery {
  /// Complete updates recovered: the number of the last, those folded into the snapshot
  /// included.
  std::uint64_t updates = 0;
  std::uint64_t changes = 0;   ///< fact changes in the updates after the snapshot
  std::uint64_t snapshot = 0;  ///< the last update the file's snapshot folds in (0: none)
  /// Updates the subscribers had all been given when the last of them was appended; those
  /// after it were committed, but perhaps never delivered.
  std::uint64_t delivered = 0;
  /// What could not be read (inspection only: opened for writing, damage is an InputError);
  /// "" when every record is sound. `updates` are those before it.
  std::string damage;
};

/// What a journal is opened for.
enum class JournalAccess {
  Write,    ///< recovered, then appended to; created when absent
  Inspect,  ///< read-only: nothing is ever written, damage is reported, not refused
};

/// How hard a commit waits for the disk.
enum class JournalSync {
  Normal,  ///< survives a crash of the process (SQLite WAL + synchronous=NORMAL)
  Full,    ///< survives a crash of the machine too (synchronous=FULL)
};

/// A journal file. Not thread-safe.
class Journal {
 public:
  /// Opens @p path and recovers what it holds; for writing, creates it when absent. Throws
  /// InputError naming the file when it is not a Vantage journal, was written by a newer
  /// schema, or (for writing) holds damage: nothing was changed then.
  explicit Journal(const std::string& path, JournalSync sync = JournalSync::Full,
                   JournalAccess access = JournalAccess::Write);
  ~Journal();
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;

  /// Writes @p update as one transaction; when it returns, the update is durable. Its
  /// number must follow the last one. Throws std::runtime_error when the write fails (the
  /// journal is then unchanged).
  void append(const FactUpdate& update, const SceneRecord& scene = {});
  /// The perception recorded with the updates, oldest first: every step since the journal
  /// began (compaction folds facts, never these). Throws InputError naming the file for a
  /// record that fails its checksum.
  std::vector<RecordedStep> recordedPerception() const;
  /// Each belief as the last update that changed it left it (those gone left out), in the
  /// order they were written. Throws InputError naming the file for a record that fails its
  /// checksum.
  std::vector<SceneRecord::Belief> recordedBeliefs() const;
  /// Records that every update up to @p number reached the subscribers; written with the next
  /// append, in its transaction (no extra commit).
  void markDelivered(std::uint64_t number) { delivered_ = number; }

  /// Folds every update so far into a snapshot of @p state (the knowledge base after the
  /// last update, as KnowledgeBase-style changes: see JournalSnapshot::state) and removes
  /// them and the previous snapshot from the file, in one transaction: afterwards the file
  /// holds the snapshot alone. Every update must have been delivered (markDelivered()). The
  /// updates held in memory stay. Throws std::runtime_error when the write fails (the
  /// journal is then unchanged).
  void compact(std::vector<FactChange> state, std::optional<double> history_kept_from);
  /// The file's snapshot: as read at open, then as the last compact() wrote it. Its `state`
  /// is held only until the first append or compact() (the engine restores from it at open).
  const JournalSnapshot& snapshot() const { return snapshot_; }
  /// Updates appended after the snapshot (or since the start when there is none).
  std::uint64_t updatesSinceSnapshot() const { return lastUpdate() - snapshot_.through; }

  /// The updates held in memory, oldest first: every one recovered at open (those after the
  /// snapshot) and appended since, up to the last keepInMemory() after the first append.
  const std::vector<FactUpdate>& updates() const { return updates_; }
  /// Holds at most @p count appended updates in memory (the oldest go; 0: all). Default: all.
  void keepInMemory(std::size_t count) { keep_in_memory_ = count; }
  /// Number of the oldest update held in memory (lastUpdate() + 1 when none is).
  std::uint64_t firstInMemory() const { return updates_.empty() ? lastUpdate() + 1 : updates_.front().number; }
  /// Number of the last update with changes among those no longer held in memory (0: none).
  std::uint64_t lastChangeBeforeMemory() const { return last_change_dropped_; }
  /// The snapshot's state, then every change of the updates held in memory, oldest first:
  /// at open, all that is needed to rebuild the knowledge base.
  std::vector<FactChange> changes() const;
  const JournalRecovery& recovery() const { return recovery_; }
  const std::string& path() const { return path_; }
  /// Number of the last update (0 for an empty journal).
  std::uint64_t lastUpdate() const {
    return updates_.empty() ? snapshot_.through : updates_.back().number;  // trimming keeps the last
  }
  /// Scene time of the last update (0 for an empty journal).
  double lastTime() const { return updates_.empty() ? snapshot_.time : updates_.back().time; }
  /// Sequence number of the last change (0 for none).
  std::uint64_t lastSeq() const { return last_seq_; }

  /// The operator's way back to a known state: removes from the file at @p path every update
  /// after number @p keep_through, in one transaction, keeping every update up to it as it
  /// was committed. Returns how many were removed. Throws InputError naming the file when it
  /// is not a sound journal (nothing changed then), or when @p keep_through lies inside its
  /// snapshot (updates folded into it cannot be taken apart). Not while a host has the file
  /// open.
  static std::uint64_t truncateAfter(const std::string& path, std::uint64_t keep_through);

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
  std::uint64_t last_change_dropped_ = 0;
  std::uint64_t last_change_ = 0;  // the last update with changes, held or not
  JournalSnapshot snapshot_;
  std::size_t keep_in_memory_ = 0;
  std::uint64_t delivered_ = 0;
  std::uint64_t written_delivered_ = 0;  // the value the file holds
  JournalAccess access_ = JournalAccess::Write;

  bool scene_tables_ = false;  // the perception and belief tables exist (created at the first record)
  bool hasSceneTables() const;

  void recover();
  // Reads the snapshot, if the file has one; "" or what is wrong with it.
  std::string recoverSnapshot();
};

}  // namespace vantage

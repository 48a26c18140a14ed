#pragma once
// Publication: each knowledge-base update numbered, made durable in the journal (when there
// is one), then delivered to the subscribers. After a restart, updates the previous run
// committed but may not have delivered are delivered again, marked `replayed`; a run that
// replays its journal from the start (Resume::Replay) checks each update against the one the
// journal holds instead of computing it anew.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "knowledge/knowledge_base.hpp"
#include "knowledge/subscriptions.hpp"
#include "vantage/journal.hpp"

namespace vantage::core {

class Publication {
 public:
  /// What a restart does with the journal's updates: go on after them, or replay them from
  /// the start (each checked against the journal).
  enum class Resume { Continue, Replay };

  Publication(KnowledgeBase& kb, Subscriptions& subscriptions, std::vector<std::string>& notices)
      : kb_(kb), subscriptions_(subscriptions), notices_(notices) {}

  /// Writes every update to @p journal (opened and recovered: it held @p recovered updates),
  /// folding it into a snapshot as @p retention says. With Resume::Continue, numbering goes
  /// on after the recovered updates.
  void attach(Journal& journal, Resume resume, std::uint64_t recovered, const HistoryRetention& retention);

  /// The number of the last update.
  std::uint64_t count() const { return count_; }

  /// The next update, at scene time @p time: its changes are @p compute's (the knowledge
  /// base's), journaled with @p record's scene record (called only with a
  /// journal), then delivered. While a replaying run
  /// is within the recovered updates, neither is called for their result: @p record only to
  /// take what it would record, and the journal's update is delivered again if the previous
  /// run had not. Throws InputError when a replayed update is not the journal's.
  /// @p staging: what a budgeted update says of the relations it evaluated and those pending
  /// (FactUpdate::relations, pending, catches_up).
  std::vector<FactChange> next(double time, const std::string& tag, const std::function<std::vector<FactChange>()>& compute,
                               const std::function<SceneRecord()>& record, const FactUpdate* staging = nullptr);

 private:
  void replayJournaled(std::uint64_t number, double time, const std::string& tag);
  void redeliverRecovered();
  void compact();

  KnowledgeBase& kb_;
  Subscriptions& subscriptions_;
  std::vector<std::string>& notices_;
  Journal* journal_ = nullptr;
  Resume resume_ = Resume::Continue;
  HistoryRetention retention_;
  std::uint64_t count_ = 0;
  std::uint64_t recovered_ = 0;    // updates the journal held at start
  bool redeliver_pending_ = false;  // recovered updates not known to have reached the subscribers
  bool compaction_failing_ = false;
};

}  // namespace vantage::core

#include "knowledge/publication.hpp"

#include <sstream>

#include "vantage/error.hpp"

namespace vantage::core {

void Publication::attach(Journal& journal, Resume resume, std::uint64_t recovered,
                         const HistoryRetention& retention) {
  journal_ = &journal;
  resume_ = resume;
  recovered_ = recovered;
  retention_ = retention;
  if (resume == Resume::Continue) count_ = recovered;
  redeliver_pending_ = recovered > 0 && journal.recovery().delivered < recovered;
}

std::vector<FactChange> Publication::next(double time, const std::string& tag,
                                          const std::function<std::vector<FactChange>()>& compute,
                                          const std::function<SceneRecord()>& record, const FactUpdate* staging) {
  const std::uint64_t number = ++count_;
  if (journal_ && resume_ == Resume::Replay && number <= recovered_) {
    record();  // the journal holds this update's records already
    replayJournaled(number, time, tag);
    return {};
  }
  if (journal_ && resume_ == Resume::Continue && redeliver_pending_) redeliverRecovered();
  FactUpdate u;
  u.number = number;
  u.time = time;
  u.tag = tag;
  if (staging) {
    u.relations = staging->relations;
    u.pending = staging->pending;
    u.catches_up = staging->catches_up;
  }
  u.changes = compute();
  if (journal_) {
    journal_->append(u, record());  // durable before anyone hears of it
    u.first_seq = journal_->updates().back().first_seq;
  }
  subscriptions_.deliver(u);
  if (journal_) {
    journal_->markDelivered(u.number);
    compact();
  }
  return std::move(u.changes);
}

void Publication::replayJournaled(std::uint64_t number, double time, const std::string& tag) {
  // Folded into the snapshot: delivered, and its tag no longer kept.
  if (number < journal_->firstInMemory()) return;
  const FactUpdate& then = journal_->updates()[number - journal_->firstInMemory()];  // not trimmed before the first append
  if (then.tag != tag || then.time != time) {
    std::ostringstream msg;
    msg << "update " << number << " is '" << then.tag << "' at t=" << then.time << " in the journal but '" << tag
        << "' at t=" << time << " here: the journal was written by another run";
    throw InputError(journal_->path(), 0, msg.str());
  }
  // Committed by the previous run, perhaps never delivered: delivered again, marked.
  if (number > journal_->recovery().delivered) {
    FactUpdate again = then;
    again.replayed = true;
    subscriptions_.deliver(again);
    journal_->markDelivered(number);
  }
}

void Publication::redeliverRecovered() {
  redeliver_pending_ = false;
  for (const FactUpdate& then : journal_->updates()) {
    if (then.number <= journal_->recovery().delivered || then.number > recovered_) continue;
    FactUpdate again = then;
    again.replayed = true;
    subscriptions_.deliver(again);
    journal_->markDelivered(then.number);
  }
}

void Publication::compact() {
  if (retention_.snapshot_every == 0 || journal_->updatesSinceSnapshot() < retention_.snapshot_every) return;
  try {
    journal_->compact(kb_.state(), kb_.historyKeptFrom());
    compaction_failing_ = false;
  } catch (const std::exception& e) {
    // The updates stay in the file (the transaction rolled back): nothing is lost, the file
    // is only larger. Tried again at the next update; said once.
    if (!compaction_failing_)
      notices_.push_back(std::string("journal ") + journal_->path() + ": compaction failed (tried again at each update): " +
                         e.what());
    compaction_failing_ = true;
  }
}

}  // namespace vantage::core

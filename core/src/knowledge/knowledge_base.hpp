#pragma once
// The embedded knowledge base: one model per agent, facts as deltas, forward-chained rules
// with truth maintenance (a derived fact holds exactly while a derivation of it does). A
// change is maintained incrementally (delete and re-derive); new models and reconciles are
// closed from scratch.

#include <deque>
#include <functional>
#include <optional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "scheduling/changes.hpp"
#include "vantage/knowledge.hpp"

namespace vantage::core {

class KnowledgeBase {
 public:
  explicit KnowledgeBase(std::vector<Rule> rules) : rules_(std::move(rules)) {}

  // Applies what the relations stated, and brings the set of models to @p agents. Returns
  // the changes of every model: removals first, then additions, each sorted.
  std::vector<FactChange> apply(const std::vector<BaseChange>& changes, const std::vector<std::string>& agents,
                                double time);

  // Decides which restored facts survive a reconcile: (model, subject, predicate, object,
  // source relation).
  using KeepRestored = std::function<bool(const std::string&, const std::string&, const std::string&,
                                          const std::string&, const std::string&)>;

  // After restore(): makes @p stated (everything the relations state now) the facts the
  // relations hold, keeping the restored ones @p keep accepts unless a stated fact has the
  // same model, subject and predicate. Returns the changes against the restored models.
  std::vector<FactChange> reconcile(const std::vector<BaseChange>& stated, const KeepRestored& keep,
                                    const std::vector<std::string>& agents, double time);

  // Rebuilds the models and their history from a journal of changes, oldest first (a
  // snapshot's state() then the updates after it). @p history_kept_from: from when the
  // history they hold is complete, when retention had dropped some before the snapshot.
  void restore(const std::vector<FactChange>& journal, std::optional<double> history_kept_from = std::nullopt);
  // The models and the history kept, as the changes restore() rebuilds them from: each
  // period of a fact an addition at its start and, when it ended, a removal at its end;
  // by time, removals before additions at the same time.
  std::vector<FactChange> state() const;

  // Asserts facts that no relation computes (imported knowledge), attributed to @p source.
  std::vector<FactChange> assertFacts(const std::vector<FactRecord>& facts, const std::string& source,
                                      const std::vector<std::string>& agents, double time);

  std::vector<std::string> models() const;
  bool hasModel(const std::string& model) const { return visible_.count(model) != 0; }
  std::vector<FactRecord> facts(const std::string& model) const;
  const std::vector<Rule>& rules() const { return rules_; }

  // The facts of @p model that held at time @p t (after the update at @p t).
  std::vector<FactRecord> factsAt(const std::string& model, double t) const;
  // Every period in which a fact matching @p pattern held in @p model, by start time.
  std::vector<FactInterval> history(const std::string& model, const TriplePattern& pattern) const;
  // Models that have any history (including agents that are gone).
  std::vector<std::string> historyModels() const;
  // Bounds the history (ended periods); applied after every update and restore.
  void setRetention(const HistoryRetention& retention) { retention_ = retention; }
  // The scene time from which factsAt() is complete: empty while nothing was dropped.
  std::optional<double> historyKeptFrom() const { return kept_from_; }
  // Ended periods held, over every model.
  std::size_t endedPeriods() const { return ended_.size(); }

 private:
  using Triple = std::array<std::string, 3>;
  struct Base {
    std::string relation;
    sdk::Measurement measurement;
    double since = 0.0;
    double measured_at = 0.0;  // of the measurement
  };
  using Visible = std::map<Triple, FactRecord>;

  // A change of a fact no rule reads or derives, to apply without re-closing (model, triple).
  using Direct = std::pair<std::string, Triple>;
  // A model's facts that rules read or derive, by predicate: what rule bodies are matched
  // against while maintaining it.
  using RuleFacts = std::map<std::string, std::set<Triple>>;
  // Rule-read base facts that changed, by store ("" = every model).
  using Changed = std::map<std::string, std::set<Triple>>;
  // How a fact was derived: the rule and its premises.
  struct Derivation {
    std::string rule;
    std::vector<std::string> premises;
  };

  Visible closure(const std::string& model, const Visible& previous, double time) const;
  // Re-closes the touched models (and new ones) over the facts rules use, and applies the
  // direct changes to the others; with @p resync_inert, every model's other facts are made
  // those of the statements again.
  std::vector<FactChange> recompute(const std::set<std::string>& touched, const std::vector<std::string>& agents,
                                    double time, const std::vector<Direct>& direct, bool resync_inert,
                                    const Changed* changed = nullptr);
  // Brings the closure of an existing model up to date with the rule-read base facts in
  // @p changed: derivations that used a fact that went are deleted, those with another
  // derivation re-derived, and new facts propagated (semi-naive).
  void maintain(const std::string& model, const std::set<Triple>& changed, double time,
                std::vector<FactChange>& removes, std::vector<FactChange>& adds);
  RuleFacts& ruleFactsOf(const std::string& model);
  // The base record of @p t in @p model (its own statement before the shared one), or null.
  const Base* baseOf(const std::string& model, const Triple& t) const;
  // Calls @p found(head, premises) for each way @p rule derives a head from @p facts: with
  // @p fixed >= 0, body pattern @p fixed matched to @p seed and the others to @p facts; with
  // @p fixed = -1, the head matched to @p seed and every body pattern to @p facts. @p found
  // returns false to stop; so does the call then.
  bool derivations(const Rule& rule, const std::string& model, int fixed, const Triple& seed, const RuleFacts& facts,
                   const std::function<bool(const Triple&, const std::vector<std::string>&)>& found) const;
  void syncInert(const std::string& model, double time, std::vector<FactChange>& removes,
                 std::vector<FactChange>& adds);
  bool inertByRules(const std::string& predicate) const;
  void applyDirect(const std::string& model, const std::vector<Direct>& direct, double time,
                   std::vector<FactChange>& removes, std::vector<FactChange>& adds);
  bool inert(const std::string& predicate) const;
  void record(const std::vector<FactChange>& changes);
  // Drops the ended periods retention_ no longer keeps, oldest first.
  void prune();

  std::vector<Rule> rules_;
  mutable std::map<std::string, bool> inert_;  // by predicate
  std::map<std::string, std::map<Triple, Base>> base_;  // "" = every agent's model
  std::map<std::string, Visible> visible_;
  std::map<std::string, RuleFacts> rule_facts_;  // by model, built on first use
  std::map<std::string, std::map<Triple, std::deque<FactInterval>>> history_;
  // Ended periods in the order they ended (model, fact, end): per fact, that is the order
  // of its periods, so the front here is the front of its fact's periods.
  struct Ended {
    std::string model;
    Triple triple;
    double to;
  };
  std::deque<Ended> ended_;
  HistoryRetention retention_;
  std::optional<double> kept_from_;
  double latest_time_ = 0.0;
};

}  // namespace vantage::core

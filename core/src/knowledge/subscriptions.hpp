#pragma once
// Subscriptions: who hears of each knowledge-base update (its changes one by one, the whole
// update, or the answers of a query as they start and stop holding). A query's answers are
// kept per model and brought up to date from the update's changes: an answer that grounds a
// removed fact goes, and an added fact is joined with the rest of the query (a one-pattern
// query needs nothing else; a join reads the model's facts, once per update).

#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "knowledge/knowledge_base.hpp"
#include "vantage/journal.hpp"
#include "vantage/knowledge.hpp"

namespace vantage::core {

class Subscriptions {
 public:
  explicit Subscriptions(const KnowledgeBase& kb) : kb_(kb) {}

  /// Each change of each update, in order.
  int onChange(std::function<void(const FactChange&)> callback);
  /// Each update, whole.
  int onUpdate(std::function<void(const FactUpdate&)> callback);
  /// The answers of @p query in @p model ("" for every model) as they start and stop holding,
  /// from now on (the answers that hold now are the starting point, not announced).
  int onQuery(Query query, std::string model, std::function<void(const AnswerChange&)> callback);
  /// Ends a subscription of any kind; an unknown id is ignored.
  void remove(int id);

  /// Tells every subscriber of @p update: changes first, then query answers, then the update.
  void deliver(const FactUpdate& update);

  /// What went wrong while delivering (a subscription grown beyond the query limits), once
  /// per subscription and model, appended to @p notices.
  void setNotices(std::vector<std::string>* notices) { notices_ = notices; }

 private:
  struct QuerySubscription {
    Query query;
    std::string model;
    std::function<void(const AnswerChange&)> callback;
    std::map<std::string, std::set<QueryAnswer>> answers;  // per model, as last announced
    std::set<std::string> over_limits;                     // models whose answers exceeded the limits
  };
  // @p facts: the model's facts, read into it the first time they are needed.
  void refresh(int id, QuerySubscription& sub, const std::string& model, const std::vector<const FactChange*>& changes,
               double time, std::optional<std::vector<FactRecord>>& facts);

  const KnowledgeBase& kb_;
  std::vector<std::string>* notices_ = nullptr;
  int next_id_ = 1;
  std::map<int, std::function<void(const FactChange&)>> changes_;
  std::map<int, std::function<void(const FactUpdate&)>> updates_;
  std::map<int, QuerySubscription> queries_;
};

}  // namespace vantage::core

#include "knowledge/subscriptions.hpp"

#include <algorithm>
#include <array>
#include <optional>

#include "knowledge/patterns.hpp"
#include "vantage/error.hpp"

namespace vantage::core {
namespace {

using Triple = std::array<std::string, 3>;
Triple tripleOf(const FactRecord& f) { return {f.subject, f.predicate, f.object}; }

// Binds @p pattern's variables to @p t's terms, consistently with @p bindings; false when the
// pattern does not match.
bool unify(const TriplePattern& pattern, const Triple& t, Bindings& bindings) {
  std::vector<std::string> bound;
  return core::unify(pattern, t, bindings, bound);
}

// @p pattern with the variables @p bindings gives replaced by their values.
TriplePattern substitute(TriplePattern pattern, const Bindings& bindings) {
  for (auto& term : pattern)
    if (isVariable(term))
      if (auto it = bindings.find(term); it != bindings.end()) term = it->second;
  return pattern;
}

}  // namespace

int Subscriptions::onChange(std::function<void(const FactChange&)> callback) {
  changes_[next_id_] = std::move(callback);
  return next_id_++;
}

int Subscriptions::onUpdate(std::function<void(const FactUpdate&)> callback) {
  updates_[next_id_] = std::move(callback);
  return next_id_++;
}

int Subscriptions::onQuery(Query query, std::string model, std::function<void(const AnswerChange&)> callback) {
  QuerySubscription sub{std::move(query), std::move(model), std::move(callback), {}, {}};
  for (const auto& m : kb_.models())
    if (sub.model.empty() || sub.model == m) {
      auto answers = matchQuery(sub.query, m, kb_.facts(m));
      sub.answers[m] = {std::make_move_iterator(answers.begin()), std::make_move_iterator(answers.end())};
    }
  queries_.emplace(next_id_, std::move(sub));
  return next_id_++;
}

void Subscriptions::remove(int id) {
  changes_.erase(id);
  updates_.erase(id);
  queries_.erase(id);
}

void Subscriptions::deliver(const FactUpdate& update) {
  for (const auto& c : update.changes)
    for (const auto& [id, callback] : changes_) callback(c);
  if (!queries_.empty() && !update.changes.empty()) {
    std::map<std::string, std::vector<const FactChange*>> by_model;
    for (const auto& c : update.changes) by_model[c.fact.model].push_back(&c);
    // A model's facts, read from the knowledge base at most once per update, when a join needs them.
    std::map<std::string, std::optional<std::vector<FactRecord>>> facts;
    for (auto& [id, sub] : queries_)
      for (const auto& [model, changes] : by_model)
        if (sub.model.empty() || sub.model == model) refresh(id, sub, model, changes, update.time, facts[model]);
  }
  for (const auto& [id, callback] : updates_) callback(update);
}

void Subscriptions::refresh(int id, QuerySubscription& sub, const std::string& model,
                            const std::vector<const FactChange*>& changes, double time,
                            std::optional<std::vector<FactRecord>>& facts) {
  // What the update did to each fact in the end: a fact removed and added again in one update
  // (or the reverse) did nothing an answer can see.
  std::map<Triple, std::pair<FactChange::Op, const FactChange*>> first_last;
  for (const FactChange* c : changes) {
    auto [it, fresh] = first_last.try_emplace(tripleOf(c->fact), c->op, c);
    if (!fresh) it->second.second = c;
  }
  std::set<Triple> removed;
  std::vector<const FactRecord*> added;
  for (const auto& [triple, ends] : first_last) {
    if (ends.first != ends.second->op) continue;
    if (ends.first == FactChange::Op::Remove) removed.insert(triple);
    else added.push_back(&ends.second->fact);
  }
  Bindings self;
  if (!model.empty()) self[kSelf] = model;
  auto relevant = [&](const Triple& t) {
    return std::any_of(sub.query.begin(), sub.query.end(), [&](const TriplePattern& p) {
      Bindings b = self;
      return unify(p, t, b);
    });
  };
  const bool any = std::any_of(removed.begin(), removed.end(), relevant) ||
                   std::any_of(added.begin(), added.end(), [&](const FactRecord* f) { return relevant(tripleOf(*f)); });
  if (!any) return;

  std::set<QueryAnswer>& answers = sub.answers[model];
  std::vector<QueryAnswer> gone, came;
  try {
    if (sub.over_limits.count(model)) {
      // Its answers were not kept: matched again whole.
      if (!facts) facts = kb_.facts(model);
      auto now = matchQuery(sub.query, model, *facts);
      std::set<QueryAnswer> fresh(std::make_move_iterator(now.begin()), std::make_move_iterator(now.end()));
      std::set_difference(answers.begin(), answers.end(), fresh.begin(), fresh.end(), std::back_inserter(gone));
      std::set_difference(fresh.begin(), fresh.end(), answers.begin(), answers.end(), std::back_inserter(came));
      sub.over_limits.erase(model);
      answers = std::move(fresh);
    } else {
      for (const auto& a : answers)
        if (std::any_of(a.facts.begin(), a.facts.end(), [&](const FactRecord& f) { return removed.count(tripleOf(f)) != 0; }))
          gone.push_back(a);
      // Every new answer grounds an added fact in one of its patterns: each added fact in each
      // pattern it matches, joined with the rest of the query over the model's facts (read only
      // when the query has more than one pattern, and once per update for every subscription).
      std::set<QueryAnswer> found;
      for (const FactRecord* f : added)
        for (std::size_t i = 0; i < sub.query.size(); ++i) {
          Bindings b = self;
          if (!unify(sub.query[i], tripleOf(*f), b)) continue;
          if (sub.query.size() == 1) {
            QueryAnswer a{model, b, {*f}};
            a.bindings.erase(kSelf);
            found.insert(std::move(a));
            continue;
          }
          Query rest;
          for (std::size_t k = 0; k < sub.query.size(); ++k)
            if (k != i) rest.push_back(substitute(sub.query[k], b));
          if (!facts) facts = kb_.facts(model);
          for (auto& partial : matchQuery(rest, model, *facts)) {
            QueryAnswer a{model, b, std::move(partial.facts)};
            a.bindings.insert(partial.bindings.begin(), partial.bindings.end());
            a.bindings.erase(kSelf);
            a.facts.insert(a.facts.begin() + static_cast<std::ptrdiff_t>(i), *f);
            found.insert(std::move(a));
          }
        }
      for (auto& a : found)
        if (!answers.count(a)) came.push_back(a);
      const QueryLimits limits;
      if (answers.size() - gone.size() + came.size() > limits.max_answers)
        throw UsageError("query", "the query has more than " + std::to_string(limits.max_answers) + " answers in model '" +
                                      model + "'");
      for (const auto& a : gone) answers.erase(a);
      answers.insert(came.begin(), came.end());
    }
  } catch (const UsageError& e) {
    // Grown beyond its limits: its answers stay as last announced until they fit again.
    if (sub.over_limits.insert(model).second && notices_)
      notices_->push_back("subscription " + std::to_string(id) + ": " + e.message() + "; its answers are no longer updated");
    return;
  }
  std::sort(gone.begin(), gone.end());
  for (auto& a : gone) sub.callback({FactChange::Op::Remove, std::move(a), time});
  for (auto& a : came) sub.callback({FactChange::Op::Add, std::move(a), time});
}

}  // namespace vantage::core

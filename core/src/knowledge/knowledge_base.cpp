#include "knowledge/knowledge_base.hpp"

#include "knowledge/patterns.hpp"
#include "vantage/error.hpp"

#include <algorithm>
#include <chrono>
#include <functional>
#include <set>
#include <tuple>
#include <sstream>
#include <stdexcept>

namespace vantage::core {

KnowledgeBase::Visible KnowledgeBase::closure(const std::string& model, const Visible& previous,
                                              double time) const {
  // Only facts some rule reads or derives take part; the others are kept apart (applyDirect).
  Visible out;
  std::map<std::string, std::vector<const Triple*>> by_predicate;
  auto addBase = [&](const std::map<Triple, Base>& facts) {
    for (const auto& [t, b] : facts) {
      if (inert(t[1])) continue;
      FactRecord r{model, t[0], t[1], t[2], false, b.relation, {}, b.measurement, b.since, b.measured_at};
      auto [it, fresh] = out.insert_or_assign(t, std::move(r));
      if (fresh) by_predicate[t[1]].push_back(&it->first);
    }
  };
  if (auto it = base_.find(""); it != base_.end()) addBase(it->second);
  if (auto it = base_.find(model); it != base_.end()) addBase(it->second);

  // Forward chaining to a fixpoint. Heads use only body variables, ?self and constants, so
  // the set of derivable facts is finite and cycles of rules terminate.
  bool grew = true;
  while (grew) {
    grew = false;
    std::vector<std::pair<Triple, FactRecord>> derived;
    for (const auto& rule : rules_) {
      Bindings binding{{"?self", model}};
      std::vector<std::string> premises;
      std::function<void(std::size_t)> match = [&](std::size_t i) {
        if (i == rule.body.size()) {
          Triple head;
          for (int k = 0; k < 3; ++k) head[k] = isVariable(rule.head[k]) ? binding.at(rule.head[k]) : rule.head[k];
          if (out.count(head)) return;
          FactRecord r{model, head[0], head[1], head[2], true, rule.name, premises, {}, time, time};
          if (auto p = previous.find(head); p != previous.end() && p->second.inferred) r.since = p->second.since;
          derived.emplace_back(head, std::move(r));
          return;
        }
        const auto& pattern = rule.body[i];
        auto scan = [&](const std::vector<const Triple*>& candidates) {
          for (const Triple* t : candidates) {
            std::vector<std::string> bound_here;
            if (unify(pattern, *t, binding, bound_here)) {
              premises.push_back((*t)[0] + " " + (*t)[1] + " " + (*t)[2]);
              match(i + 1);
              premises.pop_back();
            }
            for (const auto& v : bound_here) binding.erase(v);
          }
        };
        forCandidates(by_predicate, pattern[1], binding, scan);
      };
      match(0);
    }
    for (auto& [t, r] : derived) {
      auto [it, fresh] = out.emplace(t, std::move(r));
      if (fresh) {
        by_predicate[t[1]].push_back(&it->first);
        grew = true;
      }
    }
  }
  return out;
}

bool KnowledgeBase::inert(const std::string& predicate) const {
  if (auto it = inert_.find(predicate); it != inert_.end()) return it->second;
  return inert_[predicate] = inertByRules(predicate);
}

bool KnowledgeBase::inertByRules(const std::string& predicate) const {
  auto reads = [&](const TriplePattern& p) { return isVariable(p[1]) || p[1] == predicate; };
  for (const auto& rule : rules_) {
    if (reads(rule.head)) return false;
    if (std::any_of(rule.body.begin(), rule.body.end(), reads)) return false;
  }
  return true;
}

std::vector<FactChange> KnowledgeBase::apply(const std::vector<BaseChange>& changes,
                                             const std::vector<std::string>& agents, double time) {
  std::set<std::string> touched;
  std::vector<Direct> direct;
  Changed changed;
  for (const auto& c : changes) {
    const Triple t{c.fact.subject, c.fact.predicate, c.fact.object};
    auto& store = base_[c.fact.model];
    switch (c.op) {
      case BaseChange::Op::Add: store[t] = Base{c.relation, c.fact.measurement, time, time}; break;
      case BaseChange::Op::Update:
        if (auto it = store.find(t); it != store.end()) {
          it->second.measurement = c.fact.measurement;
          it->second.measured_at = time;
        }
        break;
      case BaseChange::Op::Remove: store.erase(t); break;
    }
    // A fact no rule reads or derives can neither support a derivation nor be one: it goes
    // straight into the models, and so does a new measurement of a fact that still holds.
    // Any other change re-closes its model.
    if (c.op == BaseChange::Op::Update || inert(c.fact.predicate)) {
      direct.push_back({c.fact.model, t});
    } else {
      touched.insert(c.fact.model);
      changed[c.fact.model].insert(t);
    }
  }
  return recompute(touched, agents, time, direct, false, &changed);
}

std::vector<FactChange> KnowledgeBase::recompute(const std::set<std::string>& touched,
                                                 const std::vector<std::string>& agents, double time,
                                                 const std::vector<Direct>& direct, bool resync_inert,
                                                 const Changed* changed) {
  const std::set<std::string> wanted(agents.begin(), agents.end());
  std::vector<FactChange> removes, adds;
  // Models of agents that are gone: everything in them goes.
  for (auto it = visible_.begin(); it != visible_.end();) {
    if (wanted.count(it->first)) {
      ++it;
      continue;
    }
    for (const auto& [t, r] : it->second) removes.push_back({FactChange::Op::Remove, r, time});
    base_.erase(it->first);
    rule_facts_.erase(it->first);
    it = visible_.erase(it);
  }
  for (const auto& model : wanted) {
    const bool is_new = visible_.count(model) == 0;
    if (!is_new && !resync_inert && !touched.count(model) && !touched.count("")) {
      applyDirect(model, direct, time, removes, adds);
      continue;
    }
    if (!is_new && !resync_inert && changed) {
      std::set<Triple> mine;
      for (const std::string& store : {std::string(), model})
        if (auto c = changed->find(store); c != changed->end()) mine.insert(c->second.begin(), c->second.end());
      maintain(model, mine, time, removes, adds);
      applyDirect(model, direct, time, removes, adds);
      continue;
    }
    rule_facts_.erase(model);  // rebuilt from the new closure when next needed
    Visible& old = visible_[model];
    Visible now = closure(model, old, time);
    for (auto it = old.begin(); it != old.end();) {
      if (inert(it->first[1]) || now.count(it->first)) {
        ++it;
        continue;
      }
      removes.push_back({FactChange::Op::Remove, it->second, time});
      it = old.erase(it);
    }
    for (auto& [t, r] : now) {
      auto o = old.find(t);
      if (o == old.end()) {
        adds.push_back({FactChange::Op::Add, r, time});
        old.emplace(t, std::move(r));
      } else {
        if (o->second.inferred == r.inferred) r.since = o->second.since;  // still holds: it has held since then
        o->second = std::move(r);
      }
    }
    if (is_new || resync_inert) syncInert(model, time, removes, adds);
    else applyDirect(model, direct, time, removes, adds);
  }
  auto byFact = [](const FactChange& a, const FactChange& b) { return a.fact < b.fact; };
  std::sort(removes.begin(), removes.end(), byFact);
  std::sort(adds.begin(), adds.end(), byFact);
  removes.insert(removes.end(), std::make_move_iterator(adds.begin()), std::make_move_iterator(adds.end()));
  record(removes);
  return removes;
}

KnowledgeBase::RuleFacts& KnowledgeBase::ruleFactsOf(const std::string& model) {
  auto [it, fresh] = rule_facts_.try_emplace(model);
  if (fresh)
    for (const auto& [t, r] : visible_[model])
      if (!inert(t[1])) it->second[t[1]].insert(t);
  return it->second;
}

const KnowledgeBase::Base* KnowledgeBase::baseOf(const std::string& model, const Triple& t) const {
  for (const std::string& store : {model, std::string()})
    if (auto s = base_.find(store); s != base_.end())
      if (auto b = s->second.find(t); b != s->second.end()) return &b->second;
  return nullptr;
}

bool KnowledgeBase::derivations(const Rule& rule, const std::string& model, int fixed, const Triple& seed,
                                const RuleFacts& facts,
                                const std::function<bool(const Triple&, const std::vector<std::string>&)>& found) const {
  Bindings binding{{kSelf, model}};
  std::vector<std::string> bound_here;
  std::vector<std::string> premises(rule.body.size());
  auto text = [](const Triple& t) { return t[0] + " " + t[1] + " " + t[2]; };
  if (fixed >= 0) {
    if (!unify(rule.body[static_cast<std::size_t>(fixed)], seed, binding, bound_here)) return true;
    premises[static_cast<std::size_t>(fixed)] = text(seed);
  } else if (!unify(rule.head, seed, binding, bound_here)) {
    return true;
  }
  bool go_on = true;
  std::function<void(std::size_t)> match = [&](std::size_t i) {
    if (!go_on) return;
    if (i == rule.body.size()) {
      Triple head;
      for (int k = 0; k < 3; ++k) head[k] = isVariable(rule.head[k]) ? binding.at(rule.head[k]) : rule.head[k];
      go_on = found(head, premises);
      return;
    }
    if (static_cast<int>(i) == fixed) return match(i + 1);
    const auto& pattern = rule.body[i];
    auto scan = [&](const std::set<Triple>& candidates) {
      for (const Triple& t : candidates) {
        if (!go_on) return;
        std::vector<std::string> bound;
        if (unify(pattern, t, binding, bound)) {
          premises[i] = text(t);
          match(i + 1);
        }
        for (const auto& v : bound) binding.erase(v);
      }
    };
    forCandidates(facts, pattern[1], binding, scan);
  };
  match(0);
  return go_on;
}

void KnowledgeBase::maintain(const std::string& model, const std::set<Triple>& changed, double time,
                             std::vector<FactChange>& removes, std::vector<FactChange>& adds) {
  Visible& visible = visible_[model];
  RuleFacts& facts = ruleFactsOf(model);
  auto has = [&](const Triple& t) {
    auto p = facts.find(t[1]);
    return p != facts.end() && p->second.count(t) != 0;
  };
  // The base facts that went, came, or are stated anew (model or shared store).
  std::vector<Triple> gone, came;
  for (const auto& t : changed) {
    auto v = visible.find(t);
    const bool was_base = v != visible.end() && !v->second.inferred;
    const Base* base = baseOf(model, t);
    if (was_base && !base) gone.push_back(t);
    else if (base && !was_base) came.push_back(t);
    else if (base) v->second.source = base->relation, v->second.measurement = base->measurement;
  }

  // Every derived fact with a derivation through one that went may go: over-delete them...
  std::set<Triple> doomed(gone.begin(), gone.end());
  for (std::vector<Triple> frontier = gone; !frontier.empty();) {
    std::vector<Triple> next;
    for (const auto& f : frontier)
      for (const auto& rule : rules_)
        for (std::size_t i = 0; i < rule.body.size(); ++i)
          derivations(rule, model, static_cast<int>(i), f, facts, [&](const Triple& head, const std::vector<std::string>&) {
            auto v = visible.find(head);
            if (v != visible.end() && v->second.inferred && doomed.insert(head).second) next.push_back(head);
            return true;
          });
    frontier = std::move(next);
  }
  for (const auto& t : doomed) facts[t[1]].erase(t);
  // ...then put back those another derivation from what remains still gives.
  std::map<Triple, Derivation> derived;
  std::vector<Triple> frontier;
  for (const auto& t : doomed) {
    if (baseOf(model, t)) continue;  // stated again: among the new facts
    for (const auto& rule : rules_) {
      const bool searching = derivations(rule, model, -1, t, facts, [&](const Triple& head, const std::vector<std::string>& premises) {
        if (head != t) return true;
        derived[t] = {rule.name, premises};
        return false;
      });
      if (!searching) {
        facts[t[1]].insert(t);
        frontier.push_back(t);
        break;
      }
    }
  }
  // New facts, and what they derive (semi-naive: each round joins only the last round's).
  for (const auto& t : came)
    if (facts[t[1]].insert(t).second) frontier.push_back(t);
  while (!frontier.empty()) {
    std::vector<std::pair<Triple, Derivation>> heads;
    for (const auto& f : frontier)
      for (const auto& rule : rules_)
        for (std::size_t i = 0; i < rule.body.size(); ++i)
          derivations(rule, model, static_cast<int>(i), f, facts, [&](const Triple& head, const std::vector<std::string>& premises) {
            if (!has(head)) heads.push_back({head, {rule.name, premises}});
            return true;
          });
    frontier.clear();
    for (auto& [head, how] : heads)
      if (facts[head[1]].insert(head).second) {
        derived.emplace(head, std::move(how));
        frontier.push_back(head);
      }
  }

  // The model's records follow: what went is removed, what came added, and a fact that
  // still holds keeps its since time while it is stated, or derived, as before.
  std::set<Triple> affected(doomed.begin(), doomed.end());
  affected.insert(came.begin(), came.end());
  for (const auto& [t, how] : derived) affected.insert(t);
  for (const auto& t : affected) {
    auto v = visible.find(t);
    if (!has(t)) {
      if (v != visible.end()) {
        removes.push_back({FactChange::Op::Remove, v->second, time});
        visible.erase(v);
      }
      continue;
    }
    FactRecord r{model, t[0], t[1], t[2], false, {}, {}, {}, time, time};
    if (const Base* base = baseOf(model, t)) {
      r.source = base->relation, r.measurement = base->measurement, r.since = base->since;
    } else {
      auto how = derived.find(t);
      if (how == derived.end()) continue;  // derived as before, by a derivation that stays
      r.inferred = true, r.source = how->second.rule, r.premises = how->second.premises;
    }
    if (v == visible.end()) {
      adds.push_back({FactChange::Op::Add, r, time});
      visible.emplace(t, std::move(r));
    } else {
      if (v->second.inferred == r.inferred) r.since = v->second.since;
      v->second = std::move(r);
    }
  }
}

void KnowledgeBase::applyDirect(const std::string& model, const std::vector<Direct>& direct, double time,
                                std::vector<FactChange>& removes, std::vector<FactChange>& adds) {
  Visible& visible = visible_[model];
  for (const auto& [from, t] : direct) {
    if (!from.empty() && from != model) continue;
    // The model's own statement of a fact takes precedence over the shared one.
    const Base* base = nullptr;
    for (const std::string& store : {model, std::string()})
      if (!base)
        if (auto s = base_.find(store); s != base_.end())
          if (auto b = s->second.find(t); b != s->second.end()) base = &b->second;
    auto v = visible.find(t);
    if (!base) {
      // A fact rules use leaves through the closure only (here it came as a new measurement).
      if (v != visible.end() && inert(t[1])) {
        removes.push_back({FactChange::Op::Remove, v->second, time});
        visible.erase(v);
      }
    } else if (v == visible.end()) {
      FactRecord r{model, t[0], t[1], t[2], false, base->relation, {}, base->measurement, base->since, base->measured_at};
      adds.push_back({FactChange::Op::Add, r, time});
      visible.emplace(t, std::move(r));
    } else {
      v->second.source = base->relation;
      v->second.measurement = base->measurement;
      v->second.measured_at = base->measured_at;
    }
  }
}

void KnowledgeBase::syncInert(const std::string& model, double time, std::vector<FactChange>& removes,
                              std::vector<FactChange>& adds) {
  std::vector<Direct> all;
  for (const auto& [t, r] : visible_[model])
    if (inert(t[1])) all.push_back({model, t});
  for (const std::string& store : {std::string(), model})
    if (auto s = base_.find(store); s != base_.end())
      for (const auto& [t, b] : s->second)
        if (inert(t[1])) all.push_back({model, t});
  applyDirect(model, all, time, removes, adds);
}

void KnowledgeBase::record(const std::vector<FactChange>& changes) {
  for (const auto& c : changes) {
    const Triple triple{c.fact.subject, c.fact.predicate, c.fact.object};
    auto& facts = history_[c.fact.model];
    auto& periods = facts[triple];
    latest_time_ = std::max(latest_time_, c.time);
    if (c.op == FactChange::Op::Add) {
      periods.push_back({c.fact, c.time, std::nullopt});
    } else if (!periods.empty() && !periods.back().to) {
      // A fact that starts and stops at the same time never held: it leaves no period.
      if (periods.back().from == c.time) {
        periods.pop_back();
      } else {
        periods.back().to = c.time;
        ended_.push_back({c.fact.model, triple, c.time});
      }
    }
    if (periods.empty()) facts.erase(triple);
  }
  prune();
}

void KnowledgeBase::prune() {
  const double cutoff = latest_time_ - retention_.keep_seconds;
  while (!ended_.empty() && (ended_.size() > retention_.keep_periods || ended_.front().to <= cutoff)) {
    const Ended& e = ended_.front();
    auto model = history_.find(e.model);
    if (model != history_.end()) {
      auto fact = model->second.find(e.triple);
      if (fact != model->second.end() && !fact->second.empty() && fact->second.front().to) {
        fact->second.pop_front();
        if (fact->second.empty()) model->second.erase(fact);
      }
      if (model->second.empty()) history_.erase(model);
    }
    // What held at any time before this end is no longer fully known.
    kept_from_ = std::max(kept_from_.value_or(e.to), e.to);
    ended_.pop_front();
  }
}

std::vector<FactChange> KnowledgeBase::reconcile(const std::vector<BaseChange>& stated, const KeepRestored& keep,
                                                 const std::vector<std::string>& agents, double time) {
  std::map<std::string, std::map<Triple, Base>> next;
  std::set<std::tuple<std::string, std::string, std::string>> stated_keys;  // model, subject, predicate
  for (const auto& c : stated) {
    next[c.fact.model][{c.fact.subject, c.fact.predicate, c.fact.object}] = Base{c.relation, c.fact.measurement, time, time};
    stated_keys.insert({c.fact.model, c.fact.subject, c.fact.predicate});
  }
  for (const auto& [model, facts] : base_)
    for (const auto& [t, b] : facts)
      if (!stated_keys.count({model, t[0], t[1]}) && keep(model, t[0], t[1], t[2], b.relation))
        next[model].emplace(t, b);
  base_ = std::move(next);
  std::set<std::string> all;
  for (const auto& kv : visible_) all.insert(kv.first);
  all.insert("");
  return recompute(all, agents, time, {}, true);
}

void KnowledgeBase::restore(const std::vector<FactChange>& journal, std::optional<double> history_kept_from) {
  base_.clear();
  visible_.clear();
  rule_facts_.clear();
  history_.clear();
  ended_.clear();
  kept_from_.reset();
  latest_time_ = 0.0;
  for (const auto& c : journal) {
    const Triple t{c.fact.subject, c.fact.predicate, c.fact.object};
    Visible& model = visible_[c.fact.model];
    if (c.op == FactChange::Op::Add) {
      model[t] = c.fact;
      if (!c.fact.inferred)
        base_[c.fact.model][t] = Base{c.fact.source, c.fact.measurement, c.fact.since, c.fact.measured_at};
    } else {
      model.erase(t);
      if (auto b = base_.find(c.fact.model); b != base_.end()) b->second.erase(t);
    }
  }
  record(journal);
  if (history_kept_from) kept_from_ = std::max(kept_from_.value_or(*history_kept_from), *history_kept_from);
}

std::vector<FactChange> KnowledgeBase::state() const {
  std::vector<FactChange> out;
  for (const auto& [model, facts] : history_)
    for (const auto& [triple, periods] : facts)
      for (const auto& period : periods) {
        FactChange add;
        add.op = FactChange::Op::Add;
        add.time = period.from;
        add.fact = period.fact;
        out.push_back(add);
        if (period.to) {
          FactChange remove;
          remove.op = FactChange::Op::Remove;
          remove.time = *period.to;
          remove.fact = period.fact;
          out.push_back(std::move(remove));
        }
      }
  // A fact that ends at the time another period of it starts is removed first, as an
  // update's changes are.
  std::stable_sort(out.begin(), out.end(), [](const FactChange& a, const FactChange& b) {
    if (a.time != b.time) return a.time < b.time;
    return a.op == FactChange::Op::Remove && b.op == FactChange::Op::Add;
  });
  return out;
}

std::vector<FactChange> KnowledgeBase::assertFacts(const std::vector<FactRecord>& facts, const std::string& source,
                                                   const std::vector<std::string>& agents, double time) {
  std::vector<BaseChange> changes;
  for (const auto& f : facts) changes.push_back({BaseChange::Op::Add, {f.subject, f.predicate, f.object, f.model, f.measurement}, source});
  return apply(changes, agents, time);
}

std::vector<std::string> KnowledgeBase::models() const {
  std::vector<std::string> out;
  for (const auto& kv : visible_) out.push_back(kv.first);
  return out;
}

std::vector<FactRecord> KnowledgeBase::facts(const std::string& model) const {
  std::vector<FactRecord> out;
  auto it = visible_.find(model);
  if (it == visible_.end()) return out;
  for (const auto& kv : it->second) out.push_back(kv.second);
  return out;
}

std::vector<FactRecord> KnowledgeBase::factsAt(const std::string& model, double t) const {
  std::vector<FactRecord> out;
  auto it = history_.find(model);
  if (it == history_.end()) return out;
  for (const auto& [triple, periods] : it->second)
    for (const auto& p : periods)
      if (p.holdsAt(t)) {
        out.push_back(p.fact);
        break;
      }
  return out;
}

std::vector<FactInterval> KnowledgeBase::history(const std::string& model, const TriplePattern& pattern) const {
  std::vector<FactInterval> out;
  auto it = history_.find(model);
  if (it == history_.end()) return out;
  for (const auto& [triple, periods] : it->second) {
    Bindings b{{"?self", model}};
    std::vector<std::string> bound;
    bool ok = true;
    for (int k = 0; k < 3 && ok; ++k) {
      const std::string& term = pattern[k];
      if (!isVariable(term)) ok = term == triple[k];
      else if (auto v = b.find(term); v != b.end()) ok = v->second == triple[k];
      else b[term] = triple[k];
    }
    if (ok) out.insert(out.end(), periods.begin(), periods.end());
  }
  std::sort(out.begin(), out.end(), [](const FactInterval& a, const FactInterval& b) {
    return std::tie(a.from, a.fact) < std::tie(b.from, b.fact);
  });
  return out;
}

std::vector<std::string> KnowledgeBase::historyModels() const {
  std::vector<std::string> out;
  for (const auto& kv : history_) out.push_back(kv.first);
  return out;
}

}  // namespace vantage::core

#include "scheduling/scheduler.hpp"

#include "scheduling/isolated_evaluation.hpp"

#include <algorithm>
#include <chrono>
#include <iterator>
#include <sstream>
#include <stdexcept>

namespace vantage::core {
namespace {

class CollectingSink final : public sdk::FactSink {
 public:
  void state(sdk::Fact fact) override { facts.push_back(std::move(fact)); }
  std::vector<sdk::Fact> facts;
};

class AuditRecorder final : public ReadRecorder {
 public:
  void read(const EntityId& id, sdk::Aspect aspect) override { reads.emplace(id, aspect); }
  std::set<std::pair<EntityId, sdk::Aspect>> reads;
};

bool declares(const sdk::RelationDescriptor& d, sdk::Role role, sdk::AspectMask mask) {
  return std::any_of(d.dependencies.begin(), d.dependencies.end(),
                     [&](const sdk::Dependency& dep) { return dep.role == role && sdk::has(mask, dep.aspect); });
}

bool sameMeasurement(const sdk::Measurement& a, const sdk::Measurement& b) { return a == b; }

}  // namespace

void Scheduler::add(RelationSlot slot) {
  const std::string name = slot.descriptor.name;
  State state;
  state.slot = std::move(slot);
  state.locality = state.slot.relation->locality();
  const auto& d = state.slot.descriptor;
  state.per_agent = beliefs_ && sdk::readsBelief(d.reads, d.subject, d.object);
  if (state.slot.deadline > 0 && state.slot.isolation == Isolation::InProcess && !watchdog_) watchdog_.emplace(nullptr);
  states_.emplace(name, std::move(state));
}

std::string Scheduler::stopped(const std::string& relation) const {
  auto it = states_.find(relation);
  return it == states_.end() ? std::string() : it->second.stopped;
}

void Scheduler::setBeliefs(Beliefs* beliefs) {
  beliefs_ = beliefs;
  for (auto& [name, s] : states_) {
    const auto& d = s.slot.descriptor;
    s.per_agent = beliefs_ && sdk::readsBelief(d.reads, d.subject, d.object);
  }
}

bool Scheduler::readsBeliefs(const std::string& relation) const { return states_.at(relation).per_agent; }

bool Scheduler::has(const std::string& relation) const { return states_.count(relation) != 0; }

const sdk::RelationDescriptor& Scheduler::descriptor(const std::string& relation) const {
  return states_.at(relation).slot.descriptor;
}

sdk::Trigger Scheduler::trigger(const std::string& relation) const { return states_.at(relation).slot.trigger; }

std::vector<std::string> Scheduler::relationNames() const {
  std::vector<std::string> out;
  for (const auto& kv : states_) out.push_back(kv.first);
  return out;
}

const RelationStats& Scheduler::stats(const std::string& relation) const { return states_.at(relation).stats; }

std::set<Scheduler::Pair> Scheduler::pairsToEvaluate(const State& s, const ChangeSet& changes) const {
  const auto& d = s.slot.descriptor;
  std::set<Pair> out;
  bool everything = false;
  for (const auto& [id, mask] : changes.changed)
    if (declares(d, sdk::Role::AnyEntity, mask)) everything = true;
  if (!changes.added.empty() || !changes.removed.empty())
    for (const auto& dep : d.dependencies)
      if (dep.role == sdk::Role::AnyEntity) everything = true;
  if (everything) {
    for (auto& p : candidatePairs(s)) out.insert(std::move(p));
    for (const auto& [pair, facts] : s.stated) out.insert(pair);  // to withdraw what no longer holds
    return out;
  }

  std::set<EntityId> as_subject, as_object;
  for (const auto& [id, mask] : changes.changed) {
    if (!scene_.contains(id)) continue;
    const bool subject_dep = declares(d, sdk::Role::Subject, mask);
    const bool object_dep = declares(d, sdk::Role::Object, mask);
    // A symmetric relation's pair is stored once, so either role may hold the entity.
    if (subject_dep || (d.symmetric && object_dep)) as_subject.insert(id);
    if (object_dep || (d.symmetric && subject_dep)) as_object.insert(id);
  }
  for (const auto& id : changes.added) {
    as_subject.insert(id);
    as_object.insert(id);
  }
  // Only entities of the argument's kind can take its place: with an agent argument, pairs
  // then number entities x agents, not entities x entities.
  for (auto* side : {&as_subject, &as_object}) {
    const sdk::ArgumentKind kind = side == &as_subject ? d.subject : d.object;
    for (auto it = side->begin(); it != side->end();) it = fitsArgument(kind, *it) ? std::next(it) : side->erase(it);
  }
  // How many entities may take each argument; the lists themselves only where a branch needs
  // them (copying every id per relation and update cost more than the update on a large scene).
  auto countOf = [&](sdk::ArgumentKind kind) {
    if (kind == sdk::ArgumentKind::Entity) return scene_.all().size();
    return scene_.count(kind == sdk::ArgumentKind::Agent);
  };
  const std::size_t subject_count = countOf(d.subject), object_count = countOf(d.object);

  // Occluders: an entity that moved, appeared or went may have started or stopped hiding
  // something; only the pairs whose lines of sight it may cross are re-evaluated.
  std::vector<std::pair<EntityId, sdk::Aabb>> movers;
  auto betweenDeclared = [&](sdk::AspectMask mask) { return declares(d, sdk::Role::Between, mask); };
  const sdk::AspectMask all = 0xFF;
  for (const auto& [id, mask] : changes.changed) {
    if (!betweenDeclared(mask)) continue;
    if (auto it = changes.previous_boxes.find(id); it != changes.previous_boxes.end()) movers.emplace_back(id, it->second);
    if (scene_.contains(id)) movers.emplace_back(id, scene_.entity(id).world_box);
  }
  if (betweenDeclared(all)) {
    for (const auto& id : changes.added)
      if (scene_.contains(id)) movers.emplace_back(id, scene_.entity(id).world_box);
    for (const auto& id : changes.removed)
      if (auto it = changes.previous_boxes.find(id); it != changes.previous_boxes.end()) movers.emplace_back(id, it->second);
  }
  if (movers.size() > 64 && 4 * movers.size() > subject_count + object_count) {
    // So many movers (a first step, a scene replaced) that most lines of sight may be
    // crossed: every candidate pair, without testing each against each mover.
    for (auto& p : candidatePairs(s)) out.insert(std::move(p));
    for (const auto& [pair, facts] : s.stated) out.insert(pair);
    return out;
  }
  const bool subject_agents = d.subject == sdk::ArgumentKind::Agent, object_agents = d.object == sdk::ArgumentKind::Agent;
  if (!movers.empty() && subject_agents != object_agents) {
    // A perspective relation (an agent and what it sees or points at): from each agent, only
    // the entities the grid places behind a mover, each then tested like every pair below.
    const sdk::ArgumentKind other = subject_agents ? d.object : d.subject;
    for (const auto& agent_id : scene_.agentIds()) {
      const Entity& agent = scene_.entity(agent_id);
      for (const auto& [mover, box] : movers) {
        if (mover == agent_id) continue;  // its own pairs are evaluated as changed
        auto consider = [&, &mover = mover, &box = box](const Entity& e) {
          if (e.id == mover || e.id == agent_id || !fitsKind(other, e.kind)) return;
          const Entity& a = subject_agents ? agent : e;
          const Entity& b = subject_agents ? e : agent;
          if (d.symmetric && !(a.id < b.id)) return;
          if (mayLieBetween(a, b, box)) out.emplace(a.id, b.id);
        };
        forEachBehind(scene_, agent, box, consider);
        if (other == sdk::ArgumentKind::Entity)  // agents on the other side: seen from either end
          for (const auto& other_agent : scene_.agentIds())
            if (other_agent != agent_id) consider(scene_.entity(other_agent));
      }
    }
  } else if (!movers.empty()) {
    // Subjects and objects are candidates of their kinds already: only the pair's own
    // conditions are left to check, with the entities looked up once each.
    // One pass over the scene, in id order like candidates(): no lookup per entity.
    std::vector<const Entity*> subject_entities, object_entities;
    subject_entities.reserve(subject_count);
    object_entities.reserve(object_count);
    for (const auto& [id, e] : scene_.all()) {
      if (fitsKind(d.subject, e.kind)) subject_entities.push_back(&e);
      if (fitsKind(d.object, e.kind)) object_entities.push_back(&e);
    }
    for (std::size_t i = 0; i < subject_entities.size(); ++i)
      for (std::size_t j = 0; j < object_entities.size(); ++j) {
        const EntityId &a = subject_entities[i]->id, &b = object_entities[j]->id;
        if (a == b || (d.symmetric && !(a < b))) continue;
        for (const auto& [id, box] : movers)
          if (id != a && id != b && mayLieBetween(*subject_entities[i], *object_entities[j], box)) {
            out.emplace(a, b);
            break;
          }
      }
  }
  if (as_subject.empty() && as_object.empty()) return out;
  if (s.locality) {
    // Only the pairs near enough to state something, and those that stated something last.
    for (const auto& [pair, facts] : s.stated)
      if (as_subject.count(pair.first) || as_object.count(pair.second)) out.insert(pair);
    if (as_subject.size() + as_object.size() > 64) {
      for (auto& p : localPairs(d, *s.locality))
        if (as_subject.count(p.first) || as_object.count(p.second)) out.insert(std::move(p));
      return out;
    }
    // Each changed entity against the entities the grid holds near it, and the large ones.
    const sdk::Locality& l = *s.locality;
    std::vector<const Entity*> nearby;
    for (const auto* changed : {&as_subject, &as_object}) {
      const bool subject_side = changed == &as_subject;
      for (const auto& x : *changed) {
        if (!scene_.contains(x)) continue;
        const Entity& ex = scene_.entity(x);
        if (!fitsKind(subject_side ? d.subject : d.object, ex.kind)) continue;
        nearCandidates(scene_, l, ex.world_box, nearby);
        for (const Entity* ey : nearby) {
          const EntityId& y = ey->id;
          if (y == x || !fitsKind(subject_side ? d.object : d.subject, ey->kind)) continue;
          const EntityId& a = subject_side ? x : y;
          const EntityId& b = subject_side ? y : x;
          if (d.symmetric && !(a < b)) continue;
          if (nearBoxes(l, ex.world_box, ey->world_box)) out.emplace(a, b);
        }
      }
    }
    return out;
  }
  // Each side's candidates listed only when an entity changed on the other (an object that
  // moved pairs with the agents alone, not with every object).
  if (!as_subject.empty()) {
    const auto objects = candidates(d.object);
    for (const auto& a : as_subject)
      for (const auto& b : objects)
        if (validPair(d, a, b)) out.emplace(a, b);
  }
  if (!as_object.empty()) {
    const auto subjects = candidates(d.subject);
    for (const auto& b : as_object)
      for (const auto& a : subjects)
        if (validPair(d, a, b)) out.emplace(a, b);
  }
  return out;
}

std::vector<sdk::Fact> Scheduler::evaluate(const State& s, const EntityId& subject, const EntityId& object,
                                           const sdk::SceneView& view, const sdk::GeometryQueries& queries) const {
  const auto& d = s.slot.descriptor;
  CollectingSink sink;
  AuditRecorder recorder;
  // Audited evaluations run one at a time (attemptAll): only they touch the scene's recorder.
  // Evaluations on a belief are not audited: the same relation's scene evaluations are.
  const bool audit = audit_ && &view == &scene_;
  if (audit) scene_.setRecorder(&recorder);
  try {
    s.slot.relation->evaluate(sdk::EvaluationContext{view, queries}, subject, object, sink);
  } catch (...) {
    if (audit) scene_.setRecorder(nullptr);
    throw;
  }
  if (audit) scene_.setRecorder(nullptr);

  if (audit) {
    for (const auto& [id, aspect] : recorder.reads) {
      const auto mask = static_cast<sdk::AspectMask>(aspect);
      const bool ok = declares(d, sdk::Role::AnyEntity, mask) ||
                      (id == subject && declares(d, sdk::Role::Subject, mask)) ||
                      (id == object && declares(d, sdk::Role::Object, mask)) ||
                      (d.symmetric && (id == subject || id == object) &&
                       (declares(d, sdk::Role::Subject, mask) || declares(d, sdk::Role::Object, mask)));
      if (!ok) {
        std::ostringstream msg;
        msg << d.name << "(" << subject << ", " << object << ") read the " << sdk::toString(aspect)
            << " of " << id << " without declaring it";
        violations_.push_back(msg.str());
      }
    }
  }

  // The contract: declared predicates only, facts about the two arguments only, models
  // that exist.
  std::set<FactKey> keys;
  for (const auto& f : sink.facts) {
    if (std::find(d.predicates.begin(), d.predicates.end(), f.predicate) == d.predicates.end())
      throw std::runtime_error("stated undeclared predicate '" + f.predicate + "'");
    const bool about_arguments = f.subject == subject || f.subject == object;
    if (!about_arguments)
      throw std::runtime_error("stated a fact about '" + f.subject + "', which is not one of its arguments");
    if (!f.model.empty() && (!scene_.contains(f.model) || !sdk::isAgent(scene_.kind(f.model))))
      throw std::runtime_error("stated a fact in the model of '" + f.model + "', which is not an agent");
    if (!keys.insert(keyOf(f)).second)
      throw std::runtime_error("stated '" + f.subject + " " + f.predicate + " " + f.object + "' twice");
  }
  return std::move(sink.facts);
}

Scheduler::Outcome Scheduler::attemptHere(const State& s, const Pair& pair, const sdk::SceneView& view,
                                          const sdk::GeometryQueries& queries) const {
  try {
    return {evaluate(s, pair.first, pair.second, view, queries), std::nullopt};
  } catch (const std::exception& e) {
    return {{}, std::string(e.what())};
  } catch (...) {
    return {{}, std::string("a non-standard exception")};
  }
}

Scheduler::Outcome Scheduler::attempt(const State& s, const Pair& pair, const sdk::SceneView& view,
                                      const sdk::GeometryQueries& queries) const {
  if (s.slot.isolation == Isolation::Process) return std::move(attemptIsolated(s, {pair}, view, queries).front());
  if (s.slot.deadline <= 0) return attemptHere(s, pair, view, queries);
  const std::string what = s.slot.descriptor.name + "(" + pair.first + ", " + pair.second + ")";
  const auto start = std::chrono::steady_clock::now();
  Outcome outcome;
  {
    const auto watch = watchdog_->watch(what, s.slot.deadline);
    outcome = attemptHere(s, pair, view, queries);
  }
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (took > s.slot.deadline) {
    std::ostringstream why;
    why << "an evaluation took " << took << " s, past its deadline of " << s.slot.deadline << " s";
    return {{}, why.str(), true};
  }
  return outcome;
}

std::vector<Scheduler::Outcome> Scheduler::attemptIsolated(const State& s, const std::vector<Pair>& pairs,
                                                           const sdk::SceneView& view,
                                                           const sdk::GeometryQueries& queries) const {
  // The worker evaluates on its copy of this process; audits and the pool stay here.
  const IsolatedRun run = runIsolated(
      pairs.size(),
      [&](std::size_t i) {
        Outcome o = attemptHere(s, pairs[i], view, queries);
        return IsolatedAnswer{std::move(o.facts), std::move(o.failure)};
      },
      s.slot.deadline > 0 ? s.slot.deadline : kIsolatedDeadlineSeconds);
  std::vector<Outcome> out(pairs.size());
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    if (run.answers[i]) {
      out[i] = {run.answers[i]->facts, run.answers[i]->failure};
    } else {
      // The pair being evaluated when the worker ended, and those after it (not recorded).
      out[i] = {{}, run.stop.value_or("its worker process did not answer"), true};
    }
  }
  return out;
}

std::vector<Scheduler::Outcome> Scheduler::attemptAll(const State& s, const std::vector<Pair>& pairs, bool parallel,
                                                      const sdk::GeometryQueries& queries) const {
  if (s.slot.isolation == Isolation::Process) return attemptIsolated(s, pairs, scene_, queries);
  std::vector<Outcome> out(pairs.size());
  if (parallel && pool_ && s.slot.descriptor.concurrent && !audit_) {
    pool_->forEach(pairs.size(), [&](std::size_t i) { out[i] = attempt(s, pairs[i], queries); });
  } else {
    for (std::size_t i = 0; i < pairs.size(); ++i) out[i] = attempt(s, pairs[i], queries);
  }
  return out;
}

void Scheduler::evaluateInto(State& s, const Pair& pair, double time, std::vector<BaseChange>& out) {
  record(s, pair, attempt(s, pair, geometry_), time, out);
}

void Scheduler::evaluateAll(State& s, const std::set<Pair>& pairs, double time, std::vector<BaseChange>& out) {
  evaluateAll(s, std::vector<Pair>(pairs.begin(), pairs.end()), time, out);
}

void Scheduler::evaluateAll(State& s, const std::vector<Pair>& ordered, double time, std::vector<BaseChange>& out) {
  if (ordered.empty()) return;
  const auto started = Clock::now();
  auto outcomes = attemptAll(s, ordered, true, geometry_);
  const double per_pair = std::chrono::duration<double>(Clock::now() - started).count() / static_cast<double>(ordered.size());
  s.seconds_per_pair = s.seconds_per_pair > 0 ? 0.7 * s.seconds_per_pair + 0.3 * per_pair : per_pair;
  for (std::size_t i = 0; i < ordered.size(); ++i) record(s, ordered[i], std::move(outcomes[i]), time, out);
}

void Scheduler::record(State& s, const Pair& pair, Outcome outcome, double time, std::vector<BaseChange>& out) {
  if (!s.stopped.empty()) return;  // stopped earlier in this batch: the rest is not recorded
  if (beliefs_) s.touched.insert(pair);
  ++s.stats.evaluations;
  ++s.stats.last_step_evaluations;
  if (outcome.failure) {
    ++s.stats.failures;
    std::string message = *outcome.failure;
    if (outcome.stop) {
      s.stopped = message;
      message += "; the relation is stopped";
    }
    failures_.push_back({s.slot.descriptor.name, pair.first, pair.second, message, time, outcome.stop});
    return;  // the pair keeps what it stated last (all go, with withdraw(), when stopped)
  }
  std::vector<sdk::Fact> fresh = std::move(outcome.facts);
  auto& old = s.stated[pair];
  std::map<FactKey, const sdk::Fact*> before;
  for (const auto& f : old) before.emplace(keyOf(f), &f);
  std::set<FactKey> now;
  for (const auto& f : fresh) now.insert(keyOf(f));
  const std::string& name = s.slot.descriptor.name;
  for (const auto& f : old)
    if (!now.count(keyOf(f))) out.push_back({BaseChange::Op::Remove, f, name});
  for (const auto& f : fresh) {
    auto it = before.find(keyOf(f));
    if (it == before.end()) {
      out.push_back({BaseChange::Op::Add, f, name});
    } else if (!sameMeasurement(it->second->measurement, f.measurement)) {
      out.push_back({BaseChange::Op::Update, f, name});
    }
  }
  if (fresh.empty()) {
    s.stated.erase(pair);
  } else {
    old = std::move(fresh);
  }
}

void Scheduler::withdraw(State& s, std::vector<BaseChange>& out) {
  const std::string& name = s.slot.descriptor.name;
  // With beliefs, the models hold `held`; `stated` is the scene's, shared out to them.
  if (s.per_agent) {
    for (const auto& [agent, pairs] : s.held)
      for (const auto& [pair, facts] : pairs)
        for (const auto& f : facts) out.push_back({BaseChange::Op::Remove, f, name});
  } else {
    for (const auto& [pair, facts] : s.stated)
      for (const auto& f : facts) out.push_back({BaseChange::Op::Remove, f, name});
  }
  s.held.clear();
  s.stated.clear();
  s.touched.clear();
}

bool Scheduler::deferrable(const State& s) {
  return s.slot.descriptor.cost != sdk::CostClass::Cheap && s.slot.trigger != sdk::Trigger::OnDemand;
}

bool Scheduler::stillValid(const sdk::RelationDescriptor& d, const Pair& pair) const {
  return scene_.contains(pair.first) && scene_.contains(pair.second) && validPair(d, pair.first, pair.second);
}

void Scheduler::owe(State& s, const std::set<Pair>& pairs) {
  const auto now = Clock::now();
  for (const auto& pair : pairs)
    if (s.owed.insert(pair).second) s.owed_order.emplace_back(pair, now);
}

void Scheduler::payOwed(State& s, std::size_t most, double time, std::vector<BaseChange>& out) {
  // What a relation reading beliefs states on the scene is shared out to the models later.
  std::vector<BaseChange> scene_only;
  std::vector<BaseChange>& into = s.per_agent ? scene_only : out;
  const auto& d = s.slot.descriptor;
  std::vector<Pair> pairs;
  const auto started = Clock::now();
  while (!s.owed_order.empty() && (most == 0 || pairs.size() < most)) {
    auto [pair, owed_at] = std::move(s.owed_order.front());
    s.owed_order.pop_front();
    s.owed.erase(pair);
    if (!stillValid(d, pair)) continue;
    if (keep_owed_lags_) owed_lags_.push_back(std::chrono::duration<double>(started - owed_at).count());
    pairs.push_back(std::move(pair));
  }
  evaluateAll(s, pairs, time, into);
  if (!s.stopped.empty()) {
    s.owed.clear();
    s.owed_order.clear();
    withdraw(s, out);
  }
}

std::vector<BaseChange> Scheduler::step(const ChangeSet& changes, double time, std::optional<double> budget) {
  const auto started = Clock::now();
  std::vector<BaseChange> out;
  geometry_.sync();
  for (auto& [name, s] : states_) s.stats.last_step_evaluations = 0;
  std::vector<State*> deferred;
  for (auto& [name, s] : states_) {
    if (!s.stopped.empty()) continue;
    // What a relation reading beliefs states on the scene is shared out to the models below.
    std::vector<BaseChange> scene_only;
    std::vector<BaseChange>& into = s.per_agent ? scene_only : out;
    // Facts about entities that are gone go, whatever the trigger (a pass over what the
    // relation states only when something went).
    if (!changes.removed.empty()) {
      for (auto it = s.stated.begin(); it != s.stated.end();) {
        if (changes.removed.count(it->first.first) || changes.removed.count(it->first.second) ||
            !scene_.contains(it->first.first) || !scene_.contains(it->first.second)) {
          for (const auto& f : it->second) into.push_back({BaseChange::Op::Remove, f, name});
          it = s.stated.erase(it);
        } else {
          ++it;
        }
      }
      // Facts in the model of an agent that is gone go too.
      for (auto& [pair, facts] : s.stated) {
        auto keep = std::stable_partition(facts.begin(), facts.end(), [&](const sdk::Fact& f) {
          return f.model.empty() || scene_.contains(f.model);
        });
        for (auto it = keep; it != facts.end(); ++it) into.push_back({BaseChange::Op::Remove, *it, name});
        facts.erase(keep, facts.end());
      }
    }

    std::set<Pair> pairs;
    switch (s.slot.trigger) {
      case sdk::Trigger::OnDemand: break;
      case sdk::Trigger::OnChange:
        pairs = pairsToEvaluate(s, changes);
        break;
      case sdk::Trigger::Periodic:
        if (time - s.last_run >= s.slot.period) {
          s.last_run = time;
          for (auto& p : candidatePairs(s)) pairs.insert(std::move(p));
          for (const auto& [pair, facts] : s.stated) pairs.insert(pair);
        }
        break;
    }
    if (budget && deferrable(s)) {
      owe(s, pairs);
      if (!s.owed.empty()) deferred.push_back(&s);
      continue;
    }
    // Unhurried: what an earlier budget left owed goes with this step's pairs (but pairs
    // whose entity went since, or changed kind).
    if (!s.owed.empty()) {
      for (const auto& pair : s.owed)
        if (stillValid(s.slot.descriptor, pair)) pairs.insert(pair);
      s.owed.clear();
      s.owed_order.clear();
    }
    if (!pairs.empty()) evaluateAll(s, pairs, time, into);
    if (!s.stopped.empty()) withdraw(s, out);
  }
  if (budget) {
    // All that is owed now, if it fits in the budget's remainder at its recent rate; else the
    // cheap relations' facts go out now and the rest in catch-ups.
    const double cheap = std::chrono::duration<double>(Clock::now() - started).count();
    double predicted = 0.0;
    for (const State* s : deferred) predicted += static_cast<double>(s->owed.size()) * s->seconds_per_pair;
    if (cheap + predicted <= *budget)
      for (State* s : deferred) payOwed(*s, 0, time, out);
  }
  if (beliefs_) updateBeliefs(changes, time, false, out);
  return out;
}

std::vector<BaseChange> Scheduler::catchUp(double time, std::optional<double> budget) {
  const auto started = Clock::now();
  std::vector<BaseChange> out;
  geometry_.sync();
  for (auto& [name, s] : states_) s.stats.last_step_evaluations = 0;
  std::vector<State*> owing_states;
  for (auto& [name, s] : states_)
    if (!s.owed.empty() && s.stopped.empty()) owing_states.push_back(&s);
  if (owing_states.empty()) return out;
  std::optional<Clock::time_point> deadline;
  if (budget) {
    const double slice = std::max(*budget - 1.2 * cheap_peak_seconds_, 0.1 * *budget);
    deadline = started + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(slice));
  }
  // Batch after batch, each of the relation whose oldest owed pair waited longest (the
  // lower cost class when equal), sized to half the time left at its recent rate: a batch
  // of slow pairs cannot overrun the slice by much. At least one batch.
  for (bool first = true;; first = false) {
    State* oldest = nullptr;
    for (State* s : owing_states) {
      if (s->owed_order.empty() || !s->stopped.empty()) continue;
      if (!oldest || s->owed_order.front().second < oldest->owed_order.front().second ||
          (s->owed_order.front().second == oldest->owed_order.front().second &&
           s->slot.descriptor.cost < oldest->slot.descriptor.cost))
        oldest = s;
    }
    if (!oldest) break;
    std::size_t batch = 0;  // all, without a budget
    if (deadline) {
      const double left = std::chrono::duration<double>(*deadline - Clock::now()).count();
      if (!first && left <= 0) break;
      const double per_pair = oldest->seconds_per_pair;
      const double fits = per_pair > 0 ? 0.5 * left / per_pair : 4.0 * threads();
      batch = static_cast<std::size_t>(std::clamp(fits, static_cast<double>(threads()), 16384.0));
    }
    payOwed(*oldest, batch, time, out);
  }
  // No new perception: the sightings just evaluated are taken.
  if (beliefs_) updateBeliefs(ChangeSet{}, time, true, out);
  return out;
}

void Scheduler::updateBeliefs(const ChangeSet& changes, double time, bool catching_up, std::vector<BaseChange>& out) {
  std::set<Pair> undecided = perceptionOwed();
  std::set<Pair> decided_now;
  if (catching_up)
    std::set_difference(perception_undecided_.begin(), perception_undecided_.end(), undecided.begin(), undecided.end(),
                        std::inserter(decided_now, decided_now.end()));
  const BeliefChanges changed =
      beliefs_->update(changes, perceptions(), time, {&undecided, catching_up ? &decided_now : nullptr});
  perception_undecided_ = std::move(undecided);
  for (const auto& [agent, c] : changed) {
    auto& kept = belief_changes_[agent];
    kept.everything = kept.everything || c.everything;
    kept.objects.insert(c.objects.begin(), c.objects.end());
  }
  for (auto& [name, s] : states_) {
    if (!s.per_agent || !s.stopped.empty()) continue;
    distribute(s, changed, changes, time, out);
    if (!s.stopped.empty()) withdraw(s, out);
  }
  for (auto& [name, s] : states_) s.touched.clear();
}

std::set<Scheduler::Pair> Scheduler::perceptionOwed() const {
  auto it = states_.find(beliefs_->settings().perception);
  return it == states_.end() ? std::set<Pair>{} : it->second.owed;
}

std::vector<std::string> Scheduler::owing() const {
  std::vector<std::string> out;
  for (const auto& [name, s] : states_)
    if (!s.owed.empty()) out.push_back(name);
  return out;
}

std::vector<std::string> Scheduler::evaluatedLastStep() const {
  std::vector<std::string> out;
  for (const auto& [name, s] : states_)
    if (s.stats.last_step_evaluations > 0) out.push_back(name);
  return out;
}

std::vector<BaseChange> Scheduler::query(const std::string& relation, const EntityId& subject,
                                         const EntityId& object, double time) {
  return queryMany(relation, {{subject, object}}, time);
}

std::vector<BaseChange> Scheduler::queryMany(const std::string& relation,
                                             const std::vector<std::pair<EntityId, EntityId>>& asked, double time) {
  auto it = states_.find(relation);
  if (it == states_.end()) throw std::invalid_argument("no relation '" + relation + "' is running");
  State& s = it->second;
  const auto& d = s.slot.descriptor;
  if (!s.stopped.empty()) return {};  // a stopped relation answers nothing
  std::vector<Pair> pairs;
  std::set<Pair> seen;
  for (const auto& [subject, object] : asked) {
    for (const auto& [id, kind] : {std::pair{subject, d.subject}, std::pair{object, d.object}}) {
      if (!scene_.contains(id)) throw std::invalid_argument("no entity '" + id + "' in the scene");
      const bool agent = sdk::isAgent(scene_.kind(id));
      if (kind != sdk::ArgumentKind::Entity && (kind == sdk::ArgumentKind::Agent) != agent)
        throw std::invalid_argument(relation + " takes " + sdk::toString(kind) + " arguments, and '" + id +
                                    "' is " + (agent ? "an agent" : "an object"));
    }
    Pair pair{subject, object};
    if (d.symmetric && object < subject) std::swap(pair.first, pair.second);
    if (pair.first == pair.second) throw std::invalid_argument(relation + " needs two different entities");
    if (seen.insert(pair).second) pairs.push_back(std::move(pair));
  }
  geometry_.sync();
  std::vector<BaseChange> out, scene_only;
  auto outcomes = attemptAll(s, pairs, true, geometry_);
  for (std::size_t i = 0; i < pairs.size(); ++i)
    record(s, pairs[i], std::move(outcomes[i]), time, s.per_agent ? scene_only : out);
  if (!s.stopped.empty()) {
    withdraw(s, out);
    return out;
  }
  if (s.per_agent) {
    // Each present agent's model gets its answer for the pairs asked.
    for (const auto& agent : scene_.ids(true)) {
      const BeliefView view(scene_, *beliefs_, agent);
      assign(s, agent, view, pairs, time, out);
    }
    s.touched.clear();
  }
  return out;
}

std::vector<sdk::Fact> Scheduler::recomputeFromScratch(bool naive) const {
  std::vector<sdk::Fact> out;
  geometry_.sync();
  // Views traced anew, not kept: the incremental state's kept views stay as they are.
  const ModedGeometry queries = geometry_.withMode(QueryMode{naive, true});
  for (const auto& [name, s] : states_) {
    if (s.slot.trigger == sdk::Trigger::OnDemand || !s.stopped.empty()) continue;
    // The naive baseline runs on one thread; failures are reported by the incremental path,
    // here they simply state nothing.
    if (s.per_agent) {
      recomputeBeliefs(s, naive, out);
      continue;
    }
    const auto pairs = naive ? allPairs(s.slot.descriptor) : candidatePairs(s);
    for (auto& outcome : attemptAll(s, pairs, !naive, queries))
      for (auto& f : outcome.facts) out.push_back(std::move(f));
  }
  return out;
}

std::vector<sdk::Fact> Scheduler::currentFacts(bool include_on_demand) const {
  std::vector<sdk::Fact> out;
  for (const auto& [name, s] : states_) {
    if (!include_on_demand && s.slot.trigger == sdk::Trigger::OnDemand) continue;
    if (s.per_agent) {
      for (const auto& [agent, pairs] : s.held)
        for (const auto& [pair, facts] : pairs) out.insert(out.end(), facts.begin(), facts.end());
      continue;
    }
    for (const auto& [pair, facts] : s.stated) out.insert(out.end(), facts.begin(), facts.end());
  }
  return out;
}

std::vector<BaseChange> Scheduler::currentBase(bool include_on_demand) const {
  std::vector<BaseChange> out;
  for (const auto& [name, s] : states_) {
    if (!include_on_demand && s.slot.trigger == sdk::Trigger::OnDemand) continue;
    if (s.per_agent) {
      for (const auto& [agent, pairs] : s.held)
        for (const auto& [pair, facts] : pairs)
          for (const auto& f : facts) out.push_back({BaseChange::Op::Add, f, name});
      continue;
    }
    for (const auto& [pair, facts] : s.stated)
      for (const auto& f : facts) out.push_back({BaseChange::Op::Add, f, name});
  }
  return out;
}

}  // namespace vantage::core

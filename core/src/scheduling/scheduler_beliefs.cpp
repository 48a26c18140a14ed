// The scheduler's share of per-agent beliefs: the perception measurements it hands the
// beliefs, and the facts of relations that read beliefs, model by model.

#include <algorithm>
#include <optional>

#include "scheduling/scheduler.hpp"

namespace vantage::core {
namespace {

bool takesAgents(const sdk::RelationDescriptor& d) {
  return d.subject != sdk::ArgumentKind::Object || d.object != sdk::ArgumentKind::Object;
}

// A dependency on entities other than the two arguments: the pair's answer may change with
// anything the agent believes.
bool readsOthers(const sdk::RelationDescriptor& d) {
  return std::any_of(d.dependencies.begin(), d.dependencies.end(), [](const sdk::Dependency& dep) {
    return dep.role == sdk::Role::AnyEntity || dep.role == sdk::Role::Between;
  });
}

// Whether @p pair belongs to @p agent's model: any pair of a relation between objects, only the
// agent's own pairs of a relation with an agent argument.
bool belongsTo(const sdk::RelationDescriptor& d, const std::pair<EntityId, EntityId>& pair, const EntityId& agent) {
  const bool subject_agent = d.subject == sdk::ArgumentKind::Agent, object_agent = d.object == sdk::ArgumentKind::Agent;
  if (!subject_agent && !object_agent) return true;
  return (subject_agent && pair.first == agent) || (object_agent && pair.second == agent);
}

}  // namespace

std::vector<Perception> Scheduler::perceptions() const {
  std::vector<Perception> out;
  auto it = states_.find(beliefs_->settings().perception);
  if (it == states_.end()) return out;
  const State& s = it->second;
  for (const auto& pair : s.touched) {
    Perception p{pair.first, pair.second, 0.0};
    if (auto f = s.stated.find(pair); f != s.stated.end())
      for (const auto& fact : f->second)
        for (const auto& [key, value] : fact.measurement)
          if (key == "ratio" && std::holds_alternative<double>(value)) p.ratio = std::max(p.ratio, std::get<double>(value));
    out.push_back(std::move(p));
  }
  return out;
}

bool Scheduler::validIn(const sdk::RelationDescriptor& d, const BeliefView& view, const EntityId& a,
                        const EntityId& b) const {
  return validPair(d, a, b) && view.contains(a) && view.contains(b);
}

bool Scheduler::nearIn(const sdk::Locality& l, const BeliefView& view, const EntityId& a, const EntityId& b) const {
  return nearBoxes(l, view.box(a), view.box(b));
}

std::vector<Scheduler::Pair> Scheduler::nearChanged(const State& s, const BeliefView& view,
                                                    const std::set<EntityId>& around) const {
  // The changed entities paired with those near them by box tests alone: many changed, one
  // sweep over every entity the agent locates; a few, the grid's neighbours of each.
  const auto& d = s.slot.descriptor;
  const sdk::Locality& l = *s.locality;
  std::vector<Pair> out;
  auto keep = [&](const EntityId& a, const EntityId& b) {
    if (belongsTo(d, {a, b}, view.agent())) out.emplace_back(a, b);
  };
  if (around.size() > 64) {
    const std::vector<BeliefView::Located> items = view.located();
    std::vector<Placed> placed;
    placed.reserve(items.size());
    for (const auto& item : items) placed.push_back({item.id, item.box, item.kind});
    for (auto& p : sweepPairs(d, l, std::move(placed)))
      if (around.count(p.first) || around.count(p.second)) keep(p.first, p.second);
    return out;
  }
  // A few changed: each against what the grid holds near its believed box, the large
  // entities, and the objects the agent believes elsewhere than the scene has them.
  const EntityId& agent = view.agent();
  std::vector<const Entity*> nearby;
  for (const auto& x : around) {
    if (!view.contains(x)) continue;
    const sdk::Aabb bx = view.box(x);
    const EntityKind kx = scene_.kind(x);
    auto pairWith = [&](const EntityId& y, const sdk::Aabb& by, EntityKind ky) {
      if (y == x || !nearBoxes(l, bx, by)) return;
      if (d.symmetric) {
        const bool x_first = x < y;
        if (fitsKind(d.subject, x_first ? kx : ky) && fitsKind(d.object, x_first ? ky : kx))
          keep(x_first ? x : y, x_first ? y : x);
        return;
      }
      if (fitsKind(d.subject, kx) && fitsKind(d.object, ky)) keep(x, y);
      if (fitsKind(d.subject, ky) && fitsKind(d.object, kx)) keep(y, x);
    };
    nearCandidates(scene_, l, bx, nearby);
    for (const Entity* e : nearby)  // where the scene has them, if the agent believes so too
      if (beliefs_->agrees(agent, e->id)) pairWith(e->id, e->world_box, e->kind);
    for (const Beliefs::Held* held : beliefs_->differing(agent))
      pairWith(held->first, held->second.world_box, scene_.kind(held->first));
  }
  return out;
}

std::vector<Scheduler::Pair> Scheduler::beliefPairs(const State& s, const BeliefView& view,
                                                    const std::set<EntityId>* around) const {
  const auto& d = s.slot.descriptor;
  std::vector<Pair> out;
  if (around && s.locality) return nearChanged(s, view, *around);
  auto consider = [&](const EntityId& a, const EntityId& b) {
    if (!validIn(d, view, a, b) || !belongsTo(d, {a, b}, view.agent())) return;
    if (s.locality && !nearIn(*s.locality, view, a, b)) return;
    out.emplace_back(a, b);
  };
  // The entities that may be each argument, listed once and only when needed: an agent
  // argument lists the agents alone; an object that moved pairs with them, not with every
  // object.
  std::optional<std::vector<EntityId>> ids, subject_list, object_list;
  auto argumentList = [&](sdk::ArgumentKind kind, std::optional<std::vector<EntityId>>& list) -> const std::vector<EntityId>& {
    if (list) return *list;
    list.emplace();
    if (kind == sdk::ArgumentKind::Agent) {
      for (const auto& id : scene_.agentIds())
        if (view.contains(id)) list->push_back(id);
      return *list;
    }
    if (!ids) ids = view.entities();
    for (const auto& id : *ids)
      if (fitsArgument(kind, id)) list->push_back(id);
    return *list;
  };
  auto subjects = [&]() -> const std::vector<EntityId>& { return argumentList(d.subject, subject_list); };
  auto objects = [&]() -> const std::vector<EntityId>& { return argumentList(d.object, object_list); };
  if (around) {
    // A pair with both ends around comes twice; the callers gather pairs in a set.
    for (const auto& x : *around) {
      if (!view.contains(x)) continue;
      if (d.symmetric) {
        for (const auto& y : objects()) consider(std::min(x, y), std::max(x, y));
        continue;
      }
      if (fitsArgument(d.subject, x))
        for (const auto& y : objects()) consider(x, y);
      if (fitsArgument(d.object, x))
        for (const auto& y : subjects()) consider(y, x);
    }
    return out;
  }
  if (!ids) ids = view.entities();
  if (s.locality) {
    std::vector<Placed> items;
    items.reserve(ids->size());
    for (const auto& id : *ids) items.push_back({&id, view.box(id), scene_.kind(id)});
    for (auto& p : sweepPairs(d, *s.locality, std::move(items)))
      if (belongsTo(d, p, view.agent())) out.push_back(std::move(p));
    return out;
  }
  for (const auto& a : subjects())
    for (const auto& b : objects()) consider(a, b);
  return out;
}

std::vector<sdk::Fact> Scheduler::asHeldBy(const State& s, const EntityId& agent, const Pair& pair,
                                           std::vector<sdk::Fact> facts) const {
  // When the agent perceived each object the fact rests on (its belief's time).
  sdk::Measurement perceived;
  if (!beliefs_->perceivesScene(agent)) {
    for (const auto& [id, key] : {std::pair{&pair.first, "subject_perceived_at"}, std::pair{&pair.second, "object_perceived_at"}})
      if (const Belief* b = beliefs_->of(agent, *id)) perceived.emplace_back(key, b->perceived_at);
  }
  std::vector<sdk::Fact> out;
  out.reserve(facts.size());
  for (auto& f : facts) {
    if (!f.model.empty() && f.model != agent) continue;  // another agent's model: its own evaluation
    f.model = agent;
    f.measurement.insert(f.measurement.end(), perceived.begin(), perceived.end());
    out.push_back(std::move(f));
  }
  (void)s;
  return out;
}

void Scheduler::replaceHeld(State& s, const EntityId& agent, const Pair& pair, std::vector<sdk::Fact> fresh,
                            std::vector<BaseChange>& out) {
  auto& models = s.held[agent];
  auto it = models.find(pair);
  static const std::vector<sdk::Fact> kNone;
  const std::vector<sdk::Fact>& old = it == models.end() ? kNone : it->second;
  std::map<FactKey, const sdk::Fact*> before;
  for (const auto& f : old) before.emplace(keyOf(f), &f);
  std::set<FactKey> now;
  for (const auto& f : fresh) now.insert(keyOf(f));
  const std::string& name = s.slot.descriptor.name;
  for (const auto& f : old)
    if (!now.count(keyOf(f))) out.push_back({BaseChange::Op::Remove, f, name});
  for (const auto& f : fresh) {
    auto b = before.find(keyOf(f));
    if (b == before.end()) out.push_back({BaseChange::Op::Add, f, name});
    else if (b->second->measurement != f.measurement) out.push_back({BaseChange::Op::Update, f, name});
  }
  if (fresh.empty()) {
    if (it != models.end()) models.erase(it);
  } else if (it == models.end()) {
    models.emplace(pair, std::move(fresh));
  } else {
    it->second = std::move(fresh);
  }
}

void Scheduler::assign(State& s, const EntityId& agent, const BeliefView& view, const std::vector<Pair>& pairs,
                       double time, std::vector<BaseChange>& out) {
  const auto& d = s.slot.descriptor;
  if (!s.stopped.empty()) return;  // stopped earlier in this step: withdrawn after it
  // What each pair's facts are: none (not valid in the belief, or too far apart), the
  // scene's (the agent believes its objects where they are), or an evaluation's.
  enum class Source { None, Shared, Evaluated };
  std::vector<Source> source(pairs.size(), Source::None);
  std::vector<Pair> to_evaluate;
  // Whether the agent believes every object where the scene has it: a walk over every
  // object, so asked once for all the pairs.
  const bool reads_others = readsOthers(d);
  std::optional<bool> agrees_on_all;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const Pair& pair = pairs[i];
    if (!validIn(d, view, pair.first, pair.second) || !belongsTo(d, pair, agent)) continue;
    bool shared = beliefs_->agrees(agent, pair.first) && beliefs_->agrees(agent, pair.second);
    if (shared && reads_others) {
      if (!agrees_on_all) agrees_on_all = beliefs_->agreesOnAll(agent);
      shared = *agrees_on_all;
    }
    if (shared) {
      source[i] = Source::Shared;
    } else if (!s.locality || nearIn(*s.locality, view, pair.first, pair.second)) {
      source[i] = Source::Evaluated;
      to_evaluate.push_back(pair);
    }
  }
  std::optional<BeliefGeometry> geometry;
  if (!to_evaluate.empty()) geometry.emplace(geometry_, scene_, *beliefs_, view);
  // A worker process evaluates the batch at once; in process, each pair in turn, so that a
  // stop (a deadline overrun) ends the batch where it happened.
  std::vector<Outcome> isolated;
  if (s.slot.isolation == Isolation::Process && !to_evaluate.empty())
    isolated = attemptIsolated(s, to_evaluate, view, *geometry);
  std::size_t next = 0;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    if (!s.stopped.empty()) return;
    const Pair& pair = pairs[i];
    std::vector<sdk::Fact> facts;
    if (source[i] == Source::Evaluated) {
      Outcome outcome = isolated.empty() ? attempt(s, pair, view, *geometry) : std::move(isolated[next]);
      ++next;
      ++s.stats.evaluations;
      ++s.stats.last_step_evaluations;
      if (outcome.failure) {
        ++s.stats.failures;
        std::string message = "on the belief of '" + agent + "': " + *outcome.failure;
        if (outcome.stop) {
          s.stopped = *outcome.failure;
          message += "; the relation is stopped";
        }
        failures_.push_back({d.name, pair.first, pair.second, message, time, outcome.stop});
        continue;  // the model keeps what it held
      }
      facts = std::move(outcome.facts);
    } else if (source[i] == Source::Shared) {
      if (auto it = s.stated.find(pair); it != s.stated.end()) facts = it->second;
    }
    replaceHeld(s, agent, pair, asHeldBy(s, agent, pair, std::move(facts)), out);
  }
}

void Scheduler::distribute(State& s, const BeliefChanges& changed, const ChangeSet& changes, double time,
                           std::vector<BaseChange>& out) {
  const auto& d = s.slot.descriptor;
  // The models of agents gone go.
  for (auto it = s.held.begin(); it != s.held.end();) {
    if (scene_.contains(it->first) && sdk::isAgent(scene_.kind(it->first))) {
      ++it;
      continue;
    }
    for (const auto& [pair, facts] : it->second)
      for (const auto& f : facts) out.push_back({BaseChange::Op::Remove, f, d.name});
    it = s.held.erase(it);
  }
  const bool on_demand = s.slot.trigger == sdk::Trigger::OnDemand;
  // Entities every belief holds as the scene does (agents), and those gone.
  std::set<EntityId> everywhere(changes.removed.begin(), changes.removed.end());
  if (takesAgents(d)) {
    for (const auto& [id, mask] : changes.changed)
      if (scene_.contains(id) && sdk::isAgent(scene_.kind(id))) everywhere.insert(id);
    for (const auto& id : changes.added)
      if (scene_.contains(id) && sdk::isAgent(scene_.kind(id))) everywhere.insert(id);
  }
  for (const auto& agent : scene_.ids(true)) {
    const BeliefView view(scene_, *beliefs_, agent);
    auto& held = s.held[agent];
    const auto ch = changed.find(agent);
    const bool any_change = ch != changed.end() && !ch->second.objects.empty();
    std::set<Pair> refresh;
    if (ch != changed.end() && (ch->second.everything || (any_change && readsOthers(d)))) {
      if (!on_demand)
        for (auto& p : beliefPairs(s, view, nullptr)) refresh.insert(std::move(p));
      for (const auto& [pair, facts] : held) refresh.insert(pair);
    } else {
      for (const auto& pair : s.touched)
        if (belongsTo(d, pair, agent)) refresh.insert(pair);
      std::set<EntityId> around = everywhere;
      if (ch != changed.end()) around.insert(ch->second.objects.begin(), ch->second.objects.end());
      if (!around.empty()) {
        for (const auto& [pair, facts] : held)
          if (around.count(pair.first) || around.count(pair.second)) refresh.insert(pair);
        // On-demand answers stay until asked again, but what the agent no longer believes goes.
        if (!on_demand)
          for (auto& p : beliefPairs(s, view, &around)) refresh.insert(std::move(p));
      }
    }
    std::vector<Pair> pairs;
    for (const auto& pair : refresh)
      if (!on_demand || held.count(pair) || s.touched.count(pair)) pairs.push_back(pair);
    assign(s, agent, view, pairs, time, out);
  }
}

std::vector<sdk::Fact> Scheduler::heldBy(const EntityId& agent) const {
  std::vector<sdk::Fact> out;
  for (const auto& [name, s] : states_) {
    if (!s.per_agent) continue;
    if (auto it = s.held.find(agent); it != s.held.end())
      for (const auto& [pair, facts] : it->second) out.insert(out.end(), facts.begin(), facts.end());
  }
  return out;
}

std::vector<sdk::Fact> Scheduler::sceneFactsFor(const EntityId& agent) const {
  std::vector<sdk::Fact> out;
  for (const auto& [name, s] : states_) {
    if (!s.per_agent) continue;
    for (const auto& [pair, facts] : s.stated) {
      if (!belongsTo(s.slot.descriptor, pair, agent)) continue;
      for (const auto& f : facts)
        if (f.model.empty() || f.model == agent) {
          out.push_back(f);
          out.back().model = agent;
        }
    }
  }
  return out;
}

void Scheduler::recomputeBeliefs(const State& s, bool naive, std::vector<sdk::Fact>& out) const {
  const auto& d = s.slot.descriptor;
  for (const auto& agent : scene_.ids(true)) {
    const BeliefView view(scene_, *beliefs_, agent);
    const BeliefGeometry geometry(geometry_, scene_, *beliefs_, view);
    std::vector<Pair> pairs;
    if (naive) {
      const auto ids = view.entities();
      for (const auto& a : ids)
        for (const auto& b : ids)
          if (validIn(d, view, a, b) && belongsTo(d, {a, b}, agent)) pairs.emplace_back(a, b);
    } else {
      pairs = beliefPairs(s, view, nullptr);
    }
    for (const auto& pair : pairs) {
      Outcome outcome = attempt(s, pair, view, geometry);
      for (auto& f : asHeldBy(s, agent, pair, std::move(outcome.facts))) out.push_back(std::move(f));
    }
  }
}

}  // namespace vantage::core

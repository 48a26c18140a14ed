// The pairs a relation is evaluated for: all valid ones, those its locality keeps (a sweep
// along x), and those a query of an on-demand relation needs.
#include <algorithm>

#include "scheduling/scheduler.hpp"

namespace vantage::core {

std::vector<EntityId> Scheduler::candidates(sdk::ArgumentKind kind) const {
  switch (kind) {
    case sdk::ArgumentKind::Object: return scene_.ids(false);
    case sdk::ArgumentKind::Agent: return scene_.ids(true);
    case sdk::ArgumentKind::Entity: return scene_.entities();
  }
  return {};
}

bool fitsKind(sdk::ArgumentKind kind, EntityKind entity) {
  return kind == sdk::ArgumentKind::Entity || (kind == sdk::ArgumentKind::Agent) == sdk::isAgent(entity);
}

void nearCandidates(const Scene& scene, const sdk::Locality& l, const sdk::Aabb& box, std::vector<const Entity*>& out) {
  const double reach = l.margin + l.size_factor * std::max(box.largestDimension(), SpatialGrid::kLargest);
  out.clear();
  scene.grid().near(box.expanded(reach), out);
  for (const auto& item : scene.grid().large()) out.push_back(item.entity);
}

bool Scheduler::fitsArgument(sdk::ArgumentKind kind, const EntityId& id) const {
  const Entity* e = scene_.find(id);
  return e && fitsKind(kind, e->kind);
}

bool Scheduler::validPair(const sdk::RelationDescriptor& d, const EntityId& a, const EntityId& b) const {
  if (a == b) return false;
  if (d.symmetric && !(a < b)) return false;
  return fitsArgument(d.subject, a) && fitsArgument(d.object, b);
}

std::vector<Scheduler::Pair> Scheduler::allPairs(const sdk::RelationDescriptor& d) const {
  std::vector<Pair> out;
  const auto subjects = candidates(d.subject);
  const auto objects = candidates(d.object);
  for (const auto& a : subjects)
    for (const auto& b : objects)
      if (validPair(d, a, b)) out.emplace_back(a, b);
  return out;
}

bool Scheduler::near(const sdk::Locality& l, const EntityId& a, const EntityId& b) const {
  return nearBoxes(l, scene_.entity(a).world_box, scene_.entity(b).world_box);
}

std::vector<Scheduler::Pair> Scheduler::localPairs(const sdk::RelationDescriptor& d, const sdk::Locality& l) const {
  std::vector<Placed> items;
  items.reserve(scene_.all().size());
  for (const auto& [id, e] : scene_.all()) items.push_back({&id, e.world_box, e.kind});
  return sweepPairs(d, l, std::move(items));
}

std::vector<Scheduler::Pair> Scheduler::sweepPairs(const sdk::RelationDescriptor& d, const sdk::Locality& l,
                                                   std::vector<Placed> placed) const {
  // Each box grown by its own reach: two boxes that can be near each other have grown boxes
  // that overlap, so sorting them by their lower x bounds the partners of each.
  struct Item {
    const EntityId* id;
    sdk::Aabb box, grown;
    bool subject, object;
  };
  std::vector<Item> items;
  for (const auto& p : placed) {
    const bool subject = fitsKind(d.subject, p.kind), object = fitsKind(d.object, p.kind);
    if (!subject && !object) continue;
    items.push_back({p.id, p.box, p.box.expanded(l.margin + l.size_factor * p.box.largestDimension()), subject, object});
  }
  std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.grown.min.x() < b.grown.min.x(); });
  std::vector<Pair> out;
  for (std::size_t i = 0; i < items.size(); ++i)
    for (std::size_t j = i + 1; j < items.size() && items[j].grown.min.x() <= items[i].grown.max.x(); ++j) {
      if (!items[i].grown.intersects(items[j].grown) || !nearBoxes(l, items[i].box, items[j].box)) continue;
      const EntityId& a = *items[i].id;
      const EntityId& b = *items[j].id;
      if (a == b) continue;
      if (d.symmetric) {
        const bool a_first = a < b;
        const Item& first = a_first ? items[i] : items[j];
        const Item& second = a_first ? items[j] : items[i];
        if (first.subject && second.object) out.emplace_back(std::min(a, b), std::max(a, b));
        continue;
      }
      if (items[i].subject && items[j].object) out.emplace_back(a, b);
      if (items[j].subject && items[i].object) out.emplace_back(b, a);
    }
  return out;
}

std::vector<Scheduler::Pair> Scheduler::candidatePairs(const State& s) const {
  return s.locality ? localPairs(s.slot.descriptor, *s.locality) : allPairs(s.slot.descriptor);
}

std::vector<Scheduler::Pair> Scheduler::queryPairs(const std::string& relation, const QueryPairs& wanted) const {
  const State& s = states_.at(relation);
  const auto& d = s.slot.descriptor;
  // The fact of an agent-centred relation goes to that agent's model: in one model, only the
  // pairs whose agent argument is that agent.
  auto inModel = [&](const EntityId& a, const EntityId& b) {
    if (wanted.model.empty()) return true;
    const bool a_agent = d.subject == sdk::ArgumentKind::Agent, b_agent = d.object == sdk::ArgumentKind::Agent;
    return !((a_agent && a != wanted.model) || (b_agent && !a_agent && b != wanted.model));
  };
  auto keep = [&](const EntityId& a, const EntityId& b) {
    return validPair(d, a, b) && inModel(a, b) && (!s.locality || near(*s.locality, a, b));
  };
  std::vector<Pair> out;
  if (!wanted.involving) {
    for (auto& p : allPairs(d))
      if (inModel(p.first, p.second) && (!s.locality || near(*s.locality, p.first, p.second))) out.push_back(std::move(p));
    return out;
  }
  std::set<Pair> found;
  const auto subjects = candidates(d.subject), objects = candidates(d.object);
  for (const auto& n : *wanted.involving) {
    if (!scene_.contains(n)) continue;
    for (const auto& b : objects)
      if (keep(n, b)) found.emplace(n, b);
    for (const auto& a : subjects)
      if (keep(a, n)) found.emplace(a, n);
  }
  return {found.begin(), found.end()};
}

}  // namespace vantage::core

#include "beliefs/beliefs.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace vantage::core {

Beliefs::Beliefs(const Scene& scene, const Geometry& geometry, BeliefSettings settings)
    : scene_(scene), geometry_(geometry), settings_(std::move(settings)) {}

bool Beliefs::perceivesScene(const EntityId& agent) const {
  if (settings_.perceivers.count(agent)) return true;
  const Entity* e = scene_.find(agent);
  return e && e->kind == EntityKind::Robot;
}

const Belief* Beliefs::of(const EntityId& agent, const EntityId& object) const {
  auto a = beliefs_.find(agent);
  if (a == beliefs_.end()) return nullptr;
  auto b = a->second.find(object);
  return b == a->second.end() ? nullptr : &b->second;
}

bool Beliefs::knownToAll(const EntityId& id) const { return knownToAll(scene_.entity(id)); }

bool Beliefs::knownToAll(const Entity& e) const {
  return sdk::isAgent(e.kind) || (settings_.furniture_known && !e.movable);
}

bool Beliefs::agrees(const EntityId& agent, const EntityId& id) const {
  const Entity* e = scene_.find(id);
  if (!e) return false;
  if (knownToAll(*e) || perceivesScene(agent)) return true;
  const Belief* b = of(agent, id);
  return b && b->located && b->agrees;
}

bool Beliefs::locates(const EntityId& agent, const EntityId& id) const {
  const Entity* e = scene_.find(id);
  if (!e) return false;
  if (knownToAll(*e) || perceivesScene(agent)) return true;
  const Belief* b = of(agent, id);
  return b && b->located;
}

bool Beliefs::agreesOnAll(const EntityId& agent) const {
  if (perceivesScene(agent)) return true;
  auto a = beliefs_.find(agent);
  std::size_t agreeing = 0, tracked = 0;
  if (a != beliefs_.end())
    for (const auto& [id, b] : a->second) agreeing += b.located && b.agrees;
  for (const auto& [id, e] : scene_.all()) tracked += !knownToAll(e);
  return agreeing == tracked;
}

std::vector<EntityId> Beliefs::holders() const {
  std::vector<EntityId> out;
  for (const auto& kv : beliefs_) out.push_back(kv.first);
  return out;
}

void Beliefs::restore(const EntityId& agent, const EntityId& object, Belief b) {
  const Entity& e = scene_.entity(object);
  if (b.kept_shape) {
    b.shape_revision = std::numeric_limits<std::uint64_t>::max();  // no revision of the scene's
    b.world_box = worldBox(*b.kept_shape, localBox(*b.kept_shape), b.pose);
  } else {
    b.shape_revision = e.shape_revision;
    b.world_box = worldBox(e.shape, e.local_box, b.pose);
  }
  b.agrees = equalsScene(b, e);
  beliefs_[agent][object] = std::move(b);
}

void Beliefs::inform(const EntityId& agent, const EntityId& object) { informed_.emplace_back(agent, object); }

void Beliefs::keepShapeOf(const EntityId& id) {
  if (!scene_.contains(id)) return;
  const Entity& e = scene_.entity(id);
  std::shared_ptr<const Shape> copy;
  for (auto& [agent, objects] : beliefs_) {
    auto it = objects.find(id);
    if (it == objects.end() || it->second.kept_shape || it->second.shape_revision != e.shape_revision) continue;
    if (!copy) copy = std::make_shared<const Shape>(e.shape);  // one copy, shared by every belief
    it->second.kept_shape = copy;
  }
}

bool Beliefs::equalsScene(const Belief& b, const Entity& e) const {
  return b.located && b.shape_revision == e.shape_revision && b.pose.matrix() == e.pose.matrix();
}

void Beliefs::perceive(const EntityId& agent, const Entity& object, double time, BeliefChanges& out) {
  Belief& b = beliefs_[agent][object.id];
  b.last_seen = time;
  b.misses = 0;
  const bool fresh = b.shape_revision == 0;  // scene shape revisions start at 1
  if (!fresh && equalsScene(b, object)) {
    if (!b.agrees) {
      b.agrees = true;
      out[agent].objects.insert(object.id);
    }
    return;
  }
  b.pose = object.pose;
  b.shape_revision = object.shape_revision;
  b.kept_shape.reset();
  b.world_box = object.world_box;
  b.located = true;
  b.agrees = true;
  b.perceived_at = time;
  out[agent].objects.insert(object.id);
}

BeliefChanges Beliefs::update(const ChangeSet& changes, const std::vector<Perception>& perceptions, double time,
                              Sightings sightings) {
  BeliefChanges out;
  // Objects the scene no longer holds leave every belief: nothing can be said of them.
  for (const auto& id : changes.removed) {
    if (scene_.contains(id)) continue;  // removed and added again in one update
    for (auto& [agent, objects] : beliefs_)
      if (objects.erase(id)) out[agent].objects.insert(id);
  }
  // Agents that (re)appeared: every pair of theirs anew, from what they believed when they left.
  std::set<EntityId> present;
  for (const auto& id : scene_.ids(true)) {
    present.insert(id);
    if (!present_.count(id) || changes.added.count(id)) out[id].everything = true;
    beliefs_[id];  // every agent that ever was holds a belief, empty at first
  }
  present_ = std::move(present);

  std::set<std::pair<EntityId, EntityId>> perceived;
  for (const auto& [agent, object] : informed_) {
    if (!present_.count(agent) || !scene_.contains(object) || perceivesScene(agent) || knownToAll(object)) continue;
    perceive(agent, scene_.entity(object), time, out);
    perceived.emplace(agent, object);
  }
  informed_.clear();
  for (const auto& p : perceptions) {
    if (!(p.ratio > settings_.seen_ratio) || !present_.count(p.agent) || perceivesScene(p.agent)) continue;
    if (!scene_.contains(p.object) || knownToAll(p.object)) continue;
    perceive(p.agent, scene_.entity(p.object), time, out);
    perceived.emplace(p.agent, p.object);
  }

  // The scene moved an object: beliefs of it now agree or differ.
  auto reconsider = [&](const EntityId& id) {
    if (!scene_.contains(id) || knownToAll(id)) return;
    const Entity& e = scene_.entity(id);
    for (auto& [agent, objects] : beliefs_) {
      auto it = objects.find(id);
      if (it == objects.end()) continue;
      const bool agrees = equalsScene(it->second, e);
      if (agrees != it->second.agrees) {
        it->second.agrees = agrees;
        out[agent].objects.insert(id);
      }
    }
  };
  for (const auto& [id, mask] : changes.changed) reconsider(id);
  for (const auto& id : changes.added) reconsider(id);

  // Seeing that something is gone: the believed place in view, unoccluded, and the object
  // not there, for gone_after updates in a row. The same pass lists what each agent believes
  // elsewhere than it is (differing()).
  differing_.clear();
  for (auto& [agent, objects] : beliefs_) {
    if (!present_.count(agent) || perceivesScene(agent)) continue;
    auto& differs = differing_[agent];
    for (auto& held : objects) {
      const EntityId& id = held.first;
      Belief& b = held.second;
      if (!b.located) continue;
      const bool undecided = (sightings.undecided && sightings.undecided->count({id, agent})) ||
                             (sightings.decided_now && !sightings.decided_now->count({id, agent}));
      if (!perceived.count({agent, id}) && !undecided) {
        const bool there = b.agrees || scene_.entity(id).world_box.intersects(b.world_box);
        if (there || !placeInView(agent, b)) {
          if (b.misses != 0) recounted_.emplace(agent, id);
          b.misses = 0;
        } else if (recounted_.emplace(agent, id), ++b.misses >= settings_.gone_after) {
          b.located = false;
          b.agrees = false;
          b.misses = 0;
          out[agent].objects.insert(id);
          continue;
        }
      }
      if (!b.agrees && !knownToAll(id)) differs.push_back(&held);
    }
  }
  return out;
}

const std::vector<const Beliefs::Held*>& Beliefs::differing(const EntityId& agent) const {
  static const std::vector<const Held*> kNone;
  auto it = differing_.find(agent);
  return it == differing_.end() ? kNone : it->second;
}

bool Beliefs::placeInView(const EntityId& agent, const Belief& belief) const {
  // An absence is noticed where the agent looks (its field of attention), or anywhere it sees.
  const auto eyes =
      geometry_.viewpoint(agent, settings_.absence_in_attention ? sdk::ViewKind::Attention : sdk::ViewKind::Eyes);
  if (!eyes) return false;
  const Vec3 eye = eyes->pose.translation();
  const Eigen::Matrix3d to_camera = eyes->pose.linear().transpose();
  const double half_h = 0.5 * eyes->field.horizontal_deg * M_PI / 180.0;
  const double half_v = 0.5 * eyes->field.vertical_deg * M_PI / 180.0;
  auto inField = [&](const Vec3& local) {
    if (local.x() <= 0.0) return false;
    if (eyes->field.shape == sdk::ViewField::Shape::Cone)
      return std::acos(std::clamp(local.normalized().x(), -1.0, 1.0)) <= half_h;
    return std::abs(std::atan2(local.y(), local.x())) <= half_h && std::abs(std::atan2(local.z(), local.x())) <= half_v;
  };
  // A 3 x 3 x 3 grid over the believed box, inside it: the place, not its surroundings.
  int total = 0, clear = 0;
  const Vec3 lo = belief.world_box.min, size = belief.world_box.size();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) {
        const Vec3 point = lo + Vec3((i + 0.5) / 3.0 * size.x(), (j + 0.5) / 3.0 * size.y(), (k + 0.5) / 3.0 * size.z());
        ++total;
        const Vec3 ray = point - eye;
        const double length = ray.norm();
        if (length < 1e-9 || !inField(to_camera * ray)) continue;
        const auto hit = geometry_.rays().cast(eye, ray / length, agent, eyes->ignored_parts);
        if (!hit || hit->distance >= length - 1e-3) ++clear;
      }
  return total > 0 && static_cast<double>(clear) / total > settings_.seen_ratio;
}

// BeliefView

void BeliefView::check(const EntityId& id) const {
  if (!contains(id)) throw std::out_of_range("no entity '" + id + "' in the belief of '" + agent_ + "'");
}

const Belief* BeliefView::differing(const EntityId& id) const {
  check(id);
  if (beliefs_.agrees(agent_, id)) return nullptr;
  return beliefs_.of(agent_, id);
}

std::vector<EntityId> BeliefView::entities() const {
  std::vector<EntityId> out;
  for (const auto& id : scene_.entities())
    if (beliefs_.locates(agent_, id)) out.push_back(id);
  return out;
}

bool BeliefView::contains(const EntityId& id) const { return beliefs_.locates(agent_, id); }

std::vector<BeliefView::Located> BeliefView::located() const {
  // The same rules as Beliefs::locates() and Beliefs::agrees(), read in one merge.
  std::vector<Located> out;
  out.reserve(scene_.all().size());
  const bool whole_scene = beliefs_.perceivesScene(agent_);
  const bool furniture_known = beliefs_.settings().furniture_known;
  const std::map<EntityId, Belief>* held = beliefs_.heldBy(agent_);
  std::map<EntityId, Belief>::const_iterator next;
  if (held) next = held->begin();
  for (const auto& [id, e] : scene_.all()) {
    const Belief* belief = nullptr;
    if (held) {
      while (next != held->end() && next->first < id) ++next;
      if (next != held->end() && next->first == id) belief = &next->second;
    }
    const bool known = whole_scene || sdk::isAgent(e.kind) || (furniture_known && !e.movable);
    if (!known && !(belief && belief->located)) continue;
    const bool agrees = known || belief->agrees;
    out.push_back({&id, agrees ? e.world_box : belief->world_box, e.kind});
  }
  return out;
}

EntityKind BeliefView::kind(const EntityId& id) const {
  check(id);
  return scene_.kind(id);
}

bool BeliefView::movable(const EntityId& id) const {
  check(id);
  return scene_.movable(id);
}

Pose BeliefView::pose(const EntityId& id) const {
  if (const Belief* b = differing(id)) return b->pose;
  return scene_.pose(id);
}

const Shape& BeliefView::shape(const EntityId& id) const {
  if (const Belief* b = differing(id); b && b->kept_shape) return *b->kept_shape;
  return scene_.shape(id);
}

sdk::Aabb BeliefView::box(const EntityId& id) const {
  if (const Belief* b = differing(id)) return b->world_box;
  return scene_.box(id);
}

sdk::AgentState BeliefView::agent(const EntityId& id) const {
  check(id);
  return scene_.agent(id);
}

// BeliefGeometry

double BeliefGeometry::distance(const EntityId& a, const EntityId& b) const {
  auto placed = [&](const EntityId& id) {
    Placement p{&scene_.entity(id), view_.pose(id), nullptr};
    if (const Belief* belief = beliefs_.agrees(view_.agent(), id) ? nullptr : beliefs_.of(view_.agent(), id))
      p.shape = belief->kept_shape.get();
    return p;
  };
  return geometry_.distanceBetween(placed(a), placed(b));
}

namespace {
[[noreturn]] void sceneOnly(const char* query) {
  throw std::logic_error(std::string("a relation that reads beliefs asked for ") + query +
                         ", which is what an agent can do now: declare reads = Reads::Scene to use it");
}
}  // namespace

std::optional<sdk::Viewpoint> BeliefGeometry::viewpoint(const EntityId&, sdk::ViewKind) const { sceneOnly("a viewpoint"); }
sdk::Visibility BeliefGeometry::visibility(const EntityId&, const sdk::Viewpoint&, const EntityId&, double) const {
  sceneOnly("visibility");
}
std::optional<EntityId> BeliefGeometry::alongAxis(const EntityId&, const sdk::Viewpoint&) const {
  sceneOnly("what lies along an axis");
}
sdk::Reach BeliefGeometry::reach(const EntityId&, const EntityId&, const sdk::ReachOptions&) const {
  sceneOnly("reachability");
}

}  // namespace vantage::core

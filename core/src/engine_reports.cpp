// What the engine reports besides facts: where an agent's beliefs and the scene disagree, the
// scene's state, and the diagnostics of core/include/vantage/diagnostics.hpp.
#include <algorithm>
#include <set>
#include <sstream>
#include <tuple>

#include "engine_impl.hpp"
#include "vantage/diagnostics.hpp"
#include "vantage/error.hpp"

namespace vantage {

std::vector<Divergence> Engine::divergences(const std::string& agent) const {
  const core::Scene& scene = impl_->scene;
  if (!scene.contains(agent) || !sdk::isAgent(scene.kind(agent)))
    throw UsageError("agent", "no agent '" + agent + "' in the scene");
  std::vector<Divergence> out;
  if (!impl_->beliefs || impl_->beliefs->perceivesScene(agent)) return out;
  using Key = std::pair<std::string, std::string>;  // subject, predicate
  std::map<Key, std::pair<std::set<std::string>, std::set<std::string>>> sides;  // believed, actual
  std::set<std::tuple<std::string, std::string, std::string>> held, actual;
  for (const auto& f : impl_->scheduler.heldBy(agent)) held.emplace(f.subject, f.predicate, f.object);
  for (const auto& f : impl_->scheduler.sceneFactsFor(agent)) actual.emplace(f.subject, f.predicate, f.object);
  for (const auto& [s, p, o] : held)
    if (!actual.count({s, p, o})) sides[{s, p}].first.insert(o);
  for (const auto& [s, p, o] : actual)
    if (!held.count({s, p, o})) sides[{s, p}].second.insert(o);
  for (const auto& [key, objects] : sides) {
    Divergence d;
    d.agent = agent;
    d.subject = key.first;
    d.predicate = key.second;
    d.believed.assign(objects.first.begin(), objects.first.end());
    d.actual.assign(objects.second.begin(), objects.second.end());
    if (const core::Belief* b = impl_->beliefs->of(agent, d.subject)) {
      d.subject_located = b->located;
      d.subject_last_perceived = b->last_seen;
    }
    out.push_back(std::move(d));
  }
  // What the agent wrongly believes first, then what it does not know.
  std::stable_sort(out.begin(), out.end(),
                   [](const Divergence& a, const Divergence& b) { return !a.believed.empty() && b.believed.empty(); });
  return out;
}

std::string Divergence::text() const {
  auto list = [](const std::vector<std::string>& v) {
    std::string out;
    for (std::size_t i = 0; i < v.size(); ++i) out += (i == 0 ? "" : i + 1 == v.size() ? " and " : ", ") + v[i];
    return out;
  };
  std::ostringstream out;
  if (!believed.empty()) out << agent << " believes " << subject << " " << predicate << " " << list(believed);
  else if (!subject_last_perceived) out << agent << " has not perceived " << subject;
  else if (!subject_located) out << agent << " does not know where " << subject << " is";
  else out << agent << " does not know " << subject << " " << predicate << " " << list(actual);
  out << "; " << (actual.empty() ? "it does not hold" : "it " + predicate + " " + list(actual));
  if (subject_last_perceived)
    out << " (" << agent << " last perceived " << subject << " at t=" << *subject_last_perceived << ")";
  return out.str();
}

std::vector<EntityState> Engine::sceneState() const {
  std::vector<EntityState> out;
  out.reserve(impl_->scene.all().size());
  for (const auto& [id, e] : impl_->scene.all()) {
    EntityState s;
    s.id = id;
    s.kind = e.kind;
    s.pose = e.pose;
    s.shape = &e.shape;
    s.movable = e.movable;
    s.color = e.color;
    s.box = e.world_box;
    s.revision = e.revision;
    s.shape_revision = e.shape_revision;
    if (e.body) {
      s.agent = e.agent;
      for (const auto& p : e.body->parts) s.parts.push_back({p.name, p.shape, p.pose});
      s.eyes = e.body->eyes;
      s.attention = e.body->attention;
      s.pointing = e.body->pointing;
    }
    out.push_back(std::move(s));
  }
  return out;
}

std::vector<std::string> Engine::incrementalDiscrepancies() const {
  auto describe = [](const sdk::Fact& f) {
    return "[" + (f.model.empty() ? std::string("*") : f.model) + "] " + f.subject + " " + f.predicate + " " + f.object;
  };
  std::set<std::string> incremental, full;
  for (const auto& f : impl_->scheduler.currentFacts()) incremental.insert(describe(f));
  for (const auto& f : impl_->scheduler.recomputeFromScratch()) full.insert(describe(f));
  std::vector<std::string> out;
  for (const auto& f : incremental)
    if (!full.count(f)) out.push_back("stale: " + f);
  for (const auto& f : full)
    if (!incremental.count(f)) out.push_back("missing: " + f);
  return out;
}

namespace {
std::vector<sdk::Fact> sortedFacts(std::vector<sdk::Fact> facts) {
  std::sort(facts.begin(), facts.end(), [](const sdk::Fact& a, const sdk::Fact& b) {
    return std::tie(a.model, a.subject, a.predicate, a.object) < std::tie(b.model, b.subject, b.predicate, b.object);
  });
  return facts;
}
}  // namespace

std::vector<sdk::Fact> Diagnostics::recomputeAll(Recompute method) const {
  return sortedFacts(engine_.impl_->scheduler.recomputeFromScratch(method == Recompute::Naive));
}
std::vector<sdk::Fact> Diagnostics::statedFacts() const { return sortedFacts(engine_.impl_->scheduler.currentFacts()); }
std::uint64_t Diagnostics::raysCast() const { return engine_.impl_->geometry.rays().raysCast(); }
std::uint64_t Diagnostics::ikSolves() const { return engine_.impl_->geometry.ikSolves(); }
double Diagnostics::ikSeconds() const { return engine_.impl_->geometry.ikSeconds(); }
KeptViewStats Diagnostics::keptViews() const {
  const auto& views = engine_.impl_->geometry.keptViews();
  const auto s = views.stats();
  return {s.bytes, s.views, views.limit(), s.leases, s.evictions, s.misses_after_eviction};
}

RayThroughput Diagnostics::measureRayThroughput(std::size_t rays, unsigned seed) const {
  auto& impl = *engine_.impl_;  // sync() brings the ray scene up to date first
  impl.geometry.sync();
  std::vector<Vec3> eyes, targets_min, targets_max;
  for (const auto& [id, e] : impl.scene.all()) {
    if (e.body) eyes.push_back(e.body->eyes.pose.translation());
    else if (!std::holds_alternative<sdk::NoShape>(e.shape)) {
      targets_min.push_back(e.world_box.min);
      targets_max.push_back(e.world_box.max);
    }
  }
  if (eyes.empty() || targets_min.empty()) return {};
  const auto [single, packet] = impl.geometry.rays().throughput(eyes, targets_min, targets_max, rays, seed,
                                                                 impl.scheduler.threads());
  return {single, packet, static_cast<std::uint64_t>(rays)};
}

SceneGeometry Diagnostics::sceneGeometry() const {
  const auto& scene = engine_.impl_->scene;
  SceneGeometry out;
  core::appendWorldTriangles(scene, out.vertices, out.triangles);
  for (const auto& [id, e] : scene.all()) {
    if (e.body) out.eyes.push_back({id, e.body->eyes.pose, e.body->eyes.field});
    else if (!std::holds_alternative<sdk::NoShape>(e.shape)) out.objects.push_back(e.world_box);
  }
  return out;
}

void Diagnostics::keepDeferredLags() const { engine_.impl_->scheduler.keepOwedLags(true); }

std::vector<double> Diagnostics::takeDeferredLags() const { return engine_.impl_->scheduler.takeOwedLags(); }

std::map<std::string, std::uint64_t> Diagnostics::lastStepEvaluations() const {
  const auto& impl = *engine_.impl_;
  std::map<std::string, std::uint64_t> out;
  for (const auto& name : impl.scheduler.relationNames()) out[name] = impl.scheduler.stats(name).last_step_evaluations;
  return out;
}

}  // namespace vantage

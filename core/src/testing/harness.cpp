// The unit-test host for one relation: the core's real scene, geometry and scheduler.
#include "vantage/sdk/testing/harness.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "binding/binding.hpp"
#include "queries/geometry.hpp"
#include "world/admission.hpp"
#include "loading/plugin_loader.hpp"
#include "world/scene.hpp"
#include "scheduling/scheduler.hpp"

namespace vantage::sdk::testing {

struct HarnessBase::Impl {
  core::Scene scene;
  core::Geometry geometry{scene};
  core::Scheduler scheduler{scene, geometry};
  std::string name;
  std::vector<std::string> violations;
  double time = 0.0;

  // Every change through the admission a deployment's perception gets: the same checks,
  // the same errors (UsageError naming the field), the same entities built.
  void apply(const PerceptionUpdate& update) { core::admit(scene, update, {}).applyTo(scene); }

  void add(const EntitySpec& spec) {
    PerceptionUpdate u;
    if (isAgent(spec.kind)) {
      AgentSpec a;
      a.id = spec.id;
      a.kind = spec.kind;
      a.pose = spec.pose;
      a.state = spec.agent;
      u.add_agents.push_back({std::move(a), "entity '" + spec.id + "'"});
    } else {
      ObjectSpec o;
      o.id = spec.id;
      o.shape = spec.shape;
      o.pose = spec.pose;
      o.movable = spec.movable;
      u.add_objects.push_back({std::move(o), "entity '" + spec.id + "'"});
    }
    apply(u);
  }

  void change(AgentUpdate change, const std::string& what) {
    PerceptionUpdate u;
    const std::string field = what + " of '" + change.id + "'";
    u.agents.push_back({std::move(change), field});
    apply(u);
  }

  Delta toDelta(const std::vector<core::BaseChange>& changes) {
    std::vector<Fact> added, removed;
    for (const auto& c : changes) {
      if (c.op == core::BaseChange::Op::Add) added.push_back(c.fact);
      if (c.op == core::BaseChange::Op::Remove) removed.push_back(c.fact);
    }
    return {FactSet{std::move(added)}, FactSet{std::move(removed)}};
  }
};

HarnessBase::HarnessBase(RelationDescriptor descriptor, std::unique_ptr<Relation> relation, const SceneSpec& scene,
                         const std::map<std::string, double>& parameters, unsigned threads)
    : impl_(std::make_unique<Impl>()) {
  if (std::string why = core::validateDescriptor(descriptor); !why.empty())
    throw std::invalid_argument("invalid descriptor for '" + descriptor.name + "': " + why);
  // Bound as a deployment binds it: the same parameter checks, the same configuration and
  // the same checks of what the relation promises (its locality).
  const std::map<std::string, double> values = core::parameterValues(descriptor, parameters);
  try {
    if (!relation) throw std::runtime_error("no relation was given");
    core::configureRelation(*relation, values);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument("relation '" + descriptor.name + "' rejected its configuration: " + e.what());
  }
  impl_->name = descriptor.name;
  core::RelationSlot slot;
  slot.trigger = descriptor.trigger;
  slot.period = descriptor.period;
  slot.descriptor = std::move(descriptor);
  slot.relation = std::move(relation);
  impl_->scheduler.add(std::move(slot));
  impl_->scheduler.setAudit(threads <= 1);
  impl_->scheduler.setThreads(threads);
  for (const auto& e : scene.entities) impl_->add(e);
  step();
}

HarnessBase::~HarnessBase() = default;

FactSet HarnessBase::facts() const { return FactSet{impl_->scheduler.currentFacts(true)}; }

void HarnessBase::move(const EntityId& id, const Vec3& xyz, const Vec3& rpy_deg) { move(id, poseAt(xyz, rpy_deg)); }
void HarnessBase::move(const EntityId& id, const Pose& pose) {
  PerceptionUpdate u;
  u.moves.push_back({{id, pose}, "move '" + id + "'"});
  impl_->apply(u);
}
void HarnessBase::add(const EntitySpec& entity) { impl_->add(entity); }
void HarnessBase::remove(const EntityId& id) {
  PerceptionUpdate u;
  u.remove.push_back({id, "remove '" + id + "'"});
  impl_->apply(u);
}
void HarnessBase::gaze(const EntityId& agent, std::optional<Vec3> target) {
  AgentUpdate a;
  a.id = agent;
  a.gaze_set = true;
  a.gaze = target;
  impl_->change(std::move(a), "gaze");
}
void HarnessBase::point(const EntityId& agent, std::optional<Pointing> pointing) {
  AgentUpdate a;
  a.id = agent;
  a.pointing_set = true;
  a.pointing = std::move(pointing);
  impl_->change(std::move(a), "pointing");
}

Delta HarnessBase::step() {
  impl_->time += 1.0;
  return impl_->toDelta(impl_->scheduler.step(impl_->scene.takeChanges(), impl_->time));
}

Delta HarnessBase::query(const EntityId& subject, const EntityId& object) {
  auto changes = impl_->scheduler.step(impl_->scene.takeChanges(), impl_->time);
  auto answer = impl_->scheduler.query(impl_->name, subject, object, impl_->time);
  changes.insert(changes.end(), answer.begin(), answer.end());
  return impl_->toDelta(changes);
}

Delta HarnessBase::query(const std::vector<std::pair<EntityId, EntityId>>& pairs) {
  auto changes = impl_->scheduler.step(impl_->scene.takeChanges(), impl_->time);
  auto answer = impl_->scheduler.queryMany(impl_->name, pairs, impl_->time);
  changes.insert(changes.end(), answer.begin(), answer.end());
  return impl_->toDelta(changes);
}

FactSet HarnessBase::recomputed() const { return FactSet{impl_->scheduler.recomputeFromScratch()}; }

FactSet HarnessBase::recomputedLocally() const { return FactSet{impl_->scheduler.recomputeFromScratch(false)}; }

std::vector<std::string> HarnessBase::auditViolations() const {
  std::vector<std::string> out = impl_->scheduler.auditViolations();
  for (const auto& f : impl_->scheduler.failures())
    out.push_back(f.relation + "(" + f.subject + ", " + f.object + "): " + f.message);
  return out;
}

std::size_t HarnessBase::lastEvaluations() const { return impl_->scheduler.stats(impl_->name).last_step_evaluations; }

std::vector<std::string> HarnessBase::contractViolations() const {
  std::vector<std::string> out = auditViolations();
  if (impl_->scheduler.trigger(impl_->name) != Trigger::OnDemand) {
    auto describe = [](const Fact& f) { return f.model + "|" + f.subject + " " + f.predicate + " " + f.object; };
    std::set<std::string> inc, full;
    for (const auto& f : impl_->scheduler.currentFacts()) inc.insert(describe(f));
    for (const auto& f : impl_->scheduler.recomputeFromScratch()) full.insert(describe(f));
    for (const auto& f : inc)
      if (!full.count(f)) out.push_back("incremental state has '" + f + "', a recomputation does not");
    for (const auto& f : full)
      if (!inc.count(f)) out.push_back("a recomputation has '" + f + "', the incremental state does not");
    // Determinism: two recomputations agree.
    std::set<std::string> again;
    for (const auto& f : impl_->scheduler.recomputeFromScratch()) again.insert(describe(f));
    if (again != full) out.push_back("two evaluations of the same scene differ: not deterministic");
  }
  return out;
}

const SceneView& HarnessBase::scene() const { return impl_->scene; }

}  // namespace vantage::sdk::testing

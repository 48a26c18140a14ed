#pragma once
/// @file harness.hpp
/// @brief RelationHarness: plays the host for one relation in a unit test.
///
/// The harness runs the real scene, geometry back ends and scheduler of the core, with one
/// relation linked into the test. It audits every evaluation: reads of undeclared
/// dependencies and breaches of the fact contract are recorded as violations.
/// @code
/// RelationHarness<IsOn> h{scene};
/// CHECK(h.facts().contains({"CUP", "isOn", "TABLE"}));
/// h.move("CUP", {2.0, 0, 0.05});
/// CHECK(h.step().removed({"CUP", "isOn", "TABLE"}));
/// @endcode
/// Link the test against `vantage::testing`.

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vantage/sdk/fact.hpp"
#include "vantage/sdk/parameters.hpp"
#include "vantage/sdk/relation.hpp"
#include "vantage/sdk/testing/scene_builder.hpp"

namespace vantage::sdk::testing {

/// A fact to look for. Its model means what a Fact's does: "" is every agent's model, an
/// agent's id that agent's model; left out, the pattern matches a fact in any model.
struct FactPattern {
  FactPattern(std::string s, std::string p, std::string o) : subject(std::move(s)), predicate(std::move(p)), object(std::move(o)) {}
  FactPattern(std::string s, std::string p, std::string o, std::string m)
      : subject(std::move(s)), predicate(std::move(p)), object(std::move(o)), model(std::move(m)) {}

  std::string subject;
  std::string predicate;
  std::string object;
  std::optional<std::string> model;  ///< nullopt: any model

  bool matches(const Fact& f) const {
    return (!model || f.model == *model) && f.subject == subject && f.predicate == predicate && f.object == object;
  }
  /// The model as failure messages show it: `every agent`, an agent's id, or `any`.
  std::string modelName() const { return !model ? "any" : model->empty() ? "every agent" : *model; }
};

/// A set of facts, with lookups.
class FactSet {
 public:
  FactSet() = default;
  explicit FactSet(std::vector<Fact> facts) : facts_(std::move(facts)) {}
  bool contains(const FactPattern& p) const {
    for (const auto& f : facts_)
      if (p.matches(f)) return true;
    return false;
  }
  /// On a temporary set (`h.facts().find(...)`), a copy of the matching fact, if any: a
  /// pointer into the temporary would dangle. Both forms test and dereference alike
  /// (`if (f) f->measurement`).
  std::optional<Fact> find(const FactPattern& p) && {
    for (auto& f : facts_)
      if (p.matches(f)) return std::move(f);
    return std::nullopt;
  }
  /// The matching fact, or nullptr.
  const Fact* find(const FactPattern& p) const& {
    for (const auto& f : facts_)
      if (p.matches(f)) return &f;
    return nullptr;
  }
  /// Facts with this predicate.
  std::size_t count(const std::string& predicate) const {
    std::size_t n = 0;
    for (const auto& f : facts_) n += f.predicate == predicate;
    return n;
  }
  std::size_t size() const { return facts_.size(); }
  bool empty() const { return facts_.empty(); }
  const std::vector<Fact>& all() const& { return facts_; }
  /// On a temporary set, a copy (a reference would dangle in a range-for).
  std::vector<Fact> all() && { return std::move(facts_); }
  /// "s p o [model]" per line, for failure messages.
  std::string describe() const {
    std::string out;
    for (const auto& f : facts_)
      out += f.subject + " " + f.predicate + " " + f.object + " [" + (f.model.empty() ? "every agent" : f.model) + "]\n";
    return out;
  }

 private:
  std::vector<Fact> facts_;
};

/// What one step changed.
struct Delta {
  FactSet added_facts;
  FactSet removed_facts;
  bool added(const FactPattern& p) const { return added_facts.contains(p); }
  bool removed(const FactPattern& p) const { return removed_facts.contains(p); }
  bool empty() const { return added_facts.empty() && removed_facts.empty(); }
};

/// The host for one relation instance; see RelationHarness for the typed front.
class HarnessBase {
 public:
  /// Builds the scene, configures the relation with the defaults overridden by
  /// @p parameters, and evaluates every pair once. With @p threads above 1 a concurrent
  /// relation's pairs are spread over that many threads, unaudited (audited evaluations
  /// record what they read, one at a time).
  HarnessBase(RelationDescriptor descriptor, std::unique_ptr<Relation> relation, const SceneSpec& scene,
              const std::map<std::string, double>& parameters = {}, unsigned threads = 1);
  ~HarnessBase();
  HarnessBase(const HarnessBase&) = delete;
  HarnessBase& operator=(const HarnessBase&) = delete;

  /// Everything the relation currently states.
  FactSet facts() const;

  /// @name Scene edits, applied at the next step()
  ///@{
  void move(const EntityId& id, const Vec3& xyz, const Vec3& rpy_deg = Vec3::Zero());
  void move(const EntityId& id, const Pose& pose);
  void add(const EntitySpec& entity);
  void remove(const EntityId& id);
  void gaze(const EntityId& agent, std::optional<Vec3> target);
  void point(const EntityId& agent, std::optional<Pointing> pointing);
  ///@}

  /// Evaluates what changed, as the scheduler would, and returns the difference.
  Delta step();
  /// Evaluates one pair now, whatever the trigger (how queries reach on-demand relations).
  Delta query(const EntityId& subject, const EntityId& object);
  /// Evaluates these pairs now, as one query of the engine does: at once, on the harness's
  /// threads for a concurrent relation.
  Delta query(const std::vector<std::pair<EntityId, EntityId>>& pairs);
  /// Every pair evaluated from scratch, ignoring incremental state.
  FactSet recomputed() const;
  /// The pairs the relation's locality keeps (all, without one) evaluated from scratch, on
  /// the engine's own path (culling, ray packets, the harness's threads).
  FactSet recomputedLocally() const;
  /// Reads of undeclared dependencies and evaluations that threw or broke the fact contract,
  /// so far.
  std::vector<std::string> auditViolations() const;
  /// Pairs evaluated in the last step().
  std::size_t lastEvaluations() const;

  /// Contract breaches seen so far: undeclared reads, evaluations that threw or stated
  /// facts outside the contract, and any difference between the incremental state and a
  /// recomputation from scratch. Empty for a well-behaved relation.
  std::vector<std::string> contractViolations() const;

  /// The view the relation sees (for tests that compute expectations).
  const SceneView& scene() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Host for relation type `R` (with a static `describe()`).
template <class R>
class RelationHarness : public HarnessBase {
 public:
  explicit RelationHarness(const SceneSpec& scene, const std::map<std::string, double>& parameters = {},
                           unsigned threads = 1)
      : HarnessBase(sdk::describe<R>(), std::make_unique<R>(), scene, parameters, threads) {}
};

}  // namespace vantage::sdk::testing

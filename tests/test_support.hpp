#pragma once
// Helpers shared by the cross-cutting tests.

#include <algorithm>
#include <string>
#include <vector>

#include "vantage/engine.hpp"
#include "vantage/sdk/testing/scene_builder.hpp"

namespace vantage::testing {

inline bool hasFact(const std::vector<FactRecord>& facts, const std::string& s, const std::string& p,
                    const std::string& o) {
  return std::any_of(facts.begin(), facts.end(),
                     [&](const FactRecord& f) { return f.subject == s && f.predicate == p && f.object == o; });
}

inline bool changed(const std::vector<FactChange>& changes, FactChange::Op op, const std::string& model,
                    const std::string& s, const std::string& p, const std::string& o) {
  return std::any_of(changes.begin(), changes.end(), [&](const FactChange& c) {
    return c.op == op && c.fact.model == model && c.fact.subject == s && c.fact.predicate == p && c.fact.object == o;
  });
}

// A fact of one model, with no provenance.
inline FactRecord fact(std::string s, std::string p, std::string o, std::string model) {
  FactRecord f;
  f.model = std::move(model);
  f.subject = std::move(s);
  f.predicate = std::move(p);
  f.object = std::move(o);
  return f;
}

inline ObjectSpec box(const std::string& id, Vec3 size, Vec3 at, bool movable = true) {
  return {id, sdk::BoxShape{size}, sdk::testing::poseAt(at), movable};
}

inline AgentSpec human(const std::string& id, Vec3 at, double yaw_deg = 0) {
  AgentSpec a;
  a.id = id;
  a.kind = EntityKind::Human;
  a.pose = sdk::testing::poseAt(at, {0, 0, yaw_deg});
  return a;
}

inline AgentSpec robot(const std::string& id, Vec3 at, double yaw_deg = 0) {
  AgentSpec a = human(id, at, yaw_deg);
  a.kind = EntityKind::Robot;
  return a;
}

// An engine over the real plugin libraries of this build only.
inline EngineOptions realPlugins() {
  EngineOptions o;
  o.plugin_paths = {VANTAGE_TEST_PLUGIN_DIR};
  return o;
}

}  // namespace vantage::testing

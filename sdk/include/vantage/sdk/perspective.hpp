#pragma once
/// @file perspective.hpp
/// @brief What the perspective relations (sees, looksAt, pointsAt) share: their dependencies
/// and the measurement they attach to their facts.

#include <string>
#include <vector>

#include "vantage/sdk/fact.hpp"
#include "vantage/sdk/relation.hpp"
#include "vantage/sdk/scene_view.hpp"

namespace vantage::sdk::perspective {

/// For a relation over (object, agent) computed from the agent's viewpoint: the object's
/// geometry, the agent's pose, body, gaze and pointing, and whatever may come between them.
inline std::vector<Dependency> dependencies() {
  return {{Role::Subject, Aspect::Pose},   {Role::Subject, Aspect::Shape}, {Role::Object, Aspect::Pose},
          {Role::Object, Aspect::Shape},   {Role::Object, Aspect::Gaze},   {Role::Object, Aspect::Pointing},
          {Role::Between, Aspect::Pose},   {Role::Between, Aspect::Shape}, {Role::Between, Aspect::Pointing}};
}

/// The threshold parameter δ of formulas (1) to (3).
inline ParameterSpec thresholdParameter() {
  return {"threshold", ParameterType::Number, 0.5,
          "the share of the object's projection that must be visible (ratio > threshold)", "", 0.0, 1.0};
}

/// Whether furniture (`movable: false`) can be attended or pointed at.
inline ParameterSpec furnitureParameter() {
  return {"furniture", ParameterType::Boolean, 0.0,
          "whether furniture (movable: false) counts; by default attention goes to the objects on it", "", 0.0, 1.0};
}

/// The descriptor the perspective relations share: (object, agent) pairs, moderate cost, on
/// change, the dependencies above; each adds its own name, summary and predicate, and binds
/// thresholdParameter() and any further parameters in its parameters().
inline RelationDescriptor descriptor(std::string name, std::string summary, std::string predicate) {
  RelationDescriptor d;
  d.name = std::move(name);
  d.version = "1.0.0";
  d.summary = std::move(summary);
  d.subject = ArgumentKind::Object;
  d.object = ArgumentKind::Agent;
  d.cost = CostClass::Moderate;
  d.trigger = Trigger::OnChange;
  d.concurrent = true;  // stateless: each pair is one visibility query
  d.dependencies = dependencies();
  d.predicates = {std::move(predicate)};
  return d;
}

/// The visible ratio, the share in the field, the reason, the occluders and the ray count.
inline Measurement measurement(const Visibility& v) {
  std::vector<std::string> occluders;
  for (const auto& [id, share] : v.occluders) occluders.push_back(id);
  return {{"ratio", v.ratio},
          {"in_field", v.in_field},
          {"reason", std::string(toString(v.status))},
          {"occluders", occluders},
          {"samples", static_cast<double>(v.samples)}};
}

}  // namespace vantage::sdk::perspective

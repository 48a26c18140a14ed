#include "sees.hpp"

namespace vantage::plugins {

sdk::RelationDescriptor Sees::describe() {
  return sdk::perspective::descriptor(
      "sees", "O isVisible true|false for A: share of O's projection in A's field of view and not occluded",
      "isVisible");
}

void Sees::evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& object, const sdk::EntityId& agent,
                    sdk::FactSink& out) const {
  const auto eyes = context.geometry.viewpoint(agent, sdk::ViewKind::Eyes);
  if (!eyes) return;
  const sdk::Visibility v = context.geometry.visibility(agent, *eyes, object, threshold_);
  const bool seen = v.status == sdk::Visibility::Status::Seen;
  out.state({.subject = object,
             .predicate = "isVisible",
             .object = seen ? "true" : "false",
             .model = agent,
             .measurement = sdk::perspective::measurement(v)});
}

}  // namespace vantage::plugins

VANTAGE_EXPORT_RELATION(vantage::plugins::Sees)

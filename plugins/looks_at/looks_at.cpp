#include "looks_at.hpp"

namespace vantage::plugins {

sdk::RelationDescriptor LooksAt::describe() {
  sdk::RelationDescriptor d = sdk::perspective::descriptor(
      "looksAt", "A looksAt O: share of O's projection in A's field of attention and not occluded", "looksAt");
  return d;
}

void LooksAt::evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& object, const sdk::EntityId& agent,
                       sdk::FactSink& out) const {
  if (!furniture_ && !context.scene.movable(object)) return;  // attention goes to what is on the table
  const auto attention = context.geometry.viewpoint(agent, sdk::ViewKind::Attention);
  if (!attention) return;
  const sdk::Visibility v = context.geometry.visibility(agent, *attention, object, threshold_);
  if (v.status == sdk::Visibility::Status::Seen)
    out.state({.subject = agent, .predicate = "looksAt", .object = object, .model = agent, .measurement = sdk::perspective::measurement(v)});
}

}  // namespace vantage::plugins

VANTAGE_EXPORT_RELATION(vantage::plugins::LooksAt)

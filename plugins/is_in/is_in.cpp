#include "is_in.hpp"

namespace vantage::plugins {

sdk::RelationDescriptor IsIn::describe() {
  sdk::RelationDescriptor d;
  d.name = "isIn";
  d.version = "1.0.0";
  d.summary = "O1 isIn O2: O1's box inside O2's, within a tolerance";
  d.subject = sdk::ArgumentKind::Object;
  d.object = sdk::ArgumentKind::Object;
  d.cost = sdk::CostClass::Cheap;
  d.trigger = sdk::Trigger::OnChange;
  d.dependencies = sdk::poseAndShapeOfBoth();
  d.predicates = {"isIn"};
  return d;
}

void IsIn::evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& inner, const sdk::EntityId& outer,
                    sdk::FactSink& out) const {
  const sdk::Aabb a = context.scene.box(inner);
  const sdk::Aabb b = context.scene.box(outer);
  if (!sdk::boxes::inside(a, b, tolerance_)) return;
  out.state({.subject = inner, .predicate = "isIn", .object = outer, .measurement = {{"volume_ratio", a.volume() / b.volume()}}});
}

// Inside means overlapping, within the tolerance.
std::optional<sdk::Locality> IsIn::locality() const { return sdk::Locality{tolerance_, 0.0}; }

}  // namespace vantage::plugins

VANTAGE_EXPORT_RELATION(vantage::plugins::IsIn)

#include "is_on.hpp"

namespace vantage::plugins {

sdk::RelationDescriptor IsOn::describe() {
  sdk::RelationDescriptor d;
  d.name = "isOn";
  d.version = "1.0.0";
  d.summary = "O1 isOn O2: O1's centre over O2's box, above its top, its bottom in contact";
  d.subject = sdk::ArgumentKind::Object;
  d.object = sdk::ArgumentKind::Object;
  d.cost = sdk::CostClass::Cheap;
  d.trigger = sdk::Trigger::OnChange;
  d.dependencies = sdk::poseAndShapeOfBoth();
  d.predicates = {"isOn"};
  return d;
}

void IsOn::evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& upper, const sdk::EntityId& lower,
                    sdk::FactSink& out) const {
  const sdk::Aabb a = context.scene.box(upper);
  const sdk::Aabb b = context.scene.box(lower);
  if (!sdk::boxes::restsOn(a, b, contact_tolerance_)) return;
  out.state({.subject = upper, .predicate = "isOn", .object = lower, .measurement = {{"gap", a.min.z() - b.max.z()}}});
}

// Resting on means touching within the tolerance.
std::optional<sdk::Locality> IsOn::locality() const { return sdk::Locality{contact_tolerance_, 0.0}; }

}  // namespace vantage::plugins

VANTAGE_EXPORT_RELATION(vantage::plugins::IsOn)

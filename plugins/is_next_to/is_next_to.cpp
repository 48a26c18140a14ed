#include "is_next_to.hpp"

namespace vantage::plugins {

sdk::RelationDescriptor IsNextTo::describe() {
  sdk::RelationDescriptor d;
  d.name = "isNextTo";
  d.version = "1.0.0";
  d.summary = "O1 isNextTo O2: boxes within half the largest dimension of one of them; not for on/in pairs or furniture";
  d.subject = sdk::ArgumentKind::Object;
  d.object = sdk::ArgumentKind::Object;
  d.symmetric = true;
  d.cost = sdk::CostClass::Cheap;
  d.trigger = sdk::Trigger::OnChange;
  d.dependencies = sdk::poseAndShapeOfBoth();
  d.predicates = {"isNextTo"};
  return d;
}

void IsNextTo::evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& a, const sdk::EntityId& b,
                        sdk::FactSink& out) const {
  const auto& scene = context.scene;
  // Next to the table says nothing: furniture is left out.
  if (!scene.movable(a) || !scene.movable(b)) return;
  const sdk::Aabb box_a = scene.box(a);
  const sdk::Aabb box_b = scene.box(b);
  // Already said better by isOn or isIn.
  if (sdk::boxes::restsOn(box_a, box_b, contact_tolerance_) || sdk::boxes::restsOn(box_b, box_a, contact_tolerance_))
    return;
  if (sdk::boxes::inside(box_a, box_b, containment_tolerance_) ||
      sdk::boxes::inside(box_b, box_a, containment_tolerance_))
    return;
  const bool near_a = box_a.expanded(reach_factor_ * box_a.largestDimension()).intersects(box_b);
  const bool near_b = box_b.expanded(reach_factor_ * box_b.largestDimension()).intersects(box_a);
  if (!near_a && !near_b) return;
  out.state({.subject = a, .predicate = "isNextTo", .object = b, .measurement = {{"gap", box_a.distanceTo(box_b)}}});
}

// Next to means within reach_factor of one's own largest dimension.
std::optional<sdk::Locality> IsNextTo::locality() const { return sdk::Locality{0.0, reach_factor_}; }

}  // namespace vantage::plugins

VANTAGE_EXPORT_RELATION(vantage::plugins::IsNextTo)

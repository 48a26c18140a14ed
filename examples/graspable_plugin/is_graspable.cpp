#include "is_graspable.hpp"

#include <algorithm>

vantage::sdk::RelationDescriptor IsGraspable::describe() {
  vantage::sdk::RelationDescriptor d;
  d.name = "isGraspable";
  d.version = "0.2.0";
  d.summary = "O isGraspable A: O's narrowest horizontal side fits A's hand";
  d.subject = vantage::sdk::ArgumentKind::Object;
  d.object = vantage::sdk::ArgumentKind::Agent;
  d.cost = vantage::sdk::CostClass::Cheap;
  d.trigger = vantage::sdk::Trigger::OnChange;
  d.concurrent = true;  // reads only its context
  d.dependencies = {{vantage::sdk::Role::Subject, vantage::sdk::Aspect::Pose},
                    {vantage::sdk::Role::Subject, vantage::sdk::Aspect::Shape}};
  d.predicates = {"isGraspable"};
  return d;
}

void IsGraspable::evaluate(const vantage::sdk::EvaluationContext& context, const vantage::sdk::EntityId& object,
                           const vantage::sdk::EntityId& agent, vantage::sdk::FactSink& out) const {
  if (!context.scene.movable(object)) return;  // furniture is not picked up
  const vantage::sdk::Vec3 size = context.scene.box(object).size();
  const double narrowest = std::min(size.x(), size.y());
  const double aperture =
      context.scene.kind(agent) == vantage::sdk::EntityKind::Human ? human_aperture_ : robot_aperture_;
  if (narrowest <= aperture && size.maxCoeff() <= max_length_)
    out.state({.subject = object, .predicate = "isGraspable", .object = "true", .model = agent, .measurement = {{"width", narrowest}}});
}

VANTAGE_EXPORT_RELATION(IsGraspable)

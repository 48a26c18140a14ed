#include "points_at.hpp"

namespace vantage::plugins {

sdk::RelationDescriptor PointsAt::describe() {
  sdk::RelationDescriptor d = sdk::perspective::descriptor(
      "pointsAt", "A pointsAt O: the finger's axis meets O first, or O's unoccluded share of the pointing cone passes the threshold",
      "pointsAt");
  d.version = "1.1.0";  // the axis rule
  return d;
}

void PointsAt::evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& object, const sdk::EntityId& agent,
                        sdk::FactSink& out) const {
  if (!furniture_ && !context.scene.movable(object)) return;  // attention goes to what is on the table
  auto finger = context.geometry.viewpoint(agent, sdk::ViewKind::Pointing);
  if (!finger) return;  // not pointing
  finger->field = {sdk::ViewField::Shape::Cone, aperture_, aperture_};
  // What the finger's axis meets first is pointed at, however close and however little of it
  // the cone covers; off the axis, the cone's share decides (several objects may hold).
  const bool on_axis = context.geometry.alongAxis(agent, *finger) == object;
  const sdk::Visibility v = context.geometry.visibility(agent, *finger, object, threshold_);
  if (on_axis || v.status == sdk::Visibility::Status::Seen) {
    sdk::Measurement m = sdk::perspective::measurement(v);
    m.emplace_back("on_axis", on_axis);
    out.state({.subject = agent, .predicate = "pointsAt", .object = object, .model = agent, .measurement = std::move(m)});
  }
}

}  // namespace vantage::plugins

VANTAGE_EXPORT_RELATION(vantage::plugins::PointsAt)

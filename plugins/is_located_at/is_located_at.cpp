#include "is_located_at.hpp"

#include <cmath>
#include <stdexcept>

namespace vantage::plugins {

sdk::RelationDescriptor IsLocatedAt::describe() {
  sdk::RelationDescriptor d;
  d.name = "isLocatedAt";
  d.version = "1.0.0";
  d.summary = "O isLocatedAt front|left|back|right of A (in A's model), and O isNear / isFar A";
  d.subject = sdk::ArgumentKind::Object;
  d.object = sdk::ArgumentKind::Agent;
  d.cost = sdk::CostClass::Cheap;
  d.trigger = sdk::Trigger::OnChange;
  d.dependencies = {{sdk::Role::Subject, sdk::Aspect::Pose},
                    {sdk::Role::Subject, sdk::Aspect::Shape},
                    {sdk::Role::Object, sdk::Aspect::Pose}};
  // Where the object is relative to A, as A believes it: its last perceived place.
  d.reads = sdk::Reads::Belief;
  d.predicates = {"isLocatedAt", "isNear", "isFar"};
  return d;
}

std::string IsLocatedAt::sectorName(double bearing_deg, int sectors) {
  static const std::vector<std::string> four{"front", "left", "back", "right"};
  static const std::vector<std::string> eight{"front", "front_left", "left", "back_left",
                                              "back",  "back_right", "right", "front_right"};
  const double width = 360.0 / sectors;
  // Sector k spans [k*w - w/2, k*w + w/2) counter-clockwise from the heading, so a bearing
  // exactly on a boundary belongs to the sector counter-clockwise of it.
  const double shifted = std::fmod(std::fmod(bearing_deg + width / 2.0, 360.0) + 360.0, 360.0);
  const int k = static_cast<int>(std::floor(shifted / width)) % sectors;
  return (sectors == 8 ? eight : four)[static_cast<std::size_t>(k)];
}

void IsLocatedAt::evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& object,
                           const sdk::EntityId& agent, sdk::FactSink& out) const {
  const sdk::Pose base = context.scene.pose(agent);
  const sdk::Vec3 local = base.inverse() * context.scene.box(object).center();
  const double distance = std::hypot(local.x(), local.y());
  out.state({.subject = object,
             .predicate = distance <= near_distance_ ? "isNear" : "isFar",
             .object = agent,
             .model = agent,
             .measurement = {{"distance", distance}}});
  if (distance < 1e-9) return;  // at the agent's own position: no bearing
  const double bearing = std::atan2(local.y(), local.x()) * 180.0 / M_PI;
  out.state({.subject = object,
             .predicate = "isLocatedAt",
             .object = sectorName(bearing, sectors_),
             .model = agent,
             .measurement = {{"bearing", bearing}, {"distance", distance}}});
}

}  // namespace vantage::plugins

VANTAGE_EXPORT_RELATION(vantage::plugins::IsLocatedAt)

#include "reachable.hpp"

#include <cstdio>

namespace vantage::plugins {

sdk::RelationDescriptor Reachable::describe() {
  sdk::RelationDescriptor d;
  d.name = "reachable";
  d.version = "2.0.0";
  d.summary = "O isReachable true|false+|false- for A: a collision-free posture puts A's hand within tolerance of O";
  d.subject = sdk::ArgumentKind::Object;
  d.object = sdk::ArgumentKind::Agent;
  d.cost = sdk::CostClass::Expensive;
  d.trigger = sdk::Trigger::OnDemand;
  d.concurrent = true;  // each pair is one reach query, safe to run alongside others
  // Anything may get in the arm's way: under an on_change trigger every motion re-evaluates.
  d.dependencies = sdk::poseAndShapeOfBoth();
  d.dependencies.push_back({sdk::Role::AnyEntity, sdk::Aspect::Pose});
  d.dependencies.push_back({sdk::Role::AnyEntity, sdk::Aspect::Shape});
  d.predicates = {"isReachable"};
  return d;
}

void Reachable::evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& object,
                         const sdk::EntityId& agent, sdk::FactSink& out) const {
  const sdk::Reach r = context.geometry.reach(agent, object, options_);
  sdk::Measurement m{{"distance", r.distance}, {"end_effector", r.end_effector}, {"blockers", r.blockers},
                     {"solved", r.solved},     {"solves", static_cast<double>(r.solves)}};
  if (r.status == sdk::Reach::Status::InCollision) m.emplace_back("depth", r.depth);
  if (!r.reason.empty()) m.emplace_back("reason", r.reason);
  if (!r.start_overlaps.empty()) {
    // What the body overlapped before reaching (tolerated): `TABLE:0.015`, per entity.
    std::vector<std::string> overlaps;
    for (const auto& o : r.start_overlaps) {
      char depth[32];
      std::snprintf(depth, sizeof depth, "%.4f", o.depth);
      overlaps.push_back(o.entity + ":" + depth);
    }
    m.emplace_back("start_overlap", overlaps);
  }
  if (!r.posture.empty()) {
    // The posture found (or the least-penetrating one), so that a caller can execute,
    // display or check it: the chain's joints, their values, and the end effector's pose.
    m.emplace_back("joints", r.joints);
    m.emplace_back("posture", r.posture);
    const Eigen::Quaterniond q(r.end_effector_pose.linear());
    const sdk::Vec3 p = r.end_effector_pose.translation();
    m.emplace_back("end_effector_pose", std::vector<double>{p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()});
  }
  out.state({.subject = object, .predicate = "isReachable", .object = sdk::toString(r.status), .model = agent, .measurement = std::move(m)});
}

}  // namespace vantage::plugins

VANTAGE_EXPORT_RELATION(vantage::plugins::Reachable)

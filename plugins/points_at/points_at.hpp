#pragma once
// pointsAt(A, O, δ): A pointsAt O in A's model (paper formula 3), from the pointing finger.

#include <vantage/sdk/sdk.hpp>

namespace vantage::plugins {

class PointsAt final : public sdk::ParameterizedRelation<PointsAt> {
 public:
  static sdk::RelationDescriptor describe();
  static void parameters(sdk::ParameterBinder<PointsAt>& p) {
    p.bind(sdk::perspective::thresholdParameter(), &PointsAt::threshold_);
    p.bind(sdk::perspective::furnitureParameter(), &PointsAt::furniture_);
    p.number("aperture", &PointsAt::aperture_, 30.0, "full opening of the pointing cone", "deg", 1.0, 180.0);
  }
  void evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& object, const sdk::EntityId& agent,
                sdk::FactSink& out) const override;

 private:
  double threshold_{};  // set by configure(), from parameters()
  bool furniture_{};  // set by configure(), from parameters()
  double aperture_{};  // set by configure(), from parameters()
};

}  // namespace vantage::plugins

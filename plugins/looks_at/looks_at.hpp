#pragma once
// looksAt(A, O, δ): A looksAt O in A's model (paper formula 2), in the field of attention.

#include <vantage/sdk/sdk.hpp>

namespace vantage::plugins {

class LooksAt final : public sdk::ParameterizedRelation<LooksAt> {
 public:
  static sdk::RelationDescriptor describe();
  static void parameters(sdk::ParameterBinder<LooksAt>& p) {
    p.bind(sdk::perspective::thresholdParameter(), &LooksAt::threshold_);
    p.bind(sdk::perspective::furnitureParameter(), &LooksAt::furniture_);
  }
  void evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& object, const sdk::EntityId& agent,
                sdk::FactSink& out) const override;

 private:
  double threshold_{};  // set by configure(), from parameters()
  bool furniture_{};  // set by configure(), from parameters()
};

}  // namespace vantage::plugins

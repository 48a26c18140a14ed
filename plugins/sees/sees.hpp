#pragma once
// sees(A, O, δ): O isVisible true|false in A's model (paper formula 1).

#include <vantage/sdk/sdk.hpp>

namespace vantage::plugins {

class Sees final : public sdk::ParameterizedRelation<Sees> {
 public:
  static sdk::RelationDescriptor describe();
  static void parameters(sdk::ParameterBinder<Sees>& p) {
    p.bind(sdk::perspective::thresholdParameter(), &Sees::threshold_);
  }
  void evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& object, const sdk::EntityId& agent,
                sdk::FactSink& out) const override;

 private:
  double threshold_{};  // set by configure(), from parameters()
};

}  // namespace vantage::plugins

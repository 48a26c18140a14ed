#pragma once
// isIn(O1, O2): O1's box inside O2's (paper formula 6).

#include <vantage/sdk/sdk.hpp>

namespace vantage::plugins {

class IsIn final : public sdk::ParameterizedRelation<IsIn> {
 public:
  static sdk::RelationDescriptor describe();
  static void parameters(sdk::ParameterBinder<IsIn>& p) {
    p.bind(sdk::boxes::containmentToleranceParameter(), &IsIn::tolerance_);
  }
  void evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& inner, const sdk::EntityId& outer,
                sdk::FactSink& out) const override;
  std::optional<sdk::Locality> locality() const override;

 private:
  double tolerance_{};  // set by configure(), from parameters()
};

}  // namespace vantage::plugins

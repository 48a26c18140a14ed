#pragma once
// isOn(O1, O2): O1 rests on top of O2 (paper formula 5, with contact).

#include <vantage/sdk/sdk.hpp>

namespace vantage::plugins {

class IsOn final : public sdk::ParameterizedRelation<IsOn> {
 public:
  static sdk::RelationDescriptor describe();
  static void parameters(sdk::ParameterBinder<IsOn>& p) {
    p.bind(sdk::boxes::contactToleranceParameter(), &IsOn::contact_tolerance_);
  }
  void evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& upper, const sdk::EntityId& lower,
                sdk::FactSink& out) const override;
  std::optional<sdk::Locality> locality() const override;

 private:
  double contact_tolerance_{};  // set by configure(), from parameters()
};

}  // namespace vantage::plugins

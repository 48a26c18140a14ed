#pragma once
// isNextTo(O1, O2): the boxes are closer than half the larger one's largest dimension
// (paper formula 7); symmetric, so evaluated once per unordered pair.

#include <vantage/sdk/sdk.hpp>

namespace vantage::plugins {

class IsNextTo final : public sdk::ParameterizedRelation<IsNextTo> {
 public:
  static sdk::RelationDescriptor describe();
  static void parameters(sdk::ParameterBinder<IsNextTo>& p) {
    p.number("reach_factor", &IsNextTo::reach_factor_, 0.5,
             "fraction of an object's largest dimension by which its box is grown before testing overlap", "", 0.0,
             10.0);
    // isOn's and isIn's own: pairs where one rests on or is inside the other are not next to each other.
    p.bind(sdk::boxes::contactToleranceParameter(), &IsNextTo::contact_tolerance_);
    p.bind(sdk::boxes::containmentToleranceParameter(), &IsNextTo::containment_tolerance_);
  }
  void evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& a, const sdk::EntityId& b,
                sdk::FactSink& out) const override;
  std::optional<sdk::Locality> locality() const override;

 private:
  double reach_factor_{};  // set by configure(), from parameters()
  double contact_tolerance_{};  // set by configure(), from parameters()
  double containment_tolerance_{};  // set by configure(), from parameters()
};

}  // namespace vantage::plugins

#pragma once
// isNextTo(O1, O2): the boxes are closer than half the larger one's largest dimension
// (paper formula 7); symmetric, so evaluated once per unordered pair.

#include <vantage/sdk/sdk.hpp>

namespace vantage::plugins {

class IsNextTo final : public sdk::Relation {
 public:
  static sdk::RelationDescriptor describe();
  void configure(const sdk::Parameters& parameters) override;
  void evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& a, const sdk::EntityId& b,
                sdk::FactSink& out) const override;
  std::optional<sdk::Locality> locality() const override;

 private:
  double reach_factor_ = 0.5;
  double contact_tolerance_ = 0.03;
  double containment_tolerance_ = 0.01;
};

}  // namespace vantage::plugins

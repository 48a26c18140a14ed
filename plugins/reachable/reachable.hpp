#pragma once
// reachable(O, A, τ): O isReachable true | false+ | false- in A's model (paper formula 4).

#include <vantage/sdk/sdk.hpp>

namespace vantage::plugins {

class Reachable final : public sdk::Relation {
 public:
  static sdk::RelationDescriptor describe();
  void configure(const sdk::Parameters& parameters) override {
    options_.tolerance = parameters.number("tolerance");
    options_.max_solves = static_cast<int>(parameters.integer("max_solves"));
  }
  void evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& object, const sdk::EntityId& agent,
                sdk::FactSink& out) const override;

 private:
  sdk::ReachOptions options_;
};

}  // namespace vantage::plugins

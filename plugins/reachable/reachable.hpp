#pragma once
// reachable(O, A, τ): O isReachable true | false+ | false- in A's model (paper formula 4).

#include <vantage/sdk/sdk.hpp>

namespace vantage::plugins {

class Reachable final : public sdk::ParameterizedRelation<Reachable> {
 public:
  static sdk::RelationDescriptor describe();
  static void parameters(sdk::ParameterBinder<Reachable>& p) {
    p.number("tolerance", &Reachable::tolerance_, 0.05, "τ: how close to the object's centre an end effector must get",
             "m", 0.001, 1.0);
    p.integer("max_solves", &Reachable::max_solves_, 32,
              "the search's budget: inverse-kinematics runs per query before giving up (false+ or false-)", 1, 1000);
    p.number("start_overlap", &Reachable::start_overlap_, 0.03,
             "how far the agent's perceived body may already overlap furniture before it reaches, not counted as a collision",
             "m", 0.0, 0.2);
  }
  void evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& object, const sdk::EntityId& agent,
                sdk::FactSink& out) const override;

 private:
  void configured() override {
    options_.tolerance = tolerance_;
    options_.max_solves = max_solves_;
    options_.start_overlap = start_overlap_;
  }
  double tolerance_{};  // set by configure(), from parameters()
  int max_solves_{};  // set by configure(), from parameters()
  double start_overlap_{};  // set by configure(), from parameters()
  sdk::ReachOptions options_;
};

}  // namespace vantage::plugins

#pragma once
// isGraspable(O, A): O fits in A's hand — its narrowest horizontal extent is within the hand's
// aperture, and it is small enough for one hand (its largest extent is bounded too).

#include <vantage/sdk/sdk.hpp>

class IsGraspable final : public vantage::sdk::ParameterizedRelation<IsGraspable> {
 public:
  static vantage::sdk::RelationDescriptor describe();
  // Each parameter once: name, member, default, meaning, unit and range.
  static void parameters(vantage::sdk::ParameterBinder<IsGraspable>& p) {
    p.number("human_aperture", &IsGraspable::human_aperture_, 0.10, "widest grasp of a human hand", "m", 0, 1);
    p.number("robot_aperture", &IsGraspable::robot_aperture_, 0.08, "widest opening of a robot gripper", "m", 0, 1);
    p.number("max_length", &IsGraspable::max_length_, 0.40, "longest object one hand can take", "m", 0, 5);
  }
  void evaluate(const vantage::sdk::EvaluationContext& context, const vantage::sdk::EntityId& object,
                const vantage::sdk::EntityId& agent, vantage::sdk::FactSink& out) const override;

 private:
  double human_aperture_{}, robot_aperture_{}, max_length_{};  // set by configure(), from parameters()
};

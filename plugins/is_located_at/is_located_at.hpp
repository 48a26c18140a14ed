#pragma once
// isLocatedAt(O, A): the sector around agent A that O is in (front/left/back/right, or eight
// sectors), and whether O is near or far from A.

#include <vantage/sdk/sdk.hpp>

#include <string>
#include <vector>

namespace vantage::plugins {

class IsLocatedAt final : public sdk::ParameterizedRelation<IsLocatedAt> {
 public:
  static sdk::RelationDescriptor describe();
  static void parameters(sdk::ParameterBinder<IsLocatedAt>& p) {
    p.choice("sectors", &IsLocatedAt::sectors_, 4, {{"4", 4}, {"8", 8}},
             "number of sectors around the agent: front, left, back, right (4), and the diagonals between (8)");
    p.number("near_distance", &IsLocatedAt::near_distance_, 1.0,
             "horizontal distance from the agent's base within which an object is near", "m", 0.0, 100.0);
  }
  void evaluate(const sdk::EvaluationContext& context, const sdk::EntityId& object, const sdk::EntityId& agent,
                sdk::FactSink& out) const override;

  /// The sector name for a bearing in degrees (0 = straight ahead, positive to the left).
  static std::string sectorName(double bearing_deg, int sectors);

 private:
  int sectors_{};  // set by configure(), from parameters()
  double near_distance_{};  // set by configure(), from parameters()
};

}  // namespace vantage::plugins

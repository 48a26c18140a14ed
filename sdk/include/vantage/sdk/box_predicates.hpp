#pragma once
/// @file box_predicates.hpp
/// @brief The bounding-box tests behind isOn and isIn (paper formulas 5 and 6), shared by
/// the relations that must agree with them (isNextTo is not stated where these hold).

#include "vantage/sdk/relation.hpp"
#include "vantage/sdk/types.hpp"

namespace vantage::sdk::boxes {

/// Formula (5) with contact: the centre of @p upper lies over @p lower in x and y, above
/// its top, and the bottom of @p upper is within @p contact_tolerance of that top.
inline bool restsOn(const Aabb& upper, const Aabb& lower, double contact_tolerance) {
  const Vec3 c = upper.center();
  const bool over = c.x() >= lower.min.x() && c.x() <= lower.max.x() &&
                    c.y() >= lower.min.y() && c.y() <= lower.max.y();
  const bool above = c.z() > lower.max.z();
  const double gap = upper.min.z() - lower.max.z();
  return over && above && gap <= contact_tolerance && gap >= -contact_tolerance;
}

/// isOn's contact tolerance, shared: isNextTo reads it too (it is not stated where isOn
/// holds), so one deployment setting moves both.
inline ParameterSpec contactToleranceParameter() {
  ParameterSpec p{"contact_tolerance", ParameterType::Number, 0.03,
                  "largest gap (or overlap) between O1's bottom and O2's top that still counts as resting", "m",
                  0.0, 1.0};
  p.shared = true;
  return p;
}

/// isIn's tolerance, shared with isNextTo for the same reason.
inline ParameterSpec containmentToleranceParameter() {
  ParameterSpec p{"containment_tolerance", ParameterType::Number, 0.01,
                  "how far O1's box may stick out of O2's and still count as inside", "m", 0.0, 1.0};
  p.shared = true;
  return p;
}

/// Formula (6): @p inner lies inside @p outer grown by @p tolerance, and is the smaller of
/// the two (two equal boxes are not inside each other).
inline bool inside(const Aabb& inner, const Aabb& outer, double tolerance) {
  return outer.contains(inner, tolerance) && inner.volume() < outer.volume();
}

}  // namespace vantage::sdk::boxes

#pragma once
// The hardware's ray ceiling on a scene's own triangles, cast by raw Embree with nothing of
// the engine's: one flat BVH of every triangle, occlusion rays in coherent packets of 16
// (rtcOccluded16), no filter. The rays follow the engine's pattern: from each agent's eyes, a
// square window of directions over each object's box in its field, each ray cut at the box's
// far side. What the engine's visibility rays are measured against.

#include <cstdint>

#include "vantage/diagnostics.hpp"

namespace vantage::support {

struct RayCeiling {
  double mrays_per_s = 0;     // occlusion rays, all threads together
  std::uint64_t rays = 0;     // cast in the timed passes
  std::size_t triangles = 0;  // of the flat BVH
  std::size_t views = 0;      // eye-object windows in one pass
  double build_ms = 0;        // building the BVH (not timed in the rate)
  double met = 0;             // the share of a pass's rays that met a surface before their end
};

// Casts windows of @p window x @p window rays over every (eye, object in its field) of
// @p scene, in passes until at least @p min_rays were cast, on @p threads threads at once.
RayCeiling measureRayCeiling(const SceneGeometry& scene, unsigned threads, int window = 20,
                             std::uint64_t min_rays = 4'000'000);

}  // namespace vantage::support

#pragma once
// The intersection filter of the ray scene: a cast may skip a viewer's own body parts (its
// eyes are inside its head). Shared by the scene's construction (ray_scene.cpp, which sets
// the filter on body parts) and its casts (ray_casts.cpp, which fill the context).

#include <embree3/rtcore.h>

#include <algorithm>
#include <vector>

namespace vantage::core {

struct SkipContext {
  RTCIntersectContext base;  // first, so that a pointer to it is a pointer to the whole
  const unsigned* skipped = nullptr;
  std::size_t count = 0;
};

// The filter of the prototypes of agents' body parts (the parts a viewpoint may ignore): only
// rays meeting such a part pay for it, not every candidate hit in the scene.
inline void skipIgnoredParts(const RTCFilterFunctionNArguments* args) {
  const auto* context = reinterpret_cast<const SkipContext*>(args->context);
  if (context->count == 0) return;
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    const unsigned instance = RTCHitN_instID(args->hit, args->N, i, 0);
    for (std::size_t k = 0; k < context->count; ++k)
      if (context->skipped[k] == instance) {
        args->valid[i] = 0;
        break;
      }
  }
}

inline void initContext(SkipContext& c, const std::vector<unsigned>& skipped = {}) {
  rtcInitIntersectContext(&c.base);
  c.skipped = skipped.data();
  c.count = skipped.size();
}

}  // namespace vantage::core

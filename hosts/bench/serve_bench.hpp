#pragma once
// The live host measured over loopback: a perception client at 30 Hz with 20 subscribers
// (update sent -> delta received by every subscriber, against the engine's own time for the
// same updates), then the highest update rate held with 100 subscribers.

#include <ostream>

#include "scenes.hpp"

namespace vantage::bench {

/// Prints the figures and writes them as Markdown tables to @p md; false when a client lost
/// a delta.
bool runServeBench(const BuiltScene& scene, const EngineOptions& engine_options, unsigned seed, int updates,
                   std::ostream& md);

}  // namespace vantage::bench

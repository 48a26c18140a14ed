#pragma once
// Perception at 30 Hz, an agent walking, on one engine that evaluates every update whole and
// one that works within a frame budget (Engine::stepWithin, catchUp between perceptions):
// how late each one's facts are after the perception that changed them.

#include <ostream>
#include <string>

#include "scenes.hpp"

namespace vantage::bench {

/// Runs @p updates perceptions on @p scene both ways (with shared beliefs, and within the
/// budget with per-agent beliefs too), prints the figures and appends a
/// Markdown row per way to @p md (the header first when @p header); false when the budgeted
/// engine, once caught up, states other facts than the unhurried one.
bool runBudgetBench(const BuiltScene& scene, const std::string& scene_name, const EngineOptions& options, unsigned seed,
                    int updates, double budget, std::ostream& md, bool header);

}  // namespace vantage::bench

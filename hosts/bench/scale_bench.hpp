#pragma once
// Scene size: objects added one by one (as a scenario or a perception stream adds them) and
// the first step, from a few thousand objects to 20,000, with the growth exponent fitted.

#include <sstream>
#include <vector>

#include "vantage/engine.hpp"

namespace vantage::bench {

// Prints a line per size and writes a Markdown section to @p md. Returns false when a size
// of 20,000 or fewer objects took 30 s or more to load and step.
bool runScaleBench(const std::vector<int>& sizes, const EngineOptions& options, std::ostringstream& md);

}  // namespace vantage::bench

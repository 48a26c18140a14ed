#pragma once
// Memory over a long run: the table scene's objects moving for many updates, with the
// journal on, once with the default history retention and once keeping everything.

#include <sstream>

#include "scenes.hpp"

namespace vantage::bench {

// Prints a line per checkpoint and writes a Markdown section to @p md. Returns false when
// the retained run's memory grew by more than a tenth between its second and last checkpoints.
bool runSoakBench(const BuiltScene& scene, const EngineOptions& options, unsigned seed, int updates,
                  std::ostringstream& md);

}  // namespace vantage::bench

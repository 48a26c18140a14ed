#pragma once
// The reachability search on scenes whose answers are known by construction (recall of
// true, sealed and far cases, the cost per query), and on-demand queries per second on one
// and two threads.

#include <sstream>
#include <string>

namespace vantage::bench {

struct ReachSearchFigures {
  double recall = 0;             // of true, over every family's free cases
  int sealed_true = 0;           // must be 0
  double panda_median_ms = 0;    // per query, free cases, the Panda
  double panda_p90_ms = 0;
  double false_minus_us = 0;     // median of the far cases, every family
  double queries_per_s_1 = 0;    // ?o isReachable ?v over one update, 1 thread
  double queries_per_s_2 = 0;    // the same on 2 threads
};

// Prints a line per family and writes a Markdown section to @p md.
ReachSearchFigures runReachSearchBench(const std::string& panda_urdf, unsigned seed, int cases, std::ostringstream& md);

}  // namespace vantage::bench

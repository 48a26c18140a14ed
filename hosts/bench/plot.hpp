#pragma once
// A small SVG line chart on log-log axes, for the bench's scaling curves.

#include <string>
#include <utility>
#include <vector>

namespace vantage::bench {

struct Series {
  std::string label;
  std::vector<std::pair<double, double>> points;  // (x, y), both > 0
};

struct Chart {
  std::string title, x_label, y_label;
  std::vector<Series> series;
};

// Charts side by side in one SVG document.
std::string svg(const std::vector<Chart>& charts);

}  // namespace vantage::bench

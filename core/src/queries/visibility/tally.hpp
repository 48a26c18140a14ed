#pragma once
// The shares of a target's projection, from per-ray weights: shared by the window sampling
// and the pixel grid.

#include <algorithm>
#include <map>

#include "queries/geometry.hpp"

namespace vantage::core {

struct Geometry::Tally {
  double total = 0, in_field = 0, visible = 0;
  std::map<EntityId, double> hidden_by;
  int samples = 0;

  sdk::Visibility result(double threshold) const {
    sdk::Visibility out;
    out.samples = samples;
    if (total > 0) {
      out.ratio = visible / total;
      out.in_field = in_field / total;
      for (const auto& [id, weight] : hidden_by) out.occluders.emplace_back(id, weight / total);
      std::sort(out.occluders.begin(), out.occluders.end(), [](const auto& a, const auto& b) {
        return a.second > b.second || (a.second == b.second && a.first < b.first);
      });
    }
    if (out.in_field <= 0.0) out.status = sdk::Visibility::Status::OutOfField;
    else if (out.ratio > threshold) out.status = sdk::Visibility::Status::Seen;
    else if (!out.occluders.empty()) out.status = sdk::Visibility::Status::Occluded;
    else out.status = sdk::Visibility::Status::OutOfField;
    return out;
  }
};

}  // namespace vantage::core

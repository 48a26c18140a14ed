#pragma once
/// @file measurement_json.hpp
/// @brief What a relation measured, as JSON and back: the `measurement` of a fact in every
/// JSON form (vantage/host/fact_json.hpp) and in the journal's records.

#include <nlohmann/json.hpp>

#include <stdexcept>
#include <string>
#include <vector>

#include "vantage/sdk/fact.hpp"

namespace vantage::fact_json {

using Json = nlohmann::ordered_json;

/// A measurement as a JSON object (`{}` when empty).
inline Json measurement(const sdk::Measurement& m) {
  Json out = Json::object();
  for (const auto& [key, value] : m) std::visit([&, k = key](const auto& v) { out[k] = v; }, value);
  return out;
}

/// A measurement read back; throws std::invalid_argument for a value no measurement has.
inline sdk::Measurement readMeasurement(const Json& j) {
  sdk::Measurement m;
  if (!j.is_object()) throw std::invalid_argument("a measurement is a JSON object");
  for (const auto& [key, v] : j.items()) {
    if (v.is_boolean()) m.emplace_back(key, v.get<bool>());
    else if (v.is_number()) m.emplace_back(key, v.get<double>());
    else if (v.is_string()) m.emplace_back(key, v.get<std::string>());
    else if (v.is_array() && !v.empty() && v.front().is_number()) m.emplace_back(key, v.get<std::vector<double>>());
    else if (v.is_array()) m.emplace_back(key, v.get<std::vector<std::string>>());
    else throw std::invalid_argument("measurement '" + key + "' has a value of no known kind");
  }
  return m;
}

}  // namespace vantage::fact_json

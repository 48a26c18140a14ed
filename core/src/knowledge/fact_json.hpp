#pragma once
// Measurements as JSON, both ways (fact output, journal records).

#include <nlohmann/json.hpp>

#include <stdexcept>

#include "vantage/sdk/fact.hpp"

namespace vantage::core {

inline nlohmann::ordered_json measurementToJson(const sdk::Measurement& m) {
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  for (const auto& [key, value] : m) std::visit([&, k = key](const auto& v) { out[k] = v; }, value);
  return out;
}

// Throws std::invalid_argument for a value that no measurement has.
inline sdk::Measurement measurementFromJson(const nlohmann::ordered_json& j) {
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

}  // namespace vantage::core

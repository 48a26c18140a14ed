#pragma once
// The change types between the scheduler and the knowledge base: what the relations state,
// as additions, updates and removals. Depends on the SDK's Fact alone.

#include <string>
#include <tuple>

#include "vantage/sdk/fact.hpp"

namespace vantage::core {

// Identity of a fact: model, subject, predicate, object.
using FactKey = std::tuple<std::string, std::string, std::string, std::string>;
inline FactKey keyOf(const sdk::Fact& f) { return {f.model, f.subject, f.predicate, f.object}; }

// A change to the facts the relations state. Update: same fact, new measurement.
struct BaseChange {
  enum class Op { Add, Remove, Update };
  Op op;
  sdk::Fact fact;
  std::string relation;
};

}  // namespace vantage::core

#pragma once
/// @file fact.hpp
/// @brief Facts a relation states, and the sink it states them through.

#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace vantage::sdk {

/// One measured value behind a fact (a ratio, a distance, a list of occluders, the joint
/// values of a posture...).
using MeasureValue = std::variant<double, bool, std::string, std::vector<std::string>, std::vector<double>>;

/// Named measurements, in the order the relation gave them.
using Measurement = std::vector<std::pair<std::string, MeasureValue>>;

/// A symbolic fact `subject predicate object`, in one agent's model or in all of them. Build it
/// with its fields named (`{.subject = o, .predicate = "isOn", .object = t}`): the object and
/// the model are both strings, and a positional list would let them swap unnoticed.
struct Fact {
  std::string subject;
  std::string predicate;
  std::string object;
  /// The agent whose model the fact belongs to; empty (left out) means every agent's model.
  std::string model = {};
  /// What the relation measured to decide (not part of the fact's identity); may be left out.
  Measurement measurement = {};
};

/// Where a relation states its facts. A relation never writes the knowledge base itself:
/// the host compares what it states now with what it stated last time for the same
/// arguments, and turns the difference into fact changes.
class FactSink {
 public:
  virtual ~FactSink() = default;
  /// State that @p fact holds for the arguments being evaluated.
  virtual void state(Fact fact) = 0;
};

}  // namespace vantage::sdk

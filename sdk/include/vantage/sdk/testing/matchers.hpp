#pragma once
/// @file matchers.hpp
/// @brief Catch2 matchers for fact sets, which print the whole set when they fail:
/// `CHECK_THAT(h.facts(), HasFact({"CUP", "isOn", "TABLE"}));`

#include <catch2/catch.hpp>

#include "vantage/sdk/testing/harness.hpp"

namespace vantage::sdk::testing {

/// Matches a FactSet holding a fact that matches @p pattern.
class HasFactMatcher : public Catch::MatcherBase<FactSet> {
 public:
  explicit HasFactMatcher(FactPattern pattern) : pattern_(std::move(pattern)) {}
  bool match(const FactSet& facts) const override { return facts.contains(pattern_); }
  std::string describe() const override {
    return "holds " + pattern_.subject + " " + pattern_.predicate + " " + pattern_.object +
           " [" + pattern_.modelName() + "]";
  }

 private:
  FactPattern pattern_;
};

inline HasFactMatcher HasFact(FactPattern pattern) { return HasFactMatcher(std::move(pattern)); }

/// Matches an empty list of contract violations, and prints the violations when it fails:
/// `CHECK_THAT(h.contractViolations(), NoContractViolations());`
class NoContractViolationsMatcher : public Catch::MatcherBase<std::vector<std::string>> {
 public:
  bool match(const std::vector<std::string>& violations) const override { return violations.empty(); }
  std::string describe() const override { return "is no contract violation"; }
};

inline NoContractViolationsMatcher NoContractViolations() { return {}; }

}  // namespace vantage::sdk::testing

namespace Catch {
template <>
struct StringMaker<vantage::sdk::testing::FactSet> {
  static std::string convert(const vantage::sdk::testing::FactSet& facts) {
    return facts.empty() ? "{ no facts }" : "{\n" + facts.describe() + "}";
  }
};
}  // namespace Catch

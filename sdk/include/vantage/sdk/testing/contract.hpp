#pragma once
/// @file contract.hpp
/// @brief The relation contract, checked in one line:
/// @code
/// #include <vantage/sdk/testing/contract.hpp>
/// VANTAGE_RELATION_CONTRACT_TEST(IsGraspable)
/// @endcode
/// The test loads the plugin library the way the host does (symbols, ABI stamp, exported
/// registration), finds the relation the class describes, and runs it on seeded random
/// perception: tables, objects resting on, inside, near and far from each other, humans that
/// walk, turn, look and point, objects that appear and go. At every step it checks, and names
/// when broken, each promise a relation makes:
/// - **export**: the library registers the relation, with the class's own descriptor;
/// - **dependencies**: evaluations read only what the descriptor declares;
/// - **facts**: evaluations do not throw and state facts about their own two arguments, with
///   declared predicates;
/// - **incremental**: the incremental state equals a recomputation of the pairs it keeps;
/// - **locality**: those pairs state all that every pair states;
/// - **determinism**: two recomputations agree;
/// - **threads**: the same trace on N threads gives the same facts and measurements as on one
///   (for a relation that declares itself `concurrent`, which the scheduler then runs so).
/// On-demand relations are queried on random pairs at each step instead. The environment
/// variables VANTAGE_CONTRACT_SCENES and VANTAGE_CONTRACT_STEPS (positive integers), when
/// set, override the number of scenes and updates (CI's sanitizer builds run shorter traces).
///
/// `vantage_add_relation_plugin` defines `VANTAGE_PLUGIN_LIBRARY` (the built module's path)
/// for the plugin's tests; elsewhere, define it or call checkRelationContract() directly.

#include <catch2/catch.hpp>

#include <map>
#include <string>
#include <vector>

#include "vantage/sdk/parameters.hpp"
#include "vantage/sdk/relation.hpp"

namespace vantage::sdk::testing {

/// How hard the contract test pushes.
struct ContractOptions {
  unsigned seed = 1;        ///< of the scenes and the motions
  int scenes = 3;           ///< random scenes, each with its own trace
  int steps = 25;           ///< updates per trace
  unsigned threads = 4;     ///< the N of "1 thread against N"
  std::map<std::string, double> parameters;  ///< overrides of the defaults
};

/// One broken promise: its name (export, dependencies, facts, incremental, locality,
/// determinism, threads) and what showed it.
struct BrokenPromise {
  std::string promise;
  std::string detail;
};

/// Runs the checks above on relation @p expected (the class's own descriptor), loaded from
/// the plugin library at @p library. Empty when every promise holds.
std::vector<BrokenPromise> checkRelationContract(const std::string& library, const RelationDescriptor& expected,
                                                 const ContractOptions& options = {});

}  // namespace vantage::sdk::testing

/// A Catch2 test case checking every promise of the relation contract for @p relation_class,
/// loaded from `VANTAGE_PLUGIN_LIBRARY`; each broken promise fails the test by name.
#define VANTAGE_RELATION_CONTRACT_TEST(relation_class)                                                        \
  TEST_CASE(#relation_class " keeps the relation contract on seeded random perception") {                    \
    const auto broken = ::vantage::sdk::testing::checkRelationContract(                                      \
        VANTAGE_PLUGIN_LIBRARY, ::vantage::sdk::describe<relation_class>());                                 \
    for (const auto& b : broken) FAIL_CHECK(b.promise << ": " << b.detail);                                  \
    CHECK(broken.empty());                                                                                   \
  }

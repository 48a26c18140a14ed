#pragma once
// Reachability scenes whose answer is known by construction, for the tests and the bench:
// a random collision-free posture of a chain puts a small object at its end effector, with
// clutter that does not touch that posture (the answer is true); an object sealed in a
// closed box (false+); an object beyond the chain's reach (false-). The solver never sees
// the posture the scene was made from.

#include <random>
#include <string>
#include <vector>

#include "world/scene.hpp"
#include "vantage/sdk/scene_view.hpp"

namespace vantage::core::reach_truth {

// The entities the scenes are made of, for tests that build their own.
Entity box(const std::string& id, const Vec3& size, const Vec3& centre, bool movable = true);
Entity human(const std::string& id, double height, bool sitting);
Entity panda(const std::string& id, const std::shared_ptr<const RobotModel>& model, const Vec3& base);

enum class Expected { Reachable, Sealed, TooFar };
const char* toString(Expected e);

// One family of scenes: who reaches, from where, over which table.
struct Family {
  std::string name;        // "panda, table 0.2 m below its base", "human 1.75 m sitting"...
  bool human = false;
  double height = 1.75;    // of a human
  bool sitting = false;
  double table_drop = 0;   // of the Panda: how far the table top lies below its base
};

// The families the tests and the bench run: the Panda over tables at three heights, humans
// of two sizes standing and sitting at tables.
std::vector<Family> standardFamilies();

struct Outcome {
  std::string family;
  Expected expected = Expected::Reachable;
  sdk::Reach answer;
  double seconds = 0;  // of the reach query alone
};

struct Options {
  std::string panda_urdf;  // required for the Panda's families
  std::uint64_t seed = 1;
  int cases = 20;            // of each expectation, per family
  int clutter = 8;           // boxes tried around each reachable case
  sdk::ReachOptions reach;   // the search's tolerance and budget
};

// Generates and answers the cases of @p family. Deterministic for a seed.
std::vector<Outcome> run(const Family& family, const Options& options);

// Counts by expectation and answer.
struct Summary {
  int free_cases = 0, free_true = 0;
  int sealed_cases = 0, sealed_true = 0, sealed_false_plus = 0;
  int far_cases = 0, far_false_minus = 0;
  double recall() const { return free_cases ? static_cast<double>(free_true) / free_cases : 1.0; }
};
Summary summarize(const std::vector<Outcome>& outcomes);

}  // namespace vantage::core::reach_truth

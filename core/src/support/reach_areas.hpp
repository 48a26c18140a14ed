#pragma once
// Reach scenes whose answer comes from anthropometry, not from the reach model: standing
// people of 1.55 to 1.95 m with targets on a grid of the normal working area in front of the
// body, and people sitting at a table with targets on its normal and maximum working areas
// (Barnes; Farley) and beyond them. The areas' radii are anthropometric lengths for the
// stature (Pheasant, Bodyspace: elbow-grip 0.20 h, shoulder-grip 0.35 h); their pivots are
// the perceived body's elbow (the arm at the side) and shoulder. Each family is asked alone
// and in a furnished room (a robot, another person, shelves, chairs and boxes around, none in
// the way, with random ids added in a random order): the answers must not differ.

#include <memory>
#include <string>
#include <vector>

#include "queries/reach.hpp"
#include "world/scene.hpp"
#include "vantage/sdk/scene_view.hpp"

namespace vantage::core::reach_areas {

// Anthropometric lengths as fractions of stature (Pheasant, Bodyspace, British adults): from
// the elbow to the grip's centre, the forearm swept with the elbow at the side (the normal
// area's radius), and from the shoulder to the grip's centre, the arm extended (the maximum
// area's radius).
inline constexpr double kElbowGrip = 0.20, kShoulderGrip = 0.35;
// Beyond the maximum area by more than this fraction of the shoulder-grip length (a long arm
// for its stature: the 95th percentile is about 8 % above the median) and the reach tolerance,
// no arm of that stature gets there.
inline constexpr double kLongArm = 0.10;

enum class Area { Normal, Maximum, Beyond };
const char* toString(Area a);

enum class Context { Alone, Furnished };
const char* toString(Context c);

struct Options {
  std::string panda_urdf;            // the robot of the furnished room (empty: none)
  std::vector<double> heights{1.55, 1.65, 1.75, 1.85, 1.95};
  std::vector<double> table_gaps{0.05, 0.10, 0.15, 0.20};  // from the torso's front to the table's edge
  double grid = 0.05;                // spacing of the sitting targets on the table
  std::uint64_t seed = 1;            // of the furnished rooms' names and order
  sdk::ReachOptions reach;
  ReachSearch::PersonModel person_model = ReachSearch::PersonModel::Anatomy;
};

struct Outcome {
  std::string family;  // "standing" or "sitting"
  Context context = Context::Alone;
  double height = 0;
  double gap = 0;      // sitting: torso to table edge
  Area area = Area::Normal;
  Vec3 target = Vec3::Zero();
  sdk::Reach answer;
  double seconds = 0;  // of the reach query alone
};

// The standing family: a 5 cm cube (a thing handed over) on a grid 15, 25, 35 and
// 45 cm ahead of the torso's front, across the shoulders' breadth (0.23 h) at five points,
// at 0.90, 1.025, 1.15, 1.275 and 1.40 m: every case is in the normal working area.
std::vector<Outcome> standing(const Options& options, Context context);
// The sitting family: a 6 cm cube on a 0.72 m table, the torso 5 to 20 cm from its edge; each
// target on the grid classed by the areas (targets between the maximum area and "beyond" are
// left out: a long arm may or may not get there).
std::vector<Outcome> sitting(const Options& options, Context context);

struct Tally {
  int cases = 0, reachable = 0, false_plus = 0, false_minus = 0;
  double recall() const { return cases ? static_cast<double>(reachable) / cases : 1.0; }
};
// Counts of @p outcomes in @p area.
Tally tally(const std::vector<Outcome>& outcomes, Area area);

}  // namespace vantage::core::reach_areas

#pragma once
/// @file replay.hpp
/// @brief Replaying a scenario through a real engine, and printing fact changes.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "vantage/engine.hpp"
#include "vantage/scenario.hpp"

namespace vantage {

/// What one scenario step produced.
struct StepOutcome {
  const ScenarioStep* step = nullptr;
  std::vector<FactChange> changes;     ///< the step's changes, then its queries' changes
  std::vector<std::string> notices;    ///< e.g. a query for a relation that is not available
};

/// Replays a scenario step by step through an engine built from its deployment.
class ScenarioReplay {
 public:
  /// Keeps its own copy of @p scenario: a temporary may be passed.
  explicit ScenarioReplay(Scenario scenario, EngineOptions options = {});

  /// Number of steps (a scenario without steps has one implicit step at t = 0).
  std::size_t size() const { return steps_.size(); }
  /// The steps, as run (with the implicit one).
  const std::vector<ScenarioStep>& steps() const { return steps_; }
  /// Applies step @p index (steps must be run in order) and returns what it produced. Each
  /// engine update it makes is tagged `step N 'label'` (and `... query K`), so that a
  /// journal written by a replay can be resumed by the same replay (EngineOptions::Resume).
  StepOutcome run(std::size_t index);
  /// Applies the perception of step @p index (in order, as run() does) without evaluating
  /// anything: what `vantage check` does, so that it refuses what run() would. Throws
  /// InputError naming the step's file and line.
  void check(std::size_t index);
  /// Runs every remaining step.
  std::vector<StepOutcome> runAll();

  Engine& engine() { return *engine_; }
  const Scenario& scenario() const { return scenario_; }

 private:
  void admit(const ScenarioStep& step);
  // Engine::apply(), its errors placed on the lines of their fields in the scenario.
  void applyPlaced(const PerceptionUpdate& update, const FieldLines& lines);

  Scenario scenario_;
  std::vector<ScenarioStep> steps_;
  std::vector<std::vector<FactRecord>> imported_;  // per scenario import, asserted before step 1
  std::unique_ptr<Engine> engine_;
  std::size_t next_ = 0;
};

/// One JSON object (the contract's fields, plus relation/rule, since and measurement) on one
/// line; with a journal, also the update number and the change's journal sequence number,
/// and `"replayed": true` for a change published again after a restart (FactUpdate::replayed).
std::string toJsonLine(const FactChange& change, const std::string& step_label, std::uint64_t update = 0,
                       std::uint64_t seq = 0, bool replayed = false);
/// One line for people: `+ [ACHILE] CUP isOn TABLE  (isOn)`.
std::string toTextLine(const FactChange& change);

}  // namespace vantage

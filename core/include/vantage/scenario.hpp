#pragma once
/// @file scenario.hpp
/// @brief Scenario files (`vantage-scenario/1`): a scene and a timeline of perception reports.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "vantage/deployment.hpp"
#include "vantage/entities.hpp"
#include "vantage/error.hpp"
#include "vantage/perception.hpp"

namespace vantage {

/// An on-demand question asked in a step.
struct QuerySpec {
  std::string relation;
  EntityId agent;
  EntityId object;
  SourceRef where;
};

/// The line of each field of a file, so that an error naming a field (`steps[2].move.MUG`)
/// names the line it is on.
struct FieldLines {
  std::map<std::string, int> lines;
  /// The line of @p field, else of the nearest field enclosing it (`a.b[2].c` -> `a.b[2]` ->
  /// `a.b` -> `a`); 0 when none is known.
  int lineOf(std::string field) const;
  /// The error `file:line: field: what` for @p field.
  InputError place(const std::string& file, const std::string& field, const std::string& what) const;
  /// Called in a catch block: rethrows the error being handled placed on its field's line in
  /// @p file (an UpdateError, or an InputError naming the field that named its file); any
  /// other error as it is.
  [[noreturn]] void rethrowPlaced(const std::string& file) const;
};

/// One step of the timeline: its perception applied as one update (remove, add, move,
/// agents; its items named by their fields, `steps[2].move.MUG`), then the engine steps,
/// then the queries run.
struct ScenarioStep {
  double at = 0.0;
  std::string label;
  SourceRef where;
  PerceptionUpdate perception;
  FieldLines lines;  ///< of the step's fields
  std::vector<QuerySpec> queries;
  /// Agents told where objects are (`inform: {SALLY: [MARBLE]}`), before the step's update.
  std::vector<std::pair<EntityId, std::vector<EntityId>>> informs;
};

/// A parsed and checked scenario: every id resolves, every mesh is loaded.
/// Prior knowledge read from an RDF file into the models before the first step.
struct KnowledgeImport {
  std::string path;   ///< absolute; `.nq` (graphs name the models) or `.ttl`
  std::string model;  ///< the model of a Turtle file's facts
  SourceRef where;
};

struct Scenario {
  std::string file;
  std::string name;
  std::string self;
  Deployment deployment;  ///< the deployment file with `settings:` merged over it
  std::vector<AgentSpec> agents;
  std::vector<ObjectSpec> objects;
  std::vector<ScenarioStep> steps;
  std::vector<KnowledgeImport> imports;
  FieldLines lines;  ///< of the initial scene's fields (`agents[0].pose`, `objects[1].shape`)

  /// The initial scene as one perception update, its items named `agents[i]`, `objects[i]`.
  PerceptionUpdate initialScene() const;
};

/// Reads and checks @p path; throws InputError naming the file, line and field at fault.
/// What the perception means (ids in the scene at each step, joints against the robot's
/// URDF, heights, cameras, targets) is checked by the engine's own admission of each
/// update, the check a live host's updates get, and its errors are placed on their lines.
Scenario loadScenario(const std::string& path);

}  // namespace vantage

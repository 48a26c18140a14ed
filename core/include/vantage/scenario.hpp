#pragma once
/// @file scenario.hpp
/// @brief Scenario files (`vantage-scenario/1`): a scene and a timeline of perception reports.

#include <optional>
#include <string>
#include <vector>

#include "vantage/deployment.hpp"
#include "vantage/entities.hpp"
#include "vantage/perception.hpp"

namespace vantage {

/// An on-demand question asked in a step.
struct QuerySpec {
  std::string relation;
  EntityId agent;
  EntityId object;
  SourceRef where;
};

/// One step of the timeline, applied in this order: remove, add, move, agents, then the
/// engine steps, then the queries run.
struct ScenarioStep {
  double at = 0.0;
  std::string label;
  SourceRef where;
  std::vector<EntityId> remove;
  std::vector<ObjectSpec> add_objects;
  std::vector<AgentSpec> add_agents;
  std::vector<std::pair<EntityId, Pose>> moves;
  std::vector<AgentUpdate> agents;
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
};

/// Reads and checks @p path; throws InputError naming the file, line and field at fault.
Scenario loadScenario(const std::string& path);

}  // namespace vantage

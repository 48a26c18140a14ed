#pragma once
// The perception a live session applied, as scenario steps (`vantage-scenario/1`): what the
// journal records with each update, what a restart applies again, and what `vantage journal
// export-scenario` writes. A record is a step written in JSON, which is YAML: the scenario
// reader reads it back, so a recording and a scenario file are one format with one reader.

#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

#include "vantage/deployment.hpp"
#include "vantage/perception.hpp"
#include "vantage/scenario.hpp"

namespace vantage::core {

// `{xyz: [...], quat: [x, y, z, w]}` (no quat for no rotation), every number as it is held.
nlohmann::ordered_json poseRecord(const Pose& pose);
// `{box: [...]}`, `{cylinder: [r, h]}`, `{sphere: r}`, `{mesh: FILE, scale: s}` (the path made
// absolute), or `{mesh: {vertices: [...], triangles: [...]}}` for a mesh given inline.
nlohmann::ordered_json shapeRecord(const Shape& shape);

// The perception applied between two updates, folded into one scenario step whose effect is
// the same: a move of an entity added since is its pose when added, an entity added then
// removed is neither, an agent's later gaze replaces its earlier one, joints merge.
class PerceptionRecorder {
 public:
  // Folds in one update the engine accepted (checked: every id resolves).
  void add(const PerceptionUpdate& update);
  void inform(const EntityId& agent, const EntityId& object);
  bool empty() const { return pending_.empty() && informs_.empty(); }
  // The step at @p at labelled @p label, and a fresh start.
  nlohmann::ordered_json take(double at, const std::string& label);
  void clear();

 private:
  AgentSpec* addedAgent(const EntityId& id);
  ObjectSpec* addedObject(const EntityId& id);
  PerceptionUpdate pending_;
  std::vector<std::pair<EntityId, EntityId>> informs_;
};

// The steps of a recording (each a step record, in order) read as the steps of a scenario
// named @p source: checked as a scenario's steps are (every id declared before use, every
// mesh and URDF read). Throws InputError naming @p source and the step's line (its index + 2).
std::vector<ScenarioStep> readRecordedSteps(const std::vector<std::string>& steps, const std::string& source,
                                            const MeshLimits& limits);

// A pose written by poseRecord(), read back as a scenario's poses are (the same numbers give
// the same bits: a recorded belief and the recorded scene agree when they agreed).
Pose readRecordedPose(const std::string& text, const std::string& source);
// A shape written by shapeRecord(), read back (meshes from their files again).
Shape readRecordedShape(const std::string& text, const std::string& source, const MeshLimits& limits);

}  // namespace vantage::core

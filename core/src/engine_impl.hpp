#pragma once
// The engine's parts as it wires them (engine.cpp), shared by the files that implement it:
// engine_journal.cpp (recovery and what the journal records) and engine_reports.cpp
// (divergences, the scene's state, diagnostics).

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "binding/binding.hpp"
#include "config/recording.hpp"
#include "knowledge/knowledge_base.hpp"
#include "knowledge/publication.hpp"
#include "knowledge/subscriptions.hpp"
#include "loading/plugin_loader.hpp"
#include "queries/geometry.hpp"
#include "scheduling/scheduler.hpp"
#include "vantage/engine.hpp"
#include "world/scene.hpp"

namespace vantage {

struct Engine::Impl {
  core::PluginLoader loader;  // declared before the scheduler: the libraries outlive the relations
  core::Scene scene;
  core::Geometry geometry{scene};
  core::Scheduler scheduler{scene, geometry};
  std::unique_ptr<core::Beliefs> beliefs;  // per-agent beliefs; null when every model reads the scene
  MeshLimits mesh_limits;                  // what mesh files added through the API may be
  std::unique_ptr<core::KnowledgeBase> kb;
  HistoryRetention retention;
  std::vector<std::string> notices;
  std::map<std::string, RelationInfo> info;
  std::unique_ptr<core::Subscriptions> subscriptions;
  std::unique_ptr<core::Publication> publication;
  std::unique_ptr<Journal> journal;
  EngineOptions::Resume resume = EngineOptions::Resume::Continue;
  std::uint64_t recovered_updates = 0;  // updates the journal held at start
  bool reconcile_pending = false;       // the models are restored, not yet matched to the scene
  std::string tag;
  double last_time = 0.0;
  double frame_budget = Deployment::kDefaultFrameBudget;  // seconds; 0: none
  std::uint64_t last_perception_update = 0;              // the last update a step applied perception for
  core::PerceptionRecorder recorder;  // the perception since the last update, journaled with it
  bool restoring = false;             // applying the journal's perception again: not recorded anew
  std::optional<SceneRestore> restored;

  void configure(const Deployment& d, EngineOptions& options);
  void configureBeliefs(const Deployment& d);
  void openJournal(const EngineOptions& options);
  // Applies what the relations stated as one knowledge-base update: journaled, then
  // published. While replaying a recovered journal, leaves the restored models alone.
  // @p stepped: the scheduler stepped for it (perception applied, beliefs updated), so its
  // perception is recorded as a step.
  // @p staging: under a frame budget, the relations evaluated and pending (FactUpdate).
  std::vector<FactChange> update(const std::vector<core::BaseChange>& base, double time, bool stepped = true,
                                 const FactUpdate* staging = nullptr);
  // The staging of an update after a budgeted step or a catch-up of update @p catches_up.
  FactUpdate staging(std::uint64_t catches_up) const;
  // What the journal records of the scene with an update (SceneRecord).
  SceneRecord sceneRecord(double time, bool stepped);
  // Applies the journal's perception and beliefs again (Resume::Continue).
  void restoreScene(Engine& engine);
  std::vector<core::BaseChange> evaluateOnDemand(const Query& query, const std::string& model, double time);
};

}  // namespace vantage

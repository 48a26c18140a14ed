// The engine's journal: what it records of the scene with each update, and the scene and
// beliefs it brings back at a restart.
#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>

#include "engine_impl.hpp"
#include "vantage/error.hpp"
#include "vantage/scenario.hpp"

namespace vantage {

namespace {
using RecordJson = nlohmann::ordered_json;

std::string beliefRecord(const core::Belief& b) {
  RecordJson j{{"pose", core::poseRecord(b.pose)}, {"located", b.located}, {"perceived_at", b.perceived_at},
               {"last_seen", b.last_seen}, {"misses", b.misses}};
  if (b.kept_shape) j["shape"] = core::shapeRecord(*b.kept_shape);
  return j.dump();
}

core::Belief readBelief(const std::string& text, const std::string& source, const MeshLimits& limits) {
  const RecordJson j = RecordJson::parse(text, nullptr, false);
  if (!j.is_object() || !j.contains("pose") || !j["located"].is_boolean() || !j["perceived_at"].is_number() ||
      !j["last_seen"].is_number())
    throw InputError(source, 0, "damaged journal: a belief record is not one: " + text.substr(0, 200));
  core::Belief b;
  b.pose = core::readRecordedPose(j["pose"].dump(), source);
  b.located = j["located"].get<bool>();
  b.perceived_at = j["perceived_at"].get<double>();
  b.last_seen = j["last_seen"].get<double>();
  if (j.contains("misses") && j["misses"].is_number_integer()) b.misses = j["misses"].get<int>();
  if (j.contains("shape")) b.kept_shape = std::make_shared<const Shape>(core::readRecordedShape(j["shape"].dump(), source, limits));
  return b;
}
}  // namespace

void Engine::Impl::restoreScene(Engine& engine) {
  const std::vector<RecordedStep> steps = journal->recordedPerception();
  if (steps.empty()) return;
  std::vector<std::string> texts;
  texts.reserve(steps.size());
  for (const auto& s : steps) texts.push_back(s.step);
  // Read as a scenario's steps: a mesh or URDF file gone since is an error naming it.
  const std::vector<ScenarioStep> parsed = core::readRecordedSteps(texts, journal->path(), mesh_limits);
  restoring = true;
  for (std::size_t i = 0; i < parsed.size(); ++i) {
    try {
      engine.apply(parsed[i].perception);
    } catch (const std::exception& e) {
      restoring = false;
      throw InputError(journal->path(), 0, "the perception recorded with update " + std::to_string(steps[i].update) +
                                               " cannot be applied again: " + e.what());
    }
  }
  restoring = false;
  SceneRestore r;
  r.through = journal->lastUpdate();
  r.steps = steps.size();
  if (beliefs) {
    for (const auto& b : journal->recordedBeliefs()) {
      if (!scene.contains(b.object) || sdk::isAgent(scene.kind(b.object))) continue;  // gone since: forgotten, as then
      beliefs->restore(b.agent, b.object, readBelief(b.record, journal->path(), mesh_limits));
      ++r.beliefs;
    }
  }
  r.entities = scene.all().size();
  restored = r;
}

SceneRecord Engine::Impl::sceneRecord(double time, bool stepped) {
  SceneRecord record;
  if (stepped) record.perception = recorder.take(time, tag).dump();
  if (beliefs) {
    std::set<std::pair<EntityId, EntityId>> pairs = beliefs->takeRecounted();
    for (const auto& [agent, changed] : scheduler.takeBeliefChanges())
      for (const auto& object : changed.objects) pairs.emplace(agent, object);
    for (const auto& [agent, object] : pairs) {
      const core::Belief* b = beliefs->of(agent, object);
      record.beliefs.push_back({agent, object, b ? beliefRecord(*b) : std::string()});
    }
  }
  return record;
}

void Engine::Impl::openJournal(const EngineOptions& options) {
  resume = options.resume;
  if (options.journal_path.empty()) return;
  journal = std::make_unique<Journal>(options.journal_path, options.journal_sync);
  journal->keepInMemory(retention.keep_updates);
  // What this journal records: the caller's inputs and the relations as configured. A
  // journal of other inputs would resume with wrong `since` times, so it is refused.
  std::string summary = options.journal_identity.empty() ? "inputs: not given" : "inputs: " + options.journal_identity;
  summary += beliefs ? "; beliefs: per_agent from " + beliefs->settings().perception + " over " +
                          std::to_string(beliefs->settings().seen_ratio) + ", gone after " +
                          std::to_string(beliefs->settings().gone_after)
                    : std::string("; beliefs: shared");
  summary += "; relations:";
  for (const auto& [name, r] : info) {
    summary += " " + name + " " + r.descriptor.version + " " + sdk::toString(r.trigger);
    if (r.trigger == sdk::Trigger::Periodic) summary += " every " + std::to_string(r.period) + " s";
    for (const auto& [param, value] : r.parameters) summary += " " + param + "=" + std::to_string(value);
    summary += ";";
  }
  const std::string recorded = journal->meta("identity");
  if (recorded.empty()) {
    journal->setMeta("identity", summary);
  } else if (recorded != summary) {
    throw InputError(journal->path(), 0,
                     "this journal was written by another run (another scenario, deployment or plugin set):\n  it records  " +
                         recorded + "\n  this run is " + summary +
                         "\nuse another journal file, or start this one anew (vantage run --journal-reset)");
  }
  recovered_updates = journal->lastUpdate();
  if (recovered_updates > 0) {
    kb->restore(journal->changes(), journal->snapshot().history_kept_from);
    reconcile_pending = true;
    last_time = journal->lastTime();
  }
  publication->attach(*journal,
                      resume == EngineOptions::Resume::Replay ? core::Publication::Resume::Replay
                                                              : core::Publication::Resume::Continue,
                      recovered_updates, retention);
}

}  // namespace vantage

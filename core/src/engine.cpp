#include "vantage/engine.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <functional>
#include <thread>
#include <sstream>

#include "engine_impl.hpp"
#include "vantage/error.hpp"
#include "world/admission.hpp"

namespace vantage {
Engine::Engine(const Deployment& deployment, EngineOptions options) : impl_(std::make_unique<Impl>()) {
  setVisibilitySampling(options.visibility);
  if (options.on_hang) impl_->scheduler.setHangReport(options.on_hang);
  // Plugins are probed in forked children: forked before the engine starts threads of its
  // own, so that none holds a lock (the allocator's, under a sanitizer) the child needs.
  impl_->configure(deployment, options);
  impl_->scheduler.setThreads(options.threads > 0 ? options.threads : std::max(1u, std::thread::hardware_concurrency()));
  const double kept_mib = deployment.kept_views_mib.value_or(Deployment::kDefaultKeptViewsMiB);
  impl_->geometry.keptViews().setLimit(static_cast<std::size_t>(kept_mib * 1024 * 1024));
  impl_->frame_budget = deployment.frame_budget.value_or(Deployment::kDefaultFrameBudget);
  impl_->openJournal(options);
  // What an exported recording names as its deployment.
  if (impl_->journal && !deployment.file.empty())
    impl_->journal->setMeta("deployment", std::filesystem::absolute(deployment.file).lexically_normal().string());
  if (impl_->journal && impl_->resume == EngineOptions::Resume::Continue && impl_->recovered_updates > 0)
    impl_->restoreScene(*this);
}

std::vector<FactChange> Engine::Impl::update(const std::vector<core::BaseChange>& base, double time, bool stepped,
                                             const FactUpdate* staging) {
  last_time = time;
  auto compute = [&] {
    const std::vector<std::string> agents = scene.ids(true);
    if (!reconcile_pending) return kb->apply(base, agents, time);
    reconcile_pending = false;
    auto keep = [this](const std::string&, const std::string& subject, const std::string&, const std::string& object,
                       const std::string& source) {
      if (source.rfind("import", 0) == 0) return true;
      // On-demand answers stay until asked again, as they would have without the restart.
      return scheduler.has(source) && scheduler.trigger(source) == sdk::Trigger::OnDemand &&
             (scene.contains(subject) || scene.contains(object));
    };
    return kb->reconcile(scheduler.currentBase(true), keep, agents, time);
  };
  return publication->next(time, tag, compute, [&] { return sceneRecord(time, stepped); }, staging);
}

FactUpdate Engine::Impl::staging(std::uint64_t catches_up) const {
  FactUpdate s;
  s.catches_up = catches_up;
  s.pending = scheduler.owing();
  // Said only while some relation is behind, or when one catches up: otherwise every
  // relation is current, as after step().
  if (!s.pending.empty() || catches_up != 0) s.relations = scheduler.evaluatedLastStep();
  return s;
}

std::vector<core::BaseChange> Engine::Impl::evaluateOnDemand(const Query& query, const std::string& model,
                                                             double time) {
  std::vector<core::BaseChange> out;
  for (const auto& name : scheduler.relationNames()) {
    if (scheduler.trigger(name) != sdk::Trigger::OnDemand) continue;
    const auto& d = scheduler.descriptor(name);
    std::vector<const TriplePattern*> wanted;
    for (const auto& p : query)
      if (isVariable(p[1]) || std::find(d.predicates.begin(), d.predicates.end(), p[1]) != d.predicates.end())
        wanted.push_back(&p);
    if (wanted.empty()) continue;
    // A pattern naming an entity restricts the pairs to those that involve it.
    std::set<EntityId> named;
    bool unrestricted = false;
    for (const TriplePattern* p : wanted) {
      bool names_one = false;
      for (int k : {0, 2})
        if (!isVariable((*p)[k]) && scene.contains((*p)[k])) {
          named.insert((*p)[k]);
          names_one = true;
        }
      if (!names_one) unrestricted = true;
    }
    const auto pairs = scheduler.queryPairs(name, {unrestricted ? nullptr : &named, model});
    if (pairs.empty()) continue;
    // All at once: a concurrent relation's pairs spread over the engine's threads.
    auto base = scheduler.queryMany(name, pairs, time);
    out.insert(out.end(), std::make_move_iterator(base.begin()), std::make_move_iterator(base.end()));
  }
  return out;
}

Engine::~Engine() = default;

void Engine::Impl::configure(const Deployment& d, EngineOptions& options) {
  mesh_limits = d.meshLimits();
  for (auto& [descriptor, factory] : options.linked_relations) loader.addStatic(descriptor, factory);
  if (options.search_plugins) {
    std::vector<std::string> paths = d.plugin_paths;
    paths.insert(paths.end(), options.plugin_paths.begin(), options.plugin_paths.end());
    loader.loadDirectories(core::pluginSearchPath(paths, options.default_search_path));
  }
  core::Binding binding = core::bind(d, loader, options.search_plugins);
  kb = std::make_unique<core::KnowledgeBase>(std::move(binding.rules));
  retention = d.historyRetention();
  kb->setRetention(retention);
  subscriptions = std::make_unique<core::Subscriptions>(*kb);
  subscriptions->setNotices(&notices);
  publication = std::make_unique<core::Publication>(*kb, *subscriptions, notices);
  for (auto& bound : binding.relations) {
    info[bound.info.descriptor.name] = std::move(bound.info);
    scheduler.add(std::move(bound.slot));
  }
  configureBeliefs(d);
}

void Engine::Impl::configureBeliefs(const Deployment& d) {
  BeliefSettings settings = d.beliefSettings();
  if (settings.mode != BeliefSetting::Mode::PerAgent) return;
  // Beliefs learn from a perception relation: objects seen by agents, on the scene.
  const std::string& p = settings.perception;
  std::string problem;
  if (!scheduler.has(p)) {
    problem = "relation '" + p + "' does not run";
  } else {
    const auto& desc = scheduler.descriptor(p);
    if (desc.subject != sdk::ArgumentKind::Object || desc.object != sdk::ArgumentKind::Agent)
      problem = "relation '" + p + "' does not relate objects to agents";
    else if (scheduler.trigger(p) == sdk::Trigger::OnDemand)
      problem = "relation '" + p + "' runs on demand, so it measures nothing by itself";
  }
  if (!problem.empty()) {
    if (settings.written)
      throw InputError(settings.where.file, settings.where.line,
                       "beliefs: per-agent beliefs learn what agents perceive from relation '" + p + "', and " + problem +
                           " (enable it, name another with beliefs.perception, or set beliefs: shared)");
    notices.push_back((d.file.empty() ? std::string("deployment") : d.file) + ": beliefs: " + problem +
                      ", so every agent's model is computed on the one scene (beliefs: shared)");
    return;
  }
  beliefs = std::make_unique<core::Beliefs>(scene, geometry, std::move(settings));
  scheduler.setBeliefs(beliefs.get());
}

void Engine::addObject(const ObjectSpec& object) {
  PerceptionUpdate u;
  u.add_objects.push_back({object, "object '" + object.id + "'"});
  apply(u);
}

void Engine::addAgent(const AgentSpec& agent) {
  PerceptionUpdate u;
  u.add_agents.push_back({agent, "agent '" + agent.id + "'"});
  apply(u);
}

void Engine::move(const EntityId& id, const Pose& pose) {
  PerceptionUpdate u;
  u.moves.push_back({{id, pose}, "move '" + id + "'"});
  apply(u);
}

void Engine::remove(const EntityId& id) {
  PerceptionUpdate u;
  u.remove.push_back({id, "remove '" + id + "'"});
  apply(u);
}

namespace {
// The update of one agent's state, its item named for errors ("gaze of 'BOB'").
PerceptionUpdate agentUpdate(const EntityId& agent, const std::string& what, const std::function<void(AgentUpdate&)>& set) {
  AgentUpdate a;
  a.id = agent;
  set(a);
  PerceptionUpdate u;
  u.agents.push_back({std::move(a), what + " of '" + agent + "'"});
  return u;
}
}  // namespace

void Engine::setGaze(const EntityId& agent, std::optional<Vec3> target) {
  apply(agentUpdate(agent, "gaze", [&](AgentUpdate& a) {
    a.gaze_set = true;
    a.gaze = target;
  }));
}

void Engine::setGazeAt(const EntityId& agent, const EntityId& target) {
  apply(agentUpdate(agent, "gaze", [&](AgentUpdate& a) {
    a.gaze_set = true;
    a.gaze_entity = target;
  }));
}

void Engine::setPointing(const EntityId& agent, std::optional<sdk::Pointing> pointing) {
  apply(agentUpdate(agent, "pointing", [&](AgentUpdate& a) {
    a.pointing_set = true;
    a.pointing = std::move(pointing);
  }));
}

void Engine::setJoints(const EntityId& robot, const std::map<std::string, double>& joints) {
  apply(agentUpdate(robot, "joints", [&](AgentUpdate& a) { a.joints = joints; }));
}

void Engine::apply(const PerceptionUpdate& update) {
  core::AdmittedUpdate admitted = core::admit(impl_->scene, update, impl_->mesh_limits);
  std::move(admitted).applyTo(impl_->scene, [this](const EntityId& id) {
    if (impl_->beliefs) impl_->beliefs->keepShapeOf(id);  // an agent may still believe the old one
  });
  if (impl_->journal && !impl_->restoring) impl_->recorder.add(update);
}

void Engine::inform(const EntityId& agent, const EntityId& object) {
  const core::Scene& scene = impl_->scene;
  if (!scene.contains(agent) || !sdk::isAgent(scene.kind(agent)))
    throw UsageError("inform.agent", "no agent '" + agent + "' in the scene");
  if (!scene.contains(object) || sdk::isAgent(scene.kind(object)))
    throw UsageError("inform." + agent, "no object '" + object + "' in the scene (agents know where agents are)");
  if (impl_->beliefs) impl_->beliefs->inform(agent, object);
  if (impl_->journal && !impl_->restoring) impl_->recorder.inform(agent, object);
}

bool Engine::perAgentBeliefs() const { return impl_->beliefs != nullptr; }

std::optional<EntityKind> Engine::kindOf(const EntityId& id) const {
  if (!impl_->scene.contains(id)) return std::nullopt;
  return impl_->scene.kind(id);
}

std::optional<Pose> Engine::poseOf(const EntityId& id) const {
  if (!impl_->scene.contains(id)) return std::nullopt;
  return impl_->scene.pose(id);
}

std::size_t Engine::entityCount() const { return impl_->scene.all().size(); }

double Engine::lastTime() const { return impl_->last_time; }

std::vector<FactChange> Engine::step(double time) {
  const core::ChangeSet changes = impl_->scene.takeChanges();
  const auto base = impl_->scheduler.step(changes, time);
  auto out = impl_->update(base, time);
  impl_->last_perception_update = updateCount();
  return out;
}

std::vector<FactChange> Engine::stepWithin(double time) {
  // The first update after a restart matches the restored models with the scene: whole, so
  // that facts still owed are not withdrawn from them and stated again.
  if (impl_->frame_budget <= 0 || impl_->reconcile_pending) return step(time);
  const auto started = std::chrono::steady_clock::now();
  const core::ChangeSet changes = impl_->scene.takeChanges();
  const auto base = impl_->scheduler.step(changes, time, impl_->frame_budget);
  const FactUpdate staging = impl_->staging(0);
  auto out = impl_->update(base, time, true, &staging);
  impl_->last_perception_update = updateCount();
  impl_->scheduler.noteBudgetedUpdate(std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
  return out;
}

std::vector<FactChange> Engine::catchUp() {
  if (impl_->scheduler.owing().empty()) return {};
  const double time = impl_->last_time;
  std::optional<double> budget;
  if (impl_->frame_budget > 0) budget = impl_->frame_budget;
  const auto base = impl_->scheduler.catchUp(time, budget);
  const FactUpdate staging = impl_->staging(impl_->last_perception_update);
  return impl_->update(base, time, false, &staging);
}

std::vector<std::string> Engine::pendingRelations() const { return impl_->scheduler.owing(); }

double Engine::frameBudget() const { return impl_->frame_budget; }

void Engine::setFrameBudget(double seconds) {
  if (!(seconds >= 0) || seconds > Deployment::kMaxFrameBudget) throw UsageError("frame_budget", "expected 0 (no budget) to 3600 seconds");
  impl_->frame_budget = seconds;
}

std::vector<FactChange> Engine::query(const std::string& relation, const EntityId& agent, const EntityId& object,
                                      double time) {
  if (!impl_->scheduler.has(relation)) {
    std::vector<std::string> names = impl_->scheduler.relationNames();
    throw UsageError("relation", "no relation '" + relation + "' is running (running: " + core::joinedNames(names) + ")");
  }
  // Perception reported since the last step is applied first, so the answer is current;
  // both go into one update.
  const core::ChangeSet changes = impl_->scene.takeChanges();
  auto base = impl_->scheduler.step(changes, time);
  const auto& d = impl_->scheduler.descriptor(relation);
  const bool agent_first = d.subject == sdk::ArgumentKind::Agent || d.object != sdk::ArgumentKind::Agent;
  auto answer = agent_first ? impl_->scheduler.query(relation, agent, object, time)
                            : impl_->scheduler.query(relation, object, agent, time);
  base.insert(base.end(), std::make_move_iterator(answer.begin()), std::make_move_iterator(answer.end()));
  return impl_->update(base, time);
}

namespace {
void checkAnswerCount(std::size_t answers, const QueryLimits& limits) {
  if (answers > limits.max_answers)
    throw UsageError("query", "the query has more than " + std::to_string(limits.max_answers) +
                                  " answers over the models: bind more of its terms, or ask one model");
}
// An answer about a time whose history is no longer kept would be silently incomplete.
void checkKept(const core::KnowledgeBase& kb, const HistoryRetention& retention, double time) {
  const auto from = kb.historyKeptFrom();
  if (!from || time >= *from) return;
  std::ostringstream msg;
  msg << "t=" << time << " is before the history kept (from t=" << *from << "; history.keep_seconds "
      << retention.keep_seconds << ", history.keep_periods " << retention.keep_periods << ")";
  throw UsageError("at", msg.str());
}
}  // namespace

std::vector<QueryAnswer> Engine::ask(const Query& query, const AskOptions& options) {
  if (query.empty()) throw UsageError("query", "the query has no pattern");
  std::vector<std::string> models;
  if (options.at) {
    models = impl_->kb->historyModels();
  } else {
    models = impl_->kb->models();
  }
  if (!options.model.empty()) {
    if (std::find(models.begin(), models.end(), options.model) == models.end())
      throw UsageError("model", "no model '" + options.model + "' (models: " + core::joinedNames(models) + ")");
    models = {options.model};
  }
  std::vector<QueryAnswer> out;
  if (options.at) {
    checkKept(*impl_->kb, impl_->retention, *options.at);
    for (const auto& m : models) {
      auto answers = matchQuery(query, m, impl_->kb->factsAt(m, *options.at), options.limits);
      out.insert(out.end(), std::make_move_iterator(answers.begin()), std::make_move_iterator(answers.end()));
      checkAnswerCount(out.size(), options.limits);
    }
    return out;
  }
  if (options.compute_on_demand) {
    const double time = impl_->last_time;
    const core::ChangeSet changes = impl_->scene.takeChanges();
    // Perception reported since the last step first; nothing new, no step: a step would count
    // the agents' sightings again (beliefs' gone_after counts updates).
    std::vector<core::BaseChange> base;
    if (!changes.empty()) base = impl_->scheduler.step(changes, time);
    // What a frame budget left owed is evaluated first: an answer is about the scene now.
    const bool owed = changes.empty() && !impl_->scheduler.owing().empty();
    if (owed) base = impl_->scheduler.catchUp(time, std::nullopt);
    auto answers = impl_->evaluateOnDemand(query, options.model, time);
    if (!changes.empty() || owed || !answers.empty()) {
      base.insert(base.end(), std::make_move_iterator(answers.begin()), std::make_move_iterator(answers.end()));
      impl_->update(base, time, !changes.empty());
    }
  }
  for (const auto& m : models) {
    auto answers = matchQuery(query, m, impl_->kb->facts(m), options.limits);
    out.insert(out.end(), std::make_move_iterator(answers.begin()), std::make_move_iterator(answers.end()));
    checkAnswerCount(out.size(), options.limits);
  }
  return out;
}

std::vector<FactRecord> Engine::facts(const std::string& model) const { return impl_->kb->facts(model); }

std::vector<FactRecord> Engine::factsAt(const std::string& model, double time) const {
  checkKept(*impl_->kb, impl_->retention, time);
  return impl_->kb->factsAt(model, time);
}
std::optional<double> Engine::historyKeptFrom() const { return impl_->kb->historyKeptFrom(); }
std::vector<FactInterval> Engine::history(const std::string& model, const TriplePattern& pattern) const {
  return impl_->kb->history(model, pattern);
}
std::vector<std::string> Engine::models() const { return impl_->kb->models(); }

std::vector<FactChange> Engine::assertFacts(const std::vector<FactRecord>& facts, const std::string& source,
                                            double time) {
  std::vector<core::BaseChange> base;
  for (const auto& f : facts) {
    if (!f.model.empty() && !impl_->scene.contains(f.model))
      throw InputError(source, 0, "fact '" + f.subject + " " + f.predicate + " " + f.object + "' is for model '" +
                                      f.model + "', which is no agent in the scene");
    base.push_back({core::BaseChange::Op::Add, {f.subject, f.predicate, f.object, f.model, f.measurement}, source});
  }
  return impl_->update(base, time, false);
}

int Engine::subscribe(Query query, std::string model, std::function<void(const AnswerChange&)> callback) {
  if (query.empty()) throw UsageError("query", "subscribe: the query has no pattern");
  return impl_->subscriptions->onQuery(std::move(query), std::move(model), std::move(callback));
}

int Engine::subscribeUpdates(std::function<void(const FactUpdate&)> callback) {
  return impl_->subscriptions->onUpdate(std::move(callback));
}

void Engine::setUpdateTag(std::string tag) { impl_->tag = std::move(tag); }
std::uint64_t Engine::updateCount() const { return impl_->publication->count(); }
const Journal* Engine::journal() const { return impl_->journal.get(); }
const std::optional<SceneRestore>& Engine::restoredScene() const { return impl_->restored; }

int Engine::subscribe(std::function<void(const FactChange&)> callback) {
  return impl_->subscriptions->onChange(std::move(callback));
}
void Engine::unsubscribe(int id) { impl_->subscriptions->remove(id); }

const LoadReport& Engine::loadReport() const { return impl_->loader.report(); }
const std::vector<std::string>& Engine::notices() const { return impl_->notices; }
const std::vector<RuntimeFailure>& Engine::failures() const { return impl_->scheduler.failures(); }

std::vector<RelationInfo> Engine::relations() const {
  std::vector<RelationInfo> out;
  for (const auto& kv : impl_->info) {
    out.push_back(kv.second);
    out.back().stopped = impl_->scheduler.stopped(kv.first);
  }
  return out;
}
bool Engine::hasRelation(const std::string& name) const { return impl_->info.count(name) != 0; }

void Engine::setVisibilitySampling(const VisibilitySampling& sampling) {
  if (sampling.samples_per_axis < 2 || sampling.samples_per_axis > 4096)
    throw UsageError("visibility.samples_per_axis", "must be 2 to 4096, not " +
                                std::to_string(sampling.samples_per_axis));
  if (sampling.grid_width < 2 || sampling.grid_height < 2 || sampling.grid_width > 8192 || sampling.grid_height > 8192)
    throw UsageError("visibility.grid", "must be 2 to 8192 pixels a side");
  if (!(sampling.refine_within >= 0.0 && sampling.refine_within <= 1.0))
    throw UsageError("visibility.refine_within", "must be 0 to 1 (a share of the target), not " +
                                                     std::to_string(sampling.refine_within));
  impl_->geometry.setSamplesPerAxis(sampling.samples_per_axis);
  impl_->geometry.setRefineWithin(sampling.refine_within);
  impl_->geometry.setPixelGrid(sampling.method == VisibilitySampling::Method::PixelGrid ? sampling.grid_width : 0,
                               sampling.grid_height);
}

unsigned Engine::threads() const { return impl_->scheduler.threads(); }

}  // namespace vantage

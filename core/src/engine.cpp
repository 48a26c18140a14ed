#include "vantage/engine.hpp"

#include "vantage/diagnostics.hpp"
#include "vantage/bounds.hpp"

#include <algorithm>
#include <filesystem>
#include <functional>
#include <optional>
#include <thread>
#include <cmath>
#include <set>
#include <sstream>

#include "queries/geometry.hpp"
#include "knowledge/knowledge_base.hpp"
#include "world/mesh_loader.hpp"
#include "loading/plugin_loader.hpp"
#include "world/scene.hpp"
#include "scheduling/scheduler.hpp"
#include "config/recording.hpp"
#include "vantage/error.hpp"

namespace vantage {
namespace {

std::string joined(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& i : items) out += (out.empty() ? "" : ", ") + i;
  return out.empty() ? "none" : out;
}

double parseParameter(const sdk::ParameterSpec& spec, const ParameterSetting& setting, const std::string& relation) {
  const std::string& text = setting.text;
  const std::string field = "relations." + relation + "." + spec.name;
  double value = 0.0;
  if (spec.type == sdk::ParameterType::Boolean) {
    if (text == "true") value = 1.0;
    else if (text == "false") value = 0.0;
    else throw InputError(setting.where.file, setting.where.line, field + ": expected true or false, got '" + text + "'");
    return value;
  }
  if (spec.type == sdk::ParameterType::Choice) {
    for (const auto& c : spec.choices)
      if (c.name == text) return c.value;
    throw InputError(setting.where.file, setting.where.line,
                     field + ": expected one of " + sdk::choiceNames(spec) + ", got '" + text + "'");
  }
  std::size_t used = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(value))
    throw InputError(setting.where.file, setting.where.line, field + ": expected a number, got '" + text + "'");
  if (spec.type == sdk::ParameterType::Integer && value != std::floor(value))
    throw InputError(setting.where.file, setting.where.line, field + ": expected an integer, got '" + text + "'");
  if (value < spec.min || value > spec.max) {
    std::ostringstream msg;
    msg << field << ": " << text << " is outside [" << spec.min << ", " << spec.max << "]";
    throw InputError(setting.where.file, setting.where.line, msg.str());
  }
  return value;
}

}  // namespace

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
  std::map<int, std::function<void(const FactChange&)>> subscribers;
  struct QuerySubscription {
    Query query;
    std::string model;
    std::function<void(const AnswerChange&)> callback;
    std::map<std::string, std::vector<QueryAnswer>> answers;  // per model, as last announced
    std::set<std::string> over_limits;  // models whose answers exceed the query limits
  };
  std::map<int, QuerySubscription> query_subscribers;
  std::map<int, std::function<void(const FactUpdate&)>> update_subscribers;
  int next_subscriber = 1;

  std::unique_ptr<Journal> journal;
  EngineOptions::Resume resume = EngineOptions::Resume::Continue;
  std::uint64_t recovered_updates = 0;  // updates the journal held at start
  bool reconcile_pending = false;       // the models are restored, not yet matched to the scene
  bool redeliver_pending = false;       // recovered updates not known to have reached the subscribers
  bool compaction_failing = false;      // the last compaction of the journal failed
  std::uint64_t update_count = 0;
  std::string tag;
  double last_time = 0.0;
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
  std::vector<FactChange> update(const std::vector<core::BaseChange>& base, double time, bool stepped = true);
  // What the journal records of the scene with an update (SceneRecord).
  SceneRecord sceneRecord(double time, bool stepped);
  // Applies the journal's perception and beliefs again (Resume::Continue).
  void restoreScene(Engine& engine);
  void publish(const FactUpdate& update);
  // Folds the journal file's updates into a snapshot once retention.snapshot_every of them
  // are held after the last one.
  void compactJournal();
  void notifyQueries(const std::vector<FactChange>& changes, double time);
  std::vector<core::BaseChange> evaluateOnDemand(const Query& query, const std::string& model, double time);
};

Engine::Engine(const Deployment& deployment, EngineOptions options) : impl_(std::make_unique<Impl>()) {
  setVisibilitySampling(options.visibility);
  if (options.on_hang) impl_->scheduler.setHangReport(options.on_hang);
  // Plugins are probed in forked children: forked before the engine starts threads of its
  // own, so that none holds a lock (the allocator's, under a sanitizer) the child needs.
  impl_->configure(deployment, options);
  impl_->scheduler.setThreads(options.threads > 0 ? options.threads : std::max(1u, std::thread::hardware_concurrency()));
  const double kept_mib = deployment.kept_views_mib.value_or(Deployment::kDefaultKeptViewsMiB);
  impl_->geometry.keptViews().setLimit(static_cast<std::size_t>(kept_mib * 1024 * 1024));
  impl_->openJournal(options);
  // What an exported recording names as its deployment.
  if (impl_->journal && !deployment.file.empty())
    impl_->journal->setMeta("deployment", std::filesystem::absolute(deployment.file).lexically_normal().string());
  if (impl_->journal && impl_->resume == EngineOptions::Resume::Continue && impl_->recovered_updates > 0)
    impl_->restoreScene(*this);
}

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
      engine.apply(core::perceptionOf(parsed[i]));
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
    if (resume == EngineOptions::Resume::Continue) update_count = recovered_updates;
    redeliver_pending = journal->recovery().delivered < recovered_updates;
    last_time = journal->lastTime();
  }
}

std::vector<FactChange> Engine::Impl::update(const std::vector<core::BaseChange>& base, double time, bool stepped) {
  const std::uint64_t number = ++update_count;
  last_time = time;
  if (resume == EngineOptions::Resume::Replay && number <= recovered_updates) {
    // The journal holds this update's records already.
    recorder.clear();
    scheduler.takeBeliefChanges();
    if (beliefs) beliefs->takeRecounted();
    // Folded into the snapshot: delivered, and its tag no longer kept.
    if (number < journal->firstInMemory()) return {};
    const FactUpdate& then = journal->updates()[number - journal->firstInMemory()];  // not trimmed before the first append
    if (then.tag != tag || then.time != time) {
      std::ostringstream msg;
      msg << "update " << number << " is '" << then.tag << "' at t=" << then.time << " in the journal but '" << tag
          << "' at t=" << time << " here: the journal was written by another run";
      throw InputError(journal->path(), 0, msg.str());
    }
    // Committed by the previous run, perhaps never delivered: published again, marked.
    if (number > journal->recovery().delivered) {
      FactUpdate again = then;
      again.replayed = true;
      publish(again);
      journal->markDelivered(number);
    }
    return {};
  }
  if (journal && resume == EngineOptions::Resume::Continue && redeliver_pending) {
    redeliver_pending = false;
    for (const FactUpdate& then : journal->updates()) {
      if (then.number <= journal->recovery().delivered || then.number > recovered_updates) continue;
      FactUpdate again = then;
      again.replayed = true;
      publish(again);
      journal->markDelivered(then.number);
    }
  }
  FactUpdate u;
  u.number = number;
  u.time = time;
  u.tag = tag;
  const std::vector<std::string> agents = scene.ids(true);
  if (reconcile_pending) {
    reconcile_pending = false;
    auto keep = [this](const std::string&, const std::string& subject, const std::string&, const std::string& object,
                       const std::string& source) {
      if (source.rfind("import", 0) == 0) return true;
      // On-demand answers stay until asked again, as they would have without the restart.
      return scheduler.has(source) && scheduler.trigger(source) == sdk::Trigger::OnDemand &&
             (scene.contains(subject) || scene.contains(object));
    };
    u.changes = kb->reconcile(scheduler.currentBase(true), keep, agents, time);
  } else {
    u.changes = kb->apply(base, agents, time);
  }
  if (journal) {
    journal->append(u, sceneRecord(time, stepped));  // durable before anyone hears of it
    u.first_seq = journal->updates().back().first_seq;
  }
  publish(u);
  if (journal) {
    journal->markDelivered(u.number);
    compactJournal();
  }
  return std::move(u.changes);
}

void Engine::Impl::compactJournal() {
  if (retention.snapshot_every == 0 || journal->updatesSinceSnapshot() < retention.snapshot_every) return;
  try {
    journal->compact(kb->state(), kb->historyKeptFrom());
    compaction_failing = false;
  } catch (const std::exception& e) {
    // The updates stay in the file (the transaction rolled back): nothing is lost, the file
    // is only larger. Tried again at the next update; said once.
    if (!compaction_failing)
      notices.push_back(std::string("journal ") + journal->path() + ": compaction failed (tried again at each update): " +
                        e.what());
    compaction_failing = true;
  }
}

void Engine::Impl::publish(const FactUpdate& u) {
  for (const auto& c : u.changes)
    for (const auto& [id, cb] : subscribers) cb(c);
  notifyQueries(u.changes, u.time);
  for (const auto& [id, cb] : update_subscribers) cb(u);
}

void Engine::Impl::notifyQueries(const std::vector<FactChange>& changes, double time) {
  if (query_subscribers.empty() || changes.empty()) return;
  std::map<std::string, std::set<std::string>> touched;  // model -> predicates changed
  for (const auto& c : changes) touched[c.fact.model].insert(c.fact.predicate);
  for (auto& [id, sub] : query_subscribers) {
    for (const auto& [model, predicates] : touched) {
      if (!sub.model.empty() && sub.model != model) continue;
      const bool relevant = std::any_of(sub.query.begin(), sub.query.end(), [&changed = predicates](const TriplePattern& p) {
        return isVariable(p[1]) || changed.count(p[1]);
      });
      if (!relevant) continue;
      std::vector<QueryAnswer> now;
      try {
        now = matchQuery(sub.query, model, kb->facts(model));
      } catch (const UsageError& e) {
        // Grown beyond its limits since it was subscribed: its answers stay as last announced.
        if (sub.over_limits.insert(model).second)
          notices.push_back("subscription " + std::to_string(id) + ": " + e.message() + "; its answers are no longer updated");
        continue;
      }
      sub.over_limits.erase(model);
      std::vector<QueryAnswer>& before = sub.answers[model];
      std::vector<QueryAnswer> gone, came;
      std::set_difference(before.begin(), before.end(), now.begin(), now.end(), std::back_inserter(gone));
      std::set_difference(now.begin(), now.end(), before.begin(), before.end(), std::back_inserter(came));
      before = now;
      for (auto& a : gone) sub.callback({FactChange::Op::Remove, std::move(a), time});
      for (auto& a : came) sub.callback({FactChange::Op::Add, std::move(a), time});
    }
  }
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
    auto fits = [&](sdk::ArgumentKind kind, const EntityId& id) {
      const EntityKind k = scene.kind(id);
      return kind == sdk::ArgumentKind::Entity || (kind == sdk::ArgumentKind::Agent) == sdk::isAgent(k);
    };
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
    const std::vector<EntityId> ids = scene.entities();
    std::vector<std::pair<EntityId, EntityId>> pairs;
    for (const auto& a : ids) {
      if (!fits(d.subject, a)) continue;
      for (const auto& b : ids) {
        if (a == b || !fits(d.object, b)) continue;
        // The fact of an agent-centred relation goes to that agent's model.
        if (!model.empty()) {
          const bool a_agent = d.subject == sdk::ArgumentKind::Agent, b_agent = d.object == sdk::ArgumentKind::Agent;
          if ((a_agent && a != model) || (b_agent && !a_agent && b != model)) continue;
        }
        if (!unrestricted && !named.count(a) && !named.count(b)) continue;
        pairs.emplace_back(a, b);
      }
    }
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
  const LoadReport& report = loader.report();
  if (d.policy.value_or(LoadPolicy::Lenient) == LoadPolicy::Strict && !report.problems.empty()) {
    std::string msg = "plugin policy is strict and " + std::to_string(report.problems.size()) + " plugin load(s) failed:";
    for (const auto& p : report.problems) msg += "\n  " + p.library + ": " + toString(p.failure) + ": " + p.reason;
    throw InputError(d.file, 0, msg);
  }

  std::vector<std::string> available;
  for (const auto& [name, entry] : loader.relations()) available.push_back(name);
  auto searched = [&] {
    std::string where;
    for (const auto& dir : report.searched) where += "\n  " + dir;
    return where.empty() ? std::string(" (no directory)") : where;
  };
  if (available.empty() && options.search_plugins)
    throw InputError(d.file, 0,
                     "no relation plugin was found, so no fact can be computed; searched:" + searched() +
                         "\n(set VANTAGE_PLUGIN_PATH or the deployment's plugin_paths to the folder holding them)");

  // Settings must name relations and parameters that exist, and enabled relations a plugin
  // that provides them.
  std::vector<std::pair<std::string, const RelationSetting*>> missing;
  for (const auto& [name, setting] : d.relations) {
    if (!loader.relations().count(name)) {
      const auto& contract = contractRelationNames();
      if (std::find(contract.begin(), contract.end(), name) == contract.end())
        throw InputError(setting.where.file, setting.where.line,
                         "unknown relation '" + name + "' (available: " + joined(available) + ")");
      if (setting.enabled.value_or(true)) missing.push_back({name, &setting});
      continue;
    }
    const auto& desc = loader.relations().at(name).descriptor;
    for (const auto& [param, value] : setting.parameters) {
      const bool known = std::any_of(desc.parameters.begin(), desc.parameters.end(),
                                     [&param_name = param](const sdk::ParameterSpec& p) { return p.name == param_name; });
      if (!known) {
        std::vector<std::string> names{"enabled", "trigger", "period", "isolation", "deadline"};
        for (const auto& p : desc.parameters) names.push_back(p.name);
        throw InputError(value.where.file, value.where.line,
                         "relation '" + name + "' has no parameter '" + param + "' (it has: " + joined(names) + ")");
      }
    }
    if (setting.trigger == sdk::Trigger::Periodic && !setting.period && desc.trigger != sdk::Trigger::Periodic)
      throw InputError(setting.where.file, setting.where.line,
                       "relations." + name + ": a periodic trigger needs a 'period' in seconds");
    const sdk::Trigger trigger = setting.trigger.value_or(desc.trigger);
    if (setting.period && trigger != sdk::Trigger::Periodic)
      throw InputError(setting.where.file, setting.where.line,
                       "relations." + name + ".period: a period is used only with trigger: periodic, and this relation's trigger is " +
                           sdk::toString(trigger));
  }

  if (!missing.empty()) {
    std::string names;
    for (const auto& [name, setting] : missing) names += (names.empty() ? "'" : ", '") + name + "'";
    throw InputError(missing.front().second->where.file, missing.front().second->where.line,
                     "relation" + std::string(missing.size() > 1 ? "s " : " ") + names +
                         (missing.size() > 1 ? " are" : " is") +
                         " enabled, but no loaded plugin provides it (set enabled: false to run without it); searched:" +
                         searched());
  }

  // Rules: the built-in ones, then the deployment's, whose premises must be produced.
  std::vector<Rule> rules = d.builtin_rules ? builtinRules() : std::vector<Rule>{};
  std::set<std::string> produced;
  for (const auto& [name, entry] : loader.relations())
    produced.insert(entry.descriptor.predicates.begin(), entry.descriptor.predicates.end());
  for (const auto& r : rules) produced.insert(r.head[1]);
  produced.insert(d.asserted_predicates.begin(), d.asserted_predicates.end());
  for (const auto& r : d.rules) produced.insert(r.rule.head[1]);
  // A rule may not write what a relation states (two sources of one predicate would put both
  // `APPLE isVisible true` and `false` in a model), nor take a built-in rule's name.
  std::map<std::string, std::string> stated_by;
  for (const auto& [name, entry] : loader.relations())
    for (const auto& p : entry.descriptor.predicates) stated_by[p] = name;
  for (const auto& r : d.rules) {
    for (const auto& builtin : builtinRules())
      if (r.rule.name == builtin.name)
        throw InputError(r.where.file, r.where.line,
                         "rule '" + r.rule.name + "' has the name of a built-in rule; give it another name" +
                             (d.builtin_rules ? "" : " (built-in rules are off, but facts name their rule)"));
    if (auto it = stated_by.find(r.rule.head[1]); it != stated_by.end())
      throw InputError(r.where.file, r.where.line,
                       "rule '" + r.rule.name + "' concludes '" + r.rule.head[1] + "', which relation '" + it->second +
                           "' states; a rule may conclude only predicates no relation states");
  }
  for (const auto& r : d.rules) {
    for (const auto& pattern : r.rule.body)
      if (!produced.count(pattern[1]))
        throw InputError(r.where.file, r.where.line,
                         "rule '" + r.rule.name + "' uses predicate '" + pattern[1] +
                             "', which no relation or rule produces (known: " +
                             joined({produced.begin(), produced.end()}) + ")");
    rules.push_back(r.rule);
  }
  kb = std::make_unique<core::KnowledgeBase>(std::move(rules));
  retention = d.historyRetention();
  kb->setRetention(retention);

  // A shared parameter takes one value for every relation that declares it: the one set
  // under any of them (two different settings are an error naming both).
  std::map<std::string, std::pair<double, SourceRef>> shared_values;
  for (const auto& [name, entry] : loader.relations()) {
    const RelationSetting* setting = d.relations.count(name) ? &d.relations.at(name) : nullptr;
    if (!setting || !setting->enabled.value_or(true)) continue;
    for (const auto& spec : entry.descriptor.parameters) {
      if (!spec.shared) continue;
      auto it = setting->parameters.find(spec.name);
      if (it == setting->parameters.end()) continue;
      const double v = parseParameter(spec, it->second, name);
      auto [known, fresh] = shared_values.try_emplace(spec.name, v, it->second.where);
      if (!fresh && known->second.first != v)
        throw InputError(it->second.where.file, it->second.where.line,
                         "relations." + name + "." + spec.name + ": '" + spec.name +
                             "' is shared by every relation that reads it, and is already set to a different value at " +
                             known->second.second.file + ":" + std::to_string(known->second.second.line));
    }
  }

  for (const auto& [name, entry] : loader.relations()) {
    const RelationSetting* setting = d.relations.count(name) ? &d.relations.at(name) : nullptr;
    if (setting && !setting->enabled.value_or(true)) continue;
    core::RelationSlot slot;
    slot.keep_alive = entry.keep_alive;
    slot.descriptor = entry.descriptor;
    slot.trigger = setting && setting->trigger ? *setting->trigger : entry.descriptor.trigger;
    slot.period = setting && setting->period ? *setting->period : entry.descriptor.period;
    slot.isolation = setting && setting->isolation ? *setting->isolation : Isolation::InProcess;
    slot.deadline = setting && setting->deadline ? *setting->deadline
                    : slot.isolation == Isolation::Process ? kIsolatedDeadlineSeconds
                                                           : 0.0;
    std::map<std::string, double> values = sdk::defaultParameters(entry.descriptor).values();
    for (const auto& spec : entry.descriptor.parameters) {
      if (spec.shared && shared_values.count(spec.name)) values[spec.name] = shared_values.at(spec.name).first;
      else if (setting)
        if (auto it = setting->parameters.find(spec.name); it != setting->parameters.end())
          values[spec.name] = parseParameter(spec, it->second, name);
    }
    try {
      slot.relation = entry.factory();
      if (!slot.relation) throw std::runtime_error("its factory returned no relation");
      slot.relation->configure(sdk::Parameters{values});
      // A broken promise of where it holds would silently lose facts: refused here.
      if (const auto locality = slot.relation->locality();
          locality && !(std::isfinite(locality->margin) && locality->margin >= 0.0 &&
                        std::isfinite(locality->size_factor) && locality->size_factor >= 0.0))
        throw std::runtime_error("its locality() is not finite and non-negative (margin " +
                                 std::to_string(locality->margin) + " m, size factor " +
                                 std::to_string(locality->size_factor) + ")");
    } catch (const std::exception& e) {
      throw InputError(setting ? setting->where.file : entry.library, setting ? setting->where.line : 0,
                       "relation '" + name + "' rejected its configuration: " + e.what());
    }
    info[name] = RelationInfo{entry.descriptor, slot.trigger, slot.period, values, entry.library, slot.isolation, slot.deadline, ""};
    scheduler.add(std::move(slot));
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

namespace {

// An entity built from a spec and checked, ready to enter the scene: meshes loaded, a
// robot's model read and matched against what the spec names.
core::Entity prepareObject(const ObjectSpec& object, const std::string& field, const MeshLimits& limits) {
  if (const std::string p = bounds::id(object.id); !p.empty()) throw UpdateError(field + ".id", p);
  if (const std::string p = bounds::pose(object.pose); !p.empty())
    throw UpdateError(field + ".pose", "object '" + object.id + "': the pose " + p);
  if (const std::string p = bounds::shape(object.shape); !p.empty())
    throw UpdateError(field + ".shape", "object '" + object.id + "': " + p);
  if (object.color && !((object.color->array() >= 0.0).all() && (object.color->array() <= 1.0).all()))
    throw UpdateError(field + ".color", "object '" + object.id + "': a colour is red, green and blue, each from 0 to 1");
  core::Entity e;
  e.id = object.id;
  e.kind = EntityKind::Object;
  e.pose = object.pose;
  e.movable = object.movable;
  e.color = object.color;
  e.shape = object.shape;
  if (auto* mesh = std::get_if<sdk::MeshShape>(&e.shape); mesh && mesh->triangles.empty()) {
    try {
      e.shape = core::loadMesh(mesh->path, mesh->scale, limits);  // a bad file is an InputError naming it
    } catch (InputError& error) {
      error.setField(field + ".shape.mesh");
      throw;
    }
  }
  return e;
}

core::Entity prepareAgent(const AgentSpec& agent, const std::string& field, const MeshLimits& limits) {
  if (const std::string p = bounds::id(agent.id); !p.empty()) throw UpdateError(field + ".id", p);
  if (!sdk::isAgent(agent.kind)) throw UpdateError(field + ".kind", "agent '" + agent.id + "' must be a human or a robot");
  if (const std::string p = bounds::pose(agent.pose); !p.empty())
    throw UpdateError(field + ".pose", "agent '" + agent.id + "': the pose " + p);
  const bool human = agent.kind == EntityKind::Human;
  if (human)
    if (const std::string p = bounds::humanHeight(agent.state.height); !p.empty())
      throw UpdateError(field + ".height", "agent '" + agent.id + "': " + p);
  if (agent.state.gaze_target)
    if (const std::string p = bounds::position(*agent.state.gaze_target); !p.empty())
      throw UpdateError(field + ".gaze.target", "the gaze target of '" + agent.id + "' " + p);
  if (const auto& pointing = agent.state.pointing) {
    if (human)
      if (const std::string p = bounds::humanHand(pointing->hand); !p.empty()) throw UpdateError(field + ".pointing.hand", p);
    if (pointing->target_entity.empty())
      if (const std::string p = bounds::position(pointing->target); !p.empty())
        throw UpdateError(field + ".pointing.target", "the pointing target of '" + agent.id + "' " + p);
  }
  if (!human && !agent.urdf.empty())
    if (const std::string p = bounds::path(agent.urdf); !p.empty()) throw UpdateError(field + ".urdf", "the URDF path " + p);
  if (agent.camera)
    if (const std::string p = bounds::camera(*agent.camera); !p.empty()) throw UpdateError(field + ".camera", "the camera's " + p);
  if (human && (agent.camera || !agent.urdf.empty() || !agent.joints.empty() || !agent.end_effectors.empty()))
    throw UpdateError(field, "agent '" + agent.id + "' is a human: only a robot has a URDF, joints, a camera or end effectors");
  core::Entity e;
  e.id = agent.id;
  e.kind = agent.kind;
  e.pose = agent.pose;
  e.movable = true;
  e.agent = agent.state;
  e.agent_spec = agent;
  if (agent.kind == EntityKind::Robot && !agent.urdf.empty()) {
    try {
      e.robot = core::RobotModel::load(agent.urdf, limits);  // a bad file is an InputError naming it
    } catch (InputError& error) {
      error.setField(field + ".urdf");
      throw;
    }
    try {
      core::checkRobotSpec(*e.robot, agent);
    } catch (const std::invalid_argument& error) {
      throw UpdateError(field, std::string(agent.urdf) + ": " + error.what());
    }
  }
  return e;
}

std::string itemField(const std::string& given, const char* list, std::size_t index) {
  return given.empty() ? std::string(list) + "[" + std::to_string(index) + "]" : given;
}

}  // namespace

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
  core::Scene& scene = impl_->scene;
  // What the scene will hold after each stage, to check later items against earlier ones:
  // the scene less what this update removes plus what it adds, an overlay (a copy of the
  // scene per update would make loading n objects one by one quadratic).
  std::set<EntityId> removed;
  std::map<EntityId, std::pair<EntityKind, const core::RobotModel*>> admitted;
  auto kindOf = [&](const EntityId& id) -> std::optional<EntityKind> {
    if (auto it = admitted.find(id); it != admitted.end()) return it->second.first;
    if (removed.count(id) || !scene.contains(id)) return std::nullopt;
    return scene.kind(id);
  };
  auto robotOf = [&](const EntityId& id) -> const core::RobotModel* {
    if (auto it = admitted.find(id); it != admitted.end()) return it->second.second;
    return scene.entity(id).robot.get();
  };
  for (std::size_t i = 0; i < update.remove.size(); ++i) {
    const auto& item = update.remove[i];
    const std::string field = itemField(item.field, "remove", i);
    if (!kindOf(item.value)) throw UpdateError(field, "no entity '" + item.value + "' in the scene");
    removed.insert(item.value);
  }
  std::vector<core::Entity> added;
  auto admit = [&](core::Entity e, const std::string& field) {
    if (kindOf(e.id)) throw UpdateError(field + ".id", "'" + e.id + "' is already in the scene");
    admitted[e.id] = {e.kind, e.robot.get()};
    added.push_back(std::move(e));
  };
  for (std::size_t i = 0; i < update.add_agents.size(); ++i) {
    const std::string field = itemField(update.add_agents[i].field, "add", i);
    admit(prepareAgent(update.add_agents[i].value, field, impl_->mesh_limits), field);
  }
  for (std::size_t i = 0; i < update.add_objects.size(); ++i) {
    const std::string field = itemField(update.add_objects[i].field, "add", update.add_agents.size() + i);
    admit(prepareObject(update.add_objects[i].value, field, impl_->mesh_limits), field);
  }
  for (std::size_t i = 0; i < update.moves.size(); ++i) {
    const auto& [id, pose] = update.moves[i].value;
    const std::string field = itemField(update.moves[i].field, "move", i);
    if (!kindOf(id)) throw UpdateError(field, "no entity '" + id + "' in the scene");
    if (const std::string p = bounds::pose(pose); !p.empty()) throw UpdateError(field, "the pose of '" + id + "' " + p);
  }
  for (std::size_t i = 0; i < update.agents.size(); ++i) {
    const AgentUpdate& a = update.agents[i].value;
    const std::string field = itemField(update.agents[i].field, "agents", i);
    const std::optional<EntityKind> kind = kindOf(a.id);
    if (!kind || !sdk::isAgent(*kind)) throw UpdateError(field, "no agent '" + a.id + "' in the scene");
    if (a.gaze_set && a.gaze)
      if (const std::string p = bounds::position(*a.gaze); !p.empty())
        throw UpdateError(field + ".gaze", "the gaze target of '" + a.id + "' " + p);
    if (a.gaze_set && !a.gaze_entity.empty() && !kindOf(a.gaze_entity))
      throw UpdateError(field + ".gaze.target", "no entity '" + a.gaze_entity + "' to look at");
    if (a.pointing_set && a.pointing && !a.pointing->target_entity.empty() && !kindOf(a.pointing->target_entity))
      throw UpdateError(field + ".pointing.target", "no entity '" + a.pointing->target_entity + "' to point at");
    if (a.pointing_set && a.pointing && a.pointing->target_entity.empty())
      if (const std::string p = bounds::position(a.pointing->target); !p.empty())
        throw UpdateError(field + ".pointing", "the pointing target of '" + a.id + "' " + p);
    if (a.pointing_set && a.pointing && *kind == EntityKind::Human)
      if (const std::string p = bounds::humanHand(a.pointing->hand); !p.empty()) throw UpdateError(field + ".pointing.hand", p);
    if (a.posture && *kind != EntityKind::Human)
      throw UpdateError(field + ".posture", "'" + a.id + "' is not a human: only a human has a posture");
    if (!a.joints.empty() && *kind != EntityKind::Robot)
      throw UpdateError(field + ".joints", "'" + a.id + "' is not a robot: it has no joints");
    for (const auto& [name, value] : a.joints) {
      const core::RobotModel* model = robotOf(a.id);
      if (!model) throw UpdateError(field + ".joints." + name, "'" + a.id + "' has no URDF: it has no joints");
      if (const std::string problem = core::jointValueProblem(*model, name, value); !problem.empty())
        throw UpdateError(field + ".joints." + name, problem);
    }
  }
  // Everything is checked: nothing below throws for this update's input.
  for (const auto& item : update.remove) {
    if (impl_->beliefs) impl_->beliefs->keepShapeOf(item.value);  // an agent may still believe the old one
    scene.remove(item.value);
  }
  for (auto& e : added) scene.add(std::move(e));
  for (const auto& item : update.moves) scene.setPose(item.value.first, item.value.second);
  for (const auto& item : update.agents) {
    const AgentUpdate& a = item.value;
    if (a.gaze_set) scene.setGaze(a.id, a.gaze, a.gaze_entity);
    if (a.pointing_set) scene.setPointing(a.id, a.pointing);
    if (!a.joints.empty()) scene.setJoints(a.id, a.joints);
    if (a.posture) scene.setPosture(a.id, *a.posture);
  }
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

std::vector<Divergence> Engine::divergences(const std::string& agent) const {
  const core::Scene& scene = impl_->scene;
  if (!scene.contains(agent) || !sdk::isAgent(scene.kind(agent)))
    throw UsageError("agent", "no agent '" + agent + "' in the scene");
  std::vector<Divergence> out;
  if (!impl_->beliefs || impl_->beliefs->perceivesScene(agent)) return out;
  using Key = std::pair<std::string, std::string>;  // subject, predicate
  std::map<Key, std::pair<std::set<std::string>, std::set<std::string>>> sides;  // believed, actual
  std::set<std::tuple<std::string, std::string, std::string>> held, actual;
  for (const auto& f : impl_->scheduler.heldBy(agent)) held.emplace(f.subject, f.predicate, f.object);
  for (const auto& f : impl_->scheduler.sceneFactsFor(agent)) actual.emplace(f.subject, f.predicate, f.object);
  for (const auto& [s, p, o] : held)
    if (!actual.count({s, p, o})) sides[{s, p}].first.insert(o);
  for (const auto& [s, p, o] : actual)
    if (!held.count({s, p, o})) sides[{s, p}].second.insert(o);
  for (const auto& [key, objects] : sides) {
    Divergence d;
    d.agent = agent;
    d.subject = key.first;
    d.predicate = key.second;
    d.believed.assign(objects.first.begin(), objects.first.end());
    d.actual.assign(objects.second.begin(), objects.second.end());
    if (const core::Belief* b = impl_->beliefs->of(agent, d.subject)) {
      d.subject_located = b->located;
      d.subject_last_perceived = b->last_seen;
    }
    out.push_back(std::move(d));
  }
  // What the agent wrongly believes first, then what it does not know.
  std::stable_sort(out.begin(), out.end(),
                   [](const Divergence& a, const Divergence& b) { return !a.believed.empty() && b.believed.empty(); });
  return out;
}

std::string Divergence::text() const {
  auto list = [](const std::vector<std::string>& v) {
    std::string out;
    for (std::size_t i = 0; i < v.size(); ++i) out += (i == 0 ? "" : i + 1 == v.size() ? " and " : ", ") + v[i];
    return out;
  };
  std::ostringstream out;
  if (!believed.empty()) out << agent << " believes " << subject << " " << predicate << " " << list(believed);
  else if (!subject_last_perceived) out << agent << " has not perceived " << subject;
  else if (!subject_located) out << agent << " does not know where " << subject << " is";
  else out << agent << " does not know " << subject << " " << predicate << " " << list(actual);
  out << "; " << (actual.empty() ? "it does not hold" : "it " + predicate + " " + list(actual));
  if (subject_last_perceived)
    out << " (" << agent << " last perceived " << subject << " at t=" << *subject_last_perceived << ")";
  return out.str();
}

std::optional<EntityKind> Engine::kindOf(const EntityId& id) const {
  if (!impl_->scene.contains(id)) return std::nullopt;
  return impl_->scene.kind(id);
}

std::optional<Pose> Engine::poseOf(const EntityId& id) const {
  if (!impl_->scene.contains(id)) return std::nullopt;
  return impl_->scene.pose(id);
}

std::size_t Engine::entityCount() const { return impl_->scene.all().size(); }

std::vector<EntityState> Engine::sceneState() const {
  std::vector<EntityState> out;
  out.reserve(impl_->scene.all().size());
  for (const auto& [id, e] : impl_->scene.all()) {
    EntityState s;
    s.id = id;
    s.kind = e.kind;
    s.pose = e.pose;
    s.shape = &e.shape;
    s.movable = e.movable;
    s.color = e.color;
    s.box = e.world_box;
    s.revision = e.revision;
    s.shape_revision = e.shape_revision;
    if (e.body) {
      s.agent = e.agent;
      for (const auto& p : e.body->parts) s.parts.push_back({p.name, p.shape, p.pose});
      s.eyes = e.body->eyes;
      s.attention = e.body->attention;
      s.pointing = e.body->pointing;
    }
    out.push_back(std::move(s));
  }
  return out;
}

double Engine::lastTime() const { return impl_->last_time; }

std::vector<FactChange> Engine::step(double time) {
  const core::ChangeSet changes = impl_->scene.takeChanges();
  const auto base = impl_->scheduler.step(changes, time);
  return impl_->update(base, time);
}

std::vector<FactChange> Engine::query(const std::string& relation, const EntityId& agent, const EntityId& object,
                                      double time) {
  if (!impl_->scheduler.has(relation)) {
    std::vector<std::string> names = impl_->scheduler.relationNames();
    throw UsageError("relation", "no relation '" + relation + "' is running (running: " + joined(names) + ")");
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
      throw UsageError("model", "no model '" + options.model + "' (models: " + joined(models) + ")");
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
    auto answers = impl_->evaluateOnDemand(query, options.model, time);
    if (!changes.empty() || !answers.empty()) {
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
  const int id = impl_->next_subscriber++;
  Impl::QuerySubscription sub{std::move(query), std::move(model), std::move(callback), {}, {}};
  for (const auto& m : impl_->kb->models())
    if (sub.model.empty() || sub.model == m) sub.answers[m] = matchQuery(sub.query, m, impl_->kb->facts(m));
  impl_->query_subscribers.emplace(id, std::move(sub));
  return id;
}

int Engine::subscribeUpdates(std::function<void(const FactUpdate&)> callback) {
  const int id = impl_->next_subscriber++;
  impl_->update_subscribers[id] = std::move(callback);
  return id;
}

void Engine::setUpdateTag(std::string tag) { impl_->tag = std::move(tag); }
std::uint64_t Engine::updateCount() const { return impl_->update_count; }
const Journal* Engine::journal() const { return impl_->journal.get(); }
const std::optional<SceneRestore>& Engine::restoredScene() const { return impl_->restored; }

int Engine::subscribe(std::function<void(const FactChange&)> callback) {
  const int id = impl_->next_subscriber++;
  impl_->subscribers[id] = std::move(callback);
  return id;
}
void Engine::unsubscribe(int id) {
  impl_->subscribers.erase(id);
  impl_->query_subscribers.erase(id);
  impl_->update_subscribers.erase(id);
}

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

std::vector<std::string> Engine::incrementalDiscrepancies() const {
  auto describe = [](const sdk::Fact& f) {
    return "[" + (f.model.empty() ? std::string("*") : f.model) + "] " + f.subject + " " + f.predicate + " " + f.object;
  };
  std::set<std::string> incremental, full;
  for (const auto& f : impl_->scheduler.currentFacts()) incremental.insert(describe(f));
  for (const auto& f : impl_->scheduler.recomputeFromScratch()) full.insert(describe(f));
  std::vector<std::string> out;
  for (const auto& f : incremental)
    if (!full.count(f)) out.push_back("stale: " + f);
  for (const auto& f : full)
    if (!incremental.count(f)) out.push_back("missing: " + f);
  return out;
}

namespace {
std::vector<sdk::Fact> sortedFacts(std::vector<sdk::Fact> facts) {
  std::sort(facts.begin(), facts.end(), [](const sdk::Fact& a, const sdk::Fact& b) {
    return std::tie(a.model, a.subject, a.predicate, a.object) < std::tie(b.model, b.subject, b.predicate, b.object);
  });
  return facts;
}
}  // namespace

std::vector<sdk::Fact> Diagnostics::recomputeAll(Recompute method) const {
  return sortedFacts(engine_.impl_->scheduler.recomputeFromScratch(method == Recompute::Naive));
}
std::vector<sdk::Fact> Diagnostics::statedFacts() const { return sortedFacts(engine_.impl_->scheduler.currentFacts()); }
std::uint64_t Diagnostics::raysCast() const { return engine_.impl_->geometry.rays().raysCast(); }
unsigned Engine::threads() const { return impl_->scheduler.threads(); }
std::uint64_t Diagnostics::ikSolves() const { return engine_.impl_->geometry.ikSolves(); }
double Diagnostics::ikSeconds() const { return engine_.impl_->geometry.ikSeconds(); }
KeptViewStats Diagnostics::keptViews() const {
  const auto& views = engine_.impl_->geometry.keptViews();
  const auto s = views.stats();
  return {s.bytes, s.views, views.limit(), s.leases, s.evictions, s.misses_after_eviction};
}

void Engine::setVisibilitySampling(const VisibilitySampling& sampling) {
  if (sampling.samples_per_axis < 2 || sampling.samples_per_axis > 4096)
    throw UsageError("visibility.samples_per_axis", "must be 2 to 4096, not " +
                                std::to_string(sampling.samples_per_axis));
  if (sampling.grid_width < 2 || sampling.grid_height < 2 || sampling.grid_width > 8192 || sampling.grid_height > 8192)
    throw UsageError("visibility.grid", "must be 2 to 8192 pixels a side");
  impl_->geometry.setSamplesPerAxis(sampling.samples_per_axis);
  impl_->geometry.setPixelGrid(sampling.method == VisibilitySampling::Method::PixelGrid ? sampling.grid_width : 0,
                               sampling.grid_height);
}

RayThroughput Diagnostics::measureRayThroughput(std::size_t rays, unsigned seed) const {
  auto& impl = *engine_.impl_;  // sync() brings the ray scene up to date first
  impl.geometry.sync();
  std::vector<Vec3> eyes, targets_min, targets_max;
  for (const auto& [id, e] : impl.scene.all()) {
    if (e.body) eyes.push_back(e.body->eyes.pose.translation());
    else if (!std::holds_alternative<sdk::NoShape>(e.shape)) {
      targets_min.push_back(e.world_box.min);
      targets_max.push_back(e.world_box.max);
    }
  }
  if (eyes.empty() || targets_min.empty()) return {};
  const auto [single, packet] = impl.geometry.rays().throughput(eyes, targets_min, targets_max, rays, seed,
                                                                 impl.scheduler.threads());
  return {single, packet, static_cast<std::uint64_t>(rays)};
}

std::map<std::string, std::uint64_t> Diagnostics::lastStepEvaluations() const {
  const auto& impl = *engine_.impl_;
  std::map<std::string, std::uint64_t> out;
  for (const auto& name : impl.scheduler.relationNames()) out[name] = impl.scheduler.stats(name).last_step_evaluations;
  return out;
}

}  // namespace vantage

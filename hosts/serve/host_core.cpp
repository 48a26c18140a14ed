#include "host_core.hpp"

#include <boost/asio/post.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include "vantage/bounds.hpp"
#include "vantage/host/fact_json.hpp"
#include "vantage/scenario.hpp"
#include "vantage/sdk/version.hpp"

namespace vantage::serve {

HostCore::HostCore(ServeOptions options, EngineOptions engine_options, std::function<void(const std::string&)> sink)
    : options_(std::move(options)), log_(std::move(sink)) {
  engine_options.journal_path = options_.journal;
  engine_options.resume = EngineOptions::Resume::Continue;
  // The watchdog's thread reports a hang while the engine's thread is inside the plugin.
  if (!engine_options.on_hang) engine_options.on_hang = [log = log_](const std::string& line) { log("relation hangs: " + line); };
  if (!options_.scenario.empty()) {
    Scenario scenario = loadScenario(options_.scenario);
    if (options_.base_dir == ".") options_.base_dir = std::filesystem::path(scenario.file).parent_path().string();
    replay_ = std::make_unique<ScenarioReplay>(std::move(scenario), engine_options);
    engine_ = &replay_->engine();
  } else {
    const Deployment d = options_.deployment.empty() ? Deployment{} : loadDeployment(options_.deployment);
    own_engine_ = std::make_unique<Engine>(d, engine_options);
    engine_ = own_engine_.get();
  }
  if (options_.frame_budget) engine_->setFrameBudget(*options_.frame_budget);
  for (const auto& p : engine_->loadReport().problems)
    log("plugin " + p.library + ": " + toString(p.failure) + ": " + p.reason);
  for (const auto& n : engine_->notices()) log(n);
  if (const Journal* j = engine_->journal()) {
    last_delta_ = j->lastChangeBeforeMemory();
    for (const auto& u : j->updates())
      if (!u.changes.empty()) last_delta_ = u.number;
    if (j->lastUpdate() > 0)
      log("journal " + j->path() + ": recovered " + std::to_string(j->lastUpdate()) + " update(s); deltas resume after seq " +
          std::to_string(last_delta_));
    if (const auto& r = engine_->restoredScene())
      log("journal " + j->path() + ": scene restored through update " + std::to_string(r->through) + ": " +
          std::to_string(r->entities) + " entities from " + std::to_string(r->steps) + " perception step(s), " +
          std::to_string(r->beliefs) + " belief(s)");
  }
  engine_->subscribeUpdates([this](const FactUpdate& u) { onUpdate(u); });
  std::random_device rd;
  char id[17];
  std::snprintf(id, sizeof id, "%08x%08x", rd(), rd());
  server_id_ = id;
}

void HostCore::logFailures() {
  const auto& failures = engine_->failures();
  for (; failures_logged_ < failures.size(); ++failures_logged_) {
    const auto& f = failures[failures_logged_];
    log("relation " + f.relation + "(" + f.subject + ", " + f.object + ") failed: " + f.message);
  }
}

void HostCore::closeAll(std::uint16_t code, const std::string& reason) {
  if (replay_timer_) replay_timer_->cancel();
  if (measurement_timer_) measurement_timer_->cancel();
  for (auto& [id, c] : clients_)
    if (auto link = c.link.lock()) link->close(code, reason);
}

Json HostCore::modelFactsJson(const std::string& model) const {
  Json facts = Json::array();
  for (const auto& f : engine_->facts(model)) facts.push_back(fact_json::fact(f));
  return Json{{"model", model}, {"seq", last_delta_}, {"time", engine_->lastTime()}, {"facts", std::move(facts)}};
}

void HostCore::start() {
  if (engine_->restoredScene()) {
    // The journal's scene is the scenario's and what came after it: its steps do not run
    // again. The restored facts are those of the restored scene; the next update goes on
    // from both, as if the host had never stopped.
    if (replay_) {
      log("scenario " + options_.scenario + ": not replayed, the journal's scene continues it");
      next_step_ = replay_->size();
    }
    return;
  }
  if (replay_) {
    try {
      replay_->run(0);
    } catch (const std::exception& e) {
      log(std::string("scenario step 1: ") + e.what());
    }
    next_step_ = 1;
    afterEngineWork();
    if (options_.replay) {
      replay_start_ = std::chrono::steady_clock::now();
      replay_timer_.emplace(engine_context_);
      scheduleReplay();
    }
  }
}

void HostCore::scheduleReplay() {
  if (next_step_ >= replay_->size()) {
    log("replay of " + options_.scenario + " finished; serving on");
    return;
  }
  const auto& steps = replay_->steps();
  const double delay = (steps[next_step_].at - steps[0].at) / options_.rate;
  replay_timer_->expires_at(replay_start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                              std::chrono::duration<double>(std::max(0.0, delay))));
  replay_timer_->async_wait([this](const boost::system::error_code& ec) {
    if (ec || stopping) return;
    try {
      replay_->run(next_step_);
    } catch (const std::exception& e) {
      log("scenario step " + std::to_string(next_step_ + 1) + ": " + e.what());
    }
    ++next_step_;
    afterEngineWork();
    scheduleReplay();
  });
}

double HostCore::sceneTimeOf(const std::string& source, double stamp, const std::string& field,
                                 SourceClock& next) const {
  // A stamp in nanoseconds sent as seconds, or a clock that jumped, would otherwise become
  // the scene's time and refuse every later update as going backwards.
  char buf[320];
  if (stamp >= kNanosecondLike) {
    std::snprintf(buf, sizeof buf,
                  "scene time %.9g s is after the year 30000: a stamp in nanoseconds sent as seconds? (send seconds, "
                  "or {sec, nanosec})",
                  stamp);
    throw UpdateError(field, buf);
  }
  const auto now = std::chrono::steady_clock::now();
  const double scene = engine_->lastTime();
  if (auto it = source_clocks_.find(source); it != source_clocks_.end()) {
    const SourceClock& c = it->second;
    if (stamp < c.last) {
      std::snprintf(buf, sizeof buf, "time %.9g is before %s's last (%.9g): a source's time only goes forward", stamp,
                    source.c_str(), c.last);
      throw UpdateError(field, buf);
    }
    // Against this source's last update, allowing for the wall-clock time since: a source that
    // paused goes on with its own clock.
    const double elapsed = std::chrono::duration<double>(now - c.at).count();
    if (stamp > c.last + options_.max_clock_jump_seconds + elapsed) {
      std::snprintf(buf, sizeof buf,
                    "time %.9g jumps %.9g s ahead of %s's last (%.9g), %.3g s ago; at most %g s more than the time "
                    "elapsed (--max-clock-jump)",
                    stamp, stamp - c.last, source.c_str(), c.last, elapsed, options_.max_clock_jump_seconds);
      throw UpdateError(field, buf);
    }
    next = {stamp, c.offset, now};
    return std::max(scene, stamp + c.offset);
  }
  if (source_clocks_.size() >= kMaxSources) {
    std::snprintf(buf, sizeof buf, "more than %zu clock sources: name fewer (`source`)", kMaxSources);
    throw UpdateError("source", buf);
  }
  // A new source: on the scene's clock when its stamp is near the scene's time (within the
  // jump bound and the time elapsed since the last update), else offset onto the scene's
  // time. The first source after a start takes the scene's clock from a recovered journal,
  // or sets it when ahead of it.
  double offset = 0.0;
  if (last_client_update_) {
    const double elapsed = std::chrono::duration<double>(now - *last_client_update_).count();
    if (std::abs(stamp - scene) > options_.max_clock_jump_seconds + elapsed) offset = scene - stamp;
  } else if (stamp < scene) {
    offset = scene - stamp;
  }
  next = {stamp, offset, now};
  return std::max(scene, stamp + offset);
}

double HostCore::sceneClock() const {
  const double since = std::chrono::duration<double>(std::chrono::steady_clock::now() - last_update_clock_).count();
  return engine_->lastTime() + since;
}

void HostCore::sendTo(Client& client, Outgoing message) {
  if (auto link = client.link.lock()) link->send(std::move(message));
}

void HostCore::sendError(Client& client, const Json& id, const std::string& code, const std::string& message,
                             const std::string& field) {
  Json e{{"op", "error"}};
  if (!id.is_null()) e["id"] = id;
  e["code"] = code;
  if (!field.empty()) e["field"] = field;
  e["message"] = message;
  sendTo(client, text(e.dump()));
}

Json HostCore::snapshotJson(const std::string& model) const {
  Json models = Json::object();
  for (const auto& m : engine_->models()) {
    if (!model.empty() && m != model) continue;
    Json facts = Json::array();
    for (const auto& f : engine_->facts(m)) facts.push_back(fact_json::fact(f));
    models[m] = std::move(facts);
  }
  return Json{{"op", "snapshot"}, {"seq", last_delta_}, {"time", engine_->lastTime()}, {"models", std::move(models)}};
}

std::string HostCore::health(bool with_paths) const {
  std::size_t vantage_clients = 0, foxglove_clients = 0;
  for (const auto& [id, c] : clients_) (c.protocol == Protocol::Vantage ? vantage_clients : foxglove_clients)++;
  Json relations = Json::array();
  Json stopped = Json::object();
  for (const auto& r : engine_->relations()) {
    relations.push_back(r.descriptor.name);
    if (!r.stopped.empty()) stopped[r.descriptor.name] = r.stopped;
  }
  Json j{{"status", stopping ? "stopping" : "ok"},
         {"version", VANTAGE_VERSION_STRING},
         {"server_id", server_id_},
         {"seq", last_delta_},
         {"updates", engine_->updateCount()},
         {"time", engine_->lastTime()},
         {"clients", {{"vantage", vantage_clients}, {"foxglove", foxglove_clients}}},
         {"entities", engine_->entityCount()},
         {"models", engine_->models()},
         {"relations", std::move(relations)},
         {"failures", engine_->failures().size()},
         {"stopped", std::move(stopped)},
         {"journal", engine_->journal() != nullptr},
         {"scene_restored", sceneRestoredJson()}};
  // Subscriptions to models that do not exist (yet): a name that never appears stays visible.
  Json waiting = Json::object();
  const auto models = engine_->models();
  for (const auto& [id, c] : clients_)
    for (const auto& [local, model] : c.query_models)
      if (!model.empty() && std::find(models.begin(), models.end(), model) == models.end())
        waiting[model] = waiting.value(model, 0) + 1;
  j["waiting_subscriptions"] = std::move(waiting);
  Json sources = Json::object();
  for (const auto& [name, c] : source_clocks_) sources[name] = {{"last", c.last}, {"offset", c.offset}};
  j["clock_sources"] = std::move(sources);
  if (with_paths && engine_->journal()) j["journal_path"] = engine_->journal()->path();
  if (replay_) {
    j["replay"] = {{"scenario", std::filesystem::path(options_.scenario).filename().string()}, {"step", next_step_},
                   {"steps", replay_->size()}};
    if (with_paths) j["replay"]["scenario_path"] = options_.scenario;
  }
  return j.dump();
}

Json HostCore::sceneRestoredJson() const {
  const auto& r = engine_->restoredScene();
  if (!r) return nullptr;
  return {{"through_update", r->through}, {"steps", r->steps}, {"entities", r->entities}, {"beliefs", r->beliefs}};
}

void HostCore::attach(std::uint64_t id, const std::shared_ptr<ClientLink>& link, Protocol protocol,
                          std::optional<std::uint64_t> resume_from) {
  Client& c = clients_[id];
  c.link = link;
  c.protocol = protocol;
  c.first_live = engine_->updateCount() + 1;
  if (protocol == Protocol::Vantage) {
    Json welcome{{"op", "welcome"}, {"protocol", kVantageProtocol}, {"server", "vantage"},
                 {"version", VANTAGE_VERSION_STRING}, {"server_id", server_id_}, {"seq", last_delta_},
                 {"time", engine_->lastTime()}, {"models", engine_->models()}, {"world_frame", options_.frames.world},
                 {"journal", engine_->journal() != nullptr}, {"scene_restored", sceneRestoredJson()}};
    sendTo(c, text(welcome.dump()));
    if (resume_from) resume(c, *resume_from, Json(nullptr));
    return;
  }
  Json info{{"op", "serverInfo"}, {"name", "vantage " VANTAGE_VERSION_STRING}, {"capabilities", Json::array()},
            {"supportedEncodings", Json::array({"json"})}, {"metadata", {{"server_id", server_id_}}},
            {"sessionId", server_id_}};
  sendTo(c, text(info.dump()));
  sendTo(c, text(Json{{"op", "advertise"}, {"channels", channelList()}}.dump()));
}

void HostCore::detach(std::uint64_t id) {
  auto it = clients_.find(id);
  if (it == clients_.end()) return;
  for (const auto& [local, engine_id] : it->second.queries) engine_->unsubscribe(engine_id);
  clients_.erase(it);
  source_clocks_.erase("connection " + std::to_string(id));  // its own clock goes with it
}

void HostCore::resume(Client& client, std::uint64_t from, const Json& request_id) {
  const std::uint64_t upto = client.first_live - 1;  // later deltas reached it live
  std::vector<std::shared_ptr<const std::string>> replayed;
  std::string gap;
  // A delta sent again says so: encoded anew from its update, marked replayed.
  auto again = [](const FactUpdate& u, std::uint64_t prev) {
    FactUpdate marked = u;
    marked.replayed = true;
    return std::make_shared<const std::string>(fact_json::delta(marked, prev).dump());
  };
  if (from > engine_->updateCount()) {
    gap = "seq " + std::to_string(from) + " is ahead of this server (at " + std::to_string(engine_->updateCount()) +
          "): it restarted without a journal";
  } else if (from < upto) {
    // Updates no longer held (trimmed from memory, or folded into the journal's snapshot)
    // are missed only if one of them after `from` had changes.
    if (const Journal* j = engine_->journal(); j && from + 1 < j->firstInMemory() && from < j->lastChangeBeforeMemory()) {
      gap = "deltas after seq " + std::to_string(from) + " up to " + std::to_string(j->firstInMemory() - 1) +
            " are no longer held in memory (history.keep_updates)";
    } else if (j) {
      std::uint64_t prev = j->lastChangeBeforeMemory();
      for (const auto& u : j->updates()) {
        if (u.changes.empty()) continue;
        if (u.number > from && u.number <= upto) replayed.push_back(again(u, prev));
        prev = u.number;
      }
    } else {
      auto first = std::find_if(ring_.begin(), ring_.end(), [&](const RingEntry& e) { return e.update->number > from; });
      const bool none_missed = first == ring_.end() ? last_delta_ <= from : first->prev <= from;
      if (!none_missed) {
        gap = "deltas after seq " + std::to_string(from) + " up to " +
              std::to_string(first == ring_.end() ? last_delta_ : first->prev) + " are no longer held (the ring keeps " +
              std::to_string(options_.ring_size) + "; configure a journal to keep them all)";
      } else {
        for (auto it = first; it != ring_.end() && it->update->number <= upto; ++it) replayed.push_back(again(*it->update, it->prev));
      }
    }
  }
  if (!gap.empty()) {
    sendTo(client, text(Json{{"op", "gap"}, {"from", from}, {"to", last_delta_}, {"message", gap}}.dump()));
    sendTo(client, text(snapshotJson("").dump()));
  }
  for (auto& m : replayed) sendTo(client, {nullptr, m, false});
  Json done{{"op", "resumed"}};
  if (!request_id.is_null()) done["id"] = request_id;
  done["from"] = from;
  done["to"] = upto;
  done["replayed"] = replayed.size();
  done["gap"] = !gap.empty();
  sendTo(client, text(done.dump()));
}

void HostCore::onUpdate(const FactUpdate& u) {
  logFailures();  // an on-demand evaluation's, say
  // Published again after a restart: clients get it from the journal when they resume.
  if (u.replayed) return;
  count(&ServerStats::updates);
  last_update_clock_ = std::chrono::steady_clock::now();  // the scene clock runs on from here
  if (u.changes.empty()) {
    // Nothing changed, but what the last delta said was pending is current now.
    if (pending_announced_ && u.pending.empty()) {
      pending_announced_ = false;
      const Json status{{"op", "status"}, {"level", "info"}, {"code", "caught_up"}, {"seq", u.number},
                        {"message", "every relation is current as of update " + std::to_string(u.number)}};
      const auto message = std::make_shared<const std::string>(status.dump());
      for (auto& [id, c] : clients_)
        if (c.protocol == Protocol::Vantage) sendTo(c, {nullptr, message, false});
    }
    return;
  }
  pending_announced_ = !u.pending.empty();
  auto message = std::make_shared<const std::string>(fact_json::delta(u, last_delta_).dump());
  ring_.push_back({last_delta_, std::make_shared<const FactUpdate>(u)});
  while (ring_.size() > options_.ring_size) ring_.pop_front();
  last_delta_ = u.number;
  count(&ServerStats::deltas);
  for (auto& [id, c] : clients_)
    if (c.protocol == Protocol::Vantage && u.number >= c.first_live) sendTo(c, {nullptr, message, false});
  for (const auto& change : u.changes) models_changed_.insert(change.fact.model);
}

void HostCore::scheduleCatchUp() {
  if (catch_up_posted_ || engine_->pendingRelations().empty()) return;
  catch_up_posted_ = true;
  // Posted behind what the engine's queue holds: perception already waiting goes first, and
  // what the relations owe for it is evaluated with what they owed before (coalesced).
  boost::asio::post(engine_context_, [this] {
    catch_up_posted_ = false;
    if (stopping) return;
    try {
      engine_->catchUp();
    } catch (const std::exception& e) {
      log(std::string("catching up failed: ") + e.what());
      return;
    }
    logFailures();
    afterEngineWork();
  });
}

void HostCore::flushMeasurements() {
  const auto now = std::chrono::steady_clock::now();
  std::optional<std::chrono::steady_clock::time_point> next_due;
  std::optional<std::vector<std::string>> models;  // read once, when a feed is due
  for (auto& [id, c] : clients_)
    for (auto& [local, feed] : c.feeds) {
      if (feed.seen_update == engine_->updateCount()) continue;  // nothing new since last looked at
      const auto due = feed.last_sent + feed.every;
      if (now < due) {
        next_due = next_due ? std::min(*next_due, due) : due;
        continue;
      }
      feed.seen_update = engine_->updateCount();
      if (!models) models = engine_->models();
      if (!feed.model.empty() && std::find(models->begin(), models->end(), feed.model) == models->end()) continue;
      AskOptions o;
      o.model = feed.model;
      o.compute_on_demand = false;
      Json answers = Json::array();
      try {
        for (const auto& a : engine_->ask(feed.query, o)) answers.push_back(fact_json::answer(a));
      } catch (const std::exception&) {
        continue;  // over the query limits: its answers say so when asked
      }
      std::string body = answers.dump();
      if (body == feed.last_answers) continue;
      feed.last_answers = std::move(body);
      feed.last_sent = now;
      Json j{{"op", "measurements"}, {"subscription", local}, {"seq", last_delta_}, {"time", engine_->lastTime()},
             {"answers", std::move(answers)}};
      sendTo(c, text(j.dump()));
    }
  if (next_due && !measurement_timer_armed_ && !stopping) {
    if (!measurement_timer_) measurement_timer_.emplace(engine_context_);
    measurement_timer_armed_ = true;
    measurement_timer_->expires_at(*next_due);
    measurement_timer_->async_wait([this](const boost::system::error_code& ec) {
      measurement_timer_armed_ = false;
      if (!ec && !stopping) flushMeasurements();
    });
  }
}

void HostCore::afterEngineWork() {
  scheduleCatchUp();
  flushMeasurements();
  advertiseModels();
  publishScene();
  for (const auto& model : models_changed_) {
    auto it = fact_channels_.find(model);
    if (it == fact_channels_.end() || !advertised_models_.count(model) || !channelHasSubscribers(it->second)) continue;
    sendChannel(it->second, modelFactsJson(model).dump(), engine_->lastTime());
  }
  models_changed_.clear();
}

void HostCore::onMessage(std::uint64_t id, const std::string& data, bool binary) {
  auto it = clients_.find(id);
  if (it == clients_.end()) return;
  if (it->second.protocol == Protocol::Vantage) onVantage(id, it->second, data);
  else if (binary) {
    sendTo(it->second, text(Json{{"op", "status"}, {"level", 2}, {"message", "this server takes no client publishing"}}.dump()));
  } else {
    onFoxglove(id, it->second, data);
  }
  afterEngineWork();
}

}  // namespace vantage::serve

// The vantage.v1 ops: one handler per op, in a table; each reads its request, checked
// against the op's schema (hosts/serve/schemas/vantage.v1), and replies or throws.
#include <algorithm>
#include <chrono>

#include "host_core.hpp"
#include "vantage/bounds.hpp"
#include "vantage/host/fact_json.hpp"

namespace vantage::serve {

struct HostCore::Request {
  HostCore& host;
  std::uint64_t client_id;
  Client& client;
  const Json& msg;
  Json rid;  // the request's id, echoed in its reply (null: none)

  // Sends @p j as the reply: its op first, then the request's id, then the rest.
  void reply(Json j) {
    Json out{{"op", j["op"]}};
    if (!rid.is_null()) out["id"] = rid;
    for (auto& [k, v] : j.items())
      if (k != "op") out[k] = v;
    host.sendTo(client, text(out.dump()));
  }
  // The query in string member @p key, parsed.
  Query queryField(const char* key) const {
    const std::string& written = member(msg, key, "", Json::value_t::string).get_ref<const std::string&>();
    try {
      return parseQuery(written);
    } catch (const std::invalid_argument& e) {
      throw UpdateError(key, e.what());
    }
  }
  // A model that exists (or, with @p allow_past, one history still holds); "" is every model.
  void checkModel(const std::string& model, bool allow_past) const {
    if (model.empty()) return;
    const auto models = host.engine_->models();
    if (std::find(models.begin(), models.end(), model) != models.end()) return;
    if (allow_past && !host.engine_->history(model, {"?s", "?p", "?o"}).empty()) return;
    std::string list;
    for (const auto& m : models) list += (list.empty() ? "" : ", ") + m;
    throw UpdateError("model", "no model '" + model + "' (models: " + (list.empty() ? "none" : list) + ")");
  }
};

const std::vector<std::pair<std::string, HostCore::OpHandler>>& HostCore::vantageOps() {
  static const std::vector<std::pair<std::string, OpHandler>> ops{
      {"update", &HostCore::opUpdate},
      {"inform", &HostCore::opInform},
      {"divergences", &HostCore::opDivergences},
      {"query", &HostCore::opQuery},
      {"subscribe", &HostCore::opSubscribe},
      {"unsubscribe", &HostCore::opUnsubscribe},
      {"history", &HostCore::opHistory},
      {"snapshot", &HostCore::opSnapshot},
      {"resume", &HostCore::opResume},
      {"scene", &HostCore::opScene},
      {"ping", &HostCore::opPing},
  };
  return ops;
}

void HostCore::onVantage(std::uint64_t client_id, Client& c, const std::string& data) {
  Json msg;
  try {
    msg = parseMessage(data);
  } catch (const UpdateError& e) {
    return sendError(c, nullptr, "bad_json", e.message(), e.field());
  } catch (const std::exception& e) {
    return sendError(c, nullptr, "bad_json", e.what());
  }
  if (!msg.is_object()) return sendError(c, nullptr, "bad_request", "a message is a JSON object with an 'op'");
  Json rid = nullptr;
  if (msg.contains("id")) {
    if (!msg["id"].is_string() && !msg["id"].is_number_integer())
      return sendError(c, nullptr, "bad_request", "expected a string or an integer", "id");
    rid = msg["id"];
  }
  if (!msg.contains("op") || !msg["op"].is_string())
    return sendError(c, rid, "bad_request", msg.contains("op") ? "expected a string" : "missing", "op");
  const std::string op = msg["op"];
  const auto& ops = vantageOps();
  const auto handler = std::find_if(ops.begin(), ops.end(), [&](const auto& entry) { return entry.first == op; });
  if (handler == ops.end()) {
    std::string names;
    for (const auto& [name, h] : ops) names += (names.empty() ? "" : ", ") + name;
    return sendError(c, rid, "unknown_op", "unknown op '" + op + "' (ops: " + names + ")", "op");
  }
  Request request{*this, client_id, c, msg, rid};
  try {
    (this->*handler->second)(request);
  } catch (const UpdateError& e) {
    sendError(c, rid, op == "update" ? "bad_update" : "bad_request", e.message(), e.field());
  } catch (const InputError& e) {
    sendError(c, rid, op == "update" ? "bad_update" : "bad_request", e.what(), e.field());
  } catch (const std::invalid_argument& e) {
    sendError(c, rid, "bad_request", e.what());
  } catch (const std::exception& e) {
    log("op " + op + " failed: " + e.what());
    sendError(c, rid, "internal", e.what());
  }
}

void HostCore::opUpdate(Request& r) {
  const auto started = std::chrono::steady_clock::now();
  ParsedUpdate p = parseUpdate(r.msg, *engine_, options_.frames, options_.base_dir);
  std::string source = "connection " + std::to_string(r.client_id);
  if (const auto named = optionalString(r.msg, "source", "")) {
    if (const std::string problem = bounds::id(*named); !problem.empty()) throw UpdateError("source", problem);
    source = *named;
  }
  const std::optional<double> stamp = p.time ? p.time : p.stamp;
  SourceClock clock;
  const double time = stamp ? sceneTimeOf(source, *stamp, p.time ? "time" : "transforms", clock) : sceneClock();
  engine_->apply(p.update);  // all or nothing
  engine_->setUpdateTag(p.tag.empty() ? "update" : p.tag);
  // Within the frame budget: cheap relations' facts now, the rest in catch-up deltas.
  const auto changes = engine_->stepWithin(time);
  logFailures();
  last_update_clock_ = std::chrono::steady_clock::now();
  last_client_update_ = last_update_clock_;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    engine_seconds_.push_back(std::chrono::duration<double>(last_update_clock_ - started).count());
  }
  Json updated{{"op", "updated"}, {"seq", engine_->updateCount()}, {"time", time}, {"changes", changes.size()}};
  if (const auto pending = engine_->pendingRelations(); !pending.empty()) updated["pending"] = pending;
  if (stamp) {
    const bool fresh = !source_clocks_.count(source);
    source_clocks_[source] = clock;
    if (fresh && clock.offset != 0.0)
      log("clock source " + source + ": its time is " + std::to_string(-clock.offset) +
          " s from the scene's; offset onto it");
    if (time != *stamp) updated["source_time"] = *stamp;
  }
  r.reply(std::move(updated));
}

void HostCore::opInform(Request& r) {
  // The agent is told where the objects are: its belief follows at the next update.
  const std::string agent = member(r.msg, "agent", "", Json::value_t::string).get<std::string>();
  const Json& objects = member(r.msg, "objects", "", Json::value_t::array);
  std::vector<std::string> ids;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (!objects[i].is_string()) throw UpdateError("objects[" + std::to_string(i) + "]", "expected an object id");
    ids.push_back(objects[i].get<std::string>());
  }
  const auto agent_kind = engine_->kindOf(agent);
  if (!agent_kind || !sdk::isAgent(*agent_kind)) throw UpdateError("agent", "no agent '" + agent + "' in the scene");
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const auto kind = engine_->kindOf(ids[i]);
    if (!kind || sdk::isAgent(*kind))
      throw UpdateError("objects[" + std::to_string(i) + "]", "no object '" + ids[i] + "' in the scene");
  }
  for (const auto& id : ids) engine_->inform(agent, id);  // all checked: none throws
  r.reply({{"op", "informed"}, {"agent", agent}, {"objects", ids}, {"per_agent", engine_->perAgentBeliefs()}});
}

void HostCore::opDivergences(Request& r) {
  const std::string agent = member(r.msg, "agent", "", Json::value_t::string).get<std::string>();
  Json list = Json::array();
  for (const auto& d : engine_->divergences(agent)) list.push_back(fact_json::divergence(d));
  r.reply({{"op", "divergences"}, {"agent", agent}, {"per_agent", engine_->perAgentBeliefs()}, {"divergences", std::move(list)}});
}

void HostCore::opQuery(Request& r) {
  const Query q = r.queryField("query");
  AskOptions o;
  o.model = optionalString(r.msg, "model", "").value_or("");
  if (r.msg.contains("at")) o.at = finiteNumber(r.msg["at"], "at");
  if (r.msg.contains("on_demand")) o.compute_on_demand = member(r.msg, "on_demand", "", Json::value_t::boolean).get<bool>();
  r.checkModel(o.model, o.at.has_value());
  engine_->setUpdateTag("query");
  Json answers = Json::array();
  for (const auto& a : engine_->ask(q, o)) answers.push_back(fact_json::answer(a));
  r.reply({{"op", "answers"}, {"seq", last_delta_}, {"answers", std::move(answers)}});
}

void HostCore::opSubscribe(Request& r) {
  const Query q = r.queryField("query");
  const std::string model = optionalString(r.msg, "model", "").value_or("");
  // A model whose agent has not appeared yet is waited for: its answers start with it.
  const auto models = engine_->models();
  const bool waiting = !model.empty() && std::find(models.begin(), models.end(), model) == models.end();
  if (waiting)
    if (const std::string problem = bounds::id(model); !problem.empty()) throw UpdateError("model", problem);
  // Checked before anything is subscribed: a refused subscribe leaves nothing behind.
  std::optional<double> every;
  if (r.msg.contains("measurements")) {
    const Json& m = r.msg["measurements"];
    if (!m.is_object()) throw UpdateError("measurements", "expected {\"every\": seconds}");
    for (const auto& [key, value] : m.items())
      if (key != "every") throw UpdateError("measurements." + key, "unknown field (measurements has: every)");
    every = finiteNumber(member(m, "every", "measurements", Json::value_t::number_float), "measurements.every");
    if (*every < kMinMeasurementPeriod || *every > 3600.0)
      throw UpdateError("measurements.every", "between 0.05 and 3600 seconds");
  }
  const int local = r.client.next_query++;
  const int engine_id = engine_->subscribe(q, model, [this, client_id = r.client_id, local](const AnswerChange& change) {
    auto it = clients_.find(client_id);
    if (it == clients_.end()) return;
    Json j{{"op", "answer"}, {"subscription", local}, {"seq", engine_->updateCount()}, {"time", change.time},
           {"change", change.op == FactChange::Op::Add ? "add" : "remove"}, {"answer", fact_json::answer(change.answer)}};
    sendTo(it->second, text(j.dump()));
  });
  r.client.queries[local] = engine_id;
  r.client.query_models[local] = model;
  if (every) {
    Client::MeasurementFeed feed;
    feed.query = q;
    feed.model = model;
    feed.every = std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(*every));
    feed.seen_update = engine_->updateCount();
    feed.last_sent = std::chrono::steady_clock::now();
    r.client.feeds[local] = std::move(feed);
  }
  Json answers = Json::array();
  if (!waiting) {
    AskOptions o;
    o.model = model;
    o.compute_on_demand = false;
    for (const auto& a : engine_->ask(q, o)) answers.push_back(fact_json::answer(a));
  }
  if (auto feed = r.client.feeds.find(local); feed != r.client.feeds.end()) feed->second.last_answers = answers.dump();
  Json subscribed{{"op", "subscribed"}, {"subscription", local}, {"seq", last_delta_}, {"answers", std::move(answers)}};
  if (waiting) {
    subscribed["waiting"] = true;
    subscribed["notice"] = "no model '" + model + "' yet: its answers come as 'answer' messages once agent '" + model +
                           "' is in the scene";
  }
  r.reply(std::move(subscribed));
}

void HostCore::opUnsubscribe(Request& r) {
  const Json& sub = member(r.msg, "subscription", "", Json::value_t::number_float);
  auto it = sub.is_number_integer() ? r.client.queries.find(sub.get<int>()) : r.client.queries.end();
  if (it == r.client.queries.end()) throw UpdateError("subscription", "no subscription " + sub.dump() + " on this connection");
  engine_->unsubscribe(it->second);
  r.client.feeds.erase(it->first);
  r.client.query_models.erase(it->first);
  r.client.queries.erase(it);
  r.reply({{"op", "unsubscribed"}, {"subscription", sub}});
}

void HostCore::opHistory(Request& r) {
  const std::string model = member(r.msg, "model", "", Json::value_t::string).get<std::string>();
  r.checkModel(model, true);
  const Query q = r.queryField("pattern");
  if (q.size() != 1) throw UpdateError("pattern", "a history pattern is one triple pattern, not " + std::to_string(q.size()));
  if (r.msg.contains("at")) {
    AskOptions o;
    o.model = model;
    o.at = finiteNumber(r.msg["at"], "at");
    Json facts = Json::array();
    for (const auto& a : engine_->ask(q, o))
      for (const auto& f : a.facts) facts.push_back(fact_json::fact(f));
    r.reply({{"op", "history"}, {"model", model}, {"at", *o.at}, {"facts", std::move(facts)}});
  } else {
    Json intervals = Json::array();
    for (const auto& i : engine_->history(model, q[0])) {
      Json j{{"fact", fact_json::fact(i.fact)}, {"from", i.from}};
      j["to"] = i.to ? Json(*i.to) : Json(nullptr);
      intervals.push_back(std::move(j));
    }
    Json answer{{"op", "history"}, {"model", model}, {"intervals", std::move(intervals)}};
    if (const auto from = engine_->historyKeptFrom()) answer["kept_from"] = *from;  // older periods are gone
    r.reply(std::move(answer));
  }
}

void HostCore::opSnapshot(Request& r) {
  const std::string model = optionalString(r.msg, "model", "").value_or("");
  r.checkModel(model, false);
  r.reply(snapshotJson(model));
}

void HostCore::opResume(Request& r) {
  const Json& from = member(r.msg, "resume_from", "", Json::value_t::number_float);
  if (!from.is_number_unsigned()) throw UpdateError("resume_from", "expected a sequence number (an integer >= 0)");
  resume(r.client, from.get<std::uint64_t>(), r.rid);
}

void HostCore::opScene(Request& r) {
  Json entities = Json::array();
  for (const auto& e : engine_->sceneState()) {
    Json j{{"id", e.id}, {"kind", sdk::toString(e.kind)}, {"movable", e.movable}, {"transform", transformJson(e.pose)},
           {"box", {{"min", {e.box.min.x(), e.box.min.y(), e.box.min.z()}}, {"max", {e.box.max.x(), e.box.max.y(), e.box.max.z()}}}}};
    if (e.color) j["color"] = {e.color->x(), e.color->y(), e.color->z()};
    if (const auto* b = std::get_if<sdk::BoxShape>(e.shape)) j["shape"] = {{"box", {b->size.x(), b->size.y(), b->size.z()}}};
    else if (const auto* cyl = std::get_if<sdk::CylinderShape>(e.shape)) j["shape"] = {{"cylinder", {cyl->radius, cyl->height}}};
    else if (const auto* sp = std::get_if<sdk::SphereShape>(e.shape)) j["shape"] = {{"sphere", sp->radius}};
    else if (const auto* m = std::get_if<sdk::MeshShape>(e.shape))
      j["shape"] = {{"mesh", {{"path", m->path}, {"vertices", m->vertices.size()}, {"triangles", m->triangles.size()}}}};
    if (sdk::isAgent(e.kind)) {
      Json parts = Json::array();
      for (const auto& p : e.parts) parts.push_back(p.name);
      j["parts"] = std::move(parts);
      if (e.eyes)
        j["eyes"] = {{"transform", transformJson(e.eyes->pose)},
                     {"fov", {e.eyes->field.horizontal_deg, e.eyes->field.shape == sdk::ViewField::Shape::Cone
                                                                ? e.eyes->field.horizontal_deg
                                                                : e.eyes->field.vertical_deg}}};
      if (e.agent.gaze_target) j["gaze"] = {{"target", {e.agent.gaze_target->x(), e.agent.gaze_target->y(), e.agent.gaze_target->z()}}};
      if (e.agent.pointing)
        j["pointing"] = {{"hand", e.agent.pointing->hand},
                         {"target", {e.agent.pointing->target.x(), e.agent.pointing->target.y(), e.agent.pointing->target.z()}}};
    }
    entities.push_back(std::move(j));
  }
  r.reply({{"op", "scene"}, {"seq", last_delta_}, {"time", engine_->lastTime()}, {"entities", std::move(entities)}});
}

void HostCore::opPing(Request& r) {
  r.reply({{"op", "pong"}, {"seq", last_delta_}, {"time", engine_->lastTime()}});
}

}  // namespace vantage::serve

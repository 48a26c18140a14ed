// The Foxglove bridge (foxglove.websocket.v1): channels /scene, /tf and /facts/<model>, the
// subscriptions of each client, and the state a new subscriber gets at once.
#include <algorithm>
#include <cmath>

#include "foxglove_schemas.hpp"
#include "host_core.hpp"
#include "vantage/host/fact_json.hpp"

namespace vantage::serve {
namespace {

void putLe(std::string& out, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) out += static_cast<char>((v >> (8 * i)) & 0xff);
}

std::uint64_t nanoseconds(double time) { return time <= 0 ? 0 : static_cast<std::uint64_t>(std::llround(time * 1e9)); }

// The head of a Foxglove message-data frame: opcode 1, subscription id, timestamp (ns), LE.
std::shared_ptr<const std::string> messageHeader(std::uint32_t subscription, double time) {
  std::string head;
  head += static_cast<char>(1);
  putLe(head, subscription, 4);
  putLe(head, nanoseconds(time), 8);
  return std::make_shared<const std::string>(std::move(head));
}

}  // namespace

Json HostCore::channelList() const {
  Json channels = Json::array();
  channels.push_back({{"id", 1}, {"topic", "/scene"}, {"encoding", "json"}, {"schemaName", "foxglove.SceneUpdate"},
                      {"schema", foxgloveSchema("SceneUpdate")}, {"schemaEncoding", "jsonschema"}});
  channels.push_back({{"id", 2}, {"topic", "/tf"}, {"encoding", "json"}, {"schemaName", "foxglove.FrameTransforms"},
                      {"schema", foxgloveSchema("FrameTransforms")}, {"schemaEncoding", "jsonschema"}});
  for (const auto& model : advertised_models_)
    channels.push_back({{"id", fact_channels_.at(model)}, {"topic", "/facts/" + model}, {"encoding", "json"},
                        {"schemaName", "vantage.Facts"}, {"schema", vantageSchema("facts-channel")},
                        {"schemaEncoding", "jsonschema"}});
  return channels;
}

void HostCore::sendChannel(std::uint32_t channel, const std::string& payload, double time) {
  std::shared_ptr<const std::string> body;
  for (auto& [id, c] : clients_) {
    if (c.protocol != Protocol::Foxglove) continue;
    for (const auto& [sub, ch] : c.channels) {
      if (ch != channel) continue;
      if (!body) body = std::make_shared<const std::string>(payload);
      sendTo(c, {messageHeader(sub, time), body, true});
    }
  }
}

void HostCore::advertiseModels() {
  const std::vector<std::string> now = engine_->models();
  const std::set<std::string> current(now.begin(), now.end());
  std::vector<std::string> added;
  std::vector<std::uint32_t> removed;
  for (const auto& m : current)
    if (!advertised_models_.count(m)) added.push_back(m);
  for (const auto& m : advertised_models_)
    if (!current.count(m)) removed.push_back(fact_channels_.at(m));
  if (added.empty() && removed.empty()) return;
  for (const auto& m : added)
    if (!fact_channels_.count(m)) fact_channels_[m] = next_channel_++;
  advertised_models_ = current;
  // The channels of the new models, by id.
  Json channels = Json::array();
  for (const auto& ch : channelList())
    for (const auto& m : added)
      if (ch["id"] == fact_channels_.at(m)) channels.push_back(ch);
  for (auto& [id, c] : clients_) {
    if (c.protocol != Protocol::Foxglove) continue;
    if (!removed.empty()) {
      sendTo(c, text(Json{{"op", "unadvertise"}, {"channelIds", removed}}.dump()));
      std::erase_if(c.channels, [&](const auto& kv) {
        return std::find(removed.begin(), removed.end(), kv.second) != removed.end();
      });
    }
    if (!channels.empty()) sendTo(c, text(Json{{"op", "advertise"}, {"channels", channels}}.dump()));
  }
}

bool HostCore::channelHasSubscribers(std::uint32_t channel) const {
  for (const auto& [id, c] : clients_)
    for (const auto& [sub, ch] : c.channels)
      if (ch == channel) return true;
  return false;
}

void HostCore::publishScene() {
  const bool scene_wanted = channelHasSubscribers(1), tf_wanted = channelHasSubscribers(2);
  if (!scene_wanted && !tf_wanted) return;
  const auto scene = engine_->sceneState();
  const double time = engine_->lastTime();
  if (scene_wanted)
    if (auto update = fox_scene_.sceneChanges(scene, time)) sendChannel(1, update->dump(), time);
  if (tf_wanted)
    if (auto frames = fox_scene_.transformChanges(scene, time)) sendChannel(2, frames->dump(), time);
}

void HostCore::onFoxglove(std::uint64_t, Client& c, const std::string& data) {
  auto status = [&](int level, const std::string& message) {
    sendTo(c, text(Json{{"op", "status"}, {"level", level}, {"message", message}}.dump()));
  };
  Json msg;
  try {
    msg = parseMessage(data);
  } catch (const std::exception& e) {
    return status(2, e.what());
  }
  if (!msg.is_object() || !msg.contains("op") || !msg["op"].is_string())
    return status(2, "a message is a JSON object with an 'op'");
  const std::string op = msg["op"];
  if (op == "subscribe") {
    if (!msg.contains("subscriptions") || !msg["subscriptions"].is_array())
      return status(2, "subscribe: 'subscriptions' must be an array of {id, channelId}");
    for (const auto& s : msg["subscriptions"]) {
      if (!s.is_object() || !s.contains("id") || !s["id"].is_number_unsigned() || !s.contains("channelId") ||
          !s["channelId"].is_number_unsigned()) {
        status(2, "subscribe: each subscription is {id, channelId} with unsigned integers");
        continue;
      }
      const auto sub = s["id"].get<std::uint32_t>();
      const auto channel = s["channelId"].get<std::uint32_t>();
      std::string model;
      for (const auto& [m, ch] : fact_channels_)
        if (ch == channel && advertised_models_.count(m)) model = m;
      if (channel != 1 && channel != 2 && model.empty()) {
        status(2, "subscribe: no channel " + std::to_string(channel));
        continue;
      }
      if (c.channels.count(sub)) {
        status(2, "subscribe: subscription id " + std::to_string(sub) + " is already in use");
        continue;
      }
      // The broadcasts remember what they sent; with nobody listening that memory went stale,
      // so it is brought up to date before a first subscriber gets the whole state.
      if (channel <= 2 && !channelHasSubscribers(channel)) {
        const auto scene = engine_->sceneState();
        if (channel == 1) fox_scene_.sceneChanges(scene, engine_->lastTime());
        else fox_scene_.transformChanges(scene, engine_->lastTime());
      }
      c.channels[sub] = channel;
      // A new subscriber gets the current state at once.
      const double time = engine_->lastTime();
      std::string payload;
      if (channel == 1) payload = fox_scene_.fullScene(engine_->sceneState(), time).dump();
      else if (channel == 2) payload = fox_scene_.allTransforms(engine_->sceneState(), time).dump();
      else payload = modelFactsJson(model).dump();
      sendTo(c, {messageHeader(sub, time), std::make_shared<const std::string>(std::move(payload)), true});
    }
    return;
  }
  if (op == "unsubscribe") {
    if (!msg.contains("subscriptionIds") || !msg["subscriptionIds"].is_array())
      return status(2, "unsubscribe: 'subscriptionIds' must be an array");
    for (const auto& s : msg["subscriptionIds"])
      if (s.is_number_unsigned()) c.channels.erase(s.get<std::uint32_t>());
    return;
  }
  status(1, "unsupported operation '" + op + "' (this server supports subscribe and unsubscribe)");
}

}  // namespace vantage::serve

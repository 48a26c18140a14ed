// vantage serve through real WebSocket clients on 127.0.0.1: every vantage.v1 op, every
// kind of bad input, resuming after a dropped connection, slow clients, the Foxglove
// protocol's framing, tokens, shutdown.
#include <catch2/catch.hpp>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>

#include <unistd.h>

#include "serve_client.hpp"
#include "server.hpp"
#include "test_support.hpp"
#include "vantage/journal.hpp"

using namespace vantage;
using vantage::testing::httpGet;
using vantage::testing::Json;
using vantage::testing::WsClient;
namespace websocket = boost::beast::websocket;

namespace {

serve::ServeOptions loopback() {
  serve::ServeOptions o;
  o.bind = "127.0.0.1";
  o.port = 0;
  o.log = [](const std::string&) {};
  return o;
}

// A started server over the real plugins, keeping what it logs.
struct Live {
  explicit Live(serve::ServeOptions o = loopback(), EngineOptions engine = vantage::testing::realPlugins())
      : server(withLog(std::move(o), *this), std::move(engine)) {
    server.start();
  }
  std::uint16_t port() const { return server.port(); }
  // True once a line containing @p text was logged (waits up to 5 s).
  bool logged(const std::string& text) {
    for (int i = 0; i < 500; ++i) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        for (const auto& l : lines)
          if (l.find(text) != std::string::npos) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  static serve::ServeOptions withLog(serve::ServeOptions o, Live& live) {
    o.log = [&live](const std::string& line) {
      std::lock_guard<std::mutex> lock(live.mutex);
      live.lines.push_back(line);
    };
    return o;
  }
  std::mutex mutex;
  std::vector<std::string> lines;
  serve::Server server;
};

Json transform(double x, double y, double z) {
  return Json{{"translation", {{"x", x}, {"y", y}, {"z", z}}}, {"rotation", {{"x", 0}, {"y", 0}, {"z", 0}, {"w", 1}}}};
}

Json stamped(const std::string& id, double x, double y, double z) {
  return Json{{"header", {{"stamp", {{"sec", 0}, {"nanosec", 0}}}, {"frame_id", "world"}}},
              {"child_frame_id", id},
              {"transform", transform(x, y, z)}};
}

Json boxAt(const std::string& id, double x, double y, double z, std::vector<double> size, bool movable = true) {
  return Json{{"id", id}, {"kind", "object"}, {"shape", {{"box", size}}}, {"transform", transform(x, y, z)},
              {"movable", movable}};
}

// A table, a cup on it, a human facing it.
Json tableScene(double time = 0.0) {
  Json human{{"id", "ACHILE"}, {"kind", "human"}, {"transform", transform(-1.0, 0, 0)}};
  return Json{{"op", "update"},
              {"time", time},
              {"add", Json::array({boxAt("TABLE", 0, 0, 0.725, {1.2, 0.8, 0.05}, false),
                                   boxAt("CUP", 0.1, 0.1, 0.8, {0.08, 0.08, 0.1}), human})}};
}

bool hasChange(const Json& delta, const std::string& op, const std::string& model, const std::string& s,
               const std::string& p, const std::string& o) {
  for (const auto& c : delta["changes"])
    if (c["op"] == op && c["model"] == model && c["subject"] == s && c["predicate"] == p && c["object"] == o) return true;
  return false;
}

bool snapshotHas(const Json& snapshot, const std::string& model, const std::string& s, const std::string& p,
                 const std::string& o) {
  if (!snapshot["models"].contains(model)) return false;
  for (const auto& f : snapshot["models"][model])
    if (f["subject"] == s && f["predicate"] == p && f["object"] == o) return true;
  return false;
}

// Everything the server holds, as the protocol shows it: to compare before and after.
Json state(WsClient& c) {
  Json snap = c.request({{"op", "snapshot"}}, "state");
  snap.erase("id");
  return snap;
}

}  // namespace

TEST_CASE("a client is welcomed, updates the scene and gets the facts delta and a reply", "[serve]") {
  Live live;
  WsClient c(live.port());
  REQUIRE(c.open());
  CHECK(c.subprotocol() == "vantage.v1");
  const Json welcome = c.until("welcome");
  CHECK(welcome["protocol"] == "vantage.v1");
  CHECK(welcome["seq"] == 0);

  const Json reply = c.request(tableScene(1.0), 1);
  REQUIRE(reply["op"] == "updated");
  CHECK(reply["time"] == 1.0);
  REQUIRE(c.skipped().size() == 1);  // the delta comes before the reply
  const Json delta = c.skipped()[0];
  CHECK(delta["op"] == "facts");
  CHECK(delta["seq"] == reply["seq"]);
  CHECK(delta["prev"] == 0);
  CHECK(delta["time"] == 1.0);
  CHECK(hasChange(delta, "add", "ACHILE", "CUP", "isOn", "TABLE"));
  for (const auto& ch : delta["changes"]) CHECK(ch.contains("measurement"));

  // A move in the layout of geometry_msgs/TransformStamped: the cup leaves the table.
  c.skipped().clear();
  const Json moved = c.request({{"op", "update"}, {"time", 2.0}, {"transforms", Json::array({stamped("CUP", 0.1, 0.1, 1.5)})}}, 2);
  REQUIRE(moved["op"] == "updated");
  REQUIRE(c.skipped().size() == 1);
  CHECK(c.skipped()[0]["prev"] == delta["seq"]);
  CHECK(hasChange(c.skipped()[0], "remove", "ACHILE", "CUP", "isOn", "TABLE"));

  // A pose relative to an entity's frame: back on the table, 5 cm above its centre.
  c.skipped().clear();
  Json relative = stamped("CUP", 0.1, 0.1, 0.075);
  relative["header"]["frame_id"] = "TABLE";
  c.request({{"op", "update"}, {"time", 3.0}, {"transforms", Json::array({relative})}}, 3);
  CHECK(hasChange(c.skipped().at(0), "add", "ACHILE", "CUP", "isOn", "TABLE"));

  // A posture change: the same agent, its body lower.
  auto top = [&](const std::string& id) {
    const Json scene = c.request({{"op", "scene"}}, "scene-" + id);
    for (const auto& e : scene["entities"])
      if (e["id"] == id) return e["box"]["max"][2].get<double>();
    return 0.0;
  };
  const double standing = top("ACHILE");
  CHECK(c.request({{"op", "update"}, {"time", 3.5}, {"agents", {{"ACHILE", {{"posture", "sitting"}}}}}}, "sit")["op"] == "updated");
  CHECK(top("ACHILE") < standing - 0.3);
  const Json lying = c.request({{"op", "update"}, {"agents", {{"ACHILE", {{"posture", "lying"}}}}}}, "lie");
  CHECK(lying["field"] == "agents.ACHILE.posture");

  // Removal.
  c.skipped().clear();
  c.request({{"op", "update"}, {"time", 4.0}, {"remove", Json::array({"CUP"})}}, 4);
  CHECK(hasChange(c.skipped().at(0), "remove", "ACHILE", "CUP", "isOn", "TABLE"));

  const auto [status, body] = httpGet(live.port(), "/health");
  CHECK(status == 200);
  const Json health = Json::parse(body);
  CHECK(health["status"] == "ok");
  CHECK(health["seq"] == c.skipped().at(0)["seq"]);
  CHECK(health["clients"]["vantage"] == 1);
  CHECK(httpGet(live.port(), "/nothing-here").first == 404);
}

TEST_CASE("files under the web root are served, and a path the file system refuses is not found", "[serve]") {
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / ("vantage-webroot-" + std::to_string(::getpid()));
  fs::create_directories(root);
  std::ofstream(root / "index.html") << "<html>viewer</html>";
  serve::ServeOptions o = loopback();
  o.web_root = root.string();
  Live live(o);
  const auto [status, body] = httpGet(live.port(), "/");
  CHECK(status == 200);
  CHECK(body == "<html>viewer</html>");
  // One name longer than any file system allows (ENAMETOOLONG), and a way out of the root.
  CHECK(httpGet(live.port(), "/" + std::string(300, 'a')).first == 404);
  CHECK(httpGet(live.port(), "/" + std::string(300, 'a') + "/index.html").first == 404);
  CHECK(httpGet(live.port(), "/../" + root.filename().string() + "/index.html").first == 200);
  CHECK(httpGet(live.port(), "/../etc/passwd").first == 404);
  CHECK(httpGet(live.port(), "/health").first == 200);
  fs::remove_all(root);
}

TEST_CASE("a relation whose worker process dies is stopped, logged and shown in health, and the host goes on", "[serve]") {
  namespace fs = std::filesystem;
  const fs::path deployment = fs::temp_directory_path() / ("vantage-isolated-" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(deployment) << "format: vantage-deployment/1\nrelations:\n  unruly: {isolation: process}\n";
  serve::ServeOptions o = loopback();
  o.deployment = deployment.string();
  EngineOptions misbehaving;
  misbehaving.plugin_paths = {VANTAGE_TEST_MISBEHAVING_DIR};
  misbehaving.default_search_path = false;
  Live live(o, misbehaving);
  WsClient c(live.port());
  c.until("welcome");
  c.request(tableScene(0.0), "scene");
  CHECK(Json::parse(httpGet(live.port(), "/health").second)["stopped"].empty());
  Json culprit = tableScene(1.0);
  culprit["add"] = Json::array({boxAt("ABORT", 0.4, 0.1, 0.8, {0.08, 0.08, 0.1})});
  CHECK(c.request(culprit, "abort")["op"] == "updated");
  const Json health = Json::parse(httpGet(live.port(), "/health").second);
  CHECK(health["status"] == "ok");
  CHECK_THAT(health["stopped"]["unruly"].get<std::string>(), Catch::Contains("its worker process ended while evaluating"));
  CHECK(live.logged("relation unruly(ABORT, ACHILE) failed: its worker process ended while evaluating"));
  // Still serving: updates, queries.
  CHECK(c.request({{"op", "update"}, {"time", 2.0}, {"transforms", Json::array({stamped("CUP", 0.2, 0.1, 0.8)})}}, "move")["op"] ==
        "updated");
  fs::remove(deployment);
}

TEST_CASE("query, subscribe, unsubscribe, history and snapshot answer as the engine knows", "[serve]") {
  Live live;
  WsClient c(live.port());
  c.until("welcome");
  c.request(tableScene(0.0), "scene");

  const Json answers = c.request({{"op", "query"}, {"query", "?x isOn TABLE"}, {"model", "ACHILE"}}, "q");
  REQUIRE(answers["op"] == "answers");
  REQUIRE(answers["answers"].size() == 1);
  CHECK(answers["answers"][0]["bindings"]["x"] == "CUP");
  CHECK(answers["answers"][0]["facts"][0]["relation"] == "isOn");

  // On-demand relations run for a query, as in the CLI.
  const Json reach = c.request({{"op", "query"}, {"query", "CUP isReachable ?v"}, {"model", "ACHILE"}}, "reach");
  REQUIRE(reach["answers"].size() == 1);
  CHECK(reach["answers"][0]["facts"][0]["measurement"].contains("distance"));

  const Json sub = c.request({{"op", "subscribe"}, {"query", "?x isOn TABLE"}, {"model", "ACHILE"}}, "s");
  REQUIRE(sub["op"] == "subscribed");
  CHECK(sub["answers"].size() == 1);
  const int subscription = sub["subscription"];

  // A second object put on the table: the subscription's answer is pushed.
  c.skipped().clear();
  c.request({{"op", "update"}, {"time", 1.0}, {"add", Json::array({boxAt("BOOK", -0.2, -0.1, 0.77, {0.2, 0.15, 0.04})})}}, "book");
  bool pushed = false;
  for (const auto& m : c.skipped())
    if (m["op"] == "answer" && m["subscription"] == subscription && m["change"] == "add" &&
        m["answer"]["bindings"]["x"] == "BOOK")
      pushed = true;
  CHECK(pushed);

  CHECK(c.request({{"op", "unsubscribe"}, {"subscription", subscription}}, "u")["op"] == "unsubscribed");
  c.skipped().clear();
  c.request({{"op", "update"}, {"time", 2.0}, {"transforms", Json::array({stamped("BOOK", -0.2, -0.1, 1.6)})}}, "lift");
  for (const auto& m : c.skipped()) CHECK(m["op"] != "answer");
  CHECK(c.request({{"op", "unsubscribe"}, {"subscription", subscription}}, "u2")["code"] == "bad_request");

  // History: what held at t=1, and when BOOK was on the table.
  const Json at1 = c.request({{"op", "history"}, {"model", "ACHILE"}, {"pattern", "?x isOn TABLE"}, {"at", 1.0}}, "h1");
  std::set<std::string> on;
  for (const auto& f : at1["facts"]) on.insert(f["subject"]);
  CHECK(on == std::set<std::string>{"BOOK", "CUP"});
  const Json periods = c.request({{"op", "history"}, {"model", "ACHILE"}, {"pattern", "BOOK isOn TABLE"}}, "h2");
  REQUIRE(periods["intervals"].size() == 1);
  CHECK(periods["intervals"][0]["from"] == 1.0);
  CHECK(periods["intervals"][0]["to"] == 2.0);

  const Json snap = c.request({{"op", "snapshot"}, {"model", "ACHILE"}}, "snap");
  CHECK(snapshotHas(snap, "ACHILE", "CUP", "isOn", "TABLE"));
  CHECK_FALSE(snapshotHas(snap, "ACHILE", "BOOK", "isOn", "TABLE"));
  CHECK(snap["models"].size() == 1);
  CHECK(c.request({{"op", "ping"}}, 9)["op"] == "pong");
}

TEST_CASE("a subscription to a model whose agent is not there yet waits for it, and health shows it", "[serve]") {
  Live live;
  WsClient c(live.port());
  c.until("welcome");
  c.request(tableScene(0.0), "scene");

  const Json sub = c.request({{"op", "subscribe"}, {"query", "?x isOn TABLE"}, {"model", "BOB"}}, "s");
  REQUIRE(sub["op"] == "subscribed");
  CHECK(sub["waiting"] == true);
  CHECK(sub["answers"].empty());
  CHECK(sub["notice"].get<std::string>().find("no model 'BOB' yet") != std::string::npos);
  const int subscription = sub["subscription"];
  // A name that is not an entity id is still an error naming the field.
  const Json bad = c.request({{"op", "subscribe"}, {"query", "?x isOn TABLE"}, {"model", "not an id"}}, "bad");
  CHECK(bad["op"] == "error");
  CHECK(bad["field"] == "model");
  Json health = Json::parse(httpGet(live.port(), "/health").second);
  CHECK(health["waiting_subscriptions"] == Json{{"BOB", 1}});

  // BOB walks in: his model starts, and the subscription delivers what he holds.
  c.skipped().clear();
  c.request({{"op", "update"},
             {"time", 1.0},
             {"add", Json::array({Json{{"id", "BOB"}, {"kind", "human"}, {"transform", transform(-1.0, -0.5, 0)}}})}},
            "bob");
  std::set<std::string> delivered;
  for (const auto& m : c.skipped())
    if (m["op"] == "answer" && m["subscription"] == subscription && m["change"] == "add") {
      CHECK(m["answer"]["model"] == "BOB");
      delivered.insert(m["answer"]["bindings"]["x"].get<std::string>());
    }
  CHECK(delivered == std::set<std::string>{"CUP"});
  health = Json::parse(httpGet(live.port(), "/health").second);
  CHECK(health["waiting_subscriptions"].empty());

  // A name that never appears stays listed until its subscription ends.
  const Json ghost = c.request({{"op", "subscribe"}, {"query", "?x isOn TABLE"}, {"model", "GHOST"}}, "g");
  CHECK(Json::parse(httpGet(live.port(), "/health").second)["waiting_subscriptions"] == Json{{"GHOST", 1}});
  c.request({{"op", "unsubscribe"}, {"subscription", ghost["subscription"]}}, "ug");
  CHECK(Json::parse(httpGet(live.port(), "/health").second)["waiting_subscriptions"].empty());
}

TEST_CASE("inform tells an agent where an object is and divergences say where beliefs part", "[serve][beliefs]") {
  Live live;
  WsClient c(live.port());
  c.until("welcome");
  c.request(tableScene(0.0), "scene");
  // Achile turns his back to the table; a book is put on it.
  Json away = stamped("ACHILE", -1.0, 0, 0);
  away["transform"]["rotation"] = {{"x", 0}, {"y", 0}, {"z", 1}, {"w", 0}};
  c.request({{"op", "update"}, {"time", 1.0}, {"transforms", Json::array({away})}}, "turn");
  c.request({{"op", "update"}, {"time", 2.0}, {"add", Json::array({boxAt("BOOK", -0.2, -0.1, 0.77, {0.2, 0.15, 0.04})})}},
            "book");
  const Json before = c.request({{"op", "divergences"}, {"agent", "ACHILE"}}, "d1");
  REQUIRE(before["op"] == "divergences");
  CHECK(before["per_agent"] == true);
  bool unseen = false;
  for (const auto& d : before["divergences"])
    if (d["subject"] == "BOOK" && d["predicate"] == "isOn" && d["actual"] == Json::array({"TABLE"}) && d["believed"].empty())
      unseen = true;
  CHECK(unseen);
  // Ids are checked before anything is applied.
  CHECK(c.request({{"op", "inform"}, {"agent", "NOBODY"}, {"objects", {"BOOK"}}}, "i0")["field"] == "agent");
  CHECK(c.request({{"op", "inform"}, {"agent", "ACHILE"}, {"objects", {"BOOK", "NOTHING"}}}, "i1")["field"] == "objects[1]");
  const Json told = c.request({{"op", "inform"}, {"agent", "ACHILE"}, {"objects", {"BOOK"}}}, "i2");
  CHECK(told["op"] == "informed");
  CHECK(told["objects"] == Json::array({"BOOK"}));
  // Applied with the next update.
  c.skipped().clear();
  c.request({{"op", "update"}, {"time", 3.0}}, "next");
  bool added = false;
  for (const auto& m : c.skipped())
    if (m["op"] == "facts" && hasChange(m, "add", "ACHILE", "BOOK", "isOn", "TABLE")) added = true;
  CHECK(added);
  CHECK(c.request({{"op", "divergences"}, {"agent", "ACHILE"}}, "d2")["divergences"].empty());
}

TEST_CASE("bad input gets an error naming the field, and a rejected update changes nothing", "[serve]") {
  Live live;
  WsClient c(live.port());
  c.until("welcome");
  c.request(tableScene(1.0), "scene");
  const Json before = state(c);
  auto error = [&](const std::string& text) {
    c.sendText(text);
    return c.until("error");
  };

  CHECK(error("{not json")["code"] == "bad_json");
  CHECK(error("[1, 2]")["code"] == "bad_request");
  CHECK(error(R"({"id": 5})")["field"] == "op");
  Json e = c.request({{"op", "teleport"}}, 1);
  CHECK(e["code"] == "unknown_op");
  CHECK(e["field"] == "op");

  struct Case {
    Json update;
    std::string field, says;
  };
  const std::vector<Case> cases = {
      {{{"op", "update"}, {"transforms", "CUP"}}, "transforms", "expected an array"},
      {{{"op", "update"}, {"transforms", Json::array({stamped("GHOST", 0, 0, 1)})}}, "transforms[0].child_frame_id",
       "no entity 'GHOST'"},
      {{{"op", "update"}, {"transforms", Json::array({{{"child_frame_id", "CUP"}, {"transform", {{"translation", {{"x", "far"}, {"y", 0}, {"z", 0}}}}}}})}},
       "transforms[0].transform.translation.x", "expected a number"},
      {{{"op", "update"}, {"transforms", Json::array({[] {
          Json t = stamped("CUP", 0, 0, 1);
          t["transform"]["rotation"] = {{"x", 0}, {"y", 0}, {"z", 0}, {"w", 0.5}};
          return t;
        }()})}},
       "transforms[0].transform.rotation", "norm is 0.5"},
      {{{"op", "update"}, {"transforms", Json::array({[] {
          Json t = stamped("CUP", 0, 0, 1);
          t["header"]["frame_id"] = "map";
          return t;
        }()})}},
       "transforms[0].header.frame_id", "unknown frame 'map'"},
      {{{"op", "update"}, {"add", Json::array({boxAt("CUP", 0, 0, 1, {0.1, 0.1, 0.1})})}}, "add[0].id", "already in the scene"},
      {{{"op", "update"}, {"add", Json::array({boxAt("BAD ID", 0, 0, 1, {0.1, 0.1, 0.1})})}}, "add[0].id", "not an id"},
      {{{"op", "update"}, {"add", Json::array({boxAt("FLAT", 0, 0, 1, {0.1, 0.0, 0.1})})}}, "add[0].shape.box[1]", "positive"},
      {{{"op", "update"}, {"agents", {{"CUP", {{"gaze", {{"target", {0, 0, 0}}}}}}}}}, "agents.CUP", "no agent 'CUP'"},
      {{{"op", "update"}, {"agents", {{"ACHILE", {{"joints", {{"elbow", 10}}}}}}}}, "agents.ACHILE.joints", "not a robot"},
      {{{"op", "update"}, {"agents", {{"ACHILE", {{"wave", true}}}}}}, "agents.ACHILE.wave", "unknown field"},
      {{{"op", "update"}, {"time", 0.5}, {"transforms", Json::array({stamped("CUP", 0, 0, 1)})}}, "time", "only goes forward"},
      {{{"op", "update"}, {"colour", "red"}}, "colour", "unknown field"},
      {{{"op", "update"}, {"add", Json::array({[] {
          Json b = boxAt("LAMP", 0, 0, 1, {0.1, 0.1, 0.1});
          b["color"] = {1.0, 0.5, 2.0};
          return b;
        }()})}},
       "add[0].color", "each from 0 to 1"},
      {{{"op", "update"}, {"transforms", Json::array({stamped("CUP", 1e6, 0, 1)})}}, "transforms[0].transform.translation",
       "outside the scene's bounds"},
  };
  int n = 100;
  for (const auto& k : cases) {
    INFO(k.update.dump());
    const Json r = c.request(k.update, n++);
    CHECK(r["op"] == "error");
    CHECK(r["code"] == "bad_update");
    CHECK(r["field"] == k.field);
    CHECK_THAT(r["message"].get<std::string>(), Catch::Contains(k.says));
  }
  // Infinity and NaN are not JSON numbers: the message is malformed, and the error says where.
  c.sendText(R"({"op":"update","id":"inf","transforms":[{"child_frame_id":"CUP","transform":{"translation":{"x":1e999,"y":0,"z":1}}}]})");
  const Json inf = c.until("error");
  CHECK(inf["code"] == "bad_json");
  CHECK_THAT(inf["message"].get<std::string>(), Catch::Contains("1e999"));
  c.sendText(R"({"op":"update","transforms":[{"child_frame_id":"CUP","transform":{"translation":{"x":NaN,"y":0,"z":1}}}]})");
  CHECK(c.until("error")["code"] == "bad_json");

  // All or nothing: a good move followed by a bad one moves nothing.
  const Json mixed{{"op", "update"}, {"transforms", Json::array({stamped("CUP", 0.3, 0.2, 1.6), stamped("GHOST", 0, 0, 0)})}};
  CHECK(c.request(mixed, "mixed")["field"] == "transforms[1].child_frame_id");
  CHECK(state(c) == before);
  CHECK(c.open());  // none of these broke the protocol: the connection stays

  // Within 1e-3 of unit, a quaternion is normalized and accepted.
  Json nearly = stamped("CUP", 0.1, 0.1, 0.8);
  nearly["transform"]["rotation"] = {{"x", 0}, {"y", 0}, {"z", 0}, {"w", 1.0005}};
  CHECK(c.request({{"op", "update"}, {"transforms", Json::array({nearly})}}, "nearly")["op"] == "updated");

  // Other ops name their fields too.
  CHECK(c.request({{"op", "query"}, {"query", "?x isOn"}}, "q1")["field"] == "query");
  CHECK(c.request({{"op", "query"}, {"query", "?x isOn ?y"}, {"model", "NOBODY"}}, "q2")["field"] == "model");
  CHECK(c.request({{"op", "history"}, {"pattern", "?x isOn ?y"}}, "h")["field"] == "model");
  CHECK(c.request({{"op", "resume"}, {"resume_from", -3}}, "r")["field"] == "resume_from");
  c.send({{"op", "ping"}, {"id", true}});
  CHECK(c.until("error")["field"] == "id");
}

TEST_CASE("protocol breaks close the connection with a reason - limits are enforced", "[serve]") {
  serve::ServeOptions o = loopback();
  o.max_message_bytes = 64 * 1024;
  o.max_clients = 2;
  Live live(o);

  SECTION("a binary frame on vantage.v1") {
    WsClient c(live.port());
    c.until("welcome");
    c.sendBinary(std::string("\x01\x02", 2));
    CHECK_FALSE(c.receive(std::chrono::seconds(5)));
    CHECK(c.closeReason().code == websocket::close_code::unknown_data);
    CHECK_THAT(std::string(c.closeReason().reason.c_str()), Catch::Contains("JSON text frames"));
  }
  SECTION("text that is not UTF-8") {
    WsClient c(live.port());
    c.until("welcome");
    c.sendText(std::string("{\"op\":\"ping\",\"x\":\"\xff\xfe\"}"));
    CHECK_FALSE(c.receive(std::chrono::seconds(5)));
    CHECK(c.closeReason().code == websocket::close_code::bad_payload);
  }
  SECTION("a frame over the size limit") {
    WsClient c(live.port());
    c.until("welcome");
    // The server may close while the frame is still being written; then the write fails.
    if (c.trySend(Json{{"op", "ping"}, {"padding", std::string(100 * 1024, 'x')}})) {
      CHECK_FALSE(c.receive(std::chrono::seconds(5)));
      CHECK(c.closeReason().code == websocket::close_code::too_big);
    }
    // Either way the server closed it for that reason.
    CHECK(live.logged("a frame over 65536 bytes"));
    // The server goes on.
    WsClient d(live.port());
    CHECK(d.until("welcome")["op"] == "welcome");
  }
  SECTION("one client too many") {
    WsClient a(live.port()), b(live.port());
    a.until("welcome");
    b.until("welcome");
    WsClient extra(live.port());
    const Json e = extra.until("error");
    CHECK(e["code"] == "too_many_clients");
    CHECK_FALSE(extra.receive(std::chrono::seconds(5)));
    CHECK(extra.closeReason().code == websocket::close_code::try_again_later);
    a.close();
    // A place is free again once the server has seen the close.
    bool admitted = false;
    for (int i = 0; i < 50 && !admitted; ++i) {
      WsClient again(live.port());
      auto m = again.receive(std::chrono::seconds(5));
      admitted = m && (*m)["op"] == "welcome";
      if (!admitted) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    CHECK(admitted);
  }
  SECTION("an unknown subprotocol is refused") {
    WsClient::Options opts;
    opts.subprotocol = "mqtt";
    WsClient c(live.port(), opts);
    CHECK_FALSE(c.open());
    CHECK(c.refusedStatus() == 400);
  }
}

TEST_CASE("a token guards the upgrade - a non-loopback address needs one", "[serve]") {
  serve::ServeOptions o = loopback();
  o.token = "s3cret";
  Live live(o);
  WsClient none(live.port());
  CHECK_FALSE(none.open());
  CHECK(none.refusedStatus() == 401);
  WsClient::Options wrong;
  wrong.authorization = "Bearer guess";
  CHECK(WsClient(live.port(), wrong).refusedStatus() == 401);
  WsClient::Options bearer;
  bearer.authorization = "Bearer s3cret";
  WsClient a(live.port(), bearer);
  CHECK(a.until("welcome")["op"] == "welcome");
  WsClient::Options query;
  query.target = "/?token=s3cret";
  WsClient b(live.port(), query);
  CHECK(b.until("welcome")["op"] == "welcome");
  CHECK(live.server.stats().rejected == 2);

  serve::ServeOptions open = loopback();
  open.bind = "0.0.0.0";  // refused before anything binds
  CHECK_THROWS_WITH(serve::Server(open, vantage::testing::realPlugins()), Catch::Contains("without a token"));
  open.bind = "localhost:80";
  CHECK_THROWS_WITH(serve::Server(open, vantage::testing::realPlugins()), Catch::Contains("not an IP address"));
}

namespace {

// Moves CUP up and down @p n times from @p c (each move changes facts), returning the seqs of
// the deltas those updates produced.
std::vector<std::uint64_t> bounce(WsClient& c, int n, double& time) {
  std::vector<std::uint64_t> seqs;
  for (int i = 0; i < n; ++i) {
    time += 1.0;
    const double z = i % 2 == 0 ? 1.6 : 0.8;
    const Json r = c.request({{"op", "update"}, {"time", time}, {"transforms", Json::array({stamped("CUP", 0.1, 0.1, z)})}},
                             "b" + std::to_string(time));
    REQUIRE(r["op"] == "updated");
    if (r["changes"].get<int>() > 0) seqs.push_back(r["seq"]);
  }
  return seqs;
}

// Reads deltas until one with @p last_seq, checking that each follows the one before (and the
// first follows @p after, unless it is 0).
std::vector<std::uint64_t> readDeltas(WsClient& c, std::uint64_t after, std::uint64_t last_seq, bool& replayed_marked) {
  std::vector<std::uint64_t> seqs;
  std::uint64_t prev = after;
  replayed_marked = true;
  while (seqs.empty() || seqs.back() != last_seq) {
    const Json d = c.until("facts");
    if (prev != 0 || !seqs.empty()) CHECK(d["prev"] == prev);
    prev = d["seq"];
    seqs.push_back(prev);
    replayed_marked = replayed_marked && d.value("replayed", false);
  }
  return seqs;
}

}  // namespace

TEST_CASE("a client that comes back with resume_from gets every delta it missed, once, in order", "[serve]") {
  const auto journal = std::filesystem::temp_directory_path() / ("vantage-serve-resume-" + std::to_string(::getpid()) + ".db");
  std::filesystem::remove(journal);
  for (const bool with_journal : {false, true}) {
    DYNAMIC_SECTION((with_journal ? "from the journal" : "from the in-memory ring")) {
      serve::ServeOptions o = loopback();
      if (with_journal) o.journal = journal.string();
      Live live(o);
      WsClient writer(live.port());
      writer.until("welcome");
      writer.request(tableScene(0.0), "scene");
      double time = 0.0;

      auto listener = std::make_unique<WsClient>(live.port());
      listener->until("welcome");
      const auto seen = bounce(writer, 3, time);
      bool replayed = false;
      REQUIRE(readDeltas(*listener, 0, seen.back(), replayed) == seen);
      const std::uint64_t last_seen = seen.back();
      listener->drop();  // unplugged: no close frame

      const auto missed = bounce(writer, 5, time);
      WsClient::Options back;
      back.target = "/?resume_from=" + std::to_string(last_seen);
      WsClient again(live.port(), back);
      again.until("welcome");
      CHECK(readDeltas(again, last_seen, missed.back(), replayed) == missed);
      CHECK(replayed);
      const Json done = again.until("resumed");
      CHECK(done["replayed"] == missed.size());
      CHECK(done["gap"] == false);
      // Then live deltas follow the replayed ones without a hole.
      const auto live_seqs = bounce(writer, 2, time);
      CHECK(readDeltas(again, missed.back(), live_seqs.back(), replayed) == live_seqs);
      CHECK_FALSE(replayed);

      // The same with the resume op on an open connection: only what it had not been sent.
      WsClient late(live.port());
      late.until("welcome");
      const Json r = late.request({{"op", "resume"}, {"resume_from", last_seen}}, "r");
      CHECK(r["op"] == "resumed");
      std::vector<std::uint64_t> expected = missed;
      expected.insert(expected.end(), live_seqs.begin(), live_seqs.end());
      std::vector<std::uint64_t> got;
      for (const auto& m : late.skipped())
        if (m["op"] == "facts") got.push_back(m["seq"]);
      CHECK(got == expected);
    }
  }
  // A journal outlives the server: a client resumes across a restart.
  std::filesystem::remove(journal);
  {
    serve::ServeOptions o = loopback();
    o.journal = journal.string();
    std::uint64_t before_restart = 0;
    {
      Live first(o);
      WsClient c(first.port());
      c.until("welcome");
      c.request(tableScene(0.0), "scene");
      double time = 0.0;
      before_restart = bounce(c, 1, time).back();
    }
    Live second(o);
    WsClient::Options back;
    back.target = "/?resume_from=" + std::to_string(before_restart - 1);
    WsClient c(second.port(), back);
    CHECK(c.until("welcome")["seq"] == before_restart);
    const Json d = c.until("facts");
    CHECK(d["seq"] == before_restart);
    CHECK(d["replayed"] == true);
    CHECK(c.until("resumed")["gap"] == false);
  }
  std::filesystem::remove(journal);
  std::filesystem::remove(journal.string() + "-wal");
  std::filesystem::remove(journal.string() + "-shm");
}

TEST_CASE("after a restart on a compacted journal, a client is told of a gap only if it missed changes", "[serve][journal]") {
  const auto dir = std::filesystem::temp_directory_path() / ("vantage-serve-snapshot-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "deploy.yaml") << "format: vantage-deployment/1\nhistory:\n  snapshot_every: 3\n";
  serve::ServeOptions o = loopback();
  o.journal = (dir / "j.db").string();
  o.deployment = (dir / "deploy.yaml").string();
  std::vector<std::uint64_t> changed;
  std::uint64_t last = 0;
  {
    Live first(o);
    WsClient c(first.port());
    c.until("welcome");
    c.request(tableScene(0.0), "scene");
    double time = 0.0;
    changed = bounce(c, 5, time);  // the cup up and down: each update changes facts
    for (int i = 0; i < 3; ++i) {  // then where it was: updates without a change
      time += 1.0;
      const Json r = c.request({{"op", "update"}, {"time", time}, {"transforms", Json::array({stamped("CUP", 0.1, 0.1, 1.6)})}},
                               "still" + std::to_string(i));
      REQUIRE(r["changes"] == 0);
      last = r["seq"];
    }
  }
  REQUIRE(changed.size() == 5);
  {
    const Journal file(o.journal, JournalSync::Full, JournalAccess::Inspect);
    REQUIRE(file.snapshot().through == last);  // every update folded
    REQUIRE(file.lastChangeBeforeMemory() == changed.back());
  }
  Live second(o);
  // It had every change: the updates folded after it changed nothing, so nothing is missed.
  {
    WsClient::Options back;
    back.target = "/?resume_from=" + std::to_string(changed.back());
    WsClient c(second.port(), back);
    c.until("welcome");
    CHECK(c.until("resumed")["gap"] == false);
  }
  // It missed changes folded into the snapshot: a gap, then a snapshot of the models.
  {
    WsClient::Options back;
    back.target = "/?resume_from=" + std::to_string(changed[1]);
    WsClient c(second.port(), back);
    c.until("welcome");
    CHECK_THAT(c.until("gap")["message"].get<std::string>(), Catch::Contains("no longer held"));
    CHECK(c.until("snapshot")["models"].contains("ACHILE"));
    CHECK(c.until("resumed")["gap"] == true);
  }
  std::filesystem::remove_all(dir);
}

TEST_CASE("when the ring no longer holds what a client missed it says so and sends a snapshot", "[serve]") {
  serve::ServeOptions o = loopback();
  o.ring_size = 2;
  Live live(o);
  WsClient writer(live.port());
  writer.until("welcome");
  writer.request(tableScene(0.0), "scene");
  double time = 0.0;
  const auto first = bounce(writer, 1, time);
  bounce(writer, 4, time);
  WsClient::Options back;
  back.target = "/?resume_from=" + std::to_string(first.back());
  WsClient c(live.port(), back);
  c.until("welcome");
  const Json gap = c.until("gap");
  CHECK(gap["from"] == first.back());
  CHECK_THAT(gap["message"].get<std::string>(), Catch::Contains("no longer held"));
  const Json snap = c.until("snapshot");
  CHECK(snap["models"].contains("ACHILE"));
  CHECK(c.until("resumed")["gap"] == true);

  // A seq from the future: the server restarted without a journal.
  WsClient::Options future;
  future.target = "/?resume_from=100000";
  WsClient f(live.port(), future);
  f.until("welcome");
  CHECK_THAT(f.until("gap")["message"].get<std::string>(), Catch::Contains("restarted"));
}

TEST_CASE("a slow client is warned, then dropped - the engine and the other clients go on", "[serve]") {
  serve::ServeOptions o = loopback();
  o.send_queue_bytes = 256 * 1024;
  o.socket_send_buffer = 16 * 1024;  // little hidden in the kernel: the queue fills sooner
  Live live(o);
  WsClient writer(live.port());
  writer.until("welcome");
  // Many objects on a table, so that each update changes many facts.
  Json scene = tableScene(0.0);
  for (int i = 0; i < 30; ++i)
    scene["add"].push_back(boxAt("B" + std::to_string(i), -0.5 + 0.035 * i, -0.3, 0.775, {0.03, 0.03, 0.05}));
  writer.request(scene, "scene");
  WsClient::Options small;
  small.receive_buffer = 4096;
  WsClient slow(live.port(), small);
  slow.until("welcome");
  // The fast client reads on its own thread as deltas come, checking that none is missing.
  std::atomic<std::uint64_t> last_published{0};
  std::atomic<bool> fast_ok{true}, fast_done{false};
  std::string fast_problem;
  std::thread fast_reader([&] {
    WsClient fast(live.port());
    fast.until("welcome");
    std::uint64_t prev = 0;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(3);
    while (std::chrono::steady_clock::now() < deadline) {
      auto m = fast.receive(std::chrono::seconds(30));
      if (!m) break;
      if ((*m)["op"] != "facts") continue;
      if (prev != 0 && (*m)["prev"] != prev) {
        fast_problem = "delta " + (*m)["seq"].dump() + " follows " + (*m)["prev"].dump() + ", not " + std::to_string(prev);
        fast_ok = false;
      }
      prev = (*m)["seq"];
      if (last_published != 0 && prev >= last_published) {
        fast_done = fast.request({{"op", "ping"}}, "alive")["op"] == "pong";
        return;
      }
    }
    fast_problem += " ended after seq " + std::to_string(prev) + ": " + fast.error().message();
    fast_ok = false;
  });
  while (live.server.stats().clients < 3) std::this_thread::sleep_for(std::chrono::milliseconds(5));

  double time = 0.0;
  auto lift = [&](int round) {
    time += 1.0;
    Json transforms = Json::array();
    for (int i = 0; i < 30; ++i)
      transforms.push_back(stamped("B" + std::to_string(i), -0.5 + 0.035 * i, -0.3, round % 2 ? 0.775 : 1.4));
    const Json r = writer.request({{"op", "update"}, {"time", time}, {"transforms", transforms}}, "l" + std::to_string(round));
    REQUIRE(r["op"] == "updated");
    return r["seq"].get<std::uint64_t>();
  };
  // The slow client reads nothing: past half its queue it is warned (bounded loop). Every
  // update is answered meanwhile: the engine does not wait for it.
  std::vector<std::uint64_t> published;
  int round = 0;
  for (; round < 2000 && live.server.stats().slow_warnings == 0; ++round) published.push_back(lift(round));
  REQUIRE(live.server.stats().slow_warnings == 1);
  // Reading now, it finds the warning among what had piled up.
  bool warned = false;
  for (int i = 0; i < 100000 && !warned; ++i) {
    auto m = slow.receive(std::chrono::seconds(10));
    REQUIRE(m);
    warned = (*m)["op"] == "status" && (*m)["code"] == "slow_client" && (*m)["level"] == "warning";
  }
  CHECK(warned);
  // It stops reading again: this time it is dropped.
  for (; round < 4000 && live.server.stats().slow_disconnects == 0; ++round) published.push_back(lift(round));
  REQUIRE(live.server.stats().slow_disconnects == 1);
  bool ended = false;
  for (int i = 0; i < 100000 && !ended; ++i) ended = !slow.receive(std::chrono::seconds(10));
  CHECK(ended);
  // The fast client got every delta, in order, and was answered at the end.
  last_published = published.back();
  lift(round);  // wakes the reader if it already had the last one
  fast_reader.join();
  INFO(fast_problem);
  CHECK(fast_ok);
  CHECK(fast_done);
}

TEST_CASE("Foxglove clients get serverInfo, channels with Foxglove schemas and binary message data", "[serve]") {
  Live live;
  WsClient writer(live.port());
  writer.until("welcome");
  writer.request(tableScene(0.0), "scene");

  WsClient::Options fox;
  fox.subprotocol = "foxglove.websocket.v1";
  WsClient f(live.port(), fox);
  REQUIRE(f.subprotocol() == "foxglove.websocket.v1");
  const Json info = f.until("serverInfo");
  CHECK(info["supportedEncodings"] == Json::array({"json"}));
  const Json advertise = f.until("advertise");
  std::map<std::string, int> channel;
  for (const auto& ch : advertise["channels"]) {
    channel[ch["topic"]] = ch["id"];
    CHECK(ch["encoding"] == "json");
    CHECK(ch["schemaEncoding"] == "jsonschema");
    CHECK_NOTHROW(Json::parse(ch["schema"].get<std::string>()));
  }
  REQUIRE(channel.count("/scene"));
  REQUIRE(channel.count("/tf"));
  REQUIRE(channel.count("/facts/ACHILE"));
  f.send({{"op", "subscribe"},
          {"subscriptions", Json::array({{{"id", 7}, {"channelId", channel["/scene"]}},
                                         {{"id", 8}, {"channelId", channel["/facts/ACHILE"]}}})}});
  auto binary = [&]() {
    for (int i = 0; i < 20; ++i) {
      auto raw = f.receiveRaw(std::chrono::seconds(10));
      REQUIRE(raw);
      if (f.lastWasBinary()) return *raw;
    }
    FAIL("no binary message");
    return std::string();
  };
  auto subscriptionOf = [](const std::string& frame) {
    std::uint32_t id = 0;
    for (int i = 0; i < 4; ++i) id |= static_cast<std::uint32_t>(static_cast<unsigned char>(frame[1 + i])) << (8 * i);
    return id;
  };
  std::map<std::uint32_t, Json> first;
  for (int i = 0; i < 2; ++i) {
    const std::string m = binary();
    REQUIRE(m.size() > 13);
    CHECK(m[0] == 1);  // message data
    first[subscriptionOf(m)] = Json::parse(m.substr(13));
  }
  REQUIRE(first.count(7));
  std::set<std::string> ids;
  for (const auto& e : first[7]["entities"]) ids.insert(e["id"]);
  CHECK(ids.count("TABLE"));
  CHECK(ids.count("CUP"));
  CHECK(ids.count("ACHILE/head"));
  CHECK(ids.count("ACHILE/eyes"));
  REQUIRE(first.count(8));
  bool on = false;
  for (const auto& fact : first[8]["facts"]) on |= fact["subject"] == "CUP" && fact["predicate"] == "isOn";
  CHECK(on);

  // A move: the facts channel follows.
  writer.request({{"op", "update"}, {"time", 1.0}, {"transforms", Json::array({stamped("CUP", 0.1, 0.1, 1.6)})}}, "lift");
  const std::string next = binary();
  CHECK(subscriptionOf(next) == 8);
  const Json facts = Json::parse(next.substr(13));
  for (const auto& fact : facts["facts"]) CHECK_FALSE((fact["subject"] == "CUP" && fact["predicate"] == "isOn"));
  std::uint64_t ns = 0;
  for (int i = 0; i < 8; ++i) ns |= static_cast<std::uint64_t>(static_cast<unsigned char>(next[5 + i])) << (8 * i);
  CHECK(ns == 1000000000u);

  f.send({{"op", "subscribe"}, {"subscriptions", Json::array({{{"id", 9}, {"channelId", 999}}})}});
  CHECK_THAT(f.until("status")["message"].get<std::string>(), Catch::Contains("no channel 999"));
}

TEST_CASE("a scenario is replayed in scene time, and stopping closes clients with going away", "[serve]") {
  const auto journal = std::filesystem::temp_directory_path() / ("vantage-serve-stop-" + std::to_string(::getpid()) + ".db");
  std::filesystem::remove(journal);
  serve::ServeOptions o = loopback();
  o.scenario = std::string(VANTAGE_EXAMPLES_DIR) + "/tabletop.yaml";
  o.replay = true;
  o.rate = 50;
  o.journal = journal.string();
  auto live = std::make_unique<Live>(o);
  WsClient::Options from_start;
  from_start.target = "/?resume_from=0";  // the replay may be over before this client connects
  WsClient c(live->port(), from_start);
  c.until("welcome");
  // The steps arrive tagged, in order.
  std::vector<std::string> tags;
  while (tags.empty() || tags.back().find("'take'") == std::string::npos) {
    const Json d = c.until("facts", std::nullopt, std::chrono::seconds(30));
    tags.push_back(d["tag"]);
  }
  CHECK(std::is_sorted(tags.begin(), tags.end()));
  const std::uint64_t seq = Json::parse(httpGet(live->port(), "/health").second)["seq"];
  live->server.stop();
  CHECK_FALSE(c.receive(std::chrono::seconds(5)));
  CHECK(c.closeReason().code == websocket::close_code::going_away);
  live.reset();
  // Everything published was journaled.
  Journal j(journal.string());
  CHECK(j.lastUpdate() >= seq);
  std::filesystem::remove(journal);
  std::filesystem::remove(journal.string() + "-wal");
  std::filesystem::remove(journal.string() + "-shm");
}

TEST_CASE("a fact's measurement says when it was taken, and a subscription may follow measurements at a bounded rate",
          "[serve]") {
  Live live;
  WsClient c(live.port());
  c.until("welcome");
  c.request(tableScene(0.0), "scene");
  auto located = [](const Json& facts) {
    for (const auto& f : facts)
      if (f["subject"] == "CUP" && f["predicate"] == "isLocatedAt") return f;
    return Json();
  };
  // At the onset, the measurement is the onset's.
  Json snap = c.request({{"op", "snapshot"}}, "s0");
  Json at0 = located(snap["models"]["ACHILE"]);
  REQUIRE(at0.is_object());
  CHECK(at0["since"] == 0.0);
  CHECK(at0["measured_at"] == 0.0);
  const double bearing0 = at0["measurement"]["bearing"];

  const auto subscribed_at = std::chrono::steady_clock::now();
  const Json sub = c.request({{"op", "subscribe"}, {"query", "CUP isLocatedAt ?where"}, {"model", "ACHILE"},
                              {"measurements", {{"every", 0.3}}}},
                             "feed");
  REQUIRE(sub["op"] == "subscribed");
  const int subscription = sub["subscription"];
  // Bad feeds are refused whole, naming the field, and subscribe nothing.
  for (const Json& bad : {Json{{"every", 0.001}}, Json{{"every", "often"}}, Json{{"rate", 1}}, Json(3)}) {
    const Json r = c.request({{"op", "subscribe"}, {"query", "CUP isLocatedAt ?w"}, {"measurements", bad}}, "bad");
    CHECK(r["op"] == "error");
    CHECK(r["field"].get<std::string>().rfind("measurements", 0) == 0);
  }

  // The cup slides along the table, still in front: the fact stays, its measurement follows.
  c.skipped().clear();
  std::vector<Json> feeds;
  for (int i = 1; i <= 12; ++i) {
    c.request({{"op", "update"}, {"time", 0.1 * i}, {"transforms", Json::array({stamped("CUP", 0.1, 0.1 - 0.04 * i, 0.8)})}},
              "m" + std::to_string(i));
    for (auto& m : c.skipped())
      if (m["op"] == "measurements" && m["subscription"] == subscription) feeds.push_back(m);
    c.skipped().clear();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  // The last change arrives even with nothing more perceived (within the bound, bounded wait).
  const double end = 0.1 * 12;
  // (A timed-out read ends the connection: one bounded wait per message.)
  for (int i = 0; i < 40 && (feeds.empty() || feeds.back()["time"] != end); ++i) {
    const auto m = c.receive(std::chrono::seconds(10));
    if (!m) break;
    if ((*m)["op"] == "measurements") feeds.push_back(*m);
  }
  REQUIRE(feeds.size() >= 2);
  // At most one per 0.3 s of the time the feed ran (the client may read two at once).
  const double ran = std::chrono::duration<double>(std::chrono::steady_clock::now() - subscribed_at).count();
  CHECK(static_cast<double>(feeds.size()) <= 1.0 + ran / 0.3);
  const Json last = feeds.back();
  CHECK(last["time"] == end);
  REQUIRE(last["answers"].size() == 1);
  const Json fact = last["answers"][0]["facts"][0];
  CHECK(fact["since"] == 0.0);  // the same fact since its onset
  CHECK(fact["measured_at"] == end);
  CHECK(fact["measurement"]["bearing"].get<double>() != Approx(bearing0));
  // The snapshot says the same: the latest measurement, with its time.
  snap = c.request({{"op", "snapshot"}}, "s1");
  CHECK(located(snap["models"]["ACHILE"])["measured_at"] == end);
  CHECK(located(snap["models"]["ACHILE"])["measurement"] == fact["measurement"]);
  // The history keeps the onset's.
  const Json history =
      c.request({{"op", "history"}, {"model", "ACHILE"}, {"pattern", "CUP isLocatedAt ?w"}}, "h");
  REQUIRE(history["intervals"].size() == 1);
  CHECK(history["intervals"][0]["fact"]["measured_at"] == 0.0);
  CHECK(history["intervals"][0]["fact"]["measurement"]["bearing"] == bearing0);
}

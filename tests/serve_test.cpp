// vantage serve through real WebSocket clients on 127.0.0.1: every vantage.v1 op, every
// kind of bad input, tokens, replay, shutdown (serve_streams_test.cpp: resuming, slow
// clients, the Foxglove protocol).
#include <catch2/catch.hpp>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>

#include <unistd.h>

#include "serve_live.hpp"
#include "vantage/journal.hpp"

using namespace vantage;
using vantage::testing::httpGet;
using vantage::testing::Json;
using vantage::testing::WsClient;
using namespace vantage::testing;
namespace websocket = boost::beast::websocket;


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

TEST_CASE("under a frame budget the cheap facts come at once and catch-up deltas follow until nothing is pending", "[serve]") {
  serve::ServeOptions hurried_options = loopback();
  hurried_options.frame_budget = 1e-9;  // nothing but the cheap relations fits
  Live hurried(hurried_options);
  Live whole;  // every update evaluated whole
  WsClient c(hurried.port()), w(whole.port());
  c.until("welcome");
  w.until("welcome");

  const Json reply = c.request(tableScene(1.0), 1);
  w.request(tableScene(1.0), 1);
  REQUIRE(reply["op"] == "updated");
  REQUIRE(reply.contains("pending"));
  CHECK(std::find(reply["pending"].begin(), reply["pending"].end(), "sees") != reply["pending"].end());

  // The update's delta, then catch-ups of it until one says nothing is pending (a delta with
  // an empty `pending`, or a caught_up status when the last catch-up changed nothing).
  std::vector<Json> deltas;
  bool caught_up = false;
  auto take = [&](const Json& m) {
    if (m["op"] == "facts") {
      deltas.push_back(m);
      caught_up = caught_up || (m.contains("pending") && m["pending"].empty());
    }
    if (m["op"] == "status" && m.value("code", "") == "caught_up") caught_up = true;
  };
  for (const auto& m : c.skipped()) take(m);
  for (int i = 0; i < 2000 && !caught_up; ++i) {
    auto m = c.receive(std::chrono::seconds(10));
    REQUIRE(m);
    take(*m);
  }
  REQUIRE(caught_up);
  REQUIRE(deltas.size() >= 2);
  CHECK(deltas[0]["seq"] == reply["seq"]);
  CHECK_FALSE(deltas[0].contains("catches_up"));
  CHECK(std::find(deltas[0]["pending"].begin(), deltas[0]["pending"].end(), "sees") != deltas[0]["pending"].end());
  // The cheap facts at once, what anyone sees later.
  auto predicates = [](const Json& delta) {
    std::set<std::string> out;
    for (const auto& ch : delta["changes"]) out.insert(ch["predicate"].get<std::string>());
    return out;
  };
  CHECK(predicates(deltas[0]).count("isLocatedAt"));
  CHECK_FALSE(predicates(deltas[0]).count("isVisible"));
  bool saw_cup = false;
  for (std::size_t i = 1; i < deltas.size(); ++i) {
    INFO("delta " << deltas[i].dump().substr(0, 300));
    CHECK(deltas[i]["catches_up"] == reply["seq"]);
    CHECK(deltas[i]["time"] == 1.0);
    CHECK(deltas[i]["prev"] == deltas[i - 1]["seq"]);  // one chain: a resuming client misses none
    saw_cup = saw_cup || hasChange(deltas[i], "add", "ACHILE", "CUP", "isVisible", "true");
  }
  CHECK(saw_cup);
  // Caught up, the facts are the unhurried host's.
  Json a = state(c), b = state(w);
  CHECK(a["models"] == b["models"]);
}

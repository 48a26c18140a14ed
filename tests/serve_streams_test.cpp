// vantage serve's streams through real WebSocket clients on 127.0.0.1: resuming after a
// dropped connection or a restart (ring, journal, gaps), slow clients, the Foxglove
// protocol's framing.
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
using namespace vantage::testing;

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


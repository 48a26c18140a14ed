#pragma once
// A live `vantage serve` on 127.0.0.1 (an ephemeral port) for the serve tests, and the
// messages they send.

#include <catch2/catch.hpp>

#include <chrono>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "serve_client.hpp"
#include "server.hpp"
#include "test_support.hpp"

namespace vantage::testing {


inline serve::ServeOptions loopback() {
  serve::ServeOptions o;
  o.bind = "127.0.0.1";
  o.port = 0;
  o.log = [](const std::string&) {};
  // Every update evaluated whole, so that each update's delta holds all its facts however
  // slow the build (sanitizers); the frame budget's own tests set one.
  o.frame_budget = 0.0;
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

inline Json transform(double x, double y, double z) {
  return Json{{"translation", {{"x", x}, {"y", y}, {"z", z}}}, {"rotation", {{"x", 0}, {"y", 0}, {"z", 0}, {"w", 1}}}};
}

inline Json stamped(const std::string& id, double x, double y, double z) {
  return Json{{"header", {{"stamp", {{"sec", 0}, {"nanosec", 0}}}, {"frame_id", "world"}}},
              {"child_frame_id", id},
              {"transform", transform(x, y, z)}};
}

inline Json boxAt(const std::string& id, double x, double y, double z, std::vector<double> size, bool movable = true) {
  return Json{{"id", id}, {"kind", "object"}, {"shape", {{"box", size}}}, {"transform", transform(x, y, z)},
              {"movable", movable}};
}

// A table, a cup on it, a human facing it.
inline Json tableScene(double time = 0.0) {
  Json human{{"id", "ACHILE"}, {"kind", "human"}, {"transform", transform(-1.0, 0, 0)}};
  return Json{{"op", "update"},
              {"time", time},
              {"add", Json::array({boxAt("TABLE", 0, 0, 0.725, {1.2, 0.8, 0.05}, false),
                                   boxAt("CUP", 0.1, 0.1, 0.8, {0.08, 0.08, 0.1}), human})}};
}

inline bool hasChange(const Json& delta, const std::string& op, const std::string& model, const std::string& s,
               const std::string& p, const std::string& o) {
  for (const auto& c : delta["changes"])
    if (c["op"] == op && c["model"] == model && c["subject"] == s && c["predicate"] == p && c["object"] == o) return true;
  return false;
}

inline bool snapshotHas(const Json& snapshot, const std::string& model, const std::string& s, const std::string& p,
                 const std::string& o) {
  if (!snapshot["models"].contains(model)) return false;
  for (const auto& f : snapshot["models"][model])
    if (f["subject"] == s && f["predicate"] == p && f["object"] == o) return true;
  return false;
}

// Everything the server holds, as the protocol shows it: to compare before and after.
inline Json state(WsClient& c) {
  Json snap = c.request({{"op", "snapshot"}}, "state");
  snap.erase("id");
  return snap;
}


// Moves CUP up and down @p n times from @p c (each move changes facts), returning the seqs of
// the deltas those updates produced.
inline std::vector<std::uint64_t> bounce(WsClient& c, int n, double& time) {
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
inline std::vector<std::uint64_t> readDeltas(WsClient& c, std::uint64_t after, std::uint64_t last_seq, bool& replayed_marked) {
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

}  // namespace vantage::testing

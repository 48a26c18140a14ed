#include "scale_bench.hpp"

#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <string>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <random>

#include "server.hpp"
#include "vantage/deployment.hpp"
#include "vantage/sdk/testing/scene_builder.hpp"

namespace vantage::bench {
namespace {

using sdk::testing::poseAt;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Size {
  int objects = 0;
  double load_s = 0, step_s = 0;
  std::size_t facts = 0;
  double total() const { return load_s + step_s; }
};

// Tables 2 m apart on a square floor, nine cups on each, a human and a robot at a corner
// looking across: every relation has work on every object.
Size measure(int n, const EngineOptions& options) {
  Size s;
  s.objects = n;
  Engine engine(Deployment{}, options);
  const auto start = Clock::now();
  AgentSpec human;
  human.id = "ACHILE";
  human.pose = poseAt({-2.0, -2.0, 0.0}, {0, 0, 45});
  engine.addAgent(human);
  AgentSpec robot;
  robot.id = "JIDO";
  robot.kind = EntityKind::Robot;
  robot.pose = poseAt({-2.0, -1.0, 0.0}, {0, 0, 45});
  engine.addAgent(robot);
  const int tables = std::max(1, n / 10);
  const int side = static_cast<int>(std::ceil(std::sqrt(tables)));
  int placed = 0;
  for (int t = 0; t < tables; ++t) {
    const double tx = (t % side) * 2.0, ty = (t / side) * 2.0;
    engine.addObject({"T" + std::to_string(t), sdk::BoxShape{Vec3(1.2, 0.8, 0.05)}, poseAt({tx, ty, 0.725}), false});
    for (int j = 0; j < 9 && placed < n; ++j, ++placed)
      engine.addObject({"O" + std::to_string(placed), sdk::BoxShape{Vec3(0.08, 0.08, 0.1)},
                        poseAt({tx - 0.45 + (j % 3) * 0.45, ty - 0.25 + (j / 3) * 0.25, 0.80})});
  }
  s.load_s = since(start);
  const auto step = Clock::now();
  engine.step(0.0);
  s.step_s = since(step);
  for (const auto& m : engine.models()) s.facts += engine.facts(m).size();
  return s;
}

// The same scene through the live host: a vantage.v1 client on 127.0.0.1 adds the objects in
// updates of kBatch (as a perception stream would), then moves 3 objects per update.
constexpr int kBatch = 1000;
constexpr int kSmallUpdates = 21;

struct LiveSize {
  int objects = 0;
  double load_s = 0;           // every batch sent and acknowledged, the first step included
  double small_median_ms = 0;  // a 3-object move near the agents (in front of everything), acknowledged
  double small_max_ms = 0;
  double anywhere_median_ms = 0;  // a 3-object move of objects drawn anywhere on the floor
  double anywhere_max_ms = 0;
};

nlohmann::json poseJson(double x, double y, double z) {
  return {{"translation", {{"x", x}, {"y", y}, {"z", z}}}, {"rotation", {{"x", 0}, {"y", 0}, {"z", 0}, {"w", 1}}}};
}

LiveSize measureLive(int n, const EngineOptions& options) {
  namespace net = boost::asio;
  namespace beast = boost::beast;
  namespace websocket = beast::websocket;
  using tcp = net::ip::tcp;
  using Json = nlohmann::json;
  serve::ServeOptions o;
  o.port = 0;
  o.log = [](const std::string&) {};
  serve::Server server(o, options);
  server.start();
  net::io_context ioc;
  websocket::stream<tcp::socket> ws(ioc);
  ws.next_layer().connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), server.port()));
  ws.read_message_max(256u << 20);
  ws.handshake("127.0.0.1", "/");
  beast::flat_buffer buffer;
  auto exchange = [&](const Json& message) {
    ws.write(net::buffer(message.dump()));
    while (true) {
      buffer.consume(buffer.size());
      ws.read(buffer);
      const Json j = Json::parse(beast::buffers_to_string(buffer.data()));
      if (j["op"] == "error") throw std::runtime_error("the server refused an update: " + j.dump());
      if (j["op"] == "updated" && j["id"] == message["id"]) return;
    }
  };
  LiveSize s;
  s.objects = n;
  const auto start = Clock::now();
  Json agents = Json::array();
  agents.push_back({{"id", "ACHILE"}, {"kind", "human"}, {"transform", poseJson(-2, -2, 0)}});
  agents.push_back({{"id", "JIDO"}, {"kind", "robot"}, {"transform", poseJson(-2, -1, 0)}});
  exchange({{"op", "update"}, {"id", "agents"}, {"time", 0.0}, {"add", agents}});
  const int tables = std::max(1, n / 10);
  const int side = static_cast<int>(std::ceil(std::sqrt(tables)));
  int placed = 0, batch_number = 0;
  Json batch = Json::array();
  auto flush = [&] {
    if (batch.empty()) return;
    exchange({{"op", "update"}, {"id", "b" + std::to_string(batch_number)}, {"time", 0.001 * ++batch_number}, {"add", batch}});
    batch = Json::array();
  };
  for (int t = 0; t < tables; ++t) {
    const double tx = (t % side) * 2.0, ty = (t / side) * 2.0;
    batch.push_back({{"id", "T" + std::to_string(t)}, {"shape", {{"box", {1.2, 0.8, 0.05}}}}, {"transform", poseJson(tx, ty, 0.725)},
                     {"movable", false}});
    for (int j = 0; j < 9 && placed < n; ++j, ++placed)
      batch.push_back({{"id", "O" + std::to_string(placed)}, {"shape", {{"box", {0.08, 0.08, 0.1}}}},
                       {"transform", poseJson(tx - 0.45 + (j % 3) * 0.45, ty - 0.25 + (j / 3) * 0.25, 0.80)}});
    if (static_cast<int>(batch.size()) >= kBatch) flush();
  }
  flush();
  s.load_s = since(start);
  // The objects moved: the first ones (on the tables nearest the agents, in front of every
  // other: the most lines of sight to re-examine), then objects drawn anywhere.
  std::mt19937 draw(7);
  std::vector<double> small, anywhere;
  for (int u = 0; u < 2 * kSmallUpdates; ++u) {
    const bool near_agents = u < kSmallUpdates;
    Json moves = Json::array();
    for (int k = 0; k < 3; ++k) {
      const int id = near_agents ? (u * 3 + k) % std::max(1, placed)
                                 : static_cast<int>(draw() % static_cast<unsigned>(std::max(1, placed)));
      const double tx = ((id / 9) % side) * 2.0, ty = ((id / 9) / side) * 2.0;
      moves.push_back({{"child_frame_id", "O" + std::to_string(id)},
                       {"transform", poseJson(tx - 0.45 + (id % 3) * 0.45 + 0.01 * (u % 2), ty - 0.25 + ((id % 9) / 3) * 0.25, 0.80)}});
    }
    const auto t = Clock::now();
    exchange({{"op", "update"}, {"id", "s" + std::to_string(u)}, {"time", 100.0 + u}, {"transforms", moves}});
    (near_agents ? small : anywhere).push_back(1e3 * since(t));
  }
  std::sort(small.begin(), small.end());
  std::sort(anywhere.begin(), anywhere.end());
  s.small_median_ms = small[small.size() / 2];
  s.small_max_ms = small.back();
  s.anywhere_median_ms = anywhere[anywhere.size() / 2];
  s.anywhere_max_ms = anywhere.back();
  beast::error_code ignored;
  ws.next_layer().close(ignored);
  server.stop();
  return s;
}

}  // namespace

bool runScaleBench(const std::vector<int>& sizes, const EngineOptions& options, std::ostringstream& md) {
  std::vector<Size> rows;
  bool ok = true;
  for (int n : sizes) {
    const Size s = measure(n, options);
    rows.push_back(s);
    std::cout << "scale " << std::setw(6) << n << " objects: load " << std::fixed << std::setprecision(2) << s.load_s
              << " s, first step " << s.step_s << " s, " << s.facts << " facts\n";
    if (n <= 20000 && s.total() >= 30.0) ok = false;
  }
  // The growth exponent k of t ~ n^k between successive sizes, and t / (n log n) against the
  // smallest size's: flat for O(n log n), growing like n for O(n^2).
  md << "| objects (and n/10 tables) | load (s) | first step (s) | total (s) | facts | exponent from the previous size | total / (n log n), smallest = 1 |\n"
     << "| --- | --- | --- | --- | --- | --- | --- |\n";
  const double base = rows.front().total() / (rows.front().objects * std::log(rows.front().objects));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Size& r = rows[i];
    std::string exponent = "-";
    if (i > 0) {
      std::ostringstream e;
      e << std::fixed << std::setprecision(2)
        << std::log(r.total() / rows[i - 1].total()) / std::log(double(r.objects) / rows[i - 1].objects);
      exponent = e.str();
    }
    md << std::fixed << std::setprecision(2) << "| " << r.objects << " | " << r.load_s << " | " << r.step_s << " | "
       << r.total() << " | " << r.facts << " | " << exponent << " | "
       << r.total() / (r.objects * std::log(r.objects)) / base << " |\n";
  }
  // Least squares over every size: one exponent for the whole range.
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const auto& r : rows) {
    const double x = std::log(r.objects), y = std::log(r.total());
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  const double k = rows.size() > 1 ? (rows.size() * sxy - sx * sy) / (rows.size() * sxx - sx * sx) : 0.0;
  md << "\nFitted over every size: total time ~ n^" << std::fixed << std::setprecision(2) << k
     << " (n log n over this range fits as about n^1.1; n^2 as 2).\n";
  std::cout << "scale: total time ~ n^" << std::fixed << std::setprecision(2) << k << "; 20,000 objects in under 30 s: "
            << (ok ? "met" : "missed") << "\n";

  // The live path: the same scenes through vantage serve, in updates of 1,000 objects.
  md << "\nThrough the live host (`vantage serve` on 127.0.0.1, one vantage.v1 client, objects added in updates of "
     << kBatch << ", then " << kSmallUpdates << " updates moving 3 objects near the agents, in front of every other, and "
     << kSmallUpdates << " moving 3 objects drawn anywhere; each time from the update sent to its reply):\n\n"
     << "| objects | load through updates (s) | load through updates / load and first step of the engine | 3 near the agents, median (ms) | max (ms) | 3 anywhere, median (ms) | max (ms) |\n"
     << "| --- | --- | --- | --- | --- | --- | --- |\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const LiveSize live = measureLive(rows[i].objects, options);
    std::cout << "scale " << std::setw(6) << live.objects << " objects through the live host: load " << std::fixed
              << std::setprecision(2) << live.load_s << " s, 3 near the agents: median " << live.small_median_ms << " ms, max "
              << live.small_max_ms << " ms; 3 anywhere: median " << live.anywhere_median_ms << " ms, max "
              << live.anywhere_max_ms << " ms\n";
    md << std::fixed << std::setprecision(2) << "| " << live.objects << " | " << live.load_s << " | "
       << live.load_s / rows[i].total() << " | " << live.small_median_ms << " | " << live.small_max_ms << " | "
       << live.anywhere_median_ms << " | " << live.anywhere_max_ms << " |\n";
  }
  return ok;
}

}  // namespace vantage::bench

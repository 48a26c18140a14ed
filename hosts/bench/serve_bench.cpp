#include "serve_bench.hpp"

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <deque>
#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <thread>

#include "server.hpp"

namespace vantage::bench {
namespace {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using Json = nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;

double pct(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::clamp<std::size_t>(rank, 1, v.size()) - 1];
}

std::string fmt(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

Json transform(const Pose& p) {
  const Eigen::Quaterniond q(p.linear());
  const Vec3 t = p.translation();
  return {{"translation", {{"x", t.x()}, {"y", t.y()}, {"z", t.z()}}},
          {"rotation", {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}}};
}

Json shape(const Shape& s) {
  if (const auto* b = std::get_if<sdk::BoxShape>(&s)) return {{"box", {b->size.x(), b->size.y(), b->size.z()}}};
  if (const auto* c = std::get_if<sdk::CylinderShape>(&s)) return {{"cylinder", {c->radius, c->height}}};
  if (const auto* sp = std::get_if<sdk::SphereShape>(&s)) return {{"sphere", sp->radius}};
  throw std::invalid_argument("the serve bench sends boxes, cylinders and spheres only");
}

// The whole bench scene as one vantage.v1 update.
Json sceneUpdate(const BuiltScene& s) {
  Json add = Json::array();
  for (const auto* list : {&s.furniture, &s.objects})
    for (const auto& o : *list)
      add.push_back({{"id", o.id}, {"kind", "object"}, {"shape", shape(o.shape)}, {"transform", transform(o.pose)}, {"movable", o.movable}});
  for (const auto& a : s.agents) {
    Json j{{"id", a.id}, {"kind", a.kind == EntityKind::Human ? "human" : "robot"}, {"transform", transform(a.pose)}};
    if (a.camera)
      j["camera"] = {{"transform", transform(a.camera->offset)},
                     {"fov", {a.camera->fov_h, a.camera->fov_v}},
                     {"foa", {a.camera->foa_h, a.camera->foa_v}}};
    add.push_back(std::move(j));
  }
  return {{"op", "update"}, {"id", "scene"}, {"time", 0.0}, {"add", std::move(add)}};
}

// A WebSocket client of the bench: reads every message, noting when each delta arrived.
class Client : public std::enable_shared_from_this<Client> {
 public:
  Client(net::io_context& ioc, std::mutex& m) : ws_(net::make_strand(ioc)), mutex_(m) {}

  void connect(std::uint16_t port) {
    beast::get_lowest_layer(ws_).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    beast::get_lowest_layer(ws_).socket().set_option(tcp::no_delay(true));
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::request_type& r) { r.set(beast::http::field::sec_websocket_protocol, "vantage.v1"); }));
    ws_.read_message_max(64u << 20);
    ws_.handshake("127.0.0.1", "/");
    ws_.text(true);
  }
  void start() { read(); }

  // Any thread: sends a text frame (queued, one write at a time).
  void send(std::string text) {
    net::post(ws_.get_executor(), [self = shared_from_this(), text = std::move(text)]() mutable {
      self->out_.push_back(std::move(text));
      if (self->out_.size() == 1) self->write();
    });
  }
  void close() {
    net::post(ws_.get_executor(), [self = shared_from_this()] {
      beast::error_code ignored;
      beast::get_lowest_layer(self->ws_).socket().close(ignored);
    });
  }

  std::map<std::uint64_t, Clock::time_point> arrivals;    // seq of a delta -> when it came
  std::map<std::string, std::pair<std::uint64_t, int>> replies;  // request id -> (seq, changes)
  std::map<std::string, Clock::time_point> replied_at;
  bool failed = false;

 private:
  void read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      const auto now = Clock::now();
      if (ec) {
        self->failed = ec != net::error::operation_aborted && ec != net::error::bad_descriptor;
        return;
      }
      const std::string text = beast::buffers_to_string(self->buffer_.data());
      self->buffer_.consume(self->buffer_.size());
      // Deltas are recognized by their head alone: parsing 100 copies would measure the parser.
      static const std::string head = R"({"op":"facts","seq":)";
      if (text.starts_with(head)) {
        const std::uint64_t seq = std::stoull(text.substr(head.size(), 20));
        std::lock_guard<std::mutex> lock(self->mutex_);
        self->arrivals.emplace(seq, now);
      } else if (text.starts_with(R"({"op":"error")")) {
        std::cerr << "vantage-bench: the server refused a request: " << text << "\n";
        self->failed = true;
      } else if (text.starts_with(R"({"op":"updated")")) {
        const Json j = Json::parse(text);
        std::lock_guard<std::mutex> lock(self->mutex_);
        self->replies[j["id"].get<std::string>()] = {j["seq"].get<std::uint64_t>(), j["changes"].get<int>()};
        self->replied_at[j["id"].get<std::string>()] = now;
      }
      self->read();
    });
  }
  void write() {
    ws_.async_write(net::buffer(out_.front()), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        self->failed = true;
        return;
      }
      self->out_.pop_front();
      if (!self->out_.empty()) self->write();
    });
  }

  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  std::deque<std::string> out_;
  std::mutex& mutex_;
};

struct RunResult {
  std::vector<double> end_to_end_ms;  // update sent -> its delta at every subscriber
  std::vector<double> engine_ms;      // the engine's own time for the same updates
  std::vector<double> added_ms;       // the difference, per update
  double achieved_hz = 0;
  std::size_t sent = 0, measured = 0;
  bool clients_ok = true;
};

// One server, @p subscribers clients, one perception client sending one-object moves at @p hz
// for @p updates updates, open loop.
RunResult run(const BuiltScene& scene, const EngineOptions& engine_options, unsigned seed, int subscribers, double hz,
              int updates) {
  serve::ServeOptions o;
  o.port = 0;
  o.max_clients = static_cast<std::size_t>(subscribers) + 1;
  o.log = [](const std::string&) {};
  serve::Server server(o, engine_options);
  server.start();
  net::io_context ioc;
  std::mutex mutex;
  auto perception = std::make_shared<Client>(ioc, mutex);
  perception->connect(server.port());
  std::vector<std::shared_ptr<Client>> subs;
  for (int i = 0; i < subscribers; ++i) {
    subs.push_back(std::make_shared<Client>(ioc, mutex));
    subs.back()->connect(server.port());
  }
  perception->start();
  for (auto& s : subs) s->start();
  auto work = net::make_work_guard(ioc);
  std::thread io([&] { ioc.run(); });

  auto wait_reply = [&](const std::string& id) {
    for (int i = 0; i < 60000; ++i) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (perception->replies.count(id)) return perception->replies[id];
        if (perception->failed) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    throw std::runtime_error("no reply to " + id);
  };
  perception->send(sceneUpdate(scene).dump());
  wait_reply("scene");
  const std::size_t engine_before = server.engineUpdateSeconds().size();

  std::mt19937 rng(seed);
  std::vector<Pose> poses;
  for (const auto& ob : scene.objects) poses.push_back(ob.pose);
  std::uniform_int_distribution<std::size_t> which(0, poses.size() - 1);
  std::uniform_real_distribution<double> d(-0.05, 0.05);
  std::vector<Clock::time_point> sent_at(updates);
  const auto start = Clock::now();
  for (int i = 0; i < updates; ++i) {
    std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(i / hz)));
    const std::size_t k = which(rng);
    poses[k].translation() += Vec3{d(rng), d(rng), 0};
    Json u{{"op", "update"}, {"id", "u" + std::to_string(i)}, {"time", 1.0 + i / hz},
           {"transforms", Json::array({{{"child_frame_id", scene.objects[k].id}, {"transform", transform(poses[k])}}})}};
    sent_at[i] = Clock::now();
    perception->send(u.dump());
  }
  RunResult r;
  r.sent = updates;
  wait_reply("u" + std::to_string(updates - 1));
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  r.achieved_hz = updates / elapsed;
  // Let the last deltas reach everyone (bounded).
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto engine = server.engineUpdateSeconds();
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (int i = 0; i < updates; ++i) {
      const auto [seq, changes] = perception->replies.at("u" + std::to_string(i));
      if (changes == 0) continue;
      Clock::time_point last = perception->arrivals.count(seq) ? perception->arrivals[seq] : Clock::time_point{};
      bool everyone = perception->arrivals.count(seq) != 0;
      for (const auto& s : subs) {
        auto it = s->arrivals.find(seq);
        if (it == s->arrivals.end()) {
          everyone = false;
          break;
        }
        last = std::max(last, it->second);
      }
      if (!everyone) {
        r.clients_ok = false;
        continue;
      }
      const double total = std::chrono::duration<double, std::milli>(last - sent_at[i]).count();
      const double eng = 1000.0 * engine.at(engine_before + i);
      r.end_to_end_ms.push_back(total);
      r.engine_ms.push_back(eng);
      r.added_ms.push_back(total - eng);
    }
    for (const auto& s : subs) r.clients_ok = r.clients_ok && !s->failed;
  }
  r.measured = r.end_to_end_ms.size();
  perception->close();
  for (auto& s : subs) s->close();
  work.reset();
  ioc.stop();
  io.join();
  server.stop();
  return r;
}

}  // namespace

bool runServeBench(const BuiltScene& scene, const EngineOptions& engine_options, unsigned seed, int updates,
                   std::ostream& md) {
  std::cout << "live host (vantage serve over loopback), medium scene, one object moves per update\n";
  const RunResult r = run(scene, engine_options, seed, 20, 30.0, updates);
  const double target = 1.0 + 0.1 * pct(r.engine_ms, 0.99);
  const bool met = pct(r.added_ms, 0.99) < target;
  std::cout << "  30 Hz, 20 subscribers: " << r.measured << " updates with a delta of " << r.sent
            << " sent; update -> delta at every subscriber p50 / p99 " << fmt(pct(r.end_to_end_ms, 0.5), 2) << " / "
            << fmt(pct(r.end_to_end_ms, 0.99), 2) << " ms; engine p50 / p99 " << fmt(pct(r.engine_ms, 0.5), 2) << " / "
            << fmt(pct(r.engine_ms, 0.99), 2) << " ms; network adds p50 / p99 " << fmt(pct(r.added_ms, 0.5), 2) << " / "
            << fmt(pct(r.added_ms, 0.99), 2) << " ms\n";
  std::cout << "  target: the network adds under 1 ms + 10% of the engine's p99 (" << fmt(target, 2) << " ms) at p99: "
            << (met ? "met" : "MISSED") << "\n";
  md << "| run | updates with a delta | update to delta at every subscriber p50 / p99 (ms) | engine p50 / p99 (ms) | network adds p50 / p99 (ms) | target at p99 |\n"
     << "| --- | --- | --- | --- | --- | --- |\n"
     << "| 30 Hz, 20 subscribers | " << r.measured << " of " << r.sent << " | " << fmt(pct(r.end_to_end_ms, 0.5), 2) << " / "
     << fmt(pct(r.end_to_end_ms, 0.99), 2) << " | " << fmt(pct(r.engine_ms, 0.5), 2) << " / " << fmt(pct(r.engine_ms, 0.99), 2)
     << " | " << fmt(pct(r.added_ms, 0.5), 2) << " / " << fmt(pct(r.added_ms, 0.99), 2) << " | < " << fmt(target, 2) << ": "
     << (met ? "met" : "missed") << " |\n\n";

  // The highest rate held with 100 subscribers: the sender keeps its schedule (within 5%),
  // every subscriber gets every delta, and no backlog builds up: the median latency of the
  // last third of the run stays within twice that of the first third plus 5 ms (a rate the
  // host cannot follow makes latency grow without bound; one late update does not), and the
  // median stays under 20 ms (a queue that holds steady but long is not keeping up either).
  md << "| rate asked (Hz) | achieved (Hz) | update to delta at all 100 p50 / p99 (ms) | engine p50 (ms) | held |\n"
     << "| --- | --- | --- | --- | --- |\n";
  double held = 0;
  for (double hz : {30.0, 60.0, 90.0, 120.0, 150.0, 180.0, 240.0, 300.0}) {
    const RunResult h = run(scene, engine_options, seed + 1, 100, hz, std::max(150, static_cast<int>(hz * 3)));
    const std::size_t third = h.end_to_end_ms.size() / 3;
    const std::vector<double> early(h.end_to_end_ms.begin(), h.end_to_end_ms.begin() + third);
    const std::vector<double> late(h.end_to_end_ms.end() - third, h.end_to_end_ms.end());
    const bool ok = h.clients_ok && third > 0 && h.achieved_hz >= 0.95 * hz && pct(late, 0.5) < 2 * pct(early, 0.5) + 5.0 &&
                    pct(h.end_to_end_ms, 0.5) < 20.0;
    std::cout << "  " << fmt(hz, 0) << " Hz asked, 100 subscribers: achieved " << fmt(h.achieved_hz, 1)
              << " Hz; update -> delta at all p50 / p99 " << fmt(pct(h.end_to_end_ms, 0.5), 2) << " / "
              << fmt(pct(h.end_to_end_ms, 0.99), 2) << " ms; engine p50 " << fmt(pct(h.engine_ms, 0.5), 2) << " ms; "
              << (ok ? "held" : "not held") << "\n";
    md << "| " << fmt(hz, 0) << " | " << fmt(h.achieved_hz, 1) << " | " << fmt(pct(h.end_to_end_ms, 0.5), 2) << " / "
       << fmt(pct(h.end_to_end_ms, 0.99), 2) << " | " << fmt(pct(h.engine_ms, 0.5), 2) << " | " << (ok ? "yes" : "no") << " |\n";
    if (!ok) break;
    held = hz;
  }
  std::cout << "  highest rate held with 100 subscribers: " << fmt(held, 0) << " Hz\n";
  md << "\nHighest rate held with 100 subscribers: " << fmt(held, 0) << " Hz.\n";
  return r.clients_ok;
}

}  // namespace vantage::bench

#include "server.hpp"

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <future>
#include <random>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "foxglove_scene.hpp"
#include "foxglove_schemas.hpp"
#include "vantage/bounds.hpp"
#include "vantage/host/replay.hpp"
#include "vantage/scenario.hpp"
#include "vantage/sdk/version.hpp"

namespace vantage::serve {
namespace {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

constexpr const char* kVantageProtocol = "vantage.v1";
constexpr const char* kFoxgloveProtocol = "foxglove.websocket.v1";

enum class Protocol { Vantage, Foxglove };

/// One frame to send: text, or binary as a small header followed by a shared payload (the
/// same payload goes to every subscriber).
struct Outgoing {
  std::shared_ptr<const std::string> head;
  std::shared_ptr<const std::string> body;
  bool binary = false;
  std::size_t size() const { return (head ? head->size() : 0) + (body ? body->size() : 0); }
};

Outgoing text(std::string s) { return {nullptr, std::make_shared<const std::string>(std::move(s)), false}; }

bool isLoopback(const std::string& address) {
  boost::system::error_code ec;
  const auto a = net::ip::make_address(address, ec);
  return !ec && a.is_loopback();
}

// `a=1&b=2` of a request target, percent-decoded.
std::map<std::string, std::string> queryParameters(std::string_view target) {
  std::map<std::string, std::string> out;
  const auto q = target.find('?');
  if (q == std::string_view::npos) return out;
  std::string_view rest = target.substr(q + 1);
  auto decode = [](std::string_view s) {
    std::string r;
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
          std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
        r += static_cast<char>(std::stoi(std::string(s.substr(i + 1, 2)), nullptr, 16));
        i += 2;
      } else {
        r += s[i] == '+' ? ' ' : s[i];
      }
    }
    return r;
  };
  while (!rest.empty()) {
    const auto amp = rest.find('&');
    const std::string_view pair = rest.substr(0, amp);
    const auto eq = pair.find('=');
    out[decode(pair.substr(0, eq))] = eq == std::string_view::npos ? "" : decode(pair.substr(eq + 1));
    if (amp == std::string_view::npos) break;
    rest = rest.substr(amp + 1);
  }
  return out;
}

std::string_view pathOf(std::string_view target) { return target.substr(0, target.find('?')); }

// Digits only (no sign, no space, no "0x"), within 64 bits: std::stoull would take "-1" as 2^64-1.
std::optional<std::uint64_t> sequenceNumber(const std::string& text) {
  if (text.empty() || text.size() > 20 || !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return std::nullopt;
  std::uint64_t value = 0;
  for (char c : text) {
    const std::uint64_t digit = static_cast<std::uint64_t>(c - '0');
    if (value > (UINT64_MAX - digit) / 10) return std::nullopt;
    value = value * 10 + digit;
  }
  return value;
}

// Compares in time that depends on the lengths alone, never on where the first difference
// is: a client cannot find the token a byte at a time by timing refusals.
bool tokenMatches(const std::string& given, const std::string& token) {
  unsigned char differ = given.size() == token.size() ? 0 : 1;
  for (std::size_t i = 0; i < given.size(); ++i)
    differ |= static_cast<unsigned char>(given[i] ^ token[i % std::max<std::size_t>(1, token.size())]);
  return differ == 0 && !token.empty();
}

// The token a request carries: `Authorization: Bearer T` (the scheme in any case, RFC 7235)
// or `?token=T`.
template <class Request>
std::string givenToken(const Request& req, const std::map<std::string, std::string>& params) {
  const beast::string_view auth = req[http::field::authorization];
  if (auth.size() > 7 && beast::iequals(auth.substr(0, 7), "bearer ")) {
    beast::string_view t = auth.substr(7);
    while (!t.empty() && t.front() == ' ') t.remove_prefix(1);
    return std::string(t);
  }
  if (auto it = params.find("token"); it != params.end()) return it->second;
  return "";
}

std::string contentType(const std::filesystem::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  return "application/octet-stream";
}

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

class Session;

struct Server::Impl : std::enable_shared_from_this<Server::Impl> {
  ServeOptions options;
  EngineOptions engine_options;
  std::function<void(const std::string&)> log;

  // Network side.
  net::io_context net_context{1};
  std::optional<tcp::acceptor> acceptor;
  std::atomic<std::uint16_t> bound_port{0};
  std::atomic<std::size_t> live_clients{0};
  std::atomic<bool> stopping{false};
  std::atomic<std::size_t> inbound_total{0};  // bytes read from every client, not yet handled
  std::thread net_thread;

  // The engine's own thread: everything below is touched there only.
  net::io_context engine_context{1};
  std::optional<net::executor_work_guard<net::io_context::executor_type>> engine_work;
  std::thread engine_thread;
  std::size_t failures_logged = 0;  // engine->failures() already in the log
  // Logs the relations' failures since the last call (a stopped relation among them).
  void logFailures() {
    const auto& failures = engine->failures();
    for (; failures_logged < failures.size(); ++failures_logged) {
      const auto& f = failures[failures_logged];
      log("relation " + f.relation + "(" + f.subject + ", " + f.object + ") failed: " + f.message);
    }
  }
  std::unique_ptr<ScenarioReplay> replay;
  std::unique_ptr<Engine> own_engine;
  Engine* engine = nullptr;
  std::size_t next_step = 0;
  std::optional<net::steady_timer> replay_timer;
  std::optional<net::steady_timer> measurement_timer;  // armed for the next feed due
  bool measurement_timer_armed = false;
  // Sends each measurement feed that is due and whose answers' measurements changed; arms the
  // timer for those that changed but are not due yet.
  void flushMeasurements();
  std::chrono::steady_clock::time_point replay_start;

  struct Client {
    std::weak_ptr<Session> session;
    Protocol protocol = Protocol::Vantage;
    std::uint64_t first_live = 1;                  // the first seq sent to it live
    std::map<int, int> queries;                    // vantage: our subscription id -> engine's
    std::map<int, std::string> query_models;       // vantage: our subscription id -> its model ("" any)
    int next_query = 1;
    std::map<std::uint32_t, std::uint32_t> channels;  // foxglove: subscription id -> channel id
    // vantage: subscriptions that asked for their answers' latest measurements, at most every
    // `every` seconds (wall clock).
    struct MeasurementFeed {
      Query query;
      std::string model;
      std::chrono::steady_clock::duration every{};
      std::chrono::steady_clock::time_point last_sent{};
      std::uint64_t seen_update = 0;  // the engine's update count when last looked at
      std::string last_answers;       // as last sent
    };
    std::map<int, MeasurementFeed> feeds;
  };
  std::map<std::uint64_t, Client> clients;
  std::uint64_t next_client = 1;

  struct RingEntry {
    std::uint64_t seq, prev;
    std::shared_ptr<const std::string> message;
  };
  std::deque<RingEntry> ring;
  std::uint64_t last_delta = 0;  // seq of the last delta published
  std::chrono::steady_clock::time_point last_update_clock = std::chrono::steady_clock::now();
  std::optional<std::chrono::steady_clock::time_point> last_client_update;  // of this run
  std::string server_id;

  FoxgloveScene fox_scene;
  std::map<std::string, std::uint32_t> fact_channels;  // model -> channel id, never reused
  std::set<std::string> advertised_models;
  std::uint32_t next_channel = 3;  // 1 /scene, 2 /tf
  std::set<std::string> models_changed;  // by the update being published

  // Read from other threads.
  mutable std::mutex stats_mutex;
  ServerStats stats;
  std::vector<double> engine_seconds;

  std::mutex stop_mutex;
  std::condition_variable stopped_cv;
  bool stopped = false;
  // Started by the first signal, joined by stop(): a detached thread could outlive main and
  // destroy the server during static destruction.
  std::thread grace_thread;
  std::optional<net::signal_set> signals;

  void build();
  void accept();
  void runEngineStartup();
  // What the journal restored of the scene at start (null: nothing), for /health and welcome.
  Json sceneRestoredJson() const;
  void scheduleReplay();

  // Engine-thread handlers.
  void attach(std::uint64_t id, const std::shared_ptr<Session>& session, Protocol protocol,
              std::optional<std::uint64_t> resume_from);
  void detach(std::uint64_t id);
  void onMessage(std::uint64_t id, const std::string& data, bool binary);
  void onVantage(std::uint64_t id, Client& client, const std::string& data);
  void onFoxglove(std::uint64_t id, Client& client, const std::string& data);
  void onUpdate(const FactUpdate& update);
  void afterEngineWork();
  void publishScene();
  bool channelHasSubscribers(std::uint32_t channel) const;
  void advertiseModels();
  void sendTo(Client& client, Outgoing message);
  void sendChannel(std::uint32_t channel, const std::string& payload, double time);
  void sendError(Client& client, const Json& id, const std::string& code, const std::string& message,
                 const std::string& field = "");
  void resume(Client& client, std::uint64_t from, const Json& request_id);
  Json snapshotJson(const std::string& model) const;
  Json channelList() const;
  std::string health(bool with_paths) const;
  double sceneClock() const;
  // Scene time beyond which a value is taken for nanoseconds sent as seconds: 1e12 s.
  static constexpr double kNanosecondLike = 1e12;
  // Each perception source's clock (`source` in an update, else its connection): its own
  // stamps only go forward and jump at most --max-clock-jump beyond the time elapsed, and a
  // clock that disagrees with the scene's at a source's first update is offset onto it.
  struct SourceClock {
    double last = 0.0;    // its latest stamp
    double offset = 0.0;  // scene time = stamp + offset (at least the scene's latest time)
    std::chrono::steady_clock::time_point at;
  };
  std::map<std::string, SourceClock> source_clocks;
  static constexpr std::size_t kMaxSources = 1024;
  static constexpr double kMinMeasurementPeriod = 0.05;  // seconds between two measurement messages
  // The scene time of an update stamped @p stamp by @p source, and that source's clock after
  // it in @p next; throws UpdateError on @p field for a stamp the source's clock refuses.
  double sceneTimeOf(const std::string& source, double stamp, const std::string& field, SourceClock& next) const;
  void onSignal(boost::system::error_code ec, int signal);

  std::atomic<std::uint64_t> session_ids{1};
  std::uint64_t next_session_id() { return session_ids++; }
  std::mutex sessions_mutex;
  std::vector<std::weak_ptr<Session>> sessions;  // every connection, for a forced close
  bool stop_requested = false;
  void count(std::uint64_t ServerStats::*field, std::int64_t delta = 1) {
    std::lock_guard<std::mutex> lock(stats_mutex);
    stats.*field += delta;
  }
};

// One connection: an HTTP request, then maybe a WebSocket. Lives on its strand.
class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, std::shared_ptr<Server::Impl> server)
      : stream_(std::move(socket)), server_(std::move(server)) {
    beast::error_code ec;
    const auto ep = stream_.socket().remote_endpoint(ec);
    peer_ = ec ? std::string("?") : ep.address().to_string() + ":" + std::to_string(ep.port());
  }

  // Any thread: drops the connection at once (the server is going down).
  void forceClose() {
    auto executor = ws_ ? ws_->get_executor() : stream_.get_executor();
    net::post(executor, [self = shared_from_this()] {
      beast::error_code ignored;
      if (self->ws_) beast::get_lowest_layer(*self->ws_).socket().close(ignored);
      else self->stream_.socket().close(ignored);
    });
  }

  void run() {
    net::dispatch(stream_.get_executor(), [self = shared_from_this()] { self->readRequest(); });
  }

  // Any thread: queues a frame; a client whose queue overflows is dropped.
  void send(Outgoing message) {
    net::post(ws_->get_executor(), [self = shared_from_this(), message = std::move(message)]() mutable {
      self->enqueue(std::move(message));
    });
  }

  // Any thread: sends what is queued, then closes with @p code and @p reason.
  void close(websocket::close_code code, std::string reason) {
    net::post(ws_->get_executor(), [self = shared_from_this(), code, reason = std::move(reason)] {
      if (self->closing_) return;
      self->closing_ = true;
      self->close_reason_ = websocket::close_reason(code, reason);
      if (!self->writing_) self->doClose();
    });
  }

  std::uint64_t id() const { return id_; }

 private:
  void readRequest() {
    parser_.emplace();
    parser_->body_limit(64 * 1024);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, *parser_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return;  // the client went away or sent garbage: nothing to answer
      self->onRequest(self->parser_->release());
    });
  }

  void respond(http::status status, std::string body, const std::string& type, bool keep_alive) {
    auto res = std::make_shared<http::response<http::string_body>>(status, 11);
    res->set(http::field::server, "vantage/" VANTAGE_VERSION_STRING);
    res->set(http::field::content_type, type);
    res->set(http::field::cache_control, "no-store");
    res->keep_alive(keep_alive);
    res->body() = std::move(body);
    res->prepare_payload();
    http::async_write(stream_, *res, [self = shared_from_this(), res, keep_alive](beast::error_code ec, std::size_t) {
      self->afterResponse(ec, keep_alive);
    });
  }

  void onRequest(http::request<http::string_body> req) {
    auto& server = *server_;
    const std::string target(req.target());
    const auto params = queryParameters(target);
    if (websocket::is_upgrade(req)) return upgrade(std::move(req), params);
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return respond(http::status::method_not_allowed, "only GET\n", "text/plain", false);
    const std::string path(pathOf(target));
    if (path == "/health") {
      // Paths on the server's disk only to a client that gave the server's token.
      const bool trusted = !server.options.token.empty() && tokenMatches(givenToken(req, params), server.options.token);
      // The engine's state is read on its thread; the answer comes back here.
      net::post(server.engine_context, [self = shared_from_this(), keep = req.keep_alive(), trusted] {
        std::string body = self->server_->health(trusted);
        net::post(self->stream_.get_executor(), [self, body = std::move(body), keep]() mutable {
          self->respond(http::status::ok, std::move(body), "application/json", keep);
        });
      });
      return;
    }
    if (!server.options.web_root.empty()) {
      namespace fs = std::filesystem;
      std::string rel = path == "/" ? "index.html" : path.substr(1);
      // A path the file system refuses (a name too long, say) is simply not found.
      std::error_code ec;
      const fs::path root = fs::weakly_canonical(server.options.web_root, ec);
      const fs::path file = ec ? fs::path() : fs::weakly_canonical(root / rel, ec);
      const auto [r, f] = std::mismatch(root.begin(), root.end(), file.begin(), file.end());
      if (!ec && !file.empty() && r == root.end() && fs::is_regular_file(file, ec)) return sendFile(file, req);
    }
    respond(http::status::not_found, "not found: " + path + "\n", "text/plain", req.keep_alive());
  }

  // A static file, read in chunks as the client takes them (Beast's file body): a large file
  // never holds the network thread, and one over the limit is refused.
  void sendFile(const std::filesystem::path& file, const http::request<http::string_body>& req) {
    const bool keep = req.keep_alive();
    http::file_body::value_type body;
    beast::error_code ec;
    body.open(file.c_str(), beast::file_mode::scan, ec);
    if (ec) return respond(http::status::not_found, "not found\n", "text/plain", keep);
    if (body.size() > server_->options.max_static_file_bytes)
      return respond(http::status::payload_too_large,
                     "this file is larger than the server sends (" +
                         std::to_string(server_->options.max_static_file_bytes >> 20) + " MiB)\n",
                     "text/plain", keep);
    auto headers = [&](auto& res) {
      res.set(http::field::server, "vantage/" VANTAGE_VERSION_STRING);
      res.set(http::field::content_type, contentType(file));
      res.set(http::field::cache_control, "no-store");
      res.keep_alive(keep);
    };
    if (req.method() == http::verb::head) {
      auto head = std::make_shared<http::response<http::empty_body>>(http::status::ok, 11);
      headers(*head);
      head->content_length(body.size());
      return http::async_write(stream_, *head, [self = shared_from_this(), head, keep](beast::error_code e, std::size_t) {
        self->afterResponse(e, keep);
      });
    }
    auto res = std::make_shared<http::response<http::file_body>>(http::status::ok, 11);
    headers(*res);
    res->body() = std::move(body);
    res->prepare_payload();
    // A slow reader gets the file's time to read it, not forever.
    stream_.expires_after(std::chrono::seconds(300));
    http::async_write(stream_, *res, [self = shared_from_this(), res, keep](beast::error_code e, std::size_t) {
      self->afterResponse(e, keep);
    });
  }

  void afterResponse(beast::error_code ec, bool keep_alive) {
    if (ec || !keep_alive) {
      beast::error_code ignored;
      stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
      return;
    }
    readRequest();
  }

  void refuse(http::status status, const std::string& why) {
    server_->count(&ServerStats::rejected);
    server_->log("refused a connection from " + peer() + ": " + why);
    respond(status, why + "\n", "text/plain", false);
  }

  const std::string& peer() const { return peer_; }

  void upgrade(http::request<http::string_body> req, const std::map<std::string, std::string>& params) {
    auto& server = *server_;
    if (!server.options.token.empty()) {
      const std::string given = givenToken(req, params);
      if (!tokenMatches(given, server.options.token))
        return refuse(http::status::unauthorized, given.empty() ? "a token is required" : "wrong token");
    }
    // The subprotocol picks the protocol; without one, vantage.v1.
    std::optional<Protocol> protocol;
    std::string chosen;
    const std::string offered(req[http::field::sec_websocket_protocol]);
    if (offered.empty()) {
      protocol = Protocol::Vantage;
    } else {
      std::stringstream list(offered);
      for (std::string p; std::getline(list, p, ',');) {
        p.erase(0, p.find_first_not_of(' '));
        p.erase(p.find_last_not_of(' ') + 1);
        if (p == kVantageProtocol || p == kFoxgloveProtocol) {
          protocol = p == kVantageProtocol ? Protocol::Vantage : Protocol::Foxglove;
          chosen = p;
          break;
        }
      }
      if (!protocol)
        return refuse(http::status::bad_request, "no supported subprotocol in '" + offered + "' (supported: " +
                                                     kVantageProtocol + ", " + kFoxgloveProtocol + ")");
    }
    std::optional<std::uint64_t> resume_from;
    if (auto it = params.find("resume_from"); it != params.end()) {
      resume_from = sequenceNumber(it->second);
      if (!resume_from)
        return refuse(http::status::bad_request, "resume_from must be a sequence number (digits, at most 2^64-1)");
    }
    protocol_ = *protocol;
    ws_.emplace(std::move(stream_));
    ws_->read_message_max(server.options.max_message_bytes);
    beast::get_lowest_layer(*ws_).expires_never();
    ws_->set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_->set_option(websocket::stream_base::decorator([chosen](websocket::response_type& res) {
      res.set(http::field::server, "vantage/" VANTAGE_VERSION_STRING);
      if (!chosen.empty()) res.set(http::field::sec_websocket_protocol, chosen);
    }));
    const bool admitted = ++server.live_clients <= server.options.max_clients && !server.stopping;
    ws_->async_accept(req, [self = shared_from_this(), admitted, resume_from](beast::error_code ec) {
      if (ec) {
        --self->server_->live_clients;
        return;
      }
      self->accepted_ = true;
      if (!admitted) {
        self->server_->count(&ServerStats::rejected);
        self->server_->log("refused " + self->peer() + ": too many clients (" +
                           std::to_string(self->server_->options.max_clients) + ")");
        Json error{{"op", "error"}, {"code", "too_many_clients"},
                   {"message", "the server has its maximum of " + std::to_string(self->server_->options.max_clients) +
                                   " clients; try again later"}};
        if (self->protocol_ == Protocol::Foxglove)
          error = Json{{"op", "status"}, {"level", 2}, {"message", error["message"]}};
        self->enqueue(text(error.dump()));
        self->closing_ = true;
        self->close_reason_ = websocket::close_reason(websocket::close_code::try_again_later, "too many clients");
        self->counted_ = false;
        --self->server_->live_clients;
        return;
      }
      self->counted_ = true;
      self->server_->count(&ServerStats::connections);
      self->server_->count(&ServerStats::clients);
      self->id_ = self->server_->next_session_id();
      net::post(self->server_->engine_context, [self, resume_from] {
        self->server_->attach(self->id_, self, self->protocol_, resume_from);
      });
      self->read();
    });
  }

  void read() {
    ws_->async_read(in_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return self->ended(ec);
      std::string data = beast::buffers_to_string(self->in_.data());
      self->in_.consume(self->in_.size());
      const bool binary = !self->ws_->got_text();
      if (binary && self->protocol_ == Protocol::Vantage) {
        // Text frames only: a binary frame means the peer speaks something else.
        self->close(websocket::close_code::unknown_data, "vantage.v1 takes JSON text frames only");
        return self->read();
      }
      const std::size_t bytes = data.size() + kMessageOverhead;
      self->inbound_bytes_ += bytes;
      ++self->inbound_messages_;
      self->server_->inbound_total += bytes;
      net::post(self->server_->engine_context, [self, data = std::move(data), binary, bytes] {
        self->server_->onMessage(self->id_, data, binary);
        self->server_->inbound_total -= bytes;
        net::post(self->ws_->get_executor(), [self, bytes] { self->handled(bytes); });
      });
      if (self->inboundFull()) return self->pause();
      self->read();
    });
  }

  // What one queued message costs beyond its bytes (its handler, its copy): an empty
  // message still counts.
  static constexpr std::size_t kMessageOverhead = 256;
  static constexpr std::size_t kMaxInboundMessages = 1024;

  bool inboundFull() const {
    return inbound_bytes_ > server_->options.inbound_queue_bytes || inbound_messages_ > kMaxInboundMessages ||
           server_->inbound_total > server_->options.inbound_total_bytes;
  }

  // Stops reading from this client until the engine has handled what it sent: TCP's own flow
  // control then holds the client back.
  void pause() {
    paused_ = true;
    server_->count(&ServerStats::throttled);
    if (throttle_told_) return;
    throttle_told_ = true;
    const std::string why = "the server reads no more from this client until it has handled the " +
                            std::to_string(inbound_messages_) + " message(s) it sent (" + std::to_string(inbound_bytes_) +
                            " bytes) waiting for the engine";
    Json w = protocol_ == Protocol::Foxglove ? Json{{"op", "status"}, {"level", 1}, {"message", why}, {"id", "throttled"}}
                                             : Json{{"op", "status"}, {"level", "warning"}, {"code", "throttled"}, {"message", why}};
    enqueue(text(w.dump()));
  }

  // On the session's strand, after the engine handled a message of @p bytes.
  void handled(std::size_t bytes) {
    inbound_bytes_ -= bytes;
    --inbound_messages_;
    resumeIfRoom();
  }

  void resumeIfRoom() {
    if (!paused_ || ended_) return;
    if (!inboundFull()) {
      paused_ = false;
      return read();
    }
    if (inbound_messages_ == 0) {
      // Held back by the other clients' queued messages alone: look again shortly.
      retry_.emplace(ws_->get_executor());
      retry_->expires_after(std::chrono::milliseconds(20));
      retry_->async_wait([self = shared_from_this()](beast::error_code ec) {
        if (!ec) self->resumeIfRoom();
      });
    }
  }

  void ended(beast::error_code ec) {
    if (ended_) return;
    ended_ = true;
    if (ec == websocket::error::message_too_big)
      server_->log("closed " + peer() + ": a frame over " + std::to_string(server_->options.max_message_bytes) + " bytes");
    if (counted_) {
      --server_->live_clients;
      server_->count(&ServerStats::clients, -1);
      net::post(server_->engine_context, [server = server_, id = id_] { server->detach(id); });
    }
    queue_.clear();
    queued_bytes_ = 0;
  }

  void enqueue(Outgoing message) {
    if (ended_ || close_sent_) return;
    queued_bytes_ += message.size();
    queue_.push_back(std::move(message));
    const std::size_t limit = server_->options.send_queue_bytes;
    if (queued_bytes_ > limit) {
      server_->count(&ServerStats::slow_disconnects);
      server_->log("disconnected " + peer() + ": its send queue holds " + std::to_string(queued_bytes_) +
                   " bytes, over the limit of " + std::to_string(limit));
      queue_.clear();
      queued_bytes_ = 0;
      beast::error_code ignored;
      beast::get_lowest_layer(*ws_).socket().close(ignored);
      ended(websocket::error::closed);
      return;
    }
    if (queued_bytes_ > limit / 2 && !warned_) {
      warned_ = true;
      server_->count(&ServerStats::slow_warnings);
      const std::string why = "this client reads too slowly: " + std::to_string(queued_bytes_) +
                              " bytes wait to be sent; at " + std::to_string(limit) + " it is disconnected";
      Json w = protocol_ == Protocol::Foxglove ? Json{{"op", "status"}, {"level", 1}, {"message", why}, {"id", "slow"}}
                                               : Json{{"op", "status"}, {"level", "warning"}, {"code", "slow_client"},
                                                      {"message", why}};
      Outgoing warning = text(w.dump());
      queued_bytes_ += warning.size();
      // Next after the frame being written, so that it arrives as soon as anything does.
      queue_.insert(queue_.begin() + (writing_ ? 1 : 0), std::move(warning));
    }
    if (!writing_) write();
  }

  void write() {
    if (queue_.empty()) {
      writing_ = false;
      if (closing_) doClose();
      return;
    }
    writing_ = true;
    const Outgoing& m = queue_.front();
    ws_->binary(m.binary);
    std::array<net::const_buffer, 2> buffers{
        m.head ? net::buffer(*m.head) : net::const_buffer(), m.body ? net::buffer(*m.body) : net::const_buffer()};
    ws_->async_write(buffers, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        self->writing_ = false;
        return self->ended(ec);
      }
      if (!self->queue_.empty()) {
        self->queued_bytes_ -= self->queue_.front().size();
        self->queue_.pop_front();
      }
      if (self->queued_bytes_ < self->server_->options.send_queue_bytes / 4) self->warned_ = false;
      self->write();
    });
  }

  void doClose() {
    if (ended_ || close_sent_ || !accepted_) return;
    close_sent_ = true;
    ws_->async_close(close_reason_, [self = shared_from_this()](beast::error_code) {
      // The read loop ends with the peer's answer (or the timeout).
    });
  }

  beast::tcp_stream stream_;
  std::optional<websocket::stream<beast::tcp_stream>> ws_;
  std::shared_ptr<Server::Impl> server_;
  beast::flat_buffer buffer_;
  beast::flat_buffer in_;
  std::optional<http::request_parser<http::string_body>> parser_;
  Protocol protocol_ = Protocol::Vantage;
  std::uint64_t id_ = 0;
  std::deque<Outgoing> queue_;
  std::size_t queued_bytes_ = 0;
  bool writing_ = false, warned_ = false, closing_ = false, close_sent_ = false, ended_ = false;
  bool accepted_ = false, counted_ = false;
  std::size_t inbound_bytes_ = 0, inbound_messages_ = 0;  // read, not yet handled by the engine
  bool paused_ = false, throttle_told_ = false;
  std::optional<net::steady_timer> retry_;
  std::string peer_;
  websocket::close_reason close_reason_;

  friend struct Server::Impl;
};

// ---------------------------------------------------------------------------------------
// The engine's side.

void Server::Impl::build() {
  // Both threads log: one line at a time, whatever the sink.
  auto sink = options.log ? options.log : [](const std::string& line) { std::cerr << "vantage serve: " << line << std::endl; };
  log = [sink, mutex = std::make_shared<std::mutex>()](const std::string& line) {
    std::lock_guard<std::mutex> lock(*mutex);
    sink(line);
  };
  boost::system::error_code ec;
  net::ip::make_address(options.bind, ec);
  if (ec) throw std::invalid_argument("--bind " + options.bind + ": not an IP address");
  if (!isLoopback(options.bind) && options.token.empty())
    throw std::invalid_argument("refusing to listen on " + options.bind +
                                " without a token: give --token or VANTAGE_TOKEN (loopback addresses need none)");
  if (!(options.rate > 0) || !std::isfinite(options.rate)) throw std::invalid_argument("--rate must be a positive number");
  if (options.max_clients == 0) throw std::invalid_argument("--max-clients must be at least 1");
  engine_options.journal_path = options.journal;
  engine_options.resume = EngineOptions::Resume::Continue;
  // The watchdog's thread reports a hang while the engine's thread is inside the plugin.
  if (!engine_options.on_hang) engine_options.on_hang = [log = log](const std::string& line) { log("relation hangs: " + line); };
  if (!options.scenario.empty()) {
    Scenario scenario = loadScenario(options.scenario);
    if (options.base_dir == ".") options.base_dir = std::filesystem::path(scenario.file).parent_path().string();
    replay = std::make_unique<ScenarioReplay>(std::move(scenario), engine_options);
    engine = &replay->engine();
  } else {
    const Deployment d = options.deployment.empty() ? Deployment{} : loadDeployment(options.deployment);
    own_engine = std::make_unique<Engine>(d, engine_options);
    engine = own_engine.get();
  }
  for (const auto& p : engine->loadReport().problems)
    log("plugin " + p.library + ": " + toString(p.failure) + ": " + p.reason);
  for (const auto& n : engine->notices()) log(n);
  if (const Journal* j = engine->journal()) {
    last_delta = j->lastChangeBeforeMemory();
    for (const auto& u : j->updates())
      if (!u.changes.empty()) last_delta = u.number;
    if (j->lastUpdate() > 0)
      log("journal " + j->path() + ": recovered " + std::to_string(j->lastUpdate()) + " update(s); deltas resume after seq " +
          std::to_string(last_delta));
    if (const auto& r = engine->restoredScene())
      log("journal " + j->path() + ": scene restored through update " + std::to_string(r->through) + ": " +
          std::to_string(r->entities) + " entities from " + std::to_string(r->steps) + " perception step(s), " +
          std::to_string(r->beliefs) + " belief(s)");
  }
  engine->subscribeUpdates([this](const FactUpdate& u) { onUpdate(u); });
  std::random_device rd;
  char id[17];
  std::snprintf(id, sizeof id, "%08x%08x", rd(), rd());
  server_id = id;
}

void Server::Impl::accept() {
  acceptor->async_accept(net::make_strand(net_context), [self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
    if (self->stopping) return;
    if (!ec) {
      beast::error_code ignored;
      if (self->options.socket_send_buffer > 0)
        socket.set_option(net::socket_base::send_buffer_size(static_cast<int>(self->options.socket_send_buffer)), ignored);
      socket.set_option(tcp::no_delay(true), ignored);  // deltas are small and wanted now
      auto session = std::make_shared<Session>(std::move(socket), self);
      {
        std::lock_guard<std::mutex> lock(self->sessions_mutex);
        std::erase_if(self->sessions, [](const std::weak_ptr<Session>& w) { return w.expired(); });
        self->sessions.push_back(session);
      }
      session->run();
    }
    self->accept();
  });
}

void Server::Impl::runEngineStartup() {
  if (engine->restoredScene()) {
    // The journal's scene is the scenario's and what came after it: its steps do not run
    // again. The restored facts are those of the restored scene; the next update goes on
    // from both, as if the host had never stopped.
    if (replay) {
      log("scenario " + options.scenario + ": not replayed, the journal's scene continues it");
      next_step = replay->size();
    }
    return;
  }
  if (replay) {
    try {
      replay->run(0);
    } catch (const std::exception& e) {
      log(std::string("scenario step 1: ") + e.what());
    }
    next_step = 1;
    afterEngineWork();
    if (options.replay) {
      replay_start = std::chrono::steady_clock::now();
      replay_timer.emplace(engine_context);
      scheduleReplay();
    }
  }
}

void Server::Impl::scheduleReplay() {
  if (next_step >= replay->size()) {
    log("replay of " + options.scenario + " finished; serving on");
    return;
  }
  const auto& steps = replay->steps();
  const double delay = (steps[next_step].at - steps[0].at) / options.rate;
  replay_timer->expires_at(replay_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                              std::chrono::duration<double>(std::max(0.0, delay))));
  replay_timer->async_wait([this](beast::error_code ec) {
    if (ec || stopping) return;
    try {
      replay->run(next_step);
    } catch (const std::exception& e) {
      log("scenario step " + std::to_string(next_step + 1) + ": " + e.what());
    }
    ++next_step;
    afterEngineWork();
    scheduleReplay();
  });
}

double Server::Impl::sceneTimeOf(const std::string& source, double stamp, const std::string& field,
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
  const double scene = engine->lastTime();
  if (auto it = source_clocks.find(source); it != source_clocks.end()) {
    const SourceClock& c = it->second;
    if (stamp < c.last) {
      std::snprintf(buf, sizeof buf, "time %.9g is before %s's last (%.9g): a source's time only goes forward", stamp,
                    source.c_str(), c.last);
      throw UpdateError(field, buf);
    }
    // Against this source's last update, allowing for the wall-clock time since: a source that
    // paused goes on with its own clock.
    const double elapsed = std::chrono::duration<double>(now - c.at).count();
    if (stamp > c.last + options.max_clock_jump_seconds + elapsed) {
      std::snprintf(buf, sizeof buf,
                    "time %.9g jumps %.9g s ahead of %s's last (%.9g), %.3g s ago; at most %g s more than the time "
                    "elapsed (--max-clock-jump)",
                    stamp, stamp - c.last, source.c_str(), c.last, elapsed, options.max_clock_jump_seconds);
      throw UpdateError(field, buf);
    }
    next = {stamp, c.offset, now};
    return std::max(scene, stamp + c.offset);
  }
  if (source_clocks.size() >= kMaxSources) {
    std::snprintf(buf, sizeof buf, "more than %zu clock sources: name fewer (`source`)", kMaxSources);
    throw UpdateError("source", buf);
  }
  // A new source: on the scene's clock when its stamp is near the scene's time (within the
  // jump bound and the time elapsed since the last update), else offset onto the scene's
  // time. The first source after a start takes the scene's clock from a recovered journal,
  // or sets it when ahead of it.
  double offset = 0.0;
  if (last_client_update) {
    const double elapsed = std::chrono::duration<double>(now - *last_client_update).count();
    if (std::abs(stamp - scene) > options.max_clock_jump_seconds + elapsed) offset = scene - stamp;
  } else if (stamp < scene) {
    offset = scene - stamp;
  }
  next = {stamp, offset, now};
  return std::max(scene, stamp + offset);
}

double Server::Impl::sceneClock() const {
  const double since = std::chrono::duration<double>(std::chrono::steady_clock::now() - last_update_clock).count();
  return engine->lastTime() + since;
}

void Server::Impl::sendTo(Client& client, Outgoing message) {
  if (auto session = client.session.lock()) session->send(std::move(message));
}

void Server::Impl::sendError(Client& client, const Json& id, const std::string& code, const std::string& message,
                             const std::string& field) {
  Json e{{"op", "error"}};
  if (!id.is_null()) e["id"] = id;
  e["code"] = code;
  if (!field.empty()) e["field"] = field;
  e["message"] = message;
  sendTo(client, text(e.dump()));
}

Json Server::Impl::channelList() const {
  Json channels = Json::array();
  channels.push_back({{"id", 1}, {"topic", "/scene"}, {"encoding", "json"}, {"schemaName", "foxglove.SceneUpdate"},
                      {"schema", foxgloveSchema("SceneUpdate")}, {"schemaEncoding", "jsonschema"}});
  channels.push_back({{"id", 2}, {"topic", "/tf"}, {"encoding", "json"}, {"schemaName", "foxglove.FrameTransforms"},
                      {"schema", foxgloveSchema("FrameTransforms")}, {"schemaEncoding", "jsonschema"}});
  for (const auto& model : advertised_models)
    channels.push_back({{"id", fact_channels.at(model)}, {"topic", "/facts/" + model}, {"encoding", "json"},
                        {"schemaName", "vantage.Facts"}, {"schema", vantageSchema("facts-channel")},
                        {"schemaEncoding", "jsonschema"}});
  return channels;
}

Json Server::Impl::snapshotJson(const std::string& model) const {
  Json models = Json::object();
  for (const auto& m : engine->models()) {
    if (!model.empty() && m != model) continue;
    Json facts = Json::array();
    for (const auto& f : engine->facts(m)) facts.push_back(fact_json::fact(f));
    models[m] = std::move(facts);
  }
  return Json{{"op", "snapshot"}, {"seq", last_delta}, {"time", engine->lastTime()}, {"models", std::move(models)}};
}

std::string Server::Impl::health(bool with_paths) const {
  std::size_t vantage_clients = 0, foxglove_clients = 0;
  for (const auto& [id, c] : clients) (c.protocol == Protocol::Vantage ? vantage_clients : foxglove_clients)++;
  Json relations = Json::array();
  Json stopped = Json::object();
  for (const auto& r : engine->relations()) {
    relations.push_back(r.descriptor.name);
    if (!r.stopped.empty()) stopped[r.descriptor.name] = r.stopped;
  }
  Json j{{"status", stopping ? "stopping" : "ok"},
         {"version", VANTAGE_VERSION_STRING},
         {"server_id", server_id},
         {"seq", last_delta},
         {"updates", engine->updateCount()},
         {"time", engine->lastTime()},
         {"clients", {{"vantage", vantage_clients}, {"foxglove", foxglove_clients}}},
         {"entities", engine->sceneState().size()},
         {"models", engine->models()},
         {"relations", std::move(relations)},
         {"failures", engine->failures().size()},
         {"stopped", std::move(stopped)},
         {"journal", engine->journal() != nullptr},
         {"scene_restored", sceneRestoredJson()}};
  // Subscriptions to models that do not exist (yet): a name that never appears stays visible.
  Json waiting = Json::object();
  const auto models = engine->models();
  for (const auto& [id, c] : clients)
    for (const auto& [local, model] : c.query_models)
      if (!model.empty() && std::find(models.begin(), models.end(), model) == models.end())
        waiting[model] = waiting.value(model, 0) + 1;
  j["waiting_subscriptions"] = std::move(waiting);
  Json sources = Json::object();
  for (const auto& [name, c] : source_clocks) sources[name] = {{"last", c.last}, {"offset", c.offset}};
  j["clock_sources"] = std::move(sources);
  if (with_paths && engine->journal()) j["journal_path"] = engine->journal()->path();
  if (replay) {
    j["replay"] = {{"scenario", std::filesystem::path(options.scenario).filename().string()}, {"step", next_step},
                   {"steps", replay->size()}};
    if (with_paths) j["replay"]["scenario_path"] = options.scenario;
  }
  return j.dump();
}

Json Server::Impl::sceneRestoredJson() const {
  const auto& r = engine->restoredScene();
  if (!r) return nullptr;
  return {{"through_update", r->through}, {"steps", r->steps}, {"entities", r->entities}, {"beliefs", r->beliefs}};
}

void Server::Impl::attach(std::uint64_t id, const std::shared_ptr<Session>& session, Protocol protocol,
                          std::optional<std::uint64_t> resume_from) {
  Client& c = clients[id];
  c.session = session;
  c.protocol = protocol;
  c.first_live = engine->updateCount() + 1;
  if (protocol == Protocol::Vantage) {
    Json welcome{{"op", "welcome"}, {"protocol", kVantageProtocol}, {"server", "vantage"},
                 {"version", VANTAGE_VERSION_STRING}, {"server_id", server_id}, {"seq", last_delta},
                 {"time", engine->lastTime()}, {"models", engine->models()}, {"world_frame", options.frames.world},
                 {"journal", engine->journal() != nullptr}, {"scene_restored", sceneRestoredJson()}};
    sendTo(c, text(welcome.dump()));
    if (resume_from) resume(c, *resume_from, Json(nullptr));
    return;
  }
  Json info{{"op", "serverInfo"}, {"name", "vantage " VANTAGE_VERSION_STRING}, {"capabilities", Json::array()},
            {"supportedEncodings", Json::array({"json"})}, {"metadata", {{"server_id", server_id}}},
            {"sessionId", server_id}};
  sendTo(c, text(info.dump()));
  sendTo(c, text(Json{{"op", "advertise"}, {"channels", channelList()}}.dump()));
}

void Server::Impl::detach(std::uint64_t id) {
  auto it = clients.find(id);
  if (it == clients.end()) return;
  for (const auto& [local, engine_id] : it->second.queries) engine->unsubscribe(engine_id);
  clients.erase(it);
  source_clocks.erase("connection " + std::to_string(id));  // its own clock goes with it
}

void Server::Impl::resume(Client& client, std::uint64_t from, const Json& request_id) {
  const std::uint64_t upto = client.first_live - 1;  // later deltas reached it live
  std::vector<std::shared_ptr<const std::string>> replayed;
  std::string gap;
  auto mark = [](const std::string& message) {
    // `{"op":"facts",...` -> `{"op":"facts","replayed":true,...`
    static const std::string head = R"({"op":"facts",)";
    return std::make_shared<const std::string>(head + R"("replayed":true,)" + message.substr(head.size()));
  };
  if (from > engine->updateCount()) {
    gap = "seq " + std::to_string(from) + " is ahead of this server (at " + std::to_string(engine->updateCount()) +
          "): it restarted without a journal";
  } else if (from < upto) {
    // Updates no longer held (trimmed from memory, or folded into the journal's snapshot)
    // are missed only if one of them after `from` had changes.
    if (const Journal* j = engine->journal(); j && from + 1 < j->firstInMemory() && from < j->lastChangeBeforeMemory()) {
      gap = "deltas after seq " + std::to_string(from) + " up to " + std::to_string(j->firstInMemory() - 1) +
            " are no longer held in memory (history.keep_updates)";
    } else if (j) {
      std::uint64_t prev = j->lastChangeBeforeMemory();
      for (const auto& u : j->updates()) {
        if (u.changes.empty()) continue;
        if (u.number > from && u.number <= upto) replayed.push_back(mark(fact_json::delta(u, prev).dump()));
        prev = u.number;
      }
    } else {
      auto first = std::find_if(ring.begin(), ring.end(), [&](const RingEntry& e) { return e.seq > from; });
      const bool none_missed = first == ring.end() ? last_delta <= from : first->prev <= from;
      if (!none_missed) {
        gap = "deltas after seq " + std::to_string(from) + " up to " +
              std::to_string(first == ring.end() ? last_delta : first->prev) + " are no longer held (the ring keeps " +
              std::to_string(options.ring_size) + "; configure a journal to keep them all)";
      } else {
        for (auto it = first; it != ring.end() && it->seq <= upto; ++it) replayed.push_back(mark(*it->message));
      }
    }
  }
  if (!gap.empty()) {
    sendTo(client, text(Json{{"op", "gap"}, {"from", from}, {"to", last_delta}, {"message", gap}}.dump()));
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

void Server::Impl::onUpdate(const FactUpdate& u) {
  logFailures();  // an on-demand evaluation's, say
  // Published again after a restart: clients get it from the journal when they resume.
  if (u.replayed) return;
  count(&ServerStats::updates);
  last_update_clock = std::chrono::steady_clock::now();  // the scene clock runs on from here
  if (u.changes.empty()) return;
  auto message = std::make_shared<const std::string>(fact_json::delta(u, last_delta).dump());
  ring.push_back({u.number, last_delta, message});
  while (ring.size() > options.ring_size) ring.pop_front();
  last_delta = u.number;
  count(&ServerStats::deltas);
  for (auto& [id, c] : clients)
    if (c.protocol == Protocol::Vantage && u.number >= c.first_live) sendTo(c, {nullptr, message, false});
  for (const auto& change : u.changes) models_changed.insert(change.fact.model);
}

void Server::Impl::sendChannel(std::uint32_t channel, const std::string& payload, double time) {
  std::shared_ptr<const std::string> body;
  for (auto& [id, c] : clients) {
    if (c.protocol != Protocol::Foxglove) continue;
    for (const auto& [sub, ch] : c.channels) {
      if (ch != channel) continue;
      if (!body) body = std::make_shared<const std::string>(payload);
      sendTo(c, {messageHeader(sub, time), body, true});
    }
  }
}

void Server::Impl::advertiseModels() {
  const std::vector<std::string> now = engine->models();
  const std::set<std::string> current(now.begin(), now.end());
  std::vector<std::string> added;
  std::vector<std::uint32_t> removed;
  for (const auto& m : current)
    if (!advertised_models.count(m)) added.push_back(m);
  for (const auto& m : advertised_models)
    if (!current.count(m)) removed.push_back(fact_channels.at(m));
  if (added.empty() && removed.empty()) return;
  for (const auto& m : added)
    if (!fact_channels.count(m)) fact_channels[m] = next_channel++;
  advertised_models = current;
  // The channels of the new models, by id.
  Json channels = Json::array();
  for (const auto& ch : channelList())
    for (const auto& m : added)
      if (ch["id"] == fact_channels.at(m)) channels.push_back(ch);
  for (auto& [id, c] : clients) {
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

bool Server::Impl::channelHasSubscribers(std::uint32_t channel) const {
  for (const auto& [id, c] : clients)
    for (const auto& [sub, ch] : c.channels)
      if (ch == channel) return true;
  return false;
}

void Server::Impl::publishScene() {
  const bool scene_wanted = channelHasSubscribers(1), tf_wanted = channelHasSubscribers(2);
  if (!scene_wanted && !tf_wanted) return;
  const auto scene = engine->sceneState();
  const double time = engine->lastTime();
  if (scene_wanted)
    if (auto update = fox_scene.sceneChanges(scene, time)) sendChannel(1, update->dump(), time);
  if (tf_wanted)
    if (auto frames = fox_scene.transformChanges(scene, time)) sendChannel(2, frames->dump(), time);
}

void Server::Impl::flushMeasurements() {
  const auto now = std::chrono::steady_clock::now();
  std::optional<std::chrono::steady_clock::time_point> next_due;
  std::optional<std::vector<std::string>> models;  // read once, when a feed is due
  for (auto& [id, c] : clients)
    for (auto& [local, feed] : c.feeds) {
      if (feed.seen_update == engine->updateCount()) continue;  // nothing new since last looked at
      const auto due = feed.last_sent + feed.every;
      if (now < due) {
        next_due = next_due ? std::min(*next_due, due) : due;
        continue;
      }
      feed.seen_update = engine->updateCount();
      if (!models) models = engine->models();
      if (!feed.model.empty() && std::find(models->begin(), models->end(), feed.model) == models->end()) continue;
      AskOptions o;
      o.model = feed.model;
      o.compute_on_demand = false;
      Json answers = Json::array();
      try {
        for (const auto& a : engine->ask(feed.query, o)) answers.push_back(fact_json::answer(a));
      } catch (const std::exception&) {
        continue;  // over the query limits: its answers say so when asked
      }
      std::string body = answers.dump();
      if (body == feed.last_answers) continue;
      feed.last_answers = std::move(body);
      feed.last_sent = now;
      Json j{{"op", "measurements"}, {"subscription", local}, {"seq", last_delta}, {"time", engine->lastTime()},
             {"answers", std::move(answers)}};
      sendTo(c, text(j.dump()));
    }
  if (next_due && !measurement_timer_armed && !stopping) {
    if (!measurement_timer) measurement_timer.emplace(engine_context);
    measurement_timer_armed = true;
    measurement_timer->expires_at(*next_due);
    measurement_timer->async_wait([this](beast::error_code ec) {
      measurement_timer_armed = false;
      if (!ec && !stopping) flushMeasurements();
    });
  }
}

void Server::Impl::afterEngineWork() {
  flushMeasurements();
  advertiseModels();
  publishScene();
  for (const auto& model : models_changed) {
    auto it = fact_channels.find(model);
    if (it == fact_channels.end() || !advertised_models.count(model) || !channelHasSubscribers(it->second)) continue;
    Json facts = Json::array();
    for (const auto& f : engine->facts(model)) facts.push_back(fact_json::fact(f));
    const Json payload{{"model", model}, {"seq", last_delta}, {"time", engine->lastTime()}, {"facts", std::move(facts)}};
    sendChannel(it->second, payload.dump(), engine->lastTime());
  }
  models_changed.clear();
}

void Server::Impl::onMessage(std::uint64_t id, const std::string& data, bool binary) {
  auto it = clients.find(id);
  if (it == clients.end()) return;
  if (it->second.protocol == Protocol::Vantage) onVantage(id, it->second, data);
  else if (binary) {
    sendTo(it->second, text(Json{{"op", "status"}, {"level", 2}, {"message", "this server takes no client publishing"}}.dump()));
  } else {
    onFoxglove(id, it->second, data);
  }
  afterEngineWork();
}

void Server::Impl::onFoxglove(std::uint64_t, Client& c, const std::string& data) {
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
      for (const auto& [m, ch] : fact_channels)
        if (ch == channel && advertised_models.count(m)) model = m;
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
        const auto scene = engine->sceneState();
        if (channel == 1) fox_scene.sceneChanges(scene, engine->lastTime());
        else fox_scene.transformChanges(scene, engine->lastTime());
      }
      c.channels[sub] = channel;
      // A new subscriber gets the current state at once.
      const double time = engine->lastTime();
      std::string payload;
      if (channel == 1) payload = fox_scene.fullScene(engine->sceneState(), time).dump();
      else if (channel == 2) payload = fox_scene.allTransforms(engine->sceneState(), time).dump();
      else {
        Json facts = Json::array();
        for (const auto& f : engine->facts(model)) facts.push_back(fact_json::fact(f));
        payload = Json{{"model", model}, {"seq", last_delta}, {"time", time}, {"facts", std::move(facts)}}.dump();
      }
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

void Server::Impl::onVantage(std::uint64_t client_id, Client& c, const std::string& data) {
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
  auto reply = [&](Json j) {
    Json out{{"op", j["op"]}};
    if (!rid.is_null()) out["id"] = rid;
    for (auto& [k, v] : j.items())
      if (k != "op") out[k] = v;
    sendTo(c, text(out.dump()));
  };
  auto parseQueryField = [&](const char* key) {
    const std::string& text = member(msg, key, "", Json::value_t::string).get_ref<const std::string&>();
    try {
      return parseQuery(text);
    } catch (const std::invalid_argument& e) {
      throw UpdateError(key, e.what());
    }
  };
  auto checkModel = [&](const std::string& model, bool allow_past) {
    if (model.empty()) return;
    const auto models = engine->models();
    if (std::find(models.begin(), models.end(), model) != models.end()) return;
    if (allow_past && !engine->history(model, {"?s", "?p", "?o"}).empty()) return;
    std::string list;
    for (const auto& m : models) list += (list.empty() ? "" : ", ") + m;
    throw UpdateError("model", "no model '" + model + "' (models: " + (list.empty() ? "none" : list) + ")");
  };
  try {
    if (op == "update") {
      const auto started = std::chrono::steady_clock::now();
      ParsedUpdate p = parseUpdate(msg, *engine, options.frames, options.base_dir);
      std::string source = "connection " + std::to_string(client_id);
      if (const auto named = optionalString(msg, "source", "")) {
        if (const std::string problem = bounds::id(*named); !problem.empty()) throw UpdateError("source", problem);
        source = *named;
      }
      const std::optional<double> stamp = p.time ? p.time : p.stamp;
      SourceClock clock;
      const double time = stamp ? sceneTimeOf(source, *stamp, p.time ? "time" : "transforms", clock) : sceneClock();
      engine->apply(p.update);  // all or nothing
      engine->setUpdateTag(p.tag.empty() ? "update" : p.tag);
      const auto changes = engine->step(time);
      logFailures();
      last_update_clock = std::chrono::steady_clock::now();
      last_client_update = last_update_clock;
      {
        std::lock_guard<std::mutex> lock(stats_mutex);
        engine_seconds.push_back(std::chrono::duration<double>(last_update_clock - started).count());
      }
      Json updated{{"op", "updated"}, {"seq", engine->updateCount()}, {"time", time}, {"changes", changes.size()}};
      if (stamp) {
        const bool fresh = !source_clocks.count(source);
        source_clocks[source] = clock;
        if (fresh && clock.offset != 0.0)
          log("clock source " + source + ": its time is " + std::to_string(-clock.offset) +
              " s from the scene's; offset onto it");
        if (time != *stamp) updated["source_time"] = *stamp;
      }
      reply(std::move(updated));
    } else if (op == "inform") {
      // The agent is told where the objects are: its belief follows at the next update.
      const std::string agent = member(msg, "agent", "", Json::value_t::string).get<std::string>();
      const Json& objects = member(msg, "objects", "", Json::value_t::array);
      std::vector<std::string> ids;
      for (std::size_t i = 0; i < objects.size(); ++i) {
        if (!objects[i].is_string()) throw UpdateError("objects[" + std::to_string(i) + "]", "expected an object id");
        ids.push_back(objects[i].get<std::string>());
      }
      const auto scene = engine->sceneState();
      auto kindOf = [&](const std::string& id) -> std::optional<EntityKind> {
        for (const auto& e : scene)
          if (e.id == id) return e.kind;
        return std::nullopt;
      };
      const auto agent_kind = kindOf(agent);
      if (!agent_kind || !sdk::isAgent(*agent_kind)) throw UpdateError("agent", "no agent '" + agent + "' in the scene");
      for (std::size_t i = 0; i < ids.size(); ++i) {
        const auto kind = kindOf(ids[i]);
        if (!kind || sdk::isAgent(*kind))
          throw UpdateError("objects[" + std::to_string(i) + "]", "no object '" + ids[i] + "' in the scene");
      }
      for (const auto& id : ids) engine->inform(agent, id);  // all checked: none throws
      reply({{"op", "informed"}, {"agent", agent}, {"objects", ids}, {"per_agent", engine->perAgentBeliefs()}});
    } else if (op == "divergences") {
      const std::string agent = member(msg, "agent", "", Json::value_t::string).get<std::string>();
      Json list = Json::array();
      for (const auto& d : engine->divergences(agent)) list.push_back(fact_json::divergence(d));
      reply({{"op", "divergences"}, {"agent", agent}, {"per_agent", engine->perAgentBeliefs()}, {"divergences", std::move(list)}});
    } else if (op == "query") {
      const Query q = parseQueryField("query");
      AskOptions o;
      o.model = optionalString(msg, "model", "").value_or("");
      if (msg.contains("at")) o.at = finiteNumber(msg["at"], "at");
      if (msg.contains("on_demand")) o.compute_on_demand = member(msg, "on_demand", "", Json::value_t::boolean).get<bool>();
      checkModel(o.model, o.at.has_value());
      engine->setUpdateTag("query");
      Json answers = Json::array();
      for (const auto& a : engine->ask(q, o)) answers.push_back(fact_json::answer(a));
      reply({{"op", "answers"}, {"seq", last_delta}, {"answers", std::move(answers)}});
    } else if (op == "subscribe") {
      const Query q = parseQueryField("query");
      const std::string model = optionalString(msg, "model", "").value_or("");
      // A model whose agent has not appeared yet is waited for: its answers start with it.
      const auto models = engine->models();
      const bool waiting = !model.empty() && std::find(models.begin(), models.end(), model) == models.end();
      if (waiting)
        if (const std::string problem = bounds::id(model); !problem.empty()) throw UpdateError("model", problem);
      // Checked before anything is subscribed: a refused subscribe leaves nothing behind.
      std::optional<double> every;
      if (msg.contains("measurements")) {
        const Json& m = msg["measurements"];
        if (!m.is_object()) throw UpdateError("measurements", "expected {\"every\": seconds}");
        for (const auto& [key, value] : m.items())
          if (key != "every") throw UpdateError("measurements." + key, "unknown field (measurements has: every)");
        every = finiteNumber(member(m, "every", "measurements", Json::value_t::number_float), "measurements.every");
        if (*every < kMinMeasurementPeriod || *every > 3600.0)
          throw UpdateError("measurements.every", "between 0.05 and 3600 seconds");
      }
      const int local = c.next_query++;
      const int engine_id = engine->subscribe(q, model, [this, client_id, local](const AnswerChange& change) {
        auto it = clients.find(client_id);
        if (it == clients.end()) return;
        Json j{{"op", "answer"}, {"subscription", local}, {"seq", engine->updateCount()}, {"time", change.time},
               {"change", change.op == FactChange::Op::Add ? "add" : "remove"}, {"answer", fact_json::answer(change.answer)}};
        sendTo(it->second, text(j.dump()));
      });
      c.queries[local] = engine_id;
      c.query_models[local] = model;
      if (every) {
        Client::MeasurementFeed feed;
        feed.query = q;
        feed.model = model;
        feed.every = std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(*every));
        feed.seen_update = engine->updateCount();
        feed.last_sent = std::chrono::steady_clock::now();
        c.feeds[local] = std::move(feed);
      }
      Json answers = Json::array();
      if (!waiting) {
        AskOptions o;
        o.model = model;
        o.compute_on_demand = false;
        for (const auto& a : engine->ask(q, o)) answers.push_back(fact_json::answer(a));
      }
      if (auto feed = c.feeds.find(local); feed != c.feeds.end()) feed->second.last_answers = answers.dump();
      Json subscribed{{"op", "subscribed"}, {"subscription", local}, {"seq", last_delta}, {"answers", std::move(answers)}};
      if (waiting) {
        subscribed["waiting"] = true;
        subscribed["notice"] = "no model '" + model + "' yet: its answers come as 'answer' messages once agent '" + model +
                               "' is in the scene";
      }
      reply(std::move(subscribed));
    } else if (op == "unsubscribe") {
      const Json& sub = member(msg, "subscription", "", Json::value_t::number_float);
      auto it = sub.is_number_integer() ? c.queries.find(sub.get<int>()) : c.queries.end();
      if (it == c.queries.end()) throw UpdateError("subscription", "no subscription " + sub.dump() + " on this connection");
      engine->unsubscribe(it->second);
      c.feeds.erase(it->first);
      c.query_models.erase(it->first);
      c.queries.erase(it);
      reply({{"op", "unsubscribed"}, {"subscription", sub}});
    } else if (op == "history") {
      const std::string model = member(msg, "model", "", Json::value_t::string).get<std::string>();
      checkModel(model, true);
      const Query q = parseQueryField("pattern");
      if (q.size() != 1) throw UpdateError("pattern", "a history pattern is one triple pattern, not " + std::to_string(q.size()));
      if (msg.contains("at")) {
        AskOptions o;
        o.model = model;
        o.at = finiteNumber(msg["at"], "at");
        Json facts = Json::array();
        for (const auto& a : engine->ask(q, o))
          for (const auto& f : a.facts) facts.push_back(fact_json::fact(f));
        reply({{"op", "history"}, {"model", model}, {"at", *o.at}, {"facts", std::move(facts)}});
      } else {
        Json intervals = Json::array();
        for (const auto& i : engine->history(model, q[0])) {
          Json j{{"fact", fact_json::fact(i.fact)}, {"from", i.from}};
          j["to"] = i.to ? Json(*i.to) : Json(nullptr);
          intervals.push_back(std::move(j));
        }
        Json answer{{"op", "history"}, {"model", model}, {"intervals", std::move(intervals)}};
        if (const auto from = engine->historyKeptFrom()) answer["kept_from"] = *from;  // older periods are gone
        reply(std::move(answer));
      }
    } else if (op == "snapshot") {
      const std::string model = optionalString(msg, "model", "").value_or("");
      checkModel(model, false);
      reply(snapshotJson(model));
    } else if (op == "resume") {
      const Json& from = member(msg, "resume_from", "", Json::value_t::number_float);
      if (!from.is_number_unsigned()) throw UpdateError("resume_from", "expected a sequence number (an integer >= 0)");
      resume(c, from.get<std::uint64_t>(), rid);
    } else if (op == "scene") {
      Json entities = Json::array();
      for (const auto& e : engine->sceneState()) {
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
      reply({{"op", "scene"}, {"seq", last_delta}, {"time", engine->lastTime()}, {"entities", std::move(entities)}});
    } else if (op == "ping") {
      reply({{"op", "pong"}, {"seq", last_delta}, {"time", engine->lastTime()}});
    } else {
      sendError(c, rid, "unknown_op",
                "unknown op '" + op + "' (ops: update, inform, query, divergences, subscribe, unsubscribe, history, snapshot, scene, resume, ping)",
                "op");
    }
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

// ---------------------------------------------------------------------------------------

Server::Server(ServeOptions options, EngineOptions engine_options) : impl_(std::make_shared<Impl>()) {
  impl_->options = std::move(options);
  impl_->engine_options = std::move(engine_options);
  impl_->build();
}

Server::~Server() { stop(); }

void Server::start() {
  Impl& s = *impl_;
  const auto address = net::ip::make_address(s.options.bind);
  s.acceptor.emplace(s.net_context);
  beast::error_code ec;
  const tcp::endpoint endpoint(address, s.options.port);
  s.acceptor->open(endpoint.protocol(), ec);
  if (!ec) s.acceptor->set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) s.acceptor->bind(endpoint, ec);
  if (!ec) s.acceptor->listen(net::socket_base::max_listen_connections, ec);
  if (ec)
    throw std::runtime_error("cannot listen on " + s.options.bind + ":" + std::to_string(s.options.port) + ": " +
                             ec.message());
  s.bound_port = s.acceptor->local_endpoint().port();
  s.accept();
  s.engine_work.emplace(s.engine_context.get_executor());
  net::post(s.engine_context, [impl = impl_.get()] { impl->runEngineStartup(); });
  s.engine_thread = std::thread([impl = impl_.get()] { impl->engine_context.run(); });
  s.net_thread = std::thread([impl = impl_.get()] { impl->net_context.run(); });
  s.log("listening on " + s.options.bind + ":" + std::to_string(s.bound_port.load()) + " (vantage.v1, " +
        kFoxgloveProtocol + ", GET /health)");
}

std::uint16_t Server::port() const { return impl_->bound_port; }

void Server::stopOnSignals() {
  Impl& s = *impl_;
  s.signals.emplace(s.net_context, SIGINT, SIGTERM);
  s.signals->async_wait([impl = impl_](beast::error_code ec, int signal) { impl->onSignal(ec, signal); });
}

void Server::Impl::onSignal(beast::error_code ec, int signal) {
  if (ec) return;
  const char* name = signal == SIGINT ? "SIGINT" : "SIGTERM";
  {
    std::lock_guard<std::mutex> lock(stop_mutex);
    if (stop_requested) {
      log(std::string("received ") + name + " again: exiting now, abandoning the engine's work in progress");
      std::_Exit(3);
    }
    stop_requested = true;
    stopped_cv.notify_all();
  }
  log(std::string("received ") + name + ": stopping");
  // The engine may be inside a long evaluation: it gets stop_grace_seconds to finish, then the
  // process exits without it. Every committed update is in the journal already.
  grace_thread = std::thread([this] {
    std::unique_lock<std::mutex> lock(stop_mutex);
    const auto grace = std::chrono::duration<double>(options.stop_grace_seconds);
    if (stopped_cv.wait_for(lock, grace, [&] { return stopped; })) return;
    log("the engine did not finish its work within " + std::to_string(options.stop_grace_seconds) +
        " s of the signal: exiting without it");
    std::_Exit(3);
  });
  signals->async_wait([self = shared_from_this()](beast::error_code e, int again) { self->onSignal(e, again); });
}

void Server::wait() {
  Impl& s = *impl_;
  {
    std::unique_lock<std::mutex> lock(s.stop_mutex);
    s.stopped_cv.wait(lock, [&] { return s.stop_requested || s.stopped; });
  }
  stop();
}

void Server::stop() {
  Impl& s = *impl_;
  if (s.stopping.exchange(true)) {
    std::unique_lock<std::mutex> lock(s.stop_mutex);
    s.stopped_cv.wait(lock, [&] { return s.stopped; });
    return;
  }
  if (s.net_thread.joinable()) {
    net::post(s.net_context, [impl = impl_.get()] {
      beast::error_code ignored;
      if (impl->acceptor) impl->acceptor->close(ignored);
      if (impl->signals) impl->signals->cancel(ignored);
    });
    // The update in progress finishes (and is journaled) first; then clients are told.
    std::promise<void> told;
    net::post(s.engine_context, [impl = impl_.get(), &told] {
      if (impl->replay_timer) impl->replay_timer->cancel();
      if (impl->measurement_timer) impl->measurement_timer->cancel();
      for (auto& [id, c] : impl->clients)
        if (auto session = c.session.lock()) session->close(websocket::close_code::going_away, "server stopping");
      told.set_value();
    });
    told.get_future().wait_for(std::chrono::seconds(10));
    for (int i = 0; i < 200 && s.live_clients > 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    {
      std::lock_guard<std::mutex> lock(s.sessions_mutex);
      for (auto& w : s.sessions)
        if (auto session = w.lock()) session->forceClose();
      s.sessions.clear();
    }
    s.net_thread.join();  // returns once every connection's operations have ended
    s.engine_work.reset();
    s.engine_thread.join();
    // Handlers still queued hold connections, which hold the server: let them run out.
    for (int round = 0; round < 100; ++round) {
      s.net_context.restart();
      s.engine_context.restart();
      if (s.net_context.poll() + s.engine_context.poll() == 0) break;
    }
    s.clients.clear();
    s.log("stopped");
  }
  {
    std::lock_guard<std::mutex> lock(s.stop_mutex);
    s.stopped = true;
    s.stopped_cv.notify_all();
  }
  // The net thread, which starts the grace thread, has been joined: no other thread touches it.
  if (s.grace_thread.joinable()) s.grace_thread.join();
}

ServerStats Server::stats() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  return impl_->stats;
}

std::vector<double> Server::engineUpdateSeconds() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  return impl_->engine_seconds;
}

}  // namespace vantage::serve

// One connection of the WebSocket transport: an HTTP request (/health, the viewer's files),
// then maybe a WebSocket of vantage.v1 or foxglove.websocket.v1, its frames handed to the
// host core on the engine's thread and its replies queued, with the bounds of
// docs/reliability.md (send and inbound queues, frame size, slow clients).
#include <utility>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <algorithm>
#include <array>
#include <deque>
#include <filesystem>
#include <map>
#include <sstream>

#include "server_impl.hpp"
#include "vantage/sdk/version.hpp"

namespace vantage::serve {
namespace {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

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

}  // namespace

// One connection: an HTTP request, then maybe a WebSocket. Lives on its strand.
class Session : public ClientLink, public std::enable_shared_from_this<Session> {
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
  void send(Outgoing message) override {
    net::post(ws_->get_executor(), [self = shared_from_this(), message = std::move(message)]() mutable {
      self->enqueue(std::move(message));
    });
  }

  // Any thread: sends what is queued, then closes with @p code and @p reason.
  void close(std::uint16_t code, std::string reason) override {
    net::post(ws_->get_executor(), [self = shared_from_this(), code, reason = std::move(reason)] {
      if (self->closing_) return;
      self->closing_ = true;
      self->close_reason_ = websocket::close_reason(static_cast<websocket::close_code>(code), reason);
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
      net::post(server.core->context(), [self = shared_from_this(), keep = req.keep_alive(), trusted] {
        std::string body = self->server_->core->health(trusted);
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
    const bool admitted = ++server.live_clients <= server.options.max_clients && !server.stopping();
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
      net::post(self->server_->core->context(), [self, resume_from] {
        self->server_->core->attach(self->id_, self, self->protocol_, resume_from);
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
        self->close(static_cast<std::uint16_t>(websocket::close_code::unknown_data), "vantage.v1 takes JSON text frames only");
        return self->read();
      }
      const std::size_t bytes = data.size() + kMessageOverhead;
      self->inbound_bytes_ += bytes;
      ++self->inbound_messages_;
      self->server_->inbound_total += bytes;
      net::post(self->server_->core->context(), [self, data = std::move(data), binary, bytes] {
        self->server_->core->onMessage(self->id_, data, binary);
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
      net::post(server_->core->context(), [core = server_->core, id = id_] { core->detach(id); });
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

};

std::shared_ptr<Session> startSession(tcp::socket socket, std::shared_ptr<Server::Impl> server) {
  auto session = std::make_shared<Session>(std::move(socket), std::move(server));
  session->run();
  return session;
}

void forceClose(Session& session) { session.forceClose(); }

}  // namespace vantage::serve

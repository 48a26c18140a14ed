#pragma once
// A WebSocket client for the live host's tests (Boost.Beast), every call bounded in time:
// a test that waits for a message that never comes fails instead of hanging.

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <nlohmann/json.hpp>

#include <chrono>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace vantage::testing {

using Json = nlohmann::ordered_json;
namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

class WsClient {
 public:
  struct Options {
    std::string subprotocol = "vantage.v1";
    std::string target = "/";
    std::string authorization;  // the Authorization header, "" for none
    int receive_buffer = 0;     // SO_RCVBUF, 0 = the system's
  };

  WsClient(std::uint16_t port, Options options) { connect(port, std::move(options)); }
  explicit WsClient(std::uint16_t port) : WsClient(port, Options{}) {}

  // The HTTP status of a refused upgrade (0 when it was accepted).
  int refusedStatus() const { return refused_; }
  bool open() const { return open_; }

  void send(const Json& message) { sendText(message.dump()); }
  // False when the write fails (the server closed the connection while it was being sent).
  bool trySend(const Json& message) {
    try {
      write(message.dump(), false);
      return true;
    } catch (const std::runtime_error&) {
      open_ = false;
      return false;
    }
  }
  void sendText(const std::string& text) { write(text, false); }
  void sendBinary(const std::string& data) { write(data, true); }

  // The next message, or nullopt after @p timeout or when the connection ended.
  std::optional<std::string> receiveRaw(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    if (!open_) return std::nullopt;
    beast::flat_buffer buffer;
    std::optional<beast::error_code> result;
    ws_->async_read(buffer, [&](beast::error_code ec, std::size_t) { result = ec; });
    run(result, timeout);
    if (!result) {
      // Timed out: cancel the read, which ends the connection for Beast; callers that time
      // out expect nothing more from it.
      beast::get_lowest_layer(*ws_).cancel();
      run(result, std::chrono::seconds(2));
      open_ = false;
      timed_out_ = true;
      return std::nullopt;
    }
    if (*result) {
      open_ = false;
      error_ = *result;
      return std::nullopt;
    }
    last_binary_ = !ws_->got_text();
    return beast::buffers_to_string(buffer.data());
  }

  std::optional<Json> receive(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    auto raw = receiveRaw(timeout);
    if (!raw) return std::nullopt;
    if (last_binary_) return Json{{"binary", *raw}};
    return Json::parse(*raw);
  }

  // Reads until a message with this op (and, when given, this id) arrives; the others are
  // kept in skipped(). Throws when none comes in time.
  Json until(const std::string& op, std::optional<Json> id = std::nullopt,
             std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      auto m = receive(std::max(left, std::chrono::milliseconds(1)));
      if (!m) break;
      if (m->contains("op") && (*m)["op"] == op && (!id || (m->contains("id") && (*m)["id"] == *id))) return *m;
      skipped_.push_back(std::move(*m));
    }
    throw std::runtime_error("no '" + op + "' message arrived" + (error_ ? " (connection ended: " + error_.message() + ")" : ""));
  }

  // Sends a request with @p id and returns the reply that names it (a result or an error).
  Json request(Json message, const Json& id) {
    message["id"] = id;
    send(message);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (std::chrono::steady_clock::now() < deadline) {
      auto m = receive(std::chrono::seconds(20));
      if (!m) break;
      if (m->contains("id") && (*m)["id"] == id) return *m;
      skipped_.push_back(std::move(*m));
    }
    throw std::runtime_error("no reply to request " + id.dump());
  }

  std::vector<Json>& skipped() { return skipped_; }
  // The close frame the server sent, once the connection ended with one.
  websocket::close_reason closeReason() const { return ws_ ? ws_->reason() : websocket::close_reason{}; }
  beast::error_code error() const { return error_; }

  void close() {
    if (!open_) return;
    std::optional<beast::error_code> result;
    ws_->async_close(websocket::close_code::normal, [&](beast::error_code ec) { result = ec; });
    run(result, std::chrono::seconds(5));
    open_ = false;
  }
  // Drops the TCP connection without a close frame (a crashed or unplugged client).
  void drop() {
    beast::error_code ignored;
    beast::get_lowest_layer(*ws_).socket().close(ignored);
    open_ = false;
  }
  ~WsClient() {
    try {
      if (open_) drop();
    } catch (...) {
    }
  }

 private:
  template <class T>
  void run(std::optional<T>& result, std::chrono::steady_clock::duration timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    ioc_.restart();
    while (!result && std::chrono::steady_clock::now() < deadline) ioc_.run_one_until(deadline);
  }

  void connect(std::uint16_t port, Options options) {
    ws_.emplace(ioc_);
    auto& socket = beast::get_lowest_layer(*ws_).socket();
    socket.open(tcp::v4());
    if (options.receive_buffer > 0) socket.set_option(net::socket_base::receive_buffer_size(options.receive_buffer));
    std::optional<beast::error_code> connected;
    beast::get_lowest_layer(*ws_).async_connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port),
                                                [&](beast::error_code ec) { connected = ec; });
    run(connected, std::chrono::seconds(5));
    if (!connected || *connected) throw std::runtime_error("cannot connect to 127.0.0.1:" + std::to_string(port));
    ws_->set_option(websocket::stream_base::decorator([options](websocket::request_type& req) {
      if (!options.subprotocol.empty()) req.set(beast::http::field::sec_websocket_protocol, options.subprotocol);
      if (!options.authorization.empty()) req.set(beast::http::field::authorization, options.authorization);
    }));
    ws_->read_message_max(256u << 20);
    beast::websocket::response_type response;
    std::optional<beast::error_code> handshake;
    ws_->async_handshake(response, "127.0.0.1:" + std::to_string(port), options.target,
                         [&](beast::error_code ec) { handshake = ec; });
    run(handshake, std::chrono::seconds(5));
    if (!handshake) throw std::runtime_error("the WebSocket handshake timed out");
    if (*handshake) {
      refused_ = static_cast<int>(response.result_int());
      if (refused_ == 101 || refused_ == 0) throw std::runtime_error("handshake failed: " + handshake->message());
      return;
    }
    subprotocol_ = std::string(response[beast::http::field::sec_websocket_protocol]);
    open_ = true;
  }

  void write(const std::string& data, bool binary) {
    ws_->binary(binary);
    std::optional<beast::error_code> result;
    ws_->async_write(net::buffer(data), [&](beast::error_code ec, std::size_t) { result = ec; });
    run(result, std::chrono::seconds(10));
    if (!result || *result) throw std::runtime_error("write failed");
  }

  net::io_context ioc_;
  std::optional<websocket::stream<beast::tcp_stream>> ws_;
  bool open_ = false, last_binary_ = false, timed_out_ = false;
  int refused_ = 0;
  std::string subprotocol_;
  beast::error_code error_;
  std::vector<Json> skipped_;

 public:
  const std::string& subprotocol() const { return subprotocol_; }
  bool lastWasBinary() const { return last_binary_; }
};

// GET @p path over HTTP/1.1; returns the status and body.
inline std::pair<int, std::string> httpGet(std::uint16_t port, const std::string& path, const std::string& authorization = "") {
  net::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.expires_after(std::chrono::seconds(10));
  stream.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  beast::http::request<beast::http::empty_body> req(beast::http::verb::get, path, 11);
  req.set(beast::http::field::host, "127.0.0.1");
  if (!authorization.empty()) req.set(beast::http::field::authorization, authorization);
  beast::http::write(stream, req);
  beast::flat_buffer buffer;
  beast::http::response<beast::http::string_body> res;
  beast::http::read(stream, buffer, res);
  return {static_cast<int>(res.result_int()), res.body()};
}

}  // namespace vantage::testing

// The live host's WebSocket transport and lifecycle: it listens (127.0.0.1 by default), runs
// the network and engine threads, hands each connection to a session (session.cpp) and the
// engine's work to the host core (host_core.hpp), and stops on request or on a signal.
#include "server.hpp"

#include <utility>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>

#include <cmath>
#include <csignal>
#include <cstdlib>
#include <future>
#include <iostream>

#include "server_impl.hpp"

namespace vantage::serve {
namespace {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

bool isLoopback(const std::string& address) {
  boost::system::error_code ec;
  const auto a = net::ip::make_address(address, ec);
  return !ec && a.is_loopback();
}

}  // namespace

void Server::Impl::build(EngineOptions engine_options) {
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
  core = std::make_shared<HostCore>(options, std::move(engine_options), log);
}

void Server::Impl::accept() {
  acceptor->async_accept(net::make_strand(net_context), [self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
    if (self->stopping()) return;
    if (!ec) {
      beast::error_code ignored;
      if (self->options.socket_send_buffer > 0)
        socket.set_option(net::socket_base::send_buffer_size(static_cast<int>(self->options.socket_send_buffer)), ignored);
      socket.set_option(tcp::no_delay(true), ignored);  // deltas are small and wanted now
      auto session = startSession(std::move(socket), self);
      std::lock_guard<std::mutex> lock(self->sessions_mutex);
      std::erase_if(self->sessions, [](const std::weak_ptr<Session>& w) { return w.expired(); });
      self->sessions.push_back(session);
    }
    self->accept();
  });
}

Server::Server(ServeOptions options, EngineOptions engine_options) : impl_(std::make_shared<Impl>()) {
  impl_->options = std::move(options);
  impl_->build(std::move(engine_options));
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
  s.engine_work.emplace(s.core->context().get_executor());
  net::post(s.core->context(), [core = s.core.get()] { core->start(); });
  s.engine_thread = std::thread([core = s.core.get()] { core->context().run(); });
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
  if (s.core->stopping.exchange(true)) {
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
    net::post(s.core->context(), [core = s.core.get(), &told] {
      core->closeAll(static_cast<std::uint16_t>(websocket::close_code::going_away), "server stopping");
      told.set_value();
    });
    told.get_future().wait_for(std::chrono::seconds(10));
    for (int i = 0; i < 200 && s.live_clients > 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    {
      std::lock_guard<std::mutex> lock(s.sessions_mutex);
      for (auto& w : s.sessions)
        if (auto session = w.lock()) forceClose(*session);
      s.sessions.clear();
    }
    s.net_thread.join();  // returns once every connection's operations have ended
    s.engine_work.reset();
    s.engine_thread.join();
    // Handlers still queued hold connections, which hold the server: let them run out.
    for (int round = 0; round < 100; ++round) {
      s.net_context.restart();
      s.core->context().restart();
      if (s.net_context.poll() + s.core->context().poll() == 0) break;
    }
    s.core->clearClients();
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

ServerStats Server::stats() const { return impl_->core->stats(); }

std::vector<double> Server::engineUpdateSeconds() const { return impl_->core->engineSeconds(); }

}  // namespace vantage::serve

#pragma once
// The WebSocket transport's state (server.cpp: listening, threads, stopping; session.cpp: one
// connection), on the host core (host_core.hpp) that holds the engine and the protocols.

#include <utility>

#include <boost/asio.hpp>

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "host_core.hpp"
#include "server.hpp"

namespace vantage::serve {

class Session;

struct Server::Impl : std::enable_shared_from_this<Server::Impl> {
  ServeOptions options;
  std::function<void(const std::string&)> log;
  std::shared_ptr<HostCore> core;

  // Network side.
  boost::asio::io_context net_context{1};
  std::optional<boost::asio::ip::tcp::acceptor> acceptor;
  std::atomic<std::uint16_t> bound_port{0};
  std::atomic<std::size_t> live_clients{0};
  std::atomic<std::size_t> inbound_total{0};  // bytes read from every client, not yet handled
  std::thread net_thread;
  std::atomic<std::uint64_t> session_ids{1};
  std::uint64_t next_session_id() { return session_ids++; }
  std::mutex sessions_mutex;
  std::vector<std::weak_ptr<Session>> sessions;  // every connection, for a forced close

  // The engine's thread, running the core's context.
  std::optional<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> engine_work;
  std::thread engine_thread;

  std::mutex stop_mutex;
  std::condition_variable stopped_cv;
  bool stopped = false;
  bool stop_requested = false;
  // Started by the first signal, joined by stop(): a detached thread could outlive main and
  // destroy the server during static destruction.
  std::thread grace_thread;
  std::optional<boost::asio::signal_set> signals;

  void build(EngineOptions engine_options);
  void accept();
  void onSignal(boost::system::error_code ec, int signal);
  bool stopping() const { return core->stopping; }
  void count(std::uint64_t ServerStats::*field, std::int64_t delta = 1) { core->count(field, delta); }
};

/// Starts serving one accepted connection (session.cpp).
std::shared_ptr<Session> startSession(boost::asio::ip::tcp::socket socket, std::shared_ptr<Server::Impl> server);
/// Drops a connection at once, from any thread (the server is going down).
void forceClose(Session& session);

}  // namespace vantage::serve

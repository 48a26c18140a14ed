#pragma once
/// @file server.hpp
/// @brief `vantage serve`: the engine behind one HTTP + WebSocket port. Perception comes in
/// and facts go out over the `vantage.v1` protocol; the scene, frames and each agent's model
/// stream over the Foxglove WebSocket protocol (`foxglove.websocket.v1`); `GET /health`
/// answers with the engine's state.
///
/// One thread owns the engine: messages from every client are applied in arrival order, and
/// the network never waits for it (each client has a bounded send queue).

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "protocol.hpp"
#include "vantage/engine.hpp"

namespace vantage::serve {

/// How the server runs.
struct ServeOptions {
  std::string bind = "127.0.0.1";
  std::uint16_t port = 8765;  ///< 0: any free port (see Server::port())
  /// Required at the WebSocket upgrade (`Authorization: Bearer T` or `?token=T`) when set;
  /// a server bound to anything but loopback refuses to start without one.
  std::string token;
  std::size_t max_clients = 64;
  std::size_t max_message_bytes = 16u << 20;  ///< larger frames close the connection (1009)
  /// A client whose unsent messages exceed this is disconnected; past half of it, it is
  /// warned once with a status message.
  std::size_t send_queue_bytes = 64u << 20;
  /// SO_SNDBUF of each connection (0: the system's, which grows to a few MiB): what the
  /// kernel holds for a client beyond the send queue.
  std::size_t socket_send_buffer = 0;
  /// Messages read from one client and not yet handled by the engine: past this many bytes
  /// (or 1024 messages) the server stops reading from that client until the engine catches
  /// up, and tells it once with a `throttled` status. `inbound_total_bytes` bounds all
  /// clients' together the same way.
  std::size_t inbound_queue_bytes = 64u << 20;
  std::size_t inbound_total_bytes = 256u << 20;
  /// Static files larger than this are refused (413); smaller ones are sent in chunks as
  /// the client reads them, never read whole.
  std::uint64_t max_static_file_bytes = 64u << 20;
  /// After SIGINT or SIGTERM, how long the engine may take to finish the work in progress;
  /// past it the process exits at once (status 3), abandoning that work (the journal keeps
  /// every update committed before it).
  double stop_grace_seconds = 10.0;
  /// The most an update's scene time may move ahead of the last update's, seconds: a larger
  /// jump (a clock reset, a stamp in the wrong unit) is refused on field `time`, instead of
  /// becoming the scene's time and refusing every later update as going backwards. So is a
  /// time from 1e12 s on (nanoseconds sent as seconds), at any update.
  double max_clock_jump_seconds = 600.0;
  /// Seconds of work an update may take before the moderate and expensive relations' facts
  /// follow in later deltas (Engine::stepWithin); unset: the deployment's
  /// `scheduling.frame_budget` (default 0.033); 0: every update evaluated whole.
  std::optional<double> frame_budget;
  /// Deltas kept in memory for clients that resume (without a journal).
  std::size_t ring_size = 4096;
  FrameConvention frames;
  /// Relative mesh and URDF paths in updates are resolved against this folder.
  std::string base_dir = ".";
  /// Start from this scenario's scene (its first step); with `replay`, play its steps in scene
  /// time, `rate` times as fast.
  std::string scenario;
  bool replay = false;
  double rate = 1.0;
  /// Deployment config (without a scenario; a scenario names its own).
  std::string deployment;
  /// Journal every update here; deltas for resuming clients come from it.
  std::string journal;
  /// Static files served at `/` (the viewer); "" serves none.
  std::string web_root;
  /// Where log lines go (default: standard error).
  std::function<void(const std::string&)> log;
};

/// Counters a bench or a test reads.
struct ServerStats {
  std::uint64_t updates = 0;           ///< engine updates applied (any origin)
  std::uint64_t deltas = 0;            ///< facts deltas published
  std::uint64_t connections = 0;       ///< WebSocket connections accepted so far
  std::uint64_t clients = 0;           ///< connected now
  std::uint64_t slow_warnings = 0;     ///< warnings sent to clients whose queue passed half
  std::uint64_t slow_disconnects = 0;  ///< clients dropped for a full send queue
  std::uint64_t rejected = 0;          ///< refused upgrades (token, protocol, too many clients)
  std::uint64_t throttled = 0;         ///< times a client's reading was paused for a full inbound queue
};

class Server {
 public:
  /// The transport's state (server_impl.hpp), shared by the files that implement it.
  struct Impl;

  /// Builds the engine (from the scenario or the deployment) and checks the options; throws
  /// InputError for bad files and std::invalid_argument for options that cannot work
  /// (a non-loopback address without a token).
  explicit Server(ServeOptions options, EngineOptions engine_options = {});
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// Binds, listens and starts the network and engine threads. Throws std::runtime_error
  /// when the address cannot be bound.
  void start();
  /// The port listened on (after start()).
  std::uint16_t port() const;
  /// Stops cleanly: no new connections, the engine's last update finished and journaled,
  /// every client closed with "going away". Idempotent; called by the destructor.
  void stop();
  /// Blocks until stop() (or SIGINT / SIGTERM after stopOnSignals()).
  void wait();
  /// Makes SIGINT and SIGTERM call stop().
  void stopOnSignals();

  ServerStats stats() const;
  /// Seconds the engine spent on each client update (apply + step), in order: the cost the
  /// network adds to is measured against it.
  std::vector<double> engineUpdateSeconds() const;

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace vantage::serve

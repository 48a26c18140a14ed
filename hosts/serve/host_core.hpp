#pragma once
// The live host's logic, apart from any transport: the engine and its thread, the clients
// as the engine's side knows them, the vantage.v1 ops (vantage_ops.cpp), the Foxglove bridge
// (foxglove_bridge.cpp), the delta log with its ring, journal resume and gaps, the source
// clocks, health. A transport (the WebSocket server of server.cpp) accepts connections,
// frames messages and calls attach(), onMessage() and detach() on the engine's thread; the
// core answers through each client's ClientLink.

#include <utility>

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "foxglove_scene.hpp"
#include "protocol.hpp"
#include "server.hpp"
#include "vantage/host/replay.hpp"

namespace vantage::serve {

inline constexpr const char* kVantageProtocol = "vantage.v1";
inline constexpr const char* kFoxgloveProtocol = "foxglove.websocket.v1";

/// What a client speaks.
enum class Protocol { Vantage, Foxglove };

/// One frame to send: text, or binary as a small header followed by a shared payload (the
/// same payload goes to every subscriber).
struct Outgoing {
  std::shared_ptr<const std::string> head;
  std::shared_ptr<const std::string> body;
  bool binary = false;
  std::size_t size() const { return (head ? head->size() : 0) + (body ? body->size() : 0); }
};

/// A text frame.
inline Outgoing text(std::string s) { return {nullptr, std::make_shared<const std::string>(std::move(s)), false}; }

/// How the core reaches one client of a transport. Called on the engine's thread; neither
/// call may block (a transport queues, and drops a client that does not keep up).
class ClientLink {
 public:
  virtual ~ClientLink() = default;
  /// Queues one frame.
  virtual void send(Outgoing message) = 0;
  /// Sends what is queued, then ends the connection with @p code (WebSocket's: 1001 going
  /// away) and @p reason.
  virtual void close(std::uint16_t code, std::string reason) = 0;
};

class HostCore {
 public:
  /// Builds the engine (from the scenario or the deployment of @p options), logs what its
  /// loading found. Throws what loading throws (InputError naming the file).
  HostCore(ServeOptions options, EngineOptions engine_options, std::function<void(const std::string&)> log);

  /// The engine's thread runs this context; every call below but stats() is made on it.
  boost::asio::io_context& context() { return engine_context_; }
  const ServeOptions& options() const { return options_; }
  void log(const std::string& line) const { log_(line); }

  /// Runs the scenario's first step and starts the replay timer (or goes on from the
  /// journal's scene).
  void start();
  /// A client connected: welcomed, and with @p resume_from, sent what it missed.
  void attach(std::uint64_t id, const std::shared_ptr<ClientLink>& link, Protocol protocol,
              std::optional<std::uint64_t> resume_from);
  /// A client went away: its subscriptions and its clock go with it.
  void detach(std::uint64_t id);
  /// One message of a client, handled whole (an error is a reply, never an exception).
  void onMessage(std::uint64_t id, const std::string& data, bool binary);
  /// The `/health` document; paths on the host's disk only when @p with_paths.
  std::string health(bool with_paths) const;
  /// Stops the timers and closes every client with @p code and @p reason (the host stops).
  void closeAll(std::uint16_t code, const std::string& reason);
  /// Forgets every client (after the transport has ended).
  void clearClients() { clients_.clear(); }

  /// Any thread.
  void count(std::uint64_t ServerStats::*field, std::int64_t delta = 1) {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.*field += delta;
  }
  ServerStats stats() const {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    return stats_;
  }
  std::vector<double> engineSeconds() const {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    return engine_seconds_;
  }
  /// Set once the host stops (any thread): timers are not armed again.
  std::atomic<bool> stopping{false};

 private:
  struct Client {
    std::weak_ptr<ClientLink> link;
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
  // One vantage.v1 request as its op's handler sees it (vantage_ops.cpp).
  struct Request;
  using OpHandler = void (HostCore::*)(Request&);
  static const std::vector<std::pair<std::string, OpHandler>>& vantageOps();  // in the order the docs list them
  void opUpdate(Request& r);
  void opInform(Request& r);
  void opDivergences(Request& r);
  void opQuery(Request& r);
  void opSubscribe(Request& r);
  void opUnsubscribe(Request& r);
  void opHistory(Request& r);
  void opSnapshot(Request& r);
  void opResume(Request& r);
  void opScene(Request& r);
  void opPing(Request& r);

  // Logs the relations' failures since the last call (a stopped relation among them).
  void logFailures();
  Json sceneRestoredJson() const;
  void scheduleReplay();
  void onVantage(std::uint64_t id, Client& client, const std::string& data);
  void onFoxglove(std::uint64_t id, Client& client, const std::string& data);
  void onUpdate(const FactUpdate& update);
  // Under a frame budget: once the engine's queue holds nothing before it, goes on with what
  // the relations owe (each run within the budget, so new perception waits at most one
  // budget), until nothing is owed.
  void scheduleCatchUp();
  void afterEngineWork();
  // Sends each measurement feed that is due and whose answers' measurements changed; arms the
  // timer for those that changed but are not due yet.
  void flushMeasurements();
  void publishScene();
  bool channelHasSubscribers(std::uint32_t channel) const;
  void advertiseModels();
  void sendTo(Client& client, Outgoing message);
  void sendChannel(std::uint32_t channel, const std::string& payload, double time);
  void sendError(Client& client, const Json& id, const std::string& code, const std::string& message,
                 const std::string& field = "");
  void resume(Client& client, std::uint64_t from, const Json& request_id);
  Json snapshotJson(const std::string& model) const;
  Json modelFactsJson(const std::string& model) const;
  Json channelList() const;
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
  static constexpr std::size_t kMaxSources = 1024;
  static constexpr double kMinMeasurementPeriod = 0.05;  // seconds between two measurement messages
  // The scene time of an update stamped @p stamp by @p source, and that source's clock after
  // it in @p next; throws UpdateError on @p field for a stamp the source's clock refuses.
  double sceneTimeOf(const std::string& source, double stamp, const std::string& field, SourceClock& next) const;

  ServeOptions options_;
  std::function<void(const std::string&)> log_;
  boost::asio::io_context engine_context_{1};

  std::size_t failures_logged_ = 0;  // engine_->failures() already in the log
  std::unique_ptr<ScenarioReplay> replay_;
  std::unique_ptr<Engine> own_engine_;
  Engine* engine_ = nullptr;
  std::size_t next_step_ = 0;
  std::optional<boost::asio::steady_timer> replay_timer_;
  std::optional<boost::asio::steady_timer> measurement_timer_;  // armed for the next feed due
  bool measurement_timer_armed_ = false;
  std::chrono::steady_clock::time_point replay_start_;

  std::map<std::uint64_t, Client> clients_;

  // The delta log: the last deltas (for resume without a journal) and the last seq.
  struct RingEntry {
    std::uint64_t prev;                        // seq of the delta before it
    std::shared_ptr<const FactUpdate> update;  // its seq is the update's number
  };
  std::deque<RingEntry> ring_;
  std::uint64_t last_delta_ = 0;  // seq of the last delta published
  std::chrono::steady_clock::time_point last_update_clock_ = std::chrono::steady_clock::now();
  std::optional<std::chrono::steady_clock::time_point> last_client_update_;  // of this run
  std::string server_id_;
  std::map<std::string, SourceClock> source_clocks_;
  bool catch_up_posted_ = false;
  bool pending_announced_ = false;  // the last delta sent listed pending relations

  // The Foxglove bridge.
  FoxgloveScene fox_scene_;
  std::map<std::string, std::uint32_t> fact_channels_;  // model -> channel id, never reused
  std::set<std::string> advertised_models_;
  std::uint32_t next_channel_ = 3;  // 1 /scene, 2 /tf
  std::set<std::string> models_changed_;  // by the update being published

  mutable std::mutex stats_mutex_;
  ServerStats stats_;
  std::vector<double> engine_seconds_;
};

}  // namespace vantage::serve

#pragma once
// Reports an evaluation that runs past its deadline while it still runs: an in-process
// relation cannot be interrupted, but whoever supervises the host hears of the hang at once,
// and the scheduler stops the relation when (if) the evaluation returns.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>

namespace vantage::core {

class Watchdog {
 public:
  /// Called on the watchdog's own thread with one line per overrun.
  using Report = std::function<void(const std::string&)>;

  explicit Watchdog(Report report) : report_(std::move(report)) {}
  ~Watchdog();
  Watchdog(const Watchdog&) = delete;
  Watchdog& operator=(const Watchdog&) = delete;

  /// Watched from its construction to its destruction.
  class Watch {
   public:
    Watch(Watchdog* dog, std::uint64_t id) : dog_(dog), id_(id) {}
    Watch(Watch&& other) noexcept : dog_(other.dog_), id_(other.id_) { other.dog_ = nullptr; }
    Watch(const Watch&) = delete;
    Watch& operator=(const Watch&) = delete;
    Watch& operator=(Watch&&) = delete;
    ~Watch() {
      if (dog_) dog_->forget(id_);
    }

   private:
    Watchdog* dog_;
    std::uint64_t id_;
  };

  /// Watches one evaluation, described by @p what, given @p seconds. From any thread.
  [[nodiscard]] Watch watch(std::string what, double seconds);

 private:
  using Clock = std::chrono::steady_clock;
  struct Entry {
    std::string what;
    double seconds;
    Clock::time_point due;
  };
  void forget(std::uint64_t id);
  void run();

  Report report_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::uint64_t, Entry> entries_;  // running and not yet reported
  std::uint64_t next_ = 0;
  bool stop_ = false;
  std::thread thread_;  // started with the first watch
};

}  // namespace vantage::core

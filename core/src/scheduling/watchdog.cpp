#include "scheduling/watchdog.hpp"

#include <cstdio>
#include <sstream>
#include <vector>

namespace vantage::core {

Watchdog::~Watchdog() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

Watchdog::Watch Watchdog::watch(std::string what, double seconds) {
  std::lock_guard lock(mutex_);
  if (!thread_.joinable()) thread_ = std::thread([this] { run(); });
  const std::uint64_t id = next_++;
  const auto due = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  entries_.emplace(id, Entry{std::move(what), seconds, due});
  wake_.notify_all();
  return Watch(this, id);
}

void Watchdog::forget(std::uint64_t id) {
  std::lock_guard lock(mutex_);
  entries_.erase(id);
}

void Watchdog::run() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    auto next = Clock::time_point::max();
    for (const auto& [id, e] : entries_) next = std::min(next, e.due);
    if (next == Clock::time_point::max()) {
      wake_.wait(lock);
      continue;
    }
    if (Clock::now() < next) {
      wake_.wait_until(lock, next);
      continue;
    }
    // Each overrun is reported once; the report runs unlocked (it may take a while).
    std::vector<std::string> lines;
    const auto now = Clock::now();
    for (auto it = entries_.begin(); it != entries_.end();) {
      if (it->second.due <= now) {
        std::ostringstream line;
        line << it->second.what << " has run past its deadline of " << it->second.seconds
             << " s and is still running; the relation will not be scheduled again";
        lines.push_back(line.str());
        it = entries_.erase(it);
      } else {
        ++it;
      }
    }
    lock.unlock();
    for (const auto& l : lines) {
      if (report_) report_(l);
      else std::fprintf(stderr, "vantage: %s\n", l.c_str());
    }
    lock.lock();
  }
}

}  // namespace vantage::core

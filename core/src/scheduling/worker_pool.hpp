#pragma once
// A fixed set of threads that run the iterations of one loop at a time, with the calling
// thread taking part: the scheduler spreads the pairs of a concurrent relation over it.

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace vantage::core {

class WorkerPool {
 public:
  // @p threads in all, the caller included (at least 1: then every loop runs on the caller).
  explicit WorkerPool(unsigned threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  unsigned threads() const { return static_cast<unsigned>(workers_.size()) + 1; }

  // Runs @p task(i) for every i in [0, @p count), spread over the threads; returns when all
  // have run. @p task must not throw, and must be safe to run concurrently for distinct i.
  void forEach(std::size_t count, const std::function<void(std::size_t)>& task);

 private:
  void work();
  void drain();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, finished_;
  const std::function<void(std::size_t)>* task_ = nullptr;
  std::size_t count_ = 0;
  std::atomic<std::size_t> next_{0};
  std::size_t running_ = 0;      // workers still on the current loop
  std::size_t started_ = 0;      // workers that have begun to run
  std::uint64_t generation_ = 0;  // one per loop
  bool stop_ = false;
};

}  // namespace vantage::core

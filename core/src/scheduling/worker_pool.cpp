#include "scheduling/worker_pool.hpp"

namespace vantage::core {

WorkerPool::WorkerPool(unsigned threads) {
  for (unsigned k = 1; k < threads; ++k) workers_.emplace_back([this] { work(); });
  // Ready when constructed: every worker waits for work, holding no lock of the runtime's. A
  // process forked next (the mesh importer, a plugin probe) copies no thread mid-start, whose
  // allocator or thread-registry lock the child would wait on forever.
  std::unique_lock lock(mutex_);
  finished_.wait(lock, [this] { return started_ == workers_.size(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (auto& t : workers_) t.join();
}

void WorkerPool::drain() {
  for (std::size_t i = next_.fetch_add(1); i < count_; i = next_.fetch_add(1)) (*task_)(i);
}

void WorkerPool::forEach(std::size_t count, const std::function<void(std::size_t)>& task) {
  if (workers_.empty() || count < 2) {
    for (std::size_t i = 0; i < count; ++i) task(i);
    return;
  }
  {
    std::lock_guard lock(mutex_);
    task_ = &task;
    count_ = count;
    next_.store(0);
    running_ = workers_.size();
    ++generation_;
  }
  wake_.notify_all();
  drain();
  std::unique_lock lock(mutex_);
  finished_.wait(lock, [this] { return running_ == 0; });
  task_ = nullptr;
}

void WorkerPool::work() {
  std::uint64_t seen = 0;
  {
    std::lock_guard lock(mutex_);
    ++started_;
  }
  finished_.notify_all();
  while (true) {
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
    }
    drain();
    std::lock_guard lock(mutex_);
    if (--running_ == 0) finished_.notify_one();
  }
}

}  // namespace vantage::core

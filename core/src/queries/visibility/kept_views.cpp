#include "queries/visibility/kept_views.hpp"

namespace vantage::core {

void KeptView::reset(std::size_t cell_count) {
  cells.assign(cell_count, kMissed);
  occluders.clear();
  weight_by.assign(2, 0.0);
  count_by.assign(2, 0);
}

void KeptView::set(std::uint32_t cell, std::uint16_t code, double weight) {
  const std::uint16_t was = cells[cell];
  if (was == code) return;
  if (was != kMissed) {
    const std::size_t k = was - kOutside;
    // A kind left with no sample weighs nothing: no residue of the subtractions remains.
    weight_by[k] = --count_by[k] == 0 ? 0.0 : weight_by[k] - weight;
  }
  cells[cell] = code;
  if (code != kMissed) {
    const std::size_t k = code - kOutside;
    if (k >= weight_by.size()) {
      weight_by.resize(k + 1, 0.0);
      count_by.resize(k + 1, 0);
    }
    weight_by[k] += weight;
    ++count_by[k];
  }
}

std::uint16_t KeptView::hiddenBy(const EntityId& id) {
  for (std::size_t k = 0; k < occluders.size(); ++k)
    if (occluders[k] == id) return static_cast<std::uint16_t>(kSeen + k + 1);
  // A code is two bytes: past 65,533 occluders in one view (a grid of millions of samples
  // over a crowd), the last one named stands for the rest.
  if (occluders.size() >= 0xFFFFu - kSeen) return static_cast<std::uint16_t>(kSeen + occluders.size());
  occluders.push_back(id);
  return static_cast<std::uint16_t>(kSeen + occluders.size());
}

std::size_t KeptView::bytes() const {
  std::size_t n = sizeof(KeptView) + cells.capacity() * sizeof(std::uint16_t) + occluders.capacity() * sizeof(EntityId) +
                  weight_by.capacity() * sizeof(double) + count_by.capacity() * sizeof(int);
  for (const auto& o : occluders) n += o.capacity();
  return n;
}

KeptViews::Lease::Lease(KeptViews& owner, Key key, std::shared_ptr<Held> held)
    : owner_(&owner), key_(std::move(key)), held_(std::move(held)) {}

KeptViews::Lease::~Lease() {
  if (!held_) return;  // moved from
  const std::size_t bytes = held_->view.bytes();  // while the view is still this lease's
  lock_.unlock();
  owner_->release(key_, *held_, bytes);
}

KeptViews::Lease KeptViews::lease(const Key& key) {
  std::unique_lock lock(mutex_);
  ++leases_;
  auto it = views_.find(key);
  if (it == views_.end()) {
    if (evicted_.erase(key)) ++misses_;
    recency_.push_front(key);
    Slot slot{std::make_shared<Held>(), recency_.begin(), sizeof(KeptView)};
    bytes_ += slot.bytes;
    it = views_.emplace(key, std::move(slot)).first;
  } else {
    recency_.splice(recency_.begin(), recency_, it->second.recency);
  }
  // The view's data is the lease's alone. Locked after the map's lock is let go, so that a
  // wait for this view does not hold up leases of others.
  Lease out(*this, key, it->second.held);
  lock.unlock();
  out.lock_ = std::unique_lock<std::mutex>(out.held_->in_use);
  return out;
}

void KeptViews::release(const Key& key, const Held& held, std::size_t now) {
  std::lock_guard lock(mutex_);
  auto it = views_.find(key);
  if (it == views_.end() || it->second.held.get() != &held) return;  // evicted meanwhile
  bytes_ = bytes_ - it->second.bytes + now;
  it->second.bytes = now;
  // Beyond the bound the least recently used go, this one last.
  while (limit_ > 0 && bytes_ > limit_ && !recency_.empty()) {
    auto victim = views_.find(recency_.back());
    if (victim == it && views_.size() > 1) {
      recency_.splice(recency_.begin(), recency_, std::prev(recency_.end()));
      continue;
    }
    if (evicted_.size() > 100000) evicted_.clear();  // a count, not a store: bounded
    evicted_[victim->first] = true;
    ++evictions_;
    const bool self = victim == it;
    erase(victim);
    if (self) break;
  }
}

KeptViews::Map::iterator KeptViews::erase(Map::iterator it) {
  bytes_ -= it->second.bytes;
  recency_.erase(it->second.recency);
  return views_.erase(it);
}

void KeptViews::setLimit(std::size_t bytes) {
  std::lock_guard lock(mutex_);
  limit_ = bytes;
}

std::size_t KeptViews::limit() const {
  std::lock_guard lock(mutex_);
  return limit_;
}

KeptViews::Stats KeptViews::stats() const {
  std::lock_guard lock(mutex_);
  return {bytes_, views_.size(), leases_, evictions_, misses_};
}

}  // namespace vantage::core

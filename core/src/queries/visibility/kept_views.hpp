#pragma once
// Kept views: what each view of each target showed at its last evaluation, so that the next
// one recasts only the rays that motions may have changed. Bounded in memory: beyond the
// limit, the least recently used views go (and are traced anew when next asked for).

#include <cstdint>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <vector>

#include "vantage/sdk/types.hpp"

namespace vantage::core {

using sdk::EntityId;

// One view of one target: what each sample of the grid traced met, one code a cell, and
// the summed weight and count of each kind, so that a tally reads a few sums and a refresh
// moves only the samples it recasts. Two bytes a sample: the weights are the window's and
// are recomputed for the few samples a refresh moves.
struct KeptView {
  // A cell's code: not part of the target's projection; part of it outside the field; seen;
  // kSeen + k: hidden by occluders[k - 1].
  static constexpr std::uint16_t kMissed = 0, kOutside = 1, kSeen = 2;

  std::uint64_t epoch = 0;  // the ray scene's, when last brought up to date
  sdk::Pose view = sdk::Pose::Identity();
  int full_axis = 0;         // samples per axis configured then
  int samples_per_axis = 0;  // of the grid traced (the coarse one when it sufficed)
  std::vector<std::uint16_t> cells;  // by index into the grid's directions
  std::vector<EntityId> occluders;
  // By code - kOutside: the summed weight (relative solid angle) and count of the samples.
  std::vector<double> weight_by;
  std::vector<int> count_by;

  // Every cell kMissed, nothing counted, no occluder.
  void reset(std::size_t cell_count);
  // Cell @p cell now met @p code (its sample weighing @p weight): the sums follow.
  void set(std::uint32_t cell, std::uint16_t code, double weight);
  // The code of a sample hidden by @p id.
  std::uint16_t hiddenBy(const EntityId& id);
  // Bytes it holds, for the memory bound.
  std::size_t bytes() const;
};

class KeptViews {
  struct Held {
    std::mutex in_use;  // held by the view's one lease
    KeptView view;
  };

 public:
  // By viewer, target, field shape and extents, and ignored parts.
  using Key = std::tuple<EntityId, EntityId, int, double, double, std::string>;

  // A view in use: locked for its user alone until released (a query of another view runs
  // alongside; two queries of the same view take turns).
  class Lease {
   public:
    KeptView& operator*() const { return held_->view; }
    KeptView* operator->() const { return &held_->view; }
    ~Lease();
    Lease(Lease&&) = default;
    Lease(const Lease&) = delete;

   private:
    friend class KeptViews;
    Lease(KeptViews& owner, Key key, std::shared_ptr<Held> held);
    KeptViews* owner_;
    Key key_;
    std::shared_ptr<Held> held_;  // outlives an eviction of its slot meanwhile
    std::unique_lock<std::mutex> lock_;
  };

  // The view kept under @p key (new and empty when there is none), leased to the caller.
  Lease lease(const Key& key);
  // Drops the views of viewers or targets @p gone says are gone.
  template <class Gone>
  void forget(Gone&& gone) {
    std::lock_guard lock(mutex_);
    for (auto it = views_.begin(); it != views_.end();) {
      if (gone(std::get<0>(it->first)) || gone(std::get<1>(it->first))) it = erase(it);
      else ++it;
    }
  }

  // The bound, in bytes (0: none). Takes effect at the next release.
  void setLimit(std::size_t bytes);
  std::size_t limit() const;
  // What the kept views hold now, and how often a view was asked for that had been
  // dropped for the bound (traced anew).
  struct Stats {
    std::size_t bytes = 0, views = 0;
    std::uint64_t leases = 0, evictions = 0, misses_after_eviction = 0;
  };
  Stats stats() const;

 private:
  struct Slot {
    std::shared_ptr<Held> held;
    std::list<Key>::iterator recency;
    std::size_t bytes = 0;
  };
  using Map = std::map<Key, Slot>;
  Map::iterator erase(Map::iterator it);
  void release(const Key& key, const Held& held, std::size_t bytes);

  mutable std::mutex mutex_;  // guards everything below; a view's own data is guarded by its lease
  Map views_;
  std::list<Key> recency_;  // most recent first
  std::map<Key, bool> evicted_;  // keys dropped for the bound, to count misses they cause
  std::size_t limit_ = 0, bytes_ = 0;
  std::uint64_t leases_ = 0, evictions_ = 0, misses_ = 0;
};

}  // namespace vantage::core

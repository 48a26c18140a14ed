#include "world/spatial_grid.hpp"

#include <algorithm>
#include <cmath>

#include "world/scene.hpp"

namespace vantage::core {

std::int64_t SpatialGrid::index(double x) {
  // Positions are bounded (vantage/bounds.hpp: within 10 km) and finite; the clamp keeps a
  // key in its 21 bits whatever comes.
  const double i = std::floor(x / kCell);
  return static_cast<std::int64_t>(std::clamp(i, -1048575.0, 1048575.0));
}

std::uint64_t SpatialGrid::key(std::int64_t i, std::int64_t j, std::int64_t k) {
  constexpr std::int64_t kOffset = 1 << 20;
  constexpr std::uint64_t kMask = (1u << 21) - 1;
  return (std::uint64_t(i + kOffset) & kMask) | ((std::uint64_t(j + kOffset) & kMask) << 21) |
         ((std::uint64_t(k + kOffset) & kMask) << 42);
}

SpatialGrid::Item SpatialGrid::itemOf(const Entity& e) {
  return {e.world_box, 0.5 * e.world_box.size().norm(), &e, sdk::isAgent(e.kind)};
}

void SpatialGrid::refreshReach(Cell& cell) {
  cell.reach = 0.0;
  for (const Item& item : cell.items)
    cell.reach = std::max(cell.reach, (item.box.center() - cell.centre).norm() + item.radius);
}

void SpatialGrid::near(const sdk::Aabb& region, std::vector<const Entity*>& out) const {
  // A box no larger than kLargest that meets the region has its centre within kLargest / 2.
  const sdk::Aabb centres = region.expanded(0.5 * kLargest);
  const std::int64_t i0 = index(centres.min.x()), i1 = index(centres.max.x());
  const std::int64_t j0 = index(centres.min.y()), j1 = index(centres.max.y());
  const std::int64_t k0 = index(centres.min.z()), k1 = index(centres.max.z());
  auto take = [&](const Cell& cell) {
    for (const Item& item : cell.items)
      if (item.box.intersects(region)) out.push_back(item.entity);
  };
  const double span = double(i1 - i0 + 1) * double(j1 - j0 + 1) * double(k1 - k0 + 1);
  if (span > double(cells_.size())) {
    // A region wider than the occupied cells: each occupied cell tested instead.
    for (const Cell& cell : cells_) {
      const std::int64_t i = index(cell.centre.x()), j = index(cell.centre.y()), k = index(cell.centre.z());
      if (i >= i0 && i <= i1 && j >= j0 && j <= j1 && k >= k0 && k <= k1) take(cell);
    }
    return;
  }
  for (std::int64_t i = i0; i <= i1; ++i)
    for (std::int64_t j = j0; j <= j1; ++j)
      for (std::int64_t k = k0; k <= k1; ++k)
        if (auto it = cell_at_.find(key(i, j, k)); it != cell_at_.end()) take(cells_[it->second]);
}

void SpatialGrid::place(const Entity& e) {
  remove(e);
  const Item item = itemOf(e);
  if (!(item.box.largestDimension() <= kLargest)) {  // NaN-safe: anything unsure is large
    large_.push_back(item);
    filed_[&e] = kLargeKey;
    return;
  }
  const Vec3 c = item.box.center();
  const std::int64_t i = index(c.x()), j = index(c.y()), k = index(c.z());
  const std::uint64_t at = key(i, j, k);
  auto [slot, fresh] = cell_at_.emplace(at, cells_.size());
  if (fresh) {
    cells_.emplace_back();
    cells_.back().centre = (Vec3(double(i), double(j), double(k)) + Vec3::Constant(0.5)) * kCell;
  }
  Cell& cell = cells_[slot->second];
  cell.items.push_back(item);
  cell.reach = std::max(cell.reach, (c - cell.centre).norm() + item.radius);
  filed_[&e] = at;
}

void SpatialGrid::remove(const Entity& e) {
  auto where = filed_.find(&e);
  if (where == filed_.end()) return;
  auto drop = [&](std::vector<Item>& list) {
    auto it = std::find_if(list.begin(), list.end(), [&](const Item& item) { return item.entity == &e; });
    if (it == list.end()) return;
    *it = list.back();
    list.pop_back();
  };
  if (where->second == kLargeKey) {
    drop(large_);
  } else if (auto slot = cell_at_.find(where->second); slot != cell_at_.end()) {
    const std::size_t index = slot->second;
    Cell& cell = cells_[index];
    drop(cell.items);
    if (!cell.items.empty()) {
      refreshReach(cell);
    } else {
      // The last cell takes the empty one's place.
      cell_at_.erase(slot);
      if (index + 1 != cells_.size()) {
        const Vec3 moved = cells_.back().centre;
        cells_[index] = std::move(cells_.back());
        cell_at_[key(SpatialGrid::index(moved.x()), SpatialGrid::index(moved.y()), SpatialGrid::index(moved.z()))] = index;
      }
      cells_.pop_back();
    }
  }
  filed_.erase(where);
}

}  // namespace vantage::core

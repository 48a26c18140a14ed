#pragma once
// A uniform grid over the scene's entities, by the centre of their world boxes: which entities
// may lie in a region, or along a line of sight, without a pass over the whole scene. An
// update that moves three objects of twenty thousand asks a few cells, not every entity.

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "vantage/entities.hpp"

namespace vantage::core {

struct Entity;

class SpatialGrid {
 public:
  /// The side of a cell, metres.
  static constexpr double kCell = 1.0;
  /// Entities larger than this along any axis (floors, walls, rooms) are kept aside, in
  /// large(), so that every entity in a cell lies within kLargest / 2 of its centre's cell.
  static constexpr double kLargest = 2.0;

  /// An entity as filed: its world box when filed, and the half-diagonal of that box.
  struct Item {
    sdk::Aabb box;
    double radius = 0.0;
    const Entity* entity = nullptr;
    bool agent = false;
  };
  struct Cell {
    Vec3 centre = Vec3::Zero();
    // How far from the centre the boxes filed here reach: for each, the distance of its centre
    // plus its half-diagonal (the ball of this radius holds every one's bounding sphere).
    double reach = 0.0;
    std::vector<Item> items;
  };

  /// Files @p e (new, or moved: its world box read now); the entity must stay at this address
  /// until removed.
  void place(const Entity& e);
  void remove(const Entity& e);

  /// Appends to @p out every entity no larger than kLargest whose box meets @p region, once
  /// each. Large entities are not among them: see large().
  void near(const sdk::Aabb& region, std::vector<const Entity*>& out) const;
  /// Every occupied cell, contiguous: searches along lines of sight read them all quickly.
  const std::vector<Cell>& cells() const { return cells_; }
  /// The entities larger than kLargest.
  const std::vector<Item>& large() const { return large_; }

 private:
  static std::int64_t index(double x);
  static std::uint64_t key(std::int64_t i, std::int64_t j, std::int64_t k);
  static Item itemOf(const Entity& e);
  static void refreshReach(Cell& cell);

  std::vector<Cell> cells_;
  std::unordered_map<std::uint64_t, std::size_t> cell_at_;  // key -> index in cells_
  std::vector<Item> large_;
  // Where each entity is filed: a cell's key, or kLargeKey.
  static constexpr std::uint64_t kLargeKey = ~std::uint64_t{0};
  std::unordered_map<const Entity*, std::uint64_t> filed_;
};

}  // namespace vantage::core

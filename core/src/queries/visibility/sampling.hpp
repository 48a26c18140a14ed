#pragma once
// Where visibility casts its rays: a window over the target's projection (about N x N rays
// at any size and distance) or the whole sphere, field-of-view tests, and the conservative
// line-of-sight tests the culling of rays and pairs relies on.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "vantage/sdk/scene_view.hpp"
#include "vantage/sdk/types.hpp"

namespace vantage::core {

using sdk::Pose;
using sdk::Vec3;

// Whether a unit direction in the view frame (x forward, y left, z up) is inside a field.
// The angle bounds are turned into cosine and tangent bounds once per view: no trigonometry
// per ray.
class FieldTest {
 public:
  explicit FieldTest(const sdk::ViewField& field) {
    const double rad = M_PI / 180.0;
    cone_ = field.shape == sdk::ViewField::Shape::Cone;
    const double half_h = 0.5 * field.horizontal_deg * rad, half_v = 0.5 * field.vertical_deg * rad;
    cos_half_ = std::cos(std::min(half_h, M_PI));
    // Beyond a right angle the bound is on the directions behind: a direction is outside
    // when it points backwards within (180 deg - half) of straight back.
    wide_ = half_h >= 0.5 * M_PI;
    all_azimuths_ = half_h >= M_PI;
    tan_h_ = wide_ ? (all_azimuths_ ? 0.0 : std::tan(M_PI - half_h)) : std::tan(half_h);
    all_elevations_ = half_v >= 0.5 * M_PI;
    tan_v_ = all_elevations_ ? 0.0 : std::tan(half_v);
  }

  bool contains(const Vec3& local) const {
    if (cone_) return local.x() >= cos_half_;
    if (wide_) {
      if (!all_azimuths_ && local.x() < 0 && std::abs(local.y()) < -local.x() * tan_h_) return false;
    } else if (local.x() <= 0 || std::abs(local.y()) > local.x() * tan_h_) {
      return false;
    }
    return all_elevations_ || std::abs(local.z()) <= std::sqrt(local.x() * local.x() + local.y() * local.y()) * tan_v_;
  }

 private:
  bool cone_ = false, wide_ = false, all_azimuths_ = false, all_elevations_ = false;
  double cos_half_ = 0, tan_h_ = 0, tan_v_ = 0;
};

// Distance from point p to segment [a, b].
inline double segmentDistance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}
// Whether no point of @p box can be inside the field seen from @p view (conservative: false
// when unsure).
bool outsideField(const sdk::Aabb& box, const Pose& view, const sdk::ViewField& field);
// The stretch [t0, t1] of the segment o + t d, 0 <= t <= @p length, inside @p box (slab
// test), or nullopt when the segment misses it.
inline std::optional<std::pair<double, double>> clipToBox(const Vec3& o, const Vec3& d, double length, const sdk::Aabb& box) {
  double t0 = 0, t1 = length;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-15) {
      if (o[a] < box.min[a] || o[a] > box.max[a]) return std::nullopt;
      continue;
    }
    double near = (box.min[a] - o[a]) / d[a], far = (box.max[a] - o[a]) / d[a];
    if (near > far) std::swap(near, far);
    t0 = std::max(t0, near), t1 = std::min(t1, far);
    if (t0 > t1) return std::nullopt;
  }
  return std::pair{t0, t1};
}
// Whether @p box may lie on a line of sight from @p from to any point of @p target
// (conservative).
inline bool mayCross(const Vec3& from, const sdk::Aabb& target, const sdk::Aabb& box) {
  return segmentDistance(box.center(), from, target.center()) <=
         0.5 * target.size().norm() + 0.5 * box.size().norm() + 1e-6;
}

// The image plane of a sampling window: cell (i, j) of n x n.
struct Window {
  bool valid = false;  // false when the eye is inside the box's extent
  int n = 0;
  int fine = 0;  // when twice n, the grid is nested in that one (see direction)
  Vec3 forward = Vec3::UnitX(), u = Vec3::UnitY(), w = Vec3::UnitZ();
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  // The unit direction of cell (i, j)'s sample, and its solid-angle weight.
  Vec3 direction(int i, int j, double& weight) const;
  // Of a nested grid: which child (0 or 1 per axis) of cell (i, j) holds its sample, and
  // the index in the fine grid of sample k.
  static std::pair<int, int> nestedChild(int i, int j);
  std::uint32_t fineIndex(std::uint32_t k) const;
  // The cells {i0, i1, j0, j1} whose rays may meet @p box; nullopt for any.
  std::optional<std::array<int, 4>> cellsCovering(const Vec3& eye, const sdk::Aabb& box) const;
};
Window windowOf(const Vec3& eye, const sdk::Aabb& box, int n, int fine = 0);

// Sample directions from an eye over a box's projection, with each one's solid-angle
// weight; `window` is false when the eye is inside the box's extent and the directions
// cover the whole sphere.
struct Sampling {
  bool window = false;
  std::vector<Vec3> directions;
  std::vector<double> weights;
};
// With @p fine twice @p samples_per_axis, each sample is one of the @p fine grid's.
Sampling samplingDirections(const Vec3& eye, const sdk::Aabb& box, int samples_per_axis, int fine = 0);

}  // namespace vantage::core

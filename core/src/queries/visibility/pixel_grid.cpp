// The paper's method: a fixed pixel grid over the view's field, the target's pixels alone
// against its pixels in the scene. Kept for comparisons (vantage-bench) and accuracy tests.
#include <cmath>

#include "queries/geometry.hpp"
#include "queries/visibility/tally.hpp"

namespace vantage::core {

sdk::Visibility Geometry::pixelGridVisibility(const EntityId& viewer, const sdk::Viewpoint& from,
                                              const EntityId& target, const sdk::Aabb& box, double threshold) const {
  // Pixels evenly spaced in azimuth and elevation over the field (x forward, y left, z up
  // in the view frame): column i from the left edge, row j from the top.
  const double rad = M_PI / 180.0;
  const bool cone = from.field.shape == sdk::ViewField::Shape::Cone;
  const double half_h = std::min(0.5 * from.field.horizontal_deg, 180.0) * rad;
  const double half_v = std::min(cone ? half_h : 0.5 * from.field.vertical_deg * rad, 0.5 * M_PI);
  const int width = grid_width_, height = grid_height_;
  const Vec3 eye = from.pose.translation();
  const Eigen::Matrix3d to_view = from.pose.linear().transpose();
  Tally tally;
  // The target's pixels lie within the angular bounds of its box's corners (a rasterizer's
  // bounds); when the box is behind or around the eye, anywhere.
  int i0 = 0, i1 = width - 1, j0 = 0, j1 = height - 1;
  double az0 = std::numeric_limits<double>::infinity(), az1 = -az0, el0 = az0, el1 = -az0;
  bool bounded = true;
  for (int c = 0; c < 8 && bounded; ++c) {
    const Vec3 corner(c & 1 ? box.max.x() : box.min.x(), c & 2 ? box.max.y() : box.min.y(), c & 4 ? box.max.z() : box.min.z());
    const Vec3 local = to_view * (corner - eye);
    if (local.x() <= 1e-9) bounded = false;  // azimuths could wrap around
    const double az = std::atan2(local.y(), local.x()), el = std::atan2(local.z(), std::hypot(local.x(), local.y()));
    az0 = std::min(az0, az), az1 = std::max(az1, az), el0 = std::min(el0, el), el1 = std::max(el1, el);
  }
  if (bounded) {
    if (az0 > half_h || az1 < -half_h || el0 > half_v || el1 < -half_v) return tally.result(threshold);  // off the grid
    auto column = [&](double az) { return static_cast<int>(std::floor((half_h - az) / (2 * half_h) * width)); };
    auto row = [&](double el) { return static_cast<int>(std::floor((half_v - el) / (2 * half_v) * height)); };
    i0 = std::clamp(column(az1), 0, width - 1), i1 = std::clamp(column(az0), 0, width - 1);
    j0 = std::clamp(row(el1), 0, height - 1), j1 = std::clamp(row(el0), 0, height - 1);
  }
  std::vector<Vec3> directions;
  for (int i = i0; i <= i1; ++i)
    for (int j = j0; j <= j1; ++j) {
      const double az = half_h - (i + 0.5) * 2 * half_h / width, el = half_v - (j + 0.5) * 2 * half_v / height;
      const Vec3 local(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      if (cone && std::acos(std::clamp(local.x(), -1.0, 1.0)) > half_h) continue;
      directions.push_back(from.pose.linear() * local);
    }
  std::vector<std::uint32_t> all(directions.size());
  for (std::uint32_t k = 0; k < all.size(); ++k) all[k] = k;
  std::vector<char> alone;
  rays_.hitsAloneBatch(target, eye, directions, all, alone);  // the target rendered alone
  std::vector<std::uint32_t> mine;
  for (std::uint32_t k = 0; k < all.size(); ++k)
    if (alone[k]) mine.push_back(k);
  std::vector<const EntityId*> hits;
  std::vector<float> distances;
  rays_.castBatch(eye, directions, mine, viewer, from.ignored_parts, hits, &distances);  // and with the scene
  for (std::size_t k = 0; k < mine.size(); ++k) {
    ++tally.samples;
    tally.total += 1, tally.in_field += 1;
    if (!hits[k] || *hits[k] == target || supportAtContact(target, box, eye, directions[mine[k]], distances[k]))
      tally.visible += 1;
    else tally.hidden_by[*hits[k]] += 1;
  }
  return tally.result(threshold);
}

}  // namespace vantage::core

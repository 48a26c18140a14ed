#include "queries/visibility/sampling.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace vantage::core {

// Whether no point of @p box can be inside the field seen from @p view (conservative: false
// when unsure). The box's bounding sphere is tested against a cone holding the field.
bool outsideField(const sdk::Aabb& box, const Pose& view, const sdk::ViewField& field) {
  const Vec3 d = box.center() - view.translation();
  const double distance = d.norm(), radius = 0.5 * box.size().norm();
  if (distance <= radius) return false;
  const double rad = M_PI / 180.0;
  double half = 0.5 * field.horizontal_deg * rad;
  if (field.shape == sdk::ViewField::Shape::Rectangle) {
    const double h = 0.5 * field.horizontal_deg * rad, v = 0.5 * field.vertical_deg * rad;
    if (h >= 0.5 * M_PI || v >= 0.5 * M_PI) return false;
    half = std::acos(std::cos(h) * std::cos(v));  // the field's corner is its farthest direction
  }
  if (half >= M_PI) return false;
  const Vec3 local = view.linear().transpose() * (d / distance);
  const double off_axis = std::acos(std::clamp(local.x(), -1.0, 1.0));
  return off_axis - std::asin(radius / distance) > half;
}



Window windowOf(const Vec3& eye, const sdk::Aabb& box, int n, int fine) {
  // A virtual camera aimed at the target's centre whose image plane just covers the target's
  // box, so that the target gets ~N^2 rays at any size and distance.
  Window out;
  out.n = n;
  out.fine = fine;
  out.forward = box.center() - eye;
  const double distance = out.forward.norm();
  out.valid = distance > 1e-9;
  if (!out.valid) return out;
  out.forward /= distance;
  out.u = out.forward.unitOrthogonal();
  out.w = out.forward.cross(out.u);
  out.x0 = out.y0 = std::numeric_limits<double>::infinity();
  out.x1 = out.y1 = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < 8 && out.valid; ++i) {
    const Vec3 corner(i & 1 ? box.max.x() : box.min.x(), i & 2 ? box.max.y() : box.min.y(),
                      i & 4 ? box.max.z() : box.min.z());
    const Vec3 d = corner - eye;
    const double z = d.dot(out.forward);
    if (z < 1e-3 * distance) out.valid = false;  // the eye is at or inside the box's extent
    out.x0 = std::min(out.x0, d.dot(out.u) / z), out.x1 = std::max(out.x1, d.dot(out.u) / z);
    out.y0 = std::min(out.y0, d.dot(out.w) / z), out.y1 = std::max(out.y1, d.dot(out.w) / z);
  }
  return out;
}

std::pair<int, int> Window::nestedChild(int i, int j) {
  const auto h = static_cast<std::uint32_t>(i * 2246822519u ^ j * 3266489917u) * 668265263u;
  return {(h >> 13) & 1, (h >> 17) & 1};
}

std::uint32_t Window::fineIndex(std::uint32_t k) const {
  const int i = static_cast<int>(k) / n, j = static_cast<int>(k) % n;
  const auto [a, b] = nestedChild(i, j);
  return static_cast<std::uint32_t>((2 * i + a) * fine + 2 * j + b);
}

Vec3 Window::direction(int i, int j, double& weight) const {
  // One ray per cell at a fixed pseudo-random place in it (stratified sampling): edges that
  // line up with the grid no longer cost a whole row of cells. A grid nested in one twice as
  // fine takes the sample of one of its cell's four children, so that the fine pass after it
  // reuses its rays.
  int gi = i, gj = j, gn = n;
  if (fine == 2 * n) {
    const auto [a, b] = nestedChild(i, j);
    gi = 2 * i + a, gj = 2 * j + b, gn = fine;
  }
  const auto h = static_cast<std::uint32_t>(gi * 73856093u ^ gj * 19349663u) * 2654435761u;
  const double jx = ((h >> 8) & 0xFFFF) / 65536.0, jy = ((h >> 24) | ((h & 0xFF) << 8)) / 65536.0;
  const double x = x0 + (x1 - x0) * (gi + jx) / gn, y = y0 + (y1 - y0) * (gj + jy) / gn;
  const Vec3 d = forward + x * u + y * w;
  const double norm = d.norm();
  weight = 1.0 / (norm * norm * norm);  // solid angle of a plane cell
  return d / norm;
}

std::optional<std::array<int, 4>> Window::cellsCovering(const Vec3& eye, const sdk::Aabb& box) const {
  // A ray meets the box in front of the eye only through the box's projection on the image
  // plane, inside the bounds of its projected corners: the cells over those bounds, with a
  // cell of margin.
  if (!valid) return std::nullopt;
  double bx0 = std::numeric_limits<double>::infinity(), bx1 = -bx0, by0 = bx0, by1 = -bx0;
  for (int c = 0; c < 8; ++c) {
    const Vec3 corner(c & 1 ? box.max.x() : box.min.x(), c & 2 ? box.max.y() : box.min.y(),
                      c & 4 ? box.max.z() : box.min.z());
    const Vec3 d = corner - eye;
    const double z = d.dot(forward);
    if (z <= 1e-9) return std::nullopt;  // reaches behind the image plane: any cell
    bx0 = std::min(bx0, d.dot(u) / z), bx1 = std::max(bx1, d.dot(u) / z);
    by0 = std::min(by0, d.dot(w) / z), by1 = std::max(by1, d.dot(w) / z);
  }
  auto cell = [&](double v, double lo, double hi) {
    return static_cast<int>(std::floor(std::clamp((v - lo) / (hi - lo), -1.0, 2.0) * n));
  };
  return std::array<int, 4>{cell(bx0, x0, x1) - 1, cell(bx1, x0, x1) + 1, cell(by0, y0, y1) - 1, cell(by1, y0, y1) + 1};
}

Sampling samplingDirections(const Vec3& eye, const sdk::Aabb& box, int n, int fine) {
  Sampling out;
  const Window window = windowOf(eye, box, n, fine);
  out.window = window.valid;
  if (out.window) {
    out.directions.reserve(static_cast<std::size_t>(n * n));
    out.weights.reserve(static_cast<std::size_t>(n * n));
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        double weight = 0;
        out.directions.push_back(window.direction(i, j, weight));
        out.weights.push_back(weight);
      }
  } else {
    // Too close for a window: directions spread evenly over the whole sphere.
    const int count = 4 * n * n;
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < count; ++i) {
      const double z = 1.0 - 2.0 * (i + 0.5) / count, r = std::sqrt(1.0 - z * z);
      out.directions.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
      out.weights.push_back(1.0);
    }
  }
  return out;
}

}  // namespace vantage::core

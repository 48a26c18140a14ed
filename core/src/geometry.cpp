#include "geometry.hpp"

#include <fcl/narrowphase/distance.h>

#include <fcl/fcl.h>

#include <algorithm>
#include <chrono>
#include <set>
#include <cmath>

namespace vantage::core {
namespace {
template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

std::shared_ptr<fcl::CollisionGeometry<double>> makeGeometry(const Shape& shape) {
  using Ptr = std::shared_ptr<fcl::CollisionGeometry<double>>;
  return std::visit(
      Overloaded{
          // An entity without geometry is a point for distance purposes.
          [](const sdk::NoShape&) -> Ptr { return std::make_shared<fcl::Sphered>(1e-6); },
          [](const sdk::BoxShape& b) -> Ptr {
            return std::make_shared<fcl::Boxd>(b.size.x(), b.size.y(), b.size.z());
          },
          [](const sdk::CylinderShape& c) -> Ptr {
            return std::make_shared<fcl::Cylinderd>(c.radius, c.height);
          },
          [](const sdk::SphereShape& s) -> Ptr { return std::make_shared<fcl::Sphered>(s.radius); },
          [](const sdk::MeshShape& m) -> Ptr {
            auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
            std::vector<fcl::Triangle> triangles;
            triangles.reserve(m.triangles.size());
            for (const auto& t : m.triangles) triangles.emplace_back(t[0], t[1], t[2]);
            model->beginModel();
            model->addSubModel(m.vertices, triangles);
            model->endModel();
            return model;
          },
      },
      shape);
}
}  // namespace

Geometry::~Geometry() = default;

std::shared_ptr<fcl::CollisionGeometry<double>> Geometry::geometryOf(const Entity& e) const {
  std::lock_guard lock(fcl_mutex_);
  Cached& c = cache_[e.id];
  if (!c.geometry || c.shape_revision != e.shape_revision) {
    c.geometry = makeGeometry(e.shape);
    c.shape_revision = e.shape_revision;
  }
  return c.geometry;
}

double Geometry::distance(const EntityId& a, const EntityId& b) const {
  // Through the view, so that dependency audits see the pose and shape reads.
  (void)scene_.box(a);
  (void)scene_.box(b);
  const Entity& ea = scene_.entity(a);
  const Entity& eb = scene_.entity(b);
  fcl::CollisionObjectd oa(geometryOf(ea), ea.pose);
  fcl::CollisionObjectd ob(geometryOf(eb), eb.pose);
  fcl::DistanceRequestd request;
  request.enable_nearest_points = false;
  request.gjk_solver_type = fcl::GST_LIBCCD;
  fcl::DistanceResultd result;
  fcl::distance(&oa, &ob, request, result);
  return std::max(0.0, result.min_distance);
}

std::optional<EntityId> Geometry::alongAxis(const EntityId& viewer, const sdk::Viewpoint& from) const {
  (void)scene_.pose(viewer);  // the reads, for dependency audits
  rays_.sync(scene_);
  const Vec3 forward = from.pose.linear().col(0);
  const auto hit = rays_.cast(from.pose.translation(), forward.normalized(), viewer, from.ignored_parts);
  if (!hit) return std::nullopt;
  return *hit->entity;
}

std::optional<sdk::Viewpoint> Geometry::viewpoint(const EntityId& agent, sdk::ViewKind kind) const {
  const Entity& e = scene_.entity(agent);
  if (!e.body) throw std::out_of_range("'" + agent + "' is not an agent: it has no viewpoint");
  (void)scene_.pose(agent);  // the reads, for dependency audits
  (void)scene_.shape(agent);
  (void)scene_.agent(agent);
  switch (kind) {
    case sdk::ViewKind::Eyes: return e.body->eyes;
    case sdk::ViewKind::Attention: return e.body->attention;
    case sdk::ViewKind::Pointing: return e.body->pointing;
  }
  return std::nullopt;
}

namespace {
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
    // Beyond a right angle the tangent bound no longer holds: such fields keep atan2.
    wide_ = half_h >= 0.5 * M_PI;
    half_h_ = half_h;
    tan_h_ = wide_ ? 0.0 : std::tan(half_h);
    all_elevations_ = half_v >= 0.5 * M_PI;
    tan_v_ = all_elevations_ ? 0.0 : std::tan(half_v);
  }

  bool contains(const Vec3& local) const {
    if (cone_) return local.x() >= cos_half_;
    if (wide_) {
      if (std::abs(std::atan2(local.y(), local.x())) > half_h_) return false;
    } else if (local.x() <= 0 || std::abs(local.y()) > local.x() * tan_h_) {
      return false;
    }
    return all_elevations_ || std::abs(local.z()) <= std::sqrt(local.x() * local.x() + local.y() * local.y()) * tan_v_;
  }

 private:
  bool cone_ = false, wide_ = false, all_elevations_ = false;
  double cos_half_ = 0, half_h_ = 0, tan_h_ = 0, tan_v_ = 0;
};

// Distance from point p to segment [a, b].
double segmentDistance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}
}  // namespace

namespace {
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
}  // namespace

Geometry::Window Geometry::windowOf(const Vec3& eye, const sdk::Aabb& box, int n, int fine) {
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

std::pair<int, int> Geometry::Window::nestedChild(int i, int j) {
  const auto h = static_cast<std::uint32_t>(i * 2246822519u ^ j * 3266489917u) * 668265263u;
  return {(h >> 13) & 1, (h >> 17) & 1};
}

std::uint32_t Geometry::Window::fineIndex(std::uint32_t k) const {
  const int i = static_cast<int>(k) / n, j = static_cast<int>(k) % n;
  const auto [a, b] = nestedChild(i, j);
  return static_cast<std::uint32_t>((2 * i + a) * fine + 2 * j + b);
}

Vec3 Geometry::Window::direction(int i, int j, double& weight) const {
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

std::optional<std::array<int, 4>> Geometry::Window::cellsCovering(const Vec3& eye, const sdk::Aabb& box) const {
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

Geometry::Sampling Geometry::samplingDirections(const Vec3& eye, const sdk::Aabb& box, int n, int fine) {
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

// The shares of the target's projection, from per-ray weights.
struct Geometry::Tally {
  double total = 0, in_field = 0, visible = 0;
  std::map<EntityId, double> hidden_by;
  int samples = 0;

  sdk::Visibility result(double threshold) const {
    sdk::Visibility out;
    out.samples = samples;
    if (total > 0) {
      out.ratio = visible / total;
      out.in_field = in_field / total;
      for (const auto& [id, weight] : hidden_by) out.occluders.emplace_back(id, weight / total);
      std::sort(out.occluders.begin(), out.occluders.end(), [](const auto& a, const auto& b) {
        return a.second > b.second || (a.second == b.second && a.first < b.first);
      });
    }
    if (out.in_field <= 0.0) out.status = sdk::Visibility::Status::OutOfField;
    else if (out.ratio > threshold) out.status = sdk::Visibility::Status::Seen;
    else if (!out.occluders.empty()) out.status = sdk::Visibility::Status::Occluded;
    else out.status = sdk::Visibility::Status::OutOfField;
    return out;
  }
};

namespace {
// The stretch [t0, t1] of the segment o + t d, 0 <= t <= @p length, inside @p box (slab
// test), or nullopt when the segment misses it.
std::optional<std::pair<double, double>> clipToBox(const Vec3& o, const Vec3& d, double length, const sdk::Aabb& box) {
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

// Whether @p box may lie on a line of sight from @p from to any point of @p target: every
// such line lies in the capsule of the target's bounding radius around the segment to its
// centre (a conservative test).
bool mayCross(const Vec3& from, const sdk::Aabb& target, const sdk::Aabb& box) {
  return segmentDistance(box.center(), from, target.center()) <=
         0.5 * target.size().norm() + 0.5 * box.size().norm() + 1e-6;
}
}  // namespace

void Geometry::traceSamples(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                            const sdk::Aabb& box, const Sampling& sampling, ViewCache& entry, const Known* known,
                            std::vector<std::uint32_t>* outside) const {
  const Vec3 eye = from.pose.translation();
  const Eigen::Matrix3d to_view = from.pose.linear().transpose();
  entry.samples.clear();
  entry.weights.clear();
  entry.seen_by.clear();
  entry.occluders.clear();
  entry.outside_weight = 0;
  entry.outside_samples = 0;
  const FieldTest field(from.field);
  std::vector<std::uint32_t> in_view, out_of_view;
  for (std::uint32_t k = 0; k < sampling.directions.size(); ++k) {
    const int was = known ? known->result[k] : Known::kUnknown;
    if (was == Known::kUnknown) {
      (field.contains(to_view * sampling.directions[k]) ? in_view : out_of_view).push_back(k);
    } else if (was == Known::kOutside) {
      ++entry.outside_samples;
      entry.outside_weight += sampling.weights[k];
      if (outside) outside->push_back(k);
    } else if (was >= 0) {
      entry.samples.push_back(k);
      entry.weights.push_back(static_cast<float>(sampling.weights[k]));
      entry.seen_by.push_back(was == 0 ? 0 : entry.occluderIndex(known->occluders[static_cast<std::size_t>(was) - 1]));
    }
  }

  // In the field, the scene ray comes first: when it meets the target, the target alone is
  // met too; when it meets nothing, the target is not on that ray. Only a ray stopped by
  // something else needs the target-alone test.
  // A ray stopped beyond where it leaves the target's box, or that misses the box, does not
  // meet the target either.
  auto exitOf = [&](std::uint32_t k) {
    const auto inside = clipToBox(eye, sampling.directions[k], std::numeric_limits<double>::infinity(), box);
    return inside ? inside->second : -1.0;
  };
  std::vector<const EntityId*> hits;
  std::vector<float> distances;
  rays_.castBatch(eye, sampling.directions, in_view, viewer, from.ignored_parts, hits, &distances);
  std::vector<std::uint32_t> blocked;
  std::vector<const EntityId*> blockers;
  std::vector<float> blocked_at;
  for (std::size_t i = 0; i < in_view.size(); ++i) {
    if (!hits[i]) continue;
    if (*hits[i] == target) {
      entry.samples.push_back(in_view[i]);
      entry.weights.push_back(static_cast<float>(sampling.weights[in_view[i]]));
      entry.seen_by.push_back(0);
      continue;
    }
    const double exit = exitOf(in_view[i]);
    if (exit < 0 || distances[i] > exit + 1e-4 * (1.0 + exit)) continue;
    blocked.push_back(in_view[i]);
    blockers.push_back(hits[i]);
    blocked_at.push_back(distances[i]);
  }
  std::vector<char> alone;
  rays_.hitsAloneBatch(target, eye, sampling.directions, blocked, alone);
  for (std::size_t i = 0; i < blocked.size(); ++i) {
    if (!alone[i]) continue;
    entry.samples.push_back(blocked[i]);
    entry.weights.push_back(static_cast<float>(sampling.weights[blocked[i]]));
    const bool contact = supportAtContact(target, box, eye, sampling.directions[blocked[i]], blocked_at[i]);
    entry.seen_by.push_back(contact ? 0 : entry.occluderIndex(*blockers[i]));
  }
  std::erase_if(out_of_view, [&](std::uint32_t k) { return exitOf(k) < 0; });
  rays_.hitsAloneBatch(target, eye, sampling.directions, out_of_view, alone);
  for (std::size_t i = 0; i < out_of_view.size(); ++i) {
    if (!alone[i]) continue;
    ++entry.outside_samples;
    entry.outside_weight += sampling.weights[out_of_view[i]];
    if (outside) outside->push_back(out_of_view[i]);
  }
}

std::uint16_t Geometry::ViewCache::occluderIndex(const EntityId& id) {
  for (std::size_t k = 0; k < occluders.size(); ++k)
    if (occluders[k] == id) return static_cast<std::uint16_t>(k + 1);
  occluders.push_back(id);
  return static_cast<std::uint16_t>(occluders.size());
}

Geometry::Tally Geometry::tallyOf(const ViewCache& entry, bool& uniform) {
  Tally tally;
  tally.samples = static_cast<int>(entry.samples.size()) + entry.outside_samples;
  tally.total = entry.outside_weight;
  bool seen = false;
  std::vector<double> hidden(entry.occluders.size() + 1, 0.0);  // by occluder index
  for (std::size_t i = 0; i < entry.samples.size(); ++i) {
    const double w = entry.weights[i];
    tally.total += w, tally.in_field += w;
    hidden[entry.seen_by[i]] += w;
    seen = seen || entry.seen_by[i] == 0;
  }
  tally.visible = hidden[0];
  std::size_t occluders = 0;
  for (std::size_t k = 1; k < hidden.size(); ++k)
    if (hidden[k] > 0) {
      tally.hidden_by[entry.occluders[k - 1]] += hidden[k];
      ++occluders;
    }
  const int kinds = seen + (occluders > 0) + (entry.outside_samples > 0);
  uniform = kinds == 1 && occluders <= 1;
  return tally;
}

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

bool Geometry::refresh(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                       const sdk::Aabb& box, ViewCache& entry) const {
  const auto movers = rays_.changedSince(entry.epoch);
  if (!movers || movers->count(viewer) || movers->count(target)) return false;
  entry.epoch = rays_.epoch();
  if (movers->empty()) return true;
  // Only the rays a mover blocked before, or whose way to the target it now crosses, can
  // have changed: they alone are cast again.
  const Vec3 eye = from.pose.translation();
  std::vector<const sdk::Aabb*> boxes;  // movers now somewhere between the eye and the target
  for (const auto& id : *movers)
    if (scene_.contains(id) && mayCross(eye, box, scene_.entity(id).world_box)) boxes.push_back(&scene_.entity(id).world_box);
  std::vector<std::uint16_t> moved;  // occluder indices of movers
  for (std::size_t k = 0; k < entry.occluders.size(); ++k)
    if (movers->count(entry.occluders[k])) moved.push_back(static_cast<std::uint16_t>(k + 1));
  const bool blocked_by_mover = std::any_of(entry.seen_by.begin(), entry.seen_by.end(), [&](std::uint16_t k) {
    return k != 0 && std::find(moved.begin(), moved.end(), k) != moved.end();
  });
  if (boxes.empty() && !blocked_by_mover) return true;
  const int n = entry.samples_per_axis;
  const Window window = windowOf(eye, box, n, entry.full_axis);
  Sampling sphere;  // only when too close for a window
  if (!window.valid) sphere = samplingDirections(eye, box, n);
  std::vector<std::array<int, 4>> cells;  // per mover box, the window cells it may cover
  bool any_cell = !window.valid;
  for (const auto* b : boxes) {
    const auto c = window.cellsCovering(eye, *b);
    any_cell = any_cell || !c;
    cells.push_back(c.value_or(std::array<int, 4>{0, n, 0, n}));
  }
  std::vector<Vec3> again;
  std::vector<std::uint32_t> slots;
  for (std::size_t i = 0; i < entry.samples.size(); ++i) {
    const std::uint32_t k = entry.samples[i];
    const int ci = static_cast<int>(k) / n, cj = static_cast<int>(k) % n;
    bool recast = std::find(moved.begin(), moved.end(), entry.seen_by[i]) != moved.end();
    auto covers = [&](const std::array<int, 4>& c) { return ci >= c[0] && ci <= c[1] && cj >= c[2] && cj <= c[3]; };
    const bool maybe = any_cell || std::any_of(cells.begin(), cells.end(), covers);
    if (!recast && !maybe) continue;
    double weight = 0;
    const Vec3 d = window.valid ? window.direction(ci, cj, weight) : sphere.directions[k];
    if (!recast) {
      // Up to where the ray leaves the target's box: the target is met before that.
      const auto inside = clipToBox(eye, d, std::numeric_limits<double>::infinity(), box);
      const double length = inside ? inside->second : -1.0;
      for (std::size_t b = 0; b < boxes.size() && length >= 0 && !recast; ++b) {
        if (covers(cells[b]) && clipToBox(eye, d, length, *boxes[b])) recast = true;
      }
    }
    if (recast) {
      again.push_back(d);
      slots.push_back(static_cast<std::uint32_t>(i));
    }
  }
  if (again.empty()) return true;
  std::vector<std::uint32_t> all(again.size());
  for (std::uint32_t k = 0; k < all.size(); ++k) all[k] = k;
  std::vector<const EntityId*> hits;
  std::vector<float> distances;
  rays_.castBatch(eye, again, all, viewer, from.ignored_parts, hits, &distances);
  for (std::size_t j = 0; j < again.size(); ++j)
    entry.seen_by[slots[j]] = !hits[j] || *hits[j] == target || supportAtContact(target, box, eye, again[j], distances[j])
                                  ? 0
                                  : entry.occluderIndex(*hits[j]);
  return true;
}

void Geometry::forgetViewsOfGone() const {
  bool gone = false;
  for (const auto& id : rays_.lastChanged()) gone = gone || !scene_.contains(id);
  if (!gone) return;
  for (auto it = view_cache_.begin(); it != view_cache_.end();) {
    if (!scene_.contains(std::get<0>(it->first)) || !scene_.contains(std::get<1>(it->first))) it = view_cache_.erase(it);
    else ++it;
  }
}

sdk::Visibility Geometry::visibility(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                                     double threshold) const {
  const sdk::Aabb box = scene_.box(target);  // records the target's pose and shape
  rays_.sync(scene_);
  const Vec3 eye = from.pose.translation();
  const Eigen::Matrix3d to_view = from.pose.linear().transpose();
  Tally tally;

  if (grid_width_ > 0) return pixelGridVisibility(viewer, from, target, box, threshold);
  if (naive_) {
    // The baseline: every sample, two rays each (the target alone, then the scene), one at a time.
    const Sampling sampling = samplingDirections(eye, box, samples_per_axis_);
    const FieldTest field(from.field);
    for (std::size_t k = 0; k < sampling.directions.size(); ++k) {
      const Vec3& d = sampling.directions[k];
      if (!rays_.hitsAlone(target, eye, d)) continue;  // not part of P(O)
      ++tally.samples;
      tally.total += sampling.weights[k];
      if (!field.contains(to_view * d)) continue;
      tally.in_field += sampling.weights[k];
      const auto hit = rays_.cast(eye, d, viewer, from.ignored_parts);
      if (!hit || *hit->entity == target || supportAtContact(target, box, eye, d, hit->distance))
        tally.visible += sampling.weights[k];
      else tally.hidden_by[*hit->entity] += sampling.weights[k];
    }
    return tally.result(threshold);
  }

  // Wholly outside the field: nothing of it is in view, and no ray needs casting.
  if (outsideField(box, from.pose, from.field)) return tally.result(threshold);

  // The samples of this view of the target, kept from its last evaluation: while neither the
  // viewer nor the target changed, only the rays that something else's motion may have
  // changed are cast again.
  std::string ignored;
  for (const auto& part : from.ignored_parts) ignored += part + "\n";
  ViewCache scratch;
  ViewCache* kept = &scratch;
  if (!from_scratch_) {
    // Entries stay where they are when others are added; each is used by one query at a time.
    std::lock_guard lock(view_cache_mutex_);
    kept = &view_cache_[{viewer, target, static_cast<int>(from.field.shape), from.field.horizontal_deg,
                         from.field.vertical_deg, ignored}];
  }
  ViewCache& entry = *kept;
  bool uniform = false;
  if (entry.epoch != 0 && entry.full_axis == samples_per_axis_ && entry.view.matrix() == from.pose.matrix() &&
      refresh(viewer, from, target, box, entry)) {
    tally = tallyOf(entry, uniform);
    if (entry.samples_per_axis == samples_per_axis_ || (uniform && tally.samples >= 8)) return tally.result(threshold);
  }
  entry.epoch = rays_.epoch();
  entry.view = from.pose;
  entry.full_axis = samples_per_axis_;

  // A coarse pass first; when all its samples agree (all seen, all hidden by one same
  // entity, or all out of the field) its shares stand, as a finer grid could only find
  // details smaller than a coarse cell. Otherwise the full grid is traced.
  const int coarse = std::max(4, samples_per_axis_ / 2);
  Known known;
  if (coarse < samples_per_axis_) {
    entry.samples_per_axis = coarse;
    const Window window = windowOf(eye, box, coarse, samples_per_axis_);
    std::vector<std::uint32_t> outside;
    traceSamples(viewer, from, target, box, samplingDirections(eye, box, coarse, samples_per_axis_), entry, nullptr,
                 &outside);
    tally = tallyOf(entry, uniform);
    if (uniform && tally.samples >= 8) return tally.result(threshold);
    if (window.valid && 2 * coarse == samples_per_axis_) {
      // The coarse samples are samples of the full grid too: what they met stands.
      known.result.assign(static_cast<std::size_t>(samples_per_axis_ * samples_per_axis_), Known::kUnknown);
      for (std::uint32_t k = 0; k < static_cast<std::uint32_t>(coarse * coarse); ++k)
        known.result[window.fineIndex(k)] = Known::kNotTarget;
      for (std::size_t i = 0; i < entry.samples.size(); ++i) known.result[window.fineIndex(entry.samples[i])] = entry.seen_by[i];
      for (const auto k : outside) known.result[window.fineIndex(k)] = Known::kOutside;
      known.occluders = entry.occluders;
    }
  }
  entry.samples_per_axis = samples_per_axis_;
  traceSamples(viewer, from, target, box, samplingDirections(eye, box, samples_per_axis_), entry,
               known.result.empty() ? nullptr : &known);
  tally = tallyOf(entry, uniform);
  return tally.result(threshold);
}

std::shared_ptr<fcl::CollisionGeometry<double>> Geometry::geometryOf(const std::shared_ptr<const Shape>& shape) const {
  std::lock_guard lock(fcl_mutex_);
  auto& entry = part_geometry_[shape.get()];
  if (!entry.second) entry = {shape, makeGeometry(*shape)};  // holds the shape: its address stays its own
  return entry.second;
}

bool Geometry::mayLieBetween(const EntityId& a, const EntityId& b, const sdk::Aabb& box) const {
  return mayLieBetween(scene_.entity(a), scene_.entity(b), box);
}

bool Geometry::mayLieBetween(const Entity& ea, const Entity& eb, const sdk::Aabb& box) {
  const Vec3 centre = box.center();
  const double radius = 0.5 * box.size().norm();
  auto near = [&](const Vec3& from, const sdk::Aabb& target) { return mayCross(from, target, box); };
  auto viewsOf = [](const Entity& e) {
    std::vector<Vec3> origins{e.body->eyes.pose.translation()};
    if (e.body->pointing) origins.push_back(e.body->pointing->pose.translation());
    return origins;
  };
  if (ea.body || eb.body) {
    for (const auto* pair : {&ea, &eb}) {
      const Entity& agent = *pair;
      const Entity& other = pair == &ea ? eb : ea;
      if (!agent.body) continue;
      for (const auto& origin : viewsOf(agent))
        if (near(origin, other.world_box)) return true;
    }
    return false;
  }
  const double reach = std::max(0.5 * ea.world_box.size().norm(), 0.5 * eb.world_box.size().norm());
  return segmentDistance(centre, ea.world_box.center(), eb.world_box.center()) <= reach + radius + 1e-6;
}

}  // namespace vantage::core

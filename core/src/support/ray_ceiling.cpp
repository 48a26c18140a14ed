#include "support/ray_ceiling.hpp"

#include <embree3/rtcore.h>

#include "queries/visibility/sampling.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

namespace vantage::support {
namespace {

using Clock = std::chrono::steady_clock;

// Whether @p point (world) lies within @p eye's field.
bool inField(const SceneGeometry::Eye& eye, const Vec3& point) {
  const Vec3 q = eye.pose.inverse() * point;
  if (q.x() <= 0) return false;
  const double deg = 180.0 / M_PI;
  if (eye.field.shape == sdk::ViewField::Shape::Cone)
    return std::atan2(std::hypot(q.y(), q.z()), q.x()) * deg <= 0.5 * eye.field.horizontal_deg;
  return std::abs(std::atan2(q.y(), q.x())) * deg <= 0.5 * eye.field.horizontal_deg &&
         std::abs(std::atan2(q.z(), q.x())) * deg <= 0.5 * eye.field.vertical_deg;
}

// One lane of a packet: a ray from @p o along @p d, cut at @p tfar.
void setLane(RTCRay16& p, int lane, const Vec3& o, const Vec3& d, float tfar) {
  p.org_x[lane] = static_cast<float>(o.x());
  p.org_y[lane] = static_cast<float>(o.y());
  p.org_z[lane] = static_cast<float>(o.z());
  p.dir_x[lane] = static_cast<float>(d.x());
  p.dir_y[lane] = static_cast<float>(d.y());
  p.dir_z[lane] = static_cast<float>(d.z());
  p.tnear[lane] = 0.0f;
  p.tfar[lane] = tfar;
  p.mask[lane] = 0xFFFFFFFFu;
  p.time[lane] = 0.0f;
  p.flags[lane] = 0;
  p.id[lane] = 0;
}

// The rays of one view's window, appended to @p packets (16 lanes each, the last padded
// with copies of the last ray); false, and nothing appended, when the eye is at or inside
// the box.
bool appendWindow(const Vec3& eye, const sdk::Aabb& box, int window, std::vector<RTCRay16>& packets) {
  const Vec3 centre = 0.5 * (box.min + box.max);
  const Vec3 f = (centre - eye).normalized();
  const Vec3 helper = std::abs(f.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitX();
  const Vec3 r = f.cross(helper).normalized(), u = r.cross(f);
  double a_lo = 1e9, a_hi = -1e9, b_lo = 1e9, b_hi = -1e9;
  for (int i = 0; i < 8; ++i) {
    const Vec3 corner(i & 1 ? box.max.x() : box.min.x(), i & 2 ? box.max.y() : box.min.y(), i & 4 ? box.max.z() : box.min.z());
    const Vec3 q = corner - eye;
    const double forward = q.dot(f);
    if (forward <= 1e-6) return false;
    a_lo = std::min(a_lo, std::atan2(q.dot(r), forward));
    a_hi = std::max(a_hi, std::atan2(q.dot(r), forward));
    b_lo = std::min(b_lo, std::atan2(q.dot(u), forward));
    b_hi = std::max(b_hi, std::atan2(q.dot(u), forward));
  }
  const double beyond = (centre - eye).norm() + 0.5 * (box.max - box.min).norm();
  int lane = 16;
  Vec3 d;
  float tfar = 0;
  for (int i = 0; i < window; ++i)
    for (int j = 0; j < window; ++j) {
      const double a = a_lo + (i + 0.5) / window * (a_hi - a_lo), b = b_lo + (j + 0.5) / window * (b_hi - b_lo);
      d = (f + std::tan(a) * r + std::tan(b) * u).normalized();
      const auto inside = core::clipToBox(eye, d, std::numeric_limits<double>::infinity(), box);
      tfar = static_cast<float>(inside ? inside->second : beyond);  // where the ray leaves the box
      if (lane == 16) {
        packets.emplace_back();
        lane = 0;
      }
      setLane(packets.back(), lane++, eye, d, tfar);
    }
  for (; lane < 16; ++lane) setLane(packets.back(), lane, eye, d, tfar);
  return true;
}

}  // namespace

RayCeiling measureRayCeiling(const SceneGeometry& scene, unsigned threads, int window, std::uint64_t min_rays) {
  RayCeiling out;
  out.triangles = scene.triangles.size() / 3;
  if (out.triangles == 0 || scene.eyes.empty() || scene.objects.empty()) return out;
  RTCDevice device = rtcNewDevice(nullptr);
  if (!device) throw std::runtime_error("Embree: no device");
  const auto t_build = Clock::now();
  RTCScene flat = rtcNewScene(device);
  rtcSetSceneBuildQuality(flat, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                        scene.vertices.size() / 3));
  std::copy(scene.vertices.begin(), scene.vertices.end(), v);
  auto* idx = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), out.triangles));
  std::copy(scene.triangles.begin(), scene.triangles.end(), idx);
  rtcCommitGeometry(g);
  rtcAttachGeometry(flat, g);
  rtcReleaseGeometry(g);
  rtcCommitScene(flat);
  out.build_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_build).count();

  // One pass: every object in each eye's field, at most about 4 million rays held.
  std::vector<std::pair<const Vec3*, const sdk::Aabb*>> views;
  std::vector<Vec3> eyes;
  eyes.reserve(scene.eyes.size());
  for (const auto& eye : scene.eyes) eyes.push_back(eye.pose.translation());
  for (std::size_t e = 0; e < scene.eyes.size(); ++e)
    for (const auto& box : scene.objects)
      if (inField(scene.eyes[e], 0.5 * (box.min + box.max))) views.emplace_back(&eyes[e], &box);
  const std::size_t per_view = static_cast<std::size_t>(window) * window;
  const std::size_t stride = views.size() * per_view / 4'000'000 + 1;
  std::vector<RTCRay16> packets;
  for (std::size_t i = 0; i < views.size(); i += stride)
    if (appendWindow(*views[i].first, *views[i].second, window, packets)) ++out.views;
  if (packets.empty()) {
    rtcReleaseScene(flat);
    rtcReleaseDevice(device);
    return out;
  }
  std::vector<std::array<float, 16>> tfar(packets.size());
  for (std::size_t p = 0; p < packets.size(); ++p) std::copy(packets[p].tfar, packets[p].tfar + 16, tfar[p].begin());

  threads = std::max(1u, threads);
  auto pass = [&](std::size_t first, std::size_t last) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(64) int valid[16];
    std::fill(valid, valid + 16, -1);
    for (std::size_t p = first; p < last; ++p) {
      std::copy(tfar[p].begin(), tfar[p].end(), packets[p].tfar);  // a hit set it to -inf
      rtcOccluded16(valid, flat, &context, &packets[p]);
    }
  };
  const std::uint64_t rays_per_pass = packets.size() * 16;
  {
    // One untimed pass first (it warms the caches the timed ones find warm): how many rays
    // meet a surface before their end.
    pass(0, packets.size());
    std::uint64_t met = 0;
    for (const auto& p : packets) met += static_cast<std::uint64_t>(std::count_if(p.tfar, p.tfar + 16, [](float t) { return t < 0; }));
    out.met = static_cast<double>(met) / static_cast<double>(rays_per_pass);
  }
  const auto t0 = Clock::now();
  while (out.rays < min_rays) {
    std::vector<std::thread> pool;
    for (unsigned k = 1; k < threads; ++k) pool.emplace_back(pass, packets.size() * k / threads, packets.size() * (k + 1) / threads);
    pass(0, packets.size() / threads);
    for (auto& t : pool) t.join();
    out.rays += rays_per_pass;
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  out.mrays_per_s = static_cast<double>(out.rays) / seconds / 1e6;
  rtcReleaseScene(flat);
  rtcReleaseDevice(device);
  return out;
}

}  // namespace vantage::support

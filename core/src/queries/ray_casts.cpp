// Casting rays through the ray scene: single rays, packets of 16 ordered by chunk distance,
// batches spread over threads, rays against one entity alone, and the raw throughput the
// bench compares the engine's visibility with.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <thread>

#include "queries/ray_filter.hpp"
#include "queries/ray_scene.hpp"

namespace vantage::core {
namespace {

RTCRayHit makeRay(const Vec3& o, const Vec3& d, float tnear) {
  RTCRayHit rh{};
  rh.ray.org_x = static_cast<float>(o.x());
  rh.ray.org_y = static_cast<float>(o.y());
  rh.ray.org_z = static_cast<float>(o.z());
  rh.ray.dir_x = static_cast<float>(d.x());
  rh.ray.dir_y = static_cast<float>(d.y());
  rh.ray.dir_z = static_cast<float>(d.z());
  rh.ray.tnear = tnear;
  rh.ray.tfar = std::numeric_limits<float>::infinity();
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

// A ray query's context that also carries the viewer's parts to see through: Embree hands
// the context back to the filter, which rejects hits on those instances.
// Every query passes one: the filter on agents' body parts reads it.
void setRay16(RTCRay16& r, int k, const Vec3& o, const Vec3& d) {
  r.org_x[k] = static_cast<float>(o.x());
  r.org_y[k] = static_cast<float>(o.y());
  r.org_z[k] = static_cast<float>(o.z());
  r.dir_x[k] = static_cast<float>(d.x());
  r.dir_y[k] = static_cast<float>(d.y());
  r.dir_z[k] = static_cast<float>(d.z());
  r.tnear[k] = 0.0f;
  r.tfar[k] = std::numeric_limits<float>::infinity();
  r.mask[k] = 0xFFFFFFFFu;
  r.time[k] = 0.0f;
  r.flags[k] = 0;
}

}  // namespace

std::vector<unsigned> RayScene::ignoredIds(const EntityId& viewer, const std::vector<std::string>& ignored) const {
  std::vector<unsigned> out;
  if (ignored.empty()) return out;
  auto it = instances_.find(viewer);
  if (it == instances_.end()) return out;
  for (const auto& inst : it->second)
    if (std::find(ignored.begin(), ignored.end(), inst->part) != ignored.end()) out.push_back(inst->geom_id);
  return out;
}

std::optional<RayScene::Hit> RayScene::cast(const Vec3& origin, const Vec3& direction, const EntityId& viewer,
                                            const std::vector<std::string>& ignored) const {
  const std::vector<unsigned> skipped = ignoredIds(viewer, ignored);
  SkipContext context;
  initContext(context, skipped);
  RTCRayHit rh = makeRay(origin, direction, 0.0f);
  ++rays_;
  const float o[3] = {rh.ray.org_x, rh.ray.org_y, rh.ray.org_z}, d[3] = {rh.ray.dir_x, rh.ray.dir_y, rh.ray.dir_z};
  // Each chunk keeps only a hit nearer than the nearest so far (Embree shortens tfar). One ray
  // is not worth ordering the chunks for (castBatch orders them once per origin).
  for (const Chunk* chunk : live_chunks_)
    if (mayMeet(*chunk, o, d, rh.ray.tfar)) rtcIntersect1(chunk->scene, &context.base, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  const Instance* inst = rh.hit.instID[0] < by_geom_id_.size() ? by_geom_id_[rh.hit.instID[0]] : nullptr;
  if (!inst) return std::nullopt;
  return Hit{&inst->entity, &inst->part, rh.ray.tfar};
}

std::vector<const RayScene::Chunk*> RayScene::chunksByDistance(const Vec3& origin) const {
  // Nearest first: a ray that meets something near is then cut short before the far chunks,
  // which its slab test skips.
  std::vector<std::pair<float, const Chunk*>> by;
  by.reserve(live_chunks_.size());
  for (const Chunk* chunk : live_chunks_) {
    float d2 = 0.0f;
    for (int a = 0; a < 3; ++a) {
      const float v = static_cast<float>(origin[a]);
      const float gap = std::max({chunk->lo[a] - v, 0.0f, v - chunk->hi[a]});
      d2 += gap * gap;
    }
    by.emplace_back(d2, chunk);
  }
  std::sort(by.begin(), by.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<const Chunk*> out;
  out.reserve(by.size());
  for (const auto& [d2, chunk] : by) out.push_back(chunk);
  return out;
}

void RayScene::intersect16(const int* valid, RTCRayHit16& packet, RTCIntersectContext& context,
                           const std::vector<const Chunk*>& chunks) const {
  // The slab test of every lane against every chunk, with the lanes' inverse directions
  // computed once: on a large scene this loop costs about what the rays themselves do.
  alignas(64) float inv[3][16];
  const float* org[3] = {packet.ray.org_x, packet.ray.org_y, packet.ray.org_z};
  const float* dir[3] = {packet.ray.dir_x, packet.ray.dir_y, packet.ray.dir_z};
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < 16; ++k) inv[a][k] = dir[a][k] != 0.0f ? 1.0f / dir[a][k] : std::numeric_limits<float>::infinity();
  // The packet as a whole first (its rays are coherent): the hull of its origins and
  // directions, and its longest stretch; a chunk it cannot reach is skipped without a test
  // per lane.
  float omin[3], omax[3], dmin[3], dmax[3], longest = 0.0f;
  for (int a = 0; a < 3; ++a) {
    omin[a] = dmin[a] = std::numeric_limits<float>::infinity();
    omax[a] = dmax[a] = -std::numeric_limits<float>::infinity();
  }
  for (int k = 0; k < 16; ++k) {
    if (!valid[k]) continue;
    for (int a = 0; a < 3; ++a) {
      omin[a] = std::min(omin[a], org[a][k]);
      omax[a] = std::max(omax[a], org[a][k]);
      dmin[a] = std::min(dmin[a], dir[a][k]);
      dmax[a] = std::max(dmax[a], dir[a][k]);
    }
    longest = std::max(longest, packet.ray.tfar[k]);
  }
  auto packetMayMeet = [&](const Chunk& chunk) {
    // Some t >= 0 with t * d in [lo - o, hi - o] for d, o in the hulls: t * dmin <= H and
    // t * dmax >= L on every axis.
    float t0 = 0.0f, t1 = longest;
    for (int a = 0; a < 3; ++a) {
      const float lo = chunk.lo[a] - 1e-4f - omax[a], hi = chunk.hi[a] + 1e-4f - omin[a];
      if (dmin[a] > 0.0f) t1 = std::min(t1, hi / dmin[a]);
      else if (dmin[a] < 0.0f) t0 = std::max(t0, hi / dmin[a]);
      else if (hi < 0.0f) return false;
      if (dmax[a] > 0.0f) t0 = std::max(t0, lo / dmax[a]);
      else if (dmax[a] < 0.0f) t1 = std::min(t1, lo / dmax[a]);
      else if (lo > 0.0f) return false;
      if (t0 > t1) return false;
    }
    return true;
  };
  alignas(64) int lanes[16];
  for (const Chunk* chunk : chunks) {
    if (chunk->lo[0] > chunk->hi[0] || !packetMayMeet(*chunk)) continue;
    bool any = false;
    for (int k = 0; k < 16; ++k) {
      float t0 = 0.0f, t1 = packet.ray.tfar[k];
      for (int a = 0; a < 3; ++a) {
        // An infinite inverse (a direction of 0 along the axis) gives -inf/+inf or NaN for an
        // origin on the slab's face; std::min/max keep the test conservative then.
        const float n = (chunk->lo[a] - 1e-4f - org[a][k]) * inv[a][k];
        const float f = (chunk->hi[a] + 1e-4f - org[a][k]) * inv[a][k];
        t0 = std::max(t0, std::min(n, f));
        t1 = std::min(t1, std::max(n, f));
      }
      lanes[k] = valid[k] && t0 <= t1 ? -1 : 0;
      any = any || lanes[k] != 0;
    }
    if (any) rtcIntersect16(lanes, chunk->scene, &context, &packet);
  }
}

void RayScene::castBatch(const Vec3& origin, const std::vector<Vec3>& directions, const std::vector<std::uint32_t>& which,
                         const EntityId& viewer, const std::vector<std::string>& ignored,
                         std::vector<const EntityId*>& hits, std::vector<float>* distances,
                         const std::vector<float>* lengths) const {
  const std::vector<unsigned> skipped = ignoredIds(viewer, ignored);
  SkipContext context;
  initContext(context, skipped);
  context.base.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;  // one origin, neighbouring directions
  hits.assign(which.size(), nullptr);
  if (distances) distances->assign(which.size(), std::numeric_limits<float>::infinity());
  alignas(64) RTCRayHit16 packet;
  alignas(64) int valid[16];
  const std::vector<const Chunk*> chunks = chunksByDistance(origin);
  for (std::size_t first = 0; first < which.size(); first += 16) {
    const int n = static_cast<int>(std::min<std::size_t>(16, which.size() - first));
    for (int k = 0; k < 16; ++k) {
      valid[k] = k < n ? -1 : 0;
      const std::size_t at = first + static_cast<std::size_t>(std::min(k, n - 1));
      setRay16(packet.ray, k, origin, directions[which[at]]);
      if (lengths) packet.ray.tfar[k] = (*lengths)[at];
      packet.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
      packet.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
    }
    rays_ += static_cast<std::uint64_t>(n);
    intersect16(valid, packet, context.base, chunks);
    for (int k = 0; k < n; ++k) {
      const unsigned id = packet.hit.instID[0][k];
      if (packet.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID || id >= by_geom_id_.size() || !by_geom_id_[id]) continue;
      hits[first + static_cast<std::size_t>(k)] = &by_geom_id_[id]->entity;
      if (distances) (*distances)[first + static_cast<std::size_t>(k)] = packet.ray.tfar[k];
    }
  }
}

void RayScene::hitsAloneBatch(const EntityId& entity, const Vec3& origin, const std::vector<Vec3>& directions,
                              const std::vector<std::uint32_t>& which, std::vector<char>& alone) const {
  alone.assign(which.size(), 0);
  auto it = instances_.find(entity);
  if (it == instances_.end()) return;
  SkipContext skip;
  initContext(skip);
  RTCIntersectContext& context = skip.base;
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) RTCRay16 packet;
  alignas(64) int valid[16];
  for (const auto& inst : it->second) {
    // Into the instance's frame: a rigid transform keeps distances.
    const Vec3 o = inst->inverse * origin;
    for (std::size_t first = 0; first < which.size(); first += 16) {
      const int n = static_cast<int>(std::min<std::size_t>(16, which.size() - first));
      bool any = false;
      for (int k = 0; k < 16; ++k) {
        const std::size_t at = first + static_cast<std::size_t>(std::min(k, n - 1));
        valid[k] = k < n && !alone[at] ? -1 : 0;
        any = any || valid[k] != 0;
        setRay16(packet, k, o, inst->inverse.linear() * directions[which[at]]);
      }
      if (!any) continue;
      rays_ += static_cast<std::uint64_t>(n);
      rtcOccluded16(valid, inst->prototype, &context, &packet);
      for (int k = 0; k < n; ++k)
        if (valid[k] && packet.tfar[k] < 0.0f) alone[first + static_cast<std::size_t>(k)] = 1;  // occluded: hit
    }
  }
}

bool RayScene::hitsAlone(const EntityId& entity, const Vec3& origin, const Vec3& direction) const {
  return hitsAloneWithin(entity, origin, direction, std::numeric_limits<double>::infinity());
}

bool RayScene::hitsAloneWithin(const EntityId& entity, const Vec3& origin, const Vec3& direction,
                               double max_distance) const {
  auto it = instances_.find(entity);
  if (it == instances_.end()) return false;
  SkipContext skip;
  initContext(skip);
  RTCIntersectContext& context = skip.base;
  for (const auto& inst : it->second) {
    // Into the instance's frame: a rigid transform keeps distances.
    RTCRayHit rh = makeRay(inst->inverse * origin, inst->inverse.linear() * direction, 0.0f);
    if (std::isfinite(max_distance)) rh.ray.tfar = static_cast<float>(max_distance);
    ++rays_;
    rtcIntersect1(inst->prototype, &context, &rh);
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) return true;
  }
  return false;
}

std::pair<double, double> RayScene::throughput(const std::vector<Vec3>& eyes, const std::vector<Vec3>& box_min,
                                               const std::vector<Vec3>& box_max, std::size_t rays, unsigned seed,
                                               unsigned threads) const {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> eye(0, eyes.size() - 1), box(0, box_min.size() - 1);
  std::uniform_real_distribution<double> unit(0, 1);
  const std::size_t packets = std::max<std::size_t>(1, rays / 16);
  std::vector<Vec3> origins(packets * 16), directions(packets * 16);
  for (std::size_t p = 0; p < packets; ++p) {
    const Vec3 o = eyes[eye(rng)];
    const std::size_t b = box(rng);
    for (std::size_t k = 0; k < 16; ++k) {
      const Vec3 t = box_min[b] + (box_max[b] - box_min[b]).cwiseProduct(Vec3(unit(rng), unit(rng), unit(rng)));
      origins[16 * p + k] = o;
      directions[16 * p + k] = (t - o).normalized();
    }
  }
  using Clock = std::chrono::steady_clock;
  threads = std::max(1u, threads);
  std::atomic<std::uint64_t> hits{0};
  // Packets [first, last) on each thread, all at once: the ceiling of as many threads as the
  // engine's queries use.
  auto onThreads = [&](const std::function<void(std::size_t, std::size_t)>& run) {
    const auto t0 = Clock::now();
    std::vector<std::thread> pool;
    for (unsigned k = 1; k < threads; ++k) pool.emplace_back(run, packets * k / threads, packets * (k + 1) / threads);
    run(0, packets / threads);
    for (auto& t : pool) t.join();
    return std::chrono::duration<double>(Clock::now() - t0).count();
  };
  const double single_s = onThreads([&](std::size_t first, std::size_t last) {
    SkipContext skip;
    initContext(skip);
    std::uint64_t mine = 0;
    for (std::size_t i = 16 * first; i < 16 * last; ++i) {
      RTCRayHit rh = makeRay(origins[i], directions[i], 0.0f);
      const float o[3] = {rh.ray.org_x, rh.ray.org_y, rh.ray.org_z}, d[3] = {rh.ray.dir_x, rh.ray.dir_y, rh.ray.dir_z};
      for (const Chunk* chunk : live_chunks_)
        if (mayMeet(*chunk, o, d, rh.ray.tfar)) rtcIntersect1(chunk->scene, &skip.base, &rh);
      mine += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
    }
    hits += mine;
  });
  const double packet_s = onThreads([&](std::size_t first, std::size_t last) {
    SkipContext skip;
    initContext(skip);
    skip.base.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(64) RTCRayHit16 packet;
    alignas(64) int valid[16];
    std::uint64_t mine = 0;
    for (std::size_t p = first; p < last; ++p) {
      for (int k = 0; k < 16; ++k) {
        valid[k] = -1;
        setRay16(packet.ray, k, origins[16 * p + k], directions[16 * p + k]);
        packet.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        packet.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
      }
      intersect16(valid, packet, skip.base, live_chunks_);
      for (int k = 0; k < 16; ++k) mine += packet.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
    }
    hits += mine;
  });
  if (hits == 0) return {0.0, 0.0};
  const double n = static_cast<double>(origins.size());
  return {n / single_s / 1e6, n / packet_s / 1e6};
}

}  // namespace vantage::core

#include "queries/ray_scene.hpp"

#include "queries/ray_filter.hpp"

#include <functional>

#include <thread>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

namespace vantage::core {
namespace {

struct Triangles {
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

// Primitives are tessellated finely enough that their silhouettes are within 0.5% of the
// true ones (48 segments around).
constexpr int kSegments = 48;

Triangles tessellate(const Shape& shape) {
  Triangles t;
  if (const auto* b = std::get_if<sdk::BoxShape>(&shape)) {
    const Vec3 h = 0.5 * b->size;
    for (int i = 0; i < 8; ++i) t.vertices.emplace_back(i & 1 ? h.x() : -h.x(), i & 2 ? h.y() : -h.y(), i & 4 ? h.z() : -h.z());
    const std::uint32_t faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : faces) {
      t.triangles.push_back({f[0], f[1], f[2]});
      t.triangles.push_back({f[0], f[2], f[3]});
    }
  } else if (const auto* c = std::get_if<sdk::CylinderShape>(&shape)) {
    const double hz = 0.5 * c->height;
    for (int i = 0; i < kSegments; ++i) {
      const double a = 2 * M_PI * i / kSegments;
      t.vertices.emplace_back(c->radius * std::cos(a), c->radius * std::sin(a), -hz);
      t.vertices.emplace_back(c->radius * std::cos(a), c->radius * std::sin(a), hz);
    }
    const auto bottom = static_cast<std::uint32_t>(t.vertices.size());
    t.vertices.emplace_back(0, 0, -hz);
    t.vertices.emplace_back(0, 0, hz);
    for (std::uint32_t i = 0; i < kSegments; ++i) {
      const std::uint32_t j = (i + 1) % kSegments;
      t.triangles.push_back({2 * i, 2 * j, 2 * j + 1});
      t.triangles.push_back({2 * i, 2 * j + 1, 2 * i + 1});
      t.triangles.push_back({bottom, 2 * j, 2 * i});
      t.triangles.push_back({bottom + 1, 2 * i + 1, 2 * j + 1});
    }
  } else if (const auto* s = std::get_if<sdk::SphereShape>(&shape)) {
    const int rings = kSegments / 2;
    for (int r = 0; r <= rings; ++r) {
      const double phi = M_PI * r / rings;
      for (int i = 0; i < kSegments; ++i) {
        const double a = 2 * M_PI * i / kSegments;
        t.vertices.emplace_back(s->radius * std::sin(phi) * std::cos(a), s->radius * std::sin(phi) * std::sin(a),
                                s->radius * std::cos(phi));
      }
    }
    for (std::uint32_t r = 0; r < static_cast<std::uint32_t>(rings); ++r)
      for (std::uint32_t i = 0; i < kSegments; ++i) {
        const std::uint32_t j = (i + 1) % kSegments;
        const std::uint32_t p00 = r * kSegments + i, p01 = r * kSegments + j, p10 = (r + 1) * kSegments + i,
                            p11 = (r + 1) * kSegments + j;
        t.triangles.push_back({p00, p10, p11});
        t.triangles.push_back({p00, p11, p01});
      }
  } else if (const auto* m = std::get_if<sdk::MeshShape>(&shape)) {
    t.vertices = m->vertices;
    t.triangles = m->triangles;
  }
  return t;
}

void setTransform(RTCGeometry geometry, const Pose& pose) {
  float m[12];  // 3x4 column major
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 3; ++r) m[c * 3 + r] = static_cast<float>(pose.matrix()(r, c));
  rtcSetGeometryTransform(geometry, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, m);
}

std::vector<std::pair<std::string, std::pair<const Shape*, Pose>>> partsOf(const Entity& e) {
  std::vector<std::pair<std::string, std::pair<const Shape*, Pose>>> out;
  if (e.body) {
    std::map<std::string, int> seen;
    for (const auto& p : e.body->parts) {
      const int n = seen[p.name]++;
      out.push_back({n == 0 ? p.name : p.name + "#" + std::to_string(n), {p.shape.get(), p.pose}});
    }
  } else if (!std::holds_alternative<sdk::NoShape>(e.shape)) {
    out.push_back({"", {&e.shape, e.pose}});
  }
  return out;
}

// Whether a viewpoint of the entity's own looks through the part (its eyes sit in its head,
// its pointing finger in its hand).
bool lookedThrough(const Entity& e, const std::string& part) {
  if (!e.body) return false;
  auto in = [&](const sdk::Viewpoint& v) {
    return std::find(v.ignored_parts.begin(), v.ignored_parts.end(), part) != v.ignored_parts.end();
  };
  return in(e.body->eyes) || in(e.body->attention) || (e.body->pointing && in(*e.body->pointing));
}

}  // namespace

void appendWorldTriangles(const Scene& scene, std::vector<float>& vertices, std::vector<std::uint32_t>& triangles) {
  for (const auto& [id, entity] : scene.all())
    for (const auto& [part, shape_pose] : partsOf(entity)) {
      if (lookedThrough(entity, part)) continue;
      const Triangles t = tessellate(*shape_pose.first);
      const auto base = static_cast<std::uint32_t>(vertices.size() / 3);
      for (const Vec3& v : t.vertices) {
        const Vec3 w = shape_pose.second * v;
        for (int k = 0; k < 3; ++k) vertices.push_back(static_cast<float>(w[k]));
      }
      for (const auto& tri : t.triangles)
        for (int k = 0; k < 3; ++k) triangles.push_back(base + tri[k]);
    }
}

std::string shapeKey(const Shape& shape) {
  std::ostringstream k;
  k.precision(9);
  if (const auto* b = std::get_if<sdk::BoxShape>(&shape)) k << "box " << b->size.transpose();
  else if (const auto* c = std::get_if<sdk::CylinderShape>(&shape)) k << "cylinder " << c->radius << " " << c->height;
  else if (const auto* s = std::get_if<sdk::SphereShape>(&shape)) k << "sphere " << s->radius;
  else if (const auto* m = std::get_if<sdk::MeshShape>(&shape)) k << "mesh " << static_cast<const void*>(m->vertices.data());
  else k << "none";
  return k.str();
}

RayScene::RayScene() {
  device_ = rtcNewDevice("threads=1");
  if (!device_) throw std::runtime_error("Embree: cannot create a device (error " + std::to_string(rtcGetDeviceError(nullptr)) + ")");
}

RayScene::~RayScene() {
  for (auto& [key, c] : chunks_) rtcReleaseScene(c.scene);
  for (auto& [key, p] : prototypes_) rtcReleaseScene(p.scene);
  rtcReleaseDevice(device_);
}

std::uint64_t RayScene::chunkKeyOf(const Entity& entity) {
  const Vec3 c = entity.world_box.center();
  auto index = [](double v) {
    const double i = std::floor(v / kChunkMetres);
    return static_cast<std::int64_t>(std::clamp(std::isfinite(i) ? i : 0.0, -1048575.0, 1048575.0)) + (1 << 20);
  };
  return (static_cast<std::uint64_t>(index(c.x())) << 21) | static_cast<std::uint64_t>(index(c.y()));
}

RayScene::Chunk& RayScene::chunkAt(std::uint64_t key) {
  Chunk& chunk = chunks_[key];
  if (!chunk.scene) {
    chunk.scene = rtcNewScene(device_);
    // Each chunk is rebuilt whole when something in it moves. Measured on one structure over
    // 20,000 instances: the default build (medium quality, no dynamic flag) committed in
    // about 18 ms, the dynamic flag in 26 ms, the low-quality two-level build in 40 to 49 ms.
    rtcSetSceneBuildQuality(chunk.scene, RTC_BUILD_QUALITY_MEDIUM);
  }
  return chunk;
}

bool RayScene::mayMeet(const Chunk& chunk, const float origin[3], const float direction[3], float tfar) {
  // Slab test of the ray's stretch [0, tfar] against the chunk's bounds.
  float t0 = 0.0f, t1 = tfar;
  for (int a = 0; a < 3; ++a) {
    if (chunk.lo[a] > chunk.hi[a]) return false;
    const float lo = chunk.lo[a] - 1e-4f, hi = chunk.hi[a] + 1e-4f;
    if (direction[a] == 0.0f) {
      if (origin[a] < lo || origin[a] > hi) return false;
      continue;
    }
    const float inv = 1.0f / direction[a];
    float near = (lo - origin[a]) * inv, far = (hi - origin[a]) * inv;
    if (near > far) std::swap(near, far);
    t0 = std::max(t0, near);
    t1 = std::min(t1, far);
    if (t0 > t1) return false;
  }
  return true;
}

std::size_t RayScene::instances() const {
  std::size_t n = 0;
  for (const auto& [id, list] : instances_) n += list.size();
  return n;
}

RTCScene RayScene::prototypeFor(const std::string& key, const Shape& shape, bool body_part) {
  Prototype& p = prototypes_[key];
  if (p.scene && body_part && !p.filtered) {
    // Shared with an object so far: now a viewpoint may ignore it too.
    RTCGeometry g = rtcGetGeometry(p.scene, 0);
    rtcSetGeometryIntersectFilterFunction(g, skipIgnoredParts);
    rtcCommitGeometry(g);
    rtcCommitScene(p.scene);
    p.filtered = true;
  }
  if (!p.scene) {
    const Triangles t = tessellate(shape);
    p.scene = rtcNewScene(device_);
    RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), t.vertices.size()));
    for (std::size_t i = 0; i < t.vertices.size(); ++i)
      for (int k = 0; k < 3; ++k) v[3 * i + k] = static_cast<float>(t.vertices[i][k]);
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                               3 * sizeof(unsigned), t.triangles.size()));
    for (std::size_t i = 0; i < t.triangles.size(); ++i)
      for (int k = 0; k < 3; ++k) idx[3 * i + k] = t.triangles[i][k];
    if (body_part) rtcSetGeometryIntersectFilterFunction(g, skipIgnoredParts);
    p.filtered = body_part;
    rtcCommitGeometry(g);
    rtcAttachGeometry(p.scene, g);
    rtcReleaseGeometry(g);
    rtcSetSceneBuildQuality(p.scene, RTC_BUILD_QUALITY_MEDIUM);
    rtcCommitScene(p.scene);
  }
  ++p.users;
  return p.scene;
}

void RayScene::releasePrototype(const std::string& key) {
  auto it = prototypes_.find(key);
  if (it == prototypes_.end()) return;
  if (--it->second.users == 0) {
    rtcReleaseScene(it->second.scene);
    prototypes_.erase(it);
  }
}

void RayScene::place(Instance& instance, const Pose& pose) {
  RTCGeometry g = rtcGetGeometry(instance.chunk->scene, instance.geom_id);
  setTransform(g, pose);
  rtcCommitGeometry(g);
  instance.pose = pose;
  instance.inverse = pose.inverse();
  instance.chunk->dirty = true;
}

void RayScene::removeEntity(const EntityId& id) {
  auto it = instances_.find(id);
  if (it == instances_.end()) return;
  for (auto& inst : it->second) {
    rtcDetachGeometry(inst->chunk->scene, inst->geom_id);
    --inst->chunk->instances;
    inst->chunk->dirty = true;
    if (inst->geom_id < by_geom_id_.size()) by_geom_id_[inst->geom_id] = nullptr;
    freed_geom_ids_.push_back(inst->geom_id);
    releasePrototype(inst->key);
  }
  instances_.erase(it);
}

void RayScene::sync(const Scene& scene) {
  if (scene.revision() == synced_revision_) return;
  // Only what changed since the last sync, when the scene's log reaches back so far: a pass
  // over every entity of a large scene would cost more than the change itself.
  const auto since = synced_revision_ > 0 ? scene.changedSince(synced_revision_) : std::nullopt;
  synced_revision_ = scene.revision();
  // Every entity whose revision changed, and of those the ones whose geometry did (a gaze
  // that turns changes the agent, not what a ray meets).
  std::vector<EntityId> changed, moved;
  auto gone = [&](const EntityId& id) {
    const bool had = instances_.count(id) || synced_.count(id);
    removeEntity(id);
    synced_.erase(id);
    if (had) {
      changed.push_back(id);
      moved.push_back(id);
    }
  };
  std::vector<std::pair<const EntityId*, const Entity*>> present;
  if (since) {
    for (const auto& id : *since) {
      if (!scene.contains(id)) gone(id);
      else present.emplace_back(&id, &scene.entity(id));
    }
  } else {
    // Entities gone from the scene, with instances or without (no shape).
    std::vector<EntityId> absent;
    for (const auto& [id, inst] : instances_)
      if (!scene.contains(id)) absent.push_back(id);
    for (const auto& [id, revision] : synced_)
      if (!scene.contains(id) && !instances_.count(id)) absent.push_back(id);
    for (const auto& id : absent) gone(id);
    for (const auto& [id, entity] : scene.all()) present.emplace_back(&id, &entity);
  }
  for (const auto& [id_ptr, entity_ptr] : present) {
    const EntityId& id = *id_ptr;
    const Entity& entity = *entity_ptr;
    auto& seen = synced_[id];
    if (seen == entity.revision && instances_.count(id)) continue;
    if (seen != entity.revision) changed.push_back(id);
    seen = entity.revision;
    const auto parts = partsOf(entity);
    auto& current = instances_[id];
    const std::uint64_t chunk_key = chunkKeyOf(entity);
    // Moved into another chunk: its instances move there.
    bool same = current.size() == parts.size() && (current.empty() || current.front()->chunk_key == chunk_key);
    for (std::size_t i = 0; same && i < parts.size(); ++i)
      same = current[i]->part == parts[i].first && current[i]->key == shapeKey(*parts[i].second.first);
    if (same) {
      bool placed = false;
      for (std::size_t i = 0; i < parts.size(); ++i)
        if (!current[i]->pose.isApprox(parts[i].second.second, 1e-12)) {
          place(*current[i], parts[i].second.second);
          placed = true;
        }
      if (placed) moved.push_back(id);
      continue;
    }
    moved.push_back(id);
    // A new entity, or its parts changed: its instances are made anew.
    removeEntity(id);
    auto& fresh = instances_[id];
    for (const auto& [part, shape_pose] : parts) {
      auto inst = std::make_unique<Instance>();
      inst->entity = id;
      inst->part = part;
      inst->key = shapeKey(*shape_pose.first);
      inst->prototype = prototypeFor(inst->key, *shape_pose.first, entity.body != nullptr);
      RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_INSTANCE);
      rtcSetGeometryInstancedScene(g, inst->prototype);
      rtcSetGeometryTimeStepCount(g, 1);
      inst->chunk = &chunkAt(chunk_key);
      inst->chunk_key = chunk_key;
      if (free_geom_ids_.empty()) {
        inst->geom_id = next_geom_id_++;
      } else {
        inst->geom_id = free_geom_ids_.back();
        free_geom_ids_.pop_back();
      }
      rtcAttachGeometryByID(inst->chunk->scene, g, inst->geom_id);
      ++inst->chunk->instances;
      rtcReleaseGeometry(g);
      if (by_geom_id_.size() <= inst->geom_id) by_geom_id_.resize(inst->geom_id + 1, nullptr);
      by_geom_id_[inst->geom_id] = inst.get();
      place(*inst, shape_pose.second);
      fresh.push_back(std::move(inst));
    }
  }
  bool committed = false;
  for (auto it = chunks_.begin(); it != chunks_.end();) {
    Chunk& chunk = it->second;
    if (chunk.instances == 0) {  // nothing refers to it any more
      rtcReleaseScene(chunk.scene);
      it = chunks_.erase(it);
      committed = true;
      continue;
    }
    if (chunk.dirty) {
      rtcCommitScene(chunk.scene);
      RTCBounds b;
      rtcGetSceneBounds(chunk.scene, &b);
      const float lo[3] = {b.lower_x, b.lower_y, b.lower_z}, hi[3] = {b.upper_x, b.upper_y, b.upper_z};
      std::copy(lo, lo + 3, chunk.lo);
      std::copy(hi, hi + 3, chunk.hi);
      chunk.dirty = false;
      committed = true;
    }
    ++it;
  }
  if (committed || live_chunks_.size() != chunks_.size()) {
    live_chunks_.clear();
    for (const auto& [key, chunk] : chunks_) live_chunks_.push_back(&chunk);
    free_geom_ids_.insert(free_geom_ids_.end(), freed_geom_ids_.begin(), freed_geom_ids_.end());
    freed_geom_ids_.clear();
  }
  if (!changed.empty()) {
    log_.emplace_back(++epoch_, std::move(moved));
    if (log_.size() > kLogEpochs) log_.pop_front();
    last_changed_ = std::move(changed);
  }
}

std::optional<std::set<EntityId>> RayScene::changedSince(std::uint64_t since, std::size_t most) const {
  std::set<EntityId> out;
  if (since >= epoch_) return out;
  if (log_.empty() || log_.front().first > since + 1) return std::nullopt;
  // Newest first: a view kept from before a large change (a thousand objects added) stops
  // at once, instead of gathering them all to be tested one by one.
  for (auto it = log_.rbegin(); it != log_.rend() && it->first > since; ++it) {
    if (it->second.size() > most) return std::nullopt;
    out.insert(it->second.begin(), it->second.end());
    if (out.size() > most) return std::nullopt;
  }
  return out;
}

const std::vector<EntityId>& RayScene::lastChanged() const { return last_changed_; }

}  // namespace vantage::core

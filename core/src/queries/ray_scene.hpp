#pragma once
// An Embree scene of all the geometry: every object and every agent's body parts, each an
// instance of a shared prototype. Moving an entity updates instance transforms only; a
// prototype is built once per distinct shape. The instances are kept in square chunks of the
// floor (kChunkMetres), each its own Embree scene: an update rebuilds the chunks it moved
// something in, not a structure over every instance; a ray visits only the chunks it may cross.

#include <embree3/rtcore.h>

#include <atomic>
#include <map>
#include <memory>
#include <deque>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "world/scene.hpp"

namespace vantage::core {

class RayScene {
 public:
  RayScene();
  ~RayScene();
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;

  // Brings the Embree scene up to date with @p scene. Cheap when nothing changed.
  void sync(const Scene& scene);

  struct Hit {
    const EntityId* entity;
    const std::string* part;
    double distance;
  };
  // The first surface along the ray from @p origin (unit @p direction), skipping the parts of
  // @p viewer named in @p ignored.
  std::optional<Hit> cast(const Vec3& origin, const Vec3& direction, const EntityId& viewer,
                          const std::vector<std::string>& ignored) const;
  // Whether the ray meets @p entity's own geometry, all else absent (the object "rendered alone").
  bool hitsAlone(const EntityId& entity, const Vec3& origin, const Vec3& direction) const;
  // The same within @p max_distance along the ray.
  bool hitsAloneWithin(const EntityId& entity, const Vec3& origin, const Vec3& direction, double max_distance) const;

  // The batch forms of cast() and hitsAlone(): rays from one origin along directions[i] for
  // each i in @p which, traced 16 at a time. cast: hits[k] is the entity the k-th ray meets
  // first (nullptr for none), and distances[k], when asked for, how far along the ray; with
  // @p lengths, the k-th ray stops after lengths[k] (a surface beyond is not met).
  // hitsAlone: alone[k] is whether the k-th ray meets @p entity.
  void castBatch(const Vec3& origin, const std::vector<Vec3>& directions, const std::vector<std::uint32_t>& which,
                 const EntityId& viewer, const std::vector<std::string>& ignored,
                 std::vector<const EntityId*>& hits, std::vector<float>* distances = nullptr,
                 const std::vector<float>* lengths = nullptr) const;
  void hitsAloneBatch(const EntityId& entity, const Vec3& origin, const std::vector<Vec3>& directions,
                      const std::vector<std::uint32_t>& which, std::vector<char>& alone) const;

  // Syncs that changed something each start a new epoch and remember whose geometry changed
  // (moved, reshaped, appeared or went: what a ray meets), for the last kLogEpochs epochs.
  static constexpr std::size_t kLogEpochs = 64;
  std::uint64_t epoch() const { return epoch_; }
  // Whose geometry changed after epoch @p since; nullopt when the log no longer reaches back so far, or
  // when more than @p most entities changed (testing each would cost more than starting
  // anew).
  std::optional<std::set<EntityId>> changedSince(std::uint64_t since,
                                                 std::size_t most = std::numeric_limits<std::size_t>::max()) const;
  // Every entity that changed in the latest epoch, its geometry or not (a turned gaze).
  const std::vector<EntityId>& lastChanged() const;

  // Mrays/s of the top-level scene cast one at a time and in packets of 16, on @p threads
  // threads at once: each packet from one of @p eyes towards random points of one box (min,
  // max); not counted in raysCast().
  std::pair<double, double> throughput(const std::vector<Vec3>& eyes, const std::vector<Vec3>& box_min,
                                       const std::vector<Vec3>& box_max, std::size_t rays, unsigned seed,
                                       unsigned threads = 1) const;

  /// The side of a chunk, metres.
  static constexpr double kChunkMetres = 32.0;
  std::size_t chunks() const { return chunks_.size(); }

  // Rays cast since construction (both kinds), for benchmarks.
  std::uint64_t raysCast() const { return rays_.load(std::memory_order_relaxed); }
  std::size_t prototypes() const { return prototypes_.size(); }
  std::size_t instances() const;

 private:
  struct Prototype {
    RTCScene scene = nullptr;
    int users = 0;
    bool filtered = false;  // has the ignored-parts filter
  };
  struct Chunk {
    RTCScene scene = nullptr;
    std::size_t instances = 0;
    bool dirty = false;
    float lo[3] = {0, 0, 0}, hi[3] = {-1, -1, -1};  // its bounds at the last commit
  };
  struct Instance {
    EntityId entity;
    std::string part;
    std::string key;  // prototype key
    RTCScene prototype = nullptr;
    Chunk* chunk = nullptr;
    std::uint64_t chunk_key = 0;
    unsigned geom_id = RTC_INVALID_GEOMETRY_ID;  // unique over every chunk
    Pose pose = Pose::Identity();
    Pose inverse = Pose::Identity();
  };
  struct Wanted {
    std::string part;
    const Shape* shape;
    std::string key;
    Pose pose;
  };

  std::vector<unsigned> ignoredIds(const EntityId& viewer, const std::vector<std::string>& ignored) const;
  // The prototype of @p shape; a body part's gets the filter that skips ignored parts.
  RTCScene prototypeFor(const std::string& key, const Shape& shape, bool body_part);
  void releasePrototype(const std::string& key);
  void place(Instance& instance, const Pose& pose);
  void removeEntity(const EntityId& id);
  static std::uint64_t chunkKeyOf(const Entity& entity);
  Chunk& chunkAt(std::uint64_t key);
  // The chunks a ray from @p origin along @p direction may meet before @p tfar.
  static bool mayMeet(const Chunk& chunk, const float origin[3], const float direction[3], float tfar);
  // The live chunks, nearest to @p origin first.
  std::vector<const Chunk*> chunksByDistance(const Vec3& origin) const;
  // rtcIntersect16 over each of @p chunks, in order, that the packet's valid rays may meet.
  void intersect16(const int* valid, RTCRayHit16& packet, RTCIntersectContext& context,
                   const std::vector<const Chunk*>& chunks) const;

  RTCDevice device_ = nullptr;
  std::map<std::uint64_t, Chunk> chunks_;
  std::vector<const Chunk*> live_chunks_;  // those with instances, committed
  // Geometry ids are unique over the chunks (instance ids name the hit and the parts a
  // viewpoint skips); freed ones are reused after the next commit.
  unsigned next_geom_id_ = 0;
  std::vector<unsigned> free_geom_ids_, freed_geom_ids_;
  std::map<std::string, Prototype> prototypes_;
  std::map<EntityId, std::vector<std::unique_ptr<Instance>>> instances_;
  std::vector<Instance*> by_geom_id_;
  std::map<EntityId, std::uint64_t> synced_;  // each entity's revision last synced
  std::uint64_t synced_revision_ = 0;         // the scene's
  std::uint64_t epoch_ = 0;
  std::deque<std::pair<std::uint64_t, std::vector<EntityId>>> log_;
  std::vector<EntityId> last_changed_;
  mutable std::atomic<std::uint64_t> rays_{0};  // queries may run on several threads
};

// A key equal for equal shapes: primitives by their dimensions, meshes by identity.
std::string shapeKey(const Shape& shape);

// Appends every shape of @p scene the ray scene holds (objects, agents' body parts) but the
// parts agents' own viewpoints look through (the head its eyes sit in, a pointing hand: a
// ray from those eyes would stop there at once), tessellated as the ray scene tessellates
// it, in world coordinates: x, y, z per vertex, three indices per triangle.
void appendWorldTriangles(const Scene& scene, std::vector<float>& vertices, std::vector<std::uint32_t>& triangles);

}  // namespace vantage::core

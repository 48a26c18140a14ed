#pragma once
/// @file diagnostics.hpp
/// @brief What benchmarks and tests measure of an engine, beside running it: baselines
/// computed from scratch, counters of rays and IK solves, the ray-casting ceiling, the kept
/// views' memory. Not needed to embed the engine.
/// @code
/// vantage::Diagnostics d(engine);
/// const auto baseline = d.recomputeAll(vantage::Diagnostics::Recompute::Naive);
/// std::cout << d.raysCast() << " rays, " << d.keptViews().bytes << " bytes of kept views\n";
/// @endcode

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "vantage/engine.hpp"
#include "vantage/sdk/scene_view.hpp"

namespace vantage {

/// Raw ray throughput of the engine's ray-casting scene (the geometry visibility queries use),
/// on as many threads at once as the engine evaluates with.
struct RayThroughput {
  double single_mrays_per_s = 0;  ///< rtcIntersect1, one ray at a time
  double packet_mrays_per_s = 0;  ///< rtcIntersect16, coherent packets from one eye
  std::uint64_t rays = 0;         ///< cast by each of the two
};

/// The scene as visibility casts rays into it, flattened: every shape (objects, agents' body
/// parts) as world-frame triangles, with the viewpoints and the objects' boxes. What an
/// independent ray caster needs to measure the hardware's ceiling on the same triangles.
struct SceneGeometry {
  std::vector<float> vertices;          ///< x, y, z of each vertex, metres, world frame
  std::vector<std::uint32_t> triangles;  ///< three vertex indices a triangle
  /// An agent's eyes: its camera's pose (looking along +x, y left, z up) and field.
  struct Eye {
    EntityId agent;
    Pose pose = Pose::Identity();
    sdk::ViewField field;
  };
  std::vector<Eye> eyes;
  std::vector<sdk::Aabb> objects;  ///< world boxes of the objects with a shape
};

/// The kept views of visibility (see docs/configuration.md, `visibility.kept_views_mib`).
struct KeptViewStats {
  std::size_t bytes = 0;   ///< held now
  std::size_t views = 0;   ///< kept now
  std::size_t limit = 0;   ///< the bound in bytes (0: none)
  std::uint64_t leases = 0;     ///< visibility queries that used a kept view
  std::uint64_t evictions = 0;  ///< views dropped for the bound
  std::uint64_t misses = 0;     ///< queries whose view had been dropped, so traced anew
};

/// Measurements of one engine. Holds a reference: the engine must outlive it.
class Diagnostics {
 public:
  explicit Diagnostics(const Engine& engine) : engine_(engine) {}

  /// How recomputeAll() works.
  enum class Recompute {
    Naive,   ///< every pair; visibility two rays a sample, one ray at a time, nothing culled
    Culled,  ///< the engine's own path: pair and field culling, packets of rays, its threads
  };
  /// Every pair of every on-change and periodic relation evaluated from scratch, leaving the
  /// incremental state alone, sorted: the baselines of benchmarks.
  std::vector<sdk::Fact> recomputeAll(Recompute method = Recompute::Naive) const;
  /// What the on-change and periodic relations state now, sorted like recomputeAll().
  std::vector<sdk::Fact> statedFacts() const;
  /// Pairs evaluated during the last step, per relation.
  std::map<std::string, std::uint64_t> lastStepEvaluations() const;
  /// From now on, how long each pair a frame budget deferred waited, from the update that owed
  /// it to its evaluation (Engine::stepWithin, catchUp), is kept until taken.
  void keepDeferredLags() const;
  /// Those waits, in seconds, since the last call.
  std::vector<double> takeDeferredLags() const;
  /// Rays cast by visibility queries since the engine started.
  std::uint64_t raysCast() const;
  /// Inverse-kinematics solves run by reachability since the engine started.
  std::uint64_t ikSolves() const;
  /// Seconds spent inside the IK solver by those solves.
  double ikSeconds() const;
  /// The kept views now.
  KeptViewStats keptViews() const;
  /// Casts @p rays rays (in each of the two ways) from the agents' eyes towards points of
  /// random objects, through the same ray-casting scene the visibility queries use: the
  /// ceiling their throughput is measured against. Runs on the engine's threads() at once.
  RayThroughput measureRayThroughput(std::size_t rays, unsigned seed) const;
  /// The scene's geometry as the ray-casting scene holds it now (see SceneGeometry), but the
  /// body parts agents' own viewpoints look through (the head the eyes sit in, a pointing
  /// hand and forearm).
  SceneGeometry sceneGeometry() const;

 private:
  const Engine& engine_;
};

}  // namespace vantage

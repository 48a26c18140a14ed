#pragma once
// Geometric queries over the scene, answered with FCL.

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <tuple>

#include "kinematics.hpp"
#include "ray_scene.hpp"
#include "scene.hpp"
#include "vantage/sdk/scene_view.hpp"

namespace fcl {
template <typename S>
class CollisionGeometry;
}

namespace vantage::core {

class Geometry final : public sdk::GeometryQueries {
 public:
  explicit Geometry(const Scene& scene) : scene_(scene) {}
  ~Geometry() override;

  double distance(const EntityId& a, const EntityId& b) const override;
  std::optional<sdk::Viewpoint> viewpoint(const EntityId& agent, sdk::ViewKind kind) const override;
  sdk::Visibility visibility(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                             double threshold) const override;
  std::optional<EntityId> alongAxis(const EntityId& viewer, const sdk::Viewpoint& from) const override;
  using sdk::GeometryQueries::reach;
  // The search for a collision-free posture (reach.cpp). Safe to call from several threads
  // at once between two sync() calls.
  sdk::Reach reach(const EntityId& agent, const EntityId& target, const sdk::ReachOptions& options) const override;

  // The chains an agent reaches with (cached per body model).
  const std::vector<KinematicChain>& chainsOf(const Entity& agent) const;
  // What the chain at posture @p q collides with: entities of the environment (all but
  // @p agent and @p target) and @p agent itself for self-collisions.
  std::vector<EntityId> collisions(const Entity& agent, const KinematicChain& chain, const Eigen::VectorXd& q,
                                   const EntityId& target) const;
  // How deep the chain at posture @p q goes into @p blockers (the deepest contact, metres;
  // @p agent among them for self-collisions).
  double penetration(const Entity& agent, const KinematicChain& chain, const Eigen::VectorXd& q,
                     const std::vector<EntityId>& blockers) const;
  // Pairs of a chain's links (two or more joints apart) that collide at posture @p q.
  std::set<std::pair<std::string, std::string>> selfContacts(const KinematicChain& chain, const Eigen::VectorXd& q) const;
  // IK solves run since construction, for benchmarks.
  std::uint64_t ikSolves() const { return ik_solves_.load(); }
  // Time spent inside the IK solver, for benchmarks.
  double ikSeconds() const { return 1e-9 * static_cast<double>(ik_nanoseconds_.load()); }

  // Brings the ray-casting scene up to date; the scheduler calls it before evaluating.
  void sync() const {
    rays_.sync(scene_);
    forgetViewsOfGone();
    forgetWarmStartsOfGone();
  }
  // Whether something with world box @p box may hide part of one argument from the other
  // (a conservative test: false means it cannot).
  bool mayLieBetween(const EntityId& a, const EntityId& b, const sdk::Aabb& box) const;
  static bool mayLieBetween(const Entity& a, const Entity& b, const sdk::Aabb& box);

  // Rays per axis of the sampling window around a target: the target's projection gets
  // about this squared many rays, whatever its size and distance.
  void setSamplesPerAxis(int n) { samples_per_axis_ = n; }
  int samplesPerAxis() const { return samples_per_axis_; }
  const RayScene& rays() const { return rays_; }

  // The naive path, for baselines: visibility casts every sample's two rays one at a time and
  // culls nothing. Results equal the fast path's but for rays grazing an edge.
  void setNaive(bool naive) const { naive_ = naive; }
  bool naive() const { return naive_; }
  // The paper's method instead of the window: a fixed @p width x @p height pixel grid over
  // each view's field (0 = off).
  void setPixelGrid(int width, int height) {
    grid_width_ = width;
    grid_height_ = height;
  }
  // While on, views are traced anew and not kept: a recomputation from scratch.
  void setFromScratch(bool on) const { from_scratch_ = on; }
  bool fromScratch() const { return from_scratch_; }

  // Sample directions from @p eye over @p box's projection (see samplesPerAxis), with each
  // one's solid-angle weight; `window` is false when the eye is inside the box's extent and
  // the directions cover the whole sphere.
  struct Sampling {
    bool window = false;
    std::vector<Vec3> directions;
    std::vector<double> weights;
  };
  // With @p fine twice @p samples_per_axis, each sample is one of the @p fine grid's.
  static Sampling samplingDirections(const Vec3& eye, const sdk::Aabb& box, int samples_per_axis, int fine = 0);

 private:
  struct Tally;
  // The image plane of a sampling window (see samplingDirections): cell (i, j) of n x n.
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
  static Window windowOf(const Vec3& eye, const sdk::Aabb& box, int n, int fine = 0);
  // What some samples of a grid met already, by sample: kUnknown, kNotTarget (not part of
  // the target's projection), kOutside (part of it, out of the field), or the sample's
  // seen_by code into `occluders`.
  struct Known {
    static constexpr int kUnknown = -1, kNotTarget = -2, kOutside = -3;
    std::vector<int> result;
    std::vector<EntityId> occluders;
  };
  // What one view of one target showed at its last evaluation: for each sample of the
  // target's projection inside the field, its weight and what it met first.
  struct ViewCache {
    std::uint64_t epoch = 0;  // the ray scene's, when last brought up to date
    Pose view = Pose::Identity();
    int full_axis = 0;         // samples per axis configured then
    int samples_per_axis = 0;  // of the grid traced (the coarse one when it sufficed)
    std::vector<std::uint32_t> samples;  // indices into the grid's directions
    std::vector<float> weights;          // relative solid angles: float is ample, and small
    std::vector<std::uint16_t> seen_by;  // 0: the target itself; k: occluders[k - 1]
    std::vector<EntityId> occluders;
    double outside_weight = 0;  // of the samples of the projection outside the field
    int outside_samples = 0;
    std::uint16_t occluderIndex(const EntityId& id);
  };
  // Traces the samples of @p sampling but those @p known gives; @p outside receives the
  // indices of the samples of the target's projection outside the field.
  void traceSamples(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target, const sdk::Aabb& box,
                    const Sampling& sampling, ViewCache& entry, const Known* known = nullptr,
                    std::vector<std::uint32_t>* outside = nullptr) const;
  static Tally tallyOf(const ViewCache& entry, bool& uniform);
  // Brings @p entry up to date by recasting the rays motions may have changed; false when
  // the viewer or the target changed (or the change log no longer reaches back), and the
  // view must be traced anew.
  bool refresh(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target, const sdk::Aabb& box,
               ViewCache& entry) const;
  void forgetViewsOfGone() const;
  void forgetWarmStartsOfGone() const;
  // Whether a ray from @p eye along @p direction, stopped at @p distance by another entity,
  // met the surface @p target rests on at the contact: the hit lies no higher than the
  // target's bottom (within kContact) and the target's own surface is within kContact
  // beyond it. Such a ray sees the target: its support does not hide it.
  static constexpr double kContact = 0.01;
  bool supportAtContact(const EntityId& target, const sdk::Aabb& box, const Vec3& eye, const Vec3& direction,
                        double distance) const {
    return (eye + distance * direction).z() <= box.min.z() + kContact &&
           rays_.hitsAloneWithin(target, eye, direction, distance + kContact);
  }
  class ObstacleField;
 public:
  struct PlacedLink;  // one link's geometry at a posture (reach.cpp)
 private:
  // The chain's link geometry at posture @p q.
  std::vector<PlacedLink> placedLinks(const Entity& agent, const KinematicChain& chain, const Eigen::VectorXd& q) const;
  // Calls f(geometry, pose, world box) for each collision shape of @p e (an agent's body
  // parts, or the object's shape) until f returns true.
  template <class F>
  void forEachCollisionShape(const Entity& e, F&& f) const;
  sdk::Visibility pixelGridVisibility(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                                      const sdk::Aabb& box, double threshold) const;
  // By viewer, target, field shape and extents, and ignored parts.
  using ViewKey = std::tuple<EntityId, EntityId, int, double, double, std::string>;
  mutable std::map<ViewKey, ViewCache> view_cache_;
  mutable std::mutex view_cache_mutex_;  // visibility queries of distinct views run concurrently
  struct Cached {
    std::uint64_t shape_revision = 0;
    std::shared_ptr<fcl::CollisionGeometry<double>> geometry;
  };
  std::shared_ptr<fcl::CollisionGeometry<double>> geometryOf(const Entity& e) const;
  std::shared_ptr<fcl::CollisionGeometry<double>> geometryOf(const std::shared_ptr<const Shape>& shape) const;

  const Scene& scene_;
  mutable std::mutex fcl_mutex_;  // guards cache_ and part_geometry_: reach queries run concurrently
  mutable std::map<EntityId, Cached> cache_;
  mutable RayScene rays_;
  mutable std::map<const Shape*, std::pair<std::shared_ptr<const Shape>, std::shared_ptr<fcl::CollisionGeometry<double>>>>
      part_geometry_;
  mutable std::mutex chains_mutex_;
  mutable std::map<std::string, std::vector<KinematicChain>> chains_;  // by body model key; never erased
  // The posture of the last answer by agent, target and end effector: the next query's first seed.
  mutable std::mutex warm_mutex_;
  mutable std::map<std::tuple<EntityId, EntityId, std::string>, Eigen::VectorXd> warm_starts_;
  mutable std::atomic<std::uint64_t> ik_solves_{0};
  mutable std::atomic<std::uint64_t> ik_nanoseconds_{0};
  int samples_per_axis_ = 40;
  mutable bool naive_ = false;
  mutable bool from_scratch_ = false;
  int grid_width_ = 0, grid_height_ = 0;
};

}  // namespace vantage::core

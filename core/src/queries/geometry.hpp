#pragma once
// The geometry facade: every query a relation may ask (sdk::GeometryQueries), answered by
// the parts of this folder: collision (FCL), visibility (ray scene, sampling, kept views, the
// paper's pixel grid) and reach (kinematic chains, collision-aware IK).
//
// Thread safety: sync() brings what the queries read up to date (ray scene, FCL geometry,
// chains) and runs alone, between steps. The queries may then run on any number of threads:
// they read that state, keep their scratch on their own stack, lease the kept view they
// update, and count with atomics. How visibility works (naive, from scratch) is an argument
// of the query, not a setting: see withMode().

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <tuple>

#include "queries/collision.hpp"
#include "queries/ray_scene.hpp"
#include "queries/reach.hpp"
#include "queries/visibility/kept_views.hpp"
#include "queries/visibility/sampling.hpp"
#include "world/kinematics.hpp"
#include "world/scene.hpp"
#include "vantage/sdk/scene_view.hpp"

namespace vantage::core {

// How one evaluation's visibility queries work.
struct QueryMode {
  // The baseline: every sample's two rays cast one at a time, nothing culled. Results equal
  // the fast path's but for rays grazing an edge.
  bool naive = false;
  // Views traced anew and not kept: a recomputation from scratch.
  bool from_scratch = false;
};

class Geometry;

// The queries of one Geometry in one mode: what a recomputation hands its relations.
class ModedGeometry final : public sdk::GeometryQueries {
 public:
  ModedGeometry(const Geometry& geometry, QueryMode mode) : geometry_(geometry), mode_(mode) {}
  double distance(const EntityId& a, const EntityId& b) const override;
  std::optional<sdk::Viewpoint> viewpoint(const EntityId& agent, sdk::ViewKind kind) const override;
  sdk::Visibility visibility(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                             double threshold) const override;
  std::optional<EntityId> alongAxis(const EntityId& viewer, const sdk::Viewpoint& from) const override;
  using sdk::GeometryQueries::reach;
  sdk::Reach reach(const EntityId& agent, const EntityId& target, const sdk::ReachOptions& options) const override;

 private:
  const Geometry& geometry_;
  QueryMode mode_;
};

class Geometry final : public sdk::GeometryQueries {
 public:
  explicit Geometry(const Scene& scene) : scene_(scene) {}
  ~Geometry() override;

  double distance(const EntityId& a, const EntityId& b) const override;
  // The distance between two geometries placed elsewhere than the scene has them.
  double distanceBetween(const Placement& a, const Placement& b) const { return shapes_.distance(a, b); }
  std::optional<sdk::Viewpoint> viewpoint(const EntityId& agent, sdk::ViewKind kind) const override;
  sdk::Visibility visibility(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                             double threshold) const override {
    return visibility(viewer, from, target, threshold, QueryMode{});
  }
  sdk::Visibility visibility(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                             double threshold, const QueryMode& mode) const;
  std::optional<EntityId> alongAxis(const EntityId& viewer, const sdk::Viewpoint& from) const override;
  using sdk::GeometryQueries::reach;
  // The search for a collision-free posture (reach.cpp).
  sdk::Reach reach(const EntityId& agent, const EntityId& target, const sdk::ReachOptions& options) const override;

  // These queries in @p mode.
  ModedGeometry withMode(QueryMode mode) const { return ModedGeometry(*this, mode); }

  // The reach search's parts, for tests and the bench (see reach.hpp).
  const ReachSearch& reachSearch() const { return reach_; }
  // How people's bodies are modelled in reach queries (ReachSearch::PersonModel).
  void setPersonModel(ReachSearch::PersonModel model) { reach_.setPersonModel(model); }
  const std::vector<KinematicChain>& chainsOf(const Entity& agent) const { return reach_.chainsOf(agent); }
  std::vector<EntityId> collisions(const Entity& agent, const KinematicChain& chain, const Eigen::VectorXd& q,
                                   const EntityId& target) const {
    return reach_.collisions(agent, chain, q, target);
  }
  double penetration(const Entity& agent, const KinematicChain& chain, const Eigen::VectorXd& q,
                     const std::vector<EntityId>& blockers) const {
    return reach_.penetration(agent, chain, q, blockers);
  }
  std::set<std::pair<std::string, std::string>> selfContacts(const KinematicChain& chain, const Eigen::VectorXd& q) const {
    return reach_.selfContacts(chain, q);
  }
  std::uint64_t ikSolves() const { return reach_.ikSolves(); }
  double ikSeconds() const { return reach_.ikSeconds(); }

  // Brings what the queries read up to date: the ray-casting scene, the FCL geometry of
  // every entity and the chains of every agent; drops the kept views and warm starts of
  // entities gone. The scheduler calls it before evaluating, never during.
  void sync();

  // Rays per axis of the sampling window around a target: the target's projection gets
  // about this squared many rays, whatever its size and distance.
  void setSamplesPerAxis(int n) { samples_per_axis_ = n; }
  // How near the threshold a coarse pass's visible share must be for the full grid to be
  // traced when its samples disagree (1: whenever they disagree).
  void setRefineWithin(double share) { refine_within_ = share; }
  int samplesPerAxis() const { return samples_per_axis_; }
  // The paper's method instead of the window: a fixed @p width x @p height pixel grid over
  // each view's field (0 = off).
  void setPixelGrid(int width, int height) {
    grid_width_ = width;
    grid_height_ = height;
  }
  const RayScene& rays() const { return rays_; }
  KeptViews& keptViews() { return views_; }
  const KeptViews& keptViews() const { return views_; }

 private:
  struct Tally;
  // What some samples of a grid met already, by sample: kUnknown, kNotTarget (not part of
  // the target's projection), kOutside (part of it, out of the field), or the sample's
  // seen_by code into `occluders`.
  struct Known {
    static constexpr int kUnknown = -1, kNotTarget = -2, kOutside = -3;
    std::vector<int> result;
    std::vector<EntityId> occluders;
  };
  // Traces the samples of @p sampling but those @p known gives.
  void traceSamples(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target, const sdk::Aabb& box,
                    const Sampling& sampling, KeptView& entry, const Known* known = nullptr) const;
  static Tally tallyOf(const KeptView& entry, bool& uniform);
  // Brings @p entry up to date by recasting the rays motions may have changed; false when
  // the viewer or the target changed (or the change log no longer reaches back), and the
  // view must be traced anew.
  bool refresh(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target, const sdk::Aabb& box,
               KeptView& entry) const;
  // Whether a coarse pass's tally stands without the full grid.
  bool coarseSuffices(const Tally& tally, bool uniform, double threshold) const;
  // The coarse pass's samples of @p entry, kept at the full grid (nested in it); nullopt
  // when the grids are not nested.
  std::optional<KeptView> coarseOf(const Vec3& eye, const sdk::Aabb& box, const KeptView& entry) const;
  // Brings @p entry, traced from the same eye in another orientation, to @p from's field:
  // samples that left it are outside now, those that entered get their scene rays.
  void turn(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target, const sdk::Aabb& box,
            KeptView& entry) const;
  sdk::Visibility naiveVisibility(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                                  const sdk::Aabb& box, double threshold) const;
  sdk::Visibility pixelGridVisibility(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                                      const sdk::Aabb& box, double threshold) const;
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

  const Scene& scene_;
  RayScene rays_;
  CollisionShapes shapes_;
  mutable KeptViews views_;  // synchronized inside: leased one view per query
  ReachSearch reach_{scene_, shapes_};
  bool prepared_ = false;  // whether sync() has built the shapes of every entity once
  int samples_per_axis_ = 40;
  double refine_within_ = 1.0;
  // Fewer coarse samples of the target than this always go on to the full grid.
  static constexpr int kDecidedSamples = 64;
  // An eye that turned on itself (a gaze, a camera turned about its own centre) moves by a
  // rounding error: within this, metres, its kept rays stand.
  static constexpr double kSameEye = 1e-9;
  int grid_width_ = 0, grid_height_ = 0;
};

}  // namespace vantage::core

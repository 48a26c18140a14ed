#pragma once
// The change-triggered scheduler: evaluates each relation only for the argument pairs whose
// declared dependencies changed, and turns what the relations state into fact changes.

#include <limits>
#include <algorithm>
#include <deque>
#include <map>
#include <optional>
#include <memory>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>
#include <chrono>

#include "beliefs/beliefs.hpp"
#include "queries/geometry.hpp"
#include "world/scene.hpp"
#include "scheduling/changes.hpp"
#include "scheduling/occlusion_culling.hpp"
#include "scheduling/watchdog.hpp"
#include "scheduling/worker_pool.hpp"
#include "vantage/plugins.hpp"
#include "vantage/sdk/relation.hpp"

namespace vantage::core {


struct RelationSlot {
  std::shared_ptr<const void> keep_alive;  // the plugin library: declared first, freed last
  sdk::RelationDescriptor descriptor;
  std::unique_ptr<sdk::Relation> relation;
  sdk::Trigger trigger = sdk::Trigger::OnChange;
  double period = 0.0;
  Isolation isolation = Isolation::InProcess;
  double deadline = 0.0;  // seconds per evaluation; 0: none
};

// Counters per relation, for reports and benches.
struct RelationStats {
  std::uint64_t evaluations = 0;  // pairs evaluated, in all
  std::uint64_t last_step_evaluations = 0;
  std::uint64_t failures = 0;
};

// Whether an entity of kind @p entity may take an argument of kind @p kind.
bool fitsKind(sdk::ArgumentKind kind, EntityKind entity);
// Whether two boxes are near enough for a relation of locality @p l to state something: the
// first grown by the margin and by size_factor times the larger box meets the second.
inline bool nearBoxes(const sdk::Locality& l, const sdk::Aabb& a, const sdk::Aabb& b) {
  const double grow = l.margin + l.size_factor * std::max(a.largestDimension(), b.largestDimension());
  return a.expanded(grow).intersects(b);
}

// The entities of @p scene that may be near @p box as @p l says (nearBoxes): the grid's
// neighbours within the reach two boxes no larger than SpatialGrid::kLargest can have, and every
// larger one; replaces @p out.
void nearCandidates(const Scene& scene, const sdk::Locality& l, const sdk::Aabb& box, std::vector<const Entity*>& out);

class Scheduler {
 public:
  // @p geometry is brought up to date (Geometry::sync) before each evaluation, here alone.
  Scheduler(const Scene& scene, Geometry& geometry) : scene_(scene), geometry_(geometry) {}

  /// Where the watchdog reports an in-process evaluation past its deadline, from its own
  /// thread (default: standard error). Set before the first step.
  void setHangReport(Watchdog::Report report) { watchdog_.emplace(std::move(report)); }

  void add(RelationSlot slot);
  bool has(const std::string& relation) const;
  const sdk::RelationDescriptor& descriptor(const std::string& relation) const;
  sdk::Trigger trigger(const std::string& relation) const;
  std::vector<std::string> relationNames() const;

  // Brings every scheduled relation up to date with @p changes (taken from the scene), and
  // evaluates whatever the relations owe from earlier budgeted steps.
  std::vector<BaseChange> step(const ChangeSet& changes, double time) { return step(changes, time, std::nullopt); }
  // The same within @p budget seconds of work from the call: cheap relations are brought up
  // to date whole; the others (moderate, expensive) owe the pairs this step gives them, and
  // evaluate all they owe only when that fits in what is left of the budget, at the rate
  // their last evaluations took (else everything stays owed, for catchUp()).
  std::vector<BaseChange> step(const ChangeSet& changes, double time, std::optional<double> budget);
  // Evaluates what the relations owe, oldest first, at scene time @p time, for @p budget
  // seconds less what recent budgeted updates took (noteBudgetedUpdate; at least a tenth of it, and
  // at least one batch, so that every call makes progress; nullopt: everything). Perception
  // arriving meanwhile waits at most that long, and then its cheap work.
  std::vector<BaseChange> catchUp(double time, std::optional<double> budget);
  // How long a budgeted update took whole (this step and what its host did with it: the
  // knowledge base, the rules): catch-ups leave room for the next one's (a decaying peak).
  void noteBudgetedUpdate(double seconds) { cheap_peak_seconds_ = std::max(0.9 * cheap_peak_seconds_, seconds); }
  // The relations that owe evaluations, sorted.
  std::vector<std::string> owing() const;
  // While on, how long each owed pair waited from the step that owed it to its evaluation,
  // in seconds (for benches: kept until taken).
  void keepOwedLags(bool on) { keep_owed_lags_ = on; }
  std::vector<double> takeOwedLags() { return std::exchange(owed_lags_, {}); }
  // The relations that evaluated a pair since the last step() or catchUp() began, sorted.
  std::vector<std::string> evaluatedLastStep() const;
  // Evaluates one pair of an on-demand (or any) relation now.
  std::vector<BaseChange> query(const std::string& relation, const EntityId& subject,
                                const EntityId& object, double time);
  // The same for many pairs of one relation at once: spread over the worker pool when the
  // relation is concurrent, recorded in the order given.
  std::vector<BaseChange> queryMany(const std::string& relation, const std::vector<std::pair<EntityId, EntityId>>& pairs,
                                    double time);
  // Which pairs of a relation a query needs: those involving one of @p involving (every pair
  // when null), in agent @p model's model ("" every model).
  struct QueryPairs {
    const std::set<EntityId>* involving = nullptr;
    EntityId model;
  };
  // The pairs of @p relation a query needs evaluated, valid as a step's would be (argument
  // kinds, symmetry, locality): what an on-demand relation is asked for.
  std::vector<std::pair<EntityId, EntityId>> queryPairs(const std::string& relation, const QueryPairs& wanted) const;
  // Every pair of every on-change and periodic relation evaluated anew, the incremental state
  // left alone. Naive: all pairs, visibility one ray at a time without culling (a baseline
  // and a check); otherwise the pairs and rays the engine's own culling keeps.
  std::vector<sdk::Fact> recomputeFromScratch(bool naive = true) const;
  // The facts currently stated by on-change and periodic relations.
  std::vector<sdk::Fact> currentFacts(bool include_on_demand = false) const;
  // The same, as additions attributed to their relation.
  std::vector<BaseChange> currentBase(bool include_on_demand) const;

  // Per-agent beliefs (deployment `beliefs: per_agent`): each step then updates @p beliefs
  // from the perception relation's measurements, and the relations that read beliefs state,
  // in each agent's model, what they state on that agent's belief. nullptr: every model is
  // computed on the scene.
  void setBeliefs(Beliefs* beliefs);
  // The beliefs the steps since the last call changed, per agent (what a journal records).
  BeliefChanges takeBeliefChanges() { return std::exchange(belief_changes_, {}); }
  // Whether @p relation is evaluated on each agent's belief.
  bool readsBeliefs(const std::string& relation) const;
  // Of the relations that read beliefs: the facts @p agent's model holds, and those it would
  // hold if it believed the scene (the scene evaluations' facts for its model).
  std::vector<sdk::Fact> heldBy(const EntityId& agent) const;
  std::vector<sdk::Fact> sceneFactsFor(const EntityId& agent) const;

  // When on, every evaluation records what it read, and reads of undeclared dependencies
  // are kept as contract violations.
  void setAudit(bool on) { audit_ = on; }

  // Threads that evaluate the pairs of relations declaring themselves concurrent (1: all on
  // the caller). Audited evaluations always run on the caller.
  void setThreads(unsigned threads) { pool_ = threads > 1 ? std::make_unique<WorkerPool>(threads) : nullptr; }
  unsigned threads() const { return pool_ ? pool_->threads() : 1; }
  const std::vector<std::string>& auditViolations() const { return violations_; }

  const std::vector<RuntimeFailure>& failures() const { return failures_; }
  /// Why @p relation was stopped (it crashed or overran its deadline); "" while it runs.
  std::string stopped(const std::string& relation) const;
  const RelationStats& stats(const std::string& relation) const;

 private:
  using Pair = std::pair<EntityId, EntityId>;
  struct State {
    RelationSlot slot;
    std::map<Pair, std::vector<sdk::Fact>> stated;  // what each pair last stated
    double last_run = -std::numeric_limits<double>::infinity();
    RelationStats stats;
    std::optional<sdk::Locality> locality;  // as the relation promised after configure()
    // With per-agent beliefs, a relation that reads them: `stated` is what it states on the
    // scene (shared by every agent that believes the pair's objects where they are), `held`
    // what each agent's model holds.
    bool per_agent = false;
    std::set<Pair> touched;  // pairs evaluated on the scene this step
    std::map<EntityId, std::map<Pair, std::vector<sdk::Fact>>> held;
    std::string stopped;  // why it no longer runs (a crash, an overrun); "" while it does
    // Under a frame budget, a moderate or expensive relation's pairs not yet evaluated since
    // a change: oldest first, each once.
    std::deque<std::pair<Pair, std::chrono::steady_clock::time_point>> owed_order;  // with when it was owed
    std::set<Pair> owed;
    double seconds_per_pair = 0.0;  // of its recent evaluations (a moving average): what owed pairs will take
  };

  std::vector<EntityId> candidates(sdk::ArgumentKind kind) const;
  std::vector<Pair> allPairs(const sdk::RelationDescriptor& d) const;
  // The pairs a relation may state something about: all, or those its locality keeps.
  std::vector<Pair> candidatePairs(const State& s) const;
  // The valid pairs whose boxes meet as @p l says, found by sweeping boxes along x.
  std::vector<Pair> localPairs(const sdk::RelationDescriptor& d, const sdk::Locality& l) const;
  // The same for boxes given per entity (the scene's, or an agent's belief).
  struct Placed {
    const EntityId* id;
    sdk::Aabb box;
    EntityKind kind;
  };
  std::vector<Pair> nearChanged(const State& s, const BeliefView& view, const std::set<EntityId>& around) const;
  std::vector<Pair> sweepPairs(const sdk::RelationDescriptor& d, const sdk::Locality& l, std::vector<Placed> items) const;
  bool near(const sdk::Locality& l, const EntityId& a, const EntityId& b) const;
  std::set<Pair> pairsToEvaluate(const State& s, const ChangeSet& changes) const;
  bool validPair(const sdk::RelationDescriptor& d, const EntityId& a, const EntityId& b) const;
  // Whether @p id, in the scene, may take an argument of @p kind.
  bool fitsArgument(sdk::ArgumentKind kind, const EntityId& id) const;
  // Evaluates one pair; throws (with the plugin's message) on failure or contract breach.
  std::vector<sdk::Fact> evaluate(const State& s, const EntityId& subject, const EntityId& object,
                                  const sdk::SceneView& view, const sdk::GeometryQueries& queries) const;
  // What evaluating one pair gave: its facts, or why it failed.
  struct Outcome {
    std::vector<sdk::Fact> facts;
    std::optional<std::string> failure;
    bool stop = false;  // the failure stops the relation (a crash, an overrun)
  };
  Outcome attempt(const State& s, const Pair& pair, const sdk::GeometryQueries& queries) const {
    return attempt(s, pair, scene_, queries);
  }
  // One pair, as the relation's isolation and deadline say.
  Outcome attempt(const State& s, const Pair& pair, const sdk::SceneView& view, const sdk::GeometryQueries& queries) const;
  // One pair on this thread, exceptions caught.
  Outcome attemptHere(const State& s, const Pair& pair, const sdk::SceneView& view,
                      const sdk::GeometryQueries& queries) const;
  // Many pairs of a relation with isolation: process, in one worker process.
  std::vector<Outcome> attemptIsolated(const State& s, const std::vector<Pair>& pairs, const sdk::SceneView& view,
                                       const sdk::GeometryQueries& queries) const;
  // Every pair's outcome, in order; spread over the pool when the relation is concurrent.
  std::vector<Outcome> attemptAll(const State& s, const std::vector<Pair>& pairs, bool parallel,
                                  const sdk::GeometryQueries& queries) const;
  // Withdraws every fact of a stopped relation.
  void withdraw(State& s, std::vector<BaseChange>& out);
  // Turns a pair's outcome into fact changes against what it stated last.
  void record(State& s, const Pair& pair, Outcome outcome, double time, std::vector<BaseChange>& out);
  void evaluateAll(State& s, const std::set<Pair>& pairs, double time, std::vector<BaseChange>& out);
  void evaluateAll(State& s, const std::vector<Pair>& pairs, double time, std::vector<BaseChange>& out);
  // Whether a budget defers @p s's evaluations (a moderate or expensive relation that runs on
  // change or periodically).
  static bool deferrable(const State& s);
  // Whether an owed pair can still be evaluated: its entities are in the scene and of the
  // relation's argument kinds (owed before one went, or changed kind: not).
  bool stillValid(const sdk::RelationDescriptor& d, const Pair& pair) const;
  // Adds @p pairs to what @p s owes (each pair once, where it already stands in line).
  static void owe(State& s, const std::set<Pair>& pairs);
  // Evaluates the @p most oldest pairs @p s owes (0: all).
  using Clock = std::chrono::steady_clock;
  void payOwed(State& s, std::size_t most, double time, std::vector<BaseChange>& out);
  // Brings the beliefs up to date with this step's perception and shares the relations that
  // read them out to every model (per-agent beliefs).
  // @p catching_up: no new perception, only sightings owed since the last update decided.
  void updateBeliefs(const ChangeSet& changes, double time, bool catching_up, std::vector<BaseChange>& out);
  // Pairs of the perception relation still owed: their sighting is not decided yet.
  std::set<Pair> perceptionOwed() const;
  void evaluateInto(State& s, const Pair& pair, double time, std::vector<BaseChange>& out);

  // Per-agent beliefs (beliefs.cpp's counterpart here: scheduler_beliefs.cpp).
  std::vector<Perception> perceptions() const;
  // Brings every model's facts of relation @p s up to date with this step's scene
  // evaluations and belief changes.
  void distribute(State& s, const BeliefChanges& changed, const ChangeSet& changes, double time,
                  std::vector<BaseChange>& out);
  // What agent @p agent's model holds of each of @p pairs now: shared from the scene
  // evaluation when the agent believes the pair's objects where they are, else evaluated on
  // its belief (a relation in a worker process: all of them in one worker).
  void assign(State& s, const EntityId& agent, const BeliefView& view, const std::vector<Pair>& pairs, double time,
              std::vector<BaseChange>& out);
  // The facts of one evaluation as @p agent's model holds them.
  std::vector<sdk::Fact> asHeldBy(const State& s, const EntityId& agent, const Pair& pair,
                                  std::vector<sdk::Fact> facts) const;
  // The pairs valid in @p view (and near, for a relation with a locality), all or those
  // involving an entity of @p around; for a relation with an agent argument, only @p
  // view's agent's pairs.
  std::vector<Pair> beliefPairs(const State& s, const BeliefView& view, const std::set<EntityId>* around) const;
  bool validIn(const sdk::RelationDescriptor& d, const BeliefView& view, const EntityId& a, const EntityId& b) const;
  bool nearIn(const sdk::Locality& l, const BeliefView& view, const EntityId& a, const EntityId& b) const;
  // Every pair of a relation reading beliefs evaluated anew on each agent's belief.
  void recomputeBeliefs(const State& s, bool naive, std::vector<sdk::Fact>& out) const;
  // Turns new facts of (agent, pair) into changes against what the model held.
  void replaceHeld(State& s, const EntityId& agent, const Pair& pair, std::vector<sdk::Fact> fresh,
                   std::vector<BaseChange>& out);

  const Scene& scene_;
  Geometry& geometry_;
  std::map<std::string, State> states_;
  bool audit_ = false;
  mutable std::vector<std::string> violations_;
  std::vector<RuntimeFailure> failures_;
  std::unique_ptr<WorkerPool> pool_;
  Beliefs* beliefs_ = nullptr;
  BeliefChanges belief_changes_;  // what the last step changed, until takeBeliefChanges()
  double cheap_peak_seconds_ = 0.0;  // budgeted updates' whole time (noteBudgetedUpdate): a decaying peak
  bool keep_owed_lags_ = false;
  std::vector<double> owed_lags_;
  std::set<Pair> perception_undecided_;  // the perception relation's pairs owed at the last belief update
  mutable std::optional<Watchdog> watchdog_;  // reports in-process overruns; made with the first deadline
};

}  // namespace vantage::core

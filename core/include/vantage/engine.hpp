#pragma once
/// @file engine.hpp
/// @brief The embedding API: build an engine from a deployment, feed it perception, step it,
/// read facts, subscribe to changes, ask queries.
///
/// @code
/// vantage::Engine engine(vantage::loadDeployment("deploy.yaml"));
/// engine.addObject({"TABLE", vantage::sdk::BoxShape{{1.2, 0.8, 0.05}}, at(0, 0, 0.725), false});
/// engine.addAgent(human);
/// for (const auto& change : engine.step(0.0)) print(change);
/// @endcode

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vantage/deployment.hpp"
#include "vantage/entities.hpp"
#include "vantage/journal.hpp"
#include "vantage/knowledge.hpp"
#include "vantage/perception.hpp"
#include "vantage/scene_state.hpp"
#include "vantage/plugins.hpp"
#include "vantage/sdk/plugin.hpp"

namespace vantage {

/// How to build an engine beyond what the deployment says.
/// How visibility (sees, looksAt, pointsAt) samples a target's projection.
struct VisibilitySampling {
  enum class Method {
    /// A window just covering the target, `samples_per_axis` squared rays over it, a
    /// half-resolution pass first: the same accuracy at any size and distance.
    Window,
    /// The method of the paper: a fixed `grid_width` x `grid_height` pixel grid over the
    /// view's field, the target's pixels alone against its pixels in the scene. Small or
    /// distant targets get few pixels; for comparisons.
    PixelGrid,
  };
  Method method = Method::Window;
  int samples_per_axis = 40;
  /// Of the window: when the half-resolution pass's samples disagree (some seen, some hidden
  /// or out of the field), the full grid is traced only if the visible share is within this
  /// of the query's threshold, or nothing was found hiding a target not seen. Farther, the
  /// half-resolution share and decision stand (the full grid moves a share by a few
  /// hundredths). 1 (the default): the full grid whenever the samples disagree, every share
  /// within 0.01 of a dense reference. 0.15 halves the rays of a walk through a large scene
  /// for shares within about 0.025, the same decisions (docs/performance.md).
  double refine_within = 1.0;
  int grid_width = 320;
  int grid_height = 240;
};

struct EngineOptions {
  /// Searched after the deployment's paths and before VANTAGE_PLUGIN_PATH.
  std::vector<std::string> plugin_paths;
  /// Skip the directory search entirely (only `linked_relations` run).
  bool search_plugins = true;
  /// After the configured paths, also search VANTAGE_PLUGIN_PATH, the folder beside the
  /// program and the install folder. Off: only the deployment's and these `plugin_paths`.
  bool default_search_path = true;
  /// Relations linked into the program itself, registered before any library.
  std::vector<std::pair<sdk::RelationDescriptor, sdk::RelationFactory>> linked_relations;

  /// Journal every knowledge-base update to this SQLite file ("" = no journal). An
  /// existing journal is recovered: the models and their history are restored from it.
  std::string journal_path;
  JournalSync journal_sync = JournalSync::Full;
  /// What the journal records beyond what the engine checks itself (the relations loaded,
  /// their versions, triggers and parameters): the CLI gives a digest of the scenario and
  /// deployment files. The identity is kept in the journal; recovering a journal kept for
  /// another identity throws InputError naming the journal.
  std::string journal_identity;
  /// What the updates after a recovery are.
  enum class Resume {
    /// New perception: the first update reconciles the restored models with what the
    /// relations state about the scene now (a restarted robot).
    Continue,
    /// The same inputs again (a replayed scenario): the first updates, up to the number the
    /// journal holds, bring the scene and relations back without touching the restored
    /// models, and must carry the same tags; the next one reconciles and goes on.
    Replay,
  };
  Resume resume = Resume::Continue;
  /// How visibility samples targets.
  VisibilitySampling visibility;
  /// Threads evaluating the pairs of concurrent relations (sees, looksAt, pointsAt; see
  /// sdk::RelationDescriptor::concurrent), the calling thread included: 0 = one per core,
  /// 1 = everything on the thread that calls step().
  unsigned threads = 0;
  /// Called, on the watchdog's own thread, with one line when an in-process evaluation runs
  /// past its relation's `deadline` while it still runs (the engine's thread is then inside
  /// the plugin). Default: the line goes to standard error.
  std::function<void(const std::string&)> on_hang;
};

/// How ask() answers.
struct AskOptions {
  /// The model to match ("" = every model, each answer naming its model).
  std::string model;
  /// Answer from history: the facts that held at this scene time, not the current ones.
  std::optional<double> at;
  /// Evaluate the on-demand relations the query's predicates need first (not with `at`).
  bool compute_on_demand = true;
  /// The most answers (over all models) and time (per model) the query may take; beyond
  /// them, ask() throws UsageError saying which.
  QueryLimits limits;
};

/// A running relation as the engine configured it.
struct RelationInfo {
  sdk::RelationDescriptor descriptor;
  sdk::Trigger trigger;               ///< after the deployment's override
  double period = 0.0;
  std::map<std::string, double> parameters;  ///< the values in force
  std::string library;
  Isolation isolation = Isolation::InProcess;
  double deadline = 0.0;  ///< seconds one evaluation may take; 0: no deadline
  /// Why the relation was stopped (a crash, an overrun: see RuntimeFailure::stopped); empty
  /// while it runs.
  std::string stopped;
};

/// Where an agent's belief and the scene disagree: what the agent's model holds of one
/// subject and predicate and what it would hold if the agent believed the scene as perceived
/// (the robot's view). "SALLY believes MARBLE isIn BASKET; it isIn BOX".
struct Divergence {
  std::string agent;
  std::string subject;
  std::string predicate;
  std::vector<std::string> believed;  ///< objects of the facts in the agent's model only
  std::vector<std::string> actual;    ///< objects of the facts the scene gives only
  /// Whether the agent knows where the subject is (false: it saw the place empty).
  bool subject_located = true;
  /// When the agent last perceived the subject (absent: never, or the subject is an agent).
  std::optional<double> subject_last_perceived;
  /// One line for people.
  std::string text() const;
};

/// What a restart brought back of the scene from its journal (EngineOptions::Resume::Continue).
struct SceneRestore {
  std::uint64_t through = 0;  ///< the last update whose perception was applied again
  std::size_t steps = 0;      ///< recorded perception steps applied
  std::size_t entities = 0;   ///< entities in the scene afterwards
  std::size_t beliefs = 0;    ///< beliefs put back (`beliefs: per_agent`)
};

/// The situation-assessment engine. Not thread-safe: call it from one thread.
class Engine {
 public:
  /// Loads plugins and checks @p deployment against them; throws InputError naming the
  /// config file and line for unknown relations, parameters or rule predicates, and for
  /// load failures under the strict policy.
  explicit Engine(const Deployment& deployment = {}, EngineOptions options = {});
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  /// @name Perception updates (applied at the next step)
  /// Each throws InputError, leaving the scene as it was, when the input is invalid.
  ///@{
  void addObject(const ObjectSpec& object);
  void addAgent(const AgentSpec& agent);
  void move(const EntityId& id, const Pose& pose);
  void remove(const EntityId& id);
  void setGaze(const EntityId& agent, std::optional<Vec3> target);
  /// The agent looks at entity @p target, and keeps looking at it as it moves.
  void setGazeAt(const EntityId& agent, const EntityId& target);
  void setPointing(const EntityId& agent, std::optional<sdk::Pointing> pointing);
  /// A robot's joint values, as in scenarios (degrees for revolute joints, metres for
  /// prismatic ones); joints not named keep their values.
  void setJoints(const EntityId& robot, const std::map<std::string, double>& joints);
  /// Applies a whole perception report, or nothing: every item is checked (ids, kinds,
  /// finite poses, shapes and meshes, URDFs, joints) before the scene changes. Throws
  /// UpdateError naming the item's field and what is wrong, or InputError naming a mesh or
  /// URDF file that cannot be read; the scene is then as it was.
  void apply(const PerceptionUpdate& update);
  /// Tells @p agent where @p object is now: its belief of the object becomes the scene's at
  /// the next step. Throws UsageError when @p agent is not an agent or @p object not an object
  /// in the scene. With `beliefs: shared` every agent knows already: nothing changes.
  void inform(const EntityId& agent, const EntityId& object);
  ///@}

  /// Whether each agent's model holds what that agent believes (`beliefs: per_agent`).
  bool perAgentBeliefs() const;
  /// The facts of relations reading beliefs on which @p agent's model and the scene disagree,
  /// by subject and predicate, sorted. Empty with shared beliefs, or for an agent whose belief
  /// is the scene (a robot). Throws UsageError for an unknown agent.
  std::vector<Divergence> divergences(const std::string& agent) const;

  /// Every entity as the engine holds it now, sorted by id: what a host draws or streams.
  std::vector<EntityState> sceneState() const;
  /// The kind of entity @p id, or nothing when it is not in the scene: a lookup, not a copy.
  std::optional<EntityKind> kindOf(const EntityId& id) const;
  /// The pose of entity @p id, or nothing when it is not in the scene.
  std::optional<Pose> poseOf(const EntityId& id) const;
  /// How many entities the scene holds.
  std::size_t entityCount() const;
  /// Scene time of the last update (0 before any).
  double lastTime() const;

  /// Evaluates what the updates since the last step affect, at scene time @p time, and
  /// returns every model's fact changes (removals first). Subscribers see them too.
  std::vector<FactChange> step(double time);

  /// Like step(), within the frame budget (frameBudget(); 0: step() itself), for a host that
  /// must answer at the rate perception arrives. Relations of cost class cheap are brought up
  /// to date whole; moderate and expensive ones then evaluate the pairs this update gives
  /// them, and what they owe from before, only if that fits in the rest of the budget at the
  /// rate of their recent evaluations. If it does not, they owe those pairs, and this update
  /// holds the cheap relations' facts alone: its FactUpdate (subscribeUpdates()) lists the
  /// relations it evaluated and those pending. catchUp() goes on with them, and so does the
  /// next stepWithin() or step() (everything): nothing is dropped, and once nothing is owed
  /// the facts are those step() gives. The first update after a journal's recovery is whole:
  /// it matches the restored models with the scene.
  std::vector<FactChange> stepWithin(double time);
  /// Goes on evaluating what the relations owe, oldest first, as an update of its own at the
  /// last update's scene time (FactUpdate::catches_up names the update whose perception it
  /// evaluates), for the frame budget less what recent stepWithin() updates took (1.2 times
  /// their decaying peak; at least a tenth of the budget and one batch of pairs, so each call
  /// makes progress): the perception that arrives meanwhile waits at most about that long,
  /// and its cheap facts are then within the budget of its arrival. Without a budget, everything. Nothing owed: nothing
  /// happens, and no update is made.
  std::vector<FactChange> catchUp();
  /// The relations that owe evaluations (after stepWithin()), sorted; empty when every fact
  /// is current.
  std::vector<std::string> pendingRelations() const;
  /// Seconds of work stepWithin() and catchUp() may take (deployment `scheduling.frame_budget`).
  double frameBudget() const;
  /// Sets it; throws UsageError ("frame_budget") outside 0..3600 s.
  void setFrameBudget(double seconds);

  /// Evaluates @p relation for @p agent and @p object now (the order of the relation's
  /// arguments is taken from its descriptor). Throws std::invalid_argument when the
  /// relation is not running or the ids do not fit it.
  std::vector<FactChange> query(const std::string& relation, const EntityId& agent, const EntityId& object,
                                double time);

  /// Answers a pattern query (`?o isOn TABLE, ?o isVisible true`) over the models. On-demand
  /// relations that produce a predicate of the query (reachability) are evaluated first for
  /// the pairs the query can match, as one update. Throws std::invalid_argument for an
  /// unknown model.
  std::vector<QueryAnswer> ask(const Query& query, const AskOptions& options = {});

  /// Current facts of one agent's model, sorted.
  std::vector<FactRecord> facts(const std::string& model) const;
  /// The facts of @p model that held at scene time @p time (after the update at that time).
  /// Throws UsageError (field "at") for a time before the history kept (`history:`).
  std::vector<FactRecord> factsAt(const std::string& model, double time) const;
  /// The scene time from which history is complete; empty while no ended period was
  /// dropped by the retention (`history:` in the deployment). history() holds no period
  /// that ended before it.
  std::optional<double> historyKeptFrom() const;
  /// Every period in which a fact matching @p pattern held in @p model, oldest first: since
  /// when a fact holds, what held when.
  std::vector<FactInterval> history(const std::string& model, const TriplePattern& pattern) const;
  /// The agents that have a model.
  std::vector<std::string> models() const;

  /// Asserts facts no relation computes (prior knowledge, an import) as one update; they
  /// hold until the agent whose model they are in goes. Rules apply to them.
  std::vector<FactChange> assertFacts(const std::vector<FactRecord>& facts, const std::string& source, double time);

  /// Calls @p callback with every fact change, in order. Returns an id for unsubscribe().
  int subscribe(std::function<void(const FactChange&)> callback);
  /// Calls @p callback when an answer of @p query starts or stops holding in @p model ("" =
  /// any model): a one-pattern query sees exactly the additions and removals of the facts
  /// it matches. Answers that already hold are not announced (ask() gives them).
  int subscribe(Query query, std::string model, std::function<void(const AnswerChange&)> callback);
  /// Calls @p callback with each whole update (every model's changes at one time), after it
  /// is journaled. For mirrors and logs.
  int subscribeUpdates(std::function<void(const FactUpdate&)> callback);
  void unsubscribe(int id);

  /// Tags the following updates (journaled with them), e.g. the scenario step.
  void setUpdateTag(std::string tag);
  /// Updates applied so far (the number of the last one), counting recovered ones.
  std::uint64_t updateCount() const;
  /// The journal, or nullptr without one.
  const Journal* journal() const;
  /// What the journal gave back of the scene at start: with Resume::Continue, every
  /// perception update it recorded is applied again and the agents' beliefs put back, so
  /// the scene is as it was at the last update (its facts follow at the next one). Empty
  /// without a journal, with Resume::Replay, or when the journal recorded no perception.
  const std::optional<SceneRestore>& restoredScene() const;

  /// What the plugin loader did.
  const LoadReport& loadReport() const;
  /// Non-fatal findings about the configuration (`file:line: relation 'sees' is not available`).
  const std::vector<std::string>& notices() const;
  /// Evaluations that threw or broke the relation contract.
  const std::vector<RuntimeFailure>& failures() const;
  /// The relations that run.
  std::vector<RelationInfo> relations() const;
  /// True when a relation of that name runs.
  bool hasRelation(const std::string& name) const;

  /// Re-evaluates every pair from scratch and lists every fact on which that differs from
  /// the incremental state ("" when they agree): the check behind incremental evaluation.
  std::vector<std::string> incrementalDiscrepancies() const;
  /// Threads evaluating concurrent relations (EngineOptions::threads, resolved).
  unsigned threads() const;
  /// Changes how visibility samples targets from the next evaluation on.
  void setVisibilitySampling(const VisibilitySampling& sampling);
 private:
  friend class Diagnostics;  // vantage/diagnostics.hpp: measurements for benchmarks and tests
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vantage

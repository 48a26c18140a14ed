#pragma once
/// @file relation.hpp
/// @brief The Relation interface and its static description.

#include <limits>
#include <map>
#include <optional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "vantage/sdk/fact.hpp"
#include "vantage/sdk/scene_view.hpp"
#include "vantage/sdk/types.hpp"

namespace vantage::sdk {

/// How expensive one evaluation is, as the plugin's author judges it (Cheap unless set), shown
/// by `vantage plugins`. Under a frame budget (deployment `scheduling.frame_budget`, the live
/// host's default), it orders the work of an update: cheap relations are brought up to date
/// first and whole; moderate then expensive ones evaluate what they owe in what is left of
/// the budget, and their facts follow in later updates when it is not enough. Without a
/// budget (Engine::step) it changes nothing. A relation too expensive to follow every change
/// is made `on_demand`, as reachability is.
enum class CostClass { Cheap, Moderate, Expensive };

/// When the scheduler evaluates a relation. A deployment may override it.
enum class Trigger {
  OnChange,  ///< after each update, for the argument pairs whose dependencies changed
  Periodic,  ///< every `period` seconds of scene time, for every pair
  OnDemand,  ///< only when a query asks for a pair
};

/// Which scene a relation's evaluations read when each agent keeps its own belief (deployment
/// `beliefs: per_agent`). In agent A's model, a relation reading beliefs is evaluated on the
/// scene as A believes it: the objects A perceived, where A last perceived them.
enum class Reads {
  /// Belief for relations between objects (neither argument an agent: isOn, isIn), Scene
  /// for relations with an agent argument (sees, reachable).
  Auto,
  /// Each agent's belief. Its facts go to every model (`model` empty) or to the model of its
  /// agent argument; the context's geometry answers distance() only.
  Belief,
  /// The scene as perceived now: what an agent can do now (see, point, reach).
  Scene,
};

/// What an argument of a relation ranges over.
enum class ArgumentKind { Object, Agent, Entity };

/// Which argument a dependency is about.
enum class Role {
  Subject,    ///< the first argument
  Object,     ///< the second argument
  AnyEntity,  ///< any entity of the scene: a change anywhere re-evaluates every pair
  Between,    ///< any entity that may lie between the two arguments (an occluder): a change
              ///< re-evaluates only the pairs whose line of sight it may cross
};

/// "This relation reads @p aspect of @p role". The scheduler re-evaluates a pair only when
/// one of its declared dependencies changed, so an undeclared read gives stale facts.
struct Dependency {
  Role role;
  Aspect aspect;
};

/// The pose and shape of both arguments: what a relation between two geometries reads.
inline std::vector<Dependency> poseAndShapeOfBoth() {
  return {{Role::Subject, Aspect::Pose}, {Role::Subject, Aspect::Shape},
          {Role::Object, Aspect::Pose}, {Role::Object, Aspect::Shape}};
}

/// The type of a parameter's value.
enum class ParameterType {
  Number,   ///< a real number in [min, max]
  Integer,  ///< a whole number in [min, max]
  Boolean,  ///< `true` or `false`
  Choice,   ///< one of `choices`, written by its name
};

/// One allowed value of a Choice parameter: its name in configs, and the value it stands for.
struct ParameterChoice {
  std::string name;
  double value = 0.0;
};

/// One tunable parameter: name, type, default, allowed range and what it means.
struct ParameterSpec {
  ParameterSpec() = default;
  ParameterSpec(std::string name_, ParameterType type_, double default_value_, std::string doc_,
                std::string unit_ = "", double min_ = -std::numeric_limits<double>::infinity(),
                double max_ = std::numeric_limits<double>::infinity())
      : name(std::move(name_)), type(type_), default_value(default_value_), doc(std::move(doc_)),
        unit(std::move(unit_)), min(min_), max(max_) {}

  std::string name;
  ParameterType type = ParameterType::Number;
  double default_value = 0.0;
  std::string doc;
  std::string unit;  ///< "m", "deg", "" ...
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  std::vector<ParameterChoice> choices;  ///< for ParameterType::Choice
  /// One value for every relation that declares it (from the same SDK declaration): set
  /// under any of them in the deployment, it holds for all, so that relations which must
  /// agree (isNextTo stays silent where isOn holds) cannot be configured apart.
  bool shared = false;
};

/// Everything the host needs to know about a relation before running it.
struct RelationDescriptor {
  std::string name;     ///< relation name used in configs and queries ("isOn")
  std::string version;  ///< the plugin's own version ("1.0.0")
  std::string summary;  ///< one line for `vantage plugins`
  ArgumentKind subject = ArgumentKind::Object;
  ArgumentKind object = ArgumentKind::Object;
  /// Evaluated once per unordered pair (subject id < object id) when true.
  bool symmetric = false;
  CostClass cost = CostClass::Cheap;
  Trigger trigger = Trigger::OnChange;
  double period = 0.0;  ///< seconds, for Trigger::Periodic
  /// evaluate() may run for several pairs at once, on several threads: it keeps no state of
  /// its own between calls and uses only its context (whose queries are thread-safe). The
  /// scheduler then spreads a step's pairs over the engine's threads.
  bool concurrent = false;
  std::vector<Dependency> dependencies;
  /// Which scene it reads with per-agent beliefs.
  Reads reads = Reads::Auto;
  std::vector<std::string> predicates;  ///< every predicate its facts may use
  std::vector<ParameterSpec> parameters;
};

/// Parameter values for one relation instance, checked against its ParameterSpecs.
class Parameters {
 public:
  Parameters() = default;
  explicit Parameters(std::map<std::string, double> values) : values_(std::move(values)) {}

  /// A numeric parameter; throws std::out_of_range naming it when it is not declared.
  double number(const std::string& name) const {
    auto it = values_.find(name);
    if (it == values_.end()) throw std::out_of_range("no parameter named '" + name + "'");
    return it->second;
  }
  /// An integer parameter.
  long integer(const std::string& name) const { return static_cast<long>(number(name)); }
  /// A boolean parameter.
  bool flag(const std::string& name) const { return number(name) != 0.0; }
  /// All values by name.
  const std::map<std::string, double>& values() const { return values_; }

 private:
  std::map<std::string, double> values_;
};

/// A promise that lets the scheduler skip pairs far apart: the relation states nothing about a
/// pair unless the world box of one argument, grown on every side by
/// `margin + size_factor * (its own largest dimension)`, meets the other's box.
struct Locality {
  double margin = 0.0;       ///< metres
  double size_factor = 0.0;  ///< times the argument's own largest box dimension
};

/// What a relation is given to evaluate one pair.
struct EvaluationContext {
  const SceneView& scene;
  const GeometryQueries& geometry;
};

/// A relation between two entities, computed from the scene. One instance serves one
/// deployment; `evaluate` must be deterministic and must state facts only about its two
/// arguments, with predicates from its descriptor.
class Relation {
 public:
  virtual ~Relation() = default;
  /// Called once before any evaluation with the deployment's parameter values.
  virtual void configure(const Parameters& parameters) { (void)parameters; }
  /// States, through @p out, every fact that holds for (@p subject, @p object).
  virtual void evaluate(const EvaluationContext& context, const EntityId& subject,
                        const EntityId& object, FactSink& out) const = 0;
  /// Where the relation can hold, as configured: pairs outside it are never evaluated (and
  /// what they stated goes). The default, nullopt, makes every pair a candidate. A promise
  /// broken here loses facts: the SDK harness checks it against evaluating every pair.
  virtual std::optional<Locality> locality() const { return std::nullopt; }
};

/// The parameter values a descriptor declares as defaults.
inline Parameters defaultParameters(const RelationDescriptor& descriptor) {
  std::map<std::string, double> values;
  for (const auto& p : descriptor.parameters) values[p.name] = p.default_value;
  return Parameters{std::move(values)};
}

/// A Choice parameter's values as configs write them: "4 | 8".
inline std::string choiceNames(const ParameterSpec& spec) {
  std::string out;
  for (const auto& c : spec.choices) out += (out.empty() ? "" : " | ") + c.name;
  return out;
}

/// Printable names of the enums, as they are written in configs.
inline const char* toString(CostClass c) {
  switch (c) {
    case CostClass::Cheap: return "cheap";
    case CostClass::Moderate: return "moderate";
    case CostClass::Expensive: return "expensive";
  }
  return "?";
}
inline const char* toString(ParameterType t) {
  switch (t) {
    case ParameterType::Number: return "number";
    case ParameterType::Integer: return "integer";
    case ParameterType::Boolean: return "boolean";
    case ParameterType::Choice: return "choice";
  }
  return "?";
}
inline const char* toString(Trigger t) {
  switch (t) {
    case Trigger::OnChange: return "on_change";
    case Trigger::Periodic: return "periodic";
    case Trigger::OnDemand: return "on_demand";
  }
  return "?";
}
inline const char* toString(ArgumentKind k) {
  switch (k) {
    case ArgumentKind::Object: return "object";
    case ArgumentKind::Agent: return "agent";
    case ArgumentKind::Entity: return "entity";
  }
  return "?";
}
inline const char* toString(Reads r) {
  switch (r) {
    case Reads::Auto: return "auto";
    case Reads::Belief: return "belief";
    case Reads::Scene: return "scene";
  }
  return "?";
}
/// Whether a relation with descriptor fields @p reads, @p subject and @p object reads beliefs.
inline bool readsBelief(Reads reads, ArgumentKind subject, ArgumentKind object) {
  if (reads != Reads::Auto) return reads == Reads::Belief;
  return subject != ArgumentKind::Agent && object != ArgumentKind::Agent;
}
inline const char* toString(Role r) {
  switch (r) {
    case Role::Subject: return "subject";
    case Role::Object: return "object";
    case Role::AnyEntity: return "any";
    case Role::Between: return "between";
  }
  return "?";
}

}  // namespace vantage::sdk

#pragma once
/// @file deployment.hpp
/// @brief The deployment config: which relations run, their triggers, parameters and rules,
/// and where plugins are found.

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "vantage/plugins.hpp"
#include "vantage/knowledge.hpp"
#include "vantage/mesh_import.hpp"
#include "vantage/ontology.hpp"
#include "vantage/sdk/relation.hpp"

namespace vantage {

/// Where a setting was written, for error messages.
struct SourceRef {
  std::string file;
  int line = 0;
};

/// A parameter value as written, checked against the relation's ParameterSpec later.
struct ParameterSetting {
  std::string text;  ///< the YAML scalar
  SourceRef where;
};

/// The settings of one relation.
struct RelationSetting {
  std::string name;
  SourceRef where;
  std::optional<bool> enabled;
  std::optional<sdk::Trigger> trigger;
  std::optional<double> period;
  std::map<std::string, ParameterSetting> parameters;
  /// `isolation: in_process | process`.
  std::optional<Isolation> isolation;
  /// `deadline:` seconds one evaluation may take (default: none in process,
  /// kIsolatedDeadlineSeconds isolated).
  std::optional<double> deadline;
};

/// A rule written in the config.
struct RuleSetting {
  Rule rule;
  SourceRef where;
};

/// Where the models are mirrored.
struct MirrorSetting {
  std::string sparql;  ///< SPARQL 1.1 Update endpoint, `http://host:port/path`
  bool clear = true;   ///< clear the model graphs first
  SourceRef where;
};

/// Whose scene the models are computed on (`beliefs:`), as written; absent keys keep the
/// defaults of BeliefSettings.
struct BeliefSetting {
  enum class Mode {
    PerAgent,  ///< each agent's model holds what that agent could know (its belief)
    Shared,    ///< every model is computed on the one scene
  };
  std::optional<Mode> mode;
  std::optional<std::string> perception;   ///< the relation whose `ratio` measurement perceives
  std::optional<double> seen_ratio;        ///< perceived when the ratio exceeds it
  std::optional<int> gone_after;           ///< updates of an empty believed place before the belief goes
  /// Where an empty believed place is noticed: in the field of attention (where the agent
  /// looks; true) or anywhere in its field of view (false).
  std::optional<bool> absence_in_attention;
  /// Whether furniture (`movable: false`) is known to every agent where it is, like the room
  /// (true), or perceived like any object (false).
  std::optional<bool> furniture_known;
  std::optional<std::vector<std::string>> perceivers;  ///< agents besides robots whose belief is the scene
  SourceRef where;
};

/// The belief settings in force.
struct BeliefSettings {
  BeliefSetting::Mode mode = BeliefSetting::Mode::PerAgent;
  std::string perception = "sees";
  double seen_ratio = 0.5;
  int gone_after = 3;
  bool absence_in_attention = true;
  bool furniture_known = true;
  std::set<std::string> perceivers;
  SourceRef where;       ///< where `beliefs:` was written (file "" for the defaults)
  bool written = false;  ///< whether `beliefs:` was written at all
};

/// What mesh import accepts (`meshes:`), as written; absent keys keep MeshLimits' defaults.
struct MeshSetting {
  std::optional<std::set<std::string>> formats;
  std::optional<std::uint64_t> max_file_bytes;
  std::optional<std::uint64_t> max_vertices;
  std::optional<std::uint64_t> max_triangles;
  std::optional<unsigned> max_nesting;
  std::optional<double> cpu_seconds;
  std::optional<std::uint64_t> memory_bytes;
  std::optional<bool> isolated;
  SourceRef where;
};

/// How much of the past is kept (`history:`), as written; absent keys keep
/// HistoryRetention's defaults.
struct HistorySetting {
  std::optional<double> keep_seconds;
  std::optional<std::uint64_t> keep_periods;
  std::optional<std::uint64_t> keep_updates;
  std::optional<std::uint64_t> snapshot_every;
  SourceRef where;
};

/// A whole deployment. Later settings (a scenario's `settings:`) override earlier ones key
/// by key with merge().
struct Deployment {
  std::string file;                         ///< "" for the built-in defaults
  std::vector<std::string> plugin_paths;    ///< absolute, in search order
  std::optional<LoadPolicy> policy;         ///< default: lenient
  std::map<std::string, RelationSetting> relations;
  bool builtin_rules = true;
  std::vector<RuleSetting> rules;
  /// Predicates of facts asserted from outside the relations (imports, Engine::assertFacts),
  /// which rules may use.
  std::set<std::string> asserted_predicates;
  /// How facts map to RDF (export, import, mirror); ORO's names when not given.
  std::optional<Ontology> ontology;
  std::optional<MirrorSetting> mirror;
  /// The memory bound of visibility's kept views, in MiB (`visibility.kept_views_mib`;
  /// 0: none). Beyond it the least recently used views go, and are traced anew when next
  /// asked for. Default: kDefaultKeptViewsMiB.
  std::optional<double> kept_views_mib;
  static constexpr double kDefaultKeptViewsMiB = 512;
  /// The frame budget, in seconds (`scheduling.frame_budget`; 0: none): how long the live
  /// host's update may take before the moderate and expensive relations' facts follow in
  /// later deltas (Engine::stepWithin). Default: kDefaultFrameBudget, one frame at 30 Hz.
  std::optional<double> frame_budget;
  static constexpr double kDefaultFrameBudget = 0.033;
  static constexpr double kMaxFrameBudget = 3600;  ///< seconds; 0 to this is accepted
  /// Per-agent beliefs or one shared scene (`beliefs:`); merged key by key.
  std::optional<BeliefSetting> beliefs;
  /// The settings in force: the defaults with `beliefs` over them.
  BeliefSettings beliefSettings() const;

  /// Mesh import's formats and limits (`meshes:`); merged key by key.
  std::optional<MeshSetting> meshes;
  /// The mesh limits in force: the defaults with `meshes` over them.
  MeshLimits meshLimits() const;

  /// How much history the knowledge base and the journal's memory keep (`history:`);
  /// merged key by key.
  std::optional<HistorySetting> history;
  /// The retention in force: the defaults with `history` over them.
  HistoryRetention historyRetention() const;

  /// Overlays @p over on this one.
  void merge(const Deployment& over);
};

/// Reads a deployment file; throws InputError with file and line.
Deployment loadDeployment(const std::string& path);

/// Relation names the contract defines; settings for one that no plugin provides are
/// reported as "relation not available" rather than rejected.
const std::vector<std::string>& contractRelationNames();

}  // namespace vantage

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
#include "vantage/rdf.hpp"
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

  /// Overlays @p over on this one.
  void merge(const Deployment& over);
};

/// Reads a deployment file; throws InputError with file and line.
Deployment loadDeployment(const std::string& path);

/// Relation names the contract defines; settings for one that no plugin provides are
/// reported as "relation not available" rather than rejected.
const std::vector<std::string>& contractRelationNames();

}  // namespace vantage

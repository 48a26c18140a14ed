#pragma once
// Binding: a deployment and the loaded relations become the relations that run (configured,
// with their trigger, period, isolation and deadline), the rules of the knowledge base, and
// what reports show of each. Every check of a deployment against the plugins is here; the
// engine and the SDK's test harness bind through it, so a relation that passes its contract
// test is configured the same way in a deployment.

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "loading/plugin_loader.hpp"
#include "scheduling/scheduler.hpp"
#include "vantage/deployment.hpp"
#include "vantage/engine.hpp"
#include "vantage/knowledge.hpp"

namespace vantage::core {

/// One relation bound to its settings: what the scheduler runs, and what reports show of it.
struct BoundRelation {
  RelationSlot slot;
  RelationInfo info;
};

/// What a deployment binds.
struct Binding {
  std::vector<BoundRelation> relations;  ///< the enabled relations, configured, by name
  std::vector<Rule> rules;               ///< the built-in rules (unless off), then the deployment's
};

/// "a, b, c", or "none": names listed in an error message.
std::string joinedNames(const std::vector<std::string>& items);

/// Whether @p value is one @p spec takes (its type, range or choices): "" when it is, else
/// what is wrong ("2.5 is not a valid integer in [1, 10]").
std::string parameterProblem(const sdk::ParameterSpec& spec, double value);

/// The parameter values of a relation: its defaults, overridden by @p values (each checked
/// by parameterProblem). Throws std::invalid_argument naming an unknown or invalid parameter.
std::map<std::string, double> parameterValues(const sdk::RelationDescriptor& descriptor,
                                              const std::map<std::string, double>& values);

/// Configures @p relation with @p values and checks what it promises of itself (a finite,
/// non-negative locality). Throws std::runtime_error saying what it rejected or broke.
void configureRelation(sdk::Relation& relation, const std::map<std::string, double>& values);

/// Makes one relation from its factory and configures it (configureRelation).
std::unique_ptr<sdk::Relation> instantiate(const sdk::RelationFactory& factory, const std::map<std::string, double>& values);

/// Binds deployment @p d to the relations @p loader holds. @p searched_plugins: plugin
/// directories were searched (no relation at all is then an error). Throws InputError naming
/// the deployment's file and line: an unknown relation or parameter, a value out of range, a
/// shared parameter set apart, a trigger without its period, an enabled relation no plugin
/// provides, a strict plugin policy with failed loads, a rule naming a predicate nothing
/// produces or concluding one a relation states, a relation that rejects its configuration.
Binding bind(const Deployment& d, const PluginLoader& loader, bool searched_plugins);

}  // namespace vantage::core

#include "binding/binding.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>

#include "vantage/error.hpp"

namespace vantage::core {
namespace {

// A setting's text read as @p spec's type and checked against it.
double parseParameter(const sdk::ParameterSpec& spec, const ParameterSetting& setting, const std::string& relation) {
  const std::string& text = setting.text;
  const std::string field = "relations." + relation + "." + spec.name;
  if (spec.type == sdk::ParameterType::Boolean) {
    if (text == "true") return 1.0;
    if (text == "false") return 0.0;
    throw InputError(setting.where.file, setting.where.line, field + ": expected true or false, got '" + text + "'");
  }
  if (spec.type == sdk::ParameterType::Choice) {
    for (const auto& c : spec.choices)
      if (c.name == text) return c.value;
    throw InputError(setting.where.file, setting.where.line,
                     field + ": expected one of " + sdk::choiceNames(spec) + ", got '" + text + "'");
  }
  double value = 0.0;
  std::size_t used = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(value))
    throw InputError(setting.where.file, setting.where.line, field + ": expected a number, got '" + text + "'");
  if (const std::string problem = parameterProblem(spec, value); !problem.empty())
    throw InputError(setting.where.file, setting.where.line, field + ": " + problem);
  return value;
}

std::string searchedDirectories(const LoadReport& report) {
  std::string where;
  for (const auto& dir : report.searched) where += "\n  " + dir;
  return where.empty() ? std::string(" (no directory)") : where;
}

// Settings must name relations and parameters that exist, and enabled relations a plugin
// that provides them.
void checkSettings(const Deployment& d, const PluginLoader& loader) {
  std::vector<std::string> available;
  for (const auto& [name, entry] : loader.relations()) available.push_back(name);
  std::vector<std::pair<std::string, const RelationSetting*>> missing;
  for (const auto& [name, setting] : d.relations) {
    if (!loader.relations().count(name)) {
      const auto& contract = contractRelationNames();
      if (std::find(contract.begin(), contract.end(), name) == contract.end())
        throw InputError(setting.where.file, setting.where.line,
                         "unknown relation '" + name + "' (available: " + joinedNames(available) + ")");
      if (setting.enabled.value_or(true)) missing.push_back({name, &setting});
      continue;
    }
    const auto& desc = loader.relations().at(name).descriptor;
    for (const auto& [param, value] : setting.parameters) {
      const bool known = std::any_of(desc.parameters.begin(), desc.parameters.end(),
                                     [&param_name = param](const sdk::ParameterSpec& p) { return p.name == param_name; });
      if (!known) {
        std::vector<std::string> names{"enabled", "trigger", "period", "isolation", "deadline"};
        for (const auto& p : desc.parameters) names.push_back(p.name);
        throw InputError(value.where.file, value.where.line,
                         "relation '" + name + "' has no parameter '" + param + "' (it has: " + joinedNames(names) + ")");
      }
    }
    if (setting.trigger == sdk::Trigger::Periodic && !setting.period && desc.trigger != sdk::Trigger::Periodic)
      throw InputError(setting.where.file, setting.where.line,
                       "relations." + name + ": a periodic trigger needs a 'period' in seconds");
    const sdk::Trigger trigger = setting.trigger.value_or(desc.trigger);
    if (setting.period && trigger != sdk::Trigger::Periodic)
      throw InputError(setting.where.file, setting.where.line,
                       "relations." + name + ".period: a period is used only with trigger: periodic, and this relation's trigger is " +
                           sdk::toString(trigger));
  }
  if (!missing.empty()) {
    std::string names;
    for (const auto& [name, setting] : missing) names += (names.empty() ? "'" : ", '") + name + "'";
    throw InputError(missing.front().second->where.file, missing.front().second->where.line,
                     "relation" + std::string(missing.size() > 1 ? "s " : " ") + names +
                         (missing.size() > 1 ? " are" : " is") +
                         " enabled, but no loaded plugin provides it (set enabled: false to run without it); searched:" +
                         searchedDirectories(loader.report()));
  }
}

// The built-in rules, then the deployment's, whose premises must be produced.
std::vector<Rule> bindRules(const Deployment& d, const PluginLoader& loader) {
  std::vector<Rule> rules = d.builtin_rules ? builtinRules() : std::vector<Rule>{};
  std::set<std::string> produced;
  for (const auto& [name, entry] : loader.relations())
    produced.insert(entry.descriptor.predicates.begin(), entry.descriptor.predicates.end());
  for (const auto& r : rules) produced.insert(r.head[1]);
  produced.insert(d.asserted_predicates.begin(), d.asserted_predicates.end());
  for (const auto& r : d.rules) produced.insert(r.rule.head[1]);
  // A rule may not write what a relation states (two sources of one predicate would put both
  // `APPLE isVisible true` and `false` in a model), nor take a built-in rule's name.
  std::map<std::string, std::string> stated_by;
  for (const auto& [name, entry] : loader.relations())
    for (const auto& p : entry.descriptor.predicates) stated_by[p] = name;
  for (const auto& r : d.rules) {
    for (const auto& builtin : builtinRules())
      if (r.rule.name == builtin.name)
        throw InputError(r.where.file, r.where.line,
                         "rule '" + r.rule.name + "' has the name of a built-in rule; give it another name" +
                             (d.builtin_rules ? "" : " (built-in rules are off, but facts name their rule)"));
    if (auto it = stated_by.find(r.rule.head[1]); it != stated_by.end())
      throw InputError(r.where.file, r.where.line,
                       "rule '" + r.rule.name + "' concludes '" + r.rule.head[1] + "', which relation '" + it->second +
                           "' states; a rule may conclude only predicates no relation states");
  }
  for (const auto& r : d.rules) {
    for (const auto& pattern : r.rule.body)
      if (!produced.count(pattern[1]))
        throw InputError(r.where.file, r.where.line,
                         "rule '" + r.rule.name + "' uses predicate '" + pattern[1] +
                             "', which no relation or rule produces (known: " + joinedNames({produced.begin(), produced.end()}) + ")");
    rules.push_back(r.rule);
  }
  return rules;
}

const RelationSetting* settingOf(const Deployment& d, const std::string& name) {
  auto it = d.relations.find(name);
  return it == d.relations.end() ? nullptr : &it->second;
}

// A shared parameter takes one value for every relation that declares it: the one set under
// any of them (two different settings are an error naming both).
std::map<std::string, double> sharedValues(const Deployment& d, const PluginLoader& loader) {
  std::map<std::string, std::pair<double, SourceRef>> shared;
  for (const auto& [name, entry] : loader.relations()) {
    const RelationSetting* setting = settingOf(d, name);
    if (!setting || !setting->enabled.value_or(true)) continue;
    for (const auto& spec : entry.descriptor.parameters) {
      if (!spec.shared) continue;
      auto it = setting->parameters.find(spec.name);
      if (it == setting->parameters.end()) continue;
      const double v = parseParameter(spec, it->second, name);
      auto [known, fresh] = shared.try_emplace(spec.name, v, it->second.where);
      if (!fresh && known->second.first != v)
        throw InputError(it->second.where.file, it->second.where.line,
                         "relations." + name + "." + spec.name + ": '" + spec.name +
                             "' is shared by every relation that reads it, and is already set to a different value at " +
                             known->second.second.file + ":" + std::to_string(known->second.second.line));
    }
  }
  std::map<std::string, double> out;
  for (const auto& [name, value] : shared) out[name] = value.first;
  return out;
}

}  // namespace

std::string joinedNames(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& i : items) out += (out.empty() ? "" : ", ") + i;
  return out.empty() ? "none" : out;
}

std::string parameterProblem(const sdk::ParameterSpec& spec, double value) {
  if (spec.type == sdk::ParameterType::Choice) {
    const bool known = std::any_of(spec.choices.begin(), spec.choices.end(),
                                   [&](const sdk::ParameterChoice& c) { return c.value == value; });
    return known ? "" : "expected one of " + sdk::choiceNames(spec) + ", got " + std::to_string(value);
  }
  if (spec.type == sdk::ParameterType::Boolean) return value == 0.0 || value == 1.0 ? "" : "expected 0 or 1 (false or true)";
  std::ostringstream text;
  text << value;
  if (!std::isfinite(value)) return "expected a finite number, got " + text.str();
  if (spec.type == sdk::ParameterType::Integer && value != std::floor(value)) return "expected an integer, got " + text.str();
  if (value < spec.min || value > spec.max) {
    text << " is outside [" << spec.min << ", " << spec.max << "]";
    return text.str();
  }
  return "";
}

std::map<std::string, double> parameterValues(const sdk::RelationDescriptor& descriptor,
                                              const std::map<std::string, double>& values) {
  std::map<std::string, double> out = sdk::defaultParameters(descriptor).values();
  for (const auto& [name, value] : values) {
    auto spec = std::find_if(descriptor.parameters.begin(), descriptor.parameters.end(),
                             [&name = name](const sdk::ParameterSpec& p) { return p.name == name; });
    if (spec == descriptor.parameters.end())
      throw std::invalid_argument("relation '" + descriptor.name + "' has no parameter '" + name + "'");
    if (const std::string problem = parameterProblem(*spec, value); !problem.empty())
      throw std::invalid_argument(name + ": " + problem);
    out[name] = value;
  }
  return out;
}

void configureRelation(sdk::Relation& relation, const std::map<std::string, double>& values) {
  relation.configure(sdk::Parameters{values});
  // A broken promise of where it holds would silently lose facts: refused here.
  if (const auto locality = relation.locality();
      locality && !(std::isfinite(locality->margin) && locality->margin >= 0.0 && std::isfinite(locality->size_factor) &&
                    locality->size_factor >= 0.0))
    throw std::runtime_error("its locality() is not finite and non-negative (margin " + std::to_string(locality->margin) +
                             " m, size factor " + std::to_string(locality->size_factor) + ")");
}

std::unique_ptr<sdk::Relation> instantiate(const sdk::RelationFactory& factory, const std::map<std::string, double>& values) {
  std::unique_ptr<sdk::Relation> relation = factory();
  if (!relation) throw std::runtime_error("its factory returned no relation");
  configureRelation(*relation, values);
  return relation;
}

Binding bind(const Deployment& d, const PluginLoader& loader, bool searched_plugins) {
  const LoadReport& report = loader.report();
  if (d.policy.value_or(LoadPolicy::Lenient) == LoadPolicy::Strict && !report.problems.empty()) {
    std::string msg = "plugin policy is strict and " + std::to_string(report.problems.size()) + " plugin load(s) failed:";
    for (const auto& p : report.problems) msg += "\n  " + p.library + ": " + toString(p.failure) + ": " + p.reason;
    throw InputError(d.file, 0, msg);
  }
  if (loader.relations().empty() && searched_plugins)
    throw InputError(d.file, 0,
                     "no relation plugin was found, so no fact can be computed; searched:" + searchedDirectories(report) +
                         "\n(set VANTAGE_PLUGIN_PATH or the deployment's plugin_paths to the folder holding them)");
  checkSettings(d, loader);
  Binding binding;
  binding.rules = bindRules(d, loader);
  const std::map<std::string, double> shared = sharedValues(d, loader);
  for (const auto& [name, entry] : loader.relations()) {
    const RelationSetting* setting = settingOf(d, name);
    if (setting && !setting->enabled.value_or(true)) continue;
    BoundRelation bound;
    RelationSlot& slot = bound.slot;
    slot.keep_alive = entry.keep_alive;
    slot.descriptor = entry.descriptor;
    slot.trigger = setting && setting->trigger ? *setting->trigger : entry.descriptor.trigger;
    slot.period = setting && setting->period ? *setting->period : entry.descriptor.period;
    slot.isolation = setting && setting->isolation ? *setting->isolation : Isolation::InProcess;
    slot.deadline = setting && setting->deadline ? *setting->deadline
                    : slot.isolation == Isolation::Process ? kIsolatedDeadlineSeconds
                                                           : 0.0;
    std::map<std::string, double> values = sdk::defaultParameters(entry.descriptor).values();
    for (const auto& spec : entry.descriptor.parameters) {
      if (spec.shared && shared.count(spec.name)) values[spec.name] = shared.at(spec.name);
      else if (setting)
        if (auto it = setting->parameters.find(spec.name); it != setting->parameters.end())
          values[spec.name] = parseParameter(spec, it->second, name);
    }
    try {
      slot.relation = instantiate(entry.factory, values);
    } catch (const std::exception& e) {
      throw InputError(setting ? setting->where.file : entry.library, setting ? setting->where.line : 0,
                       "relation '" + name + "' rejected its configuration: " + e.what());
    }
    bound.info = RelationInfo{entry.descriptor, slot.trigger, slot.period, values, entry.library, slot.isolation, slot.deadline, ""};
    binding.relations.push_back(std::move(bound));
  }
  return binding;
}

}  // namespace vantage::core

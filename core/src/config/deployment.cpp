#include "vantage/deployment.hpp"

#include <filesystem>
#include <cctype>
#include <cmath>

#include "config/deployment_parse.hpp"
#include "config/yaml_support.hpp"

namespace vantage {

const std::vector<std::string>& contractRelationNames() {
  static const std::vector<std::string> names{"sees",        "looksAt", "pointsAt", "reachable",
                                              "isLocatedAt", "isOn",    "isIn",     "isNextTo"};
  return names;
}

namespace {

// A section given again (a scenario's `settings:` over its deployment) overrides key by key:
// each key the later one sets replaces the earlier's, the others stay, and the section is
// then reported where the later one was written.
template <class Setting, class... Keys>
void overlay(std::optional<Setting>& mine, const std::optional<Setting>& over, Keys Setting::*... keys) {
  if (!over) return;
  if (!mine) {
    mine = over;
    return;
  }
  const Setting& later = *over;
  Setting& earlier = *mine;
  ((later.*keys ? void(earlier.*keys = later.*keys) : void()), ...);
  earlier.where = later.where;
}

}  // namespace

void Deployment::merge(const Deployment& over) {
  for (const auto& p : over.plugin_paths) plugin_paths.push_back(p);
  if (over.policy) policy = over.policy;
  for (const auto& [name, setting] : over.relations) {
    auto it = relations.find(name);
    if (it == relations.end()) {
      relations[name] = setting;
      continue;
    }
    RelationSetting& mine = it->second;
    mine.where = setting.where;
    if (setting.enabled) mine.enabled = setting.enabled;
    if (setting.trigger) mine.trigger = setting.trigger;
    if (setting.period) mine.period = setting.period;
    if (setting.isolation) mine.isolation = setting.isolation;
    if (setting.deadline) mine.deadline = setting.deadline;
    for (const auto& [k, v] : setting.parameters) mine.parameters[k] = v;
  }
  if (!over.builtin_rules) builtin_rules = false;
  for (const auto& r : over.rules) rules.push_back(r);
  asserted_predicates.insert(over.asserted_predicates.begin(), over.asserted_predicates.end());
  if (over.ontology) ontology = over.ontology;
  if (over.mirror) mirror = over.mirror;
  if (over.kept_views_mib) kept_views_mib = over.kept_views_mib;
  if (over.frame_budget) frame_budget = over.frame_budget;
  overlay(meshes, over.meshes, &MeshSetting::formats, &MeshSetting::max_file_bytes, &MeshSetting::max_vertices,
          &MeshSetting::max_triangles, &MeshSetting::max_nesting, &MeshSetting::cpu_seconds, &MeshSetting::memory_bytes,
          &MeshSetting::isolated);
  overlay(history, over.history, &HistorySetting::keep_seconds, &HistorySetting::keep_periods,
          &HistorySetting::keep_updates, &HistorySetting::snapshot_every);
  overlay(beliefs, over.beliefs, &BeliefSetting::mode, &BeliefSetting::perception, &BeliefSetting::seen_ratio,
          &BeliefSetting::gone_after, &BeliefSetting::absence_in_attention, &BeliefSetting::furniture_known,
          &BeliefSetting::perceivers);
}

MeshLimits Deployment::meshLimits() const {
  MeshLimits l;
  if (!meshes) return l;
  const MeshSetting& m = *meshes;
  if (m.formats) l.formats = *m.formats;
  if (m.max_file_bytes) l.max_file_bytes = *m.max_file_bytes;
  if (m.max_vertices) l.max_vertices = *m.max_vertices;
  if (m.max_triangles) l.max_triangles = *m.max_triangles;
  if (m.max_nesting) l.max_nesting = *m.max_nesting;
  if (m.cpu_seconds) l.cpu_seconds = *m.cpu_seconds;
  if (m.memory_bytes) l.memory_bytes = *m.memory_bytes;
  if (m.isolated) l.isolated = *m.isolated;
  return l;
}

HistoryRetention Deployment::historyRetention() const {
  HistoryRetention h;
  if (!history) return h;
  if (history->keep_seconds) h.keep_seconds = *history->keep_seconds;
  if (history->keep_periods) h.keep_periods = *history->keep_periods;
  if (history->keep_updates) h.keep_updates = *history->keep_updates;
  if (history->snapshot_every) h.snapshot_every = *history->snapshot_every;
  return h;
}

BeliefSettings Deployment::beliefSettings() const {
  BeliefSettings s;
  if (!beliefs) return s;
  s.written = true;
  s.where = beliefs->where;
  if (beliefs->mode) s.mode = *beliefs->mode;
  if (beliefs->perception) s.perception = *beliefs->perception;
  if (beliefs->seen_ratio) s.seen_ratio = *beliefs->seen_ratio;
  if (beliefs->gone_after) s.gone_after = *beliefs->gone_after;
  if (beliefs->absence_in_attention) s.absence_in_attention = *beliefs->absence_in_attention;
  if (beliefs->furniture_known) s.furniture_known = *beliefs->furniture_known;
  if (beliefs->perceivers) s.perceivers.insert(beliefs->perceivers->begin(), beliefs->perceivers->end());
  return s;
}

namespace {

Deployment parseDeploymentFile(const std::string& path) {
  core::YamlReader reader(path);
  const YAML::Node root = reader.load();
  reader.checkTopLevel(root, "deployment file", {"format", "plugins", "relations", "builtin_rules", "rules", "ontology", "mirror",
                                  "asserted_predicates", "visibility", "beliefs", "meshes", "history",
                                  "scheduling"});
  if (root["format"] && reader.str(root["format"], "format") != "vantage-deployment/1")
    reader.fail(root["format"], "format", "expected 'vantage-deployment/1'");
  Deployment d;
  d.file = path;
  core::parseDeploymentKeys(reader, root, std::filesystem::path(path).parent_path().string(), d);
  return d;
}

}  // namespace

Deployment loadDeployment(const std::string& path) {
  try {
    return parseDeploymentFile(path);
  } catch (const YAML::Exception& e) {
    // Anything yaml-cpp itself rejects past parsing; the reader's checks name the field first.
    throw InputError(path, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.msg);
  }
}

}  // namespace vantage

namespace vantage::core {
namespace {
// scheme ":" then at least one character, none of them a space or <>"{}|^`\ ; a linear
// scan (a recursive regex engine overflows the stack on a long value).
bool isAbsoluteIri(const std::string& s) {
  const std::size_t colon = s.find(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == s.size()) return false;
  if (!std::isalpha(static_cast<unsigned char>(s[0]))) return false;
  for (std::size_t i = 1; i < colon; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (!std::isalnum(c) && c != '+' && c != '.' && c != '-') return false;
  }
  static const std::string forbidden = "<>\"{}|^`\\ ";
  for (std::size_t i = colon + 1; i < s.size(); ++i)
    if (forbidden.find(s[i]) != std::string::npos || static_cast<unsigned char>(s[i]) < 0x20) return false;
  return true;
}
}  // namespace

void parseDeploymentKeys(const YamlReader& r, const YAML::Node& node, const std::string& base_dir, Deployment& d) {
  namespace fs = std::filesystem;
  if (const YAML::Node plugins = node["plugins"]) {
    r.checkKeys(plugins, "plugins", {"paths", "policy"});
    if (const YAML::Node paths = plugins["paths"]) {
      r.expectSequence(paths, "plugins.paths");
      for (const auto& p : paths) {
        fs::path dir = r.str(p, "plugins.paths");
        if (dir.is_relative()) dir = fs::path(base_dir) / dir;
        d.plugin_paths.push_back(dir.lexically_normal().string());
      }
    }
    if (const YAML::Node policy = plugins["policy"]) {
      const std::string s = r.str(policy, "plugins.policy");
      if (s == "lenient") d.policy = LoadPolicy::Lenient;
      else if (s == "strict") d.policy = LoadPolicy::Strict;
      else r.fail(policy, "plugins.policy", "expected 'lenient' or 'strict', got '" + s + "'");
    }
  }
  if (const YAML::Node relations = node["relations"]) {
    r.expectMap(relations, "relations");
    for (const auto& kv : relations) {
      const std::string name = r.identifier(kv.first, "relations");
      const std::string field = "relations." + name;
      RelationSetting s;
      s.name = name;
      s.where = r.where(kv.first);
      if (kv.second.IsNull()) {
        d.relations[name] = s;
        continue;
      }
      r.expectMap(kv.second, field);
      for (const auto& item : kv.second) {
        const std::string key = r.key(item.first, field);
        if (key == "enabled") {
          s.enabled = r.boolean(item.second, field + ".enabled");
        } else if (key == "trigger") {
          const std::string t = r.str(item.second, field + ".trigger");
          if (t == "on_change") s.trigger = sdk::Trigger::OnChange;
          else if (t == "periodic") s.trigger = sdk::Trigger::Periodic;
          else if (t == "on_demand") s.trigger = sdk::Trigger::OnDemand;
          else r.fail(item.second, field + ".trigger", "expected on_change, periodic or on_demand, got '" + t + "'");
        } else if (key == "period") {
          s.period = r.positive(item.second, field + ".period");
        } else if (key == "isolation") {
          const std::string i = r.str(item.second, field + ".isolation");
          if (i == "in_process") s.isolation = Isolation::InProcess;
          else if (i == "process") s.isolation = Isolation::Process;
          else r.fail(item.second, field + ".isolation", "expected in_process or process, got '" + i + "'");
        } else if (key == "deadline") {
          s.deadline = r.positive(item.second, field + ".deadline");
        } else {
          if (!item.second.IsScalar()) r.fail(item.second, field + "." + key, "a parameter value is a number or a boolean");
          s.parameters[key] = ParameterSetting{item.second.Scalar(), r.where(item.first)};
        }
      }
      d.relations[name] = s;
    }
  }
  if (const YAML::Node b = node["builtin_rules"]) d.builtin_rules = r.boolean(b, "builtin_rules");
  if (const YAML::Node rules = node["rules"]) {
    r.expectSequence(rules, "rules");
    for (std::size_t i = 0; i < rules.size(); ++i) {
      const YAML::Node rule = rules[i];
      const std::string field = "rules[" + std::to_string(i) + "]";
      r.checkKeys(rule, field, {"name", "inverse", "as", "symmetric", "rule"});
      const std::string name = rule["name"] ? r.identifier(rule["name"], field + ".name") : "rule" + std::to_string(i);
      const int kinds = (rule["inverse"] ? 1 : 0) + (rule["symmetric"] ? 1 : 0) + (rule["rule"] ? 1 : 0);
      if (kinds != 1) r.fail(rule, field, "give exactly one of 'inverse' (with 'as'), 'symmetric' or 'rule'");
      RuleSetting s;
      s.where = r.where(rule);
      if (rule["inverse"]) {
        if (!rule["as"]) r.fail(rule, field, "an inverse rule needs 'as' (the inverse predicate)");
        s.rule = inverseRule(name, r.identifier(rule["inverse"], field + ".inverse"), r.identifier(rule["as"], field + ".as"));
      } else if (rule["symmetric"]) {
        s.rule = symmetricRule(name, r.identifier(rule["symmetric"], field + ".symmetric"));
      } else {
        try {
          s.rule = parseRule(name, r.str(rule["rule"], field + ".rule"));
        } catch (const std::invalid_argument& e) {
          r.fail(rule["rule"], field + ".rule", e.what());
        }
      }
      d.rules.push_back(std::move(s));
    }
  }
  auto absoluteIri = [&](const YAML::Node& n, const std::string& field) {
    const std::string value = r.str(n, field);
    if (!isAbsoluteIri(value)) {
      const std::string shown =
          value.size() > 200 ? value.substr(0, 200) + "... (" + std::to_string(value.size()) + " characters)" : value;
      r.fail(n, field, "'" + shown + "' is not an absolute IRI (like http://example.org/ns#)");
    }
    return value;
  };
  if (const YAML::Node o = node["ontology"]) {
    r.checkKeys(o, "ontology", {"entities", "predicates_namespace", "graphs", "predicates", "literal_objects"});
    Ontology ontology;
    if (o["entities"]) ontology.entities = absoluteIri(o["entities"], "ontology.entities");
    if (o["predicates_namespace"])
      ontology.predicates_namespace = absoluteIri(o["predicates_namespace"], "ontology.predicates_namespace");
    if (o["graphs"]) ontology.graphs = absoluteIri(o["graphs"], "ontology.graphs");
    if (const YAML::Node p = o["predicates"]) {
      r.expectMap(p, "ontology.predicates");
      for (const auto& kv : p) {
        const std::string name = r.identifier(kv.first, "ontology.predicates");
        ontology.predicates[name] = absoluteIri(kv.second, "ontology.predicates." + name);
      }
    }
    if (const YAML::Node l = o["literal_objects"]) {
      r.expectSequence(l, "ontology.literal_objects");
      ontology.literal_objects.clear();
      for (const auto& item : l) ontology.literal_objects.insert(r.identifier(item, "ontology.literal_objects"));
    }
    d.ontology = std::move(ontology);
  }
  if (const YAML::Node a = node["asserted_predicates"]) {
    r.expectSequence(a, "asserted_predicates");
    for (const auto& item : a) d.asserted_predicates.insert(r.identifier(item, "asserted_predicates"));
  }
  if (const YAML::Node v = node["visibility"]) {
    r.checkKeys(v, "visibility", {"kept_views_mib"});
    if (const YAML::Node k = v["kept_views_mib"]) {
      const double mib = r.number(k, "visibility.kept_views_mib");
      if (!(mib >= 0) || mib > 1e6) r.fail(k, "visibility.kept_views_mib", "expected 0 (no bound) to 1000000 MiB");
      d.kept_views_mib = mib;
    }
  }
  if (const YAML::Node v = node["scheduling"]) {
    r.expectMap(v, "scheduling");
    r.checkKeys(v, "scheduling", {"frame_budget"});
    if (const YAML::Node b = v["frame_budget"]) {
      const double seconds = r.number(b, "scheduling.frame_budget");
      if (!(seconds >= 0) || seconds > Deployment::kMaxFrameBudget)
        r.fail(b, "scheduling.frame_budget", "expected 0 (no budget) to 3600 seconds");
      d.frame_budget = seconds;
    }
  }
  if (const YAML::Node m = node["meshes"]) {
    r.expectMap(m, "meshes");
    r.checkKeys(m, "meshes", {"formats", "max_file_mib", "max_vertices", "max_triangles", "max_nesting",
                              "import_cpu_seconds", "import_memory_mib", "import_in"});
    MeshSetting meshes;
    meshes.where = r.where(m);
    // A count written as a whole number within [1, most].
    auto count = [&](const YAML::Node& n, const std::string& field, double most) {
      const double v = r.number(n, field);
      if (!(v >= 1 && v <= most) || v != std::floor(v))
        r.fail(n, field, "expected a whole number from 1 to " + std::to_string(static_cast<long long>(most)));
      return static_cast<std::uint64_t>(v);
    };
    if (const YAML::Node v = m["formats"]) {
      static const std::set<std::string> known{"stl", "obj", "dae", "gltf", "glb", "ply", "off", "3ds", "fbx"};
      r.expectSequence(v, "meshes.formats");
      std::set<std::string> formats;
      for (const auto& item : v) {
        const std::string f = r.str(item, "meshes.formats");
        if (!known.count(f))
          r.fail(item, "meshes.formats", "'" + f.substr(0, 40) + "' is not a mesh format Vantage imports (stl, obj, dae, gltf, glb, ply, off, 3ds, fbx)");
        formats.insert(f);
      }
      meshes.formats = std::move(formats);
    }
    if (const YAML::Node v = m["max_file_mib"]) meshes.max_file_bytes = count(v, "meshes.max_file_mib", 65536) << 20;
    if (const YAML::Node v = m["max_vertices"]) meshes.max_vertices = count(v, "meshes.max_vertices", 1e9);
    if (const YAML::Node v = m["max_triangles"]) meshes.max_triangles = count(v, "meshes.max_triangles", 1e9);
    if (const YAML::Node v = m["max_nesting"]) meshes.max_nesting = static_cast<unsigned>(count(v, "meshes.max_nesting", 10000));
    if (const YAML::Node v = m["import_cpu_seconds"]) {
      const double s = r.number(v, "meshes.import_cpu_seconds");
      if (!(s >= 1 && s <= 3600)) r.fail(v, "meshes.import_cpu_seconds", "expected 1 to 3600 seconds");
      meshes.cpu_seconds = s;
    }
    if (const YAML::Node v = m["import_memory_mib"]) meshes.memory_bytes = count(v, "meshes.import_memory_mib", 1 << 20) << 20;
    if (const YAML::Node v = m["import_in"]) {
      const std::string where = r.str(v, "meshes.import_in");
      if (where != "child_process" && where != "host")
        r.fail(v, "meshes.import_in", "expected 'child_process' or 'host', got '" + where.substr(0, 40) + "'");
      meshes.isolated = where == "child_process";
    }
    d.meshes = std::move(meshes);
  }
  if (const YAML::Node h = node["history"]) {
    r.expectMap(h, "history");
    r.checkKeys(h, "history", {"keep_seconds", "keep_periods", "keep_updates", "snapshot_every"});
    HistorySetting history;
    history.where = r.where(h);
    auto count = [&](const YAML::Node& n, const std::string& field) {
      const double v = r.number(n, field);
      if (!(v >= 1 && v <= 1e12) || v != std::floor(v)) r.fail(n, field, "expected a whole number from 1 to 1000000000000");
      return static_cast<std::uint64_t>(v);
    };
    if (const YAML::Node v = h["keep_seconds"]) {
      const double s = r.number(v, "history.keep_seconds");
      if (!(s >= 0) || s > 1e12) r.fail(v, "history.keep_seconds", "expected 0 to 1e12 seconds of scene time");
      history.keep_seconds = s;
    }
    if (const YAML::Node v = h["keep_periods"]) history.keep_periods = count(v, "history.keep_periods");
    if (const YAML::Node v = h["keep_updates"]) history.keep_updates = count(v, "history.keep_updates");
    if (const YAML::Node v = h["snapshot_every"]) {
      const double n = r.number(v, "history.snapshot_every");
      if (!(n >= 0 && n <= 1e12) || n != std::floor(n))
        r.fail(v, "history.snapshot_every", "expected a whole number of updates from 0 (never) to 1000000000000");
      history.snapshot_every = static_cast<std::uint64_t>(n);
    }
    d.history = std::move(history);
  }
  if (const YAML::Node b = node["beliefs"]) {
    BeliefSetting beliefs;
    beliefs.where = r.where(b);
    auto mode = [&](const YAML::Node& n, const std::string& field) {
      const std::string m = r.str(n, field);
      if (m == "per_agent") return BeliefSetting::Mode::PerAgent;
      if (m == "shared") return BeliefSetting::Mode::Shared;
      r.fail(n, field, "expected 'per_agent' or 'shared', got '" + m + "'");
    };
    if (b.IsScalar()) {
      beliefs.mode = mode(b, "beliefs");
    } else {
      r.expectMap(b, "beliefs");
      r.checkKeys(b, "beliefs", {"mode", "perception", "seen_ratio", "gone_after", "absence_seen_in", "furniture", "perceivers"});
      if (b["mode"]) beliefs.mode = mode(b["mode"], "beliefs.mode");
      if (b["perception"]) beliefs.perception = r.identifier(b["perception"], "beliefs.perception");
      if (const YAML::Node v = b["seen_ratio"]) {
        const double ratio = r.number(v, "beliefs.seen_ratio");
        if (!(ratio >= 0.0 && ratio < 1.0)) r.fail(v, "beliefs.seen_ratio", "expected a share from 0 to below 1");
        beliefs.seen_ratio = ratio;
      }
      if (const YAML::Node v = b["gone_after"]) {
        const double n = r.number(v, "beliefs.gone_after");
        if (!(n >= 1 && n <= 1e6) || n != static_cast<double>(static_cast<long>(n)))
          r.fail(v, "beliefs.gone_after", "expected a whole number of updates from 1 to 1000000");
        beliefs.gone_after = static_cast<int>(n);
      }
      if (const YAML::Node v = b["absence_seen_in"]) {
        const std::string where = r.str(v, "beliefs.absence_seen_in");
        if (where != "attention" && where != "field_of_view")
          r.fail(v, "beliefs.absence_seen_in", "expected 'attention' or 'field_of_view', got '" + where + "'");
        beliefs.absence_in_attention = where == "attention";
      }
      if (const YAML::Node v = b["furniture"]) {
        const std::string f = r.str(v, "beliefs.furniture");
        if (f != "known" && f != "perceived") r.fail(v, "beliefs.furniture", "expected 'known' or 'perceived', got '" + f + "'");
        beliefs.furniture_known = f == "known";
      }
      if (const YAML::Node v = b["perceivers"]) {
        r.expectSequence(v, "beliefs.perceivers");
        std::vector<std::string> ids;
        for (const auto& item : v) ids.push_back(r.identifier(item, "beliefs.perceivers"));
        beliefs.perceivers = std::move(ids);
      }
    }
    d.beliefs = std::move(beliefs);
  }
  if (const YAML::Node m = node["mirror"]) {
    r.checkKeys(m, "mirror", {"sparql", "clear"});
    if (!m["sparql"]) r.fail(m, "mirror", "a mirror needs 'sparql' (the SPARQL Update endpoint URL)");
    MirrorSetting mirror;
    mirror.where = r.where(m);
    mirror.sparql = r.str(m["sparql"], "mirror.sparql");
    if (mirror.sparql.rfind("http://", 0) != 0)
      r.fail(m["sparql"], "mirror.sparql", "'" + mirror.sparql + "' is not an http:// URL");
    if (m["clear"]) mirror.clear = r.boolean(m["clear"], "mirror.clear");
    d.mirror = std::move(mirror);
  }
}

}  // namespace vantage::core

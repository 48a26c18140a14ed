// vantage: replay scenarios through the engine, check them, list the relations.
#include <CLI/CLI.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <sstream>
#include <iomanip>
#include <fstream>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>

#include "vantage/engine.hpp"
#include "vantage/error.hpp"
#include "vantage/host/fact_json.hpp"
#include "vantage/rdf.hpp"
#include "vantage/host/replay.hpp"
#include "vantage/scenario.hpp"
#include "server.hpp"

std::string sdk_arg(const vantage::sdk::RelationDescriptor& d);

namespace {

void printProblems(const vantage::Engine& engine) {
  for (const auto& p : engine.loadReport().problems)
    std::cerr << "vantage: plugin " << p.library << (p.relation.empty() ? "" : " (" + p.relation + ")") << ": "
              << vantage::toString(p.failure) << ": " << p.reason << "\n";
  for (const auto& n : engine.notices()) std::cerr << "vantage: " << n << "\n";
}

// An answer in the one JSON form; with @p history, each matched fact's periods (`history`).
std::string answerLine(const vantage::QueryAnswer& a, const vantage::Engine* history) {
  nlohmann::ordered_json j = vantage::fact_json::answer(a);
  if (history)
    for (std::size_t i = 0; i < a.facts.size(); ++i) {
      const auto& f = a.facts[i];
      auto& periods = j["facts"][i]["history"] = nlohmann::ordered_json::array();
      for (const auto& p : history->history(a.model, {f.subject, f.predicate, f.object})) {
        nlohmann::ordered_json pj{{"from", p.from}};
        if (p.to) pj["to"] = *p.to;
        periods.push_back(pj);
      }
    }
  return j.dump();
}

void printFailures(const vantage::Engine& engine, std::size_t& shown) {
  const auto& failures = engine.failures();
  for (; shown < failures.size(); ++shown) {
    const auto& f = failures[shown];
    std::cerr << "vantage: relation " << f.relation << "(" << f.subject << ", " << f.object << ") failed at t=" << f.time
              << ": " << f.message
              << (f.stopped ? " (its facts are withdrawn, and it is not evaluated again)\n" : " (its previous facts are kept)\n");
  }
}

struct RunOptions {
  std::string format = "text";
  bool verify = false;
  std::string journal;
  bool journal_reset = false;  // start the journal anew
  std::string sparql;       // overrides the deployment's mirror
  std::string export_path;  // the models at the end, .nq or .ttl
  std::string export_model;
};

void exportModels(const vantage::Engine& engine, const vantage::Ontology& ontology, const std::string& path,
                  const std::string& model) {
  const auto models = engine.models();
  if (!model.empty() && std::find(models.begin(), models.end(), model) == models.end())
    throw vantage::InputError(path, 0, "--model " + model + ": no such model");
  std::vector<vantage::FactRecord> facts;
  for (const auto& m : models)
    if (model.empty() || m == model)
      for (auto& f : engine.facts(m)) facts.push_back(std::move(f));
  vantage::exportFacts(facts, ontology, path);
}

// A digest of a file's bytes (FNV-1a, 64 bits): enough to tell one input from another.
std::string fileDigest(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::uint64_t h = 1469598103934665603ull;
  char c;
  while (in.get(c)) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  std::ostringstream out;
  out << std::filesystem::path(path).filename().string() << " (" << std::hex << std::setw(16) << std::setfill('0') << h << ")";
  return out.str();
}

int run(const std::string& path, const std::vector<std::string>& plugin_paths, const RunOptions& o) {
  const vantage::Scenario scenario = vantage::loadScenario(path);
  if (!o.export_path.empty() &&  // checked before the run, not after it
      vantage::rdfSyntaxOf(o.export_path) == vantage::RdfSyntax::Turtle && o.export_model.empty())
    throw vantage::InputError(o.export_path, 0, "a Turtle file holds one model: say which with --model, or use .nq");
  vantage::EngineOptions options;
  options.plugin_paths = plugin_paths;
  options.journal_path = o.journal;
  options.resume = vantage::EngineOptions::Resume::Replay;
  if (!o.journal.empty()) {
    options.journal_identity = "scenario " + fileDigest(path);
    if (!scenario.deployment.file.empty()) options.journal_identity += ", deployment " + fileDigest(scenario.deployment.file);
    if (o.journal_reset)
      for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(o.journal + suffix);
  }
  vantage::ScenarioReplay replay(scenario, options);
  vantage::Engine& engine = replay.engine();
  printProblems(engine);
  if (const auto* journal = engine.journal()) {
    const auto& r = journal->recovery();
    if (r.updates > 0 && r.snapshot > 0)
      std::cerr << "vantage: journal " << o.journal << ": recovered " << r.updates << " update(s): a snapshot of the first "
                << r.snapshot << ", then " << r.updates - r.snapshot << " with " << r.changes
                << " change(s); resuming after them\n";
    else if (r.updates > 0)
      std::cerr << "vantage: journal " << o.journal << ": recovered " << r.updates << " update(s), " << r.changes
                << " change(s); resuming after them\n";
    if (r.delivered < r.updates)
      std::cerr << "vantage: journal " << o.journal << ": " << r.updates - r.delivered
                << " committed update(s) may not have been printed: printed again, marked replayed\n";
  }
  const vantage::Ontology ontology = scenario.deployment.ontology.value_or(vantage::Ontology{});
  std::unique_ptr<vantage::SparqlMirror> mirror;
  std::string endpoint = o.sparql;
  bool clear = true;
  if (endpoint.empty() && scenario.deployment.mirror) {
    endpoint = scenario.deployment.mirror->sparql;
    clear = scenario.deployment.mirror->clear;
  }
  if (!endpoint.empty()) {
    mirror = std::make_unique<vantage::SparqlMirror>(vantage::MirrorOptions{endpoint, clear, std::chrono::seconds(10)},
                                                     ontology);
    mirror->attach(engine);
  }
  std::size_t failures_shown = 0;
  int discrepancies = 0;
  std::string label;
  std::size_t printed_in_step = 0;
  // Printed as each update is applied (and journaled): a printed change is an acknowledged one.
  engine.subscribeUpdates([&](const vantage::FactUpdate& u) {
    std::uint64_t seq = u.first_seq;
    for (const auto& change : u.changes) {
      if (o.format == "jsonl")
        std::cout << vantage::toJsonLine(change, label, o.journal.empty() ? 0 : u.number, o.journal.empty() ? 0 : seq++,
                                         u.replayed)
                  << "\n";
      else std::cout << (u.replayed ? "  (replayed) " : "  ") << vantage::toTextLine(change) << "\n";
      ++printed_in_step;
    }
    std::cout.flush();
  });
  for (std::size_t i = 0; i < replay.size(); ++i) {
    const bool resumed = engine.journal() && engine.updateCount() < engine.journal()->recovery().updates;
    printed_in_step = 0;
    const vantage::ScenarioStep& step = replay.steps()[i];
    label = step.label;
    if (o.format == "text" && !resumed) std::cout << "step " << label << " (t=" << step.at << ")\n";
    const vantage::StepOutcome outcome = replay.run(i);
    if (o.format == "text" && printed_in_step == 0 && !resumed) std::cout << "  (no change)\n";
    for (const auto& n : outcome.notices) std::cerr << "vantage: " << n << "\n";
    printFailures(engine, failures_shown);
    if (o.verify) {
      for (const auto& d : engine.incrementalDiscrepancies()) {
        std::cerr << "vantage: step " << label << ": incremental evaluation differs from recomputation: " << d << "\n";
        ++discrepancies;
      }
    }
  }
  std::cout.flush();
  // One line on what was checked, on stderr so that JSONL output stays pure.
  if (o.verify && discrepancies == 0)
    std::cerr << "vantage: verified " << replay.size() << " step(s): after each, incremental evaluation equals a full "
              << "recomputation\n";
  if (engine.journal()) {
    const auto recovered = engine.journal()->recovery().updates;
    if (recovered > 0 && engine.updateCount() <= recovered)
      std::cerr << "vantage: journal " << o.journal << ": already holds all " << recovered
                << " update(s) of this run: replayed them against it, nothing new to journal or print\n";
    else if (recovered > 0)
      std::cerr << "vantage: journal " << o.journal << ": resumed after " << recovered << " update(s), journaled "
                << engine.updateCount() - recovered << " more\n";
  }
  if (!o.export_path.empty()) exportModels(engine, ontology, o.export_path, o.export_model);
  if (mirror && !mirror->flush(std::chrono::seconds(30))) {
    std::cerr << "vantage: mirror: " << mirror->pending() << " update(s) not delivered to " << endpoint << ": "
              << mirror->lastError() << "\n";
    return 4;
  }
  return discrepancies == 0 ? 0 : 3;
}

// Runs the steps up to @p at (a label, else a 1-based step number), then answers @p text.
// Runs @p replay's steps up to the one labelled (or numbered from 1) @p at; returns its index.
std::size_t runUpTo(vantage::ScenarioReplay& replay, const std::string& path, const std::string& at) {
  const auto& steps = replay.steps();
  std::optional<std::size_t> last;
  for (std::size_t i = 0; i < steps.size(); ++i)
    if (steps[i].label == at) last = i;
  if (!last && !at.empty() && std::all_of(at.begin(), at.end(), ::isdigit)) {
    const std::size_t n = std::stoul(at);
    if (n >= 1 && n <= steps.size()) last = n - 1;
  }
  if (!last) {
    std::string labels;
    for (const auto& s : steps) labels += (labels.empty() ? "" : ", ") + s.label;
    throw vantage::InputError(path, 0, "--at " + at + ": no step has that label or number (steps: " + labels + ")");
  }
  for (std::size_t i = 0; i <= *last; ++i) replay.run(i);
  return *last;
}

int divergences(const std::string& path, const std::vector<std::string>& plugin_paths, const std::string& at,
                const std::string& agent, const std::string& format) {
  const vantage::Scenario scenario = vantage::loadScenario(path);
  vantage::EngineOptions options;
  options.plugin_paths = plugin_paths;
  vantage::ScenarioReplay replay(scenario, options);
  vantage::Engine& engine = replay.engine();
  printProblems(engine);
  runUpTo(replay, path, at);
  if (!engine.perAgentBeliefs()) {
    std::cerr << "every model is computed on the one scene (beliefs: shared): no agent believes otherwise\n";
    return 0;
  }
  std::vector<std::string> agents;
  for (const auto& m : engine.models())
    if (agent.empty() || m == agent) agents.push_back(m);
  if (!agent.empty() && agents.empty())
    throw vantage::InputError(path, 0, "--agent " + agent + ": no agent of that name in the scene after step " + at);
  for (const auto& a : agents)
    for (const auto& d : engine.divergences(a)) {
      if (format == "jsonl") {
        std::cout << vantage::fact_json::divergence(d).dump() << "\n";
      } else {
        std::cout << d.text() << "\n";
      }
    }
  return 0;
}

int query(const std::string& path, const std::vector<std::string>& plugin_paths, const std::string& at,
          const std::string& text, const std::string& model, const std::optional<double>& time, bool history,
          const std::string& format) {
  const vantage::Scenario scenario = vantage::loadScenario(path);
  vantage::Query q;
  try {
    q = vantage::parseQuery(text);
  } catch (const std::invalid_argument& e) {
    throw vantage::InputError("query", 0, e.what());
  }
  vantage::EngineOptions options;
  options.plugin_paths = plugin_paths;
  vantage::ScenarioReplay replay(scenario, options);
  vantage::Engine& engine = replay.engine();
  printProblems(engine);
  const auto& steps = replay.steps();
  const std::size_t last = runUpTo(replay, path, at);
  if (time && *time > steps[last].at)
    throw vantage::InputError(path, 0, "--time " + std::to_string(*time) + " is after step " + at + " (t=" +
                                           std::to_string(steps[last].at) + "): nothing is known about it yet");
  vantage::AskOptions ask;
  ask.model = model;
  ask.at = time;
  std::vector<vantage::QueryAnswer> answers;
  try {
    answers = engine.ask(q, ask);
  } catch (const std::invalid_argument& e) {
    throw vantage::InputError("query", 0, e.what());
  }
  for (const auto& a : answers) {
    if (format == "jsonl") {
      std::cout << answerLine(a, history ? &engine : nullptr) << "\n";
      continue;
    }
    std::cout << "[" << a.model << "]";
    for (const auto& [var, value] : a.bindings) std::cout << " " << var << "=" << value;
    if (a.bindings.empty()) std::cout << " yes";
    std::cout << "\n";
    for (const auto& f : a.facts) {
      std::cout << "    " << f.subject << " " << f.predicate << " " << f.object << "  since t=" << f.since
                << (f.inferred ? "  (inferred by " + f.source + ")" : "  (" + f.source + ")") << "\n";
      if (!history) continue;
      for (const auto& period : engine.history(a.model, {f.subject, f.predicate, f.object})) {
        std::cout << "      held from t=" << period.from;
        if (period.to) std::cout << " to t=" << *period.to;
        else std::cout << " on";
        std::cout << "\n";
      }
    }
  }
  if (answers.empty() && format == "text") std::cout << "(no answer)\n";
  return answers.empty() ? 1 : 0;
}

// Read-only: the file is never written, whatever it holds. Exit 0 when every record is
// sound, 2 when some are damaged (what is readable is listed first).
int journalInfo(const std::string& path) {
  vantage::Journal journal(path, vantage::JournalSync::Full, vantage::JournalAccess::Inspect);
  const auto& r = journal.recovery();
  std::cout << path << ": " << r.updates << " update(s), " << r.changes << " change(s), last seq " << journal.lastSeq()
            << (r.damage.empty() ? "" : " readable") << "\n";
  if (const vantage::JournalSnapshot& s = journal.snapshot(); s.through > 0) {
    std::cout << "  snapshot of updates 1 to " << s.through << " (t=" << s.time << ", changes to seq " << s.last_seq
              << "): " << s.facts << " fact period(s)";
    if (s.history_kept_from) std::cout << ", history complete from t=" << *s.history_kept_from;
    std::cout << "\n";
  }
  for (const auto& u : journal.updates())
    std::cout << "  update " << u.number << " t=" << u.time << " " << u.tag << ": " << u.changes.size()
              << " change(s) from seq " << u.first_seq << (u.number > r.delivered ? " (maybe not delivered)" : "")
              << "\n";
  if (!r.damage.empty()) {
    std::cerr << "vantage: " << path << ": damaged after update " << r.updates << ": " << r.damage
              << " (the file was left as it was)\n";
    return 2;
  }
  return 0;
}

// Whether @p path is a scenario (its `format:` line says so), not a deployment.
bool isScenarioFile(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  for (int i = 0; i < 200 && std::getline(in, line); ++i)
    if (line.rfind("format:", 0) == 0) return line.find("vantage-scenario/") != std::string::npos;
  return false;
}

// The journal's perception steps as a scenario on standard output; read-only.
int exportScenario(const std::string& path, std::string deployment) {
  vantage::Journal journal(path, vantage::JournalSync::Full, vantage::JournalAccess::Inspect);
  if (!journal.recovery().damage.empty())
    throw vantage::InputError(path, 0, "damaged journal: " + journal.recovery().damage + " (nothing exported)");
  const std::vector<vantage::RecordedStep> steps = journal.recordedPerception();
  if (steps.empty())
    throw vantage::InputError(path, 0, "the journal records no perception (written before Vantage recorded it, or no update yet)");
  std::string note;
  if (deployment.empty()) {
    deployment = journal.meta("deployment");
    // A scenario's `settings:` are no deployment file: the exported scenario cannot name them.
    if (!deployment.empty() && isScenarioFile(deployment)) {
      note = "# the session ran under the settings of the scenario " + deployment +
             ", which a scenario cannot name: give vantage journal export-scenario --deployment FILE\n";
      deployment.clear();
    }
  } else {
    deployment = std::filesystem::absolute(deployment).lexically_normal().string();
  }
  std::cout << "# Perception recorded in " << path << ": " << steps.size() << " step(s), updates " << steps.front().update
            << " to " << steps.back().update << ". vantage run replays it.\n"
            << note << "format: vantage-scenario/1\nname: " << nlohmann::json(std::filesystem::path(path).stem().string()).dump()
            << "\n";
  if (!deployment.empty()) std::cout << "deployment: " << nlohmann::json(deployment).dump() << "\n";
  std::cout << "steps:\n";
  for (const auto& s : steps) {
    // Labelled by the update it came before, which the journal and the live deltas name.
    nlohmann::ordered_json step = nlohmann::ordered_json::parse(s.step);
    step["label"] = std::to_string(s.update) + " " + step.value("label", std::string());
    std::cout << "  - " << step.dump() << "\n";
  }
  return 0;
}

int check(const std::string& path, const std::vector<std::string>& plugin_paths) {
  const vantage::Scenario scenario = vantage::loadScenario(path);
  vantage::EngineOptions options;
  options.plugin_paths = plugin_paths;
  // Everything run reads before its first step: imports, the plugins and their settings,
  // every agent and object added to the scene (URDFs and meshes were read by the parser),
  // and every step's perception applied as run applies it, without evaluating relations.
  vantage::ScenarioReplay replay(scenario, options);
  vantage::Engine& engine = replay.engine();
  for (std::size_t i = 0; i < replay.size(); ++i) replay.check(i);
  printProblems(engine);
  std::size_t objects = scenario.objects.size(), agents = scenario.agents.size();
  std::cout << path << ": ok (" << agents << " agents, " << objects << " objects, " << scenario.steps.size()
            << " steps, " << engine.relations().size() << " relations)\n";
  return 0;
}

int plugins(const std::string& deployment_path, const std::vector<std::string>& plugin_paths) {
  vantage::Deployment deployment;
  if (!deployment_path.empty()) deployment = vantage::loadDeployment(deployment_path);
  vantage::EngineOptions options;
  options.plugin_paths = plugin_paths;
  vantage::Engine engine(deployment, options);
  const auto& report = engine.loadReport();
  std::cout << "searched:\n";
  for (const auto& dir : report.searched) std::cout << "  " << dir << "\n";
  std::cout << "relations:\n";
  for (const auto& r : engine.relations()) {
    const auto& d = r.descriptor;
    std::cout << "  " << d.name << " " << d.version << "  (" << sdk_arg(d) << ")  cost " << vantage::sdk::toString(d.cost)
              << ", trigger " << vantage::sdk::toString(r.trigger);
    if (r.trigger == vantage::sdk::Trigger::Periodic) std::cout << " every " << r.period << " s";
    std::cout << "\n    " << d.summary << "\n    from " << r.library << "\n";
    const bool on_belief = vantage::sdk::readsBelief(d.reads, d.subject, d.object);
    std::cout << "    reads: " << (on_belief ? "each agent's belief" : "the scene")
              << (d.reads == vantage::sdk::Reads::Auto ? " (auto)" : "") << "\n";
    std::cout << "    depends on:";
    for (const auto& dep : d.dependencies)
      std::cout << " " << vantage::sdk::toString(dep.role) << "." << vantage::sdk::toString(dep.aspect);
    std::cout << "\n";
    auto value = [](const vantage::sdk::ParameterSpec& p, double v) -> std::string {
      for (const auto& c : p.choices)
        if (c.value == v) return c.name;
      std::ostringstream out;
      if (p.type == vantage::sdk::ParameterType::Boolean) out << (v != 0 ? "true" : "false");
      else out << v;
      return out.str();
    };
    for (const auto& p : d.parameters) {
      std::cout << "    " << p.name << " = " << value(p, r.parameters.at(p.name)) << (p.unit.empty() ? "" : " " + p.unit)
                << "  (default " << value(p, p.default_value);
      if (!p.choices.empty()) std::cout << "; one of " << vantage::sdk::choiceNames(p);
      std::cout << (p.shared ? "; shared" : "") << ") " << p.doc << "\n";
    }
  }
  if (!report.problems.empty()) {
    std::cout << "load failures:\n";
    for (const auto& p : report.problems)
      std::cout << "  " << p.library << (p.relation.empty() ? "" : " (" + p.relation + ")") << ": "
                << vantage::toString(p.failure) << ": " << p.reason << "\n";
  }
  for (const auto& n : engine.notices()) std::cout << "note: " << n << "\n";
  return 0;
}

}  // namespace

std::string sdk_arg(const vantage::sdk::RelationDescriptor& d) {
  return std::string(vantage::sdk::toString(d.subject)) + ", " + vantage::sdk::toString(d.object) +
         (d.symmetric ? ", symmetric" : "");
}

int main(int argc, char** argv) {
  CLI::App app{"vantage: situation assessment for human-robot interaction"};
  app.require_subcommand(1);
  std::vector<std::string> plugin_paths;
  app.add_option("--plugin-path", plugin_paths, "extra plugin directory (searched after the deployment's)");

  std::string scenario, format = "text", deployment;
  RunOptions run_options;
  app.fallthrough();  // options of the program after a subcommand too: `vantage plugins --plugin-path X`
  auto* run_cmd = app.add_subcommand("run", "replay a scenario and print the fact changes of each step");
  run_cmd->add_option("SCENARIO", scenario, "scenario file (vantage-scenario/1)")->required();
  run_cmd->add_option("--format", run_options.format, "text or jsonl")->check(CLI::IsMember({"text", "jsonl"}));
  run_cmd->add_flag("--verify", run_options.verify, "after each step, compare incremental evaluation with a full recomputation");
  run_cmd->add_option("--journal", run_options.journal,
                      "journal every update to this SQLite file; an existing journal of this scenario is resumed");
  run_cmd->add_flag("--journal-reset", run_options.journal_reset,
                    "delete the journal file first and start it anew (a journal of another run is refused otherwise)");

  run_cmd->add_option("--sparql", run_options.sparql,
                      "mirror every model into this SPARQL 1.1 Update endpoint (http://host:port/path)");
  run_cmd->add_option("--export", run_options.export_path, "write the models at the end to this .nq or .ttl file");
  run_cmd->add_option("--model", run_options.export_model, "export only this model (a .ttl file holds one)");

  std::string at, pattern, model;
  std::optional<double> time;
  bool history = false;
  auto* query_cmd = app.add_subcommand("query", "run a scenario up to a step and answer a pattern query");
  query_cmd->add_option("SCENARIO", scenario, "scenario file")->required();
  query_cmd->add_option("PATTERN", pattern, "patterns such as '?o isOn TABLE, ?o isVisible true'")->required();
  query_cmd->add_option("--at", at, "the step (its label, or its number from 1) after which to answer")->required();
  query_cmd->add_option("--model", model, "only this agent's model");
  query_cmd->add_option("--time", time, "answer with what held at this scene time (history)");
  query_cmd->add_flag("--history", history, "list when each matched fact held");
  query_cmd->add_option("--format", format, "text or jsonl")->check(CLI::IsMember({"text", "jsonl"}));

  std::string agent;
  auto* divergences_cmd = app.add_subcommand(
      "divergences", "run a scenario up to a step and list where each agent's beliefs and the scene disagree");
  divergences_cmd->add_option("SCENARIO", scenario, "scenario file")->required();
  divergences_cmd->add_option("--at", at, "the step (its label, or its number from 1) after which to compare")->required();
  divergences_cmd->add_option("--agent", agent, "only this agent");
  divergences_cmd->add_option("--format", format, "text or jsonl")->check(CLI::IsMember({"text", "jsonl"}));

  std::string journal_path;
  auto* journal_cmd = app.add_subcommand("journal", "check a journal and list its updates (read-only), or truncate it");
  journal_cmd->add_option("JOURNAL", journal_path, "journal file");
  std::string export_journal, export_deployment;
  auto* export_cmd = journal_cmd->add_subcommand(
      "export-scenario", "write the perception a journal recorded as a scenario that vantage run replays (standard output)");
  export_cmd->add_option("JOURNAL", export_journal, "journal file")->required();
  export_cmd->add_option("--deployment", export_deployment,
                         "the deployment the scenario names (default: the one the session ran under)");
  std::optional<std::uint64_t> truncate_after;
  journal_cmd->add_option("--truncate-after", truncate_after,
                          "remove every update after this update number, keeping those up to it (the server stopped)");
  auto* check_cmd = app.add_subcommand("check", "validate a scenario and its deployment without running it");
  check_cmd->add_option("SCENARIO", scenario, "scenario file")->required();
  auto* plugins_cmd = app.add_subcommand("plugins", "list the loaded relations and any load failures");
  plugins_cmd->add_option("--deployment", deployment, "deployment config to apply");

  vantage::serve::ServeOptions serve;
  std::size_t max_message_mib = 16, send_queue_mib = 64, inbound_queue_mib = 64, max_static_mib = 64;
  auto* serve_cmd = app.add_subcommand(
      "serve", "run the live host: perception in and facts out over WebSocket (vantage.v1, foxglove.websocket.v1)");
  serve_cmd->add_option("--bind", serve.bind, "address to listen on (anything but loopback needs a token)")
      ->capture_default_str();
  serve_cmd->add_option("--port", serve.port, "port to listen on (0: any free one, printed)")->capture_default_str();
  serve_cmd->add_option("--token", serve.token, "token clients must present (Authorization: Bearer, or ?token=)")
      ->envname("VANTAGE_TOKEN");
  serve_cmd->add_option("--deployment", serve.deployment, "deployment config (without --scenario)");
  serve_cmd->add_option("--scenario", serve.scenario, "start from this scenario's scene");
  serve_cmd->add_flag("--replay", serve.replay, "play the scenario's steps in scene time");
  serve_cmd->add_option("--rate", serve.rate, "replay speed (2: twice as fast)")->capture_default_str();
  serve_cmd->add_option("--journal", serve.journal, "journal every update to this SQLite file (resumed when it exists)");
  serve_cmd->add_option("--max-clients", serve.max_clients, "connections served at once")->capture_default_str();
  serve_cmd->add_option("--max-message-mib", max_message_mib, "largest frame a client may send, MiB")->capture_default_str();
  serve_cmd->add_option("--send-queue-mib", send_queue_mib, "unsent data after which a slow client is dropped, MiB")
      ->capture_default_str();
  serve_cmd->add_option("--inbound-queue-mib", inbound_queue_mib,
                        "messages of one client waiting for the engine, MiB, past which it is read no more until they are handled")
      ->capture_default_str();
  serve_cmd->add_option("--max-static-mib", max_static_mib, "largest static file served, MiB (larger: 413)")->capture_default_str();
  serve_cmd->add_option("--stop-grace", serve.stop_grace_seconds,
                        "seconds the engine may take to finish its work after SIGINT or SIGTERM; then the process exits (3)")
      ->capture_default_str();
  serve_cmd->add_option("--max-clock-jump", serve.max_clock_jump_seconds,
                        "seconds an update's time may jump ahead of the last one's (more is refused)")
      ->capture_default_str();
  serve_cmd->add_option("--frame-budget", serve.frame_budget,
                        "seconds an update may take before moderate and expensive relations' facts follow in later deltas "
                        "(0: every update whole; default: the deployment's scheduling.frame_budget, 0.033)");
  serve_cmd->add_option("--ring", serve.ring_size, "deltas kept in memory for resuming clients (without a journal)")
      ->capture_default_str();
  serve_cmd->add_option("--frame", serve.frames.world, "name of the world frame in poses")->capture_default_str();
  serve_cmd->add_option("--web-root", serve.web_root, "folder of static files served at / (default: the viewer installed beside the program)");
  serve_cmd->add_option("--base-dir", serve.base_dir,
                        "folder that relative mesh and URDF paths in updates are resolved against (default: the scenario's)");

  CLI11_PARSE(app, argc, argv);
  try {
    if (*run_cmd) return run(scenario, plugin_paths, run_options);
    if (*query_cmd) return query(scenario, plugin_paths, at, pattern, model, time, history, format);
    if (*divergences_cmd) return divergences(scenario, plugin_paths, at, agent, format);
    if (*export_cmd) return exportScenario(export_journal, export_deployment);
    if (*journal_cmd && journal_path.empty()) {
      std::cerr << "vantage journal: give a JOURNAL file (or: vantage journal export-scenario JOURNAL)\n";
      return 2;
    }
    if (*journal_cmd && truncate_after) {
      const std::uint64_t removed = vantage::Journal::truncateAfter(journal_path, *truncate_after);
      std::cout << journal_path << ": removed " << removed << " update(s) after update " << *truncate_after
                << "; every update up to it is kept\n";
      return 0;
    }
    if (*journal_cmd) return journalInfo(journal_path);
    if (*check_cmd) return check(scenario, plugin_paths);
    if (*plugins_cmd) return plugins(deployment, plugin_paths);
    if (*serve_cmd) {
      if (serve.web_root.empty()) {
        // The viewer installed beside the program (the build tree has the same layout).
        std::error_code ec;
        const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
        const auto web = exe.parent_path().parent_path() / "share" / "vantage" / "web";
        if (!ec && std::filesystem::exists(web / "index.html", ec)) serve.web_root = web.string();
      }
      serve.max_message_bytes = max_message_mib << 20;
      serve.send_queue_bytes = send_queue_mib << 20;
      serve.inbound_queue_bytes = inbound_queue_mib << 20;
      serve.max_static_file_bytes = std::uint64_t{max_static_mib} << 20;
      vantage::EngineOptions options;
      options.plugin_paths = plugin_paths;
      vantage::serve::Server server(serve, options);
      server.stopOnSignals();
      server.start();
      // One line a script can wait for and read the port from.
      std::cout << "vantage serve: listening on ws://" << serve.bind << ":" << server.port() << "/" << std::endl;
      server.wait();
      return 0;
    }
  } catch (const vantage::InputError& e) {
    std::cerr << "vantage: error: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "vantage: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "vantage: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

#include "vantage/host/replay.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "vantage/host/fact_json.hpp"
#include "vantage/rdf.hpp"
#include "vantage/error.hpp"

namespace vantage {

ScenarioReplay::ScenarioReplay(Scenario scenario, EngineOptions options)
    : scenario_(std::move(scenario)), steps_(scenario_.steps) {
  if (steps_.empty()) {
    ScenarioStep initial;
    initial.label = "0";
    initial.where = {scenario_.file, 0};
    steps_.push_back(initial);
  }
  // Prior knowledge is read first: its errors come before any work, and rules may use its
  // predicates.
  Deployment deployment = scenario_.deployment;
  const Ontology ontology = deployment.ontology.value_or(Ontology{});
  for (const auto& k : scenario_.imports) {
    imported_.push_back(importFacts(k.path, ontology, k.model));
    for (const auto& f : imported_.back()) {
      deployment.asserted_predicates.insert(f.predicate);
      if (std::none_of(scenario_.agents.begin(), scenario_.agents.end(), [&](const AgentSpec& a) { return a.id == f.model; }))
        throw InputError(k.path, 0, "fact '" + f.subject + " " + f.predicate + " " + f.object + "' is for model '" +
                                        f.model + "', which is no agent of the scenario");
    }
  }
  engine_ = std::make_unique<Engine>(deployment, std::move(options));
  // A scene the journal restored is the scenario's scene and what came after it.
  if (engine_->restoredScene()) return;
  applyPlaced(scenario_.initialScene(), scenario_.lines);
}

void ScenarioReplay::applyPlaced(const PerceptionUpdate& update, const FieldLines& lines) {
  try {
    engine_->apply(update);
  } catch (...) {
    lines.rethrowPlaced(scenario_.file);
  }
}

void ScenarioReplay::admit(const ScenarioStep& s) {
  Engine& e = *engine_;
  applyPlaced(s.perception, s.lines);
  for (const auto& [agent, objects] : s.informs)
    for (const auto& object : objects) {
      try {
        e.inform(agent, object);
      } catch (const UsageError& error) {
        // An id the scenario declares, but not in the scene at this step.
        throw InputError(s.where.file, s.where.line, "step '" + s.label + "': inform: " + error.message());
      }
    }
}

void ScenarioReplay::check(std::size_t index) {
  if (index != next_) throw std::logic_error("scenario steps must be checked in order");
  ++next_;
  admit(steps_.at(index));
}

StepOutcome ScenarioReplay::run(std::size_t index) {
  if (index != next_) throw std::logic_error("scenario steps must be run in order");
  ++next_;
  const ScenarioStep& s = steps_.at(index);
  StepOutcome out;
  out.step = &s;
  Engine& e = *engine_;
  admit(s);
  const std::string tag = "step " + std::to_string(index + 1) + " '" + s.label + "'";
  if (index == 0) {
    for (std::size_t i = 0; i < scenario_.imports.size(); ++i) {
      const std::string& path = scenario_.imports[i].path;
      e.setUpdateTag(tag + " import " + std::filesystem::path(path).filename().string());
      auto changes = e.assertFacts(imported_[i], "import " + path, s.at);
      out.changes.insert(out.changes.end(), changes.begin(), changes.end());
    }
  }
  e.setUpdateTag(tag);
  auto stepped = e.step(s.at);
  out.changes.insert(out.changes.end(), stepped.begin(), stepped.end());
  int query_number = 0;
  for (const auto& q : s.queries) {
    e.setUpdateTag(tag + " query " + std::to_string(++query_number));
    if (!e.hasRelation(q.relation)) {
      out.notices.push_back(InputError(q.where.file, q.where.line,
                                       "query: relation '" + q.relation + "' is not available")
                                .what());
      continue;
    }
    std::vector<FactChange> answer;
    try {
      answer = e.query(q.relation, q.agent, q.object, s.at);
    } catch (const std::invalid_argument& error) {
      // Ids that do not fit the relation (an agent where it takes an object...): the query's line.
      throw InputError(q.where.file, q.where.line, "query: " + std::string(error.what()));
    }
    out.changes.insert(out.changes.end(), answer.begin(), answer.end());
  }
  return out;
}

std::vector<StepOutcome> ScenarioReplay::runAll() {
  std::vector<StepOutcome> out;
  while (next_ < steps_.size()) out.push_back(run(next_));
  return out;
}

std::string toJsonLine(const FactChange& change, const std::string& step_label, std::uint64_t update,
                       std::uint64_t seq, bool replayed) {
  nlohmann::ordered_json j;
  j["t"] = change.time;
  j["step"] = step_label;
  if (update) j["update"] = update;
  if (seq) j["seq"] = seq;
  if (replayed) j["replayed"] = true;
  nlohmann::ordered_json fields = fact_json::change(change);  // named: a temporary in the range would be gone in the loop
  for (auto& [k, v] : fields.items()) j[k] = std::move(v);
  return j.dump();
}

std::string toTextLine(const FactChange& change) {
  const FactRecord& f = change.fact;
  std::ostringstream out;
  out << (change.op == FactChange::Op::Add ? "+ " : "- ") << "[" << f.model << "] " << f.subject << " " << f.predicate
      << " " << f.object;
  if (f.inferred) out << "   (inferred by " << f.source << ")";
  return out.str();
}

}  // namespace vantage

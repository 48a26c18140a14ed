#include "vantage/host/fact_json.hpp"

#include "vantage/engine.hpp"

namespace vantage::fact_json {

Json fact(const FactRecord& f) {
  Json j{{"model", f.model}, {"subject", f.subject}, {"predicate", f.predicate}, {"object", f.object},
         {"inferred", f.inferred}};
  if (f.inferred) {
    j["rule"] = f.source;
    j["premises"] = f.premises;
  } else {
    j["relation"] = f.source;
  }
  j["since"] = f.since;
  j["measurement"] = measurement(f.measurement);
  j["measured_at"] = f.measured_at;
  return j;
}

Json change(const FactChange& c) {
  Json j{{"op", c.op == FactChange::Op::Add ? "add" : "remove"}};
  Json fields = fact(c.fact);  // named: a temporary in the range would be gone in the loop
  for (auto& [k, v] : fields.items()) j[k] = std::move(v);
  return j;
}

Json answer(const QueryAnswer& a) {
  Json bindings = Json::object();
  for (const auto& [var, value] : a.bindings) bindings[var.substr(1)] = value;
  Json facts = Json::array();
  for (const auto& f : a.facts) facts.push_back(fact(f));
  return Json{{"model", a.model}, {"bindings", std::move(bindings)}, {"facts", std::move(facts)}};
}

Json delta(const FactUpdate& u, std::uint64_t prev) {
  Json changes = Json::array();
  for (const auto& c : u.changes) changes.push_back(change(c));
  Json j{{"op", "facts"}};
  if (u.replayed) j["replayed"] = true;  // sent again after a restart or to a resuming client
  j["seq"] = u.number;
  j["prev"] = prev;
  j["time"] = u.time;
  j["tag"] = u.tag;
  if (u.catches_up != 0) j["catches_up"] = u.catches_up;
  if (!u.relations.empty() || !u.pending.empty() || u.catches_up != 0) {
    j["relations"] = u.relations;
    j["pending"] = u.pending;
  }
  j["changes"] = std::move(changes);
  return j;
}

Json divergence(const Divergence& d) {
  Json j{{"agent", d.agent},       {"subject", d.subject}, {"predicate", d.predicate},
         {"believed", d.believed}, {"actual", d.actual},   {"subject_located", d.subject_located}};
  if (d.subject_last_perceived) j["subject_last_perceived"] = *d.subject_last_perceived;
  j["text"] = d.text();
  return j;
}

}  // namespace vantage::fact_json

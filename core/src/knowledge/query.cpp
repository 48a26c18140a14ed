// The query language: patterns and queries parsed, joined over a model's facts (matchQuery),
// and rules parsed.
#include <algorithm>
#include <chrono>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "knowledge/patterns.hpp"
#include "vantage/error.hpp"

namespace vantage {

using core::forCandidates;
using core::kSelf;
using core::unify;

bool isVariable(const std::string& term) { return term.size() > 1 && term[0] == '?'; }

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\n") - b + 1);
}

TriplePattern parsePattern(const std::string& text, bool variable_predicate) {
  std::istringstream in(text);
  std::vector<std::string> terms;
  for (std::string t; in >> t;) terms.push_back(t);
  if (terms.size() != 3)
    throw std::invalid_argument("'" + trim(text) + "' is not a pattern of three terms (subject predicate object)");
  if (!variable_predicate && isVariable(terms[1]))
    throw std::invalid_argument("'" + trim(text) + "': the predicate must be a name, not a variable");
  for (const auto& t : terms)
    if (t == "?") throw std::invalid_argument("'" + trim(text) + "': a variable needs a name after '?'");
  return {terms[0], terms[1], terms[2]};
}

std::vector<std::string> splitPatterns(const std::string& text) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const auto comma = text.find(',', start);
    parts.push_back(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return parts;
}

}  // namespace

Query parseQuery(const std::string& text) {
  if (trim(text).empty()) throw std::invalid_argument("the query is empty: write patterns like '?o isOn TABLE'");
  if (text.size() > kMaxQueryBytes)
    throw std::invalid_argument("the query is " + std::to_string(text.size()) + " bytes; at most " +
                                std::to_string(kMaxQueryBytes) + " are read");
  const auto parts = splitPatterns(text);
  if (parts.size() > kMaxQueryPatterns)
    throw std::invalid_argument("the query has " + std::to_string(parts.size()) + " patterns; at most " +
                                std::to_string(kMaxQueryPatterns) + " are joined");
  Query q;
  std::set<std::string> variables;
  for (const auto& part : parts) {
    q.push_back(parsePattern(part, true));
    for (const auto& term : q.back())
      if (isVariable(term)) variables.insert(term);
  }
  if (variables.size() > kMaxQueryVariables)
    throw std::invalid_argument("the query has " + std::to_string(variables.size()) + " variables; at most " +
                                std::to_string(kMaxQueryVariables) + " are bound");
  return q;
}

namespace {
// The patterns in the order they are joined: at each place, the one with the most terms
// that are constants or bound by the patterns before it (ties: the fewest facts of its
// predicate, then the written order). A pattern that shares no variable with the ones
// before it comes last, where a cross product cannot be avoided.
Query joinOrder(const Query& query, const std::map<std::string, std::vector<const FactRecord*>>& by_predicate,
                const std::set<std::string>& bound_at_start) {
  std::vector<bool> used(query.size(), false);
  std::set<std::string> bound = bound_at_start;
  Query order;
  for (std::size_t n = 0; n < query.size(); ++n) {
    std::size_t best = query.size();
    std::tuple<int, long, std::size_t> best_key{};
    for (std::size_t i = 0; i < query.size(); ++i) {
      if (used[i]) continue;
      int fixed = 0;
      for (const auto& term : query[i]) fixed += !isVariable(term) || bound.count(term) ? 1 : 0;
      long size = 0;
      if (!isVariable(query[i][1])) {
        auto it = by_predicate.find(query[i][1]);
        size = it == by_predicate.end() ? 0 : static_cast<long>(it->second.size());
      } else {
        for (const auto& [name, facts] : by_predicate) size += static_cast<long>(facts.size());
      }
      const std::tuple<int, long, std::size_t> key{-fixed, size, i};
      if (best == query.size() || key < best_key) {
        best = i;
        best_key = key;
      }
    }
    used[best] = true;
    order.push_back(query[best]);
    for (const auto& term : query[best])
      if (isVariable(term)) bound.insert(term);
  }
  return order;
}
}  // namespace

std::vector<QueryAnswer> matchQuery(const Query& written, const std::string& model,
                                    const std::vector<FactRecord>& facts, const QueryLimits& limits) {
  // Facts indexed by predicate: each pattern scans only the facts of its predicate.
  std::map<std::string, std::vector<const FactRecord*>> by_predicate;
  for (const auto& f : facts) by_predicate[f.predicate].push_back(&f);
  const Query query = joinOrder(written, by_predicate, model.empty() ? std::set<std::string>{} : std::set<std::string>{kSelf});
  std::vector<QueryAnswer> out;
  Bindings binding;
  if (!model.empty()) binding[kSelf] = model;
  std::vector<FactRecord> matched;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(limits.seconds);
  std::uint64_t tried = 0;
  auto tooCostly = [&](const std::string& what) {
    return UsageError("query", "the query " + what + " in model '" + model +
                                   "': bind more of its terms (constants, or variables shared between patterns)");
  };
  // The join, without recursion: one level per pattern, each with the candidate groups of its
  // predicate, where it is in them, and the variables its current match bound.
  struct Level {
    std::vector<const std::vector<const FactRecord*>*> groups;
    std::size_t group = 0, item = 0;
    std::vector<std::string> bound_here;
    bool matched = false;
  };
  std::vector<Level> levels;
  auto enter = [&](std::size_t i) {
    Level level;
    forCandidates(by_predicate, query[i][1], binding,
                  [&](const std::vector<const FactRecord*>& candidates) { level.groups.push_back(&candidates); });
    levels.push_back(std::move(level));
  };
  auto release = [&](Level& level) {
    for (const auto& v : level.bound_here) binding.erase(v);
    level.bound_here.clear();
  };
  if (!query.empty()) enter(0);
  while (!levels.empty()) {
    const std::size_t i = levels.size() - 1;
    Level& level = levels.back();
    if (level.matched) {
      matched.pop_back();
      level.matched = false;
    }
    release(level);
    const FactRecord* next = nullptr;
    while (!next && level.group < level.groups.size()) {
      const auto& group = *level.groups[level.group];
      if (level.item == group.size()) {
        ++level.group;
        level.item = 0;
        continue;
      }
      const FactRecord* f = group[level.item++];
      if ((++tried & 0xfff) == 0 && std::chrono::steady_clock::now() > deadline) {
        std::ostringstream seconds;
        seconds << limits.seconds;
        throw tooCostly("took more than its " + seconds.str() + " s after " + std::to_string(tried) + " candidate matches");
      }
      if (unify(query[i], {f->subject, f->predicate, f->object}, binding, level.bound_here)) next = f;
      else release(level);
    }
    if (!next) {
      levels.pop_back();
      continue;
    }
    matched.push_back(*next);
    level.matched = true;
    if (i + 1 < query.size()) {
      enter(i + 1);  // `level` is not used past here: the vector may have moved it
      continue;
    }
    if (out.size() >= limits.max_answers)
      throw tooCostly("has more than " + std::to_string(limits.max_answers) + " answers");
    QueryAnswer a{model, binding, matched};
    a.bindings.erase(kSelf);
    out.push_back(std::move(a));
  }
  // Each answer's facts in the order the query was written.
  if (query != written)
    for (auto& a : out) {
      std::vector<FactRecord> in_written_order;
      std::vector<bool> taken(a.facts.size(), false);
      for (const auto& w : written)
        for (std::size_t k = 0; k < query.size(); ++k)
          if (!taken[k] && query[k] == w) {
            taken[k] = true;
            in_written_order.push_back(a.facts[k]);
            break;
          }
      a.facts = std::move(in_written_order);
    }
  std::sort(out.begin(), out.end());
  return out;
}

Rule inverseRule(const std::string& name, const std::string& predicate, const std::string& inverse) {
  return {name, {{"?a", predicate, "?b"}}, {"?b", inverse, "?a"}};
}

Rule symmetricRule(const std::string& name, const std::string& predicate) {
  return {name, {{"?a", predicate, "?b"}}, {"?b", predicate, "?a"}};
}

Rule parseRule(const std::string& name, const std::string& text) {
  const auto arrow = text.find("->");
  if (arrow == std::string::npos || text.find("->", arrow + 2) != std::string::npos)
    throw std::invalid_argument("a rule is 'PATTERN, PATTERN... -> PATTERN' with exactly one '->'");
  Rule rule;
  rule.name = name;
  for (const auto& part : splitPatterns(text.substr(0, arrow))) rule.body.push_back(parsePattern(part, false));
  rule.head = parsePattern(text.substr(arrow + 2), false);
  for (const auto& term : rule.head) {
    if (!isVariable(term) || term == kSelf) continue;
    const bool bound = std::any_of(rule.body.begin(), rule.body.end(), [&](const TriplePattern& p) {
      return p[0] == term || p[2] == term;
    });
    if (!bound) throw std::invalid_argument("head variable " + term + " is not bound by any pattern before '->'");
  }
  return rule;
}

std::vector<Rule> builtinRules() {
  return {inverseRule("contains", "isIn", "contains"), symmetricRule("isNextTo_symmetric", "isNextTo"),
          parseRule("focusesOn", "?a looksAt ?o, ?a pointsAt ?o -> ?a focusesOn ?o")};
}

}  // namespace vantage


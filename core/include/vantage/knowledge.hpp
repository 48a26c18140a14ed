#pragma once
/// @file knowledge.hpp
/// @brief Facts as the knowledge base holds them, fact changes, and inference rules.

#include <array>
#include <map>
#include <optional>
#include <tuple>
#include <string>
#include <vector>

#include "vantage/sdk/fact.hpp"

namespace vantage {

/// A fact in one agent's model, with where it comes from.
struct FactRecord {
  std::string model;
  std::string subject;
  std::string predicate;
  std::string object;
  bool inferred = false;               ///< derived by a rule
  std::string source;                  ///< the relation that stated it, or the rule that derived it
  std::vector<std::string> premises;   ///< for inferred facts: the facts the rule used
  /// What the relation measured: in a change, at that change (an addition: at its onset); in
  /// the current facts (Engine::facts, ask), its latest evaluation's, taken at `measured_at`.
  sdk::Measurement measurement;
  double since = 0.0;                  ///< scene time from which it holds
  /// Scene time of the evaluation that gave `measurement` (the relation re-evaluates the fact
  /// whenever what it reads changes; a measurement is replaced only when it differs).
  double measured_at = 0.0;

  bool operator<(const FactRecord& o) const {
    return std::tie(model, subject, predicate, object) < std::tie(o.model, o.subject, o.predicate, o.object);
  }
};

/// One change to a model: a fact that starts or stops holding.
struct FactChange {
  enum class Op { Add, Remove };
  Op op;
  FactRecord fact;
  double time = 0.0;
};

/// A triple pattern: each term is a constant or a variable written `?name`. The variable
/// `?self` is bound to the agent whose model is matched.
using TriplePattern = std::array<std::string, 3>;

/// A conjunctive query: patterns that must all match, sharing variables (a join).
using Query = std::vector<TriplePattern>;

/// True for `?name`.
bool isVariable(const std::string& term);

/// The largest query parseQuery() reads: its text, its patterns and its distinct variables.
/// A question a dialogue or a planner asks joins a handful of patterns; these bound the work
/// one message can ask for.
inline constexpr std::size_t kMaxQueryBytes = 64 * 1024;
inline constexpr std::size_t kMaxQueryPatterns = 64;
inline constexpr std::size_t kMaxQueryVariables = 64;

/// Parses `?o isOn TABLE, ?o isVisible true` (patterns separated by commas); the predicate
/// may be a variable. Throws std::invalid_argument saying which pattern is wrong, or that the
/// query is larger than kMaxQueryBytes, kMaxQueryPatterns or kMaxQueryVariables allow.
Query parseQuery(const std::string& text);

/// Variable name (with its `?`) to value.
using Bindings = std::map<std::string, std::string>;

/// One way a query matches a model: the values of its variables and the facts matched, in
/// the order of the query's patterns.
struct QueryAnswer {
  std::string model;
  Bindings bindings;
  std::vector<FactRecord> facts;
  bool operator<(const QueryAnswer& o) const { return std::tie(model, bindings) < std::tie(o.model, o.bindings); }
  bool operator==(const QueryAnswer& o) const { return model == o.model && bindings == o.bindings; }
};

/// What one query evaluation may cost: a pattern query over n facts can have n^k answers.
struct QueryLimits {
  std::size_t max_answers = 100000;  ///< answers of one model
  double seconds = 10.0;             ///< wall-clock time of one model's evaluation
};

/// Every answer of @p query over @p facts (the facts of model @p model), sorted by
/// bindings. A query without variables has one answer (empty bindings) when it holds.
/// Patterns are joined most-bound first (constants, then variables bound by the patterns
/// before), so a query binds before it scans. Throws UsageError (field "query") when the
/// answers or the time exceed @p limits.
std::vector<QueryAnswer> matchQuery(const Query& query, const std::string& model,
                                    const std::vector<FactRecord>& facts, const QueryLimits& limits = {});

/// A query answer that starts or stops holding (what a subscription receives).
struct AnswerChange {
  FactChange::Op op;
  QueryAnswer answer;
  double time = 0.0;
};

/// One period during which a fact held in a model: [from, to), `to` empty while it holds.
struct FactInterval {
  FactRecord fact;                ///< as it was when it started holding
  double from = 0.0;
  std::optional<double> to;
  bool holdsAt(double t) const { return from <= t && (!to || t < *to); }
};

/// How much of the past is kept (`history:` in a deployment). Facts that hold now are always
/// kept; what goes are periods that ended: those that ended more than `keep_seconds` of scene
/// time before the latest update, and the oldest ended ones beyond `keep_periods`. Answers
/// about a time before what is kept are refused, never silently incomplete.
struct HistoryRetention {
  double keep_seconds = 3600.0;           ///< scene seconds of ended periods kept
  std::size_t keep_periods = 1000000;     ///< ended periods kept over every model
  std::size_t keep_updates = 10000;       ///< journaled updates held in memory
  /// The journal file is compacted into a snapshot of the knowledge base once it holds this
  /// many updates after its last snapshot (0: never; the file then keeps every update).
  std::size_t snapshot_every = 100000;
};

/// A Horn rule: when every body pattern matches (with consistent variables), the head holds.
/// Inverse and symmetric rules are written as Horn rules too.
struct Rule {
  std::string name;
  std::vector<TriplePattern> body;
  TriplePattern head;
};

/// `?a isIn ?b -> ?b contains ?a`.
Rule inverseRule(const std::string& name, const std::string& predicate, const std::string& inverse);
/// `?a p ?b -> ?b p ?a`.
Rule symmetricRule(const std::string& name, const std::string& predicate);
/// Parses `?a looksAt ?o, ?a pointsAt ?o -> ?a focusesOn ?o`; throws std::invalid_argument
/// saying what is wrong (syntax, or a head variable that no body pattern binds).
Rule parseRule(const std::string& name, const std::string& text);
/// The rules of the contract: contains from isIn, isNextTo symmetric, focusesOn.
std::vector<Rule> builtinRules();

}  // namespace vantage

#pragma once
/// @file fact_json.hpp
/// @brief The one JSON form of facts, fact changes, query answers, deltas and divergences:
/// what `vantage run --format jsonl`, `vantage query --format jsonl`, the vantage.v1
/// protocol and the Foxglove facts channels all write (docs/protocol.md describes it, and
/// hosts/serve/schemas holds its JSON Schemas).
///
/// A fact: `{"model", "subject", "predicate", "object", "inferred", "relation" | ("rule",
/// "premises"), "since", "measurement", "measured_at"}`; `measurement` is always there (`{}`
/// when the relation measured nothing). A change is a fact with `"op": "add" | "remove"`
/// first. An answer: `{"model", "bindings", "facts"}`, each binding named without its `?`.

#include <nlohmann/json.hpp>

#include <cstdint>

#include "vantage/journal.hpp"
#include "vantage/measurement_json.hpp"
#include "vantage/knowledge.hpp"

namespace vantage {

struct Divergence;

namespace fact_json {

/// A fact.
Json fact(const FactRecord& fact);
/// A fact change: `op`, then the fact's fields.
Json change(const FactChange& change);
/// A query answer; bindings named without their `?`.
Json answer(const QueryAnswer& answer);
/// The `facts` delta of one update (`op`, `replayed` when FactUpdate::replayed, `seq`, `prev`,
/// `time`, `tag`, under a frame budget `catches_up`, `relations` and `pending`, then
/// `changes`); @p prev is the seq of the delta before it (0: none).
Json delta(const FactUpdate& update, std::uint64_t prev);
/// Where an agent's belief and the scene disagree: `agent`, `subject`, `predicate`,
/// `believed`, `actual`, `subject_located`, `subject_last_perceived` when known, and `text`
/// (Divergence::text()).
Json divergence(const Divergence& divergence);

}  // namespace fact_json
}  // namespace vantage

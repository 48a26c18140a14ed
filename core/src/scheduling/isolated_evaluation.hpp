#pragma once
// Evaluations in a worker process (a relation's `isolation: process`): forked for each batch
// of pairs, it evaluates them one by one and sends each answer back over a pipe. A crash, an
// exit or an answer later than the per-evaluation deadline ends the worker, not the host: the
// answers sent before are kept, and the scheduler stops the relation with the reason.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "vantage/sdk/fact.hpp"

namespace vantage::core {

/// One pair's answer: its facts, or why its evaluation failed.
struct IsolatedAnswer {
  std::vector<sdk::Fact> facts;
  std::optional<std::string> failure;
};

/// What a batch gave.
struct IsolatedRun {
  /// By pair index; empty from the pair the worker did not answer on.
  std::vector<std::optional<IsolatedAnswer>> answers;
  /// Why the worker ended before answering every pair ("it crashed (signal 11: ...)"); the
  /// pair it was evaluating is the first without an answer.
  std::optional<std::string> stop;
};

/// Evaluates pairs 0..@p count-1 in one worker process, @p evaluate(i) running there; each
/// answer must come within @p deadline_seconds of the previous one. When no worker can be
/// started, every pair fails with the reason and nothing is stopped.
IsolatedRun runIsolated(std::size_t count, const std::function<IsolatedAnswer(std::size_t)>& evaluate,
                        double deadline_seconds);

/// The wire form of one answer (a frame: its length, then its index and content), and its
/// reading: takes the complete frames at the front of @p buffer; false on a malformed one.
std::string encodeAnswer(std::uint32_t index, const IsolatedAnswer& answer);
bool decodeAnswers(std::string& buffer, std::vector<std::pair<std::uint32_t, IsolatedAnswer>>& out);

}  // namespace vantage::core

#pragma once
// Matching triple patterns, shared by the query language (query.cpp), the rules' truth
// maintenance (knowledge_base.cpp) and the subscriptions (subscriptions.cpp).

#include <array>
#include <string>
#include <vector>

#include "vantage/knowledge.hpp"

namespace vantage::core {

// The variable bound to the agent whose model is matched.
inline const std::string kSelf = "?self";

// Binds the variables of @p pattern to @p t, extending @p binding; false when a constant or
// an already bound variable disagrees. @p bound_here receives the variables it bound.
inline bool unify(const TriplePattern& pattern, const std::array<std::string, 3>& t, Bindings& binding,
           std::vector<std::string>& bound_here) {
  for (int k = 0; k < 3; ++k) {
    const std::string& term = pattern[k];
    if (!isVariable(term)) {
      if (term != t[k]) return false;
      continue;
    }
    auto b = binding.find(term);
    if (b == binding.end()) {
      binding[term] = t[k];
      bound_here.push_back(term);
    } else if (b->second != t[k]) {
      return false;
    }
  }
  return true;
}

// Calls @p scan with what a pattern's predicate can match in @p by_predicate: the facts of
// that predicate (of its binding, for a bound variable), or every group for a free one.
template <class Index, class Scan>
void forCandidates(const Index& by_predicate, const std::string& pattern_predicate, const Bindings& binding,
                   Scan&& scan) {
  std::string predicate = pattern_predicate;
  if (isVariable(predicate))
    if (auto b = binding.find(predicate); b != binding.end()) predicate = b->second;
  if (!isVariable(predicate)) {
    if (auto it = by_predicate.find(predicate); it != by_predicate.end()) scan(it->second);
  } else {
    for (const auto& [name, candidates] : by_predicate) scan(candidates);
  }
}

}  // namespace vantage::core

#pragma once
/// @file ontology.hpp
/// @brief How fact terms become RDF IRIs and literals (a deployment's `ontology:`); the RDF
/// import, export and SPARQL mirror that use it are in vantage/rdf.hpp.

#include <map>
#include <set>
#include <string>

namespace vantage {

/// How fact terms become IRIs and literals.
struct Ontology {
  /// Namespace of the entities (`TABLE` -> `<ns>TABLE`); ORO's by default.
  std::string entities = "http://kb.openrobots.org#";
  /// Namespace of predicates not listed in `predicates`.
  std::string predicates_namespace = "http://kb.openrobots.org#";
  /// Full IRIs of particular predicates (`isLocatedAt` -> `http://.../spatial#locatedAt`).
  std::map<std::string, std::string> predicates;
  /// Predicates whose object is a value, not an entity: `true` / `false` become xsd:boolean,
  /// anything else a plain literal (`front`, `false+`).
  std::set<std::string> literal_objects{"isVisible", "isReachable", "isLocatedAt"};
  /// Named graph of each model: `<graphs>ACHILE`.
  std::string graphs = "http://kb.openrobots.org/models/";

  std::string predicateIri(const std::string& predicate) const;
  /// The predicate name of @p iri; throws std::invalid_argument when the ontology has none.
  std::string predicateName(const std::string& iri) const;
};

}  // namespace vantage

#pragma once
/// @file rdf.hpp
/// @brief The models as RDF: one named graph per agent, predicates mapped to an ontology
/// (ORO's by default), Turtle and N-Quads export and import, and a mirror that keeps a
/// SPARQL 1.1 store equal to the engine's models with SPARQL Update over HTTP.

#include <chrono>
#include <functional>
#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "vantage/knowledge.hpp"
#include "vantage/ontology.hpp"

namespace vantage {

class Engine;
struct FactUpdate;

/// An RDF term as N-Triples writes it: `<iri>`, `"text"`, `"true"^^<...#boolean>`.
using RdfTerm = std::string;

/// One fact as a quad: graph, subject, predicate, object (N-Triples term syntax).
struct Quad {
  RdfTerm graph, subject, predicate, object;
  auto operator<=>(const Quad&) const = default;
};

/// The quad of @p fact under @p ontology.
Quad toQuad(const FactRecord& fact, const Ontology& ontology);

/// Export and import formats.
enum class RdfSyntax { NQuads, Turtle };
/// By extension: `.nq` N-Quads, `.ttl` Turtle; throws InputError for anything else.
RdfSyntax rdfSyntaxOf(const std::string& path);

/// Writes @p facts (of any models) to @p path. Turtle holds one graph: every fact must then be
/// of one model. Throws InputError naming the file when it cannot be written.
void exportFacts(const std::vector<FactRecord>& facts, const Ontology& ontology, const std::string& path);

/// Reads facts from @p path. N-Quads name their model by graph; a Turtle file's facts go to
/// @p turtle_model. Throws InputError naming the file and line for a syntax error, and the
/// statement for a term outside the ontology.
std::vector<FactRecord> importFacts(const std::string& path, const Ontology& ontology,
                                    const std::string& turtle_model = "");

/// The SPARQL 1.1 Update that turns the store's graphs from before @p update into after it
/// (removals, then additions). Empty when the update changes nothing.
std::string sparqlUpdate(const FactUpdate& update, const Ontology& ontology);

/// Where and how a mirror writes.
struct MirrorOptions {
  std::string endpoint;  ///< `http://host:port/path` of the SPARQL 1.1 Update service
  /// On attach, first delete every graph under the ontology's `graphs` namespace, so the store
  /// holds exactly the engine's models.
  bool clear = true;
  std::chrono::milliseconds timeout{5000};  ///< per request
};

/// Keeps a SPARQL store equal to an engine's models. Requests go out on a thread of their
/// own, in order; a failed one is retried (with backoff) until it succeeds or the mirror is
/// flushed with a deadline, so a slow or absent store never blocks the engine.
class SparqlMirror {
 public:
  /// Throws InputError for an endpoint that is not an `http://` URL.
  SparqlMirror(MirrorOptions options, Ontology ontology);
  /// Stops after the request in flight; call flush() first to deliver what is queued.
  ~SparqlMirror();
  SparqlMirror(const SparqlMirror&) = delete;
  SparqlMirror& operator=(const SparqlMirror&) = delete;

  /// Sends the engine's current models (after clearing, if asked), then every update. The
  /// engine and the mirror may be destroyed in either order. (begin() with the engine's
  /// facts, then updateSink() subscribed to its updates.)
  void attach(Engine& engine);
  /// Clears the store's model graphs (MirrorOptions::clear), then sends @p current, every
  /// model's facts as additions.
  void begin(const std::vector<FactChange>& current);
  /// What sends each update to the store, in order; it holds the mirror weakly, so the
  /// source of updates may outlive it.
  std::function<void(const FactUpdate&)> updateSink();
  /// Waits until every request has been delivered; false when @p deadline passed first.
  bool flush(std::chrono::milliseconds deadline);
  /// Requests waiting or being retried.
  std::size_t pending() const;
  /// Requests delivered so far.
  std::uint64_t delivered() const;
  /// The last delivery error ("" when none since the last success).
  std::string lastError() const;

  /// Runs a SPARQL SELECT on the same server and returns the JSON results document (for
  /// checks and tools). Throws std::runtime_error on failure.
  std::string select(const std::string& query) const;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace vantage

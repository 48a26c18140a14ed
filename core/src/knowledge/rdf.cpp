#include "vantage/rdf.hpp"

#include <fstream>
#include <serd/serd.h>

#include <cstdarg>
#include <cstdio>
#include <stdexcept>

#include "vantage/error.hpp"
#include "vantage/journal.hpp"

namespace vantage {
namespace {

constexpr const char* kBoolean = "http://www.w3.org/2001/XMLSchema#boolean";

struct Term {
  SerdType type = SERD_URI;
  std::string value;
  std::string datatype;  // literals only; "" = plain
};

struct Statement {
  Term graph, subject, predicate, object;
};

bool startsWith(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

Term iri(std::string value) { return {SERD_URI, std::move(value), ""}; }

Statement toStatement(const FactRecord& f, const Ontology& o) {
  Statement s;
  s.graph = iri(o.graphs + f.model);
  s.subject = iri(o.entities + f.subject);
  s.predicate = iri(o.predicateIri(f.predicate));
  if (o.literal_objects.count(f.predicate)) {
    const bool boolean = f.object == "true" || f.object == "false";
    s.object = {SERD_LITERAL, f.object, boolean ? kBoolean : ""};
  } else {
    s.object = iri(o.entities + f.object);
  }
  return s;
}

// The N-Triples form of a term: what SPARQL's DATA blocks and N-Quads both use.
std::string render(const Term& t) {
  if (t.type == SERD_URI) return "<" + t.value + ">";
  std::string out = "\"";
  for (char c : t.value) {
    switch (c) {
      case '\\': out += "\\\\"; break;
      case '"': out += "\\\""; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default: out += c;
    }
  }
  out += "\"";
  if (!t.datatype.empty()) out += "^^<" + t.datatype + ">";
  return out;
}

SerdNode node(const Term& t) {
  return serd_node_from_string(t.type, reinterpret_cast<const uint8_t*>(t.value.c_str()));
}

std::string text(const SerdNode* n) {
  return n && n->buf ? std::string(reinterpret_cast<const char*>(n->buf), n->n_bytes) : std::string();
}

size_t writeToFile(const void* buf, size_t len, void* stream) { return std::fwrite(buf, 1, len, static_cast<FILE*>(stream)); }

struct ImportState {
  const Ontology* ontology = nullptr;
  std::string path;
  std::string turtle_model;
  SerdEnv* env = nullptr;
  std::vector<FactRecord> facts;
  std::string error;
  unsigned statements = 0;
};

// A term as an IRI: CURIEs and relative IRIs expanded against the document's prefixes.
std::string expanded(ImportState& s, const SerdNode* n) {
  if (n->type != SERD_CURIE && n->type != SERD_URI) return text(n);
  SerdNode full = serd_env_expand_node(s.env, n);
  if (!full.buf) return text(n);
  std::string out = text(&full);
  serd_node_free(&full);
  return out;
}

std::string entityOf(ImportState& s, const SerdNode* n, const char* role) {
  const std::string value = expanded(s, n);
  if (n->type == SERD_BLANK) throw std::invalid_argument(std::string(role) + " is a blank node, not an entity");
  if (!startsWith(value, s.ontology->entities) || value.size() == s.ontology->entities.size())
    throw std::invalid_argument(std::string(role) + " <" + value + "> is not in the entity namespace <" +
                                s.ontology->entities + ">");
  return value.substr(s.ontology->entities.size());
}

SerdStatus onStatement(void* handle, SerdStatementFlags, const SerdNode* graph, const SerdNode* subject,
                       const SerdNode* predicate, const SerdNode* object, const SerdNode* datatype, const SerdNode*) {
  auto& s = *static_cast<ImportState*>(handle);
  ++s.statements;
  try {
    FactRecord f;
    if (graph && graph->buf) {
      const std::string g = expanded(s, graph);
      if (!startsWith(g, s.ontology->graphs))
        throw std::invalid_argument("graph <" + g + "> is not a model graph (<" + s.ontology->graphs + "AGENT>)");
      f.model = g.substr(s.ontology->graphs.size());
    } else {
      if (s.turtle_model.empty()) throw std::invalid_argument("the statement has no graph, and no model was given for it");
      f.model = s.turtle_model;
    }
    f.subject = entityOf(s, subject, "the subject");
    f.predicate = s.ontology->predicateName(expanded(s, predicate));
    if (object->type == SERD_LITERAL) {
      f.object = text(object);
      // xsd:boolean has two lexical forms for each value; the facts use true and false.
      if (datatype && expanded(s, datatype) == kBoolean) {
        if (f.object == "1") f.object = "true";
        if (f.object == "0") f.object = "false";
      }
    }
    else f.object = entityOf(s, object, "the object");
    f.source = "import";
    s.facts.push_back(std::move(f));
  } catch (const std::exception& e) {
    s.error = "statement " + std::to_string(s.statements) + ": " + e.what();
    return SERD_ERR_BAD_SYNTAX;
  }
  return SERD_SUCCESS;
}

SerdStatus onPrefix(void* handle, const SerdNode* name, const SerdNode* uri) {
  return serd_env_set_prefix(static_cast<ImportState*>(handle)->env, name, uri);
}

SerdStatus onBase(void* handle, const SerdNode* uri) {
  return serd_env_set_base_uri(static_cast<ImportState*>(handle)->env, uri);
}

SerdStatus onError(void* handle, const SerdError* e) {
  auto& s = *static_cast<ImportState*>(handle);
  char message[512];
  va_list args;
  va_copy(args, *e->args);
  std::vsnprintf(message, sizeof message, e->fmt, args);
  va_end(args);
  std::string m = message;
  while (!m.empty() && (m.back() == '\n' || m.back() == ' ')) m.pop_back();
  if (s.error.empty()) s.error = "line " + std::to_string(e->line) + ", column " + std::to_string(e->col) + ": " + m;
  return SERD_SUCCESS;
}

}  // namespace

std::string Ontology::predicateIri(const std::string& predicate) const {
  if (auto it = predicates.find(predicate); it != predicates.end()) return it->second;
  return predicates_namespace + predicate;
}

std::string Ontology::predicateName(const std::string& iri) const {
  for (const auto& [name, full] : predicates)
    if (full == iri) return name;
  if (startsWith(iri, predicates_namespace) && iri.size() > predicates_namespace.size())
    return iri.substr(predicates_namespace.size());
  throw std::invalid_argument("the predicate <" + iri + "> is neither mapped nor in the namespace <" +
                              predicates_namespace + ">");
}

Quad toQuad(const FactRecord& fact, const Ontology& ontology) {
  const Statement s = toStatement(fact, ontology);
  return {render(s.graph), render(s.subject), render(s.predicate), render(s.object)};
}

RdfSyntax rdfSyntaxOf(const std::string& path) {
  auto ends = [&](const std::string& ext) {
    return path.size() >= ext.size() && path.compare(path.size() - ext.size(), ext.size(), ext) == 0;
  };
  if (ends(".nq")) return RdfSyntax::NQuads;
  if (ends(".ttl")) return RdfSyntax::Turtle;
  throw InputError(path, 0, "unknown RDF syntax: name the file .nq (N-Quads) or .ttl (Turtle)");
}

void exportFacts(const std::vector<FactRecord>& facts, const Ontology& ontology, const std::string& path) {
  const RdfSyntax syntax = rdfSyntaxOf(path);
  if (syntax == RdfSyntax::Turtle)
    for (const auto& f : facts)
      if (f.model != facts.front().model)
        throw InputError(path, 0, "Turtle holds one model, and these facts are of '" + facts.front().model +
                                      "' and '" + f.model + "': export one model, or use N-Quads (.nq)");
  FILE* out = std::fopen(path.c_str(), "wb");
  if (!out) throw InputError(path, 0, "cannot write the file");
  SerdEnv* env = serd_env_new(nullptr);
  const std::string ns = ontology.entities;
  if (syntax == RdfSyntax::Turtle) {
    serd_env_set_prefix_from_strings(env, reinterpret_cast<const uint8_t*>("e"), reinterpret_cast<const uint8_t*>(ns.c_str()));
    if (ontology.predicates_namespace != ns)
      serd_env_set_prefix_from_strings(env, reinterpret_cast<const uint8_t*>("p"),
                                       reinterpret_cast<const uint8_t*>(ontology.predicates_namespace.c_str()));
    serd_env_set_prefix_from_strings(env, reinterpret_cast<const uint8_t*>("xsd"),
                                     reinterpret_cast<const uint8_t*>("http://www.w3.org/2001/XMLSchema#"));
  }
  const SerdStyle style = syntax == RdfSyntax::Turtle ? SerdStyle(SERD_STYLE_ABBREVIATED | SERD_STYLE_CURIED)
                                                      : SerdStyle(SERD_STYLE_ASCII);
  SerdWriter* writer = serd_writer_new(syntax == RdfSyntax::Turtle ? SERD_TURTLE : SERD_NQUADS, style, env, nullptr,
                                       writeToFile, out);
  if (syntax == RdfSyntax::Turtle) serd_env_foreach(env, reinterpret_cast<SerdPrefixSink>(serd_writer_set_prefix), writer);
  SerdStatus status = SERD_SUCCESS;
  for (const auto& f : facts) {
    const Statement s = toStatement(f, ontology);
    const SerdNode g = node(s.graph), sub = node(s.subject), pred = node(s.predicate), obj = node(s.object);
    const SerdNode dt = serd_node_from_string(SERD_URI, reinterpret_cast<const uint8_t*>(s.object.datatype.c_str()));
    status = serd_writer_write_statement(writer, 0, syntax == RdfSyntax::NQuads ? &g : nullptr, &sub, &pred, &obj,
                                         s.object.datatype.empty() ? nullptr : &dt, nullptr);
    if (status != SERD_SUCCESS) break;
  }
  serd_writer_finish(writer);
  serd_writer_free(writer);
  serd_env_free(env);
  const bool write_failed = std::ferror(out) != 0;
  std::fclose(out);
  if (status != SERD_SUCCESS) throw InputError(path, 0, std::string("cannot write RDF: ") + reinterpret_cast<const char*>(serd_strerror(status)));
  if (write_failed) throw InputError(path, 0, "cannot write the file");
}

// N-Quads has one statement per line. The reader may stop at a line it cannot read without
// reporting it; a statement line it did not read is then an error naming that line.
static void checkEveryLineRead(const std::string& path, unsigned statements_read) {
  std::ifstream in(path, std::ios::binary);
  unsigned statement_lines = 0, number = 0;
  for (std::string line; std::getline(in, line);) {
    ++number;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    if (++statement_lines > statements_read)
      throw InputError(path, number, "not an N-Quads statement ('" +
                                         line.substr(first, 60) + "'): expected <subject> <predicate> <object> <graph> .");
  }
}

std::vector<FactRecord> importFacts(const std::string& path, const Ontology& ontology, const std::string& turtle_model) {
  const RdfSyntax syntax = rdfSyntaxOf(path);
  FILE* in = std::fopen(path.c_str(), "rb");
  if (!in) throw InputError(path, 0, "cannot read the file");
  ImportState state;
  state.ontology = &ontology;
  state.path = path;
  state.turtle_model = turtle_model;
  const std::string base = "file://" + path;
  const SerdNode base_node = serd_node_from_string(SERD_URI, reinterpret_cast<const uint8_t*>(base.c_str()));
  state.env = serd_env_new(&base_node);
  SerdReader* reader = serd_reader_new(syntax == RdfSyntax::Turtle ? SERD_TURTLE : SERD_NQUADS, &state, nullptr,
                                       onBase, onPrefix, onStatement, nullptr);
  serd_reader_set_error_sink(reader, onError, &state);
  serd_reader_set_strict(reader, true);
  const SerdStatus status = serd_reader_read_file_handle(reader, in, reinterpret_cast<const uint8_t*>(path.c_str()));
  serd_reader_free(reader);
  serd_env_free(state.env);
  std::fclose(in);
  if (!state.error.empty()) throw InputError(path, 0, state.error);
  if (status != SERD_SUCCESS && status != SERD_FAILURE)
    throw InputError(path, 0, std::string("cannot read RDF: ") + reinterpret_cast<const char*>(serd_strerror(status)));
  if (syntax == RdfSyntax::NQuads) checkEveryLineRead(path, state.statements);
  return state.facts;
}

std::string sparqlUpdate(const FactUpdate& update, const Ontology& ontology) {
  std::map<std::string, std::string> removed, added;  // graph -> triples
  for (const auto& c : update.changes) {
    const Quad q = toQuad(c.fact, ontology);
    auto& block = c.op == FactChange::Op::Remove ? removed[q.graph] : added[q.graph];
    block += "    " + q.subject + " " + q.predicate + " " + q.object + " .\n";
  }
  auto data = [](const char* verb, const std::map<std::string, std::string>& graphs) {
    std::string out = std::string(verb) + " DATA {\n";
    for (const auto& [g, triples] : graphs) out += "  GRAPH " + g + " {\n" + triples + "  }\n";
    return out + "}";
  };
  std::string out;
  if (!removed.empty()) out += data("DELETE", removed);
  if (!added.empty()) out += (out.empty() ? "" : " ;\n") + data("INSERT", added);
  return out;
}

}  // namespace vantage

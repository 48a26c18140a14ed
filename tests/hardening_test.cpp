// Inputs that once took the host down: each is committed under tests/data/hardening/ and
// must give a clean error naming where it is.
#include <catch2/catch.hpp>

#include "test_support.hpp"
#include "vantage/error.hpp"
#include "vantage/rdf.hpp"

using namespace vantage;

namespace {
const std::string kData = std::string(VANTAGE_TEST_DATA_DIR) + "/hardening/";
}

TEST_CASE("hardening: a 30,000-character config value is checked in one linear pass", "[hardening]") {
  // An ontology IRI: once matched by a recursive std::regex, which overflowed the stack.
  try {
    loadDeployment(kData + "long_iri.yaml");
    FAIL("accepted");
  } catch (const InputError& e) {
    CHECK(e.line() == 4);
    CHECK_THAT(e.what(), Catch::Contains("ontology.entities") && Catch::Contains("is not an absolute IRI") &&
                             Catch::Contains("(30020 characters)"));
    CHECK(std::string(e.what()).size() < 1000);  // the value is cut, not echoed whole
  }
  // A SPARQL endpoint URL: the deployment takes it (it is http://), the mirror refuses its port.
  const Deployment d = loadDeployment(kData + "long_sparql_url.yaml");
  REQUIRE(d.mirror);
  CHECK(d.mirror->sparql.size() > 30000);
  MirrorOptions options;
  options.endpoint = d.mirror->sparql;
  CHECK_THROWS_AS(SparqlMirror(options, Ontology{}), UsageError);
  // What is well formed still passes.
  options.endpoint = "http://127.0.0.1:8890/sparql";
  CHECK_NOTHROW(SparqlMirror(options, Ontology{}));
  for (const char* bad : {"http://", "http://:80/x", "http://host:/x", "http://host:12x/", "ftp://host/"}) {
    options.endpoint = bad;
    INFO(bad);
    CHECK_THROWS_AS(SparqlMirror(options, Ontology{}), UsageError);
  }
}

// The contract test itself: it must name each broken promise, and only that one.
#include <catch2/catch.hpp>

#include <vantage/sdk/testing/contract.hpp>

#include <set>

#include "loading/plugin_loader.hpp"

using vantage::sdk::testing::BrokenPromise;
using vantage::sdk::testing::checkRelationContract;

namespace {
const std::string kLibrary = std::string(VANTAGE_TEST_FIXTURE_DIR) + "/libfixture_broken_promises.so";

std::set<std::string> promisesBrokenBy(const std::string& relation) {
  vantage::core::PluginLoader loader;
  loader.loadLibrary(kLibrary);
  REQUIRE(loader.relations().count(relation) == 1);
  std::set<std::string> out;
  for (const auto& b : checkRelationContract(kLibrary, loader.relations().at(relation).descriptor)) {
    UNSCOPED_INFO(b.promise << ": " << b.detail);
    out.insert(b.promise);
  }
  return out;
}
}  // namespace

TEST_CASE("contract test: an undeclared read breaks 'dependencies'", "[contract]") {
  // Stale facts follow (the incremental state misses what the undeclared read changes).
  CHECK(promisesBrokenBy("readsUndeclared").count("dependencies") == 1);
}

TEST_CASE("contract test: facts outside the declared locality break 'locality'", "[contract]") {
  const auto broken = promisesBrokenBy("breaksLocality");
  CHECK(broken.count("locality") == 1);
  CHECK(broken.count("dependencies") == 0);
}

TEST_CASE("contract test: a relation that remembers breaks 'incremental'", "[contract]") {
  CHECK(promisesBrokenBy("remembersPairs").count("incremental") == 1);
}

TEST_CASE("contract test: a concurrent relation whose facts depend on the thread breaks 'threads'", "[contract]") {
  CHECK(promisesBrokenBy("dependsOnThread") == std::set<std::string>{"threads"});
}

TEST_CASE("contract test: a library that does not register the class breaks 'export'", "[contract]") {
  vantage::sdk::RelationDescriptor d;
  d.name = "isGraspable";
  const auto broken = checkRelationContract(kLibrary, d);
  REQUIRE(broken.size() == 1);
  CHECK(broken[0].promise == "export");
  CHECK_THAT(broken[0].detail, Catch::Contains("does not register 'isGraspable'") &&
                                   Catch::Contains("readsUndeclared"));
}

TEST_CASE("contract test: a library registering the name with another descriptor breaks 'export'", "[contract]") {
  vantage::core::PluginLoader loader;
  loader.loadLibrary(kLibrary);
  auto d = loader.relations().at("readsUndeclared").descriptor;
  d.version = "9.9.9";
  bool export_broken = false;
  for (const auto& b : checkRelationContract(kLibrary, d)) export_broken = export_broken || b.promise == "export";
  CHECK(export_broken);
}

#pragma once
// What the journal tests share: journals written with known updates, a change compared
// field by field, SQL run on the file behind the journal's back.

#include <catch2/catch.hpp>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "vantage/journal.hpp"

namespace vantage::journal_testing {

namespace fs = std::filesystem;
using Op = FactChange::Op;

struct TempDir : testing::TempDir {
  TempDir() : testing::TempDir("vantage-journal") {}
};

inline FactChange change(Op op, std::string s, std::string p, std::string o, std::string model, double t) {
  FactChange c;
  c.op = op;
  c.time = t;
  c.fact.model = std::move(model);
  c.fact.subject = std::move(s);
  c.fact.predicate = std::move(p);
  c.fact.object = std::move(o);
  c.fact.source = "isOn";
  c.fact.since = t;
  c.fact.measurement = {{"ratio", 0.1 + t}, {"seen", true}, {"reason", std::string("occluded")},
                        {"occluders", std::vector<std::string>{"BOX", "TABLE"}}};
  return c;
}

inline FactUpdate update(std::uint64_t n, std::size_t changes) {
  FactUpdate u;
  u.number = n;
  u.time = 0.5 * static_cast<double>(n);
  u.tag = "step " + std::to_string(n);
  for (std::size_t i = 0; i < changes; ++i)
    u.changes.push_back(change(i % 2 ? Op::Remove : Op::Add, "OBJ" + std::to_string(i), "isOn", "TABLE",
                               i % 3 ? "JIDO" : "ACHILE", u.time));
  if (!u.changes.empty()) {
    u.changes.back().fact.inferred = true;
    u.changes.back().fact.source = "contains";
    u.changes.back().fact.premises = {"OBJ isIn TABLE"};
  }
  return u;
}

// A closed journal of @p updates updates of @p changes changes each.
inline void writeJournal(const std::string& path, std::uint64_t updates, std::size_t changes) {
  Journal j(path);
  for (std::uint64_t n = 1; n <= updates; ++n) j.append(update(n, changes));
}

inline void sameChange(const FactChange& a, const FactChange& b) {
  CHECK(a.op == b.op);
  CHECK(a.time == b.time);
  CHECK(a.fact.model == b.fact.model);
  CHECK(a.fact.subject == b.fact.subject);
  CHECK(a.fact.predicate == b.fact.predicate);
  CHECK(a.fact.object == b.fact.object);
  CHECK(a.fact.inferred == b.fact.inferred);
  CHECK(a.fact.source == b.fact.source);
  CHECK(a.fact.premises == b.fact.premises);
  CHECK(a.fact.measurement == b.fact.measurement);
  CHECK(a.fact.since == b.fact.since);
}

inline void sql(const std::string& db, const std::string& statement) {
  sqlite3* h = nullptr;
  REQUIRE(sqlite3_open(db.c_str(), &h) == SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(h, statement.c_str(), nullptr, nullptr, &err);
  INFO((err ? err : ""));
  sqlite3_free(err);
  sqlite3_close(h);
  REQUIRE(rc == SQLITE_OK);
}

// The integer a one-value statement returns.
inline std::int64_t pragma(const std::string& db, const std::string& statement) {
  sqlite3* h = nullptr;
  REQUIRE(sqlite3_open(db.c_str(), &h) == SQLITE_OK);
  sqlite3_stmt* q = nullptr;
  REQUIRE(sqlite3_prepare_v2(h, statement.c_str(), -1, &q, nullptr) == SQLITE_OK);
  const std::int64_t value = sqlite3_step(q) == SQLITE_ROW ? sqlite3_column_int64(q, 0) : -1;
  sqlite3_finalize(q);
  sqlite3_close(h);
  return value;
}

inline std::vector<std::string> describe(const std::vector<FactRecord>& facts) {
  std::vector<std::string> out;
  for (const auto& f : facts)
    out.push_back(f.model + " " + f.subject + " " + f.predicate + " " + f.object + " " + f.source + " " +
                  std::to_string(f.since) + (f.inferred ? " inferred" : ""));
  return out;
}
// The file's bytes, to show that nothing wrote to it.
inline std::string bytesOf(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A change of the state a snapshot holds: a fact period's start or end.
inline FactChange period(Op op, const std::string& subject, double t) {
  FactChange c = change(op, subject, "isOn", "TABLE", "JIDO", t);
  c.fact.since = op == Op::Add ? t : c.fact.since;
  return c;
}

}  // namespace vantage::journal_testing

#pragma once
// Helpers shared by the cross-cutting tests.

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "vantage/engine.hpp"
#include "vantage/sdk/testing/scene_builder.hpp"

namespace vantage::testing {

// A folder of its own under the temporary directory, removed with it.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& prefix = "vantage-test") {
    path = std::filesystem::temp_directory_path() /
           (prefix + "-" + std::to_string(::getpid()) + "-" + std::to_string(reinterpret_cast<std::uintptr_t>(this)));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string file(const std::string& name) const { return (path / name).string(); }
};

inline bool hasFact(const std::vector<FactRecord>& facts, const std::string& s, const std::string& p,
                    const std::string& o) {
  return std::any_of(facts.begin(), facts.end(),
                     [&](const FactRecord& f) { return f.subject == s && f.predicate == p && f.object == o; });
}

inline bool changed(const std::vector<FactChange>& changes, FactChange::Op op, const std::string& model,
                    const std::string& s, const std::string& p, const std::string& o) {
  return std::any_of(changes.begin(), changes.end(), [&](const FactChange& c) {
    return c.op == op && c.fact.model == model && c.fact.subject == s && c.fact.predicate == p && c.fact.object == o;
  });
}

// A fact of one model, with no provenance.
inline FactRecord fact(std::string s, std::string p, std::string o, std::string model) {
  FactRecord f;
  f.model = std::move(model);
  f.subject = std::move(s);
  f.predicate = std::move(p);
  f.object = std::move(o);
  return f;
}

inline ObjectSpec box(const std::string& id, Vec3 size, Vec3 at, bool movable = true) {
  return {id, sdk::BoxShape{size}, sdk::testing::poseAt(at), movable};
}

inline AgentSpec human(const std::string& id, Vec3 at, double yaw_deg = 0) {
  AgentSpec a;
  a.id = id;
  a.kind = EntityKind::Human;
  a.pose = sdk::testing::poseAt(at, {0, 0, yaw_deg});
  return a;
}

inline AgentSpec robot(const std::string& id, Vec3 at, double yaw_deg = 0) {
  AgentSpec a = human(id, at, yaw_deg);
  a.kind = EntityKind::Robot;
  return a;
}

// Achile and Jido across a table: a book with a cup on it, a toy in a crate, a pen by the book.
inline void tabletop(Engine& e) {
  e.addAgent(human("ACHILE", {0.9, 0, 0}, 180));
  e.addAgent(robot("JIDO", {-0.9, 0, 0}));
  e.addObject(box("TABLE", {1.2, 0.8, 0.05}, {0, 0, 0.725}, false));
  e.addObject(box("BOOK", {0.2, 0.15, 0.04}, {0.1, -0.2, 0.77}));
  e.addObject(box("CUP", {0.08, 0.08, 0.1}, {0.1, -0.2, 0.84}));
  e.addObject(box("CRATE", {0.3, 0.3, 0.2}, {-0.3, 0.15, 0.85}));
  e.addObject(box("TOY", {0.05, 0.05, 0.05}, {-0.3, 0.15, 0.80}));
  e.addObject(box("PEN", {0.14, 0.02, 0.02}, {0.1, -0.05, 0.76}));
}

// A long table between Bob (south, facing north) and Carol (north, facing south), a robot
// at the east end; a book near Carol, hidden from her by a screen she stands behind.
inline void tableWithScreen(Engine& e) {
  e.addAgent(human("BOB", {0, -1.5, 0}, 90));
  e.addAgent(human("CAROL", {0, 1.5, 0}, -90));
  e.addAgent(robot("JIDO", {1.6, 0, 0}, 180));
  e.addObject(box("TABLE", {1.2, 2.0, 0.05}, {0, 0, 0.725}, false));
  e.addObject(box("SCREEN", {1.2, 0.04, 0.4}, {0, 0.95, 0.95}, false));  // from 0.75 to 1.15 m
  e.addObject(box("BOOK", {0.2, 0.15, 0.04}, {0, 0.7, 0.77}));
  e.addObject(box("PLATE", {0.2, 0.2, 0.02}, {0, -0.6, 0.76}));
  e.addObject(box("CUP", {0.08, 0.08, 0.1}, {0, 0, 0.8}));
}

// An engine over the real plugin libraries of this build only.
inline EngineOptions realPlugins() {
  EngineOptions o;
  o.plugin_paths = {VANTAGE_TEST_PLUGIN_DIR};
  return o;
}

}  // namespace vantage::testing

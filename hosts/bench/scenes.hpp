#pragma once
// The bench's procedural, seeded scenes (tables of objects, agents around them, optionally a
// large mesh room) and motion traces.

#include <random>
#include <string>
#include <vector>

#include "vantage/engine.hpp"

namespace vantage::bench {

struct SceneSpec {
  std::string name;
  int agents = 2;
  int objects = 6;
  bool mesh_room = false;
};

struct Table {
  Vec3 centre;
  Vec3 size;
};

struct BuiltScene {
  std::vector<ObjectSpec> furniture;
  std::vector<ObjectSpec> objects;  // movable
  std::vector<AgentSpec> agents;
  std::vector<Table> tables;
  double room = 4.0;  // half-width of the floor
};

// Tables (one per 25 objects) with objects of random shapes and sizes on them, agents around
// facing the middle; the first agent is a robot with a camera, the others humans.
BuiltScene buildScene(const SceneSpec& spec, unsigned seed);

enum class Trace { OneObject, SeveralObjects, Gaze, Walk };
const char* traceName(Trace t);
const char* traceKey(Trace t);  // for --trace

// Applies one update of a trace to an engine.
struct Mover {
  const BuiltScene& scene;
  std::mt19937 rng;
  std::vector<Pose> poses;  // objects' current poses
  Pose walker;
  int walk_step = 0;

  Mover(const BuiltScene& s, unsigned seed);
  void moveObject(Engine& e);
  void apply(Trace trace, Engine& e);
};

}  // namespace vantage::bench

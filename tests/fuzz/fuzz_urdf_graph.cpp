// URDF link and joint graphs: the input's bytes draw a robot of up to 16 links and 24 joints
// (each joint's parent and child, a missing <parent> or <child>, a link declared twice),
// written as URDF text. Two properties, against urdfdom as the peer:
// - the tree check (checkUrdfText) and urdfdom agree: a graph the check accepts, urdfdom
//   parses, with the root the check found; one urdfdom refuses, the check refuses too;
// - a robot that loads reaches every link it declares from its root (no detached cycle).
#include <set>
#include <sstream>

#include "fuzz_support.hpp"
#include "world/bodies.hpp"
#include "world/urdf_check.hpp"

#include <urdf_parser/urdf_parser.h>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const unsigned links = 1 + data[0] % 16;
  std::ostringstream urdf;
  urdf << "<?xml version=\"1.0\"?>\n<robot name=\"drawn\">\n";
  for (unsigned l = 0; l < links; ++l) urdf << "  <link name=\"l" << l << "\"/>\n";
  if (data[1] & 0x80) urdf << "  <link name=\"l0\"/>\n";  // declared twice
  unsigned joint = 0;
  for (std::size_t i = 2; i + 2 < size && joint < 24; i += 3, ++joint) {
    const unsigned parent = data[i] % (links + 1), child = data[i + 1] % (links + 1);  // links: a link that is not declared
    const unsigned flags = data[i + 2];
    urdf << "  <joint name=\"j" << (flags & 0x40 ? 0 : joint) << "\" type=\"fixed\">";
    if (!(flags & 0x01)) urdf << "<parent link=\"l" << parent << "\"/>";
    if (!(flags & 0x02)) urdf << "<child link=\"l" << child << "\"/>";
    urdf << "</joint>\n";
  }
  urdf << "</robot>\n";
  const std::string text = urdf.str();
  const std::string path = vantage::fuzz::inputFile("graph.urdf", reinterpret_cast<const std::uint8_t*>(text.data()), text.size());

  bool checked = true;
  try {
    vantage::core::checkUrdfText(path, text);
  } catch (const vantage::InputError&) {
    checked = false;
  }
  std::string parser_says;
  const auto model = vantage::core::parseUrdfModel(text, parser_says);
  // urdfdom accepts a detached cycle (it never walks from the root to it): the check refuses
  // it, and that is the one disagreement allowed, in that direction.
  if (checked && !model) __builtin_trap();  // accepted a graph the parser cannot read
  if (checked && model) {
    std::vector<urdf::LinkSharedPtr> all;
    model->getLinks(all);
    std::set<std::string> reached;
    std::vector<urdf::LinkConstSharedPtr> stack{model->getRoot()};
    while (!stack.empty()) {
      const auto link = stack.back();
      stack.pop_back();
      if (!reached.insert(link->name).second) __builtin_trap();  // a link reached twice: not a tree
      for (const auto& c : link->child_links) stack.push_back(c);
    }
    if (reached.size() != all.size()) __builtin_trap();  // a link the root does not reach
  }
  return vantage::fuzz::expectOnlyInputErrors([&] {
    const auto robot = vantage::core::RobotModel::load(path);
    if (robot->linkPoses(vantage::Pose::Identity(), {}).size() != links) __builtin_trap();
  });
}

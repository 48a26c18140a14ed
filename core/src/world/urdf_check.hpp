#pragma once
// What a URDF's text must be before an XML parser reads it: bounded in size, nesting and
// attributes, and its links and joints one tree. Read without recursion, so that no file can
// exhaust the stack (TinyXML, under urdfdom, recurses once per nesting level).

#include <urdf_model/model.h>

#include <cstddef>
#include <memory>
#include <string>

namespace vantage::core {

struct UrdfTextLimits {
  std::size_t max_bytes = 16u << 20;     // a Panda's URDF is 30 KB; robots with inline geometry a few MB
  std::size_t max_nesting = 32;          // URDF nests 4 levels (robot, link, visual, geometry, box)
  std::size_t max_elements = 1'000'000;
  std::size_t max_attributes = 64;       // of one element
};

// Checks @p text, the URDF read from @p path: one `<robot>` root; elements nesting at most
// max_nesting deep, at most max_elements of them, each with at most max_attributes distinct
// attributes; every joint named once with a parent and a child link that exist; links named
// once; every link reached from one root through joints (no link with two parents, no
// cycle, nothing detached). Throws InputError naming the file, the line and the joint or
// link at fault; the message never quotes the file beyond the names of links and joints.
void checkUrdfText(const std::string& path, const std::string& text, const UrdfTextLimits& limits = {});

// Parses @p text with urdfdom: the model, or null with what the parser said in @p problem
// (its messages are kept from stderr).
std::shared_ptr<urdf::ModelInterface> parseUrdfModel(const std::string& text, std::string& problem);

// "" when urdfdom accepts @p text, else what it said. Run in the importer process before the
// host parses the same text, so that a parser crash ends that process alone.
std::string urdfParserProblem(const std::string& text);

}  // namespace vantage::core

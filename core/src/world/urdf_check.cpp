#include "world/urdf_check.hpp"

#include <urdf_parser/urdf_parser.h>

#include <console_bridge/console.h>

#include <map>
#include <optional>
#include <set>
#include <vector>

#include "vantage/error.hpp"

namespace vantage::core {
namespace {

// A name as an error shows it: a URDF's own names, cut short.
std::string shown(const std::string& name) {
  return "'" + (name.size() > 64 ? name.substr(0, 64) + "..." : name) + "'";
}

struct JointOutline {
  std::string name;
  int line = 0;
  std::optional<std::string> parent, child;
};

// One pass over the text: the element tree's shape, and the links and joints it declares.
class Outline {
 public:
  Outline(const std::string& path, const std::string& text, const UrdfTextLimits& limits)
      : path_(path), text_(text), limits_(limits) {}

  void read() {
    while (at_ < text_.size()) {
      if (text_[at_] != '<') {
        advance(1);
        continue;
      }
      if (starts("<!--")) skipPast("-->", "a comment");
      else if (starts("<![CDATA[")) skipPast("]]>", "a CDATA section");
      else if (starts("<?")) skipPast("?>", "a processing instruction");
      else if (starts("<!")) skipDeclaration();
      else if (starts("</")) closeTag();
      else openTag();
    }
    if (!open_.empty()) fail(open_.back().line, "the element <" + open_.back().name.substr(0, 32) + "> is never closed");
    if (!seen_root_) fail(line_, "no <robot> element: this is not a URDF");
  }

  const std::map<std::string, int>& links() const { return links_; }
  const std::vector<JointOutline>& joints() const { return joints_; }

  [[noreturn]] void fail(int line, const std::string& what) const { throw InputError(path_, line, what); }

 private:
  struct Open {
    std::string name;
    int line;
  };

  bool starts(const char* s) const { return text_.compare(at_, std::char_traits<char>::length(s), s) == 0; }

  void advance(std::size_t n) {
    for (std::size_t k = 0; k < n && at_ < text_.size(); ++k, ++at_)
      if (text_[at_] == '\n') ++line_;
  }

  void skipPast(const char* end, const char* what) {
    const int start = line_;
    const auto found = text_.find(end, at_);
    if (found == std::string::npos) fail(start, std::string(what) + " is never closed");
    advance(found + std::char_traits<char>::length(end) - at_);
  }

  // <!DOCTYPE ...> with an internal subset in brackets.
  void skipDeclaration() {
    const int start = line_;
    int brackets = 0;
    while (at_ < text_.size()) {
      const char c = text_[at_];
      advance(1);
      if (c == '[') ++brackets;
      else if (c == ']') --brackets;
      else if (c == '>' && brackets <= 0) return;
    }
    fail(start, "a declaration (<!...>) is never closed");
  }

  static bool nameChar(char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' || c == ':' ||
           static_cast<unsigned char>(c) >= 0x80;
  }

  std::string readName() {
    const std::size_t begin = at_;
    while (at_ < text_.size() && nameChar(text_[at_])) ++at_;
    return text_.substr(begin, at_ - begin);
  }

  void skipSpace() {
    while (at_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[at_]))) advance(1);
  }

  void closeTag() {
    const int line = line_;
    advance(2);
    const std::string name = readName();
    skipSpace();
    if (at_ >= text_.size() || text_[at_] != '>') fail(line, "a closing tag is not well-formed XML");
    advance(1);
    if (open_.empty() || open_.back().name != name)
      fail(line, "a closing tag </" + name.substr(0, 32) + "> does not match the element it closes");
    open_.pop_back();
  }

  void openTag() {
    const int line = line_;
    advance(1);
    const std::string name = readName();
    if (name.empty()) fail(line, "a '<' that starts no element: not well-formed XML");
    if (++elements_ > limits_.max_elements)
      fail(line, "the URDF has more than " + std::to_string(limits_.max_elements) + " elements");
    std::map<std::string, std::string> attributes;
    bool closed = false;
    while (true) {
      skipSpace();
      if (at_ >= text_.size()) fail(line, "an element's tag is never closed");
      if (text_[at_] == '>') {
        advance(1);
        break;
      }
      if (starts("/>")) {
        advance(2);
        closed = true;
        break;
      }
      const std::string key = readName();
      if (key.empty()) fail(line_, "an element's tag is not well-formed XML");
      skipSpace();
      if (at_ >= text_.size() || text_[at_] != '=') fail(line_, "an attribute without a value: not well-formed XML");
      advance(1);
      skipSpace();
      if (at_ >= text_.size() || (text_[at_] != '"' && text_[at_] != '\''))
        fail(line_, "an attribute value without quotes: not well-formed XML");
      const char quote = text_[at_];
      advance(1);
      const auto end = text_.find(quote, at_);
      if (end == std::string::npos) fail(line, "an attribute value is never closed");
      std::string value = text_.substr(at_, end - at_);
      advance(end + 1 - at_);
      if (!attributes.emplace(key, std::move(value)).second)
        fail(line, "an element has the attribute '" + key.substr(0, 32) + "' twice");
      if (attributes.size() > limits_.max_attributes)
        fail(line, "an element has more than " + std::to_string(limits_.max_attributes) + " attributes");
    }
    element(name, line, attributes);
    if (!closed) {
      if (open_.size() + 1 > limits_.max_nesting)
        fail(line, "elements nest deeper than " + std::to_string(limits_.max_nesting) + " levels");
      open_.push_back({name, line});
    }
  }

  void element(const std::string& name, int line, const std::map<std::string, std::string>& attributes) {
    auto attribute = [&](const char* key) -> std::optional<std::string> {
      auto it = attributes.find(key);
      return it == attributes.end() ? std::nullopt : std::optional<std::string>(it->second);
    };
    const std::size_t depth = open_.size();
    if (depth == 0) {
      if (seen_root_) fail(line, "a second root element: a URDF has one <robot>");
      if (name != "robot") fail(line, "the root element is not <robot>: this is not a URDF");
      seen_root_ = true;
      return;
    }
    if (depth == 1 && (name == "link" || name == "joint")) {
      const bool link = name == "link";
      const auto declared = attribute("name");
      if (!declared || declared->empty()) fail(line, "a <" + name + "> without a name");
      if (auto [it, fresh] = (link ? links_ : joint_lines_).emplace(*declared, line); !fresh)
        fail(line, name + " " + shown(*declared) + " is declared twice (first at line " + std::to_string(it->second) + ")");
      if (!link) joints_.push_back({*declared, line, std::nullopt, std::nullopt});
      return;
    }
    if (depth == 2 && open_.back().name == "joint" && (name == "parent" || name == "child")) {
      JointOutline& j = joints_.back();
      const auto link = attribute("link");
      if (!link || link->empty()) fail(line, "joint " + shown(j.name) + ": <" + name + "> names no link");
      (name == "parent" ? j.parent : j.child) = *link;
    }
  }

  const std::string& path_;
  const std::string& text_;
  const UrdfTextLimits& limits_;
  std::size_t at_ = 0;
  int line_ = 1;
  std::size_t elements_ = 0;
  bool seen_root_ = false;
  std::vector<Open> open_;
  std::map<std::string, int> links_;
  std::map<std::string, int> joint_lines_;
  std::vector<JointOutline> joints_;
};

// The links and joints as one tree: every joint between two links, one parent per link,
// one root, every link reached from it.
void checkTree(const Outline& outline) {
  const auto& links = outline.links();
  std::map<std::string, const JointOutline*> parent_joint;  // child link -> the joint above it
  std::map<std::string, std::vector<const JointOutline*>> below;
  for (const auto& j : outline.joints()) {
    if (!j.parent) outline.fail(j.line, "joint " + shown(j.name) + " has no <parent link=...>");
    if (!j.child) outline.fail(j.line, "joint " + shown(j.name) + " has no <child link=...>");
    if (!links.count(*j.parent)) outline.fail(j.line, "joint " + shown(j.name) + ": its parent link " + shown(*j.parent) + " is not declared");
    if (!links.count(*j.child)) outline.fail(j.line, "joint " + shown(j.name) + ": its child link " + shown(*j.child) + " is not declared");
    if (*j.parent == *j.child) outline.fail(j.line, "joint " + shown(j.name) + " joins link " + shown(*j.child) + " to itself");
    if (auto [it, fresh] = parent_joint.emplace(*j.child, &j); !fresh)
      outline.fail(j.line, "link " + shown(*j.child) + " has two parents: joint " + shown(j.name) + " and joint " +
                               shown(it->second->name) + " (line " + std::to_string(it->second->line) + ")");
    below[*j.parent].push_back(&j);
  }
  if (links.empty()) outline.fail(0, "the URDF has no link");
  std::vector<std::string> roots;
  for (const auto& [name, line] : links)
    if (!parent_joint.count(name)) roots.push_back(name);
  if (roots.size() > 1)
    outline.fail(links.at(roots[1]), "links " + shown(roots[0]) + " and " + shown(roots[1]) +
                                         " both have no parent joint: a URDF is one tree with one root link");
  std::set<std::string> reached;
  if (!roots.empty()) {
    std::vector<std::string> stack{roots[0]};
    while (!stack.empty()) {
      const std::string link = stack.back();
      stack.pop_back();
      reached.insert(link);
      if (auto it = below.find(link); it != below.end())
        for (const JointOutline* j : it->second) stack.push_back(*j->child);
    }
  }
  // A link not reached hangs from a cycle of joints (every link of a cycle has a parent):
  // walk up from it until a link repeats, and name a joint of that cycle.
  for (const auto& [name, line] : links) {
    if (reached.count(name)) continue;
    std::set<std::string> seen;
    std::string link = name;
    while (seen.insert(link).second) link = *parent_joint.at(link)->parent;
    const JointOutline* j = parent_joint.at(link);
    outline.fail(j->line, "joint " + shown(j->name) + " closes a cycle of joints through link " + shown(link) +
                              (roots.empty() ? " (no link is left as the root)" : " (detached from the root link " + shown(roots[0]) + ")"));
  }
}

// Keeps what the URDF parser reports, for the error, instead of letting it reach stderr.
class ParserMessages final : public console_bridge::OutputHandler {
 public:
  ParserMessages() { console_bridge::useOutputHandler(this); }
  ~ParserMessages() override { console_bridge::restorePreviousOutputHandler(); }
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) text_ += (text_.empty() ? "" : "; ") + text;
  }
  const std::string& text() const { return text_; }

 private:
  std::string text_;
};

}  // namespace

void checkUrdfText(const std::string& path, const std::string& text, const UrdfTextLimits& limits) {
  if (text.size() > limits.max_bytes)
    throw InputError(path, 0, "the URDF is " + std::to_string(text.size() >> 10) + " KiB, more than the " +
                                  std::to_string(limits.max_bytes >> 20) + " MiB a URDF may be");
  Outline outline(path, text, limits);
  outline.read();
  checkTree(outline);
}

std::shared_ptr<urdf::ModelInterface> parseUrdfModel(const std::string& text, std::string& problem) {
  ParserMessages messages;
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(text);
  } catch (const std::exception& e) {
    problem = e.what();
    return nullptr;
  }
  if (!model) problem = messages.text().empty() ? "the parser gave no reason" : messages.text();
  return model;
}

std::string urdfParserProblem(const std::string& text) {
  std::string problem;
  parseUrdfModel(text, problem);
  return problem;
}

}  // namespace vantage::core

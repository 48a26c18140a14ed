#pragma once
// Finds relation plugins, checks them, and keeps their libraries loaded while they run.

#include <boost/dll/shared_library.hpp>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "vantage/plugins.hpp"
#include "vantage/sdk/plugin.hpp"

namespace vantage::core {

// Checks the rules every descriptor must satisfy; returns what is wrong, or "" when valid.
std::string validateDescriptor(const sdk::RelationDescriptor& d);

struct RelationEntry {
  // The library the relation's code lives in; whoever holds an instance holds this too.
  // Declared first so that it is released after the factory, whose code it holds.
  std::shared_ptr<const void> keep_alive;
  sdk::RelationDescriptor descriptor;
  sdk::RelationFactory factory;
  std::string library;
};

// A directory to search; a required one that is missing is reported.
struct SearchDirectory {
  std::string path;
  bool required = true;
};

class PluginLoader {
 public:
  // Loads every plugin library found in @p directories, in order.
  void loadDirectories(const std::vector<SearchDirectory>& directories);
  // Loads one library.
  void loadLibrary(const std::string& path);
  // Registers a relation linked into the host itself (tests, static builds).
  void addStatic(sdk::RelationDescriptor descriptor, sdk::RelationFactory factory,
                 const std::string& origin = "(linked in)");

  const LoadReport& report() const { return report_; }
  const std::map<std::string, RelationEntry>& relations() const { return relations_; }

 private:
  void problem(const std::string& library, const std::string& relation, LoadFailure f,
               const std::string& reason);
  // Adds registered relations after validation; returns how many were accepted.
  void accept(sdk::RelationDescriptor descriptor, sdk::RelationFactory factory,
              const std::string& library, std::shared_ptr<const void> keep_alive);

  LoadReport report_;
  std::map<std::string, RelationEntry> relations_;
};

// The default search path: the deployment's paths, then VANTAGE_PLUGIN_PATH, then the
// directory next to the running program (<bin>/../lib/vantage/plugins), then the install dir.
std::vector<SearchDirectory> pluginSearchPath(const std::vector<std::string>& configured, bool with_defaults = true);

}  // namespace vantage::core

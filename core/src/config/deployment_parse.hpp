#pragma once
// The deployment keys, shared by deployment files and scenarios' `settings:`.

#include <string>

#include "vantage/deployment.hpp"
#include "config/yaml_support.hpp"

namespace vantage::core {

// Reads plugins, relations, builtin_rules and rules from @p node into @p d; relative plugin
// paths are resolved against @p base_dir.
void parseDeploymentKeys(const YamlReader& reader, const YAML::Node& node, const std::string& base_dir,
                         Deployment& d);

}  // namespace vantage::core

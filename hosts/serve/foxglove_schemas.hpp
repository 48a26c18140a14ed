#pragma once
// The JSON Schemas the server advertises, compiled in from hosts/serve/schemas/: Foxglove's
// (exported from the pinned @foxglove/schemas package) and vantage.v1's.

#include <string>

namespace vantage::serve {

/// The jsonschema of a Foxglove message ("SceneUpdate", "FrameTransforms").
const std::string& foxgloveSchema(const std::string& name);
/// A vantage.v1 schema by file name without `.json` ("facts-channel", "update"...).
const std::string& vantageSchema(const std::string& name);

}  // namespace vantage::serve

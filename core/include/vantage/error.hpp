#pragma once
/// @file error.hpp
/// @brief The engine's two exception types, one per kind of fault:
/// - InputError: a file is wrong (scenario, deployment, mesh, URDF, journal, plugin
///   library): it names the file and line (and the field, in its message);
/// - UsageError: a call of the embedding API is wrong (an unknown entity, relation or model,
///   a pose that is not finite, a joint the robot does not have): it names the argument or
///   update field, and nothing was changed. Hosts map it to their protocol's errors (the
///   live host answers `{"op": "error", "field": ..., "message": ...}`).
/// Anything else escaping the engine is a defect.

#include <stdexcept>
#include <string>

namespace vantage {

/// Bad input (scenario, deployment, mesh, plugin): `file:line: what is wrong`.
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, int line, const std::string& message)
      : std::runtime_error(format(file, line, message)), file_(std::move(file)), line_(line) {}
  /// The file at fault ("" when not from a file).
  const std::string& file() const { return file_; }
  /// 1-based line, or 0 when unknown.
  int line() const { return line_; }
  /// The perception field that named the file (`add[0].urdf`), "" when none did.
  const std::string& field() const { return field_; }
  /// Records the field that named the file, for hosts that answer with it.
  void setField(std::string field) { field_ = std::move(field); }

 private:
  static std::string format(const std::string& file, int line, const std::string& message) {
    if (file.empty()) return message;
    if (line <= 0) return file + ": " + message;
    return file + ":" + std::to_string(line) + ": " + message;
  }
  std::string file_;
  int line_;
  std::string field_;
};

/// A call of the embedding API the engine refuses: a perception update (an unknown entity, a
/// pose that is not finite, a joint the robot does not have) or a request (an unknown
/// relation or model, an empty query): `field: what is wrong`. Nothing was changed.
class UsageError : public std::invalid_argument {
 public:
  UsageError(std::string field, const std::string& message)
      : std::invalid_argument(field.empty() ? message : field + ": " + message),
        field_(std::move(field)),
        message_(message) {}
  /// The field at fault (`add[1].pose`), "" when the update as a whole is.
  const std::string& field() const { return field_; }
  /// What is wrong, without the field.
  const std::string& message() const { return message_; }

 private:
  std::string field_;
  std::string message_;
};

/// The name UsageError had when it covered perception updates alone.
using UpdateError = UsageError;

}  // namespace vantage

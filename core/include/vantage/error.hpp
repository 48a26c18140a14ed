#pragma once
/// @file error.hpp
/// @brief The engine's two exception types: bad input from a file (InputError names the file
/// and line) and a bad call of the embedding API (UpdateError names the field).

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

 private:
  static std::string format(const std::string& file, int line, const std::string& message) {
    if (file.empty()) return message;
    if (line <= 0) return file + ": " + message;
    return file + ":" + std::to_string(line) + ": " + message;
  }
  std::string file_;
  int line_;
};

/// A perception update or request the engine refuses (an unknown entity, a pose that is not
/// finite, a joint the robot does not have): `field: what is wrong`. Nothing was changed.
/// Hosts map it to their protocol's errors.
class UpdateError : public std::invalid_argument {
 public:
  UpdateError(std::string field, const std::string& message)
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

}  // namespace vantage

#pragma once
// Reading YAML with errors that name the file, the line and the field.

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "vantage/bounds.hpp"
#include "vantage/deployment.hpp"
#include "vantage/entities.hpp"
#include "vantage/error.hpp"
#include "vantage/sdk/types.hpp"

namespace vantage::core {

class YamlReader {
 public:
  explicit YamlReader(std::string file) : file_(std::move(file)) {}

  const std::string& file() const { return file_; }

  // Parses the whole file; a syntax error names its line.
  YAML::Node load() const {
    namespace fs = std::filesystem;
    std::error_code ec;
    const auto status = fs::status(file_, ec);
    if (status.type() == fs::file_type::not_found) throw InputError(file_, 0, "cannot open file: not found");
    if (fs::is_directory(status)) throw InputError(file_, 0, "is a directory, not a YAML file");
    // A FIFO or a device would block the reader or never end.
    if (!ec && !fs::is_regular_file(status)) throw InputError(file_, 0, "is not a regular file");
    if (const auto bytes = fs::file_size(file_, ec); !ec && bytes > kMaxFileBytes)
      throw InputError(file_, 0, "is " + std::to_string(bytes >> 20) + " MiB: a Vantage file is at most " +
                                     std::to_string(kMaxFileBytes >> 20) + " MiB");
    try {
      return YAML::LoadFile(file_);
    } catch (const YAML::BadFile&) {
      throw InputError(file_, 0, "cannot open file");
    } catch (const YAML::ParserException& e) {
      throw InputError(file_, e.mark.line + 1, "malformed YAML: " + e.msg);
    }
  }

  int line(const YAML::Node& n) const { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }
  SourceRef where(const YAML::Node& n) const { return {file_, line(n)}; }

  [[noreturn]] void fail(const YAML::Node& n, const std::string& field, const std::string& what) const {
    throw InputError(file_, line(n), field.empty() ? what : field + ": " + what);
  }

  void expectMap(const YAML::Node& n, const std::string& field) const {
    if (!n.IsMap()) fail(n, field, "expected a mapping");
  }
  void expectSequence(const YAML::Node& n, const std::string& field) const {
    if (!n.IsSequence()) fail(n, field, "expected a list");
  }

  // A mapping key; YAML also allows a list or a mapping as a key (`? [a, b]`), which no field is.
  std::string key(const YAML::Node& k, const std::string& field) const {
    if (!k.IsScalar()) fail(k, field, "a key must be a name, not a list or a mapping");
    return k.Scalar();
  }

  // Why @p path cannot be read as a file ("" when it can). The file system's own refusals
  // (a name too long, a permission) are answers here, not exceptions.
  static std::string fileProblem(const std::string& path, const std::string& kind = "file") {
    std::error_code ec;
    const auto st = std::filesystem::status(path, ec);
    if (st.type() == std::filesystem::file_type::not_found) return "file '" + path + "' not found";
    if (ec) return "file '" + path + "' cannot be opened: " + ec.message();
    if (std::filesystem::is_directory(st)) return "'" + path + "' is a directory, not a " + kind;
    return "";
  }

  // The largest scenario or deployment file read.
  static constexpr std::uintmax_t kMaxFileBytes = std::uintmax_t{64} << 20;

  // The top level of a Vantage file of @p kind: a mapping, at least one of whose keys is one
  // of @p allowed, before any of its content is quoted in an error (a file that is not a
  // Vantage file, named by mistake, may hold secrets); then every key must be allowed.
  void checkTopLevel(const YAML::Node& root, const std::string& kind, const std::vector<std::string>& allowed) const {
    if (!root.IsMap()) fail(root, "", "is not a " + kind + " (its top level is not a mapping of Vantage keys)");
    bool known = false;
    for (const auto& kv : root)
      for (const auto& a : allowed) known = known || (kv.first.IsScalar() && kv.first.Scalar() == a);
    if (!known) fail(root, "", "is not a " + kind + " (none of its top-level keys is a Vantage key)");
    checkKeys(root, "", allowed);
  }

  // Every key of @p n must be one of @p allowed.
  void checkKeys(const YAML::Node& n, const std::string& field, const std::vector<std::string>& allowed) const {
    expectMap(n, field);
    for (const auto& kv : n) {
      const std::string key = this->key(kv.first, field);
      bool ok = false;
      for (const auto& a : allowed) ok = ok || a == key;
      if (!ok) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(kv.first, field, "unknown key '" + key + "' (allowed: " + list + ")");
      }
    }
  }

  std::string str(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) fail(n, field, "expected a string");
    return n.Scalar();
  }

  double number(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) fail(n, field, "expected a number");
    double v = 0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(n, field, "expected a number, got '" + n.Scalar() + "'");
    }
    if (!std::isfinite(v)) fail(n, field, "'" + n.Scalar() + "' is not a finite number");
    return v;
  }

  double positive(const YAML::Node& n, const std::string& field) const {
    const double v = number(n, field);
    if (!(v > 0)) fail(n, field, "must be greater than 0");
    return v;
  }

  bool boolean(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) fail(n, field, "expected true or false");
    try {
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(n, field, "expected true or false, got '" + n.Scalar() + "'");
    }
  }

  sdk::Vec3 vec3(const YAML::Node& n, const std::string& field) const {
    if (!n.IsSequence() || n.size() != 3) fail(n, field, "expected a list of 3 numbers");
    return {number(n[0], field + "[0]"), number(n[1], field + "[1]"), number(n[2], field + "[2]")};
  }

  std::string identifier(const YAML::Node& n, const std::string& field) const {
    const std::string s = str(n, field);
    if (const std::string problem = bounds::id(s); !problem.empty()) fail(n, field, problem);
    return s;
  }

  // A size in metres, in the range every door accepts (vantage/bounds.hpp).
  double size(const YAML::Node& n, const std::string& field) const {
    const double v = number(n, field);
    if (const std::string problem = bounds::size(v); !problem.empty()) fail(n, field, problem);
    return v;
  }

  // `{xyz: [...], rpy: [...]}` (degrees, fixed-axis X-Y-Z) or `{xyz: [...], quat: [x,y,z,w]}`.
  sdk::Pose pose(const YAML::Node& n, const std::string& field) const {
    checkKeys(n, field, {"xyz", "rpy", "quat"});
    if (!n["xyz"]) fail(n, field, "missing 'xyz'");
    sdk::Pose p = sdk::Pose::Identity();
    p.translation() = vec3(n["xyz"], field + ".xyz");
    if (const std::string problem = bounds::position(p.translation()); !problem.empty())
      fail(n["xyz"], field + ".xyz", "the position " + problem);
    if (n["rpy"] && n["quat"]) fail(n, field, "give either 'rpy' or 'quat', not both");
    if (n["rpy"]) {
      const sdk::Vec3 rpy = vec3(n["rpy"], field + ".rpy") * (M_PI / 180.0);
      p.linear() = (Eigen::AngleAxisd(rpy.z(), sdk::Vec3::UnitZ()) * Eigen::AngleAxisd(rpy.y(), sdk::Vec3::UnitY()) *
                    Eigen::AngleAxisd(rpy.x(), sdk::Vec3::UnitX()))
                       .toRotationMatrix();
    } else if (n["quat"]) {
      const YAML::Node q = n["quat"];
      if (!q.IsSequence() || q.size() != 4) fail(q, field + ".quat", "expected a list of 4 numbers [x, y, z, w]");
      Eigen::Quaterniond quat(number(q[3], field + ".quat[3]"), number(q[0], field + ".quat[0]"),
                              number(q[1], field + ".quat[1]"), number(q[2], field + ".quat[2]"));
      if (quat.norm() < 1e-9) fail(q, field + ".quat", "a zero quaternion is not a rotation");
      p.linear() = quat.normalized().toRotationMatrix();
    }
    return p;
  }

 private:
  std::string file_;
};

}  // namespace vantage::core

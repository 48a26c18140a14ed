#pragma once
/// @file bounds.hpp
/// @brief What a perceived value may be: the one set of ranges every door checks (scenario
/// files, the live protocol, the C++ API) before any geometry library sees a value.
///
/// Each check returns "" when the value is accepted, or the reason it is not, phrased to
/// follow the name of the field ("height: must be ..."). Callers add the field and the
/// place (file and line, JSON path), so the same value gets the same words at every door.

#include <string>

#include "vantage/entities.hpp"

namespace vantage::bounds {

/// A human's body height, metres: the range of adult and child anthropometry with margin.
/// Outside it the body model (scaled by height) is no person, and extreme values abort
/// inside the ray-casting library.
inline constexpr double kMinHumanHeight = 0.5;
inline constexpr double kMaxHumanHeight = 2.5;
/// The largest size of a shape (a box side, a radius, a cylinder's height), metres: the
/// scene's width.
inline constexpr double kMaxSize = 2 * kSceneBoundMetres;
/// The longest entity id, in bytes.
inline constexpr std::size_t kMaxIdBytes = 128;

/// Every coordinate finite and within kSceneBoundMetres of the origin.
std::string position(const Vec3& p);
/// A rigid transform: finite, a rotation (orthonormal, determinant 1), its position in bounds.
std::string pose(const Pose& p);
/// A human's height in metres, in [kMinHumanHeight, kMaxHumanHeight].
std::string humanHeight(double metres);
/// A size in metres: finite, > 0 and at most kMaxSize.
std::string size(double metres);
/// A shape: its sizes, a mesh's scale, and an inline mesh's vertices (finite, scaled into
/// the scene's bounds) and triangles (indices below the vertex count).
std::string shape(const Shape& s);
/// An entity id: 1 to kMaxIdBytes letters, digits and `_`, not a word facts use as a value
/// (`true`, `false`) nor the world frame (`world`).
std::string id(const std::string& id);
/// The hand a human points with: `left` or `right`.
std::string humanHand(const std::string& hand);
/// A file path given in perception: not empty, no NUL byte, at most 4096 bytes.
std::string path(const std::string& path);
/// What is wrong with a part of a value: the part's field, relative to the value (`fov`),
/// and the reason; no reason when the value is accepted.
struct PartProblem {
  std::string field;
  std::string reason;
  explicit operator bool() const { return !reason.empty(); }
};

/// A camera: each field angle above 0 and below 180 degrees (a camera's image is a plane; a
/// wider sensor is several cameras), the field of attention within the field of view, its
/// offset a pose within bounds. Fields named as a camera spells them: `fov`, `foa`, `pose`.
PartProblem camera(const CameraSpec& camera);

}  // namespace vantage::bounds

#pragma once
/// @file plugin.hpp
/// @brief Exporting relations from a shared library: the registry, the ABI stamp and the
/// one export macro.
///
/// A library that provides one relation exports it with one line, at namespace scope in the
/// relation's own source file:
/// @code
/// VANTAGE_EXPORT_RELATION(vantage::plugins::IsOn)
/// @endcode
/// A library with several defines a registration function instead:
/// @code
/// void registerRelations(vantage::sdk::Registry& registry) { registry.add<IsOn>(); registry.add<IsIn>(); }
/// VANTAGE_EXPORT_RELATIONS(registerRelations)
/// @endcode
/// The loader first lists the library's symbols without running it, then checks the ABI
/// stamp, and only then calls the registration function.

#include <boost/config.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <type_traits>

#include "vantage/sdk/parameters.hpp"
#include "vantage/sdk/relation.hpp"
#include "vantage/sdk/version.hpp"

namespace vantage::sdk {

/// Builds a fresh relation instance.
using RelationFactory = std::function<std::unique_ptr<Relation>()>;

/// Receives the relations a library provides.
class Registry {
 public:
  virtual ~Registry() = default;
  /// Registers a relation by its descriptor and factory.
  virtual void add(RelationDescriptor descriptor, RelationFactory factory) = 0;

  /// Registers `T`, which must derive from Relation, be default-constructible and have a
  /// `static RelationDescriptor describe()` (and, for bound parameters, a static
  /// `parameters()`: see ParameterizedRelation).
  template <class T>
  void add() {
    static_assert(std::is_base_of_v<Relation, T>, "a relation must derive from vantage::sdk::Relation");
    static_assert(!std::is_abstract_v<T>, "a relation must override evaluate() (it is abstract)");
    static_assert(std::is_default_constructible_v<T>,
                  "a relation must be default-constructible: parameters come through configure()");
    add(sdk::describe<T>(), [] { return std::unique_ptr<Relation>(std::make_unique<T>()); });
  }
};

/// Bumped whenever a type crossing the plugin boundary changes layout or meaning.
inline constexpr std::uint32_t kAbiVersion = 6;
/// "VNTG": tells a Vantage stamp from an unrelated symbol of the same name.
inline constexpr std::uint32_t kAbiMagic = 0x564E5447u;

/// Plain data the loader reads before calling any plugin function.
struct AbiStamp {
  std::uint32_t magic;
  std::uint32_t abi_version;
  std::uint32_t sdk_version_major;
  std::uint32_t sdk_version_minor;
  std::uint32_t sizeof_descriptor;
  std::uint32_t sizeof_fact;
  std::uint32_t cxx_abi;  ///< compiler C++ ABI (`__GXX_ABI_VERSION`)
};

/// The stamp of the SDK this translation unit is compiled against.
constexpr AbiStamp currentAbiStamp() {
  return AbiStamp{kAbiMagic,
                  kAbiVersion,
                  kSdkVersionMajor,
                  kSdkVersionMinor,
                  static_cast<std::uint32_t>(sizeof(RelationDescriptor)),
                  static_cast<std::uint32_t>(sizeof(Fact)),
#ifdef __GXX_ABI_VERSION
                  static_cast<std::uint32_t>(__GXX_ABI_VERSION)
#else
                  0u
#endif
  };
}

/// Signature of the exported registration entry point.
using RegisterFunction = void(Registry&);

/// Names of the two exported symbols.
inline constexpr const char* kStampSymbol = "vantage_abi_stamp";
inline constexpr const char* kEntrySymbol = "vantage_register_relations";

}  // namespace vantage::sdk

/// Exports @p register_fn (a `void(vantage::sdk::Registry&)`) and the ABI stamp from a plugin
/// library. Use it once per library, at namespace scope. Needs no other definition.
#define VANTAGE_EXPORT_RELATIONS(register_fn)                                              \
  static_assert(std::is_invocable_v<decltype(register_fn), ::vantage::sdk::Registry&>,    \
                "VANTAGE_EXPORT_RELATIONS needs a function void(vantage::sdk::Registry&)"); \
  extern "C" BOOST_SYMBOL_EXPORT const ::vantage::sdk::AbiStamp vantage_abi_stamp =       \
      ::vantage::sdk::currentAbiStamp();                                                   \
  extern "C" BOOST_SYMBOL_EXPORT void vantage_register_relations(                          \
      ::vantage::sdk::Registry& registry) {                                                \
    register_fn(registry);                                                                 \
  }

/// Exports the one relation class @p relation_class (and the ABI stamp) from a plugin
/// library. Use it once per library, at namespace scope, in the class's source file.
#define VANTAGE_EXPORT_RELATION(relation_class)                                              \
  extern "C" BOOST_SYMBOL_EXPORT const ::vantage::sdk::AbiStamp vantage_abi_stamp =       \
      ::vantage::sdk::currentAbiStamp();                                                   \
  extern "C" BOOST_SYMBOL_EXPORT void vantage_register_relations(                          \
      ::vantage::sdk::Registry& registry) {                                                \
    registry.add<relation_class>();                                                        \
  }

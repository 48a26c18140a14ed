#pragma once
/// @file parameters.hpp
/// @brief Parameters declared once, with their defaults, and bound to the relation's members.
///
/// A relation lists its parameters in a static `parameters` function; the descriptor, the
/// deployment's checks and `configure()` all follow from that one list:
/// @code
/// class IsLocatedAt final : public sdk::ParameterizedRelation<IsLocatedAt> {
///  public:
///   static sdk::RelationDescriptor describe();  // everything but the parameters
///   static void parameters(sdk::ParameterBinder<IsLocatedAt>& p) {
///     p.choice("sectors", &IsLocatedAt::sectors_, 4, {{"4", 4}, {"8", 8}}, "sectors around the agent");
///     p.number("near_distance", &IsLocatedAt::near_distance_, 1.0, "near within this distance", "m", 0, 100);
///   }
///  private:
///   int sectors_{};             // set by configure(): the default is written once, above
///   double near_distance_{};
/// };
/// @endcode
/// A parameter that several relations must agree on (isOn's contact tolerance, which
/// isNextTo reads too) is declared once in the SDK with `shared = true` and bound with
/// `p.bind(spec, &X::member)`: the deployment sets it once, for every relation that reads it.

#include <algorithm>
#include <concepts>
#include <functional>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "vantage/sdk/relation.hpp"

namespace vantage::sdk {

/// Collects the parameter declarations of relation `R` and the members they are bound to.
template <class R>
class ParameterBinder {
 public:
  /// A real number bound to a `double` member, with its unit and allowed range.
  ParameterBinder& number(std::string name, double R::*member, double default_value, std::string doc,
                          std::string unit = "", double min = -std::numeric_limits<double>::infinity(),
                          double max = std::numeric_limits<double>::infinity()) {
    return declare({std::move(name), ParameterType::Number, default_value, std::move(doc), std::move(unit), min, max},
                   member);
  }
  /// A whole number bound to an integral member.
  template <class I>
  ParameterBinder& integer(std::string name, I R::*member, I default_value, std::string doc, double min, double max) {
    static_assert(std::is_integral_v<I> && !std::is_same_v<I, bool>, "integer() binds an integral member");
    return declare({std::move(name), ParameterType::Integer, static_cast<double>(default_value), std::move(doc), "",
                    min, max},
                   member);
  }
  /// A boolean bound to a `bool` member (`true` / `false` in configs).
  ParameterBinder& flag(std::string name, bool R::*member, bool default_value, std::string doc) {
    return declare({std::move(name), ParameterType::Boolean, default_value ? 1.0 : 0.0, std::move(doc), "", 0.0, 1.0},
                   member);
  }
  /// One of a few values, each written by its name in configs (`sectors: 4 | 8`, or
  /// `mode: fast | exact`), bound to an enumeration or integral member.
  template <class E>
  ParameterBinder& choice(std::string name, E R::*member, E default_value,
                          std::vector<std::pair<std::string, E>> options, std::string doc) {
    static_assert(std::is_enum_v<E> || std::is_integral_v<E>, "choice() binds an enumeration or integral member");
    ParameterSpec spec{std::move(name), ParameterType::Choice, static_cast<double>(default_value), std::move(doc), ""};
    spec.min = std::numeric_limits<double>::infinity();
    spec.max = -std::numeric_limits<double>::infinity();
    for (auto& [label, value] : options) {
      const double v = static_cast<double>(value);
      spec.choices.push_back({std::move(label), v});
      spec.min = std::min(spec.min, v);
      spec.max = std::max(spec.max, v);
    }
    return declare(std::move(spec), member);
  }
  /// A parameter declared elsewhere (by the SDK, or shared between relations: see
  /// ParameterSpec::shared), bound to @p member.
  template <class M>
  ParameterBinder& bind(ParameterSpec spec, M R::*member) {
    return declare(std::move(spec), member);
  }

  /// The declarations, in order: what the descriptor lists.
  const std::vector<ParameterSpec>& specs() const { return specs_; }
  /// Sets every bound member of @p relation from @p values.
  void apply(R& relation, const Parameters& values) const {
    for (const auto& set : setters_) set(relation, values);
  }

 private:
  template <class M>
  ParameterBinder& declare(ParameterSpec spec, M R::*member) {
    const std::string name = spec.name;
    specs_.push_back(std::move(spec));
    setters_.push_back([name, member](R& r, const Parameters& values) {
      const double v = values.number(name);
      if constexpr (std::is_same_v<M, bool>) r.*member = v != 0.0;
      else r.*member = static_cast<M>(v);
    });
    return *this;
  }

  std::vector<ParameterSpec> specs_;
  std::vector<std::function<void(R&, const Parameters&)>> setters_;
};

namespace detail {
template <class R>
concept HasDescribe = requires {
  { R::describe() } -> std::same_as<RelationDescriptor>;
};
template <class R>
concept HasParameters = requires(ParameterBinder<R>& b) { R::parameters(b); };
}  // namespace detail

/// Base of a relation whose parameters are bound to members by its static
/// `parameters(ParameterBinder<Derived>&)`: `configure()` sets them, then calls configured().
template <class Derived>
class ParameterizedRelation : public Relation {
 public:
  void configure(const Parameters& values) final {
    static_assert(detail::HasParameters<Derived>,
                  "a ParameterizedRelation<T> needs static void parameters(vantage::sdk::ParameterBinder<T>&)");
    ParameterBinder<Derived> binder;
    Derived::parameters(binder);
    binder.apply(static_cast<Derived&>(*this), values);
    configured();
  }

 protected:
  /// Called after the members are set: derive what depends on several of them, or throw
  /// (std::invalid_argument) to reject a combination the ranges cannot express.
  virtual void configured() {}
};

/// The whole descriptor of relation `R`: its describe(), with the parameters its
/// parameters() declares appended.
template <class R>
RelationDescriptor describe() {
  static_assert(detail::HasDescribe<R>,
                "a relation needs `static vantage::sdk::RelationDescriptor describe()` (name, version, arguments, "
                "dependencies, predicates)");
  RelationDescriptor d = R::describe();
  if constexpr (detail::HasParameters<R>) {
    static_assert(std::is_base_of_v<ParameterizedRelation<R>, R>,
                  "a relation with static parameters() must derive from vantage::sdk::ParameterizedRelation<itself>, "
                  "or its members are never set");
    ParameterBinder<R> binder;
    R::parameters(binder);
    for (const auto& spec : binder.specs()) d.parameters.push_back(spec);
  }
  return d;
}

}  // namespace vantage::sdk

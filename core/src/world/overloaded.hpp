#pragma once
// Overloaded{lambdas...}: one visitor for std::visit over the shape variant.

namespace vantage::core {

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

}  // namespace vantage::core

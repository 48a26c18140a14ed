// URDF loading: the tree, every joint and geometry checked, the kinematics built.
#include "fuzz_support.hpp"
#include "world/bodies.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = vantage::fuzz::inputFile("robot.urdf", data, size);
  return vantage::fuzz::expectOnlyInputErrors([&] {
    (void)vantage::core::RobotModel::load(path);
  });
}

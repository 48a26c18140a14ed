#pragma once
// What every fuzz target shares: the input written to a file (the parsers read files, as
// users give them), and the one rule they check: bad input is an InputError or a
// UsageError, nothing else. Any other exception escapes and libFuzzer reports it.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "vantage/error.hpp"

namespace vantage::fuzz {

// A folder of this process's own, made once.
inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("vantage-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

// Writes the input to scratch()/name and returns its path.
inline std::string inputFile(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const auto path = scratch() / name;
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data),
                                                                static_cast<std::streamsize>(size));
  return path.string();
}

// Runs @p read on the input; the project's input errors are the expected answers to bad
// input, anything else escapes to libFuzzer as a finding.
template <class Read>
int expectOnlyInputErrors(Read&& read) {
  try {
    read();
  } catch (const InputError&) {
  } catch (const UsageError&) {
  }
  return 0;
}

}  // namespace vantage::fuzz

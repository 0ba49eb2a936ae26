#pragma once
// The whole of a file as bytes (empty if it cannot be read), for tests that look into what a
// command or the window wrote.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace testfiles {

inline std::string readAll(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

}  // namespace testfiles

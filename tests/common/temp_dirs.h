#pragma once
// A fresh, empty folder per test process and name under the system temp folder:
// <temp>/<prefix><pid>_<name>. The pid keeps parallel ctest processes apart; the prefix
// keeps the suites of one executable apart.
#include <unistd.h>

#include <filesystem>
#include <string>

namespace testdirs {

inline std::filesystem::path fresh(const std::string& prefix, const std::string& name) {
  namespace fs = std::filesystem;
  fs::path d = fs::temp_directory_path() / (prefix + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace testdirs

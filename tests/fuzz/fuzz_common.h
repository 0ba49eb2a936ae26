#pragma once
// Shared by the libFuzzer targets: each target writes the fuzz input to a file with the
// extension its parser is chosen by, calls the PUBLIC reader and accepts only a clean
// surfwrap::Error. Any other exception (std::bad_alloc, std::out_of_range from a stray
// .at(), ...) breaks the "one clear typed error" contract, so it aborts and libFuzzer
// records the input as a crash, like the sanitizers do for memory errors.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <typeinfo>

#include "surfwrap/core/error.h"

namespace surfwrap::fuzz {

/// One scratch folder per fuzzing process (tmpfs when available: inputs are rewritten
/// thousands of times per second), removed at exit.
inline const std::filesystem::path& scratchDir() {
  static const std::filesystem::path dir = [] {
    std::filesystem::path base = std::filesystem::exists("/dev/shm") ? std::filesystem::path("/dev/shm")
                                                                      : std::filesystem::temp_directory_path();
    std::filesystem::path d = base / ("surfwrap-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(scratchDir(), ec);
    });
    return d;
  }();
  return dir;
}

/// Writes the input to scratchDir()/name and returns the path.
inline std::string writeInput(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const std::string path = (scratchDir() / name).string();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz harness: cannot write %s\n", path.c_str());
    std::abort();
  }
  return path;
}

/// Runs f; a surfwrap::Error is the expected way to reject bad input, anything else aborts.
template <class F> void expectCleanErrors(F&& f) {
  try {
    f();
  } catch (const surfwrap::Error&) {
    // The contract: bad input gives one typed error.
  } catch (const std::exception& e) {
    std::fprintf(stderr, "untyped exception escaped the reader: %s: %s\n", typeid(e).name(), e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "non-std exception escaped the reader\n");
    std::abort();
  }
}

}  // namespace surfwrap::fuzz

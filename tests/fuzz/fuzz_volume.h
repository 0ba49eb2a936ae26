#pragma once
// The volume fuzz targets differ only in the extension the input is saved under: this
// reads it through readVolume and, when it succeeds, touches every voxel so a Volume
// whose dims claim more memory than it holds shows up as an ASan error right here.
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "fuzz_common.h"
#include "surfwrap/io/volume_io.h"

namespace surfwrap::fuzz {

inline void checkVolume(const Volume& v) {
  if (v.empty()) {
    std::fprintf(stderr, "readVolume returned an empty volume without an error\n");
    std::abort();
  }
  if (v.nx() <= 0 || v.ny() <= 0 || v.nz() <= 0) {
    std::fprintf(stderr, "readVolume returned non-positive dims\n");
    std::abort();
  }
  if (!v.columnMask().empty() && v.columnMask().size() != std::size_t(v.nx() * v.ny())) {
    std::fprintf(stderr, "column mask size %zu != nx*ny\n", v.columnMask().size());
    std::abort();
  }
  (void)v.valueRange();  // reads every voxel
  const glm::dvec3 s = v.spacing();
  (void)s;
}

inline int fuzzVolume(const char* name, const std::uint8_t* data, std::size_t size) {
  const std::string path = writeInput(name, data, size);
  expectCleanErrors([&] { checkVolume(readVolume(path)); });
  return 0;
}

}  // namespace surfwrap::fuzz

#pragma once
// Mesh fuzz targets: readMesh by extension, then the mesh must be valid (every triangle
// index in range): a reader that returns dangling indices would crash the painter later.
#include <cstdio>
#include <cstdlib>

#include "fuzz_common.h"
#include "surfwrap/io/mesh_io.h"

namespace surfwrap::fuzz {

inline int fuzzMesh(const char* name, const std::uint8_t* data, std::size_t size) {
  const std::string path = writeInput(name, data, size);
  expectCleanErrors([&] {
    const TriMesh mesh = readMesh(path, glm::dmat4(1.0));
    for (const glm::uvec3& t : mesh.triangles)
      for (int c = 0; c < 3; ++c)
        if (t[c] >= mesh.positions.size()) {
          std::fprintf(stderr, "readMesh returned triangle index %u >= %zu vertices\n", t[c], mesh.positions.size());
          std::abort();
        }
  });
  return 0;
}

}  // namespace surfwrap::fuzz

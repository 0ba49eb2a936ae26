#pragma once
// Z-grid fuzz targets: XYZ / ZMAP+ read onto a small seismic grid (inline 100.., crossline
// 200.., 4 ms samples, oblique world transform so world-coordinate files take the
// inverse-matrix path too). A successful read must match the grid's columns and hold only
// NaN or finite k.
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "fuzz_common.h"
#include "surfwrap/io/zgrid_io.h"

namespace surfwrap::fuzz {

inline const Volume& zgridTarget() {
  static const Volume grid = [] {
    Volume v(Dims{8, 6, 20}, VoxelType::Float32);
    v.isSeismic = true;
    v.axes()[0] = AxisNumbering{100, 1, "Inline", ""};
    v.axes()[1] = AxisNumbering{200, 2, "Crossline", ""};
    v.axes()[2] = AxisNumbering{0, 4, "Time", "ms"};
    glm::dmat4 m(1.0);
    m[0] = glm::dvec4(25.0, 5.0, 0.0, 0.0);
    m[1] = glm::dvec4(-5.0, 25.0, 0.0, 0.0);
    m[2] = glm::dvec4(0.0, 0.0, 4.0, 0.0);
    m[3] = glm::dvec4(430000.0, 6470000.0, 0.0, 1.0);
    v.setIndexToWorld(m);
    return v;
  }();
  return grid;
}

inline void checkZGrid(const ZGrid& z) {
  const Volume& g = zgridTarget();
  if (z.nx() != g.nx() || z.ny() != g.ny() || z.size() != std::size_t(g.nx() * g.ny())) {
    std::fprintf(stderr, "Z-grid %lld x %lld does not match the target's columns\n", (long long)z.nx(), (long long)z.ny());
    std::abort();
  }
  for (float k : z.values())
    if (std::isinf(k)) {
      std::fprintf(stderr, "Z-grid holds an infinite k\n");
      std::abort();
    }
}

}  // namespace surfwrap::fuzz

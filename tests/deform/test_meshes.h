#pragma once
// Basis meshes for the deform tests: the exterior faces of a block of cells (like the
// painter's basis builder), vertices at cell corners, outward winding.
#include <cmath>
#include <functional>
#include <map>
#include <random>
#include <tuple>

#include <glm/glm.hpp>

#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/volume.h"

namespace surfwrap::test {

/// Cells (a,b,c) of side `cell` starting at `origin`, filled where filled(a,b,c) is true,
/// for 0 <= a < n.x etc. Cells touching only along an edge are not supported (tests avoid it).
inline TriMesh cellMesh(glm::ivec3 n, float cell, glm::vec3 origin, const std::function<bool(int, int, int)>& filled,
                        bool centreVertex = false) {
  TriMesh m;
  std::map<std::tuple<int, int, int>, std::uint32_t> ids;
  auto vertex = [&](glm::ivec3 c) {
    auto key = std::make_tuple(c.x, c.y, c.z);
    auto it = ids.find(key);
    if (it != ids.end()) return it->second;
    const auto id = std::uint32_t(m.positions.size());
    m.positions.push_back(origin + cell * glm::vec3(c));
    ids.emplace(key, id);
    return id;
  };
  auto in = [&](glm::ivec3 c) {
    return c.x >= 0 && c.y >= 0 && c.z >= 0 && c.x < n.x && c.y < n.y && c.z < n.z && filled(c.x, c.y, c.z);
  };
  for (int c = 0; c < n.z; ++c)
    for (int b = 0; b < n.y; ++b)
      for (int a = 0; a < n.x; ++a) {
        const glm::ivec3 p(a, b, c);
        if (!in(p)) continue;
        for (int axis = 0; axis < 3; ++axis)
          for (int s : {-1, 1}) {
            glm::ivec3 q = p;
            q[axis] += s;
            if (in(q)) continue;
            const int u = (axis + 1) % 3, w = (axis + 2) % 3;
            glm::ivec3 base = p;
            if (s > 0) base[axis] += 1;
            glm::ivec3 c0 = base, c1 = base, c2 = base, c3 = base;
            c1[u] += 1;
            c2[u] += 1, c2[w] += 1;
            c3[w] += 1;
            std::uint32_t v0 = vertex(c0), v1 = vertex(c1), v2 = vertex(c2), v3 = vertex(c3);
            if (s < 0) std::swap(v1, v3);  // cross(u, w) = +axis: reverse for the -axis face
            if (centreVertex) {
              const auto vc = std::uint32_t(m.positions.size());
              m.positions.push_back(0.25f * (m.positions[v0] + m.positions[v1] + m.positions[v2] + m.positions[v3]));
              m.triangles.push_back({v0, v1, vc});
              m.triangles.push_back({v1, v2, vc});
              m.triangles.push_back({v2, v3, vc});
              m.triangles.push_back({v3, v0, vc});
            } else {
              m.triangles.push_back({v0, v1, v2});
              m.triangles.push_back({v0, v2, v3});
            }
          }
      }
  return m;
}

/// Closed box surface from lo to lo + n*cell.
inline TriMesh boxMesh(glm::vec3 lo, glm::ivec3 n, float cell) {
  return cellMesh(n, cell, lo, [](int, int, int) { return true; });
}

/// Flat open sheet at height z over [x0, x0+nx*h] x [y0, y0+ny*h], normal toward -k.
inline TriMesh sheetMesh(float x0, float y0, float z, int nx, int ny, float h) {
  TriMesh m;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) m.positions.push_back({x0 + h * float(i), y0 + h * float(j), z});
  auto id = [&](int i, int j) { return std::uint32_t(i + (nx + 1) * j); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      // cross(+x, +y) = +z; reversed so the normal points up (toward smaller k).
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
      m.triangles.push_back({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
    }
  return m;
}

/// A torus basis (ring radius 20, tube 6, 320 x 80 vertices, jittered by up to 0.12 voxel with a
/// fixed seed) around a thinner target torus (tube 4, values 200 against 30) in a 56 x 56 x 20
/// volume. Contracting, the tube's quads' free diagonals become shorter than Prevent
/// Intersections' radius (1.1 x the basis' mean edge), and from about the ninth step on the guard
/// sends most vertices back in every step: the stall documented for contracting bases.
struct ContractingTorus {
  Volume volume;
  TriMesh basis;
  // nu x nv vertices around the ring and the tube (the default: 25,600), each coordinate
  // jittered by up to `jitter` voxels.
  explicit ContractingTorus(int nu = 320, int nv = 80, float jitter = 0.12f) : volume(Dims{56, 56, 20}, VoxelType::UInt8) {
    const float R = 20.0f, r = 6.0f;
    const glm::vec3 c(27.5f, 27.5f, 9.5f);
    for (std::int64_t k = 0; k < 20; ++k)
      for (std::int64_t j = 0; j < 56; ++j)
        for (std::int64_t i = 0; i < 56; ++i) {
          const double q = std::hypot(double(i) - c.x, double(j) - c.y) - R, z = double(k) - c.z;
          volume.setValue(i, j, k, q * q + z * z <= 16.0 ? 200.0 : 30.0);
        }
    for (int a = 0; a < nu; ++a)
      for (int b = 0; b < nv; ++b) {
        const double u = 2.0 * 3.14159265358979 * a / nu, w = 2.0 * 3.14159265358979 * b / nv;
        basis.positions.push_back(c + glm::vec3(float((R + r * std::cos(w)) * std::cos(u)),
                                                float((R + r * std::cos(w)) * std::sin(u)), float(r * std::sin(w))));
      }
    std::mt19937 rng(23);
    std::uniform_real_distribution<float> offset(-jitter, jitter);
    for (auto& p : basis.positions) p += glm::vec3(offset(rng), offset(rng), offset(rng));
    auto id = [&](int a, int b) { return std::uint32_t(((a + nu) % nu) * nv + (b + nv) % nv); };
    for (int a = 0; a < nu; ++a)
      for (int b = 0; b < nv; ++b) {
        basis.triangles.push_back({id(a, b), id(a + 1, b), id(a + 1, b + 1)});
        basis.triangles.push_back({id(a, b), id(a + 1, b + 1), id(a, b + 1)});
      }
  }
};

inline double distanceToSphere(const glm::vec3& p, glm::dvec3 c, double r) { return std::abs(glm::length(glm::dvec3(p) - c) - r); }

}  // namespace surfwrap::test

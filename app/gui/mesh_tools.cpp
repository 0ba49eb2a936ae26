#include "mesh_tools.h"

#include "surfwrap/core/voxelize.h"
#include "surfwrap/painter/zgrid_mesh.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace surfwrap::gui {

TriMesh makeBoxMesh(const glm::vec3& lo, const glm::vec3& hi, float spacing) {
  if (!(spacing > 0.0f)) throw ValueError("box mesh spacing must be positive");
  for (int a = 0; a < 3; ++a)
    if (!(hi[a] > lo[a])) throw ValueError("box mesh needs hi > lo on every axis");
  int n[3];
  for (int a = 0; a < 3; ++a) n[a] = std::max(1, int(std::lround((hi[a] - lo[a]) / spacing)));
  TriMesh mesh;
  std::unordered_map<std::int64_t, std::uint32_t> index;
  auto vertex = [&](int g0, int g1, int g2) {
    const std::int64_t key = g0 + std::int64_t(n[0] + 1) * (g1 + std::int64_t(n[1] + 1) * g2);
    auto [it, inserted] = index.try_emplace(key, std::uint32_t(mesh.positions.size()));
    if (inserted) {
      const int g[3] = {g0, g1, g2};
      glm::vec3 p;
      for (int a = 0; a < 3; ++a) p[a] = lo[a] + (hi[a] - lo[a]) * float(g[a]) / float(n[a]);
      mesh.positions.push_back(p);
    }
    return it->second;
  };
  for (int a = 0; a < 3; ++a) {
    const int u = (a + 1) % 3, v = (a + 2) % 3;  // cyclic, so u x v = +a
    for (int side = 0; side < 2; ++side) {
      for (int iu = 0; iu < n[u]; ++iu)
        for (int iv = 0; iv < n[v]; ++iv) {
          auto corner = [&](int du, int dv) {
            int g[3];
            g[a] = side ? n[a] : 0;
            g[u] = iu + du;
            g[v] = iv + dv;
            return vertex(g[0], g[1], g[2]);
          };
          std::uint32_t c00 = corner(0, 0), c10 = corner(1, 0), c11 = corner(1, 1), c01 = corner(0, 1);
          glm::uvec3 t1, t2;
          if ((iu + iv) % 2 == 0) {
            t1 = {c00, c10, c11};
            t2 = {c00, c11, c01};
          } else {
            t1 = {c00, c10, c01};
            t2 = {c10, c11, c01};
          }
          if (side == 0) {  // the low face looks along -a: flip the winding
            std::swap(t1[1], t1[2]);
            std::swap(t2[1], t2[2]);
          }
          mesh.triangles.push_back(t1);
          mesh.triangles.push_back(t2);
        }
    }
  }
  return mesh;
}

TriMesh volumeBoxBasis(const Volume& volume, float* spacingOut) {
  if (volume.empty()) throw ValueError("no target volume");
  const glm::vec3 lo(1.0f);
  const glm::vec3 hi(float(volume.nx() - 2), float(volume.ny() - 2), float(volume.nz() - 2));
  for (int a = 0; a < 3; ++a)
    if (!(hi[a] > lo[a])) throw ValueError("the volume is too thin for a box basis (needs 4 voxels per axis)");
  const float longest = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  const float spacing = std::max(1.0f, std::round(longest / 24.0f));
  if (spacingOut) *spacingOut = spacing;
  return makeBoxMesh(lo, hi, spacing);
}

TriMesh flatDrapeSurface(const Volume& volume, float k, int stride, bool raise) {
  if (volume.empty()) throw ValueError("no target volume");
  stride = std::max(1, stride);
  const std::int64_t cols = (volume.nx() - 1) / stride + 1, rows = (volume.ny() - 1) / stride + 1;
  ZGrid flat(cols, rows);
  for (std::int64_t r = 0; r < rows; ++r)
    for (std::int64_t c = 0; c < cols; ++c) flat.set(c, r, k);
  // The draping library's own Z-grid mesh, then spread its nodes `stride` columns apart.
  TriMesh mesh = gui::zgridToMesh(flat, raise);
  for (auto& p : mesh.positions) {
    p.x = float(std::min<std::int64_t>(std::int64_t(p.x) * stride, volume.nx() - 1));
    p.y = float(std::min<std::int64_t>(std::int64_t(p.y) * stride, volume.ny() - 1));
  }
  return mesh;
}

TriMesh zgridToMesh(const ZGrid& grid, bool raise) {
  // The CLI's convention (zgrid_mesh.h): normals face the drape direction, so the normal's
  // k sign picks Snap Down for a downward drape (thesis 3.6.2), as in `surfwrap drape`.
  ZGridMeshOptions o;
  o.raise = raise;
  return surfwrap::zgridToMesh(grid, o).mesh;
}

TriMesh drapingSurfaceFromMesh(const TriMesh& mesh, const Volume& volume, bool raise, std::string* what) {
  // Same steps as cmd_drape.cpp: a coarse surface from another package drapes at voxel
  // resolution, and only a single-Z surface has one start per column.
  MeshToZGridInfo info;
  const ZGrid z = surfwrap::meshToZGrid(mesh, volume.nx(), volume.ny(), {}, &info);
  if (info.multiValuedColumns)
    throw ValueError("the surface is not single-Z: it crosses " + std::to_string(info.multiValuedColumns) +
                     " columns more than once (draping needs one Z per inline/crossline position)");
  if (z.definedCount() == 0)
    throw ValueError(std::string("the surface covers no column of the target volume") +
                     (info.verticalTriangles == mesh.triangleCount() ? " (it has no horizontal extent)" : ""));
  TriMesh out = gui::zgridToMesh(z, raise);
  if (what)
    *what = "mesh of " + std::to_string(mesh.vertexCount()) + " vertices resampled to " +
            std::to_string(out.vertexCount()) + " columns";
  return out;
}

ZGrid meshToZGrid(const TriMesh& mesh, const Volume& volume) {
  return surfwrap::meshToZGrid(mesh, volume.nx(), volume.ny());
}

Volume voxelizeMesh(const TriMesh& mesh, const Volume& grid) {
  Volume labels = grid.sameGrid(VoxelType::UInt8);
  const Volume inside = voxelize(mesh, grid.dims());
  std::copy_n(inside.data<std::uint8_t>(), inside.voxelCount(), labels.data<std::uint8_t>());
  return labels;
}

namespace {
// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5).
glm::dvec3 closestOnTriangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const glm::dvec3 bp = p - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const glm::dvec3 cp = p - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}
}  // namespace

std::vector<float> meshDistance(const TriMesh& a, const glm::dmat4& aToWorld, const TriMesh& b,
                                const glm::dmat4& bToWorld) {
  std::vector<float> out(a.vertexCount(), 0.0f);
  if (b.triangles.empty() || a.positions.empty()) return out;
  std::vector<glm::dvec3> bw(b.positions.size());
  glm::dvec3 lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
  for (std::size_t i = 0; i < bw.size(); ++i) {
    bw[i] = glm::dvec3(bToWorld * glm::dvec4(glm::dvec3(b.positions[i]), 1.0));
    lo = glm::min(lo, bw[i]);
    hi = glm::max(hi, bw[i]);
  }
  // Uniform grid with about one triangle per cell on average.
  const glm::dvec3 ext = glm::max(hi - lo, glm::dvec3(1e-9));
  const double cell = std::max(std::cbrt(ext.x * ext.y * ext.z / double(b.triangleCount())),
                               std::max({ext.x, ext.y, ext.z}) / 256.0);
  const glm::ivec3 n = glm::max(glm::ivec3(glm::ceil(ext / cell)), glm::ivec3(1));
  auto cellOf = [&](const glm::dvec3& p) {
    return glm::clamp(glm::ivec3(glm::floor((p - lo) / cell)), glm::ivec3(0), n - 1);
  };
  std::vector<std::vector<std::uint32_t>> bins(std::size_t(n.x) * n.y * n.z);
  for (std::uint32_t t = 0; t < b.triangleCount(); ++t) {
    const auto& tri = b.triangles[t];
    glm::ivec3 c0 = cellOf(glm::min(glm::min(bw[tri[0]], bw[tri[1]]), bw[tri[2]]));
    glm::ivec3 c1 = cellOf(glm::max(glm::max(bw[tri[0]], bw[tri[1]]), bw[tri[2]]));
    for (int z = c0.z; z <= c1.z; ++z)
      for (int y = c0.y; y <= c1.y; ++y)
        for (int x = c0.x; x <= c1.x; ++x) bins[std::size_t(x + n.x * (y + n.y * z))].push_back(t);
  }
  const int maxRing = std::max({n.x, n.y, n.z});
  for (std::size_t v = 0; v < a.positions.size(); ++v) {
    const glm::dvec3 p(aToWorld * glm::dvec4(glm::dvec3(a.positions[v]), 1.0));
    const glm::ivec3 c = cellOf(p);
    // Distance from p to the grid box (points outside need a head start).
    const double outside = glm::length(glm::max(glm::max(lo - p, p - hi), glm::dvec3(0.0)));
    double best = std::numeric_limits<double>::max();
    for (int r = 0; r <= maxRing; ++r) {
      for (int z = std::max(0, c.z - r); z <= std::min(n.z - 1, c.z + r); ++z)
        for (int y = std::max(0, c.y - r); y <= std::min(n.y - 1, c.y + r); ++y)
          for (int x = std::max(0, c.x - r); x <= std::min(n.x - 1, c.x + r); ++x) {
            if (std::max({std::abs(x - c.x), std::abs(y - c.y), std::abs(z - c.z)}) != r) continue;  // shell only
            for (std::uint32_t t : bins[std::size_t(x + n.x * (y + n.y * z))]) {
              const auto& tri = b.triangles[t];
              const double d = glm::length(p - closestOnTriangle(p, bw[tri[0]], bw[tri[1]], bw[tri[2]]));
              best = std::min(best, d);
            }
          }
      // Everything beyond ring r is at least r*cell (+ the outside gap) away.
      if (best <= double(r) * cell + outside) break;
    }
    out[v] = float(best);
  }
  return out;
}

}  // namespace surfwrap::gui

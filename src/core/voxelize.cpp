#include "surfwrap/core/voxelize.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <tbb/parallel_for.h>

namespace surfwrap {

namespace {

// Sign of the 2D edge function of edge (a,b) at the column point p, with p perturbed to
// (p.x + e, p.y + e^2) when it lies exactly on the edge line (simulation of simplicity):
// every point is then strictly inside or outside each triangle, consistently for the two
// triangles sharing an edge, so each crossing is counted exactly once.
int edgeSign(double ax, double ay, double bx, double by, double px, double py) {
  const double e = (bx - ax) * (py - ay) - (by - ay) * (px - ax);
  if (e > 0) return 1;
  if (e < 0) return -1;
  const double dEps = -(by - ay);  // d/de of the edge function
  if (dEps > 0) return 1;
  if (dEps < 0) return -1;
  const double dEps2 = bx - ax;    // d/de^2
  return dEps2 > 0 ? 1 : dEps2 < 0 ? -1 : 0;
}

}  // namespace

Volume voxelize(const TriMesh& mesh, Dims dims, const VoxelizeOptions& options, Progress* progress) {
  if (mesh.empty()) throw ValueError("cannot voxelize an empty mesh");
  const MeshTopology topo = MeshTopology::build(mesh);
  if (!topo.closed())
    throw ValueError("cannot voxelize an open mesh (" + std::to_string(topo.borderEdgeCount) + " border edges)");
  Volume out(dims, VoxelType::UInt8);
  reportProgress(progress, 0.0, "voxelizing");
  const std::int64_t nx = dims.nx, ny = dims.ny, nz = dims.nz;

  // Bucket triangles by the j rows their projection covers, so each row is independent.
  std::vector<std::vector<std::uint32_t>> rows(static_cast<std::size_t>(ny));
  for (std::uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const float y0 = std::min({mesh.positions[tri.x].y, mesh.positions[tri.y].y, mesh.positions[tri.z].y});
    const float y1 = std::max({mesh.positions[tri.x].y, mesh.positions[tri.y].y, mesh.positions[tri.z].y});
    const std::int64_t j0 = std::max<std::int64_t>(0, std::int64_t(std::ceil(y0)));
    const std::int64_t j1 = std::min<std::int64_t>(ny - 1, std::int64_t(std::floor(y1)));
    for (std::int64_t j = j0; j <= j1; ++j) rows[std::size_t(j)].push_back(t);
  }

  std::uint8_t* data = out.data<std::uint8_t>();
  tbb::parallel_for(std::int64_t(0), ny, [&](std::int64_t j) {
    std::vector<std::vector<double>> hits(static_cast<std::size_t>(nx));
    const double py = double(j);
    for (auto t : rows[std::size_t(j)]) {
      const auto& tri = mesh.triangles[t];
      const glm::dvec3 a(mesh.positions[tri.x]), b(mesh.positions[tri.y]), c(mesh.positions[tri.z]);
      const double x0 = std::min({a.x, b.x, c.x}), x1 = std::max({a.x, b.x, c.x});
      const std::int64_t i0 = std::max<std::int64_t>(0, std::int64_t(std::ceil(x0)));
      const std::int64_t i1 = std::min<std::int64_t>(nx - 1, std::int64_t(std::floor(x1)));
      const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
      if (area == 0.0) continue;  // vertical triangle: no column crosses it (perturbed)
      for (std::int64_t i = i0; i <= i1; ++i) {
        const double px = double(i);
        const int s0 = edgeSign(a.x, a.y, b.x, b.y, px, py);
        const int s1 = edgeSign(b.x, b.y, c.x, c.y, px, py);
        const int s2 = edgeSign(c.x, c.y, a.x, a.y, px, py);
        if (!(s0 == s1 && s1 == s2 && s0 != 0)) continue;
        // Height of the plane at (px, py) by barycentric weights.
        const double w0 = ((b.x - px) * (c.y - py) - (b.y - py) * (c.x - px)) / area;
        const double w1 = ((c.x - px) * (a.y - py) - (c.y - py) * (a.x - px)) / area;
        const double w2 = 1.0 - w0 - w1;
        hits[std::size_t(i)].push_back(w0 * a.z + w1 * b.z + w2 * c.z);
      }
    }
    for (std::int64_t i = 0; i < nx; ++i) {
      auto& h = hits[std::size_t(i)];
      if (h.size() < 2) continue;
      std::sort(h.begin(), h.end());
      // Parity: between crossings 2m and 2m+1 the column is inside.
      for (std::size_t m = 0; m + 1 < h.size(); m += 2) {
        const std::int64_t k0 = std::max<std::int64_t>(0, std::int64_t(std::ceil(h[m])));
        const std::int64_t k1 = std::min<std::int64_t>(nz - 1, std::int64_t(std::ceil(h[m + 1])) - 1);
        for (std::int64_t k = k0; k <= k1; ++k) data[i + nx * (j + ny * k)] = options.label;
      }
    }
  });
  reportProgress(progress, 1.0, "voxelizing");
  return out;
}

}  // namespace surfwrap

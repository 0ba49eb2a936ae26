// Z-grid <-> open draping mesh (thesis 3.5.3, C.4.2).
#include "surfwrap/painter/zgrid_mesh.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "surfwrap/core/error.h"

namespace surfwrap {

ZGridMesh zgridToMesh(const ZGrid& zgrid, const ZGridMeshOptions& options) {
  if (zgrid.empty()) throw ValueError("empty Z-grid: nothing to drape");
  if (!std::isfinite(options.shiftK)) throw ValueError("static shift must be finite");
  const std::int64_t nx = zgrid.nx(), ny = zgrid.ny();
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> vertexOf(zgrid.size(), kNone);
  ZGridMesh out;
  const auto vertex = [&](std::int64_t i, std::int64_t j) {
    std::uint32_t& v = vertexOf[zgrid.index(i, j)];
    if (v == kNone) {
      v = std::uint32_t(out.mesh.positions.size());
      out.mesh.positions.emplace_back(float(i), float(j), float(double(zgrid.at(i, j)) + options.shiftK));
      out.column.push_back(std::uint32_t(zgrid.index(i, j)));
    }
    return v;
  };
  // CCW in (i, j) gives a +k (downward) normal; Raise Mesh reverses the winding.
  const auto tri = [&](std::int64_t ai, std::int64_t aj, std::int64_t bi, std::int64_t bj, std::int64_t ci,
                       std::int64_t cj) {
    const std::uint32_t a = vertex(ai, aj), b = vertex(bi, bj), c = vertex(ci, cj);
    out.mesh.triangles.push_back(options.raise ? glm::uvec3(a, c, b) : glm::uvec3(a, b, c));
  };
  for (std::int64_t j = 0; j + 1 < ny; ++j)
    for (std::int64_t i = 0; i + 1 < nx; ++i) {
      const bool d00 = zgrid.defined(i, j), d10 = zgrid.defined(i + 1, j), d01 = zgrid.defined(i, j + 1),
                 d11 = zgrid.defined(i + 1, j + 1);
      const int count = d00 + d10 + d01 + d11;
      if (count < 3) continue;
      if (count == 4) {  // the (i,j)-(i+1,j+1) diagonal everywhere: one consistent pattern
        tri(i, j, i + 1, j, i + 1, j + 1);
        tri(i, j, i + 1, j + 1, i, j + 1);
      } else if (!d00) {
        tri(i + 1, j, i + 1, j + 1, i, j + 1);
      } else if (!d10) {
        tri(i, j, i + 1, j + 1, i, j + 1);
      } else if (!d01) {
        tri(i, j, i + 1, j, i + 1, j + 1);
      } else {
        tri(i, j, i + 1, j, i, j + 1);
      }
    }
  if (out.mesh.triangles.empty())
    throw ValueError("the Z-grid has no three defined neighbouring columns: no surface to drape (" +
                     std::to_string(zgrid.definedCount()) +
                     " defined columns; sparse picks need Point Set Infill first)");
  out.isolatedColumns = zgrid.definedCount() - out.mesh.positions.size();
  return out;
}

int meshFacing(const TriMesh& mesh) {
  // Area-weighted: sum of the k components of the (unnormalised) face normals.
  double sum = 0.0;
  for (const auto& t : mesh.triangles) {
    const glm::dvec3 a(mesh.positions[t.x]), b(mesh.positions[t.y]), c(mesh.positions[t.z]);
    sum += glm::cross(b - a, c - a).z;
  }
  return sum > 0 ? 1 : sum < 0 ? -1 : 0;
}

void flipWinding(TriMesh& mesh) {
  for (auto& t : mesh.triangles) std::swap(t.y, t.z);
}

bool orientForDraping(TriMesh& basis, bool raise) {
  const int facing = meshFacing(basis);
  if (facing == 0) throw ValueError("the draping surface has no horizontal extent");
  if (facing == (raise ? -1 : 1)) return false;
  flipWinding(basis);
  return true;
}

ZGrid meshToZGrid(const TriMesh& mesh, std::int64_t nx, std::int64_t ny, const MeshToZGridOptions& options,
                  MeshToZGridInfo* infoOut) {
  ZGrid z(nx, ny);
  MeshToZGridInfo info;
  std::vector<float> other(z.size(), ZGrid::undefined());  // the opposite extreme, for the multi-value count
  for (const auto& t : mesh.triangles) {
    const glm::dvec3 a(mesh.positions[t.x]), b(mesh.positions[t.y]), c(mesh.positions[t.z]);
    const double area = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);  // 2x signed map-view area
    if (std::abs(area) < 1e-9) {
      ++info.verticalTriangles;
      continue;
    }
    // Column range, clamped in double before the integer cast (positions may be anything).
    const auto first = [](double v, std::int64_t n) {
      return std::int64_t(std::clamp(std::ceil(v - 1e-6), 0.0, double(n)));
    };
    const auto last = [](double v, std::int64_t n) {
      return std::int64_t(std::clamp(std::floor(v + 1e-6), -1.0, double(n - 1)));
    };
    if (!std::isfinite(area) || !std::isfinite(a.z + b.z + c.z)) continue;
    const std::int64_t i0 = first(std::min({a.x, b.x, c.x}), nx), i1 = last(std::max({a.x, b.x, c.x}), nx);
    const std::int64_t j0 = first(std::min({a.y, b.y, c.y}), ny), j1 = last(std::max({a.y, b.y, c.y}), ny);
    for (std::int64_t j = j0; j <= j1; ++j)
      for (std::int64_t i = i0; i <= i1; ++i) {
        const double px = double(i), py = double(j);
        // Barycentric weights; a small tolerance keeps columns on shared edges and vertices.
        const double wa = ((b.x - px) * (c.y - py) - (c.x - px) * (b.y - py)) / area;
        const double wb = ((c.x - px) * (a.y - py) - (a.x - px) * (c.y - py)) / area;
        const double wc = 1.0 - wa - wb;
        constexpr double eps = -1e-6;
        if (wa < eps || wb < eps || wc < eps) continue;
        const double kd = wa * a.z + wb * b.z + wc * c.z;
        if (!(std::abs(kd) <= 1e30)) continue;
        const float k = float(kd);
        const std::size_t n = z.index(i, j);
        float& best = z.values()[n];
        float& alt = other[n];
        if (std::isnan(best)) {
          best = alt = k;
          continue;
        }
        const bool better = options.deepest ? k > best : k < best;
        const bool worse = options.deepest ? k < alt : k > alt;
        if (better) best = k;
        if (worse) alt = k;
      }
  }
  for (std::size_t n = 0; n < z.size(); ++n) {
    if (std::isnan(z.values()[n])) continue;
    ++info.columnsHit;
    if (std::abs(double(z.values()[n]) - double(other[n])) > options.multiValueTolerance) ++info.multiValuedColumns;
  }
  if (infoOut) *infoOut = info;
  return z;
}

}  // namespace surfwrap

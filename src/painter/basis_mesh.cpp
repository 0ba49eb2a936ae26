// Basis mesh from painted cells (thesis 3.5, 3.5.1): exterior cell faces, vertex per cell
// corner, split where cells touch only along an edge or at a corner so the result is a closed
// 2-manifold, quads split along the diagonal that keeps valences near 6.
#include "surfwrap/painter/basis_mesh.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <string>
#include <type_traits>

namespace surfwrap::painter {
namespace {

// ---------------------------------------------------------------------------------------
// The link of a cell-corner lattice point P: the 8 cells around it are indexed by
// d = dx + 2*dy + 4*dz (cell = P - 1 + (dx,dy,dz)). The 12 possible faces through P are
// indexed f = A*4 + eB + 2*eC: the face perpendicular to axis A between cells with d_A = 0
// and 1, on the side eB / eC of P along the axes B = A+1, C = A+2 (mod 3). The 6 cell edges
// at P are indexed E*2 + s (axis E, s = 1 toward +E). Faces pair up at each edge; the pairs
// chain into cycles, one vertex copy per cycle (a single disc fan each).
// ---------------------------------------------------------------------------------------
struct LinkInfo {
  std::array<std::int8_t, 12> cycle{};  // cycle id of each present face, -1 if absent
  std::uint8_t cycles = 0;              // number of vertex copies at P
  std::uint8_t diagonal = 0;            // edges (bit E*2+s) shared by four faces
  std::uint8_t bad = 0;                 // diagonal edges whose two face pairs share a cycle here
};

int cellBitOfFace(int A, int eB, int eC, int dA) {
  const int B = (A + 1) % 3, C = (A + 2) % 3;
  return (dA << A) | (eB << B) | (eC << C);
}

LinkInfo computeLink(std::uint8_t config, std::uint8_t mergeMask) {
  LinkInfo info;
  auto painted = [&](int d) { return (config >> d) & 1; };
  bool present[12];
  int paintedCell[12], emptyCell[12];
  for (int A = 0; A < 3; ++A)
    for (int eC = 0; eC < 2; ++eC)
      for (int eB = 0; eB < 2; ++eB) {
        const int f = A * 4 + eB + 2 * eC;
        const int d0 = cellBitOfFace(A, eB, eC, 0), d1 = cellBitOfFace(A, eB, eC, 1);
        present[f] = painted(d0) != painted(d1);
        paintedCell[f] = painted(d0) ? d0 : d1;
        emptyCell[f] = painted(d0) ? d1 : d0;
      }
  int parent[12];
  for (int f = 0; f < 12; ++f) parent[f] = f;
  auto find = [&](int f) {
    while (parent[f] != f) f = parent[f] = parent[parent[f]];
    return f;
  };
  auto unite = [&](int a, int b) { parent[find(a)] = find(b); };
  int pairs[6][4];
  for (int E = 0; E < 3; ++E)
    for (int s = 0; s < 2; ++s) {
      int fs[4], n = 0;
      for (int A = 0; A < 3; ++A) {
        if (A == E) continue;
        const bool eIsB = (A + 1) % 3 == E;
        for (int other = 0; other < 2; ++other) {
          const int eB = eIsB ? s : other, eC = eIsB ? other : s;
          const int f = A * 4 + eB + 2 * eC;
          if (present[f]) fs[n++] = f;
        }
      }
      const int e = E * 2 + s;
      pairs[e][0] = -1;
      if (n == 2) {
        unite(fs[0], fs[1]);
      } else if (n == 4) {
        // Diagonal contact: by default the two painted cells are kept apart (each keeps its
        // own pair of faces); a merge bit pairs the faces around each empty cell instead.
        const bool merge = (mergeMask >> e) & 1;
        const int* key = merge ? emptyCell : paintedCell;
        int partner = -1;
        for (int k = 1; k < 4; ++k)
          if (key[fs[k]] == key[fs[0]]) partner = k;
        int rest[2], r = 0;
        for (int k = 1; k < 4; ++k)
          if (k != partner) rest[r++] = fs[k];
        pairs[e][0] = fs[0], pairs[e][1] = fs[partner], pairs[e][2] = rest[0], pairs[e][3] = rest[1];
        unite(pairs[e][0], pairs[e][1]);
        unite(pairs[e][2], pairs[e][3]);
        info.diagonal |= std::uint8_t(1u << e);
      }
    }
  std::int8_t label[12];
  for (int f = 0; f < 12; ++f) label[f] = -1;
  for (int f = 0; f < 12; ++f) {
    if (!present[f]) {
      info.cycle[std::size_t(f)] = -1;
      continue;
    }
    const int root = find(f);
    if (label[root] < 0) label[root] = std::int8_t(info.cycles++);
    info.cycle[std::size_t(f)] = label[root];
  }
  for (int e = 0; e < 6; ++e)
    if (((info.diagonal >> e) & 1) && find(pairs[e][0]) == find(pairs[e][2])) info.bad |= std::uint8_t(1u << e);
  return info;
}

// All 256 configurations x 64 merge masks; built once (16k tiny entries).
const LinkInfo& link(std::uint8_t config, std::uint8_t mergeMask) {
  static const std::vector<LinkInfo> table = [] {
    std::vector<LinkInfo> t(256 * 64);
    for (int c = 0; c < 256; ++c)
      for (int m = 0; m < 64; ++m) t[std::size_t(c * 64 + m)] = computeLink(std::uint8_t(c), std::uint8_t(m));
    return t;
  }();
  return table[std::size_t(config) * 64 + mergeMask];
}

// Open-addressing map from lattice point index to a dense point id.
class PointMap {
 public:
  explicit PointMap(std::size_t expected) {
    std::size_t cap = 16;
    while (cap < expected * 2) cap <<= 1;
    keys_.assign(cap, -1);
    vals_.resize(cap);
    mask_ = cap - 1;
  }
  // Returns {id, inserted}.
  std::pair<std::uint32_t, bool> insert(std::int64_t key, std::uint32_t nextId) {
    if ((size_ + 1) * 3 > keys_.size() * 2) grow();
    std::size_t h = hash(key) & mask_;
    while (true) {
      if (keys_[h] == key) return {vals_[h], false};
      if (keys_[h] < 0) {
        keys_[h] = key;
        vals_[h] = nextId;
        ++size_;
        return {nextId, true};
      }
      h = (h + 1) & mask_;
    }
  }
  std::uint32_t at(std::int64_t key) const {
    std::size_t h = hash(key) & mask_;
    while (keys_[h] != key) h = (h + 1) & mask_;
    return vals_[h];
  }

 private:
  // Nearly the identity: quads arrive block by block, so neighbouring corners stay in
  // neighbouring slots (cache friendly); the high bits are folded in against plane aliasing.
  static std::size_t hash(std::int64_t k) {
    const std::uint64_t x = std::uint64_t(k);
    return std::size_t(x ^ (x >> 21) ^ (x >> 42));
  }
  void grow() {
    std::vector<std::int64_t> oldK = std::move(keys_);
    std::vector<std::uint32_t> oldV = std::move(vals_);
    keys_.assign(oldK.size() * 2, -1);
    vals_.assign(oldK.size() * 2, 0);
    mask_ = keys_.size() - 1;
    size_ = 0;
    for (std::size_t i = 0; i < oldK.size(); ++i)
      if (oldK[i] >= 0) insert(oldK[i], oldV[i]);
  }
  std::vector<std::int64_t> keys_;
  std::vector<std::uint32_t> vals_;
  std::size_t mask_ = 0, size_ = 0;
};

struct Quad {
  std::int32_t a, b, c;  // the painted cell
  std::uint8_t dir;      // axis*2 + (1 if the outward normal is +axis)
};

constexpr std::uint64_t kX0 = 0x0101010101010101ull;  // x = 0 column of a block layer
constexpr std::uint64_t kX7 = 0x8080808080808080ull;  // x = 7 column

std::vector<Quad> exteriorFaces(const CellGrid& cells) {
  std::vector<Quad> quads;
  quads.reserve(std::size_t(std::pow(double(cells.count()), 2.0 / 3.0) * 8.0) + 64);  // ~ a ball's surface
  cells.forEachBlock([&](std::int64_t bx, std::int64_t by, std::int64_t bz, const CellGrid::Block& W) {
    const auto* xp = cells.block(bx + 1, by, bz);
    const auto* xm = cells.block(bx - 1, by, bz);
    const auto* yp = cells.block(bx, by + 1, bz);
    const auto* ym = cells.block(bx, by - 1, bz);
    const auto* zp = cells.block(bx, by, bz + 1);
    const auto* zm = cells.block(bx, by, bz - 1);
    for (int z = 0; z < 8; ++z) {
      const std::uint64_t w = W[std::size_t(z)];
      if (!w) continue;
      const std::size_t zi = std::size_t(z);
      std::uint64_t exposed[6];
      exposed[0] = w & ~(((w << 1) & ~kX0) | (xm ? ((*xm)[zi] & kX7) >> 7 : 0));  // -x
      exposed[1] = w & ~(((w >> 1) & ~kX7) | (xp ? ((*xp)[zi] & kX0) << 7 : 0));  // +x
      exposed[2] = w & ~((w << 8) | (ym ? (*ym)[zi] >> 56 : 0));                  // -y
      exposed[3] = w & ~((w >> 8) | (yp ? ((*yp)[zi] & 0xFFu) << 56 : 0));        // +y
      exposed[4] = w & ~(z > 0 ? W[zi - 1] : (zm ? (*zm)[7] : 0));                // -z
      exposed[5] = w & ~(z < 7 ? W[zi + 1] : (zp ? (*zp)[0] : 0));                // +z
      for (int d = 0; d < 6; ++d) {
        std::uint64_t e = exposed[d];
        while (e) {
          const int bit = std::countr_zero(e);
          e &= e - 1;
          quads.push_back(Quad{std::int32_t(bx * 8 + (bit & 7)), std::int32_t(by * 8 + (bit >> 3)),
                               std::int32_t(bz * 8 + z), std::uint8_t(d)});
        }
      }
    }
  });
  return quads;
}

}  // namespace

TriMesh buildBasisMesh(const CellGrid& cells, int cellSize, BasisMeshReport* report, Dims voxelDims,
                       Progress* progress) {
  const auto t0 = std::chrono::steady_clock::now();
  if (cellSize < 1) throw ValueError("cell size must be at least 1, got " + std::to_string(cellSize));
  if (cells.empty()) throw ValueError("nothing is painted: the basis mesh needs at least one painted cell");
  const Dims cd = cells.dims();
  if (voxelDims.nx <= 0) voxelDims = Dims{cd.nx * cellSize, cd.ny * cellSize, cd.nz * cellSize};
  reportProgress(progress, 0.0, "basis mesh: exterior faces");

  const std::vector<Quad> quads = exteriorFaces(cells);
  const std::int64_t lx = cd.nx + 1, ly = cd.ny + 1;
  auto latticeIndex = [&](std::int64_t x, std::int64_t y, std::int64_t z) { return x + lx * (y + ly * z); };

  // Corner k (0..3, counter-clockwise seen from outside) of a quad: lattice point and the
  // quad's face index in that point's link.
  auto corner = [&](const Quad& q, int k, std::int64_t p[3], int& linkFace) {
    const int A = q.dir >> 1, sgn = q.dir & 1, B = (A + 1) % 3, C = (A + 2) % 3;
    static constexpr int kOff[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    const int kk = sgn ? k : (3 - k) % 4;  // reversed order for -axis faces
    const std::int64_t cell[3] = {q.a, q.b, q.c};
    p[A] = cell[A] + sgn;
    p[B] = cell[B] + kOff[kk][0];
    p[C] = cell[C] + kOff[kk][1];
    // Seen from P the face extends toward +B when P is its low corner along B.
    linkFace = A * 4 + (kOff[kk][0] ? 0 : 1) + 2 * (kOff[kk][1] ? 0 : 1);
  };

  // Unique lattice points with their 8-cell configuration.
  struct Point {
    std::int32_t x, y, z;  // lattice coordinates (cells + 1 per axis fit in 32 bits)
    std::uint8_t config = 0, merge = 0;
    std::uint32_t base = 0;
  };
  std::vector<Point> points;
  points.reserve(quads.size() + 16);
  PointMap map(quads.size() + 16);
  // Point id and link face of every quad corner, so the hash map is probed once per corner.
  std::vector<std::array<std::uint32_t, 4>> cornerPoint(quads.size());
  std::vector<std::array<std::uint8_t, 4>> cornerFace(quads.size());
  for (std::size_t qi = 0; qi < quads.size(); ++qi)
    for (int k = 0; k < 4; ++k) {
      std::int64_t p[3];
      int lf;
      corner(quads[qi], k, p, lf);
      auto [id, inserted] = map.insert(latticeIndex(p[0], p[1], p[2]), std::uint32_t(points.size()));
      cornerPoint[qi][std::size_t(k)] = id;
      cornerFace[qi][std::size_t(k)] = std::uint8_t(lf);
      if (!inserted) continue;
      Point pt{std::int32_t(p[0]), std::int32_t(p[1]), std::int32_t(p[2])};
      for (int d = 0; d < 8; ++d)
        if (cells.get(p[0] - 1 + (d & 1), p[1] - 1 + ((d >> 1) & 1), p[2] - 1 + ((d >> 2) & 1)))
          pt.config |= std::uint8_t(1u << d);
      points.push_back(pt);
    }
  reportProgress(progress, 0.4, "basis mesh: manifold splitting");

  // Cell edges shared by four faces: the two face pairs must get different vertex copies at
  // one end at least, or they would be one edge with four triangles. Where the default
  // pairing merges them at both ends, pair the faces the other way round (merge) instead.
  struct DiagEdge {
    std::uint32_t p, q;
    int axis;
  };
  std::vector<DiagEdge> diag;
  for (std::uint32_t i = 0; i < points.size(); ++i) {
    const std::uint8_t dm = link(points[i].config, 0).diagonal;
    for (int E = 0; E < 3; ++E)
      if ((dm >> (E * 2 + 1)) & 1) {
        std::int64_t q[3] = {points[i].x, points[i].y, points[i].z};
        q[E] += 1;
        diag.push_back(DiagEdge{i, map.at(latticeIndex(q[0], q[1], q[2])), E});
      }
  }
  std::size_t unresolved = 0;
  for (int pass = 0; pass < 64; ++pass) {
    bool changed = false;
    unresolved = 0;
    for (const DiagEdge& e : diag) {
      Point& P = points[e.p];
      Point& Q = points[e.q];
      const int eP = e.axis * 2 + 1, eQ = e.axis * 2;
      const bool badP = (link(P.config, P.merge).bad >> eP) & 1;
      const bool badQ = (link(Q.config, Q.merge).bad >> eQ) & 1;
      if (badP && badQ) {
        P.merge ^= std::uint8_t(1u << eP);
        Q.merge ^= std::uint8_t(1u << eQ);
        changed = true;
        ++unresolved;
      }
    }
    if (!changed) break;
  }
  if (unresolved)
    throw ValueError("basis mesh: could not resolve " + std::to_string(unresolved) +
                     " non-manifold cell edges (please report this paint pattern)");

  // Vertex copies: one per cycle at each point, all at the point's position.
  TriMesh mesh;
  std::size_t splitVertices = 0, splitEdges = 0;
  auto cornerPos = [&](std::int64_t p, std::int64_t n) {
    return float(std::min<std::int64_t>(p * cellSize, n)) - 0.5f;
  };
  std::uint32_t nextVertex = 0;
  mesh.positions.reserve(points.size() + points.size() / 16);
  for (Point& pt : points) {
    const LinkInfo& li = link(pt.config, pt.merge);
    pt.base = nextVertex;
    nextVertex += li.cycles;
    splitVertices += li.cycles - 1u;
    splitEdges += std::size_t(std::popcount(unsigned(li.diagonal)));
    const glm::vec3 pos(cornerPos(pt.x, voxelDims.nx), cornerPos(pt.y, voxelDims.ny), cornerPos(pt.z, voxelDims.nz));
    for (int c = 0; c < li.cycles; ++c) mesh.positions.push_back(pos);
  }
  splitEdges /= 2;  // each split edge was counted at both ends
  reportProgress(progress, 0.6, "basis mesh: triangles");

  // Quads with vertex ids; valence starts as the number of quads at each vertex (= quad
  // edges at it on a closed manifold).
  std::vector<std::array<std::uint32_t, 4>>& qv = cornerPoint;  // reused: point ids -> vertex ids
  std::vector<std::uint16_t> valence(mesh.positions.size(), 0);
  for (std::size_t i = 0; i < quads.size(); ++i)
    for (int k = 0; k < 4; ++k) {
      const Point& pt = points[cornerPoint[i][std::size_t(k)]];
      const int cyc = link(pt.config, pt.merge).cycle[cornerFace[i][std::size_t(k)]];
      qv[i][std::size_t(k)] = pt.base + std::uint32_t(cyc);
      ++valence[qv[i][std::size_t(k)]];
    }
  // Greedy diagonal choice: the diagonal whose endpoints have the lower valence so far, so
  // the deformation (thesis 3.6, centring) sees near-uniform neighbourhoods.
  mesh.triangles.reserve(quads.size() * 2);
  for (std::size_t i = 0; i < quads.size(); ++i) {
    const auto& v = qv[i];
    const int a = valence[v[0]] + valence[v[2]], b = valence[v[1]] + valence[v[3]];
    const int ma = std::max(valence[v[0]], valence[v[2]]), mb = std::max(valence[v[1]], valence[v[3]]);
    const bool first = ma != mb ? ma < mb : a != b ? a < b : ((quads[i].a + quads[i].b + quads[i].c) & 1) == 0;
    if (first) {
      mesh.triangles.push_back({v[0], v[1], v[2]});
      mesh.triangles.push_back({v[0], v[2], v[3]});
      ++valence[v[0]], ++valence[v[2]];
    } else {
      mesh.triangles.push_back({v[0], v[1], v[3]});
      mesh.triangles.push_back({v[1], v[2], v[3]});
      ++valence[v[1]], ++valence[v[3]];
    }
  }
  reportProgress(progress, 1.0, "basis mesh: done");

  if (report) {
    report->paintedCells = cells.count();
    report->quads = quads.size();
    report->vertices = mesh.positions.size();
    report->triangles = mesh.triangles.size();
    report->splitVertices = splitVertices;
    report->splitEdges = splitEdges;
    report->valenceHistogram.assign(1, 0);
    for (auto val : valence) {
      if (val >= report->valenceHistogram.size()) report->valenceHistogram.resize(val + 1u, 0);
      ++report->valenceHistogram[val];
    }
    report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return mesh;
}

CellGrid cellsFromMask(const Volume& mask, int cellSize, Progress* progress) {
  if (mask.empty()) throw ValueError("the paint mask is empty (no voxels)");
  if (cellSize < 1) throw ValueError("cell size must be at least 1, got " + std::to_string(cellSize));
  CellGrid cells = CellGrid::forVolume(mask.dims(), cellSize);
  const Dims cd = cells.dims();
  const std::int64_t nx = mask.nx(), ny = mask.ny(), nz = mask.nz();
  // One bit per cell, rows along a, padded to whole bytes so byte bx is block column bx.
  const std::int64_t rowBytes = cells.blocksX();
  const std::int64_t rows = cd.ny * cd.nz;
  checkAllocation(std::uint64_t(rowBytes * rows), "the cell rows of the paint mask");
  std::vector<std::uint8_t> bits(std::size_t(rowBytes * rows), 0);
  reportProgress(progress, 0.0, "reading the paint mask");
  mask.visit([&](const auto* vox) {
    tbb::parallel_for(std::int64_t(0), cd.nz, [&](std::int64_t c) {
      for (std::int64_t k = c * cellSize; k < std::min(nz, (c + 1) * cellSize); ++k)
        for (std::int64_t j = 0; j < ny; ++j) {
          std::uint8_t* row = bits.data() + (j / cellSize + cd.ny * c) * rowBytes;
          const auto* line = vox + nx * (j + ny * k);
          using T = std::remove_cv_t<std::remove_reference_t<decltype(*line)>>;
          if constexpr (std::is_integral_v<T>) {
            T any = 0;  // fast skip of empty rows (vectorised OR)
            for (std::int64_t i = 0; i < nx; ++i) any |= line[i];
            if (!any) continue;
          }
          for (std::int64_t a = 0; a < cd.nx; ++a) {
            bool painted = false;
            const std::int64_t end = std::min(nx, (a + 1) * cellSize);
            for (std::int64_t i = a * cellSize; i < end; ++i) {
              const auto val = line[i];
              painted |= (val != 0) & (val == val);  // val == val: NaN is not paint
            }
            if (painted) row[a >> 3] |= std::uint8_t(1u << (a & 7));
          }
        }
    });
  });
  reportProgress(progress, 0.8, "building painted cells");
  for (std::int64_t bz = 0; bz < cells.blocksZ(); ++bz)
    for (std::int64_t by = 0; by < cells.blocksY(); ++by)
      for (std::int64_t bx = 0; bx < cells.blocksX(); ++bx) {
        CellGrid::Block blk{};
        bool any = false;
        for (int z = 0; z < 8; ++z) {
          const std::int64_t c = bz * 8 + z;
          if (c >= cd.nz) break;
          std::uint64_t w = 0;
          for (int y = 0; y < 8; ++y) {
            const std::int64_t b = by * 8 + y;
            if (b >= cd.ny) break;
            w |= std::uint64_t(bits[std::size_t((b + cd.ny * c) * rowBytes + bx)]) << (8 * y);
          }
          blk[std::size_t(z)] = w;
          any |= w != 0;
        }
        if (any) cells.applyBlock(bx, by, bz, blk, CellGrid::Block{});
      }
  return cells;
}

TriMesh basisMeshFromMask(const Volume& mask, int cellSize, BasisMeshReport* report, Progress* progress) {
  const CellGrid cells = cellsFromMask(mask, cellSize, progress);
  if (cells.empty()) throw ValueError("nothing is painted: the paint mask has no non-zero voxel");
  return buildBasisMesh(cells, cellSize, report, mask.dims(), progress);
}

}  // namespace surfwrap::painter

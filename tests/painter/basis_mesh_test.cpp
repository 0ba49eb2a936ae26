// Basis mesh from painted cells: closed, 2-manifold, outward, exact volume (thesis 3.5).
#include "surfwrap/painter/basis_mesh.h"

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <set>

#include "surfwrap/core/trimesh.h"

using namespace surfwrap;
using namespace surfwrap::painter;

namespace {

CellGrid gridOf(Dims d, const std::vector<std::array<int, 3>>& painted) {
  CellGrid g(d);
  for (auto p : painted) g.set(p[0], p[1], p[2], true);
  return g;
}

template <class F>
CellGrid gridWhere(Dims d, F&& f) {
  CellGrid g(d);
  for (std::int64_t c = 0; c < d.nz; ++c)
    for (std::int64_t b = 0; b < d.ny; ++b)
      for (std::int64_t a = 0; a < d.nx; ++a)
        if (f(a, b, c)) g.set(a, b, c, true);
  return g;
}

// Every undirected edge has exactly two triangles and every directed edge appears once
// (consistent winding); no non-manifold vertex; the mesh is closed.
void expectClosedManifold(const TriMesh& mesh) {
  ASSERT_NO_THROW(mesh.validate());
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> undirected, directed;
  for (const auto& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3];
      ++directed[{a, b}];
      ++undirected[{std::min(a, b), std::max(a, b)}];
    }
  int badUndirected = 0, badDirected = 0;
  for (const auto& [e, n] : undirected) badUndirected += n != 2;
  for (const auto& [e, n] : directed) badDirected += n != 1;
  EXPECT_EQ(badUndirected, 0) << "edges without exactly two triangles";
  EXPECT_EQ(badDirected, 0) << "inconsistent winding";
  const MeshStats s = computeMeshStats(mesh);
  EXPECT_EQ(s.borderEdges, 0u);
  EXPECT_EQ(s.nonManifoldEdges, 0u);
  EXPECT_EQ(s.nonManifoldVertices, 0u);
  const MeshTopology topo = MeshTopology::build(mesh);
  EXPECT_TRUE(topo.closed());
  EXPECT_EQ(topo.nonManifoldEdgeCount, 0u);
}

}  // namespace

TEST(BasisMesh, SingleCellIsAClosedCubeAtHalfVoxelCorners) {
  const CellGrid g = gridOf({3, 2, 2}, {{1, 0, 0}});
  BasisMeshReport rep;
  const TriMesh m = buildBasisMesh(g, 2, &rep);
  expectClosedManifold(m);
  const MeshStats s = computeMeshStats(m);
  EXPECT_EQ(s.vertices, 8u);
  EXPECT_EQ(s.triangles, 12u);
  EXPECT_EQ(s.eulerCharacteristic, 2);
  EXPECT_NEAR(s.signedVolume, 8.0, 1e-9);  // one cell x C^3, positive = outward
  // Cell 1 at C=2 covers voxels 2..3: faces at 1.5 and 3.5 (voxel centres at integers).
  EXPECT_DOUBLE_EQ(s.boundsMin.x, 1.5);
  EXPECT_DOUBLE_EQ(s.boundsMax.x, 3.5);
  EXPECT_DOUBLE_EQ(s.boundsMin.y, -0.5);
  EXPECT_DOUBLE_EQ(s.boundsMax.z, 1.5);
  EXPECT_EQ(rep.quads, 6u);
  EXPECT_EQ(rep.splitVertices, 0u);
}

TEST(BasisMesh, NormalsPointOutOfThePaint) {
  const CellGrid g = gridWhere(
      {6, 6, 6}, [](auto a, auto b, auto c) { return a >= 1 && a <= 4 && b >= 1 && b <= 4 && c >= 1 && c <= 4; });
  const TriMesh m = buildBasisMesh(g, 1);
  std::vector<glm::vec3> fn;
  faceNormals(m, m.positions, fn);
  const glm::vec3 centre(2.5f - 0.0f, 2.5f, 2.5f);
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const glm::vec3 c =
        (m.positions[m.triangles[t][0]] + m.positions[m.triangles[t][1]] + m.positions[m.triangles[t][2]]) / 3.0f;
    EXPECT_GT(glm::dot(fn[t], c - centre), 0.0f) << "triangle " << t << " faces inward";
  }
}

TEST(BasisMesh, VolumeEqualsCellsTimesCellSizeCubed) {
  std::mt19937 rng(7);
  for (int C : {1, 2, 3}) {
    const CellGrid g = gridWhere({9, 8, 7}, [&](auto a, auto b, auto c) {
      const double dx = a - 4.0, dy = b - 3.5, dz = c - 3.0;
      return dx * dx + dy * dy + dz * dz < 9.0;
    });
    const TriMesh m = buildBasisMesh(g, C);
    expectClosedManifold(m);
    EXPECT_NEAR(computeMeshStats(m).signedVolume, double(g.count()) * C * C * C, 1e-6) << "C=" << C;
  }
}

TEST(BasisMesh, PartialLastCellIsClampedToTheVolume) {
  // 10 voxels at C=4: cells cover 0-3, 4-7, 8-9; the last cell's far face is at 9.5.
  const CellGrid g = gridOf({3, 1, 1}, {{2, 0, 0}});
  const TriMesh m = buildBasisMesh(g, 4, nullptr, Dims{10, 4, 4});
  const MeshStats s = computeMeshStats(m);
  EXPECT_DOUBLE_EQ(s.boundsMin.x, 7.5);
  EXPECT_DOUBLE_EQ(s.boundsMax.x, 9.5);
  EXPECT_NEAR(s.signedVolume, 2.0 * 4 * 4, 1e-9);
}

TEST(BasisMesh, EulerCharacteristicOfBallTorusTwoBodiesAndInclusion) {
  const CellGrid ball = gridWhere({12, 12, 12}, [](auto a, auto b, auto c) {
    const double x = a - 5.5, y = b - 5.5, z = c - 5.5;
    return x * x + y * y + z * z < 20.0;
  });
  EXPECT_EQ(computeMeshStats(buildBasisMesh(ball, 1)).eulerCharacteristic, 2);

  const CellGrid torus = gridWhere({12, 12, 4}, [](auto a, auto b, auto c) {
    const double r = std::hypot(a - 5.5, b - 5.5);
    return c >= 1 && c <= 2 && r > 2.0 && r < 5.0;
  });
  const TriMesh tm = buildBasisMesh(torus, 1);
  expectClosedManifold(tm);
  EXPECT_EQ(computeMeshStats(tm).eulerCharacteristic, 0);

  const CellGrid two = gridWhere(
      {10, 4, 4}, [](auto a, auto b, auto c) { return b >= 1 && b <= 2 && c >= 1 && c <= 2 && (a <= 2 || a >= 6); });
  const MeshStats ts = computeMeshStats(buildBasisMesh(two, 2));
  EXPECT_EQ(ts.eulerCharacteristic, 4);
  EXPECT_EQ(ts.components, 2u);

  // A 5^3 block with a hollow 1^3 centre: outer surface + inward-facing inner surface.
  const CellGrid hollow = gridWhere({7, 7, 7}, [](auto a, auto b, auto c) {
    const bool inBlock = a >= 1 && a <= 5 && b >= 1 && b <= 5 && c >= 1 && c <= 5;
    return inBlock && !(a == 3 && b == 3 && c == 3);
  });
  const TriMesh hm = buildBasisMesh(hollow, 1);
  expectClosedManifold(hm);
  const MeshStats hs = computeMeshStats(hm);
  EXPECT_EQ(hs.eulerCharacteristic, 4);
  EXPECT_EQ(hs.components, 2u);
  EXPECT_NEAR(hs.signedVolume, 124.0, 1e-9);  // the inner surface subtracts the hole
}

TEST(BasisMesh, EdgeTouchingCellsGiveManifoldOutput) {
  const CellGrid g = gridOf({2, 2, 1}, {{0, 0, 0}, {1, 1, 0}});
  BasisMeshReport rep;
  const TriMesh m = buildBasisMesh(g, 1, &rep);
  expectClosedManifold(m);
  const MeshStats s = computeMeshStats(m);
  EXPECT_EQ(s.eulerCharacteristic, 4);  // two cubes that share an edge only
  EXPECT_EQ(s.vertices, 16u);
  EXPECT_EQ(rep.splitEdges, 1u);
  EXPECT_EQ(rep.splitVertices, 2u);
  EXPECT_NEAR(s.signedVolume, 2.0, 1e-9);
}

TEST(BasisMesh, CornerTouchingCellsGiveManifoldOutput) {
  const CellGrid g = gridOf({2, 2, 2}, {{0, 0, 0}, {1, 1, 1}});
  const TriMesh m = buildBasisMesh(g, 3);
  expectClosedManifold(m);
  const MeshStats s = computeMeshStats(m);
  EXPECT_EQ(s.eulerCharacteristic, 4);
  EXPECT_EQ(s.vertices, 16u);
  EXPECT_NEAR(s.signedVolume, 2.0 * 27, 1e-9);
}

TEST(BasisMesh, CheckerboardAndConnectedDiagonalsStayManifold) {
  // 2x2x2 checkerboard: every edge and the centre corner are contacts.
  const CellGrid checker = gridWhere({2, 2, 2}, [](auto a, auto b, auto c) { return (a + b + c) % 2 == 0; });
  expectClosedManifold(buildBasisMesh(checker, 1));
  // Two cells touching along an edge AND joined through a third layer: the contact edge
  // must still split even though the painted cells are one body.
  const CellGrid joined = gridOf({2, 2, 2}, {{0, 0, 1}, {1, 1, 1}, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}});
  const TriMesh jm = buildBasisMesh(joined, 1);
  expectClosedManifold(jm);
  EXPECT_NEAR(computeMeshStats(jm).signedVolume, 5.0, 1e-9);
}

TEST(BasisMesh, RandomPaintIsAlwaysClosedManifoldWithExactVolume) {
  for (std::uint32_t seed = 1; seed <= 12; ++seed) {
    std::mt19937 rng(seed);
    std::bernoulli_distribution paint(seed % 3 == 0 ? 0.3 : 0.5);
    const CellGrid g = gridWhere({11, 10, 9}, [&](auto, auto, auto) { return paint(rng); });
    const TriMesh m = buildBasisMesh(g, 2);
    SCOPED_TRACE("seed " + std::to_string(seed));
    expectClosedManifold(m);
    EXPECT_NEAR(computeMeshStats(m).signedVolume, double(g.count()) * 8, 1e-6);
  }
}

TEST(BasisMesh, ValenceStaysNearSix) {
  const CellGrid ball = gridWhere({40, 40, 40}, [](auto a, auto b, auto c) {
    const double x = a - 19.5, y = b - 19.5, z = c - 19.5;
    return x * x + y * y + z * z < 17.0 * 17.0;
  });
  BasisMeshReport rep;
  const TriMesh m = buildBasisMesh(ball, 1, &rep);
  const MeshStats s = computeMeshStats(m);
  ASSERT_EQ(s.valenceHistogram, rep.valenceHistogram);
  std::size_t near6 = 0, extreme = 0;
  for (std::size_t v = 0; v < rep.valenceHistogram.size(); ++v) {
    if (v >= 5 && v <= 7) near6 += rep.valenceHistogram[v];
    if (v < 4 || v > 8) extreme += rep.valenceHistogram[v];
  }
  EXPECT_GT(double(near6) / double(s.vertices), 0.85);
  EXPECT_LT(double(extreme) / double(s.vertices), 0.01);
}

TEST(BasisMesh, FromMaskIsConservative) {
  Volume mask(Dims{8, 6, 5}, VoxelType::UInt8);
  mask.setValue(3, 0, 0, 1.0);    // one voxel in cell (1,0,0) at C=2
  mask.setValue(7, 5, 4, 255.0);  // the far corner: partial cell along z (5 voxels)
  BasisMeshReport rep;
  const TriMesh m = basisMeshFromMask(mask, 2, &rep);
  expectClosedManifold(m);
  EXPECT_EQ(rep.paintedCells, 2);
  const MeshStats s = computeMeshStats(m);
  EXPECT_NEAR(s.signedVolume, 8.0 + 2 * 2 * 1, 1e-9);
  EXPECT_DOUBLE_EQ(s.boundsMax.z, 4.5);
  EXPECT_DOUBLE_EQ(s.boundsMin.x, 1.5);
}

TEST(BasisMesh, FloatMaskIgnoresNaNAndZero) {
  Volume mask(Dims{4, 4, 4}, VoxelType::Float32);
  mask.setValue(1, 1, 1, std::nan(""));
  EXPECT_THROW(basisMeshFromMask(mask, 1), ValueError);
  mask.setValue(2, 2, 2, -0.25);
  const TriMesh m = basisMeshFromMask(mask, 1);
  EXPECT_NEAR(computeMeshStats(m).signedVolume, 1.0, 1e-9);
}

TEST(BasisMesh, EmptyPaintAndBadCellSizeAreRefused) {
  Volume mask(Dims{4, 4, 4}, VoxelType::UInt8);
  try {
    basisMeshFromMask(mask, 2);
    FAIL() << "expected ValueError";
  } catch (const ValueError& e) {
    EXPECT_NE(std::string(e.what()).find("nothing is painted"), std::string::npos);
  }
  mask.setValue(0, 0, 0, 1);
  EXPECT_THROW(basisMeshFromMask(mask, 0), ValueError);
  EXPECT_THROW(buildBasisMesh(CellGrid({2, 2, 2}), 1), ValueError);
  EXPECT_THROW(basisMeshFromMask(Volume(), 1), ValueError);
}

TEST(CellGrid, SetGetCountAndSparseMemory) {
  CellGrid g({1000, 1000, 1000});
  EXPECT_LT(g.memoryBytes(), 10u * 1024 * 1024);  // an empty 1000^3 grid costs only its table
  g.set(999, 999, 999, true);
  g.set(0, 0, 0, true);
  g.set(0, 0, 0, true);
  EXPECT_EQ(g.count(), 2);
  EXPECT_TRUE(g.get(999, 999, 999));
  EXPECT_FALSE(g.get(998, 999, 999));
  EXPECT_FALSE(g.get(-1, 0, 0));
  EXPECT_THROW(g.set(1000, 0, 0, true), ValueError);
  const CellBox b = g.bounds();
  EXPECT_EQ(b.lo[0], 0);
  EXPECT_EQ(b.hi[2], 999);
  g.set(0, 0, 0, false);
  EXPECT_EQ(g.count(), 1);
  EXPECT_THROW(CellGrid({0, 1, 1}), ValueError);
}

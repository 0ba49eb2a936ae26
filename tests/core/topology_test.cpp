// The core model's building blocks other layers rely on: CSR neighbour lists and mesh
// statistics (thesis 3.5), survey numbering with fractional steps, the volume's world
// transform and column mask, and progress/cancel with its null default.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include "surfwrap/core/classification.h"
#include "surfwrap/core/error.h"
#include "surfwrap/core/progress.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/volume.h"

using namespace surfwrap;

namespace {

// A 3x3 grid of vertices (2x2 quads, 8 triangles), normals +z: an open disc.
TriMesh gridPatch() {
  TriMesh m;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) m.positions.emplace_back(float(i), float(j), 0.0f);
  auto id = [](int i, int j) { return std::uint32_t(i + 3 * j); };
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

// Octahedron: closed, every vertex of valence 4.
TriMesh octahedron() {
  TriMesh m;
  m.positions = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  m.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  return m;
}

std::set<std::uint32_t> asSet(std::span<const std::uint32_t> r) { return {r.begin(), r.end()}; }

}  // namespace

TEST(MeshTopology, OneRingsAreAscendingUniqueAndSymmetric) {
  const TriMesh m = gridPatch();
  const MeshTopology t = MeshTopology::build(m);
  ASSERT_EQ(t.vertexNeighbours.rows(), 9u);
  // The (i,j)-(i+1,j+1) diagonals give the centre vertex (4) six neighbours: corners 2 and
  // 6 are not connected to it.
  EXPECT_EQ(asSet(t.vertexNeighbours.row(4)), (std::set<std::uint32_t>{0, 1, 3, 5, 7, 8}));
  EXPECT_EQ(asSet(t.vertexNeighbours.row(0)), (std::set<std::uint32_t>{1, 3, 4}));
  EXPECT_EQ(asSet(t.vertexNeighbours.row(2)), (std::set<std::uint32_t>{1, 5}));
  for (std::size_t v = 0; v < 9; ++v) {
    const auto r = t.vertexNeighbours.row(v);
    EXPECT_TRUE(std::is_sorted(r.begin(), r.end()));
    EXPECT_EQ(std::adjacent_find(r.begin(), r.end()), r.end()) << "each neighbour once";
    for (std::uint32_t w : r) {
      const auto back = t.vertexNeighbours.row(w);
      EXPECT_TRUE(std::binary_search(back.begin(), back.end(), std::uint32_t(v))) << v << "-" << w;
    }
  }
  EXPECT_EQ(t.vertexTriangles.row(4).size(), 6u);
  EXPECT_EQ(t.vertexTriangles.row(2).size(), 1u);
  // 16 edges: 12 on the lattice lines + 4 diagonals; 8 on the border.
  EXPECT_EQ(t.edgeCount, 16u);
  EXPECT_EQ(t.borderEdgeCount, 8u);
  EXPECT_FALSE(t.closed());
  for (std::size_t v = 0; v < 9; ++v) EXPECT_EQ(t.isBorder[v] != 0, v != 4) << v;
  // Border neighbours walk the border: corner 0 has 1 and 3, edge midpoint 1 has 0 and 2.
  EXPECT_EQ(asSet(t.borderNeighbours.row(0)), (std::set<std::uint32_t>{1, 3}));
  EXPECT_EQ(asSet(t.borderNeighbours.row(1)), (std::set<std::uint32_t>{0, 2}));
  EXPECT_TRUE(t.borderNeighbours.row(4).empty());
}

TEST(MeshTopology, ClosedMeshHasNoBorderAndEdgesFromEuler) {
  const TriMesh m = octahedron();
  const MeshTopology t = MeshTopology::build(m);
  EXPECT_TRUE(t.closed());
  EXPECT_EQ(t.edgeCount, 12u);
  for (std::size_t v = 0; v < 6; ++v) EXPECT_EQ(t.vertexNeighbours.row(v).size(), 4u);
  const MeshStats s = computeMeshStats(m);
  EXPECT_EQ(s.eulerCharacteristic, 2);
  EXPECT_EQ(s.components, 1u);
  EXPECT_EQ(s.valenceHistogram.size() > 4 ? s.valenceHistogram[4] : 0u, 6u);
  EXPECT_NEAR(s.signedVolume, 4.0 / 3.0, 1e-9) << "octahedron |x|+|y|+|z| <= 1";
  EXPECT_NEAR(s.meanEdgeLength, std::sqrt(2.0), 1e-6);
}

TEST(MeshTopology, NonManifoldEdgeAndSeparateComponentsAreCounted) {
  // Three triangles on one edge (0,1): a "book" with three pages.
  TriMesh book;
  book.positions = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}};
  book.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  const MeshTopology t = MeshTopology::build(book);
  EXPECT_EQ(t.nonManifoldEdgeCount, 1u);
  EXPECT_EQ(computeMeshStats(book).nonManifoldEdges, 1u);

  TriMesh two = octahedron();
  const std::uint32_t n = std::uint32_t(two.positions.size());
  for (const auto& p : octahedron().positions) two.positions.push_back(p + glm::vec3(5, 0, 0));
  for (const auto& tri : octahedron().triangles) two.triangles.push_back(tri + glm::uvec3(n));
  const MeshStats s = computeMeshStats(two);
  EXPECT_EQ(s.components, 2u);
  EXPECT_EQ(s.eulerCharacteristic, 4);
  EXPECT_NEAR(s.signedVolume, 8.0 / 3.0, 1e-9);
}

TEST(MeshNormals, MeanNormalLengthMeasuresFlatness) {
  // thesis eq. 3.6: on a flat patch the mean of the unit face normals has length 1; at the
  // apex of the octahedron (four faces at 109 degrees) it is shorter.
  const TriMesh flat = gridPatch();
  const MeshTopology tf = MeshTopology::build(flat);
  std::vector<glm::vec3> fn, mean;
  faceNormals(flat, flat.positions, fn);
  meanFaceNormals(tf, fn, mean);
  for (const auto& n : mean) {
    EXPECT_NEAR(glm::length(n), 1.0f, 1e-6f);
    EXPECT_NEAR(n.z, 1.0f, 1e-6f) << "counter-clockwise from +z = normal +z";
  }
  const TriMesh oct = octahedron();
  const MeshTopology to = MeshTopology::build(oct);
  faceNormals(oct, oct.positions, fn);
  meanFaceNormals(to, fn, mean);
  EXPECT_NEAR(glm::length(mean[4]), 1.0 / std::sqrt(3.0), 1e-6);
  const auto unit = vertexNormals(oct, to);
  EXPECT_NEAR(unit[4].z, 1.0f, 1e-6f) << "outward at the top apex";
  EXPECT_NEAR(unit[5].z, -1.0f, 1e-6f);
  // A degenerate (zero-area) triangle has a zero normal, not NaN.
  TriMesh sliver;
  sliver.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  sliver.triangles = {{0, 1, 2}};
  faceNormals(sliver, sliver.positions, fn);
  EXPECT_EQ(fn[0], glm::vec3(0.0f));
}

TEST(TriMesh, ValidateRefusesBadIndices) {
  TriMesh m = octahedron();
  EXPECT_NO_THROW(m.validate());
  m.triangles.push_back({0, 1, 6});
  EXPECT_THROW(m.validate(), ValueError);
  m.triangles.back() = {2, 2, 3};
  EXPECT_THROW(m.validate(), ValueError);
}

TEST(AxisNumbering, FractionalAndDescendingSurveyNumbers) {
  // A time axis starting at 1204.5 ms sampled every 2.5 ms; a crossline axis numbered
  // downward (step -2): both round-trip exactly through index space.
  AxisNumbering time{1204.5, 2.5, "Time", "ms"};
  EXPECT_DOUBLE_EQ(time.toSurvey(0), 1204.5);
  EXPECT_DOUBLE_EQ(time.toSurvey(3.5), 1213.25);
  EXPECT_DOUBLE_EQ(time.toIndex(1213.25), 3.5);
  AxisNumbering xl{2001, -2, "Crossline", ""};
  EXPECT_DOUBLE_EQ(xl.toSurvey(10), 1981);
  EXPECT_DOUBLE_EQ(xl.toIndex(1981), 10);
  for (double i : {0.0, 0.25, 7.0, 99.75}) {
    EXPECT_DOUBLE_EQ(time.toIndex(time.toSurvey(i)), i);
    EXPECT_DOUBLE_EQ(xl.toIndex(xl.toSurvey(i)), i);
  }
}

TEST(Volume, WorldTransformSpacingAndColumnMask) {
  Volume v({5, 4, 3}, VoxelType::Int16);
  glm::dmat4 m(1.0);
  m[0][0] = 12.5;  // inline spacing 12.5 m
  m[1][1] = 25.0;
  m[2][2] = 4.0;   // 4 ms
  m[3] = glm::dvec4(1000.0, 2000.0, 0.0, 1.0);
  v.setIndexToWorld(m);
  EXPECT_EQ(v.toWorld({2, 1, 0.5}), glm::dvec3(1025.0, 2025.0, 2.0));
  EXPECT_EQ(v.spacing(), glm::dvec3(12.5, 25.0, 4.0));
  // Masked (dead) columns are background whatever their values.
  EXPECT_TRUE(v.columnValid(3, 2));
  v.columnMask().assign(std::size_t(5 * 4), 1);
  v.columnMask()[std::size_t(3 + 5 * 2)] = 0;
  EXPECT_FALSE(v.columnValid(3, 2));
  for (std::int64_t k = 0; k < 3; ++k) v.setValue(3, 2, k, 100.0), v.setValue(0, 0, k, 100.0);
  const Volume labels = classify(v, Classifier({50, 150}));
  EXPECT_EQ(countTargets(labels), 3) << "only the live column's voxels are targets";
  // Copies share voxels; clone() does not.
  Volume shared = v;
  Volume deep = v.clone();
  v.setValue(1, 1, 1, 7.0);
  EXPECT_EQ(shared.value(1, 1, 1), 7.0);
  EXPECT_EQ(deep.value(1, 1, 1), 0.0);
}

TEST(Progress, NullProgressIsSilentAndCancelThrows) {
  EXPECT_NO_THROW(reportProgress(nullptr, 0.5, "anything"));
  struct Recorder : Progress {
    std::vector<double> seen;
    void report(double f, std::string_view) override { seen.push_back(f); }
  } rec;
  reportProgress(&rec, 0.25, "a");
  reportProgress(&rec, 0.75, "b");
  EXPECT_EQ(rec.seen, (std::vector<double>{0.25, 0.75}));
  CancellableProgress c;
  EXPECT_NO_THROW(reportProgress(&c, 0.1, "x"));
  c.cancel();
  EXPECT_THROW(reportProgress(&c, 0.2, "x"), CancelledError);
  // A long operation stops at its next progress check once cancelled.
  Volume big({64, 64, 64}, VoxelType::UInt8);
  EXPECT_THROW(classify(big, Classifier({1, 2}), &c), CancelledError);
}

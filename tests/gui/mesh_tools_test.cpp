// Toolkit-free helpers behind "Basis from Volume Box", "Export Labels", "Export Z-grid"
// and the distance colouring.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "mesh_tools.h"
#include "surfwrap/core/classification.h"

using namespace surfwrap;
using namespace surfwrap::gui;

TEST(MeshTools, BoxMeshIsClosedManifoldAndOutward) {
  const TriMesh m = makeBoxMesh({1, 1, 1}, {21, 11, 31}, 2.0f);
  const MeshStats s = computeMeshStats(m);
  EXPECT_EQ(s.borderEdges, 0u);
  EXPECT_EQ(s.nonManifoldEdges, 0u);
  EXPECT_EQ(s.eulerCharacteristic, 2);
  EXPECT_NEAR(s.signedVolume, 20.0 * 10.0 * 30.0, 1e-3) << "outward winding gives a positive volume";
  // Alternating diagonals keep valences near 6.
  std::size_t far = 0;
  for (std::size_t v = 0; v < s.valenceHistogram.size(); ++v)
    if (v < 3 || v > 8) far += s.valenceHistogram[v];
  EXPECT_EQ(far, 0u);
  EXPECT_THROW(makeBoxMesh({0, 0, 0}, {0, 1, 1}, 1.0f), ValueError);
  EXPECT_THROW(makeBoxMesh({0, 0, 0}, {1, 1, 1}, 0.0f), ValueError);
}

TEST(MeshTools, VoxelizedBoxCountsItsVoxels) {
  Volume grid(Dims{20, 16, 12}, VoxelType::UInt8);
  // Box faces at half-integers enclose whole voxels: i 2..9, j 3..12, k 1..6.
  const TriMesh m = makeBoxMesh({1.5f, 2.5f, 0.5f}, {9.5f, 12.5f, 6.5f}, 1.0f);
  const Volume labels = voxelizeMesh(m, grid);
  EXPECT_EQ(countTargets(labels), 8 * 10 * 6);
  EXPECT_EQ(labels.value(2, 3, 1), 1.0);
  EXPECT_EQ(labels.value(1, 3, 1), 0.0);
  EXPECT_EQ(labels.value(9, 12, 6), 1.0);
  EXPECT_EQ(labels.value(10, 12, 6), 0.0);
}

TEST(MeshTools, ExportLabelsOfAnOpenSurfaceIsRefused) {
  // An open draping sheet encloses nothing: Export Labels says so instead of guessing.
  Volume grid(Dims{12, 9, 30}, VoxelType::UInt8);
  EXPECT_THROW(voxelizeMesh(flatDrapeSurface(grid, 5.0f), grid), ValueError);
}

TEST(MeshTools, FlatSurfaceAndZGridRoundTrip) {
  Volume grid(Dims{12, 9, 30}, VoxelType::UInt8);
  const TriMesh flat = flatDrapeSurface(grid, 5.0f);
  EXPECT_EQ(flat.vertexCount(), 12u * 9u);
  const auto n = vertexNormals(flat, MeshTopology::build(flat));
  // The CLI's draping convention: normals face the drape direction (down, toward larger k).
  EXPECT_GT(n[0].z, 0.99f) << "normals point down (toward larger k)";
  const TriMesh raised = flatDrapeSurface(grid, 5.0f, 1, /*raise=*/true);
  EXPECT_LT(vertexNormals(raised, MeshTopology::build(raised))[0].z, -0.99f) << "Raise Mesh: normals up";
  const ZGrid z = meshToZGrid(flat, grid);
  EXPECT_EQ(z.definedCount(), 12u * 9u);
  EXPECT_NEAR(z.at(3, 4), 5.0f, 1e-5);
  const TriMesh back = zgridToMesh(z);
  EXPECT_EQ(back.vertexCount(), flat.vertexCount());
  EXPECT_EQ(back.triangleCount(), flat.triangleCount());
  // Every second column: nodes two columns apart (12 x 9 columns: i 0..10, j 0..8).
  const TriMesh coarse = flatDrapeSurface(grid, 5.0f, 2);
  EXPECT_EQ(coarse.vertexCount(), 6u * 5u);
  float maxX = 0, maxY = 0;
  for (const auto& p : coarse.positions) maxX = std::max(maxX, p.x), maxY = std::max(maxY, p.y);
  EXPECT_EQ(maxX, 10.0f);
  EXPECT_EQ(maxY, 8.0f);
}

TEST(MeshTools, DistanceBetweenNestedBoxes) {
  const TriMesh outer = makeBoxMesh({0, 0, 0}, {10, 10, 10}, 1.0f);
  const TriMesh inner = makeBoxMesh({2, 2, 2}, {8, 8, 8}, 1.0f);
  const glm::dmat4 id(1.0);
  const auto self = meshDistance(inner, id, inner, id);
  for (float d : self) EXPECT_NEAR(d, 0.0f, 1e-5);
  const auto d = meshDistance(inner, id, outer, id);
  for (float x : d) {
    EXPECT_GE(x, 2.0f - 1e-4);
    EXPECT_LE(x, 2.0f + 1e-4) << "every inner vertex is 2 from the nearest outer face";
  }
  // World scaling applies: 3 world units per voxel.
  const glm::dmat4 s = glm::dmat4(glm::dvec4(3, 0, 0, 0), glm::dvec4(0, 3, 0, 0), glm::dvec4(0, 0, 3, 0),
                                  glm::dvec4(0, 0, 0, 1));
  const auto ds = meshDistance(inner, s, outer, s);
  EXPECT_NEAR(ds[0], 6.0f, 1e-3);
}

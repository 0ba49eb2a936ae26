// Z-grid -> open draping mesh and back (thesis 3.5.3, C.4.2).
#include <gtest/gtest.h>

#include <cmath>

#include "surfwrap/core/error.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/painter/zgrid_mesh.h"

using namespace surfwrap;

namespace {

ZGrid plane(std::int64_t nx, std::int64_t ny) {
  ZGrid z(nx, ny);
  for (std::int64_t j = 0; j < ny; ++j)
    for (std::int64_t i = 0; i < nx; ++i) z.set(i, j, float(30.0 + 0.5 * double(i) - 0.25 * double(j)));
  return z;
}

}  // namespace

TEST(ZGridMesh, OneVertexPerColumnTwoTrianglesPerQuadNormalsDown) {
  const ZGrid z = plane(12, 9);
  const ZGridMesh m = zgridToMesh(z);
  EXPECT_EQ(m.mesh.vertexCount(), 12u * 9u);
  EXPECT_EQ(m.mesh.triangleCount(), 2u * 11u * 8u);
  EXPECT_EQ(m.isolatedColumns, 0u);
  EXPECT_NO_THROW(m.mesh.validate());
  for (std::size_t v = 0; v < m.mesh.vertexCount(); ++v) {
    const auto& p = m.mesh.positions[v];
    EXPECT_EQ(m.column[v], std::uint32_t(p.x + 12 * p.y));
    EXPECT_FLOAT_EQ(p.z, z.values()[m.column[v]]);
  }
  const MeshStats s = computeMeshStats(m.mesh);
  EXPECT_EQ(s.eulerCharacteristic, 1);  // a disc
  EXPECT_EQ(s.borderEdges, 2u * (11u + 8u));
  EXPECT_EQ(s.nonManifoldEdges, 0u);
  const MeshTopology topo = MeshTopology::build(m.mesh);
  for (const auto& n : vertexNormals(m.mesh, topo)) EXPECT_GT(n.z, 0.8f);  // +k = down
  EXPECT_EQ(meshFacing(m.mesh), 1);

  ZGridMeshOptions raise;
  raise.raise = true;
  raise.shiftK = -2.5;
  const ZGridMesh r = zgridToMesh(z, raise);
  EXPECT_EQ(meshFacing(r.mesh), -1);
  for (std::size_t v = 0; v < r.mesh.vertexCount(); ++v)
    EXPECT_FLOAT_EQ(r.mesh.positions[v].z, z.values()[r.column[v]] - 2.5f);
}

TEST(ZGridMesh, OrientForDrapingFacesTheDrapeDirection) {
  ZGridMesh m = zgridToMesh(plane(6, 5));  // normals down
  const auto before = m.mesh.triangles;
  EXPECT_FALSE(orientForDraping(m.mesh, false)) << "already faces down";
  EXPECT_EQ(m.mesh.triangles, before);
  EXPECT_TRUE(orientForDraping(m.mesh, true));
  EXPECT_EQ(meshFacing(m.mesh), -1) << "Raise Mesh: normals up";
  EXPECT_TRUE(orientForDraping(m.mesh, false));
  EXPECT_EQ(m.mesh.triangles, before);
  // A vertical wall has no horizontal extent: nothing to drape.
  TriMesh wall;
  wall.positions = {{0, 0, 0}, {1, 0, 0}, {0, 0, 1}};
  wall.triangles = {{0, 1, 2}};
  EXPECT_THROW(orientForDraping(wall, false), ValueError);
}

TEST(ZGridMesh, HolesStayHoles) {
  ZGrid z = plane(10, 10);
  for (std::int64_t j = 3; j <= 5; ++j)
    for (std::int64_t i = 4; i <= 6; ++i) z.clear(i, j);  // a 3x3 hole
  z.clear(0, 0);                                         // a corner
  z.clear(9, 9);
  z.set(9, 9, 12.0f);                                    // defined but ...
  z.clear(8, 9);
  z.clear(9, 8);
  z.clear(8, 8);                                         // ... with no defined neighbour quad
  const ZGridMesh m = zgridToMesh(z);
  EXPECT_EQ(m.isolatedColumns, 1u);
  EXPECT_EQ(m.mesh.vertexCount(), z.definedCount() - 1);
  const MeshStats s = computeMeshStats(m.mesh);
  EXPECT_EQ(s.components, 1u);
  EXPECT_EQ(s.eulerCharacteristic, 0);  // a disc with one hole
  EXPECT_EQ(s.nonManifoldEdges, 0u);
  // No triangle covers a hole: back to a Z-grid, the hole columns are undefined again.
  MeshToZGridInfo info;
  const ZGrid back = meshToZGrid(m.mesh, 10, 10, {}, &info);
  for (std::int64_t j = 3; j <= 5; ++j)
    for (std::int64_t i = 4; i <= 6; ++i) EXPECT_FALSE(back.defined(i, j)) << i << "," << j;
  EXPECT_FALSE(back.defined(9, 9));
  EXPECT_EQ(info.multiValuedColumns, 0u);
  for (std::int64_t j = 0; j < 10; ++j)
    for (std::int64_t i = 0; i < 10; ++i)
      if (back.defined(i, j)) {
        EXPECT_FLOAT_EQ(back.at(i, j), z.at(i, j));
      }
}

TEST(ZGridMesh, MeshToZGridInterpolatesAndFlagsMultiValuedColumns) {
  const ZGridMesh m = zgridToMesh(plane(6, 6));
  TriMesh shifted = m.mesh;
  for (auto& p : shifted.positions) p.x += 0.5f;  // vertices off the columns: interpolate inside triangles
  MeshToZGridInfo info;
  const ZGrid z = meshToZGrid(shifted, 6, 6, {}, &info);
  EXPECT_FALSE(z.defined(0, 2));
  ASSERT_TRUE(z.defined(3, 2));
  EXPECT_NEAR(z.at(3, 2), 30.0 + 0.5 * 2.5 - 0.25 * 2, 1e-5);
  EXPECT_EQ(info.multiValuedColumns, 0u);

  // Two sheets over the same columns: not single-Z, the shallowest is kept by default.
  TriMesh both = m.mesh;
  const auto n = std::uint32_t(both.positions.size());
  for (const auto& p : m.mesh.positions) both.positions.push_back(p + glm::vec3(0, 0, 7));
  for (const auto& t : m.mesh.triangles) both.triangles.push_back(t + glm::uvec3(n));
  const ZGrid two = meshToZGrid(both, 6, 6, {}, &info);
  EXPECT_EQ(info.multiValuedColumns, 36u);
  EXPECT_FLOAT_EQ(two.at(2, 2), plane(6, 6).at(2, 2));
  MeshToZGridOptions deep;
  deep.deepest = true;
  EXPECT_FLOAT_EQ(meshToZGrid(both, 6, 6, deep).at(2, 2), plane(6, 6).at(2, 2) + 7.0f);
}

TEST(ZGridMesh, RejectsGridsWithoutASurface) {
  EXPECT_THROW(zgridToMesh(ZGrid()), ValueError);
  ZGrid sparse(5, 5);
  sparse.set(0, 0, 1.0f);
  sparse.set(2, 2, 1.0f);
  EXPECT_THROW(zgridToMesh(sparse), ValueError);
  EXPECT_THROW(meshToZGrid(TriMesh{}, 0, 4), ValueError);
  // Far-away or non-finite vertices are simply off the grid (no overflowing casts).
  TriMesh wild;
  wild.positions = {{-3e38f, 0, 1}, {3e38f, 1, 1}, {0, 3e38f, 1}, {0, 0, NAN}, {1, 0, 2}, {0, 1, 2}};
  wild.triangles = {{0, 1, 2}, {3, 4, 5}};
  MeshToZGridInfo info;
  ZGrid z;
  EXPECT_NO_THROW(z = meshToZGrid(wild, 4, 4, {}, &info));
  for (float k : z.values()) EXPECT_TRUE(std::isnan(k) || k == 1.0f) << k;  // the NaN triangle is skipped
}

// voxelize, label metrics and the exact self-intersection finder.
#include <gtest/gtest.h>

#include <random>

#include "surfwrap/core/label_metrics.h"
#include "surfwrap/core/voxelize.h"
#include "surfwrap/deform/wrap_session.h"
#include "surfwrap/painter/basis_mesh.h"
#include "test_meshes.h"

namespace surfwrap {
namespace {

using T = std::array<glm::dvec3, 3>;

TEST(TriangleTriangle, ExactCases) {
  const T a{glm::dvec3(0, 0, 0), glm::dvec3(2, 0, 0), glm::dvec3(0, 2, 0)};
  EXPECT_TRUE(trianglesIntersect(a, T{glm::dvec3(0.5, 0.5, -1), glm::dvec3(0.5, 0.5, 1), glm::dvec3(1.5, 0.5, 1)}));
  EXPECT_FALSE(trianglesIntersect(a, T{glm::dvec3(0, 0, 1), glm::dvec3(2, 0, 1), glm::dvec3(0, 2, 1)}));  // parallel
  EXPECT_FALSE(trianglesIntersect(a, T{glm::dvec3(3, 3, -1), glm::dvec3(3, 3, 1), glm::dvec3(4, 3, 1)}));  // plane cut, apart
  // Coplanar: overlapping and disjoint.
  EXPECT_TRUE(trianglesIntersect(a, T{glm::dvec3(0.5, 0.5, 0), glm::dvec3(3, 0.5, 0), glm::dvec3(0.5, 3, 0)}));
  EXPECT_FALSE(trianglesIntersect(a, T{glm::dvec3(3, 3, 0), glm::dvec3(5, 3, 0), glm::dvec3(3, 5, 0)}));
  EXPECT_TRUE(trianglesIntersect(a, T{glm::dvec3(0.2, 0.2, 0), glm::dvec3(0.4, 0.2, 0), glm::dvec3(0.2, 0.4, 0)}));  // inside
}

TEST(SelfIntersections, ClosedBoxHasNoneAPushedFaceHasSome) {
  TriMesh box = test::boxMesh(glm::vec3(0.0f), glm::ivec3(4), 1.0f);
  EXPECT_TRUE(findSelfIntersections(box).empty());
  // Push the centre vertex of the top face (z = 4) through the bottom face (z = 0).
  for (auto& p : box.positions)
    if (p.x == 2.0f && p.y == 2.0f && p.z == 4.0f) p.z = -1.0f;
  const auto hits = findSelfIntersections(box);
  EXPECT_FALSE(hits.empty());
  EXPECT_TRUE(std::is_sorted(hits.begin(), hits.end()));
}

TEST(Voxelize, BoxWithCornersOnVoxelCentresIsExact) {
  // Faces exactly on voxel centres (x = 2 and 8 ...): the perturbation rule counts each
  // crossing once, giving the half-open box [2, 8) on every axis.
  const TriMesh box = test::boxMesh(glm::vec3(2.0f), glm::ivec3(3), 2.0f);
  const Volume v = voxelize(box, Dims{12, 12, 12});
  EXPECT_EQ(countTargets(v), 6 * 6 * 6);
  for (int k = 0; k < 12; ++k)
    for (int j = 0; j < 12; ++j)
      for (int i = 0; i < 12; ++i) {
        const bool in = i >= 2 && i < 8 && j >= 2 && j < 8 && k >= 2 && k < 8;
        ASSERT_EQ(v.value(i, j, k), in ? 1.0 : 0.0) << i << " " << j << " " << k;
      }
}

TEST(Voxelize, PaintedBlobRoundTripsThroughTheBasisBuilder) {
  // Random blob (with edge and corner contacts the builder splits): its basis mesh
  // voxelizes back to exactly the painted voxels.
  Volume mask(Dims{20, 18, 16}, VoxelType::UInt8);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> coin(0, 2);
  for (int k = 3; k < 13; ++k)
    for (int j = 3; j < 15; ++j)
      for (int i = 3; i < 17; ++i) mask.setValue(i, j, k, coin(rng) == 0 ? 1 : 0);
  const TriMesh mesh = painter::basisMeshFromMask(mask, 1);
  const Volume v = voxelize(mesh, mask.dims());
  for (std::int64_t l = 0; l < mask.voxelCount(); ++l) ASSERT_EQ(v.value(l), mask.value(l)) << l;
}

TEST(Voxelize, RefusesOpenOrEmptyMeshes) {
  EXPECT_THROW(voxelize(TriMesh{}, Dims{4, 4, 4}), ValueError);
  EXPECT_THROW(voxelize(test::sheetMesh(0, 0, 1, 3, 3, 1.0f), Dims{4, 4, 4}), ValueError);
}

TEST(LabelMetricsTest, IdenticalShiftedAndErrors) {
  Volume a(Dims{30, 30, 30}, VoxelType::UInt8), b(Dims{30, 30, 30}, VoxelType::UInt8);
  glm::dmat4 m(1.0);
  m[0][0] = 3.0;  // 3 world units per i step
  a.setIndexToWorld(m);
  b.setIndexToWorld(m);
  for (int k = 10; k < 20; ++k)
    for (int j = 10; j < 20; ++j)
      for (int i = 10; i < 20; ++i) a.setValue(i, j, k, 1), b.setValue(i + 1, j, k, 1);
  const LabelMetrics same = compareLabels(a, a);
  EXPECT_DOUBLE_EQ(same.dice, 1.0);
  EXPECT_DOUBLE_EQ(same.hausdorff95, 0.0);
  EXPECT_DOUBLE_EQ(same.meanSurfaceDistance, 0.0);
  const LabelMetrics shifted = compareLabels(a, b);
  EXPECT_DOUBLE_EQ(shifted.dice, 0.9);
  EXPECT_NEAR(shifted.hausdorff, 3.0, 1e-6);  // one i step, in world units
  EXPECT_GT(shifted.meanSurfaceDistance, 0.0);
  EXPECT_LE(shifted.meanSurfaceDistance, 3.0);
  EXPECT_THROW(compareLabels(a, Volume(Dims{30, 30, 29}, VoxelType::UInt8)), ValueError);
  EXPECT_THROW(compareLabels(a, Volume(Dims{30, 30, 30}, VoxelType::UInt8)), ValueError);
}

TEST(LabelMetricsTest, DistanceTransformIsExactEuclidean) {
  const Dims d{9, 7, 5};
  std::vector<std::uint8_t> seed(std::size_t(d.count()), 0);
  seed[std::size_t(4 + 9 * (3 + 7 * 2))] = 1;
  const auto dt = squaredDistanceTransform(seed, d, glm::dvec3(1.0, 2.0, 0.5));
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 7; ++j)
      for (int i = 0; i < 9; ++i) {
        const double want = std::pow(i - 4, 2) + std::pow(2.0 * (j - 3), 2) + std::pow(0.5 * (k - 2), 2);
        ASSERT_NEAR(dt[std::size_t(i + 9 * (j + 7 * k))], want, 1e-4);
      }
}

}  // namespace
}  // namespace surfwrap

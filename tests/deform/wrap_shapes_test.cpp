// Wraps of synthetic shapes with known truth (thesis 3.6, 3.6.1, 3.6.3).
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "surfwrap/core/label_metrics.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/core/voxelize.h"
#include "surfwrap/deform/wrap_session.h"
#include "surfwrap/painter/basis_mesh.h"
#include "test_meshes.h"

namespace surfwrap {
namespace {


// A painted box of voxels [lo, hi) on the volume's grid, as the Mesh Painter would make it.
TriMesh paintedBox(const Volume& v, glm::ivec3 lo, glm::ivec3 hi, int cell) {
  Volume mask = v.sameGrid(VoxelType::UInt8);
  for (int k = lo.z; k < hi.z; ++k)
    for (int j = lo.y; j < hi.y; ++j)
      for (int i = lo.x; i < hi.x; ++i) mask.setValue(i, j, k, 1);
  return painter::basisMeshFromMask(mask, cell);
}

// The truth dilated by `r` voxels (a cube structuring element): a rough "painted" mask.
Volume dilated(const Volume& truth, int r) {
  Volume out = truth.clone();
  const Dims d = truth.dims();
  for (int axis = 0; axis < 3; ++axis) {
    const Volume in = out.clone();
    for (std::int64_t k = 0; k < d.nz; ++k)
      for (std::int64_t j = 0; j < d.ny; ++j)
        for (std::int64_t i = 0; i < d.nx; ++i) {
          double m = 0.0;
          for (int t = -r; t <= r && m == 0.0; ++t) {
            glm::i64vec3 q(i, j, k);
            q[axis] += t;
            if (in.contains(q.x, q.y, q.z)) m = std::max(m, in.value(q.x, q.y, q.z));
          }
          out.setValue(i, j, k, m);
        }
  }
  return out;
}

double waistWidth(const std::vector<glm::vec3>& p, double cx, double cyz) {
  double widest = 0.0;
  for (const auto& q : p)
    if (std::abs(q.x - cx) < 1.5) widest = std::max(widest, std::hypot(q.y - cyz, q.z - cyz));
  return widest;
}

LabelMetrics labelsVsTruth(const WrapSession& s, std::size_t step, const SynthVolume& sv) {
  const Volume labels = voxelize(s.meshAt(step), sv.volume.dims());
  return compareLabels(labels, sv.truth);
}

struct SphereCase {
  SynthVolume sv = makeSynthetic("sphere", {40, 1, -1.0});
  glm::dvec3 centre{19.5};
  double radius = 12.0;  // 0.3 * 40
};

TEST(WrapShapes, CubeContractsOntoSphere) {
  SphereCase c;
  WrapSession s(paintedBox(c.sv.volume, glm::ivec3(4), glm::ivec3(36), 4), c.sv.volume, Classifier(c.sv.range), {});
  const RunSummary sum = s.run();
  EXPECT_TRUE(sum.converged);
  EXPECT_GT(sum.fixedFraction, 0.95);
  const auto m = labelsVsTruth(s, s.stepCount() - 1, c.sv);
  EXPECT_LT(m.meanSurfaceDistance, 0.5) << "dice " << m.dice << " hd95 " << m.hausdorff95;
  EXPECT_GT(m.dice, 0.9);
  // Every vertex ends on the sphere's surface shell.
  std::vector<glm::vec3> p;
  s.positionsAt(s.stepCount() - 1, p);
  double worst = 0.0;
  for (const auto& q : p) worst = std::max(worst, test::distanceToSphere(q, c.centre, c.radius));
  EXPECT_LT(worst, 1.5);
}

TEST(WrapShapes, InnerBasisExpandsToSameSphere) {
  SphereCase c;
  DeformParams params;
  params.expand = true;
  // A basis inside the target voxels: every vertex starts on target (warned), then the
  // background... the expanding mesh must stop where the target ends, so here the target
  // is the background (outside the sphere) as an expanding wrap of a cavity.
  const Classifier outside(TargetRange{0.0, 100.0});
  WrapSession s(paintedBox(c.sv.volume, glm::ivec3(14), glm::ivec3(26), 2), c.sv.volume, outside, params);
  EXPECT_EQ(s.startedInsideTarget(), 0u);
  const RunSummary sum = s.run();
  EXPECT_TRUE(sum.converged);
  const auto m = labelsVsTruth(s, s.stepCount() - 1, c.sv);
  EXPECT_LT(m.meanSurfaceDistance, 0.5) << "dice " << m.dice;
  EXPECT_GT(m.dice, 0.9);
}

TEST(WrapShapes, PeanutConcavityIsCaptured) {
  const int n = 64;
  const SynthVolume sv = makeSynthetic("peanut", {n, 1, -1.0});
  const Dims d = sv.volume.dims();  // 96 x 64 x 64
  // A rough painting: the peanut dilated by 4 voxels, in cells of 4.
  TriMesh basis = painter::basisMeshFromMask(dilated(sv.truth, 4), 4);
  const double cx = (d.nx - 1) / 2.0, cyz = (n - 1) / 2.0;
  const double basisWaist = waistWidth(basis.positions, cx, cyz);
  DeformParams params;
  params.elasticity = 0.7;  // flexible enough to follow the neck
  WrapSession s(std::move(basis), sv.volume, Classifier(sv.range), params);
  s.run();
  const auto m = labelsVsTruth(s, s.stepCount() - 1, sv);
  EXPECT_LT(m.meanSurfaceDistance, 0.6) << "dice " << m.dice;
  EXPECT_GT(m.dice, 0.93);
  // At the waist the wrapped mesh comes in most of the way toward the true waist radius
  // (4.4 voxels; balls of radius 14) instead of bridging across it like a hull. Centring
  // (elasticity < 1) keeps it from following a neck this narrow all the way.
  const double r = n * 0.22, waist = r * std::sqrt(1.0 - 0.95 * 0.95);
  std::vector<glm::vec3> p;
  s.positionsAt(s.stepCount() - 1, p);
  const double wrappedWaist = waistWidth(p, cx, cyz);
  EXPECT_LT(wrappedWaist, 0.7 * r) << "true waist " << waist << ", basis " << basisWaist;
  EXPECT_LT(wrappedWaist, basisWaist - 10.0);
  EXPECT_TRUE(findSelfIntersections(s.meshAt(s.stepCount() - 1)).empty());
}

TEST(WrapShapes, DonutHoleStaysOutsideAndGenusIsKept) {
  const SynthVolume sv = makeSynthetic("donut", {64, 1, -1.0});
  const Dims d = sv.volume.dims();  // 64 x 64 x 30, tube R = 17.9, r = 7.0
  // A square ring painted around the torus: genus 1 like the target.
  Volume mask = sv.volume.sameGrid(VoxelType::UInt8);
  for (int k = 2; k < d.nz - 2; ++k)
    for (int j = 4; j < 60; ++j)
      for (int i = 4; i < 60; ++i)
        if (!(i >= 24 && i < 40 && j >= 24 && j < 40)) mask.setValue(i, j, k, 1);
  TriMesh basis = painter::basisMeshFromMask(mask, 4);
  ASSERT_EQ(computeMeshStats(basis).eulerCharacteristic, 0);
  WrapSession s(std::move(basis), sv.volume, Classifier(sv.range), {});
  s.run();
  const TriMesh out = s.meshAt(s.stepCount() - 1);
  const MeshStats st = computeMeshStats(out);
  EXPECT_EQ(st.eulerCharacteristic, 0);
  EXPECT_EQ(st.components, 1u);
  EXPECT_GT(st.signedVolume, 0.0);
  const Volume labels = voxelize(out, d);
  // The hole around the axis (radius R - r = 10.9) stays outside the wrapped volume.
  const double c = (d.nx - 1) / 2.0;
  std::int64_t holeInside = 0;
  for (std::int64_t k = 0; k < d.nz; ++k)
    for (std::int64_t j = 0; j < d.ny; ++j)
      for (std::int64_t i = 0; i < d.nx; ++i)
        if (std::hypot(double(i) - c, double(j) - c) < 8.0) holeInside += labels.value(i, j, k) != 0;
  EXPECT_EQ(holeInside, 0);
  const auto m = compareLabels(labels, sv.truth);
  EXPECT_GT(m.dice, 0.85);
  EXPECT_LT(m.meanSurfaceDistance, 0.8);
}

// Salt-and-pepper target voxels between the basis and the sphere (thesis 3.6.1).
TEST(WrapShapes, PermeabilityRemovesOutlierSpikes) {
  SphereCase c;
  Volume noisy = c.sv.volume.clone();
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> coord(4, 35);
  int planted = 0;
  while (planted < 60) {
    const int i = coord(rng), j = coord(rng), k = coord(rng);
    const double r = glm::length(glm::dvec3(i, j, k) - c.centre);
    if (r < c.radius + 3.0) continue;  // only in the gap between basis and sphere
    noisy.setValue(i, j, k, 220.0);
    ++planted;
  }
  auto worstDistance = [&](double permeability) {
    DeformParams p;
    p.permeability = permeability;
    WrapSession s(paintedBox(c.sv.volume, glm::ivec3(4), glm::ivec3(36), 4), noisy, Classifier(c.sv.range), p);
    s.run();
    std::vector<glm::vec3> pos;
    s.positionsAt(s.stepCount() - 1, pos);
    double worst = 0.0;
    for (const auto& q : pos) worst = std::max(worst, test::distanceToSphere(q, c.centre, c.radius));
    return worst;
  };
  const double spiky = worstDistance(0.0), smooth = worstDistance(0.7);
  EXPECT_GT(spiky, 3.0) << "outliers should catch vertices without permeability";
  EXPECT_LT(smooth, 1.5) << "permeability 0.7 should let the mesh pass the outliers";
}

}  // namespace
}  // namespace surfwrap

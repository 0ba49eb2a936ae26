// A coarse basis painted far from the target: the whole-volume box ("Basis from Volume Box"
// in the GUI) contracted onto the synthetic shapes. The thesis model folds there; the fold
// guard (DeformParams::enableFoldGuard, docs/deformation.md "Decisions") must not.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include <tbb/global_control.h>

#include "surfwrap/core/classification.h"
#include "surfwrap/core/error.h"
#include "surfwrap/core/label_metrics.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/core/voxelize.h"
#include "surfwrap/deform/deformer.h"
#include "surfwrap/deform/wrap_session.h"
#include "surfwrap/painter/basis_mesh.h"

namespace surfwrap {
namespace {

struct BoxWrap {
  std::size_t intersecting = 0;
  LabelMetrics metrics;
  RunSummary summary;
  std::vector<glm::vec3> positions;
};

// Box mask one voxel inside the whole volume, as the GUI's "Basis from Volume Box" paints it.
TriMesh volumeBoxBasis(const Volume& v, int cell) {
  Volume mask = v.sameGrid(VoxelType::UInt8);
  const Dims d = v.dims();
  for (std::int64_t k = 1; k + 1 < d.nz; ++k)
    for (std::int64_t j = 1; j + 1 < d.ny; ++j)
      for (std::int64_t i = 1; i + 1 < d.nx; ++i) mask.setValue(i, j, k, 1);
  return painter::basisMeshFromMask(mask, cell);
}

BoxWrap wrapVolumeBox(const SynthVolume& sv, int cell, const DeformParams& params) {
  WrapSession s(volumeBoxBasis(sv.volume, cell), sv.volume, Classifier(sv.range, sv.range2), params);
  BoxWrap out;
  out.summary = s.run();
  const TriMesh m = s.meshAt(s.stepCount() - 1);
  out.positions = m.positions;
  out.intersecting = findSelfIntersections(m).size();
  out.metrics = compareLabels(voxelize(m, sv.volume.dims()), sv.truth);
  return out;
}

DeformParams foldGuard() { return DeformParams{}.enableFoldGuard(); }

bool sameBits(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(glm::vec3)) == 0;
}

const SynthVolume& sphere() {
  static const SynthVolume sv = makeSynthetic("sphere", {40, 1, -1.0});
  return sv;
}

// The problem being fixed, kept visible: the thesis model (the default) folds this case.
TEST(BoxBasis, ThesisModelFoldsTheSphereBoxAtCellTwo) {
  const BoxWrap w = wrapVolumeBox(sphere(), 2, {});
  EXPECT_GT(w.intersecting, 500u);  // measured 1149
  EXPECT_LT(w.metrics.dice, 0.6);   // measured 0.363
}

TEST(BoxBasis, FoldGuardWrapsTheSphereCleanlyAtCellTwoAndFour) {
  for (int cell : {2, 4}) {
    const BoxWrap w = wrapVolumeBox(sphere(), cell, foldGuard());
    EXPECT_TRUE(w.summary.converged) << "cell " << cell;
    EXPECT_EQ(w.intersecting, 0u) << "cell " << cell;
    // measured: cell 2 dice 0.992, MSD 0.08; cell 4 dice 0.988, MSD 0.12 (voxels)
    EXPECT_GT(w.metrics.dice, 0.98) << "cell " << cell;
    EXPECT_LT(w.metrics.meanSurfaceDistance, 0.25) << "cell " << cell;
    EXPECT_LE(w.metrics.hausdorff95, 1.0) << "cell " << cell;
  }
}

TEST(BoxBasis, FoldGuardWrapsTheSaltDomeCleanlyAtCellFour) {
  const SynthVolume sv = makeSynthetic("salt-dome");
  const BoxWrap thesis = wrapVolumeBox(sv, 4, {});
  EXPECT_GT(thesis.intersecting, 100u);  // measured 1106, dice 0.62
  const BoxWrap w = wrapVolumeBox(sv, 4, foldGuard());
  EXPECT_TRUE(w.summary.converged);
  EXPECT_EQ(w.intersecting, 0u);
  EXPECT_GT(w.metrics.dice, 0.975);  // measured 0.985
  EXPECT_LT(w.metrics.meanSurfaceDistance, 0.45);  // measured 0.28 (world units)
  EXPECT_LE(w.metrics.hausdorff95, 1.5);
}

// The case the fold guard's first two parts left open: at cell 2 the salt dome box's
// contracting vertical edges collected the vertices of their flanks, which then ran past the
// edge (921 intersecting triangles at the 1000-step cap). The tangential sub-steps spread
// them over the shrinking faces. Measured: 0 intersecting, Dice 0.982, MSD 0.33 at the cap
// (it converges at step 1373: Dice 0.985, MSD 0.27).
TEST(BoxBasis, FoldGuardWrapsTheSaltDomeCleanlyAtCellTwo) {
  const SynthVolume sv = makeSynthetic("salt-dome");
  DeformParams twoParts = foldGuard();
  twoParts.tangentialSubsteps = 0;  // the guard before its third part
  const BoxWrap before = wrapVolumeBox(sv, 2, twoParts);
  EXPECT_GT(before.intersecting, 100u);  // measured 921
  const BoxWrap w = wrapVolumeBox(sv, 2, foldGuard());
  EXPECT_EQ(w.intersecting, 0u);
  EXPECT_GT(w.metrics.dice, 0.975);
  EXPECT_LT(w.metrics.meanSurfaceDistance, 0.45);  // voxels (the labels here have unit spacing)
  EXPECT_LE(w.metrics.hausdorff95, 1.5);
}

TEST(BoxBasis, FoldGuardWrapsTheMrPhantomCleanlyAtCellFour) {
  const SynthVolume sv = makeSynthetic("mr-phantom");
  const BoxWrap w = wrapVolumeBox(sv, 4, foldGuard());
  EXPECT_TRUE(w.summary.converged);
  EXPECT_EQ(w.intersecting, 0u);
  EXPECT_GT(w.metrics.dice, 0.985);  // measured 0.993
  EXPECT_LT(w.metrics.meanSurfaceDistance, 0.35);  // measured 0.20
}

TEST(BoxBasis, FoldGuardIsDeterministicAndCacheExact) {
  struct Out {
    std::size_t steps = 0;
    std::vector<glm::vec3> last, at37;
    std::vector<VertexState> states37;
  };
  auto runWith = [&](int threads, int maxSteps) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    DeformParams p = foldGuard();
    p.preventIntersections = true;  // every part of the step
    p.maxSteps = maxSteps;
    WrapSession s(volumeBoxBasis(sphere().volume, 2), sphere().volume, Classifier(sphere().range), p);
    s.run();
    Out o;
    o.steps = s.stepCount();
    s.positionsAt(s.stepCount() - 1, o.last);
    if (s.stepCount() > 37) {
      s.positionsAt(37, o.at37);
      o.states37 = s.statesAt(37);
    }
    return o;
  };
  const Out one = runWith(1, 1000), two = runWith(2, 1000), fresh = runWith(2, 37);
  ASSERT_EQ(one.steps, two.steps);
  ASSERT_GT(one.steps, 40u);
  EXPECT_TRUE(sameBits(one.last, two.last));
  ASSERT_EQ(fresh.steps, 38u);
  EXPECT_TRUE(sameBits(two.at37, fresh.at37));  // cached state == fresh recomputation
  EXPECT_EQ(two.states37, fresh.states37);
}

// The tangential sub-steps are part of the step's motion: NoTime keeps every k, and no vertex
// moves more than one voxel per step (eq. 3.5), the bound Prevent Intersections relies on.
TEST(BoxBasis, FoldGuardSubstepsObeyTheConstraintAndTheOneVoxelCap) {
  DeformParams p = foldGuard();
  p.tangentialSubsteps = 64;  // the most redistribution there can be
  p.constraint = DeformationConstraint::NoTime;
  p.maxSteps = 60;
  WrapSession s(volumeBoxBasis(sphere().volume, 2), sphere().volume, Classifier(sphere().range), p);
  s.run();
  ASSERT_GT(s.stepCount(), 50u);
  std::vector<glm::vec3> first, prev, cur;
  s.positionsAt(0, first);
  prev = first;
  double maxStep = 0.0, maxInPlane = 0.0;
  for (std::size_t k = 1; k < s.stepCount(); ++k) {
    s.positionsAt(k, cur);
    for (std::size_t v = 0; v < cur.size(); ++v) {
      ASSERT_EQ(cur[v].z, first[v].z) << "vertex " << v << " step " << k;
      maxStep = std::max(maxStep, double(glm::length(cur[v] - prev[v])));
      maxInPlane = std::max(maxInPlane, double(std::hypot(cur[v].x - prev[v].x, cur[v].y - prev[v].y)));
    }
    prev = cur;
  }
  EXPECT_LE(maxStep, 1.0 + 1e-5);
  EXPECT_GT(maxInPlane, 0.05);  // it did move (in i and j)

  // ZScale scales the redistribution's k part as well: with a tiny scale nothing moves in k.
  p.constraint = DeformationConstraint::None;
  p.zScale = 1e-30;
  p.maxSteps = 20;
  WrapSession z(volumeBoxBasis(sphere().volume, 2), sphere().volume, Classifier(sphere().range), p);
  z.run();
  z.positionsAt(z.stepCount() - 1, cur);
  for (std::size_t v = 0; v < cur.size(); ++v) ASSERT_NEAR(cur[v].z, first[v].z, 1e-6) << "vertex " << v;
}

// Prevent Intersections on top of the fold guard. The thesis radius (1.1 x the basis' edge)
// stalls these contracting boxes far from the target; the local radius
// (DeformParams::localGuardRadius) wraps them as well as the fold guard alone, with no
// intersecting triangle. Measured (thesis radius -> local): sphere cell 2 Dice 0.507 -> 0.992
// (stalled from step 222 -> never), cell 4 0.415 -> 0.988 (step 40 -> never), salt dome cell 4
// 0.524 -> 0.984.
TEST(BoxBasis, LocalGuardRadiusWrapsTheContractingBoxesWithPreventIntersections) {
  const SynthVolume salt = makeSynthetic("salt-dome");
  struct Case {
    const SynthVolume* sv;
    int cell;
    double dice, msd;
    bool thesisStalls;
  };
  for (const Case& c : {Case{&sphere(), 2, 0.98, 0.25, true}, Case{&sphere(), 4, 0.98, 0.25, true}, Case{&salt, 4, 0.975, 0.45, false}}) {
    DeformParams p = foldGuard();
    p.preventIntersections = true;
    const BoxWrap thesis = wrapVolumeBox(*c.sv, c.cell, p);
    EXPECT_LT(thesis.metrics.dice, 0.8) << "cell " << c.cell;
    if (c.thesisStalls) {
      EXPECT_GT(thesis.summary.guardStalledAt, 0u) << "cell " << c.cell;
    }
    p.localGuardRadius = true;
    const BoxWrap w = wrapVolumeBox(*c.sv, c.cell, p);
    EXPECT_TRUE(w.summary.converged) << "cell " << c.cell;
    EXPECT_EQ(w.summary.guardStalledAt, 0u) << "cell " << c.cell;
    EXPECT_EQ(w.intersecting, 0u) << "cell " << c.cell;
    EXPECT_GT(w.metrics.dice, c.dice) << "cell " << c.cell;
    EXPECT_LT(w.metrics.meanSurfaceDistance, c.msd) << "cell " << c.cell;
    EXPECT_LE(w.metrics.hausdorff95, 1.0) << "cell " << c.cell;
  }
}

// A basis in the wrong units (e.g. world millimetres of a far-away origin read as voxels):
// one clear error instead of an overflow in the guard's hash.
TEST(BoxBasis, BasisFarOutsideTheVolumeIsRefused) {
  TriMesh m = volumeBoxBasis(sphere().volume, 4);
  m.positions[3].y = 1e12f;
  Volume labels = classify(sphere().volume, Classifier(sphere().range));
  try {
    Deformer d(m, sphere().volume, labels, foldGuard());
    FAIL() << "accepted a vertex at y = 1e12";
  } catch (const ValueError& e) {
    EXPECT_NE(std::string(e.what()).find("basis mesh vertex 3 lies at"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outside the volume"), std::string::npos) << e.what();
  }
  m.positions[3].y = -5e5f;  // far, but within a million voxels: accepted
  EXPECT_NO_THROW(Deformer(m, sphere().volume, labels, {}));
}

// Draping (TimeOnly) keeps the thesis model bit for bit: a height field cannot fold.
TEST(BoxBasis, FoldGuardLeavesTimeOnlyAndDefaultsUntouched) {
  EXPECT_FALSE(DeformParams{}.foldGuard());
  auto run = [&](DeformParams p) {
    p.constraint = DeformationConstraint::TimeOnly;
    p.maxSteps = 40;
    WrapSession s(volumeBoxBasis(sphere().volume, 4), sphere().volume, Classifier(sphere().range), p);
    s.run();
    std::vector<glm::vec3> out;
    s.positionsAt(s.stepCount() - 1, out);
    return out;
  };
  EXPECT_TRUE(sameBits(run({}), run(foldGuard())));
}

TEST(BoxBasis, FoldGuardParametersAreValidated) {
  DeformParams p;
  p.forcingLimit = -0.1;
  EXPECT_THROW(p.validate(), ValueError);
  p = {};
  p.tangentialRelaxation = 1.5;
  EXPECT_THROW(p.validate(), ValueError);
  p = {};
  p.tangentialRelaxation = std::nan("");
  EXPECT_THROW(p.validate(), ValueError);
  p = {};
  p.tangentialSubsteps = -1;
  EXPECT_THROW(p.validate(), ValueError);
  p.tangentialSubsteps = 65;
  EXPECT_THROW(p.validate(), ValueError);
  p.tangentialSubsteps = 64;
  EXPECT_NO_THROW(p.validate());
  EXPECT_TRUE(p.foldGuard());
  EXPECT_FALSE(p.disableFoldGuard().foldGuard());
}

}  // namespace
}  // namespace surfwrap

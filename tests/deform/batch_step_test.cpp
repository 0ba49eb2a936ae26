// step() runs the thesis model sixteen (AVX-512), eight (AVX2) or four (SSE2) vertices at a time
// in SIMD lanes and computes the normals as many triangles at a time; the per-vertex path (kept
// for the fold guard) is the reference. All of them must give the same bits for every parameter the batched
// path handles: positions, states, changed lists and statistics, step after step, and for
// Tighten Mesh.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "../../src/deform/deformer_flags.h"
#include "surfwrap/core/classification.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/deform/deformer.h"
#include "test_meshes.h"

using namespace surfwrap;

namespace {

struct ForceScalar {
  ForceScalar() { detail::forceScalarStepForTesting(true); }
  ~ForceScalar() { detail::forceScalarStepForTesting(false); }
};
struct ForceLaneWidth {  // at most this many floats per SIMD register
  explicit ForceLaneWidth(int width) { detail::forceLaneWidthForTesting(width); }
  ~ForceLaneWidth() { detail::forceLaneWidthForTesting(0); }
};

struct Case {
  std::string name;
  DeformParams params;
  bool sheet = false;  // an open sheet (border vertices) instead of a closed box
  bool fine = false;   // a box with edges under a voxel (the local guard radius caps steps there)
};

void expectSameStats(const StepStats& a, const StepStats& b, const std::string& where) {
  EXPECT_EQ(a.fixedFraction, b.fixedFraction) << where;
  EXPECT_EQ(a.meanMotion, b.meanMotion) << where;
  EXPECT_EQ(a.maxMotion, b.maxMotion) << where;
  EXPECT_EQ(a.moved, b.moved) << where;
  EXPECT_EQ(a.snapped, b.snapped) << where;
  EXPECT_EQ(a.released, b.released) << where;
  EXPECT_EQ(a.reverted, b.reverted) << where;
}

bool sameState(const Deformer& a, const Deformer& b) {
  return a.positions().size() == b.positions().size() &&
         std::memcmp(a.positions().data(), b.positions().data(), a.positions().size() * sizeof(glm::vec3)) == 0 &&
         a.states() == b.states() && a.moved() == b.moved() && a.restated() == b.restated();
}

class BatchStep : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    SynthOptions o;
    o.size = 48;
    dome_ = new SynthVolume(makeSynthetic("salt-dome", o));
    Classifier cls(dome_->range);
    if (dome_->range2) cls = Classifier(dome_->range, *dome_->range2);
    labels_ = new Volume(classify(dome_->volume, cls));
  }
  static void TearDownTestSuite() {
    delete dome_;
    delete labels_;
  }
  static SynthVolume* dome_;
  static Volume* labels_;

  TriMesh basisFor(const Case& c) const {
    const Volume& v = dome_->volume;
    if (c.sheet)  // a horizon sheet above the dome, reaching past the volume's sides
      return test::sheetMesh(-3.0f, -3.0f, 4.0f, 27, 27, float(v.nx() + 6) / 27.0f);
    // A box with vertices on and beyond the volume's faces (the clamp, Solid Volume Boundary).
    const int n = c.fine ? 120 : 13;
    return test::boxMesh(glm::vec3(-1.5f, -1.5f, -1.5f), glm::ivec3(n, n, n), float(v.nx() + 2) / float(n));
  }
};
SynthVolume* BatchStep::dome_ = nullptr;
Volume* BatchStep::labels_ = nullptr;

std::vector<Case> cases() {
  std::vector<Case> out;
  out.push_back({"defaults", DeformParams{}});
  DeformParams p;
  p.solidBoundary = false;
  out.push_back({"no solid boundary (clamp)", p});
  p = DeformParams{};
  p.expand = true;
  p.elasticity = 0.8;
  out.push_back({"expand, elasticity 0.8", p});
  p = DeformParams{};
  p.elasticity = 1.0;  // c = 0: projection only
  out.push_back({"elasticity 1", p});
  p = DeformParams{};
  p.elasticity = 0.0;  // c = 1: centring only
  out.push_back({"elasticity 0", p});
  p = DeformParams{};
  p.constraint = DeformationConstraint::NoTime;
  out.push_back({"no time", p});
  p = DeformParams{};
  p.zScale = 0.37;
  p.permeability = 0.0;
  out.push_back({"z scale 0.37, permeability 0", p});
  p = DeformParams{};
  p.snapUp = SnapMode::Peak;
  p.snapDown = SnapMode::Trough;
  p.permeability = 0.9;
  out.push_back({"snap peak / trough", p});
  p = DeformParams::drapingDefaults();
  p.snapUp = p.snapDown = SnapMode::Trough;
  out.push_back({"draping, time only, snap trough (sheet)", p, true});
  p = DeformParams{};
  out.push_back({"defaults (sheet: border centring)", p, true});
  p = DeformParams{};
  p.preventIntersections = true;  // the statistics take the step's motion, less the vertices sent back
  out.push_back({"prevent intersections", p});
  p.snapUp = SnapMode::Peak;  // and the motion of snapped vertices is measured after the snap
  p.snapDown = SnapMode::Trough;
  out.push_back({"prevent intersections, snap peak / trough", p});
  p = DeformParams{};
  p.preventIntersections = true;
  p.localGuardRadius = true;
  out.push_back({"prevent intersections, local radius", p});
  p.elasticity = 1.0;  // steps of 0.5 voxel, longer than the fine box's RMS edges (~0.48): the cap
  out.push_back({"prevent intersections, local radius, fine box", p, false, true});
  return out;
}

TEST_F(BatchStep, SameBitsAsThePerVertexPathForEveryParameter) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const TriMesh basis = basisFor(c);
    Deformer batched(basis, dome_->volume, *labels_, c.params);
    Deformer sse(basis, dome_->volume, *labels_, c.params);
    Deformer avx2(basis, dome_->volume, *labels_, c.params);  // where the CPU has wider lanes
    Deformer scalar(basis, dome_->volume, *labels_, c.params);
    std::size_t fixedSeen = 0, snappedSeen = 0, releasedSeen = 0, revertedSeen = 0;
    for (int s = 0; s < 60; ++s) {
      const StepStats a = batched.step();
      StepStats b, d, e;
      {
        ForceScalar force;
        b = scalar.step();
      }
      {
        ForceLaneWidth force(4);
        d = sse.step();
      }
      {
        ForceLaneWidth force(8);
        e = avx2.step();
      }
      const std::string where = c.name + ", step " + std::to_string(s + 1);
      expectSameStats(a, b, where);
      expectSameStats(d, b, where + " (SSE2 lanes)");
      expectSameStats(e, b, where + " (at most AVX2 lanes)");
      ASSERT_TRUE(sameState(batched, scalar)) << where;
      ASSERT_TRUE(sameState(sse, scalar)) << where << " (SSE2 lanes)";
      ASSERT_TRUE(sameState(avx2, scalar)) << where << " (at most AVX2 lanes)";
      fixedSeen = std::max(fixedSeen, std::size_t(a.fixedFraction * double(basis.positions.size())));
      snappedSeen += a.snapped;
      releasedSeen += a.released;
      revertedSeen += a.reverted;
    }
    // The cases reach what they are meant to test.
    EXPECT_GT(fixedSeen, 0u);
    if (c.params.snapUp != SnapMode::None) {
      EXPECT_GT(snappedSeen, 0u);
    }
    if (c.params.permeability > 0.0 && !c.sheet) {
      EXPECT_GT(releasedSeen, 0u);
    }
    if (c.params.preventIntersections && !c.fine) {
      EXPECT_GT(revertedSeen, 0u);
    }
    // Tighten Mesh takes the batched path too (centring only).
    const StepStats ta = batched.tighten(3);
    StepStats tb;
    {
      ForceScalar force;
      tb = scalar.tighten(3);
    }
    expectSameStats(ta, tb, c.name + ", tighten");
    EXPECT_TRUE(sameState(batched, scalar)) << c.name << ", tighten";
  }
}

TEST_F(BatchStep, RestoredStateStepsLikeTheScalarPathToo) {
  // setState() drops the normals: they are rebuilt.
  const Case c{"defaults", DeformParams{}};
  const TriMesh basis = basisFor(c);
  Deformer a(basis, dome_->volume, *labels_, c.params), b(basis, dome_->volume, *labels_, c.params);
  for (int s = 0; s < 5; ++s) a.step();
  const std::vector<glm::vec3> pos = a.positions();
  const std::vector<VertexState> st = a.states();
  b.setState(pos, st);
  a.setState(pos, st);
  for (int s = 0; s < 5; ++s) {
    a.step();
    ForceScalar force;
    b.step();
  }
  EXPECT_TRUE(sameState(a, b));
}

}  // namespace

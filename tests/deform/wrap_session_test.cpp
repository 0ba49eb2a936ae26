// The iteration cache, determinism, constraints, snapping, tighten, cancel and errors.
#include <gtest/gtest.h>

#include <cstring>

#include <tbb/global_control.h>

#include "surfwrap/core/error.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/deform/iteration_cache.h"
#include "surfwrap/deform/wrap_session.h"
#include "surfwrap/painter/basis_mesh.h"
#include "test_meshes.h"

namespace surfwrap {
namespace {

TriMesh paintedBox(const Volume& v, glm::ivec3 lo, glm::ivec3 hi, int cell) {
  Volume mask = v.sameGrid(VoxelType::UInt8);
  for (int k = lo.z; k < hi.z; ++k)
    for (int j = lo.y; j < hi.y; ++j)
      for (int i = lo.x; i < hi.x; ++i) mask.setValue(i, j, k, 1);
  return painter::basisMeshFromMask(mask, cell);
}

bool sameBits(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(glm::vec3)) == 0;
}

class SphereWrap : public ::testing::Test {
protected:
  static void SetUpTestSuite() { sv_ = new SynthVolume(makeSynthetic("sphere", {40, 1, -1.0})); }
  static void TearDownTestSuite() { delete sv_; }
  static TriMesh basis() { return paintedBox(sv_->volume, glm::ivec3(4), glm::ivec3(36), 4); }
  static Classifier classifier() { return Classifier(sv_->range); }
  static SynthVolume* sv_;
};
SynthVolume* SphereWrap::sv_ = nullptr;

TEST_F(SphereWrap, CachedStateEqualsFreshRecomputationBitForBit) {
  DeformParams p;
  p.preventIntersections = true;  // exercise every part of the step
  WrapSession s(basis(), sv_->volume, classifier(), p);
  s.run();
  ASSERT_GT(s.stepCount(), 30u);
  for (std::size_t i : {std::size_t(1), std::size_t(7), std::size_t(23), s.stepCount() - 1}) {
    DeformParams q = p;
    q.maxSteps = int(i);
    WrapSession fresh(basis(), sv_->volume, classifier(), q);
    fresh.run();
    ASSERT_EQ(fresh.stepCount(), i + 1);
    std::vector<glm::vec3> a, b;
    s.positionsAt(i, a);
    fresh.positionsAt(i, b);
    EXPECT_TRUE(sameBits(a, b)) << "step " << i;
    EXPECT_EQ(s.statesAt(i), fresh.statesAt(i)) << "step " << i;
  }
}

TEST_F(SphereWrap, SameResultWithOneAndTwoThreads) {
  auto runWith = [&](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    DeformParams p;
    p.preventIntersections = true;
    WrapSession s(basis(), sv_->volume, classifier(), p);
    s.run();
    std::vector<glm::vec3> out;
    s.positionsAt(s.stepCount() - 1, out);
    return std::make_pair(out, s.stepCount());
  };
  const auto one = runWith(1), two = runWith(2);
  EXPECT_EQ(one.second, two.second);
  EXPECT_TRUE(sameBits(one.first, two.first));
}

TEST_F(SphereWrap, StatsStatesAndMemoryFollowWhatMoves) {
  WrapSession s(basis(), sv_->volume, classifier(), {});
  const RunSummary sum = s.run();
  const std::size_t last = s.stepCount() - 1;
  const auto states = s.statesAt(last);
  std::size_t fixed = 0;
  for (auto st : states) fixed += st == VertexState::Fixed;
  EXPECT_DOUBLE_EQ(sum.fixedFraction, double(fixed) / double(states.size()));
  EXPECT_DOUBLE_EQ(s.statsAt(last).fixedFraction, sum.fixedFraction);
  EXPECT_EQ(s.statsAt(0).maxMotion, 0.0);
  EXPECT_LE(s.statsAt(last).maxMotion, s.params().convergence);
  for (std::size_t i = 1; i <= last; ++i) EXPECT_LE(s.statsAt(i).maxMotion, 1.0 + 1e-5);  // eq. 3.5
  // Keyframes + sparse deltas: less than a full copy per step even here, where most
  // vertices move in most of the few steps.
  const std::size_t full = s.stepCount() * s.basis().vertexCount() * (sizeof(glm::vec3) + 1);
  EXPECT_LT(s.peakCacheBytes(), full) << "cache " << s.peakCacheBytes() << " vs full " << full;
  EXPECT_GE(s.peakCacheBytes(), s.cacheBytes());
}

TEST_F(SphereWrap, NoTimeConstraintNeverChangesK) {
  DeformParams p;
  p.constraint = DeformationConstraint::NoTime;
  WrapSession s(basis(), sv_->volume, classifier(), p);
  s.run();
  std::vector<glm::vec3> pos;
  bool moved = false;
  for (std::size_t i = 0; i < s.stepCount(); ++i) {
    s.positionsAt(i, pos);
    for (std::size_t v = 0; v < pos.size(); ++v) {
      ASSERT_EQ(pos[v].z, s.basis().positions[v].z) << "step " << i << " vertex " << v;
      moved = moved || pos[v].x != s.basis().positions[v].x;
    }
  }
  EXPECT_TRUE(moved);
}

TEST_F(SphereWrap, TimeOnlyConstraintNeverChangesIOrJ) {
  DeformParams p;
  p.constraint = DeformationConstraint::TimeOnly;
  WrapSession s(basis(), sv_->volume, classifier(), p);
  s.run();
  std::vector<glm::vec3> pos;
  bool moved = false;
  for (std::size_t i = 0; i < s.stepCount(); ++i) {
    s.positionsAt(i, pos);
    for (std::size_t v = 0; v < pos.size(); ++v) {
      ASSERT_EQ(pos[v].x, s.basis().positions[v].x);
      ASSERT_EQ(pos[v].y, s.basis().positions[v].y);
      moved = moved || pos[v].z != s.basis().positions[v].z;
    }
  }
  EXPECT_TRUE(moved);
}

TEST_F(SphereWrap, ZScaleMultipliesTheKMotion) {
  // The centre vertex of the top face: flat, so centring is zero and the first step is
  // pure projection, 0.5 * (1 - c) = 0.25 voxel, times the Z Deformation Scale.
  auto firstStepDz = [&](double zScale) {
    DeformParams p;
    p.zScale = zScale;
    p.maxSteps = 1;
    WrapSession s(basis(), sv_->volume, classifier(), p);
    s.run();
    std::vector<glm::vec3> pos;
    s.positionsAt(1, pos);
    for (std::size_t v = 0; v < pos.size(); ++v) {
      const glm::vec3 b = s.basis().positions[v];
      if (std::abs(b.x - 19.5f) < 0.01f && std::abs(b.y - 19.5f) < 0.01f && b.z < 4.0f) return double(pos[v].z - b.z);
    }
    return -1.0;
  };
  EXPECT_NEAR(firstStepDz(1.0), 0.25, 1e-6);
  EXPECT_NEAR(firstStepDz(2.0), 0.5, 1e-6);
}

TEST_F(SphereWrap, BasisStartingOnTargetIsCounted) {
  // A box that cuts through the sphere: its vertices inside the ball start on target.
  TriMesh b = paintedBox(sv_->volume, glm::ivec3(12), glm::ivec3(36), 4);
  // Cell corners sit on voxel faces (k - 0.5): inside means target on both sides.
  std::size_t expected = 0;
  for (const auto& p : b.positions) {
    bool all = true;
    for (int dz = 0; dz < 2; ++dz)
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) {
          const glm::i64vec3 v(std::int64_t(p.x - 0.5f) + dx, std::int64_t(p.y - 0.5f) + dy, std::int64_t(p.z - 0.5f) + dz);
          all = all && sv_->volume.contains(v.x, v.y, v.z) && sv_->range.contains(sv_->volume.value(v.x, v.y, v.z));
        }
    expected += all;
  }
  ASSERT_GT(expected, 0u);
  WrapSession s(std::move(b), sv_->volume, classifier(), {});
  EXPECT_EQ(s.startedInsideTarget(), expected);
  EXPECT_EQ(s.run().startedInsideTarget, expected);
}

TEST_F(SphereWrap, TightenTruncatesAppendsAndSmoothsFreeVertices) {
  DeformParams p;
  p.maxSteps = 12;  // mid-wrap: most vertices still free
  WrapSession s(basis(), sv_->volume, classifier(), p);
  s.run();
  ASSERT_EQ(s.stepCount(), 13u);
  auto roughness = [&](std::size_t step) {  // mean |mean of neighbours - p| over free vertices
    std::vector<glm::vec3> pos;
    s.positionsAt(step, pos);
    const auto st = s.statesAt(step);
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t v = 0; v < pos.size(); ++v) {
      if (st[v] == VertexState::Fixed) continue;
      glm::vec3 m(0.0f);
      const auto row = s.topology().vertexNeighbours.row(v);
      for (auto u : row) m += pos[u];
      sum += glm::length(m / float(row.size()) - pos[v]);
      ++n;
    }
    return sum / double(n);
  };
  const double before = roughness(8);
  std::vector<glm::vec3> at8;
  s.positionsAt(8, at8);
  const auto st8 = s.statesAt(8);
  EXPECT_EQ(s.tighten(8, 3), 9u);
  EXPECT_EQ(s.stepCount(), 10u);
  EXPECT_LT(roughness(9), before);
  std::vector<glm::vec3> at9;
  s.positionsAt(9, at9);
  for (std::size_t v = 0; v < at9.size(); ++v)
    if (st8[v] == VertexState::Fixed) {
      EXPECT_EQ(at9[v], at8[v]);
    }
  // Pressing again adds tension and extends the history again.
  EXPECT_EQ(s.tighten(9, 1), 10u);
  EXPECT_LT(roughness(10), roughness(9));
  EXPECT_THROW(s.tighten(11, 1), ValueError);
}

class CancelAfter : public CancellableProgress {
public:
  explicit CancelAfter(int n) : left_(n) {}
  void report(double, std::string_view) override {
    if (--left_ <= 0) cancel();
  }

private:
  int left_;
};

TEST_F(SphereWrap, CancelStopsAndKeepsComputedSteps) {
  WrapSession s(basis(), sv_->volume, classifier(), {});
  CancelAfter progress(6);
  EXPECT_THROW(s.run(&progress), CancelledError);
  EXPECT_GE(s.stepCount(), 5u);
  EXPECT_LT(s.stepCount(), 12u);
  std::vector<glm::vec3> pos;
  EXPECT_NO_THROW(s.positionsAt(s.stepCount() - 1, pos));
  EXPECT_THROW(s.positionsAt(s.stepCount(), pos), ValueError);
}

// Memory running out in the middle of a run stops it there: the steps before stay, exactly as a
// run without the failure computed them, and Tighten and a new Run work on.
TEST_F(SphereWrap, RunOutOfMemoryKeepsTheStepsBefore) {
  WrapSession whole(basis(), sv_->volume, classifier(), {});
  whole.run();
  WrapSession s(basis(), sv_->volume, classifier(), {});
  detail::failCacheAllocationForTesting(6);  // the run's basis keyframe, then one code block per step
  const RunSummary sum = s.run();
  detail::failCacheAllocationForTesting(-1);
  EXPECT_TRUE(sum.outOfMemory);
  EXPECT_FALSE(sum.converged);
  ASSERT_EQ(sum.stepsComputed, s.stepCount() - 1);
  EXPECT_GE(s.stepCount(), 4u);
  EXPECT_LE(s.stepCount(), 7u);
  for (std::size_t i = 0; i < s.stepCount(); ++i) {
    std::vector<glm::vec3> a, b;
    s.positionsAt(i, a);
    whole.positionsAt(i, b);
    EXPECT_TRUE(sameBits(a, b)) << "step " << i;
    EXPECT_EQ(s.statesAt(i), whole.statesAt(i)) << "step " << i;
  }
  const std::size_t last = s.stepCount() - 1;
  EXPECT_EQ(s.tighten(last), last + 1);
  const RunSummary again = s.run();
  EXPECT_FALSE(again.outOfMemory);
  ASSERT_EQ(s.stepCount(), whole.stepCount());
  std::vector<glm::vec3> a, b;
  s.positionsAt(s.stepCount() - 1, a);
  whole.positionsAt(whole.stepCount() - 1, b);
  EXPECT_TRUE(sameBits(a, b));
}

// The run says when Prevent Intersections stalls a contracting mesh (over half the vertices
// sent back, step after step), and only then.
// Tighten Mesh running out of memory while storing its result: one typed error that says what
// is left, the session consistent at the step it started from, and the next Tighten works.
TEST_F(SphereWrap, TightenOutOfMemoryIsAResourceErrorAndKeepsTheStepItStartedFrom) {
  WrapSession s(basis(), sv_->volume, classifier(), {});
  s.run();
  ASSERT_GT(s.stepCount(), 12u);
  std::vector<glm::vec3> before, after;
  s.positionsAt(10, before);
  detail::failCacheAllocationForTesting(0);
  try {
    s.tighten(10);
    ADD_FAILURE() << "no error";
  } catch (const ResourceError& e) {
    EXPECT_NE(std::string(e.what()).find("the steps after step 10 were discarded"), std::string::npos) << e.what();
  }
  detail::failCacheAllocationForTesting(-1);
  ASSERT_EQ(s.stepCount(), 11u);
  s.positionsAt(10, after);
  EXPECT_TRUE(sameBits(before, after));
  EXPECT_EQ(s.tighten(10), 11u);
  EXPECT_EQ(s.stepCount(), 12u);
}

TEST(WrapGuardStall, RunReportsWhereTheGuardStalledTheMesh) {
  const test::ContractingTorus t;
  DeformParams on;
  on.preventIntersections = true;
  on.maxSteps = 20;
  WrapSession s(t.basis, t.volume, Classifier(TargetRange{128, 255}), on);
  const RunSummary sum = s.run();
  ASSERT_GT(sum.guardStalledAt, 0u);
  // The five steps from there each sent back over half the vertices, the step before did not.
  const std::size_t nv = t.basis.positions.size();
  for (std::size_t k = sum.guardStalledAt; k < sum.guardStalledAt + RunSummary::kGuardStallSteps; ++k)
    EXPECT_GT(2 * s.statsAt(k).reverted, nv) << "step " << k;
  EXPECT_LE(2 * s.statsAt(sum.guardStalledAt - 1).reverted, nv);
  EXPECT_LT(sum.guardStalledAt, 15u);
  DeformParams off = on;
  off.preventIntersections = false;
  WrapSession plain(t.basis, t.volume, Classifier(TargetRange{128, 255}), off);
  EXPECT_EQ(plain.run().guardStalledAt, 0u);
}

TEST_F(SphereWrap, BadInputGivesClearErrors) {
  DeformParams p;
  p.elasticity = 2.0;
  try {
    WrapSession s(basis(), sv_->volume, classifier(), p);
    FAIL() << "elasticity 2 accepted";
  } catch (const ValueError& e) {
    EXPECT_NE(std::string(e.what()).find("elasticity"), std::string::npos) << e.what();
  }
  p = {};
  p.permeability = -0.1;
  EXPECT_THROW(WrapSession(basis(), sv_->volume, classifier(), p), ValueError);
  EXPECT_THROW(Classifier(TargetRange{200.0, 100.0}), ValueError);
  EXPECT_THROW(TargetRange::parse("200:100"), ValueError);
  EXPECT_THROW(WrapSession(TriMesh{}, sv_->volume, classifier(), {}), ValueError);
  TriMesh far = test::boxMesh(glm::vec3(100.0f), glm::ivec3(2), 2.0f);
  EXPECT_THROW(WrapSession(std::move(far), sv_->volume, classifier(), {}), ValueError);
  TriMesh broken = test::boxMesh(glm::vec3(10.0f), glm::ivec3(2), 2.0f);
  broken.triangles[0].x = 100000;
  EXPECT_THROW(WrapSession(std::move(broken), sv_->volume, classifier(), {}), ValueError);
  EXPECT_THROW(parseConstraint("sideways"), ValueError);
  EXPECT_THROW(parseSnapMode("ridge"), ValueError);
}

// A thin painted slab with no target voxels: its two sides meet and pass through each
// other (thesis 3.6.3, C.5.3) unless Prevent Intersections is on.
TEST(WrapGuard, ThinSlabFoldsWithoutGuardAndNotWithIt) {
  Volume empty(Dims{40, 40, 20}, VoxelType::UInt8);
  Volume mask = empty.sameGrid(VoxelType::UInt8);
  for (int k = 8; k < 12; ++k)
    for (int j = 6; j < 34; ++j)
      for (int i = 6; i < 34; ++i) mask.setValue(i, j, k, 1);
  // A thicker half: the two halves cross at different steps, so the walls fold through.
  for (int k = 6; k < 14; ++k)
    for (int j = 6; j < 34; ++j)
      for (int i = 20; i < 34; ++i) mask.setValue(i, j, k, 1);
  auto intersections = [&](bool guard) {
    DeformParams p;
    p.preventIntersections = guard;
    p.maxSteps = 30;
    WrapSession s(painter::basisMeshFromMask(mask, 2), empty, Classifier(TargetRange{100.0, 255.0}), p);
    s.run();
    return findSelfIntersections(s.meshAt(s.stepCount() - 1)).size();
  };
  EXPECT_GT(intersections(false), 0u);
  EXPECT_EQ(intersections(true), 0u);
}

// Snapping (thesis 3.6.2) on a draped sheet over the faulted horizon (a strong trough).
TEST(WrapSnap, DrapedSheetSnapsToTheTroughWithSubSamplePrecision) {
  const SynthVolume sv = makeSynthetic("faulted-horizon", {40, 1, -1.0});
  const Dims d = sv.volume.dims();
  auto fractionOnEvent = [&](SnapMode mode) {
    DeformParams p = DeformParams::drapingDefaults();
    p.snapUp = mode;  // the sheet's normal points up (toward smaller k)
    TriMesh sheet = test::sheetMesh(0.0f, 0.0f, 3.0f, int(d.nx - 1), int(d.ny - 1), 1.0f);
    WrapSession s(std::move(sheet), sv.volume, Classifier(sv.range), p);
    s.run();
    std::vector<glm::vec3> pos;
    s.positionsAt(s.stepCount() - 1, pos);
    const auto st = s.statesAt(s.stepCount() - 1);
    // Fraction of the fixed vertices within a quarter sample of the true event. (Free
    // ones hang at the fault, where the sheet is stretched across the 10-sample throw.)
    std::size_t close = 0, fixed = 0;
    for (std::size_t v = 0; v < pos.size(); ++v) {
      if (st[v] != VertexState::Fixed) continue;
      const auto i = std::size_t(pos[v].x), j = std::size_t(pos[v].y);
      close += std::abs(double(pos[v].z) - sv.horizonK[i + std::size_t(d.nx) * j]) < 0.25;
      ++fixed;
    }
    EXPECT_GT(double(fixed) / double(pos.size()), 0.85);
    return double(close) / double(fixed);
  };
  const double snapped = fractionOnEvent(SnapMode::Trough), unsnapped = fractionOnEvent(SnapMode::None);
  EXPECT_GT(snapped, 0.97) << "unsnapped " << unsnapped;
  EXPECT_LT(unsnapped, 0.5);
}

// Open meshes (draping): a border vertex centres along the border only, so a straight
// border does not pull inward.
TEST(WrapOpen, StraightBorderDoesNotShrinkInward) {
  Volume empty(Dims{30, 30, 30}, VoxelType::UInt8);
  DeformParams p;
  p.maxSteps = 5;
  TriMesh sheet = test::sheetMesh(5.0f, 5.0f, 3.0f, 20, 20, 1.0f);
  WrapSession s(std::move(sheet), empty, Classifier(TargetRange{100.0, 255.0}), p);
  s.run();
  std::vector<glm::vec3> pos;
  s.positionsAt(s.stepCount() - 1, pos);
  // Middle vertices of the border y = 5 keep y = 5 exactly (their border neighbours share
  // it); only the corners pull in, and that reaches one vertex further per step.
  for (int i = 6; i <= 14; ++i) EXPECT_EQ(pos[std::size_t(i)].y, 5.0f) << "i=" << i;
  EXPECT_GT(pos[10 + 21 * 10].z, 3.5f);  // the sheet did move (down, along +k)
}

TEST(IterationCacheTest, RebuildsEveryStepWithKeyframesAndDeltas) {
  const std::size_t nv = 100;
  IterationCache cache(1.0);
  std::vector<glm::vec3> pos(nv, glm::vec3(0.0f));
  std::vector<VertexState> st(nv, VertexState::Free);
  cache.reset(pos, st);
  std::vector<std::vector<glm::vec3>> truth{pos};
  std::vector<std::vector<VertexState>> truthSt{st};
  for (int step = 1; step <= 50; ++step) {
    std::vector<std::uint32_t> moved, restated;
    for (std::uint32_t v = 0; v < nv; ++v)
      if ((v * 7 + std::uint32_t(step)) % 5 == 0) {
        pos[v] += glm::vec3(0.1f * float(step), 0.0f, 1.0f);
        moved.push_back(v);
        if (v % 3 == 0) {
          st[v] = st[v] == VertexState::Fixed ? VertexState::Free : VertexState::Fixed;
          restated.push_back(v);
        }
      }
    cache.append(pos, st, moved, restated, StepStats{});
    truth.push_back(pos);
    truthSt.push_back(st);
  }
  EXPECT_GT(cache.keyframeCount(), 5u);
  for (std::size_t s = 0; s < truth.size(); ++s) {
    std::vector<glm::vec3> p;
    std::vector<VertexState> q;
    cache.positionsAt(s, p);
    cache.statesAt(s, q);
    EXPECT_TRUE(sameBits(p, truth[s])) << s;
    EXPECT_EQ(q, truthSt[s]) << s;
  }
  // A step in which nothing moves (all fixed) costs only its bookkeeping.
  const std::size_t before = cache.bytes();
  for (int k = 0; k < 10; ++k) cache.append(pos, st, {}, {}, StepStats{});
  EXPECT_LT((cache.bytes() - before) / 10, 256u);
  cache.truncate(20);
  EXPECT_EQ(cache.size(), 21u);
  std::vector<glm::vec3> p;
  cache.positionsAt(20, p);
  EXPECT_TRUE(sameBits(p, truth[20]));
  EXPECT_THROW(cache.positionsAt(21, p), ValueError);
}

}  // namespace
}  // namespace surfwrap

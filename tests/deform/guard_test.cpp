// Prevent Intersections (thesis 3.6.3): the guard's result against a brute-force reference.
// The guard runs on the proposal of a step; a step without the guard from the same state gives
// that proposal, so the guarded step must equal the proposal with exactly the reference's
// vertices sent back, bit for bit, for any thread count.
#include <bit>
#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <span>
#include <tuple>
#include <unordered_map>
#include <utility>

#include <tbb/global_control.h>

#include "../../src/deform/deformer_flags.h"
#include "../../src/deform/spatial_hash.h"
#include "surfwrap/core/classification.h"
#include "surfwrap/core/error.h"
#include "surfwrap/deform/deformer.h"
#include "test_meshes.h"

using namespace surfwrap;

namespace {

bool sameBits(const glm::vec3& a, const glm::vec3& b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// The rule, pair by pair over all vertices: round 1 sends back every moved vertex that came
// closer than the radius to a vertex it shares no edge with; each further round, a moved vertex
// that came that close to one sent back in the round before (now at its previous position).
// pairRadius2(v, u): the squared radius of the pair (the same for (u, v)).
template <class PairRadius2>
std::vector<glm::vec3> referenceGuard(const std::vector<glm::vec3>& before, const std::vector<glm::vec3>& proposal,
                                      const std::set<std::pair<std::uint32_t, std::uint32_t>>& edges,
                                      const PairRadius2& pairRadius2, std::size_t& reverted) {
  const std::size_t n = before.size();
  std::vector<glm::vec3> after = proposal;
  std::vector<int> status(n, 0);  // 0 = moved and kept, 1 = sent back, 2 = did not move
  for (std::size_t v = 0; v < n; ++v)
    if (sameBits(before[v], proposal[v])) status[v] = 2;
  auto tooClose = [&](std::uint32_t v, std::uint32_t u, const glm::vec3& pv) {
    const glm::vec3 d = after[u] - pv;
    const float dn = glm::dot(d, d);
    if (dn >= pairRadius2(v, u)) return false;
    const glm::vec3 d0 = before[u] - before[v];
    if (dn >= glm::dot(d0, d0)) return false;
    return edges.count({std::min(u, v), std::max(u, v)}) == 0;
  };
  std::vector<std::uint32_t> round;
  for (std::uint32_t v = 0; v < n; ++v) {
    if (status[v] != 0) continue;
    for (std::uint32_t u = 0; u < n; ++u)
      if (u != v && tooClose(v, u, proposal[v])) {
        round.push_back(v);
        break;
      }
  }
  reverted = 0;
  for (int r = 0; r < 32 && !round.empty(); ++r) {
    for (auto v : round) {
      status[v] = 1;
      after[v] = before[v];
    }
    reverted += round.size();
    std::vector<std::uint32_t> next;
    for (std::uint32_t u = 0; u < n; ++u) {
      if (status[u] != 0) continue;
      for (auto v : round)
        // u (still moved) against v (now back at before[v]): the same test seen from u.
        if (tooClose(v, u, before[v])) {
          next.push_back(u);
          break;
        }
    }
    round.swap(next);
  }
  return after;
}

std::vector<glm::vec3> referenceGuard(const std::vector<glm::vec3>& before, const std::vector<glm::vec3>& proposal,
                                      const std::set<std::pair<std::uint32_t, std::uint32_t>>& edges, float radius,
                                      std::size_t& reverted) {
  const float r2 = radius * radius;
  return referenceGuard(before, proposal, edges, [r2](std::uint32_t, std::uint32_t) { return r2; }, reverted);
}

// DeformParams::localGuardRadius, written out: per vertex 1.1 x its RMS edge in `before` (summed
// in the topology's row order, as the engine sums) and 1.1 x its step; a pair's squared radius
// is the mean of the two squared spacings, at least the longer step's, at most the basis'
// radius `cap` squared.
std::vector<glm::vec3> referenceLocalGuard(const MeshTopology& topo, const std::vector<glm::vec3>& before,
                                           const std::vector<glm::vec3>& proposal,
                                           const std::set<std::pair<std::uint32_t, std::uint32_t>>& edges, float cap,
                                           std::size_t& reverted) {
  const float cap2 = cap * cap;
  std::vector<glm::vec2> own(before.size());
  for (std::size_t v = 0; v < before.size(); ++v) {
    float sum = 0.0f;
    for (auto u : topo.vertexNeighbours.row(v)) sum += glm::dot(before[u] - before[v], before[u] - before[v]);
    const glm::vec3 step = proposal[v] - before[v];
    own[v] = {std::min(cap2, 1.21f * (sum / float(topo.vertexNeighbours.row(v).size()))), 1.21f * glm::dot(step, step)};
  }
  auto pair = [&](std::uint32_t v, std::uint32_t u) {
    return std::min(cap2, std::max(0.5f * (own[v].x + own[u].x), std::max(own[v].y, own[u].y)));
  };
  return referenceGuard(before, proposal, edges, pair, reverted);
}

std::set<std::pair<std::uint32_t, std::uint32_t>> edgesOf(const TriMesh& mesh) {
  std::set<std::pair<std::uint32_t, std::uint32_t>> edges;
  for (const auto& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3];
      edges.insert({std::min(a, b), std::max(a, b)});
    }
  return edges;
}

struct Slab {
  Volume volume, labels;
  TriMesh mesh;
  std::set<std::pair<std::uint32_t, std::uint32_t>> edges;
  // A box 2 voxels thin: shrinking, its two large faces meet within a few steps. Jittered
  // (fixed seed) so pairs sit at all distances and cells.
  // farCopy: a second slab 1e5 voxels away, outside the volume (fixed there by the solid
  // boundary), so the points' bounding box is too large for the dense block grid and the hash
  // takes its hash table path.
  explicit Slab(bool farCopy = false) {
    volume = Volume(Dims{48, 48, 16}, VoxelType::UInt8);
    for (std::int64_t i = 0; i < volume.dims().count(); ++i) volume.setValue(i, 30.0);
    labels = classify(volume, Classifier(TargetRange{128, 255}));
    mesh = test::boxMesh(glm::vec3(6.0f, 6.0f, 6.0f), glm::ivec3(34, 30, 2), 1.0f);
    if (farCopy) {
      const auto n = std::uint32_t(mesh.positions.size());
      const std::size_t nt = mesh.triangles.size();
      for (std::uint32_t v = 0; v < n; ++v) mesh.positions.push_back(mesh.positions[v] + glm::vec3(1e5f, 0.0f, 0.0f));
      for (std::size_t t = 0; t < nt; ++t) mesh.triangles.push_back(mesh.triangles[t] + glm::uvec3(n));
    }
    std::mt19937 rng(17);
    std::uniform_real_distribution<float> jitter(-0.2f, 0.2f);
    for (auto& p : mesh.positions) p += glm::vec3(jitter(rng), jitter(rng), jitter(rng));
    edges = edgesOf(mesh);
  }
};

// The contracting torus (test_meshes.h) small enough for the brute-force reference: 96 x 24
// vertices, spacing ~1.3-1.6 voxels, so the thesis radius stalls its tube within a few steps.
struct SmallTorus {
  Volume volume, labels;
  TriMesh mesh;
  std::set<std::pair<std::uint32_t, std::uint32_t>> edges;
  SmallTorus() {
    test::ContractingTorus t(96, 24);
    volume = std::move(t.volume);
    mesh = std::move(t.basis);
    labels = classify(volume, Classifier(TargetRange{128, 255}));
    edges = edgesOf(mesh);
  }
};

// Steps a guarded deformer and one with the same parameters whose guard is skipped
// (detail::skipGuardForTesting: the same proposal, including the local radius's step cap) from
// the same states; every guarded step must be the reference applied to that proposal. Returns the vertices sent back in all (and
// in `most` the most in one step). local: DeformParams::localGuardRadius.
template <class Case>
std::size_t checkAgainstReference(const Case& s, int steps, double fixedShare, bool local = false, std::size_t* most = nullptr) {
  DeformParams on;
  on.preventIntersections = true;
  on.localGuardRadius = local;
  const DeformParams off = on;
  const MeshTopology topo = MeshTopology::build(s.mesh);
  Deformer guarded(s.mesh, s.volume, s.labels, on), plain(s.mesh, s.volume, s.labels, off);
  std::vector<VertexState> states(s.mesh.positions.size(), VertexState::Free);
  std::mt19937 rng(3);
  std::bernoulli_distribution fixed(fixedShare);
  for (auto& st : states)
    if (fixed(rng)) st = VertexState::Fixed;  // fixed vertices do not move: pairs of two are skipped
  std::vector<glm::vec3> positions = s.mesh.positions;
  std::size_t total = 0;
  for (int k = 0; k < steps; ++k) {
    guarded.setState(positions, states);
    plain.setState(positions, states);
    const StepStats st = guarded.step();
    detail::skipGuardForTesting(true);
    plain.step();
    detail::skipGuardForTesting(false);
    std::size_t expectedCount = 0;
    const auto expected = local ? referenceLocalGuard(topo, positions, plain.positions(), s.edges, float(guarded.guardRadius()), expectedCount)
                                : referenceGuard(positions, plain.positions(), s.edges, float(guarded.guardRadius()), expectedCount);
    EXPECT_EQ(st.reverted, expectedCount) << "step " << k;
    std::size_t mismatches = 0;
    for (std::size_t v = 0; v < expected.size(); ++v) mismatches += !sameBits(expected[v], guarded.positions()[v]);
    EXPECT_EQ(mismatches, 0u) << "step " << k;
    total += st.reverted;
    if (most) *most = std::max(*most, st.reverted);
    positions = guarded.positions();
    states = guarded.states();
  }
  return total;
}

}  // namespace

TEST(GuardTest, RevertedSetEqualsBruteForceReference) {
  const Slab s;
  // The slab's faces meet: the guard must have sent vertices back, in several rounds' worth.
  EXPECT_GT(checkAgainstReference(s, 6, 0.0), 100u);
}

TEST(GuardTest, RevertedSetEqualsReferenceWithFixedVertices) {
  const Slab s;
  EXPECT_GT(checkAgainstReference(s, 4, 0.3), 20u);
}

TEST(GuardTest, RevertedSetEqualsReferenceWithWidelySpreadPoints) {
  const Slab s(true);
  EXPECT_GT(checkAgainstReference(s, 4, 0.0), 100u);
}

// The local radius on the slab (spacing ~ the basis', so steps decide there) and on a
// contracting torus, which the thesis radius stalls and the local radius lets contract.
TEST(GuardTest, LocalRadiusEqualsBruteForceReference) {
  const Slab s;
  EXPECT_GT(checkAgainstReference(s, 6, 0.0, true), 100u);
  EXPECT_GT(checkAgainstReference(s, 4, 0.3, true), 20u);
  const SmallTorus t;
  std::size_t thesisMost = 0, localMost = 0;
  checkAgainstReference(t, 12, 0.0, false, &thesisMost);
  checkAgainstReference(t, 12, 0.0, true, &localMost);
  const std::size_t n = t.mesh.positions.size();
  EXPECT_GT(thesisMost, n / 2) << "the thesis radius should stall the torus";
  EXPECT_LT(localMost, n / 10) << "the local radius should let it contract";
}

// A mesh finer than the one-voxel step: the contracting torus at 320 x 80 without jitter (edges
// ~0.27-0.5 voxel, the benchmark torus's spacing). Steps `steps` times; returns the fixed share
// at the end, and counts the vertex steps longer than their RMS edge in M_i (or than a voxel)
// and those at that cap.
struct FineTorusRun {
  double fixedFraction = 0.0;
  std::size_t tooFar = 0, atCap = 0;
};
FineTorusRun runFineTorus(bool local, double elasticity, int steps) {
  const test::ContractingTorus t(320, 80, 0.0f);
  const Volume labels = classify(t.volume, Classifier(TargetRange{128, 255}));
  const MeshTopology topo = MeshTopology::build(t.basis);
  DeformParams on;
  on.preventIntersections = true;
  on.localGuardRadius = local;
  on.elasticity = elasticity;
  Deformer d(t.basis, t.volume, labels, on);
  FineTorusRun out;
  for (int k = 0; k < steps; ++k) {
    const std::vector<glm::vec3> before = d.positions();
    out.fixedFraction = d.step().fixedFraction;
    const std::vector<glm::vec3>& after = d.positions();
    for (std::size_t v = 0; v < before.size(); ++v) {
      float sum = 0.0f;
      for (auto u : topo.vertexNeighbours.row(v)) sum += glm::dot(before[u] - before[v], before[u] - before[v]);
      const float cap = std::min(1.0f, std::sqrt(sum / float(topo.vertexNeighbours.row(v).size())));
      const float moved = glm::length(after[v] - before[v]);
      out.tooFar += moved > cap * 1.0001f;
      out.atCap += moved > cap * 0.9999f && cap < 1.0f;
    }
  }
  return out;
}

// A radius from the local spacing is sound only if no vertex moves farther than it in one step
// (thesis 3.6.3): with the local radius each step is capped at the vertex's RMS edge where
// that is under the one-voxel cap. Elasticity 0.9 pushes ~0.45 voxel per step, more than the
// edges here.
TEST(GuardTest, LocalRadiusCapsEachStepAtTheRmsEdgeOnAFineMesh) {
  const FineTorusRun thesis = runFineTorus(false, 0.9, 8), local = runFineTorus(true, 0.9, 8);
  EXPECT_GT(thesis.tooFar, 0u) << "the one-voxel cap alone lets these steps pass the RMS edge";
  EXPECT_EQ(local.tooFar, 0u);
  EXPECT_GT(local.atCap, 1000u) << "the cap should have limited steps";
}

// With that cap, the local radius does not stall the fine torus either (measured at 20 steps:
// thesis radius 27% fixed, 61% of the vertices sent back in the last step; local 87%, 11%).
TEST(GuardTest, LocalRadiusDoesNotStallAFineMesh) {
  const FineTorusRun thesis = runFineTorus(false, 0.5, 20), local = runFineTorus(true, 0.5, 20);
  EXPECT_LT(thesis.fixedFraction, 0.4);
  EXPECT_GT(local.fixedFraction, 0.8);
}

TEST(GuardTest, LocalRadiusWithFixedVerticesAndSpreadPoints) {
  EXPECT_GT(checkAgainstReference(Slab(true), 4, 0.0, true), 100u);
  const SmallTorus t;
  checkAgainstReference(t, 8, 0.3, true);
}

TEST(GuardTest, SameBitsForAnyThreadCount) {
  for (bool local : {false, true}) {
  const Slab s;
  DeformParams on;
  on.preventIntersections = true;
  on.localGuardRadius = local;
  auto run = [&](int threads) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    Deformer d(s.mesh, s.volume, s.labels, on);
    std::size_t reverted = 0;
    for (int k = 0; k < 5; ++k) reverted += d.step().reverted;
    EXPECT_GT(reverted, 0u);
    return d.positions();
  };
  const auto one = run(1), two = run(2), four = run(4);
  ASSERT_EQ(one.size(), two.size());
  std::size_t diff = 0;
  for (std::size_t v = 0; v < one.size(); ++v) diff += !sameBits(one[v], two[v]) + !sameBits(one[v], four[v]);
  EXPECT_EQ(diff, 0u) << (local ? "local radius" : "thesis radius");
  }
}

// A torus contracting onto a thinner one (tube radius 6 -> 4, as the benchmark's 24 -> 16): the
// tube's circumference shrinks, the quads' free diagonals become shorter than the guard radius,
// and from the ninth step on most vertices are sent back (the guard stalls it, as documented for
// contracting bases). Those later rounds search from the moved side; they must flag exactly what
// searching from the sent-back side flags (that search is checked against the brute-force
// reference above), step by step, on one and two threads.
TEST(GuardTest, RoundsFromTheMovedSideFlagTheSameVertices) {
  const test::ContractingTorus t;
  const TriMesh& torus = t.basis;
  const Volume& volume = t.volume;
  const Volume labels = classify(volume, Classifier(TargetRange{128, 255}));
  // The jittered torus (0.12 voxel at a spacing of ~0.3-0.5) stalls with the local radius too.
  for (const bool local : {false, true})
  for (int threads : {1, 2}) {
    SCOPED_TRACE(local ? "local radius" : "thesis radius");
    DeformParams on;
    on.preventIntersections = true;
    on.localGuardRadius = local;
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    Deformer automatic(torus, volume, labels, on), sentBackSide(torus, volume, labels, on);
    const std::size_t movedSideBefore = detail::guardRoundsFromMovedSideForTesting();
    std::size_t mostReverted = 0;
    for (int k = 0; k < 14; ++k) {
      const StepStats a = automatic.step();
      detail::forceGuardRoundsFromSentBackForTesting(true);
      const StepStats b = sentBackSide.step();
      detail::forceGuardRoundsFromSentBackForTesting(false);
      ASSERT_EQ(a.reverted, b.reverted) << "step " << k;
      std::size_t diff = 0;
      for (std::size_t v = 0; v < torus.positions.size(); ++v)
        diff += !sameBits(automatic.positions()[v], sentBackSide.positions()[v]) || automatic.states()[v] != sentBackSide.states()[v];
      ASSERT_EQ(diff, 0u) << "step " << k << ", " << threads << " threads";
      mostReverted = std::max(mostReverted, a.reverted);
    }
    EXPECT_GT(mostReverted, torus.positions.size() / 2);
    EXPECT_GT(detail::guardRoundsFromMovedSideForTesting(), movedSideBefore) << "the moved side was never searched";
  }
}

// ---- The spatial hash on its own: enough points that its build runs in several parts ----
//
// The build splits the points into parts (first-point numbering: n / 16384 parts, counting
// sort: up to n / 32768), which the guard tests above (a few thousand vertices) never reach.
// Here the structure is checked against a serial reference of its documented order, and the
// pairs its forward pass meets against a plain cell-list search.

namespace {

using detail::SpatialHash;

#if defined(__SANITIZE_ADDRESS__)
constexpr std::size_t kManyPoints = 100000;  // still 6 numbering and 3 sorting parts
#else
constexpr std::size_t kManyPoints = 240000;  // 14 numbering and 7 sorting parts
#endif

// Random points on three spheres (surface-like density, ~10 neighbours within one cell), in
// random order, so that blocks' first points fall in different parts.
std::vector<glm::vec3> pointsOnSpheres(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, 1.0f);
  const glm::vec3 centres[3] = {{50.0f, 60.0f, 70.0f}, {150.0f, 60.0f, 80.0f}, {100.0f, 160.0f, 120.0f}};
  std::vector<glm::vec3> p(n);
  for (std::size_t v = 0; v < n; ++v) {
    glm::vec3 d(g(rng), g(rng), g(rng));
    d /= std::max(glm::length(d), 1e-6f);
    p[v] = centres[v % 3] + 42.0f * d;
  }
  return p;
}

std::uint64_t pairKey(std::uint32_t a, std::uint32_t b) {
  return (std::uint64_t(std::min(a, b)) << 32) | std::max(a, b);
}

bool within(const glm::vec3& a, const glm::vec3& b, float cell) {
  const glm::vec3 d = a - b;
  return glm::dot(d, d) < cell * cell;
}

// Every pair closer than `cell`, by a serial cell list keyed by 64-bit cells computed in double
// (independent of the hash's clamping and its float cell arithmetic: any grid of cells >= the
// distance finds all pairs when it looks at the 27 neighbours).
std::vector<std::uint64_t> referencePairs(const std::vector<glm::vec3>& p, float cell) {
  using Key = std::tuple<std::int64_t, std::int64_t, std::int64_t>;
  auto key = [&](const glm::dvec3& c) { return Key(std::int64_t(c.x), std::int64_t(c.y), std::int64_t(c.z)); };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      return std::size_t((std::uint64_t(std::get<0>(k)) * 0x9E3779B97F4A7C15ull) ^ (std::uint64_t(std::get<1>(k)) * 0xC2B2AE3D27D4EB4Full) ^
                         (std::uint64_t(std::get<2>(k)) * 0x165667B19E3779F9ull));
    }
  };
  std::unordered_map<Key, std::vector<std::uint32_t>, KeyHash> cells;
  std::vector<glm::dvec3> cellOf(p.size());
  for (std::uint32_t v = 0; v < p.size(); ++v) {
    // Clamped (monotone, so no pair is lost) to where doubles are exact integers and int64 holds them.
    cellOf[v] = glm::clamp(glm::floor(glm::dvec3(p[v]) / double(cell)), glm::dvec3(-1e15), glm::dvec3(1e15));
    cells[key(cellOf[v])].push_back(v);
  }
  std::vector<std::uint64_t> out;
  for (std::uint32_t v = 0; v < p.size(); ++v)
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = cells.find(key(cellOf[v] + glm::dvec3(dx, dy, dz)));
          if (it == cells.end()) continue;
          for (auto u : it->second)
            if (u > v && within(p[u], p[v], cell)) out.push_back(pairKey(u, v));
        }
  std::sort(out.begin(), out.end());
  return out;
}

// The pairs closer than `cell` that forEachCellForward meets (own slot i against every later
// slot of the cell's ranges), with repeats kept: each pair must come exactly once.
std::vector<std::uint64_t> forwardPairs(const SpatialHash& h, const std::vector<glm::vec3>& p, float cell) {
  std::vector<std::uint64_t> out;
  std::vector<std::uint32_t> slots;
  h.forEachCellForward(0, h.blockCount(), [&](std::uint32_t nOwn, const SpatialHash::SlotRange* ranges, int count, std::uint32_t total) {
    slots.clear();
    for (int k = 0; k < count; ++k)
      for (std::uint32_t s = ranges[k].begin; s < ranges[k].end; ++s) slots.push_back(s);
    EXPECT_EQ(slots.size(), total);
    for (std::uint32_t i = 0; i < nOwn; ++i)
      for (std::size_t j = i + 1; j < slots.size(); ++j) {
        const std::uint32_t v = h.pointAt(slots[i]), u = h.pointAt(slots[j]);
        if (within(p[u], p[v], cell)) out.push_back(pairKey(u, v));
      }
  });
  std::sort(out.begin(), out.end());
  return out;
}

// The documented slot order, serially: by block (numbered in order of first appearance), cell
// within the block (x + 4y + 16z), point index. Cells as the hash computes them for in-range
// points (floor of p * (1 / cell) in float).
std::vector<std::uint32_t> referenceOrder(const std::vector<glm::vec3>& p, float cell) {
  const float inv = 1.0f / cell;
  std::map<std::tuple<int, int, int>, std::uint32_t> blockNumber;
  std::vector<std::tuple<std::uint32_t, int, std::uint32_t>> keyed(p.size());
  for (std::uint32_t v = 0; v < p.size(); ++v) {
    const glm::ivec3 c(int(std::floor(p[v].x * inv)), int(std::floor(p[v].y * inv)), int(std::floor(p[v].z * inv)));
    const auto ins = blockNumber.emplace(std::tuple<int, int, int>(c.x >> 2, c.y >> 2, c.z >> 2), std::uint32_t(blockNumber.size()));
    keyed[v] = {ins.first->second, (c.x & 3) | ((c.y & 3) << 2) | ((c.z & 3) << 4), v};
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<std::uint32_t> order(p.size());
  for (std::size_t s = 0; s < p.size(); ++s) order[s] = std::get<2>(keyed[s]);
  return order;
}

// Builds the hash over p (with every third point marked) and checks the structure, the
// forward pairs and a subset of forEachNearWithPosition against the references; also that a
// single-thread build gives the same arrays.
void checkHash(const std::vector<glm::vec3>& p, float cell, bool inRange) {
  std::vector<std::uint8_t> marks(p.size());
  for (std::size_t v = 0; v < p.size(); ++v) marks[v] = v % 3 == 0 ? 4 : 1;
  SpatialHash h;
  h.build(p, cell, marks, 4);
  const std::size_t n = p.size();
  if (inRange) {
    const auto expected = referenceOrder(p, cell);
    std::size_t wrong = 0;
    for (std::size_t s = 0; s < n; ++s) wrong += h.order()[s] != expected[s];
    EXPECT_EQ(wrong, 0u) << "slot order";
  }
  std::size_t wrongCopy = 0;
  for (std::size_t s = 0; s < n; ++s) {
    const std::uint32_t v = h.order()[s];
    wrongCopy += !sameBits(glm::vec3(h.xs()[s], h.ys()[s], h.zs()[s]), p[v]);
    wrongCopy += h.tags()[s] != std::int32_t(v % 3 == 0 ? v | 0x80000000u : v);
  }
  EXPECT_EQ(wrongCopy, 0u) << "positions / tags per slot";

  const auto ref = referencePairs(p, cell);
  const auto got = forwardPairs(h, p, cell);
  EXPECT_GT(ref.size(), n / 2) << "test points too sparse to mean anything";
  EXPECT_EQ(std::adjacent_find(ref.begin(), ref.end()), ref.end()) << "reference met a pair twice";
  EXPECT_EQ(std::adjacent_find(got.begin(), got.end()), got.end()) << "a pair was met twice";
  EXPECT_EQ(got.size(), ref.size());
  EXPECT_TRUE(got == ref) << "forward pairs differ from the cell-list reference";

  // Queries: every point within `cell` of a query point is passed (a superset is allowed).
  std::vector<std::vector<std::uint32_t>> near(n);
  for (auto k : ref) {
    near[k >> 32].push_back(std::uint32_t(k));
    near[std::uint32_t(k)].push_back(std::uint32_t(k >> 32));
  }
  std::size_t missed = 0;
  SpatialHash::Cursor cur;
  for (std::size_t v = 0; v < n; v += 97) {
    std::set<std::uint32_t> seen;
    h.forEachNearWithPosition(cur, p[v], [&](std::uint32_t u, const glm::vec3& pu) {
      seen.insert(u);
      missed += !sameBits(pu, p[u]);
    });
    for (auto u : near[v]) missed += seen.count(u) == 0;
    missed += seen.count(std::uint32_t(v)) == 0;
  }
  EXPECT_EQ(missed, 0u) << "query missed a point within the cell (or passed a wrong position)";

  SpatialHash one;
  {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
    one.build(p, cell, marks, 4);
  }
  ASSERT_EQ(one.blockCount(), h.blockCount());
  EXPECT_EQ(std::memcmp(one.order(), h.order(), n * sizeof(std::uint32_t)), 0);
  EXPECT_EQ(std::memcmp(one.tags(), h.tags(), n * sizeof(std::int32_t)), 0);
}

}  // namespace

TEST(SpatialHashTest, ParallelBuildMatchesSerialReferenceDenseGrid) {
  checkHash(pointsOnSpheres(kManyPoints, 5), 1.0f, true);
}

TEST(SpatialHashTest, DenseGridCellsOfNegativeAndFractionalCoordinates) {
  // The dense grid's cells are computed eight points at a time (AVX2) where the CPU has it:
  // floor, not truncation, below zero, and cells of a size that is not a power of two. The slot
  // order is checked against std::floor per point.
  auto p = pointsOnSpheres(kManyPoints, 7);
  for (auto& q : p) q -= glm::vec3(100.3f, 110.7f, 95.1f);  // about half of each axis below 0
  checkHash(p, 0.73f, true);
}

// forEachRunNear with a reach under one cell (the guard's later rounds: 1 / 1.5) must still
// return every point within reach x cell: pairs at 0.9999 of that distance straddling cell
// boundaries (half of them along an axis, where the cell gap is the distance), near the origin
// and beyond 2^14 cells (where it falls back to a full cell).
TEST(SpatialHashTest, RunsNearWithAReachMissNoPointWithinIt) {
  const float cell = 0.75f, reach = 1.0f / 1.5f, radius = reach * cell, r2 = radius * radius;
  for (const float offset : {0.0f, 5000.0f, 30000.0f, 100000.0f}) {
    SCOPED_TRACE("offset " + std::to_string(offset));
    std::mt19937 rng(41);
    std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
    std::uniform_int_distribution<int> whole(-40, 40);
    std::vector<glm::vec3> queries, points;
    for (int k = 0; k < 4000; ++k) {
      // A query just off a cell boundary on each axis, and a partner at 0.9999 radius from it.
      const glm::vec3 q = (glm::vec3(float(whole(rng)), float(whole(rng)), float(whole(rng))) +
                           1e-4f * glm::vec3(unit(rng), unit(rng), unit(rng))) * cell + glm::vec3(offset);
      glm::vec3 dir(unit(rng), unit(rng), unit(rng));
      if (k % 2) dir = glm::vec3(0.0f), dir[k / 2 % 3] = k / 6 % 2 ? 1.0f : -1.0f;  // along an axis: the gap is the distance
      if (glm::dot(dir, dir) < 1e-6f) dir = glm::vec3(1.0f, 0.0f, 0.0f);
      queries.push_back(q);
      points.push_back(q + glm::normalize(dir) * (0.9999f * radius));
    }
    SpatialHash h;
    h.build(std::span<const glm::vec3>(points), cell);
    std::size_t within = 0;
    SpatialHash::Cursor cur;
    for (std::size_t k = 0; k < queries.size(); ++k) {
      const glm::vec3& q = queries[k];
      std::set<std::uint32_t> found;
      h.forEachRunNear(
          cur, q,
          [&](std::uint32_t s0, std::uint32_t s1) {
            for (std::uint32_t s = s0; s < s1; ++s) found.insert(h.pointAt(s));
          },
          reach);
      for (std::uint32_t u = 0; u < points.size(); ++u) {
        const glm::vec3 d = points[u] - q;
        if (glm::dot(d, d) >= r2) continue;
        ++within;
        ASSERT_TRUE(found.count(u)) << "query " << k << " missed point " << u;
      }
    }
    EXPECT_GT(within, queries.size() / 4);  // far out, rounding puts some partners outside
  }
}

TEST(SpatialHashTest, Vec4PointsIndexLikeTheirVec3) {
  // The guard indexes the deformer's (x, y, z, 0) positions as they are: the same slots, order,
  // coordinates and tags as from vec3 points, whatever w holds (here NaN, which would pull the
  // blocks' box if w were read), on the dense grid (negative and fractional coordinates, eight
  // at a time with AVX2) and on the hash table (a far cluster), NaN coordinates included.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  auto same = [&](const std::vector<glm::vec3>& p, float cell) {
    std::vector<glm::vec4> p4;
    for (const auto& q : p) p4.push_back(glm::vec4(q, nan));
    std::vector<std::uint8_t> marks(p.size());
    for (std::size_t v = 0; v < p.size(); ++v) marks[v] = std::uint8_t(v % 3 == 0);
    SpatialHash a, b;
    a.build(p, cell, marks, 1);
    b.build(std::span<const glm::vec4>(p4), cell, marks, 1);
    ASSERT_EQ(a.blockCount(), b.blockCount());
    std::size_t diff = 0;
    for (std::size_t s = 0; s < p.size(); ++s)
      diff += a.order()[s] != b.order()[s] || a.tags()[s] != b.tags()[s] ||
              std::bit_cast<std::uint32_t>(a.xs()[s]) != std::bit_cast<std::uint32_t>(b.xs()[s]) ||
              std::bit_cast<std::uint32_t>(a.ys()[s]) != std::bit_cast<std::uint32_t>(b.ys()[s]) ||
              std::bit_cast<std::uint32_t>(a.zs()[s]) != std::bit_cast<std::uint32_t>(b.zs()[s]);
    EXPECT_EQ(diff, 0u);
    EXPECT_TRUE(forwardPairs(b, p, cell) == referencePairs(p, cell));
  };
  auto dense = pointsOnSpheres(kManyPoints, 7);
  for (auto& q : dense) q -= glm::vec3(100.3f, 110.7f, 95.1f);
  same(dense, 0.73f);
  auto far = pointsOnSpheres(kManyPoints, 6);
  for (std::size_t v = 0; v < far.size(); v += 5) far[v].x += 1e5f;
  same(far, 1.0f);
  auto odd = pointsOnSpheres(20000, 9);
  odd.push_back({nan, 60.0f, 70.0f});
  odd.push_back({50.0f, 60.0f, nan});
  {
    std::vector<glm::vec4> p4;
    for (const auto& q : odd) p4.push_back(glm::vec4(q, nan));
    SpatialHash a, b;
    a.build(odd, 1.0f);
    b.build(std::span<const glm::vec4>(p4), 1.0f);
    ASSERT_EQ(a.blockCount(), b.blockCount());
    EXPECT_TRUE(std::equal(a.order(), a.order() + odd.size(), b.order()));
  }
}

TEST(SpatialHashTest, ParallelBuildMatchesSerialReferenceHashTable) {
  // A far cluster (1e5 cells away) makes the blocks' box too large for the dense grid.
  auto p = pointsOnSpheres(kManyPoints, 6);
  for (std::size_t v = 0; v < p.size(); v += 5) p[v].x += 1e5f;
  checkHash(p, 1.0f, true);
}

TEST(SpatialHashTest, HugeFiniteCoordinatesAreSafe) {
  // review s3, finding 2: coordinates of 1e12 (and beyond 2^31 cells on every axis) used to
  // overflow the dense grid's size and the cell arithmetic. Now they land in the boundary
  // cells: no exception, no out-of-bounds access (ASan), and still every close pair.
  auto p = pointsOnSpheres(3000, 7);
  const glm::vec3 far[] = {{1e12f, 1e12f, 1e12f}, {-1e12f, -1e12f, -1e12f}, {1e12f, 5.0f, -3e9f},
                           {3e9f, -2.2e9f, 4e7f}, {-FLT_MAX, FLT_MAX, 0.0f}, {4194303.5f, -4194304.5f, 8e6f}};
  for (const auto& f : far)
    for (int k = 0; k < 4; ++k) p.push_back(f + glm::vec3(0.0f, 0.25f * float(k), 0.0f));  // close in y where y is small
  for (int k = 0; k < 50; ++k) p.push_back(glm::vec3(1e12f, 1e12f, 1e12f));  // identical: all pairs at distance 0
  ASSERT_NO_THROW(checkHash(p, 1.0f, false));
  // All points far out in x: they share the boundary cells in x, so the blocks' box is small
  // and the dense grid path is taken with clamped cells.
  auto q = pointsOnSpheres(20000, 8);
  for (auto& v : q) v.x += 1e12f;
  ASSERT_NO_THROW(checkHash(q, 1.0f, false));
}

TEST(SpatialHashTest, NanAndInfiniteCoordinatesAreSafe) {
  // The blocks' box comes from a min/max over the raw coordinates, where a NaN coordinate
  // means the lowest cell: the box must still hold every point's block (no out-of-bounds
  // access under ASan) and every close pair of the finite points must still be met.
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  auto withOdd = [&](std::vector<glm::vec3> p, const std::vector<glm::vec3>& odd) {
    const auto ref = referencePairs(p, 1.0f);  // the finite points come first, indices unchanged
    p.insert(p.end(), odd.begin(), odd.end());
    SpatialHash h;
    h.build(p, 1.0f);
    EXPECT_TRUE(forwardPairs(h, p, 1.0f) == ref);
    std::size_t seen = 0;
    SpatialHash::Cursor cur;
    for (std::size_t v = 0; v < p.size(); v += 7) h.forEachNearWithPosition(cur, p[v], [&](std::uint32_t, const glm::vec3&) { ++seen; });
    EXPECT_GT(seen, 0u);
  };
  const auto base = pointsOnSpheres(20000, 9);
  withOdd(base, {{nan, 60.0f, 70.0f}, {50.0f, nan, 70.0f}, {50.0f, 60.0f, nan}, {nan, nan, nan}});
  withOdd(base, {{inf, 60.0f, 70.0f}, {-inf, 60.0f, 70.0f}, {50.0f, -inf, inf}, {nan, -inf, inf}});
  // Every point NaN in z (an axis without a number): all in the lowest z cell.
  auto flat = pointsOnSpheres(20000, 10);
  std::vector<glm::vec3> flatNan;
  for (const auto& q : flat) flatNan.push_back({q.x, q.y, nan});
  SpatialHash h;
  ASSERT_NO_THROW(h.build(flatNan, 1.0f));
  std::size_t met = 0;
  h.forEachCellForward(0, h.blockCount(), [&](std::uint32_t, const SpatialHash::SlotRange*, int, std::uint32_t total) { met += total; });
  EXPECT_GE(met, flatNan.size());
}

TEST(SpatialHashTest, TooManyPointsIsValueError) {
  // 2^31 points need 24 GiB, so the span only claims them: build must refuse before reading.
  static const glm::vec3 dummy{};
  const std::span<const glm::vec3> huge(&dummy, std::size_t(1) << 31);
  SpatialHash h;
  EXPECT_THROW(h.build(huge, 1.0f), ValueError);
}

// ---- The SSE2 round 1 (what machines without AVX2 run) ----

namespace {
struct ForceSse2 {
  ForceSse2() { detail::forceGuardSse2ForTesting(true); }
  ~ForceSse2() { detail::forceGuardSse2ForTesting(false); }
};
}  // namespace

TEST(GuardTest, Sse2PathEqualsBruteForceReference) {
  const ForceSse2 force;
  const Slab s, far(true);
  EXPECT_GT(checkAgainstReference(s, 6, 0.0), 100u);
  EXPECT_GT(checkAgainstReference(s, 4, 0.3), 20u);
  EXPECT_GT(checkAgainstReference(far, 4, 0.0), 100u);
  EXPECT_GT(checkAgainstReference(s, 6, 0.0, true), 100u);
  checkAgainstReference(SmallTorus(), 12, 0.0, true);
}

TEST(GuardTest, Sse2PathSameBitsAsDefaultPath) {
  for (bool local : {false, true}) {
  const Slab s;
  DeformParams on;
  on.preventIntersections = true;
  on.localGuardRadius = local;
  auto run = [&](bool sse2) {
    detail::forceGuardSse2ForTesting(sse2);
    Deformer d(s.mesh, s.volume, s.labels, on);
    std::size_t reverted = 0;
    for (int k = 0; k < 8; ++k) reverted += d.step().reverted;
    detail::forceGuardSse2ForTesting(false);
    EXPECT_GT(reverted, 100u);
    return std::make_pair(d.positions(), d.states());
  };
  const auto def = run(false), sse = run(true);
  ASSERT_EQ(def.first.size(), sse.first.size());
  std::size_t diff = 0;
  for (std::size_t v = 0; v < def.first.size(); ++v)
    diff += !sameBits(def.first[v], sse.first[v]) + (def.second[v] != sse.second[v]);
  EXPECT_EQ(diff, 0u) << (local ? "local radius" : "thesis radius");
  }
}

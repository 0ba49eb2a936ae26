// Prevent Intersections (thesis 3.6.3): the guard's result against a brute-force reference.
// The guard runs on the proposal of a step; a step without the guard from the same state gives
// that proposal, so the guarded step must equal the proposal with exactly the reference's
// vertices sent back, bit for bit, for any thread count.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <set>
#include <utility>

#include <tbb/global_control.h>

#include "surfwrap/core/classification.h"
#include "surfwrap/deform/deformer.h"
#include "test_meshes.h"

using namespace surfwrap;

namespace {

bool sameBits(const glm::vec3& a, const glm::vec3& b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// The rule, pair by pair over all vertices: round 1 sends back every moved vertex that came
// closer than the radius to a vertex it shares no edge with; each further round, a moved vertex
// that came that close to one sent back in the round before (now at its previous position).
std::vector<glm::vec3> referenceGuard(const std::vector<glm::vec3>& before, const std::vector<glm::vec3>& proposal,
                                      const std::set<std::pair<std::uint32_t, std::uint32_t>>& edges, float radius,
                                      std::size_t& reverted) {
  const std::size_t n = before.size();
  const float r2 = radius * radius;
  std::vector<glm::vec3> after = proposal;
  std::vector<int> status(n, 0);  // 0 = moved and kept, 1 = sent back, 2 = did not move
  for (std::size_t v = 0; v < n; ++v)
    if (sameBits(before[v], proposal[v])) status[v] = 2;
  auto tooClose = [&](std::uint32_t v, std::uint32_t u, const glm::vec3& pv) {
    const glm::vec3 d = after[u] - pv;
    const float dn = glm::dot(d, d);
    if (dn >= r2) return false;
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
    for (const auto& t : mesh.triangles)
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = t[k], b = t[(k + 1) % 3];
        edges.insert({std::min(a, b), std::max(a, b)});
      }
  }
};

// Steps a guarded and an unguarded deformer from the same states; every guarded step must be
// the reference applied to the unguarded proposal. Returns the vertices sent back in all.
std::size_t checkAgainstReference(const Slab& s, int steps, double fixedShare) {
  DeformParams on, off;
  on.preventIntersections = true;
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
    plain.step();
    std::size_t expectedCount = 0;
    const auto expected = referenceGuard(positions, plain.positions(), s.edges, float(guarded.guardRadius()), expectedCount);
    EXPECT_EQ(st.reverted, expectedCount) << "step " << k;
    std::size_t mismatches = 0;
    for (std::size_t v = 0; v < expected.size(); ++v) mismatches += !sameBits(expected[v], guarded.positions()[v]);
    EXPECT_EQ(mismatches, 0u) << "step " << k;
    total += st.reverted;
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

TEST(GuardTest, SameBitsForAnyThreadCount) {
  const Slab s;
  DeformParams on;
  on.preventIntersections = true;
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
  EXPECT_EQ(diff, 0u);
}

// Prevent Intersections (thesis 3.6.3): the guard a deformation pass runs on its proposal.
#include <algorithm>
#include <atomic>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "deformer_flags.h"
#include "spatial_hash.h"
#include "surfwrap/deform/deformer.h"

namespace surfwrap {

using namespace detail;

std::size_t Deformer::guardIntersections(const std::vector<glm::vec3>& before, std::vector<glm::vec3>& after,
                                         std::vector<VertexState>& afterStates,
                                         const std::vector<VertexState>& beforeStates,
                                         std::vector<std::uint8_t>& flags) {
  // thesis 3.6.3: a vertex that came closer than the guard radius to a vertex it shares
  // no edge with goes back to its previous position. "Came closer" (distance shrank) lets
  // pairs that start close, e.g. split corner vertices of a cell mesh, move apart freely.
  const std::size_t nv = before.size();
  const float radius = float(guardRadius_);
  if (!(radius > 0.0f)) return 0;
  const float r2 = radius * radius;
  // The hash and the flags are reused between steps: rebuilding their buffers every step cost
  // more in page faults (tens of MB per step on 1M vertices) than the queries.
  if (!guardHash_) guardHash_ = {new detail::SpatialHash, [](detail::SpatialHash* h) { delete h; }};
  detail::SpatialHash& hash = *guardHash_;
  hash.build(after, before, radius);
  guardFlags_.assign(nv, 0);
  auto flag = [&](std::size_t v) { return std::atomic_ref<std::uint8_t>(guardFlags_[v]); };
  auto adjacent = [&](std::uint32_t v, std::uint32_t u) {
    for (auto w : topo_.vertexNeighbours.row(v))
      if (w == u) return true;
    return false;
  };
  auto tooClose = [&](std::uint32_t v, std::uint32_t u, const glm::vec3& pv, const glm::vec3& pu, const glm::vec3& bv,
                      const glm::vec3& bu) {
    if (u == v) return false;
    const glm::vec3 d = pu - pv;
    const float dn = glm::dot(d, d);
    if (dn >= r2) return false;
    const glm::vec3 d0 = bu - bv;
    if (dn >= glm::dot(d0, d0)) return false;
    return !adjacent(v, u);
  };
  // Vertices flagged (0 -> 1) are collected per task and sorted: the set is a pure function of
  // the positions, so the sorted list is the same for any thread count, and each round costs
  // what it flags instead of a scan of every vertex.
  tbb::enumerable_thread_specific<std::vector<std::uint32_t>> found;
  auto take = [&](std::vector<std::uint32_t>& out) {
    out.clear();
    for (auto& f : found) {
      out.insert(out.end(), f.begin(), f.end());
      f.clear();
    }
    std::sort(out.begin(), out.end());
  };
  // Round 1: every vertex that moved checks the new positions around it, cell by cell: the
  // points of a cell share one neighbourhood, read once from contiguous runs of the hash
  // (which holds after[u] and before[u] side by side), instead of one scattered query per
  // vertex. tooClose is symmetric, so a pair of two moved vertices is tested once, from the
  // lower index, and flags both; a vertex that did not move is never the tested side, so
  // pairs with one are tested from the moved side, which alone is flagged (as before).
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, hash.blockCount(), 16), [&](const tbb::blocked_range<std::size_t>& r) {
    std::vector<std::uint32_t>& mine = found.local();
    hash.forEachCell(r.begin(), r.end(), [&](std::uint32_t own0, std::uint32_t own1,
                                              const detail::SpatialHash::SlotRange* ranges, int count) {
      for (std::uint32_t i = own0; i < own1; ++i) {
        const std::uint32_t v = hash.pointAt(i);
        if (!(flags[v] & kMoved)) continue;
        const glm::vec3 pv = hash.positionAt(i), bv = hash.extraAt(i);
        bool hit = false;
        for (int k = 0; k < count; ++k)
          for (std::uint32_t s = ranges[k].begin; s < ranges[k].end; ++s) {
            const std::uint32_t u = hash.pointAt(s);
            const bool uMoved = (flags[u] & kMoved) != 0;
            if (u < v && uMoved) continue;  // tested from u
            if (!tooClose(v, u, pv, hash.positionAt(s), bv, hash.extraAt(s))) continue;
            hit = true;
            std::uint8_t expected = 0;
            if (uMoved && flag(u).compare_exchange_strong(expected, 1, std::memory_order_relaxed)) mine.push_back(u);
          }
        std::uint8_t expected = 0;
        if (hit && flag(v).compare_exchange_strong(expected, 1, std::memory_order_relaxed)) mine.push_back(v);
      }
    });
  });
  std::size_t total = 0;
  std::vector<std::uint32_t> reverted;
  take(reverted);
  for (int round = 0; round < 32 && !reverted.empty(); ++round) {
    for (auto v : reverted) {
      flag(v).store(2, std::memory_order_relaxed);  // 2 = already sent back
      after[v] = before[v];
      afterStates[v] = beforeStates[v] == VertexState::Fixed ? VertexState::Fixed : VertexState::Free;
      flags[v] = std::uint8_t((flags[v] & ~(kMoved | kSnapped | kStateChanged)) | kReverted);
      if (afterStates[v] != beforeStates[v]) flags[v] |= kStateChanged;
    }
    total += reverted.size();
    // A vertex sent back may now be too close to a neighbour that stayed moved: flag those
    // too (the hash still holds the moved ones at their new positions, which is current).
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, reverted.size(), 256), [&](const tbb::blocked_range<std::size_t>& r) {
      std::vector<std::uint32_t>& mine = found.local();
      for (std::size_t k = r.begin(); k < r.end(); ++k) {
        const std::uint32_t v = reverted[k];
        hash.forEachNear(before[v], [&](std::uint32_t u) {
          if (u == v || flag(u).load(std::memory_order_relaxed) != 0 || !(flags[u] & kMoved)) return;
          const glm::vec3 d = after[u] - before[v];
          const float dn = glm::dot(d, d);
          if (dn >= r2) return;
          const glm::vec3 d0 = before[u] - before[v];
          if (dn >= glm::dot(d0, d0) || adjacent(v, u)) return;
          std::uint8_t expected = 0;
          if (flag(u).compare_exchange_strong(expected, 1, std::memory_order_relaxed)) mine.push_back(u);
        });
      }
    });
    take(reverted);
  }
  return total;
}

}  // namespace surfwrap

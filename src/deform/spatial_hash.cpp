#include "spatial_hash.h"

#include <bit>

#include <tbb/parallel_for.h>

namespace surfwrap::detail {

void SpatialHash::build(std::span<const glm::vec3> points, float cell) {
  inv_ = 1.0f / cell;
  const std::size_t n = points.size();
  pointCell_.resize(n);
  pointBlock_.resize(n);
  pointLocal_.resize(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t v = r.begin(); v < r.end(); ++v) {
      const glm::ivec3 q = cellOf(points[v]);
      pointBlock_[v] = pack(glm::ivec3(q.x >> 2, q.y >> 2, q.z >> 2));
      pointLocal_[v] = std::uint8_t((q.x & 3) | ((q.y & 3) << 2) | ((q.z & 3) << 4));
    }
  });
  // Blocks are at most n; a surface fills a block with several points, so n/4 slots
  // (load <= 0.5 for n/8 blocks) usually suffice; grow if not.
  std::size_t capacity = std::bit_ceil(std::max<std::size_t>(64, n / 2));
  for (;;) {
    shift_ = 64 - std::countr_zero(capacity);
    slotMask_ = capacity - 1;
    keys_.assign(capacity, kEmpty);
    blockOfSlot_.assign(capacity, -1);
    std::size_t blocks = 0;
    bool full = false;
    std::uint64_t lastKey = kEmpty;
    std::int32_t lastBlock = -1;
    for (std::size_t v = 0; v < n && !full; ++v) {
      const std::uint64_t key = pointBlock_[v];
      if (key != lastKey) {
        std::size_t s = slotOf(key);
        while (keys_[s] != kEmpty && keys_[s] != key) s = (s + 1) & slotMask_;
        if (keys_[s] == kEmpty) {
          if (2 * (blocks + 1) > capacity) {
            full = true;
            break;
          }
          keys_[s] = key;
          blockOfSlot_[s] = std::int32_t(blocks++);
        }
        lastKey = key;
        lastBlock = blockOfSlot_[s];
      }
      pointCell_[v] = std::uint32_t(lastBlock) * 64u + pointLocal_[v];
    }
    if (!full) {
      // Counting sort by cell, stable in point index (so identical for any thread count).
      cellStart_.assign(blocks * 64 + 1, 0);
      for (std::size_t v = 0; v < n; ++v) ++cellStart_[pointCell_[v] + 1];
      for (std::size_t c = 1; c < cellStart_.size(); ++c) cellStart_[c] += cellStart_[c - 1];
      order_.resize(n);
      sorted_.resize(n);
      scatter_.assign(cellStart_.begin(), cellStart_.end() - 1);
      for (std::size_t v = 0; v < n; ++v) {
        const std::uint32_t at = scatter_[pointCell_[v]]++;
        order_[at] = std::uint32_t(v);
        sorted_[at] = points[v];
      }
    }
    if (!full) return;
    capacity *= 4;
  }
}

}  // namespace surfwrap::detail

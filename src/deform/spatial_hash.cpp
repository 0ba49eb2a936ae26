#include "spatial_hash.h"

#include <bit>

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

namespace surfwrap::detail {

void SpatialHash::build(std::span<const glm::vec3> points, float cell) { build(points, {}, cell); }

void SpatialHash::build(std::span<const glm::vec3> points, std::span<const glm::vec3> extra, float cell) {
  inv_ = 1.0f / cell;
  const std::size_t n = points.size();
  pointCell_.resize(n);
  pointBlock_.resize(n);
  pointLocal_.resize(n);
  // Bounding box of the points' blocks (min/max are exact, so any split gives the same box).
  struct Box {
    glm::ivec3 lo{INT32_MAX}, hi{INT32_MIN};
  };
  const Box box = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n, 8192), Box{},
      [&](const tbb::blocked_range<std::size_t>& r, Box b) {
        for (std::size_t v = r.begin(); v < r.end(); ++v) {
          const glm::ivec3 q = cellOf(points[v]);
          const glm::ivec3 bq(q.x >> 2, q.y >> 2, q.z >> 2);
          b.lo = glm::min(b.lo, bq);
          b.hi = glm::max(b.hi, bq);
        }
        return b;
      },
      [](Box a, const Box& b) {
        a.lo = glm::min(a.lo, b.lo);
        a.hi = glm::max(a.hi, b.hi);
        return a;
      });
  dense_.clear();
  if (n > 0) {
    const glm::i64vec3 dims = glm::i64vec3(box.hi) - glm::i64vec3(box.lo) + glm::i64vec3(1);
    const std::int64_t count = dims.x * dims.y * dims.z;
    if (count <= std::max<std::int64_t>(std::int64_t(4 * n), 1 << 16)) {
      denseLo_ = box.lo;
      denseDims_ = glm::ivec3(dims);
      dense_.assign(std::size_t(count), -1);
    }
  }
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t v = r.begin(); v < r.end(); ++v) {
      const glm::ivec3 q = cellOf(points[v]);
      const glm::ivec3 bq(q.x >> 2, q.y >> 2, q.z >> 2);
      if (!dense_.empty()) {
        const glm::ivec3 d = bq - denseLo_;
        pointBlock_[v] = std::uint64_t(d.x) + std::uint64_t(denseDims_.x) * (std::uint64_t(d.y) + std::uint64_t(denseDims_.y) * std::uint64_t(d.z));
      } else {
        pointBlock_[v] = pack(bq);
      }
      pointLocal_[v] = std::uint8_t((q.x & 3) | ((q.y & 3) << 2) | ((q.z & 3) << 4));
    }
  });
  auto sortByCell = [&](std::size_t blocks) {
    // Counting sort by cell, stable in point index (so identical for any thread count).
    cellStart_.assign(blocks * 64 + 1, 0);
    for (std::size_t v = 0; v < n; ++v) ++cellStart_[pointCell_[v] + 1];
    for (std::size_t c = 1; c < cellStart_.size(); ++c) cellStart_[c] += cellStart_[c - 1];
    order_.resize(n);
    sorted_.resize(n);
    sortedExtra_.resize(extra.empty() ? 0 : n);
    scatter_.assign(cellStart_.begin(), cellStart_.end() - 1);
    for (std::size_t v = 0; v < n; ++v) {
      const std::uint32_t at = scatter_[pointCell_[v]]++;
      order_[at] = std::uint32_t(v);
      sorted_[at] = points[v];
      if (!extra.empty()) sortedExtra_[at] = extra[v];
    }
  };
  if (!dense_.empty()) {
    // Block numbers in order of first appearance, as the hash table path assigns them.
    std::size_t blocks = 0;
    blockCoord_.clear();
    for (std::size_t v = 0; v < n; ++v) {
      std::int32_t& b = dense_[std::size_t(pointBlock_[v])];
      if (b < 0) {
        b = std::int32_t(blocks++);
        const glm::ivec3 q = cellOf(points[v]);
        blockCoord_.push_back(glm::ivec3(q.x >> 2, q.y >> 2, q.z >> 2));
      }
      pointCell_[v] = std::uint32_t(b) * 64u + pointLocal_[v];
    }
    sortByCell(blocks);
    return;
  }
  // Blocks are at most n; a surface fills a block with several points, so n/4 slots
  // (load <= 0.5 for n/8 blocks) usually suffice; grow if not.
  std::size_t capacity = std::bit_ceil(std::max<std::size_t>(64, n / 2));
  for (;;) {
    shift_ = 64 - std::countr_zero(capacity);
    slotMask_ = capacity - 1;
    keys_.assign(capacity, kEmpty);
    blockOfSlot_.assign(capacity, -1);
    std::size_t blocks = 0;
    blockCoord_.clear();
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
          const glm::ivec3 q = cellOf(points[v]);
          blockCoord_.push_back(glm::ivec3(q.x >> 2, q.y >> 2, q.z >> 2));
        }
        lastKey = key;
        lastBlock = blockOfSlot_[s];
      }
      pointCell_[v] = std::uint32_t(lastBlock) * 64u + pointLocal_[v];
    }
    if (!full) {
      sortByCell(blocks);
      return;
    }
    capacity *= 4;
  }
}

}  // namespace surfwrap::detail

#pragma once
// Uniform-grid spatial hash over points, for the proximity spheres of Prevent
// Intersections (thesis 3.6.3). Internal to the deform layer.
//
// Cells are grouped in 4x4x4 blocks; a hash table maps a block to its 64 cell heads, so
// the 27 cells around a point live in one or a few blocks (a few cache lines) instead of
// 27 scattered slots, and consecutive queries of a mesh (spatially coherent) reuse them.
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

namespace surfwrap::detail {

class SpatialHash {
public:
  /// Indexes all points with cubic cells of side `cell` (> 0). Serial insertion in index
  /// order, so the structure (and every query) is the same for any thread count.
  void build(std::span<const glm::vec3> points, float cell);

  /// Calls f(u) for every indexed point u in the 27 cells around p (a superset of the
  /// points within `cell` of p).
  template <class F> void forEachNear(const glm::vec3& p, F&& f) const {
    const glm::ivec3 c = cellOf(p);
    // The 3x3x3 cells span at most 2 blocks per axis: look each block up once.
    const glm::ivec3 b0((c.x - 1) >> 2, (c.y - 1) >> 2, (c.z - 1) >> 2);
    std::int32_t blocks[2][2][2];
    for (int z = 0; z < 2; ++z)
      for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 2; ++x) {
          const glm::ivec3 b = b0 + glm::ivec3(x, y, z);
          const bool needed = ((c.x + 1) >> 2) >= b.x && ((c.y + 1) >> 2) >= b.y && ((c.z + 1) >> 2) >= b.z;
          blocks[z][y][x] = needed ? findBlock(pack(b)) : -1;
        }
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const glm::ivec3 q = c + glm::ivec3(dx, dy, dz);
          const std::int32_t block = blocks[(q.z >> 2) - b0.z][(q.y >> 2) - b0.y][(q.x >> 2) - b0.x];
          if (block < 0) continue;
          const int local = (q.x & 3) | ((q.y & 3) << 2) | ((q.z & 3) << 4);
          for (std::int32_t u = heads_[std::size_t(block) * 64 + std::size_t(local)]; u >= 0; u = next_[std::size_t(u)])
            f(std::uint32_t(u));
        }
  }

private:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t(0);
  glm::ivec3 cellOf(const glm::vec3& p) const {
    return glm::ivec3(int(std::floor(p.x * inv_)), int(std::floor(p.y * inv_)), int(std::floor(p.z * inv_)));
  }
  static std::uint64_t pack(const glm::ivec3& c) {
    constexpr std::uint64_t mask = (1u << 21) - 1, bias = 1u << 20;
    return ((std::uint64_t(c.x) + bias) & mask) | (((std::uint64_t(c.y) + bias) & mask) << 21) |
           (((std::uint64_t(c.z) + bias) & mask) << 42);
  }
  std::size_t slotOf(std::uint64_t key) const { return std::size_t((key * 0x9E3779B97F4A7C15ull) >> shift_); }
  std::int32_t findBlock(std::uint64_t key) const {
    for (std::size_t s = slotOf(key);; s = (s + 1) & slotMask_) {
      if (keys_[s] == key) return blockOfSlot_[s];
      if (keys_[s] == kEmpty) return -1;
    }
  }

  float inv_ = 1.0f;
  int shift_ = 63;
  std::size_t slotMask_ = 0;
  std::vector<std::uint64_t> keys_;         // block keys, open addressing
  std::vector<std::int32_t> blockOfSlot_;   // block index per slot
  std::vector<std::int32_t> heads_;         // 64 cell heads per block
  std::vector<std::int32_t> next_;          // per point: next point in its cell
  std::vector<std::uint64_t> pointBlock_;
  std::vector<std::uint8_t> pointLocal_;
};

}  // namespace surfwrap::detail

#pragma once
// Uniform-grid spatial hash over points, for the proximity spheres of Prevent
// Intersections (thesis 3.6.3). Internal to the deform layer.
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
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const std::int32_t head = find(pack(c + glm::ivec3(dx, dy, dz)));
          for (std::int32_t u = head; u >= 0; u = next_[std::size_t(u)]) f(std::uint32_t(u));
        }
  }

  std::size_t bytes() const { return keys_.capacity() * 8 + heads_.capacity() * 4 + next_.capacity() * 4; }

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
  std::int32_t find(std::uint64_t key) const {
    for (std::size_t s = slotOf(key);; s = (s + 1) & slotMask_) {
      if (keys_[s] == key) return heads_[s];
      if (keys_[s] == kEmpty) return -1;
    }
  }

  float inv_ = 1.0f;
  int shift_ = 63;
  std::size_t slotMask_ = 0;
  std::vector<std::uint64_t> keys_;
  std::vector<std::int32_t> heads_;
  std::vector<std::int32_t> next_;
  std::vector<std::uint64_t> pointKeys_;
};

}  // namespace surfwrap::detail

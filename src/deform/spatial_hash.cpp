#include "spatial_hash.h"

#include <bit>

#include <tbb/parallel_for.h>

namespace surfwrap::detail {

void SpatialHash::build(std::span<const glm::vec3> points, float cell) {
  inv_ = 1.0f / cell;
  const std::size_t n = points.size();
  // Load factor <= 0.5 keeps probe sequences short.
  const std::size_t capacity = std::bit_ceil(std::max<std::size_t>(16, 2 * n));
  shift_ = 64 - std::countr_zero(capacity);
  slotMask_ = capacity - 1;
  keys_.assign(capacity, kEmpty);
  heads_.assign(capacity, -1);
  next_.resize(n);
  pointKeys_.resize(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t v = r.begin(); v < r.end(); ++v) pointKeys_[v] = pack(cellOf(points[v]));
  });
  for (std::size_t v = 0; v < n; ++v) {
    const std::uint64_t key = pointKeys_[v];
    std::size_t s = slotOf(key);
    while (keys_[s] != kEmpty && keys_[s] != key) s = (s + 1) & slotMask_;
    keys_[s] = key;
    next_[v] = heads_[s];
    heads_[s] = std::int32_t(v);
  }
}

}  // namespace surfwrap::detail

#include "spatial_hash.h"

#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <string>
#include <type_traits>

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#endif

#include "surfwrap/core/error.h"

namespace surfwrap::detail {

namespace {

// Part k of [0, n) split into `parts` contiguous pieces.
std::size_t partBegin(std::size_t n, std::size_t parts, std::size_t k) { return n * k / parts; }

// f(v) for each v in [v0, v1) with flag[v] != 0, in ascending order: eight flags per load, so
// a sparse array costs about one load per eight entries.
template <class F> void forEachMarked(const std::uint8_t* flag, std::size_t v0, std::size_t v1, F&& f) {
  std::size_t v = v0;
  for (; v < v1 && v % 8 != 0; ++v)
    if (flag[v]) f(v);
  // Flags are 0 or 1, so each set bit is one flag, at byte countr_zero / 8 of a little-endian load.
  for (; std::endian::native == std::endian::little && v + 8 <= v1; v += 8) {
    std::uint64_t w;
    std::memcpy(&w, flag + v, 8);
    for (; w != 0; w &= w - 1) f(v + std::size_t(std::countr_zero(w) / 8));
  }
  for (; v < v1; ++v)
    if (flag[v]) f(v);
}

template <class F> void parallelParts(std::size_t parts, F&& f) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, parts, 1), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t k = r.begin(); k < r.end(); ++k) f(k);
  });
}

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#define SURFWRAP_HASH_AVX2 1
// Eight points' dense-grid block index and cell within the block, as the per-point code of
// build() computes them (cellOf: the same multiply, clamp, truncation and floor fix-up, lane
// for lane): AVX2 lanes instead of ~40 scalar instructions per point.
__attribute__((target("avx2"))) inline void denseCellsOfEight(__m256 x, __m256 y, __m256 z, float inv, float clampLo,
                                                              float clampHi, glm::ivec3 lo, glm::ivec3 dims,
                                                              std::uint32_t* at, std::uint32_t* local) {
  const __m256 scale = _mm256_set1_ps(inv), cellLo = _mm256_set1_ps(clampLo), cellHi = _mm256_set1_ps(clampHi);
  auto cell = [&](__m256 v) __attribute__((target("avx2"))) {  // floorToInt(v * inv)
    // max returns its second operand when one is NaN: NaN -> kCellLo, as maxss does.
    const __m256 t = _mm256_min_ps(_mm256_max_ps(_mm256_mul_ps(v, scale), cellLo), cellHi);
    const __m256i i = _mm256_cvttps_epi32(t);
    return _mm256_add_epi32(i, _mm256_castps_si256(_mm256_cmp_ps(_mm256_cvtepi32_ps(i), t, _CMP_GT_OQ)));  // - (float(i) > t)
  };
  const __m256i qx = cell(x), qy = cell(y), qz = cell(z);
  const __m256i dx = _mm256_sub_epi32(_mm256_srai_epi32(qx, 2), _mm256_set1_epi32(lo.x)),
                dy = _mm256_sub_epi32(_mm256_srai_epi32(qy, 2), _mm256_set1_epi32(lo.y)),
                dz = _mm256_sub_epi32(_mm256_srai_epi32(qz, 2), _mm256_set1_epi32(lo.z));
  const __m256i index = _mm256_add_epi32(
      dx, _mm256_mullo_epi32(_mm256_set1_epi32(dims.x), _mm256_add_epi32(dy, _mm256_mullo_epi32(_mm256_set1_epi32(dims.y), dz))));
  const __m256i three = _mm256_set1_epi32(3);
  const __m256i l = _mm256_or_si256(_mm256_or_si256(_mm256_and_si256(qx, three), _mm256_slli_epi32(_mm256_and_si256(qy, three), 2)),
                                    _mm256_slli_epi32(_mm256_and_si256(qz, three), 4));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(at), index);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(local), l);
}
// x, y, z of eight vec3 from three 8-float loads: float 3k + c is coordinate c of point k.
__attribute__((target("avx2"))) void denseCellsOfEight(const glm::vec3* p, float inv, float clampLo, float clampHi,
                                                       glm::ivec3 lo, glm::ivec3 dims, std::uint32_t* at, std::uint32_t* local) {
  const float* const f = &p[0].x;
  const __m256 a = _mm256_loadu_ps(f), b = _mm256_loadu_ps(f + 8), c = _mm256_loadu_ps(f + 16);
  const __m256 x = _mm256_permutevar8x32_ps(_mm256_blend_ps(_mm256_blend_ps(a, b, 0x92), c, 0x24), _mm256_setr_epi32(0, 3, 6, 1, 4, 7, 2, 5));
  const __m256 y = _mm256_permutevar8x32_ps(_mm256_blend_ps(_mm256_blend_ps(a, b, 0x24), c, 0x49), _mm256_setr_epi32(1, 4, 7, 2, 5, 0, 3, 6));
  const __m256 z = _mm256_permutevar8x32_ps(_mm256_blend_ps(_mm256_blend_ps(a, b, 0x49), c, 0x92), _mm256_setr_epi32(2, 5, 0, 3, 6, 1, 4, 7));
  denseCellsOfEight(x, y, z, inv, clampLo, clampHi, lo, dims, at, local);
}
// x, y, z of eight vec4: points k and k + 4 share a register, a 4 x 4 transpose per half.
__attribute__((target("avx2"))) void denseCellsOfEight(const glm::vec4* p, float inv, float clampLo, float clampHi,
                                                       glm::ivec3 lo, glm::ivec3 dims, std::uint32_t* at, std::uint32_t* local) {
  const float* const f = &p[0].x;
  const __m256 a0 = _mm256_loadu2_m128(f + 16, f), a1 = _mm256_loadu2_m128(f + 20, f + 4),
               a2 = _mm256_loadu2_m128(f + 24, f + 8), a3 = _mm256_loadu2_m128(f + 28, f + 12);
  const __m256 t0 = _mm256_unpacklo_ps(a0, a1), t1 = _mm256_unpacklo_ps(a2, a3);
  const __m256 t2 = _mm256_unpackhi_ps(a0, a1), t3 = _mm256_unpackhi_ps(a2, a3);
  const __m256 x = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 y = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 z = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0));
  denseCellsOfEight(x, y, z, inv, clampLo, clampHi, lo, dims, at, local);
}
#endif

}  // namespace

void SpatialHash::build(std::span<const glm::vec3> points, float cell, std::span<const std::uint8_t> marks,
                        std::uint8_t markBits) {
  buildFrom(points, cell, marks, markBits);
}

void SpatialHash::build(std::span<const glm::vec4> points, float cell, std::span<const std::uint8_t> marks,
                        std::uint8_t markBits) {
  buildFrom(points, cell, marks, markBits);
}

template <class Point>
void SpatialHash::buildFrom(std::span<const Point> points, float cell, std::span<const std::uint8_t> marks,
                            std::uint8_t markBits) {
  const std::size_t n = points.size();
  // Point indices live in 31 bits (the tags' bit 31 is the mark) and slots in uint32.
  if (n >= (std::size_t(1) << 31))
    throw ValueError("Prevent Intersections: " + std::to_string(n) + " vertices; at most 2147483647 are supported");
  inv_ = 1.0f / cell;
  pointBlock_.resize(n);
  pointLocal_.resize(n);
  // Bounding box of the points' blocks (min/max are exact, so any split gives the same box).
  // cellOf is monotone in each coordinate (a positive scale, floor, clamp), so the box of the
  // blocks is the blocks of the coordinates' box: a min/max over the raw floats, three
  // instructions per coordinate instead of a cell per point. NaN lands in cell kCellLo
  // (floorToInt), so a NaN coordinate pulls that axis' low end there.
  struct FloatBox {
    float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    bool nan[3] = {false, false, false};
    void add(int a, float x) {  // coordinate x on axis a
      if (std::isnan(x)) {
        nan[a] = true;
      } else {
        lo[a] = std::min(lo[a], x);
        hi[a] = std::max(hi[a], x);
      }
    }
    void addLane(int a, float l, float h, float unordered) {  // a SIMD lane's min, max and NaN mask
      lo[a] = std::min(lo[a], l);
      hi[a] = std::max(hi[a], h);
      nan[a] = nan[a] || std::bit_cast<std::uint32_t>(unordered) != 0;
    }
  };
  const FloatBox fbox = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n, 16384), FloatBox{},
      [&](const tbb::blocked_range<std::size_t>& r, FloatBox b) {
        if constexpr (std::is_same_v<Point, glm::vec4>) {
          std::size_t v = r.begin();
#if defined(__SSE2__)
          // One point per step in one register (lane 3, w, is not used); NaN as below.
          __m128 lo = _mm_set1_ps(INFINITY), hi = _mm_set1_ps(-INFINITY), un = _mm_setzero_ps();
          for (; v < r.end(); ++v) {
            const __m128 x = _mm_loadu_ps(&points[v].x);
            lo = _mm_min_ps(x, lo);
            hi = _mm_max_ps(x, hi);
            un = _mm_or_ps(un, _mm_cmpunord_ps(x, x));
          }
          alignas(16) float l4[4], h4[4], u4[4];
          _mm_store_ps(l4, lo), _mm_store_ps(h4, hi), _mm_store_ps(u4, un);
          for (int a = 0; a < 3; ++a) b.addLane(a, l4[a], h4[a], u4[a]);
#endif
          for (; v < r.end(); ++v)
            for (int a = 0; a < 3; ++a) b.add(a, points[v][a]);
          return b;
        }
        const float* const f = &points[r.begin()].x;
        const std::size_t m = (r.end() - r.begin()) * 3;  // coordinates x, y, z, x, y, ...
        std::size_t k = 0;
#if defined(__SSE2__)
        // Twelve coordinates (four points) per step in three registers: lane i of register j
        // holds axis (4 j + i) mod 3. minps/maxps return their second operand for a NaN first
        // one, so NaNs never enter the box; cmpunord records them.
        __m128 lo[3], hi[3], un[3];
        for (int j = 0; j < 3; ++j) lo[j] = _mm_set1_ps(INFINITY), hi[j] = _mm_set1_ps(-INFINITY), un[j] = _mm_setzero_ps();
        for (; k + 12 <= m; k += 12)
          for (int j = 0; j < 3; ++j) {
            const __m128 x = _mm_loadu_ps(f + k + 4 * std::size_t(j));
            lo[j] = _mm_min_ps(x, lo[j]);
            hi[j] = _mm_max_ps(x, hi[j]);
            un[j] = _mm_or_ps(un[j], _mm_cmpunord_ps(x, x));
          }
        alignas(16) float l4[3][4], h4[3][4], u4[3][4];
        for (int j = 0; j < 3; ++j) _mm_store_ps(l4[j], lo[j]), _mm_store_ps(h4[j], hi[j]), _mm_store_ps(u4[j], un[j]);
        for (int j = 0; j < 3; ++j)
          for (int i = 0; i < 4; ++i) b.addLane((4 * j + i) % 3, l4[j][i], h4[j][i], u4[j][i]);
#endif
        for (; k < m; ++k) b.add(int(k % 3), f[k]);
        return b;
      },
      [](FloatBox a, const FloatBox& b) {
        for (int k = 0; k < 3; ++k)
          a.lo[k] = std::min(a.lo[k], b.lo[k]), a.hi[k] = std::max(a.hi[k], b.hi[k]), a.nan[k] = a.nan[k] || b.nan[k];
        return a;
      });
  struct Box {
    glm::ivec3 lo{INT32_MAX}, hi{INT32_MIN};
  } box;
  if (std::isfinite(inv_) && inv_ > 0.0f) {
    for (int k = 0; k < 3; ++k) {
      // An axis with no number at all (every point NaN): hi = -inf, whose cell is kCellLo too.
      box.lo[k] = (fbox.nan[k] ? int(kCellLo) : floorToInt(fbox.lo[k] * inv_)) >> 2;  // floorToInt(NaN)
      box.hi[k] = floorToInt(fbox.hi[k] * inv_) >> 2;
    }
  } else {  // a scale that is not monotone (0 * inf = NaN): the box of every point's block
    box = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, n, 8192), Box{},
        [&](const tbb::blocked_range<std::size_t>& r, Box b) {
          for (std::size_t v = r.begin(); v < r.end(); ++v) {
            const glm::ivec3 q = cellOf(glm::vec3(points[v]));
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
  }
  bool dense = false;
  if (n > 0) {
    // Each dim is at most 2^21 (cells are clamped, see floorToInt), so the product (up to 2^63)
    // is taken in double, where it cannot overflow. The dense path keeps its entries below
    // 2^31, so the uint32 index `at` below and the int32 entries (first point, then block
    // number) never overflow (review s3, findings 2 and 6).
    const glm::i64vec3 dims = glm::i64vec3(box.hi) - glm::i64vec3(box.lo) + glm::i64vec3(1);
    const double count = double(dims.x) * double(dims.y) * double(dims.z);
    const double limit = std::min(std::max(4.0 * double(n), 65536.0), 2147483647.0);
    if (count <= limit) {
      dense = true;
      denseLo_ = box.lo;
      denseDims_ = glm::ivec3(dims);
      dense_.resize(std::size_t(dims.x * dims.y * dims.z));
      parallelParts(16, [&](std::size_t k) {
        std::fill(dense_.begin() + std::ptrdiff_t(partBegin(dense_.size(), 16, k)),
                  dense_.begin() + std::ptrdiff_t(partBegin(dense_.size(), 16, k + 1)), -1);
      });
    }
  }
  if (!dense) dense_.clear();
  pointKey_.resize(dense ? 0 : n);
#if defined(SURFWRAP_HASH_AVX2)
  static const bool cpuHasAvx2 = __builtin_cpu_supports("avx2");
#endif
  // Point v lies in dense block `at`: the block's first point is an atomic minimum (within a
  // range v rises, so after the first point of a block only loads). isFirst_[v] = 1 where v
  // lowered the minimum: the block's first point is among those (when it is processed, the
  // minimum is above it or unset), and they are few (about one per block and range), so the
  // pass that finds the firsts reads the grid for them only.
  isFirst_.resize(dense ? n : 0);
  auto denseBlock = [&](std::size_t v, std::uint32_t at) {
    pointBlock_[v] = at;
    std::atomic_ref<std::int32_t> first(dense_[at]);
    std::int32_t cur = first.load(std::memory_order_relaxed);
    bool lowered = false;
    while ((cur < 0 || cur > std::int32_t(v)) && !(lowered = first.compare_exchange_weak(cur, std::int32_t(v), std::memory_order_relaxed))) {
    }
    isFirst_[v] = lowered;
  };
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    std::size_t v = r.begin();
#if defined(SURFWRAP_HASH_AVX2)
    if (dense && cpuHasAvx2) {
      for (; v + 8 <= r.end(); v += 8) {
        alignas(32) std::uint32_t at[8], local[8];
        denseCellsOfEight(&points[v], inv_, kCellLo, kCellHi, denseLo_, denseDims_, at, local);
        for (std::size_t k = 0; k < 8; ++k) {
          denseBlock(v + k, at[k]);
          pointLocal_[v + k] = std::uint8_t(local[k]);
        }
      }
    }
#endif
    for (; v < r.end(); ++v) {
      const glm::ivec3 q = cellOf(glm::vec3(points[v]));
      const glm::ivec3 bq(q.x >> 2, q.y >> 2, q.z >> 2);
      if (dense) {
        const glm::ivec3 d = bq - denseLo_;
        denseBlock(v, std::uint32_t(d.x) + std::uint32_t(denseDims_.x) * (std::uint32_t(d.y) + std::uint32_t(denseDims_.y) * std::uint32_t(d.z)));
      } else {
        pointKey_[v] = pack(bq);
      }
      pointLocal_[v] = std::uint8_t((q.x & 3) | ((q.y & 3) << 2) | ((q.z & 3) << 4));
    }
  });
  if (dense) {
    // Blocks numbered in order of first appearance (as the hash table path does, serially):
    // mesh vertex order is spatially coherent, so the cell pass then walks the mesh's own
    // arrays (edges, flags) nearly in order. A block's number = how many first points come
    // before its own: a parallel count-and-offset over the points.
    const std::size_t parts = std::clamp<std::size_t>(n / 16384, 1, 64);
    std::vector<std::uint32_t> partCount(parts + 1, 0);
    parallelParts(parts, [&](std::size_t k) {
      std::uint32_t c = 0;
      forEachMarked(isFirst_.data(), partBegin(n, parts, k), partBegin(n, parts, k + 1), [&](std::size_t v) {
        const bool f = dense_[pointBlock_[v]] == std::int32_t(v);
        isFirst_[v] = f;
        c += f;
      });
      partCount[k + 1] = c;
    });
    for (std::size_t k = 0; k < parts; ++k) partCount[k + 1] += partCount[k];
    blockCoord_.resize(partCount[parts]);
    parallelParts(parts, [&](std::size_t k) {
      std::uint32_t b = partCount[k];
      forEachMarked(isFirst_.data(), partBegin(n, parts, k), partBegin(n, parts, k + 1), [&](std::size_t v) {
        dense_[pointBlock_[v]] = std::int32_t(b);
        const glm::ivec3 q = cellOf(glm::vec3(points[v]));
        blockCoord_[b++] = glm::ivec3(q.x >> 2, q.y >> 2, q.z >> 2);
      });
    });
    sortIntoSlots(points, marks, markBits, true);
    return;
  }
  // Widely spread points: a hash table of blocks, numbered in order of first appearance.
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
      const std::uint64_t key = pointKey_[v];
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
          const glm::ivec3 q = cellOf(glm::vec3(points[v]));
          blockCoord_.push_back(glm::ivec3(q.x >> 2, q.y >> 2, q.z >> 2));
        }
        lastKey = key;
        lastBlock = blockOfSlot_[s];
      }
      pointBlock_[v] = std::uint32_t(lastBlock);
    }
    if (!full) {
      sortIntoSlots(points, marks, markBits, false);
      return;
    }
    capacity *= 4;
  }
}

template <class Point>
void SpatialHash::sortIntoSlots(std::span<const Point> points, std::span<const std::uint8_t> marks,
                                std::uint8_t markBits, bool fromDense) {
  const std::size_t n = points.size(), nb = blockCoord_.size();
  const bool withMarks = !marks.empty();
  // Level 1: counting sort by block, stable in point index: each part of the points counts
  // its blocks, and part k's points of block b go after parts < k's. Stable, so the order is
  // the same for any number of parts (and threads); the parts are only for parallelism.
  const std::size_t parts = std::clamp<std::size_t>(std::min(n / 32768, nb == 0 ? 1 : 4 * n / nb), 1, 16);
  chunkCount_.resize(parts * nb);
  parallelParts(parts, [&](std::size_t k) {
    std::uint32_t* count = chunkCount_.data() + k * nb;
    std::fill(count, count + nb, 0u);
    const std::size_t v0 = partBegin(n, parts, k), v1 = partBegin(n, parts, k + 1);
    if (fromDense)  // dense grid index -> block number, in the same pass
      for (std::size_t v = v0; v < v1; ++v) pointBlock_[v] = std::uint32_t(dense_[pointBlock_[v]]);
    for (std::size_t v = v0; v < v1; ++v) ++count[pointBlock_[v]];
  });
  blockStart_.resize(nb + 1);
  blockStart_[0] = 0;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t b = r.begin(); b < r.end(); ++b) {
      std::uint32_t t = 0;
      for (std::size_t k = 0; k < parts; ++k) t += chunkCount_[k * nb + b];
      blockStart_[b + 1] = t;
    }
  });
  for (std::size_t b = 0; b < nb; ++b) blockStart_[b + 1] += blockStart_[b];
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t b = r.begin(); b < r.end(); ++b) {
      std::uint32_t at = blockStart_[b];
      for (std::size_t k = 0; k < parts; ++k) {
        const std::uint32_t c = chunkCount_[k * nb + b];
        chunkCount_[k * nb + b] = at;
        at += c;
      }
    }
  });
  byBlock_.resize(n);
  parallelParts(parts, [&](std::size_t k) {
    std::uint32_t* cursor = chunkCount_.data() + k * nb;
    for (std::size_t v = partBegin(n, parts, k), e = partBegin(n, parts, k + 1); v < e; ++v)
      byBlock_[cursor[pointBlock_[v]]++] = std::uint32_t(v);
  });
  // Level 2, block by block: a 64-bucket counting sort by cell (stable), then the copies of
  // the positions in slot order.
  cellStart_.resize(nb * 64 + 1);
  cellStart_[nb * 64] = std::uint32_t(n);
  order_.resize(n);
  for (auto* a : {&x_, &y_, &z_}) a->resize(n + kPad);
  cellMask_.resize(nb);
  tag_.resize(n + kPad);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 64), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t b = r.begin(); b < r.end(); ++b) {
      const std::uint32_t s0 = blockStart_[b], s1 = blockStart_[b + 1];
      std::uint32_t at[65] = {};
      std::uint64_t mask = 0;
      for (std::uint32_t s = s0; s < s1; ++s) {
        const std::uint8_t l = pointLocal_[byBlock_[s]];
        ++at[l + 1];
        mask |= std::uint64_t(1) << l;
      }
      at[0] = s0;
      for (int l = 0; l < 64; ++l) {
        at[l + 1] += at[l];
        cellStart_[b * 64 + std::size_t(l)] = at[l];
      }
      for (std::uint32_t s = s0; s < s1; ++s) {
        const std::uint32_t v = byBlock_[s];
        order_[at[pointLocal_[v]]++] = v;
      }
      cellMask_[b] = mask;
      for (std::uint32_t s = s0; s < s1; ++s) {
        const std::uint32_t v = order_[s];
        const glm::vec3 p(points[v]);
        x_[s] = p.x;
        y_[s] = p.y;
        z_[s] = p.z;
        tag_[s] = std::int32_t(withMarks && (marks[v] & markBits) ? v | 0x80000000u : v);
      }
    }
  });
  for (std::size_t s = n; s < n + kPad; ++s) {
    x_[s] = y_[s] = z_[s] = 0.0f;
    tag_[s] = 0;
  }
}

}  // namespace surfwrap::detail

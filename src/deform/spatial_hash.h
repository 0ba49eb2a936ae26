#pragma once
// Uniform-grid spatial hash over points, for the proximity spheres of Prevent
// Intersections (thesis 3.6.3). Internal to the deform layer.
//
// Cells are grouped in 4x4x4 blocks; a dense grid (or, for widely spread points, a hash
// table) maps a block to its 64 cells, so the 27 cells around a point live in one or a few
// blocks instead of 27 scattered slots. The points are stored sorted by cell (CSR), each with
// a copy of its position in separate x / y / z arrays, so a query reads contiguous runs
// (4 or 8 candidates per SIMD load) instead of chasing a linked list through 1M random vertex
// slots (that pointer chase dominated Prevent Intersections).
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <climits>
#include <cstddef>
#include <span>
#include <vector>

#include <glm/glm.hpp>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace surfwrap::detail {

/// A software prefetch the compiler keeps. GCC 12 deleted whole loops of __builtin_prefetch
/// calls in round 1's look-ahead (a loop whose only effect is prefetches counts as dead), which
/// cost round 1 ~15%; a volatile asm statement is never removed.
inline void prefetchLine(const void* p) {
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
  asm volatile("prefetcht0 %0" : : "m"(*static_cast<const char*>(p)));
#else
  __builtin_prefetch(p);
#endif
}

/// Tests only: makes Prevent Intersections' round 1 take its SSE2 path even where AVX2 is
/// available (both must give the same bits), so the path non-AVX2 machines run is tested.
/// Set it between steps, not during one. Defined in deformer_guard.cpp.
void forceGuardSse2ForTesting(bool force);
/// Tests only: Prevent Intersections' later rounds always search from the vertices just sent
/// back, never from the moved side (both must flag the same set), and how many rounds have
/// searched from the moved side so far. Defined in deformer_guard.cpp.
void forceGuardRoundsFromSentBackForTesting(bool force);
std::size_t guardRoundsFromMovedSideForTesting();

class SpatialHash {
public:
  /// Indexes all points with cubic cells of side `cell` (> 0). Slots are ordered by (block,
  /// cell, point index), blocks numbered in order of first appearance (parallel counting
  /// sorts, stable), so the structure (and every query) is the same for any thread count. Per
  /// slot tag = u, with bit 31 set if marks[u] has a bit of `markBits`: a pair pass reads index
  /// and mark from one word. Throws ValueError for 2^31 points or more.
  void build(std::span<const glm::vec3> points, float cell, std::span<const std::uint8_t> marks = {},
             std::uint8_t markBits = 0);
  /// The same from (x, y, z, w) points (w is ignored): the deformer's positions as they are.
  void build(std::span<const glm::vec4> points, float cell, std::span<const std::uint8_t> marks = {},
             std::uint8_t markBits = 0);

  /// Remembers the blocks of the last query: consecutive queries of a mesh are spatially
  /// coherent, so the 8 block look-ups (random reads of the hash table, the main cost of a
  /// query on 1M points) are mostly skipped. One cursor per thread / range.
  struct Cursor {
    glm::ivec3 b0{INT32_MIN};
    std::int32_t blocks[2][2][2];
  };

  /// Calls f(u) for every indexed point u in those of the 27 cells around p that come within
  /// (1.005 x) `cell` of p (a superset of the points within `cell` of p).
  template <class F> void forEachNear(const glm::vec3& p, F&& f) const {
    Cursor cur;
    forEachNearWithPosition(cur, p, [&](std::uint32_t u, const glm::vec3&) { f(u); });
  }

  /// Same candidates, also passing the indexed position of u (as given to build()).
  template <class F> void forEachNearWithPosition(Cursor& cur, const glm::vec3& p, F&& fn) const {
    forEachRunNear(cur, p, [&](std::uint32_t s0, std::uint32_t s1) {
      for (std::uint32_t s = s0; s < s1; ++s) fn(order_[s], glm::vec3(x_[s], y_[s], z_[s]));
    });
  }

  struct SlotRange {
    std::uint32_t begin, end;
  };
  std::size_t blockCount() const { return blockCoord_.size(); }
  std::uint32_t pointAt(std::uint32_t slot) const { return order_[slot]; }
  /// Per-slot arrays (structure of arrays); xs, ys, zs and tags are readable kPad slots past
  /// the last one (for whole SIMD loads), order is not.
  static constexpr std::size_t kPad = 8;
  const std::uint32_t* order() const { return order_.data(); }
  const float* xs() const { return x_.data(); }
  const float* ys() const { return y_.data(); }
  const float* zs() const { return z_.data(); }
  const std::int32_t* tags() const { return tag_.data(); }

  /// Each pair of points in neighbouring cells once: for every non-empty cell of blocks
  /// [blockBegin, blockEnd), calls f(ownCount, ranges, count, total) where ranges[0] begins
  /// with the cell's own ownCount slots (followed by the next cell in x when it is in the same
  /// block) and the others are the non-empty slot runs of its 13 "forward" neighbours (+x, the
  /// +y row, the +z layer); total = the ranges' slots. A pair is met either inside one cell
  /// (both among the own slots) or as (own slot, later slot of the ranges) from exactly one of
  /// its two cells. Branch-free per cell: a table gives each cell's 10 row pieces (absent
  /// blocks read an empty block).
  /// `ahead(slotBegin, slotEnd, d)`, if given, is called with the slots of block b + d before
  /// block b's cells, for d = 2 and then d = 1 (to prefetch what the cells will read, in two
  /// stages: what the second stage's addresses need, then what the cells read).
  template <class F> void forEachCellForward(std::size_t blockBegin, std::size_t blockEnd, F&& f) const {
    forEachCellForward(blockBegin, blockEnd, f, [](std::uint32_t, std::uint32_t, int) {});
  }
  template <class F, class A>
  void forEachCellForward(std::size_t blockBegin, std::size_t blockEnd, F&& f, A&& ahead) const {
    static const ForwardTable table;
    static const std::uint32_t noBlock[65] = {};
    // The cell offsets of a block's 18 forward and side neighbours (offsets (x, y, z) in
    // {-1,0,1}^2 x {0,1}; 18 = none). Looked up a block ahead and prefetched: the neighbours in
    // y and z are far from the block in memory, and their look-ups missed the cache.
    auto neighbours = [&](std::size_t b, const std::uint32_t** base) {
      const glm::ivec3 bc = blockCoord_[b];
      for (int z = 0; z < 2; ++z)
        for (int y = 0; y < 3; ++y)
          for (int x = 0; x < 3; ++x) {
            const std::int32_t blk = findBlock(bc + glm::ivec3(x - 1, y - 1, z));
            base[(z * 3 + y) * 3 + x] = blk >= 0 ? cellStart_.data() + std::size_t(blk) * 64 : noBlock;
          }
      base[18] = noBlock;
    };
    const std::uint32_t* base[19];
    const std::uint32_t* next[19];
    auto slots = [&](std::size_t b, int d) { ahead(cellStart_[b * 64], cellStart_[b * 64 + 64], d); };
    if (blockBegin < blockEnd) {
      slots(blockBegin, 2);
      if (blockBegin + 1 < blockEnd) slots(blockBegin + 1, 2);
      slots(blockBegin, 1);
      neighbours(blockBegin, base);
    }
    for (std::size_t b = blockBegin; b < blockEnd; ++b) {
      if (b + 2 < blockEnd) slots(b + 2, 2);
      if (b + 1 < blockEnd) {
        slots(b + 1, 1);
        neighbours(b + 1, next);
        for (int k = 0; k < 18; ++k)
          for (int line = 0; line < 65; line += 16) prefetchLine(next[k] + line);
      }
      for (std::uint64_t m = cellMask_[b]; m != 0; m &= m - 1) {
        const int l = std::countr_zero(m);
        SlotRange ranges[ForwardTable::kPieces];
        int count = 0;
        std::uint32_t total = 0;
        for (const auto& piece : table.pieces[l]) {
          const std::uint32_t* cs = base[piece.block];
          const std::uint32_t s0 = cs[piece.first], s1 = cs[piece.last];
          ranges[count] = {s0, s1};
          count += s1 > s0;
          total += s1 - s0;
        }
        f(cellStart_[b * 64 + std::size_t(l) + 1] - cellStart_[b * 64 + std::size_t(l)], ranges, count, total);
      }
      if (b + 1 < blockEnd) std::copy(next, next + 19, base);
    }
  }


  /// The same candidates as runs of slots [s0, s1) (see xs(), ys(), zs(), pointAt()), so a
  /// caller can test several at a time. `reach` (0 < reach <= 1): only the cells that come
  /// within (reach + 0.01) x `cell` of p, a superset of the points within reach x `cell` (beyond
  /// 2^14 cells from the origin, where float rounding grows, reach 1: within 1.005 cells).
  template <class F> void forEachRunNear(Cursor& cur, const glm::vec3& p, F&& fn, float reach = 1.0f) const {
    const glm::ivec3 c = cellOf(p);
    // The 3x3x3 cells span at most 2 blocks per axis: look the 2x2x2 blocks up once.
    const glm::ivec3 b0((c.x - 1) >> 2, (c.y - 1) >> 2, (c.z - 1) >> 2);
    if (b0 != cur.b0) {
      cur.b0 = b0;
      for (int z = 0; z < 2; ++z)
        for (int y = 0; y < 2; ++y)
          for (int x = 0; x < 2; ++x) cur.blocks[z][y][x] = findBlock(b0 + glm::ivec3(x, y, z));
    }
    // Squared gap (in cell units) from p to the neighbour cells on each side, per axis: a cell
    // whose box is farther than the query radius (reach cells) holds no candidate within it.
    // The margin must cover the float rounding of p * inv_ and of the indexed points' cells (up
    // to an ulp of |p| / cell each). Reach 1 keeps its 1% (the guard's rounds, whose radius is
    // 1 / 1.5 cell, then have ~0.3 cell to spare, enough up to the clamp at 2^22 cells). A
    // smaller reach gets 0.01 cell, only below 2^14 cells (rounding there < 0.002 cell);
    // farther out it falls back to reach 1.
    const glm::vec3 f = p * inv_ - glm::vec3(c);
    const float gap[3][3] = {{f.x * f.x, 0.0f, (1.0f - f.x) * (1.0f - f.x)},
                             {f.y * f.y, 0.0f, (1.0f - f.y) * (1.0f - f.y)},
                             {f.z * f.z, 0.0f, (1.0f - f.z) * (1.0f - f.z)}};
    constexpr int kNear = 1 << 14;
    const bool nearOrigin = c.x > -kNear && c.x < kNear && c.y > -kNear && c.y < kNear && c.z > -kNear && c.z < kNear;
    const float kLimit = reach < 1.0f && nearOrigin ? (reach + 0.01f) * (reach + 0.01f) : 1.01f;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy) {
        const float gyz = gap[2][dz + 1] + gap[1][dy + 1];
        if (gyz > kLimit) continue;
        // The x cells of one (y, z) row that lie within the radius, visited as runs: within a
        // block, cells adjacent in x are adjacent in the CSR, so a row is one or two runs
        // instead of up to three cells (fewer loop heads and block look-ups per query).
        const int lo = gyz + gap[0][0] > kLimit ? 0 : -1, hi = gyz + gap[0][2] > kLimit ? 0 : 1;
        const int qy = c.y + dy, qz = c.z + dz;
        for (int x = c.x + lo; x <= c.x + hi;) {
          const int xEnd = std::min(c.x + hi, ((x >> 2) << 2) + 3);  // last cell of this run in x's block
          const std::int32_t block = cur.blocks[(qz >> 2) - b0.z][(qy >> 2) - b0.y][(x >> 2) - b0.x];
          if (block >= 0) {
            const std::size_t base = std::size_t(block) * 64 + std::size_t(((qy & 3) << 2) | ((qz & 3) << 4));
            const std::uint32_t s0 = cellStart_[base + std::size_t(x & 3)], s1 = cellStart_[base + std::size_t(xEnd & 3) + 1];
            if (s0 < s1) fn(s0, s1);
          }
          x = xEnd + 1;
        }
      }
  }

private:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t(0);
  // Cell indices are clamped to [-2^22, 2^22 - 1] (review s3, finding 2): blocks then fit
  // pack()'s 21 bits per axis exactly (no two blocks share a key), and no index arithmetic
  // (c +- 1, the run loops, block offsets, the dense size) can overflow. Clamping is monotone
  // and moves no two points farther apart, so points within one cell of each other stay in
  // neighbouring cells: far points all land in the boundary cells, which costs time but misses
  // no pair. For normal inputs (|p| / cell < 4M cells) nothing changes.
  static constexpr float kCellLo = -4194304.0f, kCellHi = 4194303.0f;
  // int(std::floor(x)) after the clamp (NaN -> kCellLo): without SSE4.1 std::floor is a
  // ~15-instruction sequence, and the build takes 6 per point.
  static int floorToInt(float x) {
#if defined(__SSE2__)
    // maxss returns its second operand when one is NaN; GCC turns std::min/max into branches.
    x = _mm_cvtss_f32(_mm_min_ss(_mm_max_ss(_mm_set_ss(x), _mm_set_ss(kCellLo)), _mm_set_ss(kCellHi)));
#else
    x = std::min(kCellHi, std::max(kCellLo, x));  // max(lo, NaN) = lo
#endif
    const int i = int(x);  // truncates toward zero
    return i - int(float(i) > x);
  }
  glm::ivec3 cellOf(const glm::vec3& p) const {
    return glm::ivec3(floorToInt(p.x * inv_), floorToInt(p.y * inv_), floorToInt(p.z * inv_));
  }
  static std::uint64_t pack(const glm::ivec3& c) {
    constexpr std::uint64_t mask = (1u << 21) - 1, bias = 1u << 20;
    return ((std::uint64_t(c.x) + bias) & mask) | (((std::uint64_t(c.y) + bias) & mask) << 21) |
           (((std::uint64_t(c.z) + bias) & mask) << 42);
  }
  std::size_t slotOf(std::uint64_t key) const { return std::size_t((key * 0x9E3779B97F4A7C15ull) >> shift_); }
  std::int32_t findBlock(const glm::ivec3& b) const {
    if (!dense_.empty()) {  // dense grid of the blocks' bounding box: neighbours share cache lines
      const glm::ivec3 q = b - denseLo_;
      if (q.x < 0 || q.y < 0 || q.z < 0 || q.x >= denseDims_.x || q.y >= denseDims_.y || q.z >= denseDims_.z) return -1;
      return dense_[std::size_t(q.x) + std::size_t(denseDims_.x) * (std::size_t(q.y) + std::size_t(denseDims_.y) * std::size_t(q.z))];
    }
    const std::uint64_t key = pack(b);
    for (std::size_t s = slotOf(key);; s = (s + 1) & slotMask_) {
      if (keys_[s] == key) return blockOfSlot_[s];
      if (keys_[s] == kEmpty) return -1;
    }
  }

  template <class Point>
  void buildFrom(std::span<const Point> points, float cell, std::span<const std::uint8_t> marks, std::uint8_t markBits);
  // fromDense: pointBlock_ holds dense grid indices (mapped to block numbers on the way).
  template <class Point>
  void sortIntoSlots(std::span<const Point> points, std::span<const std::uint8_t> marks, std::uint8_t markBits,
                     bool fromDense);

  // Per local cell of a block, its forward neighbourhood as 10 pieces of x rows, each within
  // one block: cells [first, last) of the block at offset index `block` (18 = none).
  struct ForwardTable {
    static constexpr int kPieces = 10;
    struct Piece {
      std::uint8_t block = 18, first = 0, last = 0;
    };
    Piece pieces[64][kPieces];
    ForwardTable() {
      for (int l = 0; l < 64; ++l) {
        const int lx = l & 3, ly = (l >> 2) & 3, lz = l >> 4;
        int k = 0;
        auto row = [&](int y, int z, int x0, int x1) {  // local coordinates, may leave the block
          const int by = y < 0 ? 0 : y > 3 ? 2 : 1, bz = z > 3 ? 1 : 0, cy = y & 3, cz = z & 3;
          for (int x = x0; x <= x1;) {
            const int bx = x < 0 ? 0 : x > 3 ? 2 : 1, xEnd = std::min(x1, bx == 0 ? -1 : bx == 1 ? 3 : 7);
            const int c0 = (x & 3) | (cy << 2) | (cz << 4), c1 = (xEnd & 3) | (cy << 2) | (cz << 4);
            pieces[l][k++] = {std::uint8_t((bz * 3 + by) * 3 + bx), std::uint8_t(c0), std::uint8_t(c1 + 1)};
            x = xEnd + 1;
          }
        };
        row(ly, lz, lx, lx + 1);  // own cell first: piece 0 starts at the cell's own slots
        row(ly + 1, lz, lx - 1, lx + 1);
        for (int dy = -1; dy <= 1; ++dy) row(ly + dy, lz + 1, lx - 1, lx + 1);
      }
    }
  };

  float inv_ = 1.0f;
  int shift_ = 63;
  std::size_t slotMask_ = 0;
  // Block index per block: a dense grid over the points' blocks when it is at most a few
  // entries per point (one random, often cached read per look-up), else a hash table.
  std::vector<std::int32_t> dense_;
  glm::ivec3 denseLo_{0}, denseDims_{0};
  std::vector<std::uint64_t> keys_;         // block keys, open addressing
  std::vector<std::int32_t> blockOfSlot_;   // block index per slot
  std::vector<std::uint32_t> cellStart_;    // 64 cells per block + 1: CSR offsets into the slots
  std::vector<std::uint32_t> order_;        // point index per slot: by block, cell, index
  std::vector<float> x_, y_, z_;            // their positions, same order (+ kPad)
  std::vector<std::uint64_t> cellMask_;     // per block: its non-empty cells
  std::vector<std::int32_t> tag_;           // see build()
  std::vector<glm::ivec3> blockCoord_;      // block coordinates, per block number
  std::vector<std::uint32_t> pointBlock_;   // per point: dense index, then block number
  std::vector<std::uint64_t> pointKey_;     // per point: hash key (hash table path)
  std::vector<std::uint8_t> pointLocal_;    // per point: cell within its block
  std::vector<std::uint8_t> isFirst_;       // per point: may be / is the first of its block (dense path)
  std::vector<std::uint32_t> chunkCount_;   // scratch of the counting sort: per chunk and block
  std::vector<std::uint32_t> blockStart_;   // first slot per block (+ end)
  std::vector<std::uint32_t> byBlock_;      // points sorted by block only
};

}  // namespace surfwrap::detail

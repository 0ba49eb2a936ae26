#include "surfwrap/deform/iteration_cache.h"

#include <algorithm>
#include <atomic>
#include <cstring>
#include <bit>
#include <string>

#include "surfwrap/core/error.h"

#include <cstdint>
#include <cstdlib>

#include <tbb/parallel_for.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#define SURFWRAP_CACHE_AVX2 1
#endif
#include <new>

namespace surfwrap {


namespace {
constexpr std::size_t kPerStepOverhead = sizeof(StepStats) + sizeof(std::size_t) + 4 * sizeof(std::vector<int>);
constexpr std::size_t kChunk = 8192;                // moved entries per independently decodable chunk
constexpr unsigned kBlockShift = 12;                // chunks never straddle a block of 4096 vertices
constexpr std::uint32_t kRawChunk = 0x80000000u;    // Chunk::count flag: raw entries, not coded
constexpr std::size_t kRawEntry = 2 + sizeof(glm::vec3);  // u16 offset in the block + position
// A chunk whose coded entries take more than this many bytes each (irregular motion) is stored
// raw (kRawEntry bytes each), which also rebuilds like a copy.
constexpr std::size_t kMaxCodedBytesPerEntry = 8;

// Raw chunk: u16 offsets of the vertices within their block, then their positions.
void writeRawChunk(std::size_t k0, std::size_t k1, std::span<const glm::vec4> positions,
                   std::span<const std::uint32_t> moved, std::uint8_t* out) {
  const std::size_t n = k1 - k0;
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint16_t o = std::uint16_t(moved[k0 + k] & ((1u << kBlockShift) - 1u));
    std::memcpy(out + 2 * k, &o, 2);
  }
  for (std::size_t k = 0; k < n; ++k) std::memcpy(out + 2 * n + sizeof(glm::vec3) * k, &positions[moved[k0 + k]].x, sizeof(glm::vec3));
}
constexpr std::uint32_t kNoStamp = 0xFFFFFFFFu;     // "never moved since the keyframe"

std::uint32_t bitsOf(float f) { return std::bit_cast<std::uint32_t>(f); }
[[maybe_unused]] std::uint32_t zigzag(std::int32_t r) { return (std::uint32_t(r) << 1) ^ std::uint32_t(r >> 31); }
std::int32_t unzigzag(std::uint32_t z) { return std::int32_t(z >> 1) ^ -std::int32_t(z & 1u); }

// LEB128 varint (the run headers) without data-dependent branches: the 7-bit groups are spread
// into bytes with shifts and written with one 8-byte store (the caller guarantees 8 writable
// bytes at p); the bytes are those of the usual byte-by-byte loop.
inline std::uint8_t* putVarint(std::uint8_t* p, std::uint32_t x) {
  const unsigned len = (unsigned(std::bit_width(x | 1u)) + 6u) * 37u >> 8;  // ceil(bits / 7): 1..5
  if constexpr (std::endian::native == std::endian::little) {
    const std::uint64_t v = x;
    std::uint64_t e = (v & 0x7Fu) | ((v & 0x3F80u) << 1) | ((v & 0x1FC000u) << 2) | ((v & 0xFE00000u) << 3) |
                      ((v & 0xF0000000u) << 4);
    static constexpr std::uint64_t kContinuation[6] = {0, 0, 0x80, 0x8080, 0x808080, 0x80808080};
    e |= kContinuation[len];
    std::memcpy(p, &e, 8);
  } else {
    std::uint8_t* q = p;
    while (x >= 0x80u) {
      *q++ = std::uint8_t(x | 0x80u);
      x >>= 7;
    }
    *q = std::uint8_t(x);
  }
  return p + len;
}
// An entry's three zigzag residuals: a tag byte with each one's byte count - 1 (2 bits each),
// then each in that many little-endian bytes. Lengths come from the bit width, values are
// written with 4-byte stores (the caller guarantees 13 writable bytes at p): no branches, where
// three varints cost most of the encoder's time. Decoding reads 4 bytes per value, so a delta's
// code ends with kCodePadding spare bytes.
constexpr std::size_t kCodePadding = 8;  // also for the groups' 8-byte loads (getGroup)
inline std::uint8_t* putResiduals(std::uint8_t* p, std::uint32_t z0, std::uint32_t z1, std::uint32_t z2) {
  auto bytes = [](std::uint32_t z) { return (unsigned(std::bit_width(z | 1u)) + 7u) >> 3; };  // 1..4
  const unsigned n0 = bytes(z0), n1 = bytes(z1), n2 = bytes(z2);
  *p = std::uint8_t((n0 - 1) | (n1 - 1) << 2 | (n2 - 1) << 4);
  std::uint8_t* q = p + 1;
  if constexpr (std::endian::native == std::endian::little) {
    std::memcpy(q, &z0, 4), q += n0;
    std::memcpy(q, &z1, 4), q += n1;
    std::memcpy(q, &z2, 4), q += n2;
  } else {
    for (const auto& [z, n] : {std::pair{z0, n0}, std::pair{z1, n1}, std::pair{z2, n2}})
      for (unsigned k = 0; k < n; ++k) *q++ = std::uint8_t(z >> (8 * k));
  }
  return q;
}
inline void getResiduals(const std::uint8_t*& p, std::uint32_t z[3]) {
  static constexpr std::uint32_t kMask[4] = {0xFFu, 0xFFFFu, 0xFFFFFFu, 0xFFFFFFFFu};
  const unsigned tag = *p++;
  for (int a = 0; a < 3; ++a) {
    const unsigned n = (tag >> (2 * a)) & 3u;
    std::uint32_t x = 0;
    if constexpr (std::endian::native == std::endian::little) {
      std::memcpy(&x, p, 4);
    } else {
      for (unsigned k = 0; k <= n; ++k) x |= std::uint32_t(p[k]) << (8 * k);
    }
    z[a] = x & kMask[n];
    p += n + 1;
  }
}

// Eight consecutive entries of a run as one group: a 16-bit header with a 4-bit size code per
// coordinate, then per coordinate its eight zigzags. Code 0..8: they fit in that many bits
// (the bit width of the largest), packed in `code` bytes, value k at bits [k code, (k + 1) code),
// least significant bit first. Code 9, 10, 11: they take 2, 3, 4 bytes each, written whole in
// turn. Smooth motion leaves residuals of a few bits: ~1.7 bytes per entry where one entry alone
// takes 4.
constexpr std::size_t kGroup = 8;
constexpr std::size_t kMaxGroupBytes = 2 + 3 * 32;
inline unsigned sizeCode(std::uint32_t any) {  // any: the OR of the eight values
  const unsigned w = unsigned(std::bit_width(any));
  return w <= 8 ? w : 7u + (w + 7u) / 8u;
}
inline unsigned codedBytes(unsigned code) { return code <= 8 ? code : 8 * (code - 7); }  // of the eight
// Eight values below 2^w, w <= 8, one per byte of x (value k in byte k): the 8w bits of the
// group's packing, as the low bits of the result.
inline std::uint64_t packBytes(std::uint64_t x, unsigned w) {
  constexpr std::uint64_t k16 = 0x00FF00FF00FF00FFull, k32 = 0x0000FFFF0000FFFFull;
  const std::uint64_t t = (x & k16) | (((x >> 8) & k16) << w);          // pairs in 16-bit lanes
  const std::uint64_t u = (t & k32) | (((t >> 16) & k32) << (2 * w));   // fours in 32-bit lanes
  return (u & 0xFFFFFFFFull) | ((u >> 32) << (4 * w));                 // eight
}
inline std::uint64_t unpackBytes(std::uint64_t r, unsigned w) {  // the inverse (r: 8w valid bits)
  auto mask = [](unsigned bits) { return bits >= 64 ? ~std::uint64_t(0) : (std::uint64_t(1) << bits) - 1u; };
  r &= mask(8 * w);
  const std::uint64_t m4 = mask(4 * w), m2 = mask(2 * w) * 0x0000000100000001ull, m1 = mask(w) * 0x0001000100010001ull;
  const std::uint64_t u = (r & m4) | ((r >> (4 * w)) << 32);
  const std::uint64_t t = (u & m2) | (((u >> (2 * w)) & m2) << 16);
  return (t & m1) | (((t >> w) & m1) << 8);
}
// One coordinate's eight values packed as `code` says; writes codedBytes(code) bytes, and up to
// 8 past them.
inline std::uint8_t* packValues(std::uint8_t* out, const std::uint32_t* z, unsigned code) {
  if (code <= 8) {
    std::uint64_t x = 0;
    for (unsigned k = 0; k < kGroup; ++k) x |= std::uint64_t(z[k]) << (8 * k);
    const std::uint64_t r = packBytes(x, code);
    for (unsigned k = 0; k < 8; ++k) out[k] = std::uint8_t(r >> (8 * k));  // little-endian on every host
    return out + code;
  }
  const unsigned bytes = code - 7;
  for (unsigned k = 0; k < kGroup; ++k)
    for (unsigned b = 0; b < bytes; ++b) *out++ = std::uint8_t(z[k] >> (8 * b));
  return out;
}
// A group from its 3 x 8 zigzags (z[c][k]: coordinate c of entry k). Writes at most
// kMaxGroupBytes + 8 bytes at out.
inline std::uint8_t* putGroup(std::uint8_t* out, const std::uint32_t z[3][kGroup]) {
  unsigned code[3];
  for (int c = 0; c < 3; ++c) {
    std::uint32_t any = 0;
    for (unsigned k = 0; k < kGroup; ++k) any |= z[c][k];
    code[c] = sizeCode(any);
  }
  const unsigned header = code[0] | code[1] << 4 | code[2] << 8;
  out[0] = std::uint8_t(header), out[1] = std::uint8_t(header >> 8);
  out += 2;
  for (int c = 0; c < 3; ++c) out = packValues(out, z[c], code[c]);
  return out;
}
// Reads a group into z[c][k]; reads up to 8 bytes past its end (kCodePadding).
inline void getGroup(const std::uint8_t*& p, std::uint32_t z[3][kGroup]) {
  const unsigned header = unsigned(p[0]) | unsigned(p[1]) << 8;
  p += 2;
  auto load64 = [](const std::uint8_t* q) {
    std::uint64_t x = 0;
    if constexpr (std::endian::native == std::endian::little) {
      std::memcpy(&x, q, 8);
    } else {
      for (unsigned k = 0; k < 8; ++k) x |= std::uint64_t(q[k]) << (8 * k);
    }
    return x;
  };
  for (int c = 0; c < 3; ++c) {
    const unsigned code = (header >> (4 * c)) & 15u;
    if (code <= 8) {
      const std::uint64_t x = unpackBytes(load64(p), code);
      for (unsigned k = 0; k < kGroup; ++k) z[c][k] = std::uint32_t((x >> (8 * k)) & 0xFFu);
    } else {
      const unsigned bytes = code - 7;
      const std::uint32_t mask = bytes == 4 ? 0xFFFFFFFFu : (1u << (8 * bytes)) - 1u;
      for (unsigned k = 0; k < kGroup; ++k) z[c][k] = std::uint32_t(load64(p + k * bytes)) & mask;
    }
    p += codedBytes(code);
  }
}

std::uint32_t readVarint(const std::uint8_t*& p) {
  std::uint32_t x = *p++;
  if (x < 0x80u) return x;
  x &= 0x7Fu;
  for (int shift = 7;; shift += 7) {
    const std::uint32_t b = *p++;
    x |= (b & 0x7Fu) << shift;
    if (b < 0x80u) return x;
  }
}

// The predictor of a vertex's bit change in `step`: its change in step - 1, if it moved then
// (its stamp is step - 1) and that step was a stored delta (after the keyframe), else zero. The
// second condition is the same for every vertex of the step, so it is decided once per step.
struct PredictRule {
  bool chain;              // step - 1 is a delta after the keyframe (and a stamp value)
  std::uint32_t previous;  // step - 1
  PredictRule(std::size_t step, std::size_t keyframeStep)
      : chain(step >= 1 && step - 1 > keyframeStep && step - 1 < kNoStamp), previous(std::uint32_t(step - 1)) {}
  bool operator()(std::uint32_t stamp) const { return chain && stamp == previous; }
};

// See detail::failCacheAllocationForTesting: allocations left before the injected failure.
std::atomic<int> allocationsBeforeFailure{-1};
void allocationMayFail() {
  int left = allocationsBeforeFailure.load(std::memory_order_relaxed);
  while (left >= 0 && !allocationsBeforeFailure.compare_exchange_weak(left, left - 1, std::memory_order_relaxed)) {
  }
  if (left == 0) throw std::bad_alloc();
}

#if defined(SURFWRAP_CACHE_AVX2)
std::atomic<bool> scalarEncoder{false};

__attribute__((target("avx2"))) inline __m256i load(const void* records, int k) {
  return _mm256_loadu_si256(static_cast<const __m256i*>(records) + k);
}

// A group of one run (vertices v, v + 1, ..., v + 7) in AVX2 lanes, the same bytes as the
// portable code in encodeChunk (putGroup): the bit changes, residuals and zigzags eight at a
// time, then the group's widths and packing. The lanes hold the entries in the order
// 0 2 4 6 1 3 5 7, the order a 4 x 4 transpose of the records gives. The tail advances as in
// the per-entry code. Writes at most kMaxGroupBytes + 8 bytes at out.
__attribute__((target("avx2"))) std::uint8_t* encodeEight(const glm::vec4* positions, glm::vec4* tailPos,
                                                          IterationCache::Predictor* tailPred, std::uint32_t v,
                                                          const PredictRule& rule, std::uint32_t step,
                                                          std::uint8_t* out) {
  static_assert(sizeof(glm::vec4) == 16 && sizeof(IterationCache::Predictor) == 16);
  // Eight 16-byte records (positions, the tail's positions, predictors): four 32-byte loads
  // (records 2k and 2k + 1) and a 4 x 4 transpose per 128-bit half give the four fields in lane
  // order 0 2 4 6 1 3 5 7.
  // (Registers, no arrays: GCC kept an array of the loads on the stack in 16-byte halves, and
  // its 32-byte reloads, which store forwarding cannot serve, made the encoder 4x slower.)
  auto split = [](__m256i r0, __m256i r1, __m256i r2, __m256i r3, __m256i& a, __m256i& b, __m256i& c, __m256i& d)
      __attribute__((target("avx2"))) {
    const __m256i a0 = _mm256_unpacklo_epi32(r0, r1), a1 = _mm256_unpackhi_epi32(r0, r1);
    const __m256i a2 = _mm256_unpacklo_epi32(r2, r3), a3 = _mm256_unpackhi_epi32(r2, r3);
    a = _mm256_unpacklo_epi64(a0, a2), b = _mm256_unpackhi_epi64(a0, a2);
    c = _mm256_unpacklo_epi64(a1, a3), d = _mm256_unpackhi_epi64(a1, a3);
  };
  const __m256i q0 = load(&positions[v], 0), q1 = load(&positions[v], 1), q2 = load(&positions[v], 2),
                q3 = load(&positions[v], 3);
  __m256i qx, qy, qz, qw, tx, ty, tz, tw, ox, oy, oz, os;
  split(q0, q1, q2, q3, qx, qy, qz, qw);
  split(load(&tailPos[v], 0), load(&tailPos[v], 1), load(&tailPos[v], 2), load(&tailPos[v], 3), tx, ty, tz, tw);
  split(load(&tailPred[v], 0), load(&tailPred[v], 1), load(&tailPred[v], 2), load(&tailPred[v], 3), ox, oy, oz, os);
  (void)qw, (void)tw;  // w is not coded
  const __m256i cx = _mm256_sub_epi32(qx, tx), cy = _mm256_sub_epi32(qy, ty), cz = _mm256_sub_epi32(qz, tz);
  const __m256i use = _mm256_and_si256(_mm256_set1_epi32(rule.chain ? -1 : 0),
                                       _mm256_cmpeq_epi32(os, _mm256_set1_epi32(std::int32_t(rule.previous))));
  auto zigzagOf = [&](__m256i change, __m256i old) __attribute__((target("avx2"))) {
    const __m256i r = _mm256_sub_epi32(change, _mm256_and_si256(old, use));
    return _mm256_xor_si256(_mm256_slli_epi32(r, 1), _mm256_srai_epi32(r, 31));
  };
  const __m256i zx = zigzagOf(cx, ox), zy = zigzagOf(cy, oy), zz = zigzagOf(cz, oz);
  // The group (putGroup's bytes): each coordinate's size code from the OR of its lanes. Up to 8
  // bits (nearly every coordinate of a smooth wrap) the lanes' low bytes are packed with shifts
  // (the portable packBytes); wider values are the low bytes of each lane in vertex order.
  auto codeOf = [](__m256i z) __attribute__((target("avx2"))) {
    __m128i o = _mm_or_si128(_mm256_castsi256_si128(z), _mm256_extracti128_si256(z, 1));
    o = _mm_or_si128(o, _mm_shuffle_epi32(o, 0x4E));
    o = _mm_or_si128(o, _mm_shuffle_epi32(o, 0xB1));
    return sizeCode(std::uint32_t(_mm_cvtsi128_si32(o)));
  };
  const unsigned code[3] = {codeOf(zx), codeOf(zy), codeOf(zz)};
  const std::uint16_t header = std::uint16_t(code[0] | code[1] << 4 | code[2] << 8);
  std::memcpy(out, &header, 2);
  out += 2;
  const __m256i lowBytes = _mm256_setr_epi8(0, 4, 8, 12, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1,  //
                                            0, 4, 8, 12, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1);
  // Per byte count 2, 3, 4: the low bytes of each of a half's four dwords, packed.
  alignas(16) static constexpr std::int8_t kWide[3][16] = {
      {0, 1, 4, 5, 8, 9, 12, 13, -1, -1, -1, -1, -1, -1, -1, -1},
      {0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1},
      {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15}};
  const __m256i zs[3] = {zx, zy, zz};
  for (int c = 0; c < 3; ++c) {
    if (code[c] <= 8) {
      // Lanes 0 2 4 6 | 1 3 5 7: their low bytes, interleaved, are entries 0..7 in order.
      const __m256i b = _mm256_shuffle_epi8(zs[c], lowBytes);
      const std::uint64_t x = std::uint64_t(_mm_cvtsi128_si64(_mm_unpacklo_epi8(_mm256_castsi256_si128(b), _mm256_extracti128_si256(b, 1))));
      const std::uint64_t r = packBytes(x, code[c]);
      std::memcpy(out, &r, 8);
      out += code[c];
    } else {
      const unsigned bytes = code[c] - 7;
      const __m256i inOrder = _mm256_permutevar8x32_epi32(zs[c], _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7));
      const __m128i shuffle = _mm_load_si128(reinterpret_cast<const __m128i*>(kWide[bytes - 2]));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out), _mm_shuffle_epi8(_mm256_castsi256_si128(inOrder), shuffle));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + 4 * bytes), _mm_shuffle_epi8(_mm256_extracti128_si256(inOrder, 1), shuffle));
      out += 8 * bytes;
    }
  }
  // The tail: the new positions as they came, and the records (change, step).
  __m256i* const tp = reinterpret_cast<__m256i*>(&tailPos[v]);
  _mm256_storeu_si256(tp, q0), _mm256_storeu_si256(tp + 1, q1), _mm256_storeu_si256(tp + 2, q2), _mm256_storeu_si256(tp + 3, q3);
  const __m256i st = _mm256_set1_epi32(std::int32_t(step));
  const __m256i b0 = _mm256_unpacklo_epi32(cx, cy), b1 = _mm256_unpacklo_epi32(cz, st);
  const __m256i b2 = _mm256_unpackhi_epi32(cx, cy), b3 = _mm256_unpackhi_epi32(cz, st);
  __m256i* const w = reinterpret_cast<__m256i*>(&tailPred[v]);
  _mm256_storeu_si256(w + 0, _mm256_unpacklo_epi64(b0, b1));  // records 0, 1
  _mm256_storeu_si256(w + 1, _mm256_unpackhi_epi64(b0, b1));  // 2, 3
  _mm256_storeu_si256(w + 2, _mm256_unpacklo_epi64(b2, b3));  // 4, 5
  _mm256_storeu_si256(w + 3, _mm256_unpackhi_epi64(b2, b3));  // 6, 7
  return out;
}
#endif

// One chunk of moved entries [k0, k1): runs of consecutive indices (varint skip, varint
// length - 1), each followed by the three zigzags of (bit change - predicted change) of its
// vertices: its whole groups of eight (putGroup), then the rest one by one (putResiduals),
// from `out` on. Once more than `limit` bytes are written the chunk will be stored raw: the
// encoding stops there and returns nullptr. Either way the tail (positions, change, stamp)
// advances to the new state. `out` needs limit + kMaxOvershoot writable bytes.
// A run header and its store's slack, then a group and its last store's slack (more than one
// entry and its 16-byte store).
constexpr std::size_t kMaxOvershoot = 2 * 5 + 8 + kMaxGroupBytes + 8;
std::uint8_t* encodeChunk(std::size_t k0, std::size_t k1, std::size_t step, std::size_t keyframeStep,
                          std::span<const glm::vec4> positions, std::span<const std::uint32_t> moved, glm::vec4* tailPos,
                          IterationCache::Predictor* tailPred, std::uint8_t* out, std::size_t limit) {
  std::uint8_t* const end = out + limit;
  bool coding = true;
  const PredictRule rule(step, keyframeStep);
#if defined(__SSE2__)
  const __m128i chainMask = _mm_set1_epi32(rule.chain ? -1 : 0), previousV = _mm_set1_epi32(std::int32_t(rule.previous));
#endif
  std::uint32_t prev = moved[k0] - 1u;  // wraps for vertex 0: the skip is still 0
  for (std::size_t k = k0; k < k1;) {
    const std::uint32_t start = moved[k];
    std::size_t len = 1;
    // The list ascends strictly, so entry k + len + 8 = start + len + 8 means the 8 before it
    // are consecutive too: long runs (every vertex moved) are measured 8 entries at a time.
    while (k + len + 8 < k1 && moved[k + len + 8] == start + std::uint32_t(len + 8)) len += 8;
    while (k + len < k1 && moved[k + len] == start + std::uint32_t(len)) ++len;
    if (coding) {
      out = putVarint(out, start - prev - 1u);
      out = putVarint(out, std::uint32_t(len - 1));
    }
    // Entry v's zigzags into z[0..2], and the tail advanced to its new state.
    auto entry = [&](std::uint32_t v, std::uint32_t* z, std::size_t stride) __attribute__((always_inline)) {
#if defined(__SSE2__)
      // The three bit changes, their residuals and zigzags in SSE lanes; the predictor record
      // (change, stamp) is one 16-byte store.
      const __m128i q = _mm_loadu_si128(reinterpret_cast<const __m128i*>(&positions[v]));  // lane 3 (w) is not coded
      const __m128i change = _mm_sub_epi32(q, _mm_loadu_si128(reinterpret_cast<const __m128i*>(&tailPos[v])));
      const __m128i old = _mm_loadu_si128(reinterpret_cast<const __m128i*>(&tailPred[v]));
      const __m128i pred =
          _mm_and_si128(_mm_and_si128(old, chainMask), _mm_cmpeq_epi32(_mm_shuffle_epi32(old, 0xFF), previousV));
      const __m128i r = _mm_sub_epi32(change, pred);
      alignas(16) std::uint32_t zz[4];
      _mm_store_si128(reinterpret_cast<__m128i*>(zz), _mm_xor_si128(_mm_slli_epi32(r, 1), _mm_srai_epi32(r, 31)));
      z[0] = zz[0], z[stride] = zz[1], z[2 * stride] = zz[2];
      _mm_storeu_si128(reinterpret_cast<__m128i*>(&tailPos[v]), q);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(&tailPred[v]),
                       _mm_or_si128(_mm_and_si128(change, _mm_setr_epi32(-1, -1, -1, 0)), _mm_setr_epi32(0, 0, 0, std::int32_t(std::uint32_t(step)))));
#else
      const IterationCache::Predictor old = tailPred[v];
      const glm::ivec3 pred = rule(old.stamp) ? old.change : glm::ivec3(0);
      const glm::vec4 q = positions[v];
      glm::ivec3 change;
      for (int a = 0; a < 3; ++a) change[a] = std::int32_t(bitsOf(q[a]) - bitsOf(tailPos[v][a]));
      for (int a = 0; a < 3; ++a) z[a * stride] = zigzag(std::int32_t(std::uint32_t(change[a]) - std::uint32_t(pred[a])));
      tailPos[v] = q;
      tailPred[v] = {change, std::uint32_t(step)};
#endif
    };
    // Whole groups of eight entries, then the rest one by one (tag and bytes, putResiduals).
    // Once the chunk is over its limit nothing more is written, but the tail still advances.
    const std::uint32_t runEnd = start + std::uint32_t(len);
    std::uint32_t v = start;
#if defined(SURFWRAP_CACHE_AVX2)
    static const bool cpuHasAvx2 = __builtin_cpu_supports("avx2");
    if (cpuHasAvx2 && !scalarEncoder.load(std::memory_order_relaxed))
      for (; coding && v + kGroup <= runEnd; v += kGroup) {
        out = encodeEight(positions.data(), tailPos, tailPred, v, rule, std::uint32_t(step), out);
        coding = out <= end;  // out only grows: the same decision as the portable code's
      }
#endif
    for (; coding && v + kGroup <= runEnd; v += kGroup) {
      std::uint32_t z[3][kGroup];
      for (std::uint32_t e = 0; e < kGroup; ++e) entry(v + e, &z[0][e], kGroup);
      out = putGroup(out, z);
      coding = out <= end;
    }
    // Still coding, v is past the run's whole groups; else the rest only advances the tail.
    for (; v < runEnd; ++v) {
      std::uint32_t z[3];
      entry(v, z, 1);
      if (coding) {
        out = putResiduals(out, z[0], z[1], z[2]);
        coding = out <= end;
      }
    }
    prev = start + std::uint32_t(len) - 1u;
    k += len;
  }
  return coding ? out : nullptr;
}
}  // namespace

std::uint8_t* IterationCache::CodeArena::allocate(std::size_t n, std::size_t blockBytes, std::size_t& block) {
  allocationMayFail();
  if (blocks_.empty() || blocks_.back().capacity - blocks_.back().used < n) {
    const std::size_t capacity = std::max(blockBytes, n);
    blocks_.reserve(blocks_.size() + 1);  // no throw between the allocation and the push
    blocks_.push_back({static_cast<std::uint8_t*>(detail::allocateHugeBlock(capacity)), capacity, 0});
  }
  Block& b = blocks_.back();
  block = blocks_.size() - 1;
  std::uint8_t* const p = b.data + b.used;
  b.used += n;
  return p;
}

void IterationCache::CodeArena::rewind(std::size_t block, const std::uint8_t* end) {
  while (blocks_.size() > block + 1) {
    detail::freeHugeBlock(blocks_.back().data, blocks_.back().capacity);
    blocks_.pop_back();
  }
  blocks_.back().used = std::size_t(end - blocks_.back().data);
}

void IterationCache::CodeArena::clear() {
  for (const Block& b : blocks_) detail::freeHugeBlock(b.data, b.capacity);
  blocks_.clear();
}

IterationCache::Keyframe::Keyframe(std::size_t s, std::span<const glm::vec4> p, std::span<const VertexState> st)
    : step(s), vertices(p.size()) {
  static_assert(alignof(glm::vec3) <= 16 && sizeof(VertexState) == 1);
  allocationMayFail();
  data.resize(p.size() * sizeof(glm::vec3) + st.size());
  // On one thread: this is what first touches the keyframe's fresh pages (see encode()).
  glm::vec3* const out = reinterpret_cast<glm::vec3*>(data.data());
  std::size_t v = 0;
#if defined(__SSE2__)
  // 16-byte stores 12 bytes apart: each one's w lands on the next vertex's x, which the next
  // store writes (the last vertex below, one by one).
  for (; v + 1 < p.size(); ++v) _mm_storeu_ps(&out[v].x, _mm_loadu_ps(&p[v].x));
#endif
  for (; v < p.size(); ++v) out[v] = glm::vec3(p[v]);
  if (!st.empty()) std::memcpy(data.data() + p.size() * sizeof(glm::vec3), st.data(), st.size());
}

namespace {
// (x, y, z, 0) copies of vec3 positions into out[shift..], for the vec3 entry points and the tail.
void widen(std::span<const glm::vec3> p, detail::CacheVector<glm::vec4>& out, std::size_t shift = 0) {
  out.resize(p.size() + shift);
  glm::vec4* const o = out.data() + shift;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, p.size(), 16384), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t v = r.begin(); v < r.end(); ++v) o[v] = glm::vec4(p[v], 0.0f);
  });
}
}  // namespace

void detail::failCacheAllocationForTesting(int skip) { allocationsBeforeFailure.store(skip, std::memory_order_relaxed); }

void detail::forceScalarCacheEncoderForTesting(bool force) {
#if defined(SURFWRAP_CACHE_AVX2)
  scalarEncoder.store(force, std::memory_order_relaxed);
#else
  (void)force;
#endif
}

void IterationCache::reset(std::span<const glm::vec3> positions, std::span<const VertexState> states) {
  if (positions.size() != states.size()) throw ValueError("positions and states differ in size");
  if (positions.size() >= std::size_t(kNoStamp)) throw ValueError("too many vertices for the iteration cache");
  vertexCount_ = positions.size();
  widen(positions, tail_.positions, Tail::kShift);
  keyframes_.clear();
  deltas_.clear();
  arena_.clear();
  stats_.clear();
  keyframes_.emplace_back(0, std::span<const glm::vec4>(tail_.pos(), vertexCount_), states);
  deltas_.emplace_back();
  stats_.push_back(StepStats{});
  std::size_t fixed = 0;
  for (auto s : states) fixed += s == VertexState::Fixed;
  stats_.back().fixedFraction = vertexCount_ ? double(fixed) / double(vertexCount_) : 0.0;
  entriesSinceKeyframe_ = 0;
  peakBytes_ = 0;
  tail_.pred.assign(vertexCount_ + Tail::kPredShift, Predictor{glm::ivec3(0), kNoStamp});
  tailStale_ = false;
  // The encoder's scratch for the most a delta can need (every vertex moved), so its memory
  // is part of the fixed per-vertex cost from the start.
  encodeScratch_.resize(kMaxCodedBytesPerEntry * vertexCount_ + kMaxOvershoot * ((vertexCount_ >> kBlockShift) + 1));
  recount();
}

void IterationCache::encode(std::size_t step, std::span<const glm::vec4> positions,
                            std::span<const std::uint32_t> moved, Delta& d) {
  const std::size_t m = moved.size();
  const std::size_t kfStep = keyframes_.back().step;
  d.movedCount = m;
  if (m == 0) return;
  // One chunk per 4096-vertex block with moved vertices (a block holds fewer than kChunk
  // entries), so rebuilding can give each thread whole blocks of vertices. append() checked
  // the list: ascending and in range (a bad list would corrupt the encoder's tail state).
  static_assert(kChunk >= (std::size_t(1) << kBlockShift));
  std::vector<std::size_t>& start = chunkStarts_;
  start.clear();
  for (std::size_t k = 0; k < m;) {
    start.push_back(k);
    const std::uint64_t blockEnd = ((std::uint64_t(moved[k]) >> kBlockShift) + 1) << kBlockShift;
    k = std::size_t(std::partition_point(moved.begin() + std::ptrdiff_t(k), moved.end(),
                                         [&](std::uint32_t v) { return v < blockEnd; }) - moved.begin());
  }
  const std::size_t nc = start.size();
  start.push_back(m);
  glm::vec4* tp = tail_.pos();
  Predictor* tq = tail_.predictors();
  // One parallel pass encodes each chunk into scratch (at most kMaxCodedBytesPerEntry bytes per
  // entry before it turns raw) and advances the tail; the second copies the chunks into place.
  // The same bytes for any thread count.
  encodeScratch_.resize(kMaxCodedBytesPerEntry * m + kMaxOvershoot * nc);
  std::vector<std::uint64_t> offset(nc + 1, 0);
  std::vector<std::uint8_t> raw(nc);
  d.chunks.resize(nc);  // before the pass that moves the tail on (see append())
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nc, 1), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t c = r.begin(); c < r.end(); ++c) {
      const std::size_t n = start[c + 1] - start[c];
      std::uint8_t* const s = encodeScratch_.data() + kMaxCodedBytesPerEntry * start[c] + kMaxOvershoot * c;
      const std::uint8_t* e =
          encodeChunk(start[c], start[c + 1], step, kfStep, positions, moved, tp, tq, s, kMaxCodedBytesPerEntry * n);
      raw[c] = e == nullptr;
      offset[c + 1] = raw[c] ? kRawEntry * n : std::uint64_t(e - s);
    }
  });
  for (std::size_t c = 0; c < nc; ++c) offset[c + 1] += offset[c];
  d.codeBytes = offset[nc] + kCodePadding;
  // Arena blocks of ~32 bytes per vertex (2-32 MB): about ten dense deltas each.
  const std::size_t blockBytes = std::clamp<std::size_t>(32 * vertexCount_, std::size_t(2) << 20, std::size_t(32) << 20);
  std::uint8_t* const code = arena_.allocate(d.codeBytes, blockBytes, d.arenaBlock);
  d.code = code;
  std::memset(code + offset[nc], 0, kCodePadding);
  // On one thread: the copy is what first touches the delta's fresh pages, and on this VM two
  // threads faulting in the same address space at once took 1-3x the time of one (the
  // keyframe copy likewise).
  for (std::size_t c = 0; c < nc; ++c) {
    const std::size_t n = start[c + 1] - start[c];
    d.chunks[c] = {moved[start[c]], std::uint32_t(n) | (raw[c] ? kRawChunk : 0u), offset[c]};
    if (raw[c])
      writeRawChunk(start[c], start[c + 1], positions, moved, code + offset[c]);
    else
      std::memcpy(code + offset[c], encodeScratch_.data() + kMaxCodedBytesPerEntry * start[c] + kMaxOvershoot * c,
                  offset[c + 1] - offset[c]);
  }
}

void IterationCache::append(std::span<const glm::vec3> positions, std::span<const VertexState> states,
                            std::span<const std::uint32_t> moved, std::span<const std::uint32_t> restated,
                            const StepStats& stats) {
  if (keyframes_.empty()) throw ValueError("iteration cache used before reset()");
  if (positions.size() != vertexCount_) throw ValueError("mesh state size differs from the cached mesh");
  detail::CacheVector<glm::vec4> wide;
  widen(positions, wide);
  append(std::span<const glm::vec4>(wide), states, moved, restated, stats);
}

void IterationCache::append(std::span<const glm::vec4> positions, std::span<const VertexState> states,
                            std::span<const std::uint32_t> moved, std::span<const std::uint32_t> restated,
                            const StepStats& stats) {
  if (keyframes_.empty()) throw ValueError("iteration cache used before reset()");
  if (positions.size() != vertexCount_ || states.size() != vertexCount_)
    throw ValueError("mesh state size differs from the cached mesh");
  // Both lists ascending and in range, for keyframes and deltas alike: a bad list would
  // corrupt the encoder's tail state (or index out of bounds).
  for (const auto list : {moved, restated}) {
    std::atomic<bool> bad{false};
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, list.size(), 65536), [&](const tbb::blocked_range<std::size_t>& r) {
      // Branch-free 32-bit compares (the compiler vectorises them): in range, above the entry
      // before (reset() keeps vertexCount_ below 2^32).
      const std::uint32_t n32 = std::uint32_t(vertexCount_);
      std::uint32_t wrong = r.begin() == 0 && list[0] >= n32;
      for (std::size_t k = std::max<std::size_t>(r.begin(), 1); k < r.end(); ++k)
        wrong |= std::uint32_t(list[k] >= n32) | std::uint32_t(list[k] <= list[k - 1]);
      if (wrong) bad.store(true, std::memory_order_relaxed);
    });
    if (bad.load())
      throw ValueError(std::string(list.data() == moved.data() ? "moved" : "restated") +
                       " vertex list must be ascending vertex indices below " + std::to_string(vertexCount_));
  }
  // Strong guarantee: everything that can throw comes before the first change to the cache
  // (the room for the new entries, the keyframe, the delta's restated list), except the
  // delta's code, which is encoded against the tail and moves it to the new state as it goes:
  // if anything fails after that, the tail is rebuilt from the stored steps.
  if (tailStale_) restoreTail();
  const std::size_t step = stats_.size();
  const std::size_t entries = moved.size() + restated.size();
  deltas_.reserve(deltas_.size() + 1);
  stats_.reserve(stats_.size() + 1);
  if (double(entriesSinceKeyframe_ + entries) > keyframeFactor_ * double(vertexCount_)) {
    keyframes_.reserve(keyframes_.size() + 1);
    Keyframe kf(step, positions, states);
    keyframes_.push_back(std::move(kf));
    deltas_.emplace_back();
    glm::vec4* const tp = tail_.pos();  // stamps <= the keyframe predict nothing
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, moved.size(), 65536), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t k = r.begin(); k < r.end(); ++k) tp[moved[k]] = positions[moved[k]];
    });
    entriesSinceKeyframe_ = 0;
  } else {
    Delta d;
    d.restated.assign(restated.begin(), restated.end());
    d.states.resize(restated.size());
    for (std::size_t k = 0; k < restated.size(); ++k) d.states[k] = states[restated[k]];
    try {
      encode(step, positions, moved, d);
    } catch (...) {
      tailStale_ = true;  // encode() may have advanced the tail; the arena kept nothing new
      try {
        restoreTail();
      } catch (...) {  // memory still short: the next append rebuilds it first
      }
      throw;
    }
    entriesSinceKeyframe_ += entries;
    deltas_.push_back(std::move(d));
  }
  stats_.push_back(stats);
  recount();
}

void IterationCache::restoreTail() {
  std::vector<glm::vec3> p;
  decode(stats_.size() - 1, p, tail_);
  widen(p, tail_.positions, Tail::kShift);
  tailStale_ = false;
}

void IterationCache::truncate(std::size_t last) {
  checkStep(last);
  stats_.resize(last + 1);
  deltas_.resize(last + 1);
  // The arena keeps the codes up to the last kept delta's (the next one's start there).
  auto coded = std::find_if(deltas_.rbegin(), deltas_.rend(), [](const Delta& d) { return d.code != nullptr; });
  if (coded == deltas_.rend())
    arena_.clear();
  else
    arena_.rewind(coded->arenaBlock, coded->code + coded->codeBytes);
  while (keyframes_.back().step > last) keyframes_.pop_back();
  entriesSinceKeyframe_ = 0;
  for (std::size_t s = keyframes_.back().step + 1; s <= last; ++s)
    entriesSinceKeyframe_ += deltas_[s].movedCount + deltas_[s].restated.size();
  tailStale_ = true;
  restoreTail();  // the encoder continues from state `last`
  recount();
}

void IterationCache::recount() {
  std::size_t b = 0;
  for (const auto& k : keyframes_) b += k.data.size() + sizeof(Keyframe);
  for (const auto& d : deltas_) b += d.bytes() + kPerStepOverhead;
  // The encoder's copy of the last state and its predictor (per vertex, not per step).
  b += vertexCount_ * (sizeof(glm::vec4) + sizeof(Predictor)) + encodeScratch_.capacity();
  bytes_ = b;
  peakBytes_ = std::max(peakBytes_, bytes_);
}

void IterationCache::checkStep(std::size_t step) const {
  if (step >= stats_.size())
    throw ValueError("step " + std::to_string(step) + " is not computed (" + std::to_string(stats_.size()) +
                     " states cached)");
}

const IterationCache::Keyframe& IterationCache::keyframeFor(std::size_t step) const {
  auto it = std::upper_bound(keyframes_.begin(), keyframes_.end(), step,
                             [](std::size_t s, const Keyframe& k) { return s < k.step; });
  return *(it - 1);
}

void IterationCache::decode(std::size_t step, std::vector<glm::vec3>& positions, Tail& t) const {
  const Keyframe& kf = keyframeFor(step);
  positions.assign(kf.positions().begin(), kf.positions().end());
  t.pred.assign(vertexCount_ + Tail::kPredShift, Predictor{glm::ivec3(0), kNoStamp});
  glm::vec3* out = positions.data();
  Predictor* tq = t.predictors();
  // One parallel loop over blocks of 4096 vertices, each replaying every step for its own
  // vertices (a vertex's steps must be applied in order; different vertices are independent,
  // and no chunk straddles a block). One loop per step instead would wake the workers once per
  // step: hundreds of sparse steps then cost more in scheduling than in decoding.
  const std::size_t nr = (vertexCount_ + (std::size_t(1) << kBlockShift) - 1) >> kBlockShift;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nr, 4), [&](const tbb::blocked_range<std::size_t>& rr) {
    const std::uint32_t lo = std::uint32_t(rr.begin() << kBlockShift), hi = std::uint32_t(std::min(vertexCount_, rr.end() << kBlockShift));
    for (std::size_t s = kf.step + 1; s <= step; ++s) {
      const Delta& d = deltas_[s];
      const PredictRule rule(s, kf.step);
      auto c = std::lower_bound(d.chunks.begin(), d.chunks.end(), lo,
                                [](const Chunk& ch, std::uint32_t x) { return ch.firstVertex < x; });
      for (; c != d.chunks.end() && c->firstVertex < hi; ++c) {
        const std::uint8_t* p = d.code + c->offset;
        if (c->count & kRawChunk) {
          const std::uint32_t n = c->count & ~kRawChunk, base = c->firstVertex & ~((1u << kBlockShift) - 1u);
          for (std::uint32_t k = 0; k < n; ++k) {
            std::uint16_t o;
            std::memcpy(&o, p + 2 * k, 2);
            const std::uint32_t v = base + o;
            glm::vec3 q;
            std::memcpy(&q, p + 2 * std::size_t(n) + sizeof(glm::vec3) * k, sizeof q);
            glm::ivec3 change;
            for (int a = 0; a < 3; ++a) change[a] = std::int32_t(bitsOf(q[a]) - bitsOf(out[v][a]));
            out[v] = q;
            tq[v] = {change, std::uint32_t(s)};
          }
          continue;
        }
        std::uint32_t prev = c->firstVertex - 1u;
        for (std::uint32_t left = c->count; left > 0;) {
          const std::uint32_t first = prev + 1u + readVarint(p);
          const std::uint32_t len = readVarint(p) + 1u;
          auto apply = [&](std::uint32_t v, std::uint32_t z0, std::uint32_t z1, std::uint32_t z2) {
            const Predictor old = tq[v];
            const glm::ivec3 pred = rule(old.stamp) ? old.change : glm::ivec3(0);
            const std::uint32_t z[3] = {z0, z1, z2};
            glm::ivec3 change;
            for (int a = 0; a < 3; ++a) {
              change[a] = std::int32_t(std::uint32_t(unzigzag(z[a])) + std::uint32_t(pred[a]));
              out[v][a] = std::bit_cast<float>(bitsOf(out[v][a]) + std::uint32_t(change[a]));
            }
            tq[v] = {change, std::uint32_t(s)};
          };
          std::uint32_t v = first;
          for (; v + kGroup <= first + len; v += kGroup) {
            std::uint32_t z[3][kGroup];
            getGroup(p, z);
            for (std::uint32_t e = 0; e < kGroup; ++e) apply(v + e, z[0][e], z[1][e], z[2][e]);
          }
          for (; v < first + len; ++v) {
            std::uint32_t z[3];
            getResiduals(p, z);
            apply(v, z[0], z[1], z[2]);
          }
          prev = first + len - 1u;
          left -= len;
        }
      }
    }
  });
}

void IterationCache::positionsAt(std::size_t step, std::vector<glm::vec3>& out) const {
  checkStep(step);
  std::lock_guard<std::mutex> lock(decodeMutex_);  // the predictor scratch is shared
  decode(step, out, scratch_);
}

void IterationCache::statesAt(std::size_t step, std::vector<VertexState>& out) const {
  checkStep(step);
  const Keyframe& kf = keyframeFor(step);
  out.assign(kf.states().begin(), kf.states().end());
  for (std::size_t s = kf.step + 1; s <= step; ++s) {
    const Delta& d = deltas_[s];
    for (std::size_t k = 0; k < d.restated.size(); ++k) out[d.restated[k]] = d.states[k];
  }
}

const StepStats& IterationCache::statsAt(std::size_t step) const {
  checkStep(step);
  return stats_[step];
}

}  // namespace surfwrap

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
constexpr std::size_t kCodePadding = 4;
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

#if defined(SURFWRAP_CACHE_AVX2)
std::atomic<bool> scalarEncoder{false};

// For each tag (byte counts - 1 of the three values, 2 bits each): the byte shuffle that packs a
// record (tag, z0, z1, z2 as little-endian 32-bit values) into putResiduals' layout, and the
// packed length.
struct PackShuffle {
  alignas(16) std::uint8_t mask[64][16];
  std::uint8_t length[64];
};
constexpr PackShuffle makePackShuffle() {
  PackShuffle p{};
  for (unsigned t = 0; t < 64; ++t) {
    unsigned o = 0;
    p.mask[t][o++] = 0;  // the tag
    for (unsigned a = 0; a < 3; ++a)
      for (unsigned b = 0; b <= ((t >> (2 * a)) & 3u); ++b) p.mask[t][o++] = std::uint8_t(4 * (a + 1) + b);
    p.length[t] = std::uint8_t(o);
    for (; o < 16; ++o) p.mask[t][o] = 0x80;  // zero
  }
  return p;
}
constexpr PackShuffle kPackShuffle = makePackShuffle();

__attribute__((target("avx2"))) inline __m256i load(const void* records, int k) {
  return _mm256_loadu_si256(static_cast<const __m256i*>(records) + k);
}

// Eight entries of one run (vertices v, v + 1, ..., v + 7) at once, the same bytes as eight
// calls of the per-entry code in encodeChunk: the bit changes, residuals, zigzags and byte
// counts in AVX2 lanes, then per entry the tag and the low bytes (putResiduals' layout). The
// lanes hold the entries in the order 0 2 4 6 1 3 5 7, the order a 4 x 4 transpose of the
// records gives. The tail advances as in the per-entry code. Writes at most
// 7 x 13 + 16 bytes at out (each entry's store is 16 bytes).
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
  const __m256i sign = _mm256_set1_epi32(std::int32_t(0x80000000u));
  const __m256i t1 = _mm256_set1_epi32(std::int32_t(0x800000FFu)), t2 = _mm256_set1_epi32(std::int32_t(0x8000FFFFu)),
                t3 = _mm256_set1_epi32(std::int32_t(0x80FFFFFFu));
  auto code = [&](__m256i change, __m256i old, __m256i& zig) __attribute__((target("avx2"))) {
    const __m256i r = _mm256_sub_epi32(change, _mm256_and_si256(old, use));
    zig = _mm256_xor_si256(_mm256_slli_epi32(r, 1), _mm256_srai_epi32(r, 31));
    const __m256i u = _mm256_xor_si256(zig, sign);  // unsigned order as signed
    return _mm256_sub_epi32(_mm256_setzero_si256(), _mm256_add_epi32(_mm256_add_epi32(_mm256_cmpgt_epi32(u, t1), _mm256_cmpgt_epi32(u, t2)),
                                                                      _mm256_cmpgt_epi32(u, t3)));  // byte count - 1
  };
  __m256i zx, zy, zz;
  const __m256i nx = code(cx, ox, zx), ny = code(cy, oy, zy), nz = code(cz, oz, zz);
  const __m256i tag = _mm256_or_si256(_mm256_or_si256(nx, _mm256_slli_epi32(ny, 2)), _mm256_slli_epi32(nz, 4));
  // Per entry a 16-byte record (tag, z0, z1, z2) as 32-bit values: a 4 x 4 transpose in each
  // 128-bit half puts entries 0 and 1 in r[0], 2 and 3 in r[1], ... (low half first). One byte
  // shuffle per entry then keeps the tag and each value's low bytes: one 16-byte store, where
  // byte-by-byte stores cost most of the encoder's instructions.
  const __m256i e0 = _mm256_unpacklo_epi32(tag, zx), e1 = _mm256_unpacklo_epi32(zy, zz);
  const __m256i e2 = _mm256_unpackhi_epi32(tag, zx), e3 = _mm256_unpackhi_epi32(zy, zz);
  const __m256i r[4] = {_mm256_unpacklo_epi64(e0, e1), _mm256_unpackhi_epi64(e0, e1), _mm256_unpacklo_epi64(e2, e3),
                        _mm256_unpackhi_epi64(e2, e3)};
  auto put = [&](__m128i record) __attribute__((target("avx2"))) {
    const unsigned t = unsigned(_mm_cvtsi128_si32(record)) & 63u;
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out),
                     _mm_shuffle_epi8(record, _mm_load_si128(reinterpret_cast<const __m128i*>(kPackShuffle.mask[t]))));
    out += kPackShuffle.length[t];
  };
  for (int k = 0; k < 4; ++k) {
    put(_mm256_castsi256_si128(r[k]));
    put(_mm256_extracti128_si256(r[k], 1));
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
// length - 1), then per vertex the three zigzags of (bit change - predicted change) as
// putResiduals writes them, from `out` on. Once more than `limit` bytes are written the chunk will be stored raw: the
// encoding stops there and returns nullptr. Either way the tail (positions, change, stamp)
// advances to the new state. `out` needs limit + kMaxOvershoot writable bytes.
constexpr std::size_t kMaxOvershoot = 2 * 5 + 8 + 7 * 13 + 16;  // a run header and its store's slack, eight entries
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
    std::uint32_t v = start;
#if defined(SURFWRAP_CACHE_AVX2)
    static const bool cpuHasAvx2 = __builtin_cpu_supports("avx2");
    if (cpuHasAvx2 && !scalarEncoder.load(std::memory_order_relaxed))
      for (; coding && v + 8 <= start + std::uint32_t(len); v += 8) {
        out = encodeEight(positions.data(), tailPos, tailPred, v, rule, std::uint32_t(step), out);
        coding = out <= end;  // out only grows: the same decision as after each entry
      }
#endif
    for (; v < start + std::uint32_t(len); ++v) {
#if defined(__SSE2__)
      // The three bit changes, their residuals and zigzags in SSE lanes; the predictor record
      // (change, stamp) is one 16-byte store.
      const __m128i q = _mm_loadu_si128(reinterpret_cast<const __m128i*>(&positions[v]));  // lane 3 (w) is not coded
      const __m128i change = _mm_sub_epi32(q, _mm_loadu_si128(reinterpret_cast<const __m128i*>(&tailPos[v])));
      const __m128i old = _mm_loadu_si128(reinterpret_cast<const __m128i*>(&tailPred[v]));
      const __m128i pred =
          _mm_and_si128(_mm_and_si128(old, chainMask), _mm_cmpeq_epi32(_mm_shuffle_epi32(old, 0xFF), previousV));
      if (coding) {
        const __m128i r = _mm_sub_epi32(change, pred);
        alignas(16) std::uint32_t z[4];
        _mm_store_si128(reinterpret_cast<__m128i*>(z), _mm_xor_si128(_mm_slli_epi32(r, 1), _mm_srai_epi32(r, 31)));
        out = putResiduals(out, z[0], z[1], z[2]);
        coding = out <= end;
      }
      _mm_storeu_si128(reinterpret_cast<__m128i*>(&tailPos[v]), q);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(&tailPred[v]),
                       _mm_or_si128(_mm_and_si128(change, _mm_setr_epi32(-1, -1, -1, 0)), _mm_setr_epi32(0, 0, 0, std::int32_t(std::uint32_t(step)))));
#else
      const IterationCache::Predictor old = tailPred[v];
      const glm::ivec3 pred = rule(old.stamp) ? old.change : glm::ivec3(0);
      const glm::vec4 q = positions[v];
      glm::ivec3 change;
      for (int a = 0; a < 3; ++a) change[a] = std::int32_t(bitsOf(q[a]) - bitsOf(tailPos[v][a]));
      if (coding) {
        std::uint32_t z[3];
        for (int a = 0; a < 3; ++a) z[a] = zigzag(std::int32_t(std::uint32_t(change[a]) - std::uint32_t(pred[a])));
        out = putResiduals(out, z[0], z[1], z[2]);
        coding = out <= end;
      }
      tailPos[v] = q;
      tailPred[v] = {change, std::uint32_t(step)};
#endif
    }
    prev = start + std::uint32_t(len) - 1u;
    k += len;
  }
  return coding ? out : nullptr;
}
}  // namespace

IterationCache::Keyframe::Keyframe(std::size_t s, std::span<const glm::vec4> p, std::span<const VertexState> st)
    : step(s), vertices(p.size()) {
  static_assert(alignof(glm::vec3) <= 16 && sizeof(VertexState) == 1);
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
  d.code.resize(offset[nc] + kCodePadding);
  std::memset(d.code.data() + offset[nc], 0, kCodePadding);
  d.chunks.resize(nc);
  // On one thread: the copy is what first touches the delta's fresh pages, and on this VM two
  // threads faulting in the same address space at once took 1-3x the time of one (the
  // keyframe copy likewise).
  for (std::size_t c = 0; c < nc; ++c) {
    const std::size_t n = start[c + 1] - start[c];
    d.chunks[c] = {moved[start[c]], std::uint32_t(n) | (raw[c] ? kRawChunk : 0u), offset[c]};
    if (raw[c])
      writeRawChunk(start[c], start[c + 1], positions, moved, d.code.data() + offset[c]);
    else
      std::memcpy(d.code.data() + offset[c], encodeScratch_.data() + kMaxCodedBytesPerEntry * start[c] + kMaxOvershoot * c,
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
  const std::size_t step = stats_.size();
  const std::size_t entries = moved.size() + restated.size();
  if (double(entriesSinceKeyframe_ + entries) > keyframeFactor_ * double(vertexCount_)) {
    keyframes_.emplace_back(step, positions, states);
    deltas_.emplace_back();
    glm::vec4* const tp = tail_.pos();  // stamps <= the keyframe predict nothing
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, moved.size(), 65536), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t k = r.begin(); k < r.end(); ++k) tp[moved[k]] = positions[moved[k]];
    });
    entriesSinceKeyframe_ = 0;
  } else {
    Delta d;
    encode(step, positions, moved, d);
    d.restated.assign(restated.begin(), restated.end());
    d.states.resize(restated.size());
    for (std::size_t k = 0; k < restated.size(); ++k) d.states[k] = states[restated[k]];
    entriesSinceKeyframe_ += entries;
    deltas_.push_back(std::move(d));
  }
  stats_.push_back(stats);
  recount();
}

void IterationCache::truncate(std::size_t last) {
  checkStep(last);
  stats_.resize(last + 1);
  deltas_.resize(last + 1);
  while (keyframes_.back().step > last) keyframes_.pop_back();
  entriesSinceKeyframe_ = 0;
  for (std::size_t s = keyframes_.back().step + 1; s <= last; ++s)
    entriesSinceKeyframe_ += deltas_[s].movedCount + deltas_[s].restated.size();
  std::vector<glm::vec3> p;
  decode(last, p, tail_);  // the encoder continues from state `last`
  widen(p, tail_.positions, Tail::kShift);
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
        const std::uint8_t* p = d.code.data() + c->offset;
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
          for (std::uint32_t v = first; v < first + len; ++v) {
            const Predictor old = tq[v];
            const glm::ivec3 pred = rule(old.stamp) ? old.change : glm::ivec3(0);
            glm::ivec3 change;
            std::uint32_t z[3];
            getResiduals(p, z);
            for (int a = 0; a < 3; ++a) {
              change[a] = std::int32_t(std::uint32_t(unzigzag(z[a])) + std::uint32_t(pred[a]));
              out[v][a] = std::bit_cast<float>(bitsOf(out[v][a]) + std::uint32_t(change[a]));
            }
            tq[v] = {change, std::uint32_t(s)};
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

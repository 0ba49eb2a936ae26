// Prevent Intersections (thesis 3.6.3): the guard a deformation pass runs on its proposal.
#include <algorithm>
#include <atomic>
#include <bit>
#include <climits>
#include <cmath>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#endif

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "deformer_flags.h"
#include "spatial_hash.h"
#include "surfwrap/deform/deformer.h"

namespace surfwrap {

using namespace detail;

namespace {
// localGuardRadius: a pair's squared radius from its two vertices' squared (spacing, step)
// radii (see localGuardRadii): the mean of the two squared spacings, at least either squared
// step, at most cap2 (the thesis radius, squared).
inline float pairRadius2(glm::vec2 a, glm::vec2 b, float cap2) {
  return std::min(cap2, std::max(0.5f * (a.x + b.x), std::max(a.y, b.y)));
}

constexpr float kCellPerRadius = 1.5f;
// The rounds' queries reach one radius (of the cells' 1.5): only the cells within it.
constexpr float kReach = 1.0f / kCellPerRadius;

// 8 values (32 bytes) from src to dst, which may overlap nothing.
template <class T> inline void copy8(T* dst, const T* src) {
  static_assert(sizeof(T) == 4);
#if defined(__SSE2__)
  const __m128 a = _mm_loadu_ps(reinterpret_cast<const float*>(src)), b = _mm_loadu_ps(reinterpret_cast<const float*>(src) + 4);
  _mm_storeu_ps(reinterpret_cast<float*>(dst), a);
  _mm_storeu_ps(reinterpret_cast<float*>(dst) + 4, b);
#else
  std::memcpy(dst, src, 32);
#endif
}

// Flags a vertex to send back (0 -> 1); true for the one call that does. A plain load first:
// in a stalled contraction most pairs hit vertices flagged already, and a failing
// compare-exchange costs a locked instruction all the same.
inline bool flagOnce(std::uint8_t& f) {
  std::atomic_ref<std::uint8_t> a(f);
  if (a.load(std::memory_order_relaxed) != 0) return false;
  std::uint8_t expected = 0;
  return a.compare_exchange_strong(expected, 1, std::memory_order_relaxed);
}

// A cell's candidates, gathered contiguously per coordinate (see round 1 below).
struct Buffer {
  std::vector<float> x, y, z, s, m;  // s, m: the local radius's squared spacing and step radii
  std::vector<std::int32_t> tag;
  void reserve(std::size_t n, bool local) {
    if (local && s.size() < n) s.resize(n), m.resize(n);
    if (tag.size() >= n) return;
    for (auto* a : {&x, &y, &z}) a->resize(n);
    tag.resize(n);
  }
};

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#define SURFWRAP_GUARD_AVX2 1
// What round 1's pair test of one cell reads and writes.
struct CellPass {
  const float *X, *Y, *Z;
  const std::int32_t* T;
  const std::uint32_t *nbOff, *nbItem;
  const glm::vec4* B;  // positions before the step
  float r2;
  const float *S, *M;  // localGuardRadius: per slot of the hash its (spacing, step) radii squared
  float cap2;          // the basis' radius, squared
  std::uint8_t* guardFlags;
};

// Round 1 for one cell with 8-wide AVX2 (chosen at run time): the same operations in the same
// order as the SSE path below, lane for lane (no FMA), so the same flags on any machine.
// Written without lambdas: they would not inherit the target.
// Local: localGuardRadius, each pair's own radius (pairRadius2, the same operations lane for
// lane) instead of the one radius.
template <bool Local>
__attribute__((target("avx2"))) void cellPairsAvx2(const CellPass& cp, Buffer& buf, std::vector<std::uint32_t>& mine,
                                                   std::uint32_t nOwn, const SpatialHash::SlotRange* ranges, int count,
                                                   std::uint32_t total) {
  buf.reserve(total + 8, Local);
  float* const gx = buf.x.data();
  float* const gy = buf.y.data();
  float* const gz = buf.z.data();
  std::int32_t* const tg = buf.tag.data();
  float* const gs = buf.s.data();
  float* const gm = buf.m.data();
  std::uint32_t at = 0;
  for (int k = 0; k < count; ++k) {
    const std::uint32_t s0 = ranges[k].begin, len = ranges[k].end - s0;
    std::uint32_t c = 0;
    do {
      _mm256_storeu_ps(gx + at + c, _mm256_loadu_ps(cp.X + s0 + c));
      _mm256_storeu_ps(gy + at + c, _mm256_loadu_ps(cp.Y + s0 + c));
      _mm256_storeu_ps(gz + at + c, _mm256_loadu_ps(cp.Z + s0 + c));
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(tg + at + c), _mm256_loadu_si256(reinterpret_cast<const __m256i*>(cp.T + s0 + c)));
      if constexpr (Local) {
        _mm256_storeu_ps(gs + at + c, _mm256_loadu_ps(cp.S + s0 + c));
        _mm256_storeu_ps(gm + at + c, _mm256_loadu_ps(cp.M + s0 + c));
      }
      c += 8;
    } while (c < len);
    at += len;
  }
  std::uint32_t lastMoved = total;
  while (lastMoved > 0 && tg[lastMoved - 1] >= 0) --lastMoved;
  if (lastMoved == 0) return;
  // The own points' rows of the edge list (prefetched a block ahead too, see round 1): fetched
  // before the gather's copies are used, so the misses overlap.
  for (std::uint32_t i = 0; i < nOwn; ++i)
    prefetchLine(cp.nbItem + cp.nbOff[std::uint32_t(tg[i]) & 0x7fffffffu]);
  const __m256i lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256 rr = _mm256_set1_ps(cp.r2);
  for (std::uint32_t i = 0; i < nOwn; ++i) {
    const bool vMoved = tg[i] < 0;
    const std::uint32_t v = std::uint32_t(tg[i]) & 0x7fffffffu;
    const std::uint32_t end = vMoved ? total : lastMoved;
    if (i + 1 >= end) continue;
    const std::uint32_t row0 = cp.nbOff[v], rowLen = cp.nbOff[v + 1] - row0;
    // v's edges (valence <= 8) in broadcasts, -1 past its valence (no vertex index is negative):
    // a group's edge lanes come from compares, so the group's mask keeps only the rare non-edge
    // pairs within the radius (nearly all pairs within it are edges) and the loop leaves most
    // groups on one well-predicted branch.
    const bool rowInRegs = rowLen <= 8;
    std::int32_t edgeOf[8];
    for (std::uint32_t e = 0; e < 8; ++e) edgeOf[e] = rowInRegs && e < rowLen ? std::int32_t(cp.nbItem[row0 + e]) : -1;
    const __m256i e0 = _mm256_set1_epi32(edgeOf[0]), e1 = _mm256_set1_epi32(edgeOf[1]), e2 = _mm256_set1_epi32(edgeOf[2]),
                  e3 = _mm256_set1_epi32(edgeOf[3]), e4 = _mm256_set1_epi32(edgeOf[4]), e5 = _mm256_set1_epi32(edgeOf[5]),
                  e6 = _mm256_set1_epi32(edgeOf[6]), e7 = _mm256_set1_epi32(edgeOf[7]);
    const __m256i index = _mm256_set1_epi32(0x7fffffff);
    const __m256 vx = _mm256_set1_ps(gx[i]), vy = _mm256_set1_ps(gy[i]), vz = _mm256_set1_ps(gz[i]);
    const __m256i first = _mm256_set1_epi32(std::int32_t(i)), last = _mm256_set1_epi32(std::int32_t(end)),
                  anyV = _mm256_set1_epi32(vMoved ? -1 : 0);
    // (the local arrays exist only with Local: not read otherwise)
    [[maybe_unused]] const __m256 vs = _mm256_set1_ps(Local ? gs[i] : 0.0f), vm = _mm256_set1_ps(Local ? gm[i] : 0.0f),
                                  half = _mm256_set1_ps(0.5f),
                                  cap2 = _mm256_set1_ps(cp.cap2);
    bool hit = false;
    for (std::uint32_t c = (i + 1) & ~7u; c < end; c += 8) {
      const __m256 dx = _mm256_sub_ps(_mm256_loadu_ps(gx + c), vx), dy = _mm256_sub_ps(_mm256_loadu_ps(gy + c), vy),
                   dz = _mm256_sub_ps(_mm256_loadu_ps(gz + c), vz);
      const __m256 dn = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)), _mm256_mul_ps(dz, dz));
      const __m256i j = _mm256_add_epi32(_mm256_set1_epi32(std::int32_t(c)), lanes);
      const __m256i tagU = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(tg + c));
      const __m256i us = _mm256_and_si256(tagU, index);
      const __m256i edges = _mm256_or_si256(_mm256_or_si256(_mm256_or_si256(_mm256_cmpeq_epi32(us, e0), _mm256_cmpeq_epi32(us, e1)),
                                                            _mm256_or_si256(_mm256_cmpeq_epi32(us, e2), _mm256_cmpeq_epi32(us, e3))),
                                            _mm256_or_si256(_mm256_or_si256(_mm256_cmpeq_epi32(us, e4), _mm256_cmpeq_epi32(us, e5)),
                                                            _mm256_or_si256(_mm256_cmpeq_epi32(us, e6), _mm256_cmpeq_epi32(us, e7))));
      const __m256i ok = _mm256_andnot_si256(edges, _mm256_and_si256(_mm256_and_si256(_mm256_cmpgt_epi32(j, first), _mm256_cmpgt_epi32(last, j)),
                                                                    _mm256_or_si256(anyV, _mm256_srai_epi32(tagU, 31))));
      __m256 limit = rr;
      // pairRadius2: min(cap2, max(0.5 (s_v + s_u), max(m_v, m_u))). _mm256_min/max_ps equal
      // std::min/max there because localGuardRadii never gives NaN radii; the pairs that pass
      // get no scalar re-test of the radius (the SSE path's candidate() has one).
      if constexpr (Local)
        limit = _mm256_min_ps(cap2, _mm256_max_ps(_mm256_mul_ps(half, _mm256_add_ps(vs, _mm256_loadu_ps(gs + c))),
                                                  _mm256_max_ps(vm, _mm256_loadu_ps(gm + c))));
      unsigned mask = unsigned(_mm256_movemask_ps(_mm256_and_ps(_mm256_cmp_ps(dn, limit, _CMP_NGE_UQ), _mm256_castsi256_ps(ok))));
      if (mask == 0) continue;
      alignas(32) float dns[8];
      _mm256_store_ps(dns, dn);
      do {
        const unsigned k = unsigned(std::countr_zero(mask));
        mask &= mask - 1;
        const std::uint32_t u = std::uint32_t(tg[c + k]) & 0x7fffffffu;
        bool edge = false;  // the compares above tested the edges of valence <= 8
        for (std::uint32_t e = 0; !rowInRegs && e < rowLen && !edge; ++e) edge = cp.nbItem[row0 + e] == u;
        if (edge) continue;
        const glm::vec3 d0 = glm::vec3(cp.B[u]) - glm::vec3(cp.B[v]);
        if (dns[k] >= glm::dot(d0, d0)) continue;
        hit = true;
        if (tg[c + k] < 0 && flagOnce(cp.guardFlags[u]))
          mine.push_back(u);
      } while (mask);
    }
    if (hit && vMoved && flagOnce(cp.guardFlags[v]))
      mine.push_back(v);
  }
}
#endif

#if defined(__SSE2__)
// pairRadius2 four pairs at a time: a vertex's own radii (vs, vm) broadcast against four others'
// (S, M), the same operations lane for lane (min/max equal std::min/max: the radii are never NaN).
inline __m128 pairRadius2x4(__m128 vs, __m128 vm, const float* S, const float* M, __m128 cap2) {
  return _mm_min_ps(cap2, _mm_max_ps(_mm_mul_ps(_mm_set1_ps(0.5f), _mm_add_ps(vs, _mm_loadu_ps(S))),
                                     _mm_max_ps(vm, _mm_loadu_ps(M))));
}
#endif

// The squared radius slotsWithin tests a slot against: one for all (the thesis radius, or the
// step's largest), or each slot's pair radius with the querying vertex (localGuardRadius).
struct OneRadius {
  float r2;
  float at(std::uint32_t) const { return r2; }
#if defined(__SSE2__)
  __m128 four(std::uint32_t) const { return _mm_set1_ps(r2); }
#endif
};
struct PairRadii {
  const float *S, *M;  // the slots' squared (spacing, step) radii
  glm::vec2 own;       // the querying vertex's
  float cap2;
  float at(std::uint32_t s) const { return pairRadius2(glm::vec2(S[s], M[s]), own, cap2); }
#if defined(__SSE2__)
  __m128 four(std::uint32_t s) const {
    return pairRadius2x4(_mm_set1_ps(own.x), _mm_set1_ps(own.y), S + s, M + s, _mm_set1_ps(cap2));
  }
#endif
};

// f(s) for the slots s in [s0, s1) of h whose indexed position q has !(|q - p|^2 >= limit.at(s)),
// the same float operations as the rounds' scalar test (d = q - p, (dx dx + dy dy) + dz dz), so
// no slot that test would accept is skipped: four slots per SSE step (the hash's arrays, and
// the slot radii, are readable past their end), the few that pass one by one.
template <class Limit, class F>
inline void slotsWithin(const SpatialHash& h, std::uint32_t s0, std::uint32_t s1, const glm::vec3& p, const Limit& limit,
                        F&& f) {
  const float* const X = h.xs();
  const float* const Y = h.ys();
  const float* const Z = h.zs();
#if defined(__SSE2__)
  const __m128 px = _mm_set1_ps(p.x), py = _mm_set1_ps(p.y), pz = _mm_set1_ps(p.z);
  for (std::uint32_t s = s0; s < s1; s += 4) {
    const __m128 dx = _mm_sub_ps(_mm_loadu_ps(X + s), px), dy = _mm_sub_ps(_mm_loadu_ps(Y + s), py),
                 dz = _mm_sub_ps(_mm_loadu_ps(Z + s), pz);
    const __m128 dn = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
    unsigned mask = unsigned(_mm_movemask_ps(_mm_cmpnge_ps(dn, limit.four(s))));
    if (s1 - s < 4) mask &= (1u << (s1 - s)) - 1u;
    for (; mask != 0; mask &= mask - 1) f(s + unsigned(std::countr_zero(mask)));
  }
#else
  for (std::uint32_t s = s0; s < s1; ++s) {
    const glm::vec3 d = glm::vec3(X[s], Y[s], Z[s]) - p;
    if (!(glm::dot(d, d) >= limit.at(s))) f(s);
  }
#endif
}

// The local radii of a hash's slots: S[s], M[s] = radii(s) for s < n, 0 in the kPad slots after.
template <class R>
void slotRadii(std::size_t n, R&& radii, std::vector<float>& S, std::vector<float>& M) {
  S.resize(n + SpatialHash::kPad);
  M.resize(n + SpatialHash::kPad);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 16384), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t s = r.begin(); s < r.end(); ++s) {
      const glm::vec2 l = radii(std::uint32_t(s));
      S[s] = l.x;
      M[s] = l.y;
    }
  });
  for (std::size_t s = n; s < n + SpatialHash::kPad; ++s) S[s] = M[s] = 0.0f;
}

// See forceGuardSse2ForTesting and forceGuardRoundsFromSentBackForTesting (spatial_hash.h).
std::atomic<bool> forceSse2{false};
std::atomic<bool> roundsFromSentBackOnly{false};
std::atomic<std::size_t> movedSideRounds{0};

}  // namespace

void detail::forceGuardSse2ForTesting(bool force) { forceSse2.store(force, std::memory_order_relaxed); }
void detail::forceGuardRoundsFromSentBackForTesting(bool force) { roundsFromSentBackOnly.store(force, std::memory_order_relaxed); }
std::size_t detail::guardRoundsFromMovedSideForTesting() { return movedSideRounds.load(std::memory_order_relaxed); }

const glm::vec2* Deformer::localGuardRadii(const glm::vec4* before, const glm::vec4* after, float basisRadius) {
  const std::size_t nv = mesh_.positions.size();
  guardLocal_.resize(nv);
  const float cap2 = basisRadius * basisRadius;
  // Per block of vertices its largest pair radius bound; their maximum is the same for any split.
  tbb::enumerable_thread_specific<float> largest(0.0f);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    float& m = largest.local();
    for (std::size_t v = r.begin(); v < r.end(); ++v) {
      // (1.1 x the RMS edge)^2 and (1.1 x the step)^2; inf (no edge) or NaN: the thesis radius.
      float spacing = std::min(cap2, 1.21f * edgeSq_[v]);
      if (!(spacing >= 0.0f)) spacing = cap2;
      const glm::vec3 d = glm::vec3(after[v]) - glm::vec3(before[v]);
      float step = 1.21f * glm::dot(d, d);
      if (!(step >= 0.0f)) step = cap2;
      guardLocal_[v] = glm::vec2(spacing, step);
      m = std::max(m, std::min(cap2, std::max(spacing, step)));
    }
  });
  localGuardMaxR2_ = 0.0f;
  for (float m : largest) localGuardMaxR2_ = std::max(localGuardMaxR2_, m);
  return guardLocal_.data();
}

std::size_t Deformer::guardIntersections(const glm::vec4* before, glm::vec4* after, std::vector<VertexState>& afterStates,
                                         const std::vector<VertexState>& beforeStates, std::vector<std::uint8_t>& flags) {
  // thesis 3.6.3: a vertex that came closer than the guard radius to a vertex it shares
  // no edge with goes back to its previous position. "Came closer" (distance shrank) lets
  // pairs that start close, e.g. split corner vertices of a cell mesh, move apart freely.
  const std::size_t nv = mesh_.positions.size();
  const float basisRadius = float(guardRadius_);
  if (!(basisRadius > 0.0f)) return 0;
  // The radius of a pair: the basis' (thesis 3.6.3), or with localGuardRadius its own (see
  // pairRadius2): the RMS of its two vertices' spacings (1.1 x the RMS edge in M_i), but at
  // least 1.1 x the longer of their two steps (what a vertex crossing a sheet between the two
  // tests can have left behind) and at most the basis' radius. r2 is then the largest pair
  // radius of the step (squared), which sizes the hash's cells; the distance filters test each
  // pair against its own, from per-slot copies of the vertices' radii.
  const glm::vec2* const L = params_.localGuardRadius ? localGuardRadii(before, after, basisRadius) : nullptr;
  const float radius = L ? std::sqrt(localGuardMaxR2_) : basisRadius;
  if (!(radius > 0.0f)) return 0;  // nothing moved and no spacing: no pair can have come closer
  const float r2 = L ? localGuardMaxR2_ : radius * radius;
  const float cap2 = basisRadius * basisRadius;
  auto pairR2 = [L, r2, cap2](std::uint32_t v, std::uint32_t u) { return L ? pairRadius2(L[v], L[u], cap2) : r2; };
  // The hash and the flags are reused between steps: rebuilding their buffers every step cost
  // more in page faults (tens of MB per step on 1M vertices) than the queries.
  if (!guardHash_) guardHash_ = {new detail::SpatialHash, [](detail::SpatialHash* h) { delete h; }};
  detail::SpatialHash& hash = *guardHash_;
  // Cells of 1.5 radii: pairs within the radius are still in neighbouring cells (the tests
  // are exact for any cell >= the radius), and each cell's fixed cost (its neighbourhood, the
  // gather) is shared by ~2.2x the points; 1.5 took the fewest instructions (-12% vs 1.0;
  // 1.25, 1.35 and 1.75 in between) with the same flagged set.
  hash.build(std::span<const glm::vec4>(after, nv), kCellPerRadius * radius, flags, kMoved);
  // The local radii per slot, so the distance filters test each pair against its own radius
  // (the hash indexes every vertex; the pad slots read 0).
  const float* SS = nullptr;
  const float* SM = nullptr;
  if (L) {
    slotRadii(nv, [&](std::uint32_t s) { return L[hash.pointAt(s)]; }, guardSlotS_, guardSlotM_);
    SS = guardSlotS_.data();
    SM = guardSlotM_.data();
  }
  guardFlags_.assign(nv, 0);
  auto flag = [&](std::size_t v) { return std::atomic_ref<std::uint8_t>(guardFlags_[v]); };
  auto adjacent = [&](std::uint32_t v, std::uint32_t u) {
    for (auto w : topo_.vertexNeighbours.row(v))
      if (w == u) return true;
    return false;
  };
  // Vertices flagged (0 -> 1) are collected per task and sorted (or, when many, read off the
  // flags): the set is a pure function of the positions, so the sorted list is the same for
  // any thread count, and a round that flags few costs what it flags, not a scan of every vertex.
  tbb::enumerable_thread_specific<std::vector<std::uint32_t>> found;
  auto take = [&](std::vector<std::uint32_t>& out) {
    out.clear();
    std::size_t count = 0;
    for (const auto& f : found) count += f.size();
    if (count <= nv / 64) {
      for (auto& f : found) {
        out.insert(out.end(), f.begin(), f.end());
        f.clear();
      }
      std::sort(out.begin(), out.end());
      return;
    }
    // Many flagged (a stalled contraction flags ~90% of the vertices in round 1): their flags
    // (1 = flagged in this round; those of earlier rounds are 2) list them in ascending order,
    // a parallel scan instead of a serial sort (~60 ms for 900k entries here).
    for (auto& f : found) f.clear();
    const std::size_t parts = std::clamp<std::size_t>(nv / 65536, 1, 64);
    std::vector<std::size_t> at(parts + 1, 0);
    const std::uint8_t* const gf = guardFlags_.data();
    auto part = [&](std::size_t k) { return std::pair(nv * k / parts, nv * (k + 1) / parts); };
    tbb::parallel_for(std::size_t(0), parts, [&](std::size_t k) {
      std::size_t c = 0;
      for (auto [v, e] = part(k); v < e; ++v) c += gf[v] == 1;
      at[k + 1] = c;
    });
    for (std::size_t k = 0; k < parts; ++k) at[k + 1] += at[k];
    out.resize(at[parts]);  // = count: each vertex is flagged (0 -> 1) and listed once
    tbb::parallel_for(std::size_t(0), parts, [&](std::size_t k) {
      std::uint32_t* o = out.data() + at[k];
      for (auto [v, e] = part(k); v < e; ++v)
        if (gf[v] == 1) *o++ = std::uint32_t(v);
    });
  };
  // Round 1, cell by cell, each pair of points in neighbouring cells once (the test is
  // symmetric: pu - pv = -(pv - pu) exactly): a pair where at least one vertex moved, closer
  // than the radius, not sharing an edge and closer than before flags each of its moved
  // vertices, as testing it from each moved side would. The candidates of a cell (its own
  // points, then its 13 forward neighbours' runs) are first copied into one contiguous,
  // per-coordinate buffer, so the distance tests run 4 pairs per SSE step with few loop exits;
  // the few pairs within the radius then get the edge test and the previous positions.
  const float* const X = hash.xs();
  const float* const Y = hash.ys();
  const float* const Z = hash.zs();
  const std::int32_t* const T = hash.tags();
  const std::uint32_t* const nbOff = topo_.vertexNeighbours.offsets.data();
  const std::uint32_t* const nbItem = topo_.vertexNeighbours.items.data();
  [[maybe_unused]] const std::size_t nbCount = topo_.vertexNeighbours.items.size();
  const glm::vec4* const B = before;
  tbb::enumerable_thread_specific<Buffer> buffers;
#if defined(SURFWRAP_GUARD_AVX2)
  static const bool cpuHasAvx2 = __builtin_cpu_supports("avx2");
  const bool useAvx2 = cpuHasAvx2 && !forceSse2.load(std::memory_order_relaxed);
  const CellPass cellPass{X, Y, Z, T, nbOff, nbItem, B, r2, SS, SM, cap2, guardFlags_.data()};
#endif
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, hash.blockCount(), 16), [&](const tbb::blocked_range<std::size_t>& r) {
    std::vector<std::uint32_t>& mine = found.local();
    Buffer& buf = buffers.local();
    hash.forEachCellForward(r.begin(), r.end(), [&](std::uint32_t nOwn, const detail::SpatialHash::SlotRange* ranges, int count,
                                                     std::uint32_t total) {
#if defined(SURFWRAP_GUARD_AVX2)
      if (useAvx2) {
        if (L)
          cellPairsAvx2<true>(cellPass, buf, mine, nOwn, ranges, count, total);
        else
          cellPairsAvx2<false>(cellPass, buf, mine, nOwn, ranges, count, total);
        return;
      }
#endif
      buf.reserve(total + 8, L != nullptr);
      float* const gx = buf.x.data();
      float* const gy = buf.y.data();
      float* const gz = buf.z.data();
      std::int32_t* const tg = buf.tag.data();
      // Gather, 8 slots per copy (the hash's arrays are readable past their end): a run of up
      // to 8 points is one copy per array whatever its length.
      std::uint32_t at = 0;
      for (int k = 0; k < count; ++k) {
        const std::uint32_t s0 = ranges[k].begin, len = ranges[k].end - s0;
        std::uint32_t c = 0;
        do {
          copy8(gx + at + c, X + s0 + c);
          copy8(gy + at + c, Y + s0 + c);
          copy8(gz + at + c, Z + s0 + c);
          copy8(tg + at + c, T + s0 + c);
          if (L) {
            copy8(buf.s.data() + at + c, SS + s0 + c);
            copy8(buf.m.data() + at + c, SM + s0 + c);
          }
          c += 8;
        } while (c < len);
        at += len;
      }
      // Pairs with neither vertex moved cannot have come closer: skip from the last moved one.
      std::uint32_t lastMoved = total;
      while (lastMoved > 0 && tg[lastMoved - 1] >= 0) --lastMoved;
      if (lastMoved == 0) return;
      for (std::uint32_t i = 0; i < nOwn; ++i) {
        const bool vMoved = tg[i] < 0;
        const std::uint32_t v = std::uint32_t(tg[i]) & 0x7fffffffu;
        const std::uint32_t end = vMoved ? total : lastMoved;
        if (i + 1 >= end) continue;
        bool hit = false;
        const std::uint32_t row0 = nbOff[v], rowLen = nbOff[v + 1] - row0;
#if defined(__SSE2__)
        // v's edges in two SSE registers (valence <= 8 and 8 readable items): the edge test
        // of a candidate is then a few branch-free compares instead of a loop over the row.
        const bool rowInRegs = rowLen <= 8 && std::size_t(row0) + 8 <= nbCount;
        __m128i row[2] = {_mm_setzero_si128(), _mm_setzero_si128()}, rowValid[2] = {row[0], row[1]};
        if (rowInRegs) {
          const __m128i lanes = _mm_setr_epi32(0, 1, 2, 3), len = _mm_set1_epi32(std::int32_t(rowLen));
          row[0] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(nbItem + row0));
          row[1] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(nbItem + row0 + 4));
          rowValid[0] = _mm_cmpgt_epi32(len, lanes);
          rowValid[1] = _mm_cmpgt_epi32(len, _mm_add_epi32(lanes, _mm_set1_epi32(4)));
        }
#endif
        auto isEdge = [&](std::uint32_t u) {
#if defined(__SSE2__)
          if (rowInRegs) {
            const __m128i uu = _mm_set1_epi32(std::int32_t(u));
            const __m128i eq = _mm_or_si128(_mm_and_si128(_mm_cmpeq_epi32(row[0], uu), rowValid[0]),
                                            _mm_and_si128(_mm_cmpeq_epi32(row[1], uu), rowValid[1]));
            return _mm_movemask_epi8(eq) != 0;
          }
#endif
          for (std::uint32_t k = 0; k < rowLen; ++k)
            if (nbItem[row0 + k] == u) return true;
          return false;
        };
        // Buffer entry j (i < j < end, v or u moved) with squared distance dn, not >= the limit
        // (r2, or the pair's own with the local radius): the rest of the test (the same
        // comparisons as ever, so NaN behaves as before), then flags.
        auto candidate = [&](std::uint32_t j, float dn) {
          const std::uint32_t u = std::uint32_t(tg[j]) & 0x7fffffffu;
          if (isEdge(u)) return;
          if (L && dn >= pairRadius2(L[u], L[v], cap2)) return;
          const glm::vec3 d0 = glm::vec3(B[u]) - glm::vec3(B[v]);
          if (dn >= glm::dot(d0, d0)) return;
          hit = true;
          if (tg[j] < 0 && flagOnce(guardFlags_[u])) mine.push_back(u);
        };
#if defined(__SSE2__)
        // dn = (dx dx + dy dy) + dz dz, as glm::dot evaluates it.
        const __m128 vx = _mm_set1_ps(gx[i]), vy = _mm_set1_ps(gy[i]), vz = _mm_set1_ps(gz[i]);
        const __m128 rr = _mm_set1_ps(r2);
        const float* const gs = buf.s.data();
        const float* const gm = buf.m.data();
        const __m128 vs = _mm_set1_ps(L ? gs[i] : 0.0f), vm = _mm_set1_ps(L ? gm[i] : 0.0f),
                     cap2v = _mm_set1_ps(cap2);
        const __m128i lane = _mm_setr_epi32(0, 1, 2, 3), first = _mm_set1_epi32(std::int32_t(i)),
                      last = _mm_set1_epi32(std::int32_t(end)), anyV = _mm_set1_epi32(vMoved ? -1 : 0);
        for (std::uint32_t c = (i + 1) & ~3u; c < end; c += 4) {
          const __m128 dx = _mm_sub_ps(_mm_loadu_ps(gx + c), vx), dy = _mm_sub_ps(_mm_loadu_ps(gy + c), vy),
                       dz = _mm_sub_ps(_mm_loadu_ps(gz + c), vz);
          const __m128 dn = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
          const __m128i j = _mm_add_epi32(_mm_set1_epi32(std::int32_t(c)), lane);
          const __m128i tagU = _mm_loadu_si128(reinterpret_cast<const __m128i*>(tg + c));
          const __m128i ok = _mm_and_si128(_mm_and_si128(_mm_cmpgt_epi32(j, first), _mm_cmpgt_epi32(last, j)),
                                           _mm_or_si128(anyV, _mm_srai_epi32(tagU, 31)));
          // localGuardRadius: pairRadius2 lane for lane (min(cap2, max(0.5 (s_v + s_u), max(m_v, m_u)))).
          const __m128 limit = !L ? rr : pairRadius2x4(vs, vm, gs + c, gm + c, cap2v);
          unsigned mask = unsigned(_mm_movemask_ps(_mm_and_ps(_mm_cmpnge_ps(dn, limit), _mm_castsi128_ps(ok))));
          if (mask == 0) continue;
          alignas(16) float dns[4];
          _mm_store_ps(dns, dn);
          do {
            const unsigned k = unsigned(std::countr_zero(mask));
            candidate(c + k, dns[k]);
            mask &= mask - 1;
          } while (mask);
        }
#else
        const glm::vec3 pv(gx[i], gy[i], gz[i]);
        for (std::uint32_t j = i + 1; j < end; ++j) {
          if (!vMoved && tg[j] >= 0) continue;
          const glm::vec3 d = glm::vec3(gx[j], gy[j], gz[j]) - pv;
          const float dn = glm::dot(d, d);
          if (dn >= r2) continue;
          candidate(j, dn);
        }
#endif
        if (hit && vMoved && flagOnce(guardFlags_[v])) mine.push_back(v);
      }
    },
    // The points' offsets in the edge list two blocks ahead, then their edge rows one block
    // ahead (reading the offsets, cached by then): in the hash's spatial order both mostly miss
    // the cache. Prefetched only at the start of their own cell, the rows still cost ~4 ms per
    // step of round 1's ~27 on the 1M torus (-15% with this stage).
    [&](std::uint32_t s0, std::uint32_t s1, int distance) {
      if (distance == 2) {
        for (std::uint32_t sl = s0; sl < s1; ++sl) prefetchLine(nbOff + (std::uint32_t(T[sl]) & 0x7fffffffu));
      } else {
        for (std::uint32_t sl = s0; sl < s1; ++sl) prefetchLine(nbItem + nbOff[std::uint32_t(T[sl]) & 0x7fffffffu]);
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
    // too. The flagged set is {u moved, not flagged : some v just sent back has
    // closerThanBefore(v, u)}, found from either side with the same arithmetic.
    auto closerThanBefore = [&](std::uint32_t v, const glm::vec3& b, std::uint32_t u) {
      const glm::vec3 d = glm::vec3(after[u]) - b;
      const float dn = glm::dot(d, d);
      if (dn >= pairR2(v, u)) return false;
      const glm::vec3 d0 = glm::vec3(before[u]) - b;
      return dn < glm::dot(d0, d0) && !adjacent(v, u);
    };
    // When more vertices went back than stayed moved (a contracting mesh the guard stalls: on
    // the 1M torus ~90% of the vertices from step 11 on), query from the moved side: index the
    // sent-back vertices' old positions and look around each moved one (~10x fewer candidates;
    // from the sent-back side these rounds cost ~120 ms per step there).
    std::vector<std::uint32_t> open;
    const bool manyBack = reverted.size() > nv / 8 && !roundsFromSentBackOnly.load(std::memory_order_relaxed);
    if (manyBack) {
      tbb::enumerable_thread_specific<std::vector<std::uint32_t>> openParts;
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 16384), [&](const tbb::blocked_range<std::size_t>& r) {
        auto& o = openParts.local();
        for (std::size_t u = r.begin(); u < r.end(); ++u)
          if ((flags[u] & kMoved) && flag(u).load(std::memory_order_relaxed) == 0) o.push_back(std::uint32_t(u));
      });
      for (auto& o : openParts) open.insert(open.end(), o.begin(), o.end());
    }
    if (manyBack && open.size() < reverted.size()) {  // none open: nothing more to flag
      if (!backHash_) backHash_ = {new detail::SpatialHash, [](detail::SpatialHash* h) { delete h; }};
      backPoints_.resize(reverted.size());
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, reverted.size(), 16384), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t k = r.begin(); k < r.end(); ++k) backPoints_[k] = before[reverted[k]];
      });
      backHash_->build(std::span<const glm::vec4>(backPoints_), kCellPerRadius * radius);
      const detail::SpatialHash& back = *backHash_;
      if (L) slotRadii(reverted.size(), [&](std::uint32_t s) { return L[reverted[back.pointAt(s)]]; }, backSlotS_, backSlotM_);
      movedSideRounds.fetch_add(1, std::memory_order_relaxed);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, open.size(), 256), [&](const tbb::blocked_range<std::size_t>& r) {
        std::vector<std::uint32_t>& mine = found.local();
        detail::SpatialHash::Cursor cur;  // `open` comes in ascending runs: consecutive queries share blocks
        for (std::size_t k = r.begin(); k < r.end(); ++k) {
          const std::uint32_t u = open[k];
          const glm::vec3 a(after[u]);
          bool hit = false;
          // Slot s holds before[v] bit for bit (a copy), v = reverted[pointAt(s)]; the filter's
          // d = before[v] - after[u] is the test's d negated, the same squares.
          auto test = [&](std::uint32_t s) {
            if (!hit) hit = closerThanBefore(reverted[back.pointAt(s)], glm::vec3(back.xs()[s], back.ys()[s], back.zs()[s]), u);
          };
          back.forEachRunNear(
              cur, a,
              [&](std::uint32_t s0, std::uint32_t s1) {
                if (hit) return;
                if (L)
                  slotsWithin(back, s0, s1, a, PairRadii{backSlotS_.data(), backSlotM_.data(), L[u], cap2}, test);
                else
                  slotsWithin(back, s0, s1, a, OneRadius{r2}, test);
              },
              kReach);
          if (hit) {
            flag(u).store(1, std::memory_order_relaxed);  // only this task looks at u
            mine.push_back(u);
          }
        }
      });
      take(reverted);
      continue;
    }
    // Otherwise from the sent-back side (the hash still holds the moved ones at their new
    // positions, which is current).
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, reverted.size(), 256), [&](const tbb::blocked_range<std::size_t>& r) {
      std::vector<std::uint32_t>& mine = found.local();
      detail::SpatialHash::Cursor cur;  // `reverted` ascends: consecutive queries share blocks
      for (std::size_t k = r.begin(); k < r.end(); ++k) {
        const std::uint32_t v = reverted[k];
        const glm::vec3 b(before[v]);
        // The hash holds each still-moved u at after[u] (a copy): the filter on its positions
        // passes every u the test accepts (sent-back or unmoved ones, stale there, are skipped).
        auto test = [&](std::uint32_t s) {
          const std::uint32_t u = hash.pointAt(s);
          if (u == v || flag(u).load(std::memory_order_relaxed) != 0 || !(flags[u] & kMoved)) return;
          if (!closerThanBefore(v, b, u)) return;
          if (flagOnce(guardFlags_[u])) mine.push_back(u);
        };
        hash.forEachRunNear(
            cur, b,
            [&](std::uint32_t s0, std::uint32_t s1) {
              if (L)
                slotsWithin(hash, s0, s1, b, PairRadii{SS, SM, L[v], cap2}, test);
              else
                slotsWithin(hash, s0, s1, b, OneRadius{r2}, test);
            },
            kReach);
      }
    });
    take(reverted);
  }
  return total;
}

}  // namespace surfwrap

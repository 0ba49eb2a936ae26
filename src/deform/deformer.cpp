#include "surfwrap/deform/deformer.h"

#include <algorithm>
#include <bit>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_reduce.h>

#include "deformer_flags.h"
#include "spatial_hash.h"
#include "surfwrap/core/error.h"

namespace surfwrap {

using namespace detail;

namespace {

constexpr std::size_t kGrain = 2048;
constexpr std::size_t kBlock = 8192;  // vertices per block of the fused statistics pass

template <class F> void parallelVertices(std::size_t n, F&& f) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t v = r.begin(); v < r.end(); ++v) f(v);
  });
}

std::atomic<bool> scalarStep{false};
std::atomic<bool> skipGuard{false};

bool sameBits(const glm::vec3& a, const glm::vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

}  // namespace

void detail::forceScalarStepForTesting(bool force) { scalarStep.store(force, std::memory_order_relaxed); }
bool detail::scalarStepForced() { return scalarStep.load(std::memory_order_relaxed); }
void detail::skipGuardForTesting(bool skip) { skipGuard.store(skip, std::memory_order_relaxed); }

Deformer::Deformer(TriMesh basis, const Volume& volume, const Volume& labels, DeformParams params)
    : mesh_(std::move(basis)), volume_(volume), labels_(labels), params_(params) {
  params_.validate();
  if (mesh_.empty() || mesh_.positions.empty()) throw ValueError("the basis mesh is empty (no triangles)");
  if (mesh_.positions.size() >= std::size_t(INT32_MAX)) throw ValueError("the basis mesh has too many vertices");
  if (volume_.empty() || labels_.empty()) throw ValueError("the target volume is empty");
  if (!(labels_.dims() == volume_.dims()) || labels_.type() != VoxelType::UInt8)
    throw ValueError("the target labels must be a uint8 volume on the target's grid");
  // Index space: a vertex a million voxels outside the volume is a unit or coordinate mistake
  // (and would overflow the cell indices of Prevent Intersections' hash).
  const glm::vec3 far(float(volume_.nx()) + 1e6f, float(volume_.ny()) + 1e6f, float(volume_.nz()) + 1e6f);
  for (std::size_t v = 0; v < mesh_.positions.size(); ++v) {
    const glm::vec3 p = mesh_.positions[v];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw ValueError("the basis mesh has a vertex with a non-finite coordinate");
    if (p.x < -1e6f || p.y < -1e6f || p.z < -1e6f || p.x > far.x || p.y > far.y || p.z > far.z)
      throw ValueError("basis mesh vertex " + std::to_string(v) + " lies at (" + std::to_string(p.x) + ", " +
                       std::to_string(p.y) + ", " + std::to_string(p.z) +
                       ") voxels, more than a million voxels outside the volume (wrong coordinates or units?)");
  }
  topo_ = MeshTopology::build(mesh_);  // validates the triangles
  // Per vertex the length of the row eq. 3.3 averages (open borders: the border row), as the
  // float the batched step divides by (0 = no row).
  centringCount_.resize(mesh_.positions.size());
  for (std::size_t v = 0; v < centringCount_.size(); ++v) {
    hasBorder_ = hasBorder_ || topo_.isBorder[v];
    centringCount_[v] = float(topo_.isBorder[v] ? topo_.borderNeighbours.row(v).size() : topo_.vertexNeighbours.row(v).size());
  }
  guardRadius_ = 1.1 * meanEdgeLength(mesh_, topo_);
  positions_.resize(mesh_.positions.size());
  for (std::size_t v = 0; v < positions_.size(); ++v) positions_[v] = glm::vec4(mesh_.positions[v], 0.0f);
  states_.assign(mesh_.positions.size(), VertexState::Free);
  buildTargetBricks();
}

void Deformer::buildTargetBricks() {
  // The voxel test reads one label per moving vertex per step at a random place in the label
  // volume; 1 bit per voxel in 4x4x4 bricks (one uint64 each) is 1/8 of the bytes and keeps a
  // vertex's neighbourhood in one word, so the test mostly hits the cache and the TLB.
  const Dims d = labels_.dims();
  brickDims_ = glm::i64vec3((d.nx + 3) / 4, (d.ny + 3) / 4, (d.nz + 3) / 4);
  const std::uint64_t words = std::uint64_t(brickDims_.x) * std::uint64_t(brickDims_.y) * std::uint64_t(brickDims_.z);
  checkAllocation(words * 8, "the target bit mask");
  targetBricks_.assign(words, 0);
  const std::uint8_t* labels = labels_.data<std::uint8_t>();
  tbb::parallel_for(std::int64_t(0), brickDims_.z, [&](std::int64_t bz) {  // one brick layer each
    for (std::int64_t k = bz * 4; k < std::min(d.nz, bz * 4 + 4); ++k)
      for (std::int64_t j = 0; j < d.ny; ++j) {
        const std::uint8_t* row = labels + labels_.linearIndex(0, j, k);
        for (std::int64_t i = 0; i < d.nx; ++i)
          if (row[i]) targetBricks_[brickWord(i, j, k)] |= std::uint64_t(1) << brickBit(i, j, k);
      }
  });
}

void Deformer::setState(std::span<const glm::vec3> positions, std::span<const VertexState> states) {
  if (positions.size() != mesh_.positions.size() || states.size() != mesh_.positions.size())
    throw ValueError("mesh state has " + std::to_string(positions.size()) + " vertices, the mesh " +
                     std::to_string(mesh_.positions.size()));
  for (std::size_t v = 0; v < positions.size(); ++v) positions_[v] = glm::vec4(positions[v], 0.0f);
  states_.assign(states.begin(), states.end());
  normalsValid_ = false;
  positions3Valid_ = false;
  moved_.clear();
  restated_.clear();
}

const std::vector<glm::vec3>& Deformer::positions() const {
  std::lock_guard<std::mutex> lock(positions3Mutex_);
  if (!positions3Valid_) {
    positions3_.resize(positions_.size());
    parallelVertices(positions_.size(), [&](std::size_t v) { positions3_[v] = glm::vec3(positions_[v]); });
    positions3Valid_ = true;
  }
  return positions3_;
}

namespace {

#if defined(__SSE2__)
inline __m128 load4(const glm::vec4& v) { return _mm_loadu_ps(&v.x); }
// An entry of a padded vec3 array (faceNormals_) as 16 bytes: x, y, z and the next entry's x.
inline __m128 load4(const glm::vec3& v) { return _mm_loadu_ps(&v.x); }
inline void store4(glm::vec4& v, __m128 x) { _mm_storeu_ps(&v.x, x); }

// The sum of rows[it[0]], rows[it[1]], ... in row order from 0 (a neighbour sum, eq. 3.3, or a
// sum of face normals, eq. 3.6). The common row lengths are straight-line code: in a loop, its
// exit branch and counters cost more than the additions (-7% in the step's first loop, -10% in
// the statistics pass). The same operations in the same order, so the same bits.
template <int N, class Row>
__attribute__((always_inline)) inline __m128 sumRowOf(const Row* rows, const std::uint32_t* it) {
  __m128 sum = _mm_setzero_ps();
#pragma GCC unroll 8
  for (int k = 0; k < N; ++k) sum = _mm_add_ps(sum, load4(rows[it[k]]));
  return sum;
}
// Rows: vec4 (positions), or vec3 of a padded array (face normals; lane 3 then sums no w).
template <class Row>
__attribute__((always_inline)) inline __m128 sumRow(const Row* rows, const std::uint32_t* it, const std::uint32_t* end) {
  switch (end - it) {
    case 6: return sumRowOf<6, Row>(rows, it);  // closed meshes: the mean valence
    case 5: return sumRowOf<5, Row>(rows, it);
    case 7: return sumRowOf<7, Row>(rows, it);
    case 4: return sumRowOf<4, Row>(rows, it);
    default: break;
  }
  __m128 sum = _mm_setzero_ps();
  for (; it != end; ++it) sum = _mm_add_ps(sum, load4(rows[*it]));
  return sum;
}

// The lane kernels (deformer_lanes.inc) four floats wide, and with AVX2 eight or with AVX-512
// sixteen wide where the CPU has it. All give the same bits; tests cap the width
// (forceLaneWidthForTesting).
namespace lanes_sse {
constexpr int W = 4;
using F = __m128;
using I = __m128i;
inline F add(F a, F b) { return _mm_add_ps(a, b); }
inline F sub(F a, F b) { return _mm_sub_ps(a, b); }
inline F mul(F a, F b) { return _mm_mul_ps(a, b); }
inline F div(F a, F b) { return _mm_div_ps(a, b); }
inline F sqrtv(F a) { return _mm_sqrt_ps(a); }
inline F andv(F a, F b) { return _mm_and_ps(a, b); }
inline F selectv(F mask, F a, F b) { return _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b)); }
inline F cmpgt(F a, F b) { return _mm_cmpgt_ps(a, b); }
inline F cmpge(F a, F b) { return _mm_cmpge_ps(a, b); }
inline F cmplt(F a, F b) { return _mm_cmplt_ps(a, b); }
inline F minv(F a, F b) { return _mm_min_ps(a, b); }
inline F maxv(F a, F b) { return _mm_max_ps(a, b); }
inline F set1(float x) { return _mm_set1_ps(x); }
inline F zerov() { return _mm_setzero_ps(); }
inline F loadv(const float* p) { return _mm_loadu_ps(p); }
inline void storev(float* p, F a) { _mm_storeu_ps(p, a); }
inline I cvtt(F a) { return _mm_cvttps_epi32(a); }
inline I set1i(std::uint32_t x) { return _mm_set1_epi32(std::int32_t(x)); }
// Word (i / 4) + bx ((j / 4) + by (k / 4)) and bit (i & 3) | (j & 3) << 2 | (k & 3) << 4 of
// voxel (i, j, k) in the 4x4x4-brick bit mask (SSE2 has no 32-bit multiply: per lane).
inline void brickIndex(I i, I j, I k, I bx, I by, std::uint32_t* word, std::uint32_t* bit) {
  alignas(16) std::uint32_t ii[4], jj[4], kk[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(ii), i);
  _mm_store_si128(reinterpret_cast<__m128i*>(jj), j);
  _mm_store_si128(reinterpret_cast<__m128i*>(kk), k);
  const std::uint32_t x = std::uint32_t(_mm_cvtsi128_si32(bx)), y = std::uint32_t(_mm_cvtsi128_si32(by));
  for (int l = 0; l < 4; ++l) {
    word[l] = (ii[l] >> 2) + x * ((jj[l] >> 2) + y * (kk[l] >> 2));
    bit[l] = (ii[l] & 3u) | (jj[l] & 3u) << 2 | (kk[l] & 3u) << 4;
  }
}
inline unsigned movemask(F a) { return unsigned(_mm_movemask_ps(a)); }
inline unsigned sameBitsMask(F ax, F ay, F az, F bx, F by, F bz) {
  const __m128i e = _mm_and_si128(_mm_and_si128(_mm_cmpeq_epi32(_mm_castps_si128(ax), _mm_castps_si128(bx)),
                                                _mm_cmpeq_epi32(_mm_castps_si128(ay), _mm_castps_si128(by))),
                                  _mm_cmpeq_epi32(_mm_castps_si128(az), _mm_castps_si128(bz)));
  return unsigned(_mm_movemask_ps(_mm_castsi128_ps(e)));
}
// x, y, z of four rows (x, y, z, w) at r[0..3].
inline void transposeIn(const float* const* r, F& x, F& y, F& z) {
  __m128 a = _mm_loadu_ps(r[0]), b = _mm_loadu_ps(r[1]), c = _mm_loadu_ps(r[2]), d = _mm_loadu_ps(r[3]);
  _MM_TRANSPOSE4_PS(a, b, c, d);
  x = a, y = b, z = c;
}
inline void transposeOut(F x, F y, F z, glm::vec4* out) {
  __m128 w = _mm_setzero_ps();
  _MM_TRANSPOSE4_PS(x, y, z, w);
  store4(out[0], x), store4(out[1], y), store4(out[2], z), store4(out[3], w);
}
// Four vec3 from x, y, z: three 16-byte stores [x0 y0 z0 x1] [y1 z1 x2 y2] [z2 x3 y3 z3].
inline void transposeOut3(F x, F y, F z, glm::vec3* out) {
  const __m128 xyLo = _mm_unpacklo_ps(x, y), xyHi = _mm_unpackhi_ps(x, y);  // x0 y0 x1 y1, x2 y2 x3 y3
  const __m128 a = _mm_shuffle_ps(xyLo, _mm_shuffle_ps(z, x, _MM_SHUFFLE(1, 1, 0, 0)), _MM_SHUFFLE(2, 0, 1, 0));
  const __m128 b = _mm_shuffle_ps(_mm_shuffle_ps(y, z, _MM_SHUFFLE(1, 1, 1, 1)), xyHi, _MM_SHUFFLE(1, 0, 2, 0));
  const __m128 c = _mm_shuffle_ps(_mm_shuffle_ps(z, xyHi, _MM_SHUFFLE(3, 2, 2, 2)), _mm_shuffle_ps(xyHi, z, _MM_SHUFFLE(3, 3, 3, 3)),
                                  _MM_SHUFFLE(2, 0, 2, 0));
  float* const f = &out[0].x;
  _mm_storeu_ps(f, a), _mm_storeu_ps(f + 4, b), _mm_storeu_ps(f + 8, c);
}
#include "deformer_lanes.inc"
}  // namespace lanes_sse

#if defined(__x86_64__) || defined(__i386__)
#define SURFWRAP_LANES_AVX2 1
#pragma GCC push_options
#pragma GCC target("avx2")
namespace lanes_avx2 {
constexpr int W = 8;
using F = __m256;
using I = __m256i;
inline F add(F a, F b) { return _mm256_add_ps(a, b); }
inline F sub(F a, F b) { return _mm256_sub_ps(a, b); }
inline F mul(F a, F b) { return _mm256_mul_ps(a, b); }
inline F div(F a, F b) { return _mm256_div_ps(a, b); }
inline F sqrtv(F a) { return _mm256_sqrt_ps(a); }
inline F andv(F a, F b) { return _mm256_and_ps(a, b); }
inline F selectv(F mask, F a, F b) { return _mm256_blendv_ps(b, a, mask); }
inline F cmpgt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
inline F cmpge(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
inline F cmplt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
inline F minv(F a, F b) { return _mm256_min_ps(a, b); }
inline F maxv(F a, F b) { return _mm256_max_ps(a, b); }
inline F set1(float x) { return _mm256_set1_ps(x); }
inline F zerov() { return _mm256_setzero_ps(); }
inline F loadv(const float* p) { return _mm256_loadu_ps(p); }
inline void storev(float* p, F a) { _mm256_storeu_ps(p, a); }
inline I cvtt(F a) { return _mm256_cvttps_epi32(a); }
inline I set1i(std::uint32_t x) { return _mm256_set1_epi32(std::int32_t(x)); }
inline void brickIndex(I i, I j, I k, I bx, I by, std::uint32_t* word, std::uint32_t* bit) {
  const __m256i three = _mm256_set1_epi32(3);
  const __m256i w = _mm256_add_epi32(
      _mm256_srli_epi32(i, 2),
      _mm256_mullo_epi32(bx, _mm256_add_epi32(_mm256_srli_epi32(j, 2), _mm256_mullo_epi32(by, _mm256_srli_epi32(k, 2)))));
  const __m256i b = _mm256_or_si256(_mm256_or_si256(_mm256_and_si256(i, three), _mm256_slli_epi32(_mm256_and_si256(j, three), 2)),
                                    _mm256_slli_epi32(_mm256_and_si256(k, three), 4));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(word), w);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(bit), b);
}
inline unsigned movemask(F a) { return unsigned(_mm256_movemask_ps(a)); }
inline unsigned sameBitsMask(F ax, F ay, F az, F bx, F by, F bz) {
  const __m256i e = _mm256_and_si256(_mm256_and_si256(_mm256_cmpeq_epi32(_mm256_castps_si256(ax), _mm256_castps_si256(bx)),
                                                      _mm256_cmpeq_epi32(_mm256_castps_si256(ay), _mm256_castps_si256(by))),
                                     _mm256_cmpeq_epi32(_mm256_castps_si256(az), _mm256_castps_si256(bz)));
  return unsigned(_mm256_movemask_ps(_mm256_castsi256_ps(e)));
}
// Rows k and k + 4 share a 256-bit register; the 4 x 4 transpose then runs in both halves.
inline void transposeIn(const float* const* r, F& x, F& y, F& z) {
  auto pair = [&](int k) { return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(r[k])), _mm_loadu_ps(r[k + 4]), 1); };
  const __m256 a0 = pair(0), a1 = pair(1), a2 = pair(2), a3 = pair(3);
  const __m256 t0 = _mm256_unpacklo_ps(a0, a1), t1 = _mm256_unpacklo_ps(a2, a3);
  const __m256 t2 = _mm256_unpackhi_ps(a0, a1), t3 = _mm256_unpackhi_ps(a2, a3);
  x = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0));
  y = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2));
  z = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0));
}
inline void transposeOut(F x, F y, F z, glm::vec4* out) {
  const __m256 w = _mm256_setzero_ps();
  const __m256 t0 = _mm256_unpacklo_ps(x, y), t1 = _mm256_unpacklo_ps(z, w);
  const __m256 t2 = _mm256_unpackhi_ps(x, y), t3 = _mm256_unpackhi_ps(z, w);
  const __m256 r0 = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0)), r1 = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 r2 = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0)), r3 = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(3, 2, 3, 2));
  _mm_storeu_ps(&out[0].x, _mm256_castps256_ps128(r0)), _mm_storeu_ps(&out[1].x, _mm256_castps256_ps128(r1));
  _mm_storeu_ps(&out[2].x, _mm256_castps256_ps128(r2)), _mm_storeu_ps(&out[3].x, _mm256_castps256_ps128(r3));
  _mm_storeu_ps(&out[4].x, _mm256_extractf128_ps(r0, 1)), _mm_storeu_ps(&out[5].x, _mm256_extractf128_ps(r1, 1));
  _mm_storeu_ps(&out[6].x, _mm256_extractf128_ps(r2, 1)), _mm_storeu_ps(&out[7].x, _mm256_extractf128_ps(r3, 1));
}
// Eight vec3 from x, y, z: three 32-byte stores. Coordinate c of vertex k goes to float 3k + c,
// i.e. register (3k + c) / 8, lane (3k + c) % 8: one permute per coordinate puts each value in
// its lane, two blends per register pick the coordinates.
inline void transposeOut3(F x, F y, F z, glm::vec3* out) {
  const __m256 xp = _mm256_permutevar8x32_ps(x, _mm256_setr_epi32(0, 3, 6, 1, 4, 7, 2, 5));
  const __m256 yp = _mm256_permutevar8x32_ps(y, _mm256_setr_epi32(5, 0, 3, 6, 1, 4, 7, 2));
  const __m256 zp = _mm256_permutevar8x32_ps(z, _mm256_setr_epi32(2, 5, 0, 3, 6, 1, 4, 7));
  float* const f = &out[0].x;
  _mm256_storeu_ps(f, _mm256_blend_ps(_mm256_blend_ps(xp, yp, 0x92), zp, 0x24));
  _mm256_storeu_ps(f + 8, _mm256_blend_ps(_mm256_blend_ps(xp, yp, 0x24), zp, 0x49));
  _mm256_storeu_ps(f + 16, _mm256_blend_ps(_mm256_blend_ps(xp, yp, 0x49), zp, 0x92));
}
#include "deformer_lanes.inc"
}  // namespace lanes_avx2
#pragma GCC pop_options

// Sixteen wide where the CPU has AVX-512 (F and DQ). Compares give all-ones lanes as in the
// narrower widths (a mask register converted to a vector), so the kernels stay the same code.
// GCC would contract a multiply and an add into a fused multiply-add with this target (FMA
// comes with it), which rounds once instead of twice: the deform library is compiled with
// -ffp-contract=off (src/deform/CMakeLists.txt) so every width gives the same bits.
#define SURFWRAP_LANES_AVX512 1
#pragma GCC push_options
#pragma GCC target("avx2,avx512f,avx512dq")
// GCC 12's AVX-512 headers start some conversions from _mm512_undefined_*(), which it then
// reports as uninitialised (a false positive in the compiler's own header).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
namespace lanes_avx512 {
constexpr int W = 16;
using F = __m512;
using I = __m512i;
inline F fromMask(__mmask16 m) { return _mm512_castsi512_ps(_mm512_movm_epi32(m)); }
inline __mmask16 toMask(F a) { return _mm512_movepi32_mask(_mm512_castps_si512(a)); }
inline F add(F a, F b) { return _mm512_add_ps(a, b); }
inline F sub(F a, F b) { return _mm512_sub_ps(a, b); }
inline F mul(F a, F b) { return _mm512_mul_ps(a, b); }
inline F div(F a, F b) { return _mm512_div_ps(a, b); }
inline F sqrtv(F a) { return _mm512_sqrt_ps(a); }
inline F andv(F a, F b) { return _mm512_and_ps(a, b); }
inline F selectv(F mask, F a, F b) { return _mm512_mask_blend_ps(toMask(mask), b, a); }
inline F cmpgt(F a, F b) { return fromMask(_mm512_cmp_ps_mask(a, b, _CMP_GT_OQ)); }
inline F cmpge(F a, F b) { return fromMask(_mm512_cmp_ps_mask(a, b, _CMP_GE_OQ)); }
inline F cmplt(F a, F b) { return fromMask(_mm512_cmp_ps_mask(a, b, _CMP_LT_OQ)); }
inline F minv(F a, F b) { return _mm512_min_ps(a, b); }
inline F maxv(F a, F b) { return _mm512_max_ps(a, b); }
inline F set1(float x) { return _mm512_set1_ps(x); }
inline F zerov() { return _mm512_setzero_ps(); }
inline F loadv(const float* p) { return _mm512_loadu_ps(p); }
inline void storev(float* p, F a) { _mm512_storeu_ps(p, a); }
inline I cvtt(F a) { return _mm512_cvttps_epi32(a); }
inline I set1i(std::uint32_t x) { return _mm512_set1_epi32(std::int32_t(x)); }
inline void brickIndex(I i, I j, I k, I bx, I by, std::uint32_t* word, std::uint32_t* bit) {
  const __m512i three = _mm512_set1_epi32(3);
  const __m512i w = _mm512_add_epi32(
      _mm512_srli_epi32(i, 2),
      _mm512_mullo_epi32(bx, _mm512_add_epi32(_mm512_srli_epi32(j, 2), _mm512_mullo_epi32(by, _mm512_srli_epi32(k, 2)))));
  const __m512i b = _mm512_or_si512(_mm512_or_si512(_mm512_and_si512(i, three), _mm512_slli_epi32(_mm512_and_si512(j, three), 2)),
                                    _mm512_slli_epi32(_mm512_and_si512(k, three), 4));
  _mm512_storeu_si512(word, w);
  _mm512_storeu_si512(bit, b);
}
inline unsigned movemask(F a) { return unsigned(toMask(a)); }
inline unsigned sameBitsMask(F ax, F ay, F az, F bx, F by, F bz) {
  return unsigned(_mm512_cmpeq_epi32_mask(_mm512_castps_si512(ax), _mm512_castps_si512(bx)) &
                  _mm512_cmpeq_epi32_mask(_mm512_castps_si512(ay), _mm512_castps_si512(by)) &
                  _mm512_cmpeq_epi32_mask(_mm512_castps_si512(az), _mm512_castps_si512(bz)));
}
// Rows k, k + 4, k + 8 and k + 12 share a register; the 4 x 4 transpose runs in each quarter.
inline void transposeIn(const float* const* r, F& x, F& y, F& z) {
  auto quad = [&](int k) {
    const __m512 lo = _mm512_castps256_ps512(_mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(r[k])), _mm_loadu_ps(r[k + 4]), 1));
    const __m256 hi = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(r[k + 8])), _mm_loadu_ps(r[k + 12]), 1);
    return _mm512_insertf32x8(lo, hi, 1);
  };
  const __m512 a0 = quad(0), a1 = quad(1), a2 = quad(2), a3 = quad(3);
  const __m512 t0 = _mm512_unpacklo_ps(a0, a1), t1 = _mm512_unpacklo_ps(a2, a3);
  const __m512 t2 = _mm512_unpackhi_ps(a0, a1), t3 = _mm512_unpackhi_ps(a2, a3);
  x = _mm512_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0));
  y = _mm512_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2));
  z = _mm512_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0));
}
inline void transposeOut(F x, F y, F z, glm::vec4* out) {
  const __m512 w = _mm512_setzero_ps();
  const __m512 t0 = _mm512_unpacklo_ps(x, y), t1 = _mm512_unpacklo_ps(z, w);
  const __m512 t2 = _mm512_unpackhi_ps(x, y), t3 = _mm512_unpackhi_ps(z, w);
  const __m512 r[4] = {_mm512_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0)), _mm512_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2)),
                       _mm512_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0)), _mm512_shuffle_ps(t2, t3, _MM_SHUFFLE(3, 2, 3, 2))};
  for (int k = 0; k < 4; ++k) {  // register k holds rows k, k + 4, k + 8, k + 12
    _mm_storeu_ps(&out[k].x, _mm512_extractf32x4_ps(r[k], 0)), _mm_storeu_ps(&out[k + 4].x, _mm512_extractf32x4_ps(r[k], 1));
    _mm_storeu_ps(&out[k + 8].x, _mm512_extractf32x4_ps(r[k], 2)), _mm_storeu_ps(&out[k + 12].x, _mm512_extractf32x4_ps(r[k], 3));
  }
}
// Sixteen vec3: AVX2's eight twice (halves of the registers).
inline void transposeOut3(F x, F y, F z, glm::vec3* out) {
  lanes_avx2::transposeOut3(_mm512_castps512_ps256(x), _mm512_castps512_ps256(y), _mm512_castps512_ps256(z), out);
  lanes_avx2::transposeOut3(_mm512_extractf32x8_ps(x, 1), _mm512_extractf32x8_ps(y, 1), _mm512_extractf32x8_ps(z, 1), out + 8);
}
#include "deformer_lanes.inc"
}  // namespace lanes_avx512
#pragma GCC diagnostic pop
#pragma GCC pop_options
#endif

std::atomic<int> laneCap{0};  // tests: the widest lanes allowed (0: any)
bool avx2Lanes() {
#if defined(SURFWRAP_LANES_AVX2)
  static const bool have = __builtin_cpu_supports("avx2");
  const int cap = laneCap.load(std::memory_order_relaxed);
  return have && (cap == 0 || cap >= 8);
#else
  return false;
#endif
}
bool avx512Lanes() {
#if defined(SURFWRAP_LANES_AVX512)
  // The CPU's features only: the cap (tests) is read on every call, never cached.
  static const bool have =
      __builtin_cpu_supports("avx2") && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq");
  const int cap = laneCap.load(std::memory_order_relaxed);
  return have && (cap == 0 || cap >= 16);
#else
  return false;
#endif
}
#endif  // __SSE2__

}  // namespace

void detail::forceLaneWidthForTesting(int maxWidth) {
#if defined(__SSE2__)
  laneCap.store(maxWidth, std::memory_order_relaxed);
#else
  (void)maxWidth;
#endif
}

void Deformer::computeFaceNormals(const glm::vec4* positions) {
  // Unit face normals; a vertex's plain mean of them is its m (eq. 3.6), w = m / |m|.
  const std::size_t nt = mesh_.triangles.size();
  faceNormals_.resize(nt + 1);
  faceNormals_[nt] = glm::vec3(0.0f);  // the spare entry (see faceNormals_)
  const glm::uvec3* const T = mesh_.triangles.data();
  const glm::vec4* const P = positions;
  glm::vec3* const FN = faceNormals_.data();
  auto one = [&](std::size_t t) {
    const glm::vec3 a(P[T[t].x]);
    const glm::vec3 n = glm::cross(glm::vec3(P[T[t].y]) - a, glm::vec3(P[T[t].z]) - a);
    const float len = glm::length(n);
    FN[t] = len > 0.0f ? n / len : glm::vec3(0.0f);
  };
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, kGrain), [&](const tbb::blocked_range<std::size_t>& r) {
    std::size_t t = r.begin();
    // Eight or four triangles at a time (the same bits as `one`), the rest one by one.
#if defined(SURFWRAP_LANES_AVX512)
    if (avx512Lanes()) t = lanes_avx512::faceNormals(T, P, FN, t, r.end());
#endif
#if defined(SURFWRAP_LANES_AVX2)
    if (avx2Lanes()) t = lanes_avx2::faceNormals(T, P, FN, t, r.end());
#endif
#if defined(__SSE2__)
    t = lanes_sse::faceNormals(T, P, FN, t, r.end());
#endif
    for (; t < r.end(); ++t) one(t);
  });
}

namespace {
// The mean of vertex v's unit face normals (eq. 3.6), w = 0; from raw pointers, so a loop that
// also stores bytes does not reload the arrays' addresses for every vertex.
__attribute__((always_inline)) inline glm::vec4 meanFaceNormal(const std::uint32_t* offsets, const std::uint32_t* items,
                                                               const glm::vec3* faceNormals, std::size_t v) {
  const std::uint32_t* it = items + offsets[v];
  const std::uint32_t* const end = items + offsets[v + 1];
  if (it == end) return glm::vec4(0.0f);
  const float count = float(end - it);
#if defined(__SSE2__)
  const __m128 sum = sumRow(faceNormals, it, end);
  glm::vec4 m;
  const __m128 xyz = _mm_castsi128_ps(_mm_setr_epi32(-1, -1, -1, 0));
  store4(m, _mm_and_ps(_mm_div_ps(sum, _mm_set1_ps(count)), xyz));  // w = 0
  return m;
#else
  glm::vec3 sum(0.0f);
  for (; it != end; ++it) sum += glm::vec3(faceNormals[*it]);
  return glm::vec4(sum / count, 0.0f);
#endif
}
}  // namespace

namespace {
// A vertex's motion in the step's statistics: |q - p| in float, as glm::length evaluates it
// (sqrt((dx dx + dy dy) + dz dz), the lanes do the same), summed in double. Summation order
// (the same bits for any thread count and any SIMD width): per block of kBlock vertices, chunks
// of kMotionChunk from the block's start, each as four partial sums (vertex l of the chunk into
// sum l mod 4) combined as (s0 + s1) + (s2 + s3), the chunks added in order. d holds the chunk's
// motions, 0 for vertices that did not move, padded with zeros to a multiple of 4 (d >= 0, so
// +0 changes no sum). A double square root per vertex, or one long chain of additions, cost
// more than the rest of the statistics.
constexpr std::size_t kMotionChunk = 64;
inline float vertexMotion(const glm::vec3& q, const glm::vec3& p) { return glm::length(q - p); }
// Adds the chunk's motions to `sum` and raises `max` to their largest.
inline void addChunkMotion(const float* d, std::size_t n, double& sum, double& max) {
#if defined(__SSE2__)
  __m128d a = _mm_setzero_pd(), b = _mm_setzero_pd();
  __m128 m = _mm_setzero_ps();
  for (std::size_t l = 0; l < n; l += 4) {
    const __m128 x = _mm_loadu_ps(d + l);
    a = _mm_add_pd(a, _mm_cvtps_pd(x));
    b = _mm_add_pd(b, _mm_cvtps_pd(_mm_movehl_ps(x, x)));
    m = _mm_max_ps(x, m);
  }
  alignas(16) double s[4];
  _mm_store_pd(s, a), _mm_store_pd(s + 2, b);
  alignas(16) float mm[4];
  _mm_store_ps(mm, m);
  const float chunkMax = std::max(std::max(mm[0], mm[1]), std::max(mm[2], mm[3]));
#else
  double s[4] = {0.0, 0.0, 0.0, 0.0};
  float chunkMax = 0.0f;
  for (std::size_t l = 0; l < n; l += 4)
    for (std::size_t k = 0; k < 4; ++k) s[k] += double(d[l + k]), chunkMax = std::max(chunkMax, d[l + k]);
#endif
  sum += (s[0] + s[1]) + (s[2] + s[3]);
  max = std::max(max, double(chunkMax));
}
}  // namespace

namespace {
#if defined(__SSE2__)
// What the batched step's first loop reads and, for fixed vertices, writes.
struct GatherInputs {
  const glm::vec4 *P, *M;
  const VertexState* S;
  const std::uint8_t* B;
  const std::uint32_t *nbOff, *nbItem, *bdOff, *bdItem;
  const float* count;
  glm::vec4* NP;
  VertexState* NS;
  std::uint8_t* F;
  bool centre, hasBorder;
};

// The batched step's first loop over a chunk: fixed vertices keep their state (and, in a short
// chunk, their position; the lanes store a whole chunk's); the others' neighbour sums (eq. 3.3,
// in row order from 0 as in vertexStep) and, for a short chunk, copies of their position, normal
// and count (zeros past its end). act: all bits for the free vertices, 0 for the others. Out of
// line: inside the step's big loop body the compiler kept its pointers on the stack.
__attribute__((noinline)) void gatherChunk(const GatherInputs& in, std::size_t c0, std::size_t n, std::size_t padded,
                                           bool whole, glm::vec4* p0s, glm::vec4* ms, float* counts, glm::vec4* sums,
                                           std::uint32_t* act) {
  // Locals: the byte stores below may alias `in`, which would reload every pointer after each.
  const __m128 zero = _mm_setzero_ps();
  const glm::vec4* const P = in.P;
  const glm::vec4* const M = in.M;
  const VertexState* const S = in.S;
  const std::uint8_t* const B = in.B;
  const std::uint32_t *const nbOff = in.nbOff, *const nbItem = in.nbItem, *const bdOff = in.bdOff, *const bdItem = in.bdItem;
  const float* const count = in.count;
  glm::vec4* const NP = in.NP;
  VertexState* const NS = in.NS;
  std::uint8_t* const F = in.F;
  const bool centre = in.centre, hasBorder = in.hasBorder;
  for (std::size_t l = 0; l < padded; ++l) {
    const std::size_t v = c0 + l;
    if (l >= n || S[v] == VertexState::Fixed) {
      if (l < n) {  // fixed vertices do not move (until permeability frees them)
        if (!whole) NP[v] = P[v];
        NS[v] = VertexState::Fixed;
        F[v] = 0;
      }
      if (!whole) store4(p0s[l], zero), store4(ms[l], zero), counts[l] = 0.0f;
      store4(sums[l], zero);
      act[l] = 0;
      continue;
    }
    act[l] = ~0u;
    if (!whole) store4(p0s[l], load4(P[v])), store4(ms[l], load4(M[v])), counts[l] = count[v];
    __m128 sum = zero;
    if (centre) {
      // Open borders (draping) centre along the border only, so they do not shrink inward.
      const std::uint32_t* it = nbItem + nbOff[v];
      const std::uint32_t* end = nbItem + nbOff[v + 1];
      if (hasBorder && B[v]) it = bdItem + bdOff[v], end = bdItem + bdOff[v + 1];
      sum = sumRow(P, it, end);
    }
    store4(sums[l], sum);
  }
}

// What the batched step's third loop reads and writes.
struct StoreInputs {
  const std::uint64_t* bricks;
  const glm::vec4* P;
  const VertexState* S;
  glm::vec4* NP;
  VertexState* NS;
  std::uint8_t* F;
  bool solid;
};

// The batched step's third loop over a chunk: the voxel test at the new position (nearest
// voxel, either target range), states, flags and, unless the lanes stored them (`stored`, a whole
// chunk), the positions, and each vertex's motion (zero for the fixed vertices' lanes). With
// snapping, `snapTail(v, l)` finishes a vertex on a target voxel (snapping moves q along k) and
// says whether it moved. Returns how many moved. Out of line, as gatherChunk.
template <bool kSnapping, class SnapTail>
__attribute__((noinline)) std::size_t storeChunk(const StoreInputs& out, std::size_t c0, std::size_t n, bool stored,
                                                 const std::uint32_t* act, std::uint64_t insideBits,
                                                 std::uint64_t movedBits, const std::uint32_t* word,
                                                 const std::uint32_t* bit, const glm::vec4* qs, float* dist,
                                                 SnapTail&& snapTail) {
  // Locals: the byte stores below may alias `out`, which would reload every pointer after each.
  const std::uint64_t* const bricks = out.bricks;
  const glm::vec4* const P = out.P;
  const VertexState* const S = out.S;
  glm::vec4* const NP = out.NP;
  VertexState* const NS = out.NS;
  std::uint8_t* const F = out.F;
  const bool solid = out.solid;
  std::size_t movedCount = 0;
  for (std::size_t l = 0; l < n; ++l) {
    if (!act[l]) {
      dist[l] = 0.0f;  // a fixed vertex's lane computed from its position
      continue;
    }
    const std::size_t v = c0 + l;
    bool target = solid;  // Solid Volume Boundary: outside counts as target
    if ((insideBits >> l) & 1u) target = (bricks[word[l]] >> bit[l]) & 1u;
    if (kSnapping && target) {
      const bool hasMoved = snapTail(v, l);
      dist[l] = hasMoved ? vertexMotion(glm::vec3(NP[v]), glm::vec3(P[v])) : 0.0f;
      movedCount += hasMoved;
      continue;
    }
    const bool hasMoved = (movedBits >> l) & 1u;
    if (!stored) store4(NP[v], load4(qs[l]));
    const VertexState ns = target ? VertexState::Fixed : VertexState::Free;
    NS[v] = ns;
    F[v] = std::uint8_t((hasMoved ? kMoved : 0u) | (ns != S[v] ? kStateChanged : 0u));
    movedCount += hasMoved;
  }
  return movedCount;
}
#endif
}  // namespace

glm::vec4 Deformer::meanOfFaceNormals(std::size_t v) const {
  return meanFaceNormal(topo_.vertexTriangles.offsets.data(), topo_.vertexTriangles.items.data(), faceNormals_.data(), v);
}

void Deformer::computeMeanNormals(const glm::vec4* positions, detail::HugeVector<glm::vec4>& out) {
  computeFaceNormals(positions);
  const std::size_t nv = mesh_.positions.size();
  out.resize(nv);
  parallelVertices(nv, [&](std::size_t v) { out[v] = meanOfFaceNormals(v); });
}

void Deformer::ensureNormals() {
  if (normalsValid_) return;
  computeMeanNormals(positions_.data(), meanNormals_);
  normalsValid_ = true;
}

bool Deformer::snap(glm::vec3& q, const glm::vec3& normal, float motionZ) const {
  // thesis 3.6.2: the trace is the k column under the vertex; "up" = toward smaller k.
  if (params_.constraint == DeformationConstraint::NoTime) return false;  // snapping moves along k
  const SnapMode mode = normal.z < 0.0f ? params_.snapUp : params_.snapDown;
  if (mode == SnapMode::None) return false;
  const std::int64_t i = std::int64_t(std::floor(q.x + 0.5f)), j = std::int64_t(std::floor(q.y + 0.5f));
  const std::int64_t nz = volume_.nz();
  if (i < 0 || j < 0 || i >= volume_.nx() || j >= volume_.ny() || !volume_.columnValid(i, j)) return false;
  const std::int64_t k0 = std::int64_t(std::floor(q.z + 0.5f));
  const float sgn = params_.expand ? 1.0f : -1.0f;
  const int dir = motionZ > 0.0f ? 1 : motionZ < 0.0f ? -1 : (sgn * normal.z < 0.0f ? -1 : 1);
  const int fwd = int(std::floor(params_.snapFwd)), bwd = int(std::floor(params_.snapBwd));
  const double want = mode == SnapMode::Peak ? 1.0 : -1.0;  // compare want*value: peaks of +v or -v
  auto extremum = [&](std::int64_t k, double& offset) {
    if (k < 1 || k > nz - 2) return false;
    const double a = want * volume_.value(i, j, k - 1), b = want * volume_.value(i, j, k),
                 c = want * volume_.value(i, j, k + 1);
    if (!(b > a && b >= c)) return false;  // false for NaN too
    // Parabola through the three samples (sub-voxel refinement).
    const double denom = a - 2.0 * b + c;
    offset = denom < 0.0 ? std::clamp(0.5 * (a - c) / denom, -0.5, 0.5) : 0.0;
    return true;
  };
  for (int t = 0; t <= std::max(fwd, bwd); ++t)
    for (int side : {1, -1}) {
      if ((t == 0 && side < 0) || (side > 0 && t > fwd) || (side < 0 && t > bwd)) continue;
      const std::int64_t k = k0 + std::int64_t(side * dir * t);
      double offset = 0.0;
      if (extremum(k, offset)) {
        q.z = float(double(k) + offset);
        return true;
      }
    }
  return false;
}

StepStats Deformer::step() {
  return pass({1.0 - params_.elasticity, true, true, params_.permeability > 0.0});
}

StepStats Deformer::tighten(int passes) {
  if (passes < 1 || passes > 100000) throw ValueError("tighten passes must be in 1..100000");
  const std::vector<glm::vec3> before = positions();
  const std::vector<VertexState> beforeStates = states_;
  StepStats total;
  double motionSum = 0.0;
  for (int p = 0; p < passes; ++p) pass({1.0, false, false, false});
  // Stats and changed list relative to the state before the first pass.
  moved_.clear();
  restated_.clear();
  std::size_t fixed = 0;
  const std::size_t nv = mesh_.positions.size();
  for (std::size_t v = 0; v < nv; ++v) {
    const glm::vec3 p(positions_[v]);
    const double d = glm::length(glm::dvec3(p) - glm::dvec3(before[v]));
    motionSum += d;
    total.maxMotion = std::max(total.maxMotion, d);
    const bool moved = !sameBits(p, before[v]);
    total.moved += moved;
    fixed += states_[v] == VertexState::Fixed;
    if (moved) moved_.push_back(std::uint32_t(v));
    if (states_[v] != beforeStates[v]) restated_.push_back(std::uint32_t(v));
  }
  total.meanMotion = motionSum / double(nv);
  total.fixedFraction = double(fixed) / double(nv);
  return total;
}

const glm::vec4* Deformer::relaxTangentially(int substeps) {
  const std::size_t nv = mesh_.positions.size();
  const glm::vec4* src = positions_.data();
  if (substeps <= 0) return src;
  relaxed_[0].resize(nv);
  relaxed_[1].resize(nv);
  for (int it = 0; it < substeps; ++it) {
    glm::vec4* const dst = relaxed_[it % 2].data();
    parallelVertices(nv, [&](std::size_t v) {
      const glm::vec3 p(src[v]);
      dst[v] = src[v];
      // Fixed vertices stay; open borders keep their border-only centring.
      if (states_[v] == VertexState::Fixed || topo_.isBorder[v]) return;
      const auto row = topo_.vertexNeighbours.row(v);
      const glm::vec3 m(meanNormals_[v]);
      const float mlen = glm::length(m);
      if (row.empty() || !(mlen > 0.0f)) return;
      const glm::vec3 w = m / mlen;
      glm::vec3 sum(0.0f);
      for (auto u : row) sum += glm::vec3(src[u]);
      const glm::vec3 lap = sum / float(row.size()) - p;
      dst[v] = glm::vec4(p + 0.5f * (lap - glm::dot(lap, w) * w), 0.0f);
    });
    src = dst;
  }
  return src;
}

void Deformer::computeEdgeSpacing() {
  const std::size_t nv = mesh_.positions.size();
  edgeSq_.resize(nv);
  const glm::vec4* const P = positions_.data();
  tbb::enumerable_thread_specific<float> smallest(std::numeric_limits<float>::infinity());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    float& m = smallest.local();
    for (std::size_t v = r.begin(); v < r.end(); ++v) {
      const auto row = topo_.vertexNeighbours.row(v);
      float meanSq = std::numeric_limits<float>::infinity();  // no edge: no cap, the thesis radius
      if (!row.empty()) {
        const glm::vec3 p(P[v]);
        float sum = 0.0f;
        for (auto u : row) {
          const glm::vec3 d = glm::vec3(P[u]) - p;
          sum += glm::dot(d, d);
        }
        meanSq = sum / float(row.size());
      }
      edgeSq_[v] = meanSq;
      if (meanSq < m) m = meanSq;  // NaN never
    }
  });
  edgeSqMin_ = std::numeric_limits<float>::infinity();
  for (float m : smallest) edgeSqMin_ = std::min(edgeSqMin_, m);
}

StepStats Deformer::pass(const PassOptions& opt) {
  ensureNormals();
  const std::size_t nv = mesh_.positions.size();
  nextPositions_.resize(nv);
  nextStates_.resize(nv);
  movedFlags_.resize(nv);
  const float c = float(opt.centring);
  const float projection = opt.projection ? 0.5f * (params_.expand ? 1.0f : -1.0f) * (1.0f - c) : 0.0f;
  const glm::vec3 hi(float(volume_.nx() - 1), float(volume_.ny() - 1), float(volume_.nz() - 1));
  const bool solid = params_.solidBoundary;
  const auto constraint = params_.constraint;
  const float zScale = float(params_.zScale);
  // Both fold guards (docs/deformation.md, Decisions) only for surfaces that can fold: a
  // TimeOnly sheet moves in k only, stays a height field and keeps the thesis model exactly.
  const bool canFold = constraint != DeformationConstraint::TimeOnly && opt.projection;
  const float forcingLimit = canFold ? float(params_.forcingLimit) : 0.0f;
  const float tangential = canFold ? float(params_.tangentialRelaxation) : 0.0f;
  // Fold guard, part 3: the step starts from M_i smoothed in-plane a few times (Jacobi, weight
  // 1/2, along the normals of M_i). A contracting face moves its vertices toward its edges
  // faster than one umbrella step per iteration spreads them out again, so at fine cells they
  // pile up at a shrinking box edge and its flanks run past it (the cell-2 salt dome folded
  // there from step 530). The motion of the step is still measured from M_i.
  const glm::vec4* const R = relaxTangentially(canFold ? params_.tangentialSubsteps : 0);
  const bool relaxed = R != positions_.data();
  // Prevent Intersections with the local radius: each vertex's RMS edge in M_i, for its radius
  // and, where it is under a voxel, as its step's cap (eq. 3.5's one voxel): a vertex must not
  // move farther than the radius in one step (thesis 3.6.3), which the one-voxel cap only
  // ensures on meshes at least a voxel apart.
  const bool localGuard = params_.preventIntersections && params_.localGuardRadius;
  if (localGuard) computeEdgeSpacing();
  // The cap is sqrt(edgeSq_[v]) (the RMS edge) where that is under 1, taken in the step (in the
  // lanes, four to sixteen square roots at a time).
  const float* const stepCap = localGuard && edgeSqMin_ < 1.0f ? edgeSq_.data() : nullptr;

  // Raw pointers: the byte stores below (states, flags) may alias anything, so through the
  // members the compiler would reload every vector's data pointer after each of them.
  const glm::vec4* const P = positions_.data();
  const VertexState* const S = states_.data();
  const glm::vec4* const M = meanNormals_.data();
  const std::uint8_t* const B = topo_.isBorder.data();
  glm::vec4* const NP = nextPositions_.data();
  VertexState* const NS = nextStates_.data();
  std::uint8_t* const F = movedFlags_.data();
  const std::uint32_t* const nbOff = topo_.vertexNeighbours.offsets.data();
  const std::uint32_t* const nbItem = topo_.vertexNeighbours.items.data();
  const bool snapping = opt.snapping;
  // Statistics per block of kBlock vertices, combined in block order (the same bits for any
  // thread count). The batched step sums the motion itself where nothing changes the positions
  // after it (no Prevent Intersections): it has q and p0 in registers, and the statistics pass
  // then reads neither copy of the positions.
  const std::size_t nb = (nv + kBlock - 1) / kBlock;
  blockAcc_.assign(nb, BlockAcc{});
  bool motionSummed = false;
  bool motionStored = false;  // stepMotion_ holds each vertex's motion before the guard
  // Snapping, state, flags and stores of a free vertex whose new position q, voxel test, normal
  // direction w and (constrained, capped) motion rz are known.
  auto finishVertex = [=, this](std::size_t v, glm::vec3 q, bool target, glm::vec3 w, float rz, VertexState st,
                                glm::vec3 p0) __attribute__((always_inline)) {
    std::uint8_t flags = 0;
    VertexState ns = VertexState::Free;
    if (target) {
      if (snapping && snap(q, w, rz)) flags |= kSnapped;
      ns = VertexState::Fixed;
    }
    if (!sameBits(q, p0)) flags |= kMoved;
    if (ns != st) flags |= kStateChanged;
    NP[v] = glm::vec4(q, 0.0f);
    NS[v] = ns;
    F[v] = flags;
  };
  // The general per-vertex step (the fold guard's parts 1 and 2 and its relaxed start need it).
  auto vertexStep = [=, this](std::size_t v) __attribute__((always_inline)) {
    const glm::vec3 p0(P[v]);
    const VertexState st = S[v];
    if (st == VertexState::Fixed) {  // fixed vertices do not move (until permeability frees them)
      NP[v] = P[v];
      NS[v] = st;
      F[v] = 0;
      return;
    }
    const glm::vec3 p(R[v]);  // = p0 unless the fold guard redistributed it
    const glm::vec3 m(M[v]);
    const float mlen = glm::length(m);
    const glm::vec3 w = mlen > 0.0f ? m / mlen : glm::vec3(0.0f);
    // r = (p_f (1-c) + p_g c) - p_i = (1-c) 0.5 s w + c (p_g - p_i)   (eqs. 3.2-3.4, DESIGN.md)
    glm::vec3 r = projection * w;
    // Open borders (draping) centre along the border only, so they do not shrink inward.
    const bool border = B[v];
    const std::span<const std::uint32_t> row =
        border ? topo_.borderNeighbours.row(v) : std::span<const std::uint32_t>(nbItem + nbOff[v], nbItem + nbOff[v + 1]);
    if (forcingLimit > 0.0f && !border && !row.empty()) {
      // Forcing bound: |projection| <= k x mean adjacent edge length. The umbrella centring can
      // round a crease at most ~c x (edge length) per step; a larger constant inward offset
      // outruns it, the crease forms a sub-cell shock and folds (a CFL-like condition). Fine or
      // compressed patches therefore move slower; uncompressed coarse cells keep eq. 3.2.
      float sumLen = 0.0f;
      for (auto u : row) sumLen += glm::length(glm::vec3(R[u]) - p);
      const float bound = forcingLimit * sumLen / float(row.size());
      if (std::abs(projection) > bound) r = (projection < 0.0f ? -bound : bound) * w;
    }
    if (!row.empty() && c > 0.0f) {
      glm::vec3 sum(0.0f);
      for (auto u : row) sum += glm::vec3(R[u]);
      const glm::vec3 pg = sum / float(row.size());  // eq. 3.3: mean of the neighbours
      const glm::vec3 lap = pg - p;
      if (tangential > 0.0f && !border && mlen > 0.0f) {
        // Tangential relaxation: the in-plane part of the centring gets weight c + tau (1 - c),
        // so spacing evens out (vertices drain away from creases that the inward offset
        // compresses) while the normal part, i.e. the shape, still follows eq. 3.4.
        const glm::vec3 lt = lap - glm::dot(lap, w) * w;
        r += c * lap + tangential * (1.0f - c) * lt;
      } else {
        r += c * lap;
      }
    }
    // The in-plane redistribution is part of this step's motion: constrained and capped with it.
    if (relaxed) r += p - p0;
    switch (constraint) {
      case DeformationConstraint::None: r.z *= zScale; break;
      case DeformationConstraint::NoTime: r.z = 0.0f; break;
      case DeformationConstraint::TimeOnly: r.x = r.y = 0.0f; break;
    }
    const float rlen = glm::length(r);
    const float cap = stepCap ? std::sqrt(stepCap[v]) : 1.0f;  // the RMS edge (local radius, see above)
    if (cap < 1.0f && rlen > cap)
      r *= cap / rlen;  // at most the RMS edge
    else if (rlen > 1.0f)
      r /= rlen;  // eq. 3.5: at most one voxel per iteration
    glm::vec3 q = p0 + r;
    if (!solid) q = glm::clamp(q, glm::vec3(0.0f), hi);
    // Voxel test at the new position: nearest voxel, either target range.
    const float fi = std::floor(q.x + 0.5f), fj = std::floor(q.y + 0.5f), fk = std::floor(q.z + 0.5f);
    bool target;
    if (fi < 0.0f || fj < 0.0f || fk < 0.0f || fi > hi.x || fj > hi.y || fk > hi.z)
      target = solid;  // Solid Volume Boundary: outside counts as target
    else
      target = isTarget(std::int64_t(fi), std::int64_t(fj), std::int64_t(fk));
    finishVertex(v, q, target, w, r.z, st, p0);
  };
#if defined(__SSE2__)
  // The thesis model (no fold guard) in chunks of 64 vertices and three loops: the loads and
  // neighbour sums per vertex; the arithmetic of eqs. 3.2-3.5 and the nearest voxel eight (AVX2)
  // or four (SSE2) vertices at a time (deformer_lanes.inc: the same operations in the same
  // order, so the same bits as vertexStep); the voxel test and the stores per vertex. One vertex
  // (or one group) is a chain of sqrt, divide, sqrt, compare, divide and a voxel load too long
  // for the core to overlap with the next one; in separate loops the iterations overlap.
  if (forcingLimit == 0.0f && tangential == 0.0f && !relaxed && !detail::scalarStepForced() &&
      targetBricks_.size() < (std::size_t(1) << 32)) {  // 32-bit word indices in the lanes
    const std::uint32_t* const bdOff = topo_.borderNeighbours.offsets.data();
    const std::uint32_t* const bdItem = topo_.borderNeighbours.items.data();
    const std::uint64_t* const bricks = targetBricks_.data();
    const std::uint32_t brickX = std::uint32_t(brickDims_.x), brickY = std::uint32_t(brickDims_.y);
    constexpr std::size_t kChunk = 64;  // a multiple of 16
    motionSummed = !params_.preventIntersections;
    BlockAcc* const acc = motionSummed ? blockAcc_.data() : nullptr;
    // With Prevent Intersections: each vertex's motion, for the statistics pass after the guard
    // (which only sends vertices back, to motion 0), instead of reading both position copies.
    motionStored = !motionSummed;
    if (motionStored) stepMotion_.resize(nv);
    float* const motionOut = motionStored ? stepMotion_.data() : nullptr;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 1), [&](const tbb::blocked_range<std::size_t>& blocks) {
      // Locals: the captured pointers live in the caller's frame, which a byte store may alias,
      // so through the captures every one of them was reloaded after each flag store.
      const glm::vec4* const lP = P;
      const glm::vec4* const lM = M;
      const VertexState* const lS = S;
      std::uint8_t* const lF = F;
      const float* const lCount = centringCount_.data();
      const GatherInputs gin{P, M, S, B, nbOff, nbItem, bdOff, bdItem, lCount, NP, NS, F, c > 0.0f, hasBorder_};
      const StoreInputs sin{bricks, P, S, NP, NS, F, solid};
      const bool lsnapping = snapping;
      // Per vertex of the chunk: inputs (x, y, z, 0), then results.
      alignas(16) glm::vec4 p0s[kChunk], ms[kChunk], sums[kChunk], qs[kChunk];
      alignas(16) float counts[kChunk], caps[kChunk], wx[kChunk], wy[kChunk], wz[kChunk], rzs[kChunk];
      alignas(16) std::uint32_t word[kChunk], bit[kChunk];
      alignas(32) float dist[kChunk];
      static_assert(kChunk <= 64);  // a bit per lane in insideBits and movedBits
      alignas(32) std::uint32_t act[kChunk];
      glm::vec4* const lNP = NP;
      std::uint64_t insideBits = 0, movedBits = 0;  // bit l: lane l of the chunk
      for (std::size_t b = blocks.begin(); b < blocks.end(); ++b) {
        const std::size_t blockEnd = std::min(nv, (b + 1) * kBlock);
        double motionSum = 0.0, motionMax = 0.0;  // of the moved vertices (addChunkMotion's order)
        std::size_t movedCount = 0;
        static_assert(kChunk == kMotionChunk && kBlock % kChunk == 0);
        for (std::size_t c0 = b * kBlock; c0 < blockEnd; c0 += kChunk) {
          const std::size_t n = std::min(kChunk, blockEnd - c0);
          const std::size_t padded = (n + 15) / 16 * 16;  // whole groups of 4, 8 or 16 lanes
          // A whole chunk's lanes read the positions and normals in place and store the new
          // positions in place; a short last one copies them, padded with zeros, and its results
          // go through qs. The lanes of fixed vertices keep their position.
          const bool whole = n == kChunk;
          const glm::vec4* const lanesP = whole ? lP + c0 : p0s;
          const glm::vec4* const lanesM = whole ? lM + c0 : ms;
          const float* const lanesCount = whole ? lCount + c0 : counts;
          // The local guard radius's step caps (or none); a short chunk's padding lanes get none.
          const float* lanesCap = nullptr;
          if (stepCap && whole) {
            lanesCap = stepCap + c0;
          } else if (stepCap) {
            for (std::size_t l = 0; l < padded; ++l) caps[l] = l < n ? stepCap[c0 + l] : 1.0f;
            lanesCap = caps;
          }
          glm::vec4* const lanesQ = whole ? lNP + c0 : qs;
          // 1. Loads and neighbour sums (eq. 3.3), in row order from 0 as in vertexStep.
          gatherChunk(gin, c0, n, padded, whole, p0s, ms, counts, sums, act);
          // 2. Eqs. 3.2-3.5 and the voxel index, four or eight vertices per SIMD register.
#if defined(SURFWRAP_LANES_AVX512)
          if (avx512Lanes())
            lanes_avx512::stepChunk(projection, c, zScale, hi, brickX, brickY, constraint, solid, padded, lanesP, lanesM, sums,
                                    lanesCount, lanesCap, act, lanesQ, wx, wy, wz, rzs, word, bit, insideBits, movedBits, dist);
          else
#endif
#if defined(SURFWRAP_LANES_AVX2)
          if (avx2Lanes())
            lanes_avx2::stepChunk(projection, c, zScale, hi, brickX, brickY, constraint, solid, padded, lanesP, lanesM, sums,
                                  lanesCount, lanesCap, act, lanesQ, wx, wy, wz, rzs, word, bit, insideBits, movedBits, dist);
          else
#endif
            lanes_sse::stepChunk(projection, c, zScale, hi, brickX, brickY, constraint, solid, padded, lanesP, lanesM, sums,
                                 lanesCount, lanesCap, act, lanesQ, wx, wy, wz, rzs, word, bit, insideBits, movedBits, dist);
          // 3. The voxel test at the new position (nearest voxel, either target range), snapping,
          // states, flags and stores.
          if (!lsnapping) {
            movedCount += storeChunk<false>(sin, c0, n, whole, act, insideBits, movedBits, word, bit, qs, dist,
                                            [](std::size_t, std::size_t) { return false; });
          } else {
            movedCount += storeChunk<true>(sin, c0, n, whole, act, insideBits, movedBits, word, bit, qs, dist,
                                           [&](std::size_t v, std::size_t l) {
                                             finishVertex(v, glm::vec3(lanesQ[l]), true, glm::vec3(wx[l], wy[l], wz[l]),
                                                          rzs[l], lS[v], glm::vec3(lP[v]));
                                             return (lF[v] & kMoved) != 0;
                                           });
          }
          // Fixed vertices and lanes past the end count 0, unmoved vertices have d = 0. (With
          // Prevent Intersections the statistics pass sums the motion after the guard.)
          if (acc) addChunkMotion(dist, padded, motionSum, motionMax);
          if (motionOut) std::memcpy(motionOut + c0, dist, n * sizeof(float));
        }
        if (acc) acc[b].motion = motionSum, acc[b].maxMotion = motionMax, acc[b].moved = movedCount;
      }
    });
  } else
#endif
    parallelVertices(nv, vertexStep);

  // Prevent Intersections sends vertices back to their positions in M_i.
  if (params_.preventIntersections && !skipGuard.load(std::memory_order_relaxed))
    guardIntersections(positions_.data(), nextPositions_.data(), nextStates_, states_, movedFlags_);

  // Normals of the new state (permeability needs them now, the next step reuses them), fused
  // with permeability, the statistics and the counts of the changed lists: one pass over the
  // vertices instead of four. Fixed blocks combined in block order: the same bits for any
  // thread count.
  computeFaceNormals(nextPositions_.data());
  nextMeanNormals_.resize(nv);
  const bool permeable = opt.permeability;
  const float t = float(params_.permeability);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 1), [&](const tbb::blocked_range<std::size_t>& br) {
    // Local pointers: through captures or members, every one was reloaded after each byte store.
    const std::uint32_t* const lvtOff = topo_.vertexTriangles.offsets.data();
    const std::uint32_t* const lvtItem = topo_.vertexTriangles.items.data();
    const glm::vec3* const lFN = faceNormals_.data();
    const glm::vec4* const lP = P;
    const glm::vec4* const lP1 = nextPositions_.data();
    const VertexState* const lS = S;
    VertexState* const lNS = nextStates_.data();
    glm::vec4* const lNM = nextMeanNormals_.data();
    std::uint8_t* const lF = movedFlags_.data();
    const bool lPermeable = permeable, lMotionSummed = motionSummed;
    const float* const lMotion = motionStored ? stepMotion_.data() : nullptr;
    const float lT = t;
    for (std::size_t b = br.begin(); b < br.end(); ++b) {
      BlockAcc a = blockAcc_[b];  // the motion, when the step summed it
      std::uint32_t histogram[32][2] = {};  // vertices by flags (5 bits) and by Fixed
      alignas(16) float dist[kMotionChunk];
      for (std::size_t v = b * kBlock, e = std::min(nv, (b + 1) * kBlock); v < e; ++v) {
        const glm::vec4 m4 = meanFaceNormal(lvtOff, lvtItem, lFN, v);
        lNM[v] = m4;
        std::uint8_t f = lF[v];
        const VertexState ns = lNS[v];
        // eqs. 3.6/3.7: a fixed vertex that is too sharp is released for the next iteration.
        if (lPermeable && ns == VertexState::Fixed && glm::length(glm::vec3(m4)) <= lT) {
          lNS[v] = VertexState::FixedSharp;
          f |= kReleased;
          if (lS[v] != VertexState::FixedSharp) f |= kStateChanged;
          else f &= std::uint8_t(~kStateChanged);
          lF[v] = f;
        }
        if (!lMotionSummed) {  // the motion in addChunkMotion's order
          const std::size_t l = (v - b * kBlock) % kMotionChunk;
          dist[l] = 0.0f;
          if (f & kMoved) {
            dist[l] = lMotion ? lMotion[v] : vertexMotion(glm::vec3(lP1[v]), glm::vec3(lP[v]));
            ++a.moved;
          }
          if (l + 1 == kMotionChunk || v + 1 == e) {
            for (std::size_t k = l + 1; k % 4 != 0; ++k) dist[k] = 0.0f;
            addChunkMotion(dist, (l + 4) / 4 * 4, a.motion, a.maxMotion);
          }
        }
        ++histogram[f & 31u][lNS[v] == VertexState::Fixed];  // the counts below, from the flags
      }
      for (unsigned f = 0; f < 32; ++f)
        for (unsigned fixed = 0; fixed < 2; ++fixed) {
          const std::size_t k = histogram[f][fixed];
          a.fixed += fixed ? k : 0;
          a.snapped += f & kSnapped ? k : 0;
          a.released += f & kReleased ? k : 0;
          a.reverted += f & kReverted ? k : 0;
          a.restated += f & kStateChanged ? k : 0;
        }
      blockAcc_[b] = a;
    }
  });
  BlockAcc acc;
  for (std::size_t b = 0; b < nb; ++b) {
    BlockAcc& x = blockAcc_[b];
    x.movedAt = acc.moved;  // where the block's entries start in the lists
    x.restatedAt = acc.restated;
    acc.motion += x.motion;
    acc.maxMotion = std::max(acc.maxMotion, x.maxMotion);
    acc.fixed += x.fixed, acc.moved += x.moved, acc.snapped += x.snapped, acc.released += x.released,
        acc.reverted += x.reverted, acc.restated += x.restated;
  }
  moved_.resize(acc.moved);
  restated_.resize(acc.restated);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 1), [&](const tbb::blocked_range<std::size_t>& br) {
    for (std::size_t b = br.begin(); b < br.end(); ++b) {
      std::uint32_t* mv = moved_.data() + blockAcc_[b].movedAt;
      std::uint32_t* rs = restated_.data() + blockAcc_[b].restatedAt;
      for (std::size_t v = b * kBlock, e = std::min(nv, (b + 1) * kBlock); v < e; ++v) {
        const std::uint8_t f = movedFlags_[v];
        if (f & kMoved) *mv++ = std::uint32_t(v);
        if (f & kStateChanged) *rs++ = std::uint32_t(v);
      }
    }
  });

  positions_.swap(nextPositions_);
  positions3Valid_ = false;
  states_.swap(nextStates_);
  meanNormals_.swap(nextMeanNormals_);
  normalsValid_ = true;

  StepStats s;
  s.fixedFraction = double(acc.fixed) / double(nv);
  s.meanMotion = acc.motion / double(nv);
  s.maxMotion = acc.maxMotion;
  s.moved = acc.moved;
  s.snapped = acc.snapped;
  s.released = acc.released;
  s.reverted = acc.reverted;
  return s;
}

}  // namespace surfwrap

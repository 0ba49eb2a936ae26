// Internal to deformer.cpp, included once per SIMD width: the lane kernels of the batched step
// (eqs. 3.2-3.5 and the voxel index of a chunk of vertices) and of the face normals. The
// including namespace defines the lane type F (W floats), its integer twin I and the inline
// operations below; the kernels use only IEEE operations that round the same at any width (no
// fused multiply-add), in the order of the per-vertex code, so every width gives the same bits.
//
// Needs: W, F, I, add, sub, mul, div, sqrtv, andv, selectv, cmpgt, cmpge, cmplt, minv, maxv,
// set1, set1i, zerov, loadv, storev, cvtt, brickIndex, movemask, sameBitsMask, transposeIn,
// transposeOut, transposeOut3.

// Face normals of triangles [t, t + G W): glm::cross(b - a, c - a) / |.| (0 if degenerate).
// G groups of W side by side: one group's square root and divisions are a chain too long for
// the core to overlap with the next group's work; G independent chains in one body do overlap.
template <int G> inline void faceNormalsLanes(const glm::uvec3* T, const glm::vec4* P, glm::vec3* FN, std::size_t t) {
  F nx[G], ny[G], nz[G], len[G];
  for (int g = 0; g < G; ++g) {
    const std::size_t t0 = t + std::size_t(g * W);
    const float* ra[W];
    const float* rb[W];
    const float* rc[W];
    for (int k = 0; k < W; ++k) ra[k] = &P[T[t0 + k].x].x, rb[k] = &P[T[t0 + k].y].x, rc[k] = &P[T[t0 + k].z].x;
    F ax, ay, az, bx, by, bz, cx, cy, cz;
    transposeIn(ra, ax, ay, az);
    transposeIn(rb, bx, by, bz);
    transposeIn(rc, cx, cy, cz);
    const F e1x = sub(bx, ax), e1y = sub(by, ay), e1z = sub(bz, az);
    const F e2x = sub(cx, ax), e2y = sub(cy, ay), e2z = sub(cz, az);
    nx[g] = sub(mul(e1y, e2z), mul(e2y, e1z));
    ny[g] = sub(mul(e1z, e2x), mul(e2z, e1x));
    nz[g] = sub(mul(e1x, e2y), mul(e2x, e1y));
    len[g] = sqrtv(add(add(mul(nx[g], nx[g]), mul(ny[g], ny[g])), mul(nz[g], nz[g])));
  }
  for (int g = 0; g < G; ++g) {
    const F ok = cmpgt(len[g], zerov());
    transposeOut3(andv(div(nx[g], len[g]), ok), andv(div(ny[g], len[g]), ok), andv(div(nz[g], len[g]), ok),
                  FN + t + std::size_t(g * W));
  }
}

struct StepLaneConstants {
  F proj, c, centre, zScale, hiX, hiY, hiZ, hiX1, hiY1, hiZ1;  // centre: all bits where c > 0
  I brickX, brickY;  // the target bit mask's bricks per row and per slice (Deformer::brickWord)
  DeformationConstraint constraint;
  bool solid;
};

inline StepLaneConstants stepLaneConstants(float projection, float c, float zScale, glm::vec3 hi, std::uint32_t brickX,
                                           std::uint32_t brickY, DeformationConstraint constraint, bool solid) {
  return {set1(projection), set1(c), set1(c > 0.0f ? std::bit_cast<float>(0xFFFFFFFFu) : 0.0f), set1(zScale), set1(hi.x), set1(hi.y), set1(hi.z), set1(hi.x + 1.0f),
          set1(hi.y + 1.0f), set1(hi.z + 1.0f), set1i(brickX), set1i(brickY), constraint, solid};
}

// Vertices [l, l + W) of a chunk: from position p0, normal m, neighbour sum and count (eq. 3.3
// applies where the count is > 0 and c > 0; elsewhere the sum is 0), the new position q (x, y, z,
// 0) into qs; where `active` is 0 (a fixed vertex) q is p0. `caps` (or null): per vertex the mean
// squared edge, whose square root caps the step where it is under 1 (the local guard radius).
// Also the unit normal w, the capped motion rz, the nearest voxel's word and bit in the target
// bit mask (valid where inside; the caller guarantees the mask has fewer than 2^32 words), inside
// and moved (bits l.. of the chunk's masks) and the motion |q - p0| (as vertexMotion, for the
// step's statistics).
template <int G>
inline void stepLanes(const StepLaneConstants& K, std::size_t l, const glm::vec4* p0s, const glm::vec4* ms,
                      const glm::vec4* sums, const float* counts, const float* caps, const std::uint32_t* active, glm::vec4* qs, float* wx, float* wy, float* wz, float* rzs, std::uint32_t* word,
                      std::uint32_t* bit, std::uint64_t& inside, std::uint64_t& moved, float* dist) {
  // G groups of W vertices in three phases, so the groups' chains of square roots and
  // divisions overlap (as in faceNormalsLanes).
  const F zero = zerov();
  F p0x[G], p0y[G], p0z[G], m0x[G], m0y[G], m0z[G], s0x[G], s0y[G], s0z[G], mlen[G];
  for (int g = 0; g < G; ++g) {
    const std::size_t lg = l + std::size_t(g * W);
    const float* rp[W];
    const float* rm[W];
    const float* rs[W];
    for (int k = 0; k < W; ++k) rp[k] = &p0s[lg + k].x, rm[k] = &ms[lg + k].x, rs[k] = &sums[lg + k].x;
    transposeIn(rp, p0x[g], p0y[g], p0z[g]);
    transposeIn(rm, m0x[g], m0y[g], m0z[g]);
    transposeIn(rs, s0x[g], s0y[g], s0z[g]);
    mlen[g] = sqrtv(add(add(mul(m0x[g], m0x[g]), mul(m0y[g], m0y[g])), mul(m0z[g], m0z[g])));
  }
  F nx[G], ny[G], nz[G], rx[G], ry[G], rz[G], rlen[G];
  for (int g = 0; g < G; ++g) {
    const std::size_t lg = l + std::size_t(g * W);
    const F cnt = loadv(counts + lg), hasRow = andv(cmpgt(cnt, zero), K.centre);
    // w = m / |m| (0 where m = 0); r = (1-c) 0.5 s w + c (p_g - p)   (eqs. 3.2-3.4)
    const F hasNormal = cmpgt(mlen[g], zero);
    nx[g] = andv(div(m0x[g], mlen[g]), hasNormal), ny[g] = andv(div(m0y[g], mlen[g]), hasNormal),
    nz[g] = andv(div(m0z[g], mlen[g]), hasNormal);
    rx[g] = mul(K.proj, nx[g]), ry[g] = mul(K.proj, ny[g]), rz[g] = mul(K.proj, nz[g]);
    const F lx = sub(div(s0x[g], cnt), p0x[g]), ly = sub(div(s0y[g], cnt), p0y[g]), lz = sub(div(s0z[g], cnt), p0z[g]);
    rx[g] = selectv(hasRow, add(rx[g], mul(K.c, lx)), rx[g]);
    ry[g] = selectv(hasRow, add(ry[g], mul(K.c, ly)), ry[g]);
    rz[g] = selectv(hasRow, add(rz[g], mul(K.c, lz)), rz[g]);
    switch (K.constraint) {
      case DeformationConstraint::None: rz[g] = mul(rz[g], K.zScale); break;
      case DeformationConstraint::NoTime: rz[g] = zero; break;
      case DeformationConstraint::TimeOnly: rx[g] = ry[g] = zero; break;
    }
    rlen[g] = sqrtv(add(add(mul(rx[g], rx[g]), mul(ry[g], ry[g])), mul(rz[g], rz[g])));
  }
  for (int g = 0; g < G; ++g) {
    const std::size_t lg = l + std::size_t(g * W);
    // eq. 3.5: at most one voxel per iteration
    const F tooFar = cmpgt(rlen[g], set1(1.0f));
    F cx = selectv(tooFar, div(rx[g], rlen[g]), rx[g]);
    F cy = selectv(tooFar, div(ry[g], rlen[g]), ry[g]);
    F cz = selectv(tooFar, div(rz[g], rlen[g]), rz[g]);
    if (caps) {  // the local guard radius's cap: r (cap / |r|) where cap = sqrt(caps) < 1 and |r| > cap
      const F cap = sqrtv(loadv(caps + lg));
      const F capped = andv(cmplt(cap, set1(1.0f)), cmpgt(rlen[g], cap));
      const F s = div(cap, rlen[g]);
      cx = selectv(capped, mul(rx[g], s), cx);
      cy = selectv(capped, mul(ry[g], s), cy);
      cz = selectv(capped, mul(rz[g], s), cz);
    }
    F qx = add(p0x[g], cx), qy = add(p0y[g], cy), qz = add(p0z[g], cz);
    if (!K.solid) {  // glm::clamp(q, 0, hi) = min(max(q, 0), hi), operand order as in glm
      qx = minv(K.hiX, maxv(zero, qx));
      qy = minv(K.hiY, maxv(zero, qy));
      qz = minv(K.hiZ, maxv(zero, qz));
    }
    const F on = loadv(reinterpret_cast<const float*>(active + lg));  // all bits or none
    qx = selectv(on, qx, p0x[g]), qy = selectv(on, qy, p0y[g]), qz = selectv(on, qz, p0z[g]);
    // Voxel test: the nearest voxel is floor(q + 1/2); for t = q + 1/2, floor(t) < 0 <=> t < 0
    // and floor(t) > hi <=> t >= hi + 1 (hi is a whole number), and inside, floor = truncation.
    const F half = set1(0.5f);
    const F tx = add(qx, half), ty = add(qy, half), tz = add(qz, half);
    const F in = andv(andv(andv(cmpge(tx, zero), cmplt(tx, K.hiX1)), andv(cmpge(ty, zero), cmplt(ty, K.hiY1))),
                      andv(cmpge(tz, zero), cmplt(tz, K.hiZ1)));
    brickIndex(cvtt(andv(tx, in)), cvtt(andv(ty, in)), cvtt(andv(tz, in)), K.brickX, K.brickY, word + lg, bit + lg);
    constexpr unsigned lanes = (1u << W) - 1u;
    inside |= std::uint64_t(movemask(in)) << lg;
    moved |= std::uint64_t(~sameBitsMask(qx, qy, qz, p0x[g], p0y[g], p0z[g]) & lanes) << lg;
    storev(wx + lg, nx[g]), storev(wy + lg, ny[g]), storev(wz + lg, nz[g]), storev(rzs + lg, cz);
    transposeOut(qx, qy, qz, qs + lg);
    const F dx = sub(qx, p0x[g]), dy = sub(qy, p0y[g]), dz = sub(qz, p0z[g]);
    storev(dist + lg, sqrtv(add(add(mul(dx, dx), mul(dy, dy)), mul(dz, dz))));
  }
}

// Whole loops, so the wide code never runs outside a function compiled for its width.
inline std::size_t faceNormals(const glm::uvec3* T, const glm::vec4* P, glm::vec3* FN, std::size_t t, std::size_t end) {
  constexpr int kGroups = 2;
  for (; t + kGroups * W <= end; t += kGroups * W) faceNormalsLanes<kGroups>(T, P, FN, t);
  for (; t + W <= end; t += W) faceNormalsLanes<1>(T, P, FN, t);
  return t;
}
// Vertices [0, count) of a chunk (count a multiple of W), as stepLanes.
inline void stepChunk(float projection, float c, float zScale, glm::vec3 hi, std::uint32_t brickX, std::uint32_t brickY,
                      DeformationConstraint constraint, bool solid, std::size_t count, const glm::vec4* p0s,
                      const glm::vec4* ms, const glm::vec4* sums, const float* counts, const float* caps, const std::uint32_t* active,
                      glm::vec4* qs, float* wx, float* wy, float* wz, float* rzs, std::uint32_t* word,
                      std::uint32_t* bit, std::uint64_t& inside, std::uint64_t& moved, float* dist) {
  const StepLaneConstants K = stepLaneConstants(projection, c, zScale, hi, brickX, brickY, constraint, solid);
  inside = moved = 0;
  constexpr int kGroups = 4;
  std::size_t l = 0;
  for (; l + kGroups * W <= count; l += kGroups * W)
    stepLanes<kGroups>(K, l, p0s, ms, sums, counts, caps, active, qs, wx, wy, wz, rzs, word, bit, inside, moved, dist);
  for (; l < count; l += W)
    stepLanes<1>(K, l, p0s, ms, sums, counts, caps, active, qs, wx, wy, wz, rzs, word, bit, inside, moved, dist);
}

// Internal to deformer.cpp, included once per SIMD width: the lane kernels of the batched step
// (eqs. 3.2-3.5 and the voxel index of a chunk of vertices) and of the face normals. The
// including namespace defines the lane type F (W floats), its integer twin I and the inline
// operations below; the kernels use only IEEE operations that round the same at any width (no
// fused multiply-add), in the order of the per-vertex code, so every width gives the same bits.
//
// Needs: W, F, I, add, sub, mul, div, sqrtv, andv, selectv, cmpgt, cmpge, cmplt, minv, maxv,
// set1, set1i, zerov, loadv, storev, cvtt, brickIndex, movemask, sameBitsMask, transposeIn,
// transposeOut.

// Face normals of triangles [t, t + W): glm::cross(b - a, c - a) / |.| (0 if degenerate).
inline void faceNormalsLanes(const glm::uvec3* T, const glm::vec4* P, glm::vec4* FN, std::size_t t) {
  const glm::vec4* ra[W];
  const glm::vec4* rb[W];
  const glm::vec4* rc[W];
  for (int k = 0; k < W; ++k) ra[k] = &P[T[t + k].x], rb[k] = &P[T[t + k].y], rc[k] = &P[T[t + k].z];
  F ax, ay, az, bx, by, bz, cx, cy, cz;
  transposeIn(ra, ax, ay, az);
  transposeIn(rb, bx, by, bz);
  transposeIn(rc, cx, cy, cz);
  const F e1x = sub(bx, ax), e1y = sub(by, ay), e1z = sub(bz, az);
  const F e2x = sub(cx, ax), e2y = sub(cy, ay), e2z = sub(cz, az);
  F nx = sub(mul(e1y, e2z), mul(e2y, e1z));
  F ny = sub(mul(e1z, e2x), mul(e2z, e1x));
  F nz = sub(mul(e1x, e2y), mul(e2x, e1y));
  const F len = sqrtv(add(add(mul(nx, nx), mul(ny, ny)), mul(nz, nz)));
  const F ok = cmpgt(len, zerov());
  nx = andv(div(nx, len), ok);
  ny = andv(div(ny, len), ok);
  nz = andv(div(nz, len), ok);
  transposeOut(nx, ny, nz, FN + t);
}

struct StepLaneConstants {
  F proj, c, zScale, hiX, hiY, hiZ, hiX1, hiY1, hiZ1;
  I brickX, brickY;  // the target bit mask's bricks per row and per slice (Deformer::brickWord)
  DeformationConstraint constraint;
  bool solid;
};

inline StepLaneConstants stepLaneConstants(float projection, float c, float zScale, glm::vec3 hi, std::uint32_t brickX,
                                           std::uint32_t brickY, DeformationConstraint constraint, bool solid) {
  return {set1(projection), set1(c), set1(zScale), set1(hi.x), set1(hi.y), set1(hi.z), set1(hi.x + 1.0f),
          set1(hi.y + 1.0f), set1(hi.z + 1.0f), set1i(brickX), set1i(brickY), constraint, solid};
}

// Vertices [l, l + W) of a chunk: from position p0, normal m, neighbour sum and count (row = all
// bits where eq. 3.3 applies), the new position q (x, y, z, 0), the unit normal w, the capped
// motion rz, the nearest voxel's word and bit in the target bit mask (valid where inside; the
// caller guarantees the mask has fewer than 2^32 words), inside and moved (bits l.. of the
// chunk's masks) and the motion |q - p0| (as vertexMotion, for the step's statistics).
inline void stepLanes(const StepLaneConstants& K, std::size_t l, const glm::vec4* p0s, const glm::vec4* ms,
                      const glm::vec4* sums, const float* counts, const float* rows, glm::vec4* qs, float* wx, float* wy,
                      float* wz, float* rzs, std::uint32_t* word, std::uint32_t* bit, std::uint64_t& inside,
                      std::uint64_t& moved, float* dist) {
  const glm::vec4* rp[W];
  const glm::vec4* rm[W];
  const glm::vec4* rs[W];
  for (int k = 0; k < W; ++k) rp[k] = p0s + l + k, rm[k] = ms + l + k, rs[k] = sums + l + k;
  F p0x, p0y, p0z, m0x, m0y, m0z, s0x, s0y, s0z;
  transposeIn(rp, p0x, p0y, p0z);
  transposeIn(rm, m0x, m0y, m0z);
  transposeIn(rs, s0x, s0y, s0z);
  const F zero = zerov(), hasRow = loadv(rows + l), cnt = loadv(counts + l);
  // w = m / |m| (0 where m = 0); r = (1-c) 0.5 s w + c (p_g - p)   (eqs. 3.2-3.4)
  const F mlen = sqrtv(add(add(mul(m0x, m0x), mul(m0y, m0y)), mul(m0z, m0z)));
  const F hasNormal = cmpgt(mlen, zero);
  const F nx = andv(div(m0x, mlen), hasNormal), ny = andv(div(m0y, mlen), hasNormal), nz = andv(div(m0z, mlen), hasNormal);
  F rx = mul(K.proj, nx), ry = mul(K.proj, ny), rz = mul(K.proj, nz);
  const F lx = sub(div(s0x, cnt), p0x), ly = sub(div(s0y, cnt), p0y), lz = sub(div(s0z, cnt), p0z);
  rx = selectv(hasRow, add(rx, mul(K.c, lx)), rx);
  ry = selectv(hasRow, add(ry, mul(K.c, ly)), ry);
  rz = selectv(hasRow, add(rz, mul(K.c, lz)), rz);
  switch (K.constraint) {
    case DeformationConstraint::None: rz = mul(rz, K.zScale); break;
    case DeformationConstraint::NoTime: rz = zero; break;
    case DeformationConstraint::TimeOnly: rx = ry = zero; break;
  }
  // eq. 3.5: at most one voxel per iteration
  const F rlen = sqrtv(add(add(mul(rx, rx), mul(ry, ry)), mul(rz, rz)));
  const F tooFar = cmpgt(rlen, set1(1.0f));
  rx = selectv(tooFar, div(rx, rlen), rx);
  ry = selectv(tooFar, div(ry, rlen), ry);
  rz = selectv(tooFar, div(rz, rlen), rz);
  F qx = add(p0x, rx), qy = add(p0y, ry), qz = add(p0z, rz);
  if (!K.solid) {  // glm::clamp(q, 0, hi) = min(max(q, 0), hi), operand order as in glm
    qx = minv(K.hiX, maxv(zero, qx));
    qy = minv(K.hiY, maxv(zero, qy));
    qz = minv(K.hiZ, maxv(zero, qz));
  }
  // Voxel test: the nearest voxel is floor(q + 1/2); for t = q + 1/2, floor(t) < 0 <=> t < 0 and
  // floor(t) > hi <=> t >= hi + 1 (hi is a whole number), and inside, floor = truncation.
  const F half = set1(0.5f);
  const F tx = add(qx, half), ty = add(qy, half), tz = add(qz, half);
  const F in = andv(andv(andv(cmpge(tx, zero), cmplt(tx, K.hiX1)), andv(cmpge(ty, zero), cmplt(ty, K.hiY1))),
                    andv(cmpge(tz, zero), cmplt(tz, K.hiZ1)));
  brickIndex(cvtt(andv(tx, in)), cvtt(andv(ty, in)), cvtt(andv(tz, in)), K.brickX, K.brickY, word + l, bit + l);
  constexpr unsigned lanes = (1u << W) - 1u;
  inside |= std::uint64_t(movemask(in)) << l;
  moved |= std::uint64_t(~sameBitsMask(qx, qy, qz, p0x, p0y, p0z) & lanes) << l;
  storev(wx + l, nx), storev(wy + l, ny), storev(wz + l, nz), storev(rzs + l, rz);
  transposeOut(qx, qy, qz, qs + l);
  const F dx = sub(qx, p0x), dy = sub(qy, p0y), dz = sub(qz, p0z);
  storev(dist + l, sqrtv(add(add(mul(dx, dx), mul(dy, dy)), mul(dz, dz))));
}

// Whole loops, so the wide code never runs outside a function compiled for its width.
inline std::size_t faceNormals(const glm::uvec3* T, const glm::vec4* P, glm::vec4* FN, std::size_t t, std::size_t end) {
  for (; t + W <= end; t += W) faceNormalsLanes(T, P, FN, t);
  return t;
}
// Vertices [0, count) of a chunk (count a multiple of W), as stepLanes.
inline void stepChunk(float projection, float c, float zScale, glm::vec3 hi, std::uint32_t brickX, std::uint32_t brickY,
                      DeformationConstraint constraint, bool solid, std::size_t count, const glm::vec4* p0s,
                      const glm::vec4* ms, const glm::vec4* sums, const float* counts, const float* rows, glm::vec4* qs,
                      float* wx, float* wy, float* wz, float* rzs, std::uint32_t* word, std::uint32_t* bit,
                      std::uint64_t& inside, std::uint64_t& moved, float* dist) {
  const StepLaneConstants K = stepLaneConstants(projection, c, zScale, hi, brickX, brickY, constraint, solid);
  inside = moved = 0;
  for (std::size_t l = 0; l < count; l += W)
    stepLanes(K, l, p0s, ms, sums, counts, rows, qs, wx, wy, wz, rzs, word, bit, inside, moved, dist);
}

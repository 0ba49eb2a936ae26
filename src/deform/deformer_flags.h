#pragma once
// Internal: bits of the per-vertex event flags of one deformation pass (deformer.cpp and
// the intersection guard in deformer_guard.cpp).
#include <cstdint>

namespace surfwrap::detail {

/// Tests only: makes step() take its per-vertex path where it would batch vertices in SIMD lanes
/// (both must give the same bits). Set it between steps. Defined in deformer.cpp.
void forceScalarStepForTesting(bool force);
/// Tests only: the batched step and the face normals use lanes at most `maxWidth` floats wide
/// (4: SSE2, 8: AVX2, 16: AVX-512; 0: the widest the CPU has), all of which must give the same
/// bits. Set it between steps.
void forceLaneWidthForTesting(int maxWidth);
bool scalarStepForced();
/// Tests only: step() proposes as with its parameters but skips Prevent Intersections' guard
/// itself (the proposal the guard would test, e.g. with the local radius's step cap). Set it
/// between steps.
void skipGuardForTesting(bool skip);

constexpr std::uint8_t kMoved = 1, kSnapped = 2, kStateChanged = 4, kReverted = 8, kReleased = 16;

}  // namespace surfwrap::detail

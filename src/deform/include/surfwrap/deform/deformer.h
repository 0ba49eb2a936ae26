#pragma once
// One iteration of the mesh deformation (thesis 3.6), OpenVDB LevelSetFilter style: the
// Deformer holds the current mesh state M_i and step() replaces it by M_{i+1}.
//
// Every result depends only on (positions, states) of M_i, never on the thread count or
// on earlier calls, so a state restored with setState() steps exactly like the original.
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/volume.h"
#include "surfwrap/deform/huge_pages.h"
#include "surfwrap/deform/params.h"

namespace surfwrap {

namespace detail {
class SpatialHash;
}

/// Per-vertex state of a mesh state M_i (display: Highlight Fixed Vertices, C.6.2).
enum class VertexState : std::uint8_t {
  Free = 0,
  Fixed = 1,       ///< fixed on a target voxel (light red)
  FixedSharp = 2,  ///< reached a target voxel but was too sharp, so surface permeability
                   ///< released it in this step (dark red); it moves like a free vertex
};

/// Per-step numbers for the convergence plot above the steps slider.
struct StepStats {
  double fixedFraction = 0.0;   ///< vertices in state Fixed / all vertices
  double meanMotion = 0.0;      ///< mean |displacement| of this step, voxels
  double maxMotion = 0.0;
  std::size_t moved = 0;        ///< vertices whose position changed
  std::size_t snapped = 0;      ///< vertices snapped to a peak/trough in this step (3.6.2)
  std::size_t released = 0;     ///< fixed vertices released by permeability (3.6.1)
  std::size_t reverted = 0;     ///< vertices sent back by Prevent Intersections (3.6.3)
};

class Deformer {
public:
  /// `volume` (raw values, for snapping) is kept by reference; `labels` (classify() output on
  /// the same grid: non-zero = target) is read once, here. The basis mesh gives the connectivity, the
  /// initial state (all vertices free) and the guard radius of Prevent Intersections.
  /// Throws ValueError for an empty/invalid mesh, invalid params or mismatched grids.
  Deformer(TriMesh basis, const Volume& volume, const Volume& labels, DeformParams params);

  /// Replaces the current state (e.g. a cached M_i). Sizes must match the mesh.
  void setState(std::span<const glm::vec3> positions, std::span<const VertexState> states);

  /// One iteration M_i -> M_{i+1}: projection (eq. 3.2), centring (3.3), blend (3.4),
  /// clamp (3.5), constraints, voxel test + snapping, intersection guard, permeability.
  StepStats step();

  /// Tighten Mesh (C.5.7): `passes` centring-only passes (c = 1) on the vertices that are
  /// not Fixed, with the same clamp, constraints, voxel test and intersection guard;
  /// no snapping, no permeability. moved()/restated() compare with the state before the first pass.
  StepStats tighten(int passes);

  /// M_i's vertex positions. The step computes positions4(); this copy is converted from it on
  /// the first call after a step or setState() (and then kept until the next one).
  const std::vector<glm::vec3>& positions() const;
  /// M_i's vertex positions as (x, y, z, 0): what the step computes, and what the iteration
  /// cache reads (no conversion).
  std::span<const glm::vec4> positions4() const { return {positions_.data(), positions_.size()}; }
  const std::vector<VertexState>& states() const { return states_; }
  /// Ascending indices of the vertices whose position (moved) or state (restated) changed
  /// in the last step()/tighten(): what the iteration cache stores.
  const std::vector<std::uint32_t>& moved() const { return moved_; }
  const std::vector<std::uint32_t>& restated() const { return restated_; }

  const TriMesh& mesh() const { return mesh_; }   ///< the basis (positions = M_0)
  const MeshTopology& topology() const { return topo_; }
  const DeformParams& params() const { return params_; }
  /// Radius of the proximity spheres of Prevent Intersections: 1.1 x the basis' mean edge.
  double guardRadius() const { return guardRadius_; }

private:
  struct PassOptions {
    double centring;    // c in eq. 3.4
    bool projection;    // false for tighten
    bool snapping;
    bool permeability;
  };
  void ensureNormals();
  void computeMeanNormals(const glm::vec4* positions, detail::HugeVector<glm::vec4>& out);
  void computeFaceNormals(const glm::vec4* positions);
  glm::vec4 meanOfFaceNormals(std::size_t v) const;  // of faceNormals_ (w = 0)
  StepStats pass(const PassOptions& opt);
  /// Fold guard part 3: positions_ after `substeps` in-plane smoothing sub-steps (positions_
  /// itself if 0); points into relaxed_, valid until the next call.
  const glm::vec4* relaxTangentially(int substeps);
  std::size_t guardIntersections(const glm::vec4* before, glm::vec4* after, std::vector<VertexState>& afterStates,
                                 const std::vector<VertexState>& beforeStates, std::vector<std::uint8_t>& movedFlags);
  /// localGuardRadius: fills guardLocal_ and localGuardMaxR2_ from the step (and edgeSq_);
  /// returns guardLocal_.
  const glm::vec2* localGuardRadii(const glm::vec4* before, const glm::vec4* after, float basisRadius);
  /// localGuardRadius: edgeSq_ and edgeSqMin_ of positions_ (M_i).
  void computeEdgeSpacing();
  bool snap(glm::vec3& q, const glm::vec3& normal, float motionZ) const;
  void buildTargetBricks();
  std::size_t brickWord(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return std::size_t((i >> 2) + brickDims_.x * ((j >> 2) + brickDims_.y * (k >> 2)));
  }
  static unsigned brickBit(std::int64_t i, std::int64_t j, std::int64_t k) {
    return unsigned((i & 3) | ((j & 3) << 2) | ((k & 3) << 4));
  }
  bool isTarget(std::int64_t i, std::int64_t j, std::int64_t k) const {  // voxel inside the volume
    return (targetBricks_[brickWord(i, j, k)] >> brickBit(i, j, k)) & 1u;
  }

  TriMesh mesh_;
  MeshTopology topo_;
  const Volume& volume_;
  const Volume& labels_;
  DeformParams params_;
  double guardRadius_ = 0.0;

  // The positions of M_i as (x, y, z, 0): one 16-byte SSE load per vertex. The step keeps no
  // (x, y, z) copy: writing one cost its first pass 5-7% (positions() converts on demand).
  detail::HugeVector<glm::vec4> positions_;
  mutable std::vector<glm::vec3> positions3_;  // positions(), valid if positions3Valid_
  mutable bool positions3Valid_ = false;
  mutable std::mutex positions3Mutex_;
  std::vector<VertexState> states_;
  // labels_ != 0 as 1 bit per voxel in 4x4x4 bricks (labels_ must not change afterwards).
  std::vector<std::uint64_t> targetBricks_;
  glm::i64vec3 brickDims_{0};
  std::vector<std::uint32_t> moved_, restated_;
  std::vector<float> centringCount_;  // per vertex: the row length eq. 3.3 divides by (0 = none)
  bool hasBorder_ = false;            // an open border anywhere (draping)

  // Scratch, reused between steps. Normals are kept as (x, y, z, 0): one 16-byte SSE load each.
  // On huge pages (huge_pages.h), not zero-filled by resize().
  // Unit face normals with one spare (0, 0, 0) past the end, so each loads as 16 bytes: 12 bytes
  // per triangle written and read back instead of 16.
  detail::HugeVector<glm::vec3> faceNormals_;
  detail::HugeVector<glm::vec4> meanNormals_;   // of positions_ (unnormalised, eq. 3.6)
  bool normalsValid_ = false;
  detail::HugeVector<glm::vec4> nextPositions_;
  std::vector<VertexState> nextStates_;
  std::vector<std::uint8_t> movedFlags_;
  detail::HugeVector<glm::vec4> nextMeanNormals_;
  std::vector<glm::vec4> relaxed_[2];  // tangential sub-steps, ping-pong
  struct BlockAcc {  // statistics of one block of vertices, combined in block order
    double motion = 0.0, maxMotion = 0.0;
    std::size_t fixed = 0, moved = 0, snapped = 0, released = 0, reverted = 0, restated = 0;
    std::size_t movedAt = 0, restatedAt = 0;
  };
  std::vector<BlockAcc> blockAcc_;
  std::unique_ptr<detail::SpatialHash, void (*)(detail::SpatialHash*)> guardHash_{nullptr, nullptr};
  // Prevent Intersections' later rounds when most vertices went back: the sent-back ones' old
  // positions, indexed (see guardIntersections).
  std::unique_ptr<detail::SpatialHash, void (*)(detail::SpatialHash*)> backHash_{nullptr, nullptr};
  std::vector<glm::vec4> backPoints_;
  detail::HugeVector<float> stepMotion_;  // Prevent Intersections: the batched step's |q - p| per vertex
  std::vector<std::uint8_t> guardFlags_;  // Prevent Intersections: 0 / 1 = to send back / 2 = sent back
  std::vector<glm::vec2> guardLocal_;     // localGuardRadius: per vertex (spacing, step) radius, squared
  std::vector<float> guardSlotS_, guardSlotM_, backSlotS_, backSlotM_;  // the same per slot of the two hashes
  float localGuardMaxR2_ = 0.0f;          // a bound of the step's pair radii, squared (the largest vertex radius)
  std::vector<float> edgeSq_;             // localGuardRadius: per vertex its mean squared edge in M_i (inf: none)
  float edgeSqMin_ = 0.0f;                // the smallest edgeSq_
};

}  // namespace surfwrap

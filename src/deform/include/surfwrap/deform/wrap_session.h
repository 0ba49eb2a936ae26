#pragma once
// The deformation engine (thesis 3.6) and its iteration cache.
//
// Deformer computes M_{i+1} from M_i, one step() per iteration (OpenVDB LevelSetFilter
// style). WrapSession owns a Deformer, runs it to convergence once ("Run"), keeps every
// iteration so the Wrapping Steps slider shows any M_0..M_n without recomputing, and adds
// Tighten Mesh passes (C.5.7) on top of the shown step.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <glm/glm.hpp>

#include "surfwrap/core/classification.h"
#include "surfwrap/core/progress.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/volume.h"
#include "surfwrap/deform/deformer.h"  // VertexState, StepStats
#include "surfwrap/deform/params.h"

namespace surfwrap {

struct RunSummary {
  std::size_t stepsComputed = 0;     ///< iterations run (states M_1..M_n)
  bool converged = false;            ///< stopped because nothing moved more than `convergence`
  bool outOfMemory = false;          ///< stopped early: memory ran out (the steps before it stay)
  /// Prevent Intersections stalled the mesh: the first of kGuardStallSteps or more steps in a
  /// row that each sent back over half the vertices (0 = never). Its radius is fixed by the
  /// basis' edge length (thesis 3.6.3), so a contracting mesh soon cannot move (a warning).
  std::size_t guardStalledAt = 0;
  static constexpr std::size_t kGuardStallSteps = 5;
  double seconds = 0.0;
  double fixedFraction = 0.0;        ///< at the last step
  std::size_t startedInsideTarget = 0;  ///< basis vertices that began on target voxels (a warning)
};

class WrapSession {
public:
  /// `volume` is the target (kept by reference: it must outlive the session). The basis
  /// mesh is in the volume's index space. Throws ValueError for an empty basis, invalid
  /// parameters or a basis that lies entirely outside the volume.
  WrapSession(TriMesh basis, const Volume& volume, Classifier classifier, DeformParams params);
  ~WrapSession();
  WrapSession(const WrapSession&) = delete;
  WrapSession& operator=(const WrapSession&) = delete;

  /// Precomputes iterations until convergence or params.maxSteps (discarding earlier
  /// results). Reports progress, throws CancelledError if cancelled (the steps computed
  /// so far stay available). If memory runs out during an iteration, stops there and returns
  /// with outOfMemory set: M_0..M_n computed before it stay available, exactly as computed.
  RunSummary run(Progress* progress = nullptr);

  /// Number of cached states, M_0 (the basis) .. M_{n}: stepCount() = n + 1.
  std::size_t stepCount() const;
  /// Positions of state `step` (index space). Throws ValueError if out of range.
  void positionsAt(std::size_t step, std::vector<glm::vec3>& out) const;
  TriMesh meshAt(std::size_t step) const;
  std::vector<VertexState> statesAt(std::size_t step) const;
  const StepStats& statsAt(std::size_t step) const;

  /// Tighten Mesh on state `fromStep`: `passes` centring-only passes on its unfixed
  /// vertices. Discards the states after `fromStep`, appends the result and returns its
  /// index (the new last step). If memory runs out: ResourceError, and the session ends at
  /// `fromStep` (or, if it ran out before anything changed, stays as it was; the message says which).
  std::size_t tighten(std::size_t fromStep, int passes = 1);

  const TriMesh& basis() const;
  const MeshTopology& topology() const;
  const DeformParams& params() const;
  std::size_t cacheBytes() const;       ///< bytes the cache holds now
  std::size_t peakCacheBytes() const;   ///< most bytes it ever held
  std::size_t startedInsideTarget() const;
  /// The classified target (0 background, 1/2 = range), computed once by the constructor.
  const Volume& targetLabels() const;
  /// Summary of the last run() (zeros before the first).
  const RunSummary& lastRun() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Triangles that intersect a non-adjacent triangle of the same mesh (Show
/// Intersections, C.6.1), exact triangle-triangle tests accelerated by a BVH.
std::vector<std::uint32_t> findSelfIntersections(const TriMesh& mesh, Progress* progress = nullptr);

/// Exact test of two triangles (touching counts as intersecting; coplanar handled).
bool trianglesIntersect(const std::array<glm::dvec3, 3>& a, const std::array<glm::dvec3, 3>& b);

}  // namespace surfwrap

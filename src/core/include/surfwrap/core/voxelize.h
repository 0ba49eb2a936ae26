#pragma once
// Closed triangle mesh -> label volume (the `--out-labels` output of `surfwrap wrap`).
#include "surfwrap/core/progress.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/volume.h"

namespace surfwrap {

struct VoxelizeOptions {
  std::uint8_t label = 1;  ///< value written inside the mesh (default 1)
};

/// Marks the voxels whose centres lie inside `mesh` (index space of a grid with `dims`).
/// Inside = odd number of mesh crossings along +k below the centre, one ray per (i,j)
/// column; vertices and edges exactly on a column are resolved by symbolic perturbation,
/// so shared edges/vertices count once. Returns a uint8 volume (no transform set: callers
/// copy the target's with setIndexToWorld). Throws ValueError for an open or empty mesh.
Volume voxelize(const TriMesh& mesh, Dims dims, const VoxelizeOptions& options = {}, Progress* progress = nullptr);

}  // namespace surfwrap

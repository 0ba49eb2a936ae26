#pragma once
// Agreement of two label maps on the same grid (`surfwrap eval`): Dice overlap and
// surface distances in world units.
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "surfwrap/core/progress.h"
#include "surfwrap/core/volume.h"

namespace surfwrap {

struct LabelMetrics {
  double dice = 0.0;                 ///< 2|A n B| / (|A| + |B|), non-zero voxels are foreground
  double hausdorff95 = 0.0;          ///< max of the two directed 95th-percentile surface distances
  double hausdorff = 0.0;            ///< max surface distance (both directions)
  double meanSurfaceDistance = 0.0;  ///< mean over both surfaces of the distance to the other one
  std::int64_t voxelsA = 0, voxelsB = 0, voxelsBoth = 0;
  std::int64_t surfaceA = 0, surfaceB = 0;  ///< surface voxels (foreground with a 6-neighbour background)
};

/// Distances are between surface-voxel centres, in world units: the Euclidean distance
/// transform is weighted by the length of each index axis (Volume::spacing(), so the
/// axes are assumed orthogonal, as in NIfTI/NRRD/MetaImage scans without shear).
/// Throws ValueError if the grids differ or either map is empty.
LabelMetrics compareLabels(const Volume& a, const Volume& truth, Progress* progress = nullptr);

/// Exact squared Euclidean distance transform (Felzenszwalb & Huttenlocher) of the voxels
/// where `seed` is non-zero, with per-axis weights spacing^2. Result in world units^2.
std::vector<float> squaredDistanceTransform(const std::vector<std::uint8_t>& seed, Dims dims, glm::dvec3 spacing);

}  // namespace surfwrap

#pragma once
// Basis mesh from painted cells (thesis 3.5, 3.5.1; shared/DESIGN.md "Basis mesh from
// cells"): the exterior faces of the painted cells, one vertex per cell corner, spaced C
// voxels apart, triangulated with an outward (counter-clockwise seen from outside) winding.
//
// Coordinates (index space): voxel v has its centre at v and spans [v-0.5, v+0.5]; cell a
// covers voxels a*C .. a*C+C-1, so its corners lie at a*C - 0.5 and (a+1)*C - 0.5 (clamped
// to n - 0.5 for a partial last cell). The enclosed volume therefore equals the number of
// painted voxels-in-cells, i.e. cells x C^3 when the dims are multiples of C.
//
// Topology: closed and 2-manifold. Where cells meet only along an edge or at a corner the
// shared edge / vertex is split into copies (one per fan), so every edge has exactly two
// triangles and every vertex a single fan. Split copies share a position; the deformation
// moves them apart. Inclusions (unpainted holes inside paint) become inner surfaces whose
// normals point into the hole, i.e. out of the painted region.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "surfwrap/core/progress.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/volume.h"
#include "surfwrap/painter/cell_grid.h"

namespace surfwrap::painter {

struct BasisMeshReport {
  std::int64_t paintedCells = 0;  ///< cells that contributed
  std::size_t quads = 0;          ///< exterior cell faces (each gives two triangles)
  std::size_t vertices = 0, triangles = 0;
  std::size_t splitVertices = 0;              ///< extra vertex copies made at edge/corner contacts
  std::size_t splitEdges = 0;                 ///< cell edges shared by four faces, split into two
  std::vector<std::size_t> valenceHistogram;  ///< valenceHistogram[v] = vertices of valence v
  double seconds = 0.0;                       ///< wall time of the build
};

/// Builds the basis mesh of the painted cells of `cells` at cell size `cellSize` for a
/// volume of `voxelDims` (used to clamp the far corners of partial last cells; pass {} to
/// use cells.dims() * cellSize). Positions are in index space.
/// Throws ValueError if nothing is painted or cellSize < 1; CancelledError via progress.
TriMesh buildBasisMesh(const CellGrid& cells, int cellSize, BasisMeshReport* report = nullptr, Dims voxelDims = {},
                       Progress* progress = nullptr);

/// Paints a cell grid from a mask on the target's grid: a cell is painted if ANY of its
/// voxels is non-zero (conservative, so the basis encloses the mask). NaN counts as zero.
/// Throws ValueError for an empty volume or cellSize < 1.
CellGrid cellsFromMask(const Volume& mask, int cellSize, Progress* progress = nullptr);

/// cellsFromMask + buildBasisMesh (what `surfwrap basis` and `surfwrap wrap --paint` use).
/// Throws ValueError "nothing is painted" for an all-zero mask.
TriMesh basisMeshFromMask(const Volume& mask, int cellSize, BasisMeshReport* report = nullptr,
                          Progress* progress = nullptr);

}  // namespace surfwrap::painter

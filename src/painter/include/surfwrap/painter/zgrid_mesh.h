#pragma once
// Basis meshes for Surface Draping from Z-grids, and meshes back to Z-grids (thesis 3.5.3,
// C.4.2: "converts it internally to a basis mesh with a vertex density of one vertex per
// voxel on the X-Y plane").
//
// Orientation: face normals point DOWN (toward larger k) unless `raise`. The deformation
// moves a vertex by s * normal with s = +1 for Expand, so a drape runs with expand = true
// and moves the sheet down onto the horizon from above (Figure 2.7); Raise Mesh flips the
// winding and the same run moves it up. The normal's k sign also picks Snap Down (a
// downward normal) or Snap Up (thesis 3.6.2).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/zgrid.h"

namespace surfwrap {

struct ZGridMeshOptions {
  double shiftK = 0.0;  ///< static shift added to every k, index units (+ = down); C.4.2
  bool raise = false;   ///< Raise Mesh (C.4): normals up, the drape moves toward smaller k
};

struct ZGridMesh {
  TriMesh mesh;                        ///< index space: vertex (i, j, k) per defined column
  std::vector<std::uint32_t> column;   ///< per vertex: its column i + nx*j
  std::size_t isolatedColumns = 0;     ///< defined columns with no defined neighbour (left out)
};

/// One vertex per defined column that belongs to a triangle; two triangles per fully
/// defined quad (always the (i,j)-(i+1,j+1) diagonal), one where a single corner is a
/// hole, none otherwise, so holes stay holes. Throws ValueError if no triangle results.
ZGridMesh zgridToMesh(const ZGrid& zgrid, const ZGridMeshOptions& options = {});

/// Direction a mesh's normals face on average along k: +1 down, -1 up, 0 undecided.
int meshFacing(const TriMesh& mesh);
/// Reverses every triangle's winding (flips all normals).
void flipWinding(TriMesh& mesh);
/// Winds an open draping basis to face the drape direction: normals down, or up with Raise
/// Mesh. `surfwrap drape` and the window share this convention, so the sheet always moves
/// along +normal (DeformParams::expand = true) and Snap Down applies when it drapes down.
/// Returns whether the winding was flipped; throws ValueError when the mesh has no
/// horizontal extent (a vertical wall cannot be draped).
bool orientForDraping(TriMesh& basis, bool raise);

struct MeshToZGridOptions {
  /// Where a column crosses the mesh more than once (not single-Z): keep the shallowest
  /// (smallest k) crossing unless `deepest`.
  bool deepest = false;
  double multiValueTolerance = 1e-3;  ///< crossings further apart than this (samples) count as multi-valued
};

struct MeshToZGridInfo {
  std::size_t columnsHit = 0;          ///< columns the mesh covers
  std::size_t multiValuedColumns = 0;  ///< columns crossed at different k (0 for single-Z output)
  std::size_t verticalTriangles = 0;   ///< triangles with no extent in map view (skipped)
};

/// Samples an index-space mesh at every column centre (i, j) of an nx x ny grid by
/// linear interpolation inside the triangle covering it; columns outside the mesh stay
/// undefined. Throws ValueError for non-positive sizes.
ZGrid meshToZGrid(const TriMesh& mesh, std::int64_t nx, std::int64_t ny, const MeshToZGridOptions& options = {},
                  MeshToZGridInfo* info = nullptr);

}  // namespace surfwrap

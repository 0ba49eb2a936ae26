#pragma once
// Toolkit-free mesh helpers the main window needs: a basis without painting (a box just
// inside the volume, or a flat draping surface), a parity voxelizer for "Export Labels",
// the Z-grid of a single-Z mesh, and mesh-to-mesh distances for the distance colouring
// (thesis Fig. 4.1, 4.8).
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/volume.h"
#include "surfwrap/core/zgrid.h"

namespace surfwrap::gui {

/// Closed box surface from `lo` to `hi` (index space) with vertices about `spacing` apart,
/// outward (counter-clockwise from outside) winding, alternating diagonals so valences stay
/// near 6. Throws ValueError for an empty box or spacing <= 0.
TriMesh makeBoxMesh(const glm::vec3& lo, const glm::vec3& hi, float spacing);

/// The box one voxel inside the volume bounds, about 24 cells along the longest axis.
TriMesh volumeBoxBasis(const Volume& volume, float* spacingOut = nullptr);

/// Open grid at index depth `k` with a vertex every `stride` columns. Wound like
/// `surfwrap drape`: normals face the drape direction (down, or up with `raise`), so the
/// run moves it along +normal (expand = true). Throws ValueError for an empty volume.
TriMesh flatDrapeSurface(const Volume& volume, float k, int stride = 1, bool raise = false);

/// Triangulated Z-grid (one vertex per defined column, triangles where all three corners
/// are defined), normals down (up with `raise`) as in `surfwrap drape`. Throws ValueError
/// when fewer than 3 nodes are defined.
TriMesh zgridToMesh(const ZGrid& grid, bool raise = false);

/// A mesh imported as the draping Initial Surface, as `surfwrap drape --surface MESH` takes
/// it (issue 5 item 2, C.4.2): resampled to one vertex per column of `volume` and wound to
/// face the drape direction. Throws ValueError naming the problem when the mesh crosses a
/// column more than once (not single-Z) or covers no column. `*what` (optional) gets a
/// one-line description for the panel.
TriMesh drapingSurfaceFromMesh(const TriMesh& mesh, const Volume& volume, bool raise, std::string* what = nullptr);

/// Z-grid of a mesh over the columns of `volume`: per column the k of the mesh surface
/// (smallest k where several layers cross; NaN where none does).
ZGrid meshToZGrid(const TriMesh& mesh, const Volume& volume);

/// Label map on the volume's grid: 1 inside the closed mesh (even-odd rule along k), else 0.
Volume voxelizeMesh(const TriMesh& mesh, const Volume& grid);

/// Per vertex of `a`: distance in world units to the surface of `b` (closest point on
/// any triangle), using a uniform grid over b's triangles. Both meshes are index space of
/// their own transforms.
std::vector<float> meshDistance(const TriMesh& a, const glm::dmat4& aToWorld, const TriMesh& b,
                                const glm::dmat4& bToWorld);

}  // namespace surfwrap::gui

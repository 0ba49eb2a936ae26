#pragma once
// Mesh readers/writers by extension: .ply (binary), .obj, .stl (binary), .vtp, .ts (GOCAD
// TSurf). Files hold world coordinates; TriMesh holds index coordinates of the target
// volume, so every call takes the volume's index-to-world matrix.
#include <string>

#include <glm/glm.hpp>

#include "surfwrap/core/trimesh.h"

namespace surfwrap {

class Volume;

/// How mesh files relate to the volume's world space beyond indexToWorld.
struct MeshFileOptions {
  /// World z grows downward (seismic time or depth, sample k down). GOCAD TSurf files are
  /// then written with `ZPOSITIVE Depth`; false writes `ZPOSITIVE Elevation` (z up, the
  /// medical RAS/LPS worlds). On reading, a TSurf whose ZPOSITIVE differs from this has
  /// its z negated (GOCAD: Depth = z increases downward, Elevation = upward); a TSurf
  /// without the block is taken as it stands. Other formats ignore it.
  bool worldZDown = false;
  /// False: the world's vertical orientation is unknown, so TSurf files are written without
  /// the block and their ZPOSITIVE is not applied (the two-argument calls, as before).
  bool tsurfZPositive = true;
};

/// worldZDown for seismic volumes whose sample axis runs toward +z in world space
/// (SEG-Y time or depth); false otherwise.
MeshFileOptions meshFileOptionsFor(const Volume& volume);

/// The two-argument forms do not know the world's vertical orientation (tsurfZPositive =
/// false); pass meshFileOptionsFor(volume) for GOCAD-correct TSurf files.
void writeMesh(const std::string& path, const TriMesh& mesh, const glm::dmat4& indexToWorld);
void writeMesh(const std::string& path, const TriMesh& mesh, const glm::dmat4& indexToWorld,
               const MeshFileOptions& options);
/// Reads a mesh and maps it into index space with inverse(indexToWorld).
TriMesh readMesh(const std::string& path, const glm::dmat4& indexToWorld);
TriMesh readMesh(const std::string& path, const glm::dmat4& indexToWorld, const MeshFileOptions& options);

}  // namespace surfwrap

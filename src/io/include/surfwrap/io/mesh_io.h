#pragma once
// Mesh readers/writers by extension: .ply (binary), .obj, .stl (binary), .vtp, .ts (GOCAD
// TSurf). Files hold world coordinates; TriMesh holds index coordinates of the target
// volume, so every call takes the volume's index-to-world matrix.
#include <string>

#include <glm/glm.hpp>

#include "surfwrap/core/trimesh.h"

namespace surfwrap {

void writeMesh(const std::string& path, const TriMesh& mesh, const glm::dmat4& indexToWorld);
/// Reads a mesh and maps it into index space with inverse(indexToWorld).
TriMesh readMesh(const std::string& path, const glm::dmat4& indexToWorld);

}  // namespace surfwrap

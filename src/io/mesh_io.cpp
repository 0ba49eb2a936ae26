#include "surfwrap/io/mesh_io.h"

namespace surfwrap {

// Placeholder until the mesh formats land (issue 2).
void writeMesh(const std::string&, const TriMesh&, const glm::dmat4&) { throw UnsupportedError("mesh writing is not implemented yet"); }
TriMesh readMesh(const std::string&, const glm::dmat4&) { throw UnsupportedError("mesh reading is not implemented yet"); }

}  // namespace surfwrap

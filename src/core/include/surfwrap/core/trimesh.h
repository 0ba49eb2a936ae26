#pragma once
// Triangle mesh in face-vertex form with CSR neighbour lists (thesis 3.5). Positions are in
// the target volume's index space (unit = one voxel side); writers apply indexToWorld.
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "surfwrap/core/error.h"

namespace surfwrap {

/// Compressed sparse rows: row r is items[offsets[r] .. offsets[r+1]).
struct Csr {
  std::vector<std::uint32_t> offsets{0};
  std::vector<std::uint32_t> items;
  std::size_t rows() const { return offsets.size() - 1; }
  std::span<const std::uint32_t> row(std::size_t r) const {
    return {items.data() + offsets[r], items.data() + offsets[r + 1]};
  }
};

struct TriMesh {
  std::vector<glm::vec3> positions;
  std::vector<glm::uvec3> triangles;  ///< counter-clockwise seen from outside = outward normal

  std::size_t vertexCount() const { return positions.size(); }
  std::size_t triangleCount() const { return triangles.size(); }
  bool empty() const { return triangles.empty(); }
  /// Throws ValueError if an index is out of range or a triangle is degenerate in indices.
  void validate() const;
};

/// Adjacency derived from a TriMesh's triangles (positions do not matter).
struct MeshTopology {
  Csr vertexNeighbours;   ///< one-ring vertices, each listed once, ascending
  Csr vertexTriangles;    ///< triangles incident to each vertex
  std::vector<std::uint8_t> isBorder;  ///< 1 for vertices on an open border edge
  Csr borderNeighbours;   ///< for border vertices: the neighbours along border edges
  std::size_t edgeCount = 0;
  std::size_t borderEdgeCount = 0;      ///< edges with one triangle
  std::size_t nonManifoldEdgeCount = 0; ///< edges with more than two triangles

  static MeshTopology build(const TriMesh& mesh);
  bool closed() const { return borderEdgeCount == 0; }
};

/// Unit normal of each triangle (zero for degenerate triangles).
void faceNormals(const TriMesh& mesh, std::span<const glm::vec3> positions, std::vector<glm::vec3>& out);
/// Per vertex: the mean of the unit normals of its triangles (NOT normalised; its length is
/// the "flatness" used by surface permeability, thesis eq. 3.6).
void meanFaceNormals(const MeshTopology& topo, std::span<const glm::vec3> faceNormals, std::vector<glm::vec3>& out);
/// Unit vertex normals = normalised meanFaceNormals.
std::vector<glm::vec3> vertexNormals(const TriMesh& mesh, const MeshTopology& topo);

/// Summary numbers tests and reports use.
struct MeshStats {
  std::size_t vertices = 0, triangles = 0, edges = 0;
  std::size_t borderEdges = 0, nonManifoldEdges = 0;
  std::size_t nonManifoldVertices = 0;  ///< vertices whose triangle fan is not one disc/half-disc
  long eulerCharacteristic = 0;         ///< V - E + F
  std::size_t components = 0;           ///< connected components (via shared vertices)
  double signedVolume = 0.0;            ///< positive for outward-wound closed meshes
  double meanEdgeLength = 0.0;
  double area = 0.0;
  glm::dvec3 boundsMin{0.0}, boundsMax{0.0};
  std::vector<std::size_t> valenceHistogram;  ///< valenceHistogram[v] = vertices of valence v
};
MeshStats computeMeshStats(const TriMesh& mesh);

/// Mean edge length (each undirected edge once).
double meanEdgeLength(const TriMesh& mesh, const MeshTopology& topo);

}  // namespace surfwrap

#include "surfwrap/core/trimesh.h"

#include <algorithm>
#include <numeric>
#include <string>

namespace surfwrap {

void TriMesh::validate() const {
  const auto n = std::uint32_t(positions.size());
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const auto& tri = triangles[t];
    if (tri.x >= n || tri.y >= n || tri.z >= n)
      throw ValueError("triangle " + std::to_string(t) + " refers to a vertex beyond the " + std::to_string(n) +
                       " vertices of the mesh");
    if (tri.x == tri.y || tri.y == tri.z || tri.x == tri.z)
      throw ValueError("triangle " + std::to_string(t) + " uses the same vertex twice");
  }
}

namespace {

struct EdgeRecord {
  std::uint64_t key;   // (min << 32) | max
  std::uint32_t tri;
};

std::vector<EdgeRecord> sortedEdges(const TriMesh& mesh) {
  std::vector<EdgeRecord> edges;
  edges.reserve(mesh.triangles.size() * 3);
  for (std::uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const std::uint32_t v[3] = {tri.x, tri.y, tri.z};
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t a = v[e], b = v[(e + 1) % 3];
      edges.push_back({(std::uint64_t(std::min(a, b)) << 32) | std::max(a, b), t});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const EdgeRecord& x, const EdgeRecord& y) {
    return x.key < y.key || (x.key == y.key && x.tri < y.tri);
  });
  return edges;
}

Csr buildCsr(std::size_t rows, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& pairs) {
  Csr csr;
  csr.offsets.assign(rows + 1, 0);
  for (const auto& p : pairs) ++csr.offsets[p.first + 1];
  std::partial_sum(csr.offsets.begin(), csr.offsets.end(), csr.offsets.begin());
  csr.items.resize(pairs.size());
  std::vector<std::uint32_t> fill(csr.offsets.begin(), csr.offsets.end() - 1);
  for (const auto& p : pairs) csr.items[fill[p.first]++] = p.second;
  for (std::size_t r = 0; r < rows; ++r) std::sort(csr.items.begin() + csr.offsets[r], csr.items.begin() + csr.offsets[r + 1]);
  return csr;
}

}  // namespace

MeshTopology MeshTopology::build(const TriMesh& mesh) {
  mesh.validate();
  MeshTopology topo;
  const std::size_t nv = mesh.positions.size();
  const auto edges = sortedEdges(mesh);

  std::vector<std::pair<std::uint32_t, std::uint32_t>> neighbourPairs, borderPairs, triPairs;
  neighbourPairs.reserve(edges.size() * 2);
  topo.isBorder.assign(nv, 0);
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j].key == edges[i].key) ++j;
    const auto a = std::uint32_t(edges[i].key >> 32), b = std::uint32_t(edges[i].key & 0xFFFFFFFFu);
    neighbourPairs.push_back({a, b});
    neighbourPairs.push_back({b, a});
    ++topo.edgeCount;
    const std::size_t count = j - i;
    if (count == 1) {
      ++topo.borderEdgeCount;
      topo.isBorder[a] = topo.isBorder[b] = 1;
      borderPairs.push_back({a, b});
      borderPairs.push_back({b, a});
    } else if (count > 2) {
      ++topo.nonManifoldEdgeCount;
    }
    i = j;
  }
  triPairs.reserve(mesh.triangles.size() * 3);
  for (std::uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    triPairs.push_back({mesh.triangles[t].x, t});
    triPairs.push_back({mesh.triangles[t].y, t});
    triPairs.push_back({mesh.triangles[t].z, t});
  }
  topo.vertexNeighbours = buildCsr(nv, neighbourPairs);
  topo.vertexTriangles = buildCsr(nv, triPairs);
  topo.borderNeighbours = buildCsr(nv, borderPairs);
  return topo;
}

void faceNormals(const TriMesh& mesh, std::span<const glm::vec3> positions, std::vector<glm::vec3>& out) {
  out.resize(mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const glm::vec3 n = glm::cross(positions[tri.y] - positions[tri.x], positions[tri.z] - positions[tri.x]);
    const float len = glm::length(n);
    out[t] = len > 0.0f ? n / len : glm::vec3(0.0f);
  }
}

void meanFaceNormals(const MeshTopology& topo, std::span<const glm::vec3> normals, std::vector<glm::vec3>& out) {
  const std::size_t nv = topo.vertexTriangles.rows();
  out.resize(nv);
  for (std::size_t v = 0; v < nv; ++v) {
    glm::vec3 sum(0.0f);
    const auto row = topo.vertexTriangles.row(v);
    for (auto t : row) sum += normals[t];
    out[v] = row.empty() ? glm::vec3(0.0f) : sum / float(row.size());
  }
}

std::vector<glm::vec3> vertexNormals(const TriMesh& mesh, const MeshTopology& topo) {
  std::vector<glm::vec3> fn, mean;
  faceNormals(mesh, mesh.positions, fn);
  meanFaceNormals(topo, fn, mean);
  for (auto& n : mean) {
    const float len = glm::length(n);
    n = len > 0.0f ? n / len : glm::vec3(0.0f);
  }
  return mean;
}

double meanEdgeLength(const TriMesh& mesh, const MeshTopology& topo) {
  double sum = 0.0;
  std::size_t count = 0;
  for (std::size_t v = 0; v < topo.vertexNeighbours.rows(); ++v)
    for (auto w : topo.vertexNeighbours.row(v))
      if (w > v) {
        sum += glm::length(glm::dvec3(mesh.positions[w]) - glm::dvec3(mesh.positions[v]));
        ++count;
      }
  return count ? sum / double(count) : 0.0;
}

MeshStats computeMeshStats(const TriMesh& mesh) {
  MeshStats s;
  const auto topo = MeshTopology::build(mesh);
  s.vertices = mesh.vertexCount();
  s.triangles = mesh.triangleCount();
  s.edges = topo.edgeCount;
  s.borderEdges = topo.borderEdgeCount;
  s.nonManifoldEdges = topo.nonManifoldEdgeCount;
  s.eulerCharacteristic = long(s.vertices) - long(s.edges) + long(s.triangles);
  s.meanEdgeLength = meanEdgeLength(mesh, topo);

  // Components by union-find over triangle vertices.
  std::vector<std::uint32_t> parent(s.vertices);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& t : mesh.triangles) {
    parent[find(t.y)] = find(t.x);
    parent[find(t.z)] = find(t.x);
  }
  std::vector<std::uint8_t> used(s.vertices, 0);
  for (const auto& t : mesh.triangles) used[t.x] = used[t.y] = used[t.z] = 1;
  for (std::uint32_t v = 0; v < s.vertices; ++v)
    if (used[v] && find(v) == v) ++s.components;

  // Volume (divergence theorem), area, bounds.
  if (!mesh.positions.empty()) {
    s.boundsMin = s.boundsMax = glm::dvec3(mesh.positions[0]);
    for (const auto& p : mesh.positions) {
      s.boundsMin = glm::min(s.boundsMin, glm::dvec3(p));
      s.boundsMax = glm::max(s.boundsMax, glm::dvec3(p));
    }
  }
  for (const auto& t : mesh.triangles) {
    const glm::dvec3 a(mesh.positions[t.x]), b(mesh.positions[t.y]), c(mesh.positions[t.z]);
    s.signedVolume += glm::dot(a, glm::cross(b, c)) / 6.0;
    s.area += 0.5 * glm::length(glm::cross(b - a, c - a));
  }

  // Valence and vertex manifoldness: the triangles around a vertex must form one fan.
  for (std::uint32_t v = 0; v < s.vertices; ++v) {
    const std::size_t valence = topo.vertexNeighbours.row(v).size();
    if (s.valenceHistogram.size() <= valence) s.valenceHistogram.resize(valence + 1, 0);
    if (used[v]) ++s.valenceHistogram[valence];
    const auto tris = topo.vertexTriangles.row(v);
    if (tris.size() < 2) continue;
    std::vector<std::uint32_t> fan(tris.size());
    std::iota(fan.begin(), fan.end(), 0u);
    auto ffind = [&](std::uint32_t x) {
      while (fan[x] != x) x = fan[x] = fan[fan[x]];
      return x;
    };
    // Two triangles around v are linked when they share an edge (v, w).
    for (std::size_t a = 0; a < tris.size(); ++a)
      for (std::size_t b = a + 1; b < tris.size(); ++b) {
        const auto& ta = mesh.triangles[tris[a]];
        const auto& tb = mesh.triangles[tris[b]];
        int shared = 0;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j)
            if (ta[i] == tb[j] && ta[i] != v) ++shared;
        if (shared > 0) fan[ffind(std::uint32_t(a))] = ffind(std::uint32_t(b));
      }
    std::size_t fans = 0;
    for (std::uint32_t a = 0; a < tris.size(); ++a) fans += ffind(a) == a;
    if (fans > 1) ++s.nonManifoldVertices;
  }
  return s;
}

}  // namespace surfwrap

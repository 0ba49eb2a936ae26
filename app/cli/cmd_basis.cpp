// `surfwrap basis --paint MASK --cell-size N --out MESH [--report REPORT.json]`: the basis
// mesh of a painted mask (thesis 3.5.1). A cell of N^3 voxels is painted when any of its
// voxels is non-zero; the mesh is closed, 2-manifold, outward-wound, written in world space.
#include <fstream>
#include <ostream>
#include <sstream>

#include "args.h"
#include "commands.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/io/mesh_io.h"
#include "surfwrap/io/volume_io.h"
#include "surfwrap/painter/basis_mesh.h"

namespace surfwrap::cli {
namespace {

void checkMeshExtension(const std::string& path) {
  const std::string ext = fileExtension(path);
  for (const char* ok : {".ply", ".obj", ".stl", ".vtp", ".ts"})
    if (ext == ok) return;
  throw ValueError("--out " + path + ": unknown mesh format '" + ext + "' (use .ply .obj .stl .vtp or .ts)");
}

std::string histogramJson(const std::vector<std::size_t>& h) {
  std::ostringstream s;
  s << "{";
  bool first = true;
  for (std::size_t v = 0; v < h.size(); ++v) {
    if (!h[v]) continue;
    s << (first ? "" : ", ") << "\"" << v << "\": " << h[v];
    first = false;
  }
  s << "}";
  return s.str();
}

}  // namespace

Flags basisFlags() { return {{"--paint", "--cell-size", "--out", "--report"}, {}}; }

int cmdBasis(const Argv& argv, std::ostream& out, std::ostream& /*err*/) {
  const Args args(argv, basisFlags());
  if (!args.positionals().empty())
    throw ValueError("basis takes no positional argument ('" + args.positionals()[0] + "')");
  const std::string maskPath = args.require("--paint");
  const std::string outPath = args.require("--out");
  // The contract makes --cell-size required here (the mesh resolution is the user's choice;
  // wrap --paint defaults to 4).
  const long cellSize = parseInt(args.require("--cell-size"), "--cell-size");
  if (cellSize < 1 || cellSize > 1024)
    throw ValueError("--cell-size must be between 1 and 1024, got " + std::to_string(cellSize));
  checkMeshExtension(outPath);  // fail before the (possibly long) read

  const Volume mask = readVolume(maskPath);
  painter::BasisMeshReport rep;
  const TriMesh mesh = painter::basisMeshFromMask(mask, int(cellSize), &rep);
  writeMesh(outPath, mesh, mask.indexToWorld(), meshFileOptionsFor(mask));

  const MeshStats stats = computeMeshStats(mesh);
  out << "basis mesh: " << rep.vertices << " vertices, " << rep.triangles << " triangles from " << rep.paintedCells
      << " painted cells at cell size " << cellSize << "\n";
  out << "euler characteristic: " << stats.eulerCharacteristic << ", components: " << stats.components
      << ", split vertices: " << rep.splitVertices << "\n";
  out << "valence histogram: " << histogramJson(rep.valenceHistogram) << "\n";

  if (auto reportPath = args.get("--report")) {
    std::ofstream f(*reportPath);
    if (!f) throw IoError("cannot write the report " + *reportPath);
    f << "{\n  \"vertices\": " << rep.vertices << ",\n  \"triangles\": " << rep.triangles
      << ",\n  \"painted_cells\": " << rep.paintedCells << ",\n  \"cell_size\": " << cellSize
      << ",\n  \"split_vertices\": " << rep.splitVertices << ",\n  \"split_edges\": " << rep.splitEdges
      << ",\n  \"euler_characteristic\": " << stats.eulerCharacteristic << ",\n  \"components\": " << stats.components
      << ",\n  \"volume_voxels\": " << stats.signedVolume
      << ",\n  \"valence_histogram\": " << histogramJson(rep.valenceHistogram) << ",\n  \"seconds\": " << rep.seconds
      << "\n}\n";
    if (!f) throw IoError("cannot write the report " + *reportPath);
  }
  return 0;
}

}  // namespace surfwrap::cli

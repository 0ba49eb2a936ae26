// Mesh formats: round trips through world coordinates (oblique affine, survey-sized
// offsets), other programs' variants (ascii PLY/STL, OBJ quads, TSurf ATOMs), bad files.
#include <gtest/gtest.h>

#include "io_test_util.h"
#include <map>

#include "surfwrap/io/mesh_io.h"

using namespace surfwrap;
using namespace iotest;

namespace {

/// A closed octahedron split once (18 vertices, 32 triangles, outward winding).
TriMesh testMesh() {
  TriMesh m;
  m.positions = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  std::vector<glm::uvec3> tris = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  std::map<std::pair<unsigned, unsigned>, unsigned> mid;
  auto midpoint = [&](unsigned a, unsigned b) {
    auto key = std::minmax(a, b);
    auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    m.positions.push_back(glm::normalize(m.positions[a] + m.positions[b]));
    return mid[key] = unsigned(m.positions.size() - 1);
  };
  for (const auto& t : tris) {
    const unsigned ab = midpoint(t.x, t.y), bc = midpoint(t.y, t.z), ca = midpoint(t.z, t.x);
    m.triangles.insert(m.triangles.end(), {{t.x, ab, ca}, {ab, t.y, bc}, {ca, bc, t.z}, {ab, bc, ca}});
  }
  for (auto& p : m.positions) p = p * 4.0f + glm::vec3(10, 12, 8);
  return m;
}

/// Same triangles with the same corner positions (vertex order may differ after welding).
void expectSameSurface(const TriMesh& a, const TriMesh& b, float tol) {
  ASSERT_EQ(a.triangleCount(), b.triangleCount());
  EXPECT_EQ(a.vertexCount(), b.vertexCount());
  for (std::size_t t = 0; t < a.triangleCount(); ++t)
    for (int c = 0; c < 3; ++c)
      ASSERT_LT(glm::distance(a.positions[a.triangles[t][c]], b.positions[b.triangles[t][c]]), tol)
          << "triangle " << t << " corner " << c;
}

glm::dmat4 surveyAffine() {
  glm::dmat4 m = obliqueAffine();
  m[0] *= 12.5;
  m[1] *= 25.0;
  m[2] *= 4.0;
  m[3] = glm::dvec4(612345.0, 6543210.0, -1500.0, 1.0);  // UTM-sized offsets
  return m;
}

}  // namespace

TEST(MeshIo, RoundTripEveryFormatThroughWorldCoordinates) {
  TempDir tmp;
  const TriMesh mesh = testMesh();
  for (const glm::dmat4& m : {obliqueAffine(), surveyAffine()}) {
    for (const char* ext : {".ply", ".obj", ".stl", ".vtp", ".ts"}) {
      const std::string path = tmp.file(std::string("mesh") + ext);
      SCOPED_TRACE(path);
      writeMesh(path, mesh, m);
      const TriMesh back = readMesh(path, m);
      // STL is float32 in world units: at UTM northings (6.5e6 m) that is 0.5 m, i.e.
      // 0.02 of a 25 m voxel; every other format keeps doubles where needed.
      const bool floatWorld = std::string(ext) == ".stl";
      expectSameSurface(mesh, back, floatWorld ? 5e-2f : 1e-4f);
      const MeshStats s = computeMeshStats(back);
      EXPECT_EQ(s.eulerCharacteristic, 2);
      EXPECT_EQ(s.borderEdges, 0u);
      EXPECT_GT(s.signedVolume, 0.0);  // winding survives
    }
  }
}

TEST(MeshIo, FilesHoldWorldCoordinates) {
  TempDir tmp;
  TriMesh tri;
  tri.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  tri.triangles = {{0, 1, 2}};
  glm::dmat4 m(1.0);
  m[0][0] = 2.0;
  m[3] = glm::dvec4(100, 200, 300, 1);
  writeMesh(tmp.file("t.obj"), tri, m);
  std::ifstream in(tmp.file("t.obj"));
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(all.find("v 102 200 300"), std::string::npos) << all;
  writeMesh(tmp.file("t.ts"), tri, m);
  std::ifstream ts(tmp.file("t.ts"));
  std::string tsText((std::istreambuf_iterator<char>(ts)), std::istreambuf_iterator<char>());
  EXPECT_EQ(tsText.rfind("GOCAD TSurf 1\n", 0), 0u);
  EXPECT_NE(tsText.find("VRTX 2 102 200 300\n"), std::string::npos) << tsText;
  EXPECT_NE(tsText.find("TRGL 1 2 3\nEND\n"), std::string::npos) << tsText;
}

TEST(MeshIo, ReadsOtherProgramsVariants) {
  TempDir tmp;
  const glm::dmat4 id(1.0);
  writeText(tmp.file("a.ply"),
            "ply\nformat ascii 1.0\ncomment x\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
            "property uchar red\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
            "0 0 0 1\n1 0 0 2\n1 1 0 3\n0 1 0 4\n4 0 1 2 3\n");
  TriMesh m = readMesh(tmp.file("a.ply"), id);
  EXPECT_EQ(m.vertexCount(), 4u);
  EXPECT_EQ(m.triangleCount(), 2u);  // quad -> fan

  writeText(tmp.file("q.obj"), "# quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\nf -4 -2 -1\n");
  m = readMesh(tmp.file("q.obj"), id);
  EXPECT_EQ(m.triangleCount(), 3u);
  EXPECT_EQ(m.triangles[2], glm::uvec3(0, 2, 3));

  writeText(tmp.file("a.stl"),
            "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
            "facet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 1 1 0\nvertex -0 1 0\nendloop\nendfacet\nendsolid t\n");
  m = readMesh(tmp.file("a.stl"), id);
  EXPECT_EQ(m.vertexCount(), 4u);  // welded, -0 == 0
  EXPECT_EQ(m.triangleCount(), 2u);

  writeText(tmp.file("g.ts"),
            "GOCAD TSurf 1\nHEADER {\nname: horizon\n*solid*color: 1 0 0 1\n}\nTFACE\nVRTX 10 0 0 5\nPVRTX 20 1 0 5 7.5\n"
            "VRTX 30 0 1 5\nATOM 40 20\nTRGL 10 20 30\nTFACE\nVRTX 50 1 1 5\nTRGL 40 50 30\nEND\n");
  m = readMesh(tmp.file("g.ts"), id);
  EXPECT_EQ(m.vertexCount(), 4u);
  EXPECT_EQ(m.triangleCount(), 2u);
  EXPECT_EQ(m.triangles[1], glm::uvec3(1, 3, 2));

  // Two objects in one file (GOCAD exports of several horizons), each numbering its
  // vertices from 1: read into one mesh, the second object's triangle on its own vertices.
  writeText(tmp.file("two.ts"),
            "GOCAD TSurf 1\nHEADER {\nname: a\n}\nTFACE\nVRTX 1 0 0 5\nVRTX 2 1 0 5\nVRTX 3 0 1 5\nTRGL 1 2 3\nEND\n"
            "GOCAD TSurf 1\nHEADER {\nname: b\n}\nTFACE\nVRTX 1 0 0 9\nVRTX 2 1 0 9\nVRTX 3 0 1 9\nTRGL 1 2 3\nEND\n");
  m = readMesh(tmp.file("two.ts"), id);
  ASSERT_EQ(m.vertexCount(), 6u);
  ASSERT_EQ(m.triangleCount(), 2u);
  EXPECT_EQ(m.triangles[1], glm::uvec3(3, 4, 5));
  EXPECT_FLOAT_EQ(m.positions[m.triangles[1].x].z, 9.0f);
  // A triangle may not use a vertex of an earlier object.
  writeText(tmp.file("cross.ts"),
            "GOCAD TSurf 1\nTFACE\nVRTX 1 0 0 5\nVRTX 2 1 0 5\nVRTX 3 0 1 5\nTRGL 1 2 3\nEND\n"
            "GOCAD TSurf 1\nTFACE\nVRTX 7 0 0 9\nTRGL 1 2 7\nEND\n");
  EXPECT_THROW(readMesh(tmp.file("cross.ts"), id), FormatError);
}

TEST(MeshIoBadInput, EachCorruptFileHasOneClearError) {
  TempDir tmp;
  const glm::dmat4 id(1.0);
  const TriMesh mesh = testMesh();

  writeMesh(tmp.file("ok.ply"), mesh, id);
  auto ply = readBytes(tmp.file("ok.ply"));
  writeBytes(tmp.file("cut.ply"), std::vector<std::uint8_t>(ply.begin(), ply.end() - 20));
  std::string msg = errorOf<FormatError>([&] { readMesh(tmp.file("cut.ply"), id); });
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;

  writeText(tmp.file("idx.ply"),
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
  msg = errorOf<FormatError>([&] { readMesh(tmp.file("idx.ply"), id); });
  EXPECT_NE(msg.find("refers to vertex 7 but there are only 3 vertices"), std::string::npos) << msg;

  writeText(tmp.file("huge.ply"),
            "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n");
  msg = errorOf<FormatError>([&] { readMesh(tmp.file("huge.ply"), id); });
  EXPECT_NE(msg.find("truncated PLY"), std::string::npos) << msg;

  writeMesh(tmp.file("ok.stl"), mesh, id);
  auto stl = readBytes(tmp.file("ok.stl"));
  writeBytes(tmp.file("cut.stl"), std::vector<std::uint8_t>(stl.begin(), stl.end() - 50));
  msg = errorOf<FormatError>([&] { readMesh(tmp.file("cut.stl"), id); });
  EXPECT_NE(msg.find("truncated binary STL"), std::string::npos) << msg;
  EXPECT_NE(msg.find("header claims 32 triangles"), std::string::npos) << msg;

  writeText(tmp.file("bad.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  msg = errorOf<FormatError>([&] { readMesh(tmp.file("bad.obj"), id); });
  EXPECT_NE(msg.find("refers to vertex 8"), std::string::npos) << msg;

  writeText(tmp.file("bad.ts"), "GOCAD TSurf 1\nTFACE\nVRTX 1 0 0 0\nVRTX 2 1 0 0\nTRGL 1 2 3\nEND\n");
  msg = errorOf<FormatError>([&] { readMesh(tmp.file("bad.ts"), id); });
  EXPECT_NE(msg.find("unknown vertex 3"), std::string::npos) << msg;

  writeText(tmp.file("empty.obj"), "v 0 0 0\n");
  msg = errorOf<FormatError>([&] { readMesh(tmp.file("empty.obj"), id); });
  EXPECT_NE(msg.find("has no triangles"), std::string::npos) << msg;

  // A VTP cut in half: VTK's complaint becomes one exception, nothing on the console.
  writeMesh(tmp.file("ok.vtp"), mesh, id);
  auto vtp = readBytes(tmp.file("ok.vtp"));
  writeBytes(tmp.file("cut.vtp"), std::vector<std::uint8_t>(vtp.begin(), vtp.begin() + long(vtp.size() / 2)));
  testing::internal::CaptureStderr();
  msg = errorOf<FormatError>([&] { readMesh(tmp.file("cut.vtp"), id); });
  EXPECT_NE(msg.find("truncated VTP"), std::string::npos) << msg;
  // Cut inside the appended data but with the closing tag: VTK itself must fail cleanly.
  std::vector<std::uint8_t> broken(vtp.begin(), vtp.begin() + long(vtp.size() * 3 / 4));
  const std::string closing = "\n</AppendedData>\n</VTKFile>\n";
  broken.insert(broken.end(), closing.begin(), closing.end());
  writeBytes(tmp.file("broken.vtp"), broken);
  const std::string msg2 = errorOf<FormatError>([&] { readMesh(tmp.file("broken.vtp"), id); });
  EXPECT_NE(msg2.find("broken.vtp"), std::string::npos) << msg2;
  const std::string console = testing::internal::GetCapturedStderr();
  EXPECT_EQ(console, "");

  msg = errorOf<UnsupportedError>([&] { writeMesh(tmp.file("m.off"), mesh, id); });
  EXPECT_NE(msg.find(".ply, .obj, .stl, .vtp, .ts"), std::string::npos) << msg;
  msg = errorOf<IoError>([&] { readMesh(tmp.file("missing.ply"), id); });
  EXPECT_NE(msg.find("No such file or directory"), std::string::npos) << msg;
  msg = errorOf<IoError>([&] { readMesh(tmp.file("missing.vtp"), id); });
  EXPECT_NE(msg.find("No such file or directory"), std::string::npos) << msg;
}

TEST(MeshIoBadInput, NumbersThatAreNotNumbers) {
  TempDir tmp;
  const glm::dmat4 id(1.0);
  writeText(tmp.file("comma.obj"), "v , 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  std::string msg = errorOf<FormatError>([&] { readMesh(tmp.file("comma.obj"), id); });
  EXPECT_NE(msg.find("comma.obj"), std::string::npos) << msg;
  writeText(tmp.file("far.obj"), "v 1e300 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  msg = errorOf<FormatError>([&] { readMesh(tmp.file("far.obj"), id); });
  EXPECT_NE(msg.find("far from the volume"), std::string::npos) << msg;
  writeText(tmp.file("nanlist.ply"),
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 1\nproperty list float int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\nnan 0 1 2\n");
  msg = errorOf<FormatError>([&] { readMesh(tmp.file("nanlist.ply"), id); });
  EXPECT_NE(msg.find("bad list length"), std::string::npos) << msg;
  writeText(tmp.file("bigidx.ply"),
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 1\nproperty list uchar double vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 1e300\n");
  msg = errorOf<FormatError>([&] { readMesh(tmp.file("bigidx.ply"), id); });
  EXPECT_NE(msg.find("bad vertex index"), std::string::npos) << msg;
}

namespace {

std::string fileText(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// A SEG-Y-like grid: 25 m bins, 4 ms samples from 1000 ms, world z = time (down).
Volume seismicGrid() {
  Volume v(Dims{4, 4, 4}, VoxelType::UInt8);
  v.isSeismic = true;
  glm::dmat4 m(1.0);
  m[0] = glm::dvec4(25, 0, 0, 0);
  m[1] = glm::dvec4(0, 25, 0, 0);
  m[2] = glm::dvec4(0, 0, 4, 0);
  m[3] = glm::dvec4(600000, 6500000, 1000, 1);
  v.setIndexToWorld(m);
  return v;
}

}  // namespace

TEST(MeshIoTsurf, ZPositiveFollowsTheVolumesVerticalAxis) {
  EXPECT_TRUE(meshFileOptionsFor(seismicGrid()).worldZDown);  // time grows down
  Volume medical(Dims{2, 2, 2}, VoxelType::UInt8);           // RAS: z up
  EXPECT_FALSE(meshFileOptionsFor(medical).worldZDown);
  Volume upward = seismicGrid();
  glm::dmat4 m = upward.indexToWorld();
  m[2].z = -4.0;  // an elevation axis
  upward.setIndexToWorld(m);
  EXPECT_FALSE(meshFileOptionsFor(upward).worldZDown);
}

TEST(MeshIoTsurf, DepthRoundTripWritesZPositiveDepthAndReadsBackExactly) {
  TempDir tmp;
  const Volume g = seismicGrid();
  const MeshFileOptions o = meshFileOptionsFor(g);
  TriMesh tri;
  tri.positions = {{0, 0, 1.5f}, {3, 0, 2}, {0, 3, 2.25f}};
  tri.triangles = {{0, 1, 2}};
  writeMesh(tmp.file("h.ts"), tri, g.indexToWorld(), o);
  const std::string text = fileText(tmp.file("h.ts"));
  // GOCAD needs the block before the vertices; z stays the time in ms (positive down).
  const auto block = text.find("GOCAD_ORIGINAL_COORDINATE_SYSTEM\n");
  ASSERT_NE(block, std::string::npos) << text;
  EXPECT_NE(text.find("ZPOSITIVE Depth\nEND_ORIGINAL_COORDINATE_SYSTEM\n"), std::string::npos) << text;
  EXPECT_LT(block, text.find("VRTX"));
  EXPECT_NE(text.find(" 6500000 1006\nVRTX 2 "), std::string::npos) << text;
  const TriMesh back = readMesh(tmp.file("h.ts"), g.indexToWorld(), o);
  expectSameSurface(tri, back, 1e-4f);
  // A z-up world reads the same file mirrored, as GOCAD defines Depth.
  const TriMesh mirrored = readMesh(tmp.file("h.ts"), glm::dmat4(1.0), MeshFileOptions{});
  EXPECT_NEAR(mirrored.positions[0].z, -1006.0f, 1e-3f);

  // A z-up world (default options) writes Elevation.
  writeMesh(tmp.file("e.ts"), tri, glm::dmat4(1.0), MeshFileOptions{});
  EXPECT_NE(fileText(tmp.file("e.ts")).find("ZPOSITIVE Elevation\n"), std::string::npos);
  expectSameSurface(tri, readMesh(tmp.file("e.ts"), glm::dmat4(1.0), MeshFileOptions{}), 1e-5f);
  // The two-argument calls do not know the orientation: no block, and a block is not applied.
  writeMesh(tmp.file("u.ts"), tri, glm::dmat4(1.0));
  EXPECT_EQ(fileText(tmp.file("u.ts")).find("ZPOSITIVE"), std::string::npos);
  EXPECT_NEAR(readMesh(tmp.file("h.ts"), glm::dmat4(1.0)).positions[0].z, 1006.0f, 1e-3f);
}

TEST(MeshIoTsurf, PetrelElevationSurfaceLandsInsideASeismicVolume) {
  // Petrel exports TWT horizons as negative elevations (ZPOSITIVE Elevation).
  TempDir tmp;
  const Volume g = seismicGrid();
  writeText(tmp.file("petrel.ts"),
            "GOCAD TSurf 1\n"
            "HEADER {\n"
            "name:Top_Reservoir\n"
            "*solid*color:0 0.5 1 1\n"
            "}\n"
            "GOCAD_ORIGINAL_COORDINATE_SYSTEM\n"
            "NAME \"Default\"\n"
            "PROJECTION \"Unknown\"\n"
            "DATUM \"Unknown\"\n"
            "AXIS_NAME \"X\" \"Y\" \"Z\"\n"
            "AXIS_UNIT \"m\" \"m\" \"ms\"\n"
            "ZPOSITIVE Elevation\n"
            "END_ORIGINAL_COORDINATE_SYSTEM\n"
            "PROPERTY_CLASS_HEADER Z {\n"
            "is_z:on\n"
            "}\n"
            "TFACE\n"
            "PVRTX 1 600000 6500000 -1004 -1004\n"
            "PVRTX 2 600075 6500000 -1008 -1008\n"
            "PVRTX 3 600000 6500075 -1012 -1012\n"
            "TRGL 1 2 3\n"
            "END\n");
  const TriMesh m = readMesh(tmp.file("petrel.ts"), g.indexToWorld(), meshFileOptionsFor(g));
  ASSERT_EQ(m.vertexCount(), 3u);
  EXPECT_NEAR(m.positions[0].x, 0.0f, 1e-4f);
  EXPECT_NEAR(m.positions[0].z, 1.0f, 1e-4f);  // 1004 ms = sample 1
  EXPECT_NEAR(m.positions[1].x, 3.0f, 1e-4f);
  EXPECT_NEAR(m.positions[1].z, 2.0f, 1e-4f);
  EXPECT_NEAR(m.positions[2].z, 3.0f, 1e-4f);

  // A bad ZPOSITIVE value and an unclosed block are refused with the line.
  writeText(tmp.file("bad.ts"), "GOCAD TSurf 1\nGOCAD_ORIGINAL_COORDINATE_SYSTEM\nZPOSITIVE Up\n"
                                "END_ORIGINAL_COORDINATE_SYSTEM\nTFACE\nEND\n");
  std::string msg = errorOf<FormatError>([&] { readMesh(tmp.file("bad.ts"), g.indexToWorld(), meshFileOptionsFor(g)); });
  EXPECT_NE(msg.find("line 3: ZPOSITIVE must be Elevation or Depth"), std::string::npos) << msg;
  writeText(tmp.file("open.ts"), "GOCAD TSurf 1\nGOCAD_ORIGINAL_COORDINATE_SYSTEM\nZPOSITIVE Depth\nTFACE\n");
  msg = errorOf<FormatError>([&] { readMesh(tmp.file("open.ts"), g.indexToWorld()); });
  EXPECT_NE(msg.find("END_ORIGINAL_COORDINATE_SYSTEM"), std::string::npos) << msg;
}

// `surfwrap basis`: mask in, closed manifold mesh out, in world coordinates.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "cli_run.h"
#include "commands.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/io/mesh_io.h"
#include "surfwrap/io/volume_io.h"

using namespace surfwrap;
namespace fs = std::filesystem;

namespace {

using surfwrap::testing::CliRun;

CliRun runBasis(const std::vector<std::string>& args) {
  std::vector<std::string> argv{"basis"};
  argv.insert(argv.end(), args.begin(), args.end());
  return surfwrap::testing::runSurfwrap(argv);
}

class BasisCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(SURFWRAP_BINARY_DIR) / "test-output" / ("basis_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  // A ball of radius 6 voxels in a 24^3 mask with a non-trivial index-to-world matrix.
  std::string writeBallMask(const std::string& name, std::int64_t* voxels = nullptr) const {
    Volume mask(Dims{24, 24, 24}, VoxelType::UInt8);
    glm::dmat4 m(1.0);
    m[0][0] = 0.5, m[1][1] = 2.0, m[2][2] = 1.0;
    m[3] = glm::dvec4(10.0, -4.0, 3.0, 1.0);
    mask.setIndexToWorld(m);
    std::int64_t n = 0;
    for (int k = 0; k < 24; ++k)
      for (int j = 0; j < 24; ++j)
        for (int i = 0; i < 24; ++i) {
          const double x = i - 11.5, y = j - 11.5, z = k - 11.5;
          if (x * x + y * y + z * z < 36.0) mask.setValue(i, j, k, 1), ++n;
        }
    if (voxels) *voxels = n;
    writeVolume(path(name), mask);
    return path(name);
  }

  fs::path dir_;
};

}  // namespace

TEST_F(BasisCli, BallMaskGivesAClosedMeshInWorldSpace) {
  const std::string mask = writeBallMask("ball.nii");
  const CliRun r =
      runBasis({"--paint", mask, "--cell-size", "2", "--out", path("ball.ply"), "--report", path("ball.json")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("euler characteristic: 2"), std::string::npos) << r.out;
  std::ifstream rep(path("ball.json"));
  std::stringstream json;
  json << rep.rdbuf();
  EXPECT_NE(json.str().find("\"euler_characteristic\": 2"), std::string::npos) << json.str();
  EXPECT_NE(json.str().find("\"valence_histogram\""), std::string::npos);

  // Back in index space the mesh encloses whole 2^3 cells around the ball.
  const Volume maskVol = readVolume(mask);
  const TriMesh mesh = readMesh(path("ball.ply"), maskVol.indexToWorld());
  const MeshStats s = computeMeshStats(mesh);
  EXPECT_EQ(s.borderEdges, 0u);
  EXPECT_EQ(s.nonManifoldEdges, 0u);
  EXPECT_EQ(s.eulerCharacteristic, 2);
  EXPECT_NEAR(std::fmod(s.signedVolume + 1e-3, 8.0), 0.0, 1e-2);  // cells x 2^3
  // Ball voxels span i = 6..17: cells 3..8 at C=2 cover voxels 6..17, faces at 5.5 and 17.5.
  EXPECT_NEAR(s.boundsMin.x, 5.5, 1e-3);
  EXPECT_NEAR(s.boundsMax.x, 17.5, 1e-3);
  EXPECT_NEAR(s.boundsMin.z, 5.5, 1e-3);
  // The file itself holds world coordinates: x = 10 + 0.5 i, y = -4 + 2 j.
  const MeshStats w = computeMeshStats(readMesh(path("ball.ply"), glm::dmat4(1.0)));
  EXPECT_NEAR(w.boundsMin.x, 10.0 + 0.5 * 5.5, 1e-3);
  EXPECT_NEAR(w.boundsMax.y, -4.0 + 2.0 * 17.5, 1e-3);
}

TEST_F(BasisCli, EmptyMaskIsRefusedWithOneLine) {
  Volume empty(Dims{8, 8, 8}, VoxelType::UInt8);
  writeVolume(path("empty.nii"), empty);
  const CliRun r = runBasis({"--paint", path("empty.nii"), "--cell-size", "2", "--out", path("empty.ply")});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("nothing is painted"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_FALSE(fs::exists(path("empty.ply")));
}

TEST_F(BasisCli, BadArgumentsAreRefused) {
  const std::string mask = writeBallMask("ball2.nii");
  EXPECT_NE(runBasis({"--cell-size", "2", "--out", path("x.ply")}).code, 0);  // no --paint
  // The contract makes --cell-size required for basis (the mesh resolution is a choice).
  const CliRun noCell = runBasis({"--paint", mask, "--out", path("x.ply")});
  EXPECT_EQ(noCell.code, 1);
  EXPECT_EQ(noCell.err, "surfwrap: error: missing required option --cell-size\n");
  EXPECT_NE(runBasis({"--paint", mask, "--cell-size", "2"}).code, 0);         // no --out
  const CliRun zero = runBasis({"--paint", mask, "--cell-size", "0", "--out", path("x.ply")});
  EXPECT_NE(zero.code, 0);
  EXPECT_NE(zero.err.find("--cell-size"), std::string::npos);
  const CliRun text = runBasis({"--paint", mask, "--cell-size", "two", "--out", path("x.ply")});
  EXPECT_NE(text.code, 0);
  const CliRun ext = runBasis({"--paint", mask, "--cell-size", "2", "--out", path("x.docx")});
  EXPECT_NE(ext.code, 0);
  EXPECT_NE(ext.err.find("mesh format"), std::string::npos) << ext.err;
  const CliRun missing = runBasis({"--paint", path("no-such-mask.nii"), "--cell-size", "2", "--out", path("x.ply")});
  EXPECT_NE(missing.code, 0);
  EXPECT_FALSE(missing.err.empty());
  EXPECT_FALSE(fs::exists(path("x.ply")));
}

// OpenVDB reader tests: grids written here with OpenVDB itself, read back by our reader.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <unistd.h>

#include "../../src/io/formats.h"

namespace fs = std::filesystem;
using namespace surfwrap;

namespace {

class VdbTest : public ::testing::Test {
protected:
  void SetUp() override {
    openvdb::initialize();
    dir_ = fs::temp_directory_path() /
           ("surfwrap_vdb_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  static void write(const std::string& p, const openvdb::GridPtrVec& grids) {
    openvdb::io::File f(p);
    f.write(grids);
    f.close();
  }
  fs::path dir_;
};

// Active voxels in x -3..2, y 2..6, z 5..9 (one inactive hole holding a non-background
// value), 0.5 voxel size, translated by (10, 20, 30).
openvdb::FloatGrid::Ptr makeGrid() {
  auto grid = openvdb::FloatGrid::create(-1.0f);
  grid->setName("density");
  grid->setTransform(openvdb::math::Transform::createLinearTransform(0.5));
  grid->transform().postTranslate(openvdb::Vec3d(10, 20, 30));
  auto acc = grid->getAccessor();
  for (int z = 5; z <= 9; ++z)
    for (int y = 2; y <= 6; ++y)
      for (int x = -3; x <= 2; ++x) acc.setValue(openvdb::Coord(x, y, z), float(x + 10 * y + 100 * z));
  acc.setValueOff(openvdb::Coord(0, 4, 7), 123.0f);  // inactive: must read as background
  return grid;
}

TEST_F(VdbTest, FloatGridValuesAndTransform) {
  write(path("a.vdb"), {makeGrid()});
  const Volume v = detail::readVdb(path("a.vdb"), nullptr);
  ASSERT_EQ(v.dims(), (Dims{6, 5, 5}));
  EXPECT_EQ(v.type(), VoxelType::Float32);
  EXPECT_EQ(v.format, "OpenVDB");
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 6; ++i) {
        const int x = i - 3, y = j + 2, z = k + 5;
        const double expect = (x == 0 && y == 4 && z == 7) ? -1.0 : x + 10 * y + 100 * z;
        ASSERT_EQ(v.value(i, j, k), expect) << i << " " << j << " " << k;
      }
  // Voxel (0,0,0) is VDB voxel (-3, 2, 5): world = 0.5 * (-3, 2, 5) + (10, 20, 30).
  const glm::dvec3 w0 = v.toWorld({0, 0, 0});
  EXPECT_NEAR(w0.x, 8.5, 1e-12);
  EXPECT_NEAR(w0.y, 21.0, 1e-12);
  EXPECT_NEAR(w0.z, 32.5, 1e-12);
  const glm::dvec3 w1 = v.toWorld({1, 2, 3});
  EXPECT_NEAR(w1.x - w0.x, 0.5, 1e-12);
  EXPECT_NEAR(w1.y - w0.y, 1.0, 1e-12);
  EXPECT_NEAR(w1.z - w0.z, 1.5, 1e-12);
  EXPECT_DOUBLE_EQ(v.axes()[0].first, -3);
  EXPECT_DOUBLE_EQ(v.axes()[2].first, 5);
}

TEST_F(VdbTest, RotatedTransformAndTiles) {
  auto grid = openvdb::FloatGrid::create(0.0f);
  openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
  m.preRotate(openvdb::math::Z_AXIS, M_PI / 2);  // index x -> world y
  m.preScale(openvdb::Vec3d(2.0));
  m.postTranslate(openvdb::Vec3d(1, 2, 3));
  grid->setTransform(openvdb::math::Transform::createLinearTransform(m));
  grid->fill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(15)), 7.0f, true);  // tiles (8^3 leaves)
  grid->tree().setValue(openvdb::Coord(16, 0, 0), 9.0f);
  write(path("t.vdb"), {grid});
  const Volume v = detail::readVdb(path("t.vdb"), nullptr);
  ASSERT_EQ(v.dims(), (Dims{17, 16, 16}));
  EXPECT_EQ(v.value(0, 0, 0), 7.0);
  EXPECT_EQ(v.value(15, 15, 15), 7.0);
  EXPECT_EQ(v.value(16, 0, 0), 9.0);
  EXPECT_EQ(v.value(16, 1, 0), 0.0);
  // Compare with OpenVDB's own index-to-world for a few voxels.
  for (const openvdb::Coord c : {openvdb::Coord(0, 0, 0), openvdb::Coord(3, 1, 2), openvdb::Coord(16, 0, 5)}) {
    const openvdb::Vec3d w = grid->transform().indexToWorld(c);
    const glm::dvec3 ours = v.toWorld({c.x(), c.y(), c.z()});
    EXPECT_NEAR(ours.x, w.x(), 1e-9);
    EXPECT_NEAR(ours.y, w.y(), 1e-9);
    EXPECT_NEAR(ours.z, w.z(), 1e-9);
  }
  EXPECT_NEAR(v.toWorld({1, 0, 0}).y - v.toWorld({0, 0, 0}).y, 2.0, 1e-9);  // rotated axis
}

TEST_F(VdbTest, PicksTheFirstFloatGridOrTheNamedOne) {
  auto vec = openvdb::Vec3SGrid::create();
  vec->setName("velocity");
  vec->tree().setValue(openvdb::Coord(0), openvdb::Vec3s(1, 2, 3));
  auto a = makeGrid();
  auto b = openvdb::FloatGrid::create(0.0f);
  b->setName("other");
  b->tree().setValue(openvdb::Coord(4, 4, 4), 42.0f);
  write(path("m.vdb"), {vec, a, b});
  EXPECT_EQ(detail::readVdb(path("m.vdb"), nullptr).dims(), (Dims{6, 5, 5}));
  VolumeReadOptions o;
  o.vdbGridName = "other";
  const Volume v = detail::readVdb(path("m.vdb"), o, nullptr);
  ASSERT_EQ(v.dims(), (Dims{1, 1, 1}));
  EXPECT_EQ(v.value(0), 42.0);
  o.vdbGridName = "velocity";
  EXPECT_THROW(detail::readVdb(path("m.vdb"), o, nullptr), UnsupportedError);
  o.vdbGridName = "nope";
  EXPECT_THROW(detail::readVdb(path("m.vdb"), o, nullptr), ValueError);
}

TEST_F(VdbTest, NonFloatGridsAreUnsupported) {
  auto g = openvdb::Int32Grid::create(0);
  g->setName("labels");
  g->tree().setValue(openvdb::Coord(1), 5);
  write(path("i.vdb"), {g});
  try {
    detail::readVdb(path("i.vdb"), nullptr);
    FAIL() << "no exception";
  } catch (const UnsupportedError& e) {
    EXPECT_NE(std::string(e.what()).find("'labels' (int32)"), std::string::npos) << e.what();
  }
}

TEST_F(VdbTest, EmptyGridIsRefused) {
  write(path("e.vdb"), {openvdb::FloatGrid::create(0.0f)});
  EXPECT_THROW(detail::readVdb(path("e.vdb"), nullptr), FormatError);
}

TEST_F(VdbTest, FewVoxelsInAHugeBoxAreRefused) {
  auto g = openvdb::FloatGrid::create(0.0f);
  g->tree().setValue(openvdb::Coord(0, 0, 0), 1.0f);
  g->tree().setValue(openvdb::Coord(5000, 5000, 0), 1.0f);  // 25M dense voxels for 2 active
  write(path("far.vdb"), {g});
  try {
    detail::readVdb(path("far.vdb"), nullptr);
    FAIL() << "no exception";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("2 active voxels"), std::string::npos) << e.what();
  }
}

TEST_F(VdbTest, CorruptTruncatedAndMissingFiles) {
  {
    std::ofstream f(path("junk.vdb"), std::ios::binary);
    f << "this is not an OpenVDB file at all, just some text";
  }
  EXPECT_THROW(detail::readVdb(path("junk.vdb"), nullptr), FormatError);
  write(path("a.vdb"), {makeGrid()});
  fs::copy_file(path("a.vdb"), path("cut.vdb"));
  fs::resize_file(path("cut.vdb"), fs::file_size(path("a.vdb")) / 2);
  EXPECT_THROW(detail::readVdb(path("cut.vdb"), nullptr), FormatError);
  EXPECT_THROW(detail::readVdb(path("missing.vdb"), nullptr), IoError);
}

}  // namespace

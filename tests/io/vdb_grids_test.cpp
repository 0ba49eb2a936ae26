// listVdbGrids (src/io/vdb_grids.cpp): the grids of an OpenVDB file from their metadata,
// for choosing one (the window asks when a file holds several float grids), with typed
// errors for corrupt, truncated and missing files.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include "surfwrap/core/error.h"
#include "surfwrap/io/volume_io.h"
#include "temp_dirs.h"
#include "vdb_grids_fixture.h"

namespace fs = std::filesystem;
using namespace surfwrap;

namespace {

fs::path dirFor(const char* name) { return testdirs::fresh("surfwrap_vdbgrids_", name); }

}  // namespace

TEST(VdbGrids, ListsEveryGridAndMarksTheFloatOnesReadable) {
  const fs::path dir = dirFor("list");
  const std::string path = (dir / "three.vdb").string();
  testfixtures::writeMixedVdbGrids(path);
  const auto grids = listVdbGrids(path);
  ASSERT_EQ(grids.size(), 3u);
  EXPECT_EQ(grids[0].name, "density");
  EXPECT_EQ(grids[0].valueType, "float");
  EXPECT_TRUE(grids[0].readable);
  EXPECT_EQ(grids[1].name, "flags");
  EXPECT_EQ(grids[1].valueType, "int32");
  EXPECT_FALSE(grids[1].readable);
  EXPECT_EQ(grids[2].name, "temperature");
  EXPECT_EQ(grids[2].valueType, "double");
  EXPECT_TRUE(grids[2].readable);
  int readable = 0;
  for (const auto& g : grids) readable += g.readable;
  EXPECT_EQ(readable, 2);
  // The statistics OpenVDB writes: active voxel counts and index boxes.
  EXPECT_EQ(grids[0].activeVoxels, 3);
  EXPECT_EQ(grids[0].bboxMin, (std::array<int, 3>{0, 1, 2}));
  EXPECT_EQ(grids[0].bboxMax, (std::array<int, 3>{2, 1, 2}));
  EXPECT_EQ(grids[2].activeVoxels, 8);
  EXPECT_EQ(grids[2].bboxMin, (std::array<int, 3>{4, 4, 4}));
  EXPECT_EQ(grids[2].bboxMax, (std::array<int, 3>{5, 5, 5}));

  // The listed name reads that grid (the second float grid, not the reader's default).
  VolumeReadOptions o;
  o.vdbGridName = grids[2].name;
  const Volume v = readVolume(path, o);
  EXPECT_EQ(v.nx(), 2);
  EXPECT_DOUBLE_EQ(v.value(1, 0, 0), 25.0);
  EXPECT_EQ(readVolume(path).nx(), 3);  // default: the first float grid, "density"
}

TEST(VdbGrids, CorruptTruncatedAndMissingFilesGiveTypedErrors) {
  const fs::path dir = dirFor("corrupt");
  const std::string good = (dir / "three.vdb").string();
  testfixtures::writeMixedVdbGrids(good);
  {
    std::ofstream f(dir / "junk.vdb", std::ios::binary);
    f << "this is not an OpenVDB file at all, just some text";
  }
  EXPECT_THROW(listVdbGrids((dir / "junk.vdb").string()), FormatError);
  fs::copy_file(good, dir / "cut.vdb");
  fs::resize_file(dir / "cut.vdb", fs::file_size(good) / 2);
  EXPECT_THROW(listVdbGrids((dir / "cut.vdb").string()), FormatError);
  // A metadata name claiming 1 GB: refused by the structure walk before OpenVDB allocates.
  std::string bytes;
  {
    std::ifstream f(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(f), {});
  }
  const std::size_t at = bytes.find("file_bbox_max");
  ASSERT_NE(at, std::string::npos);
  const std::uint32_t huge = 1u << 30;
  std::memcpy(bytes.data() + at - 4, &huge, 4);
  std::ofstream(dir / "bad.vdb", std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
  try {
    listVdbGrids((dir / "bad.vdb").string());
    ADD_FAILURE() << "no error for a corrupt metadata length";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.vdb"), std::string::npos) << e.what();
  }
  EXPECT_THROW(listVdbGrids((dir / "missing.vdb").string()), IoError);
  EXPECT_THROW(listVdbGrids(dir.string()), IoError);  // a folder
}

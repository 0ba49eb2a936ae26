// OpenVDB reader tests: grids written here with OpenVDB itself, read back by our reader.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <malloc.h>
#include <unistd.h>

#include "file_text.h"
#include "../../src/io/formats.h"
#include "io_test_util.h"
#include "../../src/io/vdb_check.h"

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

namespace {

using testfiles::readAll;
void writeAll(const std::string& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
}
// Offset of the 32-bit length in front of the metadata name `name` (grid metadata).
std::size_t lengthBefore(const std::string& bytes, const std::string& name) {
  const std::size_t at = bytes.find(name);
  EXPECT_NE(at, std::string::npos) << name;
  return at - 4;
}
std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const FormatError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a FormatError: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no exception";
  return {};
}

// Random corruption rounds of one file (deterministic seed): each round flips 1..maxFlips
// bytes in [flipFrom, flipTo) of the good file, and every truncateEvery-th round also cuts
// it to a random length in [cutFrom, its size).
struct Corruption {
  unsigned seed;
  int rounds;
  std::size_t flipFrom, flipTo;
  int maxFlips;
  int truncateEvery;
  std::size_t cutFrom;
};

// Every corrupted copy (written to `scratch`, read with optionsFor(round), default options
// if none) is a volume or a typed Error, never a foreign exception; some are errors, and
// no round makes a huge allocation.
void expectVolumesOrTypedErrors(const std::string& good, const std::string& scratch, const Corruption& c,
                                const std::function<VolumeReadOptions(int round)>& optionsFor = {}) {
  std::mt19937 rng(c.seed);
  int errors = 0, reads = 0;
  const std::uint64_t before = iotest::rssAnonBytes();
  for (int round = 0; round < c.rounds; ++round) {
    std::string b = good;
    for (int n = 0, flips = 1 + int(rng() % c.maxFlips); n < flips; ++n)
      b[c.flipFrom + rng() % (c.flipTo - c.flipFrom)] = char(rng() & 0xff);
    if (round % c.truncateEvery == 0) b.resize(c.cutFrom + rng() % (b.size() - c.cutFrom));
    writeAll(scratch, b);
    try {
      const Volume v = detail::readVdb(scratch, optionsFor ? optionsFor(round) : VolumeReadOptions{}, nullptr);
      EXPECT_GT(v.voxelCount(), 0);
      ++reads;
    } catch (const Error&) {
      ++errors;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "round " << round << ": untyped " << e.what();
    }
  }
  EXPECT_GT(errors, 0);
  EXPECT_EQ(errors + reads, c.rounds);
  EXPECT_LT(iotest::rssAnonBytes(), before + (256ull << 20));
}

}  // namespace

// Fuzz finding 10: a corrupt 32-bit metadata length made OpenVDB allocate ~1.1 GB for a
// 5.5 KB file before noticing it is short. The reader's structure walk refuses it first.
TEST_F(VdbTest, CorruptLengthsAreRefusedBeforeOpenVdbAllocates) {
  const std::string artifact = std::string(SURFWRAP_TEST_DATA_DIR) + "/../fuzz/fuzz_vdb_oom_8a7af848.vdb";
  const std::uint64_t before = iotest::rssAnonBytes();
  const std::string msg = errorOf([&] { detail::readVdb(artifact, nullptr); });
  EXPECT_NE(msg.find("corrupt file"), std::string::npos) << msg;
  EXPECT_LT(iotest::rssAnonBytes(), before + (64ull << 20)) << "OpenVDB allocated the corrupt length";

  write(path("a.vdb"), {makeGrid()});
  const std::string good = readAll(path("a.vdb"));
  detail::checkVdbStructure(path("a.vdb"));  // a valid file passes the walk
  const auto patch32 = [&](std::size_t at, std::uint32_t v) {
    std::string b = good;
    std::memcpy(b.data() + at, &v, 4);
    writeAll(path("bad.vdb"), b);
    return errorOf([&] { detail::readVdb(path("bad.vdb"), nullptr); });
  };
  // The artifact's case: a metadata name claiming 0x4220000d bytes.
  std::string m = patch32(lengthBefore(good, "file_bbox_max"), 0x4220000du);
  EXPECT_NE(m.find("metadata name of 1109393421 bytes"), std::string::npos) << m;
  // A metadata value size beyond the grid's data.
  const std::size_t type = lengthBefore(good, "file_voxel_count") + 4 + std::strlen("file_voxel_count");
  m = patch32(type + 4 + std::strlen("int64"), 0x7fffffffu);
  EXPECT_NE(m.find("entry 'file_voxel_count'"), std::string::npos) << m;
  // The transform's map type name claiming 1 GB (OpenVDB spent minutes building it).
  m = patch32(lengthBefore(good, "UniformScaleTranslateMap"), 1u << 30);
  EXPECT_NE(m.find("transform type of 1073741824 bytes"), std::string::npos) << m;
  // Delayed-load metadata claiming 0x72000004 leaves (found by the random test below:
  // OpenVDB resized a vector to that count, 17 GB, for a 20 KB file).
  m = patch32(good.find("__delayedload") + std::strlen("__delayedload") + 4, 0x72000004u);
  EXPECT_NE(m.find("claims 1912602628 leaf nodes"), std::string::npos) << m;
  // A vec3i renamed vec4i (fuzz_vdb timeout-0ae0941d): OpenVDB reads 16 bytes where 12 are
  // stored, every later length shifts, and it spent 40 s building a huge string.
  {
    std::string t = good;
    const std::size_t at = t.find("vec3i");
    t[at + 3] = '4';
    writeAll(path("bad.vdb"), t);
    m = errorOf([&] { detail::readVdb(path("bad.vdb"), nullptr); });
    EXPECT_NE(m.find("of type vec4i holds 12 bytes, not 16"), std::string::npos) << m;
  }
  // A grid whose end lies beyond the file (the artifact's descriptor too).
  const std::size_t gridName = good.find("density");
  const std::size_t endPos = gridName + std::strlen("density") + 4 + std::strlen("Tree_float_5_4_3") + 4 + 16;
  std::string b = good;
  const std::int64_t far = std::int64_t(good.size()) + 1000;
  std::memcpy(b.data() + endPos, &far, 8);
  writeAll(path("bad.vdb"), b);
  m = errorOf([&] { detail::readVdb(path("bad.vdb"), nullptr); });
  EXPECT_NE(m.find("truncated"), std::string::npos) << m;
  // Root tile count 2^31 (fuzz_vdb timeout-5c046d38 corrupted the topology: OpenVDB loops
  // over the count reading nothing): refused from the bytes the topology can hold.
  {
    const std::size_t map = good.find("UniformScaleTranslateMap") + 24;
    const std::size_t tiles = map + 144 + 4 + 4;  // map, buffer count, float background
    m = patch32(tiles, 0x80000000u);
    EXPECT_NE(m.find("claims 2147483648 root tiles"), std::string::npos) << m;
  }
  // No grid offsets (fuzz_vdb oom-b262795d: the grid follows its descriptor, so OpenVDB
  // read the corrupt metadata from there): the walk checks that layout too.
  {
    std::string t = good;
    t[20] = 0;  // hasGridOffsets
    const std::size_t name = t.find("file_bbox_max") - 4;
    const std::uint32_t huge = 0xae000000u;
    std::memcpy(t.data() + name, &huge, 4);
    writeAll(path("bad.vdb"), t);
    m = errorOf([&] { detail::readVdb(path("bad.vdb"), nullptr); });
    EXPECT_NE(m.find("corrupt file"), std::string::npos) << m;
  }
  // File version 0 (fuzz_vdb oom-03a4ed8d: OpenVDB read it as an old layout into a 4 GB
  // string): versions before 220 are refused.
  b = good;
  std::memset(b.data() + 8, 0, 4);
  writeAll(path("bad.vdb"), b);
  EXPECT_THROW(detail::readVdb(path("bad.vdb"), nullptr), UnsupportedError);
  // Version 0xf60000e0 (fuzz_vdb timeout-b958dc8f: OpenVDB 10 reads newer versions on,
  // into an 84 MB grid type name): refused too.
  b = good;
  const std::uint32_t newer = 0xf60000e0u;
  std::memcpy(b.data() + 8, &newer, 4);
  writeAll(path("bad.vdb"), b);
  EXPECT_THROW(detail::readVdb(path("bad.vdb"), nullptr), UnsupportedError);
  // Truncated inside the header.
  writeAll(path("bad.vdb"), good.substr(0, 40));
  errorOf([&] { detail::readVdb(path("bad.vdb"), nullptr); });
}

// Grid statistics claiming a tree bigger than memory: refused before the tree is read,
// with the numbers.
TEST_F(VdbTest, TreeBiggerThanMemoryIsRefusedUpFront) {
  write(path("a.vdb"), {makeGrid()});
  std::string b = readAll(path("a.vdb"));
  const std::size_t at = b.find("file_mem_bytes");
  ASSERT_NE(at, std::string::npos);
  const std::size_t value = at + std::strlen("file_mem_bytes") + 4 + std::strlen("int64") + 4;
  const std::int64_t huge = std::int64_t(1) << 50;
  std::memcpy(b.data() + value, &huge, 8);
  writeAll(path("big.vdb"), b);
  try {
    detail::readVdb(path("big.vdb"), nullptr);
    FAIL() << "no exception";
  } catch (const ResourceError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("1.05e+06 GiB for OpenVDB's tree"), std::string::npos) << msg;
    EXPECT_NE(msg.find("of memory is available"), std::string::npos) << msg;
  }
}

// A dense box above the cache threshold is made dense slab by slab into the native cache
// and mapped: identical to the in-memory copy (values, inactive hole, tiles, transform),
// and the second load maps the same file.
TEST_F(VdbTest, DenseCopyThroughTheCacheIsIdentical) {
  auto grid = makeGrid();
  grid->fill(openvdb::CoordBBox(openvdb::Coord(8, 0, 0), openvdb::Coord(23, 15, 31)), 7.0f, true);  // tiles
  write(path("c.vdb"), {grid});
  VolumeReadOptions memory;
  memory.volumeCacheMinBytes = UINT64_MAX;
  const Volume inMemory = detail::readVdb(path("c.vdb"), memory, nullptr);
  ASSERT_EQ(inMemory.dims(), (Dims{27, 16, 32}));
  EXPECT_EQ(inMemory.value(3, 2, 2), -1.0);  // the inactive hole (0, 4, 7) reads as background
  EXPECT_EQ(inMemory.value(11 + 3, 0, 0), 7.0);
  // The delay-loaded read against the grid itself: active values, background elsewhere.
  for (int k = 0; k < 32; ++k)
    for (int j = 0; j < 16; ++j)
      for (int i = 0; i < 27; ++i) {
        const openvdb::Coord c(i - 3, j, k);
        const float expect = grid->tree().isValueOn(c) ? grid->tree().getValue(c) : grid->background();
        ASSERT_EQ(inMemory.value(i, j, k), expect) << i << " " << j << " " << k;
      }
  for (const std::uint64_t slab : {std::uint64_t(1), std::uint64_t(27 * 16 * 4 * 3), std::uint64_t(1) << 30}) {
    SCOPED_TRACE(slab);
    VolumeReadOptions o;
    o.volumeCacheMinBytes = 0;
    o.volumeCacheSlabBytes = slab;
    o.volumeCacheDir = path("cache" + std::to_string(slab));
    for (int load = 0; load < 2; ++load) {
      const Volume v = detail::readVdb(path("c.vdb"), o, nullptr);
      ASSERT_EQ(v.dims(), inMemory.dims());
      ASSERT_EQ(0, std::memcmp(v.bytes(), inMemory.bytes(), v.byteCount()));
      EXPECT_EQ(v.indexToWorld(), inMemory.indexToWorld());
      for (int a = 0; a < 3; ++a) EXPECT_EQ(v.axes()[a].first, inMemory.axes()[a].first);
      EXPECT_EQ(v.format, "OpenVDB");
      EXPECT_EQ(v.sourcePath, path("c.vdb"));
    }
    EXPECT_EQ(std::distance(fs::directory_iterator(o.volumeCacheDir), fs::directory_iterator()), 1);
  }
}

// Random corruption of the part the structure walk covers (header, metadata, descriptor,
// transform name): a typed error or a volume, never a foreign exception or a huge
// allocation (deterministic seed).
TEST_F(VdbTest, RandomHeaderCorruptionsGiveTypedErrors) {
  write(path("a.vdb"), {makeGrid()});
  const std::string good = readAll(path("a.vdb"));
  const std::size_t walked = good.find("UniformScaleTranslateMap") + 24;
  ASSERT_LT(walked, good.size());
  // 200 rounds of 1-4 flipped bytes in the walked part, every 10th cut anywhere.
  expectVolumesOrTypedErrors(good, path("r.vdb"), {8, 200, 0, walked, 4, 10, 0});
}

// One round of the test above under ASan: a corrupt byte made a leaf's stored compressed
// size 13.7 MB. OpenVDB seeks by these sizes while reading the topology, so the next leaf's
// file position pointed into the wrong bytes, and loading it made bloscFromStream ask new[]
// for 140 TB (std::bad_alloc in a normal build, an abort under ASan). Refused now with a
// FormatError naming the field: a size no leaf can have by the structure walk, a plausible
// wrong size (the misplaced leaf) and a corrupt chunk count in the leaf itself by the check
// before each leaf is loaded.
TEST_F(VdbTest, CorruptLeafSizesAreRefusedBeforeOpenVdbAllocates) {
  write(path("a.vdb"), {makeGrid()});
  const std::string good = readAll(path("a.vdb"));
  // Delayed-load metadata: leaf count, mask buffer size (0 = raw), a mask byte per leaf,
  // sizes buffer size (0 = raw), then each leaf's compressed size (int64).
  const std::size_t meta = good.find("__delayedload") + std::strlen("__delayedload") + 4;
  std::uint32_t leaves = 0, maskBytes = 1, sizeBytes = 1;
  std::memcpy(&leaves, good.data() + meta, 4);
  std::memcpy(&maskBytes, good.data() + meta + 4, 4);
  ASSERT_EQ(leaves, 4u);
  ASSERT_EQ(maskBytes, 0u);
  std::memcpy(&sizeBytes, good.data() + meta + 8 + leaves, 4);
  ASSERT_EQ(sizeBytes, 0u);
  const std::size_t sizes = meta + 12 + leaves;
  std::int64_t size0 = 0, size1 = 0;
  std::memcpy(&size0, good.data() + sizes, 8);
  std::memcpy(&size1, good.data() + sizes + 8, 8);
  ASSERT_GT(size1, 24);
  ASSERT_LT(size1, 8 + 512 * 4 + 16);
  const auto readBad = [&](const std::string& b) {
    writeAll(path("bad.vdb"), b);
    return errorOf([&] { detail::readVdb(path("bad.vdb"), nullptr); });
  };

  // The round's corruption: byte 2 of leaf 1's size.
  std::string b = good;
  b[sizes + 8 + 2] = char(0xd1);
  std::int64_t huge = 0;
  std::memcpy(&huge, b.data() + sizes + 8, 8);
  std::string m = readBad(b);
  EXPECT_NE(m.find("the compressed size of leaf 1 is " + std::to_string(huge) + " bytes"), std::string::npos) << m;
  EXPECT_NE(m.find("at most 2072 bytes"), std::string::npos) << m;

  // A plausible but wrong size: leaf 2 is then read 16 bytes late.
  b = good;
  const std::int64_t wrong = size1 + 16;
  std::memcpy(b.data() + sizes + 8, &wrong, 8);
  m = readBad(b);
  EXPECT_NE(m.find("corrupt file: the leaf values at byte"), std::string::npos) << m;

  // Leaf 0's chunk in the file: its int64 byte count (the stored size less those 8 bytes),
  // then a blosc header whose compressed size (at +12) is that count again.
  const std::int64_t chunk0 = size0 - 8;
  std::size_t chunk = good.find("UniformScaleTranslateMap");
  for (;;) {
    chunk = good.find(std::string(reinterpret_cast<const char*>(&chunk0), 8), chunk + 1);
    ASSERT_NE(chunk, std::string::npos) << "leaf 0's chunk not found";
    std::uint32_t cbytes = 0;
    std::memcpy(&cbytes, good.data() + chunk + 8 + 12, 4);
    if (chunk + 24 <= good.size() && good[chunk + 8] == 2 && std::int64_t(cbytes) == chunk0) break;
  }
  const auto patchCount = [&](std::int64_t v) {
    std::string t = good;
    std::memcpy(t.data() + chunk, &v, 8);
    return readBad(t);
  };
  m = patchCount(std::int64_t(1) << 46);  // OpenVDB: new char[64 TB]
  EXPECT_NE(m.find("claim a 70368744177664-byte compressed chunk"), std::string::npos) << m;
  m = patchCount(-(std::int64_t(1) << 40));  // "uncompressed": OpenVDB reads 1 TB into a leaf
  EXPECT_NE(m.find("claim 1099511627776 uncompressed bytes"), std::string::npos) << m;
  m = patchCount(INT64_MIN);
  EXPECT_NE(m.find("uncompressed bytes"), std::string::npos) << m;
  // A blosc header claiming more compressed bytes than the chunk holds (blosc_decompress
  // would read past OpenVDB's buffer).
  b = good;
  const std::uint32_t cbytes = std::uint32_t(chunk0 + 100);
  std::memcpy(b.data() + chunk + 8 + 12, &cbytes, 4);
  m = readBad(b);
  EXPECT_NE(m.find("hold a blosc chunk of " + std::to_string(cbytes) + " bytes"), std::string::npos) << m;
  // The unmodified file still reads.
  EXPECT_EQ(detail::readVdb(path("a.vdb"), nullptr).dims(), (Dims{6, 5, 5}));
}

// A double grid (8-byte background in the topology the structure walk reads past) and
// the other linear maps the walk knows pass it and read correctly.
TEST_F(VdbTest, DoubleGridAndOtherMapsPassTheStructureWalk) {
  auto d = openvdb::DoubleGrid::create(-2.0);
  d->setName("d");
  d->tree().setValue(openvdb::Coord(1, 2, 3), 0.25);
  d->tree().setValue(openvdb::Coord(2, 2, 3), 0.5);
  d->setTransform(openvdb::math::Transform::createLinearTransform(openvdb::math::Mat4d(
      2.0, 0.5, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 10.0, 20.0, 30.0, 1.0)));  // AffineMap
  auto f = openvdb::FloatGrid::create(0.0f);
  f->setName("f");
  f->tree().setValue(openvdb::Coord(0), 1.0f);
  f->setTransform(openvdb::math::Transform::createLinearTransform(1.0));  // UniformScaleMap
  write(path("d.vdb"), {d, f});
  detail::checkVdbStructure(path("d.vdb"));
  const Volume v = detail::readVdb(path("d.vdb"), nullptr);
  ASSERT_EQ(v.dims(), (Dims{2, 1, 1}));
  EXPECT_EQ(v.value(0), 0.25);
  EXPECT_EQ(v.value(1), 0.5);
  VolumeReadOptions o;
  o.vdbGridName = "f";
  EXPECT_EQ(detail::readVdb(path("d.vdb"), o, nullptr).value(0), 1.0);
}

// Issue 8 item 4: a VDB bigger than memory opens delay-loaded. A 512 x 512 x 320 box
// (320 MiB dense) with 81920 constant-valued leaves (160 MiB of leaf values in memory,
// 19 MB on disk) converts into the cache with heap growth far below tree + dense: only
// the topology and one 13 MiB slab are resident (peak sampled every 2 ms). With
// OPENVDB_DISABLE_DELAYED_LOAD=1 (the old whole-tree read) the growth is ~200 MB.
TEST_F(VdbTest, BigSparseGridOpensDelayLoadedWithBoundedHeap) {
  const auto valueAt = [](int lx, int ly, int lz) { return float(lx + 64 * ly + 4096 * lz); };
  std::uint64_t treeBytes = 0, delayedTreeBytes = 0;
  {
    auto grid = openvdb::FloatGrid::create(-1.0f);
    grid->setName("big");
    for (int lz = 0; lz < 40; ++lz)
      for (int ly = 0; ly < 64; ++ly)
        for (int lx = 0; lx < 64; ++lx)
          if ((lx + ly + lz) % 2 == 0) {
            auto* leaf = grid->tree().touchLeaf(openvdb::Coord(8 * lx, 8 * ly, 8 * lz));
            leaf->fill(valueAt(lx, ly, lz), true);
            leaf->setValueOnly(openvdb::Coord(8 * lx + 1, 8 * ly + 2, 8 * lz + 3), -valueAt(lx, ly, lz));
          }
    ASSERT_EQ(grid->tree().leafCount(), 81920u);
    treeBytes = grid->memUsage();
    write(path("big.vdb"), {grid});
  }
  ::malloc_trim(0);  // the fixture's tree goes back to the system before the baseline
  const std::uint64_t fileBytes = fs::file_size(path("big.vdb"));
  EXPECT_LT(fileBytes, 32ull << 20);

  // Debian's OpenVDB 10 is built with delayed loading: leaves stay on disk until touched.
  {
    openvdb::io::File f(path("big.vdb"));
    f.setCopyMaxBytes(0);
    f.open(true);
    const auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(f.readGrid("big"));
    EXPECT_TRUE(g->tree().cbeginLeaf()->buffer().isOutOfCore());
    delayedTreeBytes = g->memUsage();
    EXPECT_LT(delayedTreeBytes, treeBytes / 8);
  }
  ::malloc_trim(0);

  VolumeReadOptions o;
  o.volumeCacheDir = path("cache");
  // 13 planes per pass: passes end inside leaves, which stay loaded for the next pass. The
  // default threshold (128 MiB) sends the 320 MiB to the cache.
  o.volumeCacheSlabBytes = 13ull << 20;
  const std::uint64_t before = iotest::rssAnonBytes();
  std::atomic<bool> done{false};
  std::atomic<std::uint64_t> peak{before};
  std::thread sampler([&] {
    while (!done) {
      peak = std::max<std::uint64_t>(peak, iotest::rssAnonBytes());
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  const auto t0 = std::chrono::steady_clock::now();
  Volume v;
  try {
    v = detail::readVdb(path("big.vdb"), o, nullptr);
  } catch (...) {
    done = true;
    sampler.join();
    throw;
  }
  done = true;
  sampler.join();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::uint64_t growth = std::max(peak.load(), iotest::rssAnonBytes()) - before;
  const std::uint64_t denseBytes = 512ull * 512 * 320 * 4;
  std::printf("[ measured ] big VDB: file %.1f MB, tree %.1f MB (%.1f MB delay-loaded), dense %.1f MB, "
              "peak heap growth %.1f MB, %.2f s\n",
              fileBytes / 1e6, treeBytes / 1e6, delayedTreeBytes / 1e6, denseBytes / 1e6, growth / 1e6, seconds);
  ASSERT_EQ(v.dims(), (Dims{512, 512, 320}));
  EXPECT_GT(treeBytes, 160ull << 20);
#if defined(__SANITIZE_ADDRESS__)
  // ASan keeps freed blocks in its quarantine (256 MB): the values of every leaf already
  // converted and released (81920 x 2 KB) may still count. Still far below tree + dense.
  const std::uint64_t allowed = (80ull << 20) + 81920ull * 512 * 4;
#else
  const std::uint64_t allowed = 80ull << 20;
#endif
  EXPECT_LT(growth, allowed) << "tree " << treeBytes << " + dense " << denseBytes;
  EXPECT_EQ(std::distance(fs::directory_iterator(o.volumeCacheDir), fs::directory_iterator()), 1);

  // Every voxel: the leaf's value, the one varied voxel, background between leaves.
  const float* d = v.data<float>();
  std::int64_t bad = 0;
  for (int z = 0; z < 320; ++z)
    for (int y = 0; y < 512; ++y)
      for (int x = 0; x < 512; ++x) {
        const int lx = x / 8, ly = y / 8, lz = z / 8;
        float expect = -1.0f;
        if ((lx + ly + lz) % 2 == 0)
          expect = (x % 8 == 1 && y % 8 == 2 && z % 8 == 3) ? -valueAt(lx, ly, lz) : valueAt(lx, ly, lz);
        bad += d[x + 512 * (y + 512 * std::int64_t(z))] != expect;
      }
  EXPECT_EQ(bad, 0);
  // The second load maps the cache.
  const Volume again = detail::readVdb(path("big.vdb"), o, nullptr);
  EXPECT_EQ(0, std::memcmp(again.bytes(), v.bytes(), 4096));
}

// Leaf values are read only when densified (delayed loading): corrupt leaf data must still
// give a typed error or a volume, through memory and through the cache (OpenVDB's
// LeafBuffer::doLoad left a half-loaded buffer that crashed the tree's destructor).
TEST_F(VdbTest, CorruptLeafDataGivesTypedErrors) {
  auto grid = openvdb::FloatGrid::create(0.0f);
  std::mt19937 values(3);
  for (int z = 0; z < 24; ++z)
    for (int y = 0; y < 24; ++y)
      for (int x = 0; x < 24; ++x)
        if ((x * 7 + y * 3 + z) % 5 != 0) grid->tree().setValue(openvdb::Coord(x, y, z), float(values() % 1000));
  write(path("l.vdb"), {grid});
  const std::string good = readAll(path("l.vdb"));
  // The leaf buffers fill the second half of the file (27 leaves of ~2 KB after ~10 KB of
  // topology). The topology below the root is not corrupted here: OpenVDB 10's
  // bloscFromStream trusts the chunk sizes of internal-node values and overruns its buffer
  // (robustness.md), with or without delayed loading.
  const std::size_t leavesStart = good.size() / 2;
  ASSERT_GT(good.size(), 40000u);
  // 120 rounds of 1-6 flipped bytes in the leaf half, every 8th cut inside it.
  expectVolumesOrTypedErrors(good, path("r.vdb"), {11, 120, leavesStart, good.size(), 6, 8, leavesStart}, [&](int round) {
    VolumeReadOptions o;
    if (round % 2) {  // through the cache, 5 planes per pass
      o.volumeCacheMinBytes = 0;
      o.volumeCacheSlabBytes = 24 * 24 * 4 * 5;
      o.volumeCacheDir = path("cache");
    }
    return o;
  });
}

// SEG-Y reader tests on files written at test time by python3-segyio
// (tests/data/make_segy.py documents the survey: values, numbering, CDP X/Y).
#include <sys/resource.h>

#include <algorithm>
#include <bit>
#include <csignal>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

#include "io_test_util.h"

#include "../../src/io/formats.h"
#include "../../src/io/volume_cache.h"

namespace fs = std::filesystem;
using namespace surfwrap;

namespace {

constexpr const char* kPython = "/usr/bin/python3";  // Debian's, where python3-segyio lives
constexpr int kNs = 50;

double expectedValue(int il, int xl, int k) { return il * 100 + xl + 0.5 * k; }
int expectedInt(int il, int xl, int k) { return il + xl - 100 + k; }

void patchBytes(const std::string& path, std::uint64_t offset, const std::string& bytes) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  ASSERT_TRUE(f) << path;
  f.seekp(std::streamoff(offset));
  f.write(bytes.data(), std::streamsize(bytes.size()));
}
std::string be16(int v) { return {char((v >> 8) & 0xff), char(v & 0xff)}; }
std::string be32(std::int64_t v) {
  return {char((v >> 24) & 0xff), char((v >> 16) & 0xff), char((v >> 8) & 0xff), char(v & 0xff)};
}
// Byte offset of a 1-based trace header byte of trace t (IEEE/IBM float fixtures).
std::uint64_t traceHeaderOffset(int t, int byte) { return 3600 + std::uint64_t(t) * (240 + 4 * kNs) + byte - 1; }

class SegyTest : public ::testing::Test {
protected:
  void SetUp() override {
    if (!fs::exists(kPython)) GTEST_SKIP() << "no " << kPython << " (needed to write SEG-Y fixtures)";
    if (std::system((std::string(kPython) + " -c 'import segyio, numpy' 2>/dev/null").c_str()) != 0)
      GTEST_SKIP() << "python3-segyio is not installed (apt-get install python3-segyio)";
    dir_ = fs::temp_directory_path() /
           ("surfwrap_segy_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    if (!dir_.empty()) fs::remove_all(dir_, ec);
  }
  std::string make(const std::string& kase) {
    const std::string out = (dir_ / (kase + ".sgy")).string();
    const std::string cmd = std::string(kPython) + " " + SURFWRAP_TEST_DATA_DIR + "/make_segy.py " + out + " " + kase;
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    return out;
  }
  static Volume read(const std::string& path, const VolumeReadOptions& o = {}) {
    return detail::readSegy(path, o, nullptr);
  }
  // Checks dims, numbering, mask, values and world coordinates of the common survey.
  static void checkSurvey(const Volume& v, bool withGap) {
    ASSERT_EQ(v.dims(), (Dims{4, 5, kNs}));
    EXPECT_EQ(v.format, "SEG-Y");
    EXPECT_TRUE(v.isSeismic);
    EXPECT_EQ(v.axes()[0].name, "Inline");
    EXPECT_DOUBLE_EQ(v.axes()[0].first, 10);
    EXPECT_DOUBLE_EQ(v.axes()[0].step, 2);
    EXPECT_EQ(v.axes()[1].name, "Crossline");
    EXPECT_DOUBLE_EQ(v.axes()[1].first, 100);
    EXPECT_DOUBLE_EQ(v.axes()[1].step, 1);
    EXPECT_EQ(v.axes()[2].name, "Time");
    EXPECT_EQ(v.axes()[2].unit, "ms");
    EXPECT_DOUBLE_EQ(v.axes()[2].first, 200);
    EXPECT_DOUBLE_EQ(v.axes()[2].step, 4);
    if (withGap) {
      ASSERT_EQ(v.columnMask().size(), 20u);
    }
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 5; ++j) {
        const int il = 10 + 2 * i, xl = 100 + j;
        const bool gap = withGap && il == 12 && xl == 102;
        EXPECT_EQ(v.columnValid(i, j), !gap) << il << "/" << xl;
        for (int k = 0; k < kNs; k += 7) {
          if (v.type() == VoxelType::Float32)
            ASSERT_EQ(v.value(i, j, k), gap ? 0.0 : expectedValue(il, xl, k)) << il << "/" << xl << "/" << k;
          else
            ASSERT_EQ(v.value(i, j, k), gap ? 0.0 : expectedInt(il, xl, k)) << il << "/" << xl << "/" << k;
        }
      }
    // World from CDP X/Y with scalar -100 (fitted over live traces, so exact here).
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 5; ++j) {
        const glm::dvec3 w = v.toWorld({i, j, 0});
        EXPECT_NEAR(w.x, 431000.25 + 30 * i + 10 * j, 1e-6);
        EXPECT_NEAR(w.y, 6478000.5 - 20 * i + 40 * j, 1e-6);
        EXPECT_NEAR(w.z, 200.0, 1e-9);
      }
    EXPECT_NEAR(v.toWorld({0, 0, 10}).z, 240.0, 1e-9);  // 4 ms per sample, downward
  }

  fs::path dir_;
};

TEST_F(SegyTest, MissingTraceIsMaskedAndOthersAreRight) {
  const Volume v = read(make("gap"));
  checkSurvey(v, true);
  EXPECT_EQ(v.type(), VoxelType::Float32);
}

TEST_F(SegyTest, SmallStagingBatchesGiveTheSameVolume) {
  VolumeReadOptions o;
  o.segyStagingBytes = 5 * kNs * sizeof(float) + 7;  // 5 traces per batch: 4 batches
  checkSurvey(read(make("shuffled"), o), false);
  o.segyStagingBytes = 1;  // one trace at a time
  checkSurvey(read(make("gap"), o), true);
}

TEST_F(SegyTest, IbmAndIeeeGiveTheSameVolume) {
  const Volume ibm = read(make("gap")), ieee = read(make("ieee"));
  checkSurvey(ieee, true);
  ASSERT_EQ(ibm.dims(), ieee.dims());
  for (std::int64_t n = 0; n < ibm.voxelCount(); ++n) ASSERT_EQ(ibm.value(n), ieee.value(n)) << n;
}

TEST_F(SegyTest, LittleEndianFile) { checkSurvey(read(make("lsb")), true); }

TEST_F(SegyTest, ShuffledTraceOrderIsSortedByHeaders) {
  const Volume v = read(make("shuffled"));
  checkSurvey(v, false);
  EXPECT_TRUE(v.columnMask().empty());  // complete survey: no mask needed
}

TEST_F(SegyTest, CustomInlineCrosslineBytes) {
  const std::string path = make("custom");
  // Bytes 189/193 are all zero: every trace lands in one bin, which must be refused.
  const std::string msg = iotest::errorOf<FormatError>([&] { read(path); });
  EXPECT_NE(msg.find("both have inline 0, crossline 0"), std::string::npos) << msg;
  VolumeReadOptions o;
  o.inlineByte = 9;
  o.crosslineByte = 21;
  checkSurvey(read(path, o), false);
}

TEST_F(SegyTest, ByteThatIsNotAFieldStartIsRefused) {
  const std::string path = make("ieee");
  VolumeReadOptions o;
  o.inlineByte = 190;
  const std::string msg = iotest::errorOf<ValueError>([&] { read(path, o); });
  EXPECT_NE(msg.find("190"), std::string::npos) << msg;
  o.inlineByte = 300;
  iotest::errorOf<ValueError>([&] { read(path, o); });
}

TEST_F(SegyTest, DuplicateBinIsRefused) {
  const std::string msg = iotest::errorOf<FormatError>([&] { read(make("duplicate")); });
  EXPECT_NE(msg.find("inline 14, crossline 101"), std::string::npos) << msg;
}

TEST_F(SegyTest, TraceHeaderSampleCountDifferingIsRefused) {
  const std::string msg = iotest::errorOf<FormatError>([&] { read(make("badlen")); });
  EXPECT_NE(msg.find("inconsistent trace lengths"), std::string::npos) << msg;
  EXPECT_NE(msg.find("trace 3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("40 samples"), std::string::npos) << msg;
}

TEST_F(SegyTest, BinaryHeaderSampleCountDifferingIsRefused) {
  const std::string path = make("ieee");
  patchBytes(path, 3220, be16(60));  // binary header says 60 samples, traces hold 50
  const std::string msg = iotest::errorOf<FormatError>([&] { read(path); });
  EXPECT_NE(msg.find("inconsistent trace lengths"), std::string::npos) << msg;
  // Without the trace header's count only the file size can tell.
  for (int t = 0; t < 19; ++t) patchBytes(path, traceHeaderOffset(t, 115), be16(0));
  const std::string msg2 = iotest::errorOf<FormatError>([&] { read(path); });
  EXPECT_NE(msg2.find("not a whole number"), std::string::npos) << msg2;
}

TEST_F(SegyTest, TruncatedFileIsRefused) {
  const std::string path = make("ieee");
  fs::resize_file(path, fs::file_size(path) - 100);  // last trace cut short
  const std::string msg = iotest::errorOf<FormatError>([&] { read(path); });
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
  fs::resize_file(path, 3000);  // not even the headers
  const std::string msg2 = iotest::errorOf<FormatError>([&] { read(path); });
  EXPECT_NE(msg2.find("shorter than"), std::string::npos) << msg2;
  fs::resize_file(path, 3700);  // headers and part of one trace header
  iotest::errorOf<FormatError>([&] { read(path); });
}

TEST_F(SegyTest, AbsurdNumberingIsRefusedBeforeAllocating) {
  const std::string path = make("ieee");
  patchBytes(path, traceHeaderOffset(5, 193), be32(2000000000));  // one corrupt crossline number
  const std::string msg = iotest::errorOf<FormatError>([&] { read(path); });
  EXPECT_NE(msg.find("check the inline/crossline byte positions"), std::string::npos) << msg;
  VolumeReadOptions o;
  o.segyMinLiveFraction = 0;  // past the sanity check, the allocation check must still refuse
  iotest::errorOf<ResourceError>([&] { read(path, o); });
}

TEST_F(SegyTest, UnknownOrUnsupportedFormatCode) {
  const std::string path = make("ieee");
  patchBytes(path, 3224, be16(7));
  const std::string msg = iotest::errorOf<FormatError>([&] { read(path); });
  EXPECT_NE(msg.find("format code 7"), std::string::npos) << msg;
  patchBytes(path, 3224, be16(4));
  iotest::errorOf<UnsupportedError>([&] { read(path); });
}

TEST_F(SegyTest, IntegerSampleFormatsKeepTheirType) {
  const Volume v16 = read(make("int16"));
  EXPECT_EQ(v16.type(), VoxelType::Int16);
  checkSurvey(v16, true);
  const Volume v8 = read(make("int8"));
  EXPECT_EQ(v8.type(), VoxelType::Int8);
  checkSurvey(v8, true);
  const Volume v32 = read(make("int32"));
  EXPECT_EQ(v32.type(), VoxelType::Float32);
  ASSERT_EQ(v32.dims(), (Dims{4, 5, kNs}));
  EXPECT_EQ(v32.value(3, 4, 49), expectedInt(16, 104, 49));
}

TEST_F(SegyTest, DepthOption) {
  VolumeReadOptions o;
  o.segyDepth = true;
  const Volume v = read(make("ieee"), o);
  EXPECT_EQ(v.axes()[2].name, "Depth");
  EXPECT_EQ(v.axes()[2].unit, "m");
  EXPECT_DOUBLE_EQ(v.axes()[2].step, 4);
}

TEST_F(SegyTest, MissingFileIsAnIoError) {
  iotest::errorOf<IoError>([&] { read((dir_ / "nope.sgy").string()); });
}

TEST_F(SegyTest, CancelStopsTheRead) {
  const std::string path = make("ieee");
  CancellableProgress p;
  p.cancel();
  EXPECT_THROW(detail::readSegy(path, {}, &p), CancelledError);
}

}  // namespace

namespace {

// Corrupting random header bytes must give a typed error or a valid volume, never an
// abort (segyio asserts on inconsistent sizes) or a crash.
TEST_F(SegyTest, CorruptHeadersNeverCrash) {
  const std::string path = make("gap");
  std::string original;
  {
    std::ifstream f(path, std::ios::binary);
    original.assign(std::istreambuf_iterator<char>(f), {});
  }
  std::mt19937 rng(2024);
  int errors = 0, reads = 0;
  for (int round = 0; round < 300; ++round) {
    std::string bytes = original;
    const int flips = 1 + int(rng() % 6);
    for (int n = 0; n < flips; ++n) {
      // Binary header (3200..3599) and the first trace headers, where the decisions are.
      const std::size_t at = 3200 + rng() % (400 + 3 * 440);
      bytes[at] = char(rng() & 0xff);
    }
    if (round % 10 == 0) bytes.resize(rng() % bytes.size());  // truncation too
    const std::string p = (dir_ / "fuzz.sgy").string();
    std::ofstream(p, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
    try {
      const Volume v = read(p);
      EXPECT_GT(v.voxelCount(), 0);
      ++reads;
    } catch (const Error&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, 0);
  EXPECT_EQ(errors + reads, 300);
}

}  // namespace

// ---- native cache (issue 8 item 4): converted once, then memory-mapped -----------------
namespace {

std::vector<fs::path> cacheFiles(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) out.push_back(e.path());
  return out;
}

// Everything a caller can see of a volume must be the same through both paths.
void expectIdentical(const Volume& a, const Volume& b) {
  iotest::expectSameVoxels(a, b);
  EXPECT_EQ(a.columnMask(), b.columnMask());
  for (int ax = 0; ax < 3; ++ax) {
    EXPECT_EQ(a.axes()[ax].first, b.axes()[ax].first) << ax;
    EXPECT_EQ(a.axes()[ax].step, b.axes()[ax].step) << ax;
    EXPECT_EQ(a.axes()[ax].name, b.axes()[ax].name) << ax;
    EXPECT_EQ(a.axes()[ax].unit, b.axes()[ax].unit) << ax;
  }
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) EXPECT_EQ(a.indexToWorld()[c][r], b.indexToWorld()[c][r]) << c << "," << r;
  EXPECT_EQ(a.format, b.format);
  EXPECT_EQ(a.isSeismic, b.isSeismic);
  EXPECT_EQ(a.sourcePath, b.sourcePath);
  EXPECT_EQ(a.valueRange(), b.valueRange());
  EXPECT_EQ(a.countNaN(), b.countNaN());
}

}  // namespace

TEST_F(SegyTest, CachedAndInMemoryReadsAreIdentical) {
  struct Case {
    std::string kase;
    int inlineByte = 189, crosslineByte = 193;
  };
  const std::vector<Case> cases{{"gap"}, {"ieee"}, {"lsb"}, {"shuffled"}, {"int16"},
                                {"int8"}, {"int32"}, {"custom", 9, 21}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.kase);
    const std::string path = make(c.kase);
    VolumeReadOptions memory;
    memory.inlineByte = c.inlineByte, memory.crosslineByte = c.crosslineByte;
    memory.volumeCacheMinBytes = UINT64_MAX;
    const Volume inMemory = read(path, memory);
    for (const std::uint64_t slab : {std::uint64_t(1), std::uint64_t(4 * 5 * 4 * 7), std::uint64_t(1) << 30}) {
      SCOPED_TRACE(slab);  // one plane per pass, 7 float planes per pass, everything at once
      VolumeReadOptions cached = memory;
      cached.volumeCacheMinBytes = 0;
      cached.volumeCacheDir = (dir_ / ("cache-" + c.kase + "-" + std::to_string(slab))).string();
      cached.volumeCacheSlabBytes = slab;
      const Volume first = read(path, cached);  // converts
      ASSERT_EQ(cacheFiles(cached.volumeCacheDir).size(), 1u);
      expectIdentical(inMemory, first);
      const Volume second = read(path, cached);  // maps the cache
      expectIdentical(inMemory, second);
    }
  }
  // The integer types stay integers in the cache (no float conversion of 8-bit data).
  VolumeReadOptions o;
  o.volumeCacheMinBytes = 0;
  o.volumeCacheDir = (dir_ / "cache-int").string();
  EXPECT_EQ(read(make("int8"), o).type(), VoxelType::Int8);
  checkSurvey(read(make("int16"), o), true);
}

TEST_F(SegyTest, SecondLoadMapsTheCacheAndAChangedFileIsConvertedAgain) {
  const std::string path = make("ieee");
  VolumeReadOptions o;
  o.volumeCacheMinBytes = 0;
  o.volumeCacheDir = (dir_ / "cache").string();
  checkSurvey(read(path, o), true);
  const auto files = cacheFiles(o.volumeCacheDir);
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(files[0].extension(), ".swvol");
  // Poke the last voxel of the cache file itself: the next load must show it, so it maps
  // the cache instead of reading the SEG-Y again.
  const std::uint64_t size = fs::file_size(files[0]);
  const float poked = 12345.5f;
  patchBytes(files[0].string(), size - 4, std::string(reinterpret_cast<const char*>(&poked), 4));
  const Volume hit = read(path, o);
  EXPECT_EQ(hit.value(hit.voxelCount() - 1), double(poked));
  EXPECT_EQ(hit.sourcePath, path);
  // Another byte position is another cache entry (and another volume)...
  VolumeReadOptions other = o;
  other.segyDepth = true;
  EXPECT_EQ(read(path, other).axes()[2].name, "Depth");
  // ...while a changed source (new mtime) is converted again and its stale entries go.
  const auto later = fs::last_write_time(path) + std::chrono::seconds(5);
  fs::last_write_time(path, later);
  const Volume fresh = read(path, o);
  checkSurvey(fresh, true);
  EXPECT_EQ(cacheFiles(o.volumeCacheDir).size(), 1u) << "stale cache entries of the same file were not removed";
}

TEST_F(SegyTest, TheCacheKeepsItsMostRecentlyUsedEntriesWithinItsLimit) {
  // Without a limit the cache folder grows with every big file ever opened. After writing an
  // entry the least recently used others go until the folder fits; a load from the cache
  // counts as a use. (File times are coarse: the sleeps keep the uses apart.)
  const std::string src = make("ieee");
  std::string path[3];
  for (int k = 0; k < 3; ++k) {
    path[k] = (dir_ / ("lru-" + std::to_string(k) + ".sgy")).string();
    fs::copy_file(src, path[k]);
  }
  VolumeReadOptions o;
  o.volumeCacheMinBytes = 0;
  o.volumeCacheDir = (dir_ / "cache-lru").string();
  auto newEntry = [&](const std::vector<fs::path>& before) {
    for (const auto& f : cacheFiles(o.volumeCacheDir))
      if (std::find(before.begin(), before.end(), f) == before.end()) return f;
    return fs::path();
  };
  checkSurvey(read(path[0], o), true);
  const fs::path entry0 = newEntry({});
  ASSERT_FALSE(entry0.empty());
  const std::uint64_t size = fs::file_size(entry0);
  o.volumeCacheMaxBytes = 2 * size + size / 2;  // room for two entries
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  checkSurvey(read(path[1], o), true);
  const fs::path entry1 = newEntry({entry0});
  ASSERT_FALSE(entry1.empty());
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  checkSurvey(read(path[0], o), true);  // a use of entry 0: now entry 1 is the oldest
  EXPECT_EQ(cacheFiles(o.volumeCacheDir).size(), 2u);
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  checkSurvey(read(path[2], o), true);
  EXPECT_EQ(cacheFiles(o.volumeCacheDir).size(), 2u);
  EXPECT_TRUE(fs::exists(entry0)) << "the recently used entry was removed";
  EXPECT_FALSE(fs::exists(entry1)) << "the least recently used entry was kept beyond the limit";
  // The removed one converts again, correctly, and the folder stays within its limit.
  checkSurvey(read(path[1], o), true);
  EXPECT_EQ(cacheFiles(o.volumeCacheDir).size(), 2u);
  // An entry bigger than the limit on its own is still written (and the others make room).
  o.volumeCacheMaxBytes = size / 2;
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  const auto before = cacheFiles(o.volumeCacheDir);
  checkSurvey(read(src, o), true);
  const auto after = cacheFiles(o.volumeCacheDir);
  ASSERT_EQ(after.size(), 1u);
  EXPECT_TRUE(std::find(before.begin(), before.end(), after[0]) == before.end());
}

TEST_F(SegyTest, FileRewrittenInPlaceWithItsOldMtimeIsNotServedFromTheCache) {
  // cp -p / rsync --inplace / tar keep path, inode, size and mtime: the ctime still differs.
  const std::string path = make("ieee");
  VolumeReadOptions o;
  o.volumeCacheMinBytes = 0;
  o.volumeCacheDir = (dir_ / "cache").string();
  const Volume before = read(path, o);
  const auto mtime = fs::last_write_time(path);
  const float changed = 777.25f;  // big-endian IEEE into the first sample of the first trace
  const std::uint32_t bits = std::bit_cast<std::uint32_t>(changed);
  const char be[4] = {char(bits >> 24), char(bits >> 16), char(bits >> 8), char(bits)};
  patchBytes(path, 3600 + 240, std::string(be, 4));
  fs::last_write_time(path, mtime);
  VolumeReadOptions direct = o;
  direct.volumeCacheMinBytes = std::uint64_t(1) << 62;  // never cached: the file as it is now
  const Volume truth = read(path, direct);
  const Volume again = read(path, o);
  bool differs = false;
  for (std::int64_t v = 0; v < truth.voxelCount() && !differs; ++v) differs = truth.value(v) != before.value(v);
  ASSERT_TRUE(differs) << "the patch changed no voxel";
  for (std::int64_t v = 0; v < truth.voxelCount(); ++v) ASSERT_EQ(again.value(v), truth.value(v)) << "voxel " << v;
}

TEST_F(SegyTest, DamagedCacheIsDiscardedAndRebuilt) {
  const std::string path = make("gap");
  VolumeReadOptions o;
  o.volumeCacheMinBytes = 0;
  o.volumeCacheDir = (dir_ / "cache").string();
  read(path, o);
  const auto files = cacheFiles(o.volumeCacheDir);
  ASSERT_EQ(files.size(), 1u);
  fs::resize_file(files[0], fs::file_size(files[0]) - 10);  // cut short
  checkSurvey(read(path, o), true);
  patchBytes(files[0].string(), 0, "XXXX");  // not a cache file any more
  checkSurvey(read(path, o), true);
  EXPECT_EQ(cacheFiles(o.volumeCacheDir).size(), 1u);
}

TEST_F(SegyTest, UnwritableCacheFolderFallsBackToMemory) {
  const std::string path = make("gap");
  const std::string notAFolder = (dir_ / "plain-file").string();
  std::ofstream(notAFolder) << "x";
  VolumeReadOptions o;
  o.volumeCacheMinBytes = 0;
  o.volumeCacheDir = notAFolder + "/cache";  // cannot be created
  checkSurvey(read(path, o), true);
  EXPECT_NE(detail::volumeCacheProblem(o.volumeCacheDir, 1000).find("cannot create the cache folder"),
            std::string::npos);
  // Not enough disk: the numbers are in the reason.
  const std::string full = detail::volumeCacheProblem((dir_ / "c2").string(), std::uint64_t(1) << 60);
  EXPECT_NE(full.find("GiB of disk space free, the cache needs"), std::string::npos) << full;
}

TEST_F(SegyTest, CacheWriteFailureFallsBackToMemoryAndTheCacheCanBeSwitchedOff) {
  // The disk check passes, then writing fails (as when the disk fills up meanwhile): a file
  // size limit makes reserving the cache file fail with EFBIG. The survey fits in memory,
  // so it is read there instead of the load failing, and no file is left behind.
  const std::string path = make("gap");
  VolumeReadOptions o;
  o.volumeCacheMinBytes = 0;
  o.volumeCacheDir = (dir_ / "cache").string();
  fs::create_directories(o.volumeCacheDir);
  rlimit before{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &before), 0);
  const auto oldHandler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = before;
  small.rlim_cur = 2048;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  Volume v;
  std::string error;
  try {
    v = read(path, o);
  } catch (const std::exception& e) {
    error = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &before);
  std::signal(SIGXFSZ, oldHandler);
  ASSERT_EQ(error, "");
  checkSurvey(v, true);
  EXPECT_TRUE(cacheFiles(o.volumeCacheDir).empty());
  for (const auto& e : fs::directory_iterator(o.volumeCacheDir)) ADD_FAILURE() << "left behind: " << e.path();

  // SURFWRAP_CACHE_DIR=off: never cached, read into memory.
  VolumeReadOptions env;
  env.volumeCacheMinBytes = 0;
  const char* was = std::getenv("SURFWRAP_CACHE_DIR");
  const std::string saved = was ? was : "";
  ::setenv("SURFWRAP_CACHE_DIR", "off", 1);
  EXPECT_EQ(detail::volumeCacheFolder(env), "");
  checkSurvey(read(path, env), true);
  if (was) ::setenv("SURFWRAP_CACHE_DIR", saved.c_str(), 1);
  else ::unsetenv("SURFWRAP_CACHE_DIR");
}

TEST_F(SegyTest, CancelledConversionLeavesNoFiles) {
  const std::string path = make("gap");
  struct CancelLater : CancellableProgress {
    mutable int calls = 0;
    bool isCancelled() const override { return ++calls > 5 || CancellableProgress::isCancelled(); }
  } p;
  VolumeReadOptions o;
  o.volumeCacheMinBytes = 0;
  o.volumeCacheDir = (dir_ / "cache").string();
  o.volumeCacheSlabBytes = 1;  // one pass per sample plane: many progress reports
  EXPECT_THROW(detail::readSegy(path, o, &p), CancelledError);
  EXPECT_TRUE(cacheFiles(o.volumeCacheDir).empty()) << "a cancelled conversion left a file behind";
  checkSurvey(read(path, o), true);
}

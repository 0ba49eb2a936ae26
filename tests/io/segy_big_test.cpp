// Big SEG-Y volumes (issue 8 item 4): a file above the cache threshold is converted once
// into the native cache and memory-mapped, so neither the first nor a later load holds a
// heap copy of the voxels; one that fits neither memory nor disk is refused with numbers.
// The survey is written here by streaming (no python), ~190 MB, and removed afterwards.
#include <sys/stat.h>
#include <fcntl.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "io_test_util.h"
#include "surfwrap/io/volume_io.h"

namespace fs = std::filesystem;
using namespace surfwrap;

namespace {

void putBe16(char* p, int v) {
  p[0] = char((v >> 8) & 0xff);
  p[1] = char(v & 0xff);
}
void putBe32(char* p, std::int64_t v) {
  for (int b = 0; b < 4; ++b) p[b] = char((v >> (24 - 8 * b)) & 0xff);
}

// Survey: inline 100 + i (i < nx), crossline 200 + 2 j (j < ny), 4 ms, IEEE big-endian,
// value(i, j, k) = 1000 i + j + 0.25 k (exact in float32); bin (gapI, gapJ) has no trace.
struct BigSurvey {
  int nx = 360, ny = 360, ns = 300;
  int gapI = 7, gapJ = 300;
  static float value(int i, int j, int k) { return float(1000 * i + j) + 0.25f * float(k); }
};

void writeSurvey(const std::string& path, const BigSurvey& s, int format = 5) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr) << path;
  std::vector<char> head(3600, 0x40);  // EBCDIC spaces in the textual header
  std::memset(head.data() + 3200, 0, 400);
  putBe16(head.data() + 3216, 4000);      // interval, us
  putBe16(head.data() + 3220, s.ns);      // samples
  putBe16(head.data() + 3224, format);    // 5 = IEEE float
  std::fwrite(head.data(), 1, head.size(), f);
  std::vector<char> trace(240 + 4 * std::size_t(s.ns));
  for (int i = 0; i < s.nx; ++i)  // inline-sorted, crossline fastest, as most surveys are
    for (int j = 0; j < s.ny; ++j) {
      if (i == s.gapI && j == s.gapJ) continue;
      std::memset(trace.data(), 0, 240);
      putBe32(trace.data() + 188, 100 + i);
      putBe32(trace.data() + 192, 200 + 2 * j);
      putBe16(trace.data() + 114, s.ns);
      putBe16(trace.data() + 116, 4000);
      putBe16(trace.data() + 70, -10);               // coordinates in decimetres
      putBe32(trace.data() + 180, 5000000 + 250 * i);  // x = 500000 + 25 i
      putBe32(trace.data() + 184, 70000000 + 125 * j); // y = 7000000 + 12.5 j
      for (int k = 0; k < s.ns; ++k) {
        const float v = BigSurvey::value(i, j, k);
        std::uint32_t u;
        std::memcpy(&u, &v, 4);
        putBe32(trace.data() + 240 + 4 * k, u);
      }
      std::fwrite(trace.data(), 1, trace.size(), f);
    }
  ASSERT_EQ(std::fclose(f), 0);
}

void spotCheck(const Volume& v, const BigSurvey& s) {
  ASSERT_EQ(v.dims(), (Dims{s.nx, s.ny, s.ns}));
  ASSERT_EQ(v.type(), VoxelType::Float32);
  ASSERT_EQ(v.columnMask().size(), std::size_t(s.nx) * std::size_t(s.ny));
  EXPECT_FALSE(v.columnValid(s.gapI, s.gapJ));
  EXPECT_TRUE(v.columnValid(s.gapI + 1, s.gapJ));
  EXPECT_EQ(v.value(s.gapI, s.gapJ, 17), 0.0);
  EXPECT_DOUBLE_EQ(v.axes()[1].step, 2.0);
  EXPECT_DOUBLE_EQ(v.axes()[2].step, 4.0);
  const glm::dvec3 w = v.toWorld({10, 20, 5});
  EXPECT_NEAR(w.x, 500000 + 25 * 10, 1e-6);
  EXPECT_NEAR(w.y, 7000000 + 12.5 * 20, 1e-6);
  EXPECT_NEAR(w.z, 20.0, 1e-9);
  std::mt19937 rng(11);
  for (int n = 0; n < 3000; ++n) {
    const int i = int(rng() % unsigned(s.nx)), j = int(rng() % unsigned(s.ny)), k = int(rng() % unsigned(s.ns));
    if (i == s.gapI && j == s.gapJ) continue;
    ASSERT_EQ(v.value(i, j, k), double(BigSurvey::value(i, j, k))) << i << " " << j << " " << k;
  }
  EXPECT_EQ(v.value(s.nx - 1, s.ny - 1, s.ns - 1), double(BigSurvey::value(s.nx - 1, s.ny - 1, s.ns - 1)));
}

TEST(SegyBig, ConvertedOnceThenMappedWithoutAHeapCopy) {
  iotest::TempDir tmp;
  const BigSurvey s;
  const std::string path = tmp.file("big.sgy");
  writeSurvey(path, s);
  const std::uint64_t voxelBytes = std::uint64_t(s.nx) * s.ny * s.ns * 4;
  ASSERT_GE(voxelBytes, VolumeReadOptions{}.volumeCacheMinBytes) << "the survey must be above the default threshold";
  VolumeReadOptions o;  // defaults, apart from a private cache folder and several passes
  o.volumeCacheDir = tmp.file("cache");
  o.volumeCacheSlabBytes = 32ull << 20;  // 5 passes over the traces

#if defined(__SANITIZE_ADDRESS__)
  // ASan keeps freed blocks in its quarantine, so the freed conversion slab still counts.
  const std::uint64_t allowed = (24ull << 20) + o.volumeCacheSlabBytes;
#else
  const std::uint64_t allowed = 24ull << 20;
#endif
  const std::uint64_t before = iotest::rssAnonBytes();
  {
    const Volume v = readVolume(path, o);
    const std::uint64_t afterLoad = iotest::rssAnonBytes();
    EXPECT_LT(afterLoad, before + allowed)
        << "first load: the heap grew by " << (afterLoad - before) / 1e6 << " MB for " << voxelBytes / 1e6
        << " MB of voxels";
    spotCheck(v, s);
    const auto range = v.valueRange();  // touches every voxel: file-backed pages, not heap
    EXPECT_EQ(range.first, 0.0);
    EXPECT_EQ(range.second, double(BigSurvey::value(s.nx - 1, s.ny - 1, s.ns - 1)));
    EXPECT_LT(iotest::rssAnonBytes(), before + allowed) << "reading every voxel copied them";
  }
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(o.volumeCacheDir)) files.push_back(e.path());
  ASSERT_EQ(files.size(), 1u);
  EXPECT_GE(fs::file_size(files[0]), voxelBytes);
  // A conversion writes a new file and renames it over the entry (a new inode); a load from the
  // cache only marks the entry used (its modification time, see trimVolumeCache).
  struct stat st {};
  ASSERT_EQ(::stat(files[0].c_str(), &st), 0);
  const ino_t inode = st.st_ino;

  const std::uint64_t before2 = iotest::rssAnonBytes();
  const Volume again = readVolume(path, o);
  EXPECT_LT(iotest::rssAnonBytes(), before2 + (8ull << 20)) << "second load copied the voxels";
  spotCheck(again, s);
  ASSERT_EQ(::stat(files[0].c_str(), &st), 0);
  EXPECT_EQ(st.st_ino, inode) << "second load converted again";
}

// A survey that fits neither in memory nor on the cache's disk: one ResourceError with
// the numbers, before any big allocation (four traces spanning 65536 x 65536 bins).
TEST(SegyBig, NeitherMemoryNorDiskIsRefusedWithTheNumbers) {
  iotest::TempDir tmp;
  const std::string path = tmp.file("huge.sgy");
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::vector<char> head(3600, 0);
    putBe16(head.data() + 3216, 4000);
    putBe16(head.data() + 3220, 1000);
    putBe16(head.data() + 3224, 5);
    std::fwrite(head.data(), 1, head.size(), f);
    std::vector<char> trace(240 + 4000, 0);
    const int bins[4][2] = {{1, 1}, {2, 2}, {65536, 1}, {1, 65536}};  // steps 1: 65536 x 65536 bins
    for (const auto& b : bins) {
      putBe32(trace.data() + 188, b[0]);
      putBe32(trace.data() + 192, b[1]);
      std::fwrite(trace.data(), 1, trace.size(), f);
    }
    std::fclose(f);
  }
  VolumeReadOptions o;
  o.segyMinLiveFraction = 0;  // past the corrupt-numbering check on purpose
  o.volumeCacheDir = tmp.file("cache");
  const std::string msg = iotest::errorOf<ResourceError>([&] { readVolume(path, o); });
  EXPECT_NE(msg.find("65536 x 65536 bins"), std::string::npos) << msg;
  EXPECT_NE(msg.find("of memory is available"), std::string::npos) << msg;
  EXPECT_NE(msg.find("of disk space free, the cache needs"), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(o.volumeCacheDir)) << "the refused volume created the cache folder";
}

}  // namespace

// SEG-Y reader tests on files written at test time by python3-segyio
// (tests/data/make_segy.py documents the survey: values, numbering, CDP X/Y).
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "io_test_util.h"

#include "../../src/io/formats.h"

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

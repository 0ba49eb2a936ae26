// DICOM series reader tests on synthetic series written here (GDCM, via writeDicomSlice,
// which writes the geometry attributes exactly as given: the expected world coordinates
// below are computed by hand from those LPS attributes).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "io_test_util.h"
#include <unistd.h>

#include "../../src/io/formats.h"
#include "surfwrap/io/dicom_series.h"
#include "surfwrap/io/dicom_write.h"

namespace fs = std::filesystem;
using namespace surfwrap;

namespace {

constexpr int kCols = 4, kRows = 3;

class DicomTest : public ::testing::Test {
protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("surfwrap_dicom_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  // Axial series: slice k at z = -10 + 2.5 k, stored pixel = 100 k + 10 j + i.
  // Files are named in a shuffled order so only the positions can sort them.
  std::vector<std::string> writeAxial(const fs::path& folder, int slices, const std::string& uid,
                                      const std::string& description, double slope = 1.0, double intercept = -1024) {
    fs::create_directories(folder);
    std::vector<int> names(static_cast<std::size_t>(slices));
    for (int k = 0; k < slices; ++k) names[std::size_t(k)] = k;
    std::shuffle(names.begin(), names.end(), std::mt19937(42));
    std::vector<std::string> paths;
    for (int k = 0; k < slices; ++k) {
      DicomSlice s;
      s.rows = kRows;
      s.columns = kCols;
      for (int j = 0; j < kRows; ++j)
        for (int i = 0; i < kCols; ++i) s.pixels.push_back(std::int16_t(100 * k + 10 * j + i));
      s.position = {-100.0, 50.0, -10.0 + 2.5 * k};
      s.pixelSpacing = {0.8, 0.5};  // between rows (j), between columns (i)
      s.sliceThickness = 5.0;       // deliberately wrong: spacing must come from positions
      s.rescaleSlope = slope;
      s.rescaleIntercept = intercept;
      s.seriesUid = uid;
      s.seriesDescription = description;
      s.instanceNumber = slices - k;  // misleading on purpose too
      const std::string p = (folder / ("IM" + std::to_string(names[std::size_t(k)]) + ".dcm")).string();
      writeDicomSlice(p, s);
      paths.push_back(p);
    }
    return paths;
  }
  fs::path dir_;
};

TEST_F(DicomTest, ShuffledAxialSeriesSortedWithRasGeometry) {
  writeAxial(dir_ / "s", 5, "1.2.826.0.1.3680043.2.1125.1", "axial");
  const Volume v = detail::readDicomSeries((dir_ / "s").string(), nullptr);
  ASSERT_EQ(v.dims(), (Dims{kCols, kRows, 5}));
  EXPECT_EQ(v.format, "DICOM");
  EXPECT_EQ(v.type(), VoxelType::Int16);  // integral rescale stays integer
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < kRows; ++j)
      for (int i = 0; i < kCols; ++i) ASSERT_EQ(v.value(i, j, k), 100 * k + 10 * j + i - 1024) << i << j << k;
  // LPS (-100 + 0.5 i, 50 + 0.8 j, -10 + 2.5 k) -> RAS negates x and y.
  for (const glm::dvec3 ijk : {glm::dvec3(0, 0, 0), glm::dvec3(3, 2, 4), glm::dvec3(1, 0, 2)}) {
    const glm::dvec3 w = v.toWorld(ijk);
    EXPECT_NEAR(w.x, 100 - 0.5 * ijk.x, 1e-9);
    EXPECT_NEAR(w.y, -50 - 0.8 * ijk.y, 1e-9);
    EXPECT_NEAR(w.z, -10 + 2.5 * ijk.z, 1e-9);
  }
  EXPECT_NEAR(v.spacing().z, 2.5, 1e-9);  // from positions, not SliceThickness (5)
}

TEST_F(DicomTest, FractionalRescaleGivesFloat) {
  writeAxial(dir_ / "s", 3, "1.2.3.4", "pet", 0.25, 1.5);
  const Volume v = detail::readDicomSeries((dir_ / "s").string(), nullptr);
  EXPECT_EQ(v.type(), VoxelType::Float32);
  EXPECT_DOUBLE_EQ(v.value(3, 2, 2), (200 + 20 + 3) * 0.25 + 1.5);
}

TEST_F(DicomTest, Int16OverflowUpgradesToFloat) {
  writeAxial(dir_ / "s", 3, "1.2.3.4", "big", 1.0, 32700);  // 32700 + 223 does not fit int16
  const Volume v = detail::readDicomSeries((dir_ / "s").string(), nullptr);
  EXPECT_EQ(v.type(), VoxelType::Float32);
  EXPECT_DOUBLE_EQ(v.value(0, 0, 0), 32700);
  EXPECT_DOUBLE_EQ(v.value(3, 2, 2), 32923);
}

TEST_F(DicomTest, TwoSeriesAreNamedAndNoneIsPicked) {
  writeAxial(dir_ / "s", 3, "1.2.3.111", "T1 axial");
  writeAxial(dir_ / "s" / "sub", 4, "1.2.3.222", "T2 axial");
  const std::string msg = iotest::errorOf<FormatError>([&] { detail::readDicomSeries((dir_ / "s").string(), nullptr); });
  EXPECT_NE(msg.find("2 series"), std::string::npos) << msg;
  EXPECT_NE(msg.find("1.2.3.111 'T1 axial' (3 files)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("1.2.3.222 'T2 axial' (4 files)"), std::string::npos) << msg;
  VolumeReadOptions o;
  o.dicomSeriesUid = "1.2.3.222";
  EXPECT_EQ(detail::readDicomSeries((dir_ / "s").string(), o, nullptr).dims(), (Dims{kCols, kRows, 4}));
  o.dicomSeriesUid = "9.9";
  EXPECT_THROW(detail::readDicomSeries((dir_ / "s").string(), o, nullptr), ValueError);
}

TEST_F(DicomTest, ListDicomSeriesNamesBothSeriesOfAFolder) {
  writeAxial(dir_ / "s", 3, "1.2.3.111", "T1 axial");
  writeAxial(dir_ / "s" / "sub", 4, "1.2.3.222", "T2 axial");
  std::ofstream(dir_ / "s" / "notes.txt") << "not DICOM";  // skipped, as by the reader
  const std::vector<DicomSeriesInfo> series = listDicomSeries((dir_ / "s").string());
  ASSERT_EQ(series.size(), 2u);
  EXPECT_EQ(series[0].uid, "1.2.3.111");
  EXPECT_EQ(series[0].description, "T1 axial");
  EXPECT_EQ(series[0].files, 3);
  EXPECT_EQ(series[0].images, 3);
  EXPECT_EQ(series[1].uid, "1.2.3.222");
  EXPECT_EQ(series[1].description, "T2 axial");
  EXPECT_EQ(series[1].files, 4);
  EXPECT_EQ(series[1].images, 4);
  // Each listed UID is what the reader takes.
  VolumeReadOptions o;
  o.dicomSeriesUid = series[1].uid;
  EXPECT_EQ(detail::readDicomSeries((dir_ / "s").string(), o, nullptr).dims().nz, 4);
  // A folder with one series lists it; bad folders give the reader's typed errors.
  ASSERT_EQ(listDicomSeries((dir_ / "s" / "sub").string()).size(), 1u);
  fs::create_directories(dir_ / "empty");
  std::ofstream(dir_ / "empty" / "notes.txt") << "not DICOM";
  const std::string msg = iotest::errorOf<FormatError>([&] { listDicomSeries((dir_ / "empty").string()); });
  EXPECT_NE(msg.find("no DICOM images"), std::string::npos) << msg;
  EXPECT_THROW(listDicomSeries((dir_ / "nope").string()), IoError);
}

TEST_F(DicomTest, ListDicomSeriesRefusesATruncatedFile) {
  const auto paths = writeAxial(dir_ / "s", 3, "1.2.3.4", "cut");
  fs::resize_file(paths[1], fs::file_size(paths[1]) / 2);
  EXPECT_THROW(listDicomSeries((dir_ / "s").string()), FormatError);
}

TEST_F(DicomTest, MissingSliceIsRefused) {
  const auto paths = writeAxial(dir_ / "s", 5, "1.2.3.4", "gap");
  fs::remove(paths[2]);  // positions -10, -7.5, (gap), -2.5, 0
  const std::string msg = iotest::errorOf<FormatError>([&] { detail::readDicomSeries((dir_ / "s").string(), nullptr); });
  EXPECT_NE(msg.find("not uniform"), std::string::npos) << msg;
}

TEST_F(DicomTest, SagittalSortedAlongTheNormal) {
  // Rows run +y (posterior), columns run -z: normal = y x (-z) = -x, so slices sort by
  // decreasing x whatever the file order.
  fs::create_directories(dir_ / "sag");
  const double xs[] = {0.0, 6.0, 3.0};
  for (int n = 0; n < 3; ++n) {
    DicomSlice s;
    s.rows = kRows;
    s.columns = kCols;
    s.pixels.assign(kRows * kCols, std::int16_t(xs[n]));
    s.position = {xs[n], -20.0, 40.0};
    s.orientation = {0, 1, 0, 0, 0, -1};
    s.pixelSpacing = {2.0, 1.0};
    s.seriesUid = "1.2.5";
    writeDicomSlice((dir_ / "sag" / ("f" + std::to_string(n))).string(), s);
  }
  const Volume v = detail::readDicomSeries((dir_ / "sag").string(), nullptr);
  ASSERT_EQ(v.dims(), (Dims{kCols, kRows, 3}));
  EXPECT_EQ(v.value(0, 0, 0), 6);
  EXPECT_EQ(v.value(0, 0, 1), 3);
  EXPECT_EQ(v.value(0, 0, 2), 0);
  // LPS of (i,j,k) = (6 - 3k, -20 + i, 40 - 2j); RAS negates x and y.
  const glm::dvec3 w = v.toWorld({2, 1, 1});
  EXPECT_NEAR(w.x, -3.0, 1e-9);
  EXPECT_NEAR(w.y, 18.0, 1e-9);
  EXPECT_NEAR(w.z, 38.0, 1e-9);
}

TEST_F(DicomTest, SamePositionTwiceIsRefused) {
  const auto paths = writeAxial(dir_ / "s", 3, "1.2.3.4", "echo");
  fs::copy_file(paths[1], dir_ / "s" / "copy.dcm");
  const std::string msg = iotest::errorOf<FormatError>([&] { detail::readDicomSeries((dir_ / "s").string(), nullptr); });
  EXPECT_NE(msg.find("same position"), std::string::npos) << msg;
}

TEST_F(DicomTest, DifferentImageSizesAreRefused) {
  writeAxial(dir_ / "s", 3, "1.2.3.4", "mixed");
  DicomSlice s;
  s.rows = 2;
  s.columns = 2;
  s.pixels.assign(4, 0);
  s.position = {-100.0, 50.0, 20.0};
  s.seriesUid = "1.2.3.4";
  writeDicomSlice((dir_ / "s" / "odd.dcm").string(), s);
  const std::string msg = iotest::errorOf<FormatError>([&] { detail::readDicomSeries((dir_ / "s").string(), nullptr); });
  EXPECT_NE(msg.find("2 x 2 pixels"), std::string::npos) << msg;
}

TEST_F(DicomTest, TruncatedPixelDataIsRefused) {
  const auto paths = writeAxial(dir_ / "s", 3, "1.2.3.4", "cut");
  fs::resize_file(paths[1], fs::file_size(paths[1]) - 10);
  EXPECT_THROW(detail::readDicomSeries((dir_ / "s").string(), nullptr), FormatError);
}

TEST_F(DicomTest, FolderWithoutImagesAndMissingFolder) {
  fs::create_directories(dir_ / "empty");
  EXPECT_THROW(detail::readDicomSeries((dir_ / "empty").string(), nullptr), FormatError);
  std::ofstream(dir_ / "empty" / "notes.txt") << "not DICOM";
  const std::string msg = iotest::errorOf<FormatError>([&] { detail::readDicomSeries((dir_ / "empty").string(), nullptr); });
  EXPECT_NE(msg.find("no DICOM images"), std::string::npos) << msg;
  EXPECT_THROW(detail::readDicomSeries((dir_ / "nope").string(), nullptr), IoError);
}

}  // namespace

namespace {

// Random byte corruption of one slice gives a typed error or a volume, never a crash.
TEST_F(DicomTest, CorruptFilesNeverCrash) {
  constexpr int kRounds = 200;
  const auto paths = writeAxial(dir_ / "s", 3, "1.2.3.4", "fuzz");
  std::string original;
  {
    std::ifstream f(paths[1], std::ios::binary);
    original.assign(std::istreambuf_iterator<char>(f), {});
  }
  std::mt19937 rng(99);
  int errors = 0, reads = 0;
  for (int round = 0; round < kRounds; ++round) {
    std::string bytes = original;
    const int flips = 1 + int(rng() % 4);
    for (int n = 0; n < flips; ++n) bytes[128 + rng() % (bytes.size() - 128)] = char(rng() & 0xff);
    if (round % 10 == 0) bytes.resize(rng() % bytes.size());
    std::ofstream(paths[1], std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
    try {
      const Volume v = detail::readDicomSeries((dir_ / "s").string(), nullptr);
      EXPECT_GT(v.voxelCount(), 0);
      ++reads;
    } catch (const Error&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, 0);
  EXPECT_EQ(errors + reads, kRounds);
}

}  // namespace

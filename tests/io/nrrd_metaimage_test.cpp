// NRRD and MetaImage: round trips of every voxel type with an oblique affine, hand-written
// headers in LPS (converted to RAS), detached data, endianness, and bad files.
#include <gtest/gtest.h>

#include <cmath>

#include "io_test_util.h"
#include "surfwrap/io/volume_io.h"

using namespace surfwrap;
using namespace iotest;

namespace {

std::vector<std::uint8_t> int16BigEndian(const std::vector<std::int16_t>& v) {
  std::vector<std::uint8_t> out;
  for (std::int16_t s : v) {
    const auto u = std::uint16_t(s);
    out.push_back(std::uint8_t(u >> 8));
    out.push_back(std::uint8_t(u & 0xff));
  }
  return out;
}

void appendBytes(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::app);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

}  // namespace

TEST(VolumeRoundTrip, EveryVoxelTypeEveryFormatWithObliqueAffine) {
  TempDir tmp;
  for (const char* ext : {".nrrd", ".mha", ".nii", ".nii.gz"}) {
    for (VoxelType t : allVoxelTypes()) {
      Volume v = randomVolume(t, {6, 5, 4}, 11);
      v.setIndexToWorld(obliqueAffine());
      if (t == VoxelType::Float32) v.setValue(7, std::nan(""));
      const std::string path = tmp.file(std::string("rt_") + voxelTypeName(t) + ext);
      SCOPED_TRACE(path);
      writeVolume(path, v);
      const Volume back = readVolume(path);
      expectSameVoxels(v, back);
      // NRRD/MetaImage store shortest round-trip decimals; NIfTI-1 stores float32.
      expectNearMatrix(back.indexToWorld(), v.indexToWorld(), std::string(ext).rfind(".nii", 0) == 0 ? 1e-5 : 1e-12);
      // The same voxel is at the same world position whichever format carried it.
      EXPECT_LT(glm::distance(back.toWorld({5, 4, 3}), v.toWorld({5, 4, 3})), 1e-4);
    }
  }
}

TEST(Nrrd, LpsSpaceIsConvertedToRas) {
  TempDir tmp;
  const std::string path = tmp.file("lps.nrrd");
  writeText(path,
            "NRRD0004\n# a comment\ntype: short\ndimension: 3\nspace: left-posterior-superior\nsizes: 3 2 2\n"
            "space directions: (0, 2, 0) (1.5,0,0) (0,0,3)\nkinds: domain domain domain\nendian: big\n"
            "encoding: raw\nspace origin: (10, 20, 30)\nsome key:=some value\n\n");
  appendBytes(path, int16BigEndian({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, -12}));
  const Volume v = readVolume(path);
  EXPECT_EQ(v.format, "NRRD");
  EXPECT_EQ(v.type(), VoxelType::Int16);
  EXPECT_EQ(v.dims(), (Dims{3, 2, 2}));
  EXPECT_EQ(v.value(2, 1, 1), -12.0);
  EXPECT_EQ(v.value(1, 0, 0), 2.0);
  // LPS (10,20,30) is RAS (-10,-20,30); LPS axis (0,2,0) is RAS (0,-2,0).
  EXPECT_EQ(v.toWorld({0, 0, 0}), glm::dvec3(-10, -20, 30));
  EXPECT_EQ(v.toWorld({1, 0, 0}), glm::dvec3(-10, -22, 30));
  EXPECT_EQ(v.toWorld({0, 1, 1}), glm::dvec3(-11.5, -20, 33));
}

TEST(Nrrd, DetachedHeaderGzipAsciiAndSpacings) {
  TempDir tmp;
  // .nhdr + gzip data file, float64 -> float32, spacings instead of directions.
  std::vector<std::uint8_t> doubles(8 * 8);
  for (int i = 0; i < 8; ++i) put<double>(doubles, std::size_t(8 * i), 0.5 * i);
  gzipBytes(tmp.file("data.raw.gz"), doubles);
  writeText(tmp.file("d.nhdr"),
            "NRRD0005\ntype: double\ndimension: 3\nsizes: 2 2 2\nspacings: 0.5 0.25 4\nencoding: gzip\n"
            "endian: little\ndata file: data.raw.gz\n");
  Volume v = readVolume(tmp.file("d.nhdr"));
  EXPECT_EQ(v.type(), VoxelType::Float32);
  EXPECT_EQ(v.value(1, 1, 1), 3.5);
  EXPECT_EQ(v.toWorld({1, 1, 1}), glm::dvec3(0.5, 0.25, 4));
  EXPECT_NE(v.format.find("float64 converted to float32"), std::string::npos) << v.format;

  // Raw detached data with byte skip -1 (the data is the file's tail) and line skip.
  writeText(tmp.file("tail.raw"), "junk\n");
  appendBytes(tmp.file("tail.raw"), {9, 8, 7, 6});
  writeText(tmp.file("t.nhdr"),
            "NRRD0004\ntype: uchar\ndimension: 2\nsizes: 2 2\nencoding: raw\nbyte skip: -1\ndatafile: tail.raw\n");
  v = readVolume(tmp.file("t.nhdr"));
  EXPECT_EQ(v.dims(), (Dims{2, 2, 1}));
  EXPECT_EQ(v.value(0, 1, 0), 7.0);

  // ascii encoding with a singleton 4th axis.
  writeText(tmp.file("a.nrrd"), "NRRD0004\ntype: int\ndimension: 4\nsizes: 2 1 2 1\nencoding: ascii\n\n1 -2\n300000 4\n");
  v = readVolume(tmp.file("a.nrrd"));
  EXPECT_EQ(v.dims(), (Dims{2, 1, 2}));
  EXPECT_EQ(v.type(), VoxelType::Float32);
  EXPECT_EQ(v.value(0, 0, 1), 300000.0);
}

TEST(NrrdBadInput, EachFailureHasOneClearError) {
  TempDir tmp;
  const std::string head = "NRRD0004\ntype: float\ndimension: 3\nencoding: raw\n";
  writeText(tmp.file("short.nrrd"), head + "sizes: 10 10 10\n\n");
  appendBytes(tmp.file("short.nrrd"), std::vector<std::uint8_t>(100));
  std::string msg = errorOf<FormatError>([&] { readVolume(tmp.file("short.nrrd")); });
  EXPECT_NE(msg.find("truncated: header claims 4000 bytes of voxels, file holds 100"), std::string::npos) << msg;

  writeText(tmp.file("huge.nrrd"), head + "sizes: 2048 2048 2048\n\n");
  msg = errorOf<FormatError>([&] { readVolume(tmp.file("huge.nrrd")); });
  EXPECT_NE(msg.find("header claims 34359738368 bytes"), std::string::npos) << msg;

  writeText(tmp.file("zero.nrrd"), head + "sizes: 10 0 10\n\n");
  msg = errorOf<FormatError>([&] { readVolume(tmp.file("zero.nrrd")); });
  EXPECT_NE(msg.find("invalid dimensions 10 x 0 x 10"), std::string::npos) << msg;
  writeText(tmp.file("neg.nrrd"), head + "sizes: -3 10 10\n\n");
  msg = errorOf<FormatError>([&] { readVolume(tmp.file("neg.nrrd")); });
  EXPECT_NE(msg.find("invalid dimensions -3 x 10 x 10"), std::string::npos) << msg;

  writeText(tmp.file("gz.nrrd"), "NRRD0004\ntype: float\ndimension: 3\nsizes: 8 8 8\nencoding: gzip\n\n");
  appendBytes(tmp.file("gz.nrrd"), {0x1f, 0x8b, 8, 0, 0, 0, 0, 0, 0, 3, 0xde, 0xad, 0xbe, 0xef, 1, 2, 3, 4});
  msg = errorOf<FormatError>([&] { readVolume(tmp.file("gz.nrrd")); });
  EXPECT_NE(msg.find("compressed data in " + tmp.file("gz.nrrd")), std::string::npos) << msg;

  writeText(tmp.file("nodata.nhdr"), head + "sizes: 2 2 2\ndata file: nowhere.raw\n");
  msg = errorOf<IoError>([&] { readVolume(tmp.file("nodata.nhdr")); });
  EXPECT_NE(msg.find("nowhere.raw: No such file or directory"), std::string::npos) << msg;

  writeText(tmp.file("notnrrd.nrrd"), "hello\n");
  msg = errorOf<FormatError>([&] { readVolume(tmp.file("notnrrd.nrrd")); });
  EXPECT_NE(msg.find("not a NRRD file"), std::string::npos) << msg;

  writeText(tmp.file("bz.nrrd"), "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nencoding: bzip2\n\n");
  msg = errorOf<UnsupportedError>([&] { readVolume(tmp.file("bz.nrrd")); });
  EXPECT_NE(msg.find("bzip2"), std::string::npos) << msg;
}

TEST(MetaImage, DetachedDataWithDirectionsAndBigEndian) {
  TempDir tmp;
  writeBytes(tmp.file("img.raw"), int16BigEndian({1, 2, 3, 4, 5, 6, 7, -8}));
  // Axis 0 points along LPS +y, axis 1 along LPS -x: TransformMatrix lists axis directions.
  writeText(tmp.file("img.mhd"),
            "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = True\n"
            "TransformMatrix = 0 1 0 -1 0 0 0 0 1\nOffset = 1 2 3\nElementSpacing = 2 3 4\nDimSize = 2 2 2\n"
            "AnatomicalOrientation = PLI\nElementType = MET_SHORT\nElementDataFile = img.raw\n");
  const Volume v = readVolume(tmp.file("img.mhd"));
  EXPECT_EQ(v.format, "MetaImage");
  EXPECT_EQ(v.type(), VoxelType::Int16);
  EXPECT_EQ(v.value(1, 1, 1), -8.0);
  // LPS origin (1,2,3) -> RAS (-1,-2,3); axis 0 = LPS (0,2,0) -> RAS (0,-2,0); axis 1 = LPS (-3,0,0) -> RAS (3,0,0).
  EXPECT_EQ(v.toWorld({0, 0, 0}), glm::dvec3(-1, -2, 3));
  EXPECT_EQ(v.toWorld({1, 0, 0}), glm::dvec3(-1, -4, 3));
  EXPECT_EQ(v.toWorld({0, 1, 0}), glm::dvec3(2, -2, 3));
  EXPECT_EQ(v.toWorld({0, 0, 1}), glm::dvec3(-1, -2, 7));
}

TEST(MetaImage, LocalUncompressedAndConvertedTypes) {
  TempDir tmp;
  const std::string path = tmp.file("d.mha");
  writeText(path, "NDims = 3\nDimSize = 2 1 1\nElementType = MET_DOUBLE\nElementDataFile = LOCAL\n");
  std::vector<std::uint8_t> data(16);
  put<double>(data, 0, -1.5);
  put<double>(data, 8, 1e30);
  appendBytes(path, data);
  const Volume v = readVolume(path);
  EXPECT_EQ(v.type(), VoxelType::Float32);
  EXPECT_EQ(v.value(0), -1.5);
  EXPECT_EQ(v.value(1), double(float(1e30)));
  EXPECT_NE(v.format.find("float64 converted to float32"), std::string::npos);
  // No geometry: unit spacing, origin 0; LPS->RAS flips x and y.
  EXPECT_EQ(v.toWorld({1, 0, 0}), glm::dvec3(-1, 0, 0));
}

TEST(MetaImageBadInput, EachFailureHasOneClearError) {
  TempDir tmp;
  const std::string head = "NDims = 3\nElementType = MET_FLOAT\n";
  writeText(tmp.file("short.mha"), head + "DimSize = 10 10 10\nElementDataFile = LOCAL\n");
  appendBytes(tmp.file("short.mha"), std::vector<std::uint8_t>(10));
  std::string msg = errorOf<FormatError>([&] { readVolume(tmp.file("short.mha")); });
  EXPECT_NE(msg.find("truncated: header claims 4000 bytes of voxels, file holds 10"), std::string::npos) << msg;

  writeText(tmp.file("huge.mha"), head + "CompressedData = True\nDimSize = 2048 2048 2048\nElementDataFile = LOCAL\nxx");
  msg = errorOf<FormatError>([&] { readVolume(tmp.file("huge.mha")); });
  EXPECT_NE(msg.find("claims 34359738368 bytes of voxels"), std::string::npos) << msg;

  writeText(tmp.file("zero.mha"), head + "DimSize = 0 10 10\nElementDataFile = LOCAL\n");
  msg = errorOf<FormatError>([&] { readVolume(tmp.file("zero.mha")); });
  EXPECT_NE(msg.find("invalid dimensions 0 x 10 x 10"), std::string::npos) << msg;
  writeText(tmp.file("neg.mha"), head + "DimSize = 10 -10 10\nElementDataFile = LOCAL\n");
  msg = errorOf<FormatError>([&] { readVolume(tmp.file("neg.mha")); });
  EXPECT_NE(msg.find("invalid dimensions 10 x -10 x 10"), std::string::npos) << msg;

  // A valid compressed file with its payload cut in half.
  Volume v = randomVolume(VoxelType::Float32, {16, 16, 16});
  writeVolume(tmp.file("full.mha"), v);
  auto bytes = readBytes(tmp.file("full.mha"));
  ASSERT_GT(bytes.size(), 4000u);
  writeBytes(tmp.file("cut.mha"), std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + long(bytes.size() / 2)));
  msg = errorOf<FormatError>([&] { readVolume(tmp.file("cut.mha")); });
  EXPECT_NE(msg.find("truncated compressed data in " + tmp.file("cut.mha")), std::string::npos) << msg;

  writeText(tmp.file("nodata.mha"), head + "DimSize = 1 1 1\n");
  msg = errorOf<FormatError>([&] { readVolume(tmp.file("nodata.mha")); });
  EXPECT_NE(msg.find("no ElementDataFile"), std::string::npos) << msg;

  writeText(tmp.file("rgb.mha"), head + "DimSize = 1 1 1\nElementNumberOfChannels = 3\nElementDataFile = LOCAL\n");
  msg = errorOf<UnsupportedError>([&] { readVolume(tmp.file("rgb.mha")); });
  EXPECT_NE(msg.find("3 channels"), std::string::npos) << msg;
}

TEST(VolumeRoundTrip, NrrdAndMetaImageKeepSurveyNumbering) {
  TempDir tmp;
  Volume v = randomVolume(VoxelType::Int8, {5, 4, 3});
  v.isSeismic = true;
  v.axes()[0] = {1000.5, 2.0, "Inline", ""};
  v.axes()[1] = {2000, -1.0, "Crossline", ""};
  v.axes()[2] = {8.0, 4.0, "Time", "ms"};
  for (const char* ext : {".nrrd", ".mha"}) {
    const std::string path = tmp.file(std::string("s") + ext);
    writeVolume(path, v);
    const Volume back = readVolume(path);
    SCOPED_TRACE(path);
    EXPECT_TRUE(back.isSeismic);
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(back.axes()[std::size_t(a)].name, v.axes()[std::size_t(a)].name);
      EXPECT_EQ(back.axes()[std::size_t(a)].first, v.axes()[std::size_t(a)].first);
      EXPECT_EQ(back.axes()[std::size_t(a)].step, v.axes()[std::size_t(a)].step);
      EXPECT_EQ(back.axes()[std::size_t(a)].unit, v.axes()[std::size_t(a)].unit);
    }
  }
}

TEST(NrrdBadInput, SkipFieldsAndHeaderSizeMustBeWholeNumbers) {
  TempDir tmp;
  const std::string head = "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n";
  for (const char* skip : {"byte skip: nan\n", "byte skip: 1e300\n", "line skip: ,\n", "line skip: 1.5\n"}) {
    writeText(tmp.file("s.nrrd"), head + skip + "\n12345678");
    const std::string msg = errorOf<FormatError>([&] { readVolume(tmp.file("s.nrrd")); });
    EXPECT_NE(msg.find("skip"), std::string::npos) << msg;
  }
  writeBytes(tmp.file("d.raw"), std::vector<std::uint8_t>(8));
  writeText(tmp.file("h.mhd"), "NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\nHeaderSize = nan\nElementDataFile = d.raw\n");
  const std::string msg = errorOf<FormatError>([&] { readVolume(tmp.file("h.mhd")); });
  EXPECT_NE(msg.find("HeaderSize"), std::string::npos) << msg;
}

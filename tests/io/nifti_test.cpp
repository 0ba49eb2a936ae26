// NIfTI reader/writer: ch2 from Debian's mricron-data, round trips of every voxel type
// with an oblique affine, header reuse for label maps, and every kind of bad file.
#include <gtest/gtest.h>

#include "fixtures.h"

#include <cmath>

#include "io_test_util.h"
#include "surfwrap/io/volume_io.h"

using namespace surfwrap;
using namespace iotest;

namespace {

const char* kCh2 = "/usr/share/mricron/templates/ch2.nii.gz";

#define REQUIRE_CH2()                                                                     \
  if (!std::filesystem::exists(kCh2)) SURFWRAP_SKIP_WITHOUT_FIXTURE(kCh2 << " missing: install Debian package mricron-data")

}  // namespace

TEST(Nifti, Ch2GeometryFromSform) {
  REQUIRE_CH2();
  const Volume v = readVolume(kCh2);
  EXPECT_EQ(v.format, "NIfTI-1");
  EXPECT_EQ(v.type(), VoxelType::UInt8);
  EXPECT_EQ(v.dims(), (Dims{181, 217, 181}));
  EXPECT_EQ(v.spacing(), glm::dvec3(1.0));
  // ch2's header: sform_code 4, srow = identity rotation with offset (-90, -125, -71).
  EXPECT_EQ(v.toWorld(glm::dvec3(0.0)), glm::dvec3(-90, -125, -71));
  EXPECT_EQ(v.toWorld(glm::dvec3(180, 216, 180)), glm::dvec3(90, 91, 109));
  const auto [lo, hi] = v.valueRange();
  EXPECT_EQ(lo, 0.0);
  EXPECT_GT(hi, 100.0);
  ASSERT_TRUE(v.nativeHeader);
  EXPECT_EQ(v.nativeHeader->size(), 348u);
}

TEST(Nifti, Ch2LabelMapKeepsSourceAffineByteExactly) {
  REQUIRE_CH2();
  TempDir tmp;
  const Volume src = readVolume(kCh2);
  Volume labels = src.sameGrid(VoxelType::UInt8);
  std::int64_t on = 0;
  for (std::int64_t i = 0; i < src.voxelCount(); ++i)
    if (src.value(i) > 128) labels.setValue(i, 1), ++on;
  ASSERT_GT(on, 1000);
  labels.nativeHeader.reset();  // as if built from scratch: the header must come from `reference`
  for (const char* name : {"labels.nii.gz", "labels.nii"}) {
    const std::string out = tmp.file(name);
    writeVolume(out, labels, &src);
    const std::vector<std::uint8_t> a = gunzip(kCh2), b = std::string(name).ends_with(".gz") ? gunzip(out) : readBytes(out);
    ASSERT_GE(b.size(), 352u);
    // pixdim (76..107), xyzt_units (123), qform/sform codes, quaternion, qoffset, srow (252..327).
    EXPECT_EQ(0, std::memcmp(a.data() + 76, b.data() + 76, 32)) << "pixdim differs";
    EXPECT_EQ(a[123], b[123]) << "xyzt_units differs";
    EXPECT_EQ(0, std::memcmp(a.data() + 252, b.data() + 252, 328 - 252)) << "qform/sform differ";
    EXPECT_EQ(get<std::int16_t>(b, 70), 2);  // datatype uint8
    const Volume back = readVolume(out);
    EXPECT_EQ(back.indexToWorld(), src.indexToWorld());
    EXPECT_EQ(back.dims(), src.dims());
    std::int64_t onBack = 0;
    for (std::int64_t i = 0; i < back.voxelCount(); ++i) onBack += back.value(i) != 0;
    EXPECT_EQ(onBack, on);
  }
}

TEST(Nifti, ReferenceWithOtherGridIsRefused) {
  REQUIRE_CH2();
  TempDir tmp;
  const Volume src = readVolume(kCh2);
  Volume small({4, 4, 4}, VoxelType::UInt8);
  const std::string msg = errorOf<ValueError>([&] { writeVolume(tmp.file("x.nii"), small, &src); });
  EXPECT_NE(msg.find("181 x 217 x 181"), std::string::npos) << msg;
}

TEST(Nifti, RoundTripEveryVoxelTypeWithObliqueAffine) {
  TempDir tmp;
  for (const char* ext : {".nii", ".nii.gz"}) {
    for (VoxelType t : allVoxelTypes()) {
      Volume v = randomVolume(t, {7, 5, 3});
      v.setIndexToWorld(obliqueAffine());
      if (t == VoxelType::Float32) v.setValue(4, std::nan(""));
      const std::string path = tmp.file(std::string("v_") + voxelTypeName(t) + ext);
      writeVolume(path, v);
      const Volume back = readVolume(path);
      SCOPED_TRACE(path);
      expectSameVoxels(v, back);
      expectNearMatrix(back.indexToWorld(), v.indexToWorld(), 1e-5);  // srow is float32
      EXPECT_EQ(back.countNaN(), t == VoxelType::Float32 ? 1 : 0);
      // sform and qform must agree: the writer derives the quaternion from the matrix.
      const std::vector<std::uint8_t> h = std::string(ext) == ".nii" ? readBytes(path) : gunzip(path);
      EXPECT_EQ(get<std::int16_t>(h, 252), 2);
      EXPECT_EQ(get<std::int16_t>(h, 254), 2);
    }
  }
}

TEST(Nifti, QformWithNegativeQfacWhenNoSform) {
  TempDir tmp;
  auto h = nifti1Header(3, 4, 5, 2, 8);
  put<std::int16_t>(h, 254, 0);  // no sform
  put<std::int16_t>(h, 252, 1);  // qform: 90 degrees about z, qfac -1
  const double s = std::sqrt(0.5);
  put<float>(h, 256, 0.0f);
  put<float>(h, 260, 0.0f);
  put<float>(h, 264, float(s));
  put<float>(h, 268, 10.0f);
  put<float>(h, 272, 20.0f);
  put<float>(h, 276, 30.0f);
  put<float>(h, 76, -1.0f);  // qfac
  put<float>(h, 80, 2.0f);
  put<float>(h, 84, 3.0f);
  put<float>(h, 88, 4.0f);
  h.resize(352 + 60, 9);
  writeBytes(tmp.file("q.nii"), h);
  const Volume v = readVolume(tmp.file("q.nii"));
  // i -> +y*2, j -> -x*3, k -> -z*4 (qfac flips the third axis), offset (10,20,30).
  EXPECT_NEAR(glm::distance(v.toWorld({1, 0, 0}), glm::dvec3(10, 22, 30)), 0.0, 1e-5);
  EXPECT_NEAR(glm::distance(v.toWorld({0, 1, 0}), glm::dvec3(7, 20, 30)), 0.0, 1e-5);
  EXPECT_NEAR(glm::distance(v.toWorld({0, 0, 1}), glm::dvec3(10, 20, 26)), 0.0, 1e-5);
}

TEST(Nifti, PixdimScalingWhenNoTransformCodes) {
  TempDir tmp;
  auto h = nifti1Header(2, 2, 2, 2, 8);
  put<std::int16_t>(h, 254, 0);
  put<float>(h, 80, 0.5f);
  put<float>(h, 84, 0.75f);
  put<float>(h, 88, 3.0f);
  h.resize(352 + 8, 1);
  writeBytes(tmp.file("p.nii"), h);
  const Volume v = readVolume(tmp.file("p.nii"));
  EXPECT_EQ(v.toWorld({1, 1, 1}), glm::dvec3(0.5, 0.75, 3.0));
}

TEST(Nifti, WideTypesConvertToFloatAndScaleApplies) {
  TempDir tmp;
  // int32 with scl_slope 0.5, scl_inter -3: value = 0.5 * stored - 3.
  auto h = nifti1Header(2, 1, 1, 8, 32);
  put<float>(h, 112, 0.5f);
  put<float>(h, 116, -3.0f);
  h.resize(352 + 8);
  put<std::int32_t>(h, 352, 100000);
  put<std::int32_t>(h, 356, -8);
  writeBytes(tmp.file("i32.nii"), h);
  Volume v = readVolume(tmp.file("i32.nii"));
  EXPECT_EQ(v.type(), VoxelType::Float32);
  EXPECT_EQ(v.value(0), 49997.0);
  EXPECT_EQ(v.value(1), -7.0);
  EXPECT_NE(v.format.find("int32 converted to float32"), std::string::npos) << v.format;

  // Big-endian float64 header and data: everything byte-swapped.
  auto b = nifti1Header(2, 1, 1, 64, 64);
  b.resize(352 + 16);
  put<double>(b, 352, 1.25);
  put<double>(b, 360, -2e10);
  const std::pair<std::size_t, std::size_t> fields[] = {{0, 4}, {40, 2}, {42, 2}, {44, 2}, {46, 2}, {48, 2}, {50, 2},
                                                         {52, 2}, {54, 2}, {70, 2}, {72, 2}, {108, 4}, {254, 2}, {280, 4},
                                                         {300, 4}, {320, 4}, {76, 4}, {80, 4}, {84, 4}, {88, 4}, {352, 8},
                                                         {360, 8}};
  for (auto [off, size] : fields) std::reverse(b.begin() + long(off), b.begin() + long(off + size));
  writeBytes(tmp.file("be.nii"), b);
  v = readVolume(tmp.file("be.nii"));
  EXPECT_EQ(v.type(), VoxelType::Float32);
  EXPECT_EQ(v.value(0), 1.25);
  EXPECT_EQ(v.value(1), double(float(-2e10)));
  EXPECT_EQ(v.toWorld({1, 1, 1}), glm::dvec3(1, 1, 1));
  EXPECT_NE(v.format.find("float64 converted to float32"), std::string::npos) << v.format;

  // int16 with a non-trivial slope becomes float32; uint8 with slope 1 stays native.
  auto s = nifti1Header(1, 1, 1, 4, 16);
  put<float>(s, 112, 2.0f);
  s.resize(354);
  put<std::int16_t>(s, 352, -21);
  writeBytes(tmp.file("s.nii"), s);
  v = readVolume(tmp.file("s.nii"));
  EXPECT_EQ(v.type(), VoxelType::Float32);
  EXPECT_EQ(v.value(0), -42.0);
}

TEST(Nifti, Nifti2ReadsAndWritesLargeCoordinatesInDouble) {
  TempDir tmp;
  Volume v = randomVolume(VoxelType::Int16, {4, 3, 2});
  glm::dmat4 m = obliqueAffine();
  m[3] = glm::dvec4(612345.125, 6543210.375, -1500.5, 1.0);  // UTM-like: float32 would lose it
  v.setIndexToWorld(m);
  writeVolume(tmp.file("big.nii"), v);
  const Volume back = readVolume(tmp.file("big.nii"));
  EXPECT_EQ(back.format, "NIfTI-2");
  expectSameVoxels(v, back);
  expectNearMatrix(back.indexToWorld(), m, 1e-9);
}

TEST(Nifti, NanVoxelsAreKeptAndCounted) {
  TempDir tmp;
  Volume v({10, 10, 10}, VoxelType::Float32);
  for (std::int64_t i = 0; i < 1000; ++i) v.setValue(i, double(i));
  for (std::int64_t i : {3, 500, 999}) v.setValue(i, std::nan(""));
  writeVolume(tmp.file("nan.nii.gz"), v);
  const Volume back = readVolume(tmp.file("nan.nii.gz"));
  EXPECT_EQ(back.countNaN(), 3);
  EXPECT_TRUE(std::isnan(back.value(500)));
  EXPECT_EQ(back.valueRange(), (std::pair<double, double>{0.0, 998.0}));
}

// ---- bad input: one typed error each, with a message that says what is wrong ----

TEST(NiftiBadInput, HeaderClaiming32GBIsRefusedBeforeAllocation) {
  TempDir tmp;
  // 2048^3 float32 = 32 GiB claimed by a 352-byte file.
  const auto h = nifti1Header(2048, 2048, 2048, 16, 32);
  writeBytes(tmp.file("huge.nii"), h);
  std::string msg = errorOf<FormatError>([&] { readVolume(tmp.file("huge.nii")); });
  EXPECT_NE(msg.find("truncated: header claims 34359738368 bytes of voxels, file holds 0"), std::string::npos) << msg;
  // Compressed: a few hundred bytes cannot inflate to 32 GiB (deflate tops out near 1032:1).
  gzipBytes(tmp.file("huge.nii.gz"), h);
  msg = errorOf<FormatError>([&] { readVolume(tmp.file("huge.nii.gz")); });
  EXPECT_NE(msg.find("claims 34359738368 bytes of voxels"), std::string::npos) << msg;
}

TEST(NiftiBadInput, TruncatedGzip) {
  TempDir tmp;
  Volume v = randomVolume(VoxelType::Float32, {20, 20, 20});
  writeVolume(tmp.file("full.nii.gz"), v);
  auto bytes = readBytes(tmp.file("full.nii.gz"));
  bytes.resize(bytes.size() / 2);
  writeBytes(tmp.file("cut.nii.gz"), bytes);
  const std::string msg = errorOf<FormatError>([&] { readVolume(tmp.file("cut.nii.gz")); });
  EXPECT_NE(msg.find("truncated gzip data in " + tmp.file("cut.nii.gz")), std::string::npos) << msg;
}

TEST(NiftiBadInput, CorruptGzip) {
  TempDir tmp;
  Volume v = randomVolume(VoxelType::UInt8, {20, 20, 20});
  writeVolume(tmp.file("full.nii.gz"), v);
  auto bytes = readBytes(tmp.file("full.nii.gz"));
  for (std::size_t i = bytes.size() / 3; i < bytes.size() / 3 + 64; ++i) bytes[i] ^= 0x5a;
  writeBytes(tmp.file("bad.nii.gz"), bytes);
  const std::string msg = errorOf<FormatError>([&] { readVolume(tmp.file("bad.nii.gz")); });
  EXPECT_NE(msg.find(tmp.file("bad.nii.gz")), std::string::npos) << msg;
  EXPECT_NE(msg.find("gzip"), std::string::npos) << msg;
}

TEST(NiftiBadInput, TruncatedUncompressed) {
  TempDir tmp;
  auto h = nifti1Header(10, 10, 10, 4, 16);
  h.resize(352 + 1000);  // needs 2000 bytes of voxels
  writeBytes(tmp.file("short.nii"), h);
  const std::string msg = errorOf<FormatError>([&] { readVolume(tmp.file("short.nii")); });
  EXPECT_NE(msg.find("truncated: header claims 2000 bytes of voxels, file holds 1000"), std::string::npos) << msg;
}

TEST(NiftiBadInput, ZeroAndNegativeDims) {
  TempDir tmp;
  auto zero = nifti1Header(10, 0, 10, 2, 8);
  zero.resize(1000);
  writeBytes(tmp.file("zero.nii"), zero);
  std::string msg = errorOf<FormatError>([&] { readVolume(tmp.file("zero.nii")); });
  EXPECT_NE(msg.find("invalid dimensions 10 x 0 x 10"), std::string::npos) << msg;
  auto neg = nifti1Header(10, 10, -5, 2, 8);
  neg.resize(1000);
  writeBytes(tmp.file("neg.nii"), neg);
  msg = errorOf<FormatError>([&] { readVolume(tmp.file("neg.nii")); });
  EXPECT_NE(msg.find("invalid dimensions 10 x 10 x -5"), std::string::npos) << msg;
}

TEST(NiftiBadInput, NotNiftiAndUnsupportedDatatype) {
  TempDir tmp;
  writeText(tmp.file("text.nii"), std::string(400, 'x'));
  std::string msg = errorOf<FormatError>([&] { readVolume(tmp.file("text.nii")); });
  EXPECT_NE(msg.find("not a NIfTI file"), std::string::npos) << msg;
  auto rgb = nifti1Header(2, 2, 2, 128, 24);
  rgb.resize(352 + 24);
  writeBytes(tmp.file("rgb.nii"), rgb);
  msg = errorOf<UnsupportedError>([&] { readVolume(tmp.file("rgb.nii")); });
  EXPECT_NE(msg.find("rgb24"), std::string::npos) << msg;
  writeBytes(tmp.file("tiny.nii"), {1, 2, 3});
  msg = errorOf<FormatError>([&] { readVolume(tmp.file("tiny.nii")); });
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
}

TEST(Nifti, WrittenQformDescribesTheSameGridAsTheSform) {
  TempDir tmp;
  glm::dmat4 flipped = obliqueAffine();
  flipped[2] = -flipped[2];  // left-handed: needs qfac = -1
  glm::dmat4 halfTurn(1.0);  // 180 degrees about x: quaternion a = 0, the fragile branch
  halfTurn[1] = glm::dvec4(0, -2, 0, 0);
  halfTurn[2] = glm::dvec4(0, 0, -3, 0);
  for (const glm::dmat4& m : {obliqueAffine(), flipped, halfTurn}) {
    Volume v({3, 3, 3}, VoxelType::UInt8);
    v.setIndexToWorld(m);
    writeVolume(tmp.file("q.nii"), v);
    auto h = readBytes(tmp.file("q.nii"));
    ASSERT_EQ(get<std::int16_t>(h, 252), 2);
    EXPECT_EQ(get<float>(h, 76), glm::determinant(glm::dmat3(m)) < 0 ? -1.0f : 1.0f);  // qfac
    put<std::int16_t>(h, 254, 0);  // drop the sform: the reader must fall back to the qform
    writeBytes(tmp.file("qonly.nii"), h);
    expectNearMatrix(readVolume(tmp.file("qonly.nii")).indexToWorld(), m, 1e-5);
  }
}

// Robustness (issue 8 items 3-4, docs/robustness.md): regression tests for the inputs the
// fuzzers (tests/fuzz) crashed on, headers claiming more memory than the machine has for
// every volume format, and the memory-mapped file wrapper. Every bad input must give one
// typed surfwrap::Error with a one-line message that names the numbers involved.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include "../../src/io/mapped_file.h"
#include "io_test_util.h"
#include "surfwrap/io/mesh_io.h"
#include "surfwrap/io/project_io.h"
#include "surfwrap/io/volume_io.h"
#include "surfwrap/io/zgrid_io.h"

using namespace surfwrap;
using namespace iotest;

namespace {

// ---- helpers --------------------------------------------------------------------------

/// Reads `path`, expects a typed refusal (FormatError for a file too short for its claim,
/// ResourceError for a claim beyond memory, or an UnsupportedError) whose single-line
/// message holds at least one of `numbers` (none given: any message). Returns the message. Anything else — success,
/// std::bad_alloc, a foreign exception — fails the test.
std::string expectRefusal(const std::string& path, const std::vector<std::string>& numbers,
                          const VolumeReadOptions& options = {}) {
  std::string msg;
  try {
    const Volume v = readVolume(path, options);
    ADD_FAILURE() << path << ": read a " << v.nx() << " x " << v.ny() << " x " << v.nz()
                  << " volume instead of refusing the header";
    return {};
  } catch (const FormatError& e) {
    msg = e.what();
  } catch (const ResourceError& e) {
    msg = e.what();
  } catch (const UnsupportedError& e) {
    msg = e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << path << ": wrong exception type " << typeid(e).name() << ": " << e.what();
    return {};
  }
  EXPECT_EQ(msg.find('\n'), std::string::npos) << "message is not one line: " << msg;
  bool any = numbers.empty();
  for (const auto& n : numbers) any = any || msg.find(n) != std::string::npos;
  std::string list;
  for (const auto& n : numbers) list += " '" + n + "'";
  EXPECT_TRUE(any) << "message names none of" << list << ": " << msg;
  return msg;
}

/// Runs f, expects a surfwrap::Error (any subtype) with a one-line message; a foreign
/// exception (std::out_of_range, std::bad_alloc...) or none fails. Returns the message.
template <class F> std::string expectTypedError(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_FALSE(msg.empty());
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    return msg;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "untyped exception " << typeid(e).name() << ": " << e.what();
    return {};
  }
  ADD_FAILURE() << "no exception thrown";
  return {};
}

/// Makes `path` exactly `size` bytes long without writing the gap (a sparse file: no disk
/// space, no time), keeping what was written before.
void extendSparse(const std::string& path, std::uint64_t size) {
  const int fd = ::open(path.c_str(), O_WRONLY);
  ASSERT_GE(fd, 0) << path;
  ASSERT_EQ(::ftruncate(fd, off_t(size)), 0) << std::strerror(errno);
  ::close(fd);
}

/// uint16 dims (4096 x 4096 x nz) whose voxels need at least `bytes`.
Dims uint16DimsOver(std::uint64_t bytes) {
  const std::uint64_t slice = 4096ull * 4096ull * 2ull;
  return {4096, 4096, std::int64_t(bytes / slice + 1)};
}

// Big-endian SEG-Y rev1, IEEE float samples (format 5): the minimum our reader needs.
void be16(std::vector<std::uint8_t>& b, std::size_t off, int v) {
  b[off] = std::uint8_t((v >> 8) & 0xff);
  b[off + 1] = std::uint8_t(v & 0xff);
}
void be32(std::vector<std::uint8_t>& b, std::size_t off, std::int64_t v) {
  for (int i = 0; i < 4; ++i) b[off + std::size_t(i)] = std::uint8_t((std::uint64_t(v) >> (24 - 8 * i)) & 0xff);
}
struct SegyTrace {
  std::int32_t inl, xl;
};
std::vector<std::uint8_t> segyFile(int ns, const std::vector<SegyTrace>& traces, int headerNs = -1) {
  std::vector<std::uint8_t> b(3600, 0x40);  // EBCDIC spaces
  std::fill(b.begin() + 3200, b.end(), 0);
  be16(b, 3216, 4000);                           // sample interval, us
  be16(b, 3220, headerNs < 0 ? ns : headerNs);  // samples per trace
  be16(b, 3224, 5);                              // IEEE float
  be16(b, 3500, 0x0100);                         // revision 1
  be16(b, 3502, 1);                              // fixed-length traces
  for (const auto& t : traces) {
    std::vector<std::uint8_t> th(240 + 4 * std::size_t(ns), 0);
    be32(th, 188, t.inl);
    be32(th, 192, t.xl);
    be16(th, 114, headerNs < 0 ? ns : headerNs);
    be16(th, 116, 4000);
    b.insert(b.end(), th.begin(), th.end());
  }
  return b;
}

// A one-slice DICOM file, explicit VR little endian, 4 x 3 16-bit MR (the fuzz seed's
// layout, tests/fuzz/make_corpus.py). `slope` empty = no Rescale Slope element.
void dcmElem(std::vector<std::uint8_t>& out, std::uint16_t group, std::uint16_t element, const char* vr,
             std::string value) {
  const std::string v(vr);
  if (value.size() % 2) value += v == "UI" ? '\0' : ' ';
  auto u16 = [&](std::uint32_t x) {
    out.push_back(std::uint8_t(x & 0xff));
    out.push_back(std::uint8_t(x >> 8));
  };
  u16(group);
  u16(element);
  out.push_back(std::uint8_t(v[0]));
  out.push_back(std::uint8_t(v[1]));
  if (v == "OB" || v == "OW") {
    u16(0);
    u16(std::uint32_t(value.size()) & 0xffff);
    u16(std::uint32_t(value.size()) >> 16);
  } else {
    u16(std::uint32_t(value.size()));
  }
  out.insert(out.end(), value.begin(), value.end());
}
std::string le16(std::uint16_t x) { return {char(x & 0xff), char(x >> 8)}; }
std::vector<std::uint8_t> dicomSlice(const std::string& intercept, const std::string& slope) {
  const std::string uid = "1.2.826.0.1.3680043.2.1125.1";
  std::vector<std::uint8_t> meta;
  dcmElem(meta, 0x0002, 0x0001, "OB", std::string("\0\1", 2));
  dcmElem(meta, 0x0002, 0x0002, "UI", "1.2.840.10008.5.1.4.1.1.4");
  dcmElem(meta, 0x0002, 0x0003, "UI", uid + ".3");
  dcmElem(meta, 0x0002, 0x0010, "UI", "1.2.840.10008.1.2.1");
  std::vector<std::uint8_t> out(128, 0);
  for (char c : std::string("DICM")) out.push_back(std::uint8_t(c));
  const auto n = std::uint32_t(meta.size());
  dcmElem(out, 0x0002, 0x0000, "UL", std::string{char(n & 0xff), char((n >> 8) & 0xff), char((n >> 16) & 0xff), char(n >> 24)});
  out.insert(out.end(), meta.begin(), meta.end());
  dcmElem(out, 0x0008, 0x0016, "UI", "1.2.840.10008.5.1.4.1.1.4");
  dcmElem(out, 0x0008, 0x0018, "UI", uid + ".3");
  dcmElem(out, 0x0008, 0x0060, "CS", "MR");
  dcmElem(out, 0x0020, 0x000D, "UI", uid + ".1");
  dcmElem(out, 0x0020, 0x000E, "UI", uid + ".2");
  dcmElem(out, 0x0020, 0x0013, "IS", "1");
  dcmElem(out, 0x0020, 0x0032, "DS", "10\\-5\\0");
  dcmElem(out, 0x0020, 0x0037, "DS", "1\\0\\0\\0\\1\\0");
  dcmElem(out, 0x0028, 0x0002, "US", le16(1));
  dcmElem(out, 0x0028, 0x0004, "CS", "MONOCHROME2");
  dcmElem(out, 0x0028, 0x0010, "US", le16(3));
  dcmElem(out, 0x0028, 0x0011, "US", le16(4));
  dcmElem(out, 0x0028, 0x0030, "DS", "1.1\\0.9");
  dcmElem(out, 0x0028, 0x0100, "US", le16(16));
  dcmElem(out, 0x0028, 0x0101, "US", le16(12));
  dcmElem(out, 0x0028, 0x0102, "US", le16(11));
  dcmElem(out, 0x0028, 0x0103, "US", le16(0));
  if (!intercept.empty()) dcmElem(out, 0x0028, 0x1052, "DS", intercept);
  if (!slope.empty()) dcmElem(out, 0x0028, 0x1053, "DS", slope);
  std::string pixels;
  for (std::uint16_t i = 0; i < 12; ++i) pixels += le16(i);
  dcmElem(out, 0x7FE0, 0x0010, "OW", pixels);
  return out;
}

// ---- MappedFile ------------------------------------------------------------------------

TEST(MappedFile, MapsTheWholeFileWithoutCopying) {
  TempDir tmp;
  std::vector<std::uint8_t> bytes(10000);
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = std::uint8_t(i * 7);
  writeBytes(tmp.file("a.bin"), bytes);
  detail::MappedFile m(tmp.file("a.bin"));
  ASSERT_EQ(m.size(), bytes.size());
  ASSERT_NE(m.data(), nullptr);
  EXPECT_EQ(std::memcmp(m.data(), bytes.data(), bytes.size()), 0);
  EXPECT_EQ(m.path(), tmp.file("a.bin"));

  // Move keeps one owner of the mapping.
  detail::MappedFile moved(std::move(m));
  EXPECT_EQ(moved.size(), bytes.size());
  EXPECT_EQ(m.data(), nullptr);  // NOLINT(bugprone-use-after-move): moved-from state is specified
  EXPECT_EQ(m.size(), 0u);
  detail::MappedFile assigned;
  assigned = std::move(moved);
  EXPECT_EQ(std::memcmp(assigned.data(), bytes.data(), bytes.size()), 0);
}

TEST(MappedFile, WritesThroughTheMappingNeverReachTheFile) {
  TempDir tmp;
  writeBytes(tmp.file("a.bin"), std::vector<std::uint8_t>(4096, 1));
  {
    detail::MappedFile m(tmp.file("a.bin"));
    m.mutableData()[10] = std::byte{99};  // copy-on-write page of this process only
    EXPECT_EQ(std::to_integer<int>(m.data()[10]), 99);
  }
  EXPECT_EQ(readBytes(tmp.file("a.bin"))[10], 1);
}

TEST(MappedFile, MissingFileDirectoryAndEmptyFile) {
  TempDir tmp;
  const std::string missing = errorOf<IoError>([&] { detail::MappedFile m(tmp.file("none.bin")); });
  EXPECT_NE(missing.find("cannot open " + tmp.file("none.bin")), std::string::npos) << missing;
  EXPECT_NE(missing.find("No such file"), std::string::npos) << missing;
  fs::create_directories(tmp.file("dir"));
  const std::string dir = errorOf<IoError>([&] { detail::MappedFile m(tmp.file("dir")); });
  EXPECT_NE(dir.find("not a regular file"), std::string::npos) << dir;
  writeBytes(tmp.file("empty.bin"), {});
  detail::MappedFile empty(tmp.file("empty.bin"));
  EXPECT_TRUE(empty.empty());
  EXPECT_EQ(empty.data(), nullptr);
}

TEST(MappedFile, WrappedVolumeKeepsTheMappingAliveAndSharesItsBytes) {
  TempDir tmp;
  std::vector<std::uint8_t> bytes(16 + 4 * 3 * 2 * 2);
  for (std::size_t i = 0; i < 24; ++i) put<std::int16_t>(bytes, 16 + 2 * i, std::int16_t(i * 100 - 1000));
  writeBytes(tmp.file("v.raw"), bytes);
  Volume v;
  const std::byte* base = nullptr;
  {
    auto file = std::make_shared<const detail::MappedFile>(tmp.file("v.raw"));
    base = file->data();
    v = detail::wrapMappedVoxels(file, 16, Dims{4, 3, 2}, VoxelType::Int16);
  }  // the last other owner of the mapping is gone: the Volume must keep it mapped
  EXPECT_EQ(v.bytes(), base + 16) << "the voxels were copied, not wrapped";
  EXPECT_EQ(v.value(0, 0, 0), -1000.0);
  EXPECT_EQ(v.value(3, 2, 1), 23 * 100 - 1000.0);
  const Volume copy = v;  // copies share the mapping
  EXPECT_EQ(copy.bytes(), v.bytes());
}

TEST(MappedFile, WrapRefusesShortFilesAndMisalignedOffsets) {
  TempDir tmp;
  writeBytes(tmp.file("v.raw"), std::vector<std::uint8_t>(100));
  auto file = std::make_shared<const detail::MappedFile>(tmp.file("v.raw"));
  const std::string shortMsg =
      errorOf<FormatError>([&] { detail::wrapMappedVoxels(file, 0, Dims{10, 10, 1}, VoxelType::Int16); });
  EXPECT_NE(shortMsg.find("10 x 10 x 1 int16"), std::string::npos) << shortMsg;
  EXPECT_NE(shortMsg.find("file holds 100 bytes"), std::string::npos) << shortMsg;
  // A product that overflows 64 bits must not wrap around to "fits".
  const std::int64_t big = std::int64_t(1) << 40;
  errorOf<FormatError>([&] { detail::wrapMappedVoxels(file, 0, Dims{big, big, big}, VoxelType::Float32); });
  errorOf<FormatError>([&] { detail::wrapMappedVoxels(file, 200, Dims{1, 1, 1}, VoxelType::UInt8); });
  errorOf<ValueError>([&] { detail::wrapMappedVoxels(file, 3, Dims{2, 2, 2}, VoxelType::Float32); });
  EXPECT_NO_THROW(detail::wrapMappedVoxels(file, 4, Dims{2, 2, 3}, VoxelType::Float32));
}

TEST(MappedFile, TryMapSamplesMapsOnlyWhatCanBeUsedInPlace) {
  TempDir tmp;
  std::vector<std::uint8_t> bytes(352 + 2 * 64);
  for (std::size_t i = 0; i < 64; ++i) put<std::int16_t>(bytes, 352 + 2 * i, std::int16_t(i));
  writeBytes(tmp.file("v.nii"), bytes);
  detail::SampleLayout layout;
  layout.type = detail::SampleType::Int16;
  layout.dims = {4, 4, 4};
  const Volume v = detail::tryMapSamples(tmp.file("v.nii"), 352, layout, 0);
  ASSERT_FALSE(v.empty());
  EXPECT_EQ(v.type(), VoxelType::Int16);
  EXPECT_EQ(v.value(3, 3, 3), 63.0);
  // Proof that the voxels are the file's pages, not a copy: on Linux, a private mapping
  // sees later writes to pages this process has not written itself.
  {
    std::fstream f(tmp.file("v.nii"), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(352 + 2 * 63);
    const std::int16_t seven = 7;
    f.write(reinterpret_cast<const char*>(&seven), 2);
  }
  EXPECT_EQ(v.value(3, 3, 3), 7.0);

  auto refused = [&](detail::SampleLayout l, std::uint64_t offset, std::uint64_t minBytes) {
    return detail::tryMapSamples(tmp.file("v.nii"), offset, l, minBytes).empty();
  };
  EXPECT_TRUE(refused(layout, 352, detail::kMapThresholdBytes)) << "small volumes are copied";
  EXPECT_TRUE(refused(layout, 353, 0)) << "misaligned";
  detail::SampleLayout swapped = layout;
  swapped.swapBytes = true;
  EXPECT_TRUE(refused(swapped, 352, 0)) << "foreign byte order";
  detail::SampleLayout scaled = layout;
  scaled.slope = 2.0;
  EXPECT_TRUE(refused(scaled, 352, 0)) << "scaled values";
  detail::SampleLayout wide = layout;
  wide.type = detail::SampleType::Int32;
  EXPECT_TRUE(refused(wide, 352, 0)) << "int32 becomes float32";
  detail::SampleLayout big = layout;
  big.dims = {64, 64, 64};
  errorOf<FormatError>([&] { detail::tryMapSamples(tmp.file("v.nii"), 352, big, 0); });
}

// ---- headers claiming huge sizes, every format, through readVolume ---------------------

TEST(HugeClaims, Nifti1TinyFileClaiming70TB) {
  TempDir tmp;
  // 32767^3 int16 = 70 TB claimed by a 352-byte file.
  writeBytes(tmp.file("huge.nii"), nifti1Header(32767, 32767, 32767, 4, 16));
  expectRefusal(tmp.file("huge.nii"), {"70363", "32767 x 32767 x 32767"});
  gzipBytes(tmp.file("huge.nii.gz"), nifti1Header(32767, 32767, 32767, 4, 16));
  expectRefusal(tmp.file("huge.nii.gz"), {"70363", "32767 x 32767 x 32767"});
}

TEST(HugeClaims, Nifti2DimsWhoseProductOverflows64Bits) {
  TempDir tmp;
  // NIfTI-2 dims are int64: 2^40 per axis overflows any 64-bit voxel count.
  std::vector<std::uint8_t> h(544, 0);
  put<std::int32_t>(h, 0, 540);
  std::memcpy(h.data() + 4, "n+2\0\r\n\x1a\n", 8);
  put<std::int16_t>(h, 12, 16);  // float32
  put<std::int16_t>(h, 14, 32);
  const std::int64_t big = std::int64_t(1) << 40;
  const std::int64_t dim[8] = {3, big, big, big, 1, 1, 1, 1};
  for (int i = 0; i < 8; ++i) put<std::int64_t>(h, 16 + 8 * std::size_t(i), dim[i]);
  for (int i = 0; i < 8; ++i) put<double>(h, 104 + 8 * std::size_t(i), 1.0);
  put<std::int64_t>(h, 168, 544);
  put<std::int32_t>(h, 352, 1);  // sform_code
  put<double>(h, 400, 1.0);
  put<double>(h, 432 + 8, 1.0);
  put<double>(h, 464 + 16, 1.0);
  writeBytes(tmp.file("overflow.nii"), h);
  expectRefusal(tmp.file("overflow.nii"), {std::to_string(big)});
  gzipBytes(tmp.file("overflow.nii.gz"), h);
  expectRefusal(tmp.file("overflow.nii.gz"), {std::to_string(big)});
}

TEST(HugeClaims, NrrdRawGzipAndDetachedClaimingPetabytes) {
  TempDir tmp;
  const std::string head =
      "NRRD0004\ntype: float\ndimension: 3\nsizes: 100000 100000 100000\nendian: little\nencoding: ";
  writeText(tmp.file("raw.nrrd"), head + "raw\n\n1234");
  expectRefusal(tmp.file("raw.nrrd"), {"4000000000000000", "100000 x 100000 x 100000"});
  writeText(tmp.file("gz.nrrd"), head + "gzip\n\n");
  {
    std::vector<std::uint8_t> bytes = readBytes(tmp.file("gz.nrrd"));
    const auto packed = std::vector<std::uint8_t>{0x1f, 0x8b, 8, 0, 0, 0, 0, 0, 0, 3, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    bytes.insert(bytes.end(), packed.begin(), packed.end());  // an empty gzip member
    writeBytes(tmp.file("gz.nrrd"), bytes);
  }
  expectRefusal(tmp.file("gz.nrrd"), {"4000000000000000", "100000 x 100000 x 100000"});
  writeText(tmp.file("detached.nhdr"), head + "raw\ndata file: detached.raw\n\n");
  writeBytes(tmp.file("detached.raw"), std::vector<std::uint8_t>(64));
  expectRefusal(tmp.file("detached.nhdr"), {"4000000000000000", "100000 x 100000 x 100000"});
  // Sizes whose product overflows 64 bits.
  writeText(tmp.file("overflow.nrrd"),
            "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4294967296 4294967296 4294967296\nencoding: raw\n\n");
  expectRefusal(tmp.file("overflow.nrrd"), {"4294967296"});
}

TEST(HugeClaims, MetaImageLocalAndDetachedClaimingPetabytes) {
  TempDir tmp;
  const std::string head = "ObjectType = Image\nNDims = 3\nBinaryData = True\nDimSize = 100000 100000 100000\n"
                           "ElementType = MET_FLOAT\n";
  writeText(tmp.file("local.mha"), head + "ElementDataFile = LOCAL\n1234");
  expectRefusal(tmp.file("local.mha"), {"4000000000000000", "100000 x 100000 x 100000"});
  // An empty zlib stream (8 bytes, NULs included) as the "compressed voxels".
  writeText(tmp.file("zlib.mha"), "ObjectType = Image\nNDims = 3\nBinaryData = True\nCompressedData = True\n"
                                  "CompressedDataSize = 8\nDimSize = 100000 100000 100000\nElementType = MET_FLOAT\n"
                                  "ElementDataFile = LOCAL\n" +
                                      std::string("\x78\x9c\x03\x00\x00\x00\x00\x01", 8));
  expectRefusal(tmp.file("zlib.mha"), {"4000000000000000", "100000 x 100000 x 100000"});
  writeText(tmp.file("detached.mhd"), head + "ElementDataFile = detached.raw\n");
  writeBytes(tmp.file("detached.raw"), std::vector<std::uint8_t>(64));
  expectRefusal(tmp.file("detached.mhd"), {"4000000000000000", "100000 x 100000 x 100000"});
}

TEST(HugeClaims, SegyHeaderClaimingMoreSamplesThanTheFileHolds) {
  TempDir tmp;
  // 65535 samples per trace claimed, 4 bytes of samples present.
  writeBytes(tmp.file("ns.sgy"), segyFile(1, {{1, 1}, {1, 2}, {2, 1}, {2, 2}}, 65535));
  expectRefusal(tmp.file("ns.sgy"), {"65535", "262380", "262140"});
}

TEST(HugeClaims, SegyFewTracesSpanningAHugeGridAreRefusedWithTheGridSize) {
  TempDir tmp;
  // Inline/crossline steps of 1 (from the first two lines) but numbers up to 20001: a
  // 20001 x 20001 x 1000 float grid (1.6 TB) from 5 traces. With the live-fraction check
  // disabled the memory check must still refuse it, before allocating.
  writeBytes(tmp.file("sparse.sgy"), segyFile(1000, {{1, 1}, {2, 1}, {1, 2}, {20001, 1}, {1, 20001}}));
  VolumeReadOptions opt;
  opt.segyMinLiveFraction = 0.0;
  const std::string msg = expectRefusal(tmp.file("sparse.sgy"), {"20001 x 20001"}, opt);
  EXPECT_TRUE(msg.find("needs") != std::string::npos || msg.find("bins") != std::string::npos) << msg;
}

// Found by reading segy.cpp (progressionOf / bins): inline and crossline numbers
// spanning the whole int32 range make 2^32 x 2^32 = 2^64 bins, which wraps to 0 in 64-bit
// arithmetic and slipped past the live-fraction and memory checks into an out-of-bounds
// write. It must be refused with the numbers.
TEST(InputRegression, SegyNumberingSpanningInt32RangeDoesNotWrapTheBinCount) {
  TempDir tmp;
  const std::int32_t lo = INT32_MIN, hi = INT32_MAX;
  writeBytes(tmp.file("wrap.sgy"), segyFile(2, {{lo, lo}, {lo + 1, lo + 1}, {hi, hi}}));
  expectRefusal(tmp.file("wrap.sgy"), {"4294967296", "-2147483648"});
  VolumeReadOptions opt;
  opt.segyMinLiveFraction = 0.0;  // the memory check alone must catch it too
  expectRefusal(tmp.file("wrap.sgy"), {"4294967296", "-2147483648"}, opt);
}

TEST(HugeClaims, VdbWithTwoVoxelsFarApartIsRefusedBeforeDensifying) {
  TempDir tmp;
  openvdb::initialize();
  auto grid = openvdb::FloatGrid::create(0.0f);
  grid->setName("density");
  grid->tree().setValue(openvdb::Coord(0, 0, 0), 1.0f);
  grid->tree().setValue(openvdb::Coord(99999, 99999, 99999), 2.0f);
  {
    openvdb::io::File f(tmp.file("far.vdb"));
    f.write({grid});
    f.close();
  }
  // A dense copy of the active bounding box: 100000^3 float32 = 4 PB.
  expectRefusal(tmp.file("far.vdb"), {"100000", "4000000000000000"});

  // Corners at the ends of the int32 coordinate range: the box extent (2^32) does not fit
  // OpenVDB's int32 Coord and must not wrap to a small or zero size.
  auto extreme = openvdb::FloatGrid::create(0.0f);
  extreme->setName("density");
  extreme->tree().setValue(openvdb::Coord(INT32_MIN + 1, 0, 0), 1.0f);
  extreme->tree().setValue(openvdb::Coord(INT32_MAX - 1, 3, 3), 2.0f);
  {
    openvdb::io::File f(tmp.file("extreme.vdb"));
    f.write({extreme});
    f.close();
  }
  expectRefusal(tmp.file("extreme.vdb"), {});
}

// ---- crashes found by the fuzzers (tests/fuzz; each reproduces a saved crash input) -----

/// The seismic grid the Z-grid fuzz targets read onto (tests/fuzz/fuzz_zgrid.h).
Volume zgridTarget() {
  Volume v(Dims{8, 6, 20}, VoxelType::Float32);
  v.isSeismic = true;
  v.axes()[0] = AxisNumbering{100, 1, "Inline", ""};
  v.axes()[1] = AxisNumbering{200, 2, "Crossline", ""};
  v.axes()[2] = AxisNumbering{0, 4, "Time", "ms"};
  return v;
}

// fuzz_xyz, crash-e9fb4405: a coordinate of 1.7e105 made readXyzZGrid cast
// std::round(i) to int64 before the range check (zgrid_io.cpp:230, UBSan
// "outside the range of representable values of type 'long'"). Points that far away are
// simply outside the grid: when none lands, the reader says so with a ValueError.
TEST(FuzzRegression, XyzCoordinateTooLargeForInt64IsOutsideTheGrid) {
  TempDir tmp;
  const Volume grid = zgridTarget();
  writeText(tmp.file("far.xyz"), "1.7e105 200 12\n100 -4e30 16\n");
  const std::string msg = errorOf<ValueError>([&] { readZGrid(tmp.file("far.xyz"), grid); });
  EXPECT_NE(msg.find("no point of"), std::string::npos) << msg;
  // With one point on the grid, the far ones are counted as outside, not wrapped in.
  writeText(tmp.file("mixed.xyz"), "1.7e105 200 12\n101 202 16\n");
  ZGridReadInfo info;
  const ZGrid z = readZGrid(tmp.file("mixed.xyz"), grid, &info);
  EXPECT_EQ(info.outside, 1u);
  EXPECT_EQ(z.definedCount(), 1u);
  EXPECT_FLOAT_EQ(z.at(1, 1), 4.0f);  // 16 ms / 4 ms
}

// fuzz_nifti, crash-822780b1: a finite but huge vox_offset (1.8e31) was converted to
// uint64 before any range check (nifti.cpp:282, UBSan "outside the range of representable
// values of type 'unsigned long'"). It must be refused as lying past the end of the file.
TEST(FuzzRegression, NiftiVoxOffsetBeyondUint64) {
  TempDir tmp;
  for (const float off : {1.78599e31f, 1.9e19f, 3.0e38f}) {
    auto h = nifti1Header(4, 4, 4, 2, 8);
    put<float>(h, 108, off);
    h.resize(352 + 64, 1);
    writeBytes(tmp.file("far.nii"), h);
    expectTypedError([&] { readVolume(tmp.file("far.nii")); });
    gzipBytes(tmp.file("far.nii.gz"), h);
    expectTypedError([&] { readVolume(tmp.file("far.nii.gz")); });
  }
}

// fuzz_project, crash-7820c8c9: "volume d\r\r...\r 1" — parseProject strips only a
// trailing \r, so it accepted a path with carriage returns inside that serializeProject
// then refuses ("project paths must be non-empty single lines"): a project that loads but
// can never be saved again. Either the load refuses it, or the save/load round trip holds.
TEST(FuzzRegression, ProjectThatLoadsCanBeSavedAgain) {
  const std::string text = "surfwrap-project 1\nvolume d\r\r\r 1\nvolume demo:sphere\ntarget 0\nrange 0 1\n"
                           "process draping\nstep -1\ntighten 0\ncells 0 0\nbasis 0 0\nend\n";
  ProjectFile p;
  try {
    p = parseProject(text, "cr.swproj");
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("cr.swproj:2:"), std::string::npos) << e.what();
    return;
  }
  std::string saved;
  ASSERT_NO_THROW(saved = serializeProject(p)) << "a project that loads must save";
  EXPECT_TRUE(parseProject(saved, "resaved") == p);
}

// fuzz_dicom, crash-893a495c: Rescale Intercept without Rescale Slope (the slope tag
// mutated away) — Debian's GDCM is built with assertions and
// ImageHelper::GetRescaleInterceptSlopeValue asserts `interceptslope[1] != 0.`: abort(),
// the whole application gone. A slope of 0 does the same. The reader must refuse (or
// default the slope) before GDCM's image reader sees the file.
TEST(FuzzRegression, DicomRescaleSlopeMissingOrZeroDoesNotAbort) {
  TempDir tmp;
  fs::create_directories(tmp.file("ok"));
  writeBytes(tmp.file("ok/slice.dcm"), dicomSlice("0", "1"));
  const Volume ok = readVolume(tmp.file("ok"));  // the builder itself makes a readable slice
  EXPECT_EQ(ok.dims(), (Dims{4, 3, 1}));
  for (const auto& [name, slope] : {std::pair<std::string, std::string>{"missing", ""}, {"zero", "0"}}) {
    fs::create_directories(tmp.file(name));
    writeBytes(tmp.file(name + "/slice.dcm"), dicomSlice("0", slope));
    try {
      const Volume v = readVolume(tmp.file(name));
      EXPECT_EQ(v.dims(), (Dims{4, 3, 1})) << name;  // read with a default slope: also fine
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    }
  }
}

// ---- mesh and NRRD parsers: untyped exceptions and UB on numbers that are not numbers ---
// std::out_of_range from parseNumbers(...).at(0) on a token with no number in it, or a
// NaN / 1e300 cast to an integer (UBSan float-cast-overflow). OBJ, TSurf and STL were found
// by their fuzz targets; NRRD and the float-range case by reading the same code paths.

// fuzz_mesh_obj, crash-4f643b96 ("v ) 0 1 1 0seed"): parseNumbers(")") is empty and
// mesh_io.cpp's `.at(0)` threw std::out_of_range out of readMesh.
TEST(FuzzRegression, ObjVertexCoordinateWithoutANumber) {
  TempDir tmp;
  writeText(tmp.file("comma.obj"), "v , 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  const std::string msg = expectTypedError([&] { readMesh(tmp.file("comma.obj"), glm::dmat4(1.0)); });
  EXPECT_NE(msg.find(tmp.file("comma.obj")), std::string::npos) << msg;
}

// fuzz_mesh_stl, crash-e8f55bfc: the same `.at(0)` in the ascii STL reader.
TEST(FuzzRegression, AsciiStlVertexCoordinateWithoutANumber) {
  TempDir tmp;
  writeText(tmp.file("comma.stl"), "solid x\nfacet normal 0 0 1\nouter loop\nvertex ( 0 0\nvertex 1 0 0\n"
                                   "vertex 0 1 0\nendloop\nendfacet\nendsolid x\n");
  expectTypedError([&] { readMesh(tmp.file("comma.stl"), glm::dmat4(1.0)); });
}

// fuzz_mesh_tsurf, crash-6af57145 ("VRTX 3 0 , 0(..."): the same `.at(0)` in the TSurf reader.
TEST(FuzzRegression, TsurfVertexCoordinateWithoutANumber) {
  TempDir tmp;
  writeText(tmp.file("comma.ts"), "GOCAD TSurf 1\nTFACE\nVRTX 1 0 ) 0\nVRTX 2 1 0 0\nVRTX 3 0 1 0\nTRGL 1 2 3\nEND\n");
  expectTypedError([&] { readMesh(tmp.file("comma.ts"), glm::dmat4(1.0)); });
}

TEST(InputRegression, MeshCoordinatesBeyondFloatRange) {
  TempDir tmp;
  // TriMesh holds float index coordinates: 1e300 cannot be represented (UB to convert).
  writeText(tmp.file("far.obj"), "v 1e300 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  expectTypedError([&] { readMesh(tmp.file("far.obj"), glm::dmat4(1.0)); });
  writeText(tmp.file("nan.obj"), "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  expectTypedError([&] { readMesh(tmp.file("nan.obj"), glm::dmat4(1.0)); });
}

TEST(InputRegression, NrrdSkipFieldsWithoutANumber) {
  TempDir tmp;
  const std::string head = "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n";
  writeText(tmp.file("empty_skip.nrrd"), head + "line skip: ,\n\n12345678");
  expectTypedError([&] { readVolume(tmp.file("empty_skip.nrrd")); });
  writeText(tmp.file("nan_skip.nrrd"), head + "byte skip: nan\n\n12345678");
  expectTypedError([&] { readVolume(tmp.file("nan_skip.nrrd")); });
  writeText(tmp.file("huge_skip.nrrd"), head + "byte skip: 1e300\n\n12345678");
  expectTypedError([&] { readVolume(tmp.file("huge_skip.nrrd")); });
}

TEST(InputRegression, NrrdDimensionNaN) {
  TempDir tmp;
  writeText(tmp.file("nan.nrrd"), "NRRD0004\ntype: uchar\ndimension: nan\nsizes: 2 2 2\nencoding: raw\n\n12345678");
  const std::string msg = expectTypedError([&] { readVolume(tmp.file("nan.nrrd")); });
  EXPECT_NE(msg.find("dimension"), std::string::npos) << msg;
}

// ---- real files larger than memory: mapped, or refused with the numbers ----------------

/// A sparse file larger than the available memory, `header` at its start. Readers either
/// map it (success without anonymous memory growth) or refuse it with a ResourceError
/// that says how much is needed and how much is available.
void expectMappedOrRefused(const std::string& path, Dims dims) {
  const std::uint64_t before = rssAnonBytes();
  try {
    const Volume v = readVolume(path);
    EXPECT_EQ(v.dims(), dims);
    // Touch one voxel at the far end: it must be readable (a hole reads as 0).
    EXPECT_EQ(v.value(v.voxelCount() - 1), 0.0);
    EXPECT_LT(rssAnonBytes(), before + (256ull << 20)) << "a mapped read must not copy the voxels";
  } catch (const ResourceError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    EXPECT_NE(msg.find("GiB"), std::string::npos) << "needed/available not in the message: " << msg;
    EXPECT_NE(msg.find("available"), std::string::npos) << msg;
  }
}

/// Overwrites the last uint16 of `path` with `value` (the file, not any mapping of it).
void pokeLastUint16(const std::string& path, std::uint64_t size, std::uint16_t value) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(std::streamoff(size - 2));
  f.write(reinterpret_cast<const char*>(&value), 2);
}

// Item 4: uncompressed native-order .nii, .nhdr raw and .mhd raw data of 16 MiB or more is
// mapped (Volume::wrap over a MappedFile), not copied: the heap does not grow by the
// volume's size, and a later write to the file shows through (Linux: a private mapping
// sees the file's pages until this process writes to them).
TEST(BigVolume, RawNiftiNrrdAndMetaImageAreMappedNotCopied) {
  TempDir tmp;
  const Dims d{4096, 4096, 2};  // 64 MiB of uint16
  const std::uint64_t voxelBytes = std::uint64_t(d.count()) * 2;
  auto h = nifti1Header(std::int16_t(d.nx), std::int16_t(d.ny), std::int16_t(d.nz), 512, 16);
  writeBytes(tmp.file("m.nii"), h);
  extendSparse(tmp.file("m.nii"), h.size() + voxelBytes);
  writeText(tmp.file("m.nhdr"), "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 4096 4096 2\nendian: little\n"
                                "encoding: raw\ndata file: m.raw\n\n");
  writeBytes(tmp.file("m.raw"), {});
  extendSparse(tmp.file("m.raw"), voxelBytes);
  writeText(tmp.file("m.mhd"), "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
                               "DimSize = 4096 4096 2\nElementType = MET_USHORT\nElementDataFile = m.raw\n");
  const std::vector<std::pair<std::string, std::string>> cases{
      {"m.nii", "m.nii"}, {"m.nhdr", "m.raw"}, {"m.mhd", "m.raw"}};
  std::uint16_t poke = 40;
  for (const auto& [header, data] : cases) {
    const std::uint64_t before = rssAnonBytes();
    const Volume v = readVolume(tmp.file(header));
    ASSERT_EQ(v.dims(), d) << header;
    EXPECT_LT(rssAnonBytes(), before + (32ull << 20)) << header << ": 64 MiB of voxels were copied";
    const std::uint64_t size = fs::file_size(tmp.file(data));
    pokeLastUint16(tmp.file(data), size, ++poke);
    EXPECT_EQ(v.value(v.voxelCount() - 1), double(poke)) << header << ": the volume does not see the file";
  }
  // Foreign byte order cannot be used in place: copied (and swapped), so the poke is not seen.
  writeText(tmp.file("big_endian.nhdr"), "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 4096 4096 2\nendian: big\n"
                                         "encoding: raw\ndata file: m.raw\n\n");
  const Volume swapped = readVolume(tmp.file("big_endian.nhdr"));
  const double last = swapped.value(swapped.voxelCount() - 1);
  pokeLastUint16(tmp.file("m.raw"), voxelBytes, 0);
  EXPECT_EQ(swapped.value(swapped.voxelCount() - 1), last);
}

TEST(BiggerThanMemory, SparseNiftiNrrdAndMetaImage) {
  TempDir tmp;
  const std::uint64_t avail = availableMemoryBytes();
  const Dims d = uint16DimsOver(avail + (4ull << 30));
  const std::uint64_t voxelBytes = std::uint64_t(d.count()) * 2;
  ASSERT_LE(d.nz, 32767);

  auto h = nifti1Header(std::int16_t(d.nx), std::int16_t(d.ny), std::int16_t(d.nz), 512, 16);
  writeBytes(tmp.file("big.nii"), h);
  extendSparse(tmp.file("big.nii"), h.size() + voxelBytes);
  expectMappedOrRefused(tmp.file("big.nii"), d);

  const std::string sizes = std::to_string(d.nx) + " " + std::to_string(d.ny) + " " + std::to_string(d.nz);
  writeText(tmp.file("big.nhdr"), "NRRD0004\ntype: ushort\ndimension: 3\nsizes: " + sizes +
                                      "\nendian: little\nencoding: raw\ndata file: big.raw\n\n");
  writeBytes(tmp.file("big.raw"), {});
  extendSparse(tmp.file("big.raw"), voxelBytes);
  expectMappedOrRefused(tmp.file("big.nhdr"), d);

  writeText(tmp.file("big.mhd"), "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
                                 "DimSize = " + sizes + "\nElementType = MET_USHORT\nElementDataFile = big.raw\n");
  expectMappedOrRefused(tmp.file("big.mhd"), d);
}

}  // namespace

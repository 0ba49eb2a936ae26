#pragma once
// Internal helpers shared by the volume and mesh readers/writers: checked file access,
// gzip/zlib streams, header-before-allocation checks, sample conversion, small text tools.
// Every failure becomes one typed surfwrap error naming the file.
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "surfwrap/core/progress.h"
#include "surfwrap/core/volume.h"

namespace surfwrap::detail {

// ---- files ---------------------------------------------------------------------------

/// "cannot open PATH: <strerror>" as an IoError, using the current errno.
[[noreturn]] void throwIoError(const std::string& what, const std::string& path);

/// A read-only FILE* with checked operations.
class InputFile {
public:
  explicit InputFile(const std::string& path);
  ~InputFile();
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  std::uint64_t size() const { return size_; }
  void seek(std::uint64_t offset);
  /// Reads up to n bytes; returns how many were read (short only at end of file).
  std::size_t readSome(void* dst, std::size_t n);
  /// Reads exactly n bytes or throws FormatError "truncated ...: `what`".
  void readExact(void* dst, std::size_t n, const char* what);
  /// The rest of the file from the current position.
  std::vector<std::uint8_t> readRest();
  /// One line without the trailing "\n" / "\r\n"; false at end of file.
  bool readLine(std::string& line);
  std::uint64_t tell();
  const std::string& path() const { return path_; }

private:
  std::FILE* f_ = nullptr;
  std::string path_;
  std::uint64_t size_ = 0;
};

/// A gzip stream read through zlib's gz* API (also passes plain files through).
class GzInputFile {
public:
  explicit GzInputFile(const std::string& path);
  ~GzInputFile();
  GzInputFile(const GzInputFile&) = delete;
  GzInputFile& operator=(const GzInputFile&) = delete;

  /// Reads up to n bytes; FormatError "corrupt gzip data in PATH: ..." on a bad stream.
  std::size_t readSome(void* dst, std::size_t n);
  /// Exactly n bytes, else FormatError "truncated gzip data in PATH ...".
  void readExact(void* dst, std::size_t n, const char* what);
  /// Skips n decompressed bytes.
  void skip(std::uint64_t n, const char* what);
  const std::string& path() const { return path_; }
  std::uint64_t compressedSize() const { return compressedSize_; }

private:
  void* gz_ = nullptr;  // gzFile
  std::string path_;
  std::uint64_t compressedSize_ = 0;
};

/// Writes the whole file at once; IoError with strerror on any failure (partial files removed).
void writeFileBytes(const std::string& path, const std::vector<std::string_view>& chunks);

/// gzip (gzipWrapper=true) or zlib (false) compression of a buffer.
std::vector<std::uint8_t> deflateBuffer(const void* src, std::size_t n, bool gzipWrapper);
/// Inflates a zlib or gzip stream (auto-detected) into exactly `expected` bytes at dst.
/// FormatError naming `path` if the stream is corrupt, short or too long.
void inflateInto(const std::uint8_t* src, std::size_t n, void* dst, std::size_t expected, const std::string& path);

// ---- header-before-allocation checks ---------------------------------------------------

/// Claimed voxel bytes must fit in the file: FormatError
/// "truncated: header claims N bytes of voxels, file holds M" (with path) otherwise.
void checkRawClaim(std::uint64_t claimed, std::uint64_t available, const std::string& path);
/// deflate cannot compress better than ~1032:1, so a compressed stream of `compressedBytes`
/// cannot hold more than that: refuses a lying header before allocating.
void checkCompressedClaim(std::uint64_t claimed, std::uint64_t compressedBytes, const std::string& path);
/// Dimensions must be positive and their product sane: FormatError otherwise.
Dims checkedDims(std::int64_t nx, std::int64_t ny, std::int64_t nz, const std::string& path);

// ---- samples ---------------------------------------------------------------------------

/// File sample types; the first five are kept natively, the others become float32.
enum class SampleType { UInt8, Int8, Int16, UInt16, Float32, Int32, UInt32, Int64, UInt64, Float64 };
std::size_t sampleSize(SampleType t);
const char* sampleTypeName(SampleType t);

struct SampleLayout {
  SampleType type = SampleType::UInt8;
  Dims dims;
  bool swapBytes = false;  ///< file byte order differs from the host
  double slope = 1.0;      ///< value = slope * stored + inter (NIfTI scl_*)
  double inter = 0.0;
};

/// Reads dims.count() samples through `read(dst, bytes)` (which must deliver exactly that
/// many bytes or throw) into a Volume of the native type, or float32 when the type is not
/// native or slope/inter are non-trivial. `note` receives e.g. "int32 converted to float32".
/// Calls checkAllocation before allocating anything.
Volume readSamples(const SampleLayout& layout, const std::function<void(void*, std::size_t)>& read,
                   std::string& note, const std::string& path, Progress* progress);

/// Reads the voxel payload of a header+data format (NRRD, MetaImage) from `dataPath`:
/// raw at `offset` (kFromEnd = the last claimed bytes of the file) or a zlib/gzip stream
/// starting there. Checks the claim against the file before allocating.
constexpr std::uint64_t kFromEnd = ~std::uint64_t(0);
Volume readPayload(const std::string& dataPath, std::uint64_t offset, bool compressed, const SampleLayout& layout,
                   std::string& note, Progress* progress);

/// Byte-swaps `count` elements of `size` bytes in place.
void swapBytes(void* data, std::size_t count, std::size_t size);
inline bool hostIsLittleEndian() {
  const std::uint16_t one = 1;
  return *reinterpret_cast<const std::uint8_t*>(&one) == 1;
}

// ---- text ----------------------------------------------------------------------------

std::string trim(std::string_view s);
std::string toLower(std::string_view s);
std::vector<std::string> splitWhitespace(std::string_view s);
/// Parses all whitespace/comma separated numbers of `text`; FormatError naming `what` and `path`.
std::vector<double> parseNumbers(std::string_view text, const std::string& what, const std::string& path);
/// Exactly one number (no NaN); FormatError naming `what` and `path` otherwise.
double parseOneNumber(std::string_view text, const std::string& what, const std::string& path);
/// A whole number in [lo, hi]; FormatError otherwise (no NaN, no 1e300 cast to an integer).
std::int64_t parseWholeNumber(std::string_view text, std::int64_t lo, std::int64_t hi, const std::string& what,
                              const std::string& path);
/// Folder part of a path ("" → ".").
std::string parentDir(const std::string& path);
/// `name` relative to the folder of `headerPath` unless absolute.
std::string resolveRelative(const std::string& headerPath, const std::string& name);
/// Shortest text that reads back as the same double.
std::string formatDouble(double v);

/// Survey numbering as one text field "NAME FIRST STEP UNIT" ('-' for an empty name/unit),
/// kept by our NRRD and MetaImage writers so seismic numbering survives a round trip.
std::string axisNumberingText(const AxisNumbering& axis);
/// False (axis untouched) if the text is not in that form.
bool parseAxisNumbering(const std::string& text, AxisNumbering& axis);

/// LPS <-> RAS: negate the first two world rows (the same matrix both ways).
glm::dmat4 flipLpsRas(const glm::dmat4& m);

}  // namespace surfwrap::detail

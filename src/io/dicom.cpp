// DICOM series reader through GDCM: a folder (searched recursively) holding exactly one
// image series, or the series named by VolumeReadOptions::dicomSeriesUid.
//
// Geometry comes from the raw attributes, not from GDCM's derived spacing:
// slices are sorted by their position along the slice normal (row x column direction of
// ImageOrientationPatient), the slice step is the mean ImagePositionPatient difference
// (SliceThickness and SpacingBetweenSlices are ignored: they are often wrong), in-plane
// spacing is PixelSpacing. Non-uniform slice gaps are refused (a missing slice would
// otherwise silently stretch the anatomy). World = RAS (DICOM LPS with x, y negated), as
// for NIfTI.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <vector>

#include <gdcmDirectory.h>
#include <gdcmPixmap.h>
#include <gdcmPixmapReader.h>
#include <gdcmScanner.h>
#include <gdcmTag.h>
#include <gdcmTrace.h>

#include "formats.h"
#include "surfwrap/io/dicom_series.h"

namespace surfwrap::detail {
namespace {

const gdcm::Tag kSeriesUid(0x0020, 0x000e), kSeriesDescription(0x0008, 0x103e), kPosition(0x0020, 0x0032),
    kOrientation(0x0020, 0x0037), kPixelSpacing(0x0028, 0x0030), kRows(0x0028, 0x0010), kColumns(0x0028, 0x0011),
    kFrames(0x0028, 0x0008), kSlope(0x0028, 0x1053), kIntercept(0x0028, 0x1052), kBitsStored(0x0028, 0x0101),
    kBitsAllocated(0x0028, 0x0100), kPixelRepresentation(0x0028, 0x0103), kSamplesPerPixel(0x0028, 0x0002),
    kImagerPixelSpacing(0x0018, 0x1164), kHighBit(0x0028, 0x0102), kSpacingBetween(0x0018, 0x0088);

// GDCM reports recoverable problems (e.g. incomplete pixel data, which it zero-pads) on
// stderr; library code must stay silent, so its messages go to a sink we inspect.
std::mutex& gdcmMutex() {
  static std::mutex m;
  return m;
}
std::ostringstream& gdcmSink() {
  static std::ostringstream sink;
  static std::once_flag once;
  std::call_once(once, [] {
    gdcm::Trace::SetDebug(false);
    gdcm::Trace::SetWarning(true);
    gdcm::Trace::SetError(true);
    gdcm::Trace::SetDebugStream(sink);
    gdcm::Trace::SetWarningStream(sink);
    gdcm::Trace::SetErrorStream(sink);
  });
  return sink;
}

// GDCM (as built by Debian) asserts, i.e. aborts, on some malformed files: a data set
// truncated before the pixel data sends its reader into a fallback path that asserts on
// the failed stream. Before GDCM sees a file we walk its part 10 structure ourselves:
// 128-byte preamble, "DICM", group 0002 (explicit VR little endian), then the data set
// element by element (sequences and encapsulated pixel data included), every length
// inside the file.
class Part10Walker {
public:
  explicit Part10Walker(std::string bytes) : b_(std::move(bytes)) {}

  // "" when fine, "not DICOM" without the magic, else what is wrong.
  std::string check() {
    if (b_.size() < 132 || b_.compare(128, 4, "DICM") != 0) return "not DICOM";
    std::uint64_t pos = 132;
    std::string syntax;
    bool any = false;
    while (pos + 8 <= b_.size() && u16(pos) == 0x0002) {
      Element e;
      if (!readElement(pos, true, e)) return "truncated or malformed file meta header";
      if (e.length == kUndefined) return "malformed file meta header (undefined length)";
      if (e.valuePos + e.length > b_.size()) return "truncated file meta header";
      if (e.element == 0x0010) syntax = b_.substr(std::size_t(e.valuePos), std::size_t(e.length));
      pos = e.valuePos + e.length;
      any = true;
    }
    if (!any) return "no file meta header";
    if (pos + 8 > b_.size()) return "no data set after the file meta header (truncated)";
    while (!syntax.empty() && (syntax.back() == '\0' || syntax.back() == ' ')) syntax.pop_back();
    if (syntax == "1.2.840.10008.1.2.1.99" || syntax == "1.2.840.10008.1.2.2") return "";  // deflated / big endian: GDCM's job
    explicit_ = syntax != "1.2.840.10008.1.2";
    return walk(pos, b_.size(), false) ? "" : "truncated or malformed data set";
  }

private:
  static constexpr std::uint64_t kUndefined = 0xffffffffu;
  struct Element {
    unsigned group = 0, element = 0;
    std::uint64_t length = 0, valuePos = 0;
    bool sequence = false;
  };
  unsigned u16(std::uint64_t p) const { return std::uint8_t(b_[p]) | (unsigned(std::uint8_t(b_[p + 1])) << 8); }
  std::uint64_t u32(std::uint64_t p) const { return std::uint64_t(u16(p)) | (std::uint64_t(u16(p + 2)) << 16); }

  bool readElement(std::uint64_t pos, bool explicitVr, Element& e) const {
    if (pos + 8 > b_.size()) return false;
    e.group = u16(pos);
    e.element = u16(pos + 2);
    if (e.group == 0xfffe || !explicitVr) {  // items and delimiters never carry a VR
      e.length = u32(pos + 4);
      e.valuePos = pos + 8;
      e.sequence = e.length == kUndefined;
      return true;
    }
    const std::string vr = b_.substr(std::size_t(pos + 4), 2);
    static const std::string kValid =
        "AE AS AT CS DA DS DT FL FD IS LO LT OB OD OF OL OV OW PN SH SL SQ SS ST SV TM UC UI UL UN UR US UT UV";
    static const std::string kLong = "OB OD OF OL OV OW SQ SV UC UN UR UT UV";  // 4-byte lengths
    if (vr.size() != 2 || !std::isupper(static_cast<unsigned char>(vr[0])) ||
        !std::isupper(static_cast<unsigned char>(vr[1])) || kValid.find(vr) == std::string::npos)
      return false;
    const bool longForm = kLong.find(vr) != std::string::npos;
    const char a = vr[0], c = vr[1];
    if (longForm) {
      if (pos + 12 > b_.size()) return false;
      e.length = u32(pos + 8);
      e.valuePos = pos + 12;
    } else {
      e.length = u16(pos + 6);
      e.valuePos = pos + 8;
    }
    e.sequence = (a == 'S' && c == 'Q') || e.length == kUndefined;
    return true;
  }

  // Elements in [pos, end); with `untilDelimiter` stops after an item delimiter.
  bool walk(std::uint64_t pos, std::uint64_t end, bool untilDelimiter, std::uint64_t* stop = nullptr, int depth = 0) {
    if (depth > 64) return false;
    while (pos < end) {
      Element e;
      if (!readElement(pos, explicit_, e)) return false;
      if (e.group == 0xfffe && e.element == 0xe00d) {  // item delimiter
        if (stop) *stop = e.valuePos;
        return untilDelimiter;
      }
      const bool pixelData = e.group == 0x7fe0 && e.element == 0x0010 && depth == 0 && !untilDelimiter;
      if (pixelData) pixelBytes = e.length == kUndefined ? -1 : std::int64_t(std::min(e.length, end - e.valuePos));
      if (e.length == kUndefined) {
        if (!walkItems(e.valuePos, end, pos, depth, false)) return false;
        continue;
      }
      // Beyond the end (pixel data included: GDCM would allocate the declared length
      // and zero-pad, gigabytes for a corrupt length).
      if (e.valuePos + e.length > end) return false;
      if (e.sequence && e.length > 0) {
        std::uint64_t unused = 0;
        if (!walkItems(e.valuePos, e.valuePos + e.length, unused, depth, true)) return false;
      }
      pos = e.valuePos + e.length;
    }
    return !untilDelimiter;
  }

  // Items of a sequence (or fragments of encapsulated pixel data) from pos; a defined
  // range ends at `end`, an undefined one at the sequence delimiter. Sets `next`.
  bool walkItems(std::uint64_t pos, std::uint64_t end, std::uint64_t& next, int depth, bool definedLength) {
    while (pos < end) {
      Element item;
      if (!readElement(pos, false, item) || item.group != 0xfffe) return false;
      if (item.element == 0xe0dd) {  // sequence delimiter
        next = item.valuePos;
        return true;
      }
      if (item.element != 0xe000) return false;
      if (item.length == kUndefined) {
        std::uint64_t after = 0;
        if (!walk(item.valuePos, b_.size(), true, &after, depth + 1)) return false;
        pos = after;
      } else {
        if (item.valuePos + item.length > end) return false;
        pos = item.valuePos + item.length;
      }
    }
    next = pos;
    return definedLength && pos == end;  // an undefined length must end with its delimiter
  }

public:
  /// Bytes of native pixel data present in the file; -1 when encapsulated (compressed)
  /// or not walked; 0 without pixel data.
  std::int64_t pixelBytes = 0;

private:
  std::string b_;
  bool explicit_ = true;
};

struct Part10Check {
  std::string problem;
  std::int64_t pixelBytes = -1;
};

Part10Check checkPart10(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return {"cannot be opened", -1};
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Part10Walker walker(std::move(bytes));
  Part10Check result;
  result.problem = walker.check();
  result.pixelBytes = walker.pixelBytes;
  return result;
}

std::string where(const std::string& folder) { return "DICOM folder '" + folder + "': "; }

std::string trim(const char* s) {
  if (!s) return {};
  std::string t(s);
  while (!t.empty() && (t.back() == ' ' || t.back() == '\0')) t.pop_back();
  while (!t.empty() && t.front() == ' ') t.erase(t.begin());
  return t;
}

// Multi-valued decimal string "a\b\c".
std::vector<double> numbers(const char* s) {
  std::vector<double> out;
  if (!s) return out;
  const std::string t(s);
  std::size_t start = 0;
  while (start <= t.size()) {
    const std::size_t end = std::min(t.find('\\', start), t.size());
    const std::string part = t.substr(start, end - start);
    char* stop = nullptr;
    const double v = std::strtod(part.c_str(), &stop);
    if (stop != part.c_str()) out.push_back(v);
    start = end + 1;
  }
  return out;
}

double number(const char* s, double fallback) {
  const auto v = numbers(s);
  return v.empty() ? fallback : v.front();
}

struct Slice {
  std::string file;
  glm::dvec3 position{0.0};  // ImagePositionPatient, LPS mm
  double along = 0.0;        // position along the slice normal
  double slope = 1.0, intercept = 0.0;
};

// Returns false (and leaves the slice partly written) when a value does not fit T.
template <class T> bool storeSlice(T* out, const char* buffer, std::size_t count, gdcm::PixelFormat::ScalarType st,
                                   double slope, double intercept) {
  bool fits = true;
  auto put = [&](auto* in) {
    for (std::size_t n = 0; n < count; ++n) {
      const double v = double(in[n]) * slope + intercept;
      if constexpr (std::is_floating_point_v<T>) {
        out[n] = T(v);
      } else {
        if (v < double(std::numeric_limits<T>::min()) || v > double(std::numeric_limits<T>::max())) fits = false;
        out[n] = T(std::lround(v));
      }
    }
  };
  switch (st) {
    case gdcm::PixelFormat::UINT8: put(reinterpret_cast<const std::uint8_t*>(buffer)); break;
    case gdcm::PixelFormat::INT8: put(reinterpret_cast<const std::int8_t*>(buffer)); break;
    case gdcm::PixelFormat::UINT16: put(reinterpret_cast<const std::uint16_t*>(buffer)); break;
    case gdcm::PixelFormat::INT16: put(reinterpret_cast<const std::int16_t*>(buffer)); break;
    case gdcm::PixelFormat::UINT32: put(reinterpret_cast<const std::uint32_t*>(buffer)); break;
    case gdcm::PixelFormat::INT32: put(reinterpret_cast<const std::int32_t*>(buffer)); break;
    case gdcm::PixelFormat::FLOAT32: put(reinterpret_cast<const float*>(buffer)); break;
    case gdcm::PixelFormat::FLOAT64: put(reinterpret_cast<const double*>(buffer)); break;
    default: throw UnsupportedError(std::string("DICOM pixel type ") + gdcm::PixelFormat(st).GetScalarTypeAsString() + " is not supported");
  }
  return fits;
}

// Output type: integral rescale keeps integers; the stored range (BitsStored,
// PixelRepresentation) picks uint8 / int16 / uint16. When that range cannot fit (signed
// 16-bit CT with intercept -1024) int16 is tried and the reader upgrades to float32 on
// the first value that does not fit. Non-integral rescale gives float32.
VoxelType chooseType(const std::vector<Slice>& slices, int bitsStored, bool isSigned, int bitsAllocated) {
  bool integral = bitsAllocated <= 16;
  double lo = 1e300, hi = -1e300;
  const double storedLo = isSigned ? -std::ldexp(1.0, bitsStored - 1) : 0.0;
  const double storedHi = isSigned ? std::ldexp(1.0, bitsStored - 1) - 1 : std::ldexp(1.0, bitsStored) - 1;
  for (const auto& s : slices) {
    integral = integral && s.slope == std::round(s.slope) && s.intercept == std::round(s.intercept);
    const double a = storedLo * s.slope + s.intercept, b = storedHi * s.slope + s.intercept;
    lo = std::min({lo, a, b});
    hi = std::max({hi, a, b});
  }
  if (!integral) return VoxelType::Float32;
  if (bitsAllocated == 8 && lo >= 0 && hi <= 255) return VoxelType::UInt8;
  if (lo >= -32768 && hi <= 32767) return VoxelType::Int16;
  if (lo >= 0 && hi <= 65535) return VoxelType::UInt16;
  return VoxelType::Int16;
}

// Converts the slices read so far to float32 (the optimistic integer type overflowed).
Volume toFloat(const Volume& v) {
  Volume f(v.dims(), VoxelType::Float32);
  float* out = f.data<float>();
  for (std::int64_t n = 0; n < v.voxelCount(); ++n) out[n] = float(v.value(n));
  return f;
}

// The DICOM files of a folder (recursively), each checked by the part 10 walker before
// GDCM sees it; throws for a missing folder, no files, no DICOM, or a corrupt file.
struct FolderFiles {
  gdcm::Directory::FilenamesType files;
  std::map<std::string, std::int64_t> pixelBytesOf;  // native pixel bytes present per file
};

FolderFiles dicomFilesIn(const std::string& folder) {
  namespace fs = std::filesystem;
  gdcm::Directory dir;
  dir.Load(folder, true);
  FolderFiles out;
  std::size_t seen = 0;
  for (const auto& f : dir.GetFilenames()) {
    if (fs::path(f).filename() == "DICOMDIR") continue;
    ++seen;
    const Part10Check check = checkPart10(f);
    if (check.problem == "not DICOM") continue;  // notes, thumbnails, pre-part-10 files
    if (!check.problem.empty()) throw FormatError(where(folder) + f + ": " + check.problem);
    out.files.push_back(f);
    out.pixelBytesOf[f] = check.pixelBytes;
  }
  if (seen == 0) throw FormatError(where(folder) + "holds no files");
  if (out.files.empty())
    throw FormatError(where(folder) + "holds no DICOM images (" + std::to_string(seen) + " files checked)");
  return out;
}

// Images (files with Rows/Columns) grouped by series UID; other DICOM objects are ignored.
std::map<std::string, std::vector<std::string>> groupBySeries(const std::string& folder, gdcm::Scanner& scanner,
                                                              const gdcm::Directory::FilenamesType& files) {
  std::map<std::string, std::vector<std::string>> series;
  for (const auto& f : files) {
    if (!scanner.IsKey(f.c_str())) continue;
    if (!scanner.GetValue(f.c_str(), kRows) || !scanner.GetValue(f.c_str(), kColumns)) continue;
    series[trim(scanner.GetValue(f.c_str(), kSeriesUid))].push_back(f);
  }
  if (series.empty())
    throw FormatError(where(folder) + "holds no DICOM images (" + std::to_string(files.size()) + " files checked)");
  return series;
}

}  // namespace

static Volume readDicomUnguarded(const std::string& folder, const VolumeReadOptions& options, Progress* progress) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) throw IoError(where(folder) + "not a folder");
  const std::lock_guard<std::mutex> lock(gdcmMutex());
  std::ostringstream& sink = gdcmSink();
  reportProgress(progress, 0.0, "Scanning DICOM folder");

  FolderFiles found = dicomFilesIn(folder);
  const gdcm::Directory::FilenamesType& files = found.files;
  std::map<std::string, std::int64_t>& pixelBytesOf = found.pixelBytesOf;

  gdcm::Scanner scanner;
  for (const gdcm::Tag& t : {kSeriesUid, kSeriesDescription, kPosition, kOrientation, kPixelSpacing, kRows, kColumns,
                             kFrames, kSlope, kIntercept, kBitsStored, kBitsAllocated, kPixelRepresentation,
                             kSamplesPerPixel, kImagerPixelSpacing, kHighBit, kSpacingBetween})
    scanner.AddTag(t);
  if (!scanner.Scan(files)) throw IoError(where(folder) + "cannot scan the files");

  std::map<std::string, std::vector<std::string>> series = groupBySeries(folder, scanner, files);
  auto describe = [&](const std::string& uid, const std::vector<std::string>& group) {
    return (uid.empty() ? std::string("(no series UID)") : uid) + " '" +
           trim(scanner.GetValue(group.front().c_str(), kSeriesDescription)) + "' (" + std::to_string(group.size()) +
           " files)";
  };
  std::string chosen;
  if (!options.dicomSeriesUid.empty()) {
    if (!series.count(options.dicomSeriesUid)) {
      std::string list;
      for (const auto& [uid, group] : series) list += (list.empty() ? "" : "; ") + describe(uid, group);
      throw ValueError(where(folder) + "no series " + options.dicomSeriesUid + "; it holds " + list);
    }
    chosen = options.dicomSeriesUid;
  } else if (series.size() > 1) {
    std::string list;
    for (const auto& [uid, group] : series) list += (list.empty() ? "" : "; ") + describe(uid, group);
    throw FormatError(where(folder) + "holds " + std::to_string(series.size()) +
                      " series, choose one by its UID: " + list);
  } else {
    chosen = series.begin()->first;
  }
  const std::vector<std::string>& names = series[chosen];
  const char* first = names.front().c_str();

  // Per-series constants, checked on every slice.
  const int rows = int(number(scanner.GetValue(first, kRows), 0)), cols = int(number(scanner.GetValue(first, kColumns), 0));
  if (rows <= 0 || cols <= 0) throw FormatError(where(folder) + "image size " + std::to_string(cols) + " x " + std::to_string(rows) + " in " + names.front());
  if (int(number(scanner.GetValue(first, kSamplesPerPixel), 1)) != 1)
    throw UnsupportedError(where(folder) + "colour images (SamplesPerPixel > 1) are not supported");
  const int frames = int(number(scanner.GetValue(first, kFrames), 1));
  if (frames > 1 && names.size() > 1)
    throw UnsupportedError(where(folder) + "a series of several multi-frame files is not supported");
  const std::vector<double> iop = numbers(scanner.GetValue(first, kOrientation));
  if (iop.size() != 6) throw FormatError(where(folder) + names.front() + " has no valid ImageOrientationPatient");
  const glm::dvec3 rowDir = glm::normalize(glm::dvec3(iop[0], iop[1], iop[2]));
  const glm::dvec3 colDir = glm::normalize(glm::dvec3(iop[3], iop[4], iop[5]));
  const glm::dvec3 normal = glm::normalize(glm::cross(rowDir, colDir));
  std::vector<double> spacing = numbers(scanner.GetValue(first, kPixelSpacing));
  if (spacing.size() != 2) spacing = numbers(scanner.GetValue(first, kImagerPixelSpacing));
  if (spacing.size() != 2 || spacing[0] <= 0 || spacing[1] <= 0) spacing = {1.0, 1.0};  // documented fallback
  const int bitsAllocated = int(number(scanner.GetValue(first, kBitsAllocated), 16));
  const int bitsStored = int(number(scanner.GetValue(first, kBitsStored), bitsAllocated));
  const bool isSigned = int(number(scanner.GetValue(first, kPixelRepresentation), 0)) == 1;

  std::vector<Slice> slices;
  for (const auto& f : names) {
    const char* c = f.c_str();
    if (int(number(scanner.GetValue(c, kRows), 0)) != rows || int(number(scanner.GetValue(c, kColumns), 0)) != cols)
      throw FormatError(where(folder) + f + " is " + trim(scanner.GetValue(c, kColumns)) + " x " +
                        trim(scanner.GetValue(c, kRows)) + " pixels, the series is " + std::to_string(cols) + " x " +
                        std::to_string(rows));
    const std::vector<double> o = numbers(scanner.GetValue(c, kOrientation));
    if (o.size() != 6) throw FormatError(where(folder) + f + " has no valid ImageOrientationPatient");
    // Pixel description: GDCM asserts (aborts) on some impossible combinations.
    const int allocated = int(number(scanner.GetValue(c, kBitsAllocated), -1));
    const int stored = int(number(scanner.GetValue(c, kBitsStored), allocated));
    const int highBit = int(number(scanner.GetValue(c, kHighBit), stored - 1));
    const int representation = int(number(scanner.GetValue(c, kPixelRepresentation), 0));
    const int samples = int(number(scanner.GetValue(c, kSamplesPerPixel), 1));
    if (allocated != bitsAllocated || stored != bitsStored || (representation == 1) != isSigned)
      throw FormatError(where(folder) + f + " has another pixel format than " + names.front());
    if ((allocated != 8 && allocated != 16 && allocated != 32) || stored < 1 || stored > allocated || highBit < 0 ||
        highBit >= allocated || (representation != 0 && representation != 1))
      throw FormatError(where(folder) + f + ": invalid pixel description (BitsAllocated " + std::to_string(allocated) +
                        ", BitsStored " + std::to_string(stored) + ", HighBit " + std::to_string(highBit) +
                        ", PixelRepresentation " + std::to_string(representation) + ")");
    if (samples != 1) throw UnsupportedError(where(folder) + "colour images (SamplesPerPixel > 1) are not supported");
    // A header claiming more pixels than the file holds is refused before allocating.
    const std::uint64_t claimed = std::uint64_t(rows) * std::uint64_t(cols) * std::uint64_t(std::max(frames, 1)) *
                                  std::uint64_t(allocated / 8);
    const std::int64_t present = pixelBytesOf.count(f) ? pixelBytesOf[f] : -1;
    if (present >= 0 && std::uint64_t(present) < claimed)
      throw FormatError(where(folder) + f + ": the header claims " + std::to_string(claimed) +
                        " bytes of pixel data, the file holds " + std::to_string(present) + " (truncated or corrupt)");
    for (int n = 0; n < 6; ++n)
      if (std::abs(o[std::size_t(n)] - iop[std::size_t(n)]) > 1e-4)
        throw FormatError(where(folder) + f + " has another slice orientation than " + names.front());
    const std::vector<double> p = numbers(scanner.GetValue(c, kPosition));
    if (p.size() != 3) throw FormatError(where(folder) + f + " has no valid ImagePositionPatient");
    Slice s;
    s.file = f;
    s.position = glm::dvec3(p[0], p[1], p[2]);
    s.along = glm::dot(s.position, normal);
    // Debian's GDCM asserts (aborts the program) on a Rescale Intercept whose Rescale Slope
    // is missing or empty (fuzz_dicom crash-893a495c): refuse such a slice first.
    if (scanner.GetValue(c, kIntercept) && numbers(scanner.GetValue(c, kSlope)).empty())
      throw FormatError(where(folder) + f + " has a Rescale Intercept but no Rescale Slope");
    s.slope = number(scanner.GetValue(c, kSlope), 1.0);
    if (s.slope == 0.0) s.slope = 1.0;
    s.intercept = number(scanner.GetValue(c, kIntercept), 0.0);
    slices.push_back(s);
  }
  std::sort(slices.begin(), slices.end(), [](const Slice& a, const Slice& b) { return a.along < b.along; });

  // Slice step from the positions; uniform within 1% (or 0.01 mm).
  const std::size_t n = slices.size();
  glm::dvec3 step = normal;  // single slice or multi-frame: filled below
  if (n > 1) {
    const double mean = (slices.back().along - slices.front().along) / double(n - 1);
    for (std::size_t s = 1; s < n; ++s)
      if (slices[s].along - slices[s - 1].along < 1e-3)
        throw FormatError(where(folder) + slices[s - 1].file + " and " + slices[s].file +
                          " lie at the same position along the slice normal (several volumes in one series: echoes, "
                          "phases or time points?)");
    for (std::size_t s = 1; s < n; ++s) {
      const double gap = slices[s].along - slices[s - 1].along;
      if (std::abs(gap - mean) > std::max(0.01, 0.01 * mean)) {
        std::ostringstream msg;
        msg << where(folder) << "slice spacing is not uniform: " << gap << " mm between " << slices[s - 1].file
            << " and " << slices[s].file << " but " << mean << " mm on average (a missing slice?)";
        throw FormatError(msg.str());
      }
    }
    step = (slices.back().position - slices.front().position) / double(n - 1);  // keeps gantry tilt
  }

  const std::int64_t nz = frames > 1 ? frames : std::int64_t(n);
  const VoxelType type = chooseType(slices, bitsStored, isSigned, bitsAllocated);
  const std::uint64_t sliceVoxels = std::uint64_t(rows) * std::uint64_t(cols);
  checkAllocation(sliceVoxels * std::uint64_t(nz) * voxelSize(type),
                  "DICOM volume of " + std::to_string(cols) + " x " + std::to_string(rows) + " x " + std::to_string(nz));
  Volume vol(Dims{cols, rows, nz}, type);

  std::vector<char> buffer;
  for (std::size_t s = 0; s < n; ++s) {
    reportProgress(progress, double(s) / double(n), "Reading DICOM slices");
    // PixmapReader, not ImageReader: the latter asserts (aborts) on a missing or zero
    // RescaleSlope; rescaling is ours anyway (from the scanned attributes).
    gdcm::PixmapReader reader;
    reader.SetFileName(slices[s].file.c_str());
    sink.str("");
    if (!reader.Read()) throw FormatError(where(folder) + "cannot read the image in " + slices[s].file);
    const gdcm::Pixmap& img = reader.GetPixmap();
    if (sink.str().find("Incomplete Pixel Data") != std::string::npos)
      throw FormatError(where(folder) + slices[s].file + ": pixel data is incomplete (truncated file)");
    const std::uint64_t expect = sliceVoxels * std::uint64_t(frames > 1 ? frames : 1);
    if (img.GetDimension(0) != unsigned(cols) || img.GetDimension(1) != unsigned(rows))
      throw FormatError(where(folder) + slices[s].file + ": pixel data size differs from Rows/Columns");
    const gdcm::PixelFormat pf = img.GetPixelFormat();
    if (pf.GetSamplesPerPixel() != 1) throw UnsupportedError(where(folder) + "colour images are not supported");
    const unsigned long length = img.GetBufferLength();
    if (std::uint64_t(length) < expect * pf.GetPixelSize())
      throw FormatError(where(folder) + slices[s].file + ": pixel data is shorter than the image (truncated?)");
    buffer.resize(length);
    if (!img.GetBuffer(buffer.data()))
      throw FormatError(where(folder) + "cannot decode the pixel data of " + slices[s].file +
                        " (truncated, or a compression this GDCM build lacks)");
    if (frames > 1) {  // one multi-frame file: GDCM gives the frame geometry
      const double between = number(scanner.GetValue(slices[s].file.c_str(), kSpacingBetween), 0.0);
      step = normal * (between > 0 ? between : 1.0);
    }
    const std::size_t count = std::size_t(expect);
    const std::int64_t offset = std::int64_t(s) * std::int64_t(sliceVoxels);
    auto store = [&](auto* out) {
      return storeSlice(out + offset, buffer.data(), count, pf.GetScalarType(), slices[s].slope, slices[s].intercept);
    };
    if (!vol.visit(store)) {
      checkAllocation(std::uint64_t(vol.voxelCount()) * sizeof(float), "float32 copy of the DICOM volume");
      vol = toFloat(vol);
      vol.visit(store);
    }
  }

  // LPS index-to-world, then RAS (negate x and y) to match NIfTI.
  glm::dmat4 lps(1.0);
  lps[0] = glm::dvec4(rowDir * spacing[1], 0.0);  // i runs along a row: column spacing
  lps[1] = glm::dvec4(colDir * spacing[0], 0.0);  // j runs down a column: row spacing
  lps[2] = glm::dvec4(step, 0.0);
  lps[3] = glm::dvec4(slices.front().position, 1.0);
  glm::dmat4 ras = lps;
  for (int c = 0; c < 4; ++c) ras[c][0] = -lps[c][0], ras[c][1] = -lps[c][1];
  vol.setIndexToWorld(ras);
  auto& axes = vol.axes();
  axes[0] = AxisNumbering{0, 1, "Column", ""};
  axes[1] = AxisNumbering{0, 1, "Row", ""};
  axes[2] = AxisNumbering{0, 1, "Slice", ""};
  vol.format = "DICOM";
  vol.sourcePath = folder;
  reportProgress(progress, 1.0, "Reading DICOM slices");
  return vol;
}

// GDCM throws its own exceptions (std::exception) on some corrupt files: one typed error.
Volume readDicomSeries(const std::string& folder, const VolumeReadOptions& options, Progress* progress) {
  try {
    return readDicomUnguarded(folder, options, progress);
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw ResourceError(where(folder) + "out of memory (corrupt image sizes?)");
  } catch (const std::exception& e) {
    throw FormatError(where(folder) + "corrupt DICOM data (" + e.what() + ")");
  }
}

Volume readDicomSeries(const std::string& folder, Progress* progress) {
  return readDicomSeries(folder, VolumeReadOptions{}, progress);
}

}  // namespace surfwrap::detail

namespace surfwrap {

static std::vector<DicomSeriesInfo> listDicomSeriesUnguarded(const std::string& folder) {
  using namespace detail;
  std::error_code ec;
  if (!std::filesystem::is_directory(folder, ec)) throw IoError(where(folder) + "not a folder");
  const std::lock_guard<std::mutex> lock(gdcmMutex());
  gdcmSink();  // GDCM stays silent here too
  const FolderFiles found = dicomFilesIn(folder);
  gdcm::Scanner scanner;
  for (const gdcm::Tag& t : {kSeriesUid, kSeriesDescription, kRows, kColumns, kFrames}) scanner.AddTag(t);
  if (!scanner.Scan(found.files)) throw IoError(where(folder) + "cannot scan the files");
  std::vector<DicomSeriesInfo> out;
  for (const auto& [uid, group] : groupBySeries(folder, scanner, found.files)) {
    DicomSeriesInfo info;
    info.uid = uid;
    info.description = trim(scanner.GetValue(group.front().c_str(), kSeriesDescription));
    info.files = std::int64_t(group.size());
    for (const auto& f : group) info.images += std::max<std::int64_t>(1, std::int64_t(number(scanner.GetValue(f.c_str(), kFrames), 1)));
    out.push_back(std::move(info));
  }
  return out;
}

std::vector<DicomSeriesInfo> listDicomSeries(const std::string& folder) {
  try {
    return listDicomSeriesUnguarded(folder);
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw ResourceError(detail::where(folder) + "out of memory while scanning");
  } catch (const std::exception& e) {
    throw FormatError(detail::where(folder) + "corrupt DICOM data (" + e.what() + ")");
  }
}

}  // namespace surfwrap

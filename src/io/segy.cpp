// SEG-Y reader (post-stack 3D) through Debian's segyio 1.8.3 C API.
//
// segyio's own line/sorting helpers assume a complete, regularly sorted cube and mis-sort
// (or fail on) surveys with missing traces. We only use it for byte access and sample
// conversion and build our own (inline, crossline) -> trace index from every trace header:
// missing bins are zero-filled and masked in Volume::columnMask(), duplicates are refused.
// segyio asserts (aborts) on inconsistent sizes, so everything is validated before a read.
#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <sstream>
#include <vector>

#include <segyio/segy.h>

#include <fcntl.h>
#include <unistd.h>

#include "formats.h"
#include "io_util.h"
#include "mapped_file.h"
#include "volume_cache.h"

namespace surfwrap::detail {
namespace {

constexpr int kTextHeader = SEGY_TEXT_HEADER_SIZE;     // 3200
constexpr int kBinHeader = SEGY_BINARY_HEADER_SIZE;    // 400
constexpr int kTraceHeader = SEGY_TRACE_HEADER_SIZE;   // 240

struct SegyHandle {
  segy_file* fp = nullptr;
  ~SegyHandle() {
    if (fp) segy_close(fp);
  }
};

// Header buffers handed out by segyio are always big-endian (it swaps LSB files itself).
std::uint16_t be16u(const char* p) {
  return std::uint16_t((std::uint16_t(std::uint8_t(p[0])) << 8) | std::uint8_t(p[1]));
}
std::int16_t be16s(const char* p) { return std::int16_t(be16u(p)); }

// Byte positions are 1-based as in the standard; binary header bytes count from 3201.
std::uint16_t binU16(const char* bh, int byte) { return be16u(bh + (byte - kTextHeader - 1)); }
std::int16_t binS16(const char* bh, int byte) { return be16s(bh + (byte - kTextHeader - 1)); }
std::uint16_t trU16(const char* th, int byte) { return be16u(th + (byte - 1)); }

bool knownFormat(int code) { return code == 1 || code == 2 || code == 3 || code == 4 || code == 5 || code == 8; }

const char* formatName(int code) {
  switch (code) {
    case SEGY_IBM_FLOAT_4_BYTE: return "IBM float";
    case SEGY_SIGNED_INTEGER_4_BYTE: return "32-bit integer";
    case SEGY_SIGNED_SHORT_2_BYTE: return "16-bit integer";
    case SEGY_FIXED_POINT_WITH_GAIN_4_BYTE: return "fixed point with gain";
    case SEGY_IEEE_FLOAT_4_BYTE: return "IEEE float";
    case SEGY_SIGNED_CHAR_1_BYTE: return "8-bit integer";
    default: return "unknown";
  }
}

VoxelType voxelTypeFor(int code) {
  switch (code) {
    case SEGY_SIGNED_SHORT_2_BYTE: return VoxelType::Int16;
    case SEGY_SIGNED_CHAR_1_BYTE: return VoxelType::Int8;
    default: return VoxelType::Float32;  // IBM, IEEE and int32 samples
  }
}

std::string where(const std::string& path) { return "SEG-Y '" + path + "': "; }

// Coordinate scalar (byte 71): 0 = 1, positive multiplies, negative divides.
double applyScalar(std::int32_t value, std::int32_t scalar) {
  if (scalar == 0) return double(value);
  return scalar > 0 ? double(value) * scalar : double(value) / double(-scalar);
}

// One regular numbering (inline or crossline): first, step and count from the live
// values. The step is the gcd of the gaps so missing lines just leave holes.
struct Progression {
  std::int64_t first = 0, step = 1, count = 1, last = 0;
};

Progression progressionOf(std::vector<std::int32_t> values) {
  std::sort(values.begin(), values.end());
  values.erase(std::unique(values.begin(), values.end()), values.end());
  Progression p;
  p.first = values.front();
  p.last = values.back();
  std::int64_t g = 0;
  for (std::size_t n = 1; n < values.size(); ++n) g = std::gcd(g, std::int64_t(values[n]) - values[n - 1]);
  p.step = g > 0 ? g : 1;
  p.count = (p.last - p.first) / p.step + 1;
  return p;
}

// Least-squares fit of world = origin + i*a + j*b over the live traces (thesis: the
// survey grid is affine). Degenerate surveys (one line) get the missing axis
// perpendicular to the known one with the same length.
void fitWorld(const std::vector<glm::dvec2>& ij, const std::vector<glm::dvec2>& xy, glm::dvec2& origin,
              glm::dvec2& axisI, glm::dvec2& axisJ) {
  origin = glm::dvec2(0.0);
  axisI = glm::dvec2(1.0, 0.0);
  axisJ = glm::dvec2(0.0, 1.0);
  const std::size_t n = ij.size();
  if (n == 0) return;
  glm::dvec2 mean(0.0), meanXY(0.0);
  for (std::size_t t = 0; t < n; ++t) mean += ij[t], meanXY += xy[t];
  mean /= double(n);
  meanXY /= double(n);
  double sii = 0, sjj = 0, sij = 0;
  glm::dvec2 six(0.0), sjx(0.0);  // sums of (i - mean_i) * (x,y) etc.
  for (std::size_t t = 0; t < n; ++t) {
    const glm::dvec2 d = ij[t] - mean, w = xy[t] - meanXY;
    sii += d.x * d.x, sjj += d.y * d.y, sij += d.x * d.y;
    six += d.x * w, sjx += d.y * w;
  }
  const double det = sii * sjj - sij * sij;
  const double scale = std::max(sii, sjj);
  if (scale > 0 && det > 1e-9 * scale * scale) {
    axisI = (six * sjj - sjx * sij) / det;
    axisJ = (sjx * sii - six * sij) / det;
  } else if (sjj > 0) {  // a single inline: only the crossline axis is known
    axisJ = sjx / sjj;
    axisI = glm::dvec2(axisJ.y, -axisJ.x);
  } else if (sii > 0) {  // a single crossline
    axisI = six / sii;
    axisJ = glm::dvec2(-axisI.y, axisI.x);
  }
  if (glm::length(axisI) == 0.0 || glm::length(axisJ) == 0.0) {  // coordinates all equal
    axisI = glm::dvec2(1.0, 0.0);
    axisJ = glm::dvec2(0.0, 1.0);
  }
  origin = meanXY - axisI * mean.x - axisJ * mean.y;
}

// Converts one native trace (after segy_to_native) into the voxel type.
template <class T> void stageTrace(T* out, const void* native, int format, int ns) {
  if constexpr (std::is_same_v<T, float>) {
    if (format == SEGY_SIGNED_INTEGER_4_BYTE) {
      const auto* in = static_cast<const std::int32_t*>(native);
      for (int k = 0; k < ns; ++k) out[k] = float(in[k]);
      return;
    }
  }
  std::memcpy(out, native, std::size_t(ns) * sizeof(T));
}

// Scatters a batch of staged traces (trace-major) into the sample-major volume. A trace
// is a column with stride nx*ny, so writing trace by trace misses the cache on every
// sample; blocks of one cache line of samples over the whole batch reuse the lines of
// neighbouring traces (a tiled transpose).
template <class T>
void scatterBatch(T* volume, const T* staged, const std::int64_t* columns, int count, int ns, std::int64_t plane) {
  constexpr int kBlock = int(64 / sizeof(T));
  for (int k0 = 0; k0 < ns; k0 += kBlock) {
    const int k1 = std::min(ns, k0 + kBlock);
    for (int b = 0; b < count; ++b) {
      const T* src = staged + std::int64_t(b) * ns;
      T* dst = volume + columns[b];
      for (int k = k0; k < k1; ++k) dst[k * plane] = src[k];
    }
  }
}

// Raw access to the trace data with large sequential reads (pread of many whole traces at
// a time) instead of one fseek + fread per trace: pass 2 reads the file front to back once
// per slab of samples. Sample bytes are turned into segyio's MSB layout and converted by
// segy_to_native, so values are exactly what segy_readtrace + segy_to_native give.
struct TraceSource {
  int fd = -1;
  std::uint64_t trace0 = 0, block = 0;  // first trace's offset; header + samples bytes
  int format = 0, ns = 0, elementSize = 4;
  bool lsb = false;
  std::string path;
  ~TraceSource() {
    if (fd >= 0) ::close(fd);
  }
};

void preadAll(const TraceSource& src, char* out, std::uint64_t n, std::uint64_t offset, int firstTrace) {
  std::uint64_t done = 0;
  while (done < n) {
    const ssize_t r = ::pread(src.fd, out + done, std::size_t(n - done), off_t(offset + done));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0)
      throw FormatError("SEG-Y '" + src.path + "': cannot read trace " + std::to_string(firstTrace + 1) +
                        (r < 0 ? std::string(" (") + std::strerror(errno) + ")" : std::string(" (truncated?)")));
    done += std::uint64_t(r);
  }
}

// Reads samples [k0, k1) of every trace into `dest`, which holds planes k0..k1-1 of the
// volume (plane = nx*ny voxels); bins without a trace are left as they are (zero).
template <class T>
void readWindow(const TraceSource& src, const std::vector<std::int64_t>& columnOf, int k0, int k1, T* dest,
                std::int64_t plane, std::size_t stagingBytes, Progress* progress, double p0, double p1) {
  const int traceCount = int(columnOf.size());
  const int w = k1 - k0;
  // Bounded staging buffer (default 64 MB) of converted windows, scattered in batches.
  const int batch = int(std::clamp<std::int64_t>(std::int64_t(stagingBytes / (std::size_t(w) * sizeof(T))), 1, traceCount));
  ScratchBuffer<T> staged(std::size_t(batch) * std::size_t(w));
  // About 8 MB of whole traces per read.
  const int perRead = int(std::clamp<std::uint64_t>((8ull << 20) / src.block, 1, std::uint64_t(traceCount)));
  ScratchBuffer<char> chunk(std::size_t(std::uint64_t(perRead) * src.block));
  std::vector<char> conv(std::size_t(w) * std::size_t(src.elementSize));
  int inBatch = 0, batchFirst = 0;
  for (int t0 = 0; t0 < traceCount; t0 += perRead) {
    reportProgress(progress, p0 + (p1 - p0) * double(t0) / traceCount, "Reading SEG-Y traces");
    const int count = std::min(perRead, traceCount - t0);
    preadAll(src, chunk.data(), std::uint64_t(count) * src.block, src.trace0 + std::uint64_t(t0) * src.block, t0);
    for (int b = 0; b < count; ++b) {
      const char* samples = chunk.data() + std::uint64_t(b) * src.block + kTraceHeader +
                            std::uint64_t(k0) * std::uint64_t(src.elementSize);
      std::memcpy(conv.data(), samples, conv.size());
      if (src.lsb && src.elementSize > 1) swapBytes(conv.data(), std::size_t(w), std::size_t(src.elementSize));
      segy_to_native(src.format, w, conv.data());
      stageTrace(staged.data() + std::int64_t(inBatch) * w, conv.data(), src.format, w);
      if (++inBatch == batch) {
        scatterBatch(dest, staged.data(), columnOf.data() + batchFirst, inBatch, w, plane);
        batchFirst += inBatch;
        inBatch = 0;
      }
    }
  }
  if (inBatch > 0) scatterBatch(dest, staged.data(), columnOf.data() + batchFirst, inBatch, w, plane);
}

// Pass 2 into the native cache (issue 8 item 4): slabs of whole sample planes, each filled
// from one sequential read of the traces and appended to the cache file, so memory stays
// at one slab however big the volume. Returns the cache file mapped.
template <class T>
Volume convertToCache(const TraceSource& src, const std::vector<std::int64_t>& columnOf, bool gaps,
                      VolumeCacheWriter& writer, const VolumeHeader& hdr, std::uint64_t slabBudget,
                      std::size_t stagingBytes, const std::string& path, Progress* progress) {
  const std::int64_t plane = hdr.dims.nx * hdr.dims.ny;
  const std::uint64_t planeBytes = std::uint64_t(plane) * sizeof(T);
  const int ns = int(hdr.dims.nz);
  const int planesPerSlab = int(std::clamp<std::uint64_t>(slabBudget / planeBytes, 1, std::uint64_t(ns)));
  checkAllocation(std::uint64_t(planesPerSlab) * planeBytes + stagingBytes,
                  "SEG-Y conversion buffer (" + std::to_string(planesPerSlab) + " sample planes)");
  ScratchBuffer<T> slab(std::size_t(plane) * std::size_t(planesPerSlab));
  const int passes = (ns + planesPerSlab - 1) / planesPerSlab;
  for (int pass = 0; pass < passes; ++pass) {
    const int k0 = pass * planesPerSlab, k1 = std::min(ns, k0 + planesPerSlab);
    if (gaps && pass > 0) slab.clear();
    const double p0 = 0.3 + 0.7 * pass / passes, p1 = 0.3 + 0.7 * (pass + 1) / passes;
    readWindow(src, columnOf, k0, k1, slab.data(), plane, stagingBytes, progress, p0, p1);
    writer.write(std::uint64_t(k0) * planeBytes, slab.data(), std::size_t(std::uint64_t(k1 - k0) * planeBytes));
  }
  return writer.commit(path);
}

// Everything that changes the volume read from the same file: part of the cache key.
// Bump "segy-cache-1" when the conversion changes.
std::string cacheTag(const VolumeReadOptions& o) {
  std::ostringstream s;
  s << "segy-cache-1 inline " << o.inlineByte << " crossline " << o.crosslineByte << " depth " << o.segyDepth
    << " min-live " << o.segyMinLiveFraction;
  return s.str();
}

}  // namespace

Volume readSegy(const std::string& path, const VolumeReadOptions& options, Progress* progress) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw IoError(where(path) + "no such file");
  const std::uint64_t fileSize = fs::file_size(path, ec);
  if (ec) throw IoError(where(path) + "cannot read its size: " + ec.message());
  if (fileSize < std::uint64_t(kTextHeader + kBinHeader))
    throw FormatError(where(path) + "file is " + std::to_string(fileSize) +
                      " bytes, shorter than the 3600-byte textual and binary headers (truncated?)");
  for (int byte : {options.inlineByte, options.crosslineByte})
    if (byte < 1 || byte > kTraceHeader - 3)
      throw ValueError("SEG-Y header byte " + std::to_string(byte) + " is outside the 240-byte trace header");

  // A converted copy of this very file (same path, size, mtime, options) is just mapped.
  const bool useCache = options.volumeCacheMinBytes != UINT64_MAX;
  std::string cacheFolder;
  VolumeCacheKey cacheKey;
  if (useCache) {
    cacheFolder = volumeCacheFolder(options);
    cacheKey = volumeCacheKey(path, cacheTag(options));
    if (Volume cached = openVolumeCache(cacheFolder, cacheKey, path); !cached.empty()) {
      reportProgress(progress, 1.0, "Reading SEG-Y traces");
      return cached;
    }
  }

  SegyHandle h;
  h.fp = segy_open(path.c_str(), "rb");
  if (!h.fp) throw IoError(where(path) + "cannot open: " + std::strerror(errno));

  char bh[kBinHeader];
  if (segy_binheader(h.fp, bh) != SEGY_OK) throw FormatError(where(path) + "cannot read the binary header");

  // Sample format (byte 3225). A code that only makes sense byte-swapped means a
  // little-endian file (Seismic Unix, rev2); segyio then swaps every header for us.
  int format = binS16(bh, SEGY_BIN_FORMAT);
  bool lsb = false;
  if (!knownFormat(format)) {
    const int swapped = std::int16_t(std::uint16_t((std::uint16_t(format) >> 8) | (std::uint16_t(format) << 8)));
    if (!knownFormat(swapped))
      throw FormatError(where(path) + "unknown sample format code " + std::to_string(format) +
                        " in the binary header (byte 3225); expected 1, 2, 3, 5 or 8");
    format = swapped;
    lsb = true;
  }
  if (format == SEGY_FIXED_POINT_WITH_GAIN_4_BYTE)
    throw UnsupportedError(where(path) + "sample format 4 (fixed point with gain, obsolete) is not supported");
  // segyio's element size must match the format or its reads assert.
  if (segy_set_format(h.fp, format | (lsb ? SEGY_LSB : SEGY_MSB)) != SEGY_OK)
    throw FormatError(where(path) + "segyio rejects sample format " + std::to_string(format));
  if (lsb && segy_binheader(h.fp, bh) != SEGY_OK) throw FormatError(where(path) + "cannot read the binary header");

  const int extHeaders = binS16(bh, SEGY_BIN_EXT_HEADERS);
  if (extHeaders < 0)
    throw UnsupportedError(where(path) + "a variable number of extended textual headers (" +
                           std::to_string(extHeaders) + ") is not supported");
  const long trace0 = segy_trace0(bh);
  if (trace0 < kTextHeader + kBinHeader || std::uint64_t(trace0) > fileSize)
    throw FormatError(where(path) + "the binary header claims " + std::to_string(extHeaders) +
                      " extended textual headers, more than the file holds (truncated?)");

  // Sample count: unsigned 16 bits (segy_samples() reads it signed), else trace header 115.
  int ns = binU16(bh, SEGY_BIN_SAMPLES);
  char th[kTraceHeader];
  if (std::uint64_t(trace0) + kTraceHeader > fileSize)
    throw FormatError(where(path) + "no trace follows the headers (file ends at byte " + std::to_string(fileSize) + ")");
  if (segy_traceheader(h.fp, 0, th, trace0, segy_trsize(format, 1)) != SEGY_OK)
    throw FormatError(where(path) + "cannot read the first trace header");
  const int ns0 = trU16(th, SEGY_TR_SAMPLE_COUNT);
  if (ns == 0) ns = ns0;
  if (ns == 0) throw FormatError(where(path) + "the sample count is 0 in the binary header and the first trace header");
  if (ns0 != 0 && ns0 != ns)
    throw FormatError(where(path) + "inconsistent trace lengths: trace 1 header says " + std::to_string(ns0) +
                      " samples, the binary header says " + std::to_string(ns));

  const int trsize = segy_trsize(format, ns);
  const std::uint64_t block = std::uint64_t(kTraceHeader) + std::uint64_t(trsize);
  const std::uint64_t dataBytes = fileSize - std::uint64_t(trace0);
  if (dataBytes % block != 0)
    throw FormatError(where(path) + "inconsistent trace lengths or truncated file: " + std::to_string(dataBytes) +
                      " bytes after the headers are not a whole number of " + std::to_string(block) +
                      "-byte traces (240-byte header + " + std::to_string(ns) + " " + formatName(format) +
                      " samples); " + std::to_string(dataBytes % block) + " bytes left over");
  const std::uint64_t traceCount64 = dataBytes / block;
  if (traceCount64 > std::uint64_t(INT_MAX))
    throw UnsupportedError(where(path) + std::to_string(traceCount64) + " traces exceed segyio's limit");
  const int traceCount = int(traceCount64);

  // Field positions must start a standard header field (segy_get_field knows their widths).
  std::int32_t probe = 0;
  if (segy_get_field(th, options.inlineByte, &probe) != SEGY_OK)
    throw ValueError("SEG-Y inline byte " + std::to_string(options.inlineByte) +
                     " is not the first byte of a trace header field (standard: 189; common: 9, 17, 21)");
  if (segy_get_field(th, options.crosslineByte, &probe) != SEGY_OK)
    throw ValueError("SEG-Y crossline byte " + std::to_string(options.crosslineByte) +
                     " is not the first byte of a trace header field (standard: 193; common: 13, 21, 25)");
  if (options.inlineByte == options.crosslineByte)
    throw ValueError("SEG-Y inline and crossline byte positions are both " + std::to_string(options.inlineByte));

  // Pass 1: every trace header (only ~20 bytes per trace are kept).
  const auto nTraces = std::size_t(traceCount);
  std::vector<std::int32_t> il(nTraces), xl(nTraces);
  std::vector<glm::dvec2> xy(nTraces);
  bool haveCoords = false;
  const int delay0 = be16s(th + SEGY_TR_DELAY_REC_TIME - 1);
  const int traceInterval = be16s(th + SEGY_TR_SAMPLE_INTER - 1);
  for (int t = 0; t < traceCount; ++t) {
    if ((t & 4095) == 0) reportProgress(progress, 0.3 * t / traceCount, "Reading SEG-Y trace headers");
    if (segy_traceheader(h.fp, t, th, trace0, trsize) != SEGY_OK)
      throw FormatError(where(path) + "cannot read the header of trace " + std::to_string(t + 1));
    std::int32_t x = 0, y = 0, scalar = 0;
    segy_get_field(th, options.inlineByte, &il[std::size_t(t)]);
    segy_get_field(th, options.crosslineByte, &xl[std::size_t(t)]);
    segy_get_field(th, SEGY_TR_CDP_X, &x);
    segy_get_field(th, SEGY_TR_CDP_Y, &y);
    segy_get_field(th, SEGY_TR_SOURCE_GROUP_SCALAR, &scalar);
    xy[std::size_t(t)] = {applyScalar(x, scalar), applyScalar(y, scalar)};
    haveCoords = haveCoords || x != 0 || y != 0;
    const int nst = trU16(th, SEGY_TR_SAMPLE_COUNT);
    if (nst != 0 && nst != ns)
      throw FormatError(where(path) + "inconsistent trace lengths: trace " + std::to_string(t + 1) + " (inline " +
                        std::to_string(il[std::size_t(t)]) + ", crossline " + std::to_string(xl[std::size_t(t)]) +
                        ") header says " + std::to_string(nst) + " samples, the binary header says " +
                        std::to_string(ns));
    const int delay = be16s(th + SEGY_TR_DELAY_REC_TIME - 1);
    if (delay != delay0)
      throw UnsupportedError(where(path) + "traces start at different times (delay " + std::to_string(delay0) +
                             " at trace 1, " + std::to_string(delay) + " at trace " + std::to_string(t + 1) +
                             "); such volumes are not supported");
  }

  // Our own (inline, crossline) -> trace index.
  const Progression pi = progressionOf(il), pj = progressionOf(xl);
  // Counts reach 2^32 for numbers spanning the int32 range: compare in double so the
  // bin count cannot wrap past the checks below.
  const double binsExact = double(pi.count) * double(pj.count);
  const auto describeGrid = [&] {
    std::ostringstream msg;
    msg << "inline numbers " << pi.first << ".." << pi.last << " (step " << pi.step << ") and crossline numbers "
        << pj.first << ".." << pj.last << " (step " << pj.step << ") make " << pi.count << " x " << pj.count
        << " bins";
    return msg.str();
  };
  if (binsExact * double(ns) * double(voxelSize(voxelTypeFor(format))) > 9.0e18)
    throw ResourceError(where(path) + describeGrid() + " of " + std::to_string(ns) + " samples, far beyond memory");
  const std::uint64_t bins = std::uint64_t(pi.count) * std::uint64_t(pj.count);
  if (double(traceCount) < options.segyMinLiveFraction * binsExact) {
    std::ostringstream msg;
    msg << where(path) << "inline numbers " << pi.first << ".." << pi.last << " (step " << pi.step
        << ") and crossline numbers " << pj.first << ".." << pj.last << " (step " << pj.step << ") make "
        << pi.count << " x " << pj.count << " bins for only " << traceCount
        << " traces; check the inline/crossline byte positions (now " << options.inlineByte << "/"
        << options.crosslineByte << ")";
    throw FormatError(msg.str());
  }
  const VoxelType type = voxelTypeFor(format);
  const std::uint64_t voxelBytes = bins * std::uint64_t(ns) * voxelSize(type);
  const std::string what = "SEG-Y volume (" + describeGrid() + ") of " + std::to_string(ns) + " samples";
  // Big volumes go through the native cache (converted once, then memory-mapped); when it
  // cannot be written they are read into memory if they fit, else refused with both reasons.
  bool toCache = useCache && voxelBytes >= options.volumeCacheMinBytes;
  if (toCache) {
    const std::string problem = volumeCacheProblem(cacheFolder, voxelBytes + (1u << 20));
    if (!problem.empty()) {
      const std::uint64_t avail = availableMemoryBytes();
      if (voxelBytes > avail / 10 * 9)
        throw ResourceError(where(path) + what + " needs " + formatByteCount(voxelBytes) + " but only " +
                            formatByteCount(avail) + " of memory is available, and it cannot be cached on disk: " +
                            problem);
      toCache = false;
    }
  }
  if (!toCache) checkAllocation(voxelBytes, what);

  const std::int64_t nx = pi.count, ny = pj.count;
  // One byte per bin: which bins hold a trace (becomes the column mask when some do not).
  checkAllocation(bins + std::uint64_t(nTraces) * sizeof(std::int64_t), "SEG-Y trace index (" + describeGrid() + ")");
  std::vector<std::uint8_t> occupied(std::size_t(bins), 0);
  std::vector<std::int64_t> columnOf(nTraces);
  for (int t = 0; t < traceCount; ++t) {
    const std::int64_t i = (il[std::size_t(t)] - pi.first) / pi.step, j = (xl[std::size_t(t)] - pj.first) / pj.step;
    const std::int64_t c = i + nx * j;
    if (occupied[std::size_t(c)]) {
      const auto earlier = std::find(columnOf.begin(), columnOf.begin() + t, c) - columnOf.begin();
      throw FormatError(where(path) + "traces " + std::to_string(earlier + 1) + " and " + std::to_string(t + 1) +
                        " both have inline " + std::to_string(il[std::size_t(t)]) + ", crossline " +
                        std::to_string(xl[std::size_t(t)]) +
                        " (pre-stack gathers are not supported; or wrong inline/crossline byte positions)");
    }
    occupied[std::size_t(c)] = 1;
    columnOf[std::size_t(t)] = c;
  }

  // Everything but the voxels, from the headers alone (so the cache can store it first).
  VolumeHeader hdr;
  hdr.dims = Dims{nx, ny, ns};
  hdr.type = type;
  hdr.format = "SEG-Y";
  hdr.isSeismic = true;
  const std::int64_t plane = nx * ny;
  const bool gaps = std::int64_t(traceCount) < plane;
  if (gaps) hdr.columnMask = std::move(occupied);
  occupied = {};

  // Vertical axis: interval in microseconds (time) or 1/1000 of the length unit (depth),
  // binary header first, then trace header 117. Delay recording time (109) is in ms/m.
  int interval = binS16(bh, SEGY_BIN_INTERVAL);
  if (interval <= 0) interval = traceInterval;
  auto& axes = hdr.axes;
  axes[0] = AxisNumbering{double(pi.first), double(pi.step), "Inline", ""};
  axes[1] = AxisNumbering{double(pj.first), double(pj.step), "Crossline", ""};
  double dz = 1.0;
  if (interval > 0) {
    dz = interval / 1000.0;
    const bool feet = binS16(bh, SEGY_BIN_MEASUREMENT_SYSTEM) == 2;
    axes[2] = options.segyDepth ? AxisNumbering{double(delay0), dz, "Depth", feet ? "ft" : "m"}
                                : AxisNumbering{double(delay0), dz, "Time", "ms"};
  } else {
    axes[2] = AxisNumbering{0.0, 1.0, "Sample", ""};  // no interval anywhere: plain sample numbers
  }

  // World: CDP X/Y fitted over the live traces; z = time (or depth) growing with k.
  glm::dvec2 origin, ai, aj;
  if (haveCoords) {
    std::vector<glm::dvec2> ij(nTraces);
    for (int t = 0; t < traceCount; ++t)
      ij[std::size_t(t)] = {double(columnOf[std::size_t(t)] % nx), double(columnOf[std::size_t(t)] / nx)};
    fitWorld(ij, xy, origin, ai, aj);
  } else {
    origin = glm::dvec2(0.0), ai = glm::dvec2(1.0, 0.0), aj = glm::dvec2(0.0, 1.0);
  }
  xy = {};
  glm::dmat4 m(1.0);
  m[0] = glm::dvec4(ai, 0.0, 0.0);
  m[1] = glm::dvec4(aj, 0.0, 0.0);
  m[2] = glm::dvec4(0.0, 0.0, dz, 0.0);
  m[3] = glm::dvec4(origin, axes[2].first, 1.0);
  hdr.indexToWorld = m;

  TraceSource src;
  src.path = path;
  src.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (src.fd < 0) throw IoError(where(path) + "cannot open: " + std::strerror(errno));
  ::posix_fadvise(src.fd, 0, 0, POSIX_FADV_SEQUENTIAL);
  src.trace0 = std::uint64_t(trace0);
  src.block = block;
  src.format = format;
  src.ns = ns;
  src.elementSize = trsize / ns;
  src.lsb = lsb;

  if (toCache) {
    try {
      VolumeCacheWriter writer(cacheFolder, cacheKey, hdr, volumeCacheMaxBytes(options));
      const std::uint64_t slabBudget =
          std::max<std::uint64_t>(1, std::min<std::uint64_t>(options.volumeCacheSlabBytes, availableMemoryBytes() / 4));
      Volume v;
      switch (type) {
        case VoxelType::Int16: v = convertToCache<std::int16_t>(src, columnOf, gaps, writer, hdr, slabBudget, options.segyStagingBytes, path, progress); break;
        case VoxelType::Int8: v = convertToCache<std::int8_t>(src, columnOf, gaps, writer, hdr, slabBudget, options.segyStagingBytes, path, progress); break;
        default: v = convertToCache<float>(src, columnOf, gaps, writer, hdr, slabBudget, options.segyStagingBytes, path, progress); break;
      }
      reportProgress(progress, 1.0, "Reading SEG-Y traces");
      return v;
    } catch (const Error& e) {
      if (!dynamic_cast<const IoError*>(&e) && !dynamic_cast<const ResourceError*>(&e)) throw;
      // Writing the cache failed after the disk check passed (the disk filled up meanwhile,
      // a write, fsync or rename error; the writer removed its temporary file): read into
      // memory when the volume fits there, else say both.
      const std::uint64_t avail = availableMemoryBytes();
      if (voxelBytes > avail / 10 * 9)
        throw ResourceError(where(path) + what + " needs " + formatByteCount(voxelBytes) + " but only " +
                            formatByteCount(avail) + " of memory is available, and caching it on disk failed: " +
                            e.what());
      checkAllocation(voxelBytes, what);
    }
  }

  Volume vol(hdr.dims, type);
  // Pass 2: traces in file order (sequential I/O) through a bounded staging buffer
  // straight into the volume: no second full copy (issue 8).
  switch (type) {
    case VoxelType::Int16: readWindow(src, columnOf, 0, ns, vol.data<std::int16_t>(), plane, options.segyStagingBytes, progress, 0.3, 1.0); break;
    case VoxelType::Int8: readWindow(src, columnOf, 0, ns, vol.data<std::int8_t>(), plane, options.segyStagingBytes, progress, 0.3, 1.0); break;
    default: readWindow(src, columnOf, 0, ns, vol.data<float>(), plane, options.segyStagingBytes, progress, 0.3, 1.0); break;
  }
  vol.columnMask() = std::move(hdr.columnMask);
  vol.axes() = hdr.axes;
  vol.setIndexToWorld(hdr.indexToWorld);
  vol.format = hdr.format;
  vol.sourcePath = path;
  vol.isSeismic = hdr.isSeismic;
  reportProgress(progress, 1.0, "Reading SEG-Y traces");
  return vol;
}

}  // namespace surfwrap::detail

// Checked file access, gzip/zlib streams and the header-before-allocation checks.
#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstring>
#include <sys/stat.h>
#include <zlib.h>

#include "io_util.h"
#include "mapped_file.h"

namespace surfwrap::detail {

void throwIoError(const std::string& what, const std::string& path) {
  const int e = errno;
  throw IoError(what + " " + path + ": " + (e ? std::strerror(e) : "unknown error"));
}

static std::string sizeText(std::uint64_t n) { return std::to_string(n); }

// ---- InputFile ---------------------------------------------------------------------------

InputFile::InputFile(const std::string& path) : path_(path) {
  struct stat st {};
  errno = 0;
  if (::stat(path.c_str(), &st) != 0) throwIoError("cannot open", path);
  if (S_ISDIR(st.st_mode)) throw IoError("cannot open " + path + ": is a directory");
  errno = 0;
  f_ = std::fopen(path.c_str(), "rb");
  if (!f_) throwIoError("cannot open", path);
  size_ = std::uint64_t(st.st_size);
}

InputFile::~InputFile() {
  if (f_) std::fclose(f_);
}

void InputFile::seek(std::uint64_t offset) {
  if (offset > size_) throw FormatError("truncated file " + path_ + ": offset " + sizeText(offset) +
                                        " is past its end (" + sizeText(size_) + " bytes)");
  errno = 0;
  if (fseeko(f_, off_t(offset), SEEK_SET) != 0) throwIoError("cannot seek in", path_);
}

std::uint64_t InputFile::tell() { return std::uint64_t(ftello(f_)); }

std::size_t InputFile::readSome(void* dst, std::size_t n) {
  errno = 0;
  const std::size_t got = std::fread(dst, 1, n, f_);
  if (got < n && std::ferror(f_)) throwIoError("cannot read", path_);
  return got;
}

void InputFile::readExact(void* dst, std::size_t n, const char* what) {
  const std::size_t got = readSome(dst, n);
  if (got != n)
    throw FormatError("truncated file " + path_ + ": expected " + sizeText(n) + " bytes of " + what + ", found " +
                      sizeText(got));
}

std::vector<std::uint8_t> InputFile::readRest() {
  const std::uint64_t pos = tell();
  std::vector<std::uint8_t> out(std::size_t(size_ > pos ? size_ - pos : 0));
  out.resize(readSome(out.data(), out.size()));
  return out;
}

bool InputFile::readLine(std::string& line) {
  line.clear();
  int c;
  bool any = false;
  while ((c = getc_unlocked(f_)) != EOF) {  // one thread owns the FILE
    any = true;
    if (c == '\n') break;
    line.push_back(char(c));
  }
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return any;
}

// ---- GzInputFile -------------------------------------------------------------------------

GzInputFile::GzInputFile(const std::string& path) : path_(path) {
  InputFile probe(path);  // same IoError messages as plain files (missing, directory, permissions)
  compressedSize_ = probe.size();
  errno = 0;
  gzFile g = gzopen(path.c_str(), "rb");
  if (!g) throwIoError("cannot open", path);
  gzbuffer(g, 1 << 17);
  gz_ = g;
}

GzInputFile::~GzInputFile() {
  if (gz_) gzclose(static_cast<gzFile>(gz_));
}

// gzerror() prefixes its message with the path; keep only the reason.
static std::string gzReason(const char* msg, const std::string& path) {
  std::string m = msg ? msg : "read error";
  if (m.rfind(path + ": ", 0) == 0) m = m.substr(path.size() + 2);
  return m;
}

std::size_t GzInputFile::readSome(void* dst, std::size_t n) {
  auto g = static_cast<gzFile>(gz_);
  std::size_t total = 0;
  auto* out = static_cast<std::uint8_t*>(dst);
  while (total < n) {
    const unsigned chunk = unsigned(std::min<std::size_t>(n - total, 1u << 30));
    const int got = gzread(g, out + total, chunk);
    int code = Z_OK;
    const char* msg = gzerror(g, &code);
    if (got < 0 || (code != Z_OK && code != Z_STREAM_END)) {
      if (code == Z_BUF_ERROR)  // zlib's "unexpected end of file"
        throw FormatError("truncated gzip data in " + path_ + ": the compressed stream ends early");
      throw FormatError("corrupt gzip data in " + path_ + ": " + gzReason(msg, path_));
    }
    if (got == 0) break;
    total += std::size_t(got);
  }
  return total;
}

void GzInputFile::readExact(void* dst, std::size_t n, const char* what) {
  const std::size_t got = readSome(dst, n);
  if (got != n)
    throw FormatError("truncated gzip data in " + path_ + ": expected " + sizeText(n) + " bytes of " + what +
                      ", the stream ends after " + sizeText(got));
}

void GzInputFile::skip(std::uint64_t n, const char* what) {
  std::vector<std::uint8_t> buf(std::size_t(std::min<std::uint64_t>(n, 1 << 16)));
  while (n > 0) {
    const std::size_t want = std::size_t(std::min<std::uint64_t>(n, buf.size()));
    readExact(buf.data(), want, what);
    n -= want;
  }
}

// ---- writing -----------------------------------------------------------------------------

void writeFileBytes(const std::string& path, const std::vector<std::string_view>& chunks) {
  errno = 0;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throwIoError("cannot write", path);
  bool ok = true;
  for (const auto& c : chunks) {
    if (!c.empty() && std::fwrite(c.data(), 1, c.size(), f) != c.size()) {
      ok = false;
      break;
    }
  }
  const int saved = errno;
  if (std::fclose(f) != 0) ok = false;
  if (!ok) {
    std::remove(path.c_str());
    errno = saved ? saved : errno;
    throwIoError("cannot write", path);
  }
}

std::vector<std::uint8_t> deflateBuffer(const void* src, std::size_t n, bool gzipWrapper) {
  z_stream zs{};
  if (deflateInit2(&zs, 6, Z_DEFLATED, gzipWrapper ? 15 + 16 : 15, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw ResourceError("zlib could not start compressing");
  std::vector<std::uint8_t> out;
  out.resize(std::size_t(deflateBound(&zs, uLong(std::min<std::size_t>(n, 1u << 30)))) + 64);
  const auto* in = static_cast<const std::uint8_t*>(src);
  std::size_t consumed = 0, produced = 0;
  int rc = Z_OK;
  do {
    const std::size_t inChunk = std::min<std::size_t>(n - consumed, 1u << 30);
    zs.next_in = const_cast<Bytef*>(in + consumed);
    zs.avail_in = uInt(inChunk);
    const int flush = consumed + inChunk == n ? Z_FINISH : Z_NO_FLUSH;
    do {
      if (out.size() - produced < (1u << 16)) out.resize(out.size() + std::max<std::size_t>(out.size() / 2, 1u << 16));
      zs.next_out = out.data() + produced;
      zs.avail_out = uInt(std::min<std::size_t>(out.size() - produced, 1u << 30));
      const uInt before = zs.avail_out;
      rc = deflate(&zs, flush);
      produced += before - zs.avail_out;
    } while (zs.avail_in > 0 || (flush == Z_FINISH && rc != Z_STREAM_END));
    consumed += inChunk;
  } while (consumed < n);
  deflateEnd(&zs);
  out.resize(produced);
  return out;
}

void inflateInto(const std::uint8_t* src, std::size_t n, void* dst, std::size_t expected, const std::string& path) {
  z_stream zs{};
  if (inflateInit2(&zs, 15 + 32) != Z_OK) throw ResourceError("zlib could not start decompressing " + path);
  auto* out = static_cast<std::uint8_t*>(dst);
  std::size_t consumed = 0, produced = 0;
  int rc = Z_OK;
  while (rc != Z_STREAM_END) {
    if (zs.avail_in == 0) {
      if (consumed == n) break;
      const std::size_t c = std::min<std::size_t>(n - consumed, 1u << 30);
      zs.next_in = const_cast<Bytef*>(src + consumed);
      zs.avail_in = uInt(c);
      consumed += c;
    }
    std::uint8_t sink[4096];
    const bool full = produced == expected;
    zs.next_out = full ? sink : out + produced;
    zs.avail_out = full ? uInt(sizeof sink) : uInt(std::min<std::size_t>(expected - produced, 1u << 30));
    const uInt before = zs.avail_out;
    rc = inflate(&zs, Z_NO_FLUSH);
    const std::size_t made = before - zs.avail_out;
    if (full && made > 0) {
      inflateEnd(&zs);
      throw FormatError("corrupt compressed data in " + path + ": it holds more than the " + sizeText(expected) +
                        " bytes of voxels the header claims");
    }
    produced += full ? 0 : made;
    if (rc != Z_OK && rc != Z_STREAM_END && !(rc == Z_BUF_ERROR && zs.avail_in == 0)) {
      const std::string msg = zs.msg ? zs.msg : ("zlib error " + std::to_string(rc));
      inflateEnd(&zs);
      throw FormatError("corrupt compressed data in " + path + ": " + msg);
    }
  }
  inflateEnd(&zs);
  if (produced != expected)
    throw FormatError("truncated compressed data in " + path + ": header claims " + sizeText(expected) +
                      " bytes of voxels, the stream holds " + sizeText(produced));
}

// ---- checks ------------------------------------------------------------------------------

void checkRawClaim(std::uint64_t claimed, std::uint64_t available, const std::string& path) {
  if (claimed > available)
    throw FormatError("truncated: header claims " + sizeText(claimed) + " bytes of voxels, file holds " +
                      sizeText(available) + " (" + path + ")");
}

void checkCompressedClaim(std::uint64_t claimed, std::uint64_t compressedBytes, const std::string& path) {
  // deflate's best case is 1032:1; allow a little slack for headers.
  const std::uint64_t most = compressedBytes * 1040 + 4096;
  if (claimed > most)
    throw FormatError("truncated or lying header: it claims " + sizeText(claimed) + " bytes of voxels, but " +
                      sizeText(compressedBytes) + " compressed bytes can hold at most " + sizeText(most) + " (" +
                      path + ")");
}

Dims checkedDims(std::int64_t nx, std::int64_t ny, std::int64_t nz, const std::string& path) {
  if (nx <= 0 || ny <= 0 || nz <= 0)
    throw FormatError("invalid dimensions " + std::to_string(nx) + " x " + std::to_string(ny) + " x " +
                      std::to_string(nz) + " in " + path + ": each must be positive");
  constexpr std::int64_t kMaxAxis = std::int64_t(1) << 31;
  constexpr std::int64_t kMaxVoxels = std::int64_t(1) << 40;  // far above any machine's memory
  if (nx > kMaxAxis || ny > kMaxAxis || nz > kMaxAxis || nx > kMaxVoxels / ny || nx * ny > kMaxVoxels / nz)
    throw FormatError("absurd dimensions " + std::to_string(nx) + " x " + std::to_string(ny) + " x " +
                      std::to_string(nz) + " in " + path);
  return {nx, ny, nz};
}

Volume readPayload(const std::string& dataPath, std::uint64_t offset, bool compressed, const SampleLayout& layout,
                   std::string& note, Progress* progress) {
  InputFile f(dataPath);
  const std::uint64_t claimed = std::uint64_t(layout.dims.count()) * sampleSize(layout.type);
  if (!compressed) {
    if (offset == kFromEnd) offset = f.size() >= claimed ? f.size() - claimed : 0;
    checkRawClaim(claimed, f.size() > offset ? f.size() - offset : 0, dataPath);
    // Big native-order voxels are used in place from a private mapping (issue 8 item 4).
    if (Volume mapped = tryMapSamples(dataPath, offset, layout); !mapped.empty()) {
      note.clear();
      return mapped;
    }
    f.seek(offset);
    return readSamples(layout, [&](void* dst, std::size_t n) { f.readExact(dst, n, "voxels"); }, note, dataPath, progress);
  }
  if (offset == kFromEnd) throw UnsupportedError("a header size of -1 with compressed data is not supported (" + dataPath + ")");
  f.seek(offset);
  checkCompressedClaim(claimed, f.size() - offset, dataPath);
  const std::vector<std::uint8_t> packed = f.readRest();
  return readSamples(layout, [&](void* dst, std::size_t n) { inflateInto(packed.data(), packed.size(), dst, n, dataPath); },
                     note, dataPath, progress);
}

}  // namespace surfwrap::detail

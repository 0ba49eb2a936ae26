#include "volume_cache.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <vector>

#include "mapped_file.h"

namespace surfwrap::detail {
namespace {

namespace fs = std::filesystem;

constexpr char kMagic[8] = {'S', 'W', 'V', 'C', 'A', 'C', 'H', 'E'};
constexpr std::uint32_t kVersion = 1;
constexpr std::uint64_t kAlign = 4096;  // voxels page-aligned: mmap offsets, O_DIRECT-friendly
constexpr const char* kSuffix = ".swvol";

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}
std::string hex16(std::uint64_t v) {
  static const char* digits = "0123456789abcdef";
  std::string s(16, '0');
  for (int n = 15; n >= 0; --n, v >>= 4) s[std::size_t(n)] = digits[v & 15];
  return s;
}

// ---- metadata serialisation (little-endian host only: the cache is refused elsewhere) --
struct Out {
  std::string bytes;
  template <class T> void pod(const T& v) { bytes.append(reinterpret_cast<const char*>(&v), sizeof v); }
  void str(const std::string& s) {
    pod(std::uint32_t(s.size()));
    bytes += s;
  }
};
struct In {
  const std::byte* p;
  std::uint64_t size, pos = 0;
  void need(std::uint64_t n) const {
    if (n > size - pos) throw FormatError("cache metadata ends early");
  }
  template <class T> T pod() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, p + pos, sizeof v);
    pos += sizeof v;
    return v;
  }
  std::string str() {
    const auto n = pod<std::uint32_t>();
    need(n);
    std::string s(reinterpret_cast<const char*>(p + pos), n);
    pos += n;
    return s;
  }
};

std::string serialize(const VolumeHeader& h, const std::string& key, std::uint64_t voxelOffset) {
  Out o;
  o.str(key);
  o.pod(voxelOffset);
  o.pod(h.voxelBytes());
  o.pod(h.dims.nx), o.pod(h.dims.ny), o.pod(h.dims.nz);
  o.pod(std::uint8_t(h.type));
  o.pod(std::uint8_t(h.isSeismic ? 1 : 0));
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) o.pod(h.indexToWorld[c][r]);
  for (const AxisNumbering& a : h.axes) {
    o.pod(a.first), o.pod(a.step);
    o.str(a.name), o.str(a.unit);
  }
  o.str(h.format);
  o.pod(std::uint64_t(h.columnMask.size()));
  o.bytes.append(reinterpret_cast<const char*>(h.columnMask.data()), h.columnMask.size());
  return o.bytes;
}

std::uint64_t metadataOffset() { return sizeof kMagic + 2 * sizeof(std::uint32_t); }

std::uint64_t alignUp(std::uint64_t v) { return (v + kAlign - 1) / kAlign * kAlign; }

bool hostLittleEndian() {
  const std::uint16_t one = 1;
  std::uint8_t b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

// Parses and validates a mapped cache file; throws FormatError when anything is off.
Volume parseCache(std::shared_ptr<const MappedFile> file, const std::string& key) {
  if (file->size() < metadataOffset() || std::memcmp(file->data(), kMagic, sizeof kMagic) != 0)
    throw FormatError("not a cache file");
  In in{file->data(), file->size(), sizeof kMagic};
  if (in.pod<std::uint32_t>() != kVersion) throw FormatError("other cache version");
  const auto metaBytes = in.pod<std::uint32_t>();
  in.need(metaBytes);
  in.size = in.pos + metaBytes;
  if (in.str() != key) throw FormatError("key mismatch");
  VolumeHeader h;
  const auto voxelOffset = in.pod<std::uint64_t>();
  const auto voxelBytes = in.pod<std::uint64_t>();
  h.dims.nx = in.pod<std::int64_t>(), h.dims.ny = in.pod<std::int64_t>(), h.dims.nz = in.pod<std::int64_t>();
  const auto type = in.pod<std::uint8_t>();
  if (type > std::uint8_t(VoxelType::Float32)) throw FormatError("bad voxel type");
  h.type = VoxelType(type);
  h.isSeismic = in.pod<std::uint8_t>() != 0;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) h.indexToWorld[c][r] = in.pod<double>();
  for (AxisNumbering& a : h.axes) {
    a.first = in.pod<double>(), a.step = in.pod<double>();
    a.name = in.str(), a.unit = in.str();
  }
  h.format = in.str();
  const auto maskBytes = in.pod<std::uint64_t>();
  in.need(maskBytes);
  const double planes = double(h.dims.nx) * double(h.dims.ny);
  if (h.dims.nx <= 0 || h.dims.ny <= 0 || h.dims.nz <= 0 ||
      double(voxelBytes) != planes * double(h.dims.nz) * double(voxelSize(h.type)))
    throw FormatError("bad dimensions");
  if (maskBytes != 0 && double(maskBytes) != planes) throw FormatError("bad mask size");
  if (voxelOffset % kAlign != 0 || voxelOffset < in.size || voxelOffset > file->size() ||
      file->size() - voxelOffset != voxelBytes)
    throw FormatError("size mismatch");
  h.columnMask.assign(reinterpret_cast<const std::uint8_t*>(file->data() + in.pos),
                      reinterpret_cast<const std::uint8_t*>(file->data() + in.pos + maskBytes));

  Volume v = wrapMappedVoxels(std::move(file), voxelOffset, h.dims, h.type);
  v.setIndexToWorld(h.indexToWorld);
  v.axes() = h.axes;
  v.columnMask() = std::move(h.columnMask);
  v.format = h.format;
  v.isSeismic = h.isSeismic;
  return v;
}

[[noreturn]] void throwErrno(const std::string& what, const std::string& path) {
  throw IoError(what + " " + path + ": " + std::strerror(errno));
}

bool processAlive(long pid) { return pid > 0 && (::kill(pid_t(pid), 0) == 0 || errno == EPERM); }

// Host name for temporary file names: a cache folder on a shared (NFS) home is used by
// processes of several machines, and a pid only says something on its own machine.
std::string hostTag() {
  char h[256] = {};
  if (::gethostname(h, sizeof h - 1) != 0 || !*h) return "host";
  std::string s(h);
  for (char& c : s)
    if (c == '/' || c == '-' || c == '.') c = '_';
  return s;
}

// Temporary files of conversions that cannot finish any more: their process (on this host)
// is gone, or (any host) they were last written over a day ago. Name: .<entry>.tmp-<pid>-<host>-XXXXXX.
void removeDeadTemporaries(const std::string& folder) {
  std::error_code ec;
  const std::string host = hostTag();
  const auto now = fs::file_time_type::clock::now();
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const auto at = name.find(".tmp-");
    if (!name.starts_with(".") || at == std::string::npos) continue;
    char* rest = nullptr;
    const long pid = std::strtol(name.c_str() + at + 5, &rest, 10);
    const std::string tail = rest && *rest == '-' ? std::string(rest + 1) : std::string();
    const bool ours = tail.size() > host.size() && tail.compare(0, host.size(), host) == 0 && tail[host.size()] == '-';
    std::error_code tec;
    const auto written = fs::last_write_time(it->path(), tec);
    const bool old = !tec && now - written > std::chrono::hours(24);
    if ((ours && !processAlive(pid)) || old) fs::remove(it->path(), tec);
  }
}

}  // namespace

std::string volumeCacheFolder(const VolumeReadOptions& options) {
  if (!options.volumeCacheDir.empty()) return options.volumeCacheDir;
  if (const char* d = std::getenv("SURFWRAP_CACHE_DIR"); d && *d) return std::string(d) == "off" ? "" : d;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x == '/') return std::string(x) + "/surfwrap";
  if (const char* home = std::getenv("HOME"); home && *home) return std::string(home) + "/.cache/surfwrap";
  return "";
}

std::uint64_t volumeCacheMaxBytes(const VolumeReadOptions& options) {
  if (options.volumeCacheMaxBytes > 0) return options.volumeCacheMaxBytes;
  if (const char* g = std::getenv("SURFWRAP_CACHE_MAX_GB"); g && *g) {
    char* end = nullptr;
    const double gb = std::strtod(g, &end);
    if (end != g && *end == '\0' && gb > 0.0 && gb < 1e9) return std::uint64_t(gb * 1073741824.0);
  }
  return std::uint64_t(64) << 30;
}

void trimVolumeCache(const std::string& folder, const std::string& keepFile, std::uint64_t maxBytes) {
  struct Entry {
    fs::file_time_type used;
    std::uint64_t bytes;
    fs::path path;
  };
  std::vector<Entry> entries;
  std::uint64_t total = 0;
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    std::error_code e1, e2;
    if (!name.ends_with(kSuffix) || !it->is_regular_file(e1)) continue;
    const std::uint64_t bytes = it->file_size(e1);
    const fs::file_time_type used = it->last_write_time(e2);
    if (e1 || e2) continue;
    total += bytes;
    if (name != keepFile) entries.push_back({used, bytes, it->path()});
  }
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.used != b.used ? a.used < b.used : a.path < b.path;
  });
  for (const Entry& e : entries) {
    if (total <= maxBytes) break;
    std::error_code rec;
    if (fs::remove(e.path, rec)) total -= e.bytes;
  }
}

VolumeCacheKey volumeCacheKey(const std::string& path, const std::string& readerTag) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throwErrno("cannot stat", path);
  std::error_code ec;
  const fs::path canonical = fs::canonical(path, ec);
  std::string where = canonical.string();
  if (ec) {
    const fs::path absolute = fs::absolute(path, ec);  // (no throw: the working folder may be gone)
    where = ec ? path : absolute.string();
  }
  // ctime too: a file rewritten in place with its mtime restored (cp -p, rsync --inplace,
  // tar) keeps path, inode, size and mtime, but nobody can set its ctime back.
  std::ostringstream key;
  key << readerTag << "\npath " << where << "\ndev " << st.st_dev << " ino " << st.st_ino << " size " << st.st_size
      << " mtime " << st.st_mtim.tv_sec << "." << st.st_mtim.tv_nsec << " ctime " << st.st_ctim.tv_sec << "."
      << st.st_ctim.tv_nsec;
  VolumeCacheKey k;
  k.text = key.str();
  k.pathPrefix = hex16(fnv1a(where)) + "-";
  k.fileName = k.pathPrefix + hex16(fnv1a(k.text)) + kSuffix;
  return k;
}

Volume openVolumeCache(const std::string& folder, const VolumeCacheKey& key, const std::string& sourcePath) {
  if (folder.empty() || !hostLittleEndian()) return {};
  const std::string file = folder + "/" + key.fileName;
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return {};
  try {
    Volume v = parseCache(std::make_shared<const MappedFile>(file), key.text);
    v.sourcePath = sourcePath;
    ::utimensat(AT_FDCWD, file.c_str(), nullptr, 0);  // a use, for trimVolumeCache (best effort)
    return v;
  } catch (const FormatError&) {
    // Damaged or foreign (e.g. a hash collision): remove it, the caller converts again.
    // A mapping of it held elsewhere stays valid (unlink, never truncate).
    std::error_code ec;
    fs::remove(file, ec);
    return {};
  } catch (const IoError&) {
    return {};  // unreadable: convert into memory / a new cache instead
  }
}

std::uint64_t freeDiskBytes(const std::string& folder) {
  struct statvfs s {};
  if (::statvfs(folder.c_str(), &s) != 0) return UINT64_MAX;
  return std::uint64_t(s.f_bavail) * std::uint64_t(s.f_frsize);
}

std::string volumeCacheProblem(const std::string& folder, std::uint64_t bytes) {
  if (!hostLittleEndian()) return "the volume cache needs a little-endian host";
  if (folder.empty()) return "no cache folder (SURFWRAP_CACHE_DIR is off, or neither it nor HOME is set)";
  // Free space of the file system the folder is (or will be) on: its nearest existing
  // ancestor, so a cache that would not fit never creates the folder.
  std::error_code ec;
  fs::path probe = fs::absolute(folder, ec);
  while (!probe.empty() && !fs::exists(probe, ec) && probe != probe.parent_path()) probe = probe.parent_path();
  if (fs::exists(probe, ec) && !fs::is_directory(probe, ec))
    return "cannot create the cache folder " + folder + ": " + probe.string() + " is not a folder";
  // Leave room for everything else on that disk: 1 GiB or a tenth of the volume.
  if (fs::is_directory(probe, ec) && probe == fs::absolute(folder, ec)) removeDeadTemporaries(folder);
  const std::uint64_t margin = std::max<std::uint64_t>(1ull << 30, bytes / 10);
  const std::uint64_t free = freeDiskBytes(probe.string());
  if (free != UINT64_MAX && (free < margin || free - margin < bytes))
    return "the cache folder " + folder + " has " + formatByteCount(free) + " of disk space free, the cache needs " +
           formatByteCount(bytes) + " (+ " + formatByteCount(margin) + " margin)";
  fs::create_directories(folder, ec);
  if (ec) return "cannot create the cache folder " + folder + ": " + ec.message();
  if (::access(folder.c_str(), W_OK) != 0) return "cannot write the cache folder " + folder + ": " + std::strerror(errno);
  return "";
}

VolumeCacheWriter::VolumeCacheWriter(const std::string& folder, const VolumeCacheKey& key, VolumeHeader header,
                                     std::uint64_t maxBytes)
    : folder_(folder), final_(folder + "/" + key.fileName), key_(key), header_(std::move(header)), maxBytes_(maxBytes) {
  if (!hostLittleEndian()) throw UnsupportedError("the volume cache needs a little-endian host");
  // The voxel offset must not depend on itself: the metadata length is fixed once known.
  const std::string meta = serialize(header_, key_.text, 0);
  voxelOffset_ = alignUp(metadataOffset() + meta.size());
  const std::string meta2 = serialize(header_, key_.text, voxelOffset_);
  if (meta2.size() > UINT32_MAX) throw ResourceError("cache metadata too large for " + final_);

  removeDeadTemporaries(folder_);  // a killed conversion's reserved file must not fill the disk
  std::string tmpl = folder_ + "/." + key_.fileName + ".tmp-" + std::to_string(::getpid()) + "-" + hostTag() + "-XXXXXX";
  fd_ = ::mkostemp(tmpl.data(), O_CLOEXEC);
  if (fd_ < 0) throwErrno("cannot create a cache file in", folder_);
  temp_ = tmpl;
  // A constructor that throws runs no destructor: the reserved file is removed here.
  try {
    const std::uint64_t total = voxelOffset_ + header_.voxelBytes();
    // Reserve the space now: ENOSPC here, not in the middle of the conversion.
    if (const int e = ::posix_fallocate(fd_, 0, off_t(total)); e != 0) {
      errno = e;
      if (e == ENOSPC)
        throw ResourceError("no disk space for the volume cache " + final_ + ": it needs " + formatByteCount(total) +
                            ", " + formatByteCount(freeDiskBytes(folder_)) + " free");
      if (e != EOPNOTSUPP && e != EINVAL) throwErrno("cannot reserve space for", temp_);
      if (::ftruncate(fd_, off_t(total)) != 0) throwErrno("cannot size", temp_);
    }
    std::string head(kMagic, sizeof kMagic);
    const std::uint32_t version = kVersion, metaBytes = std::uint32_t(meta2.size());
    head.append(reinterpret_cast<const char*>(&version), 4);
    head.append(reinterpret_cast<const char*>(&metaBytes), 4);
    head += meta2;
    head.resize(std::size_t(voxelOffset_), '\0');
    std::uint64_t done = 0;
    while (done < head.size()) {
      const ssize_t n = ::pwrite(fd_, head.data() + done, head.size() - done, off_t(done));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) throwErrno("cannot write", temp_);
      done += std::uint64_t(n);
    }
  } catch (...) {
    ::close(fd_);
    fd_ = -1;
    ::unlink(temp_.c_str());
    temp_.clear();
    throw;
  }
}

VolumeCacheWriter::~VolumeCacheWriter() {
  if (fd_ >= 0) ::close(fd_);
  if (!temp_.empty()) ::unlink(temp_.c_str());
}

void VolumeCacheWriter::write(std::uint64_t offset, const void* data, std::size_t n) {
  if (offset > header_.voxelBytes() || n > header_.voxelBytes() - offset)
    throw ValueError("cache write beyond the voxels of " + temp_);
  const auto* p = static_cast<const char*>(data);
  std::uint64_t done = 0;
  while (done < n) {
    const ssize_t w = ::pwrite(fd_, p + done, n - done, off_t(voxelOffset_ + offset + done));
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      if (errno == ENOSPC) throw ResourceError("disk full while writing the volume cache " + temp_);
      throwErrno("cannot write", temp_);
    }
    done += std::uint64_t(w);
  }
}

Volume VolumeCacheWriter::commit(const std::string& sourcePath) {
  // Synced before the rename: after a crash the final name holds all voxels or nothing.
  if (::fsync(fd_) != 0) throwErrno("cannot sync", temp_);
  if (::close(fd_) != 0) {
    fd_ = -1;
    throwErrno("cannot close", temp_);
  }
  fd_ = -1;
  if (::rename(temp_.c_str(), final_.c_str()) != 0) throwErrno("cannot rename into", final_);
  temp_.clear();
  if (const int dir = ::open(folder_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); dir >= 0) {
    ::fsync(dir);  // the rename itself durable; best effort
    ::close(dir);
  }
  // Stale entries of the same source (it changed, or other options): gone. Temporary files
  // of conversions that cannot finish (killed mid-way): gone too.
  std::error_code ec;
  for (fs::directory_iterator it(folder_, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    std::error_code rec;
    if (name.starts_with(key_.pathPrefix) && name.ends_with(kSuffix) && name != key_.fileName) fs::remove(it->path(), rec);
  }
  removeDeadTemporaries(folder_);
  trimVolumeCache(folder_, key_.fileName, maxBytes_);
  Volume v = openVolumeCache(folder_, key_, sourcePath);
  if (v.empty()) throw IoError("cannot map the volume cache just written: " + final_);
  return v;
}

}  // namespace surfwrap::detail

#pragma once
// Internal: the native volume cache (issue 8, item 4). SEG-Y traces interleave 240-byte
// headers with big-endian (often IBM) samples and OpenVDB is sparse, so neither can be
// memory-mapped as a Volume. A big one is converted once into a cache file holding the
// voxels in the Volume's own layout (host = little-endian order, i fastest) behind a small
// header with everything else a Volume carries; later loads of the unchanged source map
// that file (MappedFile + Volume::wrap): no copy, no conversion, pages read on demand.
//
// File layout (all little-endian):
//   "SWVCACHE" | u32 version | u32 M | M bytes of metadata | zero padding | voxels
// The voxels start at a multiple of 4096 bytes. A cache file appears only complete and
// synced (written to a temporary name, fsync, rename), so a crash leaves no half file
// under the final name.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "surfwrap/core/volume.h"
#include "surfwrap/io/volume_io.h"

namespace surfwrap::detail {

/// Everything of a Volume except its voxels: what a cache file stores next to them.
struct VolumeHeader {
  Dims dims;
  VoxelType type = VoxelType::Float32;
  glm::dmat4 indexToWorld{1.0};
  std::array<AxisNumbering, 3> axes{};
  std::vector<std::uint8_t> columnMask;  ///< empty or nx*ny entries
  std::string format;
  bool isSeismic = false;
  std::uint64_t voxelBytes() const { return std::uint64_t(dims.count()) * voxelSize(type); }
};

/// Identity of a source file and the read options that change the result. `text` is
/// stored in the cache file and compared on open (a hash collision cannot return another
/// volume); the file name is "<hash of path>-<hash of text>.swvol" so the stale entries of
/// a source that changed can be found and removed.
struct VolumeCacheKey {
  std::string text;
  std::string fileName;
  std::string pathPrefix;
};

/// options.volumeCacheDir, else $SURFWRAP_CACHE_DIR, else $XDG_CACHE_HOME/surfwrap, else
/// $HOME/.cache/surfwrap; "" when none can be determined (no HOME).
std::string volumeCacheFolder(const VolumeReadOptions& options);

/// Key from the canonical path, device, inode, size and modification time (ns) of `path`
/// plus the reader's tag (which includes its conversion version) and option text.
/// Throws IoError if the file cannot be stat'ed.
VolumeCacheKey volumeCacheKey(const std::string& path, const std::string& readerTag);

/// The cached volume, memory-mapped, or an empty Volume when there is none, the key does
/// not match, or the file is damaged (then it is deleted and the caller converts again).
/// sourcePath becomes the Volume's sourcePath.
Volume openVolumeCache(const std::string& folder, const VolumeCacheKey& key, const std::string& sourcePath);

/// Why a cache of `bytes` cannot be written in `folder` right now ("" = it can): no folder,
/// not creatable/writable, a big-endian host, or too little free disk space (with the
/// numbers: needed, free, and the folder). Creates the folder.
std::string volumeCacheProblem(const std::string& folder, std::uint64_t bytes);

/// options.volumeCacheMaxBytes, else $SURFWRAP_CACHE_MAX_GB, else 64 GiB.
std::uint64_t volumeCacheMaxBytes(const VolumeReadOptions& options);

/// Removes the least recently used cache entries of `folder` (oldest modification time; a
/// load from the cache sets it) other than `keepFile` until the entries take at most
/// `maxBytes`. Best effort: an entry that cannot be removed is skipped. Mapped entries stay
/// readable by whoever maps them (the file system keeps a removed file until it is unmapped).
void trimVolumeCache(const std::string& folder, const std::string& keepFile, std::uint64_t maxBytes);

/// Free bytes for unprivileged users on the file system of `folder` (statvfs f_bavail).
std::uint64_t freeDiskBytes(const std::string& folder);


/// Writes one cache file: a temporary file with the header and the full voxel size
/// reserved on disk (posix_fallocate, so a full disk fails here, not half-way), voxels
/// written by byte offset, then commit() syncs, renames and maps it. Destroying an
/// uncommitted writer (error, cancel) removes the temporary file.
class VolumeCacheWriter {
public:
  /// maxBytes: see trimVolumeCache (commit() trims the folder to it).
  VolumeCacheWriter(const std::string& folder, const VolumeCacheKey& key, VolumeHeader header,
                    std::uint64_t maxBytes = UINT64_MAX);
  ~VolumeCacheWriter();
  VolumeCacheWriter(const VolumeCacheWriter&) = delete;
  VolumeCacheWriter& operator=(const VolumeCacheWriter&) = delete;

  /// Writes n bytes of voxels starting `offset` bytes into the voxel array.
  void write(std::uint64_t offset, const void* data, std::size_t n);
  /// fsync, rename to the final name, remove stale entries of the same source and the least
  /// recently used others beyond maxBytes, and return the mapped volume.
  Volume commit(const std::string& sourcePath);

  const std::string& finalPath() const { return final_; }

private:
  std::string folder_, final_, temp_;
  VolumeCacheKey key_;
  VolumeHeader header_;
  std::uint64_t voxelOffset_ = 0;
  std::uint64_t maxBytes_ = UINT64_MAX;
  int fd_ = -1;
};

}  // namespace surfwrap::detail

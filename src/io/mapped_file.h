#pragma once
// Internal: a read-only memory mapping of a whole file (RAII, move-only, toolkit-free).
// Readers of uncompressed voxel data wrap a mapping in a Volume (Volume::wrap with the
// mapping as owner) so opening a volume larger than memory costs address space, not RAM,
// and the kernel pages voxels in on demand (issue 8, item 4).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "io_util.h"
#include "surfwrap/core/volume.h"

namespace surfwrap::detail {

class MappedFile {
public:
  MappedFile() = default;
  /// Maps `path` privately (copy-on-write): the file is opened read-only and writes through
  /// the pointer never reach it, they only copy the touched pages. MAP_NORESERVE keeps a
  /// file bigger than RAM mappable under the kernel's default overcommit heuristic.
  /// Throws IoError "cannot open/map PATH: <strerror>". An empty file gives an empty
  /// mapping (data() == nullptr, size() == 0) rather than an error.
  /// Known limit: if another process truncates the file while it is mapped, touching the
  /// lost pages raises SIGBUS (as with every mmap reader).
  explicit MappedFile(const std::string& path);
  ~MappedFile();
  MappedFile(MappedFile&& other) noexcept;
  MappedFile& operator=(MappedFile&& other) noexcept;
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  const std::byte* data() const { return data_; }
  /// Writable view of the private mapping (for Volume::wrap; writes stay in this process).
  std::byte* mutableData() const { return data_; }
  std::uint64_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  const std::string& path() const { return path_; }

  /// Tells the kernel the pages will be read front to back (bigger read-ahead). Advisory.
  void adviseSequential() const;

private:
  void release() noexcept;

  std::byte* data_ = nullptr;
  std::uint64_t size_ = 0;
  std::string path_;
};

/// Anonymous zeroed memory straight from mmap (see ScratchBuffer); ResourceError if refused.
void* scratchMap(std::size_t bytes);
void scratchUnmap(void* p, std::size_t bytes) noexcept;
/// Zeroes the memory again (pages handed back, re-faulted as zero pages: cheap).
void scratchZero(void* p, std::size_t bytes);

/// A zeroed scratch buffer of `count` T straight from mmap (not the malloc heap), so a big
/// temporary buffer of a conversion goes back to the system when it is destroyed instead
/// of lingering in the process's heap (glibc keeps freed blocks below its dynamic mmap
/// threshold, which grows to 32 MB).
template <class T> class ScratchBuffer {
public:
  explicit ScratchBuffer(std::size_t count) : bytes_(count * sizeof(T)), data_(static_cast<T*>(scratchMap(bytes_))) {}
  ~ScratchBuffer() { scratchUnmap(data_, bytes_); }
  ScratchBuffer(const ScratchBuffer&) = delete;
  ScratchBuffer& operator=(const ScratchBuffer&) = delete;
  T* data() const { return data_; }
  std::size_t size() const { return bytes_ / sizeof(T); }
  void clear() { scratchZero(data_, bytes_); }

private:
  std::size_t bytes_;
  T* data_;
};

/// Wraps `count` voxels of `type` that start `offset` bytes into the mapping as a Volume
/// sharing the mapping (no copy). The voxels must be in host byte order and the offset
/// aligned to the voxel size. Throws FormatError if the file is too short for the voxels
/// (message with both byte counts) and ValueError for a misaligned offset.
Volume wrapMappedVoxels(std::shared_ptr<const MappedFile> file, std::uint64_t offset, Dims dims, VoxelType type);

/// True when voxels of `type` at `offset` can be used in place: aligned offset (mmap
/// returns page-aligned memory, so this is offset % voxelSize == 0).
bool canWrapMapped(std::uint64_t offset, VoxelType type);

/// Volumes at least this big are mapped by tryMapSamples; smaller ones are cheaper to copy
/// (and a copy cannot SIGBUS if the file is truncated later).
constexpr std::uint64_t kMapThresholdBytes = 16ull << 20;

/// The readers' entry point for uncompressed data: a Volume over the mapped file when the
/// samples at `offset` of `path` can be used as they are (a native voxel type, value =
/// stored, host byte order, aligned offset, at least `minBytes` of voxels), else an empty
/// Volume and the caller copies as before. Throws FormatError if the file is too short.
Volume tryMapSamples(const std::string& path, std::uint64_t offset, const SampleLayout& layout,
                     std::uint64_t minBytes = kMapThresholdBytes);

}  // namespace surfwrap::detail

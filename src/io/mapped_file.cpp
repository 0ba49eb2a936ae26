#include "mapped_file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace surfwrap::detail {

namespace {
[[noreturn]] void throwErrno(const char* what, const std::string& path) {
  throw IoError(std::string(what) + " " + path + ": " + std::strerror(errno));
}
}  // namespace

MappedFile::MappedFile(const std::string& path) : path_(path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throwErrno("cannot open", path);
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int e = errno;
    ::close(fd);
    errno = e;
    throwErrno("cannot stat", path);
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    throw IoError("cannot map " + path + ": not a regular file");
  }
  size_ = std::uint64_t(st.st_size);
  if (size_ == 0) {  // mmap of length 0 is EINVAL; an empty mapping is still a valid answer
    ::close(fd);
    return;
  }
  if (size_ > std::uint64_t(SIZE_MAX)) {
    ::close(fd);
    throw ResourceError("cannot map " + path + ": file larger than the address space");
  }
  void* p = ::mmap(nullptr, std::size_t(size_), PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_NORESERVE, fd, 0);
  const int e = errno;
  ::close(fd);  // the mapping keeps its own reference to the file
  if (p == MAP_FAILED) {
    size_ = 0;
    errno = e;
    throwErrno("cannot map", path);
  }
  data_ = static_cast<std::byte*>(p);
}

MappedFile::~MappedFile() { release(); }

void MappedFile::release() noexcept {
  if (data_) ::munmap(data_, std::size_t(size_));
  data_ = nullptr;
  size_ = 0;
}

MappedFile::MappedFile(MappedFile&& other) noexcept
    : data_(std::exchange(other.data_, nullptr)), size_(std::exchange(other.size_, 0)), path_(std::move(other.path_)) {}

MappedFile& MappedFile::operator=(MappedFile&& other) noexcept {
  if (this != &other) {
    release();
    data_ = std::exchange(other.data_, nullptr);
    size_ = std::exchange(other.size_, 0);
    path_ = std::move(other.path_);
  }
  return *this;
}

void MappedFile::adviseSequential() const {
  if (data_) ::madvise(data_, std::size_t(size_), MADV_SEQUENTIAL);
}

void* scratchMap(std::size_t bytes) {
  if (bytes == 0) return nullptr;
  void* p = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED)
    throw ResourceError("cannot allocate a " + std::to_string(bytes >> 20) + " MiB buffer: " + std::strerror(errno));
  return p;
}

void scratchUnmap(void* p, std::size_t bytes) noexcept {
  if (p) ::munmap(p, bytes);
}

void scratchZero(void* p, std::size_t bytes) {
  // MADV_DONTNEED on private anonymous memory: the next touch reads zero pages.
  if (p && ::madvise(p, bytes, MADV_DONTNEED) != 0) std::memset(p, 0, bytes);
}

bool canWrapMapped(std::uint64_t offset, VoxelType type) { return offset % voxelSize(type) == 0; }

Volume wrapMappedVoxels(std::shared_ptr<const MappedFile> file, std::uint64_t offset, Dims dims, VoxelType type) {
  if (!file) throw ValueError("wrapMappedVoxels needs a mapping");
  if (dims.nx <= 0 || dims.ny <= 0 || dims.nz <= 0)
    throw FormatError(file->path() + ": volume dimensions must be positive");
  const std::uint64_t vs = voxelSize(type);
  // Overflow-safe product: each factor is checked against what the file could hold.
  const std::uint64_t nx = std::uint64_t(dims.nx), ny = std::uint64_t(dims.ny), nz = std::uint64_t(dims.nz);
  const std::uint64_t avail = offset <= file->size() ? file->size() - offset : 0;
  const std::uint64_t maxVoxels = avail / vs;
  const bool fits = nx <= maxVoxels && ny <= maxVoxels / nx && nz <= maxVoxels / (nx * ny);
  if (!fits) {
    throw FormatError("truncated " + file->path() + ": header claims " + std::to_string(dims.nx) + " x " +
                      std::to_string(dims.ny) + " x " + std::to_string(dims.nz) + " " + voxelTypeName(type) +
                      " voxels at offset " + std::to_string(offset) + ", file holds " + std::to_string(file->size()) +
                      " bytes");
  }
  if (!canWrapMapped(offset, type))
    throw ValueError(file->path() + ": voxel offset " + std::to_string(offset) + " is not aligned to " +
                     std::to_string(vs) + " bytes");
  std::byte* data = file->mutableData() + offset;
  // The Volume's owner keeps the mapping alive as long as any copy of the Volume exists.
  return Volume::wrap(dims, type, std::shared_ptr<void>(std::const_pointer_cast<MappedFile>(file)), data);
}

Volume tryMapSamples(const std::string& path, std::uint64_t offset, const SampleLayout& layout, std::uint64_t minBytes) {
  // SampleType's first five enumerators coincide with VoxelType (io_util.h).
  const bool native = int(layout.type) <= int(SampleType::Float32);
  if (!native || layout.swapBytes || layout.slope != 1.0 || layout.inter != 0.0) return {};
  const auto type = VoxelType(int(layout.type));
  if (!canWrapMapped(offset, type)) return {};
  const Dims& d = layout.dims;
  if (d.nx <= 0 || d.ny <= 0 || d.nz <= 0) return {};
  // Overflow-safe size check against the threshold (dims are validated by the caller).
  const double bytes = double(d.nx) * double(d.ny) * double(d.nz) * double(voxelSize(type));
  if (bytes < double(minBytes)) return {};
  auto file = std::make_shared<const MappedFile>(path);
  file->adviseSequential();
  return wrapMappedVoxels(std::move(file), offset, d, type);
}

}  // namespace surfwrap::detail

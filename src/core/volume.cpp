#include "surfwrap/core/volume.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

namespace surfwrap {

std::size_t voxelSize(VoxelType type) {
  switch (type) {
    case VoxelType::UInt8:
    case VoxelType::Int8: return 1;
    case VoxelType::Int16:
    case VoxelType::UInt16: return 2;
    case VoxelType::Float32: return 4;
  }
  return 4;
}

const char* voxelTypeName(VoxelType type) {
  switch (type) {
    case VoxelType::UInt8: return "uint8";
    case VoxelType::Int8: return "int8";
    case VoxelType::Int16: return "int16";
    case VoxelType::UInt16: return "uint16";
    case VoxelType::Float32: return "float32";
  }
  return "unknown";
}

std::uint64_t availableMemoryBytes() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  std::uint64_t kb = 0;
  std::string unit;
  while (in >> key >> kb >> unit) {
    if (key == "MemAvailable:") return kb * 1024ull;
  }
  return 8ull << 30;  // unknown platform: assume 8 GiB
}

std::string formatByteCount(std::uint64_t bytes) {
  std::ostringstream s;
  s.precision(3);
  if (bytes >= (1ull << 30)) s << double(bytes) / double(1ull << 30) << " GiB";
  else if (bytes >= (1ull << 20)) s << double(bytes) / double(1ull << 20) << " MiB";
  else s << bytes << " bytes";
  return s.str();
}

void checkAllocation(std::uint64_t bytes, const std::string& what) {
  const std::uint64_t avail = availableMemoryBytes();
  // Leave a margin for the rest of the application (meshes, caches, GUI).
  if (bytes > avail / 10 * 9)
    throw ResourceError(what + " needs " + formatByteCount(bytes) + " but only " + formatByteCount(avail) +
                        " of memory is available");
}

Volume::Volume(Dims dims, VoxelType type) : dims_(dims), type_(type) {
  if (dims.nx <= 0 || dims.ny <= 0 || dims.nz <= 0)
    throw ValueError("volume dimensions must be positive, got " + std::to_string(dims.nx) + " x " +
                     std::to_string(dims.ny) + " x " + std::to_string(dims.nz));
  const std::uint64_t limit = std::numeric_limits<std::int64_t>::max() / 8;
  if (std::uint64_t(dims.nx) > limit / std::uint64_t(dims.ny) ||
      std::uint64_t(dims.nx) * std::uint64_t(dims.ny) > limit / std::uint64_t(dims.nz))
    throw ResourceError("volume dimensions overflow: " + std::to_string(dims.nx) + " x " +
                        std::to_string(dims.ny) + " x " + std::to_string(dims.nz));
  const std::uint64_t bytes = std::uint64_t(dims.count()) * voxelSize(type);
  checkAllocation(bytes, "a " + std::to_string(dims.nx) + " x " + std::to_string(dims.ny) + " x " +
                             std::to_string(dims.nz) + " " + voxelTypeName(type) + " volume");
  std::shared_ptr<std::byte[]> storage(new std::byte[bytes]());
  data_ = storage.get();
  owner_ = std::shared_ptr<void>(storage, storage.get());
}

Volume Volume::wrap(Dims dims, VoxelType type, std::shared_ptr<void> owner, std::byte* data) {
  if (dims.nx <= 0 || dims.ny <= 0 || dims.nz <= 0) throw ValueError("volume dimensions must be positive");
  if (!data) throw ValueError("Volume::wrap needs voxel memory");
  Volume v;
  v.dims_ = dims;
  v.type_ = type;
  v.owner_ = std::move(owner);
  v.data_ = data;
  return v;
}

Volume Volume::clone() const {
  if (empty()) return *this;
  Volume v(dims_, type_);
  std::memcpy(v.data_, data_, byteCount());
  v.indexToWorld_ = indexToWorld_;
  v.axes_ = axes_;
  v.columnMask_ = columnMask_;
  v.format = format;
  v.sourcePath = sourcePath;
  v.isSeismic = isSeismic;
  v.nativeHeader = nativeHeader;
  v.nativeHeaderFormat = nativeHeaderFormat;
  return v;
}

Volume Volume::sameGrid(VoxelType type) const {
  Volume v(dims_, type);
  v.indexToWorld_ = indexToWorld_;
  v.axes_ = axes_;
  v.columnMask_ = columnMask_;
  v.isSeismic = isSeismic;
  v.format = format;
  v.nativeHeader = nativeHeader;
  v.nativeHeaderFormat = nativeHeaderFormat;
  return v;
}

double Volume::value(std::int64_t linear) const {
  return visit([linear](const auto* p) { return double(p[linear]); });
}

void Volume::setValue(std::int64_t linear, double v) {
  visit([linear, v](auto* p) {
    using T = std::remove_cv_t<std::remove_pointer_t<decltype(p)>>;
    if constexpr (std::is_floating_point_v<T>) {
      p[linear] = T(v);
    } else {
      const double lo = double(std::numeric_limits<T>::min());
      const double hi = double(std::numeric_limits<T>::max());
      p[linear] = std::isnan(v) ? T(0) : T(std::clamp(std::round(v), lo, hi));
    }
  });
}

bool Volume::nearestVoxel(const glm::dvec3& p, std::int64_t& linear) const {
  const double fi = std::floor(p.x + 0.5), fj = std::floor(p.y + 0.5), fk = std::floor(p.z + 0.5);
  if (fi < 0 || fj < 0 || fk < 0 || fi >= double(dims_.nx) || fj >= double(dims_.ny) || fk >= double(dims_.nz))
    return false;
  linear = linearIndex(std::int64_t(fi), std::int64_t(fj), std::int64_t(fk));
  return true;
}

glm::dvec3 Volume::toIndex(const glm::dvec3& world) const {
  return glm::dvec3(glm::inverse(indexToWorld_) * glm::dvec4(world, 1.0));
}

glm::dvec3 Volume::spacing() const {
  return {glm::length(glm::dvec3(indexToWorld_[0])), glm::length(glm::dvec3(indexToWorld_[1])),
          glm::length(glm::dvec3(indexToWorld_[2]))};
}

std::int64_t Volume::countNaN() const {
  if (type_ != VoxelType::Float32 || empty()) return 0;
  const float* p = reinterpret_cast<const float*>(data_);
  return std::count_if(p, p + voxelCount(), [](float v) { return std::isnan(v); });
}

std::pair<double, double> Volume::valueRange() const {
  if (empty()) return {0.0, 0.0};
  return visit([n = voxelCount()](const auto* p) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::int64_t i = 0; i < n; ++i) {
      const double v = double(p[i]);
      if (!std::isfinite(v)) continue;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    if (lo > hi) return std::pair<double, double>{0.0, 0.0};
    return std::pair<double, double>{lo, hi};
  });
}

}  // namespace surfwrap

#pragma once
// A scalar volume in the file's native voxel type, with its index-to-world transform and
// the survey numbering users see. Voxel (i,j,k) has its centre at index coordinates
// (i,j,k); i is the fastest axis. For seismic: i = inline, j = crossline, k = sample
// (k grows downward). See shared/DESIGN.md "Coordinates".
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "surfwrap/core/error.h"

namespace surfwrap {

enum class VoxelType : std::uint8_t { UInt8, Int8, Int16, UInt16, Float32 };

std::size_t voxelSize(VoxelType type);
const char* voxelTypeName(VoxelType type);

template <class T> constexpr VoxelType voxelTypeOf();
template <> constexpr VoxelType voxelTypeOf<std::uint8_t>() { return VoxelType::UInt8; }
template <> constexpr VoxelType voxelTypeOf<std::int8_t>() { return VoxelType::Int8; }
template <> constexpr VoxelType voxelTypeOf<std::int16_t>() { return VoxelType::Int16; }
template <> constexpr VoxelType voxelTypeOf<std::uint16_t>() { return VoxelType::UInt16; }
template <> constexpr VoxelType voxelTypeOf<float>() { return VoxelType::Float32; }

struct Dims {
  std::int64_t nx = 0, ny = 0, nz = 0;
  std::int64_t count() const { return nx * ny * nz; }
  bool operator==(const Dims&) const = default;
};

/// Maps an index along one axis to the number users see: inline/crossline numbers,
/// time in ms or depth in m, slice numbers for medical data. Fractional values allowed.
struct AxisNumbering {
  double first = 0.0;    ///< survey number of index 0
  double step = 1.0;     ///< survey increment per index (non-zero; may be negative)
  std::string name;      ///< "Inline", "Crossline", "Time", "Depth", "X", "Y", "Z", "Slice"
  std::string unit;      ///< "ms", "m", "mm", "" for counts
  double toSurvey(double index) const { return first + step * index; }
  double toIndex(double survey) const { return (survey - first) / step; }
};

/// Throws ResourceError when `bytes` cannot reasonably be allocated on this machine
/// (more than the memory available). Readers call this before any big allocation.
void checkAllocation(std::uint64_t bytes, const std::string& what);
/// "1.5 GiB", "12 MiB", "512 bytes": sizes in messages.
std::string formatByteCount(std::uint64_t bytes);
/// Memory currently available to the process, in bytes (MemAvailable).
std::uint64_t availableMemoryBytes();

class Volume {
public:
  Volume() = default;
  /// Allocates zeroed voxels. Throws ValueError for non-positive dims, ResourceError if too big.
  Volume(Dims dims, VoxelType type);
  /// Wraps externally owned voxel memory (memory-mapped files); `owner` keeps it alive.
  static Volume wrap(Dims dims, VoxelType type, std::shared_ptr<void> owner, std::byte* data);

  bool empty() const { return data_ == nullptr; }
  const Dims& dims() const { return dims_; }
  std::int64_t nx() const { return dims_.nx; }
  std::int64_t ny() const { return dims_.ny; }
  std::int64_t nz() const { return dims_.nz; }
  std::int64_t voxelCount() const { return dims_.count(); }
  VoxelType type() const { return type_; }
  std::size_t byteCount() const { return std::size_t(voxelCount()) * voxelSize(type_); }

  std::int64_t linearIndex(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return i + dims_.nx * (j + dims_.ny * k);
  }
  bool contains(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < dims_.nx && j < dims_.ny && k < dims_.nz;
  }

  /// Voxel value converted to double (NaN stays NaN). No bounds check.
  double value(std::int64_t linear) const;
  double value(std::int64_t i, std::int64_t j, std::int64_t k) const { return value(linearIndex(i, j, k)); }
  /// Stores v converted (and clamped) to the voxel type. No bounds check.
  void setValue(std::int64_t linear, double v);
  void setValue(std::int64_t i, std::int64_t j, std::int64_t k, double v) { setValue(linearIndex(i, j, k), v); }

  /// Nearest voxel to an index-space position; false if it lies outside the volume.
  bool nearestVoxel(const glm::dvec3& p, std::int64_t& linear) const;

  std::byte* bytes() { return data_; }
  const std::byte* bytes() const { return data_; }
  template <class T> T* data() { checkType<T>(); return reinterpret_cast<T*>(data_); }
  template <class T> const T* data() const { checkType<T>(); return reinterpret_cast<const T*>(data_); }

  /// Calls f(const T* voxels) with the voxel array in its native type.
  template <class F> decltype(auto) visit(F&& f) const {
    switch (type_) {
      case VoxelType::UInt8: return f(reinterpret_cast<const std::uint8_t*>(data_));
      case VoxelType::Int8: return f(reinterpret_cast<const std::int8_t*>(data_));
      case VoxelType::Int16: return f(reinterpret_cast<const std::int16_t*>(data_));
      case VoxelType::UInt16: return f(reinterpret_cast<const std::uint16_t*>(data_));
      case VoxelType::Float32: break;
    }
    return f(reinterpret_cast<const float*>(data_));
  }
  template <class F> decltype(auto) visit(F&& f) {
    switch (type_) {
      case VoxelType::UInt8: return f(reinterpret_cast<std::uint8_t*>(data_));
      case VoxelType::Int8: return f(reinterpret_cast<std::int8_t*>(data_));
      case VoxelType::Int16: return f(reinterpret_cast<std::int16_t*>(data_));
      case VoxelType::UInt16: return f(reinterpret_cast<std::uint16_t*>(data_));
      case VoxelType::Float32: break;
    }
    return f(reinterpret_cast<float*>(data_));
  }

  /// Index (i,j,k,1) to world (x,y,z,1); columns 0..2 are the axis vectors.
  const glm::dmat4& indexToWorld() const { return indexToWorld_; }
  void setIndexToWorld(const glm::dmat4& m) { indexToWorld_ = m; }
  glm::dvec3 toWorld(const glm::dvec3& index) const { return glm::dvec3(indexToWorld_ * glm::dvec4(index, 1.0)); }
  glm::dvec3 toIndex(const glm::dvec3& world) const;
  /// Length of each index axis in world units.
  glm::dvec3 spacing() const;

  std::array<AxisNumbering, 3>& axes() { return axes_; }
  const std::array<AxisNumbering, 3>& axes() const { return axes_; }

  /// Per (i,j) column validity, nx*ny entries (1 = real trace). Empty = all valid.
  /// SEG-Y readers mark missing traces here instead of mis-sorting them.
  std::vector<std::uint8_t>& columnMask() { return columnMask_; }
  const std::vector<std::uint8_t>& columnMask() const { return columnMask_; }
  bool columnValid(std::int64_t i, std::int64_t j) const {
    return columnMask_.empty() || columnMask_[std::size_t(i + dims_.nx * j)] != 0;
  }

  /// "NIfTI", "NRRD", "MetaImage", "SEG-Y", "DICOM", "OpenVDB", "synthetic"...
  std::string format;
  /// The file it came from, if any.
  std::string sourcePath;
  /// True for seismic data (axis k is time/depth, numbering from the survey).
  bool isSeismic = false;
  /// The source file's header as read (host byte order), so a writer of the same format can
  /// reuse it and label maps overlay the source exactly; null when there is none.
  std::shared_ptr<const std::vector<std::uint8_t>> nativeHeader;
  /// Which header nativeHeader holds: "NIfTI-1", "NIfTI-2", or "" for none.
  std::string nativeHeaderFormat;

  /// Copies of a Volume share voxel memory (cheap, like a shared_ptr); clone() copies it.
  Volume clone() const;
  /// A new zeroed volume with the same grid (dims, transform, numbering, mask).
  Volume sameGrid(VoxelType type) const;
  /// Number of NaN voxels (always 0 for integer types).
  std::int64_t countNaN() const;
  /// Minimum and maximum finite values; {0,0} for an all-NaN volume.
  std::pair<double, double> valueRange() const;

private:
  template <class T> void checkType() const {
    if (voxelTypeOf<T>() != type_)
      throw ValueError(std::string("volume holds ") + voxelTypeName(type_) + " voxels, not " +
                       voxelTypeName(voxelTypeOf<T>()));
  }

  Dims dims_;
  VoxelType type_ = VoxelType::UInt8;
  std::shared_ptr<void> owner_;
  std::byte* data_ = nullptr;
  glm::dmat4 indexToWorld_{1.0};
  std::array<AxisNumbering, 3> axes_{AxisNumbering{0, 1, "X", ""}, AxisNumbering{0, 1, "Y", ""},
                                     AxisNumbering{0, 1, "Z", ""}};
  std::vector<std::uint8_t> columnMask_;
};

}  // namespace surfwrap

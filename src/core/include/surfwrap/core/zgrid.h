#pragma once
// A Z-grid (thesis 2.2, 3.5.3, C.4.2): one vertical position per (i,j) column of a target
// volume, the representation of a horizon that does not overlap itself in Z. Values are
// index-space k (sub-sample, k grows downward); NaN marks an undefined node (a hole).
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "surfwrap/core/error.h"

namespace surfwrap {

class Volume;

class ZGrid {
public:
  ZGrid() = default;
  /// An nx x ny grid with every node undefined. Throws ValueError for non-positive sizes.
  ZGrid(std::int64_t nx, std::int64_t ny);
  /// An nx x ny grid holding `k` (size nx*ny, column i + nx*j). Throws ValueError on a size mismatch.
  ZGrid(std::int64_t nx, std::int64_t ny, std::vector<float> k);
  /// An all-undefined grid with one node per trace column of `volume`.
  static ZGrid forVolume(const Volume& volume);

  std::int64_t nx() const { return nx_; }
  std::int64_t ny() const { return ny_; }
  std::size_t size() const { return k_.size(); }
  bool empty() const { return k_.empty(); }
  bool contains(std::int64_t i, std::int64_t j) const { return i >= 0 && j >= 0 && i < nx_ && j < ny_; }
  std::size_t index(std::int64_t i, std::int64_t j) const { return std::size_t(i + nx_ * j); }

  /// k at column (i,j); NaN when undefined. No bounds check.
  float at(std::int64_t i, std::int64_t j) const { return k_[index(i, j)]; }
  void set(std::int64_t i, std::int64_t j, float k) { k_[index(i, j)] = k; }
  void clear(std::int64_t i, std::int64_t j) { k_[index(i, j)] = undefined(); }
  bool defined(std::int64_t i, std::int64_t j) const { return !std::isnan(at(i, j)); }

  std::vector<float>& values() { return k_; }
  const std::vector<float>& values() const { return k_; }

  std::size_t definedCount() const;
  /// Smallest and largest defined k; {NaN, NaN} when nothing is defined.
  std::pair<float, float> kRange() const;
  /// Adds dk to every defined node (a static shift, C.4.2).
  void shift(double dk);
  /// True when both grids have the same nx, ny.
  bool sameShape(const ZGrid& other) const { return nx_ == other.nx_ && ny_ == other.ny_; }

  static constexpr float undefined() { return std::numeric_limits<float>::quiet_NaN(); }

private:
  std::int64_t nx_ = 0, ny_ = 0;
  std::vector<float> k_;
};

/// Vertical agreement of two Z-grids over the columns defined in both (the thesis's
/// K12CD measure, 4.1.1.1: the vertical separation at each X-Y position).
struct ZGridComparison {
  std::size_t compared = 0;      ///< columns defined in both
  std::size_t onlyInA = 0;       ///< defined in `a` but not in `b`
  std::size_t onlyInB = 0;       ///< defined in `b` but not in `a`
  double meanAbs = 0.0;          ///< mean |a - b| in samples
  double maxAbs = 0.0;           ///< largest |a - b| in samples
  double rms = 0.0;              ///< root mean square of a - b
  double meanSigned = 0.0;       ///< mean of a - b (positive: a is deeper)
  /// Share (0..1) of compared columns with |a - b| <= tolerance.
  double shareWithin(double tolerance) const;
  std::vector<float> absDiff;    ///< |a - b| per compared column (for shareWithin)
};

/// Throws ValueError if the shapes differ.
ZGridComparison compareZGrids(const ZGrid& a, const ZGrid& b);

}  // namespace surfwrap

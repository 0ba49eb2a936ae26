#pragma once
// Value histogram of a volume, for the target-range palette (thesis C.3.1.1).
#include <cstdint>
#include <vector>

#include "surfwrap/core/progress.h"
#include "surfwrap/core/volume.h"

namespace surfwrap {

struct Histogram {
  double lo = 0.0, hi = 0.0;          ///< value range covered by the bins
  std::vector<std::int64_t> counts;   ///< counts.size() bins of equal width
  std::int64_t nanCount = 0;          ///< NaN voxels (not in any bin)
  double binWidth() const { return counts.empty() ? 0.0 : (hi - lo) / double(counts.size()); }
  double binCentre(std::size_t b) const { return lo + (double(b) + 0.5) * binWidth(); }
  /// Value below which `fraction` of the finite voxels lie (bin resolution).
  double quantile(double fraction) const;
};

/// Histogram over the volume's finite value range (or [lo,hi] if given, lo < hi).
/// Throws ValueError for bins == 0 or an inverted range.
Histogram computeHistogram(const Volume& volume, std::size_t bins = 256, double lo = 0.0, double hi = 0.0,
                           Progress* progress = nullptr);

}  // namespace surfwrap

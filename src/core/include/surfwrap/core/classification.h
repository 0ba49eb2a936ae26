#pragma once
// Voxel classification by double thresholding (thesis 3.4, eq. 3.1): a voxel is a target
// voxel when its value lies in one of up to two inclusive ranges. NaN is never target.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "surfwrap/core/progress.h"
#include "surfwrap/core/volume.h"

namespace surfwrap {

struct TargetRange {
  double lo = 0.0;
  double hi = 0.0;
  bool contains(double v) const { return v >= lo && v <= hi; }  // false for NaN
  /// Parses "LO:HI"; throws ValueError for malformed text or LO > HI.
  static TargetRange parse(const std::string& text);
};

class Classifier {
public:
  Classifier() = default;
  /// Throws ValueError if a range is inverted (lo > hi) or not finite.
  explicit Classifier(TargetRange first, std::optional<TargetRange> second = std::nullopt);

  bool isTarget(double v) const { return first_.contains(v) || (second_ && second_->contains(v)); }
  /// 0 = background, 1 = first range, 2 = second range only.
  std::uint8_t rangeOf(double v) const {
    return first_.contains(v) ? 1 : (second_ && second_->contains(v)) ? 2 : 0;
  }
  const TargetRange& first() const { return first_; }
  const std::optional<TargetRange>& second() const { return second_; }

private:
  TargetRange first_{};
  std::optional<TargetRange> second_;
};

/// Per-voxel labels (0 background, 1 first range, 2 second range), same grid as `volume`.
/// Voxels in masked-out (missing) SEG-Y columns are background.
Volume classify(const Volume& volume, const Classifier& classifier, Progress* progress = nullptr);

/// Number of target voxels.
std::int64_t countTargets(const Volume& labels);

}  // namespace surfwrap

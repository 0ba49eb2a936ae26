#include "surfwrap/core/histogram.h"

#include <cmath>

namespace surfwrap {

double Histogram::quantile(double fraction) const {
  std::int64_t total = 0;
  for (auto c : counts) total += c;
  if (total == 0) return lo;
  const double target = fraction * double(total);
  std::int64_t acc = 0;
  for (std::size_t b = 0; b < counts.size(); ++b) {
    acc += counts[b];
    if (double(acc) >= target) return lo + double(b + 1) * binWidth();
  }
  return hi;
}

Histogram computeHistogram(const Volume& volume, std::size_t bins, double lo, double hi, Progress* progress) {
  if (bins == 0) throw ValueError("a histogram needs at least one bin");
  if (lo > hi) throw ValueError("inverted histogram range");
  if (volume.empty()) throw ValueError("cannot compute the histogram of an empty volume");
  Histogram h;
  if (lo == hi) {
    std::tie(lo, hi) = volume.valueRange();
    if (lo == hi) hi = lo + 1.0;
  }
  h.lo = lo;
  h.hi = hi;
  h.counts.assign(bins, 0);
  const double scale = double(bins) / (hi - lo);
  const std::int64_t n = volume.voxelCount();
  volume.visit([&](const auto* p) {
    for (std::int64_t i = 0; i < n; ++i) {
      const double v = double(p[i]);
      if (std::isnan(v)) { ++h.nanCount; continue; }
      if (v < lo || v > hi) continue;
      std::size_t b = std::size_t((v - lo) * scale);
      if (b >= bins) b = bins - 1;
      ++h.counts[b];
      if ((i & 0xFFFFFF) == 0) reportProgress(progress, double(i) / double(n), "histogram");
    }
  });
  return h;
}

}  // namespace surfwrap

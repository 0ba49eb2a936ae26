#include "surfwrap/core/zgrid.h"

#include <algorithm>
#include <string>

#include "surfwrap/core/volume.h"

namespace surfwrap {

ZGrid::ZGrid(std::int64_t nx, std::int64_t ny) {
  if (nx <= 0 || ny <= 0)
    throw ValueError("Z-grid size must be positive, got " + std::to_string(nx) + " x " + std::to_string(ny));
  checkAllocation(std::uint64_t(nx) * std::uint64_t(ny) * sizeof(float), "Z-grid");
  nx_ = nx;
  ny_ = ny;
  k_.assign(std::size_t(nx * ny), undefined());
}

ZGrid::ZGrid(std::int64_t nx, std::int64_t ny, std::vector<float> k) : ZGrid(nx, ny) {
  if (k.size() != k_.size())
    throw ValueError("Z-grid of " + std::to_string(nx) + " x " + std::to_string(ny) + " needs " +
                     std::to_string(k_.size()) + " values, got " + std::to_string(k.size()));
  k_ = std::move(k);
}

ZGrid ZGrid::forVolume(const Volume& volume) { return ZGrid(volume.nx(), volume.ny()); }

std::size_t ZGrid::definedCount() const {
  return std::size_t(std::count_if(k_.begin(), k_.end(), [](float v) { return !std::isnan(v); }));
}

std::pair<float, float> ZGrid::kRange() const {
  float lo = undefined(), hi = undefined();
  for (float v : k_) {
    if (std::isnan(v)) continue;
    if (std::isnan(lo) || v < lo) lo = v;
    if (std::isnan(hi) || v > hi) hi = v;
  }
  return {lo, hi};
}

void ZGrid::shift(double dk) {
  for (float& v : k_)
    if (!std::isnan(v)) v = float(double(v) + dk);
}

double ZGridComparison::shareWithin(double tolerance) const {
  if (absDiff.empty()) return 0.0;
  const auto n = std::count_if(absDiff.begin(), absDiff.end(), [&](float d) { return double(d) <= tolerance; });
  return double(n) / double(absDiff.size());
}

ZGridComparison compareZGrids(const ZGrid& a, const ZGrid& b) {
  if (!a.sameShape(b))
    throw ValueError("cannot compare Z-grids of " + std::to_string(a.nx()) + " x " + std::to_string(a.ny()) +
                     " and " + std::to_string(b.nx()) + " x " + std::to_string(b.ny()) + " columns");
  ZGridComparison c;
  double sumAbs = 0.0, sumSq = 0.0, sum = 0.0;
  for (std::size_t n = 0; n < a.size(); ++n) {
    const float va = a.values()[n], vb = b.values()[n];
    const bool da = !std::isnan(va), db = !std::isnan(vb);
    if (da && !db) ++c.onlyInA;
    if (db && !da) ++c.onlyInB;
    if (!da || !db) continue;
    const double d = double(va) - double(vb);
    c.absDiff.push_back(float(std::abs(d)));
    sumAbs += std::abs(d);
    sumSq += d * d;
    sum += d;
    c.maxAbs = std::max(c.maxAbs, std::abs(d));
  }
  c.compared = c.absDiff.size();
  if (c.compared) {
    c.meanAbs = sumAbs / double(c.compared);
    c.rms = std::sqrt(sumSq / double(c.compared));
    c.meanSigned = sum / double(c.compared);
  }
  return c;
}

}  // namespace surfwrap

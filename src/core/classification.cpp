#include "surfwrap/core/classification.h"

#include <cmath>
#include <sstream>

#include <tbb/parallel_for.h>

namespace surfwrap {

TargetRange TargetRange::parse(const std::string& text) {
  const auto colon = text.find(':', text.empty() ? 0 : 1);  // allow a leading minus sign
  if (colon == std::string::npos)
    throw ValueError("a range must be written LO:HI, got '" + text + "'");
  TargetRange r;
  try {
    std::size_t used = 0;
    r.lo = std::stod(text.substr(0, colon), &used);
    if (used != colon) throw std::invalid_argument("lo");
    const std::string hiText = text.substr(colon + 1);
    r.hi = std::stod(hiText, &used);
    if (used != hiText.size()) throw std::invalid_argument("hi");
  } catch (const std::logic_error&) {
    throw ValueError("a range must be written LO:HI with two numbers, got '" + text + "'");
  }
  if (!std::isfinite(r.lo) || !std::isfinite(r.hi)) throw ValueError("range bounds must be finite: '" + text + "'");
  if (r.lo > r.hi)
    throw ValueError("inverted range '" + text + "': the lower bound is above the upper bound");
  return r;
}

Classifier::Classifier(TargetRange first, std::optional<TargetRange> second) : first_(first), second_(second) {
  auto check = [](const TargetRange& r, const char* which) {
    if (!std::isfinite(r.lo) || !std::isfinite(r.hi))
      throw ValueError(std::string(which) + " target range has a bound that is not finite");
    if (r.lo > r.hi) {
      std::ostringstream s;
      s << which << " target range is inverted: " << r.lo << " > " << r.hi;
      throw ValueError(s.str());
    }
  };
  check(first_, "the first");
  if (second_) check(*second_, "the second");
}

Volume classify(const Volume& volume, const Classifier& classifier, Progress* progress) {
  if (volume.empty()) throw ValueError("cannot classify an empty volume");
  Volume labels = volume.sameGrid(VoxelType::UInt8);
  std::uint8_t* out = labels.data<std::uint8_t>();
  const std::int64_t nx = volume.nx(), ny = volume.ny(), nz = volume.nz();
  const std::int64_t slice = nx * ny;
  volume.visit([&](const auto* in) {
    tbb::parallel_for(std::int64_t(0), nz, [&](std::int64_t k) {
      const std::int64_t base = k * slice;
      for (std::int64_t c = 0; c < slice; ++c) {
        const bool valid = volume.columnValid(c % nx, c / nx);
        out[base + c] = valid ? classifier.rangeOf(double(in[base + c])) : 0;
      }
    });
  });
  reportProgress(progress, 1.0, "classifying voxels");
  return labels;
}

std::int64_t countTargets(const Volume& labels) {
  const std::uint8_t* p = labels.data<std::uint8_t>();
  std::int64_t n = 0;
  for (std::int64_t i = 0; i < labels.voxelCount(); ++i) n += p[i] != 0;
  return n;
}

}  // namespace surfwrap

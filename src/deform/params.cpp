#include "surfwrap/deform/params.h"

#include <cmath>
#include <sstream>
#include <string>

#include "surfwrap/core/error.h"

namespace surfwrap {

DeformParams DeformParams::drapingDefaults() {
  // Table C.2: identical to Table C.1 except the constraint, so draped output stays single-Z.
  DeformParams p;
  p.constraint = DeformationConstraint::TimeOnly;
  return p;
}

namespace {
std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
void requireRange(double v, double lo, double hi, const char* name) {
  if (!std::isfinite(v) || v < lo || v > hi)
    throw ValueError(std::string(name) + " must be in " + num(lo) + ".." + num(hi) + " (got " + num(v) + ")");
}
}  // namespace

void DeformParams::validate() const {
  requireRange(permeability, 0.0, 1.0, "permeability");
  requireRange(elasticity, 0.0, 1.0, "elasticity");
  if (!std::isfinite(zScale) || zScale <= 0.0 || zScale > 100.0)
    throw ValueError("z-scale must be > 0 and <= 100 (got " + num(zScale) + ")");
  if (!std::isfinite(snapFwd) || snapFwd < 0.0 || snapFwd > 1000.0)
    throw ValueError("snap forward window must be in 0..1000 voxels (got " + num(snapFwd) + ")");
  if (!std::isfinite(snapBwd) || snapBwd < 0.0 || snapBwd > 1000.0)
    throw ValueError("snap backward window must be in 0..1000 voxels (got " + num(snapBwd) + ")");
  if (maxSteps < 0 || maxSteps > 1000000)
    throw ValueError("max steps must be in 0..1000000 (got " + std::to_string(maxSteps) + ")");
  requireRange(forcingLimit, 0.0, 100.0, "forcing limit");
  requireRange(tangentialRelaxation, 0.0, 1.0, "tangential relaxation");
  if (tangentialSubsteps < 0 || tangentialSubsteps > 64)
    throw ValueError("tangential sub-steps must be in 0..64 (got " + std::to_string(tangentialSubsteps) + ")");
  if (!std::isfinite(convergence) || convergence < 0.0)
    throw ValueError("convergence threshold must be >= 0 (got " + num(convergence) + ")");
}

const char* toString(DeformationConstraint c) {
  switch (c) {
    case DeformationConstraint::None: return "none";
    case DeformationConstraint::NoTime: return "no-time";
    case DeformationConstraint::TimeOnly: return "time-only";
  }
  return "none";
}

const char* toString(SnapMode m) {
  switch (m) {
    case SnapMode::None: return "none";
    case SnapMode::Peak: return "peak";
    case SnapMode::Trough: return "trough";
  }
  return "none";
}

DeformationConstraint parseConstraint(const std::string& text) {
  if (text == "none") return DeformationConstraint::None;
  if (text == "no-time") return DeformationConstraint::NoTime;
  if (text == "time-only") return DeformationConstraint::TimeOnly;
  throw ValueError("unknown deformation constraint '" + text + "' (use none, no-time or time-only)");
}

SnapMode parseSnapMode(const std::string& text) {
  if (text == "none") return SnapMode::None;
  if (text == "peak") return SnapMode::Peak;
  if (text == "trough") return SnapMode::Trough;
  throw ValueError("unknown snap mode '" + text + "' (use none, peak or trough)");
}

}  // namespace surfwrap

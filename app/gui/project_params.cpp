#include "project_params.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>
#include <utility>

#include "surfwrap/core/error.h"

namespace surfwrap::gui {
namespace {
std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
double toDouble(const std::string& name, const std::string& v) {
  double out = 0.0;
  auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
  if (ec != std::errc() || p != v.data() + v.size() || !std::isfinite(out))
    throw ValueError("parameter " + name + ": bad number '" + v + "'");
  return out;
}
bool toBool(const std::string& name, const std::string& v) {
  if (v == "1" || v == "true" || v == "on") return true;
  if (v == "0" || v == "false" || v == "off") return false;
  throw ValueError("parameter " + name + ": expected on/off, got '" + v + "'");
}
}  // namespace

ParamWords paramsToWords(const DeformParams& p) {
  return {{"expand", p.expand ? "on" : "off"},
          {"permeability", num(p.permeability)},
          {"elasticity", num(p.elasticity)},
          {"constraint", toString(p.constraint)},
          {"z-scale", num(p.zScale)},
          {"solid-boundary", p.solidBoundary ? "on" : "off"},
          {"prevent-intersections", p.preventIntersections ? "on" : "off"},
          {"guard-radius", p.localGuardRadius ? "local" : "basis"},
          {"fold-guard", p.foldGuard() ? "on" : "off"},
          {"snap-up", toString(p.snapUp)},
          {"snap-down", toString(p.snapDown)},
          {"snap-fwd", num(p.snapFwd)},
          {"snap-bwd", num(p.snapBwd)},
          {"max-steps", std::to_string(p.maxSteps)},
          {"convergence", num(p.convergence)}};
}

DeformParams paramsFromWords(const ParamWords& words, DeformParams p) {
  for (const auto& [k, v] : words) {
    if (k == "expand") p.expand = toBool(k, v);
    else if (k == "permeability") p.permeability = toDouble(k, v);
    else if (k == "elasticity") p.elasticity = toDouble(k, v);
    else if (k == "constraint") {
      try { p.constraint = parseConstraint(v); } catch (const Error&) { throw ValueError("parameter constraint: unknown value '" + v + "'"); }
    }
    else if (k == "z-scale") p.zScale = toDouble(k, v);
    else if (k == "solid-boundary") p.solidBoundary = toBool(k, v);
    else if (k == "prevent-intersections") p.preventIntersections = toBool(k, v);
    else if (k == "guard-radius") {  // absent in projects from before it: the thesis radius (base)
      if (v == "basis") p.localGuardRadius = false;
      else if (v == "local") p.localGuardRadius = true;
      else throw ValueError("parameter guard-radius: expected basis/local, got '" + v + "'");
    }
    else if (k == "fold-guard") {
      if (toBool(k, v)) p.enableFoldGuard();
      else p.disableFoldGuard();
    }
    else if (k == "snap-up" || k == "snap-down") {
      SnapMode m;
      try { m = parseSnapMode(v); } catch (const Error&) { throw ValueError("parameter " + k + ": unknown value '" + v + "'"); }
      (k == "snap-up" ? p.snapUp : p.snapDown) = m;
    }
    else if (k == "snap-fwd") p.snapFwd = toDouble(k, v);
    else if (k == "snap-bwd") p.snapBwd = toDouble(k, v);
    else if (k == "max-steps") {
      const double d = toDouble(k, v);
      if (d != std::floor(d) || d < 0 || d > 1e6) throw ValueError("parameter max-steps: bad count '" + v + "'");
      p.maxSteps = int(d);
    }
    else if (k == "convergence") p.convergence = toDouble(k, v);
    else throw ValueError("unknown parameter '" + k + "'");
  }
  p.validate();
  return p;
}

ParamWords drapingParamsToWords(const DeformParams& p, bool raise) {
  DeformParams q = p;
  q.expand = true;
  ParamWords w = paramsToWords(q);
  w.emplace_back("raise", raise ? "on" : "off");
  return w;
}

DrapingParams drapingParamsFromWords(const ParamWords& words, DeformParams base) {
  ParamWords rest;
  std::optional<bool> raise;
  for (const auto& [k, v] : words) {
    if (k == "raise") raise = toBool(k, v);
    else rest.emplace_back(k, v);
  }
  DrapingParams out;
  out.params = paramsFromWords(rest, base);
  if (raise) {
    out.raise = *raise;
  } else {  // a project from before the CLI convention: expand meant Raise Mesh
    out.raise = out.params.expand;
    if (!out.raise) std::swap(out.params.snapUp, out.params.snapDown);
  }
  out.params.expand = true;
  return out;
}

}  // namespace surfwrap::gui

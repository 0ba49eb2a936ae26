#include "deform_flags.h"

#include <string>

#include "surfwrap/core/error.h"

namespace surfwrap::cli {

std::set<std::string> withDeformValueFlags(std::set<std::string> flags) {
  flags.insert({"--elasticity", "--permeability", "--constraint", "--z-scale", "--snap-up", "--snap-down", "--snap-fwd",
                "--snap-bwd", "--max-steps", "--convergence", "--forcing-limit", "--tangential-relaxation",
                "--tangential-substeps", "--guard-radius"});
  return flags;
}

std::set<std::string> withDeformSwitches(std::set<std::string> switches) {
  switches.insert({"--no-solid-boundary", "--prevent-intersections", "--fold-guard"});
  return switches;
}

void applyDeformFlags(const Args& args, DeformParams& p) {
  p.elasticity = args.getDouble("--elasticity", p.elasticity);
  p.permeability = args.getDouble("--permeability", p.permeability);
  if (auto c = args.get("--constraint")) p.constraint = parseConstraint(*c);
  p.zScale = args.getDouble("--z-scale", p.zScale);
  if (args.has("--no-solid-boundary")) p.solidBoundary = false;
  if (args.has("--prevent-intersections")) p.preventIntersections = true;
  // Prevent Intersections' radius (docs/deformation.md, Decisions): basis = the thesis' 1.1 x
  // the basis' mean edge; local = from the spacing around each pair, for contracting meshes.
  if (auto r = args.get("--guard-radius")) {
    if (*r == "basis")
      p.localGuardRadius = false;
    else if (*r == "local")
      p.localGuardRadius = true;
    else
      throw ValueError("--guard-radius must be basis or local (got \"" + *r + "\")");
    if (!p.preventIntersections)
      throw ValueError("--guard-radius is the radius of --prevent-intersections; give both, or neither");
  }
  if (auto m = args.get("--snap-up")) p.snapUp = parseSnapMode(*m);
  if (auto m = args.get("--snap-down")) p.snapDown = parseSnapMode(*m);
  p.snapFwd = args.getDouble("--snap-fwd", p.snapFwd);
  p.snapBwd = args.getDouble("--snap-bwd", p.snapBwd);
  p.maxSteps = int(args.getInt("--max-steps", p.maxSteps));
  p.convergence = args.getDouble("--convergence", p.convergence);
  // Fold guard (docs/deformation.md, Decisions): off = the thesis model; --fold-guard sets the
  // measured values, the three numeric flags override its parts.
  if (args.has("--fold-guard")) p.enableFoldGuard();
  p.forcingLimit = args.getDouble("--forcing-limit", p.forcingLimit);
  p.tangentialRelaxation = args.getDouble("--tangential-relaxation", p.tangentialRelaxation);
  if (args.has("--tangential-substeps")) {
    const long n = args.getInt("--tangential-substeps", 0);
    if (n < 0 || n > 64) throw ValueError("--tangential-substeps must be in 0..64 (got " + std::to_string(n) + ")");
    p.tangentialSubsteps = int(n);
  }
}

}  // namespace surfwrap::cli

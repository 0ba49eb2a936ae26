#include "run_checks.h"

#include <cmath>
#include <ostream>

#include "surfwrap/core/error.h"

namespace surfwrap::cli {

void checkRangeSelectsVoxels(const Volume& volume, const Classifier& classifier, const std::string& volumePath) {
  // One pass that stops at the first target voxel (cheaper than classify() on a big volume).
  const std::int64_t nx = volume.nx(), ny = volume.ny(), nz = volume.nz();
  const bool any = volume.visit([&](const auto* v) {
    for (std::int64_t k = 0; k < nz; ++k)
      for (std::int64_t j = 0; j < ny; ++j)
        for (std::int64_t i = 0; i < nx; ++i)
          if (volume.columnValid(i, j) && classifier.isTarget(double(v[i + nx * (j + ny * k)]))) return true;
    return false;
  });
  if (any) return;
  const auto [lo, hi] = volume.valueRange();
  std::string ranges = "--range " + formatNumber(classifier.first().lo) + ":" + formatNumber(classifier.first().hi);
  if (classifier.second()) ranges += " and --range2 " + formatNumber(classifier.second()->lo) + ":" + formatNumber(classifier.second()->hi);
  throw ValueError(ranges + " select" + (classifier.second() ? "" : "s") + " no voxel of " + volumePath +
                   " (its values span " + formatNumber(lo) + ".." + formatNumber(hi) + ")");
}

long stepsFlag(const Args& args, DeformParams& params) {
  const auto text = args.get("--steps");
  if (!text) return -1;
  const long steps = parseInt(*text, "--steps");
  if (steps < 0 || steps > 1000000) throw ValueError("--steps must be between 0 and 1000000, got " + *text);
  if (args.has("--max-steps") && steps > params.maxSteps)
    throw ValueError("--steps " + *text + " lies past --max-steps " + std::to_string(params.maxSteps));
  params.maxSteps = int(steps);
  return steps;
}

void checkStartOnTarget(std::size_t startedOnTarget, std::size_t vertices, const std::string& hint, std::ostream& err) {
  if (startedOnTarget == 0) return;
  if (startedOnTarget >= vertices)
    throw ValueError("all " + std::to_string(vertices) + " basis vertices start on target voxels, so none can move; " +
                     hint);
  err << "surfwrap: warning: " << startedOnTarget << " of " << vertices << " basis vertices start on target voxels; "
      << hint << "\n";
}

void warnGuardStall(std::size_t stalledAt, bool localRadius, std::ostream& err) {
  if (stalledAt == 0) return;
  err << "surfwrap: warning: from step " << stalledAt
      << " on, Prevent Intersections sent back over half the vertices in every step, so the mesh stalled";
  if (localRadius)
    err << "; run without --prevent-intersections, or from a basis nearer the target\n";
  else
    err << " (the guard's radius is fixed by the basis' edge length); run with --guard-radius local, without "
           "--prevent-intersections, or from a basis nearer the target\n";
}

std::size_t tightenOrKeep(WrapSession& session, std::size_t step, int passes, std::string& error) {
  try {
    return session.tighten(step, passes);
  } catch (const ResourceError& e) {
    error = e.what();
    return session.stepCount() - 1;
  }
}

int outOfMemoryExit(const RunSummary& run, const std::string& tightenError, std::size_t stepUsed, std::ostream& err) {
  if (run.outOfMemory) {
    err << "surfwrap: error: memory ran out in step " << run.stepsComputed + 1 << "; the outputs hold step " << stepUsed
        << "\n";
    return 1;
  }
  if (!tightenError.empty()) {
    err << "surfwrap: error: " << tightenError << "; the outputs hold step " << stepUsed << "\n";
    return 1;
  }
  return 0;
}

}  // namespace surfwrap::cli

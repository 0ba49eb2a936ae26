#pragma once
// Checks `wrap` and `drape` share, so both commands refuse the same degenerate input with
// the same message and treat --steps alike (docs/cli.md "Runs").
#include <cstddef>
#include <iosfwd>
#include <string>

#include "args.h"
#include "surfwrap/core/classification.h"
#include "surfwrap/core/volume.h"
#include "surfwrap/deform/params.h"
#include "surfwrap/deform/wrap_session.h"

namespace surfwrap::cli {

/// Throws ValueError "--range ... selects no voxel of VOLUME (its values span a..b)" when no
/// voxel of a valid column is target: the run would only shrink to the step cap.
void checkRangeSelectsVoxels(const Volume& volume, const Classifier& classifier, const std::string& volumePath);

/// --steps N (the state to write): -1 when absent. N must lie in 0..1000000 and, when
/// --max-steps is given too, not past it; both are checked before the run. The run then
/// stops at step N, because later states are never shown (params.maxSteps = N).
long stepsFlag(const Args& args, DeformParams& params);

/// Every basis vertex on target voxels: ValueError (nothing can move). Some of them: one
/// warning line on `err`. `hint` ends the message ("the basis should enclose the target").
void checkStartOnTarget(std::size_t startedOnTarget, std::size_t vertices, const std::string& hint, std::ostream& err);

/// One warning line if Prevent Intersections stalled the run (RunSummary::guardStalledAt);
/// localRadius: the run used DeformParams::localGuardRadius (else it suggests it).
void warnGuardStall(std::size_t stalledAt, bool localRadius, std::ostream& err);

/// --tighten K on `step`: the step to write. If memory runs out (ResourceError from
/// WrapSession::tighten), the step the session then ends at, with the message in `error`: the
/// command writes its outputs from it and then fails with that line.
std::size_t tightenOrKeep(WrapSession& session, std::size_t step, int passes, std::string& error);

/// After the outputs are written: the one error line of a run or a Tighten that ran out of
/// memory, and the exit code (1), or 0 when neither did.
int outOfMemoryExit(const RunSummary& run, const std::string& tightenError, std::size_t stepUsed, std::ostream& err);

}  // namespace surfwrap::cli

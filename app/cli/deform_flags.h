#pragma once
// The deformation flags `wrap` and `drape` share (thesis Table C.1/C.2 and the engine's
// additions), parsed in one place so both commands accept and mean the same.
#include <set>
#include <string>

#include "args.h"
#include "surfwrap/deform/params.h"

namespace surfwrap::cli {

/// Adds the shared value flags to `valueFlags` / switches to `switches` and returns them.
std::set<std::string> withDeformValueFlags(std::set<std::string> valueFlags);
std::set<std::string> withDeformSwitches(std::set<std::string> switches);
/// Overrides the fields of `params` the flags name (start from the process's defaults).
/// Not handled here: --expand / --raise and --snap, whose meaning differs per command.
void applyDeformFlags(const Args& args, DeformParams& params);

}  // namespace surfwrap::cli

#include "commands.h"
#include "surfwrap/core/error.h"

namespace surfwrap::cli {

// Placeholder until the issue that owns this command lands: fails loudly, never pretends.
int cmdBasis(const Argv&, std::ostream&) { throw UnsupportedError("'basis' is not implemented yet"); }

}  // namespace surfwrap::cli

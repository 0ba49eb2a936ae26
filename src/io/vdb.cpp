#include "formats.h"

namespace surfwrap::detail {

// Placeholder until this reader lands (issue 2): refuses clearly instead of guessing.
Volume readVdb(const std::string&, Progress*) { throw UnsupportedError("this reader is not implemented yet"); }

}  // namespace surfwrap::detail

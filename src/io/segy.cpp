#include "formats.h"

namespace surfwrap::detail {

// Placeholder until this reader lands (issue 2): refuses clearly instead of guessing.
Volume readSegy(const std::string&, const VolumeReadOptions&, Progress*) { throw UnsupportedError("this reader is not implemented yet"); }

}  // namespace surfwrap::detail

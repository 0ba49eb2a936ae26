#include "formats.h"

namespace surfwrap::detail {

// Placeholder until this reader lands (issue 2): refuses clearly instead of guessing.
Volume readVdb(const std::string&, const VolumeReadOptions&, Progress*) { throw UnsupportedError("the OpenVDB reader is not implemented yet"); }
Volume readVdb(const std::string& path, Progress* progress) { return readVdb(path, VolumeReadOptions{}, progress); }

}  // namespace surfwrap::detail

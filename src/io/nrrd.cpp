#include "formats.h"

namespace surfwrap::detail {

// Placeholder until this reader lands (issue 2): refuses clearly instead of guessing.
Volume readNrrd(const std::string&, Progress*) { throw UnsupportedError("NRRD reading is not implemented yet"); }
void writeNrrd(const std::string&, const Volume&) { throw UnsupportedError("NRRD writing is not implemented yet"); }

}  // namespace surfwrap::detail

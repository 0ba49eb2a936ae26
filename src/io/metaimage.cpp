#include "formats.h"

namespace surfwrap::detail {

// Placeholder until this reader lands (issue 2): refuses clearly instead of guessing.
Volume readMetaImage(const std::string&, Progress*) { throw UnsupportedError("MetaImage reading is not implemented yet"); }
void writeMetaImage(const std::string&, const Volume&) { throw UnsupportedError("MetaImage writing is not implemented yet"); }

}  // namespace surfwrap::detail

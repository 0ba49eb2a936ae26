#include "formats.h"

namespace surfwrap::detail {

// Placeholder until this reader lands (issue 2): refuses clearly instead of guessing.
Volume readDicomSeries(const std::string&, const VolumeReadOptions&, Progress*) { throw UnsupportedError("the DICOM reader is not implemented yet"); }
Volume readDicomSeries(const std::string& folder, Progress* progress) { return readDicomSeries(folder, VolumeReadOptions{}, progress); }

}  // namespace surfwrap::detail

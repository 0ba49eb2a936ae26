#pragma once
// Volume reading flags every command that reads a target accepts:
// --inline-byte N --crossline-byte N (SEG-Y), --dicom-series UID, --vdb-grid NAME.
#include <set>
#include <string>

#include "args.h"
#include "surfwrap/io/volume_io.h"

namespace surfwrap::cli {

/// Adds the volume-reading value flags to `flags` and returns it.
std::set<std::string> withReadFlags(std::set<std::string> flags);
/// The VolumeReadOptions those flags ask for (defaults where absent).
VolumeReadOptions readOptions(const Args& args);

}  // namespace surfwrap::cli

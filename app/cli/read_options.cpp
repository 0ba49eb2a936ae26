#include "read_options.h"

namespace surfwrap::cli {

std::set<std::string> withReadFlags(std::set<std::string> flags) {
  flags.insert({"--inline-byte", "--crossline-byte", "--dicom-series", "--vdb-grid"});
  return flags;
}

VolumeReadOptions readOptions(const Args& args) {
  VolumeReadOptions o;
  o.inlineByte = int(args.getInt("--inline-byte", o.inlineByte));
  o.crosslineByte = int(args.getInt("--crossline-byte", o.crosslineByte));
  // The SEG-Y reader checks that the bytes lie inside the trace header.
  if (auto uid = args.get("--dicom-series")) o.dicomSeriesUid = *uid;
  if (auto name = args.get("--vdb-grid")) o.vdbGridName = *name;
  return o;
}

}  // namespace surfwrap::cli

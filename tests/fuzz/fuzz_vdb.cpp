// libFuzzer target: readVolume on a .vdb file (see fuzz_volume.h).
//
// VDB is sparse: two active voxels far apart are a valid file whose dense copy needs
// gigabytes, and the reader rightly allocates it when the machine has the memory (a
// refusal beyond that is tested in tests/io/robustness_test.cpp). So that the fuzzer does
// not spend its time zero-filling such volumes (and trip its 2 GB RSS limit), inputs whose
// first float grid spans more than 64 M voxels are skipped after the same OpenVDB calls
// the reader makes; a crash inside them is still a crash. That pre-check calls OpenVDB
// itself, so it first runs the reader's structure walk (checkVdbStructure): a corrupt
// length must be refused there, not allocated by OpenVDB in the harness (finding 10).
// Dense copies above the cache threshold go to a scratch cache folder, never ~/.cache.
#include <openvdb/openvdb.h>

#include "../../src/io/vdb_check.h"
#include "fuzz_volume.h"

namespace {
bool denseCopyIsSmall(const std::string& path) {
  try {
    surfwrap::detail::checkVdbStructure(path);
  } catch (const surfwrap::Error&) {
    return true;  // refused before OpenVDB: the reader gives the same error
  }
  try {
    openvdb::io::File file(path);
    file.open(false);
    const openvdb::GridPtrVecPtr grids = file.readAllGridMetadata();
    if (!grids) return true;
    for (const auto& g : *grids) {
      if (!g->isType<openvdb::FloatGrid>() && !g->isType<openvdb::DoubleGrid>()) continue;
      const openvdb::CoordBBox box = file.readGrid(g->getName())->evalActiveVoxelBoundingBox();
      if (box.empty()) return true;
      const double voxels = (double(box.max().x()) - box.min().x() + 1) * (double(box.max().y()) - box.min().y() + 1) *
                            (double(box.max().z()) - box.min().z() + 1);
      return voxels <= double(64 << 20);
    }
  } catch (...) {
    // Corrupt: let the reader say so.
  }
  return true;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool init = [] {
    openvdb::initialize();
    return true;
  }();
  (void)init;
  const std::string path = surfwrap::fuzz::writeInput("input.vdb", data, size);
  if (!denseCopyIsSmall(path)) return 0;
  surfwrap::VolumeReadOptions options;
  options.volumeCacheDir = (surfwrap::fuzz::scratchDir() / "cache").string();
  surfwrap::fuzz::expectCleanErrors([&] { surfwrap::fuzz::checkVolume(surfwrap::readVolume(path, options)); });
  return 0;
}

// libFuzzer target: readVolume on a .nrrd file (see fuzz_volume.h).
#include "fuzz_volume.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return surfwrap::fuzz::fuzzVolume("input.nrrd", data, size);
}

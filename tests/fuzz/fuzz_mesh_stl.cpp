// libFuzzer target: readMesh on a .stl file (see fuzz_mesh.h).
#include "fuzz_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return surfwrap::fuzz::fuzzMesh("input.stl", data, size);
}

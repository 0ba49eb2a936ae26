// libFuzzer target: XYZ Z-grids and pick lists (readZGrid and readXyzPoints).
#include "fuzz_zgrid.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace surfwrap::fuzz;
  const std::string path = writeInput("input.xyz", data, size);
  expectCleanErrors([&] { checkZGrid(surfwrap::readZGrid(path, zgridTarget())); });
  expectCleanErrors([&] { (void)surfwrap::readXyzPoints(path, zgridTarget()); });
  return 0;
}

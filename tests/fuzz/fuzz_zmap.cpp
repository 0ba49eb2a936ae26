// libFuzzer target: ZMAP+ grids through readZGrid.
#include "fuzz_zgrid.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace surfwrap::fuzz;
  const std::string path = writeInput("input.zmap", data, size);
  expectCleanErrors([&] { checkZGrid(surfwrap::readZGrid(path, zgridTarget())); });
  return 0;
}

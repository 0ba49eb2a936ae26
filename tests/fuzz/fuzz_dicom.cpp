// libFuzzer target: readVolume on a DICOM folder holding the input as its only file.
#include <filesystem>

#include "fuzz_volume.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace surfwrap::fuzz;
  const std::filesystem::path folder = scratchDir() / "series";
  std::filesystem::create_directories(folder);
  const std::string path = writeInput("series/slice0001.dcm", data, size);
  expectCleanErrors([&] { checkVolume(surfwrap::readVolume(folder.string())); });
  return 0;
}

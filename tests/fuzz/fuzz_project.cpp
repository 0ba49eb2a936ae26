// libFuzzer target: project files. loadProject on the bytes as a .swproj file (the public
// path the GUI uses), parseProject on the same text, and for every project that parses,
// serializeProject must produce text that parses back to an equal project (a project the
// program saves must always load again, and one it loads must save again).
#include <cmath>

#include "fuzz_common.h"
#include "surfwrap/io/project_io.h"

namespace {
bool hasNaN(const surfwrap::ProjectFile& p) {
  if (std::isnan(p.range.lo) || std::isnan(p.range.hi)) return true;
  if (p.range2 && (std::isnan(p.range2->lo) || std::isnan(p.range2->hi))) return true;
  for (const auto& v : p.basis.positions)
    if (std::isnan(v.x) || std::isnan(v.y) || std::isnan(v.z)) return true;
  return false;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace surfwrap::fuzz;
  const std::string path = writeInput("input.swproj", data, size);
  expectCleanErrors([&] { (void)surfwrap::loadProject(path); });
  expectCleanErrors([&] {
    const surfwrap::ProjectFile p =
        surfwrap::parseProject(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz");
    std::string text;
    try {
      text = surfwrap::serializeProject(p);
    } catch (const surfwrap::Error& e) {
      // A project that loads but cannot be saved again would trap the user's work.
      std::fprintf(stderr, "parseProject accepted a project serializeProject refuses: %s\n", e.what());
      std::abort();
    }
    surfwrap::ProjectFile back;
    try {
      back = surfwrap::parseProject(text, "fuzz-roundtrip");
    } catch (const surfwrap::Error& e) {
      std::fprintf(stderr, "serializeProject wrote text parseProject rejects: %s\n", e.what());
      std::abort();
    }
    if (!hasNaN(p) && !(back == p)) {
      std::fprintf(stderr, "project changed in a save/load round trip\n");
      std::abort();
    }
  });
  return 0;
}

// Project files: round trip, strict parsing with line numbers, atomic save with injected
// failures (issue 8 item 1).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <unistd.h>

#include "file_text.h"
#include "temp_dirs.h"
#include "project_params.h"
#include "surfwrap/core/error.h"
#include "surfwrap/io/project_io.h"

using namespace surfwrap;
namespace fs = std::filesystem;

namespace {
fs::path tempDir(const char* name) { return testdirs::fresh("surfwrap_project_", name); }
using testfiles::readAll;
ProjectFile sample() {
  ProjectFile p;
  p.volumePaths = {"demo:salt-dome", "/data/with space/ct.nii.gz"};
  p.targetVolume = 1;
  p.meshPaths = {"/data/horizon.ts"};
  p.range = {1.2, 100.0};
  p.range2 = TargetRange{-100.0, -1.2};
  p.process = "draping";
  p.parameters = gui::paramsToWords(DeformParams::drapingDefaults());
  p.cellSize = 4;
  p.paintedCells = {{1, 2, 3}, {4, 5, 6}};
  p.basis.positions = {{0.5f, 0.25f, 1.0f / 3.0f}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  p.basis.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  p.step = 17;
  p.tightenFrom = {17, 18};
  return p;
}
}  // namespace

TEST(ProjectIo, RoundTripIsExact) {
  const fs::path dir = tempDir("roundtrip");
  const ProjectFile p = sample();
  saveProject((dir / "a.swproj").string(), p);
  const ProjectFile q = loadProject((dir / "a.swproj").string());
  EXPECT_TRUE(p == q);
  EXPECT_EQ(q.volumePaths[1], "/data/with space/ct.nii.gz");
  EXPECT_EQ(q.basis.positions[0].z, 1.0f / 3.0f) << "floats survive exactly";
  const DeformParams d = gui::paramsFromWords(q.parameters, DeformParams{});
  EXPECT_EQ(d.constraint, DeformationConstraint::TimeOnly);
}

TEST(ProjectIo, RoundTripKeepsEachVolumesReadingOptions) {
  const fs::path dir = tempDir("volopt");
  ProjectFile p = sample();
  p.volumePaths = {"/data/old.sgy", "/data/dicom study", "/data/grids.vdb", "demo:sphere"};
  p.volumeOptions.resize(3);  // the demo (4th) keeps the defaults implicitly
  p.volumeOptions[0].inlineByte = 9;
  p.volumeOptions[0].crosslineByte = 21;
  p.volumeOptions[0].segyDepth = true;
  p.volumeOptions[0].segyMinLiveFraction = 0.5;
  p.volumeOptions[0].volumeCacheDir = "/machine/cache";  // a machine setting: not stored
  p.volumeOptions[1].dicomSeriesUid = "1.2.3.222";
  p.volumeOptions[2].vdbGridName = "den sity%2\n";  // blanks, '%' and a newline survive
  const std::string path = (dir / "o.swproj").string();
  saveProject(path, p);
  const std::string text = readAll(path);
  // Each option follows its own volume; defaults write nothing.
  EXPECT_NE(text.find("volume /data/old.sgy\nvolopt segy-inline-byte 9\nvolopt segy-crossline-byte 21\n"
                      "volopt segy-depth 1\nvolopt segy-min-live 0.5\nvolume /data/dicom study\n"
                      "volopt dicom-series 1.2.3.222\nvolume /data/grids.vdb\nvolopt vdb-grid den%20sity%252%0A\n"
                      "volume demo:sphere\ntarget"),
            std::string::npos)
      << text;
  EXPECT_EQ(text.find("cache"), std::string::npos) << text;
  const ProjectFile q = loadProject(path);
  EXPECT_TRUE(p == q);
  ASSERT_EQ(q.volumeOptions.size(), 4u);
  EXPECT_EQ(q.volumeOptions[0].inlineByte, 9);
  EXPECT_EQ(q.volumeOptions[0].crosslineByte, 21);
  EXPECT_TRUE(q.volumeOptions[0].segyDepth);
  EXPECT_EQ(q.volumeOptions[0].segyMinLiveFraction, 0.5);
  EXPECT_TRUE(q.volumeOptions[0].volumeCacheDir.empty());
  EXPECT_EQ(q.volumeOptions[1].dicomSeriesUid, "1.2.3.222");
  EXPECT_EQ(q.volumeOptions[1].inlineByte, 189);
  EXPECT_EQ(q.volumeOptions[2].vdbGridName, "den sity%2\n");
  EXPECT_TRUE(q.volumeOptions[3].dicomSeriesUid.empty() && q.volumeOptions[3].vdbGridName.empty());
  // A changed option is a different project (autosave and "unsaved changes" see it).
  ProjectFile r = q;
  r.volumeOptions[0].crosslineByte = 17;
  EXPECT_FALSE(r == q);
}

TEST(ProjectIo, OldProjectWithoutReadingOptionsLoadsWithTheDefaults) {
  // Written before reading options were stored (format unchanged: still version 1).
  const std::string old =
      "surfwrap-project 1\n# Surface Wrapping project\nvolume /data/a.sgy\nvolume demo:sphere\ntarget 1\n"
      "range 1 2\nprocess wrapping\nstep -1\ntighten 0\ncells 0 0\nbasis 0 0\nend\n";
  const ProjectFile p = parseProject(old, "old.swproj");
  ASSERT_EQ(p.volumePaths.size(), 2u);
  ASSERT_EQ(p.volumeOptions.size(), 2u);
  for (const auto& o : p.volumeOptions) {
    EXPECT_EQ(o.inlineByte, 189);
    EXPECT_EQ(o.crosslineByte, 193);
    EXPECT_FALSE(o.segyDepth);
    EXPECT_TRUE(o.dicomSeriesUid.empty());
    EXPECT_TRUE(o.vdbGridName.empty());
  }
  EXPECT_EQ(p.targetVolume, 1);
  // Saving it again writes no option lines.
  EXPECT_EQ(serializeProject(p).find("volopt"), std::string::npos);
}

TEST(ProjectIo, BadReadingOptionsAreRefusedWithTheirLineNumber) {
  const std::string head = "surfwrap-project 1\nvolume /data/a.sgy\n";
  const std::string tail = "range 0 1\ncells 0 0\nbasis 0 0\nend\n";
  struct Case { std::string line, expect; };
  const std::vector<Case> cases = {
      {"volopt segy-inline-byte 0", "SEG-Y inline byte 0 out of range 1..237"},
      {"volopt segy-crossline-byte 238", "SEG-Y crossline byte 238 out of range"},
      {"volopt segy-inline-byte nine", "bad SEG-Y inline byte 'nine'"},
      {"volopt segy-depth 2", "SEG-Y depth flag 2 out of range"},
      {"volopt segy-min-live 1.5", "minimum live fraction 1.5 out of range"},
      {"volopt segy-min-live nan", "bad SEG-Y minimum live fraction"},
      {"volopt dicom-series 1.2.%G3", "bad escape in DICOM series UID"},
      {"volopt vdb-grid abc%2", "bad escape in VDB grid name"},
      {"volopt vdb-grid", "volopt needs KEY VALUE"},
      {"volopt colour red", "unknown volume reading option 'colour'"},
  };
  for (const auto& c : cases) {
    const std::string text = head + c.line + "\n" + tail;
    try {
      parseProject(text, "t.swproj");
      ADD_FAILURE() << "accepted: " << c.line;
    } catch (const FormatError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind("t.swproj:3: ", 0), 0u) << msg;
      EXPECT_NE(msg.find(c.expect), std::string::npos) << msg;
    }
  }
  // An option needs a volume above it to belong to.
  try {
    parseProject("surfwrap-project 1\nvolopt segy-inline-byte 9\nvolume /a.sgy\n" + tail, "t.swproj");
    ADD_FAILURE() << "option before any volume accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("t.swproj:2: volopt before any volume"), std::string::npos) << e.what();
  }
  // Saving refuses what loading would refuse, so a saved project always loads again.
  ProjectFile p = sample();
  p.volumeOptions.resize(1);
  p.volumeOptions[0].inlineByte = 300;
  EXPECT_THROW(serializeProject(p), ValueError);
}

TEST(ProjectIo, SaveKeepsThePreviousVersionAsBak) {
  const fs::path dir = tempDir("bak");
  const std::string path = (dir / "p.swproj").string();
  ProjectFile p = sample();
  saveProject(path, p);
  const std::string first = readAll(path);
  p.step = 3;
  saveProject(path, p);
  EXPECT_EQ(readAll(path + ".bak"), first);
  EXPECT_EQ(loadProject(path).step, 3);
}

TEST(ProjectIo, InjectedFailureAtEveryStageLeavesTheOldFileIntact) {
  const fs::path dir = tempDir("atomic");
  const std::string path = (dir / "p.swproj").string();
  ProjectFile p = sample();
  saveProject(path, p);
  const std::string old = readAll(path);
  ProjectFile changed = p;
  changed.step = 99;
  changed.basis = TriMesh{};
  for (const char* stage : {"write", "fsync", "backup", "rename"}) {
    SCOPED_TRACE(stage);
    auto hook = [stage](std::string_view s) {
      if (s == stage) throw IoError(std::string("injected failure at ") + stage);
    };
    EXPECT_THROW(saveProject(path, changed, hook), IoError);
    EXPECT_EQ(readAll(path), old);
    EXPECT_NO_THROW(loadProject(path));
    for (const auto& e : fs::directory_iterator(dir))
      EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "left behind: " << e.path();
  }
  saveProject(path, changed);
  EXPECT_EQ(loadProject(path).step, 99);
}

TEST(ProjectIo, SaveIntoAMissingFolderFailsCleanly) {
  EXPECT_THROW(saveProject("/nonexistent-dir-xyz/p.swproj", sample()), IoError);
}

TEST(ProjectIo, MalformedProjectsSayWhyWithALineNumber) {
  const std::string good = serializeProject(sample());
  struct Case { std::string text, expect; };
  std::vector<Case> cases = {
      {"", "empty"},
      {"hello\n", "not a surfwrap project"},
      {"surfwrap-project 7\nend\n", "newer"},
      {good.substr(0, good.size() - 4), "no 'end'"},
      {"surfwrap-project 1\nrange 5 1\ncells 0 0\nbasis 0 0\nend\n", "inverted"},
      {"surfwrap-project 1\nrange 0 1\ncells 0 0\nbasis 2 1\nv 0 0 0\nv 1 1 1\nt 0 1 5\nend\n", "out of range"},
      {"surfwrap-project 1\nrange 0 1\ncells 0 0\nbasis 3 1\nv 0 0 0\nv 1 1 1\nv 0 1 nan\nt 0 1 2\nend\n", "bad coordinate"},
      {"surfwrap-project 1\nrange 0 1\ncells 1 999999999\nbasis 0 0\nend\n", "cell count"},
      {"surfwrap-project 1\nrange 0 1\ncells 0 0\nbasis 0 0\nwobble 3\nend\n", "unknown entry"},
      {"surfwrap-project 1\nvolume a.nii\ntarget 4\nrange 0 1\ncells 0 0\nbasis 0 0\nend\n", "target index"},
      {"surfwrap-project 1\ncells 0 0\nbasis 0 0\nend\n", "missing 'range'"},
  };
  for (const auto& c : cases) {
    try {
      parseProject(c.text, "t.swproj");
      ADD_FAILURE() << "accepted: " << c.text.substr(0, 60);
    } catch (const FormatError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(c.expect), std::string::npos) << msg;
      EXPECT_EQ(msg.rfind("t.swproj:", 0), 0u) << msg;
    }
  }
}

TEST(ProjectIo, MissingFileIsAnIoError) {
  EXPECT_THROW(loadProject("/nonexistent/p.swproj"), IoError);
}

TEST(ProjectParams, BadValuesAreRefusedByName) {
  EXPECT_THROW(gui::paramsFromWords({{"elasticity", "1.5"}}, DeformParams{}), ValueError);
  EXPECT_THROW(gui::paramsFromWords({{"snap-up", "sideways"}}, DeformParams{}), ValueError);
  EXPECT_THROW(gui::paramsFromWords({{"colour", "red"}}, DeformParams{}), ValueError);
  EXPECT_THROW(gui::paramsFromWords({{"expand", "maybe"}}, DeformParams{}), ValueError);
  const DeformParams p = gui::paramsFromWords(gui::paramsToWords(DeformParams::drapingDefaults()), DeformParams{});
  EXPECT_EQ(p.constraint, DeformationConstraint::TimeOnly);
}

// Prevent Intersections' radius: "guard-radius basis" (thesis 3.6.3) or "local"
// (DeformParams::localGuardRadius); projects from before the word load with the thesis radius.
TEST(ProjectParams, GuardRadiusRoundTripsAndOldProjectsUseTheBasisRadius) {
  DeformParams on;
  on.preventIntersections = true;
  on.localGuardRadius = true;
  const gui::ParamWords words = gui::paramsToWords(on);
  const auto it = std::find_if(words.begin(), words.end(), [](const auto& w) { return w.first == "guard-radius"; });
  ASSERT_NE(it, words.end());
  EXPECT_EQ(it->second, "local");
  EXPECT_TRUE(gui::paramsFromWords(words, DeformParams{}).localGuardRadius);
  const gui::ParamWords off = gui::paramsToWords(DeformParams{});
  EXPECT_NE(std::find(off.begin(), off.end(), std::make_pair(std::string("guard-radius"), std::string("basis"))), off.end());
  EXPECT_FALSE(gui::paramsFromWords(off, on).localGuardRadius) << "basis overrides the base";
  // Through a whole project file, as written and read back.
  ProjectFile p = sample();
  p.process = "wrapping";
  p.parameters = words;
  const ProjectFile q = parseProject(serializeProject(p));
  EXPECT_TRUE(gui::paramsFromWords(q.parameters, DeformParams{}).localGuardRadius);
  // Without the word (an older project): the thesis radius.
  gui::ParamWords old = words;
  old.erase(std::remove_if(old.begin(), old.end(), [](const auto& w) { return w.first == "guard-radius"; }), old.end());
  ASSERT_EQ(old.size() + 1, words.size());
  const DeformParams d = gui::paramsFromWords(old, DeformParams{});
  EXPECT_FALSE(d.localGuardRadius);
  EXPECT_TRUE(d.preventIntersections);
  // Draping projects carry it too.
  EXPECT_TRUE(gui::drapingParamsFromWords(gui::drapingParamsToWords(on, false), DeformParams::drapingDefaults()).params.localGuardRadius);
}

TEST(ProjectParams, UnknownGuardRadiusIsRefusedByName) {
  for (const char* bad : {"wide", "on", "", "Local"}) {
    try {
      gui::paramsFromWords({{"guard-radius", bad}}, DeformParams{});
      ADD_FAILURE() << "accepted guard-radius '" << bad << "'";
    } catch (const ValueError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("guard-radius"), std::string::npos) << what;
      EXPECT_NE(what.find("basis/local"), std::string::npos) << what;
    }
  }
}

TEST(ProjectIo, MutatedProjectsParseOrFailCleanly) {
  // Deterministic mutation fuzzing: flipped bytes, cut lines and huge counts give a
  // FormatError (or a valid project), never a crash, hang or giant allocation.
  const std::string good = serializeProject(sample());
  std::uint32_t state = 12345u;
  auto next = [&] { return state = state * 1664525u + 1013904223u; };
  const std::string big(11, '9');
  int rejected = 0;
  for (int round = 0; round < 3000; ++round) {
    std::string t = good;
    const int edits = 1 + int(next() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = next() % t.size();
      switch (next() % 4) {
        case 0: t[at] = char(next() % 256); break;
        case 1: t.erase(at, next() % 40); break;
        case 2: t.insert(at, big); break;
        default: t.insert(at, std::size_t(1), '\n'); break;
      }
      if (t.empty()) t.push_back('x');
    }
    try {
      parseProject(t, "fuzz");
    } catch (const FormatError&) {
      ++rejected;
    }
  }
  EXPECT_GT(rejected, 1000);
}

TEST(ProjectIo, MutatedReadingOptionsRoundTripOrFailCleanly) {
  // As fuzz_project checks: every mutated project that loads saves again, and loads back
  // equal, so an odd option can never trap the user's work (or the autosave).
  ProjectFile base = sample();
  base.volumeOptions.resize(2);
  base.volumeOptions[0].inlineByte = 9;
  base.volumeOptions[0].segyDepth = true;
  base.volumeOptions[0].segyMinLiveFraction = 0.25;
  base.volumeOptions[1].dicomSeriesUid = "1.2.3 4%";
  base.volumeOptions[1].vdbGridName = "grid";
  const std::string good = serializeProject(base);
  ASSERT_LT(good.find("\nvolopt"), good.find("\ntarget "));
  std::uint32_t state = 777u;
  auto next = [&] { return state = state * 1664525u + 1013904223u; };
  int parsed = 0;
  for (int round = 0; round < 3000; ++round) {
    std::string t = good;
    // Mutations near the option lines, where this format is new.
    const std::size_t from = good.find("\nvolopt"), to = good.find("\ntarget ");
    const std::size_t at = from + next() % (to - from);
    switch (next() % 4) {
      case 0: t[at] = char(next() % 256); break;
      case 1: t.erase(at, 1 + next() % 6); break;
      case 2: t.insert(at, std::string(1, "%0A9 -.e"[next() % 8])); break;
      default: t.insert(at, std::size_t(1), '\n'); break;
    }
    ProjectFile p;
    try {
      p = parseProject(t, "fuzz");
    } catch (const FormatError&) {
      continue;
    }
    ++parsed;
    std::string text;
    ASSERT_NO_THROW(text = serializeProject(p)) << t;
    ProjectFile back;
    ASSERT_NO_THROW(back = parseProject(text, "again")) << text;
    ASSERT_TRUE(back == p) << t;
  }
  EXPECT_GT(parsed, 100);
}

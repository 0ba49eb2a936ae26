// Display options in project files ("display ITEM KEY VALUE..." lines): an exact round trip,
// older projects without them, strict refusal with a line number, and every mutated project
// that loads saving and loading again equal (as fuzz_project checks).
#include <gtest/gtest.h>

#include <string>

#include "io_test_util.h"
#include "surfwrap/core/error.h"
#include "surfwrap/io/project_io.h"

using namespace surfwrap;

namespace {

// A project as surfwrap-gui saves it: every item's display stored, every field set.
ProjectFile projectWithDisplays() {
  ProjectFile p;
  p.volumePaths = {"demo:salt-dome", "/data/ct.nii.gz"};
  p.targetVolume = 1;
  p.meshPaths = {"/data/horizon.ts", "/data/top.ply"};
  p.zgridPaths = {"/data/picks.xyz"};
  p.range = {1.0, 2.0};
  p.step = 5;
  p.basis.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  p.basis.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  VolumeDisplay v;
  v.colormap = "seismic";
  v.clip = std::array<double, 2>{-0.1, 1.0 / 3.0};
  v.slices = std::array<std::int64_t, 3>{3, 0, 17};
  v.slicesShown = std::array<bool, 3>{true, false, true};
  v.visible = false;
  VolumeDisplay v2 = v;
  v2.colormap = "hot";
  v2.visible = true;
  p.volumeDisplay = {v, v2};
  MeshDisplay m;
  m.colour = std::array<std::uint8_t, 3>{255, 8, 160};
  m.visible = true;
  m.wireframe = true;
  m.opacity = 0.35;
  m.specular = 0.0;
  m.highlightFixed = false;
  m.showIntersections = true;
  m.distanceTo = "wrapped";
  MeshDisplay m2 = m;
  m2.distanceTo = "mesh:0";
  m2.opacity = 1.0;
  MeshDisplay z = m;
  z.distanceTo = "none";
  z.visible = false;
  p.meshDisplay = {m, m2};
  p.zgridDisplay = {z};
  p.basisDisplay = m;
  p.basisDisplay.distanceTo = "zgrid:0";
  p.basisDisplay.visible = false;
  p.wrappedDisplay = m;
  p.wrappedDisplay.highlightFixed = true;
  p.wrappedDisplay.distanceTo = "basis";
  return p;
}

const std::string kHead = "surfwrap-project 1\nvolume /data/a.nii\nmesh /data/m.ply\n";
const std::string kTail = "range 0 1\ncells 0 0\nbasis 0 0\nend\n";

}  // namespace

TEST(ProjectDisplay, RoundTripIsExact) {
  iotest::TempDir dir;
  const ProjectFile p = projectWithDisplays();
  saveProject(dir.file("d.swproj"), p);
  const ProjectFile q = loadProject(dir.file("d.swproj"));
  EXPECT_TRUE(p == q);
  ASSERT_EQ(q.volumeDisplay.size(), 2u);
  EXPECT_EQ(q.volumeDisplay[0], p.volumeDisplay[0]);
  EXPECT_EQ(*q.volumeDisplay[0].clip, (std::array<double, 2>{-0.1, 1.0 / 3.0})) << "doubles survive exactly";
  EXPECT_EQ(*q.volumeDisplay[1].colormap, "hot");
  ASSERT_EQ(q.meshDisplay.size(), 2u);
  EXPECT_EQ(q.meshDisplay[1], p.meshDisplay[1]);
  EXPECT_EQ(*q.meshDisplay[0].colour, (std::array<std::uint8_t, 3>{255, 8, 160}));
  EXPECT_EQ(*q.meshDisplay[0].opacity, 0.35);
  EXPECT_TRUE(*q.meshDisplay[0].showIntersections);
  ASSERT_EQ(q.zgridDisplay.size(), 1u);
  EXPECT_FALSE(*q.zgridDisplay[0].visible);
  EXPECT_EQ(q.basisDisplay, p.basisDisplay);
  EXPECT_TRUE(*q.wrappedDisplay.highlightFixed);
  EXPECT_EQ(*q.wrappedDisplay.distanceTo, "basis");
  // Readable lines after the items they name.
  const std::string text = serializeProject(p);
  EXPECT_NE(text.find("display volume:0 colormap seismic\n"), std::string::npos) << text;
  EXPECT_NE(text.find("display volume:0 slices 3 0 17\ndisplay volume:0 slices-shown 1 0 1\n"), std::string::npos);
  EXPECT_NE(text.find("display mesh:0 colour #ff08a0\n"), std::string::npos) << text;
  EXPECT_NE(text.find("display wrapped highlight-fixed 1\n"), std::string::npos) << text;
  EXPECT_LT(text.find("zgrid /data/picks.xyz"), text.find("display "));
  // Each option is part of the project (autosave and "unsaved changes" compare projects).
  for (auto change : std::vector<void (*)(ProjectFile&)>{
           [](ProjectFile& r) { r.volumeDisplay[1].slices = std::array<std::int64_t, 3>{3, 1, 17}; },
           [](ProjectFile& r) { r.meshDisplay[0].wireframe = false; },
           [](ProjectFile& r) { r.zgridDisplay[0].opacity = 0.5; },
           [](ProjectFile& r) { r.basisDisplay.colour.reset(); },
           [](ProjectFile& r) { r.wrappedDisplay.showIntersections = false; }}) {
    ProjectFile r = q;
    change(r);
    EXPECT_FALSE(r == q);
  }
}

TEST(ProjectDisplay, PartlyStoredOptionsKeepTheRestUnset) {
  // Only what is stored comes back; the window keeps its defaults for the rest.
  ProjectFile p = projectWithDisplays();
  p.volumeDisplay.resize(1);  // the second volume: nothing stored
  p.volumeDisplay[0] = {};
  p.volumeDisplay[0].visible = false;
  p.meshDisplay = {};
  p.zgridDisplay = {};
  p.basisDisplay = {};
  p.wrappedDisplay = {};
  p.wrappedDisplay.opacity = 0.5;
  const ProjectFile q = parseProject(serializeProject(p), "partial");
  EXPECT_TRUE(p == q);
  ASSERT_EQ(q.volumeDisplay.size(), 2u);
  EXPECT_FALSE(*q.volumeDisplay[0].visible);
  EXPECT_FALSE(q.volumeDisplay[0].colormap || q.volumeDisplay[0].clip || q.volumeDisplay[0].slices);
  EXPECT_EQ(q.volumeDisplay[1], VolumeDisplay{});
  ASSERT_EQ(q.meshDisplay.size(), 2u);
  EXPECT_EQ(q.meshDisplay[0], MeshDisplay{});
  EXPECT_EQ(q.basisDisplay, MeshDisplay{});
  EXPECT_EQ(*q.wrappedDisplay.opacity, 0.5);
  EXPECT_FALSE(q.wrappedDisplay.colour.has_value());
}

TEST(ProjectDisplay, OldProjectWithoutDisplayOptionsLoadsWithNoneStored) {
  // Written before display options were stored (still version 1).
  const std::string old =
      "surfwrap-project 1\n# Surface Wrapping project\nvolume /data/a.sgy\nvolume demo:sphere\ntarget 1\n"
      "mesh /data/m.ply\nzgrid /data/z.xyz\nrange 1 2\nprocess wrapping\nparam elasticity 0.5\nstep 3\n"
      "tighten 0\ncells 0 0\nbasis 3 1\nv 0 0 0\nv 1 0 0\nv 0 1 0\nt 0 1 2\nend\n";
  const ProjectFile p = parseProject(old, "old.swproj");
  ASSERT_EQ(p.volumePaths.size(), 2u);
  ASSERT_EQ(p.volumeDisplay.size(), 2u);
  for (const auto& d : p.volumeDisplay) EXPECT_EQ(d, VolumeDisplay{});
  ASSERT_EQ(p.meshDisplay.size(), 1u);
  EXPECT_EQ(p.meshDisplay[0], MeshDisplay{});
  ASSERT_EQ(p.zgridDisplay.size(), 1u);
  EXPECT_EQ(p.zgridDisplay[0], MeshDisplay{});
  EXPECT_EQ(p.basisDisplay, MeshDisplay{});
  EXPECT_EQ(p.wrappedDisplay, MeshDisplay{});
  EXPECT_EQ(p.step, 3);
  EXPECT_EQ(p.basis.triangles.size(), 1u);
  // Saving it again writes no display lines, and it equals a project built without them.
  EXPECT_EQ(serializeProject(p).find("display"), std::string::npos);
  ProjectFile bare = p;
  bare.volumeDisplay.clear();
  bare.meshDisplay.clear();
  bare.zgridDisplay.clear();
  EXPECT_TRUE(bare == p);
}

TEST(ProjectDisplay, BadDisplayLinesAreRefusedWithTheirLineNumber) {
  struct Case {
    std::string line, message;
  };
  const std::vector<Case> cases{
      {"display volume:1 visible 1", "display item volume:1 but the project lists 1 volume(s) before it"},
      {"display mesh:-1 visible 1", "display item index -1 out of range"},
      {"display zgrid:0 visible 1", "display item zgrid:0 but the project lists 0 Z-grid(s)"},
      {"display surface visible 1", "unknown display item 'surface'"},
      {"display volume:0 colormap jet", "unknown colour map 'jet'"},
      {"display volume:0 clip 0 nan", "bad clip value 'nan'"},
      {"display volume:0 clip 0", "display clip needs 2 value(s)"},
      {"display volume:0 slices 1 -2 3", "slice index -2 out of range"},
      {"display volume:0 slices-shown 1 2 1", "slice shown flag 2 out of range 0..1"},
      {"display volume:0 opacity 0.5", "unknown volume display option 'opacity'"},
      {"display mesh:0 colour #12345", "bad colour '#12345' (expected #rrggbb)"},
      {"display mesh:0 colour #12345g", "bad colour '#12345g'"},
      {"display mesh:0 opacity 1.5", "opacity 1.5 out of range 0..1"},
      {"display basis specular -0.1", "specular -0.1 out of range 0..1"},
      {"display wrapped wireframe yes", "bad wireframe flag 'yes'"},
      {"display mesh:0 distance-to mesh:0", "mesh:0 cannot be coloured by its distance to itself"},
      {"display mesh:0 distance-to volume:0", "distance-to names a volume"},
      {"display mesh:0 distance-to zgrid:3", "display item zgrid:3 but the project lists 0 Z-grid(s)"},
      {"display basis colormap gray", "unknown mesh display option 'colormap'"},
      {"display basis visible", "display needs ITEM KEY VALUE"},
      {"display wrapped visible 1 0", "display visible needs one value"},
  };
  for (const auto& c : cases) {
    try {
      parseProject(kHead + c.line + "\n" + kTail, "bad.swproj");
      ADD_FAILURE() << "accepted: " << c.line;
    } catch (const FormatError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind("bad.swproj:4: ", 0), 0u) << what;
      EXPECT_NE(what.find(c.message), std::string::npos) << c.line << " -> " << what;
    }
  }
  // Saving refuses what loading would refuse, so every saved project opens again.
  ProjectFile p = projectWithDisplays();
  p.meshDisplay[0].opacity = 2.0;
  EXPECT_THROW(serializeProject(p), ValueError);
  p = projectWithDisplays();
  p.meshDisplay[1].distanceTo = "mesh:1";
  EXPECT_THROW(serializeProject(p), ValueError);
  p = projectWithDisplays();
  p.volumeDisplay.push_back({});  // more entries than volumes
  EXPECT_THROW(serializeProject(p), ValueError);
}

TEST(ProjectDisplay, MutatedDisplayLinesRoundTripOrFailCleanly) {
  const std::string good = serializeProject(projectWithDisplays());
  const std::size_t from = good.find("\ndisplay"), to = good.find("\nrange ");
  ASSERT_LT(from, to);
  std::uint32_t state = 4242u;
  auto next = [&] { return state = state * 1664525u + 1013904223u; };
  int parsed = 0, rejected = 0;
  for (int round = 0; round < 3000; ++round) {
    std::string t = good;
    const std::size_t at = from + next() % (to - from);
    switch (next() % 4) {
      case 0: t[at] = char(next() % 256); break;
      case 1: t.erase(at, 1 + next() % 6); break;
      case 2: t.insert(at, std::size_t(1), "#:0 1-.e9"[next() % 9]); break;
      default: t.insert(at, std::size_t(1), '\n'); break;
    }
    ProjectFile p;
    try {
      p = parseProject(t, "fuzz");
    } catch (const FormatError&) {
      ++rejected;
      continue;
    }
    ++parsed;
    const ProjectFile again = parseProject(serializeProject(p), "again");
    EXPECT_TRUE(again == p) << t;
  }
  EXPECT_GT(parsed, 100);
  EXPECT_GT(rejected, 100);
}

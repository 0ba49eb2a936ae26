// `surfwrap infill` and `surfwrap drape` as a user runs them: files in, files out, report,
// one clear line on stderr for bad input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "cli_run.h"
#include "commands.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/core/zgrid.h"
#include "surfwrap/io/mesh_io.h"
#include "surfwrap/io/volume_io.h"
#include "surfwrap/io/zgrid_io.h"

namespace fs = std::filesystem;
using namespace surfwrap;

namespace {

using surfwrap::testing::CliRun;
using surfwrap::testing::runSurfwrap;

double reportNumber(const std::string& path, const std::string& key) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  std::smatch m;
  if (!std::regex_search(text, m, std::regex("\"" + key + "\": ([-0-9.eE+]+)"))) {
    ADD_FAILURE() << key << " missing in " << text;
    return NAN;
  }
  return std::stod(m[1]);
}

class DrapeCli : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir = fs::path(SURFWRAP_BINARY_DIR) / "test-output" / ("drape_cli_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    const SynthVolume s = makeSynthetic("faulted-horizon");
    writeVolume(path("fh.nii"), s.volume);
    grid = new Volume(readVolume(path("fh.nii")));  // the numbering a user of the file sees
    const ZGrid truth(s.volume.nx(), s.volume.ny(), s.horizonK);
    writeZGrid(path("truth.xyz"), truth, *grid);
    // Picks 3 samples above the event, every 10th inline, every 4th trace and both sides
    // of the fault where it crosses a picked inline; world coordinates (`# x y z`).
    std::vector<glm::dvec3> picks;
    std::vector<std::int64_t> lines;
    for (std::int64_t i = 0; i < truth.nx(); i += 10) lines.push_back(i);
    lines.push_back(truth.nx() - 1);
    for (std::int64_t i : lines)
      for (std::int64_t j = 0; j < truth.ny(); ++j) {
        const bool fault = (j + 1 < truth.ny() && std::abs(truth.at(i, j + 1) - truth.at(i, j)) > 3.0f) ||
                           (j > 0 && std::abs(truth.at(i, j) - truth.at(i, j - 1)) > 3.0f);
        if (j % 4 == 0 || j == truth.ny() - 1 || fault) picks.emplace_back(double(i), double(j), truth.at(i, j) - 3.0);
      }
    ZGridWriteOptions wo;
    wo.coordinates = ZGridCoordinates::World;
    writeXyzPoints(path("picks.xyz"), picks, *grid, wo);
  }
  static void TearDownTestSuite() {
    delete grid;
    grid = nullptr;
  }
  static std::string path(const std::string& name) { return (dir / name).string(); }
  static fs::path dir;
  static Volume* grid;
};
fs::path DrapeCli::dir;
Volume* DrapeCli::grid = nullptr;

}  // namespace

TEST_F(DrapeCli, InfillThenDrapeToZmapMeetsTheAccuracyTarget) {
  CliRun r = runSurfwrap({"infill", "--points", path("picks.xyz"), "--axis", "inline", "--target", path("fh.nii"), "--out",
               path("basis.xyz")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("on 11 inlines"), std::string::npos) << r.out;
  // The fault lies between picked inlines 50..60 (and 40..50, 60..70 where it is oblique).
  // A warning: on stderr, so stdout holds only results.
  EXPECT_NE(r.err.find("surfwrap: warning: a step of up to"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("between inlines 50 and 60"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("warning"), std::string::npos) << r.out;
  EXPECT_EQ(readZGrid(path("basis.xyz"), *grid).definedCount(), std::size_t(grid->nx() * grid->ny()));

  r = runSurfwrap({"drape", "--target", path("fh.nii"), "--range", "-100:-0.9", "--surface", path("basis.xyz"), "--snap-down",
           "trough", "--out", path("draped.zmap"), "--report", path("drape.json"), "--compare", path("truth.xyz")});
  ASSERT_EQ(r.code, 0) << r.err;
  std::printf("%s", r.out.c_str());
  const std::string rep = path("drape.json");
  EXPECT_EQ(reportNumber(rep, "vertices"), double(grid->nx() * grid->ny()));
  EXPECT_GT(reportNumber(rep, "triangles"), 0.0);
  EXPECT_GT(reportNumber(rep, "steps_computed"), 10.0);
  EXPECT_EQ(reportNumber(rep, "step_used"), reportNumber(rep, "steps_computed"));
  EXPECT_GT(reportNumber(rep, "fixed_fraction"), 0.9);
  EXPECT_GE(reportNumber(rep, "seconds_preprocess"), 0.0);
  // seconds_preprocess means what it means in `wrap`: the read, the basis and the
  // precomputed run, everything before the slider can scrub, so it includes seconds_run.
  EXPECT_GE(reportNumber(rep, "seconds_preprocess"), reportNumber(rep, "seconds_run"));
  EXPECT_GT(reportNumber(rep, "peak_cache_bytes"), 0.0);
  EXPECT_EQ(reportNumber(rep, "multi_valued_columns"), 0.0);
  EXPECT_GE(reportNumber(rep, "within_1_sample"), 0.95);
  EXPECT_GE(reportNumber(rep, "within_quarter_sample"), 0.90);

  // The written ZMAP+ grid says the same as the report.
  const ZGrid draped = readZGrid(path("draped.zmap"), *grid);
  const ZGridComparison c = compareZGrids(draped, readZGrid(path("truth.xyz"), *grid));
  EXPECT_EQ(c.compared, std::size_t(grid->nx() * grid->ny()));
  EXPECT_NEAR(c.shareWithin(1.0), reportNumber(rep, "within_1_sample"), 1e-3);
}

TEST_F(DrapeCli, MeshOutputAndMeshSurfaceWithStaticShift) {
  CliRun r = runSurfwrap({"infill", "--points", path("picks.xyz"), "--axis", "inline", "--target", path("fh.nii"), "--out",
               path("basis2.zmap")});
  ASSERT_EQ(r.code, 0) << r.err;
  r = runSurfwrap({"drape", "--target", path("fh.nii"), "--range", "-100:-0.9", "--surface", path("basis2.zmap"), "--snap",
           "trough", "--out", path("draped.ts")});
  ASSERT_EQ(r.code, 0) << r.err;
  const TriMesh ts = readMesh(path("draped.ts"), grid->indexToWorld());
  EXPECT_EQ(ts.vertexCount(), std::size_t(grid->nx() * grid->ny()));

  // Re-drape the picked surface itself after a static shift of 3 samples up, as C.4.2 asks
  // for a surface picked on the event. A NIfTI file has no survey numbering, so its
  // vertical numbers (the XYZ Z column and --shift) are sample indices.
  r = runSurfwrap({"drape", "--target", path("fh.nii"), "--range", "-100:-0.9", "--surface", path("draped.ts"), "--shift",
           "-3", "--snap", "trough", "--out", path("redraped.xyz"), "--compare", path("truth.xyz"), "--report",
           path("redrape.json")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NEAR(reportNumber(path("redrape.json"), "shift_samples"), -3.0, 1e-9);
  EXPECT_GE(reportNumber(path("redrape.json"), "within_1_sample"), 0.95);
  // Only vertices that missed the event the first time (fault faces) can start on it now.
  EXPECT_LT(reportNumber(path("redrape.json"), "started_inside_target"), 0.01 * double(grid->nx() * grid->ny()));
}

TEST_F(DrapeCli, CoarseMeshSurfaceIsResampledToOneVertexPerColumn) {
  // Issue 5 item 2: a coarse TIN from another package (nodes every 10 columns, 3 samples
  // above the event) drapes at voxel resolution. Before, its 80-odd vertices were the basis.
  const ZGrid truth = readZGrid(path("truth.xyz"), *grid);
  TriMesh tin;
  std::vector<std::int64_t> is, js;
  for (std::int64_t i = 0; i < grid->nx(); i += 10) is.push_back(i);
  is.push_back(grid->nx() - 1);
  for (std::int64_t j = 0; j < grid->ny(); j += 10) js.push_back(j);
  js.push_back(grid->ny() - 1);
  for (std::int64_t j : js)
    for (std::int64_t i : is) tin.positions.emplace_back(float(i), float(j), truth.at(i, j) - 3.0f);
  const auto n = std::uint32_t(is.size());
  for (std::uint32_t b = 0; b + 1 < js.size(); ++b)
    for (std::uint32_t a = 0; a + 1 < n; ++a) {
      const std::uint32_t v = a + n * b;
      tin.triangles.push_back({v, v + 1, v + n + 1});
      tin.triangles.push_back({v, v + n + 1, v + n});
    }
  writeMesh(path("coarse.ts"), tin, grid->indexToWorld());
  const CliRun r = runSurfwrap({"drape", "--target", path("fh.nii"), "--range", "-100:-0.9", "--surface", path("coarse.ts"),
                                "--snap", "trough", "--out", path("from_tin.xyz"), "--compare", path("truth.xyz"),
                                "--report", path("tin.json")});
  ASSERT_EQ(r.code, 0) << r.err;
  std::printf("%s", r.out.c_str());
  EXPECT_NE(r.out.find("mesh of " + std::to_string(tin.vertexCount()) + " vertices resampled to 8000 columns"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(reportNumber(path("tin.json"), "vertices"), double(grid->nx() * grid->ny()));
  EXPECT_EQ(reportNumber(path("tin.json"), "compared_columns"), double(grid->nx() * grid->ny()));
  EXPECT_EQ(reportNumber(path("tin.json"), "multi_valued_columns"), 0.0);
  EXPECT_GE(reportNumber(path("tin.json"), "within_1_sample"), 0.95);  // measured 96.99 %
}

TEST_F(DrapeCli, MultiValuedMeshSurfaceIsRefused) {
  // A closed surface crosses its columns twice: there is no one start per column.
  TriMesh tet;
  tet.positions = {{20, 20, 20}, {60, 20, 20}, {20, 60, 20}, {30, 30, 60}};
  tet.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  writeMesh(path("closed.ply"), tet, grid->indexToWorld());
  const CliRun r = runSurfwrap({"drape", "--target", path("fh.nii"), "--range", "-100:-0.9", "--surface", path("closed.ply"),
                                "--out", path("closed_out.xyz")});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("closed.ply is not single-Z: it crosses "), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("closed_out.xyz")));
  // A vertical wall covers no column at all.
  TriMesh wall;
  wall.positions = {{10, 10, 10}, {50, 10, 10}, {10, 10, 50}};
  wall.triangles = {{0, 1, 2}};
  writeMesh(path("wall.obj"), wall, grid->indexToWorld());
  const CliRun w = runSurfwrap({"drape", "--target", path("fh.nii"), "--range", "-100:-0.9", "--surface", path("wall.obj"),
                                "--out", path("wall_out.xyz")});
  EXPECT_EQ(w.code, 1);
  EXPECT_NE(w.err.find("covers no column"), std::string::npos) << w.err;
}

TEST_F(DrapeCli, SurfaceWhollyOnTheEventIsAnErrorNamingTheCount) {
  // The true horizon itself, unshifted: every vertex starts on a trough voxel and none can move.
  const CliRun r = runSurfwrap({"drape", "--target", path("fh.nii"), "--range", "-100:-0.9", "--surface", path("truth.xyz"),
                                "--out", path("on_event.xyz")});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "surfwrap: error: all 8000 basis vertices start on target voxels, so none can move; shift the "
                   "surface off the event with --shift\n");
  EXPECT_FALSE(fs::exists(path("on_event.xyz")));
}

TEST_F(DrapeCli, RaiseFromBelow) {
  // The true horizon shifted 3 samples down, draped upward.
  const CliRun r = runSurfwrap({"drape", "--target", path("fh.nii"), "--range", "-100:-0.9", "--surface", path("truth.xyz"), "--shift",
            "3", "--raise", "--snap", "trough", "--out", path("raised.xyz"), "--compare", path("truth.xyz"),
            "--report", path("raise.json")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_GE(reportNumber(path("raise.json"), "within_quarter_sample"), 0.95);
}

TEST_F(DrapeCli, BadInputGivesOneLineOnStderr) {
  const std::string nii = path("fh.nii");
  const std::vector<std::vector<std::string>> bad{
      {"drape", "--target", nii, "--range", "-0.9:-100", "--surface", path("truth.xyz"), "--out", path("x.xyz")},
      {"drape", "--target", nii, "--range", "-100:-0.9", "--surface", path("truth.xyz"), "--out", path("x.abc")},
      {"drape", "--target", nii, "--range", "-100:-0.9", "--surface", path("none.xyz"), "--out", path("x.xyz")},
      {"drape", "--target", nii, "--range", "-100:-0.9", "--surface", path("truth.xyz"), "--out", path("x.xyz"),
       "--elasticity", "1.5"},
      {"drape", "--target", nii, "--range", "-100:-0.9", "--surface", path("truth.xyz"), "--out", path("x.xyz"),
       "--snap", "ridge"},
      {"drape", "--target", nii, "--range", "-100:-0.9", "--out", path("x.xyz")},
      {"infill", "--points", path("picks.xyz"), "--axis", "diagonal", "--target", nii, "--out", path("y.xyz")},
      {"infill", "--points", path("none.xyz"), "--axis", "crossline", "--target", nii, "--out", path("y.xyz")},
      {"infill", "--points", path("picks.xyz"), "--axis", "inline", "--target", nii, "--out", path("y.grd")},
  };
  for (const auto& args : bad) {
    const CliRun r = runSurfwrap(args);
    EXPECT_NE(r.code, 0) << args[0] << " " << args.back();
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.err.rfind("surfwrap: error: ", 0), 0u) << r.err;
  }
  EXPECT_FALSE(fs::exists(path("x.xyz")));
  EXPECT_FALSE(fs::exists(path("y.xyz")));
}

TEST(DrapeCliSynth, SynthTruthHorizonPickedInfilledDraped) {
  // The whole workflow through the command line, starting from `surfwrap synth`.
  const fs::path d = fs::path(SURFWRAP_BINARY_DIR) / "test-output" / ("drape_cli_synth_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  const auto p = [&](const char* n) { return (d / n).string(); };
  CliRun r = runSurfwrap({"synth", "faulted-horizon", "--out", p("fh.nrrd"), "--truth-horizon", p("truth.xyz")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("truth horizon: "), std::string::npos) << r.out;
  EXPECT_EQ(std::ifstream(p("truth.xyz")).get(), '#');
  r = runSurfwrap({"synth", "faulted-horizon", "--out", p("fh2.nii"), "--truth-horizon", p("truth.zmap")});
  ASSERT_EQ(r.code, 0) << r.err;

  const Volume grid = readVolume(p("fh.nrrd"));
  const ZGrid truth = readZGrid(p("truth.xyz"), grid);
  ASSERT_EQ(truth.definedCount(), truth.size());
  // The ZMAP+ copy next to a NIfTI volume holds the same horizon.
  const ZGridComparison same = compareZGrids(readZGrid(p("truth.zmap"), readVolume(p("fh2.nii"))), truth);
  EXPECT_LT(same.maxAbs, 1e-3);

  // An interpreter's picks: every 10th inline, 3 samples above, in survey numbers.
  std::vector<glm::dvec3> picks;
  for (std::int64_t i = 0; i < truth.nx(); i += 10)
    for (std::int64_t j = 0; j < truth.ny(); j += 4) picks.emplace_back(double(i), double(j), truth.at(i, j) - 3.0);
  writeXyzPoints(p("picks.xyz"), picks, grid);
  r = runSurfwrap({"infill", "--points", p("picks.xyz"), "--axis", "inline", "--target", p("fh.nrrd"), "--out",
                   p("basis.zmap")});
  ASSERT_EQ(r.code, 0) << r.err;
  r = runSurfwrap({"drape", "--target", p("fh.nrrd"), "--range", "-100:-0.9", "--surface", p("basis.zmap"), "--snap",
                   "trough", "--out", p("horizon.xyz"), "--compare", p("truth.xyz"), "--report", p("report.json")});
  ASSERT_EQ(r.code, 0) << r.err;
  std::printf("%s", r.out.c_str());
  // Picks end at inline 90 / crossline 76: the compared columns are the infilled extent.
  EXPECT_EQ(reportNumber(p("report.json"), "compared_columns"), 91.0 * 77.0);
  EXPECT_GE(reportNumber(p("report.json"), "within_1_sample"), 0.95);
  EXPECT_EQ(reportNumber(p("report.json"), "multi_valued_columns"), 0.0);

  // A truth horizon for a volume that has none is refused before anything is written.
  r = runSurfwrap({"synth", "sphere", "--out", p("s.nii"), "--truth-horizon", p("s.xyz")});
  EXPECT_NE(r.code, 0);
  EXPECT_FALSE(fs::exists(p("s.nii")));
}

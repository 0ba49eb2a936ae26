// The command-line contract (shared/DESIGN.md) as outside checks call it: per-command help,
// `infill` without --target, refusals before a run (a range that selects nothing, --steps
// out of range), and results on stdout / warnings on stderr.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_run.h"
#include "commands.h"
#include "deform_flags.h"
#include "read_options.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/io/volume_io.h"

namespace fs = std::filesystem;
using namespace surfwrap;
using surfwrap::testing::CliRun;
using surfwrap::testing::runSurfwrap;

namespace {

fs::path testDir() {
  static const fs::path d = [] {
    fs::path p = fs::path(SURFWRAP_BINARY_DIR) / "test-output" / ("contract_cli_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}
std::string path(const std::string& name) { return (testDir() / name).string(); }

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

void expectOneErrorLine(const CliRun& r, const std::string& needle) {
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("surfwrap: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
}

const std::vector<std::string> kContractWrapFlags{
    "--target", "--range", "--range2", "--paint", "--cell-size", "--basis", "--expand", "--elasticity",
    "--permeability", "--constraint", "--z-scale", "--no-solid-boundary", "--prevent-intersections", "--snap-up",
    "--snap-down", "--snap-fwd", "--snap-bwd", "--steps", "--tighten", "--out", "--out-labels", "--report"};

}  // namespace

TEST(CliHelp, EveryCommandPrintsItsFullUsageAndExitsZero) {
  for (const auto& c : cli::commands())
    for (const char* flag : {"--help", "-h"}) {
      const CliRun r = runSurfwrap({c.name, flag});
      EXPECT_EQ(r.code, 0) << c.name << " " << flag << ": " << r.err;
      EXPECT_TRUE(r.err.empty()) << r.err;
      EXPECT_EQ(r.out.rfind(std::string("usage: surfwrap ") + c.name, 0), 0u) << r.out;
      EXPECT_EQ(r.out.find("..."), std::string::npos) << c.name << ":\n" << r.out;
    }
  // Help wins over other (even incomplete) arguments, as users type it.
  EXPECT_EQ(runSurfwrap({"wrap", "--target", "x.nii", "--help"}).code, 0);
}

TEST(CliHelp, TheWordAfterAValueFlagIsItsValueNotAHelpRequest) {
  // Every value flag of every command: `-h` / `--help` after it is a value, so the command
  // runs (and fails on its missing arguments) instead of printing its usage.
  for (const auto& c : cli::commands())
    for (const auto& flag : c.flags().values)
      for (const char* word : {"-h", "--help"}) {
        const CliRun r = runSurfwrap({c.name, flag, word});
        EXPECT_NE(r.code, 0) << c.name << " " << flag << " " << word;
        EXPECT_EQ(r.out.find("usage: surfwrap"), std::string::npos) << c.name << " " << flag << " " << word;
        EXPECT_EQ(r.err.rfind("surfwrap: error: ", 0), 0u) << c.name << " " << flag << " " << word << ": " << r.err;
      }
  // The contract's wrap with an output named -h: refused for its (missing) extension.
  expectOneErrorLine(runSurfwrap({"wrap", "--target", "x.nii", "--range", "1:2", "--paint", "m.nii", "--out", "-h"}),
                     "--out -h: unknown mesh format");
  expectOneErrorLine(runSurfwrap({"wrap", "--target", "x.nii", "--range", "1:2", "--paint", "m.nii", "--out=-h"}),
                     "--out -h: unknown mesh format");
}

TEST(CliHelp, AReportFileNamedDashHIsWritten) {
  const CliRun synth = runSurfwrap({"synth", "sphere", "--size", "24", "--out", path("help_sphere.nii.gz"), "--truth",
                                    path("help_truth.nii.gz")});
  ASSERT_EQ(synth.code, 0) << synth.err;
  // A relative `-h` is a file in the working directory: run there, and come back.
  const fs::path before = fs::current_path();
  fs::current_path(testDir());
  const CliRun r =
      runSurfwrap({"eval", "--labels", path("help_truth.nii.gz"), "--truth", path("help_truth.nii.gz"), "--report", "-h"});
  fs::current_path(before);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("dice: 1\n", 0), 0u) << r.out;
  std::ifstream report(testDir() / "-h");
  ASSERT_TRUE(report) << "no report file named -h";
  std::stringstream text;
  text << report.rdbuf();
  EXPECT_NE(text.str().find("\"dice\": 1,"), std::string::npos) << text.str();
}

TEST(CliHelp, HelpWhereAFlagStandsStillWins) {
  // After a value flag's value, after a switch, after an unknown flag, as a positional.
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"wrap", "--out", "x.ply", "-h"}, {"wrap", "--expand", "--help"},
        {"wrap", "--out=x.ply", "-h"}, {"wrap", "--no-such-flag", "-h"}, {"info", "x.nii", "--help"},
        {"eval", "--report", "-h", "--help"}}) {
    const CliRun r = runSurfwrap(args);
    EXPECT_EQ(r.code, 0) << args.back() << ": " << r.err;
    EXPECT_EQ(r.out.rfind("usage: surfwrap " + args[0], 0), 0u) << r.out;
  }
}

TEST(CliHelp, WrapAndDrapeHelpListEveryFlagTheyAccept) {
  const std::string wrap = runSurfwrap({"wrap", "--help"}).out, drape = runSurfwrap({"drape", "--help"}).out;
  std::vector<std::string> shared;
  for (const auto& f : cli::withDeformValueFlags({})) shared.push_back(f);
  for (const auto& f : cli::withDeformSwitches({})) shared.push_back(f);
  for (const auto& f : cli::withReadFlags({})) shared.push_back(f);
  for (const auto& f : shared) {
    EXPECT_NE(wrap.find(f), std::string::npos) << "wrap --help lacks " << f;
    EXPECT_NE(drape.find(f), std::string::npos) << "drape --help lacks " << f;
  }
  for (const auto& f : kContractWrapFlags) EXPECT_NE(wrap.find(f), std::string::npos) << "wrap --help lacks " << f;
  // The contract's lines themselves head the usage.
  for (const char* line : {"[--constraint none|no-time|time-only] [--z-scale S]\n", "[--snap-fwd W] [--snap-bwd W]\n",
                           "--out MESH [--out-labels LABELS] [--report REPORT.json]\n"})
    EXPECT_NE(wrap.find(line), std::string::npos) << line;
  EXPECT_NE(drape.find("--surface ZGRID|MESH [--shift DZ] [--raise]\n"), std::string::npos) << drape;
  for (const char* f : {"--target", "--range", "--range2", "--surface", "--shift", "--raise", "--snap", "--steps",
                        "--tighten", "--out", "--report", "--compare", "--world", "--expand"})
    EXPECT_NE(drape.find(f), std::string::npos) << "drape --help lacks " << f;
  const std::string infill = runSurfwrap({"infill", "--help"}).out;
  for (const char* f : {"--points", "--axis", "--out", "--target", "--interpolant", "--no-fill-extent", "--step-warning",
                        "--world", "--null"})
    EXPECT_NE(infill.find(f), std::string::npos) << "infill --help lacks " << f;
  const std::string basis = runSurfwrap({"basis", "--help"}).out;
  for (const char* f : {"--paint", "--cell-size", "--out", "--report"}) EXPECT_NE(basis.find(f), std::string::npos) << f;
}

TEST(CliHelp, TopLevelHelpListsEveryCommandsSynopsisWithoutElisions) {
  const CliRun r = runSurfwrap({"--help"});
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.out.find("..."), std::string::npos) << r.out;
  for (const auto& c : cli::commands()) EXPECT_NE(r.out.find(std::string("surfwrap ") + c.name), std::string::npos);
  for (const auto& f : kContractWrapFlags) EXPECT_NE(r.out.find(f), std::string::npos) << "top-level help lacks " << f;
  EXPECT_NE(r.out.find("infill --points PICKS --axis inline|crossline --out ZGRID"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("surfwrap wrap --help"), std::string::npos);
}

TEST(InfillContract, SurveyPicksWithoutTargetSpanTheirExtentAtTheirNaturalStep) {
  // The contract's form: no --target. Picks on inlines 1000, 1010, .., 1090, every 4th
  // crossline 2000..2076, on the plane Z = 1500 + 2 (il - 1000) + 0.5 (xl - 2000) ms.
  std::ofstream f(path("survey_picks.xyz"));
  f << "Inline Crossline Time\n";
  for (int il = 1000; il <= 1090; il += 10)
    for (int xl = 2000; xl <= 2076; xl += 4) f << il << " " << xl << " " << 1500 + 2.0 * (il - 1000) + 0.5 * (xl - 2000) << "\n";
  f.close();
  const CliRun r =
      runSurfwrap({"infill", "--points", path("survey_picks.xyz"), "--axis", "inline", "--out", path("survey_grid.xyz")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("grid Inline 1000..1090 step 1, Crossline 2000..2076 step 1"), std::string::npos) << r.out;
  // Every inline/crossline of the extent once, Z in the picks' unit; a plane stays a plane.
  std::size_t rows = 0;
  double ilMin = 1e9, ilMax = -1e9, xlMin = 1e9, xlMax = -1e9, worst = 0;
  for (const auto& l : lines([&] {
         std::ifstream in(path("survey_grid.xyz"));
         std::stringstream ss;
         ss << in.rdbuf();
         return ss.str();
       }())) {
    if (l.empty() || l[0] == '#') continue;
    double il, xl, z;
    ASSERT_EQ(std::sscanf(l.c_str(), "%lf %lf %lf", &il, &xl, &z), 3) << l;
    ++rows;
    ilMin = std::min(ilMin, il), ilMax = std::max(ilMax, il), xlMin = std::min(xlMin, xl), xlMax = std::max(xlMax, xl);
    worst = std::max(worst, std::abs(z - (1500 + 2.0 * (il - 1000) + 0.5 * (xl - 2000))));
  }
  EXPECT_EQ(rows, 91u * 77u);
  EXPECT_EQ(ilMin, 1000);
  EXPECT_EQ(ilMax, 1090);
  EXPECT_EQ(xlMin, 2000);
  EXPECT_EQ(xlMax, 2076);
  EXPECT_LT(worst, 1e-3);

  // Half-numbered crosslines give a half step, and a ZMAP+ output works without a world.
  std::ofstream h(path("half_picks.xyz"));
  h << "# inline crossline z\n10 5 100\n10 5.5 101\n10 6 102\n12 5 104\n12 6 106\n";
  h.close();
  const CliRun half =
      runSurfwrap({"infill", "--points", path("half_picks.xyz"), "--axis", "inline", "--out", path("half.zmap")});
  ASSERT_EQ(half.code, 0) << half.err;
  EXPECT_NE(half.out.find("Inline 10..12 step 1, Crossline 5..6 step 0.5"), std::string::npos) << half.out;
  EXPECT_NE(half.out.find("9 of 9 columns defined"), std::string::npos) << half.out;
}

TEST(InfillContract, WorldPicksWithoutTargetAreRefusedWithOneLine) {
  std::ofstream(path("world_picks.xyz")) << "# x y z\n612345 6543210 1500\n612370 6543210 1504\n";
  CliRun r = runSurfwrap({"infill", "--points", path("world_picks.xyz"), "--axis", "inline", "--out", path("w.xyz")});
  expectOneErrorLine(r, "holds world x y z picks; give --target VOLUME");
  EXPECT_FALSE(fs::exists(path("w.xyz")));
  std::ofstream(path("world_header.xyz")) << "X Y Z\n612345 6543210 1500\n";
  r = runSurfwrap({"infill", "--points", path("world_header.xyz"), "--axis", "inline", "--out", path("w.xyz")});
  expectOneErrorLine(r, "holds world x y z picks");
  std::ofstream(path("ok_picks.xyz")) << "10 5 100\n12 5 104\n";
  r = runSurfwrap({"infill", "--points", path("ok_picks.xyz"), "--axis", "inline", "--world", "--out", path("w.xyz")});
  expectOneErrorLine(r, "--world needs --target");
}

TEST(InfillContract, PicksSpanningNoSurveyAreRefusedBeforeAllocating) {
  // Two picks 1e7 lines apart would ask for 1e14 columns.
  std::ofstream(path("far_picks.xyz")) << "1 1 5\n10000001 10000001 6\n";
  const CliRun r = runSurfwrap({"infill", "--points", path("far_picks.xyz"), "--axis", "inline", "--out", path("far.xyz")});
  expectOneErrorLine(r, "columns; that is no survey");
  EXPECT_FALSE(fs::exists(path("far.xyz")));
  // Irregular numbers have no natural step.
  std::ofstream(path("odd_picks.xyz")) << "1 1 5\n1.0001234 2 6\n";
  expectOneErrorLine(runSurfwrap({"infill", "--points", path("odd_picks.xyz"), "--axis", "inline", "--out", path("odd.xyz")}),
                     "numbers lie on no regular step");
  // Headerless UTM picks are no survey numbers: large values with decimals have no step
  // either (a relative tolerance once let them pass as whole inlines).
  std::ofstream(path("utm_picks.xyz")) << "500012.37 6000012.81 1500\n500037.12 6000012.81 1504\n";
  expectOneErrorLine(runSurfwrap({"infill", "--points", path("utm_picks.xyz"), "--axis", "inline", "--out", path("utm.xyz")}),
                     "numbers lie on no regular step; give --target VOLUME");
}

class RunRefusals : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    const SynthVolume s = makeSynthetic("faulted-horizon");
    writeVolume(path("fh.nii"), s.volume);
    std::ofstream f(path("flat.xyz"));
    for (std::int64_t i = 0; i < s.volume.nx(); ++i)
      for (std::int64_t j = 0; j < s.volume.ny(); ++j) f << i << " " << j << " 5\n";
    const auto [lo, hi] = s.volume.valueRange();
    lo_ = lo, hi_ = hi;
  }
  static double lo_, hi_;
};
double RunRefusals::lo_ = 0, RunRefusals::hi_ = 0;

TEST_F(RunRefusals, ARangeThatSelectsNoVoxelIsRefusedWithTheValueRange) {
  // Audit #5: before, the run went to the step cap with rc 0 and a collapsed mesh.
  const std::string high = std::to_string(hi_ + 100) + ":" + std::to_string(hi_ + 200);
  CliRun r = runSurfwrap({"drape", "--target", path("fh.nii"), "--range", high, "--surface", path("flat.xyz"), "--out",
                          path("none.xyz")});
  expectOneErrorLine(r, "selects no voxel of " + path("fh.nii") + " (its values span ");
  EXPECT_FALSE(fs::exists(path("none.xyz")));
  std::ofstream(path("box.obj")) << "v 10 10 10\nv 60 10 10\nv 10 60 10\nv 10 10 60\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  r = runSurfwrap({"wrap", "--target", path("fh.nii"), "--range", high, "--range2", high, "--basis", path("box.obj"),
                   "--out", path("none.ply")});
  expectOneErrorLine(r, "select no voxel of");
  EXPECT_NE(r.err.find("its values span"), std::string::npos);
  EXPECT_FALSE(fs::exists(path("none.ply")));
}

TEST_F(RunRefusals, StepsOutOfRangeIsTheSameErrorInWrapAndDrapeBeforeAnyWork) {
  // Checked before the volume is read (a missing target is not even opened).
  for (const char* cmd : {"wrap", "drape"}) {
    std::vector<std::string> base{cmd, "--target", path("missing.nii"), "--range", "-100:-0.9"};
    if (std::string(cmd) == "wrap")
      base.insert(base.end(), {"--basis", path("box.obj"), "--out", path("s.ply")});
    else
      base.insert(base.end(), {"--surface", path("flat.xyz"), "--out", path("s.xyz")});
    auto with = [&](std::vector<std::string> extra) {
      auto a = base;
      a.insert(a.end(), extra.begin(), extra.end());
      return a;
    };
    expectOneErrorLine(runSurfwrap(with({"--steps", "2000000"})), "--steps must be between 0 and 1000000, got 2000000");
    expectOneErrorLine(runSurfwrap(with({"--steps", "-1"})), "--steps must be between 0 and 1000000, got -1");
    expectOneErrorLine(runSurfwrap(with({"--steps", "500", "--max-steps", "100"})), "--steps 500 lies past --max-steps 100");
  }
}

// `surfwrap wrap` and `surfwrap eval` end to end: files in, files out, exit codes, the
// report fields of the command-line contract, and accuracy on synthetic and real data.
#include <gtest/gtest.h>

#include "file_text.h"
#include "fixtures.h"
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "cli_run.h"
#include "commands.h"
#include "surfwrap/core/label_metrics.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/deform/iteration_cache.h"
#include "surfwrap/io/mesh_io.h"
#include "surfwrap/io/volume_io.h"
#include "../deform/test_meshes.h"

using namespace surfwrap;
namespace fs = std::filesystem;

namespace {

using surfwrap::testing::CliRun;
using surfwrap::testing::runSurfwrap;
CliRun run(const std::vector<std::string>& argv) { return runSurfwrap(argv); }

using testfiles::readAll;

// The number after "key": in a flat JSON report (NaN if missing).
double jsonNumber(const std::string& json, const std::string& key) {
  const std::regex re("\"" + key + "\": *(-?[0-9.eE+-]+|true|false)");
  std::smatch m;
  if (!std::regex_search(json, m, re)) return std::nan("");
  if (m[1] == "true") return 1.0;
  if (m[1] == "false") return 0.0;
  return std::stod(m[1]);
}

// Chebyshev dilation by r voxels of the non-zero voxels (separable max filter).
Volume dilate(const Volume& mask, int r) {
  Volume out = mask.sameGrid(VoxelType::UInt8);
  const Dims d = mask.dims();
  std::vector<std::uint8_t> a(std::size_t(d.count())), b(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) a[i] = mask.value(std::int64_t(i)) != 0;
  const std::int64_t stride[3] = {1, d.nx, d.nx * d.ny}, len[3] = {d.nx, d.ny, d.nz};
  for (int axis = 0; axis < 3; ++axis) {
    for (std::int64_t l = 0; l < d.count(); ++l) {
      const std::int64_t c = (l / stride[axis]) % len[axis];
      std::uint8_t v = 0;
      for (std::int64_t t = std::max<std::int64_t>(0, c - r); t <= std::min(len[axis] - 1, c + r) && !v; ++t)
        v = a[std::size_t(l + (t - c) * stride[axis])];
      b[std::size_t(l)] = v;
    }
    a.swap(b);
  }
  std::uint8_t* o = out.data<std::uint8_t>();
  for (std::size_t i = 0; i < a.size(); ++i) o[i] = a[i];
  return out;
}

class WrapEvalCli : public ::testing::Test {
protected:
  void SetUp() override {
    dir_ = fs::path(SURFWRAP_BINARY_DIR) / "test-output" / ("wrap_eval_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  // Sphere volume + truth with an anisotropic, shifted index-to-world (labels must overlay).
  void writeSphere() {
    SynthVolume sv = makeSynthetic("sphere", {40, 3, -1.0});
    glm::dmat4 m(1.0);
    m[0][0] = 0.8, m[1][1] = 1.2, m[2][2] = 2.0;
    m[3] = glm::dvec4(-20.0, 5.0, 100.0, 1.0);
    sv.volume.setIndexToWorld(m);
    sv.truth.setIndexToWorld(m);
    writeVolume(path("sphere.nii.gz"), sv.volume);
    writeVolume(path("truth.nii.gz"), sv.truth, &sv.volume);
    writeVolume(path("paint.nii.gz"), dilate(sv.truth, 3), &sv.volume);
    range_ = "128:255";
  }
  std::vector<std::string> wrapArgs() const {
    return {"wrap", "--target", path("sphere.nii.gz"), "--range", range_, "--paint", path("paint.nii.gz"),
            "--cell-size", "4", "--out", path("wrapped.ply")};
  }
  fs::path dir_;
  std::string range_;
};

TEST_F(WrapEvalCli, WrapsTheSphereWritesMeshLabelsAndReport) {
  writeSphere();
  auto args = wrapArgs();
  args.insert(args.end(), {"--out-labels", path("labels.nii.gz"), "--report", path("report.json")});
  const CliRun r = run(args);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string json = readAll(path("report.json"));
  for (const char* key : {"vertices", "triangles", "steps_computed", "step_used", "fixed_fraction", "seconds_preprocess",
                          "peak_cache_bytes", "intersecting_triangles", "started_inside_target", "converged"})
    EXPECT_FALSE(std::isnan(jsonNumber(json, key))) << key << " missing from " << json;
  EXPECT_EQ(jsonNumber(json, "converged"), 1.0);
  EXPECT_EQ(jsonNumber(json, "step_used"), jsonNumber(json, "steps_computed"));
  EXPECT_GT(jsonNumber(json, "fixed_fraction"), 0.95);
  EXPECT_EQ(jsonNumber(json, "intersecting_triangles"), 0.0);
  EXPECT_EQ(jsonNumber(json, "started_inside_target"), 0.0);
  EXPECT_EQ(r.out.find("warning"), std::string::npos) << r.out;
  EXPECT_TRUE(r.err.empty()) << r.err;
  // The same meaning as in `drape`: everything before the slider can scrub, the run included.
  EXPECT_GE(jsonNumber(json, "seconds_preprocess"), jsonNumber(json, "seconds_run"));

  // The label map overlays the source: same grid and transform, agrees with the truth.
  const Volume labels = readVolume(path("labels.nii.gz"));
  const Volume truth = readVolume(path("truth.nii.gz"));
  EXPECT_EQ(labels.dims(), truth.dims());
  for (int c = 0; c < 4; ++c)
    for (int rr = 0; rr < 4; ++rr) EXPECT_NEAR(labels.indexToWorld()[c][rr], truth.indexToWorld()[c][rr], 1e-5);
  const CliRun e = run({"eval", "--labels", path("labels.nii.gz"), "--truth", path("truth.nii.gz"), "--report",
                        path("eval.json")});
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_NE(e.out.find("dice: "), std::string::npos);
  EXPECT_NE(e.out.find("hausdorff95: "), std::string::npos);
  EXPECT_NE(e.out.find("mean_surface_distance: "), std::string::npos);
  const std::string ej = readAll(path("eval.json"));
  EXPECT_GT(jsonNumber(ej, "dice"), 0.93);
  EXPECT_LT(jsonNumber(ej, "mean_surface_distance"), 0.8);  // world units: voxels are 0.8..2 wide

  // The mesh file is in world space: read back into index space it hugs the sphere.
  const TriMesh mesh = readMesh(path("wrapped.ply"), truth.indexToWorld());
  double worst = 0.0;
  for (const auto& p : mesh.positions) worst = std::max(worst, std::abs(glm::length(glm::dvec3(p) - glm::dvec3(19.5)) - 12.0));
  EXPECT_LT(worst, 1.6);
}

TEST_F(WrapEvalCli, BasisMeshFileWorksLikeThePaint) {
  writeSphere();
  const CliRun b = run({"basis", "--paint", path("paint.nii.gz"), "--cell-size", "4", "--out", path("basis.obj")});
  ASSERT_EQ(b.code, 0) << b.err;
  const CliRun fromMesh = run({"wrap", "--target", path("sphere.nii.gz"), "--range", range_, "--basis", path("basis.obj"),
                               "--out", path("from_mesh.ply"), "--report", path("from_mesh.json")});
  ASSERT_EQ(fromMesh.code, 0) << fromMesh.err;
  auto args = wrapArgs();
  args.insert(args.end(), {"--report", path("from_paint.json")});
  ASSERT_EQ(run(args).code, 0);
  const std::string a = readAll(path("from_mesh.json")), p = readAll(path("from_paint.json"));
  EXPECT_EQ(jsonNumber(a, "vertices"), jsonNumber(p, "vertices"));
  EXPECT_NEAR(jsonNumber(a, "fixed_fraction"), jsonNumber(p, "fixed_fraction"), 0.02);
  EXPECT_NEAR(jsonNumber(a, "steps_computed"), jsonNumber(p, "steps_computed"), 2.0);
}

TEST_F(WrapEvalCli, StepsAndTightenSelectTheState) {
  writeSphere();
  auto args = wrapArgs();
  args.insert(args.end(), {"--steps", "3", "--tighten", "2", "--report", path("r3.json")});
  const CliRun r = run(args);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string json = readAll(path("r3.json"));
  EXPECT_EQ(jsonNumber(json, "steps_computed"), 3.0);
  EXPECT_EQ(jsonNumber(json, "step_used"), 4.0);  // the tightened state is appended
  EXPECT_EQ(jsonNumber(json, "tighten_passes"), 2.0);
}

TEST_F(WrapEvalCli, BasisOnTargetVoxelsIsWarnedWithItsCount) {
  writeSphere();
  Volume inner(Dims{40, 40, 40}, VoxelType::UInt8);
  for (int k = 14; k < 26; ++k)
    for (int j = 14; j < 34; ++j)
      for (int i = 14; i < 26; ++i) inner.setValue(i, j, k, 1);
  const Volume ref = readVolume(path("sphere.nii.gz"));
  inner.setIndexToWorld(ref.indexToWorld());
  writeVolume(path("inner.nii.gz"), inner, &ref);
  const CliRun r = run({"wrap", "--target", path("sphere.nii.gz"), "--range", range_, "--paint", path("inner.nii.gz"),
                        "--cell-size", "2", "--steps", "2", "--out", path("inner.ply"), "--report", path("inner.json")});
  ASSERT_EQ(r.code, 0) << r.err;
  const double count = jsonNumber(readAll(path("inner.json")), "started_inside_target");
  EXPECT_GT(count, 10.0);
  // A warning goes to stderr (one line); the results stay on stdout.
  EXPECT_EQ(r.err, "surfwrap: warning: " + std::to_string(long(count)) + " of " +
                       std::to_string(long(jsonNumber(readAll(path("inner.json")), "vertices"))) +
                       " basis vertices start on target voxels; the basis should enclose the target (or lie inside "
                       "it with --expand)\n");
  EXPECT_EQ(r.out.find("warning"), std::string::npos) << r.out;
}

TEST_F(WrapEvalCli, BasisWhollyOnTargetVoxelsIsAnError) {
  // Audit #6: a basis inside the target (no --expand needed to see it) cannot move at all;
  // before, the run "succeeded" with the basis as output.
  writeSphere();
  Volume inner(Dims{40, 40, 40}, VoxelType::UInt8);
  for (int k = 16; k < 24; ++k)
    for (int j = 16; j < 24; ++j)
      for (int i = 16; i < 24; ++i) inner.setValue(i, j, k, 1);
  const Volume ref = readVolume(path("sphere.nii.gz"));
  inner.setIndexToWorld(ref.indexToWorld());
  writeVolume(path("core.nii.gz"), inner, &ref);
  const CliRun r = run({"wrap", "--target", path("sphere.nii.gz"), "--range", range_, "--paint", path("core.nii.gz"),
                        "--cell-size", "2", "--out", path("core.ply")});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("surfwrap: error: all ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(" basis vertices start on target voxels, so none can move"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("core.ply")));
}

// Memory running out in the middle of the run: the outputs still get written from the last step
// computed (nothing computed is lost), the report says so, and the exit code and one stderr line
// tell a batch script that the run did not finish.
TEST_F(WrapEvalCli, OutOfMemoryMidRunWritesTheLastStepAndFails) {
  writeSphere();
  auto args = wrapArgs();
  args.insert(args.end(), {"--report", path("report.json")});
  detail::failCacheAllocationForTesting(5);  // the run's basis keyframe, then one block per step
  const CliRun r = run(args);
  detail::failCacheAllocationForTesting(-1);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("memory ran out in step"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.out.find("(memory ran out)"), std::string::npos) << r.out;
  const std::string json = readAll(path("report.json"));
  EXPECT_EQ(jsonNumber(json, "out_of_memory"), 1.0) << json;
  EXPECT_EQ(jsonNumber(json, "converged"), 0.0);
  EXPECT_GE(jsonNumber(json, "steps_computed"), 3.0);
  EXPECT_LE(jsonNumber(json, "steps_computed"), 6.0);
  EXPECT_EQ(jsonNumber(json, "step_used"), jsonNumber(json, "steps_computed"));
  const TriMesh mesh = readMesh(path("wrapped.ply"), readVolume(path("sphere.nii.gz")).indexToWorld());
  EXPECT_EQ(double(mesh.vertexCount()), jsonNumber(json, "vertices"));
  // Without the failure the same command finishes.
  const CliRun ok = run(args);
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_EQ(jsonNumber(readAll(path("report.json")), "out_of_memory"), 0.0);
}

// Tighten running out of memory (--tighten K): the outputs are written from the step the
// session is left at (the run's step, untightened), the report says out_of_memory, and the
// command fails with one line.
TEST_F(WrapEvalCli, TightenOutOfMemoryWritesTheUntightenedStepAndFails) {
  writeSphere();
  auto args = wrapArgs();
  args.insert(args.end(), {"--steps", "10", "--tighten", "3", "--report", path("report.json")});
  detail::failCacheAllocationForTesting(12);  // two basis keyframes, ten steps, then Tighten's block
  const CliRun r = run(args);
  detail::failCacheAllocationForTesting(-1);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("out of memory: Tighten Mesh"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("the outputs hold step 10"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  const std::string json = readAll(path("report.json"));
  EXPECT_EQ(jsonNumber(json, "out_of_memory"), 1.0) << json;
  EXPECT_EQ(jsonNumber(json, "step_used"), 10.0);
  EXPECT_EQ(jsonNumber(json, "steps_computed"), 10.0);
  EXPECT_TRUE(fs::exists(path("wrapped.ply")));
  const CliRun ok = run(args);
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_EQ(jsonNumber(readAll(path("report.json")), "step_used"), 11.0);
}

// Prevent Intersections stalling a contracting basis is warned about (one line, with the step),
// reported, and the run still succeeds.
// The contracting torus at 96 x 24 vertices (spacing 1.3-1.6 voxels): the thesis radius stalls
// it, the local radius does not.
TEST_F(WrapEvalCli, GuardStallIsWarnedAndReported) {
  const test::ContractingTorus t(96, 24);
  writeVolume(path("torus.nii.gz"), t.volume);
  writeMesh(path("torus.ply"), t.basis, t.volume.indexToWorld());
  const std::vector<std::string> base{"wrap", "--target", path("torus.nii.gz"), "--range", "128:255", "--basis",
                                      path("torus.ply"), "--max-steps", "20", "--out", path("t.ply"), "--report",
                                      path("t.json")};
  auto guarded = base;
  guarded.push_back("--prevent-intersections");
  const CliRun r = run(guarded);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("surfwrap: warning: from step "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("without --prevent-intersections"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  const double at = jsonNumber(readAll(path("t.json")), "guard_stalled_at_step");
  EXPECT_GT(at, 0.0);
  EXPECT_LT(at, 15.0);
  EXPECT_NE(r.err.find("from step " + std::to_string(int(at)) + " on"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--guard-radius local"), std::string::npos) << r.err;
  EXPECT_NE(readAll(path("t.json")).find("\"guard_radius\": \"basis\""), std::string::npos);
  // The suggested radius: the same torus contracts without stalling, and the report says which.
  auto local = guarded;
  local.insert(local.end(), {"--guard-radius", "local"});
  const CliRun l = run(local);
  ASSERT_EQ(l.code, 0) << l.err;
  EXPECT_TRUE(l.err.empty()) << l.err;
  EXPECT_EQ(jsonNumber(readAll(path("t.json")), "guard_stalled_at_step"), 0.0);
  EXPECT_NE(readAll(path("t.json")).find("\"guard_radius\": \"local\""), std::string::npos);
  const CliRun plain = run(base);
  ASSERT_EQ(plain.code, 0) << plain.err;
  EXPECT_TRUE(plain.err.empty()) << plain.err;
  EXPECT_EQ(jsonNumber(readAll(path("t.json")), "guard_stalled_at_step"), 0.0);
}

TEST_F(WrapEvalCli, BadInputFailsWithOneClearLine) {
  writeSphere();
  auto expectError = [&](std::vector<std::string> args, const std::string& needle) {
    const CliRun r = run(args);
    EXPECT_NE(r.code, 0) << needle;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  };
  auto with = [&](std::vector<std::string> extra) {
    auto a = wrapArgs();
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  expectError(with({"--elasticity", "2"}), "elasticity");
  expectError(with({"--permeability", "1.5"}), "permeability");
  expectError(with({"--constraint", "sideways"}), "constraint");
  expectError(with({"--snap-up", "ridge"}), "snap mode");
  expectError(with({"--guard-radius", "wide", "--prevent-intersections"}), "--guard-radius must be basis or local");
  expectError(with({"--guard-radius", "local"}), "--guard-radius is the radius of --prevent-intersections");
  expectError(with({"--fold-guard", "--tangential-substeps", "65"}), "--tangential-substeps must be in 0..64 (got 65)");
  expectError(with({"--tangential-substeps", "two"}), "--tangential-substeps expects a whole number");
  expectError(with({"--basis", path("x.ply")}), "exactly one of --paint");
  expectError({"wrap", "--target", path("sphere.nii.gz"), "--range", "255:128", "--paint", path("paint.nii.gz"), "--out",
               path("w.ply")},
              "inverted range");
  expectError({"wrap", "--target", path("sphere.nii.gz"), "--range", range_, "--paint", path("paint.nii.gz")},
              "--out");
  expectError(with({"--out-labels", path("labels.txt")}), "label map format");
  const Volume ref = readVolume(path("sphere.nii.gz"));
  Volume empty = ref.sameGrid(VoxelType::UInt8);
  writeVolume(path("empty.nii.gz"), empty, &ref);
  expectError({"wrap", "--target", path("sphere.nii.gz"), "--range", range_, "--paint", path("empty.nii.gz"), "--out",
               path("w.ply")},
              "nothing is painted");
  Volume small(Dims{20, 20, 20}, VoxelType::UInt8);
  small.setValue(5, 5, 5, 1);
  writeVolume(path("small.nii.gz"), small);
  expectError({"wrap", "--target", path("sphere.nii.gz"), "--range", range_, "--paint", path("small.nii.gz"), "--out",
               path("w.ply")},
              "target's grid");
  expectError({"eval", "--labels", path("small.nii.gz"), "--truth", path("truth.nii.gz")}, "share one grid");
  expectError({"eval", "--labels", path("empty.nii.gz"), "--truth", path("truth.nii.gz")}, "no foreground");
}

TEST_F(WrapEvalCli, EvalOfIdenticalMapsIsPerfect) {
  writeSphere();
  const CliRun e = run({"eval", "--labels", path("truth.nii.gz"), "--truth", path("truth.nii.gz")});
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_NE(e.out.find("dice: 1\n"), std::string::npos) << e.out;
  EXPECT_NE(e.out.find("hausdorff95: 0\n"), std::string::npos) << e.out;
  EXPECT_NE(e.out.find("mean_surface_distance: 0\n"), std::string::npos) << e.out;
}

// Real data (Debian mricron-data): wrap the brain of the Colin27 "ch2" T1 from a rough
// basis (the ch2bet brain mask dilated by 4 mm and coarsened to 4 mm cells) and compare
// with ch2bet, next to the basis' own agreement.
TEST_F(WrapEvalCli, Ch2BrainFromRoughBasis) {
  const std::string ch2 = "/usr/share/mricron/templates/ch2.nii.gz", bet = "/usr/share/mricron/templates/ch2bet.nii.gz";
  if (!fs::exists(ch2) || !fs::exists(bet)) SURFWRAP_SKIP_WITHOUT_FIXTURE("mricron-data not installed");
  const Volume betVol = readVolume(bet);
  Volume truth = betVol.sameGrid(VoxelType::UInt8);
  for (std::int64_t i = 0; i < truth.voxelCount(); ++i) truth.setValue(i, betVol.value(i) > 0 ? 1.0 : 0.0);
  writeVolume(path("ch2_truth.nii.gz"), truth, &betVol);
  writeVolume(path("ch2_paint.nii.gz"), dilate(truth, 4), &betVol);
  const CliRun basis = run({"basis", "--paint", path("ch2_paint.nii.gz"), "--cell-size", "4", "--out", path("ch2_basis.ply")});
  ASSERT_EQ(basis.code, 0) << basis.err;
  const auto t0 = std::chrono::steady_clock::now();
  // Range: grey + white matter of this T1 (CSF and skull are darker); elasticity 0.7 so
  // the mesh follows the gyri (the default 0.5 gives Dice ~0.90).
  const CliRun r = run({"wrap", "--target", ch2, "--range", "70:140", "--paint", path("ch2_paint.nii.gz"), "--cell-size",
                        "4", "--elasticity", "0.7", "--out", path("ch2_wrapped.ply"), "--out-labels", path("ch2_labels.nii.gz"), "--report",
                        path("ch2_report.json")});
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.code, 0) << r.err;
  const CliRun e = run({"eval", "--labels", path("ch2_labels.nii.gz"), "--truth", path("ch2_truth.nii.gz"), "--report",
                        path("ch2_eval.json")});
  ASSERT_EQ(e.code, 0) << e.err;
  // The basis itself, voxelized the same way.
  const CliRun b0 = run({"wrap", "--target", ch2, "--range", "70:140", "--paint", path("ch2_paint.nii.gz"), "--cell-size",
                         "4", "--steps", "0", "--out", path("ch2_basis0.ply"), "--out-labels", path("ch2_basis_labels.nii.gz")});
  ASSERT_EQ(b0.code, 0) << b0.err;
  const CliRun eb = run({"eval", "--labels", path("ch2_basis_labels.nii.gz"), "--truth", path("ch2_truth.nii.gz"),
                         "--report", path("ch2_basis_eval.json")});
  ASSERT_EQ(eb.code, 0) << eb.err;
  const std::string ej = readAll(path("ch2_eval.json")), bj = readAll(path("ch2_basis_eval.json"));
  const std::string rj = readAll(path("ch2_report.json"));
  std::printf("ch2 wrap: %.1f s, %s\nwrapped vs ch2bet: %sbasis vs ch2bet: %s", seconds, r.out.c_str(), e.out.c_str(),
              eb.out.c_str());
  EXPECT_GT(jsonNumber(ej, "dice"), jsonNumber(bj, "dice"));
  EXPECT_LT(jsonNumber(ej, "mean_surface_distance"), jsonNumber(bj, "mean_surface_distance"));
  EXPECT_GT(jsonNumber(ej, "dice"), 0.92);
  EXPECT_LT(jsonNumber(ej, "mean_surface_distance"), 0.5 * jsonNumber(bj, "mean_surface_distance"));
  EXPECT_EQ(jsonNumber(rj, "intersecting_triangles"), 0.0);
}

}  // namespace

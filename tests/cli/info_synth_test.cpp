// `surfwrap info` and `surfwrap synth`: the contract's output lines, exit codes and the
// single stderr line on bad input, both in-process (runCli) and through the built binary.
#include <gtest/gtest.h>

#include "fixtures.h"
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "commands.h"
#include "surfwrap/core/classification.h"
#include "surfwrap/io/volume_io.h"

using namespace surfwrap;
namespace fs = std::filesystem;

namespace {

const char* kCh2 = "/usr/share/mricron/templates/ch2.nii.gz";

struct RunResult {
  int code = 0;
  std::string out, err;
};

RunResult runInProcess(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  RunResult r;
  r.code = cli::runCli(args, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

/// Runs the built binary; stdout and stderr captured separately.
RunResult binary(const std::string& args, const fs::path& dir) {
  EXPECT_TRUE(fs::exists(SURFWRAP_CLI_PATH)) << SURFWRAP_CLI_PATH << " missing: build the surfwrap target first";
  const std::string errFile = (dir / "stderr.txt").string();
  const std::string cmd = std::string(SURFWRAP_CLI_PATH) + " " + args + " 2>" + errFile;
  RunResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream e(errFile);
  r.err.assign(std::istreambuf_iterator<char>(e), std::istreambuf_iterator<char>());
  return r;
}

int lineCount(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }

class InfoSynthCli : public ::testing::Test {
protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("surfwrap-cli-" + std::to_string(::getpid()) + "-" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

}  // namespace

TEST_F(InfoSynthCli, InfoOnCh2PrintsGeometryFromTheSform) {
  if (!fs::exists(kCh2)) SURFWRAP_SKIP_WITHOUT_FIXTURE(kCh2 << " missing: install Debian package mricron-data");
  const RunResult r = binary(std::string("info ") + kCh2, dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_NE(r.out.find("format: NIfTI-1\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("voxel type: uint8\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("dimensions: 181 217 181\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("spacing: 1 1 1\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("world of voxel 0: -90 -125 -71\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("nan voxels: 0\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("index-to-world:\n  1 0 0 -90\n  0 1 0 -125\n  0 0 1 -71\n  0 0 0 1\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("value range: 0 "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("axis 0: X first 0 step 1 unit - last 180\n"), std::string::npos) << r.out;

  const RunResult j = runInProcess({"info", kCh2, "--json"});
  ASSERT_EQ(j.code, 0) << j.err;
  EXPECT_NE(j.out.find("\"dimensions\": [181, 217, 181]"), std::string::npos) << j.out;
  EXPECT_NE(j.out.find("\"world_of_voxel_0\": [-90, -125, -71]"), std::string::npos) << j.out;
}

TEST_F(InfoSynthCli, InfoBadInputGivesOneStderrLineAndNonZeroExit) {
  RunResult r = binary("info " + file("missing.nii.gz"), dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err, "surfwrap: error: cannot open " + file("missing.nii.gz") + ": No such file or directory\n");

  // A 32 GB claim in a tiny header: refused with one line, no crash, no allocation.
  std::vector<char> h(352, 0);
  auto put16 = [&](std::size_t off, std::int16_t v) { std::memcpy(h.data() + off, &v, 2); };
  const std::int32_t size = 348;
  std::memcpy(h.data(), &size, 4);
  put16(40, 3), put16(42, 2048), put16(44, 2048), put16(46, 2048), put16(70, 16), put16(72, 32);
  const float off = 352;
  std::memcpy(h.data() + 108, &off, 4);
  std::memcpy(h.data() + 344, "n+1", 4);
  std::ofstream(file("huge.nii"), std::ios::binary).write(h.data(), long(h.size()));
  r = binary("info " + file("huge.nii"), dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("header claims 34359738368 bytes of voxels"), std::string::npos) << r.err;

  r = runInProcess({"info"});
  EXPECT_NE(r.code, 0);
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  r = runInProcess({"info", file("x.nii"), "--bogus"});
  EXPECT_NE(r.code, 0);
  EXPECT_EQ(r.err, "surfwrap: error: unknown option --bogus\n");
  std::ofstream(file("volume.xyz")) << "1 2 3\n";
  r = runInProcess({"info", file("volume.xyz")});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("unknown volume format '.xyz'"), std::string::npos) << r.err;
}

TEST_F(InfoSynthCli, InfoReportsNanVoxelsAndConversions) {
  Volume v({4, 4, 4}, VoxelType::Float32);
  for (std::int64_t i = 0; i < 64; ++i) v.setValue(i, double(i) - 10.0);
  v.setValue(5, std::nan(""));
  v.setValue(6, std::nan(""));
  writeVolume(file("nan.nrrd"), v);
  const RunResult r = runInProcess({"info", file("nan.nrrd")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("format: NRRD\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("nan voxels: 2\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("value range: -10 53\n"), std::string::npos) << r.out;

  std::ofstream(file("d.mha"), std::ios::binary) << "NDims = 3\nDimSize = 1 1 1\nElementType = MET_DOUBLE\nElementDataFile = LOCAL\n";
  const double d = 2.5;
  std::ofstream(file("d.mha"), std::ios::binary | std::ios::app).write(reinterpret_cast<const char*>(&d), 8);
  const RunResult m = runInProcess({"info", file("d.mha")});
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_NE(m.out.find("format: MetaImage (float64 converted to float32)\n"), std::string::npos) << m.out;
  EXPECT_NE(m.out.find("voxel type: float32\n"), std::string::npos) << m.out;
}

TEST_F(InfoSynthCli, SynthWritesVolumeTruthAndRangeThatSelectsTheObject) {
  const RunResult r = binary("synth sphere --out " + file("s.nii.gz") + " --truth " + file("t.nii.gz") + " --size 32 --seed 3", dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto at = r.out.find("range: ");
  ASSERT_NE(at, std::string::npos) << r.out;
  const TargetRange range = TargetRange::parse(r.out.substr(at + 7, r.out.find('\n', at) - at - 7));
  const Volume v = readVolume(file("s.nii.gz"));
  const Volume t = readVolume(file("t.nii.gz"));
  EXPECT_EQ(v.dims(), (Dims{32, 32, 32}));
  EXPECT_EQ(t.dims(), v.dims());
  EXPECT_EQ(t.indexToWorld(), v.indexToWorld());
  // The printed range must pick out the truth object (most voxels agree).
  std::int64_t agree = 0, truth = 0;
  for (std::int64_t i = 0; i < v.voxelCount(); ++i) {
    const bool in = range.contains(v.value(i)), obj = t.value(i) != 0;
    agree += in == obj;
    truth += obj;
  }
  EXPECT_GT(truth, 100);
  EXPECT_GT(double(agree) / double(v.voxelCount()), 0.9);

  // Same seed, same volume: deterministic.
  ASSERT_EQ(runInProcess({"synth", "sphere", "--out", file("s2.nii.gz"), "--size", "32", "--seed", "3"}).code, 0);
  const Volume v2 = readVolume(file("s2.nii.gz"));
  EXPECT_EQ(0, std::memcmp(v.bytes(), v2.bytes(), v.byteCount()));
}

TEST_F(InfoSynthCli, SynthBadRequests) {
  RunResult r = runInProcess({"synth", "faulted-horizon", "--out", file("f.nii"), "--truth", file("ft.nii")});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("--truth-horizon"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(file("f.nii")));  // refused before writing anything

  r = runInProcess({"synth", "teapot", "--out", file("x.nii")});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("sphere"), std::string::npos) << r.err;
  r = runInProcess({"synth", "sphere"});
  EXPECT_EQ(r.err, "surfwrap: error: missing required option --out\n");
  r = runInProcess({"synth", "sphere", "--out", file("x.nii"), "--size", "0"});
  EXPECT_NE(r.err.find("--size must be in 1..2048"), std::string::npos) << r.err;
  r = runInProcess({"synth", "sphere", "--out", file("x.png")});
  EXPECT_NE(r.err.find("cannot write volume format '.png'"), std::string::npos) << r.err;

  // faulted-horizon without --truth works and prints its range.
  r = runInProcess({"synth", "faulted-horizon", "--out", file("f.nii"), "--size", "24"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("range: "), std::string::npos) << r.out;
}

TEST_F(InfoSynthCli, InfoOnSeismicShowsSurveyNumberingAndMissingTraces) {
  ASSERT_EQ(runInProcess({"synth", "salt-dome", "--out", file("salt.nrrd"), "--size", "24"}).code, 0);
  const RunResult r = runInProcess({"info", file("salt.nrrd")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("axis 0: Inline first "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("axis 2: Time first 0 step 4 unit ms last "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("missing traces: 0\n"), std::string::npos) << r.out;
  const RunResult j = runInProcess({"info", file("salt.nrrd"), "--json"});
  EXPECT_NE(j.out.find("\"seismic\": true"), std::string::npos) << j.out;
  EXPECT_NE(j.out.find("\"missing_traces\": 0"), std::string::npos) << j.out;
}

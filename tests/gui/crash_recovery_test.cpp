// Issue 8, "Done means: killing the application mid-painting and restarting offers the work
// back". These tests run the real surfwrap-gui as a child process with its own settings and
// data folders (XDG_CONFIG_HOME / XDG_DATA_HOME), paint in its Mesh Painter, wait for the
// autosave, kill it with SIGKILL (no closeEvent, no cleanup), start it again with --recover
// (the "Yes" of the restore question, without the modal dialog) and compare the paint.
#include <algorithm>
#include <array>
#include <chrono>
#include <filesystem>
#include <set>
#include <string>
#include <optional>

#include <QFileInfo>
#include <QProcess>
#include <QProcessEnvironment>
#include <QStringList>

#include <gtest/gtest.h>
#include <unistd.h>

#include "surfwrap/core/error.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/io/project_io.h"
#include "surfwrap/io/volume_io.h"
#include "surfwrap/painter/painter_model.h"

namespace fs = std::filesystem;
using namespace surfwrap;
using Cell = std::array<std::int32_t, 3>;

namespace {

const char* kGui = SURFWRAP_GUI_PATH;

fs::path freshDir(const char* name) {
  fs::path d = fs::temp_directory_path() / ("surfwrap_crash_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A child surfwrap-gui whose settings and autosave live under `home` only.
void isolate(QProcess& p, const fs::path& home) {
  QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
  env.insert("XDG_DATA_HOME", QString::fromStdString((home / "data").string()));
  env.insert("XDG_CONFIG_HOME", QString::fromStdString((home / "config").string()));
  p.setProcessEnvironment(env);
}

fs::path autosaveFolderOf(const fs::path& home) { return home / "data" / "SurfaceWrapping" / "surfwrap-gui"; }

// The one per-window autosave (`autosave-<pid>-<start>.swproj`) in `home`, if there is one.
std::optional<fs::path> autosaveOf(const fs::path& home) {
  std::optional<fs::path> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(autosaveFolderOf(home), ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("autosave-", 0) == 0 && e.path().extension() == ".swproj") {
      if (found) return std::nullopt;  // ambiguous: the caller wants exactly one
      found = e.path();
    }
  }
  return found;
}

std::set<Cell> cellSet(const painter::CellGrid& g) {
  std::set<Cell> out;
  const auto& d = g.dims();
  for (std::int64_t c = 0; c < d.nz; ++c)
    for (std::int64_t b = 0; b < d.ny; ++b)
      for (std::int64_t a = 0; a < d.nx; ++a)
        if (g.get(a, b, c)) out.insert({std::int32_t(a), std::int32_t(b), std::int32_t(c)});
  return out;
}

std::set<Cell> cellSet(const std::vector<Cell>& v) { return {v.begin(), v.end()}; }

// The project in `path` if it exists and parses (an autosave is written atomically, so a
// half-written file never shows; a missing one simply is not there yet).
std::optional<ProjectFile> tryLoad(const fs::path& path) {
  if (!fs::exists(path)) return std::nullopt;
  try {
    return loadProject(path.string());
  } catch (const Error&) {
    return std::nullopt;
  }
}

}  // namespace

TEST(CrashRecovery, KilledMidPaintingTheNextStartRestoresThePaint) {
  const fs::path home = freshDir("paint");
  // The user's data: a seismic volume on disk (no demo paint, so every painted cell comes
  // from the stroke below).
  const fs::path volumePath = home / "salt.nii";
  writeVolume(volumePath.string(), makeSynthetic("salt-dome").volume);
  const Volume target = readVolume(volumePath.string());

  // What the stroke paints, computed here independently of the application: a time slab
  // 40..47 at cell size 4, a brush of radius 6 voxels dragged from (20,30) to (70,50).
  painter::PainterModel expectModel(target, 4);
  expectModel.setOrientation(painter::Orientation::Time);
  expectModel.setCurrentSlice(painter::Orientation::Time, 40);
  expectModel.setRange(painter::Orientation::Time, 40, 47);
  expectModel.beginStroke(painter::Tool::Brush);
  expectModel.dab(painter::Orientation::Time, 20, 30, 6);
  expectModel.dab(painter::Orientation::Time, 70, 50, 6);
  expectModel.endStroke();
  const std::set<Cell> painted = cellSet(expectModel.cells());
  ASSERT_GT(painted.size(), 20u);

  // 1. Start, paint, autosave every second.
  QProcess first;
  isolate(first, home);
  first.start(kGui, {QString::fromStdString(volumePath.string()), "--paint-stroke", "time,40,47,20,30,70,50,6",
                     "--paint-cell", "4", "--autosave-seconds", "1"});
  ASSERT_TRUE(first.waitForStarted(30000)) << first.errorString().toStdString();
  std::optional<ProjectFile> autosaved;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);  // generous under load
  while (std::chrono::steady_clock::now() < deadline) {
    // waitForFinished doubles as the poll interval and notices a child that died on its own.
    if (first.waitForFinished(200)) break;
    if (const auto f = autosaveOf(home)) autosaved = tryLoad(*f);
    if (autosaved && cellSet(autosaved->paintedCells) == painted) break;
  }
  ASSERT_EQ(first.state(), QProcess::Running)
      << "surfwrap-gui exited before it was killed: " << first.readAllStandardError().toStdString();
  ASSERT_TRUE(autosaved.has_value()) << "no autosave appeared within 60 s";
  ASSERT_EQ(cellSet(autosaved->paintedCells), painted) << "the autosave does not hold the open painter's paint";

  const auto onlyAutosave = autosaveOf(home);
  ASSERT_TRUE(onlyAutosave.has_value()) << "one autosave file per window";
  const fs::path autosaveFile = *onlyAutosave;
  EXPECT_NE(autosaveFile.filename().string().find(std::to_string(first.processId())), std::string::npos)
      << "the autosave is named after its window's process: " << autosaveFile;
  EXPECT_TRUE(fs::exists(autosaveFile.string() + ".lock")) << "a running window holds its autosave's lock";

  // 1b. While it runs, a second instance does not take its work (review M6): nothing to recover.
  {
    QProcess other;
    isolate(other, home);
    other.start(kGui, {"--recover", "--save-project", QString::fromStdString((home / "other.swproj").string())});
    ASSERT_TRUE(other.waitForStarted(30000));
    ASSERT_TRUE(other.waitForFinished(60000));
    EXPECT_EQ(other.exitCode(), 5) << "a live window's autosave was offered to a second instance";
    EXPECT_TRUE(QString(other.readAllStandardError()).contains("no autosaved work to recover"));
    EXPECT_FALSE(fs::exists(home / "other.swproj"));
    EXPECT_TRUE(fs::exists(autosaveFile)) << "the second instance touched the first's autosave";
  }

  // 2. Kill it mid-painting: SIGKILL, the Mesh Painter still open, nothing cleaned up.
  first.kill();
  ASSERT_TRUE(first.waitForFinished(30000));
  EXPECT_EQ(first.exitStatus(), QProcess::CrashExit);
  EXPECT_TRUE(QString(first.readAllStandardOutput()).contains(QString("painted %1 cells (cell size 4)").arg(painted.size())));
  ASSERT_TRUE(fs::exists(autosaveFile)) << "a killed process leaves its autosave for the next start";

  // 3. Start again; --recover accepts the offered work, --save-project records what came back.
  const fs::path recoveredPath = home / "recovered.swproj", shot = home / "recovered.png";
  QProcess second;
  isolate(second, home);
  second.start(kGui, {"--recover", "--save-project", QString::fromStdString(recoveredPath.string()), "--screenshot",
                      QString::fromStdString(shot.string())});
  ASSERT_TRUE(second.waitForStarted(30000));
  ASSERT_TRUE(second.waitForFinished(60000)) << "the recovering start did not finish";
  const std::string out = second.readAllStandardOutput().toStdString(), err = second.readAllStandardError().toStdString();
  ASSERT_EQ(second.exitStatus(), QProcess::NormalExit) << err;
  ASSERT_EQ(second.exitCode(), 0) << err;
  EXPECT_NE(out.find("recovered " + autosaveFile.string() + ": " + std::to_string(painted.size()) +
                     " painted cells (cell size 4), basis rebuilt"),
            std::string::npos)
      << out;

  const ProjectFile recovered = loadProject(recoveredPath.string());
  ASSERT_EQ(recovered.volumePaths.size(), 1u);
  EXPECT_EQ(recovered.volumePaths[0], volumePath.string()) << "the volume comes back by its path";
  EXPECT_EQ(recovered.cellSize, 4);
  EXPECT_EQ(cellSet(recovered.paintedCells), painted) << "the recovered paint differs from what was painted";
  EXPECT_FALSE(recovered.basis.empty()) << "the basis is rebuilt from the recovered paint";
  EXPECT_GT(fs::file_size(shot), 1000u);
  EXPECT_TRUE(fs::exists(autosaveFile)) << "a batch --recover leaves the autosave for the next interactive start";
  EXPECT_FALSE(fs::exists(autosaveFile.string() + ".lock")) << "the recovering start let its lock go";
  if (!::testing::Test::HasFailure()) fs::remove_all(home);  // keep the evidence of a failure
}

TEST(CrashRecovery, RecoverWithNothingAutosavedSaysSo) {
  const fs::path home = freshDir("nothing");
  QProcess p;
  isolate(p, home);
  p.start(kGui, {"--recover", "--save-project", QString::fromStdString((home / "out.swproj").string())});
  ASSERT_TRUE(p.waitForStarted(30000));
  ASSERT_TRUE(p.waitForFinished(60000));
  EXPECT_EQ(p.exitStatus(), QProcess::NormalExit);
  EXPECT_EQ(p.exitCode(), 5);
  EXPECT_TRUE(QString(p.readAllStandardError()).contains("no autosaved work to recover"));
  EXPECT_FALSE(fs::exists(home / "out.swproj")) << "nothing is saved when nothing was recovered";
  if (!::testing::Test::HasFailure()) fs::remove_all(home);
}

TEST(CrashRecovery, BadScriptingFlagsGiveOneLineAndExitNonZero) {
  const fs::path home = freshDir("flags");
  struct Case {
    QStringList args;
    const char* says;
  } cases[] = {
      {{"--paint-stroke", "diagonal,40,47,20,30,70,50,6"}, "--paint-stroke expects"},
      {{"--paint-stroke", "time,47,40,20,30,70,50,6"}, "--paint-stroke expects"},  // inverted slab
      {{"--paint-stroke", "time,40,47,20,30,70,50,0"}, "--paint-stroke expects"},  // no brush
      {{"--paint-stroke", "time,40,4700,20,30,70,50,6", "--save-project", "x.swproj"}, "outside 0.."},
      {{"--autosave-seconds", "0"}, "--autosave-seconds expects"},
  };
  for (const auto& c : cases) {
    QProcess p;
    isolate(p, home);
    p.setWorkingDirectory(QString::fromStdString(home.string()));
    p.start(kGui, c.args);
    ASSERT_TRUE(p.waitForStarted(30000));
    ASSERT_TRUE(p.waitForFinished(60000)) << c.args.join(' ').toStdString();
    const QString err = QString(p.readAllStandardError()).trimmed();
    EXPECT_EQ(p.exitStatus(), QProcess::NormalExit) << c.args.join(' ').toStdString();
    EXPECT_NE(p.exitCode(), 0) << c.args.join(' ').toStdString();
    // One line from us (Qt may add its own XDG_RUNTIME_DIR notice before it).
    const QStringList ours = err.split('\n').filter("surfwrap-gui:");
    EXPECT_EQ(ours.size(), 1) << err.toStdString();
    EXPECT_TRUE(err.contains(c.says)) << c.args.join(' ').toStdString() << ": " << err.toStdString();
  }
  EXPECT_FALSE(fs::exists(home / "x.swproj"));
  if (!::testing::Test::HasFailure()) fs::remove_all(home);
}

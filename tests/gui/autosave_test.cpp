// Review M6: one autosave per running window. Each window writes its own file and holds its
// QLockFile while it runs; a start offers back only autosaves whose lock no live process
// holds (crashed sessions), newest first; a clean quit removes only the window's own file;
// a failed restore sets the file aside instead of leaving it to be overwritten. Windows of
// this process stand in for other instances (a QLockFile is per file, not per process), and
// the test itself holds a lock as a live window elsewhere would. The real two-process case
// is CrashRecovery.KilledMidPaintingTheNextStartRestoresThePaint.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <QFile>
#include <QFileInfo>
#include <QLockFile>
#include <QStatusBar>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include "autosave.h"
#include "main_window.h"
#include "surfwrap/io/project_io.h"

using namespace surfwrap;
using namespace surfwrap::gui;
namespace fs = std::filesystem;

namespace {

fs::path freshDir(const char* name) {
  fs::path d = fs::temp_directory_path() / ("surfwrap_autosave_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

QString q(const fs::path& p) { return QString::fromStdString(p.string()); }

std::string bytesOf(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Files in `dir` whose name starts with `prefix`.
std::vector<fs::path> filesStarting(const fs::path& dir, const std::string& prefix) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind(prefix, 0) == 0) out.push_back(e.path());
  return out;
}

// A pid that no process has any more: a child that exited and was reaped.
pid_t deadPid() {
  const pid_t pid = ::fork();
  if (pid == 0) ::_exit(0);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return pid;
}

// Leaves `autosave`.lock as a SIGKILLed process leaves it: a well-formed lock naming a dead
// pid (written by QLockFile itself for this process, then given the dead pid).
void leaveStaleLock(const fs::path& autosave) {
  const QString probe = q(autosave) + ".probe";
  std::string content;
  {
    QLockFile l(probe);
    ASSERT_TRUE(l.tryLock(0));
    content = bytesOf(probe.toStdString());
  }
  const std::string mine = std::to_string(::getpid());
  ASSERT_EQ(content.rfind(mine + "\n", 0), 0u) << "unexpected lock file format: " << content;
  content.replace(0, mine.size(), std::to_string(deadPid()));
  std::ofstream(autosave.string() + ".lock", std::ios::binary) << content;
}

// Removes the test folder after the windows (declared later, destroyed first) let their
// locks go; kept as evidence when the test failed.
struct RemoveAfter {
  fs::path dir;
  ~RemoveAfter() {
    }
};

}  // namespace

TEST(AutosaveWindows, ASecondWindowNeitherOffersNorRemovesALiveWindowsAutosave) {
  const fs::path dir = freshDir("live");
  const RemoveAfter cleanup{dir};
  const fs::path aFile = dir / "autosave-a.swproj", bFile = dir / "autosave-b.swproj", cFile = dir / "autosave-c.swproj";
  MainWindow a;
  a.setInteractive(false);
  a.setAutosavePath(q(aFile));
  a.show();
  ASSERT_TRUE(a.loadDemo("sphere", 24));
  ASSERT_TRUE(a.autosaveNow());
  ASSERT_TRUE(fs::exists(aFile));
  EXPECT_TRUE(fs::exists(aFile.string() + ".lock")) << "a window holds its autosave's lock while it runs";
  const std::string aBefore = bytesOf(aFile);

  // A third session, running elsewhere: the test holds its lock as that window would.
  fs::copy_file(aFile, cFile);
  QLockFile live(q(cFile) + ".lock");
  ASSERT_TRUE(live.tryLock(0));
  EXPECT_TRUE(crashedAutosaves(q(dir)).isEmpty()) << "two live sessions, nothing crashed";

  MainWindow b;
  b.setInteractive(false);  // offerRecovery then restores without asking: there must be nothing
  b.setAutosavePath(q(bFile));
  b.show();
  EXPECT_FALSE(b.hasRecoverableWork()) << "a live window's autosave was offered to the second window";
  b.offerRecovery();
  EXPECT_FALSE(b.isDirty()) << "the second window took another window's work";
  ASSERT_TRUE(b.loadDemo("salt-dome", 32));
  ASSERT_TRUE(b.autosaveNow());
  EXPECT_TRUE(fs::exists(bFile));
  EXPECT_EQ(bytesOf(aFile), aBefore) << "the second window wrote the first's autosave";

  // An explicit path held by a live window is refused, not overwritten.
  ASSERT_TRUE(b.loadDemo("sphere", 24));  // something to autosave
  b.setAutosavePath(q(aFile));
  EXPECT_FALSE(b.autosaveNow());
  EXPECT_TRUE(b.statusBar()->currentMessage().contains("in use")) << b.statusBar()->currentMessage().toStdString();
  EXPECT_EQ(bytesOf(aFile), aBefore);
  b.setAutosavePath(q(bFile));

  // The second window's clean quit removes its own file only.
  EXPECT_TRUE(b.close());
  EXPECT_FALSE(fs::exists(bFile));
  EXPECT_TRUE(fs::exists(aFile)) << "the second window's quit deleted the first's autosave";
  EXPECT_TRUE(fs::exists(cFile));

  // The third session "crashes" (its lock goes): now, and only now, its work is offered.
  live.unlock();
  ASSERT_EQ(crashedAutosaves(q(dir)), QStringList{q(cFile)});
  MainWindow d;
  d.setInteractive(false);
  d.setAutosavePath(q(dir / "autosave-d.swproj"));
  d.show();
  ASSERT_TRUE(d.hasRecoverableWork());
  ASSERT_TRUE(d.restoreAutosave()) << d.lastError().toStdString();
  EXPECT_EQ(QFileInfo(d.autosavePath()).fileName(), "autosave-c.swproj") << "the restored work carries on in its file";
  EXPECT_TRUE(crashedAutosaves(q(dir)).isEmpty()) << "restored work is live again";

  EXPECT_TRUE(a.close());
  EXPECT_FALSE(fs::exists(aFile));
  EXPECT_TRUE(fs::exists(cFile)) << "the first window's quit deleted the restored autosave";
  EXPECT_TRUE(d.close());
  EXPECT_FALSE(fs::exists(cFile)) << "a clean quit after a restore removes the restored autosave";
}

TEST(AutosaveWindows, CrashedAutosavesAreOfferedNewestFirstAndADeadProcessLockIsStale) {
  const fs::path dir = freshDir("newest");
  const RemoveAfter cleanup{dir};
  const fs::path older = dir / "autosave-1-old.swproj", newer = dir / "autosave-2-new.swproj";
  for (const auto& [file, demo] : {std::pair{older, "sphere"}, std::pair{newer, "peanut"}}) {
    MainWindow w;
    w.setInteractive(false);
    w.setAutosavePath(q(file));
    w.show();
    ASSERT_TRUE(w.loadDemo(demo, 24));
    ASSERT_TRUE(w.autosaveNow());
  }  // destroyed without a clean quit: both sessions "crashed"
  const auto now = fs::file_time_type::clock::now();
  fs::last_write_time(older, now - std::chrono::hours(2));
  fs::last_write_time(newer, now - std::chrono::minutes(5));
  leaveStaleLock(older);  // as a SIGKILLed process leaves it
  ASSERT_TRUE(fs::exists(older.string() + ".lock"));
  // A killed window that never autosaved leaves only its lock: tidied up, nothing offered.
  const fs::path neverSaved = dir / "autosave-9-never.swproj";
  leaveStaleLock(neverSaved);
  ASSERT_TRUE(fs::exists(neverSaved.string() + ".lock"));
  ASSERT_EQ(crashedAutosaves(q(dir)), (QStringList{q(newer), q(older)})) << "newest first, dead lock is stale";

  MainWindow w;
  w.setInteractive(false);
  w.setAutosavePath(q(dir / "autosave-3-mine.swproj"));
  w.show();
  w.offerRecovery();  // non-interactive: "Yes" to the first question
  EXPECT_EQ(w.autosavePath(), q(newer)) << "the newest crashed session comes back first";
  EXPECT_FALSE(fs::exists(neverSaved.string() + ".lock")) << "a dead window's orphaned lock was left behind";
  EXPECT_EQ(loadProject(w.autosavePath().toStdString()).volumePaths, std::vector<std::string>{"demo:peanut"});
  EXPECT_TRUE(w.isDirty());
  EXPECT_TRUE(w.statusBar()->currentMessage().contains("1 more autosave")) << w.statusBar()->currentMessage().toStdString();
  // The older one stays for the next start (a window holds one project).
  EXPECT_EQ(crashedAutosaves(q(dir)), QStringList{q(older)});
  MainWindow next;
  next.setInteractive(false);
  next.setAutosavePath(q(dir / "autosave-4-next.swproj"));
  next.show();
  ASSERT_TRUE(next.restoreAutosave()) << next.lastError().toStdString();
  EXPECT_EQ(next.autosavePath(), q(older));
}

TEST(AutosaveWindows, AFailedRestoreSetsTheAutosaveAsideWhereNothingOverwritesIt) {
  const fs::path dir = freshDir("failed");
  const RemoveAfter cleanup{dir};
  // A crashed session's autosave whose volume is on a drive that is not mounted.
  const fs::path crashed = dir / "autosave-77-20260101-120000.swproj";
  {
    MainWindow w;
    w.setInteractive(false);
    w.setAutosavePath(q(dir / "source.swproj"));
    w.show();
    ASSERT_TRUE(w.loadDemo("sphere", 24));
    ASSERT_TRUE(w.autosaveNow());
    ProjectFile p = loadProject((dir / "source.swproj").string());
    p.volumePaths = {(dir / "unmounted" / "survey.nii").string()};
    saveProject(crashed.string(), p);
  }
  const std::string before = bytesOf(crashed);

  MainWindow w;
  w.setInteractive(false);
  w.setAutosavePath(q(dir / "autosave-mine.swproj"));
  w.show();
  ASSERT_TRUE(w.hasRecoverableWork());
  EXPECT_FALSE(w.restoreAutosave());
  EXPECT_TRUE(w.lastError().contains("survey.nii")) << w.lastError().toStdString();
  EXPECT_TRUE(w.lastError().contains("kept as")) << w.lastError().toStdString();
  EXPECT_TRUE(w.statusBar()->currentMessage().contains("kept as")) << w.statusBar()->currentMessage().toStdString();
  EXPECT_FALSE(fs::exists(crashed)) << "the failed autosave stayed where autosaves go";
  const auto aside = filesStarting(dir, "failed-autosave-20");
  ASSERT_EQ(aside.size(), 1u);
  EXPECT_EQ(aside[0].extension(), ".swproj");
  EXPECT_EQ(bytesOf(aside[0]), before) << "the set-aside file is the crashed session's work, unchanged";
  EXPECT_FALSE(w.hasRecoverableWork()) << "a failed autosave is not offered again";

  // This session's autosaves go to its own file and leave the set-aside work alone.
  ASSERT_TRUE(w.loadDemo("sphere", 24));
  ASSERT_TRUE(w.autosaveNow());
  EXPECT_EQ(bytesOf(aside[0]), before);
  EXPECT_TRUE(w.close());
  EXPECT_TRUE(fs::exists(aside[0])) << "a clean quit removes only the window's own autosave";
}

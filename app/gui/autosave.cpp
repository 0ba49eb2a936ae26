// Autosave and recovery (issue 8 item 2): the current work, including the paint of a Mesh
// Painter that is still open, goes atomically to this window's autosave file every couple of
// minutes when something changed and after each Run; the next start offers it back; a clean
// quit removes it. Split from main_window.cpp.
//
// One file per window (review M6): `autosave-<pid>-<start>.swproj`, its QLockFile held while
// the window runs. A start offers only autosaves whose lock is free (the session crashed or
// was killed), so a second window never takes, overwrites or deletes a live window's work.
#include "autosave.h"

#include <memory>

#include <QCoreApplication>
#include <QDateTime>
#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QLabel>
#include <QLockFile>
#include <QMessageBox>
#include <QSet>
#include <QStringList>
#include <QStandardPaths>
#include <QStatusBar>
#include <QTime>
#include <QTimer>

#include "main_window.h"
#include "painter/mesh_painter_window.h"
#include "surfwrap/io/project_io.h"
#include "surfwrap/painter/painter_model.h"

namespace surfwrap::gui {

namespace {

// The window's locks, kept in a child object so they go (and the lock files with them) when
// the window does, also when it is destroyed without a clean quit (the tests' "crash").
class AutosaveLocks : public QObject {
 public:
  explicit AutosaveLocks(QObject* parent) : QObject(parent) { setObjectName("autosaveLocks"); }
  std::unique_ptr<QLockFile> own;  // the file this window autosaves to
  QString ownPath;
  std::unique_ptr<QLockFile> claim;  // a crashed session's autosave this window offers
  QString claimPath;
  QString lastDeclined;  // where this window set the last declined autosave aside
};

AutosaveLocks* locksOf(const QObject* w) {
  auto* l = dynamic_cast<AutosaveLocks*>(w->findChild<QObject*>("autosaveLocks", Qt::FindDirectChildrenOnly));
  return l ? l : new AutosaveLocks(const_cast<QObject*>(w));
}

std::unique_ptr<QLockFile> lockFor(const QString& autosave) {
  auto l = std::make_unique<QLockFile>(autosave + ".lock");
  // Never stale by age: a window may run for days; a dead owner is found by its pid.
  l->setStaleLockTime(0);
  return l;
}

// Newest first; the files of all sessions, live or not.
QFileInfoList autosaveFiles(const QString& folder) {
  return QDir(folder).entryInfoList({"autosave.swproj", "autosave-*.swproj"}, QDir::Files, QDir::Time);
}

// `stem.swproj` in `folder`, or `stem-2.swproj`, ... if taken: setting aside never replaces.
QString freeName(const QString& folder, const QString& stem) {
  QString p = folder + "/" + stem + ".swproj";
  for (int n = 2; QFileInfo::exists(p); ++n) p = folder + "/" + stem + "-" + QString::number(n) + ".swproj";
  return p;
}

}  // namespace

QString autosaveFolder() { return QStandardPaths::writableLocation(QStandardPaths::AppDataLocation); }

QString defaultAutosavePath() {
  // pid + start time: unique among running windows, and a reused pid after a reboot does not
  // name an old crashed session's file.
  static const QString start = QDateTime::currentDateTime().toString("yyyyMMdd-hhmmss");
  static int windows = 0;
  ++windows;
  return autosaveFolder() + "/autosave-" + QString::number(QCoreApplication::applicationPid()) + "-" + start +
         (windows > 1 ? "-" + QString::number(windows) : QString()) + ".swproj";
}

QStringList crashedAutosaves(const QString& folder) {
  QStringList out;
  for (const QFileInfo& f : autosaveFiles(folder)) {
    auto l = lockFor(f.absoluteFilePath());
    // Free (or stale: its process is gone) = crashed. A lock that cannot be made at all
    // (read-only folder) does not hide the work either.
    if (l->tryLock(0) || l->error() != QLockFile::LockFailedError) out << f.absoluteFilePath();
  }
  return out;
}

std::vector<std::array<std::int32_t, 3>> paintedCellList(const painter::CellGrid& cells) {
  std::vector<std::array<std::int32_t, 3>> out;
  const auto& d = cells.dims();
  cells.forEachBlock([&](std::int64_t bx, std::int64_t by, std::int64_t bz, const painter::CellGrid::Block& bits) {
    constexpr int S = painter::CellGrid::kBlockSide;
    for (int z = 0; z < S; ++z) {
      std::uint64_t word = bits[std::size_t(z)];
      while (word) {
        const int bit = __builtin_ctzll(word);
        word &= word - 1;
        const std::int64_t a = bx * S + bit % S, b = by * S + bit / S, c = bz * S + z;
        if (a < d.nx && b < d.ny && c < d.nz) out.push_back({std::int32_t(a), std::int32_t(b), std::int32_t(c)});
      }
    }
  });
  return out;
}

// ---- the window's side; `autosavePath_` is the file it writes, `AutosaveLocks` its locks ----

namespace {

// Makes `path` this window's autosave, holding its lock; false if another live window holds
// it (explicit --autosave paths only: default ones are unique). Drops the previous own file.
bool takeOwn(AutosaveLocks* L, const QString& path) {
  if (L->own && L->ownPath == path) return true;
  std::unique_ptr<QLockFile> next;
  if (!path.isEmpty()) {
    if (L->claim && L->claimPath == path) {
      next = std::move(L->claim);
      L->claimPath.clear();
    } else {
      QDir().mkpath(QFileInfo(path).absolutePath());
      next = lockFor(path);
      if (!next->tryLock(0)) return false;
    }
  }
  if (L->own) {
    // This window's older file (e.g. before a restore took over another): nobody else's.
    QFile::remove(L->ownPath);
    QFile::remove(L->ownPath + ".bak");
  }
  L->own = std::move(next);
  L->ownPath = L->own ? path : QString();
  return L->own != nullptr;
}

// The newest crashed autosave next to `autosavePath`, its lock now held by this window so a
// window starting at the same moment does not offer it too; empty if none.
QString claimCrashed(AutosaveLocks* L, const QString& autosavePath, const QSet<QString>& skip = {}) {
  if (autosavePath.isEmpty()) return {};
  const QString folder = QFileInfo(autosavePath).absolutePath();
  if (L->claim) {
    if (QFileInfo::exists(L->claimPath) && QFileInfo(L->claimPath).absolutePath() == folder &&
        !skip.contains(L->claimPath))
      return L->claimPath;
    L->claim.reset();
    L->claimPath.clear();
  }
  // Tidy up: the lock of a killed window that never autosaved has no file to offer.
  for (const QFileInfo& f : QDir(folder).entryInfoList({"autosave-*.swproj.lock"}, QDir::Files)) {
    const QString file = f.absoluteFilePath().chopped(5);
    if (!QFileInfo::exists(file)) lockFor(file)->tryLock(0);  // a free or stale lock goes on unlock
  }
  for (const QFileInfo& f : autosaveFiles(folder)) {
    const QString p = f.absoluteFilePath();
    if (skip.contains(p) || (L->own && L->ownPath == p)) continue;
    auto l = lockFor(p);
    if (l->tryLock(0) && QFileInfo::exists(p)) {
      L->claim = std::move(l);
      L->claimPath = p;
      return p;
    }
  }
  return {};
}

// Moves the claimed autosave `from` to `to` and lets its lock go; true if it moved.
bool setAside(AutosaveLocks* L, const QString& from, const QString& to) {
  const bool moved = QFile::rename(from, to);
  if (moved) QFile::remove(from + ".bak");
  if (L->claimPath == from) {
    L->claim.reset();
    L->claimPath.clear();
  }
  return moved;
}

}  // namespace

void MainWindow::setupAutosave() {
  // Every kDefaultAutosaveSeconds when something changed (and after each Run): a crash or a
  // killed process never costs more than that. Removed again on a clean quit.
  autosavePath_ = defaultAutosavePath();
  takeOwn(locksOf(this), autosavePath_);  // held while the window runs (a failure shows at autosave)
  autosaveTimer_ = new QTimer(this);
  autosaveTimer_->setInterval(kDefaultAutosaveSeconds * 1000);
  connect(autosaveTimer_, &QTimer::timeout, this, [this] { autosaveNow(); });
  autosaveTimer_->start();
}

void MainWindow::setAutosaveInterval(int seconds) {
  autosaveTimer_->setInterval(std::max(1, seconds) * 1000);
  autosaveTimer_->start();
}

int MainWindow::autosaveIntervalSeconds() const { return autosaveTimer_->interval() / 1000; }

bool MainWindow::autosaveNow() {
  MeshPainterWindow* painter = findChild<MeshPainterWindow*>("meshPainter");
  const bool painting = painter && painter->model().paintedCellCount() > 0;
  if (autosavePath_.isEmpty() || (!autosaveDirty_ && !painting) || volumes_.empty()) return false;
  try {
    ProjectFile p = currentProject();
    if (painting) {
      // Mid-painting: keep the painter's cells; the basis is rebuilt from them on restore.
      p.cellSize = painter->model().cellSize();
      p.paintedCells = paintedCellList(painter->model().cells());
      p.basis = TriMesh{};
      p.step = -1;
      p.tightenFrom.clear();
    }
    // Never over another live window's file (possible only with an explicit path).
    if (!takeOwn(locksOf(this), autosavePath_))
      throw IoError(autosavePath_.toStdString() + " is in use by another running Surface Wrapping");
    saveProject(autosavePath_.toStdString(), p);
    autosaveDirty_ = false;
    autosaveStatus_->setText("Autosaved " + QTime::currentTime().toString("hh:mm:ss"));
    autosaveStatus_->setToolTip("Work is autosaved every " + QString::number(autosaveIntervalSeconds()) +
                                " s when it changed, and after each Run, to " + autosavePath_ +
                                "; the next start offers it back after a crash.");
    autosaveStatus_->show();
    return true;
  } catch (const Error& e) {
    // Never interrupt the user for an autosave; say it in the status bar.
    statusBar()->showMessage(QString("Autosave failed: %1").arg(e.what()), 10000);
    return false;
  }
}

bool MainWindow::hasRecoverableWork() const { return !claimCrashed(locksOf(this), autosavePath_).isEmpty(); }

bool MainWindow::restoreAutosave() {
  AutosaveLocks* L = locksOf(this);
  const QString from = claimCrashed(L, autosavePath_);
  if (from.isEmpty()) return false;
  const QString when = QFileInfo(from).lastModified().toString("yyyy-MM-dd hh:mm");
  if (!openProject(from)) {
    // E.g. the volume is on a drive not mounted yet: keep the work where this session's
    // autosaves cannot overwrite it and the next start does not trip over it again.
    const QString kept = freeName(QFileInfo(from).absolutePath(),
                                  "failed-autosave-" + QFileInfo(from).lastModified().toString("yyyyMMdd-hhmmss"));
    const QString said = lastError_;
    if (setAside(L, from, kept)) {
      lastError_ = said + " (the autosaved work was kept as " + kept + ")";
      statusBar()->showMessage("Could not restore the work autosaved at " + when + "; it was kept as " + kept +
                                   " (File > Open Project once its volumes are back)",
                               30000);
    }
    return false;
  }
  // This window carries on in the restored file: its next autosave overwrites it, its clean
  // quit removes it (a batch --recover clears autosavePath_ and leaves it for the next start).
  takeOwn(L, from);
  autosavePath_ = from;
  // Restored work is unsaved work: Save asks for a name, and quitting asks to save.
  projectPath_.clear();
  markDirty();
  autosaveStatus_->setText("Restored from autosave");
  autosaveStatus_->setToolTip(autosavePath_);
  autosaveStatus_->show();
  const int others = int(crashedAutosaves(QFileInfo(from).absolutePath()).size());
  statusBar()->showMessage("Restored the work autosaved at " + when +
                               (paintedCells_.empty() || session_ || isRunning()
                                    ? QString()
                                    : QString("; Paint Initial Bounding Mesh (Ctrl+P) continues the painting")) +
                               "; save it under a name (Ctrl+S)" +
                               (others > 0 ? QString("; %1 more autosave(s) are offered at the next start").arg(others)
                                           : QString()),
                           15000);
  return true;
}

void MainWindow::offerRecovery() {
  AutosaveLocks* L = locksOf(this);
  QSet<QString> tried;  // each crashed autosave once, newest first
  for (QString from; !(from = claimCrashed(L, autosavePath_, tried)).isEmpty();) {
    tried.insert(from);
    const QString when = QFileInfo(from).lastModified().toString("yyyy-MM-dd hh:mm");
    // Say what would come back, so the user can judge whether it is worth it.
    QString what;
    try {
      const ProjectFile p = loadProject(from.toStdString());
      QStringList parts;
      for (const auto& v : p.volumePaths) {
        const QString q = QString::fromStdString(v);
        parts << (q.startsWith("demo:") ? "the " + q.mid(5) + " demo" : QFileInfo(q).fileName());
      }
      if (!p.paintedCells.empty()) parts << QString("%1 painted cells").arg(p.paintedCells.size());
      if (p.step >= 0) parts << QString("the %1 result at step %2").arg(QString::fromStdString(p.process)).arg(p.step);
      what = " (" + parts.join(", ") + ")";
    } catch (const Error&) {
      // Unreadable: the restore below says why.
    }
    if (interactive_ &&
        QMessageBox::question(this, "Restore work",
                              QString("Surface Wrapping did not close normally. Restore the work autosaved at %1%2?")
                                  .arg(when, what),
                              QMessageBox::Yes | QMessageBox::No, QMessageBox::Yes) != QMessageBox::Yes) {
      // A reflex "No" must not lose the work: set it aside where Open Project finds it. The
      // first declined replaces the previous session's declined file, as before; more
      // declined in this same start get names of their own.
      const QString folder = QFileInfo(from).absolutePath();
      QString kept = folder + "/declined-autosave.swproj";
      if (L->lastDeclined.isEmpty()) QFile::remove(kept);
      else kept = freeName(folder, "declined-autosave");
      if (setAside(L, from, kept)) {
        L->lastDeclined = kept;
        statusBar()->showMessage("The autosaved work was kept as " + kept + " (File > Open Project)", 15000);
      }
      continue;  // an older crashed session's work, if any, is offered next
    }
    if (restoreAutosave()) return;  // says so in the status bar; a failure sets the file aside
  }
}

QString MainWindow::declinedAutosavePath() const {
  if (autosavePath_.isEmpty()) return {};
  const AutosaveLocks* L = locksOf(this);
  return L->lastDeclined.isEmpty() ? QFileInfo(autosavePath_).absolutePath() + "/declined-autosave.swproj"
                                   : L->lastDeclined;
}

void MainWindow::removeAutosave() {
  // Only this window's own file: another window's (live or crashed) stays.
  AutosaveLocks* L = locksOf(this);
  if (autosavePath_.isEmpty() || !L->own || L->ownPath != autosavePath_) return;
  QFile::remove(autosavePath_);
  QFile::remove(autosavePath_ + ".bak");
  L->own.reset();  // the lock goes with the file (a later autosave takes it again)
  L->ownPath.clear();
}

}  // namespace surfwrap::gui

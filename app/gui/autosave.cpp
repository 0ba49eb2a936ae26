// Autosave and recovery (issue 8 item 2): the current work, including the paint of a Mesh
// Painter that is still open, goes atomically to autosave.swproj every couple of minutes
// when something changed and after each Run; the next start offers it back; a clean quit
// removes it. Split from main_window.cpp; behaviour unchanged.
#include "autosave.h"

#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QLabel>
#include <QMessageBox>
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

QString defaultAutosavePath() {
  return QStandardPaths::writableLocation(QStandardPaths::AppDataLocation) + "/autosave.swproj";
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

void MainWindow::setupAutosave() {
  // Every kDefaultAutosaveSeconds when something changed (and after each Run): a crash or a
  // killed process never costs more than that. Removed again on a clean quit.
  autosavePath_ = defaultAutosavePath();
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
    QDir().mkpath(QFileInfo(autosavePath_).absolutePath());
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

bool MainWindow::hasRecoverableWork() const { return !autosavePath_.isEmpty() && QFileInfo::exists(autosavePath_); }

bool MainWindow::restoreAutosave() {
  if (!hasRecoverableWork()) return false;
  if (!openProject(autosavePath_)) return false;
  // Restored work is unsaved work: Save asks for a name, and quitting asks to save.
  projectPath_.clear();
  markDirty();
  autosaveStatus_->setText("Restored from autosave");
  autosaveStatus_->setToolTip(autosavePath_);
  autosaveStatus_->show();
  statusBar()->showMessage("Restored the work autosaved at " +
                               QFileInfo(autosavePath_).lastModified().toString("yyyy-MM-dd hh:mm") +
                               (paintedCells_.empty() || session_ || isRunning()
                                    ? QString()
                                    : QString("; Paint Initial Bounding Mesh (Ctrl+P) continues the painting")) +
                               "; save it under a name (Ctrl+S)",
                           15000);
  return true;
}

void MainWindow::offerRecovery() {
  if (!hasRecoverableWork()) return;
  const QString when = QFileInfo(autosavePath_).lastModified().toString("yyyy-MM-dd hh:mm");
  // Say what would come back, so the user can judge whether it is worth it.
  QString what;
  try {
    const ProjectFile p = loadProject(autosavePath_.toStdString());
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
    // A reflex "No" must not lose the work: set it aside (this session's autosaves would
    // overwrite it) where Open Project finds it.
    const QString kept = declinedAutosavePath();
    QFile::remove(kept);
    if (QFile::rename(autosavePath_, kept))
      statusBar()->showMessage("The autosaved work was kept as " + kept + " (File > Open Project)", 15000);
    removeAutosave();
    return;
  }
  restoreAutosave();  // says so in the status bar
}

QString MainWindow::declinedAutosavePath() const {
  return autosavePath_.isEmpty() ? QString() : QFileInfo(autosavePath_).absolutePath() + "/declined-autosave.swproj";
}

void MainWindow::removeAutosave() {
  if (autosavePath_.isEmpty()) return;
  QFile::remove(autosavePath_);
  QFile::remove(autosavePath_ + ".bak");
}

}  // namespace surfwrap::gui

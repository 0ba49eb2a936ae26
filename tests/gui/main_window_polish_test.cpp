// What a user sees first: the camera frames the whole volume whatever the window's shape,
// the status bar says what is loaded and when the work was last autosaved, and the process
// buttons name their keyboard shortcuts.
#include <algorithm>
#include <filesystem>

#include <QAction>
#include <QApplication>
#include <QDoubleSpinBox>
#include <QTreeWidget>
#include <QFileInfo>
#include <QFile>
#include <QLabel>
#include <QMessageBox>
#include <QProgressBar>
#include <QPushButton>
#include <QScrollArea>
#include <QSlider>
#include <QStatusBar>
#include <QSignalSpy>
#include <QTest>
#include <QTimer>

#include <gtest/gtest.h>
#include <unistd.h>

#include "modal_answer.h"
#include "main_window.h"
#include "mesh_tools.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/deform/iteration_cache.h"
#include "surfwrap/io/project_io.h"
#include "surfwrap/io/volume_io.h"
#include "../deform/test_meshes.h"

using namespace surfwrap;
using namespace surfwrap::gui;
namespace fs = std::filesystem;

namespace {

// Pixel positions of the 8 corners of the target volume in the 3D view.
std::vector<QPoint> projectedCorners(MainWindow& w) {
  const Volume* v = w.targetVolume();
  std::vector<QPoint> out;
  for (int c = 0; c < 8; ++c) {
    const glm::dvec4 idx((c & 1) ? double(v->nx() - 1) : 0.0, (c & 2) ? double(v->ny() - 1) : 0.0,
                         (c & 4) ? double(v->nz() - 1) : 0.0, 1.0);
    out.push_back(w.sceneView()->projectWorld(glm::dvec3(v->indexToWorld() * idx)));
  }
  return out;
}

void settle(QWidget& w) {
  for (int i = 0; i < 5; ++i) {
    QApplication::processEvents();
    QTest::qWait(20);
  }
  (void)w;
}

}  // namespace

TEST(MainWindowPolish, CameraFramesTheWholeVolumeAfterTheWindowChangesShape) {
  // The faulted horizon is wide and flat; in a tall 3D view a camera fitted for the first
  // (wide) layout cuts its sides off.
  MainWindow w;
  w.setInteractive(false);
  w.setAutosavePath(QString());
  w.resize(1500, 900);
  w.show();
  ASSERT_TRUE(QTest::qWaitForWindowExposed(&w));
  ASSERT_TRUE(w.loadDemo("faulted-horizon"));
  for (const QSize size : {QSize(1000, 900), QSize(1500, 700), QSize(900, 1000)}) {
    w.resize(size);
    settle(w);
    w.sceneView()->renderNow();
    const QRect view = w.sceneView()->rect();
    for (const QPoint& p : projectedCorners(w))
      EXPECT_TRUE(view.contains(p)) << "window " << size.width() << "x" << size.height() << ": volume corner at ("
                                    << p.x() << "," << p.y() << ") outside the " << view.width() << "x"
                                    << view.height() << " view";
  }
}

TEST(MainWindowPolish, ResizingKeepsTheCameraTheUserChose) {
  MainWindow w;
  w.setInteractive(false);
  w.setAutosavePath(QString());
  w.resize(1400, 900);
  w.show();
  ASSERT_TRUE(QTest::qWaitForWindowExposed(&w));
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  settle(w);
  // The user zooms in with the wheel; a later resize must not undo it.
  SceneView* view = w.sceneView();
  const QPoint centre = view->rect().center();
  for (int i = 0; i < 5; ++i) {
    QWheelEvent wheel(centre, view->mapToGlobal(centre), QPoint(), QPoint(0, 120), Qt::NoButton, Qt::NoModifier,
                      Qt::NoScrollPhase, false);
    QApplication::sendEvent(view, &wheel);
  }
  view->renderNow();
  int zoomedOut = 0;
  for (const QPoint& p : projectedCorners(w)) zoomedOut += view->rect().contains(p) ? 0 : 1;
  ASSERT_GE(zoomedOut, 4) << "the wheel did not zoom in";
  w.resize(1300, 900);
  settle(w);
  view->renderNow();
  const auto after = projectedCorners(w);
  // Zoomed in: after the resize the corners are still (mostly) outside the view.
  int outside = 0;
  for (const QPoint& p : after) outside += view->rect().contains(p) ? 0 : 1;
  EXPECT_GE(outside, 4) << "the resize reset the user's zoom";
}

TEST(MainWindowPolish, StatusBarNamesTheTargetAndTheLastAutosave) {
  const fs::path dir = fs::temp_directory_path() / ("surfwrap_polish_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  MainWindow w;
  w.setInteractive(false);
  w.setAutosavePath(QString::fromStdString((dir / "autosave.swproj").string()));
  w.show();
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  auto* volume = w.statusBar()->findChild<QLabel*>("volumeStatus");
  auto* autosave = w.statusBar()->findChild<QLabel*>("autosaveStatus");
  ASSERT_NE(volume, nullptr);
  ASSERT_NE(autosave, nullptr);
  EXPECT_TRUE(volume->text().contains("salt-dome")) << volume->text().toStdString();
  EXPECT_TRUE(volume->text().contains("96 x 81 x 105")) << volume->text().toStdString();
  EXPECT_TRUE(volume->isVisible());
  EXPECT_TRUE(autosave->text().isEmpty()) << "nothing autosaved yet";
  ASSERT_TRUE(w.autosaveNow());
  EXPECT_TRUE(autosave->text().startsWith("Autosaved ")) << autosave->text().toStdString();
  EXPECT_TRUE(autosave->toolTip().contains(w.autosavePath()));

  // A crashed session's copy (w itself is live: its own autosave is never offered).
  ASSERT_TRUE(QFile::copy(w.autosavePath(), QString::fromStdString((dir / "autosave-crashed.swproj").string())));
  MainWindow again;
  again.setInteractive(false);
  again.setAutosavePath(QString::fromStdString((dir / "autosave-again.swproj").string()));
  again.show();
  ASSERT_TRUE(again.restoreAutosave()) << again.lastError().toStdString();
  EXPECT_TRUE(again.autosavePath().endsWith("autosave-crashed.swproj")) << again.autosavePath().toStdString();
  EXPECT_EQ(again.statusBar()->findChild<QLabel*>("autosaveStatus")->text(), "Restored from autosave");
  EXPECT_TRUE(again.statusBar()->findChild<QLabel*>("volumeStatus")->text().contains("96 x 81 x 105"));
  again.setInteractive(false);
  EXPECT_TRUE(again.close() && w.close());  // clean quits: their autosaves and locks go first
  fs::remove_all(dir);
}

TEST(MainWindowPolish, ProcessButtonsNameTheShortcutsOfTheirMenuActions) {
  MainWindow w;
  w.setInteractive(false);
  w.setAutosavePath(QString());
  const QList<QAction*> actions = w.findChildren<QAction*>();
  const std::pair<const char*, const char*> pairs[] = {{"paintButton", "Ctrl+P"}, {"boxButton", "Ctrl+B"},
                                                       {"runButton", "Ctrl+R"},   {"cancelButton", "Esc"},
                                                       {"tightenButton", "Ctrl+T"}};
  for (const auto& [name, key] : pairs) {
    auto* button = w.processPanel()->findChild<QPushButton*>(name);
    ASSERT_NE(button, nullptr) << name;
    EXPECT_TRUE(button->toolTip().contains(key)) << name << " tooltip: " << button->toolTip().toStdString();
    const bool menuHasIt = std::any_of(actions.begin(), actions.end(), [&](QAction* a) {
      return a->shortcut() == QKeySequence(QString(key));
    });
    EXPECT_TRUE(menuHasIt) << "no menu action has " << key;
  }
}

namespace {
// A window without dialogs or autosave, shown.
void quietWindow(MainWindow& w) {
  w.setInteractive(false);
  w.setAutosavePath(QString());
  w.show();
}
// Run, and wait until it has finished.
void runAndWait(MainWindow& w) {
  QSignalSpy done(&w, &MainWindow::runFinished);
  ASSERT_TRUE(w.startRun()) << w.lastError().toStdString();
  ASSERT_TRUE(done.count() == 1 || done.wait(60000));
}
}  // namespace

TEST(MainWindowPolish, ProgressBarSaysWhatToDoAndNeverShowsStaleSteps) {
  MainWindow w;
  quietWindow(w);
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  auto* progress = w.processPanel()->findChild<QProgressBar*>("progress");
  ASSERT_NE(progress, nullptr);
  EXPECT_TRUE(progress->format().contains("Ctrl+R")) << progress->format().toStdString();
  ASSERT_NO_FATAL_FAILURE(runAndWait(w));
  EXPECT_TRUE(progress->format().endsWith("steps cached")) << progress->format().toStdString();
  // A new basis throws the steps away: the bar must not keep claiming them.
  ASSERT_TRUE(w.basisFromBox());
  EXPECT_EQ(w.session(), nullptr);
  EXPECT_FALSE(progress->format().contains("cached")) << progress->format().toStdString();
  EXPECT_EQ(progress->value(), 0);
}

// Memory running out in the middle of a run: the steps computed before it stay on the Wrapping
// Steps slider and can be shown, and one message says what happened.
TEST(MainWindowPolish, RunOutOfMemoryKeepsTheStepsAndSaysSo) {
  MainWindow w;
  quietWindow(w);
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  detail::failCacheAllocationForTesting(5);  // the session's and the run's basis, then a block per step
  runAndWait(w);
  detail::failCacheAllocationForTesting(-1);
  ASSERT_FALSE(HasFatalFailure());
  ASSERT_NE(w.session(), nullptr) << w.lastError().toStdString();
  EXPECT_TRUE(w.session()->lastRun().outOfMemory);
  const int steps = int(w.session()->stepCount());
  EXPECT_GE(steps, 3);
  EXPECT_LE(steps, 6);
  EXPECT_TRUE(w.lastError().contains("Memory ran out in step")) << w.lastError().toStdString();
  EXPECT_TRUE(w.lastError().contains(QString("The %1 steps computed before it are kept").arg(steps - 1)))
      << w.lastError().toStdString();
  auto* slider = w.processPanel()->findChild<QSlider*>("stepsSlider");
  ASSERT_NE(slider, nullptr);
  EXPECT_EQ(slider->maximum(), steps - 1);
  slider->setValue(1);
  EXPECT_EQ(slider->value(), 1);
}

// Tighten Mesh running out of memory: one message, and the slider ends where the session does
// (at the step it started from), so scrubbing and the next Tighten work.
TEST(MainWindowPolish, TightenOutOfMemorySaysSoAndTheSliderFollowsTheSession) {
  MainWindow w;
  quietWindow(w);
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  ASSERT_NO_FATAL_FAILURE(runAndWait(w));
  auto* slider = w.processPanel()->findChild<QSlider*>("stepsSlider");
  ASSERT_NE(slider, nullptr);
  ASSERT_GT(slider->maximum(), 12);
  slider->setValue(10);
  detail::failCacheAllocationForTesting(0);
  EXPECT_FALSE(w.tighten());
  detail::failCacheAllocationForTesting(-1);
  EXPECT_TRUE(w.lastError().contains("out of memory")) << w.lastError().toStdString();
  EXPECT_EQ(w.session()->stepCount(), 11u);
  EXPECT_EQ(slider->maximum(), 10);
  EXPECT_EQ(slider->value(), 10);
  slider->setValue(3);
  EXPECT_EQ(slider->value(), 3);
  slider->setValue(10);
  EXPECT_TRUE(w.tighten());
  EXPECT_EQ(slider->maximum(), 11);
}

// Prevent Intersections stalling a contracting basis is named in the run's status message.
TEST(MainWindowPolish, GuardStallIsWarnedInTheStatusBar) {
  const test::ContractingTorus t;
  const std::string dir = std::string(SURFWRAP_BINARY_DIR) + "/test-output";
  std::filesystem::create_directories(dir);
  const std::string volumePath = dir + "/stall_torus_" + std::to_string(::getpid()) + ".nii.gz";
  writeVolume(volumePath, t.volume);
  MainWindow w;
  quietWindow(w);
  ASSERT_TRUE(w.openVolume(QString::fromStdString(volumePath))) << w.lastError().toStdString();
  w.setBasis(t.basis, 0, "contracting torus");
  w.processPanel()->setTargetRanges(TargetRange{128, 255}, std::nullopt);
  DeformParams p;
  p.preventIntersections = true;
  p.maxSteps = 20;
  w.processPanel()->setParams(p);
  ASSERT_NO_FATAL_FAILURE(runAndWait(w));
  ASSERT_NE(w.session(), nullptr) << w.lastError().toStdString();
  const std::size_t at = w.session()->lastRun().guardStalledAt;
  ASSERT_GT(at, 0u);
  const QString msg = w.statusBar()->currentMessage();
  EXPECT_TRUE(msg.contains(QString("from step %1 on, Prevent Intersections sent back over half the vertices").arg(at)))
      << msg.toStdString();
  // The thesis radius stalled it: the message names the option that lets it go on.
  EXPECT_TRUE(msg.contains("Local Guard Radius, which lets a contracting mesh go on")) << msg.toStdString();
  std::filesystem::remove(volumePath);
}

// With Local Guard Radius a mesh can still stall (here a slab whose two faces are closer than
// its vertex spacing, next to a box that goes on moving): the warning stays, the hint to switch
// the option on does not.
TEST(MainWindowPolish, GuardStallWithTheLocalRadiusGivesNoLocalRadiusHint) {
  Volume v(Dims{40, 40, 24}, VoxelType::UInt8);
  for (std::int64_t k = 0; k < 24; ++k)
    for (std::int64_t j = 0; j < 40; ++j)
      for (std::int64_t i = 0; i < 40; ++i) v.setValue(i, j, k, i < 3 && j < 3 && k < 3 ? 200.0 : 30.0);
  const std::string dir = std::string(SURFWRAP_BINARY_DIR) + "/test-output";
  std::filesystem::create_directories(dir);
  const std::string volumePath = dir + "/stall_slab_" + std::to_string(::getpid()) + ".nii.gz";
  writeVolume(volumePath, v);
  // The slab: top and bottom 0.6 voxels apart, vertices 2 voxels apart (one cell across the
  // thickness), 450 of the 562 vertices. Had all of them stalled, the run would have ended as
  // converged (nothing moved).
  TriMesh basis = makeBoxMesh(glm::vec3(6, 6, 5.7f), glm::vec3(34, 34, 6.3f), 2.0f);
  const TriMesh box = makeBoxMesh(glm::vec3(10, 10, 10), glm::vec3(30, 30, 20), 4.0f);
  const auto offset = std::uint32_t(basis.positions.size());
  basis.positions.insert(basis.positions.end(), box.positions.begin(), box.positions.end());
  for (glm::uvec3 t : box.triangles) basis.triangles.push_back(t + glm::uvec3(offset));
  MainWindow w;
  quietWindow(w);
  ASSERT_TRUE(w.openVolume(QString::fromStdString(volumePath))) << w.lastError().toStdString();
  w.setBasis(basis, 0, "thin slab and a box");
  w.processPanel()->setTargetRanges(TargetRange{128, 255}, std::nullopt);
  DeformParams p;
  p.preventIntersections = true;
  p.localGuardRadius = true;
  p.maxSteps = 12;
  w.processPanel()->setParams(p);
  ASSERT_NO_FATAL_FAILURE(runAndWait(w));
  ASSERT_NE(w.session(), nullptr) << w.lastError().toStdString();
  ASSERT_TRUE(w.session()->params().localGuardRadius);
  const std::size_t at = w.session()->lastRun().guardStalledAt;
  ASSERT_GT(at, 0u);
  const QString msg = w.statusBar()->currentMessage();
  EXPECT_TRUE(msg.contains(QString("from step %1 on, Prevent Intersections sent back over half the vertices").arg(at)))
      << msg.toStdString();
  EXPECT_FALSE(msg.contains("Local Guard Radius")) << msg.toStdString();
  std::filesystem::remove(volumePath);
}

TEST(MainWindowPolish, ShortcutHelpListsEveryMenuShortcut) {
  MainWindow w;
  w.setInteractive(false);
  w.setAutosavePath(QString());
  const QString help = w.shortcutHelpText();
  int checked = 0;
  for (QAction* a : w.findChildren<QAction*>()) {
    if (a->shortcut().isEmpty()) continue;
    const QString key = a->shortcut().toString(QKeySequence::NativeText).toHtmlEscaped();
    EXPECT_TRUE(help.contains("<b>" + key + "</b>")) << "F1 help misses " << key.toStdString() << " ("
                                                   << a->text().toStdString() << ")";
    EXPECT_TRUE(help.contains(QString(a->text()).remove('&').toHtmlEscaped())) << a->text().toStdString();
    ++checked;
  }
  EXPECT_GE(checked, 20) << "the menus lost their shortcuts";
}

TEST(MainWindowPolish, MeshOpacityAndSpecularAreDisplayOptionsOfTheSelectedMesh) {
  MainWindow w;
  w.setInteractive(false);
  w.setAutosavePath(QString());
  w.show();
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  const auto items = w.dataList()->findItems("Bounding Mesh", Qt::MatchExactly | Qt::MatchRecursive);
  ASSERT_EQ(items.size(), 1);
  w.dataList()->setCurrentItem(items.first());
  auto* opacity = w.findChild<QDoubleSpinBox*>("meshOpacity");
  auto* specular = w.findChild<QDoubleSpinBox*>("meshSpecular");
  ASSERT_NE(opacity, nullptr);
  ASSERT_NE(specular, nullptr);
  const int id = w.basisMeshViewId();
  EXPECT_DOUBLE_EQ(opacity->value(), 1.0);
  EXPECT_NEAR(specular->value(), w.sceneView()->meshSpecular(id), 1e-9);
  opacity->setValue(0.4);
  specular->setValue(0.8);
  EXPECT_NEAR(w.sceneView()->meshOpacity(id), 0.4, 1e-9);
  EXPECT_NEAR(w.sceneView()->meshSpecular(id), 0.8, 1e-9);
  // Another selection and back: the page shows this mesh's own values.
  const auto vol = w.dataList()->findItems("Demo: salt-dome", Qt::MatchExactly | Qt::MatchRecursive);
  ASSERT_EQ(vol.size(), 1);
  w.dataList()->setCurrentItem(vol.first());
  w.dataList()->setCurrentItem(items.first());
  EXPECT_NEAR(opacity->value(), 0.4, 1e-9);
  EXPECT_NEAR(specular->value(), 0.8, 1e-9);
}

TEST(MainWindowPolish, OpeningAVolumeSaysWhatToDoNext) {
  const fs::path dir = fs::temp_directory_path() / ("surfwrap_polish_open_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "ball.nii").string();
  writeVolume(path, makeSynthetic("sphere").volume);
  MainWindow w;
  w.setInteractive(false);
  w.setAutosavePath(QString());
  w.show();
  ASSERT_TRUE(w.openVolume(QString::fromStdString(path))) << w.lastError().toStdString();
  const QString msg = w.statusBar()->currentMessage();
  EXPECT_TRUE(msg.contains("ball.nii")) << msg.toStdString();
  EXPECT_TRUE(msg.contains("Target Voxel Range") && msg.contains("Ctrl+P") && msg.contains("Ctrl+B"))
      << msg.toStdString();
  EXPECT_FALSE(msg.startsWith("Open a volume")) << "the start-up hint is stale once a volume is open";
  fs::remove_all(dir);
}

TEST(MainWindowPolish, RunRefusesATargetRangeThatSelectsNothing) {
  const fs::path dir = fs::temp_directory_path() / ("surfwrap_polish_range_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "ball.nii").string();
  const SynthVolume ball = makeSynthetic("sphere");
  writeVolume(path, ball.volume);
  MainWindow w;
  w.setInteractive(false);
  w.setAutosavePath(QString());
  w.show();
  ASSERT_TRUE(w.openVolume(QString::fromStdString(path)));
  ASSERT_TRUE(w.basisFromBox());
  // Far above every voxel value: the mesh would only collapse.
  w.processPanel()->setTargetRanges(TargetRange{1e6, 2e6}, std::nullopt);
  EXPECT_FALSE(w.startRun());
  EXPECT_FALSE(w.isRunning());
  EXPECT_TRUE(w.lastError().contains("selects no voxel")) << w.lastError().toStdString();
  // The suggested range of the data set selects the ball: Run starts.
  w.processPanel()->setTargetRanges(ball.range, ball.range2);
  QSignalSpy done(&w, &MainWindow::runFinished);
  ASSERT_TRUE(w.startRun()) << w.lastError().toStdString();
  ASSERT_TRUE(done.count() == 1 || done.wait(60000));
  fs::remove_all(dir);
}

TEST(MainWindowPolish, RunAndTheStepsSliderStayInViewOnASmallScreen) {
  // 1280 x 720 (a laptop): the parameters scroll, Run / progress / plot / slider / Tighten
  // stay pinned and fully visible, so the result can be scrubbed without scrolling.
  MainWindow w;
  w.setInteractive(false);
  w.setAutosavePath(QString());
  w.resize(1280, 720);
  w.show();
  ASSERT_TRUE(QTest::qWaitForWindowExposed(&w));
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  QSignalSpy done(&w, &MainWindow::runFinished);
  ASSERT_TRUE(w.startRun());
  ASSERT_TRUE(done.count() == 1 || done.wait(60000));
  settle(w);
  for (const char* name : {"runButton", "cancelButton", "progress", "stepPlot", "stepsSlider", "stepsSpin", "tightenButton"}) {
    auto* widget = w.processPanel()->findChild<QWidget*>(name);
    ASSERT_NE(widget, nullptr) << name;
    const QRegion seen = widget->visibleRegion();
    EXPECT_EQ(seen.boundingRect().size(), widget->size())
        << name << " is clipped: " << seen.boundingRect().width() << "x" << seen.boundingRect().height() << " of "
        << widget->width() << "x" << widget->height() << " visible";
  }
  // The parameters are still reachable: they scroll.
  auto* scroll = w.processPanel()->findChild<QScrollArea*>("parameterScroll");
  ASSERT_NE(scroll, nullptr);
  EXPECT_TRUE(scroll->isVisible());
}

TEST(MainWindowPolish, DecliningTheRestoreKeepsTheWorkAside) {
  const fs::path dir = fs::temp_directory_path() / ("surfwrap_polish_decline_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const QString autosave = QString::fromStdString((dir / "autosave.swproj").string());
  {
    MainWindow w;
    w.setInteractive(false);
    w.setAutosavePath(autosave);
    w.show();
    ASSERT_TRUE(w.loadDemo("salt-dome"));
    ASSERT_TRUE(w.autosaveNow());
  }  // no closeEvent: as after a crash
  const ProjectFile before = loadProject(autosave.toStdString());
  MainWindow again;  // interactive: the question is asked
  again.setAutosavePath(autosave);
  again.show();
  ASSERT_TRUE(again.hasRecoverableWork());
  bool answered = false;
  guitest::answerNextMessageBox(&again, [&](QMessageBox* box) {
    EXPECT_TRUE(box->text().contains("salt-dome demo")) << box->text().toStdString();
    box->button(QMessageBox::No)->click();
    answered = true;
  });
  again.offerRecovery();
  ASSERT_TRUE(answered) << "no restore question was shown";
  EXPECT_FALSE(again.hasRecoverableWork()) << "declined: not offered again";
  ASSERT_TRUE(QFileInfo::exists(again.declinedAutosavePath())) << "declined work is kept, not deleted";
  const ProjectFile kept = loadProject(again.declinedAutosavePath().toStdString());
  EXPECT_EQ(kept.paintedCells, before.paintedCells);
  EXPECT_EQ(kept.volumePaths, before.volumePaths);
  EXPECT_EQ(again.paintedCellCount(), 0u) << "nothing was restored";
  fs::remove_all(dir);
}

TEST(MainWindowPolish, DeleteRemovesAnImportedMeshButNotTheProcessData) {
  const fs::path dir = fs::temp_directory_path() / ("surfwrap_polish_remove_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  MainWindow w;
  w.setInteractive(false);
  w.setAutosavePath(QString());
  w.show();
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  // A mesh file to import: the demo's basis, exported.
  const QString meshPath = QString::fromStdString((dir / "rough.ply").string());
  ASSERT_TRUE(w.exportMesh(meshPath));
  ASSERT_TRUE(w.importMesh(meshPath));
  ASSERT_NE(w.importedMeshViewId(meshPath), 0);
  const auto items = w.dataList()->findItems("rough.ply", Qt::MatchExactly | Qt::MatchRecursive);
  ASSERT_EQ(items.size(), 1);
  w.dataList()->setCurrentItem(items.first());
  // The Edit menu's action, by its shortcut, as the Delete key triggers it.
  QAction* remove = nullptr;
  for (QAction* a : w.findChildren<QAction*>())
    if (a->shortcut() == QKeySequence(QKeySequence::Delete)) remove = a;
  ASSERT_NE(remove, nullptr) << "no action on the Delete key";
  remove->trigger();
  EXPECT_EQ(w.importedMeshViewId(meshPath), 0);
  EXPECT_TRUE(w.dataList()->findItems("rough.ply", Qt::MatchExactly | Qt::MatchRecursive).isEmpty());
  EXPECT_TRUE(fs::exists(meshPath.toStdString())) << "the file itself stays";
  EXPECT_TRUE(w.isDirty());
  // The bounding mesh belongs to the process: refused, nothing removed.
  const auto basis = w.dataList()->findItems("Bounding Mesh", Qt::MatchExactly | Qt::MatchRecursive);
  ASSERT_EQ(basis.size(), 1);
  w.dataList()->setCurrentItem(basis.first());
  EXPECT_FALSE(w.removeSelectedItem());
  EXPECT_NE(w.basisMeshViewId(), 0);
  EXPECT_TRUE(w.lastError().contains("belongs to the process")) << w.lastError().toStdString();
  fs::remove_all(dir);
}

TEST(MainWindowPolish, AcceptingTheRestoreBringsThePaintBackAndSaysHowToContinue) {
  const fs::path dir = fs::temp_directory_path() / ("surfwrap_polish_accept_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const QString autosave = QString::fromStdString((dir / "autosave.swproj").string());
  std::size_t painted = 0;
  {
    MainWindow w;
    w.setInteractive(false);
    w.setAutosavePath(autosave);
    w.show();
    ASSERT_TRUE(w.loadDemo("salt-dome"));
    painted = w.paintedCellCount();
    ASSERT_TRUE(w.autosaveNow());
  }
  MainWindow again;  // interactive: the question is asked
  again.setAutosavePath(autosave);
  again.show();
  bool answered = false;
  guitest::answerNextMessageBox(&again, [&](QMessageBox* box) {
    EXPECT_TRUE(box->text().contains(QString("%1 painted cells").arg(painted))) << box->text().toStdString();
    box->button(QMessageBox::Yes)->click();
    answered = true;
  });
  again.offerRecovery();
  ASSERT_TRUE(answered) << "no restore question was shown";
  EXPECT_EQ(again.paintedCellCount(), painted);
  EXPECT_NE(again.basisMeshViewId(), 0);
  EXPECT_TRUE(again.isDirty());
  const QString msg = again.statusBar()->currentMessage();
  EXPECT_TRUE(msg.startsWith("Restored the work autosaved at") && msg.contains("Ctrl+P")) << msg.toStdString();
  again.setInteractive(false);  // no save question on the way out
  again.close();
  EXPECT_FALSE(QFileInfo::exists(autosave)) << "a clean quit removes the autosave";
  fs::remove_all(dir);
}

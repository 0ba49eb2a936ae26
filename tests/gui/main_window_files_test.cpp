// Main window file handling and display options a user reaches with the mouse: drag and
// drop, recent files, remembered parameters, Cancel, Show Intersections, exports.
#include <filesystem>

#include <QApplication>
#include <QCheckBox>
#include <QMimeData>
#include <QSettings>
#include <QSignalSpy>
#include <QTest>
#include <QTreeWidget>
#include <QUrl>

#include <gtest/gtest.h>
#include <unistd.h>

#include "temp_dirs.h"
#include "main_window.h"
#include "mesh_tools.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/io/mesh_io.h"
#include "surfwrap/io/volume_io.h"

using namespace surfwrap;
using namespace surfwrap::gui;
namespace fs = std::filesystem;

namespace {
fs::path tempDir(const char* name) { return testdirs::fresh("surfwrap_guifiles_", name); }
QTreeWidgetItem* findItem(QTreeWidget* list, const QString& text) {
  auto found = list->findItems(text, Qt::MatchExactly | Qt::MatchRecursive);
  return found.isEmpty() ? nullptr : found.first();
}
}  // namespace

TEST(MainWindowFiles, DropAVolumeOpensItAndRemembersIt) {
  const fs::path dir = tempDir("drop");
  const fs::path file = dir / "sphere.nii.gz";
  writeVolume(file.string(), makeSynthetic("sphere").volume);
  // Real drag and drop needs a platform drag session; call the window's handlers directly.
  struct DropWindow : MainWindow {
    using MainWindow::dragEnterEvent;
    using MainWindow::dropEvent;
  } w;
  w.setInteractive(false);
  w.show();
  ASSERT_TRUE(QTest::qWaitForWindowExposed(&w));
  auto* mime = new QMimeData;
  mime->setUrls({QUrl::fromLocalFile(QString::fromStdString(file.string()))});
  QDragEnterEvent enter(QPoint(200, 200), Qt::CopyAction, mime, Qt::LeftButton, Qt::NoModifier);
  enter.setAccepted(false);
  w.dragEnterEvent(&enter);
  EXPECT_TRUE(enter.isAccepted()) << "files may be dropped on the window";
  QDropEvent drop(QPointF(200, 200), Qt::CopyAction, mime, Qt::LeftButton, Qt::NoModifier);
  w.dropEvent(&drop);
  ASSERT_NE(w.targetVolume(), nullptr) << w.lastError().toStdString();
  EXPECT_EQ(w.targetVolume()->nx(), 64);
  EXPECT_NE(findItem(w.dataList(), "sphere.nii.gz"), nullptr);
  const QStringList recent = QSettings().value("files/recent").toStringList();
  ASSERT_FALSE(recent.isEmpty());
  EXPECT_EQ(recent.first(), QString::fromStdString(file.string()));
  delete mime;
}

TEST(MainWindowFiles, OpeningACorruptVolumeSaysWhyAndKeepsTheDemo) {
  const fs::path dir = tempDir("corrupt");
  const fs::path file = dir / "broken.nii.gz";
  {
    std::FILE* f = std::fopen(file.string().c_str(), "wb");
    std::fputs("not a volume at all", f);
    std::fclose(f);
  }
  MainWindow w;
  w.setInteractive(false);
  w.show();
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  const std::int64_t nx = w.targetVolume()->nx();
  EXPECT_FALSE(w.openVolume(QString::fromStdString(file.string())));
  EXPECT_TRUE(w.lastError().contains("broken.nii.gz"));
  ASSERT_NE(w.targetVolume(), nullptr);
  EXPECT_EQ(w.targetVolume()->nx(), nx);
  EXPECT_NE(w.basisMeshViewId(), 0) << "the demo basis survives";
}

TEST(MainWindowFiles, ParametersAreRememberedAcrossSessions) {
  {
    MainWindow w;
    w.setInteractive(false);
    DeformParams p = w.processPanel()->params();
    p.elasticity = 0.8;
    p.snapUp = SnapMode::Peak;
    w.processPanel()->setParams(p);
    w.close();  // closeEvent saves the settings
  }
  MainWindow again;
  EXPECT_DOUBLE_EQ(again.processPanel()->params().elasticity, 0.8);
  EXPECT_EQ(again.processPanel()->params().snapUp, SnapMode::Peak);
  // Leave the thesis defaults for the other tests.
  again.processPanel()->setParams(DeformParams{});
  again.setInteractive(false);
  again.close();
}

TEST(MainWindowFiles, CancelStopsTheRunAndKeepsTheUiUsable) {
  MainWindow w;
  w.setInteractive(false);
  w.show();
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  ASSERT_TRUE(w.basisFromBox());  // a box takes many steps: time to cancel
  QSignalSpy done(&w, &MainWindow::runFinished);
  ASSERT_TRUE(w.startRun());
  EXPECT_FALSE(w.processPanel()->findChild<QWidget*>("runButton")->isEnabled());
  EXPECT_TRUE(w.processPanel()->findChild<QWidget*>("cancelButton")->isEnabled());
  const std::int64_t nx = w.targetVolume()->nx();
  EXPECT_FALSE(w.loadDemo("mr-phantom")) << "no new data while the run uses the target";
  EXPECT_EQ(w.targetVolume()->nx(), nx);
  w.cancelRun();
  ASSERT_TRUE(done.count() == 1 || done.wait(60000));
  EXPECT_FALSE(w.isRunning());
  EXPECT_FALSE(done.at(0).at(0).toBool()) << "reported as cancelled";
  EXPECT_TRUE(w.processPanel()->findChild<QWidget*>("runButton")->isEnabled());
  EXPECT_FALSE(w.processPanel()->findChild<QWidget*>("cancelButton")->isEnabled());
}

TEST(MainWindowFiles, ShowIntersectionsHighlightsASelfIntersectingMesh) {
  const fs::path dir = tempDir("intersect");
  MainWindow w;
  w.setInteractive(false);
  w.show();
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  // Two interpenetrating boxes in one mesh.
  TriMesh m = makeBoxMesh({10, 10, 10}, {40, 40, 40}, 3.0f);
  const TriMesh b = makeBoxMesh({25, 25, 25}, {55, 55, 55}, 3.0f);
  const auto offset = std::uint32_t(m.positions.size());
  m.positions.insert(m.positions.end(), b.positions.begin(), b.positions.end());
  for (auto t : b.triangles) m.triangles.push_back(t + glm::uvec3(offset));
  const QString path = QString::fromStdString((dir / "crossing.ply").string());
  writeMesh(path.toStdString(), m, w.targetVolume()->indexToWorld());
  ASSERT_TRUE(w.importMesh(path)) << w.lastError().toStdString();
  const int id = w.importedMeshViewId(path);
  ASSERT_NE(id, 0);
  EXPECT_EQ(w.sceneView()->highlightedTrianglesForTest(id), 0u);
  w.dataList()->setCurrentItem(findItem(w.dataList(), "crossing.ply"));
  auto* box = w.findChild<QCheckBox*>("showIntersections");
  ASSERT_NE(box, nullptr);
  box->click();
  EXPECT_GT(w.sceneView()->highlightedTrianglesForTest(id), 0u);
  box->click();
  EXPECT_EQ(w.sceneView()->highlightedTrianglesForTest(id), 0u);
}

TEST(MainWindowFiles, ExportsAfterRun) {
  const fs::path dir = tempDir("export");
  MainWindow w;
  w.setInteractive(false);
  w.show();
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  QSignalSpy done(&w, &MainWindow::runFinished);
  ASSERT_TRUE(w.startRun());
  ASSERT_TRUE(done.wait(60000));
  const QString mesh = QString::fromStdString((dir / "salt.ply").string());
  const QString labels = QString::fromStdString((dir / "salt_labels.nii.gz").string());
  ASSERT_TRUE(w.exportMesh(mesh)) << w.lastError().toStdString();
  ASSERT_TRUE(w.exportLabels(labels)) << w.lastError().toStdString();
  const TriMesh back = readMesh(mesh.toStdString(), w.targetVolume()->indexToWorld());
  EXPECT_EQ(back.vertexCount(), w.session()->basis().vertexCount());
  const Volume lab = readVolume(labels.toStdString());
  EXPECT_EQ(lab.dims(), w.targetVolume()->dims());
  // The wrapped salt is a sizeable part of the volume, not empty and not everything.
  const double share = double(countTargets(lab)) / double(lab.voxelCount());
  EXPECT_GT(share, 0.05);
  EXPECT_LT(share, 0.8);
  EXPECT_FALSE(w.exportLabels("/nonexistent-dir/labels.nii.gz"));
  EXPECT_FALSE(w.lastError().isEmpty());
}

#if __has_include("painter/mesh_painter_window.h")
#include "painter/mesh_painter_window.h"
#include "surfwrap/io/project_io.h"
#include "surfwrap/painter/basis_mesh.h"
#include "surfwrap/painter/painter_model.h"

TEST(MainWindowFiles, PaintButtonOpensThePainterAndDoneSetsTheBasisAndPaint) {
  const fs::path dir = tempDir("paint");
  MainWindow w;
  w.setInteractive(false);
  w.show();
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  const std::size_t demoCells = w.paintedCellCount();
  ASSERT_GT(demoCells, 0u);
  emit w.processPanel()->paintRequested();
  auto* painter = w.findChild<MeshPainterWindow*>("meshPainter");
  ASSERT_NE(painter, nullptr) << w.lastError().toStdString();
  EXPECT_EQ(std::size_t(painter->model().paintedCellCount()), demoCells) << "the painter continues the current paint";

  // The user paints a 3x3x3-cell block and clicks Done.
  const Volume& t = *w.targetVolume();
  painter::CellGrid cells = painter::CellGrid::forVolume(t.dims(), 4);
  for (int c = 5; c < 8; ++c)
    for (int b = 5; b < 8; ++b)
      for (int a = 5; a < 8; ++a) cells.set(a, b, c, true);
  painter->model().setCells(cells);
  const TriMesh basis = painter::buildBasisMesh(cells, 4, nullptr, t.dims());
  emit painter->basisMeshReady(basis, 4);
  EXPECT_EQ(w.paintedCellCount(), 27u);
  EXPECT_NE(w.basisMeshViewId(), 0);
  EXPECT_TRUE(w.processPanel()->findChild<QWidget*>("runButton")->isEnabled());

  const QString path = QString::fromStdString((dir / "paint.swproj").string());
  ASSERT_TRUE(w.saveProjectTo(path));
  const ProjectFile p = loadProject(path.toStdString());
  EXPECT_EQ(p.cellSize, 4);
  ASSERT_EQ(p.paintedCells.size(), 27u);
  EXPECT_EQ(p.basis.vertexCount(), basis.vertexCount());
  painter->close();
}
#endif

#include "surfwrap/core/zgrid.h"
#include "surfwrap/deform/params.h"
#include "surfwrap/io/zgrid_io.h"

TEST(MainWindowFiles, DrapingDemoExportsAZGridOfTheHorizon) {
  const fs::path dir = tempDir("zgrid");
  MainWindow w;
  w.setInteractive(false);
  w.show();
  ASSERT_TRUE(w.loadDemo("faulted-horizon"));
  EXPECT_EQ(w.processPanel()->mode(), ProcessMode::Draping);
  ASSERT_TRUE(w.basisFromBox());  // the flat initial surface at the volume top
  DeformParams params = w.processPanel()->params();
  params.snapDown = SnapMode::Trough;  // as `surfwrap drape --snap-down trough`
  w.processPanel()->setParams(params);
  QSignalSpy done(&w, &MainWindow::runFinished);
  ASSERT_TRUE(w.startRun());
  ASSERT_TRUE(done.wait(60000));
  ASSERT_TRUE(done.at(0).at(0).toBool()) << w.lastError().toStdString();
  const QString path = QString::fromStdString((dir / "horizon.xyz").string());
  ASSERT_TRUE(w.exportZGrid(path)) << w.lastError().toStdString();
  const Volume& t = *w.targetVolume();
  const ZGrid z = readZGrid(path.toStdString(), t);
  EXPECT_GT(double(z.definedCount()), 0.95 * double(t.nx() * t.ny()));
  // What the user checks: the exported horizon against the synthetic truth, column by
  // column (as tests/drape measures the CLI). A sheet stopped above the trough, on the
  // volume bottom or at the start fails this.
  const ZGrid truth(t.nx(), t.ny(), makeSynthetic("faulted-horizon").horizonK);
  const ZGridComparison c = compareZGrids(z, truth);
  EXPECT_GE(c.compared, std::size_t(0.95 * double(t.nx() * t.ny())));
  EXPECT_GE(c.shareWithin(1.0), 0.90);
  w.processPanel()->setMode(ProcessMode::Wrapping, true);
}

TEST(MainWindowFiles, VolumeBoxBasisWrapsTheDemoWithoutFolding) {
  MainWindow w;
  w.setInteractive(false);
  w.show();
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  ASSERT_FALSE(w.processPanel()->params().foldGuard());
  ASSERT_TRUE(w.basisFromBox());
  // The box is far from the salt: the panel switches the fold guard on, else its edges fold.
  EXPECT_TRUE(w.processPanel()->params().foldGuard());
  EXPECT_TRUE(w.processPanel()->findChild<QCheckBox*>("preventFolding")->isChecked());
  QSignalSpy done(&w, &MainWindow::runFinished);
  ASSERT_TRUE(w.startRun());
  ASSERT_TRUE(done.count() == 1 || done.wait(240000));
  ASSERT_TRUE(done.at(0).at(0).toBool()) << w.lastError().toStdString();
  ASSERT_NE(w.session(), nullptr);
  const TriMesh last = w.session()->meshAt(w.session()->stepCount() - 1);
  EXPECT_TRUE(findSelfIntersections(last).empty());
  // Leave the thesis defaults for the other tests.
  w.processPanel()->setParams(DeformParams{});
}

// Issue 8: killing the application mid-painting and restarting offers the work back.
TEST(MainWindowFiles, AutosaveKeepsPaintFromAnOpenPainterAndRestoresIt) {
  const fs::path dir = tempDir("autosave");
  const QString autosave = QString::fromStdString((dir / "autosave.swproj").string());
  std::int64_t painted = 0;
  {
    MainWindow w;
    w.setInteractive(false);
    w.setAutosavePath(autosave);
    w.show();
    ASSERT_TRUE(w.loadDemo("salt-dome"));
    // Open the Mesh Painter and paint one dab, as a user would, then "crash": the window
    // is destroyed without closeEvent, so nothing removes the autosave.
    emit w.processPanel()->paintRequested();
    auto* painter = w.findChild<MeshPainterWindow*>("meshPainter");
    ASSERT_NE(painter, nullptr);
    painter::PainterModel& m = painter->model();
    m.setCellSize(4);
    m.setCells(painter::CellGrid::forVolume(w.targetVolume()->dims(), 4));
    m.setCurrentSlice(painter::Orientation::Time, 40);
    m.setRange(painter::Orientation::Time, 32, 47);
    m.beginStroke(painter::Tool::Brush);
    m.dab(painter::Orientation::Time, 48.0, 40.0, 10.0);
    m.endStroke();
    painted = m.paintedCellCount();
    ASSERT_GT(painted, 0);
    ASSERT_TRUE(w.autosaveNow());
    EXPECT_TRUE(QFileInfo::exists(autosave));
  }
  MainWindow again;
  again.setInteractive(false);
  again.setAutosavePath(autosave);
  again.show();
  ASSERT_TRUE(again.hasRecoverableWork());
  ASSERT_TRUE(again.restoreAutosave()) << again.lastError().toStdString();
  EXPECT_EQ(std::int64_t(again.paintedCellCount()), painted);
  EXPECT_NE(again.basisMeshViewId(), 0) << "the basis is rebuilt from the recovered paint";
  EXPECT_TRUE(again.isDirty()) << "restored work is unsaved work";
  // A clean quit removes the autosave: the next start has nothing to recover.
  again.close();
  EXPECT_FALSE(QFileInfo::exists(autosave));
}

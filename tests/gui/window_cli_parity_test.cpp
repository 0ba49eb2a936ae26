// The window does what `surfwrap` does (audit 3, 4, 9, 12, 13 and the TSurf ZPOSITIVE
// block): the draping convention (normals face the drape direction, Snap Down for a
// downward drape), a mesh Initial Surface resampled to one vertex per column, mesh files in
// the target's vertical convention, the painter's Display Volume menu, W/S in the 3D view
// kept in step with the Wireframe checkbox, and the real binary's --screenshot.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <QCheckBox>
#include <QComboBox>
#include <QImage>
#include <QProcess>
#include <QSignalSpy>
#include <QTest>
#include <QTreeWidget>

#include <gtest/gtest.h>
#include <unistd.h>

#include "temp_dirs.h"
#include "main_window.h"
#include "mesh_tools.h"
#include "process_panel.h"
#include "project_params.h"
#include "scene_view.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/core/zgrid.h"
#include "surfwrap/deform/wrap_session.h"
#include "surfwrap/io/mesh_io.h"
#include "surfwrap/io/volume_io.h"
#include "surfwrap/io/zgrid_io.h"
#include "surfwrap/painter/zgrid_mesh.h"
#if __has_include("painter/mesh_painter_window.h")
#include "painter/mesh_painter_window.h"
#define SURFWRAP_PARITY_HAVE_PAINTER 1
#else
#define SURFWRAP_PARITY_HAVE_PAINTER 0
#endif

using namespace surfwrap;
using namespace surfwrap::gui;
namespace fs = std::filesystem;

namespace {
fs::path tempDir(const char* name) { return testdirs::fresh("surfwrap_parity_", name); }

bool runAndWait(MainWindow& w) {
  QSignalSpy done(&w, &MainWindow::runFinished);
  if (!w.startRun()) return false;
  if (done.count() == 0 && !done.wait(60000)) return false;
  return done.at(0).at(0).toBool();
}

// Share of columns of the last step within `tol` samples of the synth truth.
double shareWithinTruth(const MainWindow& w, double tol) {
  const Volume& t = *w.targetVolume();
  const SynthVolume s = makeSynthetic("faulted-horizon");
  const ZGrid truth(t.nx(), t.ny(), s.horizonK);
  const TriMesh last = w.session()->meshAt(w.session()->stepCount() - 1);
  return compareZGrids(meshToZGrid(last, t.nx(), t.ny()), truth).shareWithin(tol);
}

// A 2-triangle plane over every column at index depth k, normals up (toward smaller k)
// when `up`, so a test can see the window re-wind it.
TriMesh coarsePlane(const Volume& t, float k, bool up) {
  TriMesh m;
  const float x = float(t.nx() - 1), y = float(t.ny() - 1);
  m.positions = {{0, 0, k}, {x, 0, k}, {x, y, k}, {0, y, k}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  if (meshFacing(m) != (up ? -1 : 1)) flipWinding(m);
  return m;
}

void restoreDefaults(MainWindow& w) {
  w.processPanel()->setMode(ProcessMode::Wrapping, true);
}
}  // namespace

// Audit 3 + 12: the demo drape with Snap Down = Trough, as `surfwrap drape --snap-down
// trough` does it. Before the window followed the CLI the basis normals pointed up, so
// Snap Down never applied and the sheet stopped on the upper edge of the trough.
TEST(WindowCliParity, DemoDrapeWithSnapDownTroughLandsOnTheSynthHorizon) {
  MainWindow w;
  w.setInteractive(false);
  w.show();
  ASSERT_TRUE(w.loadDemo("faulted-horizon"));
  ASSERT_TRUE(w.basisFromBox());
  DeformParams p = w.processPanel()->params();
  EXPECT_TRUE(p.expand);  // draping always moves along +normal
  p.snapDown = SnapMode::Trough;
  w.processPanel()->setParams(p);
  ASSERT_TRUE(runAndWait(w)) << w.lastError().toStdString();
  EXPECT_EQ(meshFacing(w.session()->basis()), 1);  // normals down: the drape direction
  const double within1 = shareWithinTruth(w, 1.0);
  std::printf("[ gui drape ] snap down trough: %.2f%% of columns within 1 sample\n", 100 * within1);
  EXPECT_GE(within1, 0.90);
  restoreDefaults(w);
}

// Raise Mesh in the window means what --raise means: the surface starts below the event,
// normals face up, and Snap Up applies.
TEST(WindowCliParity, RaiseMeshDrapesUpWithSnapUpFromAZGridBelowTheEvent) {
  const fs::path dir = tempDir("raise");
  MainWindow w;
  w.setInteractive(false);
  w.show();
  ASSERT_TRUE(w.loadDemo("faulted-horizon"));
  const Volume& t = *w.targetVolume();
  const SynthVolume s = makeSynthetic("faulted-horizon");
  ZGrid below(t.nx(), t.ny(), s.horizonK);
  for (std::int64_t j = 0; j < t.ny(); ++j)
    for (std::int64_t i = 0; i < t.nx(); ++i) below.set(i, j, below.at(i, j) + 4.0f);
  const std::string path = (dir / "below.xyz").string();
  writeZGrid(path, below, t);
  w.processPanel()->setRaiseMesh(true);
  ASSERT_TRUE(w.processPanel()->raiseMesh());
  ASSERT_TRUE(w.importZGrid(QString::fromStdString(path))) << w.lastError().toStdString();
  DeformParams p = w.processPanel()->params();
  p.snapUp = SnapMode::Trough;
  w.processPanel()->setParams(p);
  ASSERT_TRUE(runAndWait(w)) << w.lastError().toStdString();
  EXPECT_EQ(meshFacing(w.session()->basis()), -1);
  EXPECT_GE(shareWithinTruth(w, 1.0), 0.90);
  restoreDefaults(w);
}

// Projects and settings from before: "expand" meant Raise Mesh and Snap Up was the mode
// that applied to a downward drape. They load to the same drape under the new convention.
TEST(WindowCliParity, OldDrapingWordsLoadToTheSameDrape) {
  const DrapingParams down = drapingParamsFromWords({{"expand", "off"}, {"snap-up", "trough"}, {"snap-down", "none"}},
                                                    DeformParams::drapingDefaults());
  EXPECT_FALSE(down.raise);
  EXPECT_TRUE(down.params.expand);
  EXPECT_EQ(down.params.snapDown, SnapMode::Trough);
  EXPECT_EQ(down.params.snapUp, SnapMode::None);
  const DrapingParams up =
      drapingParamsFromWords({{"expand", "on"}, {"snap-up", "peak"}}, DeformParams::drapingDefaults());
  EXPECT_TRUE(up.raise);
  EXPECT_TRUE(up.params.expand);
  EXPECT_EQ(up.params.snapUp, SnapMode::Peak);
  // New words round-trip exactly (no swap once "raise" is there).
  DeformParams q = DeformParams::drapingDefaults();
  q.snapDown = SnapMode::Trough;
  const DrapingParams again = drapingParamsFromWords(drapingParamsToWords(q, true), DeformParams::drapingDefaults());
  EXPECT_TRUE(again.raise);
  EXPECT_EQ(again.params.snapDown, SnapMode::Trough);
  EXPECT_EQ(again.params.snapUp, SnapMode::None);
  EXPECT_THROW(drapingParamsFromWords({{"raise", "sideways"}}, DeformParams::drapingDefaults()), ValueError);
}

// A window project saved with the Raise Mesh state opens with it again.
TEST(WindowCliParity, ProjectKeepsRaiseMesh) {
  const fs::path dir = tempDir("project");
  const QString path = QString::fromStdString((dir / "raise.swproj").string());
  {
    MainWindow w;
    w.setInteractive(false);
    ASSERT_TRUE(w.loadDemo("faulted-horizon", 32));
    w.processPanel()->setRaiseMesh(true);
    ASSERT_TRUE(w.saveProjectTo(path)) << w.lastError().toStdString();
    restoreDefaults(w);
  }
  MainWindow w;
  w.setInteractive(false);
  ASSERT_TRUE(w.openProject(path)) << w.lastError().toStdString();
  EXPECT_EQ(w.processPanel()->mode(), ProcessMode::Draping);
  EXPECT_TRUE(w.processPanel()->raiseMesh());
  EXPECT_TRUE(w.findChild<QCheckBox*>("expand")->isChecked());
  restoreDefaults(w);
}

// Audit 4: a coarse mesh as the Initial Surface becomes one vertex per column facing the
// drape direction; a closed (multi-valued) mesh is refused with a message.
TEST(WindowCliParity, MeshInitialSurfaceIsResampledPerColumnAndAClosedMeshIsRefused) {
  const fs::path dir = tempDir("meshsurface");
  MainWindow w;
  w.setInteractive(false);
  ASSERT_TRUE(w.loadDemo("faulted-horizon", 40));
  const Volume& t = *w.targetVolume();
  const std::string plane = (dir / "plane.obj").string();
  writeMesh(plane, coarsePlane(t, 6.0f, /*up=*/true), t.indexToWorld());
  ASSERT_TRUE(w.importMesh(QString::fromStdString(plane))) << w.lastError().toStdString();
  const TriMesh* basis = w.basisMesh();
  ASSERT_NE(basis, nullptr);
  EXPECT_EQ(basis->vertexCount(), std::size_t(t.nx() * t.ny()));
  EXPECT_EQ(meshFacing(*basis), 1);
  for (const auto& v : basis->positions) ASSERT_NEAR(v.z, 6.0f, 1e-3);

  const std::string box = (dir / "box.ply").string();
  writeMesh(box, makeBoxMesh(glm::vec3(5), glm::vec3(20, 20, 30), 3.0f), t.indexToWorld());
  w.importMesh(QString::fromStdString(box));
  EXPECT_NE(w.lastError().indexOf("not single-Z"), -1) << w.lastError().toStdString();
  ASSERT_NE(w.basisMesh(), nullptr);
  EXPECT_EQ(w.basisMesh()->vertexCount(), std::size_t(t.nx() * t.ny()));  // the plane stays the surface
  restoreDefaults(w);
}

// TSurf ZPOSITIVE: a Petrel horizon (ZPOSITIVE Elevation, z negative downward) lands where
// `surfwrap` reads it, and the window writes TSurfs as `surfwrap` does (ZPOSITIVE Depth).
TEST(WindowCliParity, PetrelTSurfImportsAtTheCliDepthAndExportsWithZPositiveDepth) {
  const fs::path dir = tempDir("tsurf");
  MainWindow w;
  w.setInteractive(false);
  ASSERT_TRUE(w.loadDemo("faulted-horizon", 40));
  w.processPanel()->setMode(ProcessMode::Wrapping, true);  // the mesh becomes the basis as it stands
  const Volume& t = *w.targetVolume();
  ASSERT_TRUE(meshFileOptionsFor(t).worldZDown);
  const TriMesh plane = coarsePlane(t, 12.0f, false);
  const std::string path = (dir / "petrel.ts").string();
  {
    std::ofstream f(path);
    f << "GOCAD TSurf 1\nHEADER {\nname: horizon\n}\nGOCAD_ORIGINAL_COORDINATE_SYSTEM\nNAME Default\n"
         "AXIS_NAME \"X\" \"Y\" \"Z\"\nAXIS_UNIT \"m\" \"m\" \"m\"\nZPOSITIVE Elevation\n"
         "END_ORIGINAL_COORDINATE_SYSTEM\nTFACE\n";
    f.precision(12);
    for (std::size_t i = 0; i < plane.positions.size(); ++i) {
      const glm::dvec4 wp = t.indexToWorld() * glm::dvec4(glm::dvec3(plane.positions[i]), 1.0);
      f << "VRTX " << i + 1 << " " << wp.x << " " << wp.y << " " << -wp.z << "\n";  // elevation = -depth
    }
    for (const auto& tri : plane.triangles) f << "TRGL " << tri[0] + 1 << " " << tri[1] + 1 << " " << tri[2] + 1 << "\n";
    f << "END\n";
  }
  ASSERT_TRUE(w.importMesh(QString::fromStdString(path))) << w.lastError().toStdString();
  ASSERT_NE(w.basisMesh(), nullptr);
  const TriMesh cli = readMesh(path, t.indexToWorld(), meshFileOptionsFor(t));
  ASSERT_EQ(w.basisMesh()->vertexCount(), cli.vertexCount());
  for (std::size_t i = 0; i < cli.positions.size(); ++i) {
    EXPECT_NEAR(w.basisMesh()->positions[i].z, 12.0f, 1e-3);
    EXPECT_NEAR(w.basisMesh()->positions[i].z, cli.positions[i].z, 1e-4);
  }
  const std::string out = (dir / "out.ts").string();
  ASSERT_TRUE(w.exportMesh(QString::fromStdString(out))) << w.lastError().toStdString();
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("ZPOSITIVE Depth"), std::string::npos);
  const TriMesh back = readMesh(out, t.indexToWorld(), meshFileOptionsFor(t));
  for (const auto& v : back.positions) EXPECT_NEAR(v.z, 12.0f, 1e-3);
}

#if SURFWRAP_PARITY_HAVE_PAINTER
// Audit 9: the painter's Display Volume menu offers the other loaded volumes on the
// target's grid, and only those.
TEST(WindowCliParity, PainterOffersTheOtherSameGridVolumes) {
  const fs::path dir = tempDir("display");
  SynthOptions small;
  small.size = 24;
  const Volume base = makeSynthetic("sphere", small).volume;
  SynthOptions tiny;
  tiny.size = 16;
  const std::string other = (dir / "other.nii").string(), sameGrid = (dir / "same.nii").string();
  writeVolume(other, makeSynthetic("sphere", tiny).volume);
  writeVolume(sameGrid, base);
  MainWindow w;
  w.setInteractive(false);
  ASSERT_TRUE(w.loadDemo("sphere", 24));
  ASSERT_TRUE(w.openVolume(QString::fromStdString(other)));
  ASSERT_TRUE(w.openVolume(QString::fromStdString(sameGrid)));  // the target now
  MeshPainterWindow* painter = w.openPainter();
  ASSERT_NE(painter, nullptr);
  QComboBox* menu = painter->displayVolumeMenu();
  ASSERT_EQ(menu->count(), 2);
  EXPECT_EQ(menu->itemText(1), "Demo: sphere");
  menu->setCurrentIndex(1);  // reachable and selectable
  EXPECT_EQ(menu->currentIndex(), 1);
  painter->close();
}
#endif

// Audit: W / S switch every mesh; the flag of each mesh and the Wireframe checkbox follow.
TEST(WindowCliParity, WAndSKeysKeepTheWireframeCheckboxInStep) {
  MainWindow w;
  w.setInteractive(false);
  w.show();
  ASSERT_TRUE(QTest::qWaitForWindowExposed(&w));
  ASSERT_TRUE(w.loadDemo("sphere", 24));
  const int id = w.basisMeshViewId();
  ASSERT_NE(id, 0);
  auto found = w.dataList()->findItems("Bounding Mesh", Qt::MatchExactly | Qt::MatchRecursive);
  ASSERT_FALSE(found.isEmpty());
  w.dataList()->setCurrentItem(found.first());
  auto* check = w.findChild<QCheckBox*>("meshWireframe");
  ASSERT_NE(check, nullptr);
  ASSERT_TRUE(check->isChecked());  // the basis starts as wireframe
  QTest::keyClick(w.sceneView(), Qt::Key_S);
  EXPECT_FALSE(w.sceneView()->meshWireframe(id));
  EXPECT_FALSE(check->isChecked());
  // Toggling the checkbox now really changes the drawing (it was a no-op while stale).
  check->setChecked(true);
  EXPECT_TRUE(w.sceneView()->meshWireframe(id));
  QTest::keyClick(w.sceneView(), Qt::Key_S);
  QTest::keyClick(w.sceneView(), Qt::Key_W);
  EXPECT_TRUE(check->isChecked());
  EXPECT_TRUE(w.sceneView()->meshWireframe(id));
  QTest::keyClick(w.sceneView(), Qt::Key_S);
  // Another mesh selected later shows its own (updated) flag.
  w.dataList()->setCurrentItem(nullptr);
  w.dataList()->setCurrentItem(found.first());
  EXPECT_FALSE(check->isChecked());
}

// Audit 13: the real binary's batch screenshot, as the README and scripts use it.
TEST(WindowCliParity, RealBinaryScreenshotRunWritesAVariedPngOfTheRequestedSize) {
  const fs::path dir = tempDir("shot");
  const QString png = QString::fromStdString((dir / "x.png").string());
  QProcess gui;
  QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
  env.insert("XDG_DATA_HOME", QString::fromStdString((dir / "data").string()));
  env.insert("XDG_CONFIG_HOME", QString::fromStdString((dir / "config").string()));
  gui.setProcessEnvironment(env);
  gui.start(SURFWRAP_GUI_PATH, {"--screenshot", png, "--size", "800x600", "--run"});
  ASSERT_TRUE(gui.waitForStarted(30000)) << gui.errorString().toStdString();
  ASSERT_TRUE(gui.waitForFinished(60000)) << "surfwrap-gui did not exit";
  EXPECT_EQ(gui.exitStatus(), QProcess::NormalExit);
  EXPECT_EQ(gui.exitCode(), 0) << gui.readAllStandardError().toStdString();
  QImage img(png);
  ASSERT_FALSE(img.isNull()) << "no PNG at " << png.toStdString();
  EXPECT_EQ(img.width(), 800);
  EXPECT_EQ(img.height(), 600);
  double sum = 0, sum2 = 0;
  const double n = double(img.width()) * img.height();
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) {
      const double g = qGray(img.pixel(x, y));
      sum += g;
      sum2 += g * g;
    }
  const double variance = sum2 / n - (sum / n) * (sum / n);
  std::printf("[ gui shot ] 800x600, grey variance %.1f\n", variance);
  EXPECT_GT(variance, 100.0);  // a blank or single-colour frame is ~0
}

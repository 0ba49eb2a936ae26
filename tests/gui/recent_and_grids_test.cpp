// File > Open Recent remembers how each volume was read (SEG-Y header bytes and depth, the
// DICOM series, the VDB grid: the project format's volopt words, in QSettings next to the
// recent list), and an OpenVDB file with several float grids asks which one to open.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

// OpenVDB before Qt: Qt's `foreach` keyword macro breaks OpenVDB's headers.
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include <QMenu>
#include <QRegularExpression>
#include <QSettings>
#include <QStatusBar>

#include <gtest/gtest.h>

#include "main_window.h"
#include "surfwrap/core/error.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/io/dicom_write.h"
#include "surfwrap/io/project_io.h"
#include "surfwrap/io/volume_io.h"
#include "dicom_series_fixture.h"
#include "temp_dirs.h"
#include "vdb_grids_fixture.h"

using namespace surfwrap;
using namespace surfwrap::gui;
namespace fs = std::filesystem;

namespace {
fs::path tempDir(const char* name) { return testdirs::fresh("surfwrap_recentgrids_", name); }

// Each test starts and ends without remembered files (the suite's settings folder is shared
// by the tests of one process).
struct FreshRecent {
  FreshRecent() { QSettings().remove("files"); }
  ~FreshRecent() { QSettings().remove("files"); }
};

void put16(std::string& b, std::size_t at, int v) {
  b[at] = char((v >> 8) & 0xff);
  b[at + 1] = char(v & 0xff);
}
void put32(std::string& b, std::size_t at, std::int32_t v) {
  for (int i = 0; i < 4; ++i) b[at + std::size_t(i)] = char((std::uint32_t(v) >> (24 - 8 * i)) & 0xff);
}

// Big-endian IEEE-float SEG-Y of nil x nxl traces, ns samples, inline numbers at trace
// byte 9 and crossline numbers at byte 21 (189/193 stay zero: the defaults refuse it).
void writeOddByteSegy(const std::string& path, int nil, int nxl, int ns) {
  std::string file(3600, '\0');
  std::memset(file.data(), ' ', 3200);
  put16(file, 3216, 4000);  // sample interval
  put16(file, 3220, ns);    // samples per trace
  put16(file, 3224, 5);     // IEEE float
  for (int il = 0; il < nil; ++il)
    for (int xl = 0; xl < nxl; ++xl) {
      std::string t(240 + 4 * std::size_t(ns), '\0');
      put32(t, 8, 100 + il);
      put32(t, 20, 500 + xl);
      put16(t, 114, ns);
      put16(t, 116, 4000);
      for (int k = 0; k < ns; ++k) {
        const float v = float(il * 100 + xl + k);
        std::uint32_t u;
        std::memcpy(&u, &v, 4);
        put32(t, 240 + 4 * std::size_t(k), std::int32_t(u));
      }
      file += t;
    }
  std::ofstream(path, std::ios::binary).write(file.data(), std::streamsize(file.size()));
}

// Float grids named `grids[i].first` with `grids[i].second` active voxels along x (so the
// volume read from each has that nx): the same file rewritten with other grids.
void writeFloatGrids(const std::string& path, const std::vector<std::pair<std::string, int>>& grids) {
  openvdb::initialize();
  openvdb::GridPtrVec out;
  for (const auto& [name, n] : grids) {
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName(name);
    for (int x = 0; x < n; ++x) g->tree().setValue(openvdb::Coord(x, 0, 0), 1.0f + float(x));
    out.push_back(g);
  }
  openvdb::io::File f(path);
  f.write(out);
  f.close();
}

// The File > Open Recent entry for `path`, as the user clicks it (nullptr if absent).
QAction* recentAction(MainWindow& w, const QString& path) {
  for (QMenu* m : w.findChildren<QMenu*>())
    if (m->title() == "Open &Recent")
      for (QAction* a : m->actions())
        if (a->toolTip() == path) return a;
  return nullptr;
}

void expectSameVolume(const Volume& a, const Volume& b) {
  EXPECT_EQ(a.nx(), b.nx());
  EXPECT_EQ(a.ny(), b.ny());
  EXPECT_EQ(a.nz(), b.nz());
  for (std::size_t ax = 0; ax < 3; ++ax) {
    EXPECT_EQ(a.axes()[ax].name, b.axes()[ax].name);
    EXPECT_EQ(a.axes()[ax].unit, b.axes()[ax].unit);
    EXPECT_DOUBLE_EQ(a.axes()[ax].first, b.axes()[ax].first);
    EXPECT_DOUBLE_EQ(a.axes()[ax].step, b.axes()[ax].step);
  }
  EXPECT_EQ(a.indexToWorld(), b.indexToWorld());
}
}  // namespace

TEST(RecentFiles, SegyReopensWithTheOptionsItWasOpenedWith) {
  FreshRecent fresh;
  const fs::path dir = tempDir("segy");
  const QString segy = QString::fromStdString((dir / "odd.sgy").string());
  const QString nifti = QString::fromStdString((dir / "sphere.nii.gz").string());
  writeOddByteSegy(segy.toStdString(), 4, 3, 20);
  writeVolume(nifti.toStdString(), makeSynthetic("sphere").volume);
  VolumeReadOptions o;
  o.inlineByte = 9;
  o.crosslineByte = 21;
  o.segyDepth = true;
  Volume first;
  {
    MainWindow w;
    w.setInteractive(false);
    ASSERT_TRUE(w.openVolume(segy, o)) << w.lastError().toStdString();
    first = w.targetVolume()->clone();
    ASSERT_TRUE(w.openVolume(nifti)) << w.lastError().toStdString();  // a second entry, default options
  }
  // A new session: the menu lists both; the SEG-Y reopens with bytes 9/21 and depth.
  MainWindow w;
  w.setInteractive(false);
  QAction* a = recentAction(w, segy);
  ASSERT_NE(a, nullptr);
  a->trigger();
  ASSERT_NE(w.targetVolume(), nullptr) << w.lastError().toStdString();
  const VolumeReadOptions* r = w.targetReadOptions();
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->inlineByte, 9);
  EXPECT_EQ(r->crosslineByte, 21);
  EXPECT_TRUE(r->segyDepth);
  EXPECT_EQ(w.targetVolume()->nx(), 4);
  EXPECT_EQ(w.targetVolume()->ny(), 3);
  EXPECT_EQ(w.targetVolume()->nz(), 20);
  expectSameVolume(*w.targetVolume(), first);
  EXPECT_DOUBLE_EQ(w.targetVolume()->value(2, 1, 5), 2 * 100 + 1 + 5);
  EXPECT_EQ(w.targetVolume()->axes()[2].name, "Depth");  // not the default "Time"
  // ... and a project saved now keeps them.
  const QString project = QString::fromStdString((dir / "p.swproj").string());
  ASSERT_TRUE(w.saveProjectTo(project)) << w.lastError().toStdString();
  EXPECT_EQ(loadProject(project.toStdString()).volumeOptions.at(0).crosslineByte, 21);

  // The NIfTI entry has no options: defaults.
  QAction* b = recentAction(w, nifti);
  ASSERT_NE(b, nullptr);
  b->trigger();
  ASSERT_EQ(w.volumeCount(), 2) << w.lastError().toStdString();
  EXPECT_EQ(w.targetVolume()->nx(), 64);
  EXPECT_EQ(w.targetReadOptions()->inlineByte, 189);

  // Reopening the SEG-Y with the defaults forgets its options (what was used last).
  EXPECT_FALSE(w.openVolume(segy));  // refused: 189/193 put every trace in one bin
  ASSERT_TRUE(w.openVolume(segy, o)) << w.lastError().toStdString();
  EXPECT_TRUE(QSettings().value("files/recentOptions").toStringList().filter("segy-inline-byte 9").size() == 1);
}

TEST(RecentFiles, OldEntriesAndBadStoredOptionsOpenWithDefaults) {
  FreshRecent fresh;
  const fs::path dir = tempDir("old");
  const QString segy = QString::fromStdString((dir / "odd.sgy").string());
  const QString nifti = QString::fromStdString((dir / "sphere.nii.gz").string());
  writeOddByteSegy(segy.toStdString(), 4, 3, 20);
  writeVolume(nifti.toStdString(), makeSynthetic("sphere").volume);
  // The list as older versions wrote it: paths only.
  QSettings().setValue("files/recent", QStringList{nifti, segy});
  {
    MainWindow w;
    w.setInteractive(false);
    QAction* a = recentAction(w, nifti);
    ASSERT_NE(a, nullptr);
    a->trigger();
    ASSERT_NE(w.targetVolume(), nullptr) << w.lastError().toStdString();
    EXPECT_EQ(w.targetVolume()->nx(), 64);
    EXPECT_EQ(w.targetReadOptions()->vdbGridName, "");
  }
  // Hand-edited options no reader accepts: ignored, so the SEG-Y gets the defaults and is
  // refused with the usual pointer to Open SEG-Y with Options; nothing else changes.
  QSettings().setValue("files/recentOptions", QStringList{"segy-inline-byte 999\t" + segy});
  MainWindow w;
  w.setInteractive(false);
  ASSERT_TRUE(w.openVolume(nifti)) << w.lastError().toStdString();
  QAction* a = recentAction(w, segy);
  ASSERT_NE(a, nullptr);
  a->trigger();
  EXPECT_EQ(w.volumeCount(), 1);
  EXPECT_EQ(w.targetVolume()->nx(), 64);
  EXPECT_NE(w.lastError().indexOf("Open SEG-Y with Options"), -1) << w.lastError().toStdString();
}

TEST(RecentFiles, DicomSeriesIsRememberedAndNotAskedAgain) {
  FreshRecent fresh;
  const fs::path dir = tempDir("dicom");
  testfixtures::writeDicomSeries(dir / "study", 3, "1.2.3.111", "T1 axial");
  testfixtures::writeDicomSeries(dir / "study" / "sub", 4, "1.2.3.222", "T2 axial");
  const QString folder = QString::fromStdString((dir / "study").string());
  {
    MainWindow w;
    w.setInteractive(false);
    w.setSeriesChooser([](const QStringList& s) { return int(s.indexOf(QRegularExpression(".*T2 axial.*"))); });
    ASSERT_TRUE(w.openVolume(folder)) << w.lastError().toStdString();
    ASSERT_EQ(w.targetVolume()->nz(), 4);
  }
  MainWindow w;
  w.setInteractive(false);
  int asked = 0;
  w.setSeriesChooser([&](const QStringList&) { return ++asked, 0; });
  QAction* a = recentAction(w, folder);
  ASSERT_NE(a, nullptr);
  a->trigger();
  ASSERT_NE(w.targetVolume(), nullptr) << w.lastError().toStdString();
  EXPECT_EQ(asked, 0);
  EXPECT_EQ(w.targetVolume()->nz(), 4);  // T2 again, not the first series
  EXPECT_EQ(w.targetReadOptions()->dicomSeriesUid, "1.2.3.222");
}

TEST(VdbGridChooser, AsksWhichFloatGridAndRemembersIt) {
  FreshRecent fresh;
  const fs::path dir = tempDir("vdb");
  const QString vdb = QString::fromStdString((dir / "grids.vdb").string());
  testfixtures::writeMixedVdbGrids(vdb.toStdString());
  QString project;
  {
    MainWindow w;
    w.setInteractive(false);
    QStringList offered;
    w.setGridChooser([&](const QStringList& grids) {
      offered = grids;
      return 1;
    });
    ASSERT_TRUE(w.openVolume(vdb)) << w.lastError().toStdString();
    // Only the float/double grids are offered, with their type and size.
    ASSERT_EQ(offered.size(), 2);
    EXPECT_EQ(offered[0], "density (float, 3 active voxels)");
    EXPECT_EQ(offered[1], "temperature (double, 8 active voxels)");
    const Volume* t = w.targetVolume();
    ASSERT_NE(t, nullptr);
    EXPECT_EQ(t->nx(), 2);
    EXPECT_EQ(t->nz(), 2);
    EXPECT_DOUBLE_EQ(t->value(1, 0, 0), 25.0);  // temperature at x = 5
    EXPECT_EQ(w.targetReadOptions()->vdbGridName, "temperature");
    project = QString::fromStdString((dir / "vdb.swproj").string());
    ASSERT_TRUE(w.saveProjectTo(project)) << w.lastError().toStdString();
    EXPECT_EQ(loadProject(project.toStdString()).volumeOptions.at(0).vdbGridName, "temperature");
  }
  // The project and File > Open Recent reopen the same grid without asking.
  int asked = 0;
  const auto countAsks = [&](const QStringList&) { return ++asked, 0; };
  {
    MainWindow w;
    w.setInteractive(false);
    w.setGridChooser(countAsks);
    ASSERT_TRUE(w.openProject(project)) << w.lastError().toStdString();
    EXPECT_DOUBLE_EQ(w.targetVolume()->value(1, 0, 0), 25.0);
  }
  {
    MainWindow w;
    w.setInteractive(false);
    w.setGridChooser(countAsks);
    QAction* a = recentAction(w, vdb);
    ASSERT_NE(a, nullptr);
    a->trigger();
    ASSERT_NE(w.targetVolume(), nullptr) << w.lastError().toStdString();
    EXPECT_EQ(w.targetReadOptions()->vdbGridName, "temperature");
    EXPECT_EQ(w.targetVolume()->nx(), 2);
  }
  EXPECT_EQ(asked, 0);
  // An older project names no grid: it asks, like opening the file.
  ProjectFile old = loadProject(project.toStdString());
  old.volumeOptions.clear();
  const QString oldProject = QString::fromStdString((dir / "old.swproj").string());
  saveProject(oldProject.toStdString(), old);
  {
    MainWindow w;
    w.setInteractive(false);
    w.setGridChooser(countAsks);  // answers the first grid
    ASSERT_TRUE(w.openProject(oldProject)) << w.lastError().toStdString();
    EXPECT_EQ(asked, 1);
    EXPECT_EQ(w.targetVolume()->nx(), 3);  // density
    EXPECT_EQ(w.targetReadOptions()->vdbGridName, "density");
  }
  // One float grid (and an int grid): nothing to ask.
  const QString single = QString::fromStdString((dir / "single.vdb").string());
  testfixtures::writeMixedVdbGrids(single.toStdString(), false);
  MainWindow w;
  w.setInteractive(false);
  w.setGridChooser(countAsks);
  ASSERT_TRUE(w.openVolume(single)) << w.lastError().toStdString();
  EXPECT_EQ(asked, 1);
  EXPECT_EQ(w.targetVolume()->nx(), 3);
}

TEST(VdbGridChooser, CancelOpensNothingAndKeepsTheWork) {
  FreshRecent fresh;
  const fs::path dir = tempDir("vdbcancel");
  const QString vdb = QString::fromStdString((dir / "grids.vdb").string());
  testfixtures::writeMixedVdbGrids(vdb.toStdString());
  MainWindow w;
  w.setInteractive(false);
  ASSERT_TRUE(w.loadDemo("sphere"));
  ASSERT_NE(w.basisMesh(), nullptr);
  const Volume* before = w.targetVolume();
  const std::size_t cells = w.paintedCellCount();
  const std::size_t basisVertices = w.basisMesh()->positions.size();
  w.setGridChooser([](const QStringList&) { return -1; });
  EXPECT_FALSE(w.openVolume(vdb));
  EXPECT_NE(w.lastError().indexOf("several float grids and none was chosen"), -1) << w.lastError().toStdString();
  EXPECT_EQ(w.volumeCount(), 1);
  EXPECT_EQ(w.targetVolume(), before);
  EXPECT_EQ(w.targetVolume()->nx(), 64);
  EXPECT_EQ(w.paintedCellCount(), cells);
  ASSERT_NE(w.basisMesh(), nullptr);
  EXPECT_EQ(w.basisMesh()->positions.size(), basisVertices);
  EXPECT_FALSE(w.isDirty());
  EXPECT_FALSE(QSettings().value("files/recent").toStringList().contains(vdb));  // not opened, not recent

  // A corrupt .vdb: one clear error from the listing, nothing changes either.
  const QString junk = QString::fromStdString((dir / "junk.vdb").string());
  std::ofstream(junk.toStdString()) << "not an OpenVDB file";
  EXPECT_FALSE(w.openVolume(junk));
  EXPECT_NE(w.lastError().indexOf("junk.vdb"), -1) << w.lastError().toStdString();
  EXPECT_EQ(w.volumeCount(), 1);
  EXPECT_EQ(w.targetVolume(), before);
}

// Review s3, finding 4: a grid remembered by Open Recent or a project that the file no
// longer holds asks again with the current grids (saying why); the answer replaces it.
TEST(VdbGridChooser, RememberedGridThatLeftTheFileAsksAgain) {
  FreshRecent fresh;
  const fs::path dir = tempDir("vdbgone");
  const QString vdb = QString::fromStdString((dir / "grids.vdb").string());
  const QString project = QString::fromStdString((dir / "p.swproj").string());
  writeFloatGrids(vdb.toStdString(), {{"density", 3}, {"temperature", 2}});
  {
    MainWindow w;
    w.setInteractive(false);
    w.setGridChooser([](const QStringList&) { return 1; });
    ASSERT_TRUE(w.openVolume(vdb)) << w.lastError().toStdString();
    ASSERT_EQ(w.targetReadOptions()->vdbGridName, "temperature");
    ASSERT_TRUE(w.saveProjectTo(project)) << w.lastError().toStdString();
  }
  // The file is rewritten: "temperature" has gone, "pressure" is new.
  writeFloatGrids(vdb.toStdString(), {{"density", 3}, {"pressure", 4}});
  QStringList offered;
  QString shown;
  int asked = 0;
  const auto pickPressure = [&](MainWindow& w) {
    w.setGridChooser([&, pw = &w](const QStringList& grids) {
      ++asked;
      offered = grids;
      shown = pw->statusBar()->currentMessage();
      return int(grids.indexOf(QRegularExpression("pressure .*")));
    });
  };
  {
    MainWindow w;
    w.setInteractive(false);
    pickPressure(w);
    QAction* a = recentAction(w, vdb);
    ASSERT_NE(a, nullptr);
    a->trigger();
    ASSERT_NE(w.targetVolume(), nullptr) << w.lastError().toStdString();
    EXPECT_EQ(asked, 1);
    EXPECT_EQ(offered, (QStringList{"density (float, 3 active voxels)", "pressure (float, 4 active voxels)"}));
    EXPECT_NE(shown.indexOf("the grid 'temperature' remembered for this file is no longer in it; open which one?"), -1)
        << shown.toStdString();
    EXPECT_EQ(w.targetVolume()->nx(), 4);  // pressure
    EXPECT_EQ(w.targetReadOptions()->vdbGridName, "pressure");
    EXPECT_EQ(QSettings().value("files/recentOptions").toStringList().filter("vdb-grid pressure\t").size(), 1);
  }
  {
    // The Recent entry now names "pressure": no question the next time.
    MainWindow w;
    w.setInteractive(false);
    pickPressure(w);
    recentAction(w, vdb)->trigger();
    ASSERT_NE(w.targetVolume(), nullptr) << w.lastError().toStdString();
    EXPECT_EQ(asked, 1);
    EXPECT_EQ(w.targetVolume()->nx(), 4);
  }
  {
    // Not interactive and no chooser: the reader's one error, naming the grids there are.
    MainWindow w;
    w.setInteractive(false);
    EXPECT_FALSE(w.openProject(project));
    EXPECT_NE(w.lastError().indexOf("no grid named 'temperature'"), -1) << w.lastError().toStdString();
    EXPECT_NE(w.lastError().indexOf("pressure"), -1) << w.lastError().toStdString();
    EXPECT_EQ(w.volumeCount(), 0);
  }
  // The project (volopt vdb-grid temperature) asks too; the answer is an unsaved change
  // that the next save keeps.
  MainWindow w;
  w.setInteractive(false);
  pickPressure(w);
  ASSERT_TRUE(w.openProject(project)) << w.lastError().toStdString();
  EXPECT_EQ(asked, 2);
  EXPECT_NE(shown.indexOf("'temperature' remembered"), -1) << shown.toStdString();
  EXPECT_EQ(w.targetVolume()->nx(), 4);
  EXPECT_EQ(w.targetReadOptions()->vdbGridName, "pressure");
  EXPECT_TRUE(w.isDirty());
  ASSERT_TRUE(w.saveProjectTo(project)) << w.lastError().toStdString();
  EXPECT_EQ(loadProject(project.toStdString()).volumeOptions.at(0).vdbGridName, "pressure");
  MainWindow again;
  again.setInteractive(false);
  pickPressure(again);
  ASSERT_TRUE(again.openProject(project)) << again.lastError().toStdString();
  EXPECT_EQ(asked, 2);
  EXPECT_FALSE(again.isDirty());
}

TEST(VdbGridChooser, CancellingTheQuestionForAGoneGridKeepsTheWork) {
  FreshRecent fresh;
  const fs::path dir = tempDir("vdbgonecancel");
  const QString vdb = QString::fromStdString((dir / "grids.vdb").string());
  const QString project = QString::fromStdString((dir / "p.swproj").string());
  writeFloatGrids(vdb.toStdString(), {{"density", 3}, {"temperature", 2}});
  {
    MainWindow w;
    w.setInteractive(false);
    w.setGridChooser([](const QStringList&) { return 1; });
    ASSERT_TRUE(w.openVolume(vdb)) << w.lastError().toStdString();
    ASSERT_TRUE(w.saveProjectTo(project)) << w.lastError().toStdString();
  }
  // Even a single grid left is asked about, not opened in place of the remembered one.
  writeFloatGrids(vdb.toStdString(), {{"pressure", 4}});
  const QStringList recentBefore = QSettings().value("files/recentOptions").toStringList();
  ASSERT_EQ(recentBefore.filter("vdb-grid temperature\t").size(), 1);
  MainWindow w;
  w.setInteractive(false);
  ASSERT_TRUE(w.loadDemo("sphere"));
  const Volume* before = w.targetVolume();
  const std::size_t cells = w.paintedCellCount();
  const std::size_t basisVertices = w.basisMesh()->positions.size();
  QStringList offered;
  w.setGridChooser([&](const QStringList& grids) { return offered = grids, -1; });
  QAction* a = recentAction(w, vdb);
  ASSERT_NE(a, nullptr);
  a->trigger();
  EXPECT_EQ(offered, QStringList{"pressure (float, 4 active voxels)"});
  EXPECT_NE(w.lastError().indexOf("the grid 'temperature' remembered for this file is no longer in it and none was chosen"), -1)
      << w.lastError().toStdString();
  EXPECT_FALSE(w.openProject(project));
  EXPECT_NE(w.lastError().indexOf("cancelled"), -1) << w.lastError().toStdString();
  EXPECT_EQ(w.volumeCount(), 1);
  EXPECT_EQ(w.targetVolume(), before);
  EXPECT_EQ(w.targetVolume()->nx(), 64);
  EXPECT_EQ(w.paintedCellCount(), cells);
  ASSERT_NE(w.basisMesh(), nullptr);
  EXPECT_EQ(w.basisMesh()->positions.size(), basisVertices);
  EXPECT_FALSE(w.isDirty());
  EXPECT_EQ(QSettings().value("files/recentOptions").toStringList(), recentBefore);  // still "temperature"
  EXPECT_EQ(loadProject(project.toStdString()).volumeOptions.at(0).vdbGridName, "temperature");
}

// The same for a DICOM folder re-exported with new series UIDs.
TEST(RecentFiles, DicomSeriesThatLeftTheFolderAsksAgain) {
  FreshRecent fresh;
  const fs::path dir = tempDir("dicomgone");
  testfixtures::writeDicomSeries(dir / "study", 3, "1.2.3.111", "T1 axial");
  testfixtures::writeDicomSeries(dir / "study" / "sub", 4, "1.2.3.222", "T2 axial");
  const QString folder = QString::fromStdString((dir / "study").string());
  const QString project = QString::fromStdString((dir / "p.swproj").string());
  {
    MainWindow w;
    w.setInteractive(false);
    w.setSeriesChooser([](const QStringList& s) { return int(s.indexOf(QRegularExpression(".*T2 axial.*"))); });
    ASSERT_TRUE(w.openVolume(folder)) << w.lastError().toStdString();
    ASSERT_EQ(w.targetReadOptions()->dicomSeriesUid, "1.2.3.222");
    ASSERT_TRUE(w.saveProjectTo(project)) << w.lastError().toStdString();
  }
  // T2 re-exported: a new UID and one slice more.
  fs::remove_all(dir / "study" / "sub");
  testfixtures::writeDicomSeries(dir / "study" / "sub2", 5, "1.2.3.333", "T2 axial again");
  QStringList offered;
  QString shown;
  int asked = 0;
  const auto pickNewT2 = [&](MainWindow& w, bool cancel = false) {
    w.setSeriesChooser([&, cancel, pw = &w](const QStringList& s) {
      ++asked;
      offered = s;
      shown = pw->statusBar()->currentMessage();
      return cancel ? -1 : int(s.indexOf(QRegularExpression(".*T2 axial again.*")));
    });
  };
  {
    MainWindow w;
    w.setInteractive(false);
    pickNewT2(w);
    QAction* a = recentAction(w, folder);
    ASSERT_NE(a, nullptr);
    a->trigger();
    ASSERT_NE(w.targetVolume(), nullptr) << w.lastError().toStdString();
    EXPECT_EQ(asked, 1);
    ASSERT_EQ(offered.size(), 2);
    EXPECT_TRUE(offered[0].contains("1.2.3.111 'T1 axial'")) << offered[0].toStdString();
    EXPECT_NE(shown.indexOf("the series 1.2.3.222 remembered for this folder is no longer in it; open which one?"), -1)
        << shown.toStdString();
    EXPECT_EQ(w.targetVolume()->nz(), 5);
    EXPECT_EQ(w.targetReadOptions()->dicomSeriesUid, "1.2.3.333");
    EXPECT_EQ(QSettings().value("files/recentOptions").toStringList().filter("dicom-series 1.2.3.333\t").size(), 1);
  }
  {
    // Not interactive and no chooser: the reader's error, naming the series there are.
    MainWindow w;
    w.setInteractive(false);
    EXPECT_FALSE(w.openProject(project));
    EXPECT_NE(w.lastError().indexOf("no series 1.2.3.222"), -1) << w.lastError().toStdString();
    EXPECT_EQ(w.volumeCount(), 0);
  }
  {
    // Cancel: the work stays, and so does what the project remembers.
    MainWindow w;
    w.setInteractive(false);
    ASSERT_TRUE(w.loadDemo("sphere"));
    const Volume* before = w.targetVolume();
    const std::size_t cells = w.paintedCellCount();
    pickNewT2(w, true);
    EXPECT_FALSE(w.openProject(project));
    EXPECT_EQ(asked, 2);
    EXPECT_NE(w.lastError().indexOf("cancelled"), -1) << w.lastError().toStdString();
    EXPECT_EQ(w.volumeCount(), 1);
    EXPECT_EQ(w.targetVolume(), before);
    EXPECT_EQ(w.paintedCellCount(), cells);
    EXPECT_FALSE(w.isDirty());
    EXPECT_EQ(loadProject(project.toStdString()).volumeOptions.at(0).dicomSeriesUid, "1.2.3.222");
  }
  // The project asks again; the next save keeps the new series.
  MainWindow w;
  w.setInteractive(false);
  pickNewT2(w);
  ASSERT_TRUE(w.openProject(project)) << w.lastError().toStdString();
  EXPECT_EQ(asked, 3);
  EXPECT_NE(shown.indexOf("1.2.3.222 remembered"), -1) << shown.toStdString();
  EXPECT_EQ(w.targetVolume()->nz(), 5);
  EXPECT_TRUE(w.isDirty());
  ASSERT_TRUE(w.saveProjectTo(project)) << w.lastError().toStdString();
  EXPECT_EQ(loadProject(project.toStdString()).volumeOptions.at(0).dicomSeriesUid, "1.2.3.333");
  // Cancelling the Recent question opens nothing and keeps the Recent entry as it was.
  fs::remove_all(dir / "study" / "sub2");
  testfixtures::writeDicomSeries(dir / "study" / "sub3", 2, "1.2.3.444", "T2 axial third");
  const QStringList recentBefore = QSettings().value("files/recentOptions").toStringList();
  const int volumes = w.volumeCount();
  pickNewT2(w, true);
  recentAction(w, folder)->trigger();
  EXPECT_EQ(asked, 4);
  EXPECT_NE(w.lastError().indexOf("the series 1.2.3.333 remembered for this folder is no longer in it and none was chosen"), -1)
      << w.lastError().toStdString();
  EXPECT_EQ(w.volumeCount(), volumes);
  EXPECT_EQ(QSettings().value("files/recentOptions").toStringList(), recentBefore);
}

// The shared words (projects' volopt lines, Open Recent): only non-defaults, round trip,
// ValueError for anything a project would refuse.
TEST(ReadOptionWords, RoundTripAndRefuseBadWords) {
  EXPECT_TRUE(readOptionWords(VolumeReadOptions{}).empty());
  VolumeReadOptions o;
  o.inlineByte = 9;
  o.crosslineByte = 21;
  o.segyDepth = true;
  o.segyMinLiveFraction = 0.25;
  o.dicomSeriesUid = "1.2.3";
  o.vdbGridName = "den sity%";
  o.volumeCacheMinBytes = 1;  // machine settings are not words
  const auto words = readOptionWords(o);
  ASSERT_EQ(words.size(), 6u);
  EXPECT_EQ(words[0], (std::pair<std::string, std::string>{"segy-inline-byte", "9"}));
  EXPECT_EQ(words[5], (std::pair<std::string, std::string>{"vdb-grid", "den%20sity%25"}));
  VolumeReadOptions back;
  for (const auto& [k, v] : words) applyReadOptionWord(back, k, v);
  EXPECT_EQ(back.inlineByte, 9);
  EXPECT_EQ(back.crosslineByte, 21);
  EXPECT_TRUE(back.segyDepth);
  EXPECT_EQ(back.segyMinLiveFraction, 0.25);
  EXPECT_EQ(back.dicomSeriesUid, "1.2.3");
  EXPECT_EQ(back.vdbGridName, "den sity%");
  EXPECT_EQ(back.volumeCacheMinBytes, VolumeReadOptions{}.volumeCacheMinBytes);

  VolumeReadOptions keep = back;
  EXPECT_THROW(applyReadOptionWord(keep, "segy-inline-byte", "238"), ValueError);
  EXPECT_THROW(applyReadOptionWord(keep, "segy-min-live", "2"), ValueError);
  EXPECT_THROW(applyReadOptionWord(keep, "vdb-grid", "a%2"), ValueError);
  EXPECT_THROW(applyReadOptionWord(keep, "colour", "red"), ValueError);
  EXPECT_EQ(keep.inlineByte, 9);  // unchanged by the refused words
  EXPECT_EQ(keep.segyMinLiveFraction, 0.25);
  EXPECT_EQ(keep.vdbGridName, "den sity%");
  VolumeReadOptions bad;
  bad.inlineByte = 0;
  EXPECT_THROW(readOptionWords(bad), ValueError);
}

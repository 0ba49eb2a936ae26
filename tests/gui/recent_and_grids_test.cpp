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
#include "odd_segy_fixture.h"
#include "temp_dirs.h"
#include "vdb_grids_fixture.h"

using namespace surfwrap;
using namespace surfwrap::gui;
using guitest::writeOddByteSegy;
namespace fs = std::filesystem;

namespace {
fs::path tempDir(const char* name) { return testdirs::fresh("surfwrap_recentgrids_", name); }

// Each test starts and ends without remembered files (the suite's settings folder is shared
// by the tests of one process).
struct FreshRecent {
  FreshRecent() { QSettings().remove("files"); }
  ~FreshRecent() { QSettings().remove("files"); }
};

// A window as these tests drive it: errors go to lastError(), no dialogs.
struct TestWindow : MainWindow {
  TestWindow() { setInteractive(false); }
};

QString pathIn(const fs::path& dir, const char* name) { return QString::fromStdString((dir / name).string()); }

// An odd-byte SEG-Y (4 x 3 traces of 20 samples, inlines at byte 9, crosslines at 21) and
// the sphere demo as NIfTI, in a fresh folder.
struct SegyAndNifti {
  fs::path dir;
  QString segy, nifti;
  explicit SegyAndNifti(const char* name)
      : dir(tempDir(name)), segy(pathIn(dir, "odd.sgy")), nifti(pathIn(dir, "sphere.nii.gz")) {
    writeOddByteSegy(segy.toStdString(), 4, 3, 20);
    writeVolume(nifti.toStdString(), makeSynthetic("sphere").volume);
  }
};

// A DICOM study folder of two series: "T1 axial" (3 slices, UID 1.2.3.111) and, in a
// sub-folder, "T2 axial" (4 slices, UID 1.2.3.222). Returns the study folder.
QString writeTwoSeriesStudy(const fs::path& dir) {
  testfixtures::writeDicomSeries(dir / "study", 3, "1.2.3.111", "T1 axial");
  testfixtures::writeDicomSeries(dir / "study" / "sub", 4, "1.2.3.222", "T2 axial");
  return pathIn(dir, "study");
}

// The series chooser's answer of a user who picks "T2 axial".
int pickT2Axial(const QStringList& series) { return int(series.indexOf(QRegularExpression(".*T2 axial.*"))); }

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

// A .vdb of float grids "density" (3 voxels) and "temperature" (2), opened in an earlier
// session choosing "temperature" and saved as a project: what a later session reopens.
struct TemperatureProject {
  fs::path dir;
  QString vdb, project;
  explicit TemperatureProject(const char* name)
      : dir(tempDir(name)), vdb(pathIn(dir, "grids.vdb")), project(pathIn(dir, "p.swproj")) {}
};
void saveTemperatureProject(const TemperatureProject& f) {
  writeFloatGrids(f.vdb.toStdString(), {{"density", 3}, {"temperature", 2}});
  TestWindow w;
  w.setGridChooser([](const QStringList&) { return 1; });
  ASSERT_TRUE(w.openVolume(f.vdb)) << w.lastError().toStdString();
  ASSERT_EQ(w.targetReadOptions()->vdbGridName, "temperature");
  ASSERT_TRUE(w.saveProjectTo(f.project)) << w.lastError().toStdString();
}

// The work in a window (the sphere demo: its target, paint and basis), taken before an open
// that is refused or cancelled; expectKept() checks that none of it changed.
struct KeptWork {
  MainWindow& w;
  bool loaded;
  const Volume* target;
  std::size_t cells, basisVertices;
  explicit KeptWork(MainWindow& window)
      : w(window),
        loaded(window.loadDemo("sphere") && window.basisMesh()),
        target(window.targetVolume()),
        cells(window.paintedCellCount()),
        basisVertices(loaded ? window.basisMesh()->positions.size() : 0) {}
  void expectKept() const {
    EXPECT_EQ(w.volumeCount(), 1);
    EXPECT_EQ(w.targetVolume(), target);
    ASSERT_NE(w.targetVolume(), nullptr);
    EXPECT_EQ(w.targetVolume()->nx(), 64);
    EXPECT_EQ(w.paintedCellCount(), cells);
    ASSERT_NE(w.basisMesh(), nullptr);
    EXPECT_EQ(w.basisMesh()->positions.size(), basisVertices);
    EXPECT_FALSE(w.isDirty());
  }
};

// The File > Open Recent entry for `path`, as the user clicks it (nullptr if absent).
QAction* recentAction(MainWindow& w, const QString& path) {
  for (QMenu* m : w.findChildren<QMenu*>())
    if (m->title() == "Open &Recent")
      for (QAction* a : m->actions())
        if (a->toolTip() == path) return a;
  return nullptr;
}
// Clicks the File > Open Recent entry for `path`; false if there is none.
bool clickRecent(MainWindow& w, const QString& path) {
  QAction* a = recentAction(w, path);
  if (a) a->trigger();
  return a != nullptr;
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
  const SegyAndNifti files("segy");
  const QString &segy = files.segy, &nifti = files.nifti;
  VolumeReadOptions o;
  o.inlineByte = 9;
  o.crosslineByte = 21;
  o.segyDepth = true;
  Volume first;
  {
    TestWindow w;
    ASSERT_TRUE(w.openVolume(segy, o)) << w.lastError().toStdString();
    first = w.targetVolume()->clone();
    ASSERT_TRUE(w.openVolume(nifti)) << w.lastError().toStdString();  // a second entry, default options
  }
  // A new session: the menu lists both; the SEG-Y reopens with bytes 9/21 and depth.
  TestWindow w;
  ASSERT_TRUE(clickRecent(w, segy)) << "no Open Recent entry for " << segy.toStdString();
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
  const QString project = pathIn(files.dir, "p.swproj");
  ASSERT_TRUE(w.saveProjectTo(project)) << w.lastError().toStdString();
  EXPECT_EQ(loadProject(project.toStdString()).volumeOptions.at(0).crosslineByte, 21);

  // The NIfTI entry has no options: defaults.
  ASSERT_TRUE(clickRecent(w, nifti)) << "no Open Recent entry for " << nifti.toStdString();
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
  const SegyAndNifti files("old");
  const QString &segy = files.segy, &nifti = files.nifti;
  // The list as older versions wrote it: paths only.
  QSettings().setValue("files/recent", QStringList{nifti, segy});
  {
    TestWindow w;
    ASSERT_TRUE(clickRecent(w, nifti)) << "no Open Recent entry for " << nifti.toStdString();
    ASSERT_NE(w.targetVolume(), nullptr) << w.lastError().toStdString();
    EXPECT_EQ(w.targetVolume()->nx(), 64);
    EXPECT_EQ(w.targetReadOptions()->vdbGridName, "");
  }
  // Hand-edited options no reader accepts: ignored, so the SEG-Y gets the defaults and is
  // refused with the usual pointer to Open SEG-Y with Options; nothing else changes.
  QSettings().setValue("files/recentOptions", QStringList{"segy-inline-byte 999\t" + segy});
  TestWindow w;
  ASSERT_TRUE(w.openVolume(nifti)) << w.lastError().toStdString();
  ASSERT_TRUE(clickRecent(w, segy)) << "no Open Recent entry for " << segy.toStdString();
  EXPECT_EQ(w.volumeCount(), 1);
  EXPECT_EQ(w.targetVolume()->nx(), 64);
  EXPECT_NE(w.lastError().indexOf("Open SEG-Y with Options"), -1) << w.lastError().toStdString();
}

TEST(RecentFiles, DicomSeriesIsRememberedAndNotAskedAgain) {
  FreshRecent fresh;
  const QString folder = writeTwoSeriesStudy(tempDir("dicom"));
  {
    TestWindow w;
    w.setSeriesChooser(pickT2Axial);
    ASSERT_TRUE(w.openVolume(folder)) << w.lastError().toStdString();
    ASSERT_EQ(w.targetVolume()->nz(), 4);
  }
  TestWindow w;
  int asked = 0;
  w.setSeriesChooser([&](const QStringList&) { return ++asked, 0; });
  ASSERT_TRUE(clickRecent(w, folder)) << "no Open Recent entry for " << folder.toStdString();
  ASSERT_NE(w.targetVolume(), nullptr) << w.lastError().toStdString();
  EXPECT_EQ(asked, 0);
  EXPECT_EQ(w.targetVolume()->nz(), 4);  // T2 again, not the first series
  EXPECT_EQ(w.targetReadOptions()->dicomSeriesUid, "1.2.3.222");
}

TEST(VdbGridChooser, AsksWhichFloatGridAndRemembersIt) {
  FreshRecent fresh;
  const fs::path dir = tempDir("vdb");
  const QString vdb = pathIn(dir, "grids.vdb");
  testfixtures::writeMixedVdbGrids(vdb.toStdString());
  QString project;
  {
    TestWindow w;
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
    project = pathIn(dir, "vdb.swproj");
    ASSERT_TRUE(w.saveProjectTo(project)) << w.lastError().toStdString();
    EXPECT_EQ(loadProject(project.toStdString()).volumeOptions.at(0).vdbGridName, "temperature");
  }
  // The project and File > Open Recent reopen the same grid without asking.
  int asked = 0;
  const auto countAsks = [&](const QStringList&) { return ++asked, 0; };
  {
    TestWindow w;
    w.setGridChooser(countAsks);
    ASSERT_TRUE(w.openProject(project)) << w.lastError().toStdString();
    EXPECT_DOUBLE_EQ(w.targetVolume()->value(1, 0, 0), 25.0);
  }
  {
    TestWindow w;
    w.setGridChooser(countAsks);
    ASSERT_TRUE(clickRecent(w, vdb)) << "no Open Recent entry for " << vdb.toStdString();
    ASSERT_NE(w.targetVolume(), nullptr) << w.lastError().toStdString();
    EXPECT_EQ(w.targetReadOptions()->vdbGridName, "temperature");
    EXPECT_EQ(w.targetVolume()->nx(), 2);
  }
  EXPECT_EQ(asked, 0);
  // An older project names no grid: it asks, like opening the file.
  ProjectFile old = loadProject(project.toStdString());
  old.volumeOptions.clear();
  const QString oldProject = pathIn(dir, "old.swproj");
  saveProject(oldProject.toStdString(), old);
  {
    TestWindow w;
    w.setGridChooser(countAsks);  // answers the first grid
    ASSERT_TRUE(w.openProject(oldProject)) << w.lastError().toStdString();
    EXPECT_EQ(asked, 1);
    EXPECT_EQ(w.targetVolume()->nx(), 3);  // density
    EXPECT_EQ(w.targetReadOptions()->vdbGridName, "density");
  }
  // One float grid (and an int grid): nothing to ask.
  const QString single = pathIn(dir, "single.vdb");
  testfixtures::writeMixedVdbGrids(single.toStdString(), false);
  TestWindow w;
  w.setGridChooser(countAsks);
  ASSERT_TRUE(w.openVolume(single)) << w.lastError().toStdString();
  EXPECT_EQ(asked, 1);
  EXPECT_EQ(w.targetVolume()->nx(), 3);
}

TEST(VdbGridChooser, CancelOpensNothingAndKeepsTheWork) {
  FreshRecent fresh;
  const fs::path dir = tempDir("vdbcancel");
  const QString vdb = pathIn(dir, "grids.vdb");
  testfixtures::writeMixedVdbGrids(vdb.toStdString());
  TestWindow w;
  const KeptWork work(w);
  ASSERT_TRUE(work.loaded) << w.lastError().toStdString();
  w.setGridChooser([](const QStringList&) { return -1; });
  EXPECT_FALSE(w.openVolume(vdb));
  EXPECT_NE(w.lastError().indexOf("several float grids and none was chosen"), -1) << w.lastError().toStdString();
  ASSERT_NO_FATAL_FAILURE(work.expectKept());
  EXPECT_FALSE(QSettings().value("files/recent").toStringList().contains(vdb));  // not opened, not recent

  // A corrupt .vdb: one clear error from the listing, nothing changes either.
  const QString junk = pathIn(dir, "junk.vdb");
  std::ofstream(junk.toStdString()) << "not an OpenVDB file";
  EXPECT_FALSE(w.openVolume(junk));
  EXPECT_NE(w.lastError().indexOf("junk.vdb"), -1) << w.lastError().toStdString();
  work.expectKept();
}

// Review s3, finding 4: a grid remembered by Open Recent or a project that the file no
// longer holds asks again with the current grids (saying why); the answer replaces it.
TEST(VdbGridChooser, RememberedGridThatLeftTheFileAsksAgain) {
  FreshRecent fresh;
  const TemperatureProject files("vdbgone");
  const QString &vdb = files.vdb, &project = files.project;
  ASSERT_NO_FATAL_FAILURE(saveTemperatureProject(files));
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
    TestWindow w;
    pickPressure(w);
    ASSERT_TRUE(clickRecent(w, vdb)) << "no Open Recent entry for " << vdb.toStdString();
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
    TestWindow w;
    pickPressure(w);
    ASSERT_TRUE(clickRecent(w, vdb)) << "no Open Recent entry for " << vdb.toStdString();
    ASSERT_NE(w.targetVolume(), nullptr) << w.lastError().toStdString();
    EXPECT_EQ(asked, 1);
    EXPECT_EQ(w.targetVolume()->nx(), 4);
  }
  {
    // Not interactive and no chooser: the reader's one error, naming the grids there are.
    TestWindow w;
    EXPECT_FALSE(w.openProject(project));
    EXPECT_NE(w.lastError().indexOf("no grid named 'temperature'"), -1) << w.lastError().toStdString();
    EXPECT_NE(w.lastError().indexOf("pressure"), -1) << w.lastError().toStdString();
    EXPECT_EQ(w.volumeCount(), 0);
  }
  // The project (volopt vdb-grid temperature) asks too; the answer is an unsaved change
  // that the next save keeps.
  TestWindow w;
  pickPressure(w);
  ASSERT_TRUE(w.openProject(project)) << w.lastError().toStdString();
  EXPECT_EQ(asked, 2);
  EXPECT_NE(shown.indexOf("'temperature' remembered"), -1) << shown.toStdString();
  EXPECT_EQ(w.targetVolume()->nx(), 4);
  EXPECT_EQ(w.targetReadOptions()->vdbGridName, "pressure");
  EXPECT_TRUE(w.isDirty());
  ASSERT_TRUE(w.saveProjectTo(project)) << w.lastError().toStdString();
  EXPECT_EQ(loadProject(project.toStdString()).volumeOptions.at(0).vdbGridName, "pressure");
  TestWindow again;
  pickPressure(again);
  ASSERT_TRUE(again.openProject(project)) << again.lastError().toStdString();
  EXPECT_EQ(asked, 2);
  EXPECT_FALSE(again.isDirty());
}

TEST(VdbGridChooser, CancellingTheQuestionForAGoneGridKeepsTheWork) {
  FreshRecent fresh;
  const TemperatureProject files("vdbgonecancel");
  const QString &vdb = files.vdb, &project = files.project;
  ASSERT_NO_FATAL_FAILURE(saveTemperatureProject(files));
  // Even a single grid left is asked about, not opened in place of the remembered one.
  writeFloatGrids(vdb.toStdString(), {{"pressure", 4}});
  const QStringList recentBefore = QSettings().value("files/recentOptions").toStringList();
  ASSERT_EQ(recentBefore.filter("vdb-grid temperature\t").size(), 1);
  TestWindow w;
  const KeptWork work(w);
  ASSERT_TRUE(work.loaded) << w.lastError().toStdString();
  QStringList offered;
  w.setGridChooser([&](const QStringList& grids) { return offered = grids, -1; });
  ASSERT_TRUE(clickRecent(w, vdb)) << "no Open Recent entry for " << vdb.toStdString();
  EXPECT_EQ(offered, QStringList{"pressure (float, 4 active voxels)"});
  EXPECT_NE(w.lastError().indexOf("the grid 'temperature' remembered for this file is no longer in it and none was chosen"), -1)
      << w.lastError().toStdString();
  EXPECT_FALSE(w.openProject(project));
  EXPECT_NE(w.lastError().indexOf("cancelled"), -1) << w.lastError().toStdString();
  ASSERT_NO_FATAL_FAILURE(work.expectKept());
  EXPECT_EQ(QSettings().value("files/recentOptions").toStringList(), recentBefore);  // still "temperature"
  EXPECT_EQ(loadProject(project.toStdString()).volumeOptions.at(0).vdbGridName, "temperature");
}

// The same for a DICOM folder re-exported with new series UIDs.
TEST(RecentFiles, DicomSeriesThatLeftTheFolderAsksAgain) {
  FreshRecent fresh;
  const fs::path dir = tempDir("dicomgone");
  const QString folder = writeTwoSeriesStudy(dir);
  const QString project = pathIn(dir, "p.swproj");
  {
    TestWindow w;
    w.setSeriesChooser(pickT2Axial);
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
    TestWindow w;
    pickNewT2(w);
    ASSERT_TRUE(clickRecent(w, folder)) << "no Open Recent entry for " << folder.toStdString();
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
    TestWindow w;
    EXPECT_FALSE(w.openProject(project));
    EXPECT_NE(w.lastError().indexOf("no series 1.2.3.222"), -1) << w.lastError().toStdString();
    EXPECT_EQ(w.volumeCount(), 0);
  }
  {
    // Cancel: the work stays, and so does what the project remembers.
    TestWindow w;
    const KeptWork work(w);
    ASSERT_TRUE(work.loaded) << w.lastError().toStdString();
    pickNewT2(w, true);
    EXPECT_FALSE(w.openProject(project));
    EXPECT_EQ(asked, 2);
    EXPECT_NE(w.lastError().indexOf("cancelled"), -1) << w.lastError().toStdString();
    ASSERT_NO_FATAL_FAILURE(work.expectKept());
    EXPECT_EQ(loadProject(project.toStdString()).volumeOptions.at(0).dicomSeriesUid, "1.2.3.222");
  }
  // The project asks again; the next save keeps the new series.
  TestWindow w;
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
  ASSERT_TRUE(clickRecent(w, folder)) << "no Open Recent entry for " << folder.toStdString();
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

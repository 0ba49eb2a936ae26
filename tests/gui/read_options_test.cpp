// Audit 8: reading options in the window. A DICOM folder with several series asks which
// one; File > Open SEG-Y with Options reads a file whose inline/crossline numbers are not
// at bytes 189/193 (VolumeReadOptions).
#include <filesystem>
#include <fstream>
#include <string>

#include <QCheckBox>
#include <QRegularExpression>
#include <QSpinBox>

#include <gtest/gtest.h>
#include <unistd.h>

#include "dicom_series_fixture.h"
#include "odd_segy_fixture.h"
#include "temp_dirs.h"
#include "main_window.h"
#include "read_options_dialog.h"
#include "surfwrap/core/error.h"
#include "surfwrap/io/dicom_write.h"
#include "surfwrap/io/project_io.h"

using namespace surfwrap;
using namespace surfwrap::gui;
using guitest::writeOddByteSegy;
namespace fs = std::filesystem;

namespace {
fs::path tempDir(const char* name) { return testdirs::fresh("surfwrap_readopt_", name); }
}  // namespace

TEST(ReadOptions, DicomFolderWithTwoSeriesAsksWhichOneAndOpensIt) {
  const fs::path dir = tempDir("dicom");
  testfixtures::writeDicomSeries(dir / "study", 3, "1.2.3.111", "T1 axial");
  testfixtures::writeDicomSeries(dir / "study" / "sub", 4, "1.2.3.222", "T2 axial");
  const QString folder = QString::fromStdString((dir / "study").string());
  MainWindow w;
  w.setInteractive(false);
  QStringList offered;
  w.setSeriesChooser([&](const QStringList& series) {
    offered = series;
    return int(series.indexOf(QRegularExpression(".*T2 axial.*")));
  });
  ASSERT_TRUE(w.openVolume(folder)) << w.lastError().toStdString();
  ASSERT_EQ(offered.size(), 2);
  EXPECT_TRUE(offered[0].contains("1.2.3.111 'T1 axial' (3 files)")) << offered[0].toStdString();
  ASSERT_NE(w.targetVolume(), nullptr);
  EXPECT_EQ(w.targetVolume()->nz(), 4);  // the T2 series

  // The project keeps the chosen series: reopening it opens T2 without asking.
  const QString project = QString::fromStdString((dir / "t2.swproj").string());
  ASSERT_TRUE(w.saveProjectTo(project)) << w.lastError().toStdString();
  ASSERT_EQ(loadProject(project.toStdString()).volumeOptions.at(0).dicomSeriesUid, "1.2.3.222");
  MainWindow again;
  again.setInteractive(false);
  int asked = 0;
  again.setSeriesChooser([&](const QStringList& series) {
    ++asked;
    return int(series.indexOf(QRegularExpression(".*T1 axial.*")));
  });
  ASSERT_TRUE(again.openProject(project)) << again.lastError().toStdString();
  EXPECT_EQ(asked, 0);
  ASSERT_NE(again.targetVolume(), nullptr);
  EXPECT_EQ(again.targetVolume()->nz(), 4);

  // A project written before series were stored names the folder only: it asks, and the
  // answer is kept for the next save.
  ProjectFile old = loadProject(project.toStdString());
  old.volumeOptions.clear();
  const QString oldProject = QString::fromStdString((dir / "old.swproj").string());
  saveProject(oldProject.toStdString(), old);
  ASSERT_EQ(serializeProject(old).find("volopt"), std::string::npos);
  MainWindow fromOld;
  fromOld.setInteractive(false);
  asked = 0;
  fromOld.setSeriesChooser([&](const QStringList& series) {
    ++asked;
    return int(series.indexOf(QRegularExpression(".*T1 axial.*")));
  });
  ASSERT_TRUE(fromOld.openProject(oldProject)) << fromOld.lastError().toStdString();
  EXPECT_EQ(asked, 1);
  ASSERT_NE(fromOld.targetVolume(), nullptr);
  EXPECT_EQ(fromOld.targetVolume()->nz(), 3);  // the T1 series this time
  ASSERT_TRUE(fromOld.saveProjectTo(oldProject)) << fromOld.lastError().toStdString();
  EXPECT_EQ(loadProject(oldProject.toStdString()).volumeOptions.at(0).dicomSeriesUid, "1.2.3.111");

  // Cancelling the choice opens nothing and says so.
  MainWindow w2;
  w2.setInteractive(false);
  w2.setSeriesChooser([](const QStringList&) { return -1; });
  EXPECT_FALSE(w2.openVolume(folder));
  EXPECT_EQ(w2.targetVolume(), nullptr);
  EXPECT_NE(w2.lastError().indexOf("2 series and none was chosen"), -1) << w2.lastError().toStdString();
}

TEST(ReadOptions, SegyWithInlineAtByte9OpensWithTheOptionsDialog) {
  const fs::path dir = tempDir("segy");
  const std::string path = (dir / "old.sgy").string();
  writeOddByteSegy(path, 4, 3, 20);
  MainWindow w;
  w.setInteractive(false);
  // The standard bytes put every trace in one bin: refused, with a pointer to the options.
  EXPECT_FALSE(w.openVolume(QString::fromStdString(path)));
  EXPECT_NE(w.lastError().indexOf("Open SEG-Y with Options"), -1) << w.lastError().toStdString();

  SegyOptionsDialog dialog;
  auto* il = dialog.findChild<QSpinBox*>("inlineByte");
  auto* xl = dialog.findChild<QSpinBox*>("crosslineByte");
  ASSERT_TRUE(il && xl && dialog.findChild<QCheckBox*>("segyDepth"));
  EXPECT_EQ(il->value(), 189);
  EXPECT_EQ(xl->value(), 193);
  il->setValue(9);
  xl->setValue(21);
  const VolumeReadOptions o = dialog.options();
  EXPECT_EQ(o.inlineByte, 9);
  EXPECT_EQ(o.crosslineByte, 21);
  EXPECT_FALSE(o.segyDepth);
  ASSERT_TRUE(w.openVolume(QString::fromStdString(path), o)) << w.lastError().toStdString();
  const Volume* t = w.targetVolume();
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->nx(), 4);
  EXPECT_EQ(t->ny(), 3);
  EXPECT_EQ(t->nz(), 20);
  EXPECT_DOUBLE_EQ(t->value(2, 1, 5), 2 * 100 + 1 + 5);
}

TEST(ReadOptions, SegyBytesSurviveProjectAndAutosave) {
  const fs::path dir = tempDir("segyproject");
  const std::string path = (dir / "old.sgy").string();
  writeOddByteSegy(path, 4, 3, 20);
  VolumeReadOptions o;
  o.inlineByte = 9;
  o.crosslineByte = 21;
  MainWindow w;
  w.setInteractive(false);
  w.setAutosavePath(QString::fromStdString((dir / "autosave.swproj").string()));
  ASSERT_TRUE(w.openVolume(QString::fromStdString(path), o)) << w.lastError().toStdString();
  const QString project = QString::fromStdString((dir / "segy.swproj").string());
  ASSERT_TRUE(w.saveProjectTo(project)) << w.lastError().toStdString();
  const ProjectFile saved = loadProject(project.toStdString());
  ASSERT_EQ(saved.volumeOptions.size(), 1u);
  EXPECT_EQ(saved.volumeOptions[0].inlineByte, 9);
  EXPECT_EQ(saved.volumeOptions[0].crosslineByte, 21);
  ASSERT_TRUE(w.autosaveNow());
  EXPECT_EQ(loadProject(w.autosavePath().toStdString()).volumeOptions.at(0).inlineByte, 9);

  // Reopened with the stored bytes (with 189/193 the file is refused, see above).
  for (const QString& p : {project, w.autosavePath()}) {
    MainWindow again;
    again.setInteractive(false);
    ASSERT_TRUE(again.openProject(p)) << again.lastError().toStdString();
    const Volume* t = again.targetVolume();
    ASSERT_NE(t, nullptr);
    EXPECT_EQ(t->nx(), 4);
    EXPECT_EQ(t->ny(), 3);
    EXPECT_EQ(t->nz(), 20);
    EXPECT_DOUBLE_EQ(t->value(2, 1, 5), 2 * 100 + 1 + 5);
    // ... and saved again with them.
    const QString resaved = QString::fromStdString((dir / "resaved.swproj").string());
    ASSERT_TRUE(again.saveProjectTo(resaved)) << again.lastError().toStdString();
    EXPECT_EQ(loadProject(resaved.toStdString()).volumeOptions.at(0).crosslineByte, 21);
  }

  // The same project without the option lines (an old file) cannot read this SEG-Y.
  ProjectFile old = saved;
  old.volumeOptions.clear();
  const QString oldProject = QString::fromStdString((dir / "old.swproj").string());
  saveProject(oldProject.toStdString(), old);
  MainWindow fromOld;
  fromOld.setInteractive(false);
  EXPECT_FALSE(fromOld.openProject(oldProject));
  EXPECT_EQ(fromOld.targetVolume(), nullptr);
}

TEST(ReadOptions, SeriesChoicesComeFromTheFolder) {
  const fs::path dir = tempDir("choices");
  testfixtures::writeDicomSeries(dir / "study", 3, "1.2.3.111", "T1 axial");
  testfixtures::writeDicomSeries(dir / "study" / "sub", 4, "1.2.3.222", "T2 axial");
  const auto two = dicomSeriesChoices(QString::fromStdString((dir / "study").string()));
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[0].uid, "1.2.3.111");
  EXPECT_EQ(two[0].label, "1.2.3.111 'T1 axial' (3 files)");
  EXPECT_EQ(two[1].uid, "1.2.3.222");
  EXPECT_EQ(two[1].label, "1.2.3.222 'T2 axial' (4 files)");
  EXPECT_EQ(dicomSeriesChoices(QString::fromStdString((dir / "study" / "sub").string())).size(), 1u);
  fs::create_directories(dir / "empty");
  EXPECT_THROW(dicomSeriesChoices(QString::fromStdString((dir / "empty").string())), FormatError);
}

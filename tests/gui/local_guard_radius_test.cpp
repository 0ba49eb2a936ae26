// Local Guard Radius (DeformParams::localGuardRadius, not in the thesis) through the window:
// saved in projects as "guard-radius", older projects load with the thesis radius, and the
// checkbox is remembered across sessions like the other parameters.
#include <filesystem>
#include <fstream>

#include <QCheckBox>
#include <QTest>

#include <gtest/gtest.h>

#include "main_window.h"
#include "process_panel.h"
#include "surfwrap/io/project_io.h"
#include "temp_dirs.h"

using namespace surfwrap;
using namespace surfwrap::gui;
namespace fs = std::filesystem;

namespace {
fs::path tempDir(const char* name) { return testdirs::fresh("surfwrap_localguard_", name); }

QCheckBox* box(MainWindow& w, const char* name) {
  auto* c = w.processPanel()->findChild<QCheckBox*>(name);
  EXPECT_NE(c, nullptr) << name;
  return c;
}

void quiet(MainWindow& w) {
  w.setInteractive(false);
  w.setAutosavePath(QString());
}

// The demo with Prevent Intersections and Local Guard Radius on, saved (not run: the
// project then holds no step and loading it starts no run).
QString saveDemoWithLocalRadius(const fs::path& dir) {
  const QString path = QString::fromStdString((dir / "local.swproj").string());
  MainWindow w;
  quiet(w);
  EXPECT_TRUE(w.loadDemo("salt-dome"));
  DeformParams p = w.processPanel()->params();
  p.preventIntersections = true;
  p.localGuardRadius = true;
  w.processPanel()->setParams(p);
  EXPECT_TRUE(w.saveProjectTo(path)) << w.lastError().toStdString();
  return path;
}

QString write(const fs::path& dir, const char* name, const std::string& text) {
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return QString::fromStdString(p.string());
}
}  // namespace

TEST(LocalGuardRadius, ProjectSavedWithItOnLoadsWithItOn) {
  const fs::path dir = tempDir("roundtrip");
  const QString path = saveDemoWithLocalRadius(dir);
  const ProjectFile saved = loadProject(path.toStdString());
  EXPECT_NE(serializeProject(saved).find("param guard-radius local\n"), std::string::npos);
  MainWindow w;
  quiet(w);
  ASSERT_FALSE(box(w, "localGuardRadius")->isChecked());
  ASSERT_TRUE(w.openProject(path)) << w.lastError().toStdString();
  EXPECT_TRUE(box(w, "preventIntersections")->isChecked());
  EXPECT_TRUE(box(w, "localGuardRadius")->isChecked());
  EXPECT_TRUE(box(w, "localGuardRadius")->isEnabled());
  EXPECT_TRUE(w.processPanel()->params().localGuardRadius);
  EXPECT_FALSE(w.isDirty()) << "loading is no change";
  box(w, "localGuardRadius")->setChecked(false);  // the user's click is one
  EXPECT_TRUE(w.isDirty());
}

TEST(LocalGuardRadius, ProjectWithoutTheWordLoadsWithTheThesisRadius) {
  const fs::path dir = tempDir("old");
  std::string text = serializeProject(loadProject(saveDemoWithLocalRadius(dir).toStdString()));
  const auto at = text.find("param guard-radius local\n");
  ASSERT_NE(at, std::string::npos);
  text.erase(at, std::string("param guard-radius local\n").size());  // as written before the word existed
  MainWindow w;
  quiet(w);
  box(w, "localGuardRadius")->setChecked(true);  // the project, not what was shown before, decides
  ASSERT_TRUE(w.openProject(write(dir, "old.swproj", text))) << w.lastError().toStdString();
  EXPECT_TRUE(box(w, "preventIntersections")->isChecked()) << "the other words still apply";
  EXPECT_FALSE(box(w, "localGuardRadius")->isChecked());
  EXPECT_FALSE(w.processPanel()->params().localGuardRadius);
}

TEST(LocalGuardRadius, UnknownGuardRadiusInAProjectIsRefusedByName) {
  const fs::path dir = tempDir("bad");
  std::string text = serializeProject(loadProject(saveDemoWithLocalRadius(dir).toStdString()));
  const auto at = text.find("param guard-radius local\n");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, std::string("param guard-radius local").size(), "param guard-radius wide");
  MainWindow w;
  quiet(w);
  ASSERT_TRUE(w.loadDemo("salt-dome"));
  EXPECT_FALSE(w.openProject(write(dir, "bad.swproj", text)));
  EXPECT_TRUE(w.lastError().contains("guard-radius")) << w.lastError().toStdString();
  EXPECT_TRUE(w.lastError().contains("wide")) << w.lastError().toStdString();
  EXPECT_FALSE(box(w, "localGuardRadius")->isChecked()) << "the failed load changed nothing";
  ASSERT_NE(w.targetVolume(), nullptr);
}

TEST(LocalGuardRadius, IsRememberedAcrossSessions) {
  {
    MainWindow w;
    quiet(w);
    DeformParams p = w.processPanel()->params();
    p.preventIntersections = true;
    p.localGuardRadius = true;
    w.processPanel()->setParams(p);
    w.close();  // closeEvent saves the settings
  }
  MainWindow again;
  quiet(again);
  EXPECT_TRUE(again.processPanel()->params().localGuardRadius);
  EXPECT_TRUE(box(again, "localGuardRadius")->isEnabled());
  // Leave the thesis defaults for the other tests.
  again.processPanel()->setParams(DeformParams{});
  again.close();
}

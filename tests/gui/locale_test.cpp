// A user in a decimal-comma locale (German, French, ...): QApplication switches the C library
// to the environment's locale, and every number of a project, report or Z-grid goes through
// the C library. The real binary, started in de_DE.UTF-8, must write "0.5", not "0,5", and the
// project it saves must load again.
#include <clocale>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <QProcess>

#include <gtest/gtest.h>

#include "file_text.h"
#include "temp_dirs.h"
#include "surfwrap/io/project_io.h"

namespace fs = std::filesystem;

namespace {

// glibc's localedef (Debian package `locales`) builds the locale into a private folder, so the
// test needs no system-wide locale; LOCPATH points the C library there.
fs::path buildGermanLocale(const fs::path& dir) {
  const fs::path out = dir / "de_DE.UTF-8";
  fs::create_directories(dir);
  QProcess p;
  p.start("localedef", {"-i", "de_DE", "-f", "UTF-8", QString::fromStdString(out.string())});
  if (!p.waitForStarted(10000)) return {};
  p.waitForFinished(60000);
  // localedef exits 1 for warnings while still writing the locale; the folder is what counts.
  return fs::exists(out / "LC_NUMERIC") ? out : fs::path();
}

using testfiles::readAll;

}  // namespace

TEST(Locale, ProjectSavedInADecimalCommaLocaleUsesPointsAndLoads) {
  const fs::path dir = testdirs::fresh("surfwrap-gui-locale", "de");
  const fs::path loc = buildGermanLocale(dir / "locales");
  ASSERT_FALSE(loc.empty()) << "localedef could not build de_DE.UTF-8 (Debian package 'locales', in scripts/deps.sh)";
  // The locale really has a decimal comma (else the test below proves nothing).
  {
    const std::string old = std::getenv("LOCPATH") ? std::getenv("LOCPATH") : "";
    ::setenv("LOCPATH", (dir / "locales").c_str(), 1);
    ASSERT_NE(std::setlocale(LC_NUMERIC, "de_DE.UTF-8"), nullptr);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", 0.5);
    std::setlocale(LC_NUMERIC, "C");
    if (old.empty()) ::unsetenv("LOCPATH");
    else ::setenv("LOCPATH", old.c_str(), 1);
    ASSERT_STREQ(buf, "0,5");
  }
  const fs::path project = dir / "de.swproj";
  QProcess gui;
  QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
  env.insert("XDG_DATA_HOME", QString::fromStdString((dir / "data").string()));
  env.insert("XDG_CONFIG_HOME", QString::fromStdString((dir / "config").string()));
  env.insert("LOCPATH", QString::fromStdString((dir / "locales").string()));
  env.insert("LC_ALL", "de_DE.UTF-8");
  env.insert("LANG", "de_DE.UTF-8");
  gui.setProcessEnvironment(env);
  gui.start(SURFWRAP_GUI_PATH, {"--demo", "salt-dome", "--save-project", QString::fromStdString(project.string())});
  ASSERT_TRUE(gui.waitForStarted(30000)) << gui.errorString().toStdString();
  ASSERT_TRUE(gui.waitForFinished(120000)) << "surfwrap-gui did not exit";
  ASSERT_EQ(gui.exitCode(), 0) << gui.readAllStandardError().toStdString();
  const std::string text = readAll(project);
  EXPECT_NE(text.find("param elasticity 0.5\n"), std::string::npos) << text;
  EXPECT_NE(text.find("range 1.2 100\n"), std::string::npos) << text;
  EXPECT_EQ(text.find("0,5"), std::string::npos) << text;
  const surfwrap::ProjectFile p = surfwrap::loadProject(project.string());
  ASSERT_TRUE(p.range.lo == 1.2 && p.range.hi == 100.0);
}

// GoogleTest main for the GUI suite: widgets need one QApplication for the whole run.
// Tests run under xvfb-run (QT_QPA_PLATFORM defaults to xcb there).
#include <QApplication>
#include <QDir>
#include <QSettings>

#include <gtest/gtest.h>

int main(int argc, char** argv) {
  QApplication app(argc, argv);
  // Remembered settings (window geometry, parameters, recent files) must neither leak
  // into nor come from the user's real configuration.
  QApplication::setOrganizationName("SurfaceWrappingTests");
  QApplication::setApplicationName("gui_tests");
  const QString settingsDir = QDir::tempPath() + "/surfwrap-gui-tests-settings";
  QDir(settingsDir).removeRecursively();
  QSettings::setDefaultFormat(QSettings::IniFormat);
  QSettings::setPath(QSettings::IniFormat, QSettings::UserScope, settingsDir);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

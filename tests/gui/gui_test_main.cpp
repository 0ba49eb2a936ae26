// GoogleTest main for the GUI suite: widgets need one QApplication for the whole run.
// Tests run under xvfb-run (QT_QPA_PLATFORM defaults to xcb there).
#include <clocale>

#include <QApplication>
#include <QDir>
#include <QSettings>

#include <gtest/gtest.h>
#include <unistd.h>

int main(int argc, char** argv) {
  // Each test process (ctest runs two at a time) gets its own data folder for autosaves.
  const QByteArray dataHome = (QDir::tempPath() + "/surfwrap-gui-tests-" + QString::number(::getpid()) + "/data").toUtf8();
  qputenv("XDG_DATA_HOME", dataHome);
  QApplication app(argc, argv);
  std::setlocale(LC_NUMERIC, "C");  // as app/gui/main.cpp: numbers in the C locale
  // Remembered settings (window geometry, parameters, recent files) must neither leak
  // into nor come from the user's real configuration.
  QApplication::setOrganizationName("SurfaceWrappingTests");
  QApplication::setApplicationName("gui_tests");
  const QString settingsDir = QDir::tempPath() + "/surfwrap-gui-tests-settings-" + QString::number(::getpid());
  QDir(settingsDir).removeRecursively();
  QSettings::setDefaultFormat(QSettings::IniFormat);
  QSettings::setPath(QSettings::IniFormat, QSettings::UserScope, settingsDir);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

// GoogleTest main for the GUI suite: widgets need one QApplication for the whole run.
// Tests run under xvfb-run (QT_QPA_PLATFORM defaults to xcb there).
#include <QApplication>

#include <gtest/gtest.h>

int main(int argc, char** argv) {
  QApplication app(argc, argv);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

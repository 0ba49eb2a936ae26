// Audit: the unsaved-changes question (MainWindow::maybeSave) was only ever bypassed by
// setInteractive(false). Here it is answered as a user would, through the real dialog.
#include <filesystem>

#include <QApplication>
#include <QMessageBox>
#include <QPushButton>
#include <QSettings>
#include <QTimer>

#include <gtest/gtest.h>
#include <unistd.h>

#include "main_window.h"
#include "surfwrap/io/project_io.h"
#include "modal_answer.h"

using namespace surfwrap;
using namespace surfwrap::gui;
namespace fs = std::filesystem;

namespace {
// Clicks `button` of the next modal question; `asked` tells whether there was one.
void answerNextQuestion(QObject* context, QMessageBox::StandardButton button, bool& asked) {
  asked = false;
  guitest::answerNextMessageBox(context, [&asked, button](QMessageBox* box) {
    if (!box->button(button)) return;
    asked = true;
    box->button(button)->click();
  });
}

void setElasticity(MainWindow& w, double e) {
  DeformParams p = w.processPanel()->params();
  p.elasticity = e;
  w.processPanel()->setParams(p);
}
}  // namespace

TEST(UnsavedChanges, CancelKeepsTheWindowDiscardClosesSaveWritesTheProject) {
  const fs::path dir = fs::temp_directory_path() / ("surfwrap_unsaved_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const QString project = QString::fromStdString((dir / "work.swproj").string());
  {
    MainWindow w;  // interactive: the question is asked
    w.setAutosavePath(QString::fromStdString((dir / "autosave.swproj").string()));
    w.show();
    ASSERT_TRUE(w.loadDemo("sphere", 24));
    ASSERT_TRUE(w.saveProjectTo(project));
    ASSERT_FALSE(w.isDirty());
    setElasticity(w, 0.8);
    ASSERT_TRUE(w.isDirty());

    bool asked = false;
    answerNextQuestion(&w, QMessageBox::Cancel, asked);
    EXPECT_FALSE(w.close());
    EXPECT_TRUE(asked) << "closing with unsaved changes must ask";
    EXPECT_TRUE(w.isVisible());
    EXPECT_TRUE(w.isDirty());

    answerNextQuestion(&w, QMessageBox::Save, asked);
    EXPECT_TRUE(w.close());
    EXPECT_TRUE(asked);
  }
  // Save went to the project's own path (no file dialog) with the changed parameter.
  const ProjectFile saved = loadProject(project.toStdString());
  bool found = false;
  for (const auto& [k, v] : saved.parameters)
    if (k == "elasticity") found = std::stod(v) == 0.8;
  EXPECT_TRUE(found) << "the saved project holds elasticity 0.8";
  {
    MainWindow w;
    w.setAutosavePath(QString::fromStdString((dir / "autosave.swproj").string()));
    w.show();
    ASSERT_TRUE(w.loadDemo("sphere", 24));
    setElasticity(w, 0.5);  // the default again (this window's settings are written on close)
    setElasticity(w, 0.3);
    setElasticity(w, 0.5);
    ASSERT_TRUE(w.isDirty());
    bool asked = false;
    answerNextQuestion(&w, QMessageBox::Discard, asked);
    EXPECT_TRUE(w.close());
    EXPECT_TRUE(asked);
  }
  // Nothing was written on Discard.
  EXPECT_EQ(std::stod([&] {
              for (const auto& [k, v] : loadProject(project.toStdString()).parameters)
                if (k == "elasticity") return v;
              return std::string("nan");
            }()),
            0.8);
  QSettings().remove("params");  // the closes wrote settings: leave none for other tests
  fs::remove_all(dir);
}

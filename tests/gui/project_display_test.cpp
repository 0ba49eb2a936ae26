// Display options (thesis C.1 display options, C.6 Show Intersections / Highlight Fixed
// Vertices) are part of a project: set through the Data List's widgets, saved, and shown
// again after reopening; a project saved before they were stored opens with the defaults.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <QApplication>
#include <QCheckBox>
#include <QColorDialog>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QPushButton>
#include <QSignalSpy>
#include <QSlider>
#include <QTest>
#include <QTimer>
#include <QTreeWidget>

#include <gtest/gtest.h>

#include "file_text.h"
#include "main_window.h"
#include "surfwrap/io/project_io.h"
#include "temp_dirs.h"

using namespace surfwrap;
using namespace surfwrap::gui;
namespace fs = std::filesystem;

namespace {

fs::path tempDir(const char* name) { return testdirs::fresh("surfwrap_display_", name); }
QString qs(const fs::path& p) { return QString::fromStdString(p.string()); }

template <class W>
W* widget(MainWindow& w, const char* name) {
  W* found = w.findChild<W*>(name);
  EXPECT_NE(found, nullptr) << name;
  return found;
}

// Selects the Data List item named `name`, as a click on it does.
QTreeWidgetItem* select(MainWindow& w, const QString& name) {
  const auto items = w.dataList()->findItems(name, Qt::MatchExactly | Qt::MatchRecursive);
  EXPECT_EQ(items.size(), 1) << name.toStdString();
  if (items.size() != 1) return nullptr;
  w.dataList()->setCurrentItem(items[0]);
  return items[0];
}

bool waitForRun(QSignalSpy& done) {
  const bool finished = done.count() == 1 || done.wait(60000);
  EXPECT_TRUE(finished) << "run did not finish";
  return finished && done.at(0).at(0).toBool();
}

// Picks `colour` in the next colour dialog (polled inside its own event loop) and accepts.
void answerColourDialog(QObject* context, QColor colour) {
  auto* timer = new QTimer(context);
  timer->setInterval(50);
  QObject::connect(timer, &QTimer::timeout, context, [timer, colour, waited = 0]() mutable {
    waited += 50;
    auto* dialog = qobject_cast<QColorDialog*>(QApplication::activeModalWidget());
    if (!dialog && waited < 20000) return;
    timer->stop();
    timer->deleteLater();
    if (!dialog) return;
    dialog->setCurrentColor(colour);
    dialog->accept();
  });
  timer->start();
}

using testfiles::readAll;

}  // namespace

TEST(ProjectDisplayWindow, DisplayOptionsSurviveSaveAndReopen) {
  const fs::path dir = tempDir("roundtrip");
  const QString project = qs(dir / "display.swproj"), again = qs(dir / "again.swproj"), ply = qs(dir / "result.ply");
  {
    MainWindow w;
    w.setInteractive(false);
    w.resize(1400, 900);
    w.show();
    ASSERT_TRUE(QTest::qWaitForWindowExposed(&w));
    ASSERT_TRUE(w.loadDemo("sphere"));
    QSignalSpy done(&w, &MainWindow::runFinished);
    ASSERT_TRUE(w.startRun()) << w.lastError().toStdString();
    ASSERT_TRUE(waitForRun(done)) << w.lastError().toStdString();
    ASSERT_TRUE(w.exportMesh(ply));
    ASSERT_TRUE(w.importMesh(ply));

    // The volume: colour map, clip range, a slice moved, one slice hidden.
    ASSERT_NE(select(w, "Demo: sphere"), nullptr);
    widget<QComboBox>(w, "colormap")->setCurrentIndex(2);  // Hot
    widget<QDoubleSpinBox>(w, "clipLow")->setValue(2.5);
    widget<QDoubleSpinBox>(w, "clipHigh")->setValue(7.25);
    widget<QSlider>(w, "slice1")->setValue(10);
    widget<QCheckBox>(w, "sliceShown2")->setChecked(false);

    // The wrapped mesh: C.6's two options and the surface options, its colour from the dialog.
    ASSERT_NE(select(w, "Wrapped Mesh"), nullptr);
    widget<QCheckBox>(w, "highlightFixed")->setChecked(true);
    widget<QCheckBox>(w, "showIntersections")->setChecked(true);
    widget<QCheckBox>(w, "meshWireframe")->setChecked(true);
    widget<QDoubleSpinBox>(w, "meshOpacity")->setValue(0.45);
    widget<QDoubleSpinBox>(w, "meshSpecular")->setValue(0.8);
    answerColourDialog(&w, QColor(10, 200, 30));
    widget<QPushButton>(w, "meshColour")->click();

    // The basis, hidden by the run: ticked again, drawn as a surface, half transparent.
    QTreeWidgetItem* basis = select(w, "Bounding Mesh");
    ASSERT_NE(basis, nullptr);
    EXPECT_EQ(basis->checkState(0), Qt::Unchecked);
    basis->setCheckState(0, Qt::Checked);
    widget<QCheckBox>(w, "meshWireframe")->setChecked(false);
    widget<QDoubleSpinBox>(w, "meshOpacity")->setValue(0.3);

    // The imported mesh: coloured by its distance to the wrapped mesh (which exists again
    // only after the re-run on open), and hidden.
    QTreeWidgetItem* imported = select(w, "result.ply");
    ASSERT_NE(imported, nullptr);
    auto* distance = widget<QComboBox>(w, "distanceTo");
    const int wrappedIndex = distance->findText("Wrapped Mesh");
    ASSERT_GE(wrappedIndex, 0);
    distance->setCurrentIndex(wrappedIndex);
    emit distance->activated(wrappedIndex);
    widget<QDoubleSpinBox>(w, "meshSpecular")->setValue(0.55);
    imported->setCheckState(0, Qt::Unchecked);

    EXPECT_TRUE(w.isDirty()) << "display options are saved, so changing them is an unsaved change";
    ASSERT_TRUE(w.saveProjectTo(project)) << w.lastError().toStdString();
  }
  const ProjectFile saved = loadProject(project.toStdString());
  ASSERT_EQ(saved.volumeDisplay.size(), 1u);
  EXPECT_TRUE(saved.wrappedDisplay.colour == (std::array<std::uint8_t, 3>{10, 200, 30}));

  MainWindow w;
  w.setInteractive(false);
  w.resize(1400, 900);
  w.show();
  ASSERT_TRUE(QTest::qWaitForWindowExposed(&w));
  QSignalSpy done(&w, &MainWindow::runFinished);
  ASSERT_TRUE(w.openProject(project)) << w.lastError().toStdString();
  ASSERT_TRUE(waitForRun(done)) << w.lastError().toStdString();
  SceneView* view = w.sceneView();

  // What the user sees in the display options of each item, and in the 3D view.
  QTreeWidgetItem* volume = select(w, "Demo: sphere");
  ASSERT_NE(volume, nullptr);
  EXPECT_EQ(widget<QComboBox>(w, "colormap")->currentText(), "Hot");
  EXPECT_DOUBLE_EQ(widget<QDoubleSpinBox>(w, "clipLow")->value(), 2.5);
  EXPECT_DOUBLE_EQ(widget<QDoubleSpinBox>(w, "clipHigh")->value(), 7.25);
  EXPECT_EQ(widget<QSlider>(w, "slice1")->value(), 10);
  EXPECT_TRUE(widget<QCheckBox>(w, "sliceShown0")->isChecked());
  EXPECT_FALSE(widget<QCheckBox>(w, "sliceShown2")->isChecked());
  EXPECT_EQ(volume->checkState(0), Qt::Checked);

  ASSERT_NE(select(w, "Wrapped Mesh"), nullptr);
  EXPECT_TRUE(widget<QCheckBox>(w, "highlightFixed")->isChecked());
  EXPECT_TRUE(widget<QCheckBox>(w, "showIntersections")->isChecked());
  EXPECT_TRUE(widget<QCheckBox>(w, "meshWireframe")->isChecked());
  EXPECT_DOUBLE_EQ(widget<QDoubleSpinBox>(w, "meshOpacity")->value(), 0.45);
  EXPECT_DOUBLE_EQ(widget<QDoubleSpinBox>(w, "meshSpecular")->value(), 0.8);
  EXPECT_TRUE(view->meshWireframe(w.wrappedMeshViewId()));
  EXPECT_DOUBLE_EQ(view->meshOpacity(w.wrappedMeshViewId()), 0.45);
  EXPECT_DOUBLE_EQ(view->meshSpecular(w.wrappedMeshViewId()), 0.8);

  QTreeWidgetItem* basis = select(w, "Bounding Mesh");
  ASSERT_NE(basis, nullptr);
  EXPECT_EQ(basis->checkState(0), Qt::Checked) << "the saved tick, not the run's default";
  EXPECT_FALSE(widget<QCheckBox>(w, "meshWireframe")->isChecked());
  EXPECT_FALSE(view->meshWireframe(w.basisMeshViewId()));
  EXPECT_DOUBLE_EQ(view->meshOpacity(w.basisMeshViewId()), 0.3);

  QTreeWidgetItem* imported = select(w, "result.ply");
  ASSERT_NE(imported, nullptr);
  EXPECT_EQ(imported->checkState(0), Qt::Unchecked);
  EXPECT_EQ(widget<QComboBox>(w, "distanceTo")->currentText(), "Wrapped Mesh");
  EXPECT_DOUBLE_EQ(view->meshSpecular(w.importedMeshViewId(ply)), 0.55);

  // Everything else (the colour, the exact values) as saved: the reopened window saves the
  // same display options.
  ASSERT_TRUE(w.saveProjectTo(again));
  const ProjectFile resaved = loadProject(again.toStdString());
  EXPECT_EQ(resaved.volumeDisplay, saved.volumeDisplay);
  EXPECT_EQ(resaved.meshDisplay, saved.meshDisplay);
  EXPECT_EQ(resaved.basisDisplay, saved.basisDisplay);
  EXPECT_EQ(resaved.wrappedDisplay, saved.wrappedDisplay);
}

TEST(ProjectDisplayWindow, ProjectWithoutDisplayOptionsOpensWithTheDefaults) {
  const fs::path dir = tempDir("old");
  const QString project = qs(dir / "new.swproj"), old = qs(dir / "old.swproj");
  {
    MainWindow w;
    w.setInteractive(false);
    ASSERT_TRUE(w.loadDemo("sphere"));
    ASSERT_NE(select(w, "Bounding Mesh"), nullptr);
    widget<QDoubleSpinBox>(w, "meshOpacity")->setValue(0.2);
    ASSERT_NE(select(w, "Demo: sphere"), nullptr);
    widget<QComboBox>(w, "colormap")->setCurrentIndex(1);
    ASSERT_TRUE(w.saveProjectTo(project));
  }
  // The same project as written before display options were stored: no "display" lines.
  std::istringstream in(readAll(project.toStdString()));
  std::ofstream out(old.toStdString());
  int dropped = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("display ", 0) == 0) {
      ++dropped;
      continue;
    }
    out << line << '\n';
  }
  out.close();
  ASSERT_GT(dropped, 0);

  MainWindow w;
  w.setInteractive(false);
  ASSERT_TRUE(w.openProject(old)) << w.lastError().toStdString();
  ASSERT_NE(select(w, "Demo: sphere"), nullptr);
  EXPECT_EQ(widget<QComboBox>(w, "colormap")->currentText(), "Gray");
  for (int a = 0; a < 3; ++a) EXPECT_TRUE(widget<QCheckBox>(w, QString("sliceShown%1").arg(a).toUtf8().constData())->isChecked());
  QTreeWidgetItem* basis = select(w, "Bounding Mesh");
  ASSERT_NE(basis, nullptr);
  EXPECT_EQ(basis->checkState(0), Qt::Checked);
  EXPECT_TRUE(widget<QCheckBox>(w, "meshWireframe")->isChecked()) << "a basis is drawn as wireframe by default";
  EXPECT_DOUBLE_EQ(widget<QDoubleSpinBox>(w, "meshOpacity")->value(), 1.0);
  EXPECT_DOUBLE_EQ(w.sceneView()->meshOpacity(w.basisMeshViewId()), 1.0);
  EXPECT_FALSE(w.isDirty());
}

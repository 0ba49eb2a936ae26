// The main window on the built-in demo: Run off the UI thread, scrubbing cached steps,
// the screenshot, and project save/load through the window.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <QApplication>
#include <QSignalSpy>
#include <QTest>

#include <gtest/gtest.h>
#include <unistd.h>

#include "temp_dirs.h"
#include "main_window.h"
#include "surfwrap/io/project_io.h"

using namespace surfwrap;
using namespace surfwrap::gui;
namespace fs = std::filesystem;

namespace {

fs::path tempDir(const char* name) { return testdirs::fresh("surfwrap_gui_", name); }

// Opens the demo in a shown window and runs wrapping to the end.
struct DemoWindow {
  MainWindow w;
  bool ok = false;
  explicit DemoWindow(bool run = true) {
    w.setInteractive(false);
    w.resize(1400, 900);
    w.show();
    EXPECT_TRUE(QTest::qWaitForWindowExposed(&w));
    ok = w.loadDemo("salt-dome");
    EXPECT_TRUE(ok);
    if (!run || !ok) return;
    QSignalSpy done(&w, &MainWindow::runFinished);
    EXPECT_TRUE(w.startRun()) << w.lastError().toStdString();
    EXPECT_TRUE(w.isRunning() || done.count() == 1);
    ok = done.count() == 1 || done.wait(60000);
    EXPECT_TRUE(ok) << "run did not finish";
    ok = ok && done.at(0).at(0).toBool();
    EXPECT_TRUE(ok) << w.lastError().toStdString();
  }
};

double maxDifference(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b) {
  if (a.size() != b.size()) return 1e30;
  double m = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, double(glm::length(a[i] - b[i])));
  return m;
}

}  // namespace

TEST(MainWindow, DemoOpensWithBasisAndRunIsEnabled) {
  DemoWindow d(false);
  ASSERT_TRUE(d.ok);
  ASSERT_NE(d.w.targetVolume(), nullptr);
  EXPECT_NE(d.w.basisMeshViewId(), 0) << "the demo must be runnable without painting";
  EXPECT_EQ(d.w.session(), nullptr);
  EXPECT_FALSE(d.w.processPanel()->findChild<QWidget*>("stepsSlider")->isEnabled());
  EXPECT_TRUE(d.w.processPanel()->findChild<QWidget*>("runButton")->isEnabled());
}

TEST(MainWindow, RunThenScrubChangesTheDisplayedMesh) {
  DemoWindow d;
  ASSERT_TRUE(d.ok);
  const WrapSession* s = d.w.session();
  ASSERT_NE(s, nullptr);
  ASSERT_GE(s->stepCount(), 4u);
  auto* panel = d.w.processPanel();
  EXPECT_TRUE(panel->findChild<QWidget*>("stepsSlider")->isEnabled());
  EXPECT_TRUE(panel->findChild<QWidget*>("tightenButton")->isEnabled());
  const int id = d.w.wrappedMeshViewId();
  ASSERT_NE(id, 0);

  const int last = int(s->stepCount()) - 1;
  std::vector<std::vector<glm::vec3>> shown;
  for (int step : {0, last / 2, last}) {
    panel->setCurrentStep(step);
    QApplication::processEvents();
    shown.push_back(d.w.sceneView()->meshPointsForTest(id));
    // What VTK holds is exactly the cached state (no recomputation, no drift).
    std::vector<glm::vec3> cached;
    s->positionsAt(std::size_t(step), cached);
    EXPECT_EQ(maxDifference(shown.back(), cached), 0.0) << "step " << step;
  }
  EXPECT_GT(maxDifference(shown[0], shown[1]), 0.5) << "step 0 vs middle";
  EXPECT_GT(maxDifference(shown[1], shown[2]), 1e-3) << "middle vs last";
  EXPECT_GT(maxDifference(shown[0], shown[2]), 0.5) << "step 0 vs last";
  EXPECT_GE(d.w.lastScrubMs(), 0.0) << "the timed frame after a slider change was rendered";
}

TEST(MainWindow, TightenAppendsAStep) {
  DemoWindow d;
  ASSERT_TRUE(d.ok);
  const std::size_t before = d.w.session()->stepCount();
  d.w.processPanel()->setCurrentStep(int(before) - 1);
  ASSERT_TRUE(d.w.tighten());
  EXPECT_EQ(d.w.session()->stepCount(), before + 1);
  EXPECT_EQ(d.w.processPanel()->currentStep(), int(before));
}

TEST(MainWindow, ScreenshotIsNotBlankAndShowsTheMesh) {
  DemoWindow d;
  ASSERT_TRUE(d.ok);
  d.w.setSlicePositions(-1, -1, -1);  // only the mesh in front of the background
  d.w.sceneView()->resetCamera();
  QApplication::processEvents();
  const QImage img = d.w.composeScreenshot();
  ASSERT_FALSE(img.isNull());
  // Not blank: the grey levels vary.
  double sum = 0, sum2 = 0;
  const int n = img.width() * img.height();
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) {
      const double g = qGray(img.pixel(x, y));
      sum += g;
      sum2 += g * g;
    }
  const double variance = sum2 / n - (sum / n) * (sum / n);
  EXPECT_GT(variance, 100.0);

  // The mesh centre projects onto mesh pixels; a far corner of the view is background.
  SceneView* v = d.w.sceneView();
  const QImage frame = v->renderToImage();
  const auto centre = d.w.shownMeshCentre();
  ASSERT_TRUE(centre.has_value());
  const QPoint p = v->projectWorld(*centre);
  ASSERT_TRUE(QRect(QPoint(0, 0), frame.size()).contains(p));
  const QColor bg = v->background();
  auto differs = [&](QColor c) {
    return std::abs(c.red() - bg.red()) + std::abs(c.green() - bg.green()) + std::abs(c.blue() - bg.blue()) > 30;
  };
  EXPECT_TRUE(differs(frame.pixelColor(p))) << "pixel under the mesh looks like background";
  EXPECT_FALSE(differs(frame.pixelColor(frame.width() - 3, 3))) << "top-right corner should be background";
  // The composed window holds the same 3D frame at the view's position.
  const QPoint at = v->mapTo(&d.w, p);
  EXPECT_TRUE(differs(img.pixelColor(at)));
}

TEST(MainWindow, HighlightFixedColoursVertices) {
  DemoWindow d;
  ASSERT_TRUE(d.ok);
  d.w.setSlicePositions(-1, -1, -1);
  d.w.sceneView()->resetCamera();
  const auto centre = d.w.shownMeshCentre();
  ASSERT_TRUE(centre);
  const QPoint p = d.w.sceneView()->projectWorld(*centre);
  const QColor plain = d.w.sceneView()->renderToImage().pixelColor(p);
  d.w.setHighlightFixed(true);
  const QColor red = d.w.sceneView()->renderToImage().pixelColor(p);
  // The converged demo is almost all fixed: the yellow pixel (green >> blue) turns light or
  // dark red (green ~ blue, red dominant).
  EXPECT_GT(plain.green() - plain.blue(), 30) << plain.name().toStdString();
  EXPECT_LT(std::abs(red.green() - red.blue()), 15);
  EXPECT_GT(red.red(), red.green() + 20)
      << "plain " << plain.name().toStdString() << " highlighted " << red.name().toStdString();
}

TEST(MainWindow, ProjectRoundTripRestoresParametersBasisAndStep) {
  const fs::path dir = tempDir("project_roundtrip");
  const QString path = QString::fromStdString((dir / "demo.swproj").string());
  int savedStep = 0;
  std::size_t basisVertices = 0;
  {
    DemoWindow d;
    ASSERT_TRUE(d.ok);
    auto* panel = d.w.processPanel();
    savedStep = std::max(1, panel->stepCount() / 3);
    panel->setCurrentStep(savedStep);
    DeformParams p = panel->params();
    p.elasticity = 0.35;
    p.permeability = 0.6;
    panel->setParams(p);
    panel->setTargetRanges(TargetRange{1.3, 100.0}, TargetRange{-100.0, -1.3});
    basisVertices = d.w.session()->basis().vertexCount();
    ASSERT_TRUE(d.w.saveProjectTo(path)) << d.w.lastError().toStdString();
    EXPECT_FALSE(d.w.isDirty());
  }
  MainWindow w2;
  w2.setInteractive(false);
  w2.show();
  QSignalSpy done(&w2, &MainWindow::runFinished);
  ASSERT_TRUE(w2.openProject(path)) << w2.lastError().toStdString();
  ASSERT_TRUE(done.count() == 1 || done.wait(60000)) << "the saved step is restored by re-running";
  EXPECT_DOUBLE_EQ(w2.processPanel()->params().elasticity, 0.35);
  EXPECT_DOUBLE_EQ(w2.processPanel()->params().permeability, 0.6);
  const Classifier c = w2.processPanel()->classifier();
  EXPECT_DOUBLE_EQ(c.first().lo, 1.3);
  ASSERT_TRUE(c.second().has_value());
  EXPECT_DOUBLE_EQ(c.second()->hi, -1.3);
  ASSERT_NE(w2.session(), nullptr);
  EXPECT_EQ(w2.session()->basis().vertexCount(), basisVertices);
  EXPECT_EQ(w2.processPanel()->currentStep(), savedStep);
}

TEST(MainWindow, FailedProjectLoadChangesNothing) {
  const fs::path dir = tempDir("project_bad");
  DemoWindow d;
  ASSERT_TRUE(d.ok);
  const QString good = QString::fromStdString((dir / "good.swproj").string());
  ASSERT_TRUE(d.w.saveProjectTo(good));
  const std::size_t steps = d.w.session()->stepCount();
  const int step = d.w.processPanel()->currentStep();
  const double elasticity = d.w.processPanel()->params().elasticity;

  // A project whose volume does not exist, one that is truncated, one with a bad parameter.
  std::string text = serializeProject(loadProject(good.toStdString()));
  auto write = [&](const char* name, const std::string& content) {
    const fs::path p = dir / name;
    std::ofstream(p) << content;
    return QString::fromStdString(p.string());
  };
  const std::string missingVolume = "surfwrap-project 1\nvolume /nonexistent/x.nii.gz\nrange 0 1\ncells 0 0\nbasis 0 0\nend\n";
  const std::string truncated = text.substr(0, text.size() / 2);
  std::string badParam = text;
  {
    const auto at = badParam.find("param elasticity");
    badParam.replace(at, badParam.find('\n', at) - at, "param elasticity 7");  // out of 0..1
  }
  for (const QString& bad : {write("missing.swproj", missingVolume), write("trunc.swproj", truncated),
                             write("param.swproj", badParam), write("empty.swproj", "")}) {
    EXPECT_FALSE(d.w.openProject(bad)) << bad.toStdString();
    EXPECT_FALSE(d.w.lastError().isEmpty());
    ASSERT_NE(d.w.session(), nullptr) << "the current session survives " << bad.toStdString();
    EXPECT_EQ(d.w.session()->stepCount(), steps);
    EXPECT_EQ(d.w.processPanel()->currentStep(), step);
    EXPECT_DOUBLE_EQ(d.w.processPanel()->params().elasticity, elasticity);
    ASSERT_NE(d.w.targetVolume(), nullptr);
  }
  // The good project file itself was not touched by the failed loads.
  EXPECT_EQ(serializeProject(loadProject(good.toStdString())), text);
}

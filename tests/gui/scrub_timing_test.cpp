// Scrubbing a ~200k-vertex wrap with the Wrapping Steps slider (issue 6 "Speed", thesis
// C.5.6): the user's keys and a drag-like jump on the real slider, each showing that cached
// state in one rendered frame. The path is positionsAt (a copy out of the cache) ->
// vtkPoints -> Modified -> render; what keeps it fast is asserted (no step recomputed, only
// the positions change, one frame per slider change), the time is logged, not asserted (no
// timed assertions in unit tests).
#include <algorithm>
#include <cstdio>
#include <functional>
#include <string>

#include <QApplication>
#include <QSignalSpy>
#include <QSlider>
#include <QSpinBox>
#include <QTest>

#include <gtest/gtest.h>

#include "main_window.h"
#include "mesh_tools.h"
#include "scene_view.h"

using namespace surfwrap;
using namespace surfwrap::gui;

TEST(ScrubTiming, TwoHundredThousandVertexMesh) {
  MainWindow w;
  w.setInteractive(false);
  w.resize(1400, 900);
  w.show();
  ASSERT_TRUE(QTest::qWaitForWindowExposed(&w));
  ASSERT_TRUE(w.loadDemo("sphere", 100)) << w.lastError().toStdString();
  // A bounding box of 183 x 183 edges per face at half-voxel spacing around the sphere, and
  // a short run: enough cached states to scrub.
  const TriMesh box = makeBoxMesh({4, 4, 4}, {95.5f, 95.5f, 95.5f}, 0.5f);
  ASSERT_GE(box.vertexCount(), 200000u);
  w.setBasis(box, 0, "Scrub test box");
  ProcessPanel* panel = w.processPanel();
  DeformParams params = panel->params();
  params.maxSteps = 6;
  panel->setParams(params);
  QSignalSpy done(&w, &MainWindow::runFinished);
  ASSERT_TRUE(w.startRun()) << w.lastError().toStdString();
  ASSERT_TRUE(done.count() == 1 || done.wait(60000)) << "run did not finish";
  ASSERT_TRUE(done.at(0).at(0).toBool()) << w.lastError().toStdString();
  const WrapSession* session = w.session();
  ASSERT_NE(session, nullptr);
  const std::size_t steps = session->stepCount();
  ASSERT_GE(steps, 5u);
  const int last = int(steps) - 1;

  auto* slider = panel->findChild<QSlider*>("stepsSlider");
  auto* spin = panel->findChild<QSpinBox*>("stepsSpin");
  ASSERT_NE(slider, nullptr);
  ASSERT_NE(spin, nullptr);
  ASSERT_TRUE(slider->isEnabled());
  ASSERT_EQ(slider->value(), last) << "Run shows its last state";
  slider->setFocus();
  SceneView* view = w.sceneView();
  const int id = w.wrappedMeshViewId();
  ASSERT_NE(id, 0);

  struct Move {
    const char* what;
    std::function<void()> act;
    int expected;
  };
  const std::vector<Move> moves{
      {"Home", [&] { QTest::keyClick(slider, Qt::Key_Home); }, 0},
      {"Right", [&] { QTest::keyClick(slider, Qt::Key_Right); }, 1},
      {"Right", [&] { QTest::keyClick(slider, Qt::Key_Right); }, 2},
      {"End", [&] { QTest::keyClick(slider, Qt::Key_End); }, last},
      {"Left", [&] { QTest::keyClick(slider, Qt::Key_Left); }, last - 1},
      {"drag to the middle", [&] { slider->setValue(last / 2); }, last / 2},
  };
  std::vector<double> ms;
  std::vector<glm::vec3> cached;
  for (const Move& m : moves) {
    const std::vector<glm::vec3> before = view->meshPointsForTest(id);
    QSignalSpy frames(view, &SceneView::frameRendered);
    m.act();
    ASSERT_TRUE(frames.count() > 0 || frames.wait(10000)) << "no frame after " << m.what;
    // The slider and the spin box show the step, the 3D view shows that cached state.
    EXPECT_EQ(slider->value(), m.expected) << m.what;
    EXPECT_EQ(spin->value(), m.expected) << m.what;
    EXPECT_EQ(panel->currentStep(), m.expected) << m.what;
    session->positionsAt(std::size_t(m.expected), cached);
    const std::vector<glm::vec3> shown = view->meshPointsForTest(id);
    ASSERT_EQ(shown.size(), box.vertexCount()) << "same mesh, only the positions change";
    EXPECT_TRUE(shown == cached) << m.what << ": the view does not show step " << m.expected;
    EXPECT_FALSE(shown == before) << m.what << ": the shown step did not change";
    // The fast path: one frame, from the cache; nothing is recomputed.
    EXPECT_EQ(frames.count(), 1) << m.what;
    EXPECT_EQ(session->stepCount(), steps) << m.what;
    EXPECT_FALSE(w.isRunning());
    EXPECT_GE(w.lastScrubMs(), 0.0) << "the slider change to frame time is measured";
    ms.push_back(w.lastScrubMs());
  }
  // For comparison: frames with unchanged data (pure llvmpipe rasterisation).
  std::vector<double> still;
  for (int r = 0; r < 3; ++r) {
    QSignalSpy frames(view, &SceneView::frameRendered);
    view->requestTimedFrame();
    ASSERT_TRUE(frames.wait(10000));
    still.push_back(frames.at(0).at(0).toDouble());
  }
  std::sort(still.begin(), still.end());
  std::printf("[scrub timing] re-render without changes: median %.1f ms\n", still[still.size() / 2]);
  std::sort(ms.begin(), ms.end());
  const double median = ms[ms.size() / 2];
  std::printf("[scrub timing] %zu vertices, %zu triangles: slider change to rendered frame median %.1f ms, "
              "min %.1f ms, max %.1f ms (Xvfb/llvmpipe, 1400x900 window)\n",
              box.vertexCount(), box.triangleCount(), median, ms.front(), ms.back());
  RecordProperty("vertices", int(box.vertexCount()));
  RecordProperty("median_ms", std::to_string(median));
}

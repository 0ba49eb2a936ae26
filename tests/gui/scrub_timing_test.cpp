// Slider change to rendered frame on a ~200k-vertex mesh (issue 6 "Speed"). The steps
// slider path is: positionsAt (a copy out of the cache) -> vtkPoints -> Modified -> render.
// This logs the time under Xvfb/llvmpipe; it asserts only that every frame was rendered
// with the new positions (no timed assertion in unit tests).
#include <algorithm>
#include <chrono>
#include <cstdio>

#include <QApplication>
#include <QSignalSpy>
#include <QTest>

#include <gtest/gtest.h>

#include "mesh_tools.h"
#include "scene_view.h"

using namespace surfwrap;
using namespace surfwrap::gui;

TEST(ScrubTiming, TwoHundredThousandVertexMesh) {
  const TriMesh mesh = makeBoxMesh({0, 0, 0}, {183, 183, 183}, 1.0f);
  ASSERT_GE(mesh.vertexCount(), 200000u);
  // Cached states: the box shrunk step by step towards its centre.
  const int steps = 7;
  std::vector<std::vector<glm::vec3>> cache(steps);
  for (int s = 0; s < steps; ++s) {
    cache[s] = mesh.positions;
    const float f = 1.0f - 0.03f * float(s);
    for (auto& p : cache[s]) p = glm::vec3(91.5f) + (p - glm::vec3(91.5f)) * f;
  }
  SceneView view;
  view.resize(1000, 800);
  view.show();
  ASSERT_TRUE(QTest::qWaitForWindowExposed(&view));
  const int id = view.addMesh(mesh, glm::dmat4(1.0), QColor(240, 200, 80));
  view.resetCamera();
  view.renderNow();

  QSignalSpy frames(&view, &SceneView::frameRendered);
  std::vector<double> ms;
  std::vector<glm::vec3> shown;
  for (int s = 1; s < steps; ++s) {
    const auto t0 = std::chrono::steady_clock::now();
    view.requestTimedFrame();
    shown = cache[s];  // positionsAt: copy the cached state
    view.setMeshPositions(id, shown);
    ASSERT_TRUE(frames.wait(10000)) << "no frame after step " << s;
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    const auto pts = view.meshPointsForTest(id);
    ASSERT_EQ(pts.size(), cache[s].size());
    EXPECT_EQ(pts[12345], cache[s][12345]);
  }
  // For comparison: a frame with unchanged data (pure llvmpipe rasterisation).
  std::vector<double> still;
  for (int r = 0; r < 3; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    view.requestTimedFrame();
    ASSERT_TRUE(frames.wait(10000));
    still.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(still.begin(), still.end());
  std::printf("[scrub timing] re-render without changes: median %.1f ms\n", still[still.size() / 2]);
  std::sort(ms.begin(), ms.end());
  const double median = ms[ms.size() / 2];
  std::printf("[scrub timing] %zu vertices, %zu triangles: slider change to rendered frame median %.1f ms, "
              "min %.1f ms, max %.1f ms (Xvfb/llvmpipe, 1000x800)\n",
              mesh.vertexCount(), mesh.triangleCount(), median, ms.front(), ms.back());
  RecordProperty("vertices", int(mesh.vertexCount()));
  RecordProperty("median_ms", std::to_string(median));
}

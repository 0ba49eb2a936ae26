// Mesh Painter window (thesis 3.5.1-3.5.2, C.3): strokes paint only inside the slab and only
// in range, the out-of-range cues, the keys of C.3.2, undo/redo, Done, resolution change,
// display volume, and a screenshot checked not blank. Driven through real Qt events.
#include <QAction>
#include <QCheckBox>
#include <QApplication>
#include <QComboBox>
#include <QDir>
#include <QElapsedTimer>
#include <QKeyEvent>
#include <QMouseEvent>
#include <QScrollArea>
#include <QSet>
#include <QSignalSpy>
#include <QTest>
#include <QToolButton>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "painter/histogram_palette.h"
#include "painter/mesh_painter_window.h"
#include "painter/range_slider.h"
#include "painter/slice_view.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/painter/painter_model.h"

using surfwrap::painter::Orientation;

namespace {

void sendMouse(QWidget* w, QEvent::Type type, QPointF pos, Qt::MouseButton button, Qt::MouseButtons buttons,
               Qt::KeyboardModifiers mods = Qt::NoModifier) {
  QMouseEvent e(type, pos, w->mapToGlobal(pos), button, buttons, mods);
  QApplication::sendEvent(w, &e);
}

// A mouse stroke from a to b with `moves` intermediate positions, button held.
void stroke(QWidget* w, QPointF a, QPointF b, int moves = 12, Qt::KeyboardModifiers mods = Qt::NoModifier) {
  sendMouse(w, QEvent::MouseButtonPress, a, Qt::LeftButton, Qt::LeftButton, mods);
  for (int i = 1; i <= moves; ++i)
    sendMouse(w, QEvent::MouseMove, a + (b - a) * (double(i) / moves), Qt::NoButton, Qt::LeftButton, mods);
  sendMouse(w, QEvent::MouseButtonRelease, b, Qt::LeftButton, Qt::NoButton, mods);
}

void sendKey(QWidget* w, QEvent::Type type, int key, Qt::KeyboardModifiers mods = Qt::NoModifier) {
  QKeyEvent e(type, key, mods);
  QApplication::sendEvent(w, &e);
}

// 48 x 40 x 30 voxels: background 50, a ball of 200 in the middle (the target).
surfwrap::Volume makeBall() {
  surfwrap::Volume v(surfwrap::Dims{48, 40, 30}, surfwrap::VoxelType::UInt8);
  for (int k = 0; k < 30; ++k)
    for (int j = 0; j < 40; ++j)
      for (int i = 0; i < 48; ++i) {
        const double d = std::hypot(i - 24.0, j - 20.0, (k - 15.0) * 1.2);
        v.setValue(i, j, k, d < 11.0 ? 200.0 : 50.0);
      }
  v.axes()[0] = {100, 1, "Inline", ""};
  v.axes()[1] = {500, 2, "Crossline", ""};
  v.axes()[2] = {0, 4, "Time", "ms"};
  v.isSeismic = true;
  return v;
}

// Painted cells per k slice (cell size 1: cell = voxel).
std::vector<std::int64_t> paintPerSlice(const surfwrap::painter::PainterModel& m) {
  std::vector<std::int64_t> n(std::size_t(m.dims().nz), 0);
  for (std::int64_t k = 0; k < m.dims().nz; ++k)
    n[std::size_t(k)] = m.sliceCells(Orientation::Time, int(k)).countNonZero();
  return n;
}

class PainterWindowTest : public ::testing::Test {
protected:
  PainterWindowTest() : volume(makeBall()), window(volume, surfwrap::Classifier({150, 255})) {}
  void SetUp() override {
    window.setConfirmHandler([this](const QString&) { return confirmAnswer; });
    window.show();
    ASSERT_TRUE(QTest::qWaitForWindowExposed(&window));
    window.activateWindow();
    (void)QTest::qWaitForWindowActive(&window, 2000);
    model().setOrientation(Orientation::Time);
    model().setRange(Orientation::Time, 8, 15);
    model().setCurrentSlice(10);
    view()->setBrushRadius(3);
    view()->setFocus();
    QApplication::processEvents();
  }
  surfwrap::painter::PainterModel& model() { return window.model(); }
  SliceView* view() { return window.sliceView(); }
  QPointF at(double u, double v) { return view()->toWidget(QPointF(u, v)); }

  surfwrap::Volume volume;
  MeshPainterWindow window;
  bool confirmAnswer = true;
};

}  // namespace

TEST_F(PainterWindowTest, StrokePaintsOnlyInsideTheSlab) {
  ASSERT_TRUE(model().isInRange());
  EXPECT_EQ(view()->cursorKind(), "brush");
  stroke(view(), at(10, 20), at(38, 20));
  const auto perSlice = paintPerSlice(model());
  for (int k = 0; k < 30; ++k) {
    if (k >= 8 && k <= 15)
      EXPECT_GT(perSlice[std::size_t(k)], 0) << "slice " << k << " of the slab was not painted";
    else
      EXPECT_EQ(perSlice[std::size_t(k)], 0) << "slice " << k << " outside the slab was painted";
  }
  // Every slab slice holds the same disc-swept band, centred on the stroke's line v = 20.
  const auto mask = model().sliceCells(Orientation::Time, 12);
  EXPECT_TRUE(mask.at(10, 20));
  EXPECT_TRUE(mask.at(24, 20));
  EXPECT_TRUE(mask.at(38, 20));
  EXPECT_FALSE(mask.at(24, 30));
  EXPECT_FALSE(mask.at(2, 20));
  EXPECT_EQ(model().sliceCells(Orientation::Time, 8), mask);
  EXPECT_EQ(model().sliceCells(Orientation::Time, 15), mask);
}

TEST_F(PainterWindowTest, FastStrokeLeavesNoGaps) {
  // Two mouse positions 30 voxels apart: the model sweeps the disc between dabs.
  stroke(view(), at(5, 10), at(40, 30), 1);
  const auto mask = model().sliceCells(Orientation::Time, 10);
  for (int t = 0; t <= 20; ++t) {
    const double u = 5 + 35.0 * t / 20.0, v = 10 + 20.0 * t / 20.0;
    EXPECT_TRUE(mask.at(std::int64_t(std::lround(u)), std::int64_t(std::lround(v)))) << "gap at " << u << "," << v;
  }
}

TEST_F(PainterWindowTest, StrokeLeavingTheSliceClipsAtItsEdge) {
  stroke(view(), at(40, 20), at(400, 20), 6);  // far beyond the 48-voxel width
  const auto mask = model().sliceCells(Orientation::Time, 10);
  EXPECT_TRUE(mask.at(47, 20));
  EXPECT_TRUE(mask.at(40, 20));
  EXPECT_FALSE(mask.at(30, 20));
}

TEST_F(PainterWindowTest, OutOfRangeShowsTheStopCursorAndPaintsNothing) {
  model().setCurrentSlice(20);
  QApplication::processEvents();
  ASSERT_FALSE(model().isInRange());
  EXPECT_EQ(view()->cursorKind(), "stop");
  EXPECT_EQ(view()->cursor().shape(), Qt::BitmapCursor);
  stroke(view(), at(10, 20), at(38, 20));
  EXPECT_EQ(model().paintedCellCount(), 0);
  EXPECT_FALSE(model().canUndo());
  // Back in range the brush cursor returns.
  window.rangeSlider()->setCurrent(12);
  EXPECT_EQ(model().currentSlice(), 12);
  EXPECT_EQ(view()->cursorKind(), "brush");
}

TEST_F(PainterWindowTest, InRangeCuesOnScreen) {
  // In range: thick orange border and full-strength target highlight.
  view()->repaint();
  QImage in = view()->grab().toImage();
  const QColor border = in.pixelColor(2, in.height() / 2);
  EXPECT_GT(border.red(), 230);
  EXPECT_GT(border.green(), 110);
  EXPECT_LT(border.blue(), 60);
  const QColor targetIn = view()->sliceImage().pixelColor(24, 20);  // ball centre: a target voxel
  EXPECT_EQ(targetIn.red(), 255);
  EXPECT_EQ(targetIn.green(), 0);
  // Out of range: grey background gradient, no orange border, target at 50% over the grey.
  model().setCurrentSlice(25);
  view()->repaint();
  QImage out = view()->grab().toImage();
  const QColor b2 = out.pixelColor(2, out.height() / 2);
  EXPECT_LT(std::abs(b2.red() - b2.blue()), 12) << "background must be grey out of range";
  // Slice 22 cuts the ball (|22-15| * 1.2 < 11): its centre is a target voxel.
  model().setCurrentSlice(22);
  view()->repaint();
  const QColor targetOut = view()->sliceImage().pixelColor(24, 20);
  // Value 200 is white in the clip range 50..200; half red over white = (255, 127, 127).
  EXPECT_EQ(targetOut.red(), 255);
  EXPECT_NEAR(targetOut.green(), 127, 3);
  EXPECT_NEAR(targetOut.blue(), 127, 3);
  // In range the background is coloured (blue).
  model().setCurrentSlice(12);
  view()->repaint();
  QImage in2 = view()->grab().toImage();
  const QColor bg = in2.pixelColor(in2.width() / 2, 12);
  EXPECT_GT(bg.blue(), bg.red() + 40);
}

TEST_F(PainterWindowTest, UndoRedoThroughTheKeys) {
  stroke(view(), at(10, 10), at(30, 10));
  const auto afterFirst = model().paintedCellCount();
  ASSERT_GT(afterFirst, 0);
  stroke(view(), at(10, 30), at(30, 30));
  const auto afterSecond = model().paintedCellCount();
  ASSERT_GT(afterSecond, afterFirst);
  QTest::keyClick(view(), Qt::Key_Z, Qt::ControlModifier);
  EXPECT_EQ(model().paintedCellCount(), afterFirst);  // one stroke per step
  QTest::keyClick(view(), Qt::Key_Z, Qt::ControlModifier);
  EXPECT_EQ(model().paintedCellCount(), 0);
  QTest::keyClick(view(), Qt::Key_Z, Qt::ControlModifier | Qt::ShiftModifier);
  EXPECT_EQ(model().paintedCellCount(), afterFirst);
  QTest::keyClick(view(), Qt::Key_Z, Qt::ControlModifier | Qt::ShiftModifier);
  EXPECT_EQ(model().paintedCellCount(), afterSecond);
  // The view shows the undone state too.
  QTest::keyClick(view(), Qt::Key_Z, Qt::ControlModifier);
  view()->repaint();
  const QColor c = view()->sliceImage().pixelColor(20, 30);
  // Value 50 is black in the clip range 50..200; the paint overlay would tint it cyan.
  EXPECT_LT(c.blue(), 10) << "undone stroke still drawn";
  EXPECT_GT(view()->sliceImage().pixelColor(20, 10).blue(), 60) << "the first stroke must still be drawn";
}

TEST_F(PainterWindowTest, ToolKeysAndBrushSize) {
  QTest::keyClick(view(), Qt::Key_E);
  EXPECT_EQ(view()->tool(), PainterTool::Eraser);
  EXPECT_EQ(view()->cursorKind(), "eraser");
  QTest::keyClick(view(), Qt::Key_F);
  EXPECT_EQ(view()->tool(), PainterTool::FloodFill);
  EXPECT_EQ(view()->cursorKind(), "bucket");
  QTest::keyClick(view(), Qt::Key_B);
  EXPECT_EQ(view()->tool(), PainterTool::Brush);
  const double r = view()->brushRadius();
  QTest::keyClick(view(), Qt::Key_BracketRight);
  EXPECT_GT(view()->brushRadius(), r);
  QTest::keyClick(view(), Qt::Key_BracketLeft);
  QTest::keyClick(view(), Qt::Key_BracketLeft);
  EXPECT_LT(view()->brushRadius(), r);
  EXPECT_EQ(window.brushSizeMenu()->currentData().toDouble(), view()->brushRadius());
  // The brush size menu sets the size too.
  window.brushSizeMenu()->setCurrentIndex(window.brushSizeMenu()->findData(16.0));
  emit window.brushSizeMenu()->activated(window.brushSizeMenu()->currentIndex());
  EXPECT_EQ(view()->brushRadius(), 16.0);
  // T toggles Flash Paint.
  EXPECT_FALSE(view()->flashPaint());
  QTest::keyClick(view(), Qt::Key_T);
  EXPECT_TRUE(view()->flashPaint());
  QTest::keyClick(view(), Qt::Key_T);
  EXPECT_FALSE(view()->flashPaint());
}

TEST_F(PainterWindowTest, ShiftSwapsBrushAndEraserWhileHeld) {
  stroke(view(), at(5, 20), at(40, 20));
  const auto painted = model().paintedCellCount();
  ASSERT_GT(painted, 0);
  sendKey(view(), QEvent::KeyPress, Qt::Key_Shift, Qt::ShiftModifier);
  EXPECT_EQ(view()->effectiveTool(), PainterTool::Eraser);
  EXPECT_EQ(view()->cursorKind(), "eraser");
  stroke(view(), at(20, 20), at(25, 20), 4, Qt::ShiftModifier);
  EXPECT_LT(model().paintedCellCount(), painted);
  EXPECT_FALSE(model().sliceCells(Orientation::Time, 10).at(22, 20));
  sendKey(view(), QEvent::KeyRelease, Qt::Key_Shift);
  EXPECT_EQ(view()->effectiveTool(), PainterTool::Brush);
  EXPECT_EQ(view()->cursorKind(), "brush");
}

TEST_F(PainterWindowTest, SpacePansAndPaintsNothing) {
  const QPointF before = at(0, 0);
  sendKey(view(), QEvent::KeyPress, Qt::Key_Space);
  EXPECT_EQ(view()->cursorKind(), "hand");
  stroke(view(), at(10, 10), at(20, 15));
  sendKey(view(), QEvent::KeyRelease, Qt::Key_Space);
  EXPECT_EQ(model().paintedCellCount(), 0);
  const QPointF after = at(0, 0);
  EXPECT_GT(after.x() - before.x(), 5.0);
  EXPECT_EQ(view()->cursorKind(), "brush");
}

TEST_F(PainterWindowTest, WheelZoomsAboutTheCursor) {
  const QPointF p = at(24, 20);
  const double z = view()->zoom();
  QWheelEvent e(p, view()->mapToGlobal(p), QPoint(), QPoint(0, 240), Qt::NoButton, Qt::NoModifier, Qt::NoScrollPhase,
                false);
  QApplication::sendEvent(view(), &e);
  EXPECT_GT(view()->zoom(), z * 1.3);
  const QPointF s = view()->toSlice(p);
  EXPECT_NEAR(s.x(), 24, 0.01);  // the voxel under the cursor stays there
  EXPECT_NEAR(s.y(), 20, 0.01);
}

TEST_F(PainterWindowTest, HoldToPaintOffClickStartsAndStops) {
  view()->setHoldToPaint(false);
  sendMouse(view(), QEvent::MouseButtonPress, at(10, 10), Qt::LeftButton, Qt::LeftButton);
  sendMouse(view(), QEvent::MouseButtonRelease, at(10, 10), Qt::LeftButton, Qt::NoButton);
  EXPECT_TRUE(view()->painting());
  sendMouse(view(), QEvent::MouseMove, at(30, 10), Qt::NoButton, Qt::NoButton);  // no button held: still paints
  sendMouse(view(), QEvent::MouseButtonPress, at(30, 10), Qt::LeftButton, Qt::LeftButton);
  sendMouse(view(), QEvent::MouseButtonRelease, at(30, 10), Qt::LeftButton, Qt::NoButton);
  EXPECT_FALSE(view()->painting());
  EXPECT_TRUE(model().sliceCells(Orientation::Time, 10).at(20, 10));
  sendMouse(view(), QEvent::MouseMove, at(30, 30), Qt::NoButton, Qt::NoButton);
  EXPECT_FALSE(model().sliceCells(Orientation::Time, 10).at(30, 30));
}

TEST_F(PainterWindowTest, FloodFillFillsAClosedRing) {
  // Paint a ring with two strokes per side, then fill its inside with one click.
  view()->setBrushRadius(1);
  stroke(view(), at(10, 10), at(30, 10));
  stroke(view(), at(30, 10), at(30, 30));
  stroke(view(), at(30, 30), at(10, 30));
  stroke(view(), at(10, 30), at(10, 10));
  const auto ring = model().paintedCellCount();
  QTest::keyClick(view(), Qt::Key_F);
  sendMouse(view(), QEvent::MouseButtonPress, at(20, 20), Qt::LeftButton, Qt::LeftButton);
  sendMouse(view(), QEvent::MouseButtonRelease, at(20, 20), Qt::LeftButton, Qt::NoButton);
  EXPECT_GT(model().paintedCellCount(), ring);
  EXPECT_TRUE(model().sliceCells(Orientation::Time, 8).at(20, 20));
  EXPECT_FALSE(model().sliceCells(Orientation::Time, 7).at(20, 20));
  // Outside the ring the region is open: refused with a message, nothing filled.
  const auto filled = model().paintedCellCount();
  sendMouse(view(), QEvent::MouseButtonPress, at(40, 35), Qt::LeftButton, Qt::LeftButton);
  sendMouse(view(), QEvent::MouseButtonRelease, at(40, 35), Qt::LeftButton, Qt::NoButton);
  EXPECT_EQ(model().paintedCellCount(), filled);
  EXPECT_FALSE(window.lastMessage().isEmpty());
  // The fill is one undo step.
  QTest::keyClick(view(), Qt::Key_Z, Qt::ControlModifier);
  EXPECT_EQ(model().paintedCellCount(), ring);
}

TEST_F(PainterWindowTest, DoneWithNothingPaintedSaysSoAndEmitsNothing) {
  QSignalSpy spy(&window, &MeshPainterWindow::basisMeshReady);
  EXPECT_FALSE(window.finish());
  EXPECT_EQ(spy.count(), 0);
  EXPECT_TRUE(window.lastMessage().contains("Nothing is painted"));
  EXPECT_TRUE(window.isVisible());
}

TEST_F(PainterWindowTest, DoneEmitsTheBasisMesh) {
  stroke(view(), at(14, 20), at(34, 20));
  const auto cells = model().paintedCellCount();
  QSignalSpy spy(&window, &MeshPainterWindow::basisMeshReady);
  EXPECT_TRUE(window.finish());
  ASSERT_EQ(spy.count(), 1);
  const auto mesh = spy.at(0).at(0).value<surfwrap::TriMesh>();
  EXPECT_EQ(spy.at(0).at(1).toInt(), 1);
  EXPECT_GT(mesh.triangleCount(), 0u);
  // In index space, inside the volume and within the slab's k extent (cell corners at +-0.5).
  for (const auto& p : mesh.positions) {
    EXPECT_GE(p.z, 7.5f - 1e-4f);
    EXPECT_LE(p.z, 15.5f + 1e-4f);
  }
  EXPECT_EQ(model().paintedCellCount(), cells);  // Done keeps the paint
  EXPECT_FALSE(window.isVisible());               // and hands over to the process panel
}

TEST_F(PainterWindowTest, ArrowKeysInTheViewStepTheSlice) {
  QTest::keyClick(view(), Qt::Key_Right);
  EXPECT_EQ(model().currentSlice(), 11);
  EXPECT_EQ(window.rangeSlider()->current(), 11);
  QTest::keyClick(view(), Qt::Key_Left);
  QTest::keyClick(view(), Qt::Key_Left);
  EXPECT_EQ(model().currentSlice(), 9);
  EXPECT_EQ(window.rangeSlider()->current(), 9);
}

TEST_F(PainterWindowTest, ChangeResolutionWarnsBeforeErasing) {
  stroke(view(), at(14, 20), at(34, 20));
  const auto cells = model().paintedCellCount();
  confirmAnswer = false;
  EXPECT_FALSE(window.changeResolution(4));
  EXPECT_EQ(model().cellSize(), 1);
  EXPECT_EQ(model().paintedCellCount(), cells);  // declined: nothing lost
  confirmAnswer = true;
  EXPECT_TRUE(window.changeResolution(4));
  EXPECT_EQ(model().cellSize(), 4);
  EXPECT_EQ(model().paintedCellCount(), 0);
  EXPECT_EQ(window.rangeSlider()->cellSize(), 4);
  EXPECT_EQ(window.rangeSlider()->lower() % 4, 0);
}

TEST_F(PainterWindowTest, DisplayVolumeMustHaveTheTargetDimensions) {
  surfwrap::Volume other(surfwrap::Dims{10, 10, 10}, surfwrap::VoxelType::Float32);
  EXPECT_FALSE(window.addDisplayVolume("small", other));
  EXPECT_TRUE(window.lastMessage().contains("dimensions"));
  EXPECT_EQ(window.displayVolumeMenu()->count(), 1);
  surfwrap::Volume same = volume.sameGrid(surfwrap::VoxelType::Float32);
  for (std::int64_t n = 0; n < same.voxelCount(); ++n) same.setValue(n, double(n % 7));
  EXPECT_TRUE(window.addDisplayVolume("same grid", same));
  ASSERT_EQ(window.displayVolumeMenu()->count(), 2);
  emit window.displayVolumeMenu()->activated(1);
  EXPECT_EQ(model().displayVolume().type(), surfwrap::VoxelType::Float32);
}

TEST_F(PainterWindowTest, TargetRangePaletteOpensWithTheWindowAndSetsTheRange) {
  EXPECT_TRUE(window.targetHistogramWindow()->isVisible());
  HistogramPalette* h = window.targetHistogram();
  // Drag the low handle down to value ~40: the background (50) becomes target too.
  const double y = h->height() / 2.0;
  sendMouse(h, QEvent::MouseButtonPress, QPointF(h->valueX(150), y), Qt::LeftButton, Qt::LeftButton);
  sendMouse(h, QEvent::MouseMove, QPointF(h->valueX(40), y), Qt::NoButton, Qt::LeftButton);
  sendMouse(h, QEvent::MouseButtonRelease, QPointF(h->valueX(40), y), Qt::LeftButton, Qt::NoButton);
  ASSERT_TRUE(model().classifier().has_value());
  EXPECT_LE(model().classifier()->first().lo, 50.0);
  EXPECT_EQ(model().sliceTargets(Orientation::Time, 10).at(2, 2), 1);
}

TEST_F(PainterWindowTest, OrientationMenuAndMaximize) {
  QComboBox* o = window.orientationMenu();
  o->setCurrentIndex(o->findData(int(Orientation::Inline)));
  emit o->activated(o->currentIndex());
  EXPECT_EQ(model().orientation(), Orientation::Inline);
  EXPECT_EQ(window.rangeSlider()->sliceCount(), 48);
  view()->repaint();
  EXPECT_EQ(view()->sliceImage().width(), 40);   // u = j
  EXPECT_EQ(view()->sliceImage().height(), 30);  // v = k
  EXPECT_TRUE(window.controlPanel()->isVisible());
  view()->maximizeButton()->click();
  EXPECT_FALSE(window.controlPanel()->isVisible());
  view()->maximizeButton()->click();
  EXPECT_TRUE(window.controlPanel()->isVisible());
}

TEST_F(PainterWindowTest, ColormapChangesTheSliceColours) {
  model().setCurrentSlice(12);
  view()->repaint();
  const QColor grey = view()->sliceImage().pixelColor(1, 1);  // value 50 = the low clip end
  EXPECT_EQ(grey, QColor(0, 0, 0));
  window.setColormap(int(painter_gui::Colormap::Seismic));
  view()->repaint();
  const QColor seismic = view()->sliceImage().pixelColor(1, 1);
  EXPECT_GT(seismic.red(), 100);  // the low end of red-white-blue is dark red
  EXPECT_LT(seismic.blue(), 30);
}

TEST_F(PainterWindowTest, SetScaleStretchesOneAxis) {
  const QPointF a = at(0, 0), b = at(10, 10);
  view()->setAxisScale({1.0, 3.0, 1.0});  // j (v on time slices) three times as tall
  const QPointF c = at(0, 0), d = at(10, 10);
  EXPECT_NEAR((d.y() - c.y()) / (d.x() - c.x()), 3.0, 1e-6);
  EXPECT_NEAR((b.y() - a.y()) / (b.x() - a.x()), 1.0, 1e-6);
}

TEST_F(PainterWindowTest, OnionSkinShowsTargetsOfTheWholeSlab) {
  // Slice 4 misses the ball (|4-15| * 1.2 > 11); the slab 4..26 holds it.
  model().setRange(Orientation::Time, 4, 26);
  model().setCurrentSlice(4);
  view()->repaint();
  const QColor plain = view()->sliceImage().pixelColor(24, 20);
  EXPECT_EQ(plain, QColor(0, 0, 0));  // value 50 = black, no target here
  window.findChild<QCheckBox*>();  // the checkbox exists in the panel
  view()->setOnionSkin(true);
  view()->repaint();
  const QColor onion = view()->sliceImage().pixelColor(24, 20);
  EXPECT_GT(onion.red(), 40);  // tinted with the target colour
  EXPECT_LT(onion.red(), 255);
  EXPECT_EQ(view()->sliceImage().pixelColor(1, 1), QColor(0, 0, 0));  // no target anywhere in the slab there
}

TEST_F(PainterWindowTest, SecondRangeHasItsOwnColour) {
  model().setClassifier(surfwrap::Classifier({150, 255}, surfwrap::TargetRange{40, 60}));
  view()->repaint();
  EXPECT_EQ(view()->sliceImage().pixelColor(24, 20), view()->targetColor());
  EXPECT_EQ(view()->sliceImage().pixelColor(2, 2), view()->secondTargetColor());
  view()->setSecondTargetColor(QColor(0, 255, 0));
  view()->repaint();
  EXPECT_EQ(view()->sliceImage().pixelColor(2, 2), QColor(0, 255, 0));
}

TEST_F(PainterWindowTest, FlashPaintBlinks) {
  stroke(view(), at(10, 10), at(30, 10));
  view()->repaint();
  const QColor shown = view()->sliceImage().pixelColor(20, 10);
  ASSERT_GT(shown.blue(), 60);
  QTest::keyClick(view(), Qt::Key_T);
  ASSERT_TRUE(view()->flashPaint());
  bool hidden = false;
  for (int i = 0; i < 12 && !hidden; ++i) {
    QTest::qWait(60);
    view()->repaint();
    hidden = view()->sliceImage().pixelColor(20, 10).blue() < 10;
  }
  EXPECT_TRUE(hidden) << "flash paint never hid the paint";
  QTest::keyClick(view(), Qt::Key_T);
  view()->repaint();
  EXPECT_GT(view()->sliceImage().pixelColor(20, 10).blue(), 60);
}

// The picture for the user guide: a seismic salt dome with targets, paint and the slider.
TEST(PainterScreenshot, PainterWithPaintTargetsAndRangeSlider) {
  surfwrap::SynthOptions so;
  so.size = 96;
  auto synth = surfwrap::makeSynthetic("salt-dome", so);
  MeshPainterWindow w(synth.volume, surfwrap::Classifier(synth.range, synth.range2));
  w.resize(1200, 780);
  w.show();
  ASSERT_TRUE(QTest::qWaitForWindowExposed(&w));
  auto& m = w.model();
  m.setOrientation(Orientation::Inline);
  w.sliceView()->fitToView();
  const int n = m.sliceCount(Orientation::Inline);
  m.setRange(Orientation::Inline, n / 3, 2 * n / 3);
  m.setCurrentSlice(n / 2);
  SliceView* v = w.sliceView();
  v->setBrushRadius(4);
  // Paint over the dome's upper half: a few horizontal strokes.
  const double W = double(m.sliceWidth(Orientation::Inline)), H = double(m.sliceHeight(Orientation::Inline));
  for (int s = 0; s < 6; ++s) {
    const double y = H * (0.30 + 0.05 * s);
    stroke(v, v->toWidget({W * 0.32, y}), v->toWidget({W * 0.68, y}), 20);
  }
  ASSERT_GT(m.paintedCellCount(), 0);
  QApplication::processEvents();
  const QImage shot = w.grab().toImage();
  const QString path = QString(SURFWRAP_BINARY_DIR) + "/painter_screenshot.png";
  ASSERT_TRUE(shot.save(path)) << path.toStdString();
  std::printf("[ screenshot ] %s\n", path.toStdString().c_str());
  // Not blank: many distinct colours, including the orange border/band and red targets.
  QSet<QRgb> colours;
  bool orange = false, red = false;
  for (int y = 0; y < shot.height(); y += 3)
    for (int x = 0; x < shot.width(); x += 3) {
      const QColor c = shot.pixelColor(x, y);
      colours.insert(c.rgb());
      if (c.red() > 240 && c.green() > 120 && c.green() < 180 && c.blue() < 40) orange = true;
      if (c.red() > 200 && c.green() < 40 && c.blue() < 40) red = true;
    }
  EXPECT_GT(colours.size(), 200);
  EXPECT_TRUE(orange);
  EXPECT_TRUE(red);

  // The target range palette that opens with the window (C.3.1.1).
  ASSERT_TRUE(w.targetHistogramWindow()->isVisible());
  const QImage hist = w.targetHistogramWindow()->grab().toImage();
  ASSERT_TRUE(hist.save(QString(SURFWRAP_BINARY_DIR) + "/painter_histogram.png"));
  QSet<QRgb> histColours;
  for (int y = 0; y < hist.height(); y += 2)
    for (int x = 0; x < hist.width(); x += 2) histColours.insert(hist.pixel(x, y));
  EXPECT_GT(histColours.size(), 4);

  // The same view out of range (thesis Fig. 3.4, right): grey, no border, faded targets.
  w.rangeSlider()->setCurrent(m.range(Orientation::Inline).upper + 3);  // just past the slab
  QApplication::processEvents();
  const QImage out = w.grab().toImage();
  ASSERT_TRUE(out.save(QString(SURFWRAP_BINARY_DIR) + "/painter_screenshot_out_of_range.png"));
  const QPoint borderPx = v->mapTo(&w, QPoint(2, v->height() / 2)) * out.devicePixelRatio();
  const QColor b = out.pixelColor(borderPx);
  EXPECT_LT(std::abs(b.red() - b.blue()), 12) << "grey background, no orange border out of range";
}

// Feel (issue 7): a stroke over a 100-slice slab on a 512 x 512 slice. Logged, not asserted
// (timing assertions do not belong in unit tests).
TEST(PainterFeel, StrokeOver100SliceSlabOn512Slice) {
  surfwrap::Volume vol(surfwrap::Dims{512, 512, 100}, surfwrap::VoxelType::UInt8);
  for (std::int64_t k = 0; k < 100; ++k)
    for (std::int64_t j = 0; j < 512; ++j)
      for (std::int64_t i = 0; i < 512; ++i) vol.setValue(i, j, k, double((i * 7 + j * 3 + k) % 256));
  MeshPainterWindow w(vol, surfwrap::Classifier({100, 140}));
  w.resize(1100, 800);
  w.show();
  ASSERT_TRUE(QTest::qWaitForWindowExposed(&w));
  auto& m = w.model();
  m.setOrientation(Orientation::Time);
  m.setRange(Orientation::Time, 0, 99);
  m.setCurrentSlice(50);
  SliceView* v = w.sliceView();
  v->fitToView();
  v->setBrushRadius(12);
  v->repaint();
  v->resetTiming();
  // 200 mouse moves across the slice, each followed by a synchronous repaint (what the user sees).
  const int moves = 200;
  const QPointF a = v->toWidget({40, 60}), b = v->toWidget({470, 450});
  QElapsedTimer total;
  total.start();
  sendMouse(v, QEvent::MouseButtonPress, a, Qt::LeftButton, Qt::LeftButton);
  v->repaint();
  for (int i = 1; i <= moves; ++i) {
    sendMouse(v, QEvent::MouseMove, a + (b - a) * (double(i) / moves), Qt::NoButton, Qt::LeftButton);
    v->repaint();
  }
  sendMouse(v, QEvent::MouseButtonRelease, b, Qt::LeftButton, Qt::NoButton);
  const double seconds = double(total.nsecsElapsed()) * 1e-9;
  const auto& t = v->timing();
  ASSERT_GT(t.dabs, 0);
  ASSERT_GT(t.renders, 0);
  const double msDab = t.dabSeconds / double(t.dabs) * 1e3, msRender = t.renderSeconds / double(t.renders) * 1e3;
  std::printf("[ feel ] 512x512 slice, 100-slice slab, radius 12: %lld dabs %.3f ms/dab, %lld repaints %.3f ms/repaint, "
              "%.1f ms per mouse move overall, %lld cells painted\n",
              (long long)t.dabs, msDab, (long long)t.renders, msRender, seconds * 1e3 / moves,
              (long long)m.paintedCellCount());
  ::testing::Test::RecordProperty("ms_per_dab", std::to_string(msDab));
  ::testing::Test::RecordProperty("ms_per_repaint", std::to_string(msRender));
  // The stroke covered the slab: the first and last slice carry the same paint.
  EXPECT_EQ(m.sliceCells(Orientation::Time, 0), m.sliceCells(Orientation::Time, 99));
  EXPECT_GT(m.sliceCells(Orientation::Time, 0).countNonZero(), 10000);
}

// Range slider (thesis 3.5.2.1): dragging, band drag, keyboard, cell alignment, the
// upper-end exception and lower <= upper, driven through real mouse and key events.
#include <QApplication>
#include <QMouseEvent>
#include <QSignalSpy>
#include <QTest>

#include <gtest/gtest.h>

#include "painter/range_slider.h"
#include "painter/slab_binding.h"
#include "surfwrap/painter/painter_model.h"

namespace {

// Mouse events are sent directly: QTest::mouseMove on widgets may move the system cursor,
// which is unreliable under Xvfb.
void sendMouse(QWidget* w, QEvent::Type type, QPointF pos, Qt::MouseButtons buttons) {
  QMouseEvent e(type, pos, w->mapToGlobal(pos), type == QEvent::MouseMove ? Qt::NoButton : Qt::LeftButton, buttons,
                Qt::NoModifier);
  QApplication::sendEvent(w, &e);
}

void drag(QWidget* w, QPointF from, QPointF to) {
  sendMouse(w, QEvent::MouseButtonPress, from, Qt::LeftButton);
  const int steps = 10;
  for (int i = 1; i <= steps; ++i) sendMouse(w, QEvent::MouseMove, from + (to - from) * (double(i) / steps), Qt::LeftButton);
  sendMouse(w, QEvent::MouseButtonRelease, to, Qt::NoButton);
}

// The slider as the Mesh Painter uses it: bound to the painter model (the slab rules live
// there). Time slices: 101 slices, cell size 4 -> layers 0-3, ..., 96-99 and a partial 100.
class RangeSliderTest : public ::testing::Test {
protected:
  RangeSliderTest() : volume(makeVolume()), model(volume, 4) {}
  static surfwrap::Volume makeVolume() {
    surfwrap::Volume v(surfwrap::Dims{8, 8, 101}, surfwrap::VoxelType::UInt8);
    v.axes()[2] = surfwrap::AxisNumbering{1000.0, 2.0, "Time", "ms"};
    return v;
  }
  void SetUp() override {
    model.setOrientation(surfwrap::painter::Orientation::Time);
    painter_gui::bindRangeSlider(slider, model);
    slider.resize(900, slider.sizeHint().height());
    slider.show();
    ASSERT_TRUE(QTest::qWaitForWindowExposed(&slider));
  }
  void setRange(int lo, int hi) {
    model.setRange(surfwrap::painter::Orientation::Time, lo, hi);
    painter_gui::syncRangeSlider(slider, model);
  }
  void click(QPointF p) {
    sendMouse(&slider, QEvent::MouseButtonPress, p, Qt::LeftButton);
    sendMouse(&slider, QEvent::MouseButtonRelease, p, Qt::NoButton);
  }
  double sliceStep() const { return slider.sliceX(1) - slider.sliceX(0); }
  surfwrap::Volume volume;
  surfwrap::painter::PainterModel model;
  RangeSlider slider;
};

}  // namespace

TEST_F(RangeSliderTest, StartsOnTheWholeVolume) {
  EXPECT_EQ(slider.lower(), 0);
  EXPECT_EQ(slider.upper(), 100);
  EXPECT_EQ(slider.sliceCount(), 101);
}

TEST_F(RangeSliderTest, DraggedBoundsSnapToTheCellGrid) {
  setRange(20, 59);
  QSignalSpy spy(&slider, &RangeSlider::rangeChanged);
  const QPointF lo = slider.lowerThumbRect().center();
  drag(&slider, lo, lo + QPointF(sliceStep() * 9.0, 0));  // 29 -> first slice of a layer: 28
  EXPECT_EQ(slider.lower(), 28);
  EXPECT_EQ(slider.lower() % 4, 0);
  const QPointF up = slider.upperThumbRect().center();
  drag(&slider, up, up - QPointF(sliceStep() * 14.0, 0));  // 45 -> last slice of a layer: 43 or 47
  EXPECT_EQ(slider.upper() % 4, 3);
  EXPECT_NEAR(slider.upper(), 45, 2);
  EXPECT_GE(spy.count(), 2);
  // The widget shows exactly what the model holds.
  EXPECT_EQ(model.range(surfwrap::painter::Orientation::Time).lower, slider.lower());
  EXPECT_EQ(model.range(surfwrap::painter::Orientation::Time).upper, slider.upper());
}

TEST_F(RangeSliderTest, UpperEndOfTheVolumeIsAllowedOffTheGrid) {
  setRange(60, 91);
  click(slider.upperThumbRect().center());
  ASSERT_EQ(slider.selectedPart(), RangeSlider::Part::Upper);
  for (int i = 0; i < 5; ++i) QTest::keyClick(&slider, Qt::Key_Right);
  EXPECT_EQ(slider.upper(), 100);  // the last slice, though 100 is not 4b+3
  QTest::keyClick(&slider, Qt::Key_Left);
  EXPECT_EQ(slider.upper(), 99);  // back onto the grid
  // Dragging to the far end lands on the last slice as well.
  const QPointF up = slider.upperThumbRect().center();
  drag(&slider, up, up + QPointF(sliceStep() * 30.0, 0));
  EXPECT_EQ(slider.upper(), 100);
}

TEST_F(RangeSliderTest, LowerNeverAboveUpper) {
  setRange(20, 59);
  const QPointF lo = slider.lowerThumbRect().center();
  drag(&slider, lo, lo + QPointF(sliceStep() * 70.0, 0));
  EXPECT_LE(slider.lower(), slider.upper());
  EXPECT_EQ(slider.lower(), 56);  // stops at the upper bound's layer
  const QPointF up = slider.upperThumbRect().center();
  drag(&slider, up, up - QPointF(sliceStep() * 90.0, 0));
  EXPECT_LE(slider.lower(), slider.upper());
  EXPECT_EQ(slider.upper(), 59);
  // Keys cannot cross either.
  click(slider.lowerThumbRect().center());
  QTest::keyClick(&slider, Qt::Key_Right);
  EXPECT_LE(slider.lower(), slider.upper());
}

TEST_F(RangeSliderTest, DraggingTheBandMovesBothBounds) {
  setRange(20, 39);
  const QPointF start = slider.bandRect().center();
  drag(&slider, start, start + QPointF(sliceStep() * 16.0, 0));
  EXPECT_EQ(slider.lower(), 36);
  EXPECT_EQ(slider.upper(), 55);
  // Into the end of the volume: the band keeps its five layers and stops.
  const QPointF s2 = slider.bandRect().center();
  drag(&slider, s2, s2 + QPointF(sliceStep() * 200.0, 0));
  EXPECT_EQ(slider.upper(), 100);
  EXPECT_EQ(slider.lower(), 84);
  const QPointF s3 = slider.bandRect().center();
  drag(&slider, s3, s3 - QPointF(sliceStep() * 300.0, 0));
  EXPECT_EQ(slider.lower(), 0);
  EXPECT_EQ(slider.upper(), 19);
}

TEST_F(RangeSliderTest, DraggingTheCurrentThumbSetsTheSlice) {
  slider.setCurrent(10);
  QSignalSpy spy(&slider, &RangeSlider::currentChanged);
  const QPointF start = slider.currentThumbRect().center();
  drag(&slider, start, start + QPointF(sliceStep() * 7.0, 0));
  EXPECT_EQ(slider.current(), 17);
  ASSERT_GE(spy.count(), 1);
  EXPECT_EQ(spy.last().at(0).toInt(), 17);
}

TEST_F(RangeSliderTest, ClickAThumbThenArrowKeys) {
  setRange(20, 39);
  slider.setCurrent(30);
  // Click (press + release without moving) selects the upper thumb.
  click(slider.upperThumbRect().center());
  EXPECT_EQ(slider.selectedPart(), RangeSlider::Part::Upper);
  QTest::keyClick(&slider, Qt::Key_Right);
  EXPECT_EQ(slider.upper(), 43);  // by one cell
  QTest::keyClick(&slider, Qt::Key_Left);
  QTest::keyClick(&slider, Qt::Key_Left);
  EXPECT_EQ(slider.upper(), 35);
  EXPECT_EQ(slider.lower(), 20);

  click(slider.lowerThumbRect().center());
  QTest::keyClick(&slider, Qt::Key_Left);
  EXPECT_EQ(slider.lower(), 16);

  click(slider.bandRect().center());
  QTest::keyClick(&slider, Qt::Key_Right);  // the band moves by one cell layer
  EXPECT_EQ(slider.lower(), 20);
  EXPECT_EQ(slider.upper(), 39);

  click(slider.currentThumbRect().center());
  QTest::keyClick(&slider, Qt::Key_Right);
  QTest::keyClick(&slider, Qt::Key_Right);
  EXPECT_EQ(slider.current(), 32);  // the current slice steps by one
  EXPECT_EQ(slider.lower(), 20);
  EXPECT_EQ(slider.upper(), 39);
}

TEST_F(RangeSliderTest, ThumbsShowSurveyNumbers) {
  EXPECT_NE(slider.label(0).indexOf("1000"), -1);
  EXPECT_NE(slider.label(5).indexOf("1010"), -1);
  RangeSlider t;
  t.setAxis(10, 1, surfwrap::AxisNumbering{4.0, 0.004, "Time", "s"});
  EXPECT_EQ(t.label(1), "4.004");
  t.setAxis(10, 1, surfwrap::AxisNumbering{1200.5, 0.5, "Crossline", ""});
  EXPECT_EQ(t.label(3), "1202");
  EXPECT_EQ(t.label(4), "1202.5");
}

TEST_F(RangeSliderTest, InRangeFollowsTheSlab) {
  setRange(20, 43);
  slider.setCurrent(43);
  EXPECT_TRUE(slider.currentInRange());  // inclusive (C.3.1.2)
  slider.setCurrent(44);
  EXPECT_FALSE(slider.currentInRange());
}

TEST_F(RangeSliderTest, RendersWithTheBandColour) {
  setRange(20, 60);
  const QImage img = slider.grab().toImage();
  const QPointF c = slider.bandRect().center() + QPointF(0, slider.bandRect().height() * 0.3);
  const QColor px = img.pixelColor((c * img.devicePixelRatio()).toPoint());
  EXPECT_GT(px.red(), 200);  // orange
  EXPECT_GT(px.green(), 120);
  EXPECT_LT(px.blue(), 120);
}

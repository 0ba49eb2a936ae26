// Range slider (thesis 3.5.2.1): dragging, band drag, keyboard, cell alignment, the
// upper-end exception and lower <= upper, driven through real mouse and key events.
#include <QApplication>
#include <QMouseEvent>
#include <QSignalSpy>
#include <QTest>

#include <gtest/gtest.h>

#include "painter/range_slider.h"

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

class RangeSliderTest : public ::testing::Test {
protected:
  void SetUp() override {
    surfwrap::AxisNumbering n{1000.0, 2.0, "Inline", ""};
    slider.setAxis(101, 4, n);  // 101 slices: the last slice (100) is also a multiple of 4
    slider.resize(900, slider.sizeHint().height());
    slider.show();
    ASSERT_TRUE(QTest::qWaitForWindowExposed(&slider));
  }
  double sliceStep() const { return slider.sliceX(1) - slider.sliceX(0); }
  RangeSlider slider;
};

}  // namespace

TEST_F(RangeSliderTest, BoundsSnapToTheCellGrid) {
  slider.setRange(5, 13);
  EXPECT_EQ(slider.lower(), 4);
  EXPECT_EQ(slider.upper(), 12);
  slider.setRange(7, 26);
  EXPECT_EQ(slider.lower(), 8);
  EXPECT_EQ(slider.upper(), 24);
  EXPECT_EQ(slider.lower() % 4, 0);
}

TEST(RangeSliderRule, UpperEndOfTheVolumeIsAllowedOffTheGrid) {
  // 103 slices: indices 0..102, 102 is not a multiple of 4 but is the volume's end.
  auto r = RangeSlider::defaultRangeRule(96, 102, RangeSlider::Part::Upper, 103, 4);
  EXPECT_EQ(r, std::make_pair(96, 102));
  // Near the end, the end wins over the grid point 100 when it is closer.
  r = RangeSlider::defaultRangeRule(96, 102, RangeSlider::Part::Upper, 103, 4);
  EXPECT_EQ(r.second, 102);
  r = RangeSlider::defaultRangeRule(96, 101, RangeSlider::Part::Upper, 103, 4);
  EXPECT_EQ(r.second, 100);
  // Off-grid values elsewhere are never kept.
  r = RangeSlider::defaultRangeRule(51, 70, RangeSlider::Part::Upper, 103, 4);
  EXPECT_EQ(r, std::make_pair(52, 68));
  // Beyond the volume clamps to its end.
  r = RangeSlider::defaultRangeRule(-5, 500, RangeSlider::Part::Upper, 103, 4);
  EXPECT_EQ(r, std::make_pair(0, 102));
}

TEST(RangeSliderRule, LowerNeverAboveUpper) {
  auto r = RangeSlider::defaultRangeRule(40, 20, RangeSlider::Part::Lower, 101, 4);
  EXPECT_LE(r.first, r.second);
  EXPECT_EQ(r, std::make_pair(20, 20));  // the moved lower bound stops at the upper one
  r = RangeSlider::defaultRangeRule(40, 20, RangeSlider::Part::Upper, 101, 4);
  EXPECT_EQ(r, std::make_pair(40, 40));  // the moved upper bound stops at the lower one
}

TEST_F(RangeSliderTest, UpperEndKeyboardStepsReachTheLastSlice) {
  RangeSlider s;
  s.setAxis(103, 4, {});
  s.setRange(92, 100);
  s.selectPart(RangeSlider::Part::Upper);
  s.stepSelected(+1);
  EXPECT_EQ(s.upper(), 102);  // last slice, off the grid
  s.stepSelected(+1);
  EXPECT_EQ(s.upper(), 102);
  s.stepSelected(-1);
  EXPECT_EQ(s.upper(), 100);  // back onto the grid
}

TEST_F(RangeSliderTest, DraggingTheLowerThumbSnapsAndCannotPassTheUpper) {
  slider.setRange(20, 60);
  QSignalSpy spy(&slider, &RangeSlider::rangeChanged);
  const QPointF start = slider.lowerThumbRect().center();
  drag(&slider, start, start + QPointF(sliceStep() * 9.0, 0));  // +9 slices -> nearest cell bound 28
  EXPECT_EQ(slider.lower(), 28);
  EXPECT_EQ(slider.upper(), 60);
  EXPECT_GE(spy.count(), 1);
  // Far past the upper thumb: stops at it.
  const QPointF s2 = slider.lowerThumbRect().center();
  drag(&slider, s2, s2 + QPointF(sliceStep() * 70.0, 0));
  EXPECT_EQ(slider.lower(), 60);
  EXPECT_EQ(slider.upper(), 60);
}

TEST_F(RangeSliderTest, DraggingTheUpperThumb) {
  slider.setRange(20, 60);
  const QPointF start = slider.upperThumbRect().center();
  drag(&slider, start, start - QPointF(sliceStep() * 15.0, 0));  // 45 -> 44
  EXPECT_EQ(slider.lower(), 20);
  EXPECT_EQ(slider.upper(), 44);
}

TEST_F(RangeSliderTest, DraggingTheBandMovesBothBounds) {
  slider.setRange(20, 40);
  const QPointF start = slider.bandRect().center();
  drag(&slider, start, start + QPointF(sliceStep() * 16.0, 0));
  EXPECT_EQ(slider.lower(), 36);
  EXPECT_EQ(slider.upper(), 56);
  // Into the end of the volume: the width is kept, the band stops.
  const QPointF s2 = slider.bandRect().center();
  drag(&slider, s2, s2 + QPointF(sliceStep() * 200.0, 0));
  EXPECT_EQ(slider.upper(), 100);
  EXPECT_EQ(slider.upper() - slider.lower(), 20);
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
  slider.setRange(20, 40);
  slider.setCurrent(30);
  // Click (press + release without moving) selects the upper thumb.
  const QPointF up = slider.upperThumbRect().center();
  sendMouse(&slider, QEvent::MouseButtonPress, up, Qt::LeftButton);
  sendMouse(&slider, QEvent::MouseButtonRelease, up, Qt::NoButton);
  EXPECT_EQ(slider.selectedPart(), RangeSlider::Part::Upper);
  slider.setFocus();
  QTest::keyClick(&slider, Qt::Key_Right);
  EXPECT_EQ(slider.upper(), 44);  // by one cell
  QTest::keyClick(&slider, Qt::Key_Left);
  QTest::keyClick(&slider, Qt::Key_Left);
  EXPECT_EQ(slider.upper(), 36);
  EXPECT_EQ(slider.lower(), 20);

  const QPointF lo = slider.lowerThumbRect().center();
  sendMouse(&slider, QEvent::MouseButtonPress, lo, Qt::LeftButton);
  sendMouse(&slider, QEvent::MouseButtonRelease, lo, Qt::NoButton);
  QTest::keyClick(&slider, Qt::Key_Left);
  EXPECT_EQ(slider.lower(), 16);

  const QPointF cur = slider.currentThumbRect().center();
  sendMouse(&slider, QEvent::MouseButtonPress, cur, Qt::LeftButton);
  sendMouse(&slider, QEvent::MouseButtonRelease, cur, Qt::NoButton);
  QTest::keyClick(&slider, Qt::Key_Right);
  QTest::keyClick(&slider, Qt::Key_Right);
  EXPECT_EQ(slider.current(), 32);  // the current slice steps by one
  EXPECT_EQ(slider.lower(), 16);
  EXPECT_EQ(slider.upper(), 36);
}

TEST_F(RangeSliderTest, ThumbsShowSurveyNumbers) {
  EXPECT_EQ(slider.label(0), "1000");
  EXPECT_EQ(slider.label(5), "1010");
  RangeSlider t;
  t.setAxis(10, 1, surfwrap::AxisNumbering{4.0, 0.004, "Time", "s"});
  EXPECT_EQ(t.label(1), "4.004");
  t.setAxis(10, 1, surfwrap::AxisNumbering{1200.5, 0.5, "Crossline", ""});
  EXPECT_EQ(t.label(3), "1202");
  EXPECT_EQ(t.label(4), "1202.5");
}

TEST_F(RangeSliderTest, InRangeFollowsTheSlab) {
  slider.setRange(20, 40);
  slider.setCurrent(40);
  EXPECT_TRUE(slider.currentInRange());  // inclusive (C.3.1.2)
  slider.setCurrent(41);
  EXPECT_FALSE(slider.currentInRange());
}

TEST_F(RangeSliderTest, RendersWithTheBandColour) {
  slider.setRange(20, 60);
  const QImage img = slider.grab().toImage();
  const QPointF c = slider.bandRect().center() + QPointF(0, slider.bandRect().height() * 0.3);
  const QColor px = img.pixelColor((c * img.devicePixelRatio()).toPoint());
  EXPECT_GT(px.red(), 200);  // orange
  EXPECT_GT(px.green(), 120);
  EXPECT_LT(px.blue(), 120);
}

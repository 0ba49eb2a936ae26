#pragma once
// The range slider (thesis 3.5.2.1, Fig. 3.3 / C.5): one control that sets both the slice
// shown and the slab of slices the 3D brush paints. Two range thumbs bound an orange band
// (dragging the band moves both); the current-slice thumb sits below with a red line
// through the band. Every thumb shows the exact survey number of its slice.
//
// The widget works in slice indices 0..sliceCount-1. Where a range may lie is decided by a
// RangeRule; the Mesh Painter installs the painter model's slab rule, so the rule lives in
// one place (the model). The default rule (defaultRangeRule) is the thesis rule.
#include <QWidget>

#include <functional>
#include <utility>

#include "surfwrap/core/volume.h"

class RangeSlider : public QWidget {
  Q_OBJECT
public:
  enum class Part { None, Lower, Upper, Band, Current };

  /// Returns the allowed (lo, hi) closest to the requested one. `moved` says which part
  /// the user moved, so a rule can keep the other bound fixed.
  using RangeRule = std::function<std::pair<int, int>(int lo, int hi, Part moved)>;
  /// Thesis 3.5.2.1: bounds on multiples of the cell size, except that the last slice of
  /// the volume is always allowed; lo <= hi; both inside [0, sliceCount-1].
  static std::pair<int, int> defaultRangeRule(int lo, int hi, Part moved, int sliceCount, int cellSize);

  explicit RangeSlider(QWidget* parent = nullptr);

  /// Resets the axis: slice count, cell size and survey numbering. Keeps the range and
  /// current slice where still valid.
  void setAxis(int sliceCount, int cellSize, const surfwrap::AxisNumbering& numbering);
  void setRangeRule(RangeRule rule);

  int sliceCount() const { return count_; }
  int cellSize() const { return cell_; }
  int lower() const { return lo_; }
  int upper() const { return hi_; }
  int current() const { return current_; }
  bool currentInRange() const { return current_ >= lo_ && current_ <= hi_; }
  Part selectedPart() const { return selected_; }
  const surfwrap::AxisNumbering& numbering() const { return numbering_; }

  /// Text shown in a thumb for slice index s (the survey number, exactly).
  QString label(int s) const;

  /// Geometry, in widget coordinates, used by painting, hit tests and tests.
  QRectF lowerThumbRect() const;
  QRectF upperThumbRect() const;
  QRectF bandRect() const;
  QRectF currentThumbRect() const;
  /// x of the centre of slice s on the track.
  double sliceX(double s) const;
  /// Slice index under x (clamped).
  int sliceAt(double x) const;

  QSize sizeHint() const override;
  QSize minimumSizeHint() const override;

public slots:
  /// Sets the range through the rule; emits rangeChanged if it changed.
  void setRange(int lo, int hi, RangeSlider::Part moved = RangeSlider::Part::Band);
  void setCurrent(int slice);
  void selectPart(RangeSlider::Part part);
  /// One arrow-key step of the selected part (current slice by 1, range thumbs and the
  /// band by the cell size); dir is -1 or +1.
  void stepSelected(int dir);

signals:
  void rangeChanged(int lo, int hi);
  void currentChanged(int slice);

protected:
  void paintEvent(QPaintEvent*) override;
  void mousePressEvent(QMouseEvent*) override;
  void mouseMoveEvent(QMouseEvent*) override;
  void mouseReleaseEvent(QMouseEvent*) override;
  void keyPressEvent(QKeyEvent*) override;
  void changeEvent(QEvent*) override;

private:
  Part partAt(const QPointF& p) const;
  double thumbWidth() const;
  double rowHeight() const;
  double trackLeft() const;
  double trackRight() const;
  void applyRange(int lo, int hi, Part moved);

  int count_ = 1;
  int cell_ = 1;
  int lo_ = 0, hi_ = 0, current_ = 0;
  surfwrap::AxisNumbering numbering_;
  RangeRule rule_;
  Part selected_ = Part::Current;
  Part dragging_ = Part::None;
  double dragOffset_ = 0.0;  // slices between the press point and the dragged part's anchor
  int dragLo_ = 0, dragHi_ = 0;
};

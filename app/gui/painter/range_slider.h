#pragma once
// The range slider (thesis 3.5.2.1, Fig. 3.3 / C.5): one control that sets both the slice
// shown and the slab of slices the 3D brush paints. Two range thumbs bound an orange band
// (dragging the band moves both); the current-slice thumb sits below with a red line
// through the band. Every thumb shows the exact survey number of its slice.
//
// The widget works in slice indices 0..sliceCount-1. Where a range may lie (the cell-grid
// snapping of thesis 3.5.2.1) is NOT decided here: the Mesh Painter installs rules that call
// the painter model (bindRangeSlider in slab_binding.h), so the rule lives in one place.
// Without rules the widget only clamps to the axis and keeps lower <= upper.
#include <QWidget>

#include <functional>
#include <utility>

#include "surfwrap/core/volume.h"

class RangeSlider : public QWidget {
  Q_OBJECT
public:
  enum class Part { None, Lower, Upper, Band, Current };

  /// Applies a requested (lo, hi) and returns the range actually set. `moved` says which
  /// part the user moved (Lower, Upper, or Band = both by the same amount).
  using RangeRule = std::function<std::pair<int, int>(int lo, int hi, Part moved)>;
  /// One arrow-key step of a range part (Lower, Upper, Band) by `dir` cell layers; returns
  /// the range set.
  using StepRule = std::function<std::pair<int, int>(Part part, int dir)>;

  explicit RangeSlider(QWidget* parent = nullptr);

  /// Resets the axis: slice count, cell size (the band drags in whole cells) and survey
  /// numbering. Values are clamped to the new axis; rules are not called.
  void setAxis(int sliceCount, int cellSize, const surfwrap::AxisNumbering& numbering);
  /// Optional: how thumbs print a slice (default: the survey number from the numbering).
  void setLabelFunction(std::function<QString(int)> f);
  void setRangeRule(RangeRule rule) { rule_ = std::move(rule); }
  void setStepRule(StepRule rule) { step_ = std::move(rule); }
  /// Shows the given state (synchronising from the model) without calling any rule and
  /// without emitting signals.
  void setValues(int lo, int hi, int current);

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
  StepRule step_;
  std::function<QString(int)> labelFn_;
  Part selected_ = Part::Current;
  Part dragging_ = Part::None;
  double dragOffset_ = 0.0;  // slices between the press point and the dragged part's anchor
  int dragLo_ = 0, dragHi_ = 0;
};

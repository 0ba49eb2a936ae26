#pragma once
// A histogram with two draggable clip handles (thesis C.3.1.1, Fig. C.4 / C.7 / C.14):
// sets the target voxel range, or the display volume's clipping range.
#include <QWidget>

#include "surfwrap/core/histogram.h"

class HistogramPalette : public QWidget {
  Q_OBJECT
public:
  enum class Handle { None, Low, High };
  explicit HistogramPalette(QWidget* parent = nullptr);

  void setHistogram(const surfwrap::Histogram& h);
  const surfwrap::Histogram& histogram() const { return hist_; }
  double low() const { return lo_; }
  double high() const { return hi_; }
  /// Colour of the selected band (red for the target range, grey for display clipping).
  void setBandColor(const QColor& c) { band_ = c; update(); }
  /// A second range drawn (not dragged) in its own colour, e.g. the second target range.
  void setSecondRange(bool shown, double lo = 0.0, double hi = 0.0, const QColor& c = QColor(255, 220, 0));

  /// Widget x of a value and back (for drawing, dragging and tests).
  double valueX(double v) const;
  double xValue(double x) const;

  QSize sizeHint() const override { return QSize(320, 140); }
  QSize minimumSizeHint() const override { return QSize(160, 90); }

public slots:
  /// Sets both handles; an inverted pair is swapped, values are kept inside the histogram.
  void setRange(double lo, double hi);

signals:
  void rangeChanged(double lo, double hi);

protected:
  void paintEvent(QPaintEvent*) override;
  void mousePressEvent(QMouseEvent*) override;
  void mouseMoveEvent(QMouseEvent*) override;
  void mouseReleaseEvent(QMouseEvent*) override;

private:
  QRectF plotRect() const;
  surfwrap::Histogram hist_;
  double lo_ = 0.0, hi_ = 1.0;
  Handle drag_ = Handle::None;
  QColor band_{230, 30, 30};
  bool second_ = false;
  double lo2_ = 0.0, hi2_ = 0.0;
  QColor band2_{255, 220, 0};
};

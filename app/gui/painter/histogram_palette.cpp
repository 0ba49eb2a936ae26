#include "painter/histogram_palette.h"

#include <QMouseEvent>
#include <QPainter>

#include <algorithm>
#include <cmath>

HistogramPalette::HistogramPalette(QWidget* parent) : QWidget(parent) {
  setMinimumHeight(90);
  setToolTip(tr("Drag the two handles to set the range"));
}

void HistogramPalette::setHistogram(const surfwrap::Histogram& h) {
  hist_ = h;
  update();
}

QRectF HistogramPalette::plotRect() const {
  const double fh = fontMetrics().height();
  return QRectF(8, 4, std::max(10.0, width() - 16.0), std::max(10.0, height() - fh * 1.6 - 8));
}

double HistogramPalette::valueX(double v) const {
  const QRectF r = plotRect();
  const double span = hist_.hi > hist_.lo ? hist_.hi - hist_.lo : 1.0;
  return r.left() + (v - hist_.lo) / span * r.width();
}

double HistogramPalette::xValue(double x) const {
  const QRectF r = plotRect();
  const double span = hist_.hi > hist_.lo ? hist_.hi - hist_.lo : 1.0;
  return hist_.lo + (x - r.left()) / r.width() * span;
}

void HistogramPalette::setSecondRange(bool shown, double lo, double hi, const QColor& c) {
  second_ = shown;
  lo2_ = std::min(lo, hi);
  hi2_ = std::max(lo, hi);
  band2_ = c;
  update();
}

void HistogramPalette::setRange(double lo, double hi) {
  if (std::isnan(lo) || std::isnan(hi)) return;
  if (lo > hi) std::swap(lo, hi);
  if (hist_.hi > hist_.lo) {
    lo = std::clamp(lo, hist_.lo, hist_.hi);
    hi = std::clamp(hi, hist_.lo, hist_.hi);
  }
  if (lo == lo_ && hi == hi_) return;
  lo_ = lo;
  hi_ = hi;
  update();
  emit rangeChanged(lo_, hi_);
}

void HistogramPalette::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing);
  const QRectF r = plotRect();
  p.fillRect(rect(), palette().color(QPalette::Window));
  p.fillRect(r, palette().color(QPalette::Base));

  // Bars on a log scale: seismic and CT histograms are dominated by one peak.
  std::int64_t peak = 1;
  for (auto c : hist_.counts) peak = std::max(peak, c);
  const double logPeak = std::log1p(double(peak));
  const std::size_t n = hist_.counts.size();
  const double x0 = valueX(lo_), x1 = valueX(hi_);
  p.fillRect(QRectF(QPointF(x0, r.top()), QPointF(x1, r.bottom())),
             QColor(band_.red(), band_.green(), band_.blue(), 45));
  for (std::size_t b = 0; b < n; ++b) {
    const double h = std::log1p(double(hist_.counts[b])) / logPeak * r.height();
    const double bx0 = r.left() + r.width() * double(b) / double(n);
    const double bx1 = r.left() + r.width() * double(b + 1) / double(n);
    const double centre = hist_.binCentre(b);
    const bool inside = centre >= lo_ && centre <= hi_;
    const bool inside2 = second_ && centre >= lo2_ && centre <= hi2_;
    p.fillRect(QRectF(bx0, r.bottom() - h, std::max(1.0, bx1 - bx0), h),
               inside ? band_ : inside2 ? band2_ : palette().color(QPalette::Mid));
  }
  p.setPen(palette().color(QPalette::Dark));
  p.setBrush(Qt::NoBrush);
  p.drawRect(r);

  // Handles: vertical lines with a triangle grip under the plot.
  for (double x : {x0, x1}) {
    p.setPen(QPen(Qt::black, 1.5));
    p.drawLine(QPointF(x, r.top()), QPointF(x, r.bottom()));
    QPolygonF tri;
    tri << QPointF(x, r.bottom()) << QPointF(x - 6, r.bottom() + 9) << QPointF(x + 6, r.bottom() + 9);
    p.setBrush(band_.darker(120));
    p.drawPolygon(tri);
  }
  // Each handle's value under it (pushed apart when they would overlap); the histogram's
  // own extent in grey in the top corners.
  const QFontMetricsF fm(font());
  const QString tl = QString::number(lo_, 'g', 6), th = QString::number(hi_, 'g', 6);
  const double wl = fm.horizontalAdvance(tl) + 4, wh = fm.horizontalAdvance(th) + 4;
  double xl = std::clamp(x0 - wl / 2, 0.0, width() - wl), xh = std::clamp(x1 - wh / 2, 0.0, width() - wh);
  if (xl + wl > xh) {
    const double mid = (x0 + x1) / 2;
    xl = std::clamp(mid - wl, 0.0, width() - wl - wh);
    xh = xl + wl;
  }
  const double ty = r.bottom() + 9, th2 = height() - ty;
  p.setPen(palette().color(QPalette::WindowText));
  p.drawText(QRectF(xl, ty, wl, th2), Qt::AlignCenter, tl);
  p.drawText(QRectF(xh, ty, wh, th2), Qt::AlignCenter, th);
  p.setPen(palette().color(QPalette::Dark));
  const QRectF top = r.adjusted(3, 1, -3, 0);
  p.drawText(top, Qt::AlignLeft | Qt::AlignTop, QString::number(hist_.lo, 'g', 5));
  p.drawText(top, Qt::AlignRight | Qt::AlignTop, QString::number(hist_.hi, 'g', 5));
}

void HistogramPalette::mousePressEvent(QMouseEvent* e) {
  if (e->button() != Qt::LeftButton) return;
  const double x = e->position().x();
  const double dl = std::abs(x - valueX(lo_)), dh = std::abs(x - valueX(hi_));
  drag_ = dl <= dh ? Handle::Low : Handle::High;
  if (dl == dh && x > valueX(hi_)) drag_ = Handle::High;  // both at one spot: move the one on the side clicked
  mouseMoveEvent(e);
}

void HistogramPalette::mouseMoveEvent(QMouseEvent* e) {
  if (drag_ == Handle::None) return;
  const double v = xValue(e->position().x());
  // A handle cannot cross the other one.
  if (drag_ == Handle::Low)
    setRange(std::min(v, hi_), hi_);
  else
    setRange(lo_, std::max(v, lo_));
}

void HistogramPalette::mouseReleaseEvent(QMouseEvent*) { drag_ = Handle::None; }

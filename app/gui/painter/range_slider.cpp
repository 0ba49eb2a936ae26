#include "painter/range_slider.h"

#include <QKeyEvent>
#include <QMouseEvent>
#include <QPainter>
#include <QPainterPath>

#include <algorithm>
#include <cmath>

namespace {

const QColor kBand(255, 170, 40);        // orange band (Fig. 3.3)
const QColor kBandLight(255, 224, 110);  // yellow top of the band (Fig. C.5)
const QColor kThumb(205, 30, 30);        // red thumbs
const QColor kSelected(255, 255, 255);

}  // namespace

RangeSlider::RangeSlider(QWidget* parent) : QWidget(parent) {
  setFocusPolicy(Qt::StrongFocus);
  setMouseTracking(false);
  setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Fixed);
  setAccessibleName(tr("Range slider"));
}

void RangeSlider::setAxis(int sliceCount, int cellSize, const surfwrap::AxisNumbering& numbering) {
  count_ = std::max(sliceCount, 1);
  cell_ = std::max(cellSize, 1);
  numbering_ = numbering;
  setValues(lo_, hi_, current_);
  updateGeometry();
}

void RangeSlider::setLabelFunction(std::function<QString(int)> f) {
  labelFn_ = std::move(f);
  updateGeometry();
  update();
}

void RangeSlider::setValues(int lo, int hi, int current) {
  lo_ = std::clamp(lo, 0, count_ - 1);
  hi_ = std::clamp(hi, lo_, count_ - 1);
  current_ = std::clamp(current, 0, count_ - 1);
  update();
}

void RangeSlider::applyRange(int lo, int hi, Part moved) {
  std::pair<int, int> r;
  if (rule_) {
    r = rule_(lo, hi, moved);
  } else {
    if (moved == Part::Band) {  // keep the width; stop at the ends
      const int w = std::max(0, hi - lo);
      lo = std::clamp(lo, 0, std::max(0, count_ - 1 - w));
      hi = lo + w;
    }
    r.first = std::clamp(lo, 0, count_ - 1);
    r.second = std::clamp(hi, 0, count_ - 1);
    if (r.first > r.second) (moved == Part::Upper ? r.second : r.first) = (moved == Part::Upper ? r.first : r.second);
  }
  if (r.first == lo_ && r.second == hi_) return;
  lo_ = r.first;
  hi_ = r.second;
  update();
  emit rangeChanged(lo_, hi_);
}

void RangeSlider::setRange(int lo, int hi, Part moved) { applyRange(lo, hi, moved); }

void RangeSlider::setCurrent(int slice) {
  slice = std::clamp(slice, 0, count_ - 1);
  if (slice == current_) return;
  current_ = slice;
  update();
  emit currentChanged(current_);
}

void RangeSlider::selectPart(Part part) {
  selected_ = part;
  update();
}

void RangeSlider::stepSelected(int dir) {
  switch (selected_) {
    case Part::Lower:
    case Part::Upper:
    case Part::Band: {
      if (step_) {
        auto r = step_(selected_, dir);
        if (r.first != lo_ || r.second != hi_) {
          lo_ = r.first;
          hi_ = r.second;
          update();
          emit rangeChanged(lo_, hi_);
        }
      } else if (selected_ == Part::Lower) {
        applyRange(lo_ + dir * cell_, hi_, Part::Lower);
      } else if (selected_ == Part::Upper) {
        applyRange(lo_, hi_ + dir * cell_, Part::Upper);
      } else {
        applyRange(lo_ + dir * cell_, hi_ + dir * cell_, Part::Band);
      }
      break;
    }
    case Part::Current:
    case Part::None:
      setCurrent(current_ + dir);
      break;
  }
}

QString RangeSlider::label(int s) const {
  if (labelFn_) return labelFn_(s);
  const double v = numbering_.toSurvey(double(s));
  // 'g' with 10 significant digits prints 1234, 1234.5 or 4.004 exactly as the survey has them.
  return QString::number(v, 'g', 10);
}

// ---- geometry -------------------------------------------------------------------------

double RangeSlider::rowHeight() const { return std::ceil(fontMetrics().height() * 1.5); }

double RangeSlider::thumbWidth() const {
  // Wide enough for the longest number on this axis, so labels never clip.
  const QFontMetrics fm = fontMetrics();
  int w = std::max({fm.horizontalAdvance(label(0)), fm.horizontalAdvance(label(count_ - 1)),
                    fm.horizontalAdvance(QStringLiteral("-0000.0"))});
  return w + fm.height();
}

double RangeSlider::trackLeft() const { return thumbWidth() + 2.0; }
double RangeSlider::trackRight() const { return width() - thumbWidth() - 2.0; }

double RangeSlider::sliceX(double s) const {
  const double left = trackLeft(), right = trackRight();
  return left + (s + 0.5) / double(count_) * std::max(1.0, right - left);
}

int RangeSlider::sliceAt(double x) const {
  const double left = trackLeft(), right = trackRight();
  const double s = (x - left) / std::max(1.0, right - left) * double(count_) - 0.5;
  return std::clamp(int(std::lround(s)), 0, count_ - 1);
}

QRectF RangeSlider::bandRect() const {
  const double left = trackLeft(), right = trackRight();
  const double w = std::max(1.0, right - left) / double(count_);
  const double x0 = left + lo_ * w, x1 = left + (hi_ + 1) * w;
  return QRectF(x0, 2.0, std::max(2.0, x1 - x0), rowHeight());
}

QRectF RangeSlider::lowerThumbRect() const {
  const QRectF b = bandRect();
  return QRectF(b.left() - thumbWidth(), b.top(), thumbWidth(), b.height());
}

QRectF RangeSlider::upperThumbRect() const {
  const QRectF b = bandRect();
  return QRectF(b.right(), b.top(), thumbWidth(), b.height());
}

QRectF RangeSlider::currentThumbRect() const {
  const double tw = thumbWidth();
  double x = sliceX(current_) - tw / 2.0;
  x = std::clamp(x, 0.0, std::max(0.0, width() - tw));
  return QRectF(x, 2.0 + rowHeight() + 6.0, tw, rowHeight());
}

QSize RangeSlider::sizeHint() const { return QSize(int(thumbWidth() * 8), int(rowHeight() * 2 + 12)); }
QSize RangeSlider::minimumSizeHint() const { return QSize(int(thumbWidth() * 4), int(rowHeight() * 2 + 12)); }

RangeSlider::Part RangeSlider::partAt(const QPointF& p) const {
  if (currentThumbRect().contains(p)) return Part::Current;
  if (lowerThumbRect().contains(p)) return Part::Lower;
  if (upperThumbRect().contains(p)) return Part::Upper;
  if (bandRect().contains(p)) return Part::Band;
  return Part::None;
}

// ---- painting -------------------------------------------------------------------------

void RangeSlider::paintEvent(QPaintEvent*) {
  // All sizes derive from the font, and QPainter works in device-independent pixels, so
  // the control scales with the screen's device pixel ratio.
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing);
  const QPalette pal = palette();
  const double rh = rowHeight();
  const QRectF band = bandRect();

  // Track: the whole slice axis.
  QRectF track(trackLeft(), band.top() + rh * 0.3, trackRight() - trackLeft(), rh * 0.4);
  p.setPen(QPen(pal.color(QPalette::Mid), 1));
  p.setBrush(pal.color(QPalette::Base).darker(115));
  p.drawRoundedRect(track, 3, 3);

  // Band between the range thumbs.
  QLinearGradient g(band.topLeft(), band.bottomLeft());
  g.setColorAt(0.0, kBandLight);
  g.setColorAt(1.0, kBand);
  p.setPen(QPen(kBand.darker(140), selected_ == Part::Band && hasFocus() ? 2.0 : 1.0));
  p.setBrush(g);
  p.drawRect(band);

  const QFont f = font();
  auto drawThumb = [&](const QRectF& r, const QString& text, int pointing, bool selected) {
    // pointing: +1 = arrow toward the right (lower thumb), -1 = toward the left, 0 = up.
    QPainterPath path;
    const double a = std::min(r.height() / 2.0, 8.0);
    if (pointing > 0) {
      path.moveTo(r.left(), r.top());
      path.lineTo(r.right() - a, r.top());
      path.lineTo(r.right(), r.center().y());
      path.lineTo(r.right() - a, r.bottom());
      path.lineTo(r.left(), r.bottom());
    } else if (pointing < 0) {
      path.moveTo(r.right(), r.top());
      path.lineTo(r.left() + a, r.top());
      path.lineTo(r.left(), r.center().y());
      path.lineTo(r.left() + a, r.bottom());
      path.lineTo(r.right(), r.bottom());
    } else {
      path.moveTo(r.left(), r.top() + a * 0.6);
      path.lineTo(r.center().x() - a * 0.6, r.top() + a * 0.6);
      path.lineTo(r.center().x(), r.top() - 2);
      path.lineTo(r.center().x() + a * 0.6, r.top() + a * 0.6);
      path.lineTo(r.right(), r.top() + a * 0.6);
      path.lineTo(r.right(), r.bottom());
      path.lineTo(r.left(), r.bottom());
    }
    path.closeSubpath();
    QLinearGradient tg(r.topLeft(), r.bottomLeft());
    tg.setColorAt(0.0, kThumb.lighter(135));
    tg.setColorAt(1.0, kThumb.darker(120));
    p.setBrush(tg);
    p.setPen(QPen(selected && hasFocus() ? kSelected : kThumb.darker(170), selected && hasFocus() ? 2.0 : 1.0));
    p.drawPath(path);
    p.setPen(Qt::white);
    p.setFont(f);
    QRectF tr = r.adjusted(pointing < 0 ? a : 2, pointing == 0 ? a * 0.6 : 0, pointing > 0 ? -a : -2, 0);
    p.drawText(tr, Qt::AlignCenter, text);
  };

  drawThumb(lowerThumbRect(), label(lo_), +1, selected_ == Part::Lower);
  drawThumb(upperThumbRect(), label(hi_), -1, selected_ == Part::Upper);

  // Red line through the band at the current slice, down to its thumb.
  const QRectF ct = currentThumbRect();
  const double cx = sliceX(current_);
  p.setPen(QPen(QColor(230, 0, 0), 2.0));
  p.drawLine(QPointF(cx, band.top()), QPointF(cx, ct.top()));
  drawThumb(ct, label(current_), 0, selected_ == Part::Current || selected_ == Part::None);
}

// ---- interaction ----------------------------------------------------------------------

void RangeSlider::mousePressEvent(QMouseEvent* e) {
  if (e->button() != Qt::LeftButton) return QWidget::mousePressEvent(e);
  const QPointF pos = e->position();
  Part part = partAt(pos);
  if (part == Part::None && pos.y() > bandRect().bottom()) {
    // A click on the lower row moves the current slice there (like a slider's groove).
    setCurrent(sliceAt(pos.x()));
    part = Part::Current;
  }
  if (part == Part::None) return;
  selectPart(part);
  dragging_ = part;
  const double s = (pos.x() - trackLeft()) / std::max(1.0, trackRight() - trackLeft()) * count_ - 0.5;
  dragLo_ = lo_;
  dragHi_ = hi_;
  switch (part) {
    case Part::Lower: dragOffset_ = s - lo_; break;
    case Part::Upper: dragOffset_ = s - hi_; break;
    case Part::Band: dragOffset_ = s; break;
    default: dragOffset_ = s - current_; break;
  }
  e->accept();
}

void RangeSlider::mouseMoveEvent(QMouseEvent* e) {
  if (dragging_ == Part::None) return;
  const double s = (e->position().x() - trackLeft()) / std::max(1.0, trackRight() - trackLeft()) * count_ - 0.5;
  switch (dragging_) {
    case Part::Lower: applyRange(int(std::lround(s - dragOffset_)), hi_, Part::Lower); break;
    case Part::Upper: applyRange(lo_, int(std::lround(s - dragOffset_)), Part::Upper); break;
    case Part::Band: {
      // Move by whole cells so the width stays on the grid.
      const int delta = int(std::lround((s - dragOffset_) / cell_)) * cell_;
      applyRange(dragLo_ + delta, dragHi_ + delta, Part::Band);
      break;
    }
    default: setCurrent(int(std::lround(s - dragOffset_))); break;
  }
  e->accept();
}

void RangeSlider::mouseReleaseEvent(QMouseEvent* e) {
  dragging_ = Part::None;
  e->accept();
}

void RangeSlider::keyPressEvent(QKeyEvent* e) {
  switch (e->key()) {
    case Qt::Key_Left:
    case Qt::Key_Down: stepSelected(-1); break;
    case Qt::Key_Right:
    case Qt::Key_Up: stepSelected(+1); break;
    case Qt::Key_Home: if (selected_ == Part::Current) setCurrent(0); break;
    case Qt::Key_End: if (selected_ == Part::Current) setCurrent(count_ - 1); break;
    default: QWidget::keyPressEvent(e); return;
  }
  e->accept();
}

void RangeSlider::changeEvent(QEvent* e) {
  if (e->type() == QEvent::FontChange || e->type() == QEvent::ScreenChangeInternal) updateGeometry();
  QWidget::changeEvent(e);
}

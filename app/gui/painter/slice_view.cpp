#include "painter/slice_view.h"

#include <QApplication>
#include <QElapsedTimer>
#include <QKeyEvent>
#include <QMouseEvent>
#include <QPainter>
#include <QStyle>
#include <QToolButton>
#include <QWheelEvent>
#include <QWindow>

#include <algorithm>
#include <cmath>

#include "painter/painter_cursors.h"

using surfwrap::painter::Orientation;
using surfwrap::painter::Tool;

namespace {

// Brush radii offered by [ and ] and the toolbar menu (voxels).
const double kBrushSizes[] = {0.5, 1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64};

// Blend `c` with alpha a (0..255) over an opaque RGB pixel.
inline QRgb blend(QRgb under, const QColor& c, int a) {
  const int r = (qRed(under) * (255 - a) + c.red() * a) / 255;
  const int g = (qGreen(under) * (255 - a) + c.green() * a) / 255;
  const int b = (qBlue(under) * (255 - a) + c.blue() * a) / 255;
  return qRgb(r, g, b);
}

}  // namespace

SliceView::SliceView(surfwrap::painter::PainterModel& model, QWidget* parent) : QWidget(parent), model_(model) {
  setFocusPolicy(Qt::StrongFocus);
  setMouseTracking(true);
  setAttribute(Qt::WA_OpaquePaintEvent);
  setMinimumSize(200, 200);
  shownOrientation_ = model_.orientation();
  lut_ = painter_gui::makeLut(colormap_);
  const auto vr = model_.displayVolume().valueRange();
  clipLo_ = vr.first;
  clipHi_ = vr.second > vr.first ? vr.second : vr.first + 1.0;

  // Flash Paint (C.3.3.3): the paint blinks a few times per second.
  flashTimer_.setInterval(180);
  connect(&flashTimer_, &QTimer::timeout, this, [this] {
    flashOn_ = !flashOn_;
    compositeDirty_ = true;
    update();
  });

  maxButton_ = new QToolButton(this);
  maxButton_->setCheckable(true);
  maxButton_->setAutoRaise(true);
  maxButton_->setIcon(style()->standardIcon(QStyle::SP_TitleBarMaxButton));
  maxButton_->setToolTip(tr("Expand the slice display to fill the window (hides the control panel)"));
  maxButton_->setFocusPolicy(Qt::NoFocus);
  connect(maxButton_, &QToolButton::toggled, this, [this](bool on) {
    maxButton_->setIcon(style()->standardIcon(on ? QStyle::SP_TitleBarNormalButton : QStyle::SP_TitleBarMaxButton));
    emit maximizeToggled(on);
  });
  updateCursor();
}

SliceView::~SliceView() = default;

// ---- state ----------------------------------------------------------------------------

PainterTool SliceView::effectiveTool() const {
  if (shiftHeld_ && tool_ == PainterTool::Brush) return PainterTool::Eraser;
  if (shiftHeld_ && tool_ == PainterTool::Eraser) return PainterTool::Brush;
  return tool_;
}

void SliceView::setTool(PainterTool tool) {
  if (tool == tool_) return;
  if (model_.inStroke()) finishStroke();
  tool_ = tool;
  updateCursor();
  emit toolChanged(tool_);
}

void SliceView::setBrushRadius(double r) {
  r = std::clamp(r, 0.5, 256.0);
  if (r == brushRadius_) return;
  brushRadius_ = r;
  updateCursor();
  emit brushRadiusChanged(brushRadius_);
}

void SliceView::stepBrushSize(int dir) {
  const int n = int(std::size(kBrushSizes));
  int i = 0;
  while (i < n - 1 && kBrushSizes[i] < brushRadius_ - 1e-9) ++i;
  // i = first size >= current; step from there.
  if (dir > 0) {
    if (kBrushSizes[i] <= brushRadius_ + 1e-9) ++i;
    setBrushRadius(kBrushSizes[std::min(i, n - 1)]);
  } else {
    setBrushRadius(kBrushSizes[std::max(i - 1, 0)]);
  }
}

void SliceView::setHoldToPaint(bool on) {
  if (model_.inStroke()) finishStroke();
  holdToPaint_ = on;
}

void SliceView::setColormap(painter_gui::Colormap map) {
  colormap_ = map;
  lut_ = painter_gui::makeLut(map);
  baseDirty_ = true;
  update();
}

void SliceView::setClipRange(double lo, double hi) {
  if (!(lo < hi)) hi = lo + 1e-6 * std::max(1.0, std::abs(lo));
  clipLo_ = lo;
  clipHi_ = hi;
  baseDirty_ = true;
  update();
}

void SliceView::setPaintColor(const QColor& c) {
  paintColor_ = c;
  compositeDirty_ = true;
  update();
}
void SliceView::setTargetColor(const QColor& c) {
  targetColor_ = c;
  compositeDirty_ = true;
  update();
}
void SliceView::setSecondTargetColor(const QColor& c) {
  target2Color_ = c;
  compositeDirty_ = true;
  update();
}
void SliceView::setOnionSkin(bool on) {
  onion_ = on;
  compositeDirty_ = true;
  update();
}
void SliceView::setFlashPaint(bool on) {
  flash_ = on;
  flashOn_ = true;
  if (on)
    flashTimer_.start();
  else
    flashTimer_.stop();
  compositeDirty_ = true;
  update();
}

void SliceView::setAxisScale(const std::array<double, 3>& s) {
  for (double v : s)
    if (!(v > 0.0) || !std::isfinite(v)) return;
  axisScale_ = s;
  fitToView();
}

void SliceView::modelChanged(std::uint32_t flags) {
  using namespace surfwrap::painter;
  if (flags & (ChangeSlice | ChangeDisplay)) {
    baseDirty_ = targetsDirty_ = paintDirty_ = true;
  }
  if (model_.orientation() != shownOrientation_) {
    shownOrientation_ = model_.orientation();
    fitToView();  // a new slice shape: show all of it
  }
  if (flags & ChangeClassifier) targetsDirty_ = true;
  if (flags & (ChangePaint | ChangeCellSize)) paintDirty_ = true;
  if (flags & (ChangeRange | ChangeClassifier)) compositeDirty_ = true;
  compositeDirty_ = true;
  updateCursor();
  update();
}

// ---- geometry -------------------------------------------------------------------------

double SliceView::pixelsPerVoxelU() const {
  return zoom_ * axisScale_[std::size_t(surfwrap::painter::uAxis(model_.orientation()))];
}
double SliceView::pixelsPerVoxelV() const {
  return zoom_ * axisScale_[std::size_t(surfwrap::painter::vAxis(model_.orientation()))];
}

void SliceView::fitToView() {
  const auto o = model_.orientation();
  const double w = double(model_.sliceWidth(o)), h = double(model_.sliceHeight(o));
  const double su = axisScale_[std::size_t(surfwrap::painter::uAxis(o))];
  const double sv = axisScale_[std::size_t(surfwrap::painter::vAxis(o))];
  const double margin = 16.0;
  zoom_ = std::max(1e-3, std::min((width() - 2 * margin) / (w * su), (height() - 2 * margin) / (h * sv)));
  offset_ = QPointF((width() - w * su * zoom_) / 2.0, (height() - h * sv * zoom_) / 2.0);
  fitPending_ = false;
  updateCursor();
  update();
}

QPointF SliceView::toSlice(const QPointF& p) const {
  return QPointF((p.x() - offset_.x()) / pixelsPerVoxelU() - 0.5, (p.y() - offset_.y()) / pixelsPerVoxelV() - 0.5);
}

QPointF SliceView::toWidget(const QPointF& s) const {
  return QPointF(offset_.x() + (s.x() + 0.5) * pixelsPerVoxelU(), offset_.y() + (s.y() + 0.5) * pixelsPerVoxelV());
}

void SliceView::resizeEvent(QResizeEvent*) {
  const int b = maxButton_->sizeHint().width();
  maxButton_->setGeometry(width() - b - 8, 8, b, b);
  if (fitPending_) fitToView();
}

// ---- layers ---------------------------------------------------------------------------

void SliceView::rebuildBase() {
  const auto o = model_.orientation();
  const int w = int(model_.sliceWidth(o)), h = int(model_.sliceHeight(o));
  const std::vector<float> values = model_.displaySlice(o, model_.currentSlice());
  if (base_.width() != w || base_.height() != h) base_ = QImage(w, h, QImage::Format_RGB32);
  const double scale = 255.0 / (clipHi_ - clipLo_);
  for (int y = 0; y < h; ++y) {
    QRgb* row = reinterpret_cast<QRgb*>(base_.scanLine(y));
    const float* src = values.data() + std::size_t(y) * std::size_t(w);
    for (int x = 0; x < w; ++x) {
      const float v = src[x];
      if (std::isnan(v)) {
        row[x] = qRgb(0, 0, 0);
        continue;
      }
      const int idx = std::clamp(int((double(v) - clipLo_) * scale + 0.5), 0, 255);
      row[x] = lut_[std::size_t(idx)];
    }
  }
  baseDirty_ = false;
  compositeDirty_ = true;
}

void SliceView::rebuildTargets() {
  targets_ = model_.sliceTargets(model_.orientation(), model_.currentSlice());
  targetsDirty_ = false;
  compositeDirty_ = true;
}

void SliceView::rebuildPaint() {
  paint_ = model_.sliceCells(model_.orientation(), model_.currentSlice());
  paintDirty_ = false;
  compositeDirty_ = true;
}

void SliceView::composite() {
  if (baseDirty_) rebuildBase();
  if (targetsDirty_) rebuildTargets();
  if (paintDirty_) rebuildPaint();
  if (!compositeDirty_) return;
  const auto o = model_.orientation();
  const int w = base_.width(), h = base_.height();
  composite_ = base_.copy();
  // Thesis 3.5.2.2: out of range the target highlight is drawn at 50% opacity.
  const bool inRange = model_.isInRange();
  const int targetAlpha = inRange ? 255 : 128;
  const int paintAlpha = 110;  // "the paint color is always partially translucent" (C.3.3.3)
  const bool showPaint = !flash_ || flashOn_;
  const surfwrap::painter::SliceMask* onion = onion_ && model_.classifier() ? &model_.onionSkin(o) : nullptr;
  const bool haveTargets = std::ssize(targets_.values) == std::int64_t(w) * h;
  const bool havePaint = std::ssize(paint_.values) == std::int64_t(w) * h;
  const bool haveOnion = onion && std::ssize(onion->values) == std::int64_t(w) * h;
  for (int y = 0; y < h; ++y) {
    QRgb* row = reinterpret_cast<QRgb*>(composite_.scanLine(y));
    const std::size_t off = std::size_t(y) * std::size_t(w);
    for (int x = 0; x < w; ++x) {
      QRgb c = row[x];
      const std::uint8_t t = haveTargets ? targets_.values[off + std::size_t(x)] : 0;
      if (t == 1)
        c = blend(c, targetColor_, targetAlpha);
      else if (t == 2)
        c = blend(c, target2Color_, targetAlpha);
      else if (haveOnion && onion->values[off + std::size_t(x)])
        c = blend(c, targetColor_, targetAlpha / 3);  // onion skin: targets elsewhere in the slab
      if (showPaint && havePaint && paint_.values[off + std::size_t(x)]) {
        // The rim of the paint is drawn stronger so its border reads over busy targets.
        const auto& pv = paint_.values;
        const bool rim = x == 0 || y == 0 || x == w - 1 || y == h - 1 || !pv[off + std::size_t(x) - 1] ||
                         !pv[off + std::size_t(x) + 1] || !pv[off + std::size_t(x) - std::size_t(w)] ||
                         !pv[off + std::size_t(x) + std::size_t(w)];
        c = blend(c, paintColor_, rim ? 230 : paintAlpha);
      }
      row[x] = c;
    }
  }
  compositeDirty_ = false;
}

// ---- painting -------------------------------------------------------------------------

void SliceView::paintEvent(QPaintEvent*) {
  QElapsedTimer timer;
  timer.start();
  composite();
  QPainter p(this);
  const bool inRange = model_.isInRange();
  // Cue 1 (3.5.2.2): the background gradient turns from grey to colour in range.
  QLinearGradient g(0, 0, 0, height());
  if (inRange) {
    g.setColorAt(0.0, QColor(40, 70, 160));
    g.setColorAt(1.0, QColor(120, 175, 240));
  } else {
    g.setColorAt(0.0, QColor(70, 70, 70));
    g.setColorAt(1.0, QColor(165, 165, 165));
  }
  p.fillRect(rect(), g);

  const auto o = model_.orientation();
  const QRectF target(offset_.x(), offset_.y(), double(model_.sliceWidth(o)) * pixelsPerVoxelU(),
                      double(model_.sliceHeight(o)) * pixelsPerVoxelV());
  p.setRenderHint(QPainter::SmoothPixmapTransform, false);  // voxels stay crisp when zoomed
  p.drawImage(target, composite_);

  // Cue 2: a thick bright-orange border in the foreground, only in range.
  if (inRange) {
    const double bw = 7.0;
    p.setPen(QPen(QColor(255, 140, 0), bw));
    p.setBrush(Qt::NoBrush);
    p.drawRect(QRectF(rect()).adjusted(bw / 2, bw / 2, -bw / 2, -bw / 2));
  }
  // Slice name in the corner (survey numbering).
  p.setPen(Qt::white);
  p.drawText(QRectF(12, 8, width() - 60, fontMetrics().height() + 4), Qt::AlignLeft | Qt::AlignVCenter,
             QString("%1 %2").arg(QString::fromUtf8(surfwrap::painter::orientationName(o)),
                                  QString::fromStdString(model_.sliceLabel(o, model_.currentSlice()))));
  p.end();
  timing_.renderSeconds += double(timer.nsecsElapsed()) * 1e-9;
  ++timing_.renders;
}

void SliceView::updateCursor() {
  const double dpr = devicePixelRatioF();
  QString kind;
  QCursor c;
  if (spaceHeld_) {
    kind = "hand";
    c = QCursor(panning_ ? Qt::ClosedHandCursor : Qt::OpenHandCursor);
  } else if (!model_.isInRange()) {
    // Cue 3: the stop sign replaces the tool cursor out of range.
    kind = "stop";
    c = painter_gui::stopCursor(dpr);
  } else {
    const double diameter = 2.0 * brushRadius_ * std::sqrt(pixelsPerVoxelU() * pixelsPerVoxelV());
    switch (effectiveTool()) {
      case PainterTool::Brush: kind = "brush"; c = painter_gui::brushCursor(diameter, dpr); break;
      case PainterTool::Eraser: kind = "eraser"; c = painter_gui::eraserCursor(diameter, dpr); break;
      case PainterTool::FloodFill: kind = "bucket"; c = painter_gui::bucketCursor(dpr); break;
    }
  }
  if (kind == cursorKind_ && kind != "brush" && kind != "eraser") return;
  cursorKind_ = kind;
  setCursor(c);
}

// ---- interaction ----------------------------------------------------------------------

void SliceView::startStroke(const QPointF& pos) {
  const PainterTool t = effectiveTool();
  model_.beginStroke(t == PainterTool::Eraser ? Tool::Eraser : Tool::Brush);
  dabAt(pos);
}

void SliceView::dabAt(const QPointF& pos) {
  const QPointF s = toSlice(pos);
  QElapsedTimer timer;
  timer.start();
  try {
    // The model notifies the change; out of range it refuses (the stop cursor shows why).
    model_.dab(model_.orientation(), s.x(), s.y(), brushRadius_);
  } catch (const surfwrap::Error& e) {
    emit message(QString::fromUtf8(e.what()));  // never let an exception cross the Qt event loop
  }
  timing_.dabSeconds += double(timer.nsecsElapsed()) * 1e-9;
  ++timing_.dabs;
}

void SliceView::finishStroke() {
  if (!model_.inStroke()) return;
  model_.endStroke();
  emit strokeFinished();
}

void SliceView::mousePressEvent(QMouseEvent* e) {
  setFocus(Qt::MouseFocusReason);
  shiftHeld_ = e->modifiers() & Qt::ShiftModifier;
  if (spaceHeld_ && (e->button() == Qt::LeftButton)) {
    panning_ = true;
    panStart_ = e->position();
    panOffsetStart_ = offset_;
    updateCursor();
    return;
  }
  if (e->button() == Qt::MiddleButton) {  // middle drag pans as well
    panning_ = true;
    panStart_ = e->position();
    panOffsetStart_ = offset_;
    return;
  }
  if (e->button() != Qt::LeftButton) return;
  if (effectiveTool() == PainterTool::FloodFill) {
    const QPointF s = toSlice(e->position());
    try {
      QApplication::setOverrideCursor(Qt::WaitCursor);
      const auto r = model_.floodFill(model_.orientation(), s.x(), s.y());
      QApplication::restoreOverrideCursor();
      if (!r.applied && !r.reason.empty()) emit message(QString::fromStdString(r.reason));
      if (r.applied) emit strokeFinished();
    } catch (const surfwrap::Error& err) {
      QApplication::restoreOverrideCursor();
      emit message(QString::fromUtf8(err.what()));
    }
    return;
  }
  if (holdToPaint_) {
    startStroke(e->position());
  } else if (model_.inStroke()) {
    finishStroke();  // second click stops painting
  } else {
    startStroke(e->position());  // first click starts painting
  }
}

void SliceView::mouseMoveEvent(QMouseEvent* e) {
  const bool shift = e->modifiers() & Qt::ShiftModifier;
  if (shift != shiftHeld_ && !model_.inStroke()) {
    shiftHeld_ = shift;
    updateCursor();
  }
  if (panning_) {
    offset_ = panOffsetStart_ + (e->position() - panStart_);
    update();
    return;
  }
  if (model_.inStroke() && (!holdToPaint_ || (e->buttons() & Qt::LeftButton))) dabAt(e->position());
}

void SliceView::mouseReleaseEvent(QMouseEvent* e) {
  if (panning_) {
    panning_ = false;
    updateCursor();
    return;
  }
  if (e->button() == Qt::LeftButton && holdToPaint_) finishStroke();
}

void SliceView::wheelEvent(QWheelEvent* e) {
  // Zoom about the point under the cursor.
  const double steps = e->angleDelta().y() / 120.0;
  if (steps == 0.0) return;
  const QPointF anchor = e->position();
  const QPointF s = toSlice(anchor);
  zoom_ = std::clamp(zoom_ * std::pow(1.2, steps), 0.02, 200.0);
  const QPointF moved = toWidget(s);
  offset_ += anchor - moved;
  updateCursor();
  update();
  e->accept();
}

void SliceView::keyPressEvent(QKeyEvent* e) {
  switch (e->key()) {
    case Qt::Key_Space:
      if (!e->isAutoRepeat()) {
        spaceHeld_ = true;
        updateCursor();
      }
      return;
    case Qt::Key_Shift:
      shiftHeld_ = true;
      updateCursor();
      return;
    case Qt::Key_Left:
    case Qt::Key_Down: emit sliceStepRequested(-1); return;
    case Qt::Key_Right:
    case Qt::Key_Up: emit sliceStepRequested(+1); return;
    default: QWidget::keyPressEvent(e);
  }
}

void SliceView::keyReleaseEvent(QKeyEvent* e) {
  if (e->isAutoRepeat()) return;
  if (e->key() == Qt::Key_Space) {
    spaceHeld_ = false;
    panning_ = false;
    updateCursor();
  } else if (e->key() == Qt::Key_Shift) {
    shiftHeld_ = false;
    updateCursor();
  } else {
    QWidget::keyReleaseEvent(e);
  }
}

void SliceView::enterEvent(QEnterEvent*) {
  // Take the keyboard so Space and Shift work without a click, unless the user is typing.
  QWidget* f = QApplication::focusWidget();
  if (!f || !f->inherits("QLineEdit")) setFocus(Qt::OtherFocusReason);
  updateCursor();
}

void SliceView::leaveEvent(QEvent*) {}

void SliceView::focusOutEvent(QFocusEvent* e) {
  // A lost key release must not leave Space or Shift stuck.
  spaceHeld_ = shiftHeld_ = panning_ = false;
  updateCursor();
  QWidget::focusOutEvent(e);
}

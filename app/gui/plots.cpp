#include "plots.h"

#include <algorithm>
#include <cmath>

#include <QFontMetricsF>
#include <QPainter>
#include <QPainterPath>

namespace surfwrap::gui {

HistogramPlot::HistogramPlot(QWidget* parent) : QWidget(parent) {
  setMinimumHeight(64);
  setMaximumHeight(84);
  setToolTip("Histogram of the target volume (log counts); shaded: the target voxel range(s).");
}

void HistogramPlot::setHistogram(const Histogram& h) {
  hist_ = h;
  update();
}

void HistogramPlot::setRanges(std::optional<TargetRange> first, std::optional<TargetRange> second) {
  first_ = first;
  second_ = second;
  update();
}

void HistogramPlot::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), QColor(250, 250, 250));
  p.setPen(QColor(180, 180, 180));
  p.drawRect(rect().adjusted(0, 0, -1, -1));
  if (hist_.counts.empty() || !(hist_.hi > hist_.lo)) {
    p.setPen(Qt::gray);
    p.drawText(rect(), Qt::AlignCenter, "no volume");
    return;
  }
  const QRectF area = QRectF(rect()).adjusted(4, 4, -4, -16);
  auto xOf = [&](double v) { return area.left() + (v - hist_.lo) / (hist_.hi - hist_.lo) * area.width(); };
  for (const auto& r : {first_, second_}) {
    if (!r) continue;
    double x0 = std::clamp(xOf(r->lo), area.left(), area.right());
    double x1 = std::clamp(xOf(r->hi), area.left(), area.right());
    p.fillRect(QRectF(x0, area.top(), std::max(1.0, x1 - x0), area.height()), QColor(255, 190, 120, 150));
  }
  double maxLog = 0.0;
  for (auto c : hist_.counts) maxLog = std::max(maxLog, std::log1p(double(c)));
  if (maxLog <= 0.0) maxLog = 1.0;
  const double bw = area.width() / double(hist_.counts.size());
  p.setPen(Qt::NoPen);
  p.setBrush(QColor(70, 90, 140));
  for (std::size_t b = 0; b < hist_.counts.size(); ++b) {
    const double h = std::log1p(double(hist_.counts[b])) / maxLog * area.height();
    p.drawRect(QRectF(area.left() + b * bw, area.bottom() - h, std::max(bw, 1.0), h));
  }
  p.setPen(Qt::black);
  QFont f = font();
  f.setPointSizeF(7.5);
  p.setFont(f);
  p.drawText(QRectF(2, area.bottom() + 1, width() / 2.0, 14), Qt::AlignLeft, QString::number(hist_.lo, 'g', 4));
  p.drawText(QRectF(width() / 2.0, area.bottom() + 1, width() / 2.0 - 2, 14), Qt::AlignRight,
             QString::number(hist_.hi, 'g', 4));
}

StepPlot::StepPlot(QWidget* parent) : QWidget(parent) {
  setMinimumHeight(56);
  setMaximumHeight(70);
  setToolTip("Per cached step: fraction of fixed vertices (red) and mean vertex motion (blue, "
             "scaled to its maximum). Where both flatten, the wrap has converged.");
}

void StepPlot::setStats(std::vector<StepStats> stats) {
  stats_ = std::move(stats);
  update();
}

void StepPlot::setCurrentStep(int step) {
  current_ = step;
  update();
}

void StepPlot::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing);
  p.fillRect(rect(), QColor(250, 250, 250));
  p.setPen(QColor(180, 180, 180));
  p.drawRect(rect().adjusted(0, 0, -1, -1));
  if (stats_.size() < 2) {
    p.setPen(Qt::gray);
    p.drawText(rect(), Qt::AlignCenter, "Run to see convergence");
    return;
  }
  const QRectF area = QRectF(rect()).adjusted(4, QFontMetricsF(font()).height() + 3, -4, -4);
  const double n = double(stats_.size() - 1);
  double maxMotion = 1e-12;
  for (const auto& s : stats_) maxMotion = std::max(maxMotion, s.meanMotion);
  QPainterPath fixed, motion;
  for (std::size_t i = 0; i < stats_.size(); ++i) {
    const double x = area.left() + double(i) / n * area.width();
    const double yf = area.bottom() - std::clamp(stats_[i].fixedFraction, 0.0, 1.0) * area.height();
    const double ym = area.bottom() - stats_[i].meanMotion / maxMotion * area.height();
    if (i == 0) { fixed.moveTo(x, yf); motion.moveTo(x, ym); }
    else { fixed.lineTo(x, yf); motion.lineTo(x, ym); }
  }
  p.setPen(QPen(QColor(200, 40, 40), 1.5));
  p.drawPath(fixed);
  p.setPen(QPen(QColor(40, 80, 200), 1.5));
  p.drawPath(motion);
  const double xc = area.left() + std::clamp(double(current_), 0.0, n) / n * area.width();
  p.setPen(QPen(Qt::black, 1, Qt::DashLine));
  p.drawLine(QPointF(xc, area.top()), QPointF(xc, area.bottom()));
  // One header line: which step the dashed line marks, and its two values in their colours
  // (the default font size: the 7.5 pt used before was hard to read).
  const auto& cur = stats_[std::size_t(std::clamp(current_, 0, int(stats_.size()) - 1))];
  const QFontMetricsF fm(font());
  const double base = fm.ascent() + 1;
  const QString stepText = QString("step %1/%2").arg(std::clamp(current_, 0, int(n))).arg(int(n));
  const QString fixedText = QString("fixed %1%").arg(cur.fixedFraction * 100.0, 0, 'f', 1);
  const QString motionText = QString("motion %1 vox").arg(cur.meanMotion, 0, 'g', 3);
  double x = 4;
  p.setPen(QColor(60, 60, 60));
  p.drawText(QPointF(x, base), stepText);
  x += fm.horizontalAdvance(stepText + "   ");
  p.setPen(QColor(200, 40, 40));
  p.drawText(QPointF(x, base), fixedText);
  x += fm.horizontalAdvance(fixedText + "   ");
  p.setPen(QColor(40, 80, 200));
  p.drawText(QPointF(x, base), motionText);
}

}  // namespace surfwrap::gui

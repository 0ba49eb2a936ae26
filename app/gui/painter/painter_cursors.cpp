#include "painter/painter_cursors.h"

#include <QPainter>
#include <QPainterPath>
#include <QPixmap>

#include <algorithm>
#include <cmath>

namespace painter_gui {

namespace {

// A transparent pixmap of `side` logical pixels at the given ratio, with an antialiased painter.
QPixmap canvas(int side, double dpr) {
  QPixmap pm(int(std::ceil(side * dpr)), int(std::ceil(side * dpr)));
  pm.setDevicePixelRatio(dpr);
  pm.fill(Qt::transparent);
  return pm;
}

QCursor circleCursor(double diameterPx, double dpr, bool withX) {
  // X11 cursors are limited in size; beyond that the circle is clamped (the paint is exact anyway).
  const double d = std::clamp(diameterPx, 5.0, 250.0);
  const int side = int(std::ceil(d)) + 4;
  QPixmap pm = canvas(side, dpr);
  {
    QPainter p(&pm);
    p.setRenderHint(QPainter::Antialiasing);
    const QRectF r((side - d) / 2.0, (side - d) / 2.0, d, d);
    p.setBrush(QColor(255, 255, 255, 70));
    p.setPen(QPen(QColor(0, 0, 0, 160), 2.5));
    p.drawEllipse(r);
    p.setPen(QPen(QColor(255, 255, 255, 230), 1.2));
    p.drawEllipse(r);
    if (withX) {
      const double k = d / 2.0 * 0.7071;
      const QPointF c = r.center();
      for (const QPen& pen : {QPen(QColor(0, 0, 0, 160), 3.0), QPen(QColor(255, 255, 255, 230), 1.4)}) {
        p.setPen(pen);
        p.drawLine(c + QPointF(-k, -k), c + QPointF(k, k));
        p.drawLine(c + QPointF(-k, k), c + QPointF(k, -k));
      }
    }
  }
  return QCursor(pm, side / 2, side / 2);
}

}  // namespace

QCursor brushCursor(double diameterPx, double dpr) { return circleCursor(diameterPx, dpr, false); }
QCursor eraserCursor(double diameterPx, double dpr) { return circleCursor(diameterPx, dpr, true); }

QCursor bucketCursor(double dpr) {
  const int side = 28;
  QPixmap pm = canvas(side, dpr);
  {
    QPainter p(&pm);
    p.setRenderHint(QPainter::Antialiasing);
    // Tilted bucket body.
    QPainterPath body;
    body.moveTo(6, 11);
    body.lineTo(15, 3);
    body.lineTo(24, 12);
    body.lineTo(15, 21);
    body.closeSubpath();
    p.setPen(QPen(Qt::black, 1.6));
    p.setBrush(QColor(235, 235, 235));
    p.drawPath(body);
    // Handle.
    p.setBrush(Qt::NoBrush);
    p.drawArc(QRectF(9, 0, 10, 10), 30 * 16, 150 * 16);
    // Paint pouring out at the hot spot (bottom left).
    QPainterPath drip;
    drip.moveTo(6, 11);
    drip.cubicTo(2, 14, 1, 20, 3, 25);
    drip.cubicTo(5, 22, 6, 17, 9, 14);
    drip.closeSubpath();
    p.setBrush(QColor(40, 110, 230));
    p.setPen(QPen(Qt::black, 1.0));
    p.drawPath(drip);
  }
  return QCursor(pm, 3, 25);
}

QCursor stopCursor(double dpr) {
  const int side = 32;
  QPixmap pm = canvas(side, dpr);
  {
    QPainter p(&pm);
    p.setRenderHint(QPainter::Antialiasing);
    QPolygonF oct;
    const double rad = 14.5, c = side / 2.0;
    for (int i = 0; i < 8; ++i) {
      const double a = (22.5 + 45.0 * i) * M_PI / 180.0;
      oct << QPointF(c + rad * std::cos(a), c + rad * std::sin(a));
    }
    p.setPen(QPen(Qt::white, 2.0));
    p.setBrush(QColor(230, 0, 0));
    p.drawPolygon(oct);
    p.setPen(QPen(Qt::white, 3.0, Qt::SolidLine, Qt::RoundCap));
    p.drawLine(QPointF(c - 6, c - 6), QPointF(c + 6, c + 6));
    p.drawLine(QPointF(c - 6, c + 6), QPointF(c + 6, c - 6));
  }
  return QCursor(pm, side / 2, side / 2);
}

}  // namespace painter_gui

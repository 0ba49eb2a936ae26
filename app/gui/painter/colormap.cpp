#include "painter/colormap.h"

#include <algorithm>
#include <cmath>

namespace painter_gui {

namespace {

// Piecewise-linear interpolation through evenly spaced control colours.
Lut interpolate(std::initializer_list<QColor> stops) {
  Lut lut{};
  const std::vector<QColor> c(stops);
  const int n = int(c.size()) - 1;
  for (int i = 0; i < 256; ++i) {
    const double t = i / 255.0 * n;
    const int a = std::min(int(t), n - 1);
    const double f = t - a;
    auto mix = [&](int x, int y) { return int(std::lround(x + (y - x) * f)); };
    lut[std::size_t(i)] = qRgb(mix(c[a].red(), c[a + 1].red()), mix(c[a].green(), c[a + 1].green()),
                               mix(c[a].blue(), c[a + 1].blue()));
  }
  return lut;
}

}  // namespace

QStringList colormapNames() {
  return {QStringLiteral("Greyscale"), QStringLiteral("Seismic (red-white-blue)"), QStringLiteral("Rainbow"),
          QStringLiteral("Hot"), QStringLiteral("Viridis")};
}

Lut makeLut(Colormap map) {
  switch (map) {
    case Colormap::Greyscale: return interpolate({Qt::black, Qt::white});
    case Colormap::Seismic:  // low amplitudes red, zero white, high blue (the usual seismic map)
      return interpolate({QColor(128, 0, 0), QColor(230, 20, 20), Qt::white, QColor(20, 40, 230), QColor(0, 0, 110)});
    case Colormap::Rainbow:
      return interpolate({QColor(0, 0, 140), Qt::blue, Qt::cyan, Qt::green, Qt::yellow, Qt::red, QColor(128, 0, 0)});
    case Colormap::Hot: return interpolate({Qt::black, QColor(200, 0, 0), QColor(255, 160, 0), Qt::white});
    case Colormap::Viridis:
      return interpolate({QColor(68, 1, 84), QColor(59, 82, 139), QColor(33, 145, 140), QColor(94, 201, 98),
                          QColor(253, 231, 37)});
  }
  return interpolate({Qt::black, Qt::white});
}

}  // namespace painter_gui

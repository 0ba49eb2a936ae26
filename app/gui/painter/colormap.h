#pragma once
// Colormaps for the Mesh Painter's display volume (thesis C.3.3.2): a 256-entry lookup
// table applied after clipping the value range.
#include <QColor>
#include <QStringList>

#include <array>

namespace painter_gui {

enum class Colormap { Greyscale, Seismic, Rainbow, Hot, Viridis };

using Lut = std::array<QRgb, 256>;

/// Names in menu order (index = int(Colormap)).
QStringList colormapNames();
Lut makeLut(Colormap map);

}  // namespace painter_gui

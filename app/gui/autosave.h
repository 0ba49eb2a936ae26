#pragma once
// Autosave and crash recovery of the main window (issue 8: killing the application
// mid-painting and restarting offers the work back). The MainWindow members that write,
// offer and restore the autosave live in autosave.cpp; these are the shared helpers.
#include <array>
#include <cstdint>
#include <vector>

#include <QString>

#include "surfwrap/painter/cell_grid.h"

namespace surfwrap::gui {

/// Default autosave interval: a crash or a killed process never costs more than this.
constexpr int kDefaultAutosaveSeconds = 120;

/// `autosave.swproj` in the user's application data folder
/// (~/.local/share/SurfaceWrapping/surfwrap-gui/ on Linux; follows XDG_DATA_HOME).
QString defaultAutosavePath();

/// The painted cells as the project file lists them.
std::vector<std::array<std::int32_t, 3>> paintedCellList(const painter::CellGrid& cells);

}  // namespace surfwrap::gui

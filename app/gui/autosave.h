#pragma once
// Autosave and crash recovery of the main window (issue 8: killing the application
// mid-painting and restarting offers the work back). The MainWindow members that write,
// offer and restore the autosave live in autosave.cpp; these are the shared helpers.
#include <array>
#include <cstdint>
#include <vector>

#include <QString>
#include <QStringList>

#include "surfwrap/painter/cell_grid.h"

namespace surfwrap::gui {

/// Default autosave interval: a crash or a killed process never costs more than this.
constexpr int kDefaultAutosaveSeconds = 120;

/// The user's application data folder, where autosaves go
/// (~/.local/share/SurfaceWrapping/surfwrap-gui/ on Linux; follows XDG_DATA_HOME).
QString autosaveFolder();

/// A path of its own for each window (review M6): `autosave-<pid>-<start time>.swproj` in
/// autosaveFolder() (`-<n>` added for the n-th window of one process). While the window runs
/// it holds the lock `<file>.lock` (QLockFile), so other windows know the file is live.
QString defaultAutosavePath();

/// Autosaves in `folder` (`autosave.swproj` of older versions and `autosave-*.swproj`)
/// whose lock no live process holds, i.e. left by sessions that crashed or were killed:
/// what a start offers back, newest first. A lock of a dead process counts as free
/// (QLockFile checks the pid); so does a missing one.
QStringList crashedAutosaves(const QString& folder);

/// The painted cells as the project file lists them.
std::vector<std::array<std::int32_t, 3>> paintedCellList(const painter::CellGrid& cells);

}  // namespace surfwrap::gui

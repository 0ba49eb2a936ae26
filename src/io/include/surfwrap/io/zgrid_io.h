#pragma once
// Z-grid and pick files (thesis 3.5.3, C.4.2): XYZ point lists and ZMAP+ grids, mapped to
// the columns of a target volume through its survey numbering (AxisNumbering) or its
// index-to-world matrix. See docs/draping.md for the exact layouts.
//
// XYZ: whitespace columns, `#` comment lines. Default columns are `inline crossline Z` in
// survey numbers with Z in the volume's vertical unit (ms or m); a first comment line
// `# x y z` means world coordinates. Z values of -999.25, -9999, -99999, |Z| >= 1e29 or
// "nan" mark undefined nodes.
// ZMAP+: `!` comments, a five-line `@... HEADER, GRID, n` block, node-registered lattice
// xmin..xmax / ymin..ymax, values column by column (each column from ymax down), fixed
// field widths, `n` values per line.
#include <cstddef>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "surfwrap/core/volume.h"
#include "surfwrap/core/zgrid.h"

namespace surfwrap {

enum class ZGridCoordinates {
  Survey,  ///< inline, crossline, Z in survey numbers (the XYZ default)
  World,   ///< x, y, z through indexToWorld
};

enum class ZGridFormat { Xyz, Zmap };

/// By extension: .xyz (also .txt, .dat) and .zmap (also .zmp); throws UnsupportedError
/// for anything else.
ZGridFormat zgridFormatOf(const std::string& path);
/// True for paths zgridFormatOf accepts (the CLI's ZGRID vs MESH switch).
bool isZGridPath(const std::string& path);

struct ZGridWriteOptions {
  /// XYZ columns: survey (`inline crossline Z`) unless World.
  ZGridCoordinates coordinates = ZGridCoordinates::Survey;
  /// ZMAP+: a world x/y lattice when the grid's axes allow it (ZMAP+ is a map format);
  /// false writes inline/crossline numbers as the lattice.
  /// The world lattice needs the inline/crossline axes parallel to world x/y and a vertical
  /// sample axis; otherwise the writer falls back to survey numbers and says so in a `!`
  /// comment the reader understands.
  bool zmapWorld = true;
  bool writeUndefined = true;  ///< XYZ: write holes as `nullValue` rows (false: leave them out)
  double xyzNull = -999.25;    ///< XYZ undefined marker
  double zmapNull = 1.0e30;    ///< ZMAP+ null value
  int decimals = 4;            ///< digits after the point for Z (ZMAP+ field width 15 holds them)
  int zmapValuesPerLine = 5;   ///< ZMAP+ nodes per line (the common 5)
};

/// What a reader found (for messages and reports).
struct ZGridReadInfo {
  ZGridFormat format = ZGridFormat::Xyz;
  ZGridCoordinates coordinates = ZGridCoordinates::Survey;
  std::size_t records = 0;      ///< data rows (XYZ) or nodes (ZMAP+)
  std::size_t undefined = 0;    ///< rows/nodes carrying the null marker
  std::size_t outside = 0;      ///< defined points outside the target's columns
  std::size_t duplicates = 0;   ///< XYZ points that fell on an already filled column (averaged)
  std::size_t offNode = 0;      ///< XYZ points more than 0.01 column from a column centre
};

/// Reads the defined points of an XYZ file as index-space (i, j, k) of `grid` (picks for
/// infill need no column alignment). Throws IoError, FormatError "PATH:LINE: ...".
std::vector<glm::dvec3> readXyzPoints(const std::string& path, const Volume& grid, ZGridReadInfo* info = nullptr);

/// Reads an XYZ or ZMAP+ file (by extension) onto the columns of `grid`: XYZ points go to
/// their nearest column, ZMAP+ nodes are resampled bilinearly where they do not coincide
/// with columns. Throws IoError, FormatError (with line numbers), ValueError when no
/// defined value lands on the grid (numbering mismatch).
ZGrid readZGrid(const std::string& path, const Volume& grid, ZGridReadInfo* info = nullptr);
ZGrid readXyzZGrid(const std::string& path, const Volume& grid, ZGridReadInfo* info = nullptr);
ZGrid readZmapZGrid(const std::string& path, const Volume& grid, ZGridReadInfo* info = nullptr);

/// Writes by extension. Throws ValueError if the Z-grid does not match the grid's columns,
/// IoError if the file cannot be written (no partial file is left behind).
void writeZGrid(const std::string& path, const ZGrid& zgrid, const Volume& grid, const ZGridWriteOptions& options = {});
void writeXyzZGrid(const std::string& path, const ZGrid& zgrid, const Volume& grid, const ZGridWriteOptions& options = {});
void writeZmapZGrid(const std::string& path, const ZGrid& zgrid, const Volume& grid, const ZGridWriteOptions& options = {});

/// Writes index-space points (i, j, k) as XYZ (picks), same layouts as writeXyzZGrid.
void writeXyzPoints(const std::string& path, const std::vector<glm::dvec3>& points, const Volume& grid,
                    const ZGridWriteOptions& options = {});

}  // namespace surfwrap

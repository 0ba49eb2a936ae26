#pragma once
// Project files of surfwrap-gui (issue 6 item 3, issue 8 item 1): the volumes by path, the
// target thresholds, the painted cells, the process parameters, the basis mesh and the
// chosen step. A line-based text format ("surfwrap-project 1"), written atomically: a
// temporary file in the same folder, fsync, rename over the old file, the previous
// version kept as PATH.bak. Loading validates everything before returning, so a project
// that fails to load says why (FormatError "PATH:LINE: ...") and changes nothing.
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "surfwrap/core/classification.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/io/volume_io.h"

namespace surfwrap {

/// How a volume is shown (its Data List display options, thesis C.1). Every field is
/// optional: one not stored (older projects, or a hand-edited file) keeps the default the
/// window picks when it opens the volume (e.g. the clip range from the histogram).
/// Written as "display volume:N KEY VALUE..." lines.
struct VolumeDisplay {
  std::optional<std::string> colormap;               ///< "gray", "seismic" or "hot"
  std::optional<std::array<double, 2>> clip;          ///< histogram clip range: low, high
  std::optional<std::array<std::int64_t, 3>> slices;  ///< slice index along i, j, k (>= 0)
  std::optional<std::array<bool, 3>> slicesShown;     ///< each slice's "Show this slice" box
  std::optional<bool> visible;                        ///< the volume's Data List tick

  bool operator==(const VolumeDisplay&) const = default;
};

/// How a mesh or Z-grid is shown (Data List display options, thesis C.1 and C.6); fields as
/// in VolumeDisplay (not stored = the window's default for that kind of mesh).
struct MeshDisplay {
  std::optional<std::array<std::uint8_t, 3>> colour;  ///< solid colour, RGB ("#rrggbb")
  std::optional<bool> visible;                        ///< the Data List tick
  std::optional<bool> wireframe;
  std::optional<double> opacity;                      ///< 0 (invisible) .. 1 (opaque)
  std::optional<double> specular;                     ///< 0 (matte) .. 1 (glossy)
  std::optional<bool> highlightFixed;                 ///< Highlight Fixed Vertices (C.6.2)
  std::optional<bool> showIntersections;              ///< Show Intersections (C.6.1)
  /// Colour by the distance to another item: "none", "basis", "wrapped", "mesh:N" or
  /// "zgrid:N" (N = index into meshPaths / zgridPaths); never the mesh itself.
  std::optional<std::string> distanceTo;

  bool operator==(const MeshDisplay&) const = default;
};

struct ProjectFile {
  /// Volumes by path; "demo:NAME" stands for makeSynthetic(NAME). The first is the target
  /// unless `targetVolume` says otherwise.
  std::vector<std::string> volumePaths;
  /// How each volume was read, parallel to volumePaths (shorter = defaults for the rest).
  /// Only what says *what* is read is stored ("volopt KEY VALUE" lines after their volume,
  /// written when not the default): SEG-Y inline/crossline bytes, depth axis and minimum
  /// live fraction, the DICOM series UID, the VDB grid name. Cache and memory settings
  /// belong to the machine, not the project, and stay at their defaults. Old projects
  /// without these lines load with the defaults.
  std::vector<VolumeReadOptions> volumeOptions;
  int targetVolume = 0;
  /// Meshes and Z-grids imported from files (re-read on load).
  std::vector<std::string> meshPaths;
  std::vector<std::string> zgridPaths;
  TargetRange range{0.0, 0.0};          ///< first target range
  std::optional<TargetRange> range2;    ///< optional second range
  std::string process = "wrapping";     ///< "wrapping" or "draping"
  /// Process parameters as name/value words (e.g. {"elasticity","0.5"}), in file order.
  /// The io layer sits below deform, so app/ converts them to DeformParams and validates
  /// them before applying anything.
  std::vector<std::pair<std::string, std::string>> parameters;
  int cellSize = 0;                     ///< paint cell size (mesh resolution); 0 = no paint
  std::vector<std::array<std::int32_t, 3>> paintedCells;  ///< painted cell coordinates
  TriMesh basis;                        ///< basis mesh in the target's index space (may be empty)
  std::int64_t step = -1;               ///< the chosen step of the last Run; -1 = none
  /// Tighten Mesh history after Run: the step each click started from, replayed in order
  /// (each click appends a state), then `step` is shown.
  std::vector<std::int64_t> tightenFrom;
  /// Display options, parallel to volumePaths / meshPaths / zgridPaths (shorter = nothing
  /// stored for the rest; loading gives one entry per item). `wrappedDisplay` is the result
  /// of the re-run on load. Projects written before these existed load with none stored.
  std::vector<VolumeDisplay> volumeDisplay;
  std::vector<MeshDisplay> meshDisplay;
  std::vector<MeshDisplay> zgridDisplay;
  MeshDisplay basisDisplay;
  MeshDisplay wrappedDisplay;

  bool operator==(const ProjectFile& o) const;
};

/// Test hook: called before each stage of an atomic save ("write", "fsync", "rename",
/// "backup"); throwing from it simulates a failure (crash, full disk) at that point.
using SaveFaultHook = std::function<void(std::string_view stage)>;

/// Writes `project` atomically. On any failure the old file (if any) is untouched and no
/// temporary file is left behind; throws IoError naming the path.
void saveProject(const std::string& path, const ProjectFile& project, const SaveFaultHook& hook = {});

/// Reads a project; throws IoError (missing/unreadable file) or FormatError
/// "PATH:LINE: ..." for anything malformed (unknown version, bad numbers, parameters out
/// of their syntax, mesh indices out of range, truncated sections, reading options out of
/// range or before any volume, display options out of range or naming an item that is not
/// there). The result has one volumeOptions and volumeDisplay entry per volume, one
/// meshDisplay / zgridDisplay entry per mesh / Z-grid.
ProjectFile loadProject(const std::string& path);

/// The stored reading options of one volume (see ProjectFile::volumeOptions) as the KEY
/// VALUE words of its "volopt" lines, only those not at their defaults, in file order;
/// names are one word (%XX escapes). Shared by projects and the GUI's Open Recent list, so
/// both remember a volume the same way. Throws ValueError for options out of range.
std::vector<std::pair<std::string, std::string>> readOptionWords(const VolumeReadOptions& options);

/// Applies one KEY VALUE word of readOptionWords to `options`; throws ValueError naming
/// the problem for an unknown key or a bad value (`options` is then unchanged).
void applyReadOptionWord(VolumeReadOptions& options, std::string_view key, std::string_view value);

/// The text saveProject writes, and its parser (used by the fuzz target and tests).
std::string serializeProject(const ProjectFile& project);
ProjectFile parseProject(std::string_view text, const std::string& nameForErrors = "project");

}  // namespace surfwrap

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
/// range or before any volume). The result has one volumeOptions entry per volume.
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

#pragma once
// Volume readers and label-map writers. The format is chosen by extension (a folder is a
// DICOM series). Readers validate headers before allocating and throw FormatError /
// IoError / ResourceError / UnsupportedError with one clear message.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "surfwrap/core/progress.h"
#include "surfwrap/core/volume.h"

namespace surfwrap {

struct VolumeReadOptions {
  int inlineByte = 189;     ///< SEG-Y trace header byte of the inline number
  int crosslineByte = 193;  ///< SEG-Y trace header byte of the crossline number
  /// SEG-Y: the vertical axis is depth (m, or ft when the binary header says feet)
  /// instead of time in ms. SEG-Y rev1 has no reliable flag for this.
  bool segyDepth = false;
  /// SEG-Y: refuse grids where fewer than this fraction of the (inline, crossline) bins
  /// hold a trace; such grids almost always mean wrong inline/crossline byte positions.
  double segyMinLiveFraction = 0.05;
  /// SEG-Y: bytes of traces staged before they are scattered into the volume (the only
  /// memory used besides the voxels; larger batches transpose more cache-friendly).
  std::size_t segyStagingBytes = std::size_t(64) << 20;
  /// SEG-Y and OpenVDB: a volume whose voxels need at least this many bytes is converted
  /// once into a native little-endian cache file and memory-mapped from there; later
  /// loads of the unchanged file map the cache (no copy, no conversion). UINT64_MAX =
  /// never cache (always read into memory). See docs/io-seismic-dicom.md "Big volumes".
  std::uint64_t volumeCacheMinBytes = std::uint64_t(128) << 20;
  /// Cache folder; empty = $SURFWRAP_CACHE_DIR, else $XDG_CACHE_HOME/surfwrap, else
  /// ~/.cache/surfwrap.
  std::string volumeCacheDir;
  /// Most bytes the cache folder's entries may take together: after writing an entry, the
  /// least recently used others are removed until the rest fit (a load from the cache counts
  /// as a use). 0 = $SURFWRAP_CACHE_MAX_GB (gigabytes, e.g. 200 or 0.5), else 64 GiB.
  std::uint64_t volumeCacheMaxBytes = 0;
  /// Memory for one conversion pass into the cache (whole sample planes; capped at a
  /// quarter of the available memory). A bigger volume takes several passes.
  std::uint64_t volumeCacheSlabBytes = std::uint64_t(1) << 30;
  /// DICOM: the SeriesInstanceUID to read from a folder holding several series
  /// (empty = the folder must hold exactly one).
  std::string dicomSeriesUid;
  /// OpenVDB: the grid to read (empty = the first float grid).
  std::string vdbGridName;
};

/// .nii .nii.gz .nrrd .nhdr .mha .mhd .sgy .segy .vdb, or a DICOM folder.
Volume readVolume(const std::string& path, const VolumeReadOptions& options = {}, Progress* progress = nullptr);

/// One grid of an OpenVDB file, from its metadata only (no tree is read).
struct VdbGridInfo {
  std::string name;
  std::string valueType;  ///< OpenVDB's type name: "float", "double", "int32", "vec3s", ...
  /// A float or double grid: one readVolume can read (VolumeReadOptions::vdbGridName).
  bool readable = false;
  /// Active voxels and their index bounding box from the grid statistics OpenVDB writes
  /// by default; activeVoxels = -1 and an empty box when the file has none.
  std::int64_t activeVoxels = -1;
  std::array<int, 3> bboxMin{0, 0, 0}, bboxMax{-1, -1, -1};
};

/// The grids of the .vdb file `path`, in file order. The structure is checked first (the
/// same walk readVolume does), so a corrupt file gives FormatError and a missing one
/// IoError; nothing but metadata is read.
std::vector<VdbGridInfo> listVdbGrids(const std::string& path);

/// Writes a volume by extension (.nii, .nii.gz, .nrrd, .mha). For label maps pass the
/// source volume as `reference` so the header (affine, qform/sform codes) is reused and
/// the labels overlay the source exactly.
void writeVolume(const std::string& path, const Volume& volume, const Volume* reference = nullptr);

/// Lower-case extension including compound ones: ".nii.gz", ".sgy", "" for none.
std::string fileExtension(const std::string& path);

}  // namespace surfwrap

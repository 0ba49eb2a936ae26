#pragma once
// The image series of a DICOM folder, so a caller can offer the choice that
// VolumeReadOptions::dicomSeriesUid makes (instead of parsing the reader's refusal).
#include <cstdint>
#include <string>
#include <vector>

namespace surfwrap {

struct DicomSeriesInfo {
  std::string uid;          ///< SeriesInstanceUID; empty when the files carry none
  std::string description;  ///< SeriesDescription of the first file ("" when absent)
  std::int64_t files = 0;   ///< image files of the series
  std::int64_t images = 0;  ///< images (slices): the frames of multi-frame files counted
};

/// The image series in `folder` (searched recursively, as readVolume does), ordered by
/// UID. Files that are not DICOM are skipped; a corrupt DICOM file, a folder without
/// images or a missing folder throw the same typed errors readVolume gives.
std::vector<DicomSeriesInfo> listDicomSeries(const std::string& folder);

}  // namespace surfwrap

#pragma once
// Writes one uncompressed single-frame DICOM image (Explicit VR Little Endian) with the
// raw geometry attributes given. Used to build synthetic series for tests and demos; the
// attributes are written exactly as passed so tests control IPP/IOP/PixelSpacing.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace surfwrap {

struct DicomSlice {
  int rows = 0, columns = 0;
  std::vector<std::int16_t> pixels;  ///< rows*columns stored values, column index fastest
  std::array<double, 3> position{0, 0, 0};              ///< ImagePositionPatient (LPS, mm)
  std::array<double, 6> orientation{1, 0, 0, 0, 1, 0};  ///< ImageOrientationPatient: row dir, column dir
  std::array<double, 2> pixelSpacing{1, 1};  ///< PixelSpacing, DICOM order: between rows, between columns
  double sliceThickness = 1.0;               ///< written but (deliberately) not used by the reader
  double rescaleSlope = 1.0, rescaleIntercept = 0.0;
  int instanceNumber = 1;
  std::string studyUid, seriesUid;  ///< generated when empty
  std::string seriesDescription;
  std::string modality = "CT";
};

/// Throws IoError when the file cannot be written.
void writeDicomSlice(const std::string& path, const DicomSlice& slice);

/// A new globally unique DICOM UID.
std::string newDicomUid();

}  // namespace surfwrap

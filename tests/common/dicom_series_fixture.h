#pragma once
// A small DICOM series for the tests: `slices` 5 x 6 int16 slices 2 mm apart in `folder`,
// pixel value 100 k + 10 j + i, all with series UID `uid` and `description`.
#include <cstdint>
#include <filesystem>
#include <string>

#include "surfwrap/io/dicom_write.h"

namespace testfixtures {

inline void writeDicomSeries(const std::filesystem::path& folder, int slices, const std::string& uid,
                             const std::string& description) {
  std::filesystem::create_directories(folder);
  for (int k = 0; k < slices; ++k) {
    surfwrap::DicomSlice s;
    s.rows = 6;
    s.columns = 5;
    for (int j = 0; j < s.rows; ++j)
      for (int i = 0; i < s.columns; ++i) s.pixels.push_back(std::int16_t(100 * k + 10 * j + i));
    s.position = {0.0, 0.0, 2.0 * k};
    s.seriesUid = uid;
    s.seriesDescription = description;
    s.instanceNumber = k + 1;
    surfwrap::writeDicomSlice((folder / (uid + "_" + std::to_string(k) + ".dcm")).string(), s);
  }
}

}  // namespace testfixtures

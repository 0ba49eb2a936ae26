#pragma once
// Internal: one reader/writer per format, dispatched by volume_io.cpp. Not installed.
#include <string>

#include "surfwrap/core/progress.h"
#include "surfwrap/core/volume.h"
#include "surfwrap/io/volume_io.h"

namespace surfwrap::detail {

Volume readNifti(const std::string& path, Progress* progress);      // nifti.cpp
Volume readNrrd(const std::string& path, Progress* progress);       // nrrd.cpp
Volume readMetaImage(const std::string& path, Progress* progress);  // metaimage.cpp
Volume readSegy(const std::string& path, const VolumeReadOptions& options, Progress* progress);  // segy.cpp
Volume readDicomSeries(const std::string& folder, Progress* progress);  // dicom.cpp
Volume readDicomSeries(const std::string& folder, const VolumeReadOptions& options, Progress* progress);
Volume readVdb(const std::string& path, Progress* progress);        // vdb.cpp
Volume readVdb(const std::string& path, const VolumeReadOptions& options, Progress* progress);

void writeNifti(const std::string& path, const Volume& volume, const Volume* reference);
void writeNrrd(const std::string& path, const Volume& volume);
void writeMetaImage(const std::string& path, const Volume& volume);

}  // namespace surfwrap::detail

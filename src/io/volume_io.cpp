// Dispatch of volume reading/writing by file extension (a folder is a DICOM series).
#include "surfwrap/io/volume_io.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <sys/stat.h>

#include "formats.h"
#include "io_util.h"

namespace surfwrap {

std::string fileExtension(const std::string& path) {
  const auto slash = path.find_last_of('/');
  std::string name = detail::toLower(slash == std::string::npos ? path : path.substr(slash + 1));
  for (const char* compound : {".nii.gz"})
    if (name.size() > std::strlen(compound) && name.ends_with(compound)) return compound;
  const auto dot = name.find_last_of('.');
  if (dot == std::string::npos || dot == 0) return "";
  return name.substr(dot);
}

static const char* kReadable = ".nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd, .sgy, .segy, .vdb or a DICOM folder";
static const char* kWritable = ".nii, .nii.gz, .nrrd, .mha";

Volume readVolume(const std::string& path, const VolumeReadOptions& options, Progress* progress) {
  struct stat st {};
  errno = 0;
  if (::stat(path.c_str(), &st) != 0) detail::throwIoError("cannot open", path);
  if (S_ISDIR(st.st_mode)) return detail::readDicomSeries(path, options, progress);
  const std::string ext = fileExtension(path);
  if (ext == ".nii" || ext == ".nii.gz") return detail::readNifti(path, progress);
  if (ext == ".nrrd" || ext == ".nhdr") return detail::readNrrd(path, progress);
  if (ext == ".mha" || ext == ".mhd") return detail::readMetaImage(path, progress);
  if (ext == ".sgy" || ext == ".segy") return detail::readSegy(path, options, progress);
  if (ext == ".vdb") return detail::readVdb(path, options, progress);
  throw UnsupportedError("unknown volume format '" + (ext.empty() ? std::string("(no extension)") : ext) + "' of " +
                         path + "; supported: " + kReadable);
}

void writeVolume(const std::string& path, const Volume& volume, const Volume* reference) {
  const std::string ext = fileExtension(path);
  if (ext == ".nii" || ext == ".nii.gz") return detail::writeNifti(path, volume, reference);
  if (ext == ".nrrd") return detail::writeNrrd(path, volume);
  if (ext == ".mha") return detail::writeMetaImage(path, volume);
  throw UnsupportedError("cannot write volume format '" + (ext.empty() ? std::string("(no extension)") : ext) +
                         "' (" + path + "); supported: " + kWritable);
}

}  // namespace surfwrap

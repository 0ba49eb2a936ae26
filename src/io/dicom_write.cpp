// Minimal DICOM image writer (see dicom_write.h), built from a gdcm::DataSet element by element.
#include "surfwrap/io/dicom_write.h"

#include <cstdio>
#include <sstream>

#include <gdcmDataElement.h>
#include <gdcmDataSet.h>
#include <gdcmFile.h>
#include <gdcmFileMetaInformation.h>
#include <gdcmTransferSyntax.h>
#include <gdcmUIDGenerator.h>
#include <gdcmWriter.h>

#include "surfwrap/core/error.h"

namespace surfwrap {
namespace {

void putString(gdcm::DataSet& ds, std::uint16_t group, std::uint16_t element, gdcm::VR vr, std::string value) {
  // Even length; UIDs pad with NUL, text with spaces.
  if (value.size() % 2) value.push_back(vr == gdcm::VR::UI ? '\0' : ' ');
  gdcm::DataElement de(gdcm::Tag(group, element));
  de.SetVR(vr);
  de.SetByteValue(value.data(), gdcm::VL(std::uint32_t(value.size())));
  ds.Replace(de);
}

void putUShort(gdcm::DataSet& ds, std::uint16_t group, std::uint16_t element, std::uint16_t v) {
  gdcm::DataElement de(gdcm::Tag(group, element));
  de.SetVR(gdcm::VR::US);
  de.SetByteValue(reinterpret_cast<const char*>(&v), 2);  // little endian host = file order
  ds.Replace(de);
}

std::string decimals(const double* v, int n) {
  std::ostringstream s;
  s.precision(10);
  for (int k = 0; k < n; ++k) s << (k ? "\\" : "") << v[k];
  return s.str();
}

}  // namespace

std::string newDicomUid() {
  gdcm::UIDGenerator gen;
  return gen.Generate();
}

void writeDicomSlice(const std::string& path, const DicomSlice& s) {
  if (s.rows <= 0 || s.columns <= 0 || s.pixels.size() != std::size_t(s.rows) * std::size_t(s.columns))
    throw ValueError("DICOM slice: " + std::to_string(s.pixels.size()) + " pixels for " + std::to_string(s.columns) +
                     " x " + std::to_string(s.rows));
  gdcm::Writer writer;
  gdcm::File& file = writer.GetFile();
  gdcm::DataSet& ds = file.GetDataSet();
  const std::string sopClass = s.modality == "MR" ? "1.2.840.10008.5.1.4.1.1.4" : "1.2.840.10008.5.1.4.1.1.2";
  putString(ds, 0x0008, 0x0016, gdcm::VR::UI, sopClass);
  putString(ds, 0x0008, 0x0018, gdcm::VR::UI, newDicomUid());
  putString(ds, 0x0008, 0x0060, gdcm::VR::CS, s.modality);
  putString(ds, 0x0008, 0x103e, gdcm::VR::LO, s.seriesDescription);
  putString(ds, 0x0010, 0x0010, gdcm::VR::PN, "Synthetic^Phantom");
  putString(ds, 0x0018, 0x0050, gdcm::VR::DS, decimals(&s.sliceThickness, 1));
  putString(ds, 0x0020, 0x000d, gdcm::VR::UI, s.studyUid.empty() ? newDicomUid() : s.studyUid);
  putString(ds, 0x0020, 0x000e, gdcm::VR::UI, s.seriesUid.empty() ? newDicomUid() : s.seriesUid);
  putString(ds, 0x0020, 0x0013, gdcm::VR::IS, std::to_string(s.instanceNumber));
  putString(ds, 0x0020, 0x0032, gdcm::VR::DS, decimals(s.position.data(), 3));
  putString(ds, 0x0020, 0x0037, gdcm::VR::DS, decimals(s.orientation.data(), 6));
  putUShort(ds, 0x0028, 0x0002, 1);
  putString(ds, 0x0028, 0x0004, gdcm::VR::CS, "MONOCHROME2");
  putUShort(ds, 0x0028, 0x0010, std::uint16_t(s.rows));
  putUShort(ds, 0x0028, 0x0011, std::uint16_t(s.columns));
  putString(ds, 0x0028, 0x0030, gdcm::VR::DS, decimals(s.pixelSpacing.data(), 2));
  putUShort(ds, 0x0028, 0x0100, 16);
  putUShort(ds, 0x0028, 0x0101, 16);
  putUShort(ds, 0x0028, 0x0102, 15);
  putUShort(ds, 0x0028, 0x0103, 1);  // signed
  putString(ds, 0x0028, 0x1052, gdcm::VR::DS, decimals(&s.rescaleIntercept, 1));
  putString(ds, 0x0028, 0x1053, gdcm::VR::DS, decimals(&s.rescaleSlope, 1));
  gdcm::DataElement pixels(gdcm::Tag(0x7fe0, 0x0010));
  pixels.SetVR(gdcm::VR::OW);
  pixels.SetByteValue(reinterpret_cast<const char*>(s.pixels.data()), gdcm::VL(std::uint32_t(s.pixels.size() * 2)));
  ds.Replace(pixels);

  file.GetHeader().SetDataSetTransferSyntax(gdcm::TransferSyntax::ExplicitVRLittleEndian);
  writer.SetFileName(path.c_str());
  if (!writer.Write()) throw IoError("cannot write DICOM file '" + path + "'");
}

}  // namespace surfwrap

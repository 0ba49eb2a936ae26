// MetaImage reader (.mha with LOCAL data, .mhd with a separate data file; raw or zlib
// CompressedData) and writer (.mha, compressed). MetaImage geometry is ITK's LPS world;
// it is converted to RAS on reading and back on writing, like NRRD.
#include <cmath>
#include <map>
#include <sstream>

#include "formats.h"
#include "io_util.h"

namespace surfwrap::detail {
namespace {

bool metaType(const std::string& t, SampleType& out) {
  static const std::map<std::string, SampleType> types{
      {"MET_UCHAR", SampleType::UInt8},      {"MET_CHAR", SampleType::Int8},
      {"MET_SHORT", SampleType::Int16},      {"MET_USHORT", SampleType::UInt16},
      {"MET_INT", SampleType::Int32},        {"MET_UINT", SampleType::UInt32},
      {"MET_LONG", SampleType::Int32},       {"MET_ULONG", SampleType::UInt32},
      {"MET_LONG_LONG", SampleType::Int64},  {"MET_ULONG_LONG", SampleType::UInt64},
      {"MET_FLOAT", SampleType::Float32},    {"MET_DOUBLE", SampleType::Float64}};
  const auto it = types.find(t);
  if (it == types.end()) return false;
  out = it->second;
  return true;
}

const char* metaTypeName(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8: return "MET_UCHAR";
    case VoxelType::Int8: return "MET_CHAR";
    case VoxelType::Int16: return "MET_SHORT";
    case VoxelType::UInt16: return "MET_USHORT";
    case VoxelType::Float32: return "MET_FLOAT";
  }
  return "MET_FLOAT";
}

bool isTrue(const std::string& v) {
  const std::string l = toLower(v);
  return l == "true" || l == "1" || l == "yes";
}

}  // namespace

Volume readMetaImage(const std::string& path, Progress* progress) {
  InputFile f(path);
  std::map<std::string, std::string> fields;  // lower-case key -> value
  std::string line;
  bool sawDataFile = false;
  int lines = 0;
  while (f.readLine(line)) {
    if (++lines > 1000 || line.size() > 100000)
      throw FormatError("not a MetaImage header: " + path + " (no ElementDataFile line)");
    if (trim(line).empty()) continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos) throw FormatError("bad MetaImage header line '" + line.substr(0, 80) + "' in " + path);
    const std::string key = toLower(trim(line.substr(0, eq)));
    fields[key] = trim(line.substr(eq + 1));
    if (key == "elementdatafile") {
      sawDataFile = true;
      break;  // by definition the last header line; LOCAL data follows it
    }
  }
  if (!sawDataFile) throw FormatError("not a MetaImage header: " + path + " (no ElementDataFile line)");
  const std::uint64_t dataStart = f.tell();
  auto field = [&](std::initializer_list<const char*> names) -> const std::string* {
    for (const char* n : names)
      if (auto it = fields.find(n); it != fields.end()) return &it->second;
    return nullptr;
  };
  auto numbers = [&](const std::string* text, const char* what) {
    return text ? parseNumbers(*text, what, path) : std::vector<double>{};
  };

  if (const std::string* ot = field({"objecttype"}); ot && toLower(*ot) != "image")
    throw UnsupportedError("MetaImage " + path + " holds a '" + *ot + "', not an Image");
  const auto ndimV = numbers(field({"ndims"}), "NDims");
  if (ndimV.size() != 1 || (ndimV[0] != 2 && ndimV[0] != 3))
    throw UnsupportedError("MetaImage " + path + ": NDims must be 2 or 3");
  const int ndim = int(ndimV[0]);
  const auto dimSize = numbers(field({"dimsize"}), "DimSize");
  if (int(dimSize.size()) != ndim) throw FormatError("MetaImage " + path + ": DimSize must list " + std::to_string(ndim) + " sizes");
  for (double s : dimSize)
    if (!(s >= -9e18 && s <= 9e18) || s != std::floor(s)) throw FormatError("MetaImage " + path + ": bad DimSize");
  const Dims dims = checkedDims(std::int64_t(dimSize[0]), std::int64_t(dimSize[1]), ndim == 3 ? std::int64_t(dimSize[2]) : 1, path);
  if (const auto ch = numbers(field({"elementnumberofchannels"}), "ElementNumberOfChannels"); !ch.empty() && ch[0] != 1)
    throw UnsupportedError("MetaImage " + path + " has " + formatDouble(ch[0]) + " channels; only scalar images are supported");
  const std::string* et = field({"elementtype"});
  SampleType type;
  if (!et) throw FormatError("MetaImage " + path + " has no ElementType");
  if (!metaType(*et, type)) throw UnsupportedError("MetaImage ElementType '" + *et + "' in " + path + " is not supported");

  auto spacing = numbers(field({"elementspacing"}), "ElementSpacing");
  if (spacing.empty()) spacing = numbers(field({"elementsize"}), "ElementSize");
  const auto offsetV = numbers(field({"offset", "origin", "position"}), "Offset");
  const auto dirV = numbers(field({"transformmatrix", "rotation", "orientation"}), "TransformMatrix");
  if (!spacing.empty() && int(spacing.size()) != ndim) throw FormatError("MetaImage " + path + ": ElementSpacing needs " + std::to_string(ndim) + " values");
  if (!offsetV.empty() && int(offsetV.size()) != ndim) throw FormatError("MetaImage " + path + ": Offset needs " + std::to_string(ndim) + " values");
  if (!dirV.empty() && int(dirV.size()) != ndim * ndim)
    throw FormatError("MetaImage " + path + ": TransformMatrix needs " + std::to_string(ndim * ndim) + " values");
  // LPS index-to-world: TransformMatrix lists the direction of index axis a as values
  // [a*ndim .. a*ndim+ndim) (ITK MetaImageIO's order).
  glm::dmat4 lps(1.0);
  for (int a = 0; a < ndim; ++a) {
    const double s = spacing.empty() ? 1.0 : spacing[std::size_t(a)];
    for (int c = 0; c < ndim; ++c) {
      const double d = dirV.empty() ? (a == c ? 1.0 : 0.0) : dirV[std::size_t(a * ndim + c)];
      lps[a][c] = d * s;
    }
    lps[3][a] = offsetV.empty() ? 0.0 : offsetV[std::size_t(a)];
  }
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 3; ++r)
      if (!std::isfinite(lps[c][r])) throw FormatError("non-finite geometry in MetaImage header of " + path);
  if (std::abs(glm::determinant(glm::dmat3(lps))) < 1e-12)
    throw FormatError("MetaImage " + path + ": the index-to-world matrix is singular");

  const std::string* msb = field({"binarydatabyteordermsb", "elementbyteordermsb"});
  const bool bigEndian = msb && isTrue(*msb);
  const std::string* comp = field({"compresseddata"});
  const bool compressed = comp && isTrue(*comp);
  if (const std::string* bin = field({"binarydata"}); bin && !isTrue(*bin))
    throw UnsupportedError("MetaImage " + path + " has ASCII data (BinaryData = False); not supported");

  const std::string& dataFile = *field({"elementdatafile"});
  std::string dataPath = path;
  std::uint64_t offset = dataStart;
  if (dataFile != "LOCAL" && dataFile != "Local" && dataFile != "local") {
    if (dataFile.rfind("LIST", 0) == 0 || dataFile.find('%') != std::string::npos || dataFile.find(' ') != std::string::npos)
      throw UnsupportedError("MetaImage multi-file data ('" + dataFile + "') in " + path + " is not supported");
    dataPath = resolveRelative(path, dataFile);
    offset = 0;
    if (const std::string* hs = field({"headersize"})) {
      const std::int64_t size = parseWholeNumber(*hs, -1, std::int64_t(1) << 50, "HeaderSize", path);
      offset = size == -1 ? kFromEnd : std::uint64_t(size);
    }
  }

  SampleLayout layout;
  layout.type = type;
  layout.dims = dims;
  layout.swapBytes = bigEndian == hostIsLittleEndian() && sampleSize(type) > 1;
  std::string note;
  Volume v = readPayload(dataPath, offset, compressed, layout, note, progress);
  v.setIndexToWorld(flipLpsRas(lps));
  // Our own fields: survey numbering (MetaIO readers keep unknown fields as user fields).
  if (const std::string* seis = field({"surfwrapseismic"})) v.isSeismic = isTrue(*seis);
  for (int a = 0; a < 3; ++a)
    if (fields.count("surfwrapaxis" + std::to_string(a)))
      parseAxisNumbering(fields["surfwrapaxis" + std::to_string(a)], v.axes()[std::size_t(a)]);
  v.format = note.empty() ? "MetaImage" : "MetaImage (" + note + ")";
  v.sourcePath = path;
  return v;
}

void writeMetaImage(const std::string& path, const Volume& volume) {
  if (volume.empty()) throw ValueError("cannot write an empty volume to " + path);
  if (!hostIsLittleEndian()) throw UnsupportedError("writing MetaImage on a big-endian host is not supported");
  const glm::dmat4 lps = flipLpsRas(volume.indexToWorld());
  const glm::dvec3 sp = volume.spacing();
  std::ostringstream h;
  std::string orientation;
  h << "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\nCompressedData = True\n";
  const std::vector<std::uint8_t> packed = deflateBuffer(volume.bytes(), volume.byteCount(), false);
  h << "CompressedDataSize = " << packed.size() << "\nTransformMatrix =";
  for (int a = 0; a < 3; ++a) {
    glm::dvec3 d = glm::dvec3(lps[a]) / sp[a];
    for (int c = 0; c < 3; ++c) h << " " << formatDouble(d[c]);
    // ITK's letters name the side an axis comes from: +L is "R", +P is "A", +S is "I".
    int best = 0;
    for (int c = 1; c < 3; ++c)
      if (std::abs(d[c]) > std::abs(d[best])) best = c;
    orientation += d[best] >= 0 ? "RAI"[best] : "LPS"[best];
  }
  h << "\nOffset = " << formatDouble(lps[3][0]) << " " << formatDouble(lps[3][1]) << " " << formatDouble(lps[3][2]);
  h << "\nCenterOfRotation = 0 0 0\nAnatomicalOrientation = " << orientation;
  h << "\nElementSpacing = " << formatDouble(sp.x) << " " << formatDouble(sp.y) << " " << formatDouble(sp.z);
  h << "\nDimSize = " << volume.nx() << " " << volume.ny() << " " << volume.nz();
  h << "\nSurfwrapSeismic = " << (volume.isSeismic ? "True" : "False");
  for (int a = 0; a < 3; ++a) h << "\nSurfwrapAxis" << a << " = " << axisNumberingText(volume.axes()[std::size_t(a)]);
  h << "\nElementType = " << metaTypeName(volume.type()) << "\nElementDataFile = LOCAL\n";
  const std::string header = h.str();
  writeFileBytes(path, {header, std::string_view(reinterpret_cast<const char*>(packed.data()), packed.size())});
}

}  // namespace surfwrap::detail

// NRRD reader (.nrrd attached, .nhdr detached; raw, gzip and ascii encodings) and writer
// (.nrrd, gzip). World is RAS like NIfTI: an LPS ("left-posterior-superior") or LAS space
// is converted on reading, so all medical world coordinates in surfwrap are RAS.
#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "formats.h"
#include "io_util.h"

namespace surfwrap::detail {
namespace {

bool nrrdType(const std::string& t, SampleType& out) {
  static const std::map<std::string, SampleType> types{
      {"uchar", SampleType::UInt8},          {"unsigned char", SampleType::UInt8},
      {"uint8", SampleType::UInt8},          {"uint8_t", SampleType::UInt8},
      {"signed char", SampleType::Int8},     {"int8", SampleType::Int8},
      {"int8_t", SampleType::Int8},          {"short", SampleType::Int16},
      {"short int", SampleType::Int16},      {"signed short", SampleType::Int16},
      {"signed short int", SampleType::Int16}, {"int16", SampleType::Int16},
      {"int16_t", SampleType::Int16},        {"ushort", SampleType::UInt16},
      {"unsigned short", SampleType::UInt16}, {"unsigned short int", SampleType::UInt16},
      {"uint16", SampleType::UInt16},        {"uint16_t", SampleType::UInt16},
      {"int", SampleType::Int32},            {"signed int", SampleType::Int32},
      {"int32", SampleType::Int32},          {"int32_t", SampleType::Int32},
      {"uint", SampleType::UInt32},          {"unsigned int", SampleType::UInt32},
      {"uint32", SampleType::UInt32},        {"uint32_t", SampleType::UInt32},
      {"longlong", SampleType::Int64},       {"long long", SampleType::Int64},
      {"long long int", SampleType::Int64},  {"signed long long", SampleType::Int64},
      {"signed long long int", SampleType::Int64}, {"int64", SampleType::Int64},
      {"int64_t", SampleType::Int64},        {"ulonglong", SampleType::UInt64},
      {"unsigned long long", SampleType::UInt64}, {"unsigned long long int", SampleType::UInt64},
      {"uint64", SampleType::UInt64},        {"uint64_t", SampleType::UInt64},
      {"float", SampleType::Float32},        {"double", SampleType::Float64}};
  const auto it = types.find(t);
  if (it == types.end()) return false;
  out = it->second;
  return true;
}

const char* nrrdTypeName(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8: return "uint8";
    case VoxelType::Int8: return "int8";
    case VoxelType::Int16: return "int16";
    case VoxelType::UInt16: return "uint16";
    case VoxelType::Float32: return "float";
  }
  return "float";
}

/// "(1,0,0) none (0, 2.5,0)" -> one entry per axis; `none` gives an empty vector.
std::vector<std::vector<double>> parseDirections(const std::string& text, const std::string& path) {
  std::vector<std::vector<double>> out;
  std::size_t i = 0;
  while (i < text.size()) {
    if (std::isspace(static_cast<unsigned char>(text[i]))) {
      ++i;
    } else if (text[i] == '(') {
      const auto close = text.find(')', i);
      if (close == std::string::npos) throw FormatError("unclosed '(' in space directions of " + path);
      out.push_back(parseNumbers(text.substr(i + 1, close - i - 1), "space directions", path));
      i = close + 1;
    } else if (text.compare(i, 4, "none") == 0) {
      out.emplace_back();
      i += 4;
    } else {
      throw FormatError("bad space directions '" + text + "' in " + path);
    }
  }
  return out;
}

}  // namespace

Volume readNrrd(const std::string& path, Progress* progress) {
  InputFile f(path);
  std::string line;
  if (!f.readLine(line) || line.rfind("NRRD", 0) != 0)
    throw FormatError("not a NRRD file: " + path + " (it must start with NRRD000x)");
  std::map<std::string, std::string> fields, keyValues;
  bool sawBlank = false;
  while (f.readLine(line)) {
    if (line.empty()) {
      sawBlank = true;
      break;
    }
    if (line[0] == '#') continue;
    if (const auto kv = line.find(":="); kv != std::string::npos) {  // key/value pairs
      keyValues[trim(line.substr(0, kv))] = trim(line.substr(kv + 2));
      continue;
    }
    const auto colon = line.find(": ");
    if (colon == std::string::npos) throw FormatError("bad NRRD header line '" + line + "' in " + path);
    fields[toLower(trim(line.substr(0, colon)))] = trim(line.substr(colon + 2));
  }
  const std::uint64_t dataStart = f.tell();
  auto field = [&](std::initializer_list<const char*> names) -> const std::string* {
    for (const char* n : names)
      if (auto it = fields.find(n); it != fields.end()) return &it->second;
    return nullptr;
  };

  const std::string* typeText = field({"type"});
  const std::string* dimText = field({"dimension"});
  const std::string* sizesText = field({"sizes"});
  if (!typeText || !dimText || !sizesText)
    throw FormatError("incomplete NRRD header in " + path + ": type, dimension and sizes are required");
  SampleType type;
  if (!nrrdType(toLower(*typeText), type))
    throw UnsupportedError("NRRD type '" + *typeText + "' in " + path + " is not supported (block data?)");
  const std::vector<double> dimNum = parseNumbers(*dimText, "dimension", path);
  const std::vector<double> sizes = parseNumbers(*sizesText, "sizes", path);
  if (dimNum.size() != 1 || dimNum[0] < 1 || dimNum[0] > 16 || double(int(dimNum[0])) != dimNum[0])
    throw FormatError("bad NRRD dimension '" + *dimText + "' in " + path);
  const int ndim = int(dimNum[0]);
  if (int(sizes.size()) != ndim)
    throw FormatError("NRRD sizes '" + *sizesText + "' in " + path + " do not match dimension " + std::to_string(ndim));
  for (double s : sizes)
    if (!(s >= -9e18 && s <= 9e18) || s != std::floor(s))
      throw FormatError("bad NRRD sizes '" + *sizesText + "' in " + path);
  // Spatial axes: at most three; extra axes must have size 1 (e.g. a singleton component).
  // Spatial axes: at most three. An extra axis must be a singleton, first (a component
  // axis) or last (time).
  std::vector<int> axes;
  for (int a = 0; a < ndim; ++a) axes.push_back(a);
  while (axes.size() > 3) {
    if (sizes[std::size_t(axes.back())] == 1) axes.pop_back();
    else if (sizes[std::size_t(axes.front())] == 1) axes.erase(axes.begin());
    else
      throw UnsupportedError("NRRD " + path + " has " + std::to_string(ndim) +
                             " non-singleton axes; only scalar 2D/3D volumes are supported");
  }
  std::int64_t n[3] = {1, 1, 1};
  for (std::size_t a = 0; a < axes.size(); ++a) n[a] = std::int64_t(sizes[std::size_t(axes[a])]);
  const Dims dims = checkedDims(n[0], n[1], n[2], path);

  // Geometry: space directions + origin, else spacings.
  glm::dmat4 m(1.0);
  const std::string* dirText = field({"space directions"});
  const std::string* originText = field({"space origin"});
  const std::string* spacingText = field({"spacings"});
  if (dirText) {
    const auto dirs = parseDirections(*dirText, path);
    if (int(dirs.size()) != ndim)
      throw FormatError("NRRD space directions in " + path + " list " + std::to_string(dirs.size()) + " axes, dimension is " +
                        std::to_string(ndim));
    for (std::size_t a = 0; a < axes.size(); ++a) {
      const auto& d = dirs[std::size_t(axes[a])];
      if (d.empty()) throw UnsupportedError("NRRD " + path + ": a spatial axis has space direction 'none'");
      if (d.size() > 3 || d.size() < 2) throw FormatError("NRRD space directions in " + path + " must be 2D or 3D vectors");
      for (std::size_t c = 0; c < d.size(); ++c) m[int(a)][int(c)] = d[c];
    }
  } else if (spacingText) {
    const auto sp = parseNumbers(*spacingText, "spacings", path);
    if (int(sp.size()) != ndim) throw FormatError("NRRD spacings in " + path + " do not match dimension");
    for (std::size_t a = 0; a < axes.size(); ++a) {
      const double s = sp[std::size_t(axes[a])];
      m[int(a)][int(a)] = std::isfinite(s) && s != 0 ? s : 1.0;
    }
  }
  if (originText) {
    const auto o = parseNumbers(*originText, "space origin", path);
    if (o.size() < 2 || o.size() > 3) throw FormatError("NRRD space origin in " + path + " must have 2 or 3 values");
    for (std::size_t c = 0; c < o.size(); ++c) m[3][int(c)] = std::isfinite(o[c]) ? o[c] : 0.0;
  }
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 3; ++r)
      if (!std::isfinite(m[c][r])) throw FormatError("non-finite geometry in NRRD header of " + path);
  if (std::abs(glm::determinant(glm::dmat3(m))) < 1e-12)
    throw FormatError("NRRD " + path + ": the index-to-world matrix is singular");
  std::string space = field({"space"}) ? toLower(*field({"space"})) : "";
  if (space == "left-posterior-superior" || space == "lps") {
    m = flipLpsRas(m);
  } else if (space == "left-anterior-superior" || space == "las") {
    for (int c = 0; c < 4; ++c) m[c][0] = -m[c][0];
  }

  // Encoding and data location.
  const std::string encoding = field({"encoding"}) ? toLower(*field({"encoding"})) : "";
  if (encoding.empty()) throw FormatError("incomplete NRRD header in " + path + ": no encoding");
  const bool gzip = encoding == "gzip" || encoding == "gz";
  const bool rawEnc = encoding == "raw";
  const bool ascii = encoding == "ascii" || encoding == "text" || encoding == "txt";
  if (!gzip && !rawEnc && !ascii)
    throw UnsupportedError("NRRD encoding '" + encoding + "' in " + path + " is not supported (raw, gzip, ascii are)");
  const std::string endian = field({"endian"}) ? toLower(*field({"endian"})) : "little";
  if (endian != "little" && endian != "big") throw FormatError("bad NRRD endian '" + endian + "' in " + path);

  std::string dataPath = path;
  std::uint64_t offset = dataStart;
  if (const std::string* df = field({"data file", "datafile"})) {
    if (df->rfind("LIST", 0) == 0 || df->find(' ') != std::string::npos)
      throw UnsupportedError("NRRD multi-file data ('" + *df + "') in " + path + " is not supported");
    dataPath = resolveRelative(path, *df);
    offset = 0;
  } else if (!sawBlank) {
    throw FormatError("NRRD " + path + " has neither attached data (after a blank line) nor a data file");
  }
  std::int64_t lineSkip = 0, byteSkip = 0;
  constexpr std::int64_t kMaxSkip = std::int64_t(1) << 50;
  if (const std::string* ls = field({"line skip", "lineskip"})) lineSkip = parseWholeNumber(*ls, 0, kMaxSkip, "line skip", path);
  if (const std::string* bs = field({"byte skip", "byteskip"})) byteSkip = parseWholeNumber(*bs, -1, kMaxSkip, "byte skip", path);
  if (lineSkip > 0) {
    InputFile d(dataPath);
    d.seek(offset);
    std::string skipped;
    for (std::int64_t i = 0; i < lineSkip; ++i)
      if (!d.readLine(skipped)) throw FormatError("NRRD data file " + dataPath + " ends within its line skip");
    offset = d.tell();
  }

  SampleLayout layout;
  layout.type = type;
  layout.dims = dims;
  layout.swapBytes = (endian == "big") == hostIsLittleEndian() && sampleSize(type) > 1;
  std::string note;
  Volume v;
  if (ascii) {
    InputFile d(dataPath);
    d.seek(offset);
    const std::vector<std::uint8_t> text = d.readRest();
    // Each ascii value takes at least two characters (digit + separator).
    checkRawClaim(std::uint64_t(dims.count()) * 2 - 1, text.size(), dataPath);
    const std::vector<double> values =
        parseNumbers(std::string_view(reinterpret_cast<const char*>(text.data()), text.size()), "ascii data", dataPath);
    if (std::int64_t(values.size()) < dims.count())
      throw FormatError("truncated: NRRD " + dataPath + " holds " + std::to_string(values.size()) + " values, header claims " +
                        std::to_string(dims.count()));
    const bool native = int(type) <= int(SampleType::Float32);
    v = Volume(dims, native ? VoxelType(int(type)) : VoxelType::Float32);
    for (std::int64_t i = 0; i < dims.count(); ++i) v.setValue(i, values[std::size_t(i)]);
    if (!native) note = std::string(sampleTypeName(type)) + " converted to float32";
  } else if (gzip) {
    if (byteSkip != 0) throw UnsupportedError("NRRD byte skip with gzip encoding is not supported (" + path + ")");
    v = readPayload(dataPath, offset, true, layout, note, progress);
  } else {
    v = readPayload(dataPath, byteSkip == -1 ? kFromEnd : offset + std::uint64_t(byteSkip), false, layout, note, progress);
  }
  v.setIndexToWorld(m);
  // Our own key/values: survey numbering (ignored by other programs).
  if (auto it = keyValues.find("surfwrap seismic"); it != keyValues.end()) v.isSeismic = it->second == "true";
  for (int a = 0; a < 3; ++a)
    if (auto it = keyValues.find("surfwrap axis " + std::to_string(a)); it != keyValues.end())
      parseAxisNumbering(it->second, v.axes()[std::size_t(a)]);
  v.format = note.empty() ? "NRRD" : "NRRD (" + note + ")";
  v.sourcePath = path;
  return v;
}

void writeNrrd(const std::string& path, const Volume& volume) {
  if (volume.empty()) throw ValueError("cannot write an empty volume to " + path);
  if (!hostIsLittleEndian()) throw UnsupportedError("writing NRRD on a big-endian host is not supported");
  const glm::dmat4& m = volume.indexToWorld();
  std::ostringstream h;
  h << "NRRD0004\n# Written by surfwrap\n";
  h << "type: " << nrrdTypeName(volume.type()) << "\ndimension: 3\n";
  // World coordinates are RAS for medical data; seismic worlds have no anatomical space.
  if (volume.isSeismic) h << "space dimension: 3\n";
  else h << "space: right-anterior-superior\n";
  h << "sizes: " << volume.nx() << " " << volume.ny() << " " << volume.nz() << "\n";
  h << "space directions:";
  for (int c = 0; c < 3; ++c)
    h << " (" << formatDouble(m[c][0]) << "," << formatDouble(m[c][1]) << "," << formatDouble(m[c][2]) << ")";
  h << "\nkinds: domain domain domain\nendian: little\nencoding: gzip\n";
  h << "surfwrap seismic:=" << (volume.isSeismic ? "true" : "false") << "\n";
  for (int a = 0; a < 3; ++a) h << "surfwrap axis " << a << ":=" << axisNumberingText(volume.axes()[std::size_t(a)]) << "\n";
  h << "space origin: (" << formatDouble(m[3][0]) << "," << formatDouble(m[3][1]) << "," << formatDouble(m[3][2]) << ")\n\n";
  const std::string header = h.str();
  const std::vector<std::uint8_t> packed = deflateBuffer(volume.bytes(), volume.byteCount(), true);
  writeFileBytes(path, {header, std::string_view(reinterpret_cast<const char*>(packed.data()), packed.size())});
}

}  // namespace surfwrap::detail

// Project files: line-based text, atomic save (temp + fsync + rename, .bak kept), strict load.
#include "surfwrap/io/project_io.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <sstream>
#include <sys/stat.h>
#include <unistd.h>

#include "surfwrap/core/error.h"

namespace surfwrap {

namespace {

constexpr const char* kMagic = "surfwrap-project";
constexpr int kVersion = 1;

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

bool validWord(const std::string& w) {
  if (w.empty()) return false;
  for (char c : w)
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r') return false;
  return true;
}

bool validPath(const std::string& p) {
  return !p.empty() && p.find('\n') == std::string::npos && p.find('\r') == std::string::npos;
}

std::string errnoText() { return errno ? std::strerror(errno) : "unknown error"; }

// ---- parsing helpers ----
class LineReader {
public:
  LineReader(std::string_view text, std::string name) : text_(text), name_(std::move(name)) {}
  bool next(std::string_view& line) {
    while (pos_ < text_.size()) {
      std::size_t end = text_.find('\n', pos_);
      if (end == std::string_view::npos) end = text_.size();
      line = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++lineNo_;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      if (line.empty() || line.front() == '#') continue;
      return true;
    }
    return false;
  }
  /// Lines left (upper bound on the records a count may claim).
  std::size_t remainingLines() const {
    std::size_t n = 0;
    for (std::size_t i = pos_; i < text_.size(); ++i) n += text_[i] == '\n';
    return n + 1;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw FormatError(name_ + ":" + std::to_string(lineNo_) + ": " + what);
  }

private:
  std::string_view text_;
  std::string name_;
  std::size_t pos_ = 0;
  std::size_t lineNo_ = 0;
};

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

double toDouble(const LineReader& r, std::string_view w, const char* what) {
  double v = 0.0;
  auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
  if (ec != std::errc() || p != w.data() + w.size() || !std::isfinite(v))
    r.fail(std::string("bad ") + what + " '" + std::string(w) + "'");
  return v;
}

std::int64_t toInt(const LineReader& r, std::string_view w, const char* what, std::int64_t lo, std::int64_t hi) {
  std::int64_t v = 0;
  auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
  if (ec != std::errc() || p != w.data() + w.size()) r.fail(std::string("bad ") + what + " '" + std::string(w) + "'");
  if (v < lo || v > hi)
    r.fail(std::string(what) + " " + std::to_string(v) + " out of range " + std::to_string(lo) + ".." +
           std::to_string(hi));
  return v;
}

std::string restAfterKey(std::string_view line, std::string_view key) {
  std::string_view rest = line.substr(key.size());
  while (!rest.empty() && (rest.front() == ' ' || rest.front() == '\t')) rest.remove_prefix(1);
  return std::string(rest);
}

// ---- per-volume reading options ----
constexpr int kLastHeaderByte = 237;  // last start of a 4-byte field in the 240-byte trace header

// Names and grid names may hold anything; in the file they are one word: bytes <= ' ',
// '%' and DEL as %XX.
std::string encodeWord(const std::string& s) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : s) {
    if (c <= 0x20 || c == '%' || c == 0x7f) {
      out += '%';
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += char(c);
    }
  }
  return out;
}

// Value parsers of the volopt words: ValueError with the same wording as the rest of the
// project parser, which prefixes PATH:LINE (parseOption).
std::string decodeWord(std::string_view w, const char* what) {
  auto nibble = [](char c) {
    return c >= '0' && c <= '9' ? c - '0' : c >= 'A' && c <= 'F' ? c - 'A' + 10 : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
  };
  std::string out;
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (w[i] != '%') {
      out += w[i];
      continue;
    }
    const bool complete = i + 2 < w.size();
    const int hi = complete ? nibble(w[i + 1]) : -1, lo = complete ? nibble(w[i + 2]) : -1;
    if (hi < 0 || lo < 0) throw ValueError(std::string("bad escape in ") + what + " '" + std::string(w) + "'");
    out += char(hi * 16 + lo);
    i += 2;
  }
  return out;
}

std::int64_t intWord(std::string_view w, const char* what, std::int64_t lo, std::int64_t hi) {
  std::int64_t v = 0;
  auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
  if (ec != std::errc() || p != w.data() + w.size()) throw ValueError(std::string("bad ") + what + " '" + std::string(w) + "'");
  if (v < lo || v > hi)
    throw ValueError(std::string(what) + " " + std::to_string(v) + " out of range " + std::to_string(lo) + ".." +
                     std::to_string(hi));
  return v;
}

double doubleWord(std::string_view w, const char* what) {
  double v = 0.0;
  auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
  if (ec != std::errc() || p != w.data() + w.size() || !std::isfinite(v))
    throw ValueError(std::string("bad ") + what + " '" + std::string(w) + "'");
  return v;
}

// The stored fields only (see ProjectFile::volumeOptions).
bool sameStoredOptions(const VolumeReadOptions& a, const VolumeReadOptions& b) {
  return a.inlineByte == b.inlineByte && a.crosslineByte == b.crosslineByte && a.segyDepth == b.segyDepth &&
         a.segyMinLiveFraction == b.segyMinLiveFraction && a.dicomSeriesUid == b.dicomSeriesUid &&
         a.vdbGridName == b.vdbGridName;
}

const VolumeReadOptions& optionsOf(const ProjectFile& p, std::size_t i) {
  static const VolumeReadOptions kDefaults;
  return i < p.volumeOptions.size() ? p.volumeOptions[i] : kDefaults;
}

void writeOptions(std::ostream& os, const VolumeReadOptions& o, const std::string& path) {
  std::vector<std::pair<std::string, std::string>> words;
  try {
    words = readOptionWords(o);
  } catch (const ValueError& e) {
    throw ValueError(std::string(e.what()) + " (volume '" + path + "')");
  }
  for (const auto& [key, value] : words) os << "volopt " << key << ' ' << value << '\n';
}

void parseOption(const LineReader& r, const std::vector<std::string_view>& w, VolumeReadOptions& o) {
  if (w.size() != 3) r.fail("volopt needs KEY VALUE");
  try {
    applyReadOptionWord(o, w[1], w[2]);
  } catch (const ValueError& e) {
    r.fail(e.what());
  }
}

// ---- display options ("display ITEM KEY VALUE..." lines) ----
// An item of the Data List: "volume:N", "mesh:N", "zgrid:N" (index into the project's
// lists), "basis" or "wrapped".
struct Item {
  enum Kind { Volume, Mesh, ZGrid, Basis, Wrapped } kind;
  std::size_t index = 0;
  bool operator==(const Item&) const = default;
};

std::string itemName(const Item& it) {
  switch (it.kind) {
    case Item::Volume: return "volume:" + std::to_string(it.index);
    case Item::Mesh: return "mesh:" + std::to_string(it.index);
    case Item::ZGrid: return "zgrid:" + std::to_string(it.index);
    case Item::Basis: return "basis";
    case Item::Wrapped: return "wrapped";
  }
  return {};
}

std::size_t itemCount(const ProjectFile& p, Item::Kind kind) {
  return kind == Item::Volume ? p.volumePaths.size() : kind == Item::Mesh ? p.meshPaths.size()
                                                       : kind == Item::ZGrid ? p.zgridPaths.size() : 1;
}

// Throws ValueError for a malformed name or an index with no such item in `p` (so far).
Item parseItem(std::string_view w, const ProjectFile& p) {
  Item it{Item::Basis};
  std::string_view index;
  if (w == "basis") return {Item::Basis};
  if (w == "wrapped") return {Item::Wrapped};
  if (w.rfind("volume:", 0) == 0) it.kind = Item::Volume, index = w.substr(7);
  else if (w.rfind("mesh:", 0) == 0) it.kind = Item::Mesh, index = w.substr(5);
  else if (w.rfind("zgrid:", 0) == 0) it.kind = Item::ZGrid, index = w.substr(6);
  else throw ValueError("unknown display item '" + std::string(w) + "' (volume:N, mesh:N, zgrid:N, basis, wrapped)");
  const std::size_t count = itemCount(p, it.kind);
  it.index = std::size_t(intWord(index, "display item index", 0, 1 << 20));
  if (it.index >= count)
    throw ValueError("display item " + std::string(w) + " but the project lists " + std::to_string(count) + " " +
                     (it.kind == Item::Volume ? "volume(s)" : it.kind == Item::Mesh ? "mesh(es)" : "Z-grid(s)") +
                     " before it");
  return it;
}

bool boolWord(std::string_view w, const char* what) { return intWord(w, what, 0, 1) == 1; }

double unitWord(std::string_view w, const char* what) {
  const double v = doubleWord(w, what);
  if (v < 0.0 || v > 1.0) throw ValueError(std::string(what) + " " + std::string(w) + " out of range 0..1");
  return v;
}

void checkColormap(std::string_view name) {
  if (name != "gray" && name != "seismic" && name != "hot")
    throw ValueError("unknown colour map '" + std::string(name) + "' (gray, seismic, hot)");
}

// "none" or an item other than a volume and other than `self`; returns its canonical name
// ("mesh:01" -> "mesh:1"), the one the window looks items up by.
std::string checkDistanceTo(const std::string& ref, const Item& self, const ProjectFile& p) {
  if (ref == "none") return ref;
  const Item to = parseItem(ref, p);
  if (to.kind == Item::Volume) throw ValueError("distance-to names a volume ('" + ref + "'): only meshes and Z-grids");
  if (to == self) throw ValueError(itemName(self) + " cannot be coloured by its distance to itself");
  return itemName(to);
}

std::array<std::uint8_t, 3> colourWord(std::string_view w) {
  auto nibble = [](char c) {
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
  };
  std::array<std::uint8_t, 3> rgb{};
  bool ok = w.size() == 7 && w[0] == '#';
  for (std::size_t c = 0; ok && c < 3; ++c) {
    const int hi = nibble(w[1 + 2 * c]), lo = nibble(w[2 + 2 * c]);
    ok = hi >= 0 && lo >= 0;
    rgb[c] = std::uint8_t(hi * 16 + lo);
  }
  if (!ok) throw ValueError("bad colour '" + std::string(w) + "' (expected #rrggbb)");
  return rgb;
}

std::string colourText(const std::array<std::uint8_t, 3>& rgb) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", rgb[0], rgb[1], rgb[2]);
  return buf;
}

// Applies one line's KEY VALUE... (w[2..]) to the item's display; throws ValueError.
void applyVolumeDisplayWords(VolumeDisplay& d, const std::vector<std::string_view>& w) {
  const std::string_view key = w[2];
  const std::size_t n = w.size() - 3;
  auto need = [&](std::size_t count) {
    if (n != count) throw ValueError("display " + std::string(key) + " needs " + std::to_string(count) + " value(s)");
  };
  if (key == "colormap") {
    need(1);
    checkColormap(w[3]);
    d.colormap = std::string(w[3]);
  } else if (key == "clip") {
    need(2);
    d.clip = std::array<double, 2>{doubleWord(w[3], "clip value"), doubleWord(w[4], "clip value")};
  } else if (key == "slices") {
    need(3);
    std::array<std::int64_t, 3> s{};
    for (std::size_t a = 0; a < 3; ++a) s[a] = intWord(w[3 + a], "slice index", 0, (std::int64_t(1) << 31) - 1);
    d.slices = s;
  } else if (key == "slices-shown") {
    need(3);
    d.slicesShown = std::array<bool, 3>{boolWord(w[3], "slice shown flag"), boolWord(w[4], "slice shown flag"),
                                        boolWord(w[5], "slice shown flag")};
  } else if (key == "visible") {
    need(1);
    d.visible = boolWord(w[3], "visible flag");
  } else {
    throw ValueError("unknown volume display option '" + std::string(key) + "'");
  }
}

void applyMeshDisplayWords(MeshDisplay& d, const std::vector<std::string_view>& w, const Item& self,
                           const ProjectFile& p) {
  const std::string_view key = w[2];
  if (w.size() != 4) throw ValueError("display " + std::string(key) + " needs one value");
  const std::string_view v = w[3];
  if (key == "colour") d.colour = colourWord(v);
  else if (key == "visible") d.visible = boolWord(v, "visible flag");
  else if (key == "wireframe") d.wireframe = boolWord(v, "wireframe flag");
  else if (key == "opacity") d.opacity = unitWord(v, "opacity");
  else if (key == "specular") d.specular = unitWord(v, "specular");
  else if (key == "highlight-fixed") d.highlightFixed = boolWord(v, "highlight-fixed flag");
  else if (key == "show-intersections") d.showIntersections = boolWord(v, "show-intersections flag");
  else if (key == "distance-to") {
    d.distanceTo = checkDistanceTo(std::string(v), self, p);
  } else {
    throw ValueError("unknown mesh display option '" + std::string(key) + "'");
  }
}

// The writer checks what the parser checks, so every saved project loads again.
void writeVolumeDisplay(std::ostream& os, const std::string& item, const VolumeDisplay& d) {
  const std::string head = "display " + item + ' ';
  if (d.colormap) {
    checkColormap(*d.colormap);
    os << head << "colormap " << *d.colormap << '\n';
  }
  if (d.clip) {
    if (!std::isfinite((*d.clip)[0]) || !std::isfinite((*d.clip)[1])) throw ValueError(item + ": clip range not finite");
    os << head << "clip " << num((*d.clip)[0]) << ' ' << num((*d.clip)[1]) << '\n';
  }
  if (d.slices) {
    for (auto i : *d.slices)
      if (i < 0 || i > (std::int64_t(1) << 31) - 1) throw ValueError(item + ": slice index " + std::to_string(i) + " out of range");
    os << head << "slices " << (*d.slices)[0] << ' ' << (*d.slices)[1] << ' ' << (*d.slices)[2] << '\n';
  }
  if (d.slicesShown)
    os << head << "slices-shown " << int((*d.slicesShown)[0]) << ' ' << int((*d.slicesShown)[1]) << ' '
       << int((*d.slicesShown)[2]) << '\n';
  if (d.visible) os << head << "visible " << int(*d.visible) << '\n';
}

void writeMeshDisplay(std::ostream& os, const Item& self, const MeshDisplay& d, const ProjectFile& p) {
  const std::string item = itemName(self), head = "display " + item + ' ';
  auto unit = [&](const char* key, const std::optional<double>& v) {
    if (!v) return;
    if (!(*v >= 0.0 && *v <= 1.0)) throw ValueError(item + ": " + key + " out of range 0..1");
    os << head << key << ' ' << num(*v) << '\n';
  };
  auto flag = [&](const char* key, const std::optional<bool>& v) {
    if (v) os << head << key << ' ' << int(*v) << '\n';
  };
  if (d.colour) os << head << "colour " << colourText(*d.colour) << '\n';
  flag("visible", d.visible);
  flag("wireframe", d.wireframe);
  unit("opacity", d.opacity);
  unit("specular", d.specular);
  flag("highlight-fixed", d.highlightFixed);
  flag("show-intersections", d.showIntersections);
  if (d.distanceTo) os << head << "distance-to " << checkDistanceTo(*d.distanceTo, self, p) << '\n';
}

template <class D>
const D& displayAt(const std::vector<D>& list, std::size_t i) {
  static const D kNone;
  return i < list.size() ? list[i] : kNone;
}

void writeDisplays(std::ostream& os, const ProjectFile& p) {
  if (p.volumeDisplay.size() > p.volumePaths.size() || p.meshDisplay.size() > p.meshPaths.size() ||
      p.zgridDisplay.size() > p.zgridPaths.size())
    throw ValueError("project display options for more items than the project lists");
  for (std::size_t i = 0; i < p.volumeDisplay.size(); ++i)
    writeVolumeDisplay(os, itemName({Item::Volume, i}), p.volumeDisplay[i]);
  for (std::size_t i = 0; i < p.meshDisplay.size(); ++i) writeMeshDisplay(os, {Item::Mesh, i}, p.meshDisplay[i], p);
  for (std::size_t i = 0; i < p.zgridDisplay.size(); ++i) writeMeshDisplay(os, {Item::ZGrid, i}, p.zgridDisplay[i], p);
  writeMeshDisplay(os, {Item::Basis}, p.basisDisplay, p);
  writeMeshDisplay(os, {Item::Wrapped}, p.wrappedDisplay, p);
}

void parseDisplay(const LineReader& r, const std::vector<std::string_view>& w, ProjectFile& p) {
  if (w.size() < 4) r.fail("display needs ITEM KEY VALUE");
  try {
    const Item it = parseItem(w[1], p);
    switch (it.kind) {
      case Item::Volume: applyVolumeDisplayWords(p.volumeDisplay[it.index], w); break;
      case Item::Mesh: applyMeshDisplayWords(p.meshDisplay[it.index], w, it, p); break;
      case Item::ZGrid: applyMeshDisplayWords(p.zgridDisplay[it.index], w, it, p); break;
      case Item::Basis: applyMeshDisplayWords(p.basisDisplay, w, it, p); break;
      case Item::Wrapped: applyMeshDisplayWords(p.wrappedDisplay, w, it, p); break;
    }
  } catch (const ValueError& e) {
    r.fail(e.what());
  }
}

}  // namespace

std::vector<std::pair<std::string, std::string>> readOptionWords(const VolumeReadOptions& o) {
  const VolumeReadOptions d;
  for (int byte : {o.inlineByte, o.crosslineByte})
    if (byte < 1 || byte > kLastHeaderByte)
      throw ValueError("SEG-Y header byte " + std::to_string(byte) + " is outside 1.." + std::to_string(kLastHeaderByte));
  if (!(o.segyMinLiveFraction >= 0.0 && o.segyMinLiveFraction <= 1.0))
    throw ValueError("SEG-Y minimum live fraction must lie in 0..1");
  std::vector<std::pair<std::string, std::string>> w;
  if (o.inlineByte != d.inlineByte) w.emplace_back("segy-inline-byte", std::to_string(o.inlineByte));
  if (o.crosslineByte != d.crosslineByte) w.emplace_back("segy-crossline-byte", std::to_string(o.crosslineByte));
  if (o.segyDepth != d.segyDepth) w.emplace_back("segy-depth", o.segyDepth ? "1" : "0");
  if (o.segyMinLiveFraction != d.segyMinLiveFraction) w.emplace_back("segy-min-live", num(o.segyMinLiveFraction));
  if (!o.dicomSeriesUid.empty()) w.emplace_back("dicom-series", encodeWord(o.dicomSeriesUid));
  if (!o.vdbGridName.empty()) w.emplace_back("vdb-grid", encodeWord(o.vdbGridName));
  return w;
}

void applyReadOptionWord(VolumeReadOptions& o, std::string_view key, std::string_view value) {
  if (key == "segy-inline-byte") {
    o.inlineByte = int(intWord(value, "SEG-Y inline byte", 1, kLastHeaderByte));
  } else if (key == "segy-crossline-byte") {
    o.crosslineByte = int(intWord(value, "SEG-Y crossline byte", 1, kLastHeaderByte));
  } else if (key == "segy-depth") {
    o.segyDepth = intWord(value, "SEG-Y depth flag", 0, 1) == 1;
  } else if (key == "segy-min-live") {
    const double f = doubleWord(value, "SEG-Y minimum live fraction");
    if (f < 0.0 || f > 1.0) throw ValueError("SEG-Y minimum live fraction " + num(f) + " out of range 0..1");
    o.segyMinLiveFraction = f;
  } else if (key == "dicom-series") {
    std::string uid = decodeWord(value, "DICOM series UID");
    if (uid.empty()) throw ValueError("empty DICOM series UID");
    o.dicomSeriesUid = std::move(uid);
  } else if (key == "vdb-grid") {
    std::string name = decodeWord(value, "VDB grid name");
    if (name.empty()) throw ValueError("empty VDB grid name");
    o.vdbGridName = std::move(name);
  } else {
    throw ValueError("unknown volume reading option '" + std::string(key) + "'");
  }
}

bool ProjectFile::operator==(const ProjectFile& o) const {
  auto rangeEq = [](const TargetRange& a, const TargetRange& b) { return a.lo == b.lo && a.hi == b.hi; };
  if (range2.has_value() != o.range2.has_value()) return false;
  if (range2 && !rangeEq(*range2, *o.range2)) return false;
  for (std::size_t i = 0; i < volumePaths.size(); ++i)
    if (!sameStoredOptions(optionsOf(*this, i), optionsOf(o, i)) ||
        !(displayAt(volumeDisplay, i) == displayAt(o.volumeDisplay, i)))
      return false;
  for (std::size_t i = 0; i < meshPaths.size(); ++i)
    if (!(displayAt(meshDisplay, i) == displayAt(o.meshDisplay, i))) return false;
  for (std::size_t i = 0; i < zgridPaths.size(); ++i)
    if (!(displayAt(zgridDisplay, i) == displayAt(o.zgridDisplay, i))) return false;
  if (!(basisDisplay == o.basisDisplay) || !(wrappedDisplay == o.wrappedDisplay)) return false;
  return volumePaths == o.volumePaths && targetVolume == o.targetVolume && meshPaths == o.meshPaths &&
         zgridPaths == o.zgridPaths && rangeEq(range, o.range) && process == o.process &&
         parameters == o.parameters && cellSize == o.cellSize && paintedCells == o.paintedCells &&
         basis.positions == o.basis.positions && basis.triangles == o.basis.triangles && step == o.step &&
         tightenFrom == o.tightenFrom;
}

std::string serializeProject(const ProjectFile& p) {
  for (const auto* list : {&p.volumePaths, &p.meshPaths, &p.zgridPaths})
    for (const auto& path : *list)
      if (!validPath(path)) throw ValueError("project paths must be non-empty single lines: '" + path + "'");
  if (!validWord(p.process)) throw ValueError("project process name must be one word");
  for (const auto& [k, v] : p.parameters)
    if (!validWord(k) || !validWord(v)) throw ValueError("project parameter '" + k + "' must be name and value words");
  std::ostringstream os;
  os << kMagic << ' ' << kVersion << '\n';
  os << "# Surface Wrapping project: volumes by path, target ranges, parameters, paint, basis, step\n";
  for (std::size_t i = 0; i < p.volumePaths.size(); ++i) {
    os << "volume " << p.volumePaths[i] << '\n';
    writeOptions(os, optionsOf(p, i), p.volumePaths[i]);
  }
  os << "target " << p.targetVolume << '\n';
  for (const auto& m : p.meshPaths) os << "mesh " << m << '\n';
  for (const auto& z : p.zgridPaths) os << "zgrid " << z << '\n';
  writeDisplays(os, p);  // after the items they name
  os << "range " << num(p.range.lo) << ' ' << num(p.range.hi) << '\n';
  if (p.range2) os << "range2 " << num(p.range2->lo) << ' ' << num(p.range2->hi) << '\n';
  os << "process " << p.process << '\n';
  for (const auto& [k, v] : p.parameters) os << "param " << k << ' ' << v << '\n';
  os << "step " << p.step << '\n';
  os << "tighten " << p.tightenFrom.size();
  for (auto f : p.tightenFrom) os << ' ' << f;
  os << '\n';
  os << "cells " << p.cellSize << ' ' << p.paintedCells.size() << '\n';
  for (const auto& c : p.paintedCells) os << c[0] << ' ' << c[1] << ' ' << c[2] << '\n';
  os << "basis " << p.basis.positions.size() << ' ' << p.basis.triangles.size() << '\n';
  for (const auto& v : p.basis.positions) os << "v " << num(v.x) << ' ' << num(v.y) << ' ' << num(v.z) << '\n';
  for (const auto& t : p.basis.triangles) os << "t " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  os << "end\n";
  return os.str();
}

ProjectFile parseProject(std::string_view text, const std::string& name) {
  LineReader r(text, name);
  ProjectFile p;
  std::string_view line;
  if (!r.next(line)) r.fail("empty file, not a surfwrap project");
  {
    auto w = split(line);
    if (w.size() != 2 || w[0] != kMagic) r.fail("not a surfwrap project (expected 'surfwrap-project 1')");
    const auto version = toInt(r, w[1], "project version", 1, 1000000);
    if (version != kVersion)
      r.fail("project version " + std::to_string(version) + " is newer than this program reads (" +
             std::to_string(kVersion) + ")");
  }
  bool sawEnd = false, sawRange = false, sawCells = false, sawBasis = false;
  while (r.next(line)) {
    auto w = split(line);
    if (w.empty()) continue;
    const std::string_view key = w[0];
    if (key == "end") {
      sawEnd = true;
      break;
    } else if (key == "volume" || key == "mesh" || key == "zgrid") {
      std::string path = restAfterKey(line, key);
      if (path.empty()) r.fail(std::string(key) + " needs a path");
      // Only a trailing \r is a line ending; one inside would make a project that loads but
      // can never be saved (serializeProject refuses it; fuzz_project crash-7820c8c9).
      if (path.find('\r') != std::string::npos) r.fail(std::string(key) + " path contains a carriage return");
      (key == "volume" ? p.volumePaths : key == "mesh" ? p.meshPaths : p.zgridPaths).push_back(path);
      if (key == "volume") {
        p.volumeOptions.emplace_back();
        p.volumeDisplay.emplace_back();
      } else {
        (key == "mesh" ? p.meshDisplay : p.zgridDisplay).emplace_back();
      }
    } else if (key == "volopt") {
      // Applies to the volume line above it.
      if (p.volumeOptions.empty()) r.fail("volopt before any volume");
      parseOption(r, w, p.volumeOptions.back());
    } else if (key == "display") {
      parseDisplay(r, w, p);
    } else if (key == "target") {
      if (w.size() != 2) r.fail("target needs one index");
      p.targetVolume = int(toInt(r, w[1], "target index", 0, 1 << 20));
    } else if (key == "range" || key == "range2") {
      if (w.size() != 3) r.fail(std::string(key) + " needs LO HI");
      TargetRange tr{toDouble(r, w[1], "range value"), toDouble(r, w[2], "range value")};
      if (tr.lo > tr.hi) r.fail(std::string(key) + " is inverted (" + num(tr.lo) + " > " + num(tr.hi) + ")");
      if (key == "range") {
        p.range = tr;
        sawRange = true;
      } else {
        p.range2 = tr;
      }
    } else if (key == "process") {
      if (w.size() != 2 || (w[1] != "wrapping" && w[1] != "draping")) r.fail("process must be wrapping or draping");
      p.process = std::string(w[1]);
    } else if (key == "param") {
      if (w.size() != 3) r.fail("param needs NAME VALUE");
      p.parameters.emplace_back(std::string(w[1]), std::string(w[2]));
    } else if (key == "step") {
      if (w.size() != 2) r.fail("step needs one number");
      p.step = toInt(r, w[1], "step", -1, 100000000);
    } else if (key == "tighten") {
      if (w.size() < 2) r.fail("tighten needs a count");
      const auto n = toInt(r, w[1], "tighten count", 0, 1000000);
      if (std::int64_t(w.size()) != n + 2) r.fail("tighten count does not match its steps");
      for (std::int64_t i = 0; i < n; ++i) p.tightenFrom.push_back(toInt(r, w[std::size_t(i + 2)], "tighten step", 0, 100000000));
    } else if (key == "cells") {
      if (w.size() != 3) r.fail("cells needs CELLSIZE COUNT");
      p.cellSize = int(toInt(r, w[1], "cell size", 0, 4096));
      const auto count = toInt(r, w[2], "cell count", 0, std::int64_t(r.remainingLines()));
      p.paintedCells.reserve(std::size_t(count));
      for (std::int64_t c = 0; c < count; ++c) {
        if (!r.next(line)) r.fail("truncated cells section");
        auto cw = split(line);
        if (cw.size() != 3) r.fail("a painted cell needs three integers");
        std::array<std::int32_t, 3> cell{};
        for (int a = 0; a < 3; ++a) cell[a] = std::int32_t(toInt(r, cw[a], "cell coordinate", 0, 1 << 24));
        p.paintedCells.push_back(cell);
      }
      if (count > 0 && p.cellSize < 1) r.fail("painted cells need a cell size >= 1");
      sawCells = true;
    } else if (key == "basis") {
      if (w.size() != 3) r.fail("basis needs VERTICES TRIANGLES");
      const auto nv = toInt(r, w[1], "vertex count", 0, std::int64_t(r.remainingLines()));
      const auto nt = toInt(r, w[2], "triangle count", 0, std::int64_t(r.remainingLines()));
      if (nv + nt > std::int64_t(r.remainingLines())) r.fail("truncated basis section");
      p.basis.positions.reserve(std::size_t(nv));
      p.basis.triangles.reserve(std::size_t(nt));
      for (std::int64_t i = 0; i < nv; ++i) {
        if (!r.next(line)) r.fail("truncated basis vertices");
        auto vw = split(line);
        if (vw.size() != 4 || vw[0] != "v") r.fail("expected 'v X Y Z'");
        p.basis.positions.emplace_back(float(toDouble(r, vw[1], "coordinate")), float(toDouble(r, vw[2], "coordinate")),
                                       float(toDouble(r, vw[3], "coordinate")));
      }
      for (std::int64_t i = 0; i < nt; ++i) {
        if (!r.next(line)) r.fail("truncated basis triangles");
        auto tw = split(line);
        if (tw.size() != 4 || tw[0] != "t") r.fail("expected 't A B C'");
        glm::uvec3 t;
        for (int a = 0; a < 3; ++a) t[a] = std::uint32_t(toInt(r, tw[a + 1], "vertex index", 0, nv - 1));
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) r.fail("degenerate basis triangle");
        p.basis.triangles.push_back(t);
      }
      sawBasis = true;
    } else {
      r.fail("unknown entry '" + std::string(key) + "'");
    }
  }
  if (!sawEnd) r.fail("truncated project (no 'end' line)");
  if (!sawRange) r.fail("missing 'range'");
  if (!sawCells || !sawBasis) r.fail("missing 'cells' or 'basis' section");
  if (!p.volumePaths.empty() && p.targetVolume >= int(p.volumePaths.size()))
    r.fail("target index " + std::to_string(p.targetVolume) + " but only " + std::to_string(p.volumePaths.size()) +
           " volumes");
  return p;
}

ProjectFile loadProject(const std::string& path) {
  struct stat st {};
  errno = 0;
  if (::stat(path.c_str(), &st) != 0) throw IoError("cannot open project " + path + ": " + errnoText());
  if (S_ISDIR(st.st_mode)) throw IoError("cannot open project " + path + ": is a directory");
  // A project is text of at most a few hundred MB; refuse anything claiming more.
  if (st.st_size > (std::int64_t(1) << 31)) throw FormatError(path + ": too large for a project file");
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw IoError("cannot open project " + path + ": " + errnoText());
  std::string text(std::size_t(st.st_size), '\0');
  const std::size_t got = text.empty() ? 0 : std::fread(text.data(), 1, text.size(), f);
  const bool bad = std::ferror(f);
  std::fclose(f);
  if (bad) throw IoError("cannot read project " + path);
  text.resize(got);
  return parseProject(text, path);
}

namespace {
void writeAll(int fd, const std::string& data, const std::string& tmp) {
  std::size_t off = 0;
  while (off < data.size()) {
    const ssize_t n = ::write(fd, data.data() + off, data.size() - off);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw IoError("cannot write " + tmp + ": " + errnoText());
    }
    off += std::size_t(n);
  }
}

std::string folderOf(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

// Keeps the current file as PATH.bak through a hard link, so PATH itself never goes away.
void keepBackup(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return;  // first save: nothing to keep
  const std::string bak = path + ".bak", bakTmp = path + ".bak.tmp";
  ::unlink(bakTmp.c_str());
  if (::link(path.c_str(), bakTmp.c_str()) != 0) {
    // No hard links on this file system: copy instead.
    std::FILE* in = std::fopen(path.c_str(), "rb");
    std::FILE* out = in ? std::fopen(bakTmp.c_str(), "wb") : nullptr;
    bool ok = in && out;
    char buf[65536];
    while (ok) {
      const std::size_t n = std::fread(buf, 1, sizeof buf, in);
      if (n == 0) break;
      ok = std::fwrite(buf, 1, n, out) == n;
    }
    if (in) std::fclose(in);
    if (out && std::fclose(out) != 0) ok = false;
    if (!ok) {
      ::unlink(bakTmp.c_str());
      throw IoError("cannot keep a backup of " + path + ": " + errnoText());
    }
  }
  if (::rename(bakTmp.c_str(), bak.c_str()) != 0) {
    ::unlink(bakTmp.c_str());
    throw IoError("cannot keep a backup of " + path + ": " + errnoText());
  }
}
}  // namespace

void saveProject(const std::string& path, const ProjectFile& project, const SaveFaultHook& hook) {
  const std::string text = serializeProject(project);
  std::string tmp = path + ".tmp-XXXXXX";
  errno = 0;
  int fd = ::mkstemp(tmp.data());
  if (fd < 0) throw IoError("cannot save project " + path + ": " + errnoText());
  ::fchmod(fd, 0644);
  try {
    if (hook) hook("write");
    writeAll(fd, text, tmp);
    if (hook) hook("fsync");
    if (::fsync(fd) != 0) throw IoError("cannot save project " + path + " (fsync): " + errnoText());
    const int closed = ::close(fd);
    fd = -1;
    if (closed != 0) throw IoError("cannot save project " + path + " (close): " + errnoText());
    if (hook) hook("backup");
    keepBackup(path);
    if (hook) hook("rename");
    if (::rename(tmp.c_str(), path.c_str()) != 0)
      throw IoError("cannot save project " + path + " (rename): " + errnoText());
  } catch (...) {
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    throw;
  }
  // Make the rename itself durable.
  const int dfd = ::open(folderOf(path).c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace surfwrap

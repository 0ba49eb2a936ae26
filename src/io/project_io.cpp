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
    if (!sameStoredOptions(optionsOf(*this, i), optionsOf(o, i))) return false;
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
      if (key == "volume") p.volumeOptions.emplace_back();
    } else if (key == "volopt") {
      // Applies to the volume line above it.
      if (p.volumeOptions.empty()) r.fail("volopt before any volume");
      parseOption(r, w, p.volumeOptions.back());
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

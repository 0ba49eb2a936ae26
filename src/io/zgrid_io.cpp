// XYZ and ZMAP+ Z-grids (thesis 3.5.3, C.4.2). Layouts in zgrid_io.h and docs/draping.md.
#include "surfwrap/io/zgrid_io.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <optional>
#include <string_view>

#include "surfwrap/core/error.h"

namespace surfwrap {

namespace {

constexpr double kXyzOffNodeTolerance = 0.01;  // column units: tighter than any real pick jitter
constexpr double kMaxK = 1e9;  // |k| beyond this is no position on any grid (and would overflow float)

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return out;
}

std::string_view trimView(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> splitWs(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t p = 0;
  while (p < s.size()) {
    while (p < s.size() && std::isspace(static_cast<unsigned char>(s[p]))) ++p;
    const std::size_t b = p;
    while (p < s.size() && !std::isspace(static_cast<unsigned char>(s[p]))) ++p;
    if (p > b) out.push_back(s.substr(b, p - b));
  }
  return out;
}

std::vector<std::string_view> splitCommas(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t b = 0;
  for (std::size_t p = 0; p <= s.size(); ++p)
    if (p == s.size() || s[p] == ',') {
      out.push_back(trimView(s.substr(b, p - b)));
      b = p + 1;
    }
  return out;
}

/// Locale-independent number parse of a whole token (accepts a leading '+', Fortran 'D').
bool parseNumber(std::string_view token, double& out) {
  std::string t(token);
  if (!t.empty() && t[0] == '+') t.erase(0, 1);
  for (char& c : t)
    if (c == 'D' || c == 'd') c = 'E';
  if (t.empty()) return false;
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), out);
  return ec == std::errc() && ptr == t.data() + t.size();
}

bool parseInteger(std::string_view token, long long& out) {
  token = trimView(token);
  if (!token.empty() && token[0] == '+') token.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), out);
  return !token.empty() && ec == std::errc() && ptr == token.data() + token.size();
}

/// The markers interpretation packages write for "no value" (Landmark, Petrel, GeoFrame).
bool isXyzNull(double z) {
  return std::isnan(z) || std::abs(z) >= 1e29 || z == -999.25 || z == -9999.0 || z == -99999.0 ||
         z == -999.0;
}

[[noreturn]] void formatError(const std::string& path, std::size_t line, const std::string& what) {
  throw FormatError(path + ":" + std::to_string(line) + ": " + what);
}

/// Reads a text file as lines (without "\n" / "\r\n").
std::vector<std::string> readLines(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open " + path + ": " + std::strerror(errno));
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find('\0') != std::string::npos) throw FormatError(path + ": binary data, not a text Z-grid");
    lines.push_back(std::move(line));
  }
  if (in.bad()) throw IoError("cannot read " + path + ": " + std::strerror(errno));
  return lines;
}

/// Writes the text at once; on failure removes the partial file.
void writeText(const std::string& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw IoError("cannot write " + path + ": " + std::strerror(errno));
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const int err = errno;
  if (std::fclose(f) != 0 || !ok) {
    std::remove(path.c_str());
    throw IoError("cannot write " + path + ": " + std::strerror(ok ? errno : err));
  }
}

std::string extensionOf(const std::string& path) {
  const auto slash = path.find_last_of("/\\");
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  return lower(path.substr(dot));
}

void checkShape(const ZGrid& zgrid, const Volume& grid) {
  if (zgrid.nx() != grid.nx() || zgrid.ny() != grid.ny())
    throw ValueError("Z-grid of " + std::to_string(zgrid.nx()) + " x " + std::to_string(zgrid.ny()) +
                     " columns does not match the volume's " + std::to_string(grid.nx()) + " x " +
                     std::to_string(grid.ny()));
}

std::string fmt(const char* f, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, a);
  return buf;
}

// ---- coordinate mapping --------------------------------------------------------------

glm::dvec3 surveyToIndex(const Volume& g, const glm::dvec3& s) {
  return {g.axes()[0].toIndex(s.x), g.axes()[1].toIndex(s.y), g.axes()[2].toIndex(s.z)};
}
glm::dvec3 indexToSurvey(const Volume& g, const glm::dvec3& p) {
  return {g.axes()[0].toSurvey(p.x), g.axes()[1].toSurvey(p.y), g.axes()[2].toSurvey(p.z)};
}

/// A ZMAP+ lattice in file coordinates and how its nodes map onto index axes 0/1.
struct Lattice {
  std::int64_t ncols = 0, nrows = 0;
  double xmin = 0, xmax = 0, ymin = 0, ymax = 0;
  double dx() const { return (xmax - xmin) / double(ncols - 1); }
  double dy() const { return (ymax - ymin) / double(nrows - 1); }
};

/// Which index axis runs along world x, if the grid is a plain map grid (i, j parallel to
/// world x/y, sample axis vertical). -1 otherwise.
int worldAxisAlongX(const Volume& g) {
  const glm::dmat4& m = g.indexToWorld();
  const auto tiny = [](double a, double ref) { return std::abs(a) <= 1e-9 * std::max(1.0, std::abs(ref)); };
  const double li = glm::length(glm::dvec3(m[0])), lj = glm::length(glm::dvec3(m[1]));
  if (!tiny(m[2].x, li) || !tiny(m[2].y, lj) || !tiny(m[0].z, li) || !tiny(m[1].z, lj)) return -1;
  if (tiny(m[0].y, li) && tiny(m[1].x, lj) && !tiny(m[0].x, li) && !tiny(m[1].y, lj)) return 0;
  if (tiny(m[0].x, li) && tiny(m[1].y, lj) && !tiny(m[0].y, li) && !tiny(m[1].x, lj)) return 1;
  return -1;
}

}  // namespace

ZGridFormat zgridFormatOf(const std::string& path) {
  const std::string ext = extensionOf(path);
  if (ext == ".xyz" || ext == ".txt" || ext == ".dat") return ZGridFormat::Xyz;
  if (ext == ".zmap" || ext == ".zmp") return ZGridFormat::Zmap;
  throw UnsupportedError("unknown Z-grid format '" + ext + "' for " + path + " (use .xyz or .zmap)");
}

bool isZGridPath(const std::string& path) {
  const std::string ext = extensionOf(path);
  return ext == ".xyz" || ext == ".txt" || ext == ".dat" || ext == ".zmap" || ext == ".zmp";
}

// ---- XYZ -----------------------------------------------------------------------------

namespace {

/// What a plain-text column header (`X Y Z`, `Inline Crossline Time`, `x,y,z`, `"X[m]"`)
/// says about the coordinates: World, Survey, or nothing when its first two names are
/// neither (a title line).
std::optional<ZGridCoordinates> headerCoordinates(std::string_view line) {
  std::string t(line);
  for (char& c : t)
    if (c == ',' || c == ';' || c == '\t' || c == '"' || c == '\'') c = ' ';
  const auto names = splitWs(t);
  if (names.size() < 2) return std::nullopt;
  auto name = [&](std::size_t n) {
    std::string v = lower(names[n]);
    if (const auto cut = v.find_first_of("[("); cut != std::string::npos) v.erase(cut);  // units: X[m], Time(ms)
    return v;
  };
  const std::string a = name(0), b = name(1);
  auto any = [](const std::string& v, std::initializer_list<const char*> list) {
    for (const char* l : list)
      if (v == l) return true;
    return false;
  };
  if (any(a, {"x", "easting", "east", "cdp_x", "cdpx", "x_coord"}) &&
      any(b, {"y", "northing", "north", "cdp_y", "cdpy", "y_coord"}))
    return ZGridCoordinates::World;
  if (any(a, {"inline", "in-line", "iline", "il", "line", "inl"}) &&
      any(b, {"crossline", "cross-line", "xline", "xl", "trace", "crl", "cdp"}))
    return ZGridCoordinates::Survey;
  return std::nullopt;
}

}  // namespace

std::vector<glm::dvec3> readXyzPoints(const std::string& path, const Volume& grid, ZGridReadInfo* infoOut) {
  const auto lines = readLines(path);
  ZGridReadInfo info;
  info.format = ZGridFormat::Xyz;
  bool seenData = false, seenComment = false, namesDecided = false;
  std::vector<glm::dvec3> points;
  for (std::size_t n = 0; n < lines.size(); ++n) {
    std::string_view line = lines[n];
    const auto hash = line.find('#');
    if (hash != std::string_view::npos) {
      // The first comment line before any data names the columns (`# x y z` = world).
      if (!seenData && !seenComment && trimView(line.substr(0, hash)).empty()) {
        seenComment = true;
        if (const auto c = headerCoordinates(line.substr(hash + 1))) {
          info.coordinates = *c;
          namesDecided = true;
        }
      }
      line = line.substr(0, hash);
    }
    // Commas separate columns as well as whitespace (`x,y,z` exports).
    std::string unified;
    if (line.find(',') != std::string_view::npos) {
      unified.assign(line);
      std::replace(unified.begin(), unified.end(), ',', ' ');
      line = unified;
    }
    const auto tokens = splitWs(line);
    if (tokens.empty()) continue;
    double first = 0.0;
    if (!seenData && !parseNumber(tokens[0], first)) {
      // Leading plain-text header lines (interpretation packages write `X Y Z` or
      // `Inline Crossline Time`); the first that names its columns decides, like `# x y z`.
      if (!namesDecided) {
        if (const auto c = headerCoordinates(lines[n])) {
          info.coordinates = *c;
          namesDecided = true;
        }
      }
      continue;
    }
    seenData = true;
    if (tokens.size() != 3)
      formatError(path, n + 1, "expected 3 columns (" +
                                   std::string(info.coordinates == ZGridCoordinates::World ? "x y z"
                                                                                           : "inline crossline Z") +
                                   "), got " + std::to_string(tokens.size()));
    double v[3];
    for (int c = 0; c < 3; ++c)
      if (!parseNumber(tokens[std::size_t(c)], v[c]))
        formatError(path, n + 1, "'" + std::string(tokens[std::size_t(c)]) + "' is not a number");
    ++info.records;
    if (isXyzNull(v[2])) {
      ++info.undefined;
      continue;
    }
    if (!std::isfinite(v[0]) || !std::isfinite(v[1])) formatError(path, n + 1, "coordinates must be finite");
    const glm::dvec3 p = info.coordinates == ZGridCoordinates::World ? grid.toIndex({v[0], v[1], v[2]})
                                                                     : surveyToIndex(grid, {v[0], v[1], v[2]});
    points.push_back(p);
  }
  if (info.records == 0) throw FormatError(path + ": no data rows (expected lines of 3 numbers)");
  if (infoOut) *infoOut = info;
  return points;
}

ZGrid readXyzZGrid(const std::string& path, const Volume& grid, ZGridReadInfo* infoOut) {
  ZGridReadInfo info;
  const auto points = readXyzPoints(path, grid, &info);
  ZGrid z = ZGrid::forVolume(grid);
  std::vector<std::uint32_t> hits(z.size(), 0);
  std::vector<double> sum(z.size(), 0.0);
  for (const auto& p : points) {
    const double ri = std::round(p.x), rj = std::round(p.y);
    // Range checks in double before any integer cast (a coordinate of 1e105 is just far away).
    if (!(ri >= 0.0 && rj >= 0.0 && ri < double(z.nx()) && rj < double(z.ny())) || !(std::abs(p.z) <= kMaxK)) {
      ++info.outside;
      continue;
    }
    if (std::abs(p.x - ri) > kXyzOffNodeTolerance || std::abs(p.y - rj) > kXyzOffNodeTolerance) ++info.offNode;
    const std::size_t c = z.index(std::int64_t(ri), std::int64_t(rj));
    if (hits[c]++) ++info.duplicates;
    sum[c] += p.z;
  }
  for (std::size_t c = 0; c < z.size(); ++c)
    if (hits[c]) z.values()[c] = float(sum[c] / hits[c]);
  if (!points.empty() && info.outside == points.size()) {
    const auto& a = grid.axes();
    throw ValueError("no point of " + path + " falls on the target grid (it covers " + a[0].name + " " +
                     fmt("%g", a[0].toSurvey(0)) + ".." + fmt("%g", a[0].toSurvey(double(grid.nx() - 1))) + ", " +
                     a[1].name + " " + fmt("%g", a[1].toSurvey(0)) + ".." +
                     fmt("%g", a[1].toSurvey(double(grid.ny() - 1))) + ")");
  }
  if (infoOut) *infoOut = info;
  return z;
}

namespace {

void appendXyzHeader(std::string& out, const Volume& grid, const ZGridWriteOptions& o) {
  const auto& a = grid.axes();
  if (o.coordinates == ZGridCoordinates::World) {
    out += "# x y z\n";
  } else {
    out += "# inline crossline z\n";
  }
  out += "# Surface Wrapping Z-grid; " + std::string(o.coordinates == ZGridCoordinates::World
                                                         ? "world coordinates"
                                                         : (a[0].name + " " + a[1].name + " numbers")) +
         ", Z = " + (a[2].name.empty() ? std::string("Z") : a[2].name) +
         (a[2].unit.empty() ? std::string() : " (" + a[2].unit + ")") + ", undefined = " + fmt("%g", o.xyzNull) +
         "\n";
}

void appendXyzRow(std::string& out, const Volume& grid, const ZGridWriteOptions& o, glm::dvec3 p, bool defined) {
  glm::dvec3 c = o.coordinates == ZGridCoordinates::World ? grid.toWorld(p) : indexToSurvey(grid, p);
  if (!defined) c = o.coordinates == ZGridCoordinates::World ? grid.toWorld({p.x, p.y, 0.0}) : c;
  char buf[160];
  const int d = std::clamp(o.decimals, 0, 9);
  if (defined)
    std::snprintf(buf, sizeof buf, "%.10g %.10g %.*f\n", c.x, c.y, d, c.z);
  else
    std::snprintf(buf, sizeof buf, "%.10g %.10g %g\n", c.x, c.y, o.xyzNull);
  out += buf;
}

}  // namespace

void writeXyzZGrid(const std::string& path, const ZGrid& zgrid, const Volume& grid, const ZGridWriteOptions& o) {
  checkShape(zgrid, grid);
  if (!isXyzNull(o.xyzNull)) throw ValueError("XYZ undefined marker " + fmt("%g", o.xyzNull) + " is not one readers know");
  std::string out;
  out.reserve(zgrid.size() * 32 + 256);
  appendXyzHeader(out, grid, o);
  for (std::int64_t i = 0; i < zgrid.nx(); ++i)  // inline by inline, the usual horizon export order
    for (std::int64_t j = 0; j < zgrid.ny(); ++j) {
      const bool defined = zgrid.defined(i, j);
      if (!defined && !o.writeUndefined) continue;
      appendXyzRow(out, grid, o, {double(i), double(j), defined ? double(zgrid.at(i, j)) : 0.0}, defined);
    }
  writeText(path, out);
}

void writeXyzPoints(const std::string& path, const std::vector<glm::dvec3>& points, const Volume& grid,
                    const ZGridWriteOptions& o) {
  std::string out;
  appendXyzHeader(out, grid, o);
  for (const auto& p : points) appendXyzRow(out, grid, o, p, std::isfinite(p.z));
  writeText(path, out);
}

// ---- ZMAP+ ---------------------------------------------------------------------------

ZGrid readZmapZGrid(const std::string& path, const Volume& grid, ZGridReadInfo* infoOut) {
  const auto lines = readLines(path);
  ZGridReadInfo info;
  info.format = ZGridFormat::Zmap;
  info.coordinates = ZGridCoordinates::World;
  std::size_t n = 0;
  // `!` comments; ours may say the lattice is in survey numbers.
  auto nextHeaderLine = [&](const char* expected) -> std::string_view {
    while (n < lines.size()) {
      std::string_view l = trimView(lines[n]);
      if (l.empty()) {
        ++n;
        continue;
      }
      if (l[0] == '!') {
        if (lower(l).find("coordinates: inline crossline") != std::string::npos)
          info.coordinates = ZGridCoordinates::Survey;
        ++n;
        continue;
      }
      ++n;
      return l;
    }
    throw FormatError(path + ": truncated ZMAP+ header, expected " + expected);
  };
  const auto headerError = [&](const std::string& what) { formatError(path, n, what); };

  std::string_view l1 = nextHeaderLine("'@NAME HEADER, GRID, n'");
  auto t1 = splitCommas(l1);
  long long perLine = 0;
  if (l1[0] != '@' || t1.size() != 3 || lower(t1[1]).rfind("grid", 0) != 0 || !parseInteger(t1[2], perLine))
    headerError("expected the ZMAP+ header '@NAME HEADER, GRID, VALUES_PER_LINE'");
  if (perLine < 1 || perLine > 1000) headerError("values per line must be in 1..1000, got " + std::to_string(perLine));

  auto t2 = splitCommas(nextHeaderLine("field width, null value, null string, decimals, start column"));
  long long width = 0, decimals = 0, startColumn = 0;
  double nullValue = 0;
  if (t2.size() != 5 || !parseInteger(t2[0], width) || !parseInteger(t2[3], decimals) ||
      !parseInteger(t2[4], startColumn))
    headerError("expected 'FIELD_WIDTH, NULL_VALUE, NULL_STRING, DECIMALS, START_COLUMN'");
  if (!parseNumber(t2[1], nullValue) && !parseNumber(t2[2], nullValue)) headerError("missing or malformed null value");
  if (width < 2 || width > 40) headerError("field width must be in 2..40, got " + std::to_string(width));
  if (decimals < 0 || decimals >= width) headerError("decimals must be in 0.." + std::to_string(width - 1));
  if (startColumn != 1) headerError("start column must be 1, got " + std::to_string(startColumn));

  auto t3 = splitCommas(nextHeaderLine("rows, columns, xmin, xmax, ymin, ymax"));
  long long rows = 0, cols = 0;
  Lattice lat;
  if (t3.size() != 6 || !parseInteger(t3[0], rows) || !parseInteger(t3[1], cols) || !parseNumber(t3[2], lat.xmin) ||
      !parseNumber(t3[3], lat.xmax) || !parseNumber(t3[4], lat.ymin) || !parseNumber(t3[5], lat.ymax))
    headerError("expected 'ROWS, COLUMNS, XMIN, XMAX, YMIN, YMAX'");
  if (rows < 2 || cols < 2 || rows > 1000000 || cols > 1000000)
    headerError("rows and columns must be in 2..1000000, got " + std::to_string(rows) + " x " + std::to_string(cols));
  if (!(lat.xmax > lat.xmin) || !(lat.ymax > lat.ymin) || !std::isfinite(lat.xmax - lat.xmin) ||
      !std::isfinite(lat.ymax - lat.ymin))
    headerError("the lattice needs xmin < xmax and ymin < ymax");
  lat.nrows = rows;
  lat.ncols = cols;
  const std::uint64_t nodes = std::uint64_t(rows) * std::uint64_t(cols);
  // A header claiming more nodes than the file could hold is refused before allocating.
  std::uint64_t remaining = 0;
  for (std::size_t m = n; m < lines.size(); ++m) remaining += lines[m].size();
  if (nodes > 2 * (remaining / std::uint64_t(width)) + 1024)
    throw FormatError(path + ": truncated: header claims " + std::to_string(rows) + " x " + std::to_string(cols) +
                      " nodes, the file holds at most " + std::to_string(remaining / std::uint64_t(width)));
  checkAllocation(nodes * sizeof(double), "ZMAP+ grid");

  auto t4 = splitCommas(nextHeaderLine("the transform line '0.0, 0.0, 0.0'"));
  if (t4.size() != 3) headerError("expected three values on the fourth header line");
  if (nextHeaderLine("'@' closing the header")[0] != '@') headerError("expected '@' closing the header");

  // Fixed-width fields, column by column (each from ymax down).
  std::vector<double> values;
  values.reserve(std::size_t(nodes));
  const double scale = std::pow(10.0, -double(decimals));
  for (; n < lines.size(); ++n) {
    const std::string& line = lines[n];
    if (trimView(line).empty()) continue;
    if (trimView(line)[0] == '!') continue;
    if (line.size() % std::size_t(width) != 0)
      formatError(path, n + 1, "data line of " + std::to_string(line.size()) +
                                   " characters is not a multiple of the field width " + std::to_string(width));
    const std::size_t fields = line.size() / std::size_t(width);
    if (fields > std::size_t(perLine))
      formatError(path, n + 1, std::to_string(fields) + " values on a line, the header allows " + std::to_string(perLine));
    for (std::size_t f = 0; f < fields; ++f) {
      const std::string_view field = trimView(std::string_view(line).substr(f * std::size_t(width), std::size_t(width)));
      double v = 0;
      long long iv = 0;
      if (field.find('.') == std::string_view::npos && parseInteger(field, iv))
        v = double(iv) * scale;  // no decimal point: the header's implied decimals apply
      else if (!parseNumber(field, v))
        formatError(path, n + 1, "field " + std::to_string(f + 1) + " '" + std::string(field) + "' is not a number");
      if (values.size() == nodes) formatError(path, n + 1, "more values than the header's " + std::to_string(nodes));
      values.push_back(v);
    }
  }
  if (values.size() != nodes)
    throw FormatError(path + ": truncated: expected " + std::to_string(nodes) + " values, got " +
                      std::to_string(values.size()));
  const auto isNull = [&](double v) {
    return !std::isfinite(v) || std::abs(v) >= 1e29 || std::abs(v - nullValue) <= 1e-6 * std::max(1.0, std::abs(nullValue));
  };
  info.records = values.size();
  for (double v : values) info.undefined += isNull(v);

  // Resample onto the target's columns: exact where nodes coincide, else bilinear among
  // four defined nodes (a hole anywhere near stays a hole).
  const auto node = [&](std::int64_t c, std::int64_t r) { return values[std::size_t(c * lat.nrows + r)]; };
  const bool world = info.coordinates == ZGridCoordinates::World;
  ZGrid z = ZGrid::forVolume(grid);
  std::size_t landed = 0;
  for (std::int64_t j = 0; j < grid.ny(); ++j)
    for (std::int64_t i = 0; i < grid.nx(); ++i) {
      const glm::dvec3 w = world ? grid.toWorld({double(i), double(j), 0.0}) : indexToSurvey(grid, {double(i), double(j), 0.0});
      const double u = (w.x - lat.xmin) / lat.dx(), v = (lat.ymax - w.y) / lat.dy();
      constexpr double eps = 1e-6;
      if (u < -eps || v < -eps || u > double(lat.ncols - 1) + eps || v > double(lat.nrows - 1) + eps) continue;
      const std::int64_t c0 = std::clamp<std::int64_t>(std::int64_t(std::floor(u)), 0, lat.ncols - 2);
      const std::int64_t r0 = std::clamp<std::int64_t>(std::int64_t(std::floor(v)), 0, lat.nrows - 2);
      double fu = std::clamp(u - double(c0), 0.0, 1.0), fv = std::clamp(v - double(r0), 0.0, 1.0);
      if (fu < eps) fu = 0;
      if (fu > 1 - eps) fu = 1;
      if (fv < eps) fv = 0;
      if (fv > 1 - eps) fv = 1;
      double acc = 0.0;
      bool ok = true;
      for (int dc = 0; dc < 2 && ok; ++dc)
        for (int dr = 0; dr < 2 && ok; ++dr) {
          const double wgt = (dc ? fu : 1 - fu) * (dr ? fv : 1 - fv);
          if (wgt == 0.0) continue;
          const double val = node(c0 + dc, r0 + dr);
          if (isNull(val)) ok = false;
          acc += wgt * val;
        }
      if (!ok) continue;
      const double k = world ? grid.toIndex({w.x, w.y, acc}).z : grid.axes()[2].toIndex(acc);
      if (!(std::abs(k) <= kMaxK)) continue;
      z.set(i, j, float(k));
      ++landed;
    }
  if (landed == 0 && info.undefined < values.size())
    throw ValueError("no node of " + path + " falls on the target grid (lattice x " + fmt("%g", lat.xmin) + ".." +
                     fmt("%g", lat.xmax) + ", y " + fmt("%g", lat.ymin) + ".." + fmt("%g", lat.ymax) +
                     (world ? " in world coordinates)" : " in inline/crossline numbers)"));
  if (infoOut) *infoOut = info;
  return z;
}

void writeZmapZGrid(const std::string& path, const ZGrid& zgrid, const Volume& grid, const ZGridWriteOptions& o) {
  checkShape(zgrid, grid);
  if (zgrid.nx() < 2 || zgrid.ny() < 2) throw ValueError("a ZMAP+ grid needs at least 2 x 2 nodes");
  if (o.zmapValuesPerLine < 1 || o.zmapValuesPerLine > 100) throw ValueError("ZMAP+ values per line must be in 1..100");
  const int decimals = std::clamp(o.decimals, 0, 9);
  constexpr int width = 15;  // holds sign, 9 integer digits, point and the decimals
  const int axX = o.zmapWorld ? worldAxisAlongX(grid) : -1;
  const bool world = axX >= 0;
  const int axY = 1 - std::max(axX, 0);
  const std::int64_t n[2] = {grid.nx(), grid.ny()};

  // Lattice coordinate of index t along index axis `a` (world x or y, or survey number).
  const glm::dmat4& m = grid.indexToWorld();
  const auto coord = [&](int a, bool isX, double t) {
    if (!world) return grid.axes()[std::size_t(a)].toSurvey(t);
    return isX ? m[3].x + m[a].x * t : m[3].y + m[a].y * t;
  };
  const int ax = world ? axX : 0, ay = world ? axY : 1;
  const double x0 = coord(ax, true, 0), x1 = coord(ax, true, double(n[ax] - 1));
  const double y0 = coord(ay, false, 0), y1 = coord(ay, false, double(n[ay] - 1));
  const bool flipX = x1 < x0, flipY = y1 < y0;
  Lattice lat{n[ax], n[ay], std::min(x0, x1), std::max(x0, x1), std::min(y0, y1), std::max(y0, y1)};

  std::string out;
  out.reserve(std::size_t(lat.ncols * lat.nrows) * (width + 1) + 512);
  out += "! Surface Wrapping Z-grid (ZMAP+), node-registered, Z = " + grid.axes()[2].name +
         (grid.axes()[2].unit.empty() ? "" : " (" + grid.axes()[2].unit + ")") + "\n";
  out += world ? "! COORDINATES: WORLD X Y\n" : "! COORDINATES: INLINE CROSSLINE\n";
  out += "@SURFWRAP HEADER, GRID, " + std::to_string(o.zmapValuesPerLine) + "\n";
  char buf[256];
  std::snprintf(buf, sizeof buf, "%d, %.1E, , %d, 1\n", width, o.zmapNull, decimals);
  out += buf;
  std::snprintf(buf, sizeof buf, "%lld, %lld, %.10g, %.10g, %.10g, %.10g\n", (long long)lat.nrows,
                (long long)lat.ncols, lat.xmin, lat.xmax, lat.ymin, lat.ymax);
  out += buf;
  out += "0.0, 0.0, 0.0\n@\n";
  for (std::int64_t c = 0; c < lat.ncols; ++c) {
    int onLine = 0;
    for (std::int64_t r = 0; r < lat.nrows; ++r) {
      const std::int64_t tx = flipX ? lat.ncols - 1 - c : c;  // index along ax
      const std::int64_t ty = flipY ? r : lat.nrows - 1 - r;  // rows run from ymax down
      const std::int64_t i = ax == 0 ? tx : ty, j = ax == 0 ? ty : tx;
      const float k = zgrid.at(i, j);
      double v = o.zmapNull;
      if (!std::isnan(k))
        v = world ? grid.toWorld({double(i), double(j), double(k)}).z : grid.axes()[2].toSurvey(double(k));
      int len = std::isnan(k) ? std::snprintf(buf, sizeof buf, "%*.*E", width, 7, v)
                              : std::snprintf(buf, sizeof buf, "%*.*f", width, decimals, v);
      if (len > width) len = std::snprintf(buf, sizeof buf, "%*.*E", width, std::max(0, width - 8), v);
      if (len > width) throw ValueError("value " + fmt("%g", v) + " does not fit a ZMAP+ field");
      out.append(buf, std::size_t(len));
      if (++onLine == o.zmapValuesPerLine || r == lat.nrows - 1) {
        out += '\n';
        onLine = 0;
      }
    }
  }
  writeText(path, out);
}

// ---- by extension --------------------------------------------------------------------

ZGrid readZGrid(const std::string& path, const Volume& grid, ZGridReadInfo* info) {
  return zgridFormatOf(path) == ZGridFormat::Zmap ? readZmapZGrid(path, grid, info) : readXyzZGrid(path, grid, info);
}

void writeZGrid(const std::string& path, const ZGrid& zgrid, const Volume& grid, const ZGridWriteOptions& options) {
  if (zgridFormatOf(path) == ZGridFormat::Zmap)
    writeZmapZGrid(path, zgrid, grid, options);
  else
    writeXyzZGrid(path, zgrid, grid, options);
}

}  // namespace surfwrap

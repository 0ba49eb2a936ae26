// Sample conversion to the Volume model and small text helpers for the header parsers.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>

#include "io_util.h"

namespace surfwrap::detail {

std::size_t sampleSize(SampleType t) {
  switch (t) {
    case SampleType::UInt8:
    case SampleType::Int8: return 1;
    case SampleType::Int16:
    case SampleType::UInt16: return 2;
    case SampleType::Float32:
    case SampleType::Int32:
    case SampleType::UInt32: return 4;
    case SampleType::Int64:
    case SampleType::UInt64:
    case SampleType::Float64: return 8;
  }
  return 1;
}

const char* sampleTypeName(SampleType t) {
  switch (t) {
    case SampleType::UInt8: return "uint8";
    case SampleType::Int8: return "int8";
    case SampleType::Int16: return "int16";
    case SampleType::UInt16: return "uint16";
    case SampleType::Float32: return "float32";
    case SampleType::Int32: return "int32";
    case SampleType::UInt32: return "uint32";
    case SampleType::Int64: return "int64";
    case SampleType::UInt64: return "uint64";
    case SampleType::Float64: return "float64";
  }
  return "unknown";
}

void swapBytes(void* data, std::size_t count, std::size_t size) {
  if (size <= 1) return;
  auto* p = static_cast<std::uint8_t*>(data);
  for (std::size_t i = 0; i < count; ++i, p += size) std::reverse(p, p + size);
}

template <class S>
static void convertToFloat(const std::uint8_t* src, float* dst, std::int64_t n, double slope, double inter) {
  for (std::int64_t i = 0; i < n; ++i) {
    S s;
    std::memcpy(&s, src + std::size_t(i) * sizeof(S), sizeof(S));
    dst[i] = float(double(s) * slope + inter);
  }
}

Volume readSamples(const SampleLayout& layout, const std::function<void(void*, std::size_t)>& read,
                   std::string& note, const std::string& path, Progress* progress) {
  const std::int64_t n = layout.dims.count();
  const std::size_t ss = sampleSize(layout.type);
  const std::uint64_t fileBytes = std::uint64_t(n) * ss;
  const bool trivialScale = layout.slope == 1.0 && layout.inter == 0.0;
  const bool native = int(layout.type) <= int(SampleType::Float32);
  reportProgress(progress, 0.0, "reading voxels");
  note.clear();
  if (native && trivialScale) {
    const auto vt = VoxelType(int(layout.type));  // the first five enumerators coincide
    checkAllocation(fileBytes, "the voxels of " + path);
    Volume v(layout.dims, vt);
    read(v.bytes(), fileBytes);
    if (layout.swapBytes) swapBytes(v.bytes(), std::size_t(n), ss);
    reportProgress(progress, 1.0, "reading voxels");
    return v;
  }
  // Converted: the raw samples and the float32 result live together for a moment.
  checkAllocation(fileBytes + std::uint64_t(n) * 4, "the voxels of " + path + " (converted to float32)");
  std::vector<std::uint8_t> raw(fileBytes);
  read(raw.data(), fileBytes);
  if (layout.swapBytes) swapBytes(raw.data(), std::size_t(n), ss);
  Volume v(layout.dims, VoxelType::Float32);
  float* out = v.data<float>();
  const double a = layout.slope, b = layout.inter;
  switch (layout.type) {
    case SampleType::UInt8: convertToFloat<std::uint8_t>(raw.data(), out, n, a, b); break;
    case SampleType::Int8: convertToFloat<std::int8_t>(raw.data(), out, n, a, b); break;
    case SampleType::Int16: convertToFloat<std::int16_t>(raw.data(), out, n, a, b); break;
    case SampleType::UInt16: convertToFloat<std::uint16_t>(raw.data(), out, n, a, b); break;
    case SampleType::Float32: convertToFloat<float>(raw.data(), out, n, a, b); break;
    case SampleType::Int32: convertToFloat<std::int32_t>(raw.data(), out, n, a, b); break;
    case SampleType::UInt32: convertToFloat<std::uint32_t>(raw.data(), out, n, a, b); break;
    case SampleType::Int64: convertToFloat<std::int64_t>(raw.data(), out, n, a, b); break;
    case SampleType::UInt64: convertToFloat<std::uint64_t>(raw.data(), out, n, a, b); break;
    case SampleType::Float64: convertToFloat<double>(raw.data(), out, n, a, b); break;
  }
  note = std::string(sampleTypeName(layout.type)) + " converted to float32";
  if (!trivialScale) note += " (value = " + formatDouble(a) + " * stored + " + formatDouble(b) + ")";
  reportProgress(progress, 1.0, "reading voxels");
  return v;
}

std::string trim(std::string_view s) {
  std::size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return std::string(s.substr(b, e - b));
}

std::string toLower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = char(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::vector<std::string> splitWhitespace(std::string_view s) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    std::size_t j = i;
    while (j < s.size() && !std::isspace(static_cast<unsigned char>(s[j]))) ++j;
    if (j > i) out.emplace_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

std::vector<double> parseNumbers(std::string_view text, const std::string& what, const std::string& path) {
  std::string cleaned(text);
  for (char& c : cleaned)
    if (c == ',' || c == '(' || c == ')') c = ' ';
  std::vector<double> out;
  for (const auto& tok : splitWhitespace(cleaned)) {
    double d = 0;
    const std::string low = toLower(tok);
    if (low == "nan") {
      d = std::nan("");
    } else {
      auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), d);
      if (ec != std::errc() || p != tok.data() + tok.size())
        throw FormatError("bad number '" + tok + "' in " + what + " of " + path);
    }
    out.push_back(d);
  }
  return out;
}

double parseOneNumber(std::string_view text, const std::string& what, const std::string& path) {
  const std::vector<double> v = parseNumbers(text, what, path);
  if (v.size() != 1 || std::isnan(v[0]))
    throw FormatError("expected one number in " + what + " of " + path + ", got '" + std::string(text.substr(0, 40)) + "'");
  return v[0];
}

std::int64_t parseWholeNumber(std::string_view text, std::int64_t lo, std::int64_t hi, const std::string& what,
                              const std::string& path) {
  const double d = parseOneNumber(text, what, path);
  if (!(d >= double(lo) && d <= double(hi)) || d != std::floor(d))
    throw FormatError(what + " of " + path + " must be a whole number in " + std::to_string(lo) + ".." +
                      std::to_string(hi) + ", got '" + std::string(text.substr(0, 40)) + "'");
  return std::int64_t(d);
}

std::string parentDir(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

std::string resolveRelative(const std::string& headerPath, const std::string& name) {
  if (!name.empty() && name[0] == '/') return name;
  return parentDir(headerPath) + "/" + name;
}

std::string formatDouble(double v) {
  char buf[64];
  auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
  if (ec != std::errc()) return std::to_string(v);
  std::string s(buf, p);
  if (s == "-0") s = "0";
  return s;
}

std::string axisNumberingText(const AxisNumbering& axis) {
  auto word = [](std::string w) {
    for (char& c : w)
      if (std::isspace(static_cast<unsigned char>(c))) c = '_';
    return w.empty() ? std::string("-") : w;
  };
  return word(axis.name) + " " + formatDouble(axis.first) + " " + formatDouble(axis.step) + " " + word(axis.unit);
}

bool parseAxisNumbering(const std::string& text, AxisNumbering& axis) {
  const auto tok = splitWhitespace(text);
  if (tok.size() != 4) return false;
  double first = 0, step = 0;
  for (auto [s, out] : {std::pair{&tok[1], &first}, std::pair{&tok[2], &step}}) {
    auto [p, ec] = std::from_chars(s->data(), s->data() + s->size(), *out);
    if (ec != std::errc() || p != s->data() + s->size() || !std::isfinite(*out)) return false;
  }
  if (step == 0) return false;
  axis.name = tok[0] == "-" ? "" : tok[0];
  axis.first = first;
  axis.step = step;
  axis.unit = tok[3] == "-" ? "" : tok[3];
  return true;
}

glm::dmat4 flipLpsRas(const glm::dmat4& m) {
  glm::dmat4 r = m;
  for (int c = 0; c < 4; ++c) {
    r[c][0] = -r[c][0];
    r[c][1] = -r[c][1];
  }
  return r;
}

}  // namespace surfwrap::detail

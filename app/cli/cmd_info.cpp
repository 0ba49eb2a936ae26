// `surfwrap info VOLUME [--json] [--inline-byte B] [--crossline-byte B]`: what a volume
// file holds, one "key: value" per line (tests and scripts rely on these prefixes).
#include <cmath>
#include <cstdio>
#include <ostream>
#include <sstream>

#include "args.h"
#include "commands.h"
#include "read_options.h"
#include "surfwrap/io/volume_io.h"

namespace surfwrap::cli {
namespace {

// 10 significant digits: exact for survey coordinates, and 1 - 1e-12 prints as 1.
std::string num(double v) {
  if (std::isnan(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  std::string s(buf);
  if (s == "-0") s = "0";
  return s;
}

std::string jsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\', out += c;
    else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else out += c;
  }
  return out + "\"";
}

std::int64_t missingTraces(const Volume& v) {
  std::int64_t n = 0;
  for (auto m : v.columnMask()) n += m == 0;
  return n;
}

}  // namespace

Flags infoFlags() { return {withReadFlags({}), {"--json"}}; }

int cmdInfo(const Argv& argv, std::ostream& out, std::ostream& /*err*/) {
  const Args args(argv, infoFlags());
  if (args.positionals().size() != 1) throw ValueError("info needs exactly one VOLUME (usage: surfwrap info VOLUME)");
  const Volume v = readVolume(args.positionals()[0], readOptions(args));

  const auto [lo, hi] = v.valueRange();
  const glm::dvec3 sp = v.spacing();
  const glm::dvec3 w0 = v.toWorld(glm::dvec3(0.0));
  const glm::dmat4& m = v.indexToWorld();
  const std::int64_t nan = v.countNaN();
  const Dims d = v.dims();
  const std::int64_t n[3] = {d.nx, d.ny, d.nz};

  if (args.has("--json")) {
    std::ostringstream j;
    j << "{\n  \"format\": " << jsonString(v.format) << ",\n  \"voxel_type\": " << jsonString(voxelTypeName(v.type()))
      << ",\n  \"dimensions\": [" << d.nx << ", " << d.ny << ", " << d.nz << "],\n  \"spacing\": [" << num(sp.x) << ", "
      << num(sp.y) << ", " << num(sp.z) << "],\n  \"value_range\": [" << num(lo) << ", " << num(hi)
      << "],\n  \"nan_voxels\": " << nan << ",\n  \"world_of_voxel_0\": [" << num(w0.x) << ", " << num(w0.y) << ", "
      << num(w0.z) << "],\n  \"index_to_world\": [";
    for (int r = 0; r < 4; ++r)
      j << (r ? ", " : "") << "[" << num(m[0][r]) << ", " << num(m[1][r]) << ", " << num(m[2][r]) << ", " << num(m[3][r]) << "]";
    j << "],\n  \"axes\": [";
    for (int a = 0; a < 3; ++a) {
      const AxisNumbering& ax = v.axes()[std::size_t(a)];
      j << (a ? ", " : "") << "{\"name\": " << jsonString(ax.name) << ", \"first\": " << num(ax.first)
        << ", \"step\": " << num(ax.step) << ", \"unit\": " << jsonString(ax.unit)
        << ", \"last\": " << num(ax.toSurvey(double(n[a] - 1))) << "}";
    }
    j << "],\n  \"seismic\": " << (v.isSeismic ? "true" : "false");
    if (v.isSeismic) j << ",\n  \"missing_traces\": " << missingTraces(v);
    j << "\n}\n";
    out << j.str();
    return 0;
  }

  out << "format: " << v.format << "\n";
  out << "voxel type: " << voxelTypeName(v.type()) << "\n";
  out << "dimensions: " << d.nx << " " << d.ny << " " << d.nz << "\n";
  out << "spacing: " << num(sp.x) << " " << num(sp.y) << " " << num(sp.z) << "\n";
  out << "value range: " << num(lo) << " " << num(hi) << "\n";
  out << "nan voxels: " << nan << "\n";
  out << "world of voxel 0: " << num(w0.x) << " " << num(w0.y) << " " << num(w0.z) << "\n";
  out << "index-to-world:\n";
  for (int r = 0; r < 4; ++r)
    out << "  " << num(m[0][r]) << " " << num(m[1][r]) << " " << num(m[2][r]) << " " << num(m[3][r]) << "\n";
  for (int a = 0; a < 3; ++a) {
    const AxisNumbering& ax = v.axes()[std::size_t(a)];
    out << "axis " << a << ": " << (ax.name.empty() ? "-" : ax.name) << " first " << num(ax.first) << " step "
        << num(ax.step) << " unit " << (ax.unit.empty() ? "-" : ax.unit) << " last " << num(ax.toSurvey(double(n[a] - 1)))
        << "\n";
  }
  if (v.isSeismic) out << "missing traces: " << missingTraces(v) << "\n";
  return 0;
}

}  // namespace surfwrap::cli

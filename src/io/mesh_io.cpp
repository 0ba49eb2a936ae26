// Mesh readers/writers: PLY (binary little-endian written; ascii and big-endian read), OBJ,
// STL (binary written; ascii read; duplicates welded), VTP (VTK XML) and GOCAD TSurf.
// Files hold world coordinates: indexToWorld on writing, its inverse on reading.
#include "surfwrap/io/mesh_io.h"

#include <vtkCellArray.h>
#include <vtkCommand.h>
#include <vtkDoubleArray.h>
#include <vtkIdList.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLPolyDataWriter.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <map>
#include <sstream>
#include <unordered_map>

#include "io_util.h"
#include "surfwrap/io/volume_io.h"

namespace surfwrap {
namespace {

using detail::formatDouble;

struct WorldMesh {
  std::vector<glm::dvec3> points;
  std::vector<glm::uvec3> triangles;
};

WorldMesh toWorld(const TriMesh& mesh, const glm::dmat4& m) {
  WorldMesh w;
  w.points.reserve(mesh.positions.size());
  for (const auto& p : mesh.positions) w.points.emplace_back(m * glm::dvec4(glm::dvec3(p), 1.0));
  w.triangles = mesh.triangles;
  return w;
}

/// Index-space mesh from world points; the triangles must already be validated.
TriMesh toIndex(const WorldMesh& w, const glm::dmat4& m, const std::string& path) {
  if (std::abs(glm::determinant(glm::dmat3(m))) < 1e-300) throw ValueError("singular index-to-world matrix for " + path);
  const glm::dmat4 inv = glm::inverse(m);
  TriMesh mesh;
  mesh.positions.reserve(w.points.size());
  for (const auto& p : w.points) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw FormatError("mesh " + path + " has a vertex with a non-finite coordinate");
    const glm::dvec3 q(inv * glm::dvec4(p, 1.0));
    // TriMesh holds float index coordinates; beyond ~1e30 voxels nothing is meaningful.
    if (!(std::abs(q.x) < 1e30 && std::abs(q.y) < 1e30 && std::abs(q.z) < 1e30))
      throw FormatError("mesh " + path + " has a vertex absurdly far from the volume (index coordinates beyond 1e30)");
    mesh.positions.emplace_back(q);
  }
  mesh.triangles = w.triangles;
  return mesh;
}

void checkTriangles(const WorldMesh& w, const std::string& path) {
  if (w.triangles.empty()) throw FormatError("mesh " + path + " has no triangles");
  const auto n = std::uint32_t(w.points.size());
  for (std::size_t t = 0; t < w.triangles.size(); ++t) {
    const auto& tri = w.triangles[t];
    if (tri.x >= n || tri.y >= n || tri.z >= n)
      throw FormatError("mesh " + path + ": triangle " + std::to_string(t) + " refers to vertex " +
                        std::to_string(std::max({tri.x, tri.y, tri.z})) + " but there are only " + std::to_string(n) +
                        " vertices");
    if (tri.x == tri.y || tri.y == tri.z || tri.x == tri.z)
      throw FormatError("mesh " + path + ": triangle " + std::to_string(t) + " uses the same vertex twice");
  }
}

/// Polygon (n >= 3) to a triangle fan.
void addPolygon(WorldMesh& w, const std::vector<std::int64_t>& poly, const std::string& path, std::size_t face) {
  if (poly.size() < 3)
    throw FormatError("mesh " + path + ": face " + std::to_string(face) + " has " + std::to_string(poly.size()) +
                      " vertices (at least 3 needed)");
  for (std::int64_t v : poly)
    if (v < 0 || v >= std::int64_t(w.points.size()))
      throw FormatError("mesh " + path + ": face " + std::to_string(face) + " refers to vertex " + std::to_string(v) +
                        " but there are only " + std::to_string(w.points.size()) + " vertices");
  for (std::size_t i = 1; i + 1 < poly.size(); ++i)
    w.triangles.emplace_back(std::uint32_t(poly[0]), std::uint32_t(poly[i]), std::uint32_t(poly[i + 1]));
}

bool needsDouble(const WorldMesh& w) {
  for (const auto& p : w.points)
    if (std::abs(p.x) >= 1e5 || std::abs(p.y) >= 1e5 || std::abs(p.z) >= 1e5) return true;  // float32 loses < 1 cm
  return false;
}

// ---- PLY ---------------------------------------------------------------------------------

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

bool plyType(const std::string& s, PlyType& t) {
  static const std::map<std::string, PlyType> m{
      {"char", PlyType::Int8},     {"int8", PlyType::Int8},     {"uchar", PlyType::UInt8},   {"uint8", PlyType::UInt8},
      {"short", PlyType::Int16},   {"int16", PlyType::Int16},   {"ushort", PlyType::UInt16}, {"uint16", PlyType::UInt16},
      {"int", PlyType::Int32},     {"int32", PlyType::Int32},   {"uint", PlyType::UInt32},   {"uint32", PlyType::UInt32},
      {"float", PlyType::Float32}, {"float32", PlyType::Float32}, {"double", PlyType::Float64}, {"float64", PlyType::Float64}};
  auto it = m.find(s);
  if (it == m.end()) return false;
  t = it->second;
  return true;
}
std::size_t plySize(PlyType t) {
  switch (t) {
    case PlyType::Int8:
    case PlyType::UInt8: return 1;
    case PlyType::Int16:
    case PlyType::UInt16: return 2;
    case PlyType::Int32:
    case PlyType::UInt32:
    case PlyType::Float32: return 4;
    case PlyType::Float64: return 8;
  }
  return 1;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::Float32;
  bool isList = false;
  PlyType countType = PlyType::UInt8;
};
struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> props;
};

/// Reads binary or ascii values with bounds checks ("truncated" on running out).
class PlyCursor {
public:
  PlyCursor(const std::vector<std::uint8_t>& data, bool ascii, bool swap, const std::string& path)
      : d_(data), ascii_(ascii), swap_(swap), path_(path) {}
  double next(PlyType t) {
    if (ascii_) return nextAscii();
    const std::size_t n = plySize(t);
    if (pos_ + n > d_.size()) throw FormatError("truncated binary PLY " + path_ + ": the data ends early");
    std::uint8_t b[8];
    std::memcpy(b, d_.data() + pos_, n);
    pos_ += n;
    if (swap_) std::reverse(b, b + n);
    switch (t) {
      case PlyType::Int8: return double(std::int8_t(b[0]));
      case PlyType::UInt8: return double(b[0]);
      case PlyType::Int16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
      case PlyType::UInt16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
      case PlyType::Int32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
      case PlyType::UInt32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
      case PlyType::Float32: { float v; std::memcpy(&v, b, 4); return v; }
      case PlyType::Float64: { double v; std::memcpy(&v, b, 8); return v; }
    }
    return 0;
  }
  std::size_t remaining() const { return d_.size() - pos_; }

private:
  double nextAscii() {
    while (pos_ < d_.size() && std::isspace(d_[pos_])) ++pos_;
    if (pos_ >= d_.size()) throw FormatError("truncated ascii PLY " + path_ + ": fewer values than the header declares");
    std::size_t end = pos_;
    while (end < d_.size() && !std::isspace(d_[end])) ++end;
    double v = 0;
    const char* b = reinterpret_cast<const char*>(d_.data() + pos_);
    auto [p, ec] = std::from_chars(b, reinterpret_cast<const char*>(d_.data() + end), v);
    if (ec != std::errc() || p != reinterpret_cast<const char*>(d_.data() + end))
      throw FormatError("bad number '" + std::string(b, std::size_t(end - pos_)) + "' in ascii PLY " + path_);
    pos_ = end;
    return v;
  }
  const std::vector<std::uint8_t>& d_;
  bool ascii_, swap_;
  std::string path_;
  std::size_t pos_ = 0;
};

WorldMesh readPly(const std::string& path) {
  detail::InputFile f(path);
  std::string line;
  if (!f.readLine(line) || detail::trim(line) != "ply") throw FormatError("not a PLY file: " + path);
  std::string format;
  std::vector<PlyElement> elements;
  bool ended = false;
  while (f.readLine(line)) {
    const auto tok = detail::splitWhitespace(line);
    if (tok.empty() || tok[0] == "comment" || tok[0] == "obj_info") continue;
    if (tok[0] == "end_header") {
      ended = true;
      break;
    }
    if (tok[0] == "format" && tok.size() >= 2) {
      format = tok[1];
    } else if (tok[0] == "element" && tok.size() == 3) {
      PlyElement e;
      e.name = tok[1];
      std::uint64_t c = 0;
      auto [p, ec] = std::from_chars(tok[2].data(), tok[2].data() + tok[2].size(), c);
      if (ec != std::errc() || p != tok[2].data() + tok[2].size())
        throw FormatError("bad element count '" + tok[2] + "' in PLY " + path);
      e.count = c;
      elements.push_back(e);
    } else if (tok[0] == "property" && !elements.empty()) {
      PlyProperty prop;
      if (tok.size() == 5 && tok[1] == "list") {
        prop.isList = true;
        if (!plyType(tok[2], prop.countType) || !plyType(tok[3], prop.type))
          throw FormatError("bad list property '" + line + "' in PLY " + path);
        prop.name = tok[4];
      } else if (tok.size() == 3) {
        if (!plyType(tok[1], prop.type)) throw FormatError("bad property type '" + tok[1] + "' in PLY " + path);
        prop.name = tok[2];
      } else {
        throw FormatError("bad property line '" + line + "' in PLY " + path);
      }
      elements.back().props.push_back(prop);
    } else {
      throw FormatError("bad PLY header line '" + line + "' in " + path);
    }
  }
  if (!ended) throw FormatError("truncated PLY header in " + path + " (no end_header)");
  const bool ascii = format == "ascii";
  const bool big = format == "binary_big_endian";
  if (!ascii && !big && format != "binary_little_endian")
    throw FormatError("unknown PLY format '" + format + "' in " + path);

  // Before allocating: every element needs at least a minimum number of bytes.
  const std::uint64_t available = f.size() - f.tell();
  std::uint64_t minBytes = 0;
  for (const auto& e : elements) {
    std::uint64_t per = 0;
    for (const auto& p : e.props) per += ascii ? 2 : (p.isList ? plySize(p.countType) : plySize(p.type));
    if (per && e.count > (std::uint64_t(1) << 40) / per)
      throw FormatError("PLY " + path + " claims an absurd number of " + e.name + " elements");
    minBytes += per * e.count;
  }
  if (minBytes > available + (ascii ? 1 : 0))
    throw FormatError("truncated PLY " + path + ": the header declares at least " + std::to_string(minBytes) +
                      " bytes of data, file holds " + std::to_string(available));
  const std::vector<std::uint8_t> data = f.readRest();
  PlyCursor cur(data, ascii, big == detail::hostIsLittleEndian(), path);

  WorldMesh w;
  bool sawVertex = false, sawFace = false;
  std::vector<std::int64_t> poly;
  for (const auto& e : elements) {
    const bool isVertex = e.name == "vertex", isFace = e.name == "face";
    int ix = -1, iy = -1, iz = -1, il = -1;
    for (int i = 0; i < int(e.props.size()); ++i) {
      const auto& n = e.props[std::size_t(i)].name;
      if (n == "x") ix = i;
      if (n == "y") iy = i;
      if (n == "z") iz = i;
      if (e.props[std::size_t(i)].isList && (n == "vertex_indices" || n == "vertex_index")) il = i;
    }
    if (isVertex) {
      if (ix < 0 || iy < 0 || iz < 0) throw FormatError("PLY " + path + ": vertex element lacks x, y or z");
      sawVertex = true;
      checkAllocation(e.count * sizeof(glm::dvec3), "the vertices of " + path);
      w.points.resize(e.count);
    }
    if (isFace) {
      if (il < 0) throw FormatError("PLY " + path + ": face element lacks vertex_indices");
      sawFace = true;
      checkAllocation(e.count * sizeof(glm::uvec3), "the faces of " + path);
      w.triangles.reserve(e.count);
    }
    for (std::uint64_t r = 0; r < e.count; ++r) {
      for (int i = 0; i < int(e.props.size()); ++i) {
        const auto& p = e.props[std::size_t(i)];
        if (p.isList) {
          const double cnt = cur.next(p.countType);
          if (!(cnt >= 0 && cnt <= 1e6) || cnt != std::floor(cnt))
            throw FormatError("PLY " + path + ": bad list length " + formatDouble(cnt));
          if (i == il && isFace) poly.clear();
          for (int k = 0; k < int(cnt); ++k) {
            const double v = cur.next(p.type);
            if (i == il && isFace) {
              if (!(std::abs(v) < 9e18)) throw FormatError("PLY " + path + ": bad vertex index " + formatDouble(v));
              poly.push_back(std::int64_t(v));
            }
          }
          if (i == il && isFace) addPolygon(w, poly, path, std::size_t(r));
        } else {
          const double v = cur.next(p.type);
          if (isVertex) {
            if (i == ix) w.points[r].x = v;
            if (i == iy) w.points[r].y = v;
            if (i == iz) w.points[r].z = v;
          }
        }
      }
    }
  }
  if (!sawVertex || !sawFace) throw FormatError("PLY " + path + " needs vertex and face elements");
  return w;
}

void writePly(const std::string& path, const WorldMesh& w) {
  const bool dbl = needsDouble(w);
  std::ostringstream h;
  h << "ply\nformat binary_little_endian 1.0\ncomment surfwrap mesh, world coordinates\n";
  h << "element vertex " << w.points.size() << "\n";
  for (const char* c : {"x", "y", "z"}) h << "property " << (dbl ? "double " : "float ") << c << "\n";
  h << "element face " << w.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  std::string body;
  body.reserve(w.points.size() * (dbl ? 24 : 12) + w.triangles.size() * 13);
  auto append = [&](const void* p, std::size_t n) { body.append(static_cast<const char*>(p), n); };
  for (const auto& p : w.points) {
    if (dbl) {
      append(&p, 24);
    } else {
      const float f[3] = {float(p.x), float(p.y), float(p.z)};
      append(f, 12);
    }
  }
  for (const auto& t : w.triangles) {
    const std::uint8_t three = 3;
    const std::int32_t idx[3] = {std::int32_t(t.x), std::int32_t(t.y), std::int32_t(t.z)};
    append(&three, 1);
    append(idx, 12);
  }
  detail::writeFileBytes(path, {h.str(), body});
}

// ---- OBJ ---------------------------------------------------------------------------------

WorldMesh readObj(const std::string& path) {
  detail::InputFile f(path);
  WorldMesh w;
  std::string line;
  std::size_t lineNo = 0, faceNo = 0;
  std::vector<std::int64_t> poly;
  std::vector<std::vector<std::int64_t>> faces;
  while (f.readLine(line)) {
    ++lineNo;
    const auto tok = detail::splitWhitespace(line);
    if (tok.empty() || tok[0][0] == '#') continue;
    if (tok[0] == "v") {
      if (tok.size() < 4) throw FormatError("OBJ " + path + " line " + std::to_string(lineNo) + ": a vertex needs x y z");
      glm::dvec3 p;
      for (int c = 0; c < 3; ++c) p[c] = detail::parseOneNumber(tok[std::size_t(c + 1)], "line " + std::to_string(lineNo), path);
      w.points.push_back(p);
    } else if (tok[0] == "f") {
      poly.clear();
      for (std::size_t i = 1; i < tok.size(); ++i) {
        const std::string idx = tok[i].substr(0, tok[i].find('/'));
        std::int64_t v = 0;
        auto [p, ec] = std::from_chars(idx.data(), idx.data() + idx.size(), v);
        if (ec != std::errc() || p != idx.data() + idx.size() || v == 0)
          throw FormatError("OBJ " + path + " line " + std::to_string(lineNo) + ": bad face index '" + tok[i] + "'");
        // 1-based; negative = relative to the vertices read so far.
        poly.push_back(v > 0 ? v - 1 : std::int64_t(w.points.size()) + v);
      }
      faces.push_back(poly);
    }
    // vn, vt, o, g, s, usemtl, mtllib, l, p: not geometry we use.
  }
  for (const auto& fc : faces) addPolygon(w, fc, path, faceNo++);
  return w;
}

void writeObj(const std::string& path, const WorldMesh& w) {
  std::string s = "# surfwrap mesh, world coordinates\n";
  s.reserve(w.points.size() * 40 + w.triangles.size() * 24);
  for (const auto& p : w.points) s += "v " + formatDouble(p.x) + " " + formatDouble(p.y) + " " + formatDouble(p.z) + "\n";
  for (const auto& t : w.triangles)
    s += "f " + std::to_string(t.x + 1) + " " + std::to_string(t.y + 1) + " " + std::to_string(t.z + 1) + "\n";
  detail::writeFileBytes(path, {s});
}

// ---- STL ---------------------------------------------------------------------------------

/// STL stores each triangle's corners separately: weld bit-identical corners back into
/// shared vertices (positive and negative zero count as the same).
struct Welder {
  struct Key {
    std::uint32_t b[3];
    bool operator==(const Key& o) const { return b[0] == o.b[0] && b[1] == o.b[1] && b[2] == o.b[2]; }
  };
  struct Hash {
    std::size_t operator()(const Key& k) const {
      return std::size_t(k.b[0]) * 73856093u ^ std::size_t(k.b[1]) * 19349663u ^ std::size_t(k.b[2]) * 83492791u;
    }
  };
  std::unordered_map<Key, std::uint32_t, Hash> ids;
  WorldMesh& w;
  explicit Welder(WorldMesh& out) : w(out) {}
  std::uint32_t add(const float p[3]) {
    Key k;
    for (int c = 0; c < 3; ++c) {
      const float v = p[c] == 0.0f ? 0.0f : p[c];
      std::memcpy(&k.b[c], &v, 4);
    }
    auto [it, fresh] = ids.emplace(k, std::uint32_t(w.points.size()));
    if (fresh) w.points.emplace_back(p[0], p[1], p[2]);
    return it->second;
  }
  std::size_t degenerate = 0;
  void triangle(const float a[3], const float b[3], const float c[3]) {
    const glm::uvec3 t(add(a), add(b), add(c));
    // A corner repeated within one facet is a zero-area sliver: it carries no surface.
    if (t.x == t.y || t.y == t.z || t.x == t.z) ++degenerate;
    else w.triangles.push_back(t);
  }
};

float stlFloat(double v, const std::string& path) {
  if (!(std::abs(v) <= 3.0e38)) throw FormatError("STL " + path + " has a coordinate beyond float range");
  return float(v);
}

WorldMesh readStl(const std::string& path) {
  detail::InputFile f(path);
  WorldMesh w;
  Welder weld(w);
  std::uint8_t head[84] = {};
  const std::size_t got = f.readSome(head, 84);
  std::uint32_t count = 0;
  if (got == 84) std::memcpy(&count, head + 80, 4);
  const bool binary = got == 84 && f.size() == 84 + 50ull * count;
  if (!binary) {
    if (got >= 5 && std::memcmp(head, "solid", 5) == 0) {
      f.seek(0);
      std::string line;
      std::vector<float> corners;
      std::size_t lineNo = 0;
      while (f.readLine(line)) {
        ++lineNo;
        const auto tok = detail::splitWhitespace(line);
        if (tok.empty() || tok[0] != "vertex") continue;
        if (tok.size() != 4) throw FormatError("ascii STL " + path + " line " + std::to_string(lineNo) + ": bad vertex");
        for (int c = 1; c <= 3; ++c)
          corners.push_back(stlFloat(detail::parseOneNumber(tok[std::size_t(c)], "line " + std::to_string(lineNo), path), path));
      }
      if (corners.size() % 9 != 0) throw FormatError("ascii STL " + path + ": a facet does not have 3 vertices");
      for (std::size_t i = 0; i < corners.size(); i += 9) weld.triangle(&corners[i], &corners[i + 3], &corners[i + 6]);
      return w;
    }
    if (got < 84) throw FormatError("truncated STL " + path + ": " + std::to_string(f.size()) + " bytes");
    throw FormatError("truncated binary STL " + path + ": header claims " + std::to_string(count) + " triangles (" +
                      std::to_string(84 + 50ull * count) + " bytes), file holds " + std::to_string(f.size()));
  }
  std::vector<std::uint8_t> data(50ull * count);
  f.readExact(data.data(), data.size(), "STL triangles");
  w.triangles.reserve(count);
  for (std::uint32_t t = 0; t < count; ++t) {
    float c[9];
    std::memcpy(c, data.data() + 50ull * t + 12, 36);
    weld.triangle(c, c + 3, c + 6);
  }
  return w;
}

void writeStl(const std::string& path, const WorldMesh& w) {
  std::string s(84, '\0');
  const char title[] = "surfwrap binary STL, world coordinates";
  std::memcpy(s.data(), title, sizeof title - 1);
  const auto n = std::uint32_t(w.triangles.size());
  std::memcpy(s.data() + 80, &n, 4);
  s.reserve(84 + 50ull * n);
  for (const auto& t : w.triangles) {
    const glm::dvec3 a = w.points[t.x], b = w.points[t.y], c = w.points[t.z];
    glm::dvec3 nrm = glm::cross(b - a, c - a);
    const double len = glm::length(nrm);
    nrm = len > 0 ? nrm / len : glm::dvec3(0.0);
    float rec[12] = {float(nrm.x), float(nrm.y), float(nrm.z), float(a.x), float(a.y), float(a.z),
                     float(b.x),   float(b.y),   float(b.z),   float(c.x), float(c.y), float(c.z)};
    s.append(reinterpret_cast<const char*>(rec), 48);
    s.append(2, '\0');
  }
  detail::writeFileBytes(path, {s});
}

// ---- VTP (VTK XML PolyData) ----------------------------------------------------------------

/// Collects VTK error events so they become one exception instead of console output.
class VtkErrorCatcher : public vtkCommand {
public:
  static VtkErrorCatcher* New() { return new VtkErrorCatcher; }
  void Execute(vtkObject*, unsigned long, void* data) override {
    if (message.empty() && data) message = static_cast<const char*>(data);
    failed = true;
  }
  std::string message;
  bool failed = false;
};

std::string firstLine(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  // VTK prefixes "ERROR: In file, line N\nclass (ptr): " — keep the reason.
  const auto colon = s.rfind("): ");
  if (colon != std::string::npos) s = s.substr(colon + 3);
  const auto nl = s.find('\n');
  return nl == std::string::npos ? s : s.substr(0, nl);
}

/// VTK's XML parser and pipeline print errors through the global output window, not the
/// reader's observers; silence them for the read (we report one exception instead).
class QuietVtk {
public:
  QuietVtk() : previous_(vtkObject::GetGlobalWarningDisplay()) { vtkObject::GlobalWarningDisplayOff(); }
  ~QuietVtk() { vtkObject::SetGlobalWarningDisplay(previous_); }

private:
  int previous_;
};

WorldMesh readVtp(const std::string& path) {
  {
    // IoError with strerror for missing/unreadable files; the common corruption (a cut
    // file) is named precisely before VTK sees it.
    detail::InputFile probe(path);
    char head[64] = {};
    const std::size_t got = probe.readSome(head, sizeof head - 1);
    const std::string start(head, got);
    if (start.find("<?xml") == std::string::npos && start.find("<VTKFile") == std::string::npos)
      throw FormatError("not a VTK XML file: " + path);
    const std::uint64_t tailSize = std::min<std::uint64_t>(probe.size(), 256);
    probe.seek(probe.size() - tailSize);
    std::string tail(tailSize, '\0');
    tail.resize(probe.readSome(tail.data(), tail.size()));
    if (tail.find("</VTKFile>") == std::string::npos)
      throw FormatError("truncated VTP " + path + ": no closing </VTKFile>");
  }
  vtkNew<vtkXMLPolyDataReader> reader;
  vtkNew<VtkErrorCatcher> errors;
  reader->AddObserver(vtkCommand::ErrorEvent, errors);
  reader->SetFileName(path.c_str());
  {
    QuietVtk quiet;
    reader->Update();
  }
  vtkPolyData* pd = reader->GetOutput();
  if (errors->failed || !pd || reader->GetErrorCode() != 0 || pd->GetNumberOfPoints() == 0)
    throw FormatError("cannot read VTP " + path + ": " +
                      (errors->message.empty() ? "not a valid VTK XML PolyData file" : firstLine(errors->message)));
  WorldMesh w;
  const vtkIdType np = pd->GetNumberOfPoints();
  w.points.resize(std::size_t(np));
  for (vtkIdType i = 0; i < np; ++i) {
    double p[3];
    pd->GetPoint(i, p);
    w.points[std::size_t(i)] = {p[0], p[1], p[2]};
  }
  std::vector<std::int64_t> poly;
  std::size_t face = 0;
  vtkNew<vtkIdList> ids;
  vtkCellArray* polys = pd->GetPolys();
  for (polys->InitTraversal(); polys->GetNextCell(ids);) {
    poly.assign(ids->begin(), ids->end());
    addPolygon(w, poly, path, face++);
  }
  vtkCellArray* strips = pd->GetStrips();
  for (strips->InitTraversal(); strips->GetNextCell(ids);) {
    for (vtkIdType i = 0; i + 2 < ids->GetNumberOfIds(); ++i) {
      // Strip triangles alternate their winding.
      if (i % 2 == 0) poly = {ids->GetId(i), ids->GetId(i + 1), ids->GetId(i + 2)};
      else poly = {ids->GetId(i + 1), ids->GetId(i), ids->GetId(i + 2)};
      addPolygon(w, poly, path, face++);
    }
  }
  return w;
}

void writeVtp(const std::string& path, const WorldMesh& w) {
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(vtkIdType(w.points.size()));
  for (std::size_t i = 0; i < w.points.size(); ++i) points->SetPoint(vtkIdType(i), w.points[i].x, w.points[i].y, w.points[i].z);
  vtkNew<vtkCellArray> cells;
  cells->AllocateExact(vtkIdType(w.triangles.size()), vtkIdType(w.triangles.size() * 3));
  for (const auto& t : w.triangles) {
    const vtkIdType ids[3] = {vtkIdType(t.x), vtkIdType(t.y), vtkIdType(t.z)};
    cells->InsertNextCell(3, ids);
  }
  vtkNew<vtkPolyData> pd;
  pd->SetPoints(points);
  pd->SetPolys(cells);
  vtkNew<vtkXMLPolyDataWriter> writer;
  vtkNew<VtkErrorCatcher> errors;
  writer->AddObserver(vtkCommand::ErrorEvent, errors);
  writer->SetFileName(path.c_str());
  writer->SetInputData(pd);
  writer->SetDataModeToAppended();
  writer->SetCompressorTypeToZLib();
  if (writer->Write() != 1 || errors->failed) {
    std::remove(path.c_str());
    throw IoError("cannot write " + path + ": " + (errors->message.empty() ? "VTK writer failed" : firstLine(errors->message)));
  }
}

// ---- GOCAD TSurf -------------------------------------------------------------------------

WorldMesh readTsurf(const std::string& path, const MeshFileOptions& options) {
  detail::InputFile f(path);
  std::string line;
  if (!f.readLine(line) || line.rfind("GOCAD TSurf", 0) != 0)
    throw FormatError("not a GOCAD TSurf file: " + path + " (first line must be 'GOCAD TSurf 1')");
  WorldMesh w;
  std::unordered_map<long long, std::uint32_t> ids;  // file vertex id -> our index
  std::size_t lineNo = 1, face = 0;
  bool inHeader = false, inCoordinateSystem = false;
  // GOCAD_ORIGINAL_COORDINATE_SYSTEM ... ZPOSITIVE Elevation|Depth: the sign of the file's z.
  // Absent: the z values are taken as they stand (our own files before the block existed,
  // and simple exporters, hold world z directly). Each object of a multi-object file has its own.
  int fileZDown = -1;           // -1 no block, 0 Elevation, 1 Depth
  std::size_t objectStart = 0;  // first vertex of the current object
  auto endObject = [&] {
    if (options.tsurfZPositive && fileZDown >= 0 && (fileZDown == 1) != options.worldZDown)
      for (std::size_t v = objectStart; v < w.points.size(); ++v) w.points[v].z = -w.points[v].z;
    fileZDown = -1;
    objectStart = w.points.size();
    ids.clear();  // vertex ids are per object: the next object may number from 1 again
  };
  auto parseId = [&](const std::string& s) {
    long long v = 0;
    auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || p != s.data() + s.size())
      throw FormatError("TSurf " + path + " line " + std::to_string(lineNo) + ": bad id '" + s + "'");
    return v;
  };
  while (f.readLine(line)) {
    ++lineNo;
    const auto tok = detail::splitWhitespace(line);
    if (tok.empty() || tok[0][0] == '#') continue;
    if (inHeader) {  // HEADER { ... } may span lines; its fields are names and colours
      if (line.find('}') != std::string::npos) inHeader = false;
      continue;
    }
    const std::string& k = tok[0];
    if (inCoordinateSystem) {
      if (k == "END_ORIGINAL_COORDINATE_SYSTEM") {
        inCoordinateSystem = false;
      } else if (k == "ZPOSITIVE") {
        const std::string v = tok.size() > 1 ? tok[1] : "";
        if (v == "Depth" || v == "DEPTH" || v == "depth")
          fileZDown = 1;
        else if (v == "Elevation" || v == "ELEVATION" || v == "elevation")
          fileZDown = 0;
        else
          throw FormatError("TSurf " + path + " line " + std::to_string(lineNo) + ": ZPOSITIVE must be Elevation or Depth, got '" +
                            v + "'");
        if (w.points.size() > objectStart)
          throw FormatError("TSurf " + path + " line " + std::to_string(lineNo) + ": ZPOSITIVE after the vertices");
      }
      continue;
    }
    if (k == "GOCAD_ORIGINAL_COORDINATE_SYSTEM") {
      inCoordinateSystem = true;
    } else if (k == "END") {
      endObject();
    } else if (k == "HEADER" && line.find('}') == std::string::npos) {
      inHeader = true;
    } else if (k == "VRTX" || k == "PVRTX") {
      if (tok.size() < 5) throw FormatError("TSurf " + path + " line " + std::to_string(lineNo) + ": VRTX needs id x y z");
      const long long id = parseId(tok[1]);
      glm::dvec3 p;
      for (int c = 0; c < 3; ++c) p[c] = detail::parseOneNumber(tok[std::size_t(c + 2)], "line " + std::to_string(lineNo), path);
      if (!ids.emplace(id, std::uint32_t(w.points.size())).second)
        throw FormatError("TSurf " + path + " line " + std::to_string(lineNo) + ": vertex id " + tok[1] + " is used twice");
      w.points.push_back(p);
    } else if (k == "ATOM" || k == "PATOM") {  // a new id for an existing vertex
      if (tok.size() < 3) throw FormatError("TSurf " + path + " line " + std::to_string(lineNo) + ": ATOM needs id ref");
      const auto ref = ids.find(parseId(tok[2]));
      if (ref == ids.end())
        throw FormatError("TSurf " + path + " line " + std::to_string(lineNo) + ": ATOM refers to unknown vertex " + tok[2]);
      ids[parseId(tok[1])] = ref->second;
    } else if (k == "TRGL") {
      if (tok.size() < 4) throw FormatError("TSurf " + path + " line " + std::to_string(lineNo) + ": TRGL needs three ids");
      std::vector<std::int64_t> poly;
      for (int c = 1; c <= 3; ++c) {
        const auto it = ids.find(parseId(tok[std::size_t(c)]));
        if (it == ids.end())
          throw FormatError("TSurf " + path + " line " + std::to_string(lineNo) + ": TRGL refers to unknown vertex " +
                            tok[std::size_t(c)]);
        poly.push_back(it->second);
      }
      addPolygon(w, poly, path, face++);
    }
    // END closes one object; a following "GOCAD TSurf" starts another, read into the same mesh.
  }
  if (inCoordinateSystem)
    throw FormatError("TSurf " + path + ": GOCAD_ORIGINAL_COORDINATE_SYSTEM has no END_ORIGINAL_COORDINATE_SYSTEM");
  endObject();
  return w;
}

void writeTsurf(const std::string& path, const WorldMesh& w, const MeshFileOptions& options) {
  // The coordinate-system block tells GOCAD/Petrel which way z points, so a horizon in TWT
  // or depth (positive down) is not taken as an elevation and mirrored.
  std::string s = "GOCAD TSurf 1\nHEADER {\nname: surfwrap\n}\n";
  if (options.tsurfZPositive)
    s += "GOCAD_ORIGINAL_COORDINATE_SYSTEM\nNAME Default\nAXIS_NAME \"X\" \"Y\" \"Z\"\nZPOSITIVE " +
         std::string(options.worldZDown ? "Depth" : "Elevation") + "\nEND_ORIGINAL_COORDINATE_SYSTEM\n";
  s += "TFACE\n";
  s.reserve(w.points.size() * 48 + w.triangles.size() * 28);
  for (std::size_t i = 0; i < w.points.size(); ++i)
    s += "VRTX " + std::to_string(i + 1) + " " + formatDouble(w.points[i].x) + " " + formatDouble(w.points[i].y) + " " +
         formatDouble(w.points[i].z) + "\n";
  for (const auto& t : w.triangles)
    s += "TRGL " + std::to_string(t.x + 1) + " " + std::to_string(t.y + 1) + " " + std::to_string(t.z + 1) + "\n";
  s += "END\n";
  detail::writeFileBytes(path, {s});
}

const char* kMeshFormats = ".ply, .obj, .stl, .vtp, .ts";

}  // namespace

MeshFileOptions meshFileOptionsFor(const Volume& volume) {
  MeshFileOptions o;
  // Seismic sample axes (time or depth) grow downward; SEG-Y puts them along world +z.
  o.worldZDown = volume.isSeismic && volume.indexToWorld()[2].z > 0.0;
  return o;
}

namespace {
MeshFileOptions orientationUnknown() {
  MeshFileOptions o;
  o.tsurfZPositive = false;
  return o;
}
}  // namespace

void writeMesh(const std::string& path, const TriMesh& mesh, const glm::dmat4& indexToWorld) {
  writeMesh(path, mesh, indexToWorld, orientationUnknown());
}

TriMesh readMesh(const std::string& path, const glm::dmat4& indexToWorld) {
  return readMesh(path, indexToWorld, orientationUnknown());
}

void writeMesh(const std::string& path, const TriMesh& mesh, const glm::dmat4& indexToWorld,
               const MeshFileOptions& options) {
  mesh.validate();
  const std::string ext = fileExtension(path);
  const WorldMesh w = toWorld(mesh, indexToWorld);
  if (ext == ".ply") return writePly(path, w);
  if (ext == ".obj") return writeObj(path, w);
  if (ext == ".stl") return writeStl(path, w);
  if (ext == ".vtp") return writeVtp(path, w);
  if (ext == ".ts") return writeTsurf(path, w, options);
  throw UnsupportedError("unknown mesh format '" + (ext.empty() ? std::string("(no extension)") : ext) + "' of " + path +
                         "; supported: " + kMeshFormats);
}

TriMesh readMesh(const std::string& path, const glm::dmat4& indexToWorld, const MeshFileOptions& options) {
  const std::string ext = fileExtension(path);
  WorldMesh w;
  if (ext == ".ply") w = readPly(path);
  else if (ext == ".obj") w = readObj(path);
  else if (ext == ".stl") w = readStl(path);
  else if (ext == ".vtp") w = readVtp(path);
  else if (ext == ".ts") w = readTsurf(path, options);
  else
    throw UnsupportedError("unknown mesh format '" + (ext.empty() ? std::string("(no extension)") : ext) + "' of " + path +
                           "; supported: " + kMeshFormats);
  checkTriangles(w, path);
  return toIndex(w, indexToWorld, path);
}

}  // namespace surfwrap

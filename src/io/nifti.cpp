// NIfTI-1 and NIfTI-2 (.nii, .nii.gz) reader and writer.
// World = NIfTI world (RAS+): sform if sform_code > 0, else qform (quaternion, qfac =
// pixdim[0]), else pixdim scaling. The header is kept (host byte order) in
// Volume::nativeHeader so label maps written for this image reuse it byte for byte.
#include <cmath>
#include <cstring>
#include <zlib.h>

#include "formats.h"
#include "io_util.h"
#include "mapped_file.h"

namespace surfwrap::detail {
namespace {

constexpr std::size_t kHeader1 = 348, kHeader2 = 540;

struct SwapField {
  std::size_t offset, size, count;
};
// Every numeric field of the two header layouts, for byte swapping the raw header.
constexpr SwapField kSwap1[] = {{0, 4, 1},   {32, 4, 1},  {36, 2, 1},   {40, 2, 8},  {56, 4, 3},
                                {68, 2, 4},  {76, 4, 8},  {108, 4, 3},  {120, 2, 1}, {124, 4, 4},
                                {140, 4, 2}, {252, 2, 2}, {256, 4, 18}};
constexpr SwapField kSwap2[] = {{0, 4, 1},   {12, 2, 2},  {16, 8, 8},   {80, 8, 3},  {104, 8, 8}, {168, 8, 1},
                                {176, 8, 6}, {224, 8, 2}, {344, 4, 2},  {352, 8, 18}, {496, 4, 3}};

template <class T> T get(const std::vector<std::uint8_t>& h, std::size_t off) {
  T v;
  std::memcpy(&v, h.data() + off, sizeof(T));
  return v;
}
template <class T> void put(std::vector<std::uint8_t>& h, std::size_t off, T v) { std::memcpy(h.data() + off, &v, sizeof(T)); }

/// The fields we use, in one form for both versions.
struct Header {
  int version = 1;
  std::int64_t dim[8]{};
  int datatype = 0;
  double pixdim[8]{};
  double voxOffset = 0;
  double sclSlope = 0, sclInter = 0;
  int qformCode = 0, sformCode = 0;
  double quat[3]{}, qoffset[3]{};
  double srow[3][4]{};
  std::string magic;
};

Header decode(const std::vector<std::uint8_t>& h, int version) {
  Header r;
  r.version = version;
  if (version == 1) {
    for (int i = 0; i < 8; ++i) r.dim[i] = get<std::int16_t>(h, 40 + 2 * i);
    r.datatype = get<std::int16_t>(h, 70);
    for (int i = 0; i < 8; ++i) r.pixdim[i] = get<float>(h, 76 + 4 * i);
    r.voxOffset = get<float>(h, 108);
    r.sclSlope = get<float>(h, 112);
    r.sclInter = get<float>(h, 116);
    r.qformCode = get<std::int16_t>(h, 252);
    r.sformCode = get<std::int16_t>(h, 254);
    for (int i = 0; i < 3; ++i) r.quat[i] = get<float>(h, 256 + 4 * i);
    for (int i = 0; i < 3; ++i) r.qoffset[i] = get<float>(h, 268 + 4 * i);
    for (int row = 0; row < 3; ++row)
      for (int c = 0; c < 4; ++c) r.srow[row][c] = get<float>(h, 280 + 16 * row + 4 * c);
    r.magic.assign(reinterpret_cast<const char*>(h.data() + 344), 3);
  } else {
    r.datatype = get<std::int16_t>(h, 12);
    for (int i = 0; i < 8; ++i) r.dim[i] = get<std::int64_t>(h, 16 + 8 * i);
    for (int i = 0; i < 8; ++i) r.pixdim[i] = get<double>(h, 104 + 8 * i);
    r.voxOffset = double(get<std::int64_t>(h, 168));
    r.sclSlope = get<double>(h, 176);
    r.sclInter = get<double>(h, 184);
    r.qformCode = get<std::int32_t>(h, 344);
    r.sformCode = get<std::int32_t>(h, 348);
    for (int i = 0; i < 3; ++i) r.quat[i] = get<double>(h, 352 + 8 * i);
    for (int i = 0; i < 3; ++i) r.qoffset[i] = get<double>(h, 376 + 8 * i);
    for (int row = 0; row < 3; ++row)
      for (int c = 0; c < 4; ++c) r.srow[row][c] = get<double>(h, 400 + 32 * row + 8 * c);
    r.magic.assign(reinterpret_cast<const char*>(h.data() + 4), 3);
  }
  return r;
}

struct TypeInfo {
  SampleType sample;
  const char* name;
};

bool niftiType(int datatype, TypeInfo& out) {
  switch (datatype) {
    case 2: out = {SampleType::UInt8, "uint8"}; return true;
    case 4: out = {SampleType::Int16, "int16"}; return true;
    case 8: out = {SampleType::Int32, "int32"}; return true;
    case 16: out = {SampleType::Float32, "float32"}; return true;
    case 64: out = {SampleType::Float64, "float64"}; return true;
    case 256: out = {SampleType::Int8, "int8"}; return true;
    case 512: out = {SampleType::UInt16, "uint16"}; return true;
    case 768: out = {SampleType::UInt32, "uint32"}; return true;
    case 1024: out = {SampleType::Int64, "int64"}; return true;
    case 1280: out = {SampleType::UInt64, "uint64"}; return true;
    default: return false;
  }
}

const char* unsupportedTypeName(int datatype) {
  switch (datatype) {
    case 1: return "binary";
    case 32: return "complex64";
    case 128: return "rgb24";
    case 1536: return "float128";
    case 1792: return "complex128";
    case 2048: return "complex256";
    case 2304: return "rgba32";
    default: return "unknown";
  }
}

int niftiDatatype(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8: return 2;
    case VoxelType::Int8: return 256;
    case VoxelType::Int16: return 4;
    case VoxelType::UInt16: return 512;
    case VoxelType::Float32: return 16;
  }
  return 16;
}

/// nifti_quatern_to_mat44: quaternion (b,c,d), offsets, pixdim and qfac to index-to-world.
glm::dmat4 quaternToMatrix(const Header& h) {
  double b = h.quat[0], c = h.quat[1], d = h.quat[2];
  double a = 1.0 - (b * b + c * c + d * d);
  if (a < 1e-7) {  // 180 degree rotation: renormalise (b,c,d), a = 0
    const double s = 1.0 / std::sqrt(b * b + c * c + d * d);
    b *= s, c *= s, d *= s;
    a = 0.0;
  } else {
    a = std::sqrt(a);
  }
  const double dx = h.pixdim[1] > 0 ? h.pixdim[1] : 1.0;
  const double dy = h.pixdim[2] > 0 ? h.pixdim[2] : 1.0;
  double dz = h.pixdim[3] > 0 ? h.pixdim[3] : 1.0;
  const double qfac = h.pixdim[0] < 0 ? -1.0 : 1.0;
  dz *= qfac;
  glm::dmat4 m(1.0);
  // glm is column-major: m[col][row].
  m[0][0] = (a * a + b * b - c * c - d * d) * dx;
  m[1][0] = 2 * (b * c - a * d) * dy;
  m[2][0] = 2 * (b * d + a * c) * dz;
  m[0][1] = 2 * (b * c + a * d) * dx;
  m[1][1] = (a * a + c * c - b * b - d * d) * dy;
  m[2][1] = 2 * (c * d - a * b) * dz;
  m[0][2] = 2 * (b * d - a * c) * dx;
  m[1][2] = 2 * (c * d + a * b) * dy;
  m[2][2] = (a * a + d * d - c * c - b * b) * dz;
  m[3][0] = h.qoffset[0];
  m[3][1] = h.qoffset[1];
  m[3][2] = h.qoffset[2];
  return m;
}

/// The inverse of quaternToMatrix for a rotation-and-scale matrix; false if the axes are
/// not orthogonal (a sheared sform has no qform).
bool matrixToQuatern(const glm::dmat4& m, double quat[3], double& qfac, glm::dvec3& spacing) {
  glm::dvec3 col[3];
  for (int c = 0; c < 3; ++c) {
    col[c] = glm::dvec3(m[c]);
    spacing[c] = glm::length(col[c]);
    if (spacing[c] <= 0) return false;
    col[c] /= spacing[c];
  }
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b)
      if (std::abs(glm::dot(col[a], col[b])) > 1e-5) return false;
  qfac = glm::dot(glm::cross(col[0], col[1]), col[2]) < 0 ? -1.0 : 1.0;
  col[2] *= qfac;
  // Rotation matrix R[row][col] to quaternion (Shepperd's method, as nifti1_io does).
  const double r11 = col[0].x, r21 = col[0].y, r31 = col[0].z;
  const double r12 = col[1].x, r22 = col[1].y, r32 = col[1].z;
  const double r13 = col[2].x, r23 = col[2].y, r33 = col[2].z;
  double a = r11 + r22 + r33 + 1.0, b, c, d;
  if (a > 0.5) {
    a = 0.5 * std::sqrt(a);
    b = 0.25 * (r32 - r23) / a;
    c = 0.25 * (r13 - r31) / a;
    d = 0.25 * (r21 - r12) / a;
  } else {
    const double xd = 1.0 + r11 - (r22 + r33), yd = 1.0 + r22 - (r11 + r33), zd = 1.0 + r33 - (r11 + r22);
    if (xd > 1.0) {
      b = 0.5 * std::sqrt(xd);
      c = 0.25 * (r12 + r21) / b;
      d = 0.25 * (r13 + r31) / b;
      a = 0.25 * (r32 - r23) / b;
    } else if (yd > 1.0) {
      c = 0.5 * std::sqrt(yd);
      b = 0.25 * (r12 + r21) / c;
      d = 0.25 * (r23 + r32) / c;
      a = 0.25 * (r13 - r31) / c;
    } else {
      d = 0.5 * std::sqrt(zd);
      b = 0.25 * (r13 + r31) / d;
      c = 0.25 * (r23 + r32) / d;
      a = 0.25 * (r21 - r12) / d;
    }
    if (a < 0.0) b = -b, c = -c, d = -d;
  }
  quat[0] = b, quat[1] = c, quat[2] = d;
  return true;
}

bool endsWithGz(const std::string& path) { return fileExtension(path) == ".nii.gz"; }

/// Reads the header (either version), swapping it to host order. Refuses non-NIfTI data.
template <class Source>
std::vector<std::uint8_t> readHeader(Source& src, const std::string& path, int& version, bool& swapped) {
  std::vector<std::uint8_t> h(kHeader1);
  src.readExact(h.data(), 4, "NIfTI header");
  std::int32_t size = get<std::int32_t>(h, 0);
  std::int32_t sizeSwapped = size;
  swapBytes(&sizeSwapped, 1, 4);
  swapped = false;
  if (size == 348 || sizeSwapped == 348) {
    version = 1;
    swapped = size != 348;
  } else if (size == 540 || sizeSwapped == 540) {
    version = 2;
    swapped = size != 540;
    h.resize(kHeader2);
  } else {
    throw FormatError("not a NIfTI file: " + path + " (header size field is " + std::to_string(size) +
                      ", expected 348 or 540)");
  }
  src.readExact(h.data() + 4, h.size() - 4, "NIfTI header");
  if (swapped) {
    if (version == 1)
      for (const auto& f : kSwap1) swapBytes(h.data() + f.offset, f.count, f.size);
    else
      for (const auto& f : kSwap2) swapBytes(h.data() + f.offset, f.count, f.size);
  }
  return h;
}

}  // namespace

Volume readNifti(const std::string& path, Progress* progress) {
  const bool gz = endsWithGz(path);
  std::unique_ptr<InputFile> raw;
  std::unique_ptr<GzInputFile> gzf;
  if (gz) gzf = std::make_unique<GzInputFile>(path);
  else raw = std::make_unique<InputFile>(path);

  int version = 1;
  bool swapped = false;
  std::vector<std::uint8_t> hdr = gz ? readHeader(*gzf, path, version, swapped) : readHeader(*raw, path, version, swapped);
  const Header h = decode(hdr, version);

  if (h.magic == "ni1" || h.magic == "ni2")
    throw UnsupportedError(path + " is the header of a .hdr/.img pair; only single-file .nii/.nii.gz is supported");
  if (h.magic != (version == 1 ? "n+1" : "n+2"))
    throw FormatError("not a NIfTI file: " + path + " (bad magic string)");

  const std::int64_t ndim = h.dim[0];
  if (ndim < 1 || ndim > 7)
    throw FormatError("invalid NIfTI header in " + path + ": dim[0] = " + std::to_string(ndim) + " (must be 1..7)");
  std::int64_t d[8];
  for (int i = 1; i <= 7; ++i) d[i] = i <= ndim ? h.dim[i] : 1;
  const Dims dims = checkedDims(d[1], d[2], d[3], path);
  std::int64_t extraVolumes = 1;
  for (int i = 4; i <= ndim; ++i) {
    if (d[i] <= 0)
      throw FormatError("invalid dimensions in " + path + ": dim[" + std::to_string(i) + "] = " + std::to_string(d[i]));
    extraVolumes = extraVolumes > (std::int64_t(1) << 40) / d[i] ? (std::int64_t(1) << 40) : extraVolumes * d[i];
  }

  TypeInfo type{};
  if (!niftiType(h.datatype, type))
    throw UnsupportedError("NIfTI datatype " + std::to_string(h.datatype) + " (" + unsupportedTypeName(h.datatype) +
                           ") in " + path + " is not supported; use a scalar integer or float image");

  if (!std::isfinite(h.voxOffset) || h.voxOffset < double(hdr.size()) || h.voxOffset > 4e18)
    throw FormatError("invalid NIfTI header in " + path + ": vox_offset " + formatDouble(h.voxOffset) +
                      " lies inside the header");
  const auto voxOffset = std::uint64_t(h.voxOffset);
  const std::uint64_t claimed = std::uint64_t(dims.count()) * sampleSize(type.sample);

  // Everything below allocates: validate the claim against what the file can hold first.
  if (gz) {
    checkCompressedClaim(claimed, gzf->compressedSize(), path);
  } else {
    checkRawClaim(claimed, raw->size() > voxOffset ? raw->size() - voxOffset : 0, path);
  }

  SampleLayout layout;
  layout.type = type.sample;
  layout.dims = dims;
  layout.swapBytes = swapped;
  if (std::isfinite(h.sclSlope) && h.sclSlope != 0.0 && std::isfinite(h.sclInter)) {
    layout.slope = h.sclSlope;
    layout.inter = h.sclInter;
  }

  std::string note;
  Volume v;
  if (gz) {
    gzf->skip(voxOffset - hdr.size(), "NIfTI extensions");
    v = readSamples(layout, [&](void* dst, std::size_t n) { gzf->readExact(dst, n, "voxels"); }, note, path, progress);
  } else {
    // Big native-order voxels are used in place from a private mapping: no copy, pages
    // load on demand (issue 8 item 4, mapped_file.h); anything else is copied as before.
    v = tryMapSamples(path, voxOffset, layout);
    if (v.empty()) {
      raw->seek(voxOffset);
      v = readSamples(layout, [&](void* dst, std::size_t n) { raw->readExact(dst, n, "voxels"); }, note, path, progress);
    }
  }

  glm::dmat4 m(1.0);
  if (h.sformCode > 0) {
    for (int row = 0; row < 3; ++row)
      for (int c = 0; c < 4; ++c) m[c][row] = h.srow[row][c];
  } else if (h.qformCode > 0) {
    m = quaternToMatrix(h);
  } else {
    for (int c = 0; c < 3; ++c) m[c][c] = h.pixdim[c + 1] > 0 ? h.pixdim[c + 1] : 1.0;
  }
  for (int c = 0; c < 4; ++c)
    for (int row = 0; row < 3; ++row)
      if (!std::isfinite(m[c][row])) throw FormatError("invalid NIfTI header in " + path + ": non-finite affine");
  if (std::abs(glm::determinant(glm::dmat3(m))) < 1e-12)
    throw FormatError("invalid NIfTI header in " + path + ": the index-to-world matrix is singular");
  v.setIndexToWorld(m);

  v.format = version == 1 ? "NIfTI-1" : "NIfTI-2";
  std::string extra;
  if (!note.empty()) extra = note;
  if (extraVolumes > 1) extra += (extra.empty() ? "" : "; ") + std::string("first of ") + std::to_string(extraVolumes) + " volumes";
  if (!extra.empty()) v.format += " (" + extra + ")";
  v.sourcePath = path;
  v.nativeHeaderFormat = version == 1 ? "NIfTI-1" : "NIfTI-2";
  v.nativeHeader = std::make_shared<const std::vector<std::uint8_t>>(std::move(hdr));
  return v;
}

namespace {

/// A new header for `volume` (no reference): sform and, when the axes are orthogonal,
/// qform both "aligned" (code 2), from the volume's index-to-world.
std::vector<std::uint8_t> freshHeader(const Volume& volume, int version) {
  std::vector<std::uint8_t> h(version == 1 ? kHeader1 : kHeader2, 0);
  const glm::dmat4& m = volume.indexToWorld();
  double quat[3]{}, qfac = 1.0;
  glm::dvec3 sp = volume.spacing();
  const bool hasQform = matrixToQuatern(m, quat, qfac, sp);
  const std::int64_t dim[8] = {3, volume.nx(), volume.ny(), volume.nz(), 1, 1, 1, 1};
  const double pixdim[8] = {qfac, sp.x, sp.y, sp.z, 1, 1, 1, 1};
  const int units = volume.isSeismic ? 0 : 2;  // mm for medical, unknown for seismic
  if (version == 1) {
    put<std::int32_t>(h, 0, 348);
    for (int i = 0; i < 8; ++i) put<std::int16_t>(h, 40 + 2 * i, std::int16_t(dim[i]));
    for (int i = 0; i < 8; ++i) put<float>(h, 76 + 4 * i, float(pixdim[i]));
    h[123] = std::uint8_t(units);
    put<std::int16_t>(h, 252, std::int16_t(hasQform ? 2 : 0));
    put<std::int16_t>(h, 254, 2);
    for (int i = 0; i < 3; ++i) put<float>(h, 256 + 4 * i, float(quat[i]));
    for (int i = 0; i < 3; ++i) put<float>(h, 268 + 4 * i, float(m[3][i]));
    for (int row = 0; row < 3; ++row)
      for (int c = 0; c < 4; ++c) put<float>(h, 280 + 16 * row + 4 * c, float(m[c][row]));
    std::memcpy(h.data() + 344, "n+1\0", 4);
  } else {
    put<std::int32_t>(h, 0, 540);
    std::memcpy(h.data() + 4, "n+2\0\r\n\032\n", 8);
    for (int i = 0; i < 8; ++i) put<std::int64_t>(h, 16 + 8 * i, dim[i]);
    for (int i = 0; i < 8; ++i) put<double>(h, 104 + 8 * i, pixdim[i]);
    put<std::int32_t>(h, 344, hasQform ? 2 : 0);
    put<std::int32_t>(h, 348, 2);
    for (int i = 0; i < 3; ++i) put<double>(h, 352 + 8 * i, quat[i]);
    for (int i = 0; i < 3; ++i) put<double>(h, 376 + 8 * i, m[3][i]);
    for (int row = 0; row < 3; ++row)
      for (int c = 0; c < 4; ++c) put<double>(h, 400 + 32 * row + 8 * c, m[c][row]);
    put<std::int32_t>(h, 500, units);
  }
  return h;
}

/// The reference's header when it describes this grid, else null.
const Volume* headerSource(const Volume& volume, const Volume* reference) {
  for (const Volume* v : {reference, &volume}) {
    if (!v || !v->nativeHeader || v->nativeHeaderFormat.rfind("NIfTI", 0) != 0) continue;
    if (v->dims() == volume.dims()) return v;
    if (v == reference)
      throw ValueError("cannot reuse the header of " + (reference->sourcePath.empty() ? "the reference" : reference->sourcePath) +
                       ": its grid is " + std::to_string(reference->nx()) + " x " + std::to_string(reference->ny()) + " x " +
                       std::to_string(reference->nz()) + ", the volume's " + std::to_string(volume.nx()) + " x " +
                       std::to_string(volume.ny()) + " x " + std::to_string(volume.nz()));
  }
  return nullptr;
}

}  // namespace

void writeNifti(const std::string& path, const Volume& volume, const Volume* reference) {
  if (volume.empty()) throw ValueError("cannot write an empty volume to " + path);
  if (!hostIsLittleEndian()) throw UnsupportedError("writing NIfTI on a big-endian host is not supported");
  std::vector<std::uint8_t> h;
  int version = 1;
  if (const Volume* src = headerSource(volume, reference)) {
    // Reuse: same sform/qform codes and values, pixdim, xyzt_units; only the data
    // description changes, so the labels overlay the source exactly.
    h = *src->nativeHeader;
    version = src->nativeHeaderFormat == "NIfTI-2" ? 2 : 1;
  } else {
    const glm::dmat4& m = volume.indexToWorld();
    bool needsDouble = volume.nx() > 32767 || volume.ny() > 32767 || volume.nz() > 32767;
    for (int c = 0; c < 4; ++c)
      for (int row = 0; row < 3; ++row)
        needsDouble |= std::abs(m[c][row]) >= 1e5;  // float32 srow would lose centimetres
    version = needsDouble ? 2 : 1;
    h = freshHeader(volume, version);
  }
  const int datatype = niftiDatatype(volume.type());
  const int bitpix = int(voxelSize(volume.type()) * 8);
  std::size_t voxOffset;
  if (version == 1) {
    put<std::int16_t>(h, 40, 3);
    for (int i = 4; i < 8; ++i) put<std::int16_t>(h, 40 + 2 * i, 1);
    put<std::int16_t>(h, 70, std::int16_t(datatype));
    put<std::int16_t>(h, 72, std::int16_t(bitpix));
    put<float>(h, 108, 352.0f);
    put<float>(h, 112, 1.0f);  // scl_slope: stored values are the values
    put<float>(h, 116, 0.0f);
    put<float>(h, 124, 0.0f);  // cal_max/cal_min: let viewers compute the display range
    put<float>(h, 128, 0.0f);
    put<std::int32_t>(h, 140, 0);
    put<std::int32_t>(h, 144, 0);
    std::memcpy(h.data() + 344, "n+1\0", 4);
    voxOffset = 352;
  } else {
    put<std::int16_t>(h, 12, std::int16_t(datatype));
    put<std::int16_t>(h, 14, std::int16_t(bitpix));
    put<std::int64_t>(h, 16, 3);
    for (int i = 4; i < 8; ++i) put<std::int64_t>(h, 16 + 8 * i, 1);
    put<std::int64_t>(h, 168, 544);
    put<double>(h, 176, 1.0);
    put<double>(h, 184, 0.0);
    put<double>(h, 192, 0.0);
    put<double>(h, 200, 0.0);
    voxOffset = 544;
  }
  h.resize(voxOffset, 0);  // 4 zero bytes: "no extensions"

  const auto* data = reinterpret_cast<const char*>(volume.bytes());
  if (!endsWithGz(path)) {
    writeFileBytes(path, {std::string_view(reinterpret_cast<const char*>(h.data()), h.size()),
                          std::string_view(data, volume.byteCount())});
    return;
  }
  errno = 0;
  gzFile g = gzopen(path.c_str(), "wb6");
  if (!g) throwIoError("cannot write", path);
  bool ok = gzwrite(g, h.data(), unsigned(h.size())) == int(h.size());
  for (std::size_t done = 0; ok && done < volume.byteCount();) {
    const unsigned chunk = unsigned(std::min<std::size_t>(volume.byteCount() - done, 1u << 30));
    ok = gzwrite(g, data + done, chunk) == int(chunk);
    done += chunk;
  }
  const int saved = errno;
  if (gzclose(g) != Z_OK) ok = false;
  if (!ok) {
    std::remove(path.c_str());
    errno = saved;
    throwIoError("cannot write", path);
  }
}

}  // namespace surfwrap::detail

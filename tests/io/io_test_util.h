#pragma once
// Helpers for the I/O tests: a per-test temporary folder, raw file access, and a tiny
// NIfTI-1 header builder for hand-made (also deliberately broken) files.
#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "surfwrap/core/volume.h"

namespace iotest {

namespace fs = std::filesystem;

/// A fresh folder per test, removed afterwards.
class TempDir {
public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("surfwrap-io-" + std::to_string(::getpid()) + "-" + info->test_suite_name() + "-" + info->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

private:
  fs::path path_;
};

/// Anonymous (heap) resident memory of this process, from /proc/self/status: what a
/// memory-mapped volume must not grow (file-backed pages do not count).
inline std::uint64_t rssAnonBytes() {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == "RssAnon:") {
      std::uint64_t kb = 0;
      in >> kb;
      return kb * 1024;
    }
    std::string rest;
    std::getline(in, rest);
  }
  return 0;
}

inline std::vector<std::uint8_t> readBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
inline void writeBytes(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}
inline void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}
/// Decompresses a whole .gz file (test side, independent of the reader under test).
inline std::vector<std::uint8_t> gunzip(const std::string& path) {
  std::vector<std::uint8_t> out;
  gzFile g = gzopen(path.c_str(), "rb");
  if (!g) return out;
  std::uint8_t buf[65536];
  int n;
  while ((n = gzread(g, buf, sizeof buf)) > 0) out.insert(out.end(), buf, buf + n);
  gzclose(g);
  return out;
}
inline void gzipBytes(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  gzFile g = gzopen(path.c_str(), "wb");
  gzwrite(g, bytes.data(), unsigned(bytes.size()));
  gzclose(g);
}

template <class T> void put(std::vector<std::uint8_t>& h, std::size_t off, T v) { std::memcpy(h.data() + off, &v, sizeof v); }
template <class T> T get(const std::vector<std::uint8_t>& h, std::size_t off) {
  T v;
  std::memcpy(&v, h.data() + off, sizeof v);
  return v;
}

/// A NIfTI-1 single-file header (352 bytes incl. the empty extension flag), sform identity.
inline std::vector<std::uint8_t> nifti1Header(std::int16_t nx, std::int16_t ny, std::int16_t nz, std::int16_t datatype,
                                              std::int16_t bitpix) {
  std::vector<std::uint8_t> h(352, 0);
  put<std::int32_t>(h, 0, 348);
  const std::int16_t dim[8] = {3, nx, ny, nz, 1, 1, 1, 1};
  for (int i = 0; i < 8; ++i) put<std::int16_t>(h, 40 + 2 * i, dim[i]);
  put<std::int16_t>(h, 70, datatype);
  put<std::int16_t>(h, 72, bitpix);
  for (int i = 0; i < 8; ++i) put<float>(h, 76 + 4 * i, 1.0f);
  put<float>(h, 108, 352.0f);
  put<std::int16_t>(h, 254, 1);  // sform_code
  put<float>(h, 280, 1.0f);
  put<float>(h, 296 + 4, 1.0f);
  put<float>(h, 312 + 8, 1.0f);
  std::memcpy(h.data() + 344, "n+1\0", 4);
  return h;
}

/// Index-to-world with rotation, shear-free anisotropic spacing and an offset: nothing
/// diagonal, so swapped axes or transposed matrices show up.
inline glm::dmat4 obliqueAffine() {
  glm::dmat4 m(1.0);
  const double c = std::cos(0.3), s = std::sin(0.3);
  m[0] = glm::dvec4(0.9 * c, 0.9 * s, 0.0, 0.0);
  m[1] = glm::dvec4(-1.1 * s * std::cos(0.2), 1.1 * c * std::cos(0.2), 1.1 * std::sin(0.2), 0.0);
  const glm::dvec3 z = glm::normalize(glm::cross(glm::dvec3(m[0]), glm::dvec3(m[1]))) * 2.5;
  m[2] = glm::dvec4(z, 0.0);
  m[3] = glm::dvec4(-12.5, 40.25, 7.75, 1.0);
  return m;
}

/// A small volume of `type` with deterministic pseudo-random values over the type's range.
inline surfwrap::Volume randomVolume(surfwrap::VoxelType type, surfwrap::Dims dims, unsigned seed = 7) {
  surfwrap::Volume v(dims, type);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double lo = 0, hi = 255;
  switch (type) {
    case surfwrap::VoxelType::UInt8: lo = 0, hi = 255; break;
    case surfwrap::VoxelType::Int8: lo = -128, hi = 127; break;
    case surfwrap::VoxelType::Int16: lo = -32768, hi = 32767; break;
    case surfwrap::VoxelType::UInt16: lo = 0, hi = 65535; break;
    case surfwrap::VoxelType::Float32: lo = -1e4, hi = 1e4; break;
  }
  for (std::int64_t i = 0; i < v.voxelCount(); ++i) v.setValue(i, lo + (hi - lo) * u(rng));
  return v;
}

inline const std::vector<surfwrap::VoxelType>& allVoxelTypes() {
  static const std::vector<surfwrap::VoxelType> t{surfwrap::VoxelType::UInt8, surfwrap::VoxelType::Int8,
                                                  surfwrap::VoxelType::Int16, surfwrap::VoxelType::UInt16,
                                                  surfwrap::VoxelType::Float32};
  return t;
}

inline void expectSameVoxels(const surfwrap::Volume& a, const surfwrap::Volume& b) {
  ASSERT_EQ(a.dims(), b.dims());
  ASSERT_EQ(a.type(), b.type());
  ASSERT_EQ(0, std::memcmp(a.bytes(), b.bytes(), a.byteCount())) << "voxel bytes differ";
}

inline void expectNearMatrix(const glm::dmat4& a, const glm::dmat4& b, double tol) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) EXPECT_NEAR(a[c][r], b[c][r], tol) << "column " << c << " row " << r;
}

/// Runs f, expects exception E, returns its message.
template <class E, class F> std::string errorOf(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no exception thrown";
  return {};
}

}  // namespace iotest

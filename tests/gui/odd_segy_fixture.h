#pragma once
// A SEG-Y the default header bytes cannot read, for the reading-options tests (Open SEG-Y
// with Options, Open Recent, projects): its inline numbers sit at trace byte 9 and its
// crossline numbers at byte 21, while 189/193 stay zero.
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>

namespace guitest {

inline void putBigEndian16(std::string& b, std::size_t at, int v) {
  b[at] = char((v >> 8) & 0xff);
  b[at + 1] = char(v & 0xff);
}
inline void putBigEndian32(std::string& b, std::size_t at, std::int32_t v) {
  for (int i = 0; i < 4; ++i) b[at + std::size_t(i)] = char((std::uint32_t(v) >> (24 - 8 * i)) & 0xff);
}

/// A big-endian IEEE-float (format 5) SEG-Y of nil x nxl traces, ns samples at 4 ms:
/// inlines 100.., crosslines 500.., sample k of trace (il, xl) = il * 100 + xl + k.
inline void writeOddByteSegy(const std::string& path, int nil, int nxl, int ns) {
  std::string file(3600, '\0');
  std::memset(file.data(), ' ', 3200);
  putBigEndian16(file, 3216, 4000);  // sample interval, microseconds (bytes 3217-3218)
  putBigEndian16(file, 3220, ns);    // samples per trace (3221-3222)
  putBigEndian16(file, 3224, 5);     // IEEE float (3225-3226)
  for (int il = 0; il < nil; ++il)
    for (int xl = 0; xl < nxl; ++xl) {
      std::string t(240 + 4 * std::size_t(ns), '\0');
      putBigEndian32(t, 8, 100 + il);   // byte 9
      putBigEndian32(t, 20, 500 + xl);  // byte 21
      putBigEndian16(t, 114, ns);       // bytes 115-116
      putBigEndian16(t, 116, 4000);     // bytes 117-118
      for (int k = 0; k < ns; ++k) {
        const float v = float(il * 100 + xl + k);
        std::uint32_t u;
        std::memcpy(&u, &v, 4);
        putBigEndian32(t, 240 + 4 * std::size_t(k), std::int32_t(u));
      }
      file += t;
    }
  std::ofstream(path, std::ios::binary).write(file.data(), std::streamsize(file.size()));
}

}  // namespace guitest

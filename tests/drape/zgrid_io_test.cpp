// XYZ and ZMAP+ Z-grid files: round trips (holes included), survey vs world columns,
// mapping onto the target grid, and one clear FormatError per kind of bad file.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "file_text.h"
#include "surfwrap/core/error.h"
#include "surfwrap/core/volume.h"
#include "surfwrap/core/zgrid.h"
#include "surfwrap/io/zgrid_io.h"

namespace fs = std::filesystem;
using namespace surfwrap;

namespace {

fs::path tempDir() {
  static const fs::path dir = [] {
    fs::path d = fs::path(SURFWRAP_BINARY_DIR) / "tests-tmp" / "drape-zgrid-io";
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

std::string tmp(const std::string& name) { return (tempDir() / name).string(); }

void writeFile(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

using testfiles::readAll;

/// A small seismic-like grid: inline 100, 102, ...; crossline numbers DEcreasing; 4 ms samples.
Volume surveyGrid(glm::dmat4 indexToWorld = glm::dmat4(glm::dvec4(25, 0, 0, 0), glm::dvec4(0, -12.5, 0, 0),
                                                       glm::dvec4(0, 0, 4, 0), glm::dvec4(1000, 9000, 200, 1))) {
  Volume v(Dims{9, 6, 40}, VoxelType::UInt8);
  v.isSeismic = true;
  v.axes() = {AxisNumbering{100, 2, "Inline", ""}, AxisNumbering{700, -1, "Crossline", ""},
              AxisNumbering{200, 4, "Time", "ms"}};
  v.setIndexToWorld(indexToWorld);
  return v;
}

/// A dipping surface with a few holes, k in index units with sub-sample fractions.
ZGrid testSurface(const Volume& g) {
  ZGrid z = ZGrid::forVolume(g);
  for (std::int64_t j = 0; j < g.ny(); ++j)
    for (std::int64_t i = 0; i < g.nx(); ++i) z.set(i, j, float(10.0 + 0.37 * double(i) - 0.61 * double(j) + 0.125));
  z.clear(0, 0);
  z.clear(4, 3);
  z.clear(8, 5);
  z.clear(3, 0);
  return z;
}

void expectSameGrid(const ZGrid& a, const ZGrid& b, double tol) {
  ASSERT_TRUE(a.sameShape(b));
  for (std::int64_t j = 0; j < a.ny(); ++j)
    for (std::int64_t i = 0; i < a.nx(); ++i) {
      ASSERT_EQ(a.defined(i, j), b.defined(i, j)) << "column " << i << "," << j;
      if (a.defined(i, j)) {
        EXPECT_NEAR(a.at(i, j), b.at(i, j), tol) << "column " << i << "," << j;
      }
    }
}

template <class E, class F> std::string messageOf(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("WRONG EXCEPTION TYPE: ") + e.what();
  }
  return "NO EXCEPTION";
}

}  // namespace

TEST(ZGridXyz, SurveyRoundTripKeepsHoles) {
  const Volume g = surveyGrid();
  const ZGrid z = testSurface(g);
  const std::string path = tmp("survey.xyz");
  writeZGrid(path, z, g);
  const std::string text = readAll(path);
  EXPECT_EQ(text.rfind("# inline crossline z\n", 0), 0u) << text.substr(0, 80);
  // Survey numbers, not indices: column (1, 2) is inline 102, crossline 698, Z = 200 + 4 k ms.
  const double k12 = 10.0 + 0.37 - 1.22 + 0.125;
  char row[64];
  std::snprintf(row, sizeof row, "\n102 698 %.4f\n", 200.0 + 4.0 * k12);
  EXPECT_NE(text.find(row), std::string::npos) << row;
  EXPECT_NE(text.find("\n100 700 -999.25\n"), std::string::npos) << "hole written with the null marker";

  ZGridReadInfo info;
  const ZGrid back = readZGrid(path, g, &info);
  EXPECT_EQ(info.coordinates, ZGridCoordinates::Survey);
  EXPECT_EQ(info.records, std::size_t(g.nx() * g.ny()));
  EXPECT_EQ(info.undefined, 4u);
  EXPECT_EQ(info.offNode, 0u);
  expectSameGrid(z, back, 1e-4);
}

TEST(ZGridXyz, WorldRoundTripOnRotatedSurvey) {
  // A survey rotated 30 degrees in map view: world x, y both change along an inline.
  const double c = std::cos(0.5235987756), s = std::sin(0.5235987756);
  const Volume g = surveyGrid(glm::dmat4(glm::dvec4(25 * c, 25 * s, 0, 0), glm::dvec4(-12.5 * s, 12.5 * c, 0, 0),
                                         glm::dvec4(0, 0, 2, 0), glm::dvec4(431000.5, 6780000.25, 100, 1)));
  const ZGrid z = testSurface(g);
  const std::string path = tmp("world.xyz");
  ZGridWriteOptions o;
  o.coordinates = ZGridCoordinates::World;
  o.writeUndefined = false;
  writeZGrid(path, z, g, o);
  EXPECT_EQ(readAll(path).rfind("# x y z\n", 0), 0u);
  ZGridReadInfo info;
  const ZGrid back = readZGrid(path, g, &info);
  EXPECT_EQ(info.coordinates, ZGridCoordinates::World);
  EXPECT_EQ(info.records, z.definedCount());
  EXPECT_EQ(info.undefined, 0u);
  EXPECT_EQ(info.offNode, 0u);
  expectSameGrid(z, back, 1e-3);
}

TEST(ZGridXyz, RecognisesNullMarkersCommentsAndSparseFiles) {
  const Volume g = surveyGrid();
  const std::string path = tmp("markers.xyz");
  writeFile(path,
            "# il xl twt\r\n"
            "# exported by hand\n"
            "\n"
            "100 700 240.0   # inline comment\n"
            "102 700 -999.25\n"
            "104 700 1e30\n"
            "106\t700\t  nan\n"
            "108 700 -99999\n"
            "+110 700 2.44D+02\n"
            "999 999 300\n"
            "1.7e105 700 240\n"
            "102 700 1e-300\n");
  ZGridReadInfo info;
  const ZGrid z = readZGrid(path, g, &info);
  EXPECT_EQ(info.records, 9u);
  EXPECT_EQ(info.undefined, 4u);
  EXPECT_EQ(info.outside, 2u);  // far away is outside, never wrapped into an integer cast
  EXPECT_EQ(z.definedCount(), 3u);
  EXPECT_NEAR(z.at(0, 0), 10.0, 1e-6);  // (240 - 200) / 4
  EXPECT_NEAR(z.at(5, 0), 11.0, 1e-6);
}

TEST(ZGridXyz, PicksNeedNoColumnAlignment) {
  const Volume g = surveyGrid();
  const std::string path = tmp("picks.xyz");
  writeFile(path, "101 699.5 210\n");
  const auto pts = readXyzPoints(path, g);
  ASSERT_EQ(pts.size(), 1u);
  EXPECT_NEAR(pts[0].x, 0.5, 1e-12);
  EXPECT_NEAR(pts[0].y, 0.5, 1e-12);
  EXPECT_NEAR(pts[0].z, 2.5, 1e-12);
  ZGridReadInfo info;
  readZGrid(path, g, &info);
  EXPECT_EQ(info.offNode, 1u);
}

TEST(ZGridXyz, BadFilesGiveFormatErrorsWithLineNumbers) {
  const Volume g = surveyGrid();
  const std::string p = tmp("bad.xyz");
  writeFile(p, "# inline crossline z\n100 700 240\n102 700\n");
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find("bad.xyz:3: expected 3 columns"), std::string::npos);
  writeFile(p, "100 700 240\n102 abc 240\n");
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find("bad.xyz:2: 'abc' is not a number"), std::string::npos);
  writeFile(p, "100 700 240 5\n");
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find(":1: expected 3 columns"), std::string::npos);
  writeFile(p, "# only comments\n\n");
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find("no data rows"), std::string::npos);
  writeFile(p, std::string("100 700 2\0\x01\x02", 12));
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find("binary"), std::string::npos);
  // Numbers that miss the grid entirely: a numbering mismatch, said as such.
  writeFile(p, "1 1 240\n2 1 240\n");
  EXPECT_NE(messageOf<ValueError>([&] { readZGrid(p, g); }).find("falls on the target grid"), std::string::npos);
  EXPECT_NE(messageOf<IoError>([&] { readZGrid(tmp("missing.xyz"), g); }).find("cannot open"), std::string::npos);
  EXPECT_NE(messageOf<UnsupportedError>([&] { readZGrid(tmp("x.grd"), g); }).find("unknown Z-grid format"),
            std::string::npos);
}

TEST(ZGridZmap, WorldRoundTripWithNegativeStepAndHoles) {
  const Volume g = surveyGrid();  // world y decreases with j: rows must still run from ymax down
  const ZGrid z = testSurface(g);
  const std::string path = tmp("grid.zmap");
  writeZGrid(path, z, g);
  const std::string text = readAll(path);
  // Header: 5 values per line, width 15, 1E30 null, node-registered lattice of the column centres.
  EXPECT_NE(text.find("@SURFWRAP HEADER, GRID, 5\n15, 1.0E+30, , 4, 1\n6, 9, 1000, 1200, 8937.5, 9000\n"
                      "0.0, 0.0, 0.0\n@\n"),
            std::string::npos)
      << text.substr(0, 300);
  // First data column = x = xmin (i = 0), from ymax (j = 0) down: the first node is the hole (0,0).
  const auto data = text.find("@\n", text.find("0.0, 0.0, 0.0")) + 2;
  EXPECT_EQ(text.substr(data, 15), "  1.0000000E+30");
  // Fixed fields: every data line is a multiple of 15 characters with at most 5 values,
  // and each lattice column (6 rows) ends its line: 5 + 1 values.
  std::istringstream lines(text.substr(data));
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    ASSERT_EQ(line.size() % 15, 0u) << line;
    EXPECT_EQ(line.size() / 15, n % 2 == 0 ? 5u : 1u) << "line " << n;
    ++n;
  }
  EXPECT_EQ(n, 18);

  ZGridReadInfo info;
  const ZGrid back = readZGrid(path, g, &info);
  EXPECT_EQ(info.coordinates, ZGridCoordinates::World);
  EXPECT_EQ(info.records, 54u);
  EXPECT_EQ(info.undefined, 4u);
  expectSameGrid(z, back, 1e-4);
}

TEST(ZGridZmap, SwappedAxesAndRotatedSurveyRoundTrip) {
  // Inline along world y, crossline along world -x.
  const Volume swapped = surveyGrid(glm::dmat4(glm::dvec4(0, 25, 0, 0), glm::dvec4(-12.5, 0, 0, 0),
                                               glm::dvec4(0, 0, 4, 0), glm::dvec4(5000, 100, 200, 1)));
  const ZGrid z = testSurface(swapped);
  writeZGrid(tmp("swapped.zmap"), z, swapped);
  EXPECT_NE(readAll(tmp("swapped.zmap")).find("! COORDINATES: WORLD X Y"), std::string::npos);
  expectSameGrid(z, readZGrid(tmp("swapped.zmap"), swapped), 1e-4);

  // Rotated survey: no world lattice exists, so the lattice is inline/crossline numbers.
  const double c = std::cos(0.3), s = std::sin(0.3);
  const Volume rotated = surveyGrid(glm::dmat4(glm::dvec4(25 * c, 25 * s, 0, 0), glm::dvec4(-25 * s, 25 * c, 0, 0),
                                               glm::dvec4(0, 0, 4, 0), glm::dvec4(5000, 100, 200, 1)));
  writeZGrid(tmp("rotated.zmap"), z, rotated);
  EXPECT_NE(readAll(tmp("rotated.zmap")).find("! COORDINATES: INLINE CROSSLINE"), std::string::npos);
  ZGridReadInfo info;
  expectSameGrid(z, readZGrid(tmp("rotated.zmap"), rotated, &info), 1e-4);
  EXPECT_EQ(info.coordinates, ZGridCoordinates::Survey);
}

TEST(ZGridZmap, CoarserLatticeIsResampledBilinearly) {
  // A plane Z = 220 + 0.1 x - 0.2 y (ms) on a lattice of twice the column spacing, written
  // by hand as another package would (8 values per line, width 12, null -99999).
  const Volume g = surveyGrid();  // x = 1000 + 25 i, y = 9000 - 12.5 j
  std::ostringstream f;
  f << "! from another package\n@PLANE HEADER, GRID, 8\n12, -99999.0, , 3, 1\n5, 6, 975, 1225, 8925, 9025\n"
       "0.0, 0.0, 0.0\n@\n";
  for (int c = 0; c < 6; ++c) {
    for (int r = 0; r < 5; ++r) {
      const double x = 975 + 50 * c, y = 9025 - 25 * r;
      char buf[32];
      std::snprintf(buf, sizeof buf, "%12.3f", (c == 5 && r == 1) ? -99999.0 : 220 + 0.1 * x - 0.2 * y);
      f << buf;
    }
    f << "\n";
  }
  writeFile(tmp("plane.zmap"), f.str());
  const ZGrid z = readZGrid(tmp("plane.zmap"), g);
  for (std::int64_t j = 0; j < g.ny(); ++j)
    for (std::int64_t i = 0; i < g.nx(); ++i) {
      const double x = 1000 + 25.0 * double(i), y = 9000 - 12.5 * double(j);
      // Columns next to the null node (x = 1225, y = 9000) are holes; y = 8975 lies on a row.
      if (x > 1175 && y > 8975) {
        EXPECT_FALSE(z.defined(i, j));
        continue;
      }
      ASSERT_TRUE(z.defined(i, j)) << i << "," << j;
      EXPECT_NEAR(z.at(i, j), ((220 + 0.1 * x - 0.2 * y) - 200.0) / 4.0, 1e-4) << i << "," << j;
    }
}

TEST(ZGridZmap, BadFilesGiveFormatErrorsWithLineNumbers) {
  const Volume g = surveyGrid();
  const std::string p = tmp("bad.zmap");
  const std::string head = "! c\n@G HEADER, GRID, 5\n15, 1.0E+30, , 4, 1\n2, 2, 0, 1, 0, 1\n0.0, 0.0, 0.0\n@\n";
  const std::string row = "       240.0000       240.0000\n";
  writeFile(p, head + row + row);
  EXPECT_NO_THROW(readZmapZGrid(p, surveyGrid(glm::dmat4(1.0))));

  writeFile(p, "@G HEADER, FOO, 5\n");
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find("bad.zmap:1: expected the ZMAP+ header"),
            std::string::npos);
  writeFile(p, "! c\n@G HEADER, GRID, 5\n99, 1.0E+30, , 4, 1\n");
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find("bad.zmap:3: field width"), std::string::npos);
  writeFile(p, "@G HEADER, GRID, 5\n15, 1.0E+30, , 4, 1\n2, 2, 5, 1, 0, 1\n");
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find(":3: the lattice needs xmin < xmax"),
            std::string::npos);
  writeFile(p, "@G HEADER, GRID, 5\n15, 1.0E+30, , 4, 1\n");
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find("truncated ZMAP+ header"), std::string::npos);
  // Data line breaking the fixed width.
  writeFile(p, head + "       240.0000      240.0000\n" + row);
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find("bad.zmap:7: data line of 29 characters"),
            std::string::npos);
  writeFile(p, head + "       240.0000       abc.0000\n" + row);
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find(":7: field 2 'abc.0000' is not a number"),
            std::string::npos);
  writeFile(p, head + row);
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find("truncated: expected 4 values, got 2"),
            std::string::npos);
  writeFile(p, head + row + row + row);
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find(":9: more values"), std::string::npos);
  // A header claiming a huge lattice is refused before any allocation.
  writeFile(p, "@G HEADER, GRID, 5\n15, 1.0E+30, , 4, 1\n1000000, 1000000, 0, 1, 0, 1\n0.0, 0.0, 0.0\n@\n" + row);
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find("header claims 1000000 x 1000000 nodes"),
            std::string::npos);
}

TEST(ZGridWrite, RefusesMismatchedGridAndUnwritablePath) {
  const Volume g = surveyGrid();
  EXPECT_THROW(writeZGrid(tmp("w.xyz"), ZGrid(3, 3), g), ValueError);
  EXPECT_THROW(writeZGrid((tempDir() / "no-such-dir" / "w.xyz").string(), testSurface(g), g), IoError);
  EXPECT_THROW(writeZGrid((tempDir() / "no-such-dir" / "w.zmap").string(), testSurface(g), g), IoError);
}

TEST(ZGridXyz, PlainTextHeaderLinesNameTheColumns) {
  // Interpretation packages start their exports with a plain column header instead of `#`.
  const Volume g = surveyGrid();
  const std::string p = tmp("header.xyz");
  // Survey numbers: `Inline Crossline Time`, with a title line above it.
  writeFile(p, "Horizon Top_Reservoir exported 2026-12-13\nInline Crossline Time\n100 700 240\n102 699 244\n");
  ZGridReadInfo info;
  ZGrid z = readZGrid(p, g, &info);
  EXPECT_EQ(info.coordinates, ZGridCoordinates::Survey);
  EXPECT_EQ(info.records, 2u);
  EXPECT_NEAR(z.at(0, 0), 10.0, 1e-6);
  EXPECT_NEAR(z.at(1, 1), 11.0, 1e-6);

  // World coordinates: `X Y Z` means what `# x y z` means.
  const glm::dvec3 w0 = g.toWorld({2, 3, 10.5}), w1 = g.toWorld({5, 1, 12.0});
  std::ostringstream world;
  world.precision(12);
  world << "X Y Z\n" << w0.x << " " << w0.y << " " << w0.z << "\n" << w1.x << " " << w1.y << " " << w1.z << "\n";
  writeFile(p, world.str());
  z = readZGrid(p, g, &info);
  EXPECT_EQ(info.coordinates, ZGridCoordinates::World);
  EXPECT_NEAR(z.at(2, 3), 10.5, 1e-6);
  EXPECT_NEAR(z.at(5, 1), 12.0, 1e-6);

  // Comma-separated with quoted names and units: `"x[m]","y[m]","z[ms]"` and `x,y,z` rows.
  std::ostringstream csv;
  csv.precision(12);
  csv << "\"x[m]\",\"y[m]\",\"z[ms]\"\n" << w0.x << "," << w0.y << "," << w0.z << "\n";
  writeFile(p, csv.str());
  z = readZGrid(p, g, &info);
  EXPECT_EQ(info.coordinates, ZGridCoordinates::World);
  EXPECT_NEAR(z.at(2, 3), 10.5, 1e-6);
  writeFile(p, "il,xl,twt\n100,700,240\n");
  z = readZGrid(p, g, &info);
  EXPECT_EQ(info.coordinates, ZGridCoordinates::Survey);
  EXPECT_NEAR(z.at(0, 0), 10.0, 1e-6);

  // Only leading lines may be text: a word after the data is still an error with its line.
  writeFile(p, "X Y Z\n100 700 240\nX Y Z\n");
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find("header.xyz:3: 'X' is not a number"),
            std::string::npos);
  // A header and no data.
  writeFile(p, "Inline Crossline Time\n");
  EXPECT_NE(messageOf<FormatError>([&] { readZGrid(p, g); }).find("no data rows"), std::string::npos);
}

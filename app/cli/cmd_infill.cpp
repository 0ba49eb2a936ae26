// `surfwrap infill --points PICKS --axis inline|crossline --out ZGRID [--target VOLUME]`:
// Point Set Infill (thesis 3.5.3). Sparse picks drawn on every Nth inline (or crossline)
// become a full Z-grid at voxel spacing over the picks' extent, with a shape-preserving
// curve so steps between picked lines are never undercut (4.1.1.1). With --target the grid
// and survey numbering are the volume's; without it (the contract's form) the grid spans
// the picks' inline/crossline numbers at their natural step.
#include <algorithm>
#include <cmath>
#include <ostream>
#include <set>

#include "args.h"
#include "commands.h"
#include "read_options.h"
#include "surfwrap/io/volume_io.h"
#include "surfwrap/io/zgrid_io.h"
#include "surfwrap/painter/infill.h"

namespace surfwrap::cli {
namespace {

/// The natural step of survey numbers on one axis: 1 for whole numbers (SEG-Y headers hold
/// integers), else the largest step s = 1/q (q = 2..16) that every number is a multiple
/// of, so half-numbered lines give 0.5. Throws when there is none: irregular numbers, or
/// coordinates with decimals (UTM x/y without a header) that are no line numbers.
double naturalStep(const std::set<double>& values, const char* axisName) {
  auto fits = [&](double step) {
    for (double v : values) {
      const double r = v / step;
      // Absolute tolerance in steps: picks are written with a few decimals, and a relative
      // one would let 500012.37 pass as a whole number (UTM coordinates are no inlines).
      if (std::abs(r - std::round(r)) > 1e-6) return false;
    }
    return true;
  };
  for (int q = 1; q <= 16; ++q)
    if (fits(1.0 / q)) return 1.0 / q;
  throw ValueError(std::string("the picks' ") + axisName +
                   " numbers lie on no regular step; give --target VOLUME for the survey's numbering");
}

/// A grid with no voxels of interest (nz = 1) whose numbering spans the picks: index 0 at
/// the smallest inline/crossline number, Z kept in the file's unit (k = Z). It has no world
/// position, so world picks and --world need a target.
Volume gridFromPicks(const std::vector<glm::dvec3>& survey) {
  std::set<double> il, xl;
  for (const auto& p : survey) {
    il.insert(p.x);
    xl.insert(p.y);
  }
  const double si = naturalStep(il, "inline"), sj = naturalStep(xl, "crossline");
  const double ni = std::round((*il.rbegin() - *il.begin()) / si) + 1.0;
  const double nj = std::round((*xl.rbegin() - *xl.begin()) / sj) + 1.0;
  if (ni * nj > 4.0e8)
    throw ValueError("the picks span " + formatNumber(ni) + " x " + formatNumber(nj) +
                     " columns; that is no survey (check the numbers, or give --target VOLUME)");
  checkAllocation(std::uint64_t(ni * nj) * 5u, "the infill grid");
  Volume g(Dims{std::int64_t(ni), std::int64_t(nj), 1}, VoxelType::UInt8);
  g.axes()[0] = AxisNumbering{*il.begin(), si, "Inline", ""};
  g.axes()[1] = AxisNumbering{*xl.begin(), sj, "Crossline", ""};
  g.axes()[2] = AxisNumbering{0.0, 1.0, "Z", ""};
  return g;
}

}  // namespace

Flags infillFlags() {
  return {withReadFlags({"--points", "--axis", "--target", "--out", "--interpolant", "--null", "--step-warning"}),
          {"--no-fill-extent", "--world"}};
}

int cmdInfill(const Argv& argv, std::ostream& out, std::ostream& err) {
  const Args args(argv, infillFlags());
  if (!args.positionals().empty()) throw ValueError("infill takes no positional argument ('" + args.positionals()[0] + "')");
  const std::string picksPath = args.require("--points");
  const std::string outPath = args.require("--out");
  const std::string axis = args.require("--axis");
  const auto targetPath = args.get("--target");
  InfillOptions options;
  if (axis == "inline")
    options.axis = InfillAxis::Inline;
  else if (axis == "crossline")
    options.axis = InfillAxis::Crossline;
  else
    throw ValueError("--axis must be inline or crossline, got '" + axis + "'");
  if (auto kind = args.get("--interpolant")) options.interpolant = parseInterpolant(*kind);
  options.fillExtent = !args.has("--no-fill-extent");
  options.stepThreshold = args.getDouble("--step-warning", options.stepThreshold);
  if (!(options.stepThreshold >= 0.0)) throw ValueError("--step-warning must be >= 0 samples");
  if (args.has("--world") && !targetPath) throw ValueError("--world needs --target VOLUME (the survey's world position)");
  zgridFormatOf(outPath);  // an unknown output format fails before any work

  Volume grid;
  ZGridReadInfo readInfo;
  std::vector<glm::dvec3> picks;
  ZGridWriteOptions wo;
  if (targetPath) {
    grid = readVolume(*targetPath, readOptions(args));
    picks = readXyzPoints(picksPath, grid, &readInfo);
  } else {
    // Survey numbers read through a unit numbering are the numbers themselves.
    const Volume unit(Dims{1, 1, 1}, VoxelType::UInt8);
    picks = readXyzPoints(picksPath, unit, &readInfo);
    if (readInfo.coordinates == ZGridCoordinates::World)
      throw ValueError(picksPath + " holds world x y z picks; give --target VOLUME to map them onto its inline/crossline grid");
    if (picks.empty()) throw ValueError(picksPath + ": every pick carries the undefined marker");
    grid = gridFromPicks(picks);
    for (auto& p : picks) p = {grid.axes()[0].toIndex(p.x), grid.axes()[1].toIndex(p.y), p.z};
    wo.zmapWorld = false;  // the grid has no world position: a ZMAP+ lattice in survey numbers
  }
  InfillInfo info;
  const ZGrid z = infillPicks(picks, grid.nx(), grid.ny(), options, &info);
  if (args.has("--world")) wo.coordinates = ZGridCoordinates::World;
  if (auto nul = args.get("--null")) wo.xyzNull = parseDouble(*nul, "--null");
  writeZGrid(outPath, z, grid, wo);

  const auto& a = grid.axes()[options.axis == InfillAxis::Inline ? 0 : 1];
  out << "infill: " << info.picks << " picks on " << info.lines << " " << axis << "s (" << a.name << " "
      << a.toSurvey(double(info.firstLine)) << ".." << a.toSurvey(double(info.lastLine)) << "), " << toString(options.interpolant)
      << " curves -> " << info.filled << " of " << z.size() << " columns defined";
  if (!targetPath)
    out << " (grid " << grid.axes()[0].name << " " << formatNumber(grid.axes()[0].toSurvey(0)) << ".."
        << formatNumber(grid.axes()[0].toSurvey(double(grid.nx() - 1))) << " step " << formatNumber(grid.axes()[0].step) << ", "
        << grid.axes()[1].name << " " << formatNumber(grid.axes()[1].toSurvey(0)) << ".."
        << formatNumber(grid.axes()[1].toSurvey(double(grid.ny() - 1))) << " step " << formatNumber(grid.axes()[1].step) << ")";
  out << "\n";
  if (readInfo.undefined) out << "skipped " << readInfo.undefined << " picks with the undefined marker\n";
  for (const auto& st : info.steps)
    err << "surfwrap: warning: a step of up to " << st.largest << " samples between " << axis << "s "
        << a.toSurvey(double(st.lineA)) << " and " << a.toSurvey(double(st.lineB)) << " at " << st.positions
        << " positions: a fault between picked lines? pick a line on each side of it, or the basis may cut "
           "through the event there\n";
  if (info.outside) err << "surfwrap: warning: " << info.outside << " picks lie outside the target grid and were ignored\n";
  return 0;
}

}  // namespace surfwrap::cli

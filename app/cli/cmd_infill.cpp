// `surfwrap infill --points PICKS --axis inline|crossline --target VOLUME --out ZGRID`:
// Point Set Infill (thesis 3.5.3). Sparse picks drawn on every Nth inline (or crossline)
// become a full Z-grid at voxel spacing over the picks' extent, with a shape-preserving
// curve so steps between picked lines are never undercut (4.1.1.1). The target volume
// gives the grid and its survey numbering.
#include <ostream>

#include "args.h"
#include "commands.h"
#include "read_options.h"
#include "surfwrap/io/volume_io.h"
#include "surfwrap/io/zgrid_io.h"
#include "surfwrap/painter/infill.h"

namespace surfwrap::cli {

int cmdInfill(const Argv& argv, std::ostream& out) {
  const Args args(argv, withReadFlags({"--points", "--axis", "--target", "--out", "--interpolant", "--null", "--step-warning"}),
                  {"--no-fill-extent", "--world"});
  if (!args.positionals().empty()) throw ValueError("infill takes no positional argument ('" + args.positionals()[0] + "')");
  const std::string picksPath = args.require("--points");
  const std::string outPath = args.require("--out");
  const std::string axis = args.require("--axis");
  const std::string targetPath = args.require("--target");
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
  zgridFormatOf(outPath);  // an unknown output format fails before any work

  const Volume grid = readVolume(targetPath, readOptions(args));
  ZGridReadInfo readInfo;
  const auto picks = readXyzPoints(picksPath, grid, &readInfo);
  InfillInfo info;
  const ZGrid z = infillPicks(picks, grid.nx(), grid.ny(), options, &info);
  ZGridWriteOptions wo;
  if (args.has("--world")) wo.coordinates = ZGridCoordinates::World;
  if (auto nul = args.get("--null")) wo.xyzNull = parseDouble(*nul, "--null");
  writeZGrid(outPath, z, grid, wo);

  const auto& a = grid.axes()[options.axis == InfillAxis::Inline ? 0 : 1];
  out << "infill: " << info.picks << " picks on " << info.lines << " " << axis << "s (" << a.name << " "
      << a.toSurvey(double(info.firstLine)) << ".." << a.toSurvey(double(info.lastLine)) << "), " << toString(options.interpolant)
      << " curves -> " << info.filled << " of " << z.size() << " columns defined\n";
  if (readInfo.undefined) out << "skipped " << readInfo.undefined << " picks with the undefined marker\n";
  for (const auto& st : info.steps)
    out << "warning: a step of up to " << st.largest << " samples between " << axis << "s "
        << a.toSurvey(double(st.lineA)) << " and " << a.toSurvey(double(st.lineB)) << " at " << st.positions
        << " positions: a fault between picked lines? pick a line on each side of it, or the basis may cut "
           "through the event there\n";
  if (info.outside) out << "warning: " << info.outside << " picks lie outside the target grid and were ignored\n";
  return 0;
}

}  // namespace surfwrap::cli

// `surfwrap eval --labels A --truth B [--report REPORT.json]`: Dice, 95th-percentile
// Hausdorff and mean surface distance (world units) between two label maps on one grid.
#include <cmath>
#include <fstream>
#include <iomanip>
#include <ostream>

#include "args.h"
#include "commands.h"
#include "surfwrap/core/label_metrics.h"
#include "surfwrap/io/volume_io.h"

namespace surfwrap::cli {

Flags evalFlags() { return {{"--labels", "--truth", "--report"}, {}}; }

int cmdEval(const Argv& argv, std::ostream& out, std::ostream& /*err*/) {
  const Args args(argv, evalFlags());
  if (!args.positionals().empty()) throw ValueError("eval takes no positional argument ('" + args.positionals()[0] + "')");
  const std::string aPath = args.require("--labels"), bPath = args.require("--truth");
  const Volume a = readVolume(aPath);
  const Volume b = readVolume(bPath);
  if (!(a.dims() == b.dims()))
    throw ValueError("--labels is " + std::to_string(a.nx()) + "x" + std::to_string(a.ny()) + "x" + std::to_string(a.nz()) +
                     " but --truth is " + std::to_string(b.nx()) + "x" + std::to_string(b.ny()) + "x" +
                     std::to_string(b.nz()) + ": the label maps must share one grid");
  const glm::dvec3 sa = a.spacing(), sb = b.spacing();
  for (int k = 0; k < 3; ++k)
    if (std::abs(sa[k] - sb[k]) > 1e-4 * std::max(std::abs(sa[k]), std::abs(sb[k])))
      throw ValueError("--labels and --truth have different voxel spacings: the label maps must share one grid");
  const LabelMetrics m = compareLabels(a, b);
  out << std::setprecision(6) << "dice: " << m.dice << "\nhausdorff95: " << m.hausdorff95
      << "\nmean_surface_distance: " << m.meanSurfaceDistance << "\nhausdorff: " << m.hausdorff << "\n";
  if (auto reportPath = args.get("--report")) {
    std::ofstream f(*reportPath);
    if (!f) throw IoError("cannot write the report " + *reportPath);
    f << std::setprecision(10) << "{\n  \"dice\": " << m.dice << ",\n  \"hausdorff95\": " << m.hausdorff95
      << ",\n  \"mean_surface_distance\": " << m.meanSurfaceDistance << ",\n  \"hausdorff\": " << m.hausdorff
      << ",\n  \"voxels_labels\": " << m.voxelsA << ",\n  \"voxels_truth\": " << m.voxelsB
      << ",\n  \"voxels_both\": " << m.voxelsBoth << ",\n  \"units\": \"world\"\n}\n";
    if (!f) throw IoError("cannot write the report " + *reportPath);
  }
  return 0;
}

}  // namespace surfwrap::cli

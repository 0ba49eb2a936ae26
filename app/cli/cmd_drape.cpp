// `surfwrap drape --target VOLUME --range LO:HI --surface ZGRID|MESH [--shift DZ] [--raise]
//                 [deformation flags] --out MESH|ZGRID [--report REPORT.json]`
// Surface Draping (thesis 2.2, 3.5.3, C.4): the initial surface becomes an open basis mesh
// (one vertex per column for a Z-grid) and runs through the same WrapSession as `wrap`,
// with the Table C.2 defaults (constraint time-only, so a single-Z basis stays single-Z).
// The sheet moves down onto the event from above; --raise moves it up from below.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <ostream>
#include <sstream>

#include "args.h"
#include "commands.h"
#include "deform_flags.h"
#include "read_options.h"
#include "run_checks.h"
#include "surfwrap/core/zgrid.h"
#include "surfwrap/deform/params.h"
#include "surfwrap/deform/wrap_session.h"
#include "surfwrap/io/mesh_io.h"
#include "surfwrap/io/volume_io.h"
#include "surfwrap/io/zgrid_io.h"
#include "surfwrap/painter/zgrid_mesh.h"

namespace surfwrap::cli {
namespace {

bool isMeshPath(const std::string& path) {
  const std::string ext = fileExtension(path);
  for (const char* ok : {".ply", ".obj", ".stl", ".vtp", ".ts"})
    if (ext == ok) return true;
  return false;
}

void checkOutput(const std::string& path) {
  if (!isMeshPath(path) && !isZGridPath(path))
    throw ValueError("--out " + path + ": unknown format '" + fileExtension(path) +
                     "' (a mesh .ply .obj .stl .vtp .ts or a Z-grid .xyz .zmap)");
}

std::string jsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

}  // namespace

Flags drapeFlags() {
  return {withReadFlags(withDeformValueFlags({"--target", "--range", "--range2", "--surface", "--shift", "--out",
                                              "--report", "--snap", "--steps", "--tighten", "--compare"})),
          withDeformSwitches({"--raise", "--expand", "--world"})};
}

int cmdDrape(const Argv& argv, std::ostream& out, std::ostream& err) {
  const Args args(argv, drapeFlags());
  if (!args.positionals().empty()) throw ValueError("drape takes no positional argument ('" + args.positionals()[0] + "')");
  const std::string targetPath = args.require("--target");
  const std::string surfacePath = args.require("--surface");
  const std::string outPath = args.require("--out");
  const TargetRange range = TargetRange::parse(args.require("--range"));
  std::optional<TargetRange> range2;
  if (auto r2 = args.get("--range2")) range2 = TargetRange::parse(*r2);
  const Classifier classifier(range, range2);
  checkOutput(outPath);
  if (!isMeshPath(surfacePath) && !isZGridPath(surfacePath))
    throw ValueError("--surface " + surfacePath + ": unknown format '" + fileExtension(surfacePath) +
                     "' (a Z-grid .xyz .zmap or a mesh .ply .obj .stl .vtp .ts)");

  // Missing inputs fail before the (possibly long) volume read.
  for (const auto& in : {std::optional<std::string>(surfacePath), args.get("--compare")})
    if (in && !std::filesystem::is_regular_file(*in)) throw IoError("cannot open " + *in + ": no such file");

  // Table C.2 defaults, then the flags shared with `wrap`.
  DeformParams p = DeformParams::drapingDefaults();
  applyDeformFlags(args, p);
  const bool raise = args.has("--raise");
  // The basis normals face the drape direction, so the sheet always moves along +normal
  // (s = +1); --expand is accepted for symmetry with `wrap` and changes nothing.
  p.expand = true;
  // --snap: the mode for the direction the sheet moves (Snap Down when draping down).
  if (auto s = args.get("--snap")) (raise ? p.snapUp : p.snapDown) = parseSnapMode(*s);
  const long tightenPasses = args.getInt("--tighten", 0);
  if (tightenPasses < 0 || tightenPasses > 100000)
    throw ValueError("--tighten must be between 0 and 100000, got " + std::to_string(tightenPasses));
  // As in `wrap`: checked before the run, which then stops at the requested step.
  const long steps = stepsFlag(args, p);
  p.validate();

  // seconds_preprocess: everything before the steps slider can scrub (the volume read, the
  // basis, the session setup and the precomputed run), the same in `wrap`.
  const auto t0 = std::chrono::steady_clock::now();
  const Volume volume = readVolume(targetPath, readOptions(args));
  checkRangeSelectsVoxels(volume, classifier, targetPath);
  const AxisNumbering& vertical = volume.axes()[2];
  const double shiftK = args.getDouble("--shift", 0.0) / vertical.step;  // DZ in survey units (ms or m)

  // The basis: a Z-grid becomes one vertex per column; a mesh is re-wound to face the
  // drape direction (its own winding may be either way).
  TriMesh basis;
  std::string basisWhat;
  if (isZGridPath(surfacePath)) {
    ZGridReadInfo ri;
    const ZGrid z = readZGrid(surfacePath, volume, &ri);
    ZGridMeshOptions mo;
    mo.shiftK = shiftK;
    mo.raise = raise;
    ZGridMesh m = zgridToMesh(z, mo);
    basis = std::move(m.mesh);
    basisWhat = "Z-grid with " + std::to_string(z.definedCount()) + " defined columns";
    if (m.isolatedColumns) basisWhat += " (" + std::to_string(m.isolatedColumns) + " isolated columns left out)";
  } else {
    // Issue 5 item 2: a mesh surface is resampled to one vertex per column like a Z-grid
    // (C.4.2), so a coarse surface from another package drapes at voxel resolution. Only a
    // single-Z surface can be draped: a column it crosses twice has no one start.
    const TriMesh surface = readMesh(surfacePath, volume.indexToWorld(), meshFileOptionsFor(volume));
    MeshToZGridInfo si;
    const ZGrid z = meshToZGrid(surface, volume.nx(), volume.ny(), {}, &si);
    if (si.multiValuedColumns)
      throw ValueError("--surface " + surfacePath + " is not single-Z: it crosses " +
                       std::to_string(si.multiValuedColumns) +
                       " columns more than once (drape needs one Z per inline/crossline position)");
    if (z.definedCount() == 0)
      throw ValueError("--surface " + surfacePath + " covers no column of " + targetPath +
                       (si.verticalTriangles == surface.triangleCount() ? " (it has no horizontal extent)" : ""));
    ZGridMeshOptions mo;
    mo.shiftK = shiftK;
    mo.raise = raise;
    ZGridMesh m = zgridToMesh(z, mo);
    basisWhat = "mesh of " + std::to_string(surface.vertexCount()) + " vertices resampled to " +
                std::to_string(m.mesh.vertexCount()) + " columns";
    basis = std::move(m.mesh);
  }

  WrapSession session(std::move(basis), volume, classifier, p);
  checkStartOnTarget(session.startedInsideTarget(), session.basis().vertexCount(),
                     "shift the surface off the event with --shift", err);
  const RunSummary run = session.run();
  warnGuardStall(run.guardStalledAt, p.preventIntersections && p.localGuardRadius, err);
  const double secondsPreprocess = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // A run that converged before step N ends on the state N would show (nothing moves on).
  std::size_t stepUsed = session.stepCount() - 1;
  if (steps >= 0 && std::size_t(steps) < stepUsed) stepUsed = std::size_t(steps);
  std::string tightenError;  // memory ran out in Tighten: the outputs hold the step left
  if (tightenPasses > 0) stepUsed = tightenOrKeep(session, stepUsed, int(tightenPasses), tightenError);
  const TriMesh result = session.meshAt(stepUsed);

  MeshToZGridInfo zi;
  const ZGrid draped = meshToZGrid(result, volume.nx(), volume.ny(), {}, &zi);
  if (isZGridPath(outPath)) {
    ZGridWriteOptions wo;
    if (args.has("--world")) wo.coordinates = ZGridCoordinates::World;
    writeZGrid(outPath, draped, volume, wo);
  } else {
    writeMesh(outPath, result, volume.indexToWorld(), meshFileOptionsFor(volume));
  }

  const double fixedFraction = session.statsAt(stepUsed).fixedFraction;
  out << "drape: " << basisWhat << " -> " << result.vertexCount() << " vertices, " << result.triangleCount()
      << " triangles; " << run.stepsComputed << " steps"
      << (run.converged ? " (converged)" : run.outOfMemory ? " (memory ran out)" : " (step cap)")
      << ", showing step " << stepUsed << ", " << 100.0 * fixedFraction << "% fixed\n";
  out << "output: " << zi.columnsHit << " columns, " << zi.multiValuedColumns << " with more than one Z\n";

  std::optional<ZGridComparison> cmp;
  if (auto comparePath = args.get("--compare")) {
    cmp = compareZGrids(draped, readZGrid(*comparePath, volume));
    out << "against " << *comparePath << ": " << 100.0 * cmp->shareWithin(1.0) << "% within 1 sample, "
        << 100.0 * cmp->shareWithin(0.25) << "% within 0.25 sample, mean |dz| " << cmp->meanAbs << " samples\n";
  }

  if (auto reportPath = args.get("--report")) {
    std::ofstream f(*reportPath);
    if (!f) throw IoError("cannot write the report " + *reportPath);
    f << "{\n  \"command\": \"drape\",\n  \"vertices\": " << result.vertexCount()
      << ",\n  \"triangles\": " << result.triangleCount() << ",\n  \"steps_computed\": " << run.stepsComputed
      << ",\n  \"step_used\": " << stepUsed << ",\n  \"converged\": " << (run.converged ? "true" : "false")
      << ",\n  \"out_of_memory\": " << (run.outOfMemory || !tightenError.empty() ? "true" : "false")
      << ",\n  \"guard_stalled_at_step\": " << run.guardStalledAt
      << ",\n  \"fixed_fraction\": " << jsonNumber(fixedFraction)
      << ",\n  \"seconds_preprocess\": " << jsonNumber(secondsPreprocess)
      << ",\n  \"seconds_run\": " << jsonNumber(run.seconds) << ",\n  \"peak_cache_bytes\": " << session.peakCacheBytes()
      << ",\n  \"started_inside_target\": " << run.startedInsideTarget << ",\n  \"constraint\": \""
      << toString(p.constraint) << "\",\n  \"prevent_intersections\": " << (p.preventIntersections ? "true" : "false")
      << ",\n  \"guard_radius\": \"" << (p.localGuardRadius ? "local" : "basis") << "\",\n  \"raise\": " << (raise ? "true" : "false")
      << ",\n  \"shift_samples\": " << jsonNumber(shiftK) << ",\n  \"columns\": " << zi.columnsHit
      << ",\n  \"multi_valued_columns\": " << zi.multiValuedColumns;
    if (cmp)
      f << ",\n  \"compared_columns\": " << cmp->compared << ",\n  \"within_1_sample\": "
        << jsonNumber(cmp->shareWithin(1.0)) << ",\n  \"within_quarter_sample\": " << jsonNumber(cmp->shareWithin(0.25))
        << ",\n  \"mean_abs_samples\": " << jsonNumber(cmp->meanAbs) << ",\n  \"max_abs_samples\": "
        << jsonNumber(cmp->maxAbs);
    f << "\n}\n";
    if (!f) throw IoError("cannot write the report " + *reportPath);
  }
  return outOfMemoryExit(run, tightenError, stepUsed, err);  // as in `wrap`
}

}  // namespace surfwrap::cli

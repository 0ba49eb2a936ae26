// `surfwrap wrap`: Surface Wrapping headless (thesis 3.6, Table C.1). Reads the target,
// builds or reads the basis mesh, precomputes the iterations ("Run"), picks the state
// given by --steps (default: the last), optionally tightens it, and writes the mesh, a
// label map and a JSON report. Flags as in shared/DESIGN.md "Command-line contract".
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <ostream>
#include <sstream>

#include "args.h"
#include "commands.h"
#include "deform_flags.h"
#include "read_options.h"
#include "run_checks.h"
#include "surfwrap/core/classification.h"
#include "surfwrap/core/voxelize.h"
#include "surfwrap/deform/wrap_session.h"
#include "surfwrap/io/mesh_io.h"
#include "surfwrap/io/volume_io.h"
#include "surfwrap/painter/basis_mesh.h"

namespace surfwrap::cli {
namespace {

void checkExtension(const std::string& flag, const std::string& path, std::initializer_list<const char*> ok,
                    const char* what) {
  const std::string ext = fileExtension(path);
  std::string list;
  for (const char* e : ok) {
    if (ext == e) return;
    list += std::string(list.empty() ? "" : " ") + e;
  }
  throw ValueError(flag + " " + path + ": unknown " + what + " format '" + ext + "' (use " + list + ")");
}

}  // namespace

Flags wrapFlags() {
  return {withReadFlags(withDeformValueFlags({"--target", "--range", "--range2", "--paint", "--cell-size", "--basis",
                                              "--steps", "--tighten", "--out", "--out-labels", "--report"})),
          withDeformSwitches({"--expand"})};
}

int cmdWrap(const Argv& argv, std::ostream& out, std::ostream& err) {
  const Args args(argv, wrapFlags());
  if (!args.positionals().empty()) throw ValueError("wrap takes no positional argument ('" + args.positionals()[0] + "')");
  const std::string targetPath = args.require("--target");
  const std::string outPath = args.require("--out");
  if (args.has("--paint") == args.has("--basis")) throw ValueError("give exactly one of --paint MASK or --basis MESH");
  checkExtension("--out", outPath, {".ply", ".obj", ".stl", ".vtp", ".ts"}, "mesh");
  const auto labelsPath = args.get("--out-labels");
  if (labelsPath) checkExtension("--out-labels", *labelsPath, {".nii", ".nii.gz", ".nrrd", ".mha"}, "label map");

  // Parameters (Table C.1 defaults), all checked before the volume is read.
  const TargetRange range = TargetRange::parse(args.require("--range"));
  std::optional<TargetRange> range2;
  if (auto r2 = args.get("--range2")) range2 = TargetRange::parse(*r2);
  const Classifier classifier(range, range2);
  DeformParams params;
  params.expand = args.has("--expand");
  applyDeformFlags(args, params);
  // Checked before the run; the run stops at the requested step (later states are never shown).
  const long steps = stepsFlag(args, params);
  const long tightenPasses = args.getInt("--tighten", 0);
  if (tightenPasses < 0 || tightenPasses > 100000)
    throw ValueError("--tighten must be between 0 and 100000, got " + std::to_string(tightenPasses));
  const long cellSize = args.getInt("--cell-size", 4);
  if (cellSize < 1 || cellSize > 1024) throw ValueError("--cell-size must be between 1 and 1024, got " + std::to_string(cellSize));
  params.validate();

  // seconds_preprocess: everything before the steps slider can scrub (the volume read, the
  // basis, the session setup and the precomputed run), the same in `drape`.
  const auto t0 = std::chrono::steady_clock::now();
  const Volume target = readVolume(targetPath, readOptions(args));
  checkRangeSelectsVoxels(target, classifier, targetPath);
  TriMesh basis;
  if (auto maskPath = args.get("--paint")) {
    const Volume mask = readVolume(*maskPath);
    if (!(mask.dims() == target.dims()))
      throw ValueError("--paint " + *maskPath + " is " + std::to_string(mask.nx()) + "x" + std::to_string(mask.ny()) +
                       "x" + std::to_string(mask.nz()) + ", the target " + std::to_string(target.nx()) + "x" +
                       std::to_string(target.ny()) + "x" + std::to_string(target.nz()) + ": paint on the target's grid");
    basis = painter::basisMeshFromMask(mask, int(cellSize));
  } else {
    basis = readMesh(*args.get("--basis"), target.indexToWorld(), meshFileOptionsFor(target));
  }
  if (basis.empty()) throw ValueError("the basis mesh is empty (no triangles)");

  WrapSession session(std::move(basis), target, classifier, params);
  checkStartOnTarget(session.startedInsideTarget(), session.basis().vertexCount(),
                     "the basis should enclose the target (or lie inside it with --expand)", err);
  const RunSummary sum = session.run();
  warnGuardStall(sum.guardStalledAt, params.preventIntersections && params.localGuardRadius, err);
  const double secondsPreprocess = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::size_t stepUsed = session.stepCount() - 1;
  if (steps >= 0 && std::size_t(steps) < stepUsed) stepUsed = std::size_t(steps);
  std::string tightenError;  // memory ran out in Tighten: the outputs hold the step left
  if (tightenPasses > 0) stepUsed = tightenOrKeep(session, stepUsed, int(tightenPasses), tightenError);
  const TriMesh mesh = session.meshAt(stepUsed);
  writeMesh(outPath, mesh, target.indexToWorld(), meshFileOptionsFor(target));
  const std::size_t intersecting = findSelfIntersections(mesh).size();
  const double fixedFraction = session.statsAt(stepUsed).fixedFraction;

  std::int64_t labelVoxels = -1;
  if (labelsPath) {
    Volume labels = voxelize(mesh, target.dims());
    labels.setIndexToWorld(target.indexToWorld());
    labels.axes() = target.axes();
    labelVoxels = countTargets(labels);
    writeVolume(*labelsPath, labels, &target);
  }

  out << "wrapped: " << mesh.vertexCount() << " vertices, " << mesh.triangleCount() << " triangles; "
      << sum.stepsComputed << " steps computed ("
      << (sum.converged ? "converged" : sum.outOfMemory ? "memory ran out" : "step cap reached") << "), step "
      << stepUsed << " used\n";
  out << "fixed vertices: " << std::fixed << std::setprecision(4) << fixedFraction << std::defaultfloat
      << ", intersecting triangles: " << intersecting << ", cache: " << session.peakCacheBytes() << " bytes peak\n";
  if (labelVoxels >= 0) out << "labels: " << labelVoxels << " voxels inside\n";

  if (auto reportPath = args.get("--report")) {
    std::ofstream f(*reportPath);
    if (!f) throw IoError("cannot write the report " + *reportPath);
    f << std::setprecision(10) << "{\n"
      << "  \"vertices\": " << mesh.vertexCount() << ",\n"
      << "  \"triangles\": " << mesh.triangleCount() << ",\n"
      << "  \"steps_computed\": " << sum.stepsComputed << ",\n"
      << "  \"step_used\": " << stepUsed << ",\n"
      << "  \"tighten_passes\": " << tightenPasses << ",\n"
      << "  \"fixed_fraction\": " << fixedFraction << ",\n"
      << "  \"seconds_preprocess\": " << secondsPreprocess << ",\n"
      << "  \"seconds_run\": " << sum.seconds << ",\n"
      << "  \"peak_cache_bytes\": " << session.peakCacheBytes() << ",\n"
      << "  \"cache_bytes\": " << session.cacheBytes() << ",\n"
      << "  \"intersecting_triangles\": " << intersecting << ",\n"
      << "  \"started_inside_target\": " << session.startedInsideTarget() << ",\n"
      << "  \"converged\": " << (sum.converged ? "true" : "false") << ",\n"
      << "  \"out_of_memory\": " << (sum.outOfMemory || !tightenError.empty() ? "true" : "false") << ",\n"
      << "  \"guard_stalled_at_step\": " << sum.guardStalledAt << ",\n"
      << "  \"label_voxels\": " << labelVoxels << ",\n"
      << "  \"params\": {\"expand\": " << (params.expand ? "true" : "false") << ", \"elasticity\": " << params.elasticity
      << ", \"permeability\": " << params.permeability << ", \"constraint\": \"" << toString(params.constraint)
      << "\", \"z_scale\": " << params.zScale << ", \"solid_boundary\": " << (params.solidBoundary ? "true" : "false")
      << ", \"prevent_intersections\": " << (params.preventIntersections ? "true" : "false")
      << ", \"guard_radius\": \"" << (params.localGuardRadius ? "local" : "basis") << "\", \"snap_up\": \""
      << toString(params.snapUp) << "\", \"snap_down\": \"" << toString(params.snapDown)
      << "\", \"snap_fwd\": " << params.snapFwd << ", \"snap_bwd\": " << params.snapBwd
      << ", \"max_steps\": " << params.maxSteps << ", \"forcing_limit\": " << params.forcingLimit
      << ", \"tangential_relaxation\": " << params.tangentialRelaxation
      << ", \"tangential_substeps\": " << params.tangentialSubsteps << "}\n}\n";
    if (!f) throw IoError("cannot write the report " + *reportPath);
  }
  // The outputs above hold the last step computed (or Tighten's): the run did not finish.
  return outOfMemoryExit(sum, tightenError, stepUsed, err);
}

}  // namespace surfwrap::cli

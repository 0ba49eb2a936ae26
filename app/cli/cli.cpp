#include <exception>
#include <ostream>

#include "commands.h"
#include "surfwrap/core/error.h"

namespace surfwrap::cli {

namespace {

// The deformation flags `wrap` and `drape` share (deform_flags.cpp), for both help texts.
#define SURFWRAP_DEFORM_HELP                                                                          \
  "  --elasticity E                 0 = stiff .. 1 = flexible (Table C.1: 0.5)\n"                   \
  "  --permeability P               unfix fixed vertices on sharp corners, 0 = off (0.7)\n"        \
  "  --constraint none|no-time|time-only   deformation constraint\n"                                \
  "  --z-scale S                    scales the k (time/depth) motion, constraint none only (1)\n"   \
  "  --no-solid-boundary            positions outside the volume are not target\n"                  \
  "  --prevent-intersections        undo moves that bring non-adjacent vertices too close\n"        \
  "  --guard-radius basis|local     its radius: 1.1 x the basis' mean edge (thesis, default), or\n"  \
  "                                 from the local spacing, so a contracting mesh does not stall\n" \
  "  --snap-up none|peak|trough     snapping of vertices whose normal points up\n"                  \
  "  --snap-down none|peak|trough   snapping of vertices whose normal points down\n"                \
  "  --snap-fwd W  --snap-bwd W     snapping search window, voxels\n"                               \
  "  --steps N                      the state to write, 0..1000000, checked before the run; the\n"  \
  "                                 run stops at N (default: the last precomputed state)\n"         \
  "  --tighten K                    centring-only passes on the chosen state (0)\n"                 \
  "  --max-steps N                  step cap of the run (1000)\n"                                   \
  "  --convergence D                run stops when no vertex moves more than D voxels (1e-3)\n"     \
  "  --fold-guard                   the engine's guard against folding of a coarse basis\n"        \
  "  --forcing-limit K  --tangential-relaxation T  --tangential-substeps N\n"                     \
  "                                 tune the fold guard's three parts (0.025, 1, 4)\n"

#define SURFWRAP_READ_HELP                                                                            \
  "  --inline-byte N --crossline-byte N   SEG-Y trace header bytes of the numbers (189, 193)\n"    \
  "  --dicom-series UID             which series of a DICOM folder holding several\n"               \
  "  --vdb-grid NAME                which grid of a .vdb file\n"

// The contract's synopsis lines (shared/DESIGN.md), verbatim in `--help` and `wrap --help`.
#define SURFWRAP_WRAP_SYNOPSIS                                                   \
  "wrap  --target VOLUME --range LO:HI [--range2 LO:HI]\n"                       \
  "                 (--paint MASK [--cell-size N] | --basis MESH)\n"             \
  "                 [--expand] [--elasticity E] [--permeability P]\n"            \
  "                 [--constraint none|no-time|time-only] [--z-scale S]\n"       \
  "                 [--no-solid-boundary] [--prevent-intersections]\n"           \
  "                 [--snap-up none|peak|trough] [--snap-down none|peak|trough]\n" \
  "                 [--snap-fwd W] [--snap-bwd W]\n"                             \
  "                 [--steps N] [--tighten K]\n"                                 \
  "                 --out MESH [--out-labels LABELS] [--report REPORT.json]"
#define SURFWRAP_DRAPE_SYNOPSIS                                                     \
  "drape --target VOLUME --range LO:HI --surface ZGRID|MESH [--shift DZ] [--raise]\n" \
  "                 [same deformation flags] --out MESH|ZGRID [--report REPORT.json]"

}  // namespace

const std::vector<Command>& commands() {
  static const std::vector<Command> list{
      {"info", "info VOLUME",
       "usage: surfwrap info VOLUME [--json] [volume flags]\n"
       "Prints dims, spacing, value range, index-to-world and format of a volume.\n"
       "  --json                         the same as one JSON object\n" SURFWRAP_READ_HELP,
       cmdInfo, infoFlags},
      {"synth", "synth NAME --out VOLUME [--truth MASK] [--size N] [--seed S] [--noise X]",
       "usage: surfwrap synth NAME --out VOLUME [--truth MASK] [--size N] [--seed S] [--noise X]\n"
       "                      [--truth-horizon ZGRID]\n"
       "Writes a synthetic test volume: sphere, peanut, donut, mr-phantom, salt-dome, faulted-horizon.\n"
       "  --out VOLUME                   the volume by extension: .nii .nii.gz .nrrd .mha\n"
       "  --truth MASK                   the ground-truth mask\n"
       "  --truth-horizon ZGRID          faulted-horizon: the true event as a Z-grid (world x y z)\n"
       "  --size N  --seed S  --noise X  size, random seed, noise amplitude\n",
       cmdSynth, synthFlags},
      {"basis", "basis --paint MASK --cell-size N --out MESH",
       "usage: surfwrap basis --paint MASK --cell-size N --out MESH [--report REPORT.json]\n"
       "The closed basis mesh of a painted mask (thesis 3.5.1), in world space.\n"
       "  --paint MASK                   label volume; non-zero voxels are painted\n"
       "  --cell-size N                  required: cell side in voxels (the mesh resolution), 1..1024\n"
       "  --out MESH                     .ply .obj .stl .vtp .ts\n"
       "  --report REPORT.json           vertices, triangles, cells, Euler characteristic, valences\n",
       cmdBasis, basisFlags},
      {"wrap", SURFWRAP_WRAP_SYNOPSIS,
       "usage: surfwrap " SURFWRAP_WRAP_SYNOPSIS "\n"
       "added: [--max-steps N] [--convergence D] [--fold-guard] [--forcing-limit K]\n"
       "       [--tangential-relaxation T] [--tangential-substeps N] [--guard-radius basis|local]\n"
       "       [volume flags]\n"
       "Surface Wrapping (thesis 3.6): deforms a basis mesh onto the target voxels.\n"
       "  --target VOLUME                the volume to segment\n"
       "  --range LO:HI [--range2 LO:HI] target value range(s), inclusive\n"
       "  --paint MASK [--cell-size N]   basis from a painted mask (cell size 4)\n"
       "  --basis MESH                   basis from a mesh file\n"
       "  --expand                       move along the normals (basis inside the target)\n" SURFWRAP_DEFORM_HELP
       "  --out MESH                     .ply .obj .stl .vtp .ts\n"
       "  --out-labels LABELS            the voxelized mesh (.nii .nii.gz .nrrd .mha)\n"
       "  --report REPORT.json           the run as JSON (the contract keys and more, docs/cli.md)\n" SURFWRAP_READ_HELP,
       cmdWrap, wrapFlags},
      {"drape", SURFWRAP_DRAPE_SYNOPSIS " (see surfwrap wrap --help)",
       "usage: surfwrap " SURFWRAP_DRAPE_SYNOPSIS "\n"
       "added: [--range2 LO:HI] [--snap peak|trough] [--compare TRUTH_ZGRID] [--world] [volume flags]\n"
       "The deformation flags are wrap's (Table C.2 defaults here), listed below.\n"
       "Surface Draping (thesis 3.5.3, C.4): drapes a single-Z surface onto an event.\n"
       "  --target VOLUME                the volume\n"
       "  --range LO:HI [--range2 LO:HI] target value range(s), inclusive\n"
       "  --surface ZGRID|MESH           initial surface: .xyz .zmap, or a single-Z mesh (.ply .obj\n"
       "                                 .stl .vtp .ts), resampled to one vertex per column\n"
       "  --shift DZ                     static shift in the vertical unit, + = deeper\n"
       "  --raise                        drape upward from below (Raise Mesh)\n"
       "  --snap peak|trough             snap mode for the direction of motion\n"
       "  --expand                       accepted, changes nothing (the direction is the winding)\n"
       SURFWRAP_DEFORM_HELP
       "  --out MESH|ZGRID               .ply .obj .stl .vtp .ts or .xyz .zmap\n"
       "  --report REPORT.json           the run as JSON (the contract keys and more, docs/draping.md)\n"
       "  --compare TRUTH_ZGRID          share of columns within 1 and 0.25 sample of a truth\n"
       "  --world                        write an .xyz output in world x y z\n" SURFWRAP_READ_HELP,
       cmdDrape, drapeFlags},
      {"infill", "infill --points PICKS --axis inline|crossline --out ZGRID [--target VOLUME]",
       "usage: surfwrap infill --points PICKS --axis inline|crossline --out ZGRID [--target VOLUME]\n"
       "                       [--interpolant monotone|linear|natural] [--no-fill-extent]\n"
       "                       [--step-warning S] [--world] [--null V]\n"
       "Point Set Infill (thesis 3.5.3): sparse picks on every Nth line to a full Z-grid over the\n"
       "picks' inline/crossline extent.\n"
       "  --points PICKS                 .xyz picks (inline crossline Z, or world x y z)\n"
       "  --axis inline|crossline        the lines the picks were drawn on\n"
       "  --out ZGRID                    .xyz .zmap\n"
       "  --target VOLUME                optional: the grid and numbering of this volume (needed for\n"
       "                                 world x y z picks and --world); without it the grid spans the\n"
       "                                 picks' extent at their natural step\n"
       "  --interpolant monotone|linear|natural   curve through the picks (monotone)\n"
       "  --no-fill-extent               leave columns beyond a rib's last pick undefined\n"
       "  --step-warning S               warn about steps between picked lines above S samples (3)\n"
       "  --world                        write world x y z (needs --target)\n"
       "  --null V                       XYZ undefined marker (-999.25)\n" SURFWRAP_READ_HELP,
       cmdInfill, infillFlags},
      {"eval", "eval --labels A --truth B [--report REPORT.json]",
       "usage: surfwrap eval --labels A --truth B [--report REPORT.json]\n"
       "Dice, Hausdorff 95 and mean surface distance of two label maps on one grid.\n",
       cmdEval, evalFlags},
  };
  return list;
}

static void usage(std::ostream& os) {
  os << "usage: surfwrap COMMAND [OPTIONS]\n\ncommands:\n";
  for (const auto& c : commands()) os << "  surfwrap " << c.usage << "\n";
  os << "\n`surfwrap COMMAND --help` lists every flag of a command (wrap and drape share the\n"
        "deformation flags; see `surfwrap wrap --help`).\n";
}

int runCli(const Argv& args, std::ostream& out, std::ostream& err) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    usage(args.empty() ? err : out);
    return args.empty() ? 2 : 0;
  }
  for (const auto& c : commands()) {
    if (args[0] != c.name) continue;
    // Help wins over other (even incomplete) arguments, but `--out -h` names a file.
    if (asksForHelp(Argv(args.begin() + 1, args.end()), c.flags().values)) {
      out << c.help;
      return 0;
    }
    try {
      return c.run(Argv(args.begin() + 1, args.end()), out, err);
    } catch (const CancelledError& e) {
      err << "surfwrap: " << e.what() << "\n";
      return 130;
    } catch (const Error& e) {
      err << "surfwrap: error: " << e.what() << "\n";
      return 1;
    } catch (const std::bad_alloc&) {
      err << "surfwrap: error: out of memory\n";
      return 1;
    } catch (const std::exception& e) {
      err << "surfwrap: internal error: " << e.what() << "\n";
      return 3;
    }
  }
  err << "surfwrap: error: unknown command '" << args[0] << "'\n";
  usage(err);
  return 2;
}

}  // namespace surfwrap::cli

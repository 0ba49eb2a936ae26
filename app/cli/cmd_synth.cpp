// `surfwrap synth NAME --out VOLUME [--truth MASK] [--truth-horizon ZGRID] [--size N] [--seed S] [--noise X]`:
// writes one of the synthetic test volumes (core/synth.h) and prints the target range(s)
// that select its object as `range: LO:HI` / `range2: LO:HI`. --truth-horizon writes the
// faulted horizon's true event (horizonK) as an XYZ or ZMAP+ Z-grid in world coordinates.
#include <limits>
#include <ostream>

#include "args.h"
#include "commands.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/core/zgrid.h"
#include "surfwrap/io/volume_io.h"
#include "surfwrap/io/zgrid_io.h"

namespace surfwrap::cli {
namespace {

// Value flags and switches of `synth`; new options are added here.
const std::set<std::string> kValueFlags{"--out", "--truth", "--size", "--seed", "--noise", "--truth-horizon"};
const std::set<std::string> kSwitches{};

}  // namespace

Flags synthFlags() { return {kValueFlags, kSwitches}; }

int cmdSynth(const Argv& argv, std::ostream& out, std::ostream& /*err*/) {
  const Args args(argv, synthFlags());
  if (args.positionals().size() != 1) {
    std::string known;
    for (const auto& n : syntheticNames()) known += (known.empty() ? "" : ", ") + n;
    throw ValueError("synth needs exactly one NAME (" + known + ")");
  }
  const std::string name = args.positionals()[0];
  const std::string outPath = args.require("--out");
  SynthOptions options;
  if (args.has("--size")) {
    const long size = args.getInt("--size", 0);
    if (size < 1 || size > 2048) throw ValueError("--size must be in 1..2048, got " + std::to_string(size));
    options.size = int(size);
  }
  if (args.has("--seed")) {
    const long seed = args.getInt("--seed", 1);
    if (seed < 0 || seed > long(std::numeric_limits<std::uint32_t>::max()))
      throw ValueError("--seed must be in 0..4294967295, got " + std::to_string(seed));
    options.seed = std::uint32_t(seed);
  }
  if (args.has("--noise")) {
    options.noise = args.getDouble("--noise", -1.0);
    if (options.noise < 0) throw ValueError("--noise must be >= 0");
  }
  // Check the request before the (possibly long) generation.
  const bool known = [&] {
    for (const auto& n : syntheticNames())
      if (n == name) return true;
    return false;
  }();
  if (known && args.has("--truth") && name == "faulted-horizon")
    throw UnsupportedError("faulted-horizon has no mask truth (its truth is a horizon surface); use --truth-horizon");

  if (const auto horizon = args.get("--truth-horizon")) {
    if (known && name != "faulted-horizon")
      throw UnsupportedError(name + " has no horizon truth (only faulted-horizon has one); use --truth");
    zgridFormatOf(*horizon);  // .xyz or .zmap, checked before the generation
  }

  const SynthVolume s = makeSynthetic(name, options);
  writeVolume(outPath, s.volume);
  if (const auto truth = args.get("--truth")) {
    if (s.truth.empty()) throw UnsupportedError(name + " has no mask truth; use --truth-horizon");
    writeVolume(*truth, s.truth, &s.volume);
  }
  if (const auto horizon = args.get("--truth-horizon")) {
    // World coordinates (`# x y z` / a world ZMAP+ lattice): they survive every volume
    // format, survey numbering does not (NIfTI keeps only the transform).
    ZGridWriteOptions wo;
    wo.coordinates = ZGridCoordinates::World;
    writeZGrid(*horizon, ZGrid(s.volume.nx(), s.volume.ny(), s.horizonK), s.volume, wo);
  }
  out << "wrote: " << outPath << "\n";
  if (const auto horizon = args.get("--truth-horizon")) out << "truth horizon: " << *horizon << "\n";
  if (const auto truth = args.get("--truth")) out << "truth: " << *truth << "\n";
  out << "range: " << formatNumber(s.range.lo, 10) << ":" << formatNumber(s.range.hi, 10) << "\n";
  if (s.range2) out << "range2: " << formatNumber(s.range2->lo, 10) << ":" << formatNumber(s.range2->hi, 10) << "\n";
  if (!s.description.empty()) out << "description: " << s.description << "\n";
  return 0;
}

}  // namespace surfwrap::cli

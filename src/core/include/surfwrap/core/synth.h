#pragma once
// Synthetic test volumes with known truth, used by tests, benchmarks and the demo
// (`surfwrap synth NAME`). All are deterministic for a given seed.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "surfwrap/core/classification.h"
#include "surfwrap/core/volume.h"

namespace surfwrap {

struct SynthOptions {
  int size = 0;             ///< main dimension in voxels; 0 = the volume's default
  std::uint32_t seed = 1;   ///< random seed for noise and texture
  double noise = -1.0;      ///< noise level; < 0 = the volume's default
};

struct SynthVolume {
  Volume volume;            ///< the intensity volume
  Volume truth;             ///< uint8 mask of the true object (empty for faulted-horizon)
  /// faulted-horizon only: true event position (index k, sub-sample) per column i + nx*j.
  std::vector<float> horizonK;
  TargetRange range;                  ///< a target range that selects the object
  std::optional<TargetRange> range2;  ///< a second range, where the object needs one
  std::string description;
};

/// Names: sphere, peanut, donut, mr-phantom, salt-dome, faulted-horizon.
/// Throws ValueError for an unknown name (listing the known ones).
SynthVolume makeSynthetic(const std::string& name, const SynthOptions& options = {});
const std::vector<std::string>& syntheticNames();

/// Ricker wavelet value at time t (in samples) for peak frequency f (cycles per sample).
double ricker(double t, double f);

}  // namespace surfwrap

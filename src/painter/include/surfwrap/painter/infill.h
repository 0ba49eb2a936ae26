#pragma once
// Point Set Infill (thesis 3.5.3): sparse picks drawn on every Nth inline (or crossline)
// become "ribs" along the picked lines, then dense curves across the ribs fill a Z-grid
// at voxel spacing over the picks' inline/crossline extent.
//
// The thesis's infill smoothed sharp vertical drops between picked lines so the basis
// undercut the upper ridge (4.1.1.1, Figure 4.3). The default interpolant here is the
// monotone piecewise cubic of Fritsch and Carlson (PCHIP): on every interval between two
// picks it stays between their values, so steps are never overshot.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "surfwrap/core/zgrid.h"

namespace surfwrap {

enum class Interpolant {
  MonotoneCubic,  ///< Fritsch-Carlson PCHIP: C1, no overshoot (default)
  Linear,         ///< piecewise linear (Surface Draping v1, B.2.1)
  NaturalCubic,   ///< C2 natural spline: overshoots steps; kept to show the K12CD failure
};

/// A 1-D interpolating curve through (x, y) samples with strictly increasing x.
class Curve {
public:
  /// Throws ValueError if xs and ys differ in size, are empty, or xs is not increasing.
  Curve(std::vector<double> xs, std::vector<double> ys, Interpolant kind = Interpolant::MonotoneCubic);
  /// Value at x; outside [front, back] it holds the end value (flat, no extrapolation).
  double operator()(double x) const;
  double front() const { return xs_.front(); }
  double back() const { return xs_.back(); }

private:
  std::vector<double> xs_, ys_, slopes_;  // slopes_: Hermite tangents, or second derivatives (natural)
  Interpolant kind_;
};

enum class InfillAxis {
  Inline,     ///< picks lie on inline slices (constant i); ribs run along crossline j
  Crossline,  ///< picks lie on crossline slices (constant j); ribs run along inline i
};

struct InfillOptions {
  InfillAxis axis = InfillAxis::Inline;               ///< slices the picks were drawn on
  Interpolant interpolant = Interpolant::MonotoneCubic;  ///< for the ribs and the curves across them
  /// Fill the whole rectangle of the picks' extent, holding end values flat beyond a rib's
  /// or a cross curve's last pick; false leaves those columns undefined.
  bool fillExtent = true;
  /// Picks further than this (columns) from a whole line number are rejected: they were
  /// not drawn on a slice of the chosen axis.
  double lineTolerance = 0.25;
  /// Neighbouring ribs that differ by more than this (samples) at some position are
  /// reported as a step between picked lines: a fault the infill cannot place, where a
  /// drape basis may cut through the event (4.1.1.1). 0 disables.
  double stepThreshold = 3.0;
};

/// Two neighbouring picked lines whose ribs differ by more than the step threshold.
struct InfillStep {
  std::int64_t lineA = 0, lineB = 0;  ///< line indices, lineA < lineB
  std::size_t positions = 0;          ///< columns along the lines where they differ that much
  double largest = 0.0;               ///< largest difference, samples
};

struct InfillInfo {
  std::size_t picks = 0;        ///< picks used
  std::size_t lines = 0;        ///< picked lines (ribs)
  std::size_t outside = 0;      ///< picks outside the grid's columns (ignored)
  std::int64_t firstLine = 0, lastLine = 0;  ///< index range of the picked lines
  std::size_t filled = 0;       ///< defined columns of the result
  std::vector<InfillStep> steps;  ///< steps between picked lines (see stepThreshold)
};

/// Infills index-space picks (i, j, k) onto an nx x ny Z-grid. Throws ValueError when
/// no pick lies on the grid or a pick is off the chosen slices.
ZGrid infillPicks(std::span<const glm::dvec3> picks, std::int64_t nx, std::int64_t ny, const InfillOptions& options = {},
                  InfillInfo* info = nullptr);

const char* toString(Interpolant kind);
/// "monotone", "linear", "natural"; throws ValueError otherwise.
Interpolant parseInterpolant(const std::string& text);

}  // namespace surfwrap

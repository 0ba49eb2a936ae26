#pragma once
// Parameters of the deformation (thesis Table C.1 for Surface Wrapping, Table C.2 for
// Surface Draping, C.5). Every field's default is the thesis default.
#include <string>

namespace surfwrap {

enum class DeformationConstraint {
  None,      ///< move freely (Z Deformation Scale applies to the k component)
  NoTime,    ///< "No Time Deformation": the k component of the motion is zeroed
  TimeOnly,  ///< "No Inline and Crossline Deformation": only k moves (draping default)
};

enum class SnapMode { None, Peak, Trough };

struct DeformParams {
  bool expand = false;          ///< Expand Mesh: s = +1 (expand) instead of -1 (contract). Default off.
  double permeability = 0.7;    ///< Surface Permeability, 0..1; 0 disables unfixing (eq. 3.6/3.7).
  double elasticity = 0.5;      ///< 0 = stiff .. 1 = flexible; centring weight c = 1 - elasticity (C.5.1).
  DeformationConstraint constraint = DeformationConstraint::None;
  double zScale = 1.0;          ///< Z Deformation Scale: multiplies the k component (constraint None only).
  bool solidBoundary = true;    ///< Solid Volume Boundary: outside the volume counts as target.
  bool preventIntersections = false;  ///< Prevent Intersections (3.6.3).
  /// Prevent Intersections with a local radius (not in the thesis; docs/deformation.md
  /// "Decisions"). The thesis' radius is fixed at 1.1 x the basis' mean edge, so a contracting
  /// mesh soon has non-neighbours that close and stalls. With this on, a pair's radius is the
  /// RMS of its two vertices' 1.1 x RMS edge length in M_i, at least 1.1 x the longer of their
  /// two steps and at most the thesis radius, and each step is at most the vertex's RMS edge
  /// where that is under a voxel. Default off (the thesis model).
  bool localGuardRadius = false;
  SnapMode snapUp = SnapMode::None;    ///< for vertices whose normal points up (toward smaller k)
  SnapMode snapDown = SnapMode::None;  ///< for vertices whose normal points down
  double snapFwd = 8.0;         ///< Snap Fwd Window, voxels along the direction of motion
  double snapBwd = 2.0;         ///< Snap Bwd Window, voxels against it
  int maxSteps = 1000;          ///< Run stops after this many iterations at most
  double convergence = 1e-3;    ///< Run stops once no vertex moves more than this (voxels)
  /// Fold guard, part 1 (not in the thesis; docs/deformation.md "Decisions"): forcing bound k,
  /// the projection step (eq. 3.2) is at most k x the vertex's mean adjacent edge length, so the
  /// creases of a coarse basis painted far from the target do not fold. 0 = the thesis model.
  double forcingLimit = 0.0;
  /// Fold guard, part 2: tangential relaxation tau, the in-plane part of the centring term gets
  /// weight c + tau (1 - c) instead of c; the normal part keeps eqs. 3.2-3.4. 0 = the thesis model.
  double tangentialRelaxation = 0.0;
  /// Fold guard, part 3: tangential redistribution, this many in-plane smoothing sub-steps
  /// (weight 1/2, along the normal of M_i) before each step, so vertices spread over a
  /// shrinking face fast enough instead of piling up at its contracting edges. 0 = the thesis model.
  int tangentialSubsteps = 0;
  /// All three parts are ignored with TimeOnly (a height field cannot fold) and on open borders.

  /// The fold guard values measured to wrap a whole-volume box basis cleanly (cells 2-4).
  static constexpr double kFoldGuardForcing = 0.025;
  static constexpr double kFoldGuardTangential = 1.0;
  static constexpr int kFoldGuardSubsteps = 4;
  /// Turns the fold guard on (its three parts = the values above).
  DeformParams& enableFoldGuard() {
    forcingLimit = kFoldGuardForcing;
    tangentialRelaxation = kFoldGuardTangential;
    tangentialSubsteps = kFoldGuardSubsteps;
    return *this;
  }
  DeformParams& disableFoldGuard() {
    forcingLimit = tangentialRelaxation = 0.0;
    tangentialSubsteps = 0;
    return *this;
  }
  bool foldGuard() const { return forcingLimit > 0.0 || tangentialRelaxation > 0.0 || tangentialSubsteps > 0; }

  /// Table C.2 defaults for Surface Draping (constraint TimeOnly).
  static DeformParams drapingDefaults();
  /// Throws ValueError naming the first parameter out of its range.
  void validate() const;
};

const char* toString(DeformationConstraint c);
const char* toString(SnapMode m);
/// Parse the command-line spellings ("none", "no-time", "time-only"; "none", "peak", "trough").
DeformationConstraint parseConstraint(const std::string& text);
SnapMode parseSnapMode(const std::string& text);

}  // namespace surfwrap

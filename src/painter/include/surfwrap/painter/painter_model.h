#pragma once
// The toolkit-free Mesh Painter model (thesis 3.5.1, 3.5.2; Appendix C.3). It owns the
// painted cell grid, the per-orientation slab range and current slice, the brush / eraser /
// 3D flood fill, the undo history, the onion skin and the display volume. The Qt window only
// turns mouse and key events into calls of this class (ITK-SNAP model/view split).
//
// Slice coordinates (u, v), in voxel index units of the target volume (voxel centres at
// integers), per orientation:
//   Orientation::Inline    slice normal i, slice index = i, u = j, v = k
//   Orientation::Crossline slice normal j, slice index = j, u = i, v = k
//   Orientation::Time      slice normal k, slice index = k, u = i, v = j
// 2D images (SliceMask) for an orientation are width x height = extent(u) x extent(v),
// stored row-major: value(u, v) = values[u + width * v].
//
// Slab range (thesis 3.5.2.1), per orientation, in slice indices, INCLUSIVE: the brush paints
// exactly the slices lower..upper. Painting works on whole cells, so the range always covers
// whole cell layers: `lower` is the first slice of a cell layer (a multiple of C) and `upper`
// the last slice of a cell layer (b*C + C-1), except at the volume's upper end where the last
// cell layer is partial when the slice count is not a multiple of C: there `upper` = the last
// slice (n-1). lower <= upper always (lower == upper only at C = 1 or in a one-slice partial
// layer). Users see the numbers through the Volume's AxisNumbering (fractional allowed):
// surveyNumber() / sliceFromSurvey().
//
// Threading: not thread-safe; call from one (the GUI) thread.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "surfwrap/core/classification.h"
#include "surfwrap/core/progress.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/volume.h"
#include "surfwrap/painter/basis_mesh.h"
#include "surfwrap/painter/cell_grid.h"

namespace surfwrap::painter {

enum class Orientation { Inline, Crossline, Time };  ///< slice normal along i, j, k
/// "Inline", "Crossline", "Time/Depth".
const char* orientationName(Orientation o);
/// Index axis (0 = i, 1 = j, 2 = k) of the slice normal, and of u and v.
int normalAxis(Orientation o);
int uAxis(Orientation o);
int vAxis(Orientation o);

enum class Tool { Brush, Eraser };
enum class Bound { Lower, Upper };

struct SlabRange {
  int lower = 0;  ///< first slice painted (slice index)
  int upper = 0;  ///< last slice painted (slice index, inclusive)
  bool contains(int slice) const { return slice >= lower && slice <= upper; }
  int sliceCount() const { return upper - lower + 1; }
  bool operator==(const SlabRange&) const = default;
};

/// A 2D image of one slice: width = extent along u, height = extent along v.
struct SliceMask {
  std::int64_t width = 0, height = 0;
  std::vector<std::uint8_t> values;  ///< values[u + width * v]
  std::uint8_t at(std::int64_t u, std::int64_t v) const { return values[std::size_t(u + width * v)]; }
  std::int64_t countNonZero() const;
  bool operator==(const SliceMask&) const = default;
};

/// Outcome of a paint / erase / fill call. `applied` is false when the model refused; then
/// `reason` says why in one line (e.g. the slice is out of range, the fill region is open).
struct EditResult {
  bool applied = false;
  bool outOfRange = false;        ///< the current slice was outside the slab range
  std::int64_t cellsChanged = 0;  ///< cells whose paint state changed
  CellBox dirty;                  ///< cells touched (for repainting); empty if none
  std::string reason;
};

/// What changed, for the view's repaint decisions. Bit flags.
enum ChangeFlags : std::uint32_t {
  ChangePaint = 1u << 0,       ///< painted cells changed (see Change::dirty)
  ChangeRange = 1u << 1,       ///< a slab range changed (onion skin may change too)
  ChangeSlice = 1u << 2,       ///< the current slice or orientation changed
  ChangeClassifier = 1u << 3,  ///< target ranges changed (highlighting, onion skin)
  ChangeDisplay = 1u << 4,     ///< the display volume changed
  ChangeCellSize = 1u << 5,    ///< the resolution changed (paint erased, ranges re-snapped)
  ChangeHistory = 1u << 6,     ///< canUndo / canRedo may have changed
};
struct Change {
  std::uint32_t flags = 0;
  CellBox dirty;  ///< for ChangePaint: the cells that may have changed
};
using ChangeListener = std::function<void(const Change&)>;

struct PainterOptions {
  int cellSize = 1;                                   ///< C, voxels per vertex (C.3.3.1)
  std::size_t undoMemoryLimit = 64u * 1024u * 1024u;  ///< bytes of compressed deltas kept
  std::size_t undoMaxSteps = 200;                     ///< strokes kept at most
};

class PainterModel {
 public:
  /// Holds (shares, does not copy) `target`. Initial state: orientation Time, current slice
  /// 0, every slab range = the whole volume, no classifier (no target voxels), display
  /// volume = target. Throws ValueError for an empty volume or cellSize < 1.
  explicit PainterModel(const Volume& target, int cellSize = 1);
  PainterModel(const Volume& target, const PainterOptions& options);
  ~PainterModel();
  PainterModel(const PainterModel&) = delete;
  PainterModel& operator=(const PainterModel&) = delete;

  const Volume& target() const { return target_; }
  const Dims& dims() const { return target_.dims(); }

  // ---- orientation and current slice ----
  Orientation orientation() const { return orientation_; }
  void setOrientation(Orientation o);
  /// Number of slices along the orientation's normal.
  int sliceCount(Orientation o) const;
  /// Width (extent of u) and height (extent of v) of a slice image.
  std::int64_t sliceWidth(Orientation o) const;
  std::int64_t sliceHeight(Orientation o) const;
  int currentSlice(Orientation o) const { return current_[int(o)]; }
  int currentSlice() const { return currentSlice(orientation_); }
  /// Clamps to [0, sliceCount-1]; returns the slice set.
  int setCurrentSlice(Orientation o, int slice);
  int setCurrentSlice(int slice) { return setCurrentSlice(orientation_, slice); }
  /// Is the current slice inside the slab range? (thesis 3.5.2.2: drives the in-range cues)
  bool isInRange(Orientation o) const { return range_[int(o)].contains(current_[int(o)]); }
  bool isInRange() const { return isInRange(orientation_); }

  // ---- slab range (thesis 3.5.2.1) ----
  SlabRange range(Orientation o) const { return range_[int(o)]; }
  /// Nearest valid value for a bound (see the header comment), clamped to the volume.
  int snapBound(Orientation o, Bound which, double slice) const;
  /// Snaps both bounds and sets them; returns the range set. If the snapped upper bound
  /// would fall below the lower one it becomes the end of the lower bound's cell layer.
  /// Throws ValueError if lower > upper as given (an inverted range).
  SlabRange setRange(Orientation o, double lower, double upper);
  /// Moves one bound (a slider thumb), snapped; it cannot pass the other bound (it stops at
  /// the nearest valid value on its side). Returns the range set.
  SlabRange setBound(Orientation o, Bound which, double slice);
  /// Moves one bound by `cells` cell layers (arrow keys on a selected thumb).
  SlabRange stepBound(Orientation o, Bound which, int cells);
  /// Shifts the whole range by `cells` cell layers (dragging the orange region), keeping
  /// its width where possible; stops at the volume ends.
  SlabRange shiftRange(Orientation o, int cells);
  /// Cell layers covered by the slab: [first, last] along the normal axis.
  std::pair<std::int64_t, std::int64_t> slabCells(Orientation o) const;
  /// Survey number users see for a slice index (AxisNumbering of the normal axis).
  double surveyNumber(Orientation o, double slice) const;
  double sliceFromSurvey(Orientation o, double survey) const;
  /// Slice number as text for a slider thumb, e.g. "1203" or "1203.5 ms".
  std::string sliceLabel(Orientation o, int slice) const;

  // ---- resolution ----
  int cellSize() const { return cellSize_; }
  /// Erases all paint and the undo history, re-snaps the ranges. Check paintedCellCount()
  /// first to warn the user (C.3.3.1). Throws ValueError for C < 1 or C > the smallest dim.
  void setCellSize(int cellSize);
  std::int64_t paintedCellCount() const { return cells_.count(); }
  const CellGrid& cells() const { return cells_; }
  /// Replaces the paint (e.g. loading a mask); one undoable step. Dims must match.
  void setCells(const CellGrid& cells);

  // ---- tools (thesis 3.5.1; C.3.2) ----
  /// Starts a stroke (one undo step). A dab outside a stroke is a one-dab stroke.
  void beginStroke(Tool tool = Tool::Brush);
  /// Paints (Brush) or erases (Eraser) a disc of `radius` voxels around (u,v) on the current
  /// slice of `o`, through every slice of the slab. Within a stroke the disc is swept from
  /// the previous dab position, so fast strokes leave no gaps. A cell is covered when its
  /// centre lies within `radius` of the swept segment (the cell under (u,v) always is).
  /// Out of range: changes nothing, returns applied = false, outOfRange = true.
  EditResult dab(Orientation o, double u, double v, double radius);
  /// Ends the stroke; records its compressed delta if anything changed.
  void endStroke();
  bool inStroke() const { return stroke_ != nullptr; }
  /// 3D flood fill from the cell under (u,v) on the current slice of `o`: the unpainted,
  /// face-connected region containing it inside the slab, bounded by paint and the slab
  /// ends. If that region reaches the slice border (the volume's sides across the slice)
  /// nothing is filled and `reason` says so; also refused on paint or out of range.
  EditResult floodFill(Orientation o, double u, double v, Progress* progress = nullptr);

  // ---- undo / redo (per stroke, compressed XOR deltas, memory capped) ----
  bool canUndo() const;
  bool canRedo() const;
  bool undo();
  bool redo();
  void clearHistory();
  std::size_t undoSteps() const;
  std::size_t undoMemoryBytes() const;
  void setUndoMemoryLimit(std::size_t bytes);

  // ---- target voxels and onion skin (C.3.1.2) ----
  void setClassifier(const Classifier& classifier);
  void clearClassifier();
  const std::optional<Classifier>& classifier() const { return classifier_; }
  /// Target labels of a slice: 0 background, 1 first range, 2 second range only.
  /// All zero when no classifier is set.
  SliceMask sliceTargets(Orientation o, int slice) const;
  /// Onion skin: 1 where any slice of the slab has a target voxel at (u,v), else 0.
  /// Kept incrementally: moving a bound costs only the slices added or removed.
  const SliceMask& onionSkin(Orientation o);
  /// The same, recomputed from scratch (tests, benchmarks).
  SliceMask onionSkinRecomputed(Orientation o) const;

  // ---- display volume (C.3.1.2) ----
  /// Throws ValueError if the dims differ from the target's (the model is unchanged).
  void setDisplayVolume(const Volume& display);
  void resetDisplayVolume();  ///< back to the target volume
  const Volume& displayVolume() const { return display_; }
  /// Display volume values of a slice as float, values[u + width*v].
  std::vector<float> displaySlice(Orientation o, int slice) const;

  // ---- paint for display and output ----
  /// 1 where the voxel's cell is painted, at voxel resolution (width x height of the slice).
  SliceMask sliceCells(Orientation o, int slice) const;
  /// uint8 label volume on the target's grid (1 = painted voxel; all zero when nothing is
  /// painted). Same transform and numbering as the target.
  Volume cellsToMask() const;
  /// The basis mesh of the paint (see basis_mesh.h). Throws ValueError "nothing is painted".
  TriMesh buildBasisMesh(BasisMeshReport* report = nullptr, Progress* progress = nullptr) const;

  // ---- change notification ----
  /// Incremented on every change; the view can compare it instead of listening.
  std::uint64_t version() const { return version_; }
  /// Returns an id for removeListener. Listeners are called synchronously after a change.
  int addListener(ChangeListener listener);
  void removeListener(int id);

 private:
  struct Stroke;
  struct History;
  struct OnionState;

  void notify(std::uint32_t flags, const CellBox& dirty = {});
  void resetRanges();
  std::int64_t cellLayers(Orientation o) const;
  void recordDelta(std::unique_ptr<Stroke> stroke);

  Volume target_;
  Volume display_;
  PainterOptions options_;
  int cellSize_ = 1;
  CellGrid cells_;
  Orientation orientation_ = Orientation::Time;
  int current_[3] = {0, 0, 0};
  SlabRange range_[3];
  std::optional<Classifier> classifier_;
  std::unique_ptr<Stroke> stroke_;
  std::unique_ptr<History> history_;
  std::unique_ptr<OnionState> onion_[3];
  std::uint64_t version_ = 0;
  std::vector<std::pair<int, ChangeListener>> listeners_;
  int nextListenerId_ = 1;
};

}  // namespace surfwrap::painter

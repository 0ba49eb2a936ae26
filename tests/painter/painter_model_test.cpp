// PainterModel: slab rules (thesis 3.5.2.1), tools, undo, onion skin, display volume (C.3).
#include "surfwrap/painter/painter_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "surfwrap/core/trimesh.h"

using namespace surfwrap;
using namespace surfwrap::painter;

namespace {

Volume makeVolume(Dims d, std::uint32_t seed = 1) {
  Volume v(d, VoxelType::Int16);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> val(0, 99);
  for (std::int64_t i = 0; i < v.voxelCount(); ++i) v.setValue(i, val(rng));
  return v;
}

// Paints a closed ring (annulus) of cells on the Time slab by dabbing around a circle.
void paintRing(PainterModel& m, double cu, double cv, double radius, double width) {
  m.beginStroke(Tool::Brush);
  for (int s = 0; s <= 72; ++s) {
    const double t = 2.0 * M_PI * s / 72.0;
    m.dab(Orientation::Time, cu + radius * std::cos(t), cv + radius * std::sin(t), width);
  }
  m.endStroke();
}

}  // namespace

TEST(SlabRange, BoundsSnapToTheCellGridWithAPartialLastLayer) {
  const Volume vol(Dims{8, 8, 10}, VoxelType::UInt8);  // 10 slices at C=4: layers 0-3, 4-7, 8-9
  PainterModel m(vol, 4);
  EXPECT_EQ(m.range(Orientation::Time), (SlabRange{0, 9}));  // whole volume at start
  EXPECT_EQ(m.snapBound(Orientation::Time, Bound::Lower, 5.0), 4);
  EXPECT_EQ(m.snapBound(Orientation::Time, Bound::Lower, 6.1), 8);
  EXPECT_EQ(m.snapBound(Orientation::Time, Bound::Upper, 6.0), 7);
  EXPECT_EQ(m.snapBound(Orientation::Time, Bound::Upper, 8.2), 9);  // the last slice, not 11
  EXPECT_EQ(m.snapBound(Orientation::Time, Bound::Upper, 50.0), 9);
  EXPECT_EQ(m.snapBound(Orientation::Time, Bound::Lower, 50.0), 8);
  EXPECT_EQ(m.snapBound(Orientation::Time, Bound::Lower, -3.0), 0);
  EXPECT_EQ(m.setRange(Orientation::Time, 5, 8.6), (SlabRange{4, 9}));
  EXPECT_EQ(m.slabCells(Orientation::Time), (std::pair<std::int64_t, std::int64_t>{1, 2}));
  // Both bounds in one layer: the range is that whole layer, lower <= upper.
  EXPECT_EQ(m.setRange(Orientation::Time, 5, 5), (SlabRange{4, 7}));
  EXPECT_EQ(m.setRange(Orientation::Time, 9, 9), (SlabRange{8, 9}));
  EXPECT_THROW(m.setRange(Orientation::Time, 8, 2), ValueError);
  EXPECT_EQ(m.range(Orientation::Time), (SlabRange{8, 9}));  // refused: unchanged
  // The other orientations have their own ranges (8 slices = two whole layers).
  EXPECT_EQ(m.range(Orientation::Inline), (SlabRange{0, 7}));
  EXPECT_EQ(m.setRange(Orientation::Inline, 4, 7), (SlabRange{4, 7}));

  const Volume even(Dims{8, 8, 12}, VoxelType::UInt8);
  PainterModel e(even, 4);
  EXPECT_EQ(e.range(Orientation::Time), (SlabRange{0, 11}));
  EXPECT_EQ(e.snapBound(Orientation::Time, Bound::Upper, 10.4), 11);
}

TEST(SlabRange, OneSlicePartialLastLayer) {
  const Volume vol(Dims{4, 4, 9}, VoxelType::UInt8);  // 9 slices at C=4: layers 0-3, 4-7, 8
  PainterModel m(vol, 4);
  EXPECT_EQ(m.range(Orientation::Time), (SlabRange{0, 8}));
  EXPECT_EQ(m.setRange(Orientation::Time, 8, 8), (SlabRange{8, 8}));  // lower == upper
  m.setCurrentSlice(Orientation::Time, 8);
  EXPECT_TRUE(m.isInRange());
  m.setOrientation(Orientation::Time);
  EXPECT_TRUE(m.dab(Orientation::Time, 1, 1, 0.0).applied);
  EXPECT_TRUE(m.cells().get(0, 0, 2));
  EXPECT_EQ(m.paintedCellCount(), 1);
  const MeshStats s = computeMeshStats(m.buildBasisMesh());
  EXPECT_DOUBLE_EQ(s.boundsMin.z, 7.5);
  EXPECT_DOUBLE_EQ(s.boundsMax.z, 8.5);  // one slice thick, inside the volume
  EXPECT_NEAR(s.signedVolume, 16.0, 1e-9);
  EXPECT_THROW(m.setCellSize(10), ValueError);  // larger than every dimension
}

TEST(SlabRange, ThumbsCannotCrossAndStepByCells) {
  const Volume vol(Dims{4, 4, 22}, VoxelType::UInt8);
  PainterModel m(vol, 4);  // layers 0..5, last one 20-21
  m.setRange(Orientation::Time, 8, 15);
  EXPECT_EQ(m.setBound(Orientation::Time, Bound::Lower, 18), (SlabRange{12, 15}));  // stops at upper's layer
  EXPECT_EQ(m.setBound(Orientation::Time, Bound::Upper, 2), (SlabRange{12, 15}));
  EXPECT_EQ(m.stepBound(Orientation::Time, Bound::Upper, 1), (SlabRange{12, 19}));
  EXPECT_EQ(m.stepBound(Orientation::Time, Bound::Upper, 5), (SlabRange{12, 21}));
  EXPECT_EQ(m.stepBound(Orientation::Time, Bound::Lower, 9), (SlabRange{20, 21}));
  EXPECT_EQ(m.stepBound(Orientation::Time, Bound::Lower, -2), (SlabRange{12, 21}));
  EXPECT_EQ(m.shiftRange(Orientation::Time, -1), (SlabRange{8, 19}));
  EXPECT_EQ(m.shiftRange(Orientation::Time, -10), (SlabRange{0, 11}));  // keeps its width
  EXPECT_EQ(m.shiftRange(Orientation::Time, 10), (SlabRange{12, 21}));
}

TEST(SlabRange, SurveyNumbersAndInRange) {
  Volume vol(Dims{4, 4, 20}, VoxelType::UInt8);
  vol.axes()[2] = AxisNumbering{1000.0, 2.5, "Time", "ms"};
  vol.axes()[0] = AxisNumbering{301.0, 1.0, "Inline", ""};
  PainterModel m(vol, 2);
  EXPECT_EQ(m.sliceLabel(Orientation::Time, 3), "1007.5 ms");
  EXPECT_EQ(m.sliceLabel(Orientation::Inline, 2), "303");
  EXPECT_DOUBLE_EQ(m.surveyNumber(Orientation::Time, 4), 1010.0);
  EXPECT_DOUBLE_EQ(m.sliceFromSurvey(Orientation::Time, 1010.0), 4.0);
  m.setRange(Orientation::Time, m.sliceFromSurvey(Orientation::Time, 1010.0),
             m.sliceFromSurvey(Orientation::Time, 1017.5));
  EXPECT_EQ(m.range(Orientation::Time), (SlabRange{4, 7}));
  m.setCurrentSlice(Orientation::Time, 7);
  EXPECT_TRUE(m.isInRange(Orientation::Time));
  m.setCurrentSlice(Orientation::Time, 8);
  EXPECT_FALSE(m.isInRange(Orientation::Time));
  EXPECT_EQ(m.setCurrentSlice(Orientation::Time, 99), 19);  // clamped
}

TEST(PainterModel, BrushPaintsTheSlabOnlyWithUVPerOrientation) {
  const Volume vol(Dims{20, 16, 12}, VoxelType::UInt8);
  PainterModel m(vol, 1);
  m.setRange(Orientation::Time, 3, 5);
  m.setCurrentSlice(Orientation::Time, 4);
  const EditResult r = m.dab(Orientation::Time, 10, 7, 0.0);  // tiny brush: the cell under the cursor
  EXPECT_TRUE(r.applied);
  EXPECT_EQ(r.cellsChanged, 3);
  for (int k = 0; k < 12; ++k) EXPECT_EQ(m.cells().get(10, 7, k), k >= 3 && k <= 5) << k;
  // Inline: u = j, v = k, slab along i.
  m.setRange(Orientation::Inline, 0, 1);
  m.setCurrentSlice(Orientation::Inline, 0);
  m.dab(Orientation::Inline, 2, 9, 0.0);
  EXPECT_TRUE(m.cells().get(0, 2, 9));
  EXPECT_TRUE(m.cells().get(1, 2, 9));
  EXPECT_FALSE(m.cells().get(2, 2, 9));
  // Crossline: u = i, v = k, slab along j.
  m.setRange(Orientation::Crossline, 15, 15);
  m.setCurrentSlice(Orientation::Crossline, 15);
  m.dab(Orientation::Crossline, 19, 11, 0.0);
  EXPECT_TRUE(m.cells().get(19, 15, 11));
  EXPECT_EQ(m.paintedCellCount(), 3 + 2 + 1);
}

TEST(PainterModel, BrushDiscHasTheRadiusAsked) {
  const Volume vol(Dims{64, 64, 4}, VoxelType::UInt8);
  PainterModel m(vol, 1);
  m.setRange(Orientation::Time, 0, 0);
  m.dab(Orientation::Time, 32, 32, 10.0);
  // Cells whose centre is within 10 voxels: the lattice-point count of a disc of radius 10.
  std::int64_t expect = 0;
  for (int a = -10; a <= 10; ++a)
    for (int b = -10; b <= 10; ++b) expect += a * a + b * b <= 100;
  EXPECT_EQ(m.paintedCellCount(), expect);
  const SliceMask s = m.sliceCells(Orientation::Time, 0);
  EXPECT_EQ(s.countNonZero(), expect);
  EXPECT_EQ(s.at(42, 32), 1);
  EXPECT_EQ(s.at(43, 32), 0);
}

TEST(PainterModel, SliceCellsMatchTheGridInEveryOrientation) {
  const Volume vol(Dims{21, 19, 17}, VoxelType::UInt8);
  PainterModel m(vol, 3);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> pos(0.0, 20.0);
  for (int d = 0; d < 6; ++d) {
    m.setCurrentSlice(Orientation(d % 3), 7);
    m.dab(Orientation(d % 3), pos(rng), pos(rng) * 0.8, 3.0);
  }
  for (Orientation o : {Orientation::Inline, Orientation::Crossline, Orientation::Time})
    for (int s = 0; s < m.sliceCount(o); ++s) {
      const SliceMask cellsMask = m.sliceCells(o, s);
      for (std::int64_t v = 0; v < cellsMask.height; ++v)
        for (std::int64_t u = 0; u < cellsMask.width; ++u) {
          std::int64_t p[3];
          p[uAxis(o)] = u / 3, p[vAxis(o)] = v / 3, p[normalAxis(o)] = s / 3;
          ASSERT_EQ(cellsMask.at(u, v) != 0, m.cells().get(p[0], p[1], p[2])) << orientationName(o) << " " << s;
        }
    }
}

TEST(PainterModel, FastStrokesLeaveNoGaps) {
  const Volume vol(Dims{100, 20, 2}, VoxelType::UInt8);
  PainterModel m(vol, 1);
  m.beginStroke(Tool::Brush);
  m.dab(Orientation::Time, 5, 10, 2.0);
  m.dab(Orientation::Time, 90, 10, 2.0);  // one mouse event far away
  m.endStroke();
  for (int i = 5; i <= 90; ++i) EXPECT_TRUE(m.cells().get(i, 10, 0)) << i;
  // Separate strokes do not join.
  PainterModel m2(vol, 1);
  m2.dab(Orientation::Time, 5, 10, 2.0);
  m2.dab(Orientation::Time, 90, 10, 2.0);
  EXPECT_FALSE(m2.cells().get(50, 10, 0));
}

TEST(PainterModel, EraserRemovesPaint) {
  const Volume vol(Dims{40, 40, 6}, VoxelType::UInt8);
  PainterModel m(vol, 2);
  m.dab(Orientation::Time, 20, 20, 10.0);
  const std::int64_t painted = m.paintedCellCount();
  m.beginStroke(Tool::Eraser);
  const EditResult r = m.dab(Orientation::Time, 20, 20, 4.0);
  m.endStroke();
  EXPECT_GT(r.cellsChanged, 0);
  EXPECT_EQ(m.paintedCellCount(), painted - r.cellsChanged);
  EXPECT_FALSE(m.cells().get(10, 10, 0));
  EXPECT_TRUE(m.cells().get(10, 6, 0));
}

TEST(PainterModel, PaintingOutOfRangeChangesNothing) {
  const Volume vol(Dims{20, 20, 20}, VoxelType::UInt8);
  PainterModel m(vol, 1);
  m.setRange(Orientation::Time, 5, 9);
  m.setCurrentSlice(Orientation::Time, 12);
  int calls = 0;
  m.addListener([&](const Change& c) { calls += (c.flags & ChangePaint) != 0; });
  const std::uint64_t version = m.version();
  const EditResult r = m.dab(Orientation::Time, 10, 10, 5.0);
  EXPECT_FALSE(r.applied);
  EXPECT_TRUE(r.outOfRange);
  EXPECT_NE(r.reason.find("outside the brush range"), std::string::npos);
  const EditResult f = m.floodFill(Orientation::Time, 10, 10);
  EXPECT_FALSE(f.applied);
  EXPECT_TRUE(f.outOfRange);
  EXPECT_EQ(m.paintedCellCount(), 0);
  EXPECT_FALSE(m.canUndo());
  EXPECT_EQ(calls, 0);
  EXPECT_EQ(m.version(), version);
}

TEST(PainterModel, FloodFillFillsAClosedRegionInsideTheSlab) {
  const Volume vol(Dims{40, 40, 10}, VoxelType::UInt8);
  PainterModel m(vol, 1);
  m.setRange(Orientation::Time, 2, 4);
  m.setCurrentSlice(Orientation::Time, 3);
  paintRing(m, 20, 20, 10, 1.5);
  const std::int64_t ring = m.paintedCellCount();
  ASSERT_FALSE(m.cells().get(20, 20, 3));
  const EditResult r = m.floodFill(Orientation::Time, 20, 20);
  ASSERT_TRUE(r.applied) << r.reason;
  EXPECT_EQ(m.paintedCellCount(), ring + r.cellsChanged);
  EXPECT_EQ(r.cellsChanged % 3, 0);  // same interior on each of the 3 slab slices
  for (int k = 0; k < 10; ++k) EXPECT_EQ(m.cells().get(20, 20, k), k >= 2 && k <= 4) << k;
  EXPECT_FALSE(m.cells().get(1, 1, 3));  // outside the ring stays unpainted
  // One undo step removes the fill, not the ring.
  EXPECT_TRUE(m.undo());
  EXPECT_EQ(m.paintedCellCount(), ring);
  // Filling on paint is refused.
  const EditResult onPaint = m.floodFill(Orientation::Time, 30, 20);
  EXPECT_FALSE(onPaint.applied);
  EXPECT_FALSE(onPaint.reason.empty());
}

TEST(PainterModel, FloodFillRefusesAnOpenRegion) {
  const Volume vol(Dims{40, 40, 6}, VoxelType::UInt8);
  PainterModel m(vol, 1);
  // A ring with a gap: erase a notch through it.
  paintRing(m, 20, 20, 10, 1.5);
  m.beginStroke(Tool::Eraser);
  m.dab(Orientation::Time, 30, 20, 2.5);
  m.endStroke();
  const CellGrid before = m.cells();
  const std::size_t steps = m.undoSteps();
  const EditResult r = m.floodFill(Orientation::Time, 20, 20);
  EXPECT_FALSE(r.applied);
  EXPECT_NE(r.reason.find("open"), std::string::npos);
  EXPECT_TRUE(m.cells() == before);
  EXPECT_EQ(m.undoSteps(), steps);
  // An empty slice is open everywhere.
  PainterModel e(vol, 2);
  EXPECT_FALSE(e.floodFill(Orientation::Inline, 10, 3).applied);
  EXPECT_EQ(e.paintedCellCount(), 0);
}

TEST(PainterModel, FloodFillIsThreeDimensional) {
  // A closed box drawn on the Time slab with walls all round, but its lid only on slice 4:
  // a fill from slice 2 spreads up the slab to slice 3 and stops at the paint on slice 4.
  const Volume vol(Dims{20, 20, 8}, VoxelType::UInt8);
  PainterModel m(vol, 1);
  m.setRange(Orientation::Time, 1, 4);
  m.setCurrentSlice(Orientation::Time, 1);
  const double walls[4][4] = {{5, 5, 15, 5}, {15, 5, 15, 15}, {15, 15, 5, 15}, {5, 15, 5, 5}};
  for (const auto& w : walls) {  // one stroke per wall: the stroke joins its two dabs
    m.beginStroke(Tool::Brush);
    m.dab(Orientation::Time, w[0], w[1], 0);
    m.dab(Orientation::Time, w[2], w[3], 0);
    m.endStroke();
  }
  EXPECT_TRUE(m.cells().get(10, 5, 4));
  EXPECT_FALSE(m.cells().get(10, 6, 4));
  m.setRange(Orientation::Time, 1, 1);
  m.dab(Orientation::Time, 10, 10, 3.0);  // a plug on slice 1 only
  m.setRange(Orientation::Time, 1, 4);
  m.setCurrentSlice(Orientation::Time, 3);
  const EditResult r = m.floodFill(Orientation::Time, 7, 7);
  ASSERT_TRUE(r.applied) << r.reason;
  EXPECT_TRUE(m.cells().get(10, 10, 2));  // reached above the plug through slices 2..4
  EXPECT_TRUE(m.cells().get(7, 7, 1));    // around the plug on slice 1
  EXPECT_FALSE(m.cells().get(7, 7, 0));   // not past the slab
  EXPECT_FALSE(m.cells().get(7, 7, 5));
}

TEST(PainterModel, UndoRedoRestoresCellsExactly) {
  const Volume vol(Dims{50, 40, 30}, VoxelType::UInt8);
  PainterModel m(vol, 2);
  std::vector<CellGrid> states{m.cells()};
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> pos(0.0, 45.0);
  for (int s = 0; s < 6; ++s) {
    m.setCurrentSlice(Orientation(s % 3), 10);
    m.beginStroke(s % 3 == 2 ? Tool::Eraser : Tool::Brush);
    for (int d = 0; d < 4; ++d) m.dab(Orientation(s % 3), pos(rng) * 0.8, pos(rng) * 0.6, 5.0);
    m.endStroke();
    states.push_back(m.cells());
  }
  EXPECT_EQ(m.undoSteps(), 6u);
  for (int s = 5; s >= 0; --s) {
    ASSERT_TRUE(m.undo());
    EXPECT_TRUE(m.cells() == states[std::size_t(s)]) << "after undo to state " << s;
  }
  EXPECT_FALSE(m.canUndo());
  EXPECT_FALSE(m.undo());
  for (int s = 1; s <= 6; ++s) {
    ASSERT_TRUE(m.redo());
    EXPECT_TRUE(m.cells() == states[std::size_t(s)]);
  }
  EXPECT_FALSE(m.canRedo());
  // A new stroke after an undo drops the redo branch.
  m.undo();
  m.dab(Orientation::Time, 3, 3, 2.0);
  EXPECT_FALSE(m.canRedo());
}

TEST(PainterModel, UndoHistoryIsCompressedAndCapped) {
  const Volume vol(Dims{200, 200, 100}, VoxelType::UInt8);
  PainterModel m(vol, 1);
  m.setCurrentSlice(Orientation::Time, 50);
  m.dab(Orientation::Time, 100, 100, 20.0);  // ~1250 cells x 100 slices painted
  const std::size_t oneStep = m.undoMemoryBytes();
  EXPECT_GT(oneStep, 0u);
  EXPECT_LT(oneStep, 200u * 200 * 100 / 8 / 4);  // far below a full bit copy of the grid
  m.setUndoMemoryLimit(oneStep * 3 + oneStep / 2);
  for (int s = 0; s < 8; ++s) m.dab(Orientation::Time, 20.0 + 20 * s, 30, 20.0);
  EXPECT_LE(m.undoMemoryBytes(), oneStep * 3 + oneStep / 2);
  EXPECT_LT(m.undoSteps(), 9u);
  EXPECT_GT(m.undoSteps(), 0u);
}

TEST(PainterModel, ChangingTheCellSizeErasesThePaint) {
  const Volume vol(Dims{30, 30, 30}, VoxelType::UInt8);
  PainterModel m(vol, 1);
  m.setRange(Orientation::Time, 3, 12);
  m.setCurrentSlice(Orientation::Time, 5);
  m.dab(Orientation::Time, 10, 10, 4.0);
  EXPECT_GT(m.paintedCellCount(), 0);  // what the caller checks before warning
  std::uint32_t flags = 0;
  m.addListener([&](const Change& c) { flags |= c.flags; });
  m.setCellSize(4);
  EXPECT_EQ(m.paintedCellCount(), 0);
  EXPECT_FALSE(m.canUndo());
  EXPECT_EQ(m.cells().dims(), (Dims{8, 8, 8}));
  EXPECT_EQ(m.range(Orientation::Time), (SlabRange{4, 11}));  // re-snapped to the new grid
  EXPECT_TRUE(flags & ChangeCellSize);
  EXPECT_THROW(m.setCellSize(0), ValueError);
  EXPECT_EQ(m.cellSize(), 4);
}

TEST(PainterModel, OnionSkinIncrementalEqualsRecomputed) {
  const Volume vol = makeVolume(Dims{23, 17, 31}, 5);
  PainterModel m(vol, 1);
  m.setClassifier(Classifier(TargetRange{0, 4}, TargetRange{97, 99}));
  for (Orientation o : {Orientation::Inline, Orientation::Crossline, Orientation::Time}) {
    m.setRange(o, 2, 6);
    EXPECT_EQ(m.onionSkin(o), m.onionSkinRecomputed(o));
    std::mt19937 rng(int(o) + 11);
    std::uniform_int_distribution<int> step(-2, 2), which(0, 2);
    for (int s = 0; s < 40; ++s) {
      const int w = which(rng);
      if (w == 0)
        m.stepBound(o, Bound::Lower, step(rng));
      else if (w == 1)
        m.stepBound(o, Bound::Upper, step(rng));
      else
        m.shiftRange(o, step(rng));
      ASSERT_EQ(m.onionSkin(o), m.onionSkinRecomputed(o)) << orientationName(o) << " step " << s;
    }
  }
  // The composite is the union over the slab: check one pixel by hand.
  m.setRange(Orientation::Time, 0, 30);
  const SliceMask& skin = m.onionSkin(Orientation::Time);
  bool any = false;
  for (int k = 0; k < 31; ++k) {
    const double v = vol.value(5, 6, k);
    any |= v <= 4 || v >= 97;
  }
  EXPECT_EQ(skin.at(5, 6), any ? 1 : 0);
  m.clearClassifier();
  EXPECT_EQ(m.onionSkin(Orientation::Time).countNonZero(), 0);
}

TEST(PainterModel, SliceTargetsUseBothRanges) {
  Volume vol(Dims{3, 2, 2}, VoxelType::Float32);
  vol.setValue(0, 0, 1, 1.0);
  vol.setValue(1, 0, 1, 5.0);
  vol.setValue(2, 0, 1, std::nan(""));
  PainterModel m(vol, 1);
  EXPECT_EQ(m.sliceTargets(Orientation::Time, 1).countNonZero(), 0);  // no classifier yet
  m.setClassifier(Classifier(TargetRange{0.5, 1.5}, TargetRange{4, 6}));
  const SliceMask t = m.sliceTargets(Orientation::Time, 1);
  EXPECT_EQ(t.width, 3);
  EXPECT_EQ(t.at(0, 0), 1);
  EXPECT_EQ(t.at(1, 0), 2);
  EXPECT_EQ(t.at(2, 0), 0);
  EXPECT_THROW(m.sliceTargets(Orientation::Time, 2), ValueError);
}

TEST(PainterModel, DisplayVolumeMustMatchTheTarget) {
  const Volume vol = makeVolume(Dims{10, 8, 6});
  PainterModel m(vol, 1);
  const Volume other = makeVolume(Dims{10, 8, 7}, 2);
  try {
    m.setDisplayVolume(other);
    FAIL() << "expected ValueError";
  } catch (const ValueError& e) {
    EXPECT_NE(std::string(e.what()).find("same dimensions"), std::string::npos);
  }
  EXPECT_EQ(m.displayVolume().dims(), vol.dims());
  EXPECT_EQ(m.displaySlice(Orientation::Crossline, 3)[2 + 10 * 4], float(vol.value(2, 3, 4)));
  const Volume same = makeVolume(Dims{10, 8, 6}, 9);
  m.setDisplayVolume(same);
  EXPECT_EQ(m.displaySlice(Orientation::Inline, 1)[3 + 8 * 2], float(same.value(1, 3, 2)));
  m.resetDisplayVolume();
  EXPECT_EQ(m.displaySlice(Orientation::Inline, 1)[3 + 8 * 2], float(vol.value(1, 3, 2)));
}

TEST(PainterModel, CellsToMaskAndBasisMeshAgree) {
  const Volume vol(Dims{21, 18, 15}, VoxelType::UInt8);
  PainterModel m(vol, 4);  // partial last cells on every axis
  m.setRange(Orientation::Time, 8, 14);
  m.setCurrentSlice(Orientation::Time, 10);
  m.dab(Orientation::Time, 17, 14, 6.0);
  const Volume mask = m.cellsToMask();
  std::int64_t voxels = 0;
  for (std::int64_t i = 0; i < mask.voxelCount(); ++i) voxels += mask.value(i) != 0;
  BasisMeshReport rep;
  const TriMesh mesh = m.buildBasisMesh(&rep);
  const MeshStats s = computeMeshStats(mesh);
  EXPECT_EQ(s.borderEdges, 0u);
  EXPECT_EQ(s.nonManifoldEdges, 0u);
  EXPECT_NEAR(s.signedVolume, double(voxels), 1e-6);
  EXPECT_LE(s.boundsMax.x, 20.5);
  EXPECT_DOUBLE_EQ(s.boundsMax.z, 14.5);
  // Mask -> cells reproduces the paint.
  EXPECT_TRUE(cellsFromMask(mask, 4) == m.cells());
  PainterModel empty(vol, 4);
  EXPECT_THROW(empty.buildBasisMesh(), ValueError);
}

TEST(PainterModel, SetCellsIsUndoable) {
  const Volume vol(Dims{16, 16, 16}, VoxelType::UInt8);
  PainterModel m(vol, 2);
  m.dab(Orientation::Time, 4, 4, 2.0);
  const CellGrid before = m.cells();
  CellGrid g(m.cells().dims());
  g.set(7, 7, 7, true);
  m.setCells(g);
  EXPECT_TRUE(m.cells() == g);
  m.undo();
  EXPECT_TRUE(m.cells() == before);
  EXPECT_THROW(m.setCells(CellGrid({3, 3, 3})), ValueError);
}

TEST(PainterModel, RefusesEmptyTargetAndBadCellSize) {
  EXPECT_THROW(PainterModel(Volume(), 1), ValueError);
  EXPECT_THROW(PainterModel(Volume(Dims{2, 2, 2}, VoxelType::UInt8), 0), ValueError);
}

TEST(PainterModel, FloodFillMatchesABreadthFirstReference) {
  // Random paint with pockets; every fill is compared with a plain 6-connected BFS.
  const Volume vol(Dims{14, 12, 10}, VoxelType::UInt8);
  int filledCases = 0, refusedCases = 0;
  for (std::uint32_t seed = 1; seed <= 40; ++seed) {
    PainterModel m(vol, 1);
    std::mt19937 rng(seed);
    std::bernoulli_distribution paint(0.62);
    CellGrid g(m.cells().dims());
    for (int k = 0; k < 10; ++k)
      for (int j = 0; j < 12; ++j)
        for (int i = 0; i < 14; ++i)
          if (paint(rng)) g.set(i, j, k, true);
    m.setCells(g);
    const Orientation o = Orientation(seed % 3);
    const int n = m.sliceCount(o);
    std::uniform_int_distribution<int> sl(0, n - 1);
    int lo = sl(rng), hi = sl(rng);
    if (lo > hi) std::swap(lo, hi);
    m.setRange(o, lo, hi);
    m.setCurrentSlice(o, lo);
    const int ua = uAxis(o), va = vAxis(o), na = normalAxis(o);
    const std::int64_t W = m.sliceWidth(o), H = m.sliceHeight(o);
    // A random unpainted start cell on the current slice.
    std::uniform_int_distribution<int> uu(0, int(W) - 1), vv(0, int(H) - 1);
    std::int64_t su = -1, sv = -1;
    for (int t = 0; t < 200 && su < 0; ++t) {
      const int u = uu(rng), v = vv(rng);
      std::int64_t p[3];
      p[ua] = u, p[va] = v, p[na] = lo;
      if (!g.get(p[0], p[1], p[2])) su = u, sv = v;
    }
    if (su < 0) continue;
    // Reference BFS.
    std::vector<std::array<std::int64_t, 3>> stack{{su, sv, lo}}, region;
    std::set<std::array<std::int64_t, 3>> seen{{su, sv, lo}};
    bool leaks = false;
    while (!stack.empty()) {
      const auto c = stack.back();
      stack.pop_back();
      region.push_back(c);
      if (c[0] == 0 || c[1] == 0 || c[0] == W - 1 || c[1] == H - 1) leaks = true;
      const std::int64_t d[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
      for (const auto& dd : d) {
        const std::array<std::int64_t, 3> q{c[0] + dd[0], c[1] + dd[1], c[2] + dd[2]};
        if (q[0] < 0 || q[1] < 0 || q[0] >= W || q[1] >= H || q[2] < lo || q[2] > hi) continue;
        std::int64_t p[3];
        p[ua] = q[0], p[va] = q[1], p[na] = q[2];
        if (g.get(p[0], p[1], p[2]) || !seen.insert(q).second) continue;
        stack.push_back(q);
      }
    }
    const EditResult r = m.floodFill(o, double(su), double(sv));
    SCOPED_TRACE("seed " + std::to_string(seed));
    if (leaks) {
      ++refusedCases;
      EXPECT_FALSE(r.applied);
      EXPECT_TRUE(m.cells() == g);
    } else {
      ++filledCases;
      ASSERT_TRUE(r.applied) << r.reason;
      EXPECT_EQ(r.cellsChanged, std::int64_t(region.size()));
      CellGrid expect = g;
      for (const auto& c : region) {
        std::int64_t p[3];
        p[ua] = c[0], p[va] = c[1], p[na] = c[2];
        expect.set(p[0], p[1], p[2], true);
      }
      EXPECT_TRUE(m.cells() == expect);
    }
  }
  EXPECT_GT(filledCases, 3);
  EXPECT_GT(refusedCases, 3);
}

TEST(PainterModel, ListenersGetWhatChanged) {
  const Volume vol(Dims{16, 16, 16}, VoxelType::UInt8);
  PainterModel m(vol, 2);
  std::vector<Change> seen;
  const int id = m.addListener([&](const Change& c) { seen.push_back(c); });
  m.setCurrentSlice(Orientation::Time, 3);
  m.dab(Orientation::Time, 6, 6, 0.0);
  ASSERT_GE(seen.size(), 2u);
  EXPECT_TRUE(seen[0].flags & ChangeSlice);
  EXPECT_TRUE(seen[1].flags & ChangePaint);
  EXPECT_EQ(seen[1].dirty.lo[2], 0);  // the whole slab: cell layers 0..7
  EXPECT_EQ(seen[1].dirty.hi[2], 7);
  EXPECT_LE(seen[1].dirty.lo[0], 3);
  EXPECT_GE(seen[1].dirty.hi[0], 3);
  m.setRange(Orientation::Time, 4, 9);
  EXPECT_TRUE(seen.back().flags & ChangeRange);
  m.removeListener(id);
  const std::size_t n = seen.size();
  m.undo();
  EXPECT_EQ(seen.size(), n);
}

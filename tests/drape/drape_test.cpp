// Surface Draping end to end on the synthetic faulted horizon (thesis 2.2, 3.5.3, 3.6.2,
// C.4): picks a few samples above the event on every 10th inline -> Point Set Infill ->
// open basis mesh -> the same WrapSession as Surface Wrapping with the Table C.2 defaults
// -> snapped to the trough -> single-Z output compared column by column with the truth.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "surfwrap/core/synth.h"
#include "surfwrap/core/zgrid.h"
#include "surfwrap/deform/params.h"
#include "surfwrap/deform/wrap_session.h"
#include "surfwrap/painter/infill.h"
#include "surfwrap/painter/zgrid_mesh.h"

using namespace surfwrap;

namespace {

struct DrapeFixture : ::testing::Test {
  static void SetUpTestSuite() {
    synth = new SynthVolume(makeSynthetic("faulted-horizon"));
    truth = new ZGrid(synth->volume.nx(), synth->volume.ny(), synth->horizonK);
  }
  static void TearDownTestSuite() {
    delete synth;
    delete truth;
    synth = nullptr;
    truth = nullptr;
  }
  static SynthVolume* synth;
  static ZGrid* truth;
};
SynthVolume* DrapeFixture::synth = nullptr;
ZGrid* DrapeFixture::truth = nullptr;

/// What an interpreter clicks on an inline: a point every 4th trace `offset` samples above
/// the event, and one on each side of a fault crossing the line (a jump of > 3 samples
/// between neighbouring traces), plus the first and last trace.
std::vector<glm::dvec3> pickInlines(const ZGrid& truth, int every, double offset) {
  std::vector<glm::dvec3> picks;
  std::vector<std::int64_t> lines;
  for (std::int64_t i = 0; i < truth.nx(); i += every) lines.push_back(i);
  if (lines.back() != truth.nx() - 1) lines.push_back(truth.nx() - 1);
  for (std::int64_t i : lines)
    for (std::int64_t j = 0; j < truth.ny(); ++j) {
      const bool fault = (j + 1 < truth.ny() && std::abs(truth.at(i, j + 1) - truth.at(i, j)) > 3.0f) ||
                         (j > 0 && std::abs(truth.at(i, j) - truth.at(i, j - 1)) > 3.0f);
      if (j % 4 == 0 || j == truth.ny() - 1 || fault) picks.emplace_back(double(i), double(j), truth.at(i, j) - offset);
    }
  return picks;
}

struct DrapeResult {
  ZGrid basis, draped;
  MeshToZGridInfo info;
  RunSummary run;
  std::size_t vertices = 0;
};

DrapeResult drape(const SynthVolume& s, const ZGrid& basis, SnapMode snap) {
  DrapeResult r;
  r.basis = basis;
  const ZGridMesh m = zgridToMesh(basis);
  r.vertices = m.mesh.vertexCount();
  DeformParams p = DeformParams::drapingDefaults();
  p.expand = true;  // normals point down: +s moves the sheet down onto the event
  p.snapDown = snap;
  WrapSession session(m.mesh, s.volume, Classifier(s.range, s.range2), p);
  r.run = session.run();
  const TriMesh out = session.meshAt(session.stepCount() - 1);
  r.draped = meshToZGrid(out, s.volume.nx(), s.volume.ny(), {}, &r.info);
  return r;
}

}  // namespace

TEST_F(DrapeFixture, DrapingDefaultsAreTableC2) {
  const DeformParams p = DeformParams::drapingDefaults();
  EXPECT_EQ(p.constraint, DeformationConstraint::TimeOnly);
  EXPECT_DOUBLE_EQ(p.permeability, 0.7);
  EXPECT_DOUBLE_EQ(p.elasticity, 0.5);
  EXPECT_DOUBLE_EQ(p.zScale, 1.0);
  EXPECT_TRUE(p.solidBoundary);
  EXPECT_FALSE(p.preventIntersections);
  EXPECT_EQ(p.snapUp, SnapMode::None);
  EXPECT_EQ(p.snapDown, SnapMode::None);
  EXPECT_DOUBLE_EQ(p.snapFwd, 8.0);
  EXPECT_DOUBLE_EQ(p.snapBwd, 2.0);
}

TEST_F(DrapeFixture, PicksEvery10thInlineInfilledDrapedAndSnappedToTrough) {
  const auto picks = pickInlines(*truth, 10, 3.0);
  InfillInfo ii;
  const ZGrid basis = infillPicks(picks, truth->nx(), truth->ny(), {}, &ii);
  ASSERT_EQ(basis.definedCount(), truth->size());  // a full grid over the survey

  const ZGridComparison before = compareZGrids(basis, *truth);
  const DrapeResult r = drape(*synth, basis, SnapMode::Trough);
  EXPECT_TRUE(r.run.converged);
  EXPECT_EQ(r.info.multiValuedColumns, 0u);  // TimeOnly keeps the output single-Z
  EXPECT_EQ(r.draped.definedCount(), truth->size());

  const ZGridComparison after = compareZGrids(r.draped, *truth);
  const double within1 = after.shareWithin(1.0), within025 = after.shareWithin(0.25);
  std::printf("[ drape ] basis: within 1 sample %.2f%%, mean |dz| %.2f; draped in %zu steps: within 1 sample "
              "%.2f%%, within 0.25 sample %.2f%%, mean |dz| %.3f, max %.2f\n",
              100 * before.shareWithin(1.0), before.meanAbs, r.run.stepsComputed, 100 * within1, 100 * within025,
              after.meanAbs, after.maxAbs);
  RecordProperty("within_1_sample_percent", std::to_string(100 * within1));
  RecordProperty("within_quarter_sample_percent", std::to_string(100 * within025));
  EXPECT_GE(within1, 0.95);   // issue 5 target (the thesis reached 81.27 % on K12CD)
  EXPECT_GE(within025, 0.93);  // measured 95.6 %: sub-sample snapping, not just the nearest voxel
}

TEST_F(DrapeFixture, PlainPicksEvery10thInlineMeetTheAccuracyTarget) {
  // Issue 5's pick set as worded: every 10th inline (0, 10, .., 90; not the last inline), a
  // point every 4th trace 3 samples above the event, and no extra picks where a fault
  // crosses a picked line. The infill covers the picks' extent, inlines 0..90 and
  // crosslines 0..76 (7007 columns), which is what is compared.
  std::vector<glm::dvec3> picks;
  for (std::int64_t i = 0; i < truth->nx(); i += 10)
    for (std::int64_t j = 0; j < truth->ny(); j += 4) picks.emplace_back(double(i), double(j), truth->at(i, j) - 3.0);
  const ZGrid basis = infillPicks(picks, truth->nx(), truth->ny(), {});
  ASSERT_EQ(basis.definedCount(), 91u * 77u);
  const DrapeResult r = drape(*synth, basis, SnapMode::Trough);
  EXPECT_EQ(r.info.multiValuedColumns, 0u);
  const ZGridComparison c = compareZGrids(r.draped, *truth);
  std::printf("[ drape ] plain picks (%zu): %zu steps, within 1 sample %.2f%%, within 0.25 sample %.2f%%, mean |dz| "
              "%.3f\n",
              picks.size(), r.run.stepsComputed, 100 * c.shareWithin(1.0), 100 * c.shareWithin(0.25), c.meanAbs);
  RecordProperty("plain_within_1_sample_percent", std::to_string(100 * c.shareWithin(1.0)));
  EXPECT_EQ(c.compared, 91u * 77u);
  EXPECT_GE(c.shareWithin(1.0), 0.95);  // issue 5 target
}

TEST_F(DrapeFixture, SnappingGivesSubSamplePrecision) {
  // Thresholding alone stops each vertex on the first target voxel, the upper edge of the
  // trough (thesis 3.6.2); snapping moves it to the parabola-refined trough centre.
  const ZGrid basis = infillPicks(pickInlines(*truth, 10, 3.0), truth->nx(), truth->ny(), {});
  const ZGridComparison plain = compareZGrids(drape(*synth, basis, SnapMode::None).draped, *truth);
  const ZGridComparison snapped = compareZGrids(drape(*synth, basis, SnapMode::Trough).draped, *truth);
  std::printf("[ drape ] no snapping: within 1 sample %.2f%%, mean |dz| %.3f; trough snapping: %.2f%%, mean %.3f\n",
              100 * plain.shareWithin(1.0), plain.meanAbs, 100 * snapped.shareWithin(1.0), snapped.meanAbs);
  EXPECT_GT(plain.meanAbs, 1.0);
  EXPECT_GT(plain.meanSigned, -2.5);  // it stopped above the event, not far above
  EXPECT_LT(plain.meanSigned, -1.0);
  EXPECT_LT(snapped.meanAbs, 0.3);
  // Peak snapping on a trough horizon finds no peak within the window on most traces and
  // must not move the vertices onto the trough either.
  const ZGridComparison peak = compareZGrids(drape(*synth, basis, SnapMode::Peak).draped, *truth);
  EXPECT_LT(peak.shareWithin(0.25), 0.5);
}

TEST_F(DrapeFixture, RaiseMeshDrapesUpFromBelow) {
  const ZGrid basis = infillPicks(pickInlines(*truth, 10, -3.0), truth->nx(), truth->ny(), {});
  ZGridMeshOptions mo;
  mo.raise = true;
  const ZGridMesh m = zgridToMesh(basis, mo);
  DeformParams p = DeformParams::drapingDefaults();
  p.expand = true;
  p.snapUp = SnapMode::Trough;  // the normals now point up (toward smaller k)
  WrapSession session(m.mesh, synth->volume, Classifier(synth->range), p);
  session.run();
  MeshToZGridInfo info;
  const ZGrid out = meshToZGrid(session.meshAt(session.stepCount() - 1), truth->nx(), truth->ny(), {}, &info);
  EXPECT_EQ(info.multiValuedColumns, 0u);
  const ZGridComparison c = compareZGrids(out, *truth);
  std::printf("[ drape ] raise from 3 samples below: within 1 sample %.2f%%, within 0.25 %.2f%%\n",
              100 * c.shareWithin(1.0), 100 * c.shareWithin(0.25));
  EXPECT_GE(c.shareWithin(1.0), 0.95);
  EXPECT_GE(c.shareWithin(0.25), 0.90);
}

TEST_F(DrapeFixture, HolesInTheBasisStayHoles) {
  ZGrid basis = infillPicks(pickInlines(*truth, 10, 3.0), truth->nx(), truth->ny(), {});
  for (std::int64_t j = 20; j < 30; ++j)
    for (std::int64_t i = 10; i < 25; ++i) basis.clear(i, j);
  const DrapeResult r = drape(*synth, basis, SnapMode::Trough);
  for (std::int64_t j = 21; j < 29; ++j)
    for (std::int64_t i = 11; i < 24; ++i) EXPECT_FALSE(r.draped.defined(i, j)) << i << "," << j;
  EXPECT_EQ(r.draped.definedCount(), basis.definedCount());
  // The border around the hole centres along the border only, so it does not pull away
  // from the event: columns next to the hole are as accurate as the rest.
  std::size_t good = 0, total = 0;
  for (std::int64_t i = 9; i <= 25; ++i)
    for (std::int64_t j : {19, 30}) {
      ++total;
      good += std::abs(r.draped.at(i, j) - truth->at(i, j)) <= 0.25f;
    }
  EXPECT_EQ(good, total);
}

TEST_F(DrapeFixture, OpenBordersDoNotShrinkWithoutTheTimeOnlyConstraint) {
  // Constraint None lets vertices move in x/y too; the border of the open sheet centres
  // along the border only, so the draped sheet keeps covering the survey.
  const ZGrid basis = infillPicks(pickInlines(*truth, 10, 3.0), truth->nx(), truth->ny(), {});
  const ZGridMesh m = zgridToMesh(basis);
  DeformParams p = DeformParams::drapingDefaults();
  p.constraint = DeformationConstraint::None;
  p.expand = true;
  p.snapDown = SnapMode::Trough;
  WrapSession session(m.mesh, synth->volume, Classifier(synth->range), p);
  session.run();
  const TriMesh out = session.meshAt(session.stepCount() - 1);
  const MeshTopology& topo = session.topology();
  double worstInward = 0.0;
  std::size_t border = 0;
  for (std::size_t v = 0; v < out.vertexCount(); ++v) {
    if (!topo.isBorder[v]) continue;
    ++border;
    const glm::vec3 d = out.positions[v] - m.mesh.positions[v];
    worstInward = std::max(worstInward, double(std::hypot(d.x, d.y)));
  }
  MeshToZGridInfo info;
  const ZGrid z = meshToZGrid(out, truth->nx(), truth->ny(), {}, &info);
  const ZGridComparison c = compareZGrids(z, *truth);
  std::printf("[ drape ] constraint none: %zu border vertices moved at most %.3f columns in map view; %zu columns "
              "covered, %zu multi-valued, within 1 sample %.2f%%\n",
              border, worstInward, info.columnsHit, info.multiValuedColumns, 100 * c.shareWithin(1.0));
  // Border vertices slide along the border (corners round off by a column or two); they
  // never pull the sheet in by the tens of columns free centring would.
  EXPECT_LT(worstInward, 3.0);
  EXPECT_GE(double(info.columnsHit), 0.99 * double(truth->size()));
  EXPECT_GE(c.shareWithin(1.0), 0.9);
}

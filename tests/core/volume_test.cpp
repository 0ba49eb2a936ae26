#include <gtest/gtest.h>

#include "surfwrap/core/classification.h"
#include "surfwrap/core/histogram.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/volume.h"

using namespace surfwrap;

TEST(Volume, KeepsNativeTypeAndSize) {
  Volume v({10, 20, 30}, VoxelType::UInt8);
  EXPECT_EQ(v.byteCount(), 6000u);
  v.setValue(1, 2, 3, 300.0);  // clamps to the type
  EXPECT_EQ(v.value(1, 2, 3), 255.0);
  EXPECT_THROW(v.data<float>(), ValueError);
}

TEST(Volume, RefusesNonPositiveAndHugeDims) {
  EXPECT_THROW(Volume({0, 10, 10}, VoxelType::UInt8), ValueError);
  EXPECT_THROW(Volume({-5, 10, 10}, VoxelType::UInt8), ValueError);
  EXPECT_THROW(Volume({1 << 20, 1 << 20, 1 << 20}, VoxelType::Float32), ResourceError);
}

TEST(Volume, NearestVoxelUsesVoxelCentres) {
  Volume v({4, 4, 4}, VoxelType::UInt8);
  std::int64_t l = -1;
  ASSERT_TRUE(v.nearestVoxel({0.49, 0.0, 0.0}, l));
  EXPECT_EQ(l, 0);
  ASSERT_TRUE(v.nearestVoxel({0.5, 0.0, 0.0}, l));
  EXPECT_EQ(l, 1);
  EXPECT_FALSE(v.nearestVoxel({-0.51, 0.0, 0.0}, l));
  EXPECT_TRUE(v.nearestVoxel({3.49, 3.49, 3.49}, l));
  EXPECT_FALSE(v.nearestVoxel({3.5, 0.0, 0.0}, l));
}

TEST(Classification, TwoRangesAndNaN) {
  Volume v({3, 1, 1}, VoxelType::Float32);
  v.setValue(0, 5.0);
  v.setValue(1, -5.0);
  v.setValue(2, std::nan(""));
  Classifier c({4, 6}, TargetRange{-6, -4});
  auto labels = classify(v, c);
  EXPECT_EQ(labels.value(0), 1);
  EXPECT_EQ(labels.value(1), 2);
  EXPECT_EQ(labels.value(2), 0);
  EXPECT_EQ(v.countNaN(), 1);
}

TEST(Classification, InvertedRangeIsRefused) {
  EXPECT_THROW(Classifier({5, 1}), ValueError);
  EXPECT_THROW(TargetRange::parse("5:1"), ValueError);
  EXPECT_THROW(TargetRange::parse("abc"), ValueError);
  const auto r = TargetRange::parse("-3.5:-1");
  EXPECT_DOUBLE_EQ(r.lo, -3.5);
  EXPECT_DOUBLE_EQ(r.hi, -1.0);
}

TEST(Histogram, CountsEveryFiniteVoxel) {
  auto s = makeSynthetic("sphere", {.size = 32});
  auto h = computeHistogram(s.volume, 64);
  std::int64_t total = 0;
  for (auto c : h.counts) total += c;
  EXPECT_EQ(total, s.volume.voxelCount());
}

TEST(Synth, SphereTruthMatchesRange) {
  auto s = makeSynthetic("sphere", {.size = 40});
  Classifier c(s.range);
  auto labels = classify(s.volume, c);
  std::int64_t agree = 0;
  for (std::int64_t i = 0; i < labels.voxelCount(); ++i) agree += (labels.value(i) != 0) == (s.truth.value(i) != 0);
  EXPECT_GT(double(agree) / double(labels.voxelCount()), 0.999);
  EXPECT_THROW(makeSynthetic("nope"), ValueError);
}

TEST(TriMesh, TetrahedronIsClosedGenusZero) {
  TriMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  auto s = computeMeshStats(m);
  EXPECT_EQ(s.eulerCharacteristic, 2);
  EXPECT_EQ(s.borderEdges, 0u);
  EXPECT_EQ(s.nonManifoldVertices, 0u);
  EXPECT_NEAR(s.signedVolume, 1.0 / 6.0, 1e-9);
  m.triangles.push_back({0, 1, 9});
  EXPECT_THROW(m.validate(), ValueError);
}

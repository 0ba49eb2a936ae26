// Point Set Infill (thesis 3.5.3) and its curves: steps between picked lines are honoured
// (the K12CD undercut of 4.1.1.1 must not happen), smooth picks are reproduced.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "surfwrap/core/error.h"
#include "surfwrap/painter/infill.h"

using namespace surfwrap;

namespace {

/// Largest excursion of a curve outside [min, max] of its two neighbouring samples, over
/// every interval, sampled finely.
double worstOvershoot(const Curve& c, const std::vector<double>& xs, const std::vector<double>& ys) {
  double worst = 0.0;
  for (std::size_t k = 0; k + 1 < xs.size(); ++k) {
    const double lo = std::min(ys[k], ys[k + 1]), hi = std::max(ys[k], ys[k + 1]);
    for (int s = 0; s <= 100; ++s) {
      const double v = c(xs[k] + (xs[k + 1] - xs[k]) * s / 100.0);
      worst = std::max({worst, lo - v, v - hi});
    }
  }
  return worst;
}

/// Picks on every 10th inline (i = 0, 10, ..., 60) every 7th crossline: k = 20 for lines
/// up to 30, a 15-sample drop to k = 35 from line 40 on (a fault between picked lines).
std::vector<glm::dvec3> stepPicks() {
  std::vector<glm::dvec3> p;
  for (int i = 0; i <= 60; i += 10)
    for (int j = 0; j <= 42; j += 7) p.emplace_back(i, j, i <= 30 ? 20.0 : 35.0);
  return p;
}

}  // namespace

TEST(Curve, MonotoneCubicNeverLeavesNeighbouringSamples) {
  const std::vector<double> xs{0, 10, 20, 30, 40, 50, 60}, ys{20, 20, 21, 20, 36, 35, 35};
  const Curve pchip(xs, ys, Interpolant::MonotoneCubic);
  for (std::size_t k = 0; k < xs.size(); ++k) EXPECT_DOUBLE_EQ(pchip(xs[k]), ys[k]);
  EXPECT_LE(worstOvershoot(pchip, xs, ys), 1e-12);
  // The C2 spline (the thesis's infill behaviour) overshoots the same step by samples:
  // this is what the no-overshoot assertion above guards against.
  const Curve natural(xs, ys, Interpolant::NaturalCubic);
  for (std::size_t k = 0; k < xs.size(); ++k) EXPECT_NEAR(natural(xs[k]), ys[k], 1e-9);
  EXPECT_GT(worstOvershoot(natural, xs, ys), 1.0);
}

TEST(Curve, ReproducesLinesAndIsSmoothOnSmoothData) {
  const std::vector<double> xs{0, 3, 7, 12, 20}, lin{5, 6.5, 8.5, 11, 15};
  const Curve c(xs, lin);
  for (double x = 0; x <= 20; x += 0.25) EXPECT_NEAR(c(x), 5 + 0.5 * x, 1e-12);
  std::vector<double> sx, ys;
  for (double x = 0; x <= 20; x += 2.5) {
    sx.push_back(x);
    ys.push_back(std::sin(x / 6.0));
  }
  const Curve s(sx, ys);
  for (double x = 0; x <= 20; x += 0.25) EXPECT_NEAR(s(x), std::sin(x / 6.0), 0.02) << x;
  // Monotone pieces cannot rise above the highest sample (sin peaks at 9.42, between the
  // samples at 7.5 and 10): the price of no overshoot is a crest clipped between picks.
  for (double x = 0; x <= 20; x += 0.25) EXPECT_LE(s(x), std::sin(10.0 / 6.0) + 1e-12) << x;
  EXPECT_DOUBLE_EQ(s(-5), ys.front());  // flat beyond the ends: no extrapolation
  EXPECT_DOUBLE_EQ(s(25), ys.back());
}

TEST(Curve, RejectsBadSamples) {
  EXPECT_THROW(Curve({}, {}), ValueError);
  EXPECT_THROW(Curve({0, 1}, {1}), ValueError);
  EXPECT_THROW(Curve({0, 0}, {1, 2}), ValueError);
  EXPECT_THROW(Curve({0, NAN}, {1, 2}), ValueError);
}

TEST(Infill, StepBetweenPickedLinesIsHonouredWithoutUndercut) {
  const auto picks = stepPicks();
  InfillInfo info;
  const ZGrid z = infillPicks(picks, 80, 50, {}, &info);
  EXPECT_EQ(info.lines, 7u);
  EXPECT_EQ(info.picks, picks.size());
  EXPECT_EQ(info.firstLine, 0);
  EXPECT_EQ(info.lastLine, 60);
  // Full grid at voxel spacing over the picks' extent, nothing outside it.
  EXPECT_EQ(info.filled, std::size_t(61 * 43));
  ASSERT_EQ(info.steps.size(), 1u);  // the drop between lines 30 and 40 is reported
  EXPECT_EQ(info.steps[0].lineA, 30);
  EXPECT_EQ(info.steps[0].lineB, 40);
  EXPECT_EQ(info.steps[0].positions, 43u);
  EXPECT_DOUBLE_EQ(info.steps[0].largest, 15.0);
  EXPECT_FALSE(z.defined(61, 0));
  EXPECT_FALSE(z.defined(0, 43));
  for (std::int64_t j = 0; j <= 42; ++j)
    for (std::int64_t i = 0; i <= 60; ++i) {
      ASSERT_TRUE(z.defined(i, j));
      const float k = z.at(i, j);
      if (i <= 30) {
        EXPECT_FLOAT_EQ(k, 20.0f) << "upthrown side must stay on its picks at " << i << "," << j;
      }
      if (i >= 40) {
        EXPECT_FLOAT_EQ(k, 35.0f) << "downthrown side at " << i << "," << j;
      }
      EXPECT_GE(k, 20.0f);  // within the neighbouring picks: no undercut, no overshoot
      EXPECT_LE(k, 35.0f);
    }
  // The natural spline undercuts the upper ridge (k > 20 means below it) on the same picks.
  InfillOptions natural;
  natural.interpolant = Interpolant::NaturalCubic;
  const ZGrid bad = infillPicks(picks, 80, 50, natural);
  float worst = 0;
  for (std::int64_t i = 0; i <= 30; ++i) worst = std::max(worst, bad.at(i, 10) - 20.0f);
  EXPECT_GT(worst, 0.3f);
}

TEST(Infill, StepAlongAPickedLineIsHonoured) {
  // Dense picks along each inline with a fault crossing every line between j = 20 and 21.
  std::vector<glm::dvec3> picks;
  for (int i = 0; i <= 40; i += 10)
    for (int j = 0; j <= 40; j += 4) picks.emplace_back(i, j + (j >= 20 ? 1 : 0), j >= 20 ? 30.0 : 12.0);
  const ZGrid z = infillPicks(picks, 41, 42, {});
  for (std::int64_t i = 0; i <= 40; ++i)
    for (std::int64_t j = 0; j <= 41; ++j) {
      if (j <= 16) {
        EXPECT_FLOAT_EQ(z.at(i, j), 12.0f);
      }
      if (j >= 21) {
        EXPECT_FLOAT_EQ(z.at(i, j), 30.0f);
      }
      EXPECT_GE(z.at(i, j), 12.0f);
      EXPECT_LE(z.at(i, j), 30.0f);
    }
}

TEST(Infill, CrosslineAxisAndSmoothSurface) {
  // A smooth surface picked on every 8th crossline at irregular inline positions.
  const auto surface = [](double i, double j) { return 25.0 + 3.0 * std::sin(i / 9.0) + 0.1 * j; };
  std::vector<glm::dvec3> picks;
  for (int j = 0; j <= 48; j += 8)
    for (double i = 0.0; i <= 60.0; i += 3.25) picks.emplace_back(i, j, surface(i, j));
  InfillOptions o;
  o.axis = InfillAxis::Crossline;
  InfillInfo info;
  const ZGrid z = infillPicks(picks, 61, 49, o, &info);
  EXPECT_EQ(info.lines, 7u);
  EXPECT_TRUE(info.steps.empty());  // a smooth surface has no steps between lines
  double worst = 0;
  for (std::int64_t j = 0; j <= 48; ++j)
    for (std::int64_t i = 0; i <= 58; ++i) worst = std::max(worst, std::abs(z.at(i, j) - surface(double(i), double(j))));
  EXPECT_LT(worst, 0.1);
  // Picks drawn on inlines given as crosslines: said clearly.
  std::vector<glm::dvec3> wrong{{3.0, 2.5, 10.0}};
  EXPECT_THROW(infillPicks(wrong, 10, 10, o), ValueError);
}

TEST(Infill, HolesOutsideRibsWhenNotFillingTheExtent) {
  std::vector<glm::dvec3> picks{{0, 0, 10}, {0, 10, 10}, {10, 5, 12}, {10, 8, 12}};
  InfillOptions o;
  o.fillExtent = false;
  const ZGrid z = infillPicks(picks, 20, 20, o);
  EXPECT_TRUE(z.defined(5, 6));
  EXPECT_FALSE(z.defined(5, 2));   // rib on line 10 starts at j = 5
  EXPECT_TRUE(z.defined(0, 2));
  EXPECT_FALSE(z.defined(11, 6));
  const ZGrid full = infillPicks(picks, 20, 20, {});
  EXPECT_EQ(full.definedCount(), std::size_t(11 * 11));
}

TEST(Infill, RejectsEmptyAndOffGridPicks) {
  EXPECT_THROW(infillPicks({}, 10, 10, {}), ValueError);
  std::vector<glm::dvec3> outside{{-5, 2, 3}, {50, 2, 3}, {1e105, 2, 3}, {2, 2, 1e200}};
  EXPECT_THROW(infillPicks(outside, 10, 10, {}), ValueError);
  EXPECT_EQ(parseInterpolant("linear"), Interpolant::Linear);
  EXPECT_THROW(parseInterpolant("cubic-ish"), ValueError);
}

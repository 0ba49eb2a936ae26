// Point Set Infill (thesis 3.5.3) with shape-preserving curves (fixes the K12CD undercut, 4.1.1.1).
#include "surfwrap/painter/infill.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "surfwrap/core/error.h"

namespace surfwrap {

namespace {

double sign(double v) { return v > 0 ? 1.0 : v < 0 ? -1.0 : 0.0; }

/// Fritsch-Carlson tangents in the Fritsch-Butland (weighted harmonic mean) form: zero at
/// local extrema and flat spots, so each Hermite piece is monotone between its two picks.
std::vector<double> pchipSlopes(const std::vector<double>& x, const std::vector<double>& y) {
  const std::size_t n = x.size();
  std::vector<double> m(n, 0.0);
  if (n < 2) return m;
  std::vector<double> h(n - 1), d(n - 1);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    h[k] = x[k + 1] - x[k];
    d[k] = (y[k + 1] - y[k]) / h[k];
  }
  if (n == 2) {
    m[0] = m[1] = d[0];
    return m;
  }
  for (std::size_t k = 1; k + 1 < n; ++k) {
    if (d[k - 1] * d[k] <= 0.0) continue;
    const double w1 = 2.0 * h[k] + h[k - 1], w2 = h[k] + 2.0 * h[k - 1];
    m[k] = (w1 + w2) / (w1 / d[k - 1] + w2 / d[k]);
  }
  // One-sided three-point ends, limited so they cannot create an overshoot.
  const auto edge = [](double h0, double h1, double d0, double d1) {
    double e = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
    if (sign(e) != sign(d0)) e = 0.0;
    else if (sign(d0) != sign(d1) && std::abs(e) > 3.0 * std::abs(d0)) e = 3.0 * d0;
    return e;
  };
  m[0] = edge(h[0], h[1], d[0], d[1]);
  m[n - 1] = edge(h[n - 2], h[n - 3], d[n - 2], d[n - 3]);
  return m;
}

/// Second derivatives of the natural cubic spline (Thomas algorithm).
std::vector<double> naturalSecondDerivatives(const std::vector<double>& x, const std::vector<double>& y) {
  const std::size_t n = x.size();
  std::vector<double> M(n, 0.0);
  if (n < 3) return M;
  std::vector<double> a(n, 0.0), b(n, 1.0), c(n, 0.0), r(n, 0.0);
  for (std::size_t k = 1; k + 1 < n; ++k) {
    const double h0 = x[k] - x[k - 1], h1 = x[k + 1] - x[k];
    a[k] = h0 / 6.0;
    b[k] = (h0 + h1) / 3.0;
    c[k] = h1 / 6.0;
    r[k] = (y[k + 1] - y[k]) / h1 - (y[k] - y[k - 1]) / h0;
  }
  for (std::size_t k = 1; k < n; ++k) {
    const double w = a[k] / b[k - 1];
    b[k] -= w * c[k - 1];
    r[k] -= w * r[k - 1];
  }
  M[n - 1] = r[n - 1] / b[n - 1];
  for (std::size_t k = n - 1; k-- > 0;) M[k] = (r[k] - c[k] * M[k + 1]) / b[k];
  return M;
}

}  // namespace

Curve::Curve(std::vector<double> xs, std::vector<double> ys, Interpolant kind)
    : xs_(std::move(xs)), ys_(std::move(ys)), kind_(kind) {
  if (xs_.empty() || xs_.size() != ys_.size()) throw ValueError("a curve needs as many x as y values, at least one");
  for (std::size_t k = 0; k < xs_.size(); ++k) {
    if (!std::isfinite(xs_[k]) || !std::isfinite(ys_[k])) throw ValueError("curve samples must be finite");
    if (k && !(xs_[k] > xs_[k - 1])) throw ValueError("curve x values must increase strictly");
  }
  if (kind_ == Interpolant::MonotoneCubic) slopes_ = pchipSlopes(xs_, ys_);
  if (kind_ == Interpolant::NaturalCubic) slopes_ = naturalSecondDerivatives(xs_, ys_);
}

double Curve::operator()(double x) const {
  if (xs_.size() == 1 || x <= xs_.front()) return ys_.front();
  if (x >= xs_.back()) return ys_.back();
  const std::size_t k = std::size_t(std::upper_bound(xs_.begin(), xs_.end(), x) - xs_.begin()) - 1;
  const double h = xs_[k + 1] - xs_[k], t = (x - xs_[k]) / h;
  const double y0 = ys_[k], y1 = ys_[k + 1];
  switch (kind_) {
    case Interpolant::Linear:
      return y0 + t * (y1 - y0);
    case Interpolant::MonotoneCubic: {
      const double t2 = t * t, t3 = t2 * t;
      return (2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + t) * h * slopes_[k] + (-2 * t3 + 3 * t2) * y1 +
             (t3 - t2) * h * slopes_[k + 1];
    }
    case Interpolant::NaturalCubic: {
      const double A = 1 - t, B = t;
      return A * y0 + B * y1 + ((A * A * A - A) * slopes_[k] + (B * B * B - B) * slopes_[k + 1]) * h * h / 6.0;
    }
  }
  return y0;
}

ZGrid infillPicks(std::span<const glm::dvec3> picks, std::int64_t nx, std::int64_t ny, const InfillOptions& options,
                  InfillInfo* infoOut) {
  if (!(options.lineTolerance >= 0.0 && options.lineTolerance < 0.5))
    throw ValueError("line tolerance must be in 0..0.5 columns");
  ZGrid out(nx, ny);
  InfillInfo info;
  const bool byInline = options.axis == InfillAxis::Inline;
  // In "line" (the picked slices) and "along" (position on a slice) coordinates.
  const std::int64_t nLine = byInline ? nx : ny, nAlong = byInline ? ny : nx;
  std::map<std::int64_t, std::vector<std::pair<double, double>>> lines;  // line -> (along, k)
  double alongMin = 1e300, alongMax = -1e300;
  for (const auto& p : picks) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
    const double line = byInline ? p.x : p.y, along = byInline ? p.y : p.x;
    const double rl = std::round(line);
    if (rl < 0 || rl >= double(nLine) || along < -0.5 || along > double(nAlong) - 0.5 || std::abs(p.z) > 1e9) {
      ++info.outside;
      continue;
    }
    if (std::abs(line - rl) > options.lineTolerance)
      throw ValueError("pick at " + std::string(byInline ? "inline" : "crossline") + " index " + std::to_string(line) +
                       " is not on a " + (byInline ? "inline" : "crossline") +
                       " slice (was it picked on the other axis? try --axis " + (byInline ? "crossline" : "inline") + ")");
    lines[std::int64_t(rl)].emplace_back(along, p.z);
    alongMin = std::min(alongMin, along);
    alongMax = std::max(alongMax, along);
    ++info.picks;
  }
  if (lines.empty())
    throw ValueError(info.outside ? "no pick lies on the target grid (" + std::to_string(info.outside) + " outside)"
                                  : std::string("no picks to infill"));
  info.lines = lines.size();
  info.firstLine = lines.begin()->first;
  info.lastLine = lines.rbegin()->first;
  const std::int64_t a0 = std::max<std::int64_t>(0, std::int64_t(std::ceil(alongMin - 1e-6)));
  const std::int64_t a1 = std::min<std::int64_t>(nAlong - 1, std::int64_t(std::floor(alongMax + 1e-6)));
  const std::int64_t spanAlong = std::max<std::int64_t>(0, a1 - a0 + 1);

  // Ribs: one curve along each picked line, sampled at every column (thesis: "a series of
  // 2D splines ... along a user-specified axis").
  std::vector<std::int64_t> lineIdx;
  std::vector<std::vector<double>> ribs;  // ribs[r][a - a0], NaN outside the rib when !fillExtent
  for (auto& [line, pts] : lines) {
    std::sort(pts.begin(), pts.end());
    std::vector<double> xs, ys;
    for (std::size_t q = 0; q < pts.size();) {  // average picks at the same position
      std::size_t e = q;
      double sum = 0.0;
      while (e < pts.size() && pts[e].first - pts[q].first < 1e-6) sum += pts[e++].second;
      xs.push_back(pts[q].first);
      ys.push_back(sum / double(e - q));
      q = e;
    }
    const Curve rib(xs, ys, options.interpolant);
    std::vector<double> samples(std::size_t(spanAlong), ZGrid::undefined());
    for (std::int64_t a = a0; a <= a1; ++a) {
      const bool inside = double(a) >= rib.front() - 1e-6 && double(a) <= rib.back() + 1e-6;
      if (inside || options.fillExtent) samples[std::size_t(a - a0)] = rib(double(a));
    }
    lineIdx.push_back(line);
    ribs.push_back(std::move(samples));
  }

  // Steps between neighbouring picked lines: where the cross curves must ramp over a drop
  // whose position between the lines nobody picked.
  if (options.stepThreshold > 0.0)
    for (std::size_t r = 0; r + 1 < ribs.size(); ++r) {
      InfillStep st{lineIdx[r], lineIdx[r + 1], 0, 0.0};
      for (std::size_t a = 0; a < ribs[r].size(); ++a) {
        const double d = std::abs(ribs[r + 1][a] - ribs[r][a]);  // NaN compares false
        if (d > options.stepThreshold) {
          ++st.positions;
          st.largest = std::max(st.largest, d);
        }
      }
      if (st.positions) info.steps.push_back(st);
    }

  // Dense curves across the ribs, one per column position along the lines.
  for (std::int64_t a = a0; a <= a1; ++a) {
    std::vector<double> xs, ys;
    for (std::size_t r = 0; r < ribs.size(); ++r) {
      const double v = ribs[r][std::size_t(a - a0)];
      if (std::isnan(v)) continue;
      xs.push_back(double(lineIdx[r]));
      ys.push_back(v);
    }
    if (xs.empty()) continue;
    const Curve across(xs, ys, options.interpolant);
    const std::int64_t l0 = options.fillExtent ? info.firstLine : std::int64_t(xs.front());
    const std::int64_t l1 = options.fillExtent ? info.lastLine : std::int64_t(xs.back());
    for (std::int64_t l = l0; l <= l1; ++l) {
      const float k = float(across(double(l)));
      if (byInline)
        out.set(l, a, k);
      else
        out.set(a, l, k);
    }
  }
  info.filled = out.definedCount();
  if (infoOut) *infoOut = info;
  return out;
}

const char* toString(Interpolant kind) {
  switch (kind) {
    case Interpolant::MonotoneCubic: return "monotone";
    case Interpolant::Linear: return "linear";
    case Interpolant::NaturalCubic: return "natural";
  }
  return "monotone";
}

Interpolant parseInterpolant(const std::string& text) {
  if (text == "monotone" || text == "pchip") return Interpolant::MonotoneCubic;
  if (text == "linear") return Interpolant::Linear;
  if (text == "natural" || text == "spline") return Interpolant::NaturalCubic;
  throw ValueError("unknown interpolant '" + text + "' (use monotone, linear or natural)");
}

}  // namespace surfwrap

#include "surfwrap/core/label_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <tbb/parallel_for.h>

namespace surfwrap {

namespace {

// 1D lower envelope of parabolas (Felzenszwalb & Huttenlocher 2012) on a strided line.
void edt1d(const float* f, float* d, std::int64_t n, double w2, std::vector<std::int64_t>& v, std::vector<double>& z) {
  const double inf = std::numeric_limits<double>::infinity();
  v.resize(std::size_t(n));
  z.resize(std::size_t(n + 1));
  std::int64_t k = -1;
  for (std::int64_t q = 0; q < n; ++q) {
    if (!std::isfinite(f[q])) continue;
    if (k < 0) {
      k = 0, v[0] = q, z[0] = -inf, z[1] = inf;
      continue;
    }
    double s;
    while (true) {
      const std::int64_t p = v[std::size_t(k)];
      s = ((double(f[q]) + w2 * double(q) * double(q)) - (double(f[p]) + w2 * double(p) * double(p))) /
          (2.0 * w2 * double(q - p));
      if (s <= z[std::size_t(k)] && k > 0) --k;
      else break;
    }
    if (s <= z[std::size_t(k)]) {  // k == 0 and q dominates everything before
      v[0] = q, z[0] = -inf, z[1] = inf;
      continue;
    }
    ++k;
    v[std::size_t(k)] = q, z[std::size_t(k)] = s, z[std::size_t(k + 1)] = inf;
  }
  if (k < 0) {
    for (std::int64_t q = 0; q < n; ++q) d[q] = std::numeric_limits<float>::infinity();
    return;
  }
  std::int64_t j = 0;
  for (std::int64_t q = 0; q < n; ++q) {
    while (z[std::size_t(j + 1)] < double(q)) ++j;
    const std::int64_t p = v[std::size_t(j)];
    d[q] = float(w2 * double(q - p) * double(q - p) + double(f[p]));
  }
}

std::vector<std::uint8_t> foreground(const Volume& v) {
  std::vector<std::uint8_t> fg(std::size_t(v.voxelCount()));
  v.visit([&](const auto* p) {
    for (std::size_t i = 0; i < fg.size(); ++i) fg[i] = p[i] != 0;  // NaN != 0 is foreground; labels have none
  });
  return fg;
}

std::vector<std::uint8_t> surfaceOf(const std::vector<std::uint8_t>& fg, Dims d) {
  std::vector<std::uint8_t> s(fg.size(), 0);
  tbb::parallel_for(std::int64_t(0), d.nz, [&](std::int64_t k) {
    for (std::int64_t j = 0; j < d.ny; ++j)
      for (std::int64_t i = 0; i < d.nx; ++i) {
        const std::int64_t l = i + d.nx * (j + d.ny * k);
        if (!fg[std::size_t(l)]) continue;
        const bool edge = i == 0 || j == 0 || k == 0 || i == d.nx - 1 || j == d.ny - 1 || k == d.nz - 1;
        s[std::size_t(l)] = edge || !fg[std::size_t(l - 1)] || !fg[std::size_t(l + 1)] || !fg[std::size_t(l - d.nx)] ||
                            !fg[std::size_t(l + d.nx)] || !fg[std::size_t(l - d.nx * d.ny)] ||
                            !fg[std::size_t(l + d.nx * d.ny)];
      }
  });
  return s;
}

double percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0.0;
  // Nearest-rank percentile.
  const std::size_t rank = std::size_t(std::ceil(q * double(v.size()))) - (q > 0 ? 1 : 0);
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(std::min(rank, v.size() - 1)), v.end());
  return double(v[std::min(rank, v.size() - 1)]);
}

}  // namespace

std::vector<float> squaredDistanceTransform(const std::vector<std::uint8_t>& seed, Dims d, glm::dvec3 spacing) {
  const std::size_t n = std::size_t(d.count());
  if (seed.size() != n) throw ValueError("distance transform: seed size differs from the grid");
  std::vector<float> f(n);
  for (std::size_t i = 0; i < n; ++i) f[i] = seed[i] ? 0.0f : std::numeric_limits<float>::infinity();
  const std::int64_t strides[3] = {1, d.nx, d.nx * d.ny};
  const std::int64_t lens[3] = {d.nx, d.ny, d.nz};
  for (int axis = 0; axis < 3; ++axis) {
    const std::int64_t len = lens[axis], stride = strides[axis];
    const double w2 = spacing[axis] * spacing[axis];
    const std::int64_t lines = std::int64_t(n) / len;
    tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, lines, 64), [&](const tbb::blocked_range<std::int64_t>& r) {
      std::vector<float> in(static_cast<std::size_t>(len)), out(static_cast<std::size_t>(len));
      std::vector<std::int64_t> v;
      std::vector<double> z;
      for (std::int64_t line = r.begin(); line < r.end(); ++line) {
        // Start index of this line: enumerate the other two axes.
        std::int64_t base;
        if (axis == 0) base = line * d.nx;
        else if (axis == 1) base = (line % d.nx) + (line / d.nx) * d.nx * d.ny;
        else base = line;
        for (std::int64_t q = 0; q < len; ++q) in[std::size_t(q)] = f[std::size_t(base + q * stride)];
        edt1d(in.data(), out.data(), len, w2, v, z);
        for (std::int64_t q = 0; q < len; ++q) f[std::size_t(base + q * stride)] = out[std::size_t(q)];
      }
    });
  }
  return f;
}

LabelMetrics compareLabels(const Volume& a, const Volume& b, Progress* progress) {
  if (a.empty() || b.empty()) throw ValueError("cannot compare empty label volumes");
  if (!(a.dims() == b.dims()))
    throw ValueError("label maps differ in size: " + std::to_string(a.nx()) + "x" + std::to_string(a.ny()) + "x" +
                     std::to_string(a.nz()) + " vs " + std::to_string(b.nx()) + "x" + std::to_string(b.ny()) + "x" +
                     std::to_string(b.nz()));
  reportProgress(progress, 0.0, "comparing labels");
  const Dims d = a.dims();
  const auto fa = foreground(a), fb = foreground(b);
  LabelMetrics m;
  for (std::size_t i = 0; i < fa.size(); ++i) {
    m.voxelsA += fa[i];
    m.voxelsB += fb[i];
    m.voxelsBoth += fa[i] & fb[i];
  }
  if (m.voxelsA == 0) throw ValueError("the label map has no foreground voxels");
  if (m.voxelsB == 0) throw ValueError("the truth map has no foreground voxels");
  m.dice = 2.0 * double(m.voxelsBoth) / double(m.voxelsA + m.voxelsB);
  const auto sa = surfaceOf(fa, d), sb = surfaceOf(fb, d);
  const glm::dvec3 spacing = a.spacing();
  reportProgress(progress, 0.3, "comparing labels");
  const auto da = squaredDistanceTransform(sa, d, spacing);
  reportProgress(progress, 0.6, "comparing labels");
  const auto db = squaredDistanceTransform(sb, d, spacing);
  std::vector<float> ab, ba;  // A's surface to B's, and back
  for (std::size_t i = 0; i < sa.size(); ++i) {
    if (sa[i]) ab.push_back(std::sqrt(db[i]));
    if (sb[i]) ba.push_back(std::sqrt(da[i]));
  }
  m.surfaceA = std::int64_t(ab.size());
  m.surfaceB = std::int64_t(ba.size());
  double sum = 0.0;
  for (float x : ab) sum += x, m.hausdorff = std::max(m.hausdorff, double(x));
  for (float x : ba) sum += x, m.hausdorff = std::max(m.hausdorff, double(x));
  m.meanSurfaceDistance = sum / double(ab.size() + ba.size());
  m.hausdorff95 = std::max(percentile(ab, 0.95), percentile(ba, 0.95));
  reportProgress(progress, 1.0, "comparing labels");
  return m;
}

}  // namespace surfwrap

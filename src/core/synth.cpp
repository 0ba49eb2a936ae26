#include "surfwrap/core/synth.h"

#include <cmath>
#include <numbers>
#include <random>

#include <tbb/parallel_for.h>

namespace surfwrap {

namespace {

constexpr double kPi = std::numbers::pi;

// Fills a uint8 intensity volume and its truth mask from an inside() predicate.
SynthVolume shapeVolume(Dims dims, const SynthOptions& opt, double defaultNoise, auto inside, std::string description) {
  SynthVolume s;
  s.volume = Volume(dims, VoxelType::UInt8);
  s.truth = Volume(dims, VoxelType::UInt8);
  s.volume.format = s.truth.format = "synthetic";
  const double noise = opt.noise >= 0 ? opt.noise : defaultNoise;
  std::mt19937 rng(opt.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  auto* v = s.volume.data<std::uint8_t>();
  auto* t = s.truth.data<std::uint8_t>();
  for (std::int64_t k = 0; k < dims.nz; ++k)
    for (std::int64_t j = 0; j < dims.ny; ++j)
      for (std::int64_t i = 0; i < dims.nx; ++i) {
        const bool in = inside(double(i), double(j), double(k));
        const std::int64_t l = s.volume.linearIndex(i, j, k);
        t[l] = in ? 1 : 0;
        const double base = in ? 200.0 : 30.0;
        v[l] = std::uint8_t(std::clamp(std::round(base + noise * gauss(rng)), 0.0, 255.0));
      }
  s.range = {128.0, 255.0};
  s.description = std::move(description);
  return s;
}

SynthVolume sphere(const SynthOptions& opt) {
  const int n = opt.size > 0 ? opt.size : 64;
  const double c = (n - 1) / 2.0, r = n * 0.3;
  return shapeVolume({n, n, n}, opt, 10.0,
                     [=](double x, double y, double z) { return (x - c) * (x - c) + (y - c) * (y - c) + (z - c) * (z - c) <= r * r; },
                     "sphere of radius " + std::to_string(r) + " voxels, centred");
}

SynthVolume peanut(const SynthOptions& opt) {
  // Two overlapping balls: the waist between them is a concavity a convex hull misses.
  const int n = opt.size > 0 ? opt.size : 64;
  const double cy = (n - 1) / 2.0, cz = cy, r = n * 0.22;
  const double nx = std::round(n * 1.5);
  const double c1 = nx * 0.5 - r * 0.95, c2 = nx * 0.5 + r * 0.95;
  return shapeVolume({std::int64_t(nx), n, n}, opt, 10.0,
                     [=](double x, double y, double z) {
                       const double d = (y - cy) * (y - cy) + (z - cz) * (z - cz);
                       return (x - c1) * (x - c1) + d <= r * r || (x - c2) * (x - c2) + d <= r * r;
                     },
                     "peanut: two balls of radius " + std::to_string(r) + " overlapping along x");
}

SynthVolume donut(const SynthOptions& opt) {
  const int n = opt.size > 0 ? opt.size : 64;
  const double c = (n - 1) / 2.0, R = n * 0.28, r = n * 0.11;
  const int nz = int(std::ceil(2 * r + 16));
  const double cz = (nz - 1) / 2.0;
  return shapeVolume({n, n, nz}, opt, 10.0,
                     [=](double x, double y, double z) {
                       const double q = std::sqrt((x - c) * (x - c) + (y - c) * (y - c)) - R;
                       return q * q + (z - cz) * (z - cz) <= r * r;
                     },
                     "donut (torus) R=" + std::to_string(R) + " r=" + std::to_string(r) + " around the z axis");
}

SynthVolume mrPhantom(const SynthOptions& opt) {
  // Head-like phantom: scalp, bright skull shell, CSF gap, brain (target) with dark
  // ventricles, a smooth bias field and Rician-like noise. int16 like MR scanners write.
  const int n = opt.size > 0 ? opt.size : 96;
  const Dims dims{n, std::int64_t(n * 1.15), n};
  SynthVolume s;
  s.volume = Volume(dims, VoxelType::Int16);
  s.truth = Volume(dims, VoxelType::UInt8);
  s.volume.format = s.truth.format = "synthetic";
  s.volume.setIndexToWorld(glm::dmat4(glm::dvec4(1, 0, 0, 0), glm::dvec4(0, 1, 0, 0), glm::dvec4(0, 0, 1, 0),
                                      glm::dvec4(-(n - 1) / 2.0, -(dims.ny - 1) / 2.0, -(n - 1) / 2.0, 1)));
  s.truth.setIndexToWorld(s.volume.indexToWorld());
  const double noise = opt.noise >= 0 ? opt.noise : 25.0;
  const glm::dvec3 c((n - 1) / 2.0, (dims.ny - 1) / 2.0, (n - 1) / 2.0);
  const glm::dvec3 head(n * 0.45, dims.ny * 0.45, n * 0.45);
  auto* v = s.volume.data<std::int16_t>();
  auto* t = s.truth.data<std::uint8_t>();
  tbb::parallel_for(std::int64_t(0), dims.nz, [&](std::int64_t k) {
    std::mt19937 rng(opt.seed * 7919u + std::uint32_t(k));
    std::normal_distribution<double> gauss(0.0, 1.0);
    for (std::int64_t j = 0; j < dims.ny; ++j)
      for (std::int64_t i = 0; i < dims.nx; ++i) {
        const glm::dvec3 p = (glm::dvec3(double(i), double(j), double(k)) - c) / head;
        // Lumpy radius so the brain surface is not a plain ellipsoid.
        const double lump = 0.03 * std::sin(7 * std::atan2(p.y, p.x)) * std::cos(5 * p.z);
        const double r = glm::length(p);
        const glm::dvec3 pv = p - glm::dvec3(0, 0.05, 0.05);
        const bool ventricle = std::pow(pv.x / 0.12, 2) + std::pow(pv.y / 0.3, 2) + std::pow(pv.z / 0.15, 2) <= 1;
        double val = 10.0;  // air
        bool brain = false;
        if (r <= 1.0) val = 300.0;            // scalp
        if (r <= 0.93) val = 60.0;            // skull (dark on T1)
        if (r <= 0.85) val = 150.0;           // CSF
        if (r <= 0.80 + lump) { val = 700.0; brain = true; }  // brain
        if (brain && ventricle) val = 150.0;  // ventricles hold CSF, inside the brain mask
        const double bias = 1.0 + 0.15 * p.x + 0.1 * p.y;
        const double re = val * bias + noise * gauss(rng), im = noise * gauss(rng);
        const std::int64_t l = s.volume.linearIndex(i, j, k);
        v[l] = std::int16_t(std::clamp(std::sqrt(re * re + im * im), 0.0, 32000.0));
        t[l] = brain ? 1 : 0;
      }
  });
  s.range = {450.0, 2000.0};
  s.description = "MR-like head phantom: brain (target) inside CSF, skull and scalp, bias field and noise";
  return s;
}

void setSeismicGrid(Volume& v, double dt) {
  v.isSeismic = true;
  v.axes() = {AxisNumbering{1000, 1, "Inline", ""}, AxisNumbering{2000, 1, "Crossline", ""},
              AxisNumbering{0, dt, "Time", "ms"}};
  v.setIndexToWorld(glm::dmat4(glm::dvec4(25, 0, 0, 0), glm::dvec4(0, 25, 0, 0), glm::dvec4(0, 0, dt, 0),
                               glm::dvec4(500000, 6000000, 0, 1)));
}

SynthVolume saltDome(const SynthOptions& opt) {
  // Layered sediments (Ricker-wavelet reflectors, |amplitude| < 1) bent up around a salt
  // dome whose interior is chaotic and strong (|amplitude| > 1.2): the target is both
  // tails of the amplitude, i.e. two ranges.
  const int n = opt.size > 0 ? opt.size : 96;
  const Dims dims{n, std::int64_t(n * 0.85), std::int64_t(n * 1.1)};
  SynthVolume s;
  s.volume = Volume(dims, VoxelType::Float32);
  s.truth = Volume(dims, VoxelType::UInt8);
  s.volume.format = s.truth.format = "synthetic";
  setSeismicGrid(s.volume, 4.0);
  setSeismicGrid(s.truth, 4.0);
  const double noise = opt.noise >= 0 ? opt.noise : 0.05;
  const double cx = (dims.nx - 1) * 0.5, cy = (dims.ny - 1) * 0.5;
  const double top = dims.nz * 0.3, radius = n * 0.25;
  // Dome: a column widening with depth, rounded top at `top`.
  auto saltTop = [=](double x, double y) {
    const double d2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (radius * radius);
    return d2 >= 1.0 ? 1e9 : top + (dims.nz * 0.55) * d2 * d2;
  };
  std::mt19937 layerRng(opt.seed);
  std::uniform_real_distribution<double> amp(0.25, 0.5), sign(-1, 1);
  std::vector<double> layerDepth, layerAmp;
  for (double z = 6; z < dims.nz - 3; z += 9 + 4 * std::abs(sign(layerRng))) {
    layerDepth.push_back(z);
    layerAmp.push_back(amp(layerRng) * (sign(layerRng) < 0 ? -1 : 1));
  }
  float* v = s.volume.data<float>();
  auto* t = s.truth.data<std::uint8_t>();
  tbb::parallel_for(std::int64_t(0), dims.ny, [&](std::int64_t j) {
    std::mt19937 rng(opt.seed * 104729u + std::uint32_t(j));
    std::normal_distribution<double> gauss(0.0, 1.0);
    std::uniform_real_distribution<double> chaos(1.3, 2.5);
    for (std::int64_t i = 0; i < dims.nx; ++i) {
      const double st = saltTop(double(i), double(j));
      const double r = std::sqrt((i - cx) * (i - cx) + (j - cy) * (j - cy));
      const double drag = 10.0 * std::exp(-std::pow(std::max(0.0, r - radius) / (radius * 0.8), 2));  // beds bend up
      for (std::int64_t k = 0; k < dims.nz; ++k) {
        const std::int64_t l = s.volume.linearIndex(i, j, k);
        double a = 0.0;
        const bool salt = double(k) >= st;
        if (salt) {
          a = chaos(rng) * (gauss(rng) < 0 ? -1 : 1);
        } else {
          for (std::size_t L = 0; L < layerDepth.size(); ++L)
            a += layerAmp[L] * ricker(double(k) - (layerDepth[L] - drag), 0.08);
        }
        v[l] = float(a + noise * gauss(rng));
        t[l] = salt ? 1 : 0;
      }
    }
  });
  s.range = {1.2, 100.0};
  s.range2 = TargetRange{-100.0, -1.2};
  s.description = "seismic salt dome: chaotic strong-amplitude salt (target, |a| >= 1.2) in layered sediments";
  return s;
}

SynthVolume faultedHorizon(const SynthOptions& opt) {
  // A strong trough (the event to pick) on a dipping, gently folded surface cut by a
  // normal fault with a throw of 10 samples; weaker reflectors above and below.
  const int n = opt.size > 0 ? opt.size : 100;
  const Dims dims{n, std::int64_t(n * 0.8), std::int64_t(n * 1.0)};
  SynthVolume s;
  s.volume = Volume(dims, VoxelType::Float32);
  s.volume.format = "synthetic";
  setSeismicGrid(s.volume, 4.0);
  const double noise = opt.noise >= 0 ? opt.noise : 0.05;
  s.horizonK.resize(std::size_t(dims.nx * dims.ny));
  const double faultX = dims.nx * 0.55;
  for (std::int64_t j = 0; j < dims.ny; ++j)
    for (std::int64_t i = 0; i < dims.nx; ++i) {
      const double x = double(i), y = double(j);
      const double fault = x + 0.2 * (y - dims.ny / 2.0);  // fault trace oblique to inlines
      double z = dims.nz * 0.45 + 0.08 * x + 3.0 * std::sin(y / 9.0) + 2.0 * std::cos(x / 13.0);
      if (fault > faultX) z += 10.0;
      s.horizonK[std::size_t(i + dims.nx * j)] = float(z);
    }
  std::mt19937 layerRng(opt.seed);
  std::uniform_real_distribution<double> amp(0.2, 0.4);
  float* v = s.volume.data<float>();
  tbb::parallel_for(std::int64_t(0), dims.ny, [&](std::int64_t j) {
    std::mt19937 rng(opt.seed * 15485863u + std::uint32_t(j));
    std::normal_distribution<double> gauss(0.0, 1.0);
    for (std::int64_t i = 0; i < dims.nx; ++i) {
      const double h = s.horizonK[std::size_t(i + dims.nx * j)];
      for (std::int64_t k = 0; k < dims.nz; ++k) {
        double a = -1.5 * ricker(double(k) - h, 0.08);
        // Weak parallel reflectors 14 and more samples away from the event.
        for (int L = -4; L <= 4; ++L)
          if (L != 0) a += (L % 2 ? 0.3 : -0.25) * ricker(double(k) - (h + 14.0 * L), 0.08);
        v[s.volume.linearIndex(i, j, k)] = float(a + noise * gauss(rng));
      }
    }
  });
  s.range = {-100.0, -0.9};
  s.description = "faulted horizon: a strong trough (amplitude -1.5) with a 10-sample normal fault";
  return s;
}

}  // namespace

double ricker(double t, double f) {
  const double a = kPi * kPi * f * f * t * t;
  return (1.0 - 2.0 * a) * std::exp(-a);
}

const std::vector<std::string>& syntheticNames() {
  static const std::vector<std::string> names{"sphere", "peanut", "donut", "mr-phantom", "salt-dome", "faulted-horizon"};
  return names;
}

SynthVolume makeSynthetic(const std::string& name, const SynthOptions& options) {
  if (options.size < 0 || options.size > 2048) throw ValueError("synthetic volume size must be in 1..2048");
  if (name == "sphere") return sphere(options);
  if (name == "peanut") return peanut(options);
  if (name == "donut") return donut(options);
  if (name == "mr-phantom") return mrPhantom(options);
  if (name == "salt-dome") return saltDome(options);
  if (name == "faulted-horizon") return faultedHorizon(options);
  std::string known;
  for (const auto& n : syntheticNames()) known += (known.empty() ? "" : ", ") + n;
  throw ValueError("unknown synthetic volume '" + name + "' (known: " + known + ")");
}

}  // namespace surfwrap

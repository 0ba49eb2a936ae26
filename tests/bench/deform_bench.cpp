// Speed of the deformation (thesis 3.6): one full iteration on a ~1M-vertex mesh against
// one iteration of vtkWindowedSincPolyDataFilter on the same mesh (measured in the same
// run), the cost of Prevent Intersections (thesis 3.6.3: "roughly four times"), showing
// a cached step of a 200k-vertex wrap, and the cache memory of a 200-step wrap.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <string>

#include <vtkCellArray.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkWindowedSincPolyDataFilter.h>

#include "surfwrap/core/classification.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/deform/deformer.h"
#include "surfwrap/deform/iteration_cache.h"
#include "surfwrap/deform/wrap_session.h"
#include "surfwrap/painter/basis_mesh.h"

using namespace surfwrap;

namespace {

constexpr double kPi = std::numbers::pi;

// Closed torus grid (valence 6 everywhere) around the k axis: nu x nv vertices.
TriMesh torusMesh(glm::vec3 c, float R, float r, int nu, int nv) {
  TriMesh m;
  m.positions.reserve(std::size_t(nu) * std::size_t(nv));
  for (int a = 0; a < nu; ++a)
    for (int b = 0; b < nv; ++b) {
      const double u = 2 * kPi * a / nu, v = 2 * kPi * b / nv;
      m.positions.push_back(c + glm::vec3(float((R + r * std::cos(v)) * std::cos(u)), float((R + r * std::cos(v)) * std::sin(u)),
                                          float(r * std::sin(v))));
    }
  auto id = [&](int a, int b) { return std::uint32_t(((a + nu) % nu) * nv + (b + nv) % nv); };
  for (int a = 0; a < nu; ++a)
    for (int b = 0; b < nv; ++b) {
      m.triangles.push_back({id(a, b), id(a + 1, b), id(a + 1, b + 1)});
      m.triangles.push_back({id(a, b), id(a + 1, b + 1), id(a, b + 1)});
    }
  return m;
}

// Torus target (tube radius 16) inside a torus basis (tube radius 24), ring radius 200 so
// the grid's edges are nearly uniform (inner/outer spacing 0.78; thesis 3.6.3 assumes even
// spacing for the proximity spheres): all vertices free for the first steps.
struct TorusCase {
  Volume volume, labels;
  TriMesh basis;
  TorusCase(int nu, int nv) {
    const Dims d{460, 460, 56};
    volume = Volume(d, VoxelType::UInt8);
    const glm::vec3 c(229.5f, 229.5f, 27.5f);
    for (std::int64_t k = 0; k < d.nz; ++k)
      for (std::int64_t j = 0; j < d.ny; ++j)
        for (std::int64_t i = 0; i < d.nx; ++i) {
          const double q = std::hypot(i - c.x, j - c.y) - 200.0, z = k - c.z;
          volume.setValue(i, j, k, q * q + z * z <= 256.0 ? 200.0 : 30.0);
        }
    labels = classify(volume, Classifier(TargetRange{128, 255}));
    basis = torusMesh(c, 200.0f, 24.0f, nu, nv);
  }
};

TorusCase& bigTorus() {
  static TorusCase t(3200, 313);  // 1,001,600 vertices, edges ~0.4-0.5 voxel
  return t;
}

// vtkWindowedSincPolyDataFilter on a copy of the mesh; seconds(n) = wall time of one Update()
// with n smoothing iterations.
struct VtkSinc {
  vtkNew<vtkPolyData> pd;
  vtkNew<vtkWindowedSincPolyDataFilter> f;
  explicit VtkSinc(const TriMesh& mesh) {
    vtkNew<vtkPoints> pts;
    pts->SetDataTypeToFloat();
    pts->SetNumberOfPoints(vtkIdType(mesh.positions.size()));
    for (std::size_t v = 0; v < mesh.positions.size(); ++v)
      pts->SetPoint(vtkIdType(v), mesh.positions[v].x, mesh.positions[v].y, mesh.positions[v].z);
    vtkNew<vtkCellArray> polys;
    for (const auto& t : mesh.triangles) {
      const vtkIdType ids[3] = {t.x, t.y, t.z};
      polys->InsertNextCell(3, ids);
    }
    pd->SetPoints(pts);
    pd->SetPolys(polys);
    f->SetInputData(pd);
    f->BoundarySmoothingOff();
    f->FeatureEdgeSmoothingOff();
    f->NonManifoldSmoothingOff();
  }
  double seconds(int iterations) {
    f->SetNumberOfIterations(iterations);
    f->Modified();
    const auto t0 = std::chrono::steady_clock::now();
    f->Update();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
};

// One iteration = normals, projection, centring, voxel test, fixing, permeability (and the
// guard when on), plus storing the result in the iteration cache. Measured like the VTK
// filter's marginal iteration: the wall time of kRunSteps consecutive iterations divided by
// kRunSteps (so keyframes and the cache's first-touch page faults are amortised as in a real
// wrap), best of kRuns runs from the same state. Every run starts from the same warm state (one
// step after the basis, normals known); the cache is reset before each run, and its memory
// always comes fresh from the kernel (mmap), so no run reuses another's pages. The torus
// target is 10 voxels away, so every vertex moves in every timed step.
constexpr int kRunSteps = 10;
// Best of 9 runs (ours and VTK alike, interleaved): on this shared VM one run in three or four
// can be slowed by the host (CPU, and first-touch page faults, which our runs take on fresh
// cache memory and VTK's reused heap does not), and with the best of 5 a busy spell could
// still slow every run of one side: the ratio moved between 0.88 and 1.15 within ten minutes
// (the best of 3 moved it by +-10% on a quieter host).
constexpr int kRuns = 9;

struct RunTimes {
  double total = 1e300, step = 1e300, append = 1e300;  // seconds per iteration, best run
  StepStats last;
};

// A Deformer at the warm state; run() times one run of kRunSteps iterations into `best`.
struct Runner {
  Deformer d;
  std::vector<glm::vec3> warmPos;
  std::vector<VertexState> warmStates;
  Runner(const TorusCase& t, const DeformParams& p) : d(t.basis, t.volume, t.labels, p) {
    d.step();
    warmPos = d.positions();
    warmStates = d.states();
  }
  // Runs from a given state instead.
  Runner(const TorusCase& t, const DeformParams& p, std::vector<glm::vec3> pos, std::vector<VertexState> st)
      : d(t.basis, t.volume, t.labels, p), warmPos(std::move(pos)), warmStates(std::move(st)) {}
  void run(RunTimes& best) {
    IterationCache cache;
    d.setState(warmPos, warmStates);
    cache.reset(d.positions(), d.states());
    d.step();  // recomputes the normals that setState() dropped: not timed
    cache.append(d.positions4(), d.states(), d.moved(), d.restated(), StepStats{});
    double stepS = 0.0, appendS = 0.0;
    for (int k = 0; k < kRunSteps; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      best.last = d.step();
      const auto t1 = std::chrono::steady_clock::now();
      cache.append(d.positions4(), d.states(), d.moved(), d.restated(), best.last);
      const auto t2 = std::chrono::steady_clock::now();
      stepS += std::chrono::duration<double>(t1 - t0).count();
      appendS += std::chrono::duration<double>(t2 - t1).count();
    }
    best.total = std::min(best.total, (stepS + appendS) / kRunSteps);
    best.step = std::min(best.step, stepS / kRunSteps);
    best.append = std::min(best.append, appendS / kRunSteps);
  }
};

// One benchmark iteration = kRuns runs of ours, each followed by VTK's four Updates; repeat
// with --benchmark_repetitions and take medians. VTK's marginal iteration is the least-squares
// slope of its best-of-kRuns Update() times against 1, 11, 21 and 31 iterations, the 12 Updates
// interleaved: one hiccup moves a slope through four points less than it moved a difference of
// two timings (T(1) alone varied from 111 to 189 ms between runs here).
constexpr int kVtkCounts[4] = {1, 11, 21, 31};
void BM_DeformIteration_1M_vs_VtkWindowedSinc(benchmark::State& state) {
  TorusCase& t = bigTorus();
  const double nv = double(t.basis.positions.size());
  RunTimes ours;
  double best[4] = {1e300, 1e300, 1e300, 1e300};
  for (auto _ : state) {
    // Our runs and VTK's alternate, so both sides see the same load (as for the guard below).
    Runner runner(t, DeformParams{});
    VtkSinc vtk(t.basis);
    for (int r = 0; r < kRuns; ++r) {
      runner.run(ours);
      for (int k = 0; k < 4; ++k) best[k] = std::min(best[k], vtk.seconds(kVtkCounts[k]));
    }
    state.SetIterationTime(ours.total);
  }
  double mx = 0.0, my = 0.0;
  for (int k = 0; k < 4; ++k) mx += kVtkCounts[k] / 4.0, my += best[k] / 4.0;
  double sxy = 0.0, sxx = 0.0;
  for (int k = 0; k < 4; ++k) sxy += (kVtkCounts[k] - mx) * (best[k] - my), sxx += (kVtkCounts[k] - mx) * (kVtkCounts[k] - mx);
  // VTK: one Update() with one iteration (includes the filter's own set-up), and the marginal
  // cost of one more iteration.
  const double oursNs = ours.total * 1e9 / nv, vtkCall = best[0] * 1e9 / nv, vtkIter = sxy / sxx * 1e9 / nv;
  state.counters["vertices"] = nv;
  state.counters["ns_per_vertex"] = oursNs;
  state.counters["vtk_sinc_call_ns_per_vertex"] = vtkCall;
  state.counters["vtk_sinc_iter_ns_per_vertex"] = vtkIter;
  state.counters["ratio_vs_vtk_call"] = oursNs / vtkCall;
  state.counters["ratio_vs_vtk_iter"] = oursNs / vtkIter;
  state.counters["step_only_ns_per_vertex"] = ours.step * 1e9 / nv;
  state.counters["cache_append_ns_per_vertex"] = ours.append * 1e9 / nv;
}
BENCHMARK(BM_DeformIteration_1M_vs_VtkWindowedSinc)->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(1);

// Plain and guarded runs alternating (best of kRuns each), from the warm state (fromStep 0) or
// from the state after `fromStep` guarded steps, both sides from the same state: the counters
// reverted<suffix>, ns_per_vertex_guard<suffix> and guard_cost_ratio<suffix>.
void guardRatioFrom(benchmark::State& state, const TorusCase& t, const DeformParams& off, const DeformParams& on,
                    int fromStep, const std::string& suffix) {
  std::unique_ptr<Runner> plain, guarded;
  if (fromStep == 0) {
    plain = std::make_unique<Runner>(t, off);
    guarded = std::make_unique<Runner>(t, on);
  } else {
    Deformer warm(t.basis, t.volume, t.labels, on);
    for (int k = 0; k < fromStep; ++k) warm.step();
    plain = std::make_unique<Runner>(t, off, warm.positions(), warm.states());
    guarded = std::make_unique<Runner>(t, on, warm.positions(), warm.states());
  }
  RunTimes p, g;
  for (int r = 0; r < kRuns; ++r) plain->run(p), guarded->run(g);
  const double nv = double(t.basis.positions.size());
  state.counters["reverted" + suffix] = double(g.last.reverted);
  state.counters["ns_per_vertex_guard" + suffix] = g.total * 1e9 / nv;
  state.counters["guard_cost_ratio" + suffix] = g.total / p.total;
}

void BM_PreventIntersectionsCost_1M(benchmark::State& state) {
  TorusCase& t = bigTorus();
  DeformParams off, on;
  on.preventIntersections = true;
  RunTimes plain, guarded;
  for (auto _ : state) {
    // The two sides' runs alternate, so both see the same load on this shared machine (run one
    // side after the other, a busy spell during one side's runs moved the ratio by up to +-20%).
    Runner plainRunner(t, off), guardedRunner(t, on);
    for (int r = 0; r < kRuns; ++r) plainRunner.run(plain), guardedRunner.run(guarded);
    state.SetIterationTime(guarded.total);
  }
  const double nv = double(t.basis.positions.size());
  state.counters["reverted"] = double(guarded.last.reverted);
  state.counters["ns_per_vertex_guard"] = guarded.total * 1e9 / nv;
  state.counters["ns_per_vertex_plain"] = plain.total * 1e9 / nv;
  state.counters["guard_cost_ratio"] = guarded.total / plain.total;
  state.counters["guard_step_only_ratio"] = guarded.step / plain.step;
  // The same from the state after 30 guarded steps. The tube has shrunk, so the free diagonals
  // of its quads are shorter than the guard radius, and the guard stalls the contraction:
  // ~90% of the vertices go back in every step (as documented for contracting bases). The
  // figures above are the first steps of a wrap, these its stalled tail.
  guardRatioFrom(state, t, off, on, 30, "_stalled");
  // The local radius (DeformParams::localGuardRadius, docs/deformation.md Decisions), which
  // does not stall this torus: its first steps, and from the state after 30 of its own steps
  // (where the thesis radius has stalled). The plain runs are the thesis model's step.
  DeformParams local = on;
  local.localGuardRadius = true;
  guardRatioFrom(state, t, off, local, 0, "_local");
  guardRatioFrom(state, t, off, local, 30, "_local_tail");
}
BENCHMARK(BM_PreventIntersectionsCost_1M)->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(1);

// A realistic wrap (at most 200 steps): the MR phantom's brain from its mask dilated by 3 voxels,
// at cell size 1 (about 200k vertices).
struct PhantomWrap {
  SynthVolume sv;
  std::unique_ptr<WrapSession> session;
  PhantomWrap() {
    sv = makeSynthetic("mr-phantom", {256, 1, -1.0});
    const Dims d = sv.truth.dims();
    std::vector<std::uint8_t> a(std::size_t(d.count())), b(a.size());
    for (std::size_t i = 0; i < a.size(); ++i) a[i] = sv.truth.value(std::int64_t(i)) != 0;
    const std::int64_t stride[3] = {1, d.nx, d.nx * d.ny}, len[3] = {d.nx, d.ny, d.nz};
    for (int axis = 0; axis < 3; ++axis) {
      for (std::int64_t l = 0; l < d.count(); ++l) {
        const std::int64_t c = (l / stride[axis]) % len[axis];
        std::uint8_t v = 0;
        for (std::int64_t t = std::max<std::int64_t>(0, c - 3); t <= std::min(len[axis] - 1, c + 3) && !v; ++t)
          v = a[std::size_t(l + (t - c) * stride[axis])];
        b[std::size_t(l)] = v;
      }
      a.swap(b);
    }
    Volume mask = sv.truth.sameGrid(VoxelType::UInt8);
    std::copy(a.begin(), a.end(), mask.data<std::uint8_t>());
    DeformParams p;
    p.maxSteps = 200;
    p.convergence = 0.0;  // exactly 200 steps unless everything is fixed
    session = std::make_unique<WrapSession>(painter::basisMeshFromMask(mask, 1), sv.volume, Classifier(sv.range), p);
    session->run();
  }
};

PhantomWrap& phantom() {
  static PhantomWrap w;
  return w;
}

void BM_ShowCachedStep_PhantomWrap(benchmark::State& state) {
  WrapSession& s = *phantom().session;
  std::mt19937 rng(5);
  std::uniform_int_distribution<std::size_t> pick(0, s.stepCount() - 1);
  std::vector<glm::vec3> pos;
  double worst = 0.0;
  for (auto _ : state) {
    const std::size_t step = pick(rng);
    const auto t0 = std::chrono::steady_clock::now();
    s.positionsAt(step, pos);
    benchmark::DoNotOptimize(pos.data());
    worst = std::max(worst, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  // The slowest step (the one just before a keyframe): per step the best of 5 tries, so
  // a preemption on this shared machine does not count as the cost of the step.
  worst = 0.0;
  for (std::size_t step = 0; step < s.stepCount(); ++step) {
    double best = 1e300;
    for (int r = 0; r < 5; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      s.positionsAt(step, pos);
      best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    worst = std::max(worst, best);
  }
  state.counters["vertices"] = double(s.basis().vertexCount());
  state.counters["steps"] = double(s.stepCount() - 1);
  state.counters["worst_ms"] = worst * 1e3;
}
BENCHMARK(BM_ShowCachedStep_PhantomWrap)->Unit(benchmark::kMillisecond);

void BM_CacheMemory_PhantomWrap(benchmark::State& state) {
  WrapSession& s = *phantom().session;
  for (auto _ : state) benchmark::DoNotOptimize(s.peakCacheBytes());
  const double full = double(s.stepCount()) * double(s.basis().vertexCount()) * (sizeof(glm::vec3) + 1);
  state.counters["vertices"] = double(s.basis().vertexCount());
  state.counters["steps"] = double(s.stepCount() - 1);
  state.counters["fixed_fraction"] = s.statsAt(s.stepCount() - 1).fixedFraction;
  state.counters["peak_cache_MB"] = double(s.peakCacheBytes()) / 1e6;
  state.counters["full_copies_MB"] = full / 1e6;
  state.counters["fraction_of_full"] = double(s.peakCacheBytes()) / full;
  state.counters["run_seconds"] = s.lastRun().seconds;
}
BENCHMARK(BM_CacheMemory_PhantomWrap)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();

// Mesh Painter speed (issue 3): basis mesh vs vtkDiscreteFlyingEdges3D on the same mask,
// one brush dab over a 200-slice slab, onion-skin update for a one-slice bound change.
// VTK baselines run first so the ratios can be printed as counters of our benchmarks.
#include <benchmark/benchmark.h>
#include <vtkDiscreteFlyingEdges3D.h>
#include <vtkImageData.h>
#include <vtkImageThreshold.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkShortArray.h>
#include <vtkUnsignedCharArray.h>

#include <chrono>
#include <ctime>
#include <random>

#include "surfwrap/painter/basis_mesh.h"
#include "surfwrap/painter/painter_model.h"

using namespace surfwrap;
using namespace surfwrap::painter;

namespace {

using Clock = std::chrono::steady_clock;

// 512^3 uint8 mask painted as a ball of radius 200 voxels, built once.
const Volume& ballMask() {
  static const Volume mask = [] {
    Volume m(Dims{512, 512, 512}, VoxelType::UInt8);
    std::uint8_t* p = m.data<std::uint8_t>();
    for (std::int64_t k = 0; k < 512; ++k)
      for (std::int64_t j = 0; j < 512; ++j)
        for (std::int64_t i = 0; i < 512; ++i) {
          const double x = i - 255.5, y = j - 255.5, z = k - 255.5;
          p[m.linearIndex(i, j, k)] = x * x + y * y + z * z < 200.0 * 200.0 ? 1 : 0;
        }
    return m;
  }();
  return mask;
}

double g_vtkSeconds = 0.0, g_vtkCpuSeconds = 0.0;

// Process CPU time of all threads: a fair measure on a shared, loaded machine.
double processCpuSeconds() { return double(std::clock()) / CLOCKS_PER_SEC; }

void BM_VtkDiscreteFlyingEdges3D_Ball512(benchmark::State& state) {
  const Volume& mask = ballMask();
  vtkNew<vtkImageData> image;
  image->SetDimensions(512, 512, 512);
  vtkNew<vtkUnsignedCharArray> scalars;
  scalars->SetArray(const_cast<unsigned char*>(mask.data<std::uint8_t>()), mask.voxelCount(), 1);
  image->GetPointData()->SetScalars(scalars);
  double total = 0, cpu = 0;
  std::int64_t tris = 0;
  for (auto _ : state) {
    vtkNew<vtkDiscreteFlyingEdges3D> fe;
    fe->SetInputData(image);
    fe->SetValue(0, 1.0);
    fe->ComputeNormalsOff();
    fe->ComputeGradientsOff();
    fe->ComputeScalarsOff();
    const auto t0 = Clock::now();
    const double c0 = processCpuSeconds();
    fe->Update();
    cpu += processCpuSeconds() - c0;
    total += std::chrono::duration<double>(Clock::now() - t0).count();
    tris = fe->GetOutput()->GetNumberOfPolys();
  }
  g_vtkSeconds = total / double(state.iterations());
  g_vtkCpuSeconds = cpu / double(state.iterations());
  state.counters["process_cpu_ms"] = g_vtkCpuSeconds * 1e3;
  state.counters["triangles"] = double(tris);
}
BENCHMARK(BM_VtkDiscreteFlyingEdges3D_Ball512)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_BasisMeshFromMask_Ball512_C2(benchmark::State& state) {
  const Volume& mask = ballMask();
  double total = 0, cpu = 0;
  BasisMeshReport rep;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    const double c0 = processCpuSeconds();
    TriMesh mesh = basisMeshFromMask(mask, 2, &rep);
    cpu += processCpuSeconds() - c0;
    total += std::chrono::duration<double>(Clock::now() - t0).count();
    benchmark::DoNotOptimize(mesh.triangles.data());
  }
  const double ours = total / double(state.iterations());
  state.counters["triangles"] = double(rep.triangles);
  state.counters["vertices"] = double(rep.vertices);
  state.counters["mesh_stage_ms"] = rep.seconds * 1e3;  // cells -> mesh, without the mask scan
  const double oursCpu = cpu / double(state.iterations());
  state.counters["process_cpu_ms"] = oursCpu * 1e3;
  if (g_vtkSeconds > 0) state.counters["vtk_over_ours"] = g_vtkSeconds / ours;  // wall time
  if (g_vtkCpuSeconds > 0) state.counters["vtk_over_ours_cpu"] = g_vtkCpuSeconds / oursCpu;
}
BENCHMARK(BM_BasisMeshFromMask_Ball512_C2)->Unit(benchmark::kMillisecond)->Iterations(3);

// Same resolution as the VTK surface (one vertex per voxel corner), for an equal comparison.
void BM_BasisMeshFromMask_Ball512_C1(benchmark::State& state) {
  const Volume& mask = ballMask();
  double cpu = 0;
  BasisMeshReport rep;
  for (auto _ : state) {
    const double c0 = processCpuSeconds();
    TriMesh mesh = basisMeshFromMask(mask, 1, &rep);
    cpu += processCpuSeconds() - c0;
    benchmark::DoNotOptimize(mesh.triangles.data());
  }
  const double oursCpu = cpu / double(state.iterations());
  state.counters["triangles"] = double(rep.triangles);
  state.counters["process_cpu_ms"] = oursCpu * 1e3;
  if (g_vtkCpuSeconds > 0) state.counters["vtk_over_ours_cpu"] = g_vtkCpuSeconds / oursCpu;
}
BENCHMARK(BM_BasisMeshFromMask_Ball512_C1)->Unit(benchmark::kMillisecond)->Iterations(2);

// The cells -> mesh stage alone (single-threaded: the CPU column is exact under load).
void BM_BuildBasisMesh_BallCells256(benchmark::State& state) {
  static const CellGrid cells = cellsFromMask(ballMask(), 2);
  BasisMeshReport rep;
  for (auto _ : state) {
    TriMesh mesh = buildBasisMesh(cells, 2, &rep, ballMask().dims());
    benchmark::DoNotOptimize(mesh.triangles.data());
  }
  state.counters["triangles"] = double(rep.triangles);
}
BENCHMARK(BM_BuildBasisMesh_BallCells256)->Unit(benchmark::kMillisecond)->Iterations(5);

// ---- brush dab: radius 20 over a 200-slice slab at C = 1 -------------------------------

const Volume& noisyTargetForward();

const Volume& seismicLike() {
  static const Volume v(Dims{512, 512, 200}, VoxelType::Int16);
  return v;
}

void BM_BrushDab_R20_Slab200_C1(benchmark::State& state) {
  const Orientation o = Orientation(state.range(0));
  PainterModel model(seismicLike(), 1);
  // The slab spans 200 slices along the orientation's normal.
  model.setRange(o, 0, 199);
  model.setCurrentSlice(o, 100);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> pos(25.0, 175.0);
  for (auto _ : state) {
    const EditResult r = model.dab(o, pos(rng), pos(rng), 20.0);  // a one-dab stroke (incl. undo delta)
    benchmark::DoNotOptimize(r.cellsChanged);
  }
  state.SetLabel(orientationName(o));
}
BENCHMARK(BM_BrushDab_R20_Slab200_C1)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);

// Baseline: the same cylinder written into a dense vtkImageData label map (what a
// VTK-labelmap painter does per dab).
void BM_VtkDenseLabelmapDab_R20_Slab200(benchmark::State& state) {
  vtkNew<vtkImageData> labels;
  labels->SetDimensions(512, 512, 200);
  labels->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
  auto* p = static_cast<unsigned char*>(labels->GetScalarPointer());
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> pos(25.0, 175.0);
  for (auto _ : state) {
    const double cu = pos(rng), cv = pos(rng);
    for (int k = 0; k < 200; ++k)
      for (int j = int(cv) - 21; j <= int(cv) + 21; ++j)
        for (int i = int(cu) - 21; i <= int(cu) + 21; ++i)
          if ((i - cu) * (i - cu) + (j - cv) * (j - cv) <= 400.0) p[std::size_t(i + 512 * (j + 512 * k))] = 1;
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_VtkDenseLabelmapDab_R20_Slab200)->Unit(benchmark::kMicrosecond);

// What the view redraws after each dab: the painted cells and target labels of one slice.
void BM_SliceCellsAndTargets_512x512(benchmark::State& state) {
  PainterModel model(noisyTargetForward(), 1);
  model.setClassifier(Classifier(TargetRange{0, 20}));
  model.setCurrentSlice(Orientation::Time, 100);
  for (int d = 0; d < 20; ++d) model.dab(Orientation::Time, 25.0 * d, 12.0 * d, 20.0);
  for (auto _ : state) {
    benchmark::DoNotOptimize(model.sliceCells(Orientation::Time, 100).values.data());
    benchmark::DoNotOptimize(model.sliceTargets(Orientation::Time, 100).values.data());
  }
}
BENCHMARK(BM_SliceCellsAndTargets_512x512)->Unit(benchmark::kMicrosecond);

// ---- onion skin: one-slice bound change on 512x512x200 --------------------------------

const Volume& noisyTarget() {
  static const Volume v = [] {
    Volume vol(Dims{512, 512, 200}, VoxelType::Int16);
    std::mt19937 rng(3);
    std::uniform_int_distribution<int> val(0, 999);
    std::int16_t* p = vol.data<std::int16_t>();
    for (std::int64_t i = 0; i < vol.voxelCount(); ++i) p[i] = std::int16_t(val(rng));
    return vol;
  }();
  return v;
}

const Volume& noisyTargetForward() { return noisyTarget(); }

void BM_OnionSkin_OneSliceBoundChange(benchmark::State& state) {
  const Orientation o = Orientation(state.range(0));
  PainterModel model(noisyTarget(), 1);
  model.setClassifier(Classifier(TargetRange{0, 20}));
  const int n = model.sliceCount(o);
  model.setRange(o, 10, n - 11);
  model.onionSkin(o);
  int sign = 1;
  for (auto _ : state) {
    model.stepBound(o, Bound::Upper, sign);  // one slice at C = 1
    sign = -sign;
    benchmark::DoNotOptimize(model.onionSkin(o).values.data());
  }
  state.SetLabel(orientationName(o));
}
BENCHMARK(BM_OnionSkin_OneSliceBoundChange)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);

// Baselines: recomputing the composite from scratch, ours and with vtkImageThreshold over
// the slab's extent (Time orientation, 180 slices).
void BM_OnionSkin_FullRecompute_Time(benchmark::State& state) {
  PainterModel model(noisyTarget(), 1);
  model.setClassifier(Classifier(TargetRange{0, 20}));
  model.setRange(Orientation::Time, 10, 189);
  for (auto _ : state) benchmark::DoNotOptimize(model.onionSkinRecomputed(Orientation::Time).values.data());
}
BENCHMARK(BM_OnionSkin_FullRecompute_Time)->Unit(benchmark::kMillisecond);

void BM_VtkImageThreshold_Slab180(benchmark::State& state) {
  const Volume& vol = noisyTarget();
  vtkNew<vtkImageData> image;
  image->SetDimensions(512, 512, 200);
  vtkNew<vtkShortArray> scalars;
  scalars->SetArray(const_cast<short*>(vol.data<std::int16_t>()), vol.voxelCount(), 1);
  image->GetPointData()->SetScalars(scalars);
  for (auto _ : state) {
    vtkNew<vtkImageThreshold> th;
    th->SetInputData(image);
    th->ThresholdBetween(0, 20);
    th->SetInValue(1);
    th->SetOutValue(0);
    th->SetOutputScalarTypeToUnsignedChar();
    int extent[6] = {0, 511, 0, 511, 10, 189};
    th->UpdateExtent(extent);
    benchmark::DoNotOptimize(th->GetOutput()->GetScalarPointer());
  }
}
BENCHMARK(BM_VtkImageThreshold_Slab180)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

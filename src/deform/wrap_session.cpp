#include "surfwrap/deform/wrap_session.h"

#include <chrono>
#include <cmath>
#include <new>
#include <string>

#include "surfwrap/core/error.h"
#include "surfwrap/deform/iteration_cache.h"

namespace surfwrap {

struct WrapSession::Impl {
  const Volume& volume;
  Volume labels;
  Classifier classifier;
  std::unique_ptr<Deformer> deformer;
  IterationCache cache;
  std::size_t startedInside = 0;
  RunSummary last;

  Impl(const Volume& v, Classifier c) : volume(v), classifier(c) {}
};

WrapSession::WrapSession(TriMesh basis, const Volume& volume, Classifier classifier, DeformParams params)
    : impl_(std::make_unique<Impl>(volume, classifier)) {
  params.validate();
  if (basis.empty() || basis.positions.empty()) throw ValueError("the basis mesh is empty (no triangles)");
  if (volume.empty()) throw ValueError("the target volume is empty");
  // The basis must touch the volume somewhere, or there is nothing to wrap.
  const glm::vec3 hi(float(volume.nx()) - 0.5f, float(volume.ny()) - 0.5f, float(volume.nz()) - 0.5f);
  bool anyInside = false;
  for (const auto& p : basis.positions)
    if (p.x >= -0.5f && p.y >= -0.5f && p.z >= -0.5f && p.x < hi.x && p.y < hi.y && p.z < hi.z) {
      anyInside = true;
      break;
    }
  if (!anyInside) throw ValueError("the basis mesh lies entirely outside the target volume");

  impl_->labels = classify(volume, impl_->classifier);
  const std::uint8_t* lab = impl_->labels.data<std::uint8_t>();
  // A vertex exactly on a voxel face (cell corners of painted bases sit at k - 0.5) counts
  // as inside only if the voxels on both sides are target, so a tight basis is not flagged.
  auto onTarget = [&](const glm::vec3& p) {
    std::int64_t lo[3], up[3];
    for (int a = 0; a < 3; ++a) {
      const double x = double(p[a]);
      lo[a] = std::int64_t(std::floor(x + 0.5));
      up[a] = (x - std::floor(x) == 0.5) ? std::int64_t(std::floor(x)) : lo[a];
      if (up[a] < lo[a]) std::swap(up[a], lo[a]);
    }
    for (std::int64_t k = lo[2]; k <= up[2]; ++k)
      for (std::int64_t j = lo[1]; j <= up[1]; ++j)
        for (std::int64_t i = lo[0]; i <= up[0]; ++i)
          if (!volume.contains(i, j, k) || lab[volume.linearIndex(i, j, k)] == 0) return false;
    return true;
  };
  for (const auto& p : basis.positions) impl_->startedInside += onTarget(p);
  impl_->deformer = std::make_unique<Deformer>(std::move(basis), volume, impl_->labels, params);
  impl_->cache.reset(impl_->deformer->positions(), impl_->deformer->states());
  impl_->last.startedInsideTarget = impl_->startedInside;
}

WrapSession::~WrapSession() = default;

RunSummary WrapSession::run(Progress* progress) {
  auto& d = *impl_->deformer;
  auto& cache = impl_->cache;
  const auto t0 = std::chrono::steady_clock::now();
  const TriMesh& basis = d.mesh();
  d.setState(basis.positions, std::vector<VertexState>(basis.positions.size(), VertexState::Free));
  cache.reset(d.positions(), d.states());
  RunSummary& sum = impl_->last;
  sum = RunSummary{};
  sum.startedInsideTarget = impl_->startedInside;
  const int maxSteps = d.params().maxSteps;
  auto finish = [&] {
    sum.stepsComputed = cache.size() - 1;
    sum.fixedFraction = cache.statsAt(cache.size() - 1).fixedFraction;
    sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  const std::size_t nv = basis.positions.size();
  std::size_t stalledRun = 0;  // consecutive steps that sent back over half the vertices
  try {
    for (int s = 1; s <= maxSteps; ++s) {
      reportProgress(progress, double(s - 1) / double(maxSteps), "wrapping");
      const StepStats st = d.step();
      cache.append(d.positions4(), d.states(), d.moved(), d.restated(), st);
      stalledRun = 2 * st.reverted > nv ? stalledRun + 1 : 0;
      if (stalledRun == RunSummary::kGuardStallSteps && sum.guardStalledAt == 0)
        sum.guardStalledAt = std::size_t(s) + 1 - RunSummary::kGuardStallSteps;
      if (st.maxMotion <= d.params().convergence) {
        sum.converged = true;
        break;
      }
    }
  } catch (const CancelledError&) {
    finish();  // the states computed so far stay available
    throw;
  } catch (const std::bad_alloc&) {
    // The step or the cache ran out of memory: the cache still holds every state before it
    // (append() has the strong guarantee), and the deformer is set from the cache before any
    // later use (Run, Tighten), so the half-made step is simply dropped.
    sum.outOfMemory = true;
  }
  finish();
  reportProgress(progress, 1.0, "wrapping");
  return sum;
}

std::size_t WrapSession::stepCount() const { return impl_->cache.size(); }

void WrapSession::positionsAt(std::size_t step, std::vector<glm::vec3>& out) const { impl_->cache.positionsAt(step, out); }

TriMesh WrapSession::meshAt(std::size_t step) const {
  TriMesh m;
  impl_->cache.positionsAt(step, m.positions);
  m.triangles = impl_->deformer->mesh().triangles;
  return m;
}

std::vector<VertexState> WrapSession::statesAt(std::size_t step) const {
  std::vector<VertexState> s;
  impl_->cache.statesAt(step, s);
  return s;
}

const StepStats& WrapSession::statsAt(std::size_t step) const { return impl_->cache.statsAt(step); }

std::size_t WrapSession::tighten(std::size_t fromStep, int passes) {
  if (passes < 1) throw ValueError("tighten needs at least one pass");
  auto& cache = impl_->cache;
  std::vector<glm::vec3> pos;
  std::vector<VertexState> st;
  cache.positionsAt(fromStep, pos);  // throws for a step out of range
  cache.statesAt(fromStep, st);
  auto& d = *impl_->deformer;
  StepStats stats;
  try {
    d.setState(pos, st);
    stats = d.tighten(passes);
  } catch (const std::bad_alloc&) {
    throw ResourceError("out of memory: Tighten Mesh could not run on step " + std::to_string(fromStep) +
                        "; nothing changed");
  }
  // Memory running out from here on leaves the cache at step fromStep (truncate() and append()
  // keep it consistent): the later steps are gone, as every Tighten discards them.
  try {
    cache.truncate(fromStep);
    cache.append(d.positions4(), d.states(), d.moved(), d.restated(), stats);
  } catch (const std::bad_alloc&) {
    throw ResourceError("out of memory: Tighten Mesh could not store its result; the steps after step " +
                        std::to_string(fromStep) + " were discarded");
  }
  return cache.size() - 1;
}

const TriMesh& WrapSession::basis() const { return impl_->deformer->mesh(); }
const MeshTopology& WrapSession::topology() const { return impl_->deformer->topology(); }
const DeformParams& WrapSession::params() const { return impl_->deformer->params(); }
std::size_t WrapSession::cacheBytes() const { return impl_->cache.bytes(); }
std::size_t WrapSession::peakCacheBytes() const { return impl_->cache.peakBytes(); }
std::size_t WrapSession::startedInsideTarget() const { return impl_->startedInside; }
const Volume& WrapSession::targetLabels() const { return impl_->labels; }
const RunSummary& WrapSession::lastRun() const { return impl_->last; }

}  // namespace surfwrap

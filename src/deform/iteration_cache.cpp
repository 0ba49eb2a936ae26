#include "surfwrap/deform/iteration_cache.h"

#include <algorithm>
#include <string>

#include "surfwrap/core/error.h"

#include <cstdlib>

#include <tbb/parallel_for.h>
#include <new>
#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace surfwrap {

namespace detail {

constexpr std::size_t kHugePage = std::size_t(2) << 20;

void* allocateCacheBlock(std::size_t bytes) {
  if (bytes >= kHugePage) {
    const std::size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
    if (void* p = std::aligned_alloc(kHugePage, rounded)) {
#if defined(__linux__)
      madvise(p, rounded, MADV_HUGEPAGE);  // a hint: failure just means 4 KB pages
#endif
      return p;
    }
    throw std::bad_alloc();
  }
  if (void* p = std::malloc(bytes ? bytes : 1)) return p;
  throw std::bad_alloc();
}

void freeCacheBlock(void* p, std::size_t) noexcept { std::free(p); }

}  // namespace detail

namespace {
constexpr std::size_t kPerStepOverhead = sizeof(StepStats) + 4 * sizeof(std::vector<int>);
}

void IterationCache::reset(std::span<const glm::vec3> positions, std::span<const VertexState> states) {
  if (positions.size() != states.size()) throw ValueError("positions and states differ in size");
  vertexCount_ = positions.size();
  keyframes_.clear();
  deltas_.clear();
  stats_.clear();
  keyframes_.push_back({0, {positions.begin(), positions.end()}, {states.begin(), states.end()}});
  deltas_.emplace_back();
  stats_.push_back(StepStats{});
  std::size_t fixed = 0;
  for (auto s : states) fixed += s == VertexState::Fixed;
  stats_.back().fixedFraction = vertexCount_ ? double(fixed) / double(vertexCount_) : 0.0;
  entriesSinceKeyframe_ = 0;
  peakBytes_ = 0;
  recount();
}

void IterationCache::append(std::span<const glm::vec3> positions, std::span<const VertexState> states,
                            std::span<const std::uint32_t> moved, std::span<const std::uint32_t> restated,
                            const StepStats& stats) {
  if (keyframes_.empty()) throw ValueError("iteration cache used before reset()");
  if (positions.size() != vertexCount_ || states.size() != vertexCount_)
    throw ValueError("mesh state size differs from the cached mesh");
  const std::size_t step = stats_.size();
  stats_.push_back(stats);
  const std::size_t entries = moved.size() + restated.size();
  if (double(entriesSinceKeyframe_ + entries) > keyframeFactor_ * double(vertexCount_)) {
    keyframes_.push_back({step, {positions.begin(), positions.end()}, {states.begin(), states.end()}});
    deltas_.emplace_back();
    entriesSinceKeyframe_ = 0;
  } else {
    Delta d;
    d.moved.assign(moved.begin(), moved.end());
    d.positions.resize(moved.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, moved.size(), 16384), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t k = r.begin(); k < r.end(); ++k) d.positions[k] = positions[moved[k]];
    });
    d.restated.assign(restated.begin(), restated.end());
    d.states.resize(restated.size());
    for (std::size_t k = 0; k < restated.size(); ++k) d.states[k] = states[restated[k]];
    entriesSinceKeyframe_ += entries;
    deltas_.push_back(std::move(d));
  }
  recount();
}

void IterationCache::truncate(std::size_t last) {
  checkStep(last);
  stats_.resize(last + 1);
  deltas_.resize(last + 1);
  while (keyframes_.back().step > last) keyframes_.pop_back();
  entriesSinceKeyframe_ = 0;
  for (std::size_t s = keyframes_.back().step + 1; s <= last; ++s)
    entriesSinceKeyframe_ += deltas_[s].moved.size() + deltas_[s].restated.size();
  recount();
}

void IterationCache::recount() {
  std::size_t b = 0;
  for (const auto& k : keyframes_) b += k.positions.size() * sizeof(glm::vec3) + k.states.size() + sizeof(Keyframe);
  for (const auto& d : deltas_) b += d.bytes() + kPerStepOverhead;
  bytes_ = b;
  peakBytes_ = std::max(peakBytes_, bytes_);
}

void IterationCache::checkStep(std::size_t step) const {
  if (step >= stats_.size())
    throw ValueError("step " + std::to_string(step) + " is not computed (" + std::to_string(stats_.size()) +
                     " states cached)");
}

const IterationCache::Keyframe& IterationCache::keyframeFor(std::size_t step) const {
  auto it = std::upper_bound(keyframes_.begin(), keyframes_.end(), step,
                             [](std::size_t s, const Keyframe& k) { return s < k.step; });
  return *(it - 1);
}

void IterationCache::positionsAt(std::size_t step, std::vector<glm::vec3>& out) const {
  checkStep(step);
  const Keyframe& kf = keyframeFor(step);
  out.assign(kf.positions.begin(), kf.positions.end());
  for (std::size_t s = kf.step + 1; s <= step; ++s) {
    const Delta& d = deltas_[s];
    for (std::size_t k = 0; k < d.moved.size(); ++k) out[d.moved[k]] = d.positions[k];
  }
}

void IterationCache::statesAt(std::size_t step, std::vector<VertexState>& out) const {
  checkStep(step);
  const Keyframe& kf = keyframeFor(step);
  out.assign(kf.states.begin(), kf.states.end());
  for (std::size_t s = kf.step + 1; s <= step; ++s) {
    const Delta& d = deltas_[s];
    for (std::size_t k = 0; k < d.restated.size(); ++k) out[d.restated[k]] = d.states[k];
  }
}

const StepStats& IterationCache::statsAt(std::size_t step) const {
  checkStep(step);
  return stats_[step];
}

}  // namespace surfwrap

#pragma once
// Cache of the mesh states M_0..M_n of a wrap (thesis 3.6: "the complete state of the mesh
// is cached at each iteration"), stored so memory follows what moves: full keyframes
// (positions + states) and, for the steps in between, sparse deltas of the vertices whose
// position or state changed. Fixed vertices cost nothing per step.
//
// A new keyframe is taken once the deltas since the last one hold more than
// `keyframeFactor` x vertexCount entries, so rebuilding any state costs at most one copy
// plus keyframeFactor x vertexCount sequential writes, whatever the step.
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "surfwrap/deform/deformer.h"

namespace surfwrap {

namespace detail {
/// Allocates big blocks on transparent huge pages where the OS offers them (Linux
/// madvise mode): a wrap writes its cache once, and 4 KB page faults would dominate.
void* allocateCacheBlock(std::size_t bytes);
void freeCacheBlock(void* p, std::size_t bytes) noexcept;

template <class T> struct CacheAllocator {
  using value_type = T;
  CacheAllocator() = default;
  template <class U> CacheAllocator(const CacheAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(allocateCacheBlock(n * sizeof(T))); }
  void deallocate(T* p, std::size_t n) noexcept { freeCacheBlock(p, n * sizeof(T)); }
  template <class U> bool operator==(const CacheAllocator<U>&) const noexcept { return true; }
};
template <class T> using CacheVector = std::vector<T, CacheAllocator<T>>;
}  // namespace detail

class IterationCache {
public:
  /// keyframeFactor: delta entries (per vertex) allowed between keyframes. Default 3.
  explicit IterationCache(double keyframeFactor = 3.0) : keyframeFactor_(keyframeFactor) {}

  /// Forgets everything and stores M_0.
  void reset(std::span<const glm::vec3> positions, std::span<const VertexState> states);
  /// Appends M_{n+1}: `moved` / `restated` = ascending indices of the vertices whose
  /// position / state differs from M_n (Deformer::moved(), Deformer::restated()).
  void append(std::span<const glm::vec3> positions, std::span<const VertexState> states,
              std::span<const std::uint32_t> moved, std::span<const std::uint32_t> restated,
              const StepStats& stats);
  /// Keeps M_0..M_last only.
  void truncate(std::size_t last);

  std::size_t size() const { return stats_.size(); }  ///< number of states (n + 1)
  std::size_t vertexCount() const { return vertexCount_; }
  /// Rebuilds state `step`. Throws ValueError if out of range.
  void positionsAt(std::size_t step, std::vector<glm::vec3>& out) const;
  void statesAt(std::size_t step, std::vector<VertexState>& out) const;
  const StepStats& statsAt(std::size_t step) const;

  std::size_t bytes() const { return bytes_; }
  std::size_t peakBytes() const { return peakBytes_; }
  std::size_t keyframeCount() const { return keyframes_.size(); }
  /// Bytes of one full copy of a state (positions + states), for comparisons.
  std::size_t fullStateBytes() const { return vertexCount_ * (sizeof(glm::vec3) + sizeof(VertexState)); }

private:
  struct Keyframe {
    std::size_t step = 0;
    detail::CacheVector<glm::vec3> positions;
    detail::CacheVector<VertexState> states;
  };
  struct Delta {  // M_{step-1} -> M_step; empty for keyframe steps
    detail::CacheVector<std::uint32_t> moved;     // vertices whose position changed
    detail::CacheVector<glm::vec3> positions;     // their new positions
    detail::CacheVector<std::uint32_t> restated;  // vertices whose state changed
    detail::CacheVector<VertexState> states;      // their new states
    std::size_t bytes() const {
      return moved.size() * 4 + positions.size() * sizeof(glm::vec3) + restated.size() * 4 + states.size();
    }
  };
  const Keyframe& keyframeFor(std::size_t step) const;
  void checkStep(std::size_t step) const;
  void recount();

  double keyframeFactor_;
  std::size_t vertexCount_ = 0;
  std::vector<Keyframe> keyframes_;  // ascending step, keyframes_[0].step == 0
  std::vector<Delta> deltas_;        // one per state (deltas_[0] unused)
  std::vector<StepStats> stats_;
  std::size_t entriesSinceKeyframe_ = 0;
  std::size_t bytes_ = 0, peakBytes_ = 0;
};

}  // namespace surfwrap

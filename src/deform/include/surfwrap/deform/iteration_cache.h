#pragma once
// Cache of the mesh states M_0..M_n of a wrap (thesis 3.6: "the complete state of the mesh
// is cached at each iteration"), stored so memory follows what moves: full keyframes
// (positions + states) and, for the steps in between, sparse deltas of the vertices whose
// position or state changed. Fixed vertices cost nothing per step.
//
// A new keyframe is taken once the deltas since the last one hold more than
// `keyframeFactor` x vertexCount entries, so rebuilding any state costs at most one copy
// plus keyframeFactor x vertexCount sequential writes, whatever the step.
//
// A delta stores each moved vertex's new position losslessly as the change of its float bits
// relative to the vertex's change in the previous step (a smooth motion repeats itself): three
// zigzag residuals, for eight consecutive moved vertices at a time packed in as many bits as the
// largest needs (~1-2 bytes per moved vertex in a smooth wrap instead of 16), else behind a tag
// byte with their byte counts. Fresh memory is what an append costs on a VM (first-touch page
// faults 0.05-3 ns per byte here, huge pages at the low end), so bytes are time: the codes go
// one after the other into big huge-page blocks (CodeArena).
#include <cstdint>
#include <mutex>
#include <new>
#include <span>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "surfwrap/deform/deformer.h"
#include "surfwrap/deform/huge_pages.h"

namespace surfwrap {

namespace detail {
// A wrap writes its cache once, and 4 KB page faults would dominate: huge pages.
template <class T> using CacheVector = HugeVector<T>;
/// Tests only: the encoder takes its portable code even where AVX2 codes a group of eight entries
/// in SIMD lanes (both must write the same bytes). Set it between appends.
void forceScalarCacheEncoderForTesting(bool force);
/// Tests only: after `skip` more successful memory allocations of the cache's step data (a
/// keyframe or a block of delta codes), the next one throws std::bad_alloc, once. -1 = never.
void failCacheAllocationForTesting(int skip);
}  // namespace detail

class IterationCache {
public:
  /// keyframeFactor: delta entries (per vertex) allowed between keyframes. Default 4: a delta
  /// entry decodes in ~1-2 ns (showing a step), a keyframe costs 13 bytes per vertex.
  explicit IterationCache(double keyframeFactor = 4.0) : keyframeFactor_(keyframeFactor) {}
  IterationCache(const IterationCache&) = delete;
  IterationCache& operator=(const IterationCache&) = delete;

  /// Forgets everything and stores M_0.
  void reset(std::span<const glm::vec3> positions, std::span<const VertexState> states);
  /// Appends M_{n+1}: `moved` / `restated` = ascending indices of the vertices whose
  /// position / state differs from M_n (Deformer::moved(), Deformer::restated()). Strong
  /// guarantee: if it throws (std::bad_alloc when memory runs out, ValueError for bad lists),
  /// the cache holds M_0..M_n exactly as before and the same append may be retried.
  void append(std::span<const glm::vec3> positions, std::span<const VertexState> states,
              std::span<const std::uint32_t> moved, std::span<const std::uint32_t> restated,
              const StepStats& stats);
  /// The same from (x, y, z, w) positions (Deformer::positions4(); w is ignored): no conversion.
  void append(std::span<const glm::vec4> positions, std::span<const VertexState> states,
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

  struct Predictor {  // internal (public only for the encoder's helpers)
    glm::ivec3 change;
    std::uint32_t stamp;
  };

private:
  struct Keyframe {  // positions then states in one block, so it gets huge pages (13 bytes per vertex)
    std::size_t step = 0;
    std::size_t vertices = 0;
    detail::CacheVector<std::uint8_t> data;
    Keyframe(std::size_t s, std::span<const glm::vec4> p, std::span<const VertexState> st);  // keeps x, y, z
    std::span<const glm::vec3> positions() const {
      return {reinterpret_cast<const glm::vec3*>(data.data()), vertices};
    }
    std::span<const VertexState> states() const {
      return {reinterpret_cast<const VertexState*>(data.data() + vertices * sizeof(glm::vec3)), vertices};
    }
  };
  struct Chunk {               // consecutive entries of a step's moved list, within one vertex block
    std::uint32_t firstVertex;  // its first moved vertex
    std::uint32_t count;        // its entries
    std::uint64_t offset;       // where its bytes start in Delta::code
  };
  struct Delta {  // M_{step-1} -> M_step; empty for keyframe steps
    std::size_t movedCount = 0;                   // vertices whose position changed
    detail::CacheVector<Chunk> chunks;            // decodable in parallel
    const std::uint8_t* code = nullptr;           // runs of moved indices + coded residuals, in arena_
    std::size_t codeBytes = 0;
    std::size_t arenaBlock = 0;                   // where code lies in arena_
    detail::CacheVector<std::uint32_t> restated;  // vertices whose state changed
    detail::CacheVector<VertexState> states;      // their new states
    std::size_t bytes() const {
      return chunks.size() * sizeof(Chunk) + codeBytes + restated.size() * 4 + states.size();
    }
  };
  // The deltas' codes, one after the other in big blocks on huge pages: a delta of a few MB
  // would otherwise get its own mapping, whose last huge page is zeroed whole, or (under 2 MB)
  // malloc's 4 KB pages, first-touch faults at ~3 ns per byte on this VM.
  class CodeArena {
  public:
    CodeArena() = default;
    CodeArena(const CodeArena&) = delete;
    CodeArena& operator=(const CodeArena&) = delete;
    ~CodeArena() { clear(); }
    /// n contiguous bytes (uninitialised) after the last ones; `block` = the block they are in.
    std::uint8_t* allocate(std::size_t n, std::size_t blockBytes, std::size_t& block);
    /// Keeps blocks 0..block, that one up to `end` (the end of the last allocation kept).
    void rewind(std::size_t block, const std::uint8_t* end);
    void clear();
  private:
    struct Block {
      std::uint8_t* data;
      std::size_t capacity, used;
    };
    std::vector<Block> blocks_;
  };
  // Positions of a state plus the predictor of the next delta: each vertex's bit change in
  // the step it last moved (`stamp`), in one 16-byte record (one cache line per vertex).
  // The cache keeps one for its last state (to encode) and one as scratch for rebuilding
  // (under `decodeMutex_`).
  struct Tail {
    // (x, y, z, w) from pos() on, and the predictors from predictors() on: 16-byte records.
    // Both start some records into their block, ~1 KB apart and from the deformer's positions
    // (the encoder's input, on a 2 MB boundary): the encoder loads vertex v's records in one
    // array and stores them in another, and at equal address bits 0-11 (4K aliasing) the
    // loads wait for the stores.
    static constexpr std::size_t kShift = 68, kPredShift = 136;  // 1088 and 2176 bytes
    detail::CacheVector<glm::vec4> positions;
    detail::CacheVector<Predictor> pred;
    glm::vec4* pos() { return positions.data() + kShift; }
    Predictor* predictors() { return pred.data() + kPredShift; }
  };
  const Keyframe& keyframeFor(std::size_t step) const;
  void checkStep(std::size_t step) const;
  void recount();
  void encode(std::size_t step, std::span<const glm::vec4> positions, std::span<const std::uint32_t> moved, Delta& d);
  // t = state `step` with its predictor; positions into `positions` (t.positions or a caller's).
  void decode(std::size_t step, std::vector<glm::vec3>& positions, Tail& t) const;
  // The encoder's tail rebuilt from the stored steps (after truncate, or an append that failed
  // after advancing it).
  void restoreTail();

  double keyframeFactor_;
  std::size_t vertexCount_ = 0;
  std::vector<Keyframe> keyframes_;  // ascending step, keyframes_[0].step == 0
  std::vector<Delta> deltas_;        // one per state (deltas_[0] unused)
  std::vector<StepStats> stats_;
  std::size_t entriesSinceKeyframe_ = 0;
  std::size_t bytes_ = 0, peakBytes_ = 0;
  Tail tail_;                         // the last state, for encoding the next delta
  bool tailStale_ = false;            // tail_ is not the last state: restoreTail() first
  mutable Tail scratch_;
  std::vector<std::size_t> chunkStarts_;  // encoder scratch
  detail::CacheVector<std::uint8_t> encodeScratch_;  // huge pages: fresh 4 KB pages cost ~3 ns per byte here
  CodeArena arena_;
  mutable std::mutex decodeMutex_;
};

}  // namespace surfwrap

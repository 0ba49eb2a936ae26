// The iteration cache's compact deltas (coded bit changes against a per-vertex predictor)
// must rebuild every state bit for bit: many vertices (several chunks and decode ranges),
// dense and sparse steps, motions of every size and sign, zero crossings, NaN-free but
// extreme floats, truncation in the middle of a predictor run and continuing from there.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include <tbb/global_control.h>

#include "surfwrap/core/error.h"
#include "surfwrap/deform/iteration_cache.h"

namespace surfwrap {
namespace {

bool sameBits(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(glm::vec3)) == 0;
}

struct Trajectory {
  std::vector<std::vector<glm::vec3>> pos;
  std::vector<std::vector<VertexState>> st;
};

// Step s moves a pattern of vertices: smooth runs (the predictor's case), jumps, sign flips,
// tiny and huge coordinates; every 7th step is sparse, every 11th step moves nothing.
void stepOnce(std::mt19937& rng, int s, std::vector<glm::vec3>& pos, std::vector<VertexState>& st,
              std::vector<std::uint32_t>& moved, std::vector<std::uint32_t>& restated) {
  moved.clear();
  restated.clear();
  std::uniform_real_distribution<float> jump(-1.0f, 1.0f);
  const std::size_t nv = pos.size();
  if (s % 11 == 0) return;
  for (std::uint32_t v = 0; v < nv; ++v) {
    const bool sparse = s % 7 == 0;
    if (sparse ? (v * 2654435761u + std::uint32_t(s)) % 97 != 0 : (v + std::uint32_t(s)) % 13 == 0) continue;
    glm::vec3 q = pos[v];
    switch (v % 5) {
      case 0: q += glm::vec3(0.25f, -0.125f, 0.01f); break;                // smooth
      case 1: q += glm::vec3(jump(rng), jump(rng), jump(rng)); break;     // random
      case 2: q = -q + glm::vec3(1e-3f); break;                            // sign flips
      case 3: q *= (s % 2 ? 1e6f : 1e-6f); break;                          // huge / tiny
      default: q.x = std::nextafter(q.x, 1e30f); break;                    // one ulp
    }
    if (q == pos[v] && std::memcmp(&q, &pos[v], sizeof q) == 0) continue;
    pos[v] = q;
    moved.push_back(v);
    if (v % 3 == 0) {
      st[v] = st[v] == VertexState::Fixed ? VertexState::Free : VertexState::Fixed;
      restated.push_back(v);
    }
  }
}

TEST(IterationCacheTest, CompactDeltasRebuildEveryStateExactlyAtAnyThreadCount) {
  const std::size_t nv = 70001;  // > 8 chunks of 8192 moved entries and > 16 decode ranges
  for (int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    std::mt19937 rng(11);
    std::vector<glm::vec3> pos(nv);
    for (std::size_t v = 0; v < nv; ++v) pos[v] = glm::vec3(float(v % 300) * 0.7f, float(v / 300) * 0.3f, 0.5f);
    std::vector<VertexState> st(nv, VertexState::Free);
    IterationCache cache(4.0);
    cache.reset(pos, st);
    Trajectory truth{{pos}, {st}};
    std::vector<std::uint32_t> moved, restated;
    for (int s = 1; s <= 40; ++s) {
      stepOnce(rng, s, pos, st, moved, restated);
      cache.append(pos, st, moved, restated, StepStats{});
      truth.pos.push_back(pos);
      truth.st.push_back(st);
    }
    EXPECT_GT(cache.keyframeCount(), 3u);
    for (std::size_t s = 0; s < truth.pos.size(); ++s) {
      std::vector<glm::vec3> p;
      std::vector<VertexState> q;
      cache.positionsAt(s, p);
      cache.statesAt(s, q);
      ASSERT_TRUE(sameBits(p, truth.pos[s])) << "step " << s << ", " << threads << " threads";
      ASSERT_EQ(q, truth.st[s]) << "step " << s;
    }
    // Truncate inside a run of deltas, continue with different motion: still exact.
    cache.truncate(22);
    pos = truth.pos[22];
    st = truth.st[22];
    truth.pos.resize(23);
    truth.st.resize(23);
    for (int s = 23; s <= 30; ++s) {
      stepOnce(rng, s + 100, pos, st, moved, restated);
      cache.append(pos, st, moved, restated, StepStats{});
      truth.pos.push_back(pos);
      truth.st.push_back(st);
    }
    ASSERT_EQ(cache.size(), 31u);
    for (std::size_t s = 20; s < truth.pos.size(); ++s) {
      std::vector<glm::vec3> p;
      cache.positionsAt(s, p);
      ASSERT_TRUE(sameBits(p, truth.pos[s])) << "after truncate, step " << s;
    }
  }
}

TEST(IterationCacheTest, SmoothMotionCostsAboutOneBytePerMovedVertex) {
  // Every vertex moves by the same small amount each step (the steady state of a wrap): the bit
  // change repeats up to an ulp or so, so eight consecutive vertices' residuals pack into a
  // group of a few bits per coordinate, not 16 bytes per vertex (4 one by one).
  const std::size_t nv = 50000;
  std::vector<glm::vec3> pos(nv);
  for (std::size_t v = 0; v < nv; ++v) pos[v] = glm::vec3(100.0f + float(v % 200), 50.0f + float(v / 200) * 0.2f, 40.0f);
  std::vector<VertexState> st(nv, VertexState::Free);
  std::vector<std::uint32_t> all(nv);
  for (std::uint32_t v = 0; v < nv; ++v) all[v] = v;
  IterationCache cache(100.0);  // no keyframe in this test
  cache.reset(pos, st);
  cache.append(pos, st, {}, {}, StepStats{});
  const std::size_t before = cache.bytes();
  for (int s = 0; s < 10; ++s) {
    for (auto& p : pos) p += glm::vec3(0.001f, -0.002f, 0.0005f);
    cache.append(pos, st, all, {}, StepStats{});
  }
  EXPECT_EQ(cache.keyframeCount(), 1u);
  const double perVertexStep = double(cache.bytes() - before) / (10.0 * double(nv));
  EXPECT_LT(perVertexStep, 1.2) << perVertexStep;  // measured 0.77 (the first step has no predictor)
  std::vector<glm::vec3> p;
  cache.positionsAt(cache.size() - 1, p);
  EXPECT_TRUE(sameBits(p, pos));
}

TEST(IterationCacheTest, IrregularAndSmoothMotionInTheSameStepRebuildExactly) {
  // Block 0 (vertices 0-4095) jumps at random: its residuals take 4 bytes each, so its chunk
  // goes raw (14 bytes per entry). Block 1 moves smoothly: coded, a few bytes per entry. Both
  // rebuild exactly, and the smooth block keeps predicting across the mixed steps.
  const std::size_t nv = 8192;
  std::vector<glm::vec3> pos(nv);
  for (std::size_t v = 0; v < nv; ++v) pos[v] = glm::vec3(float(v % 64), float(v / 64), 7.0f);
  std::vector<VertexState> st(nv, VertexState::Free);
  std::vector<std::uint32_t> all(nv);
  for (std::uint32_t v = 0; v < nv; ++v) all[v] = v;
  IterationCache cache(100.0);
  cache.reset(pos, st);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> jump(-1e4f, 1e4f);
  std::vector<std::vector<glm::vec3>> truth{pos};
  std::vector<std::size_t> bytes{cache.bytes()};
  for (int s = 0; s < 4; ++s) {
    for (std::size_t v = 0; v < nv; ++v)
      pos[v] = v < 4096 ? glm::vec3(jump(rng), jump(rng), jump(rng)) : pos[v] + glm::vec3(0.01f, 0.02f, -0.01f);
    cache.append(pos, st, all, {}, StepStats{});
    truth.push_back(pos);
    bytes.push_back(cache.bytes());
  }
  const double perEntry = double(bytes[4] - bytes[3]) / double(nv);  // both blocks, steady state
  EXPECT_GT(perEntry, 0.5 * 13.0);        // random bits do not compress
  EXPECT_LT(perEntry, 0.5 * 14.0 + 3.0);  // and the smooth half costs a few bytes per entry
  std::vector<glm::vec3> p;
  for (std::size_t s = 0; s < truth.size(); ++s) {
    cache.positionsAt(s, p);
    EXPECT_TRUE(sameBits(p, truth[s])) << "step " << s;
  }
}

TEST(IterationCacheTest, Avx2AndPortableEncodersWriteTheSameBytes) {
  // Where AVX2 is available the encoder codes each group of eight entries in AVX2 lanes: the
  // same bytes as the portable code (the size after every append, every state rebuilt), over
  // runs of every length and alignment, residuals of every size (bit-packed groups and groups
  // of 2, 3 and 4 bytes per value), predictor hits and misses, raw chunks and keyframes.
  const std::size_t nv = 20011;
  auto run = [&](bool oneByOne) {
    detail::forceScalarCacheEncoderForTesting(oneByOne);
    std::mt19937 rng(23);
    std::vector<glm::vec3> pos(nv);
    for (std::size_t v = 0; v < nv; ++v) pos[v] = glm::vec3(float(v % 150) * 0.9f, float(v / 150) * 0.4f, 3.0f);
    std::vector<VertexState> st(nv, VertexState::Free);
    std::vector<std::uint32_t> moved, restated, all(nv);
    for (std::uint32_t v = 0; v < nv; ++v) all[v] = v;
    IterationCache cache(3.0);
    cache.reset(pos, st);
    std::vector<std::size_t> sizes;
    std::vector<std::vector<glm::vec3>> truth{pos};
    for (int s = 1; s <= 24; ++s) {
      if (s % 3 == 0) {  // everything moves smoothly: long runs, predicted
        for (std::size_t v = 0; v < nv; ++v) pos[v] += glm::vec3(0.01f, -0.02f * float(v % 3), 0.005f);
        cache.append(pos, st, all, {}, StepStats{});
      } else if (s % 3 == 1 && s > 12) {
        // Everything jitters, with a different amplitude per group of eight (2^-2 .. 2^-22):
        // residuals of every width, so groups of every size code.
        std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
        for (std::size_t v = 0; v < nv; ++v) {
          const float amp = std::ldexp(1.0f, -(2 + 4 * int((v / 8) % 6)));
          pos[v] += amp * glm::vec3(unit(rng), unit(rng), unit(rng));
        }
        cache.append(pos, st, all, {}, StepStats{});
      } else {
        stepOnce(rng, s, pos, st, moved, restated);
        cache.append(pos, st, moved, restated, StepStats{});
      }
      sizes.push_back(cache.bytes());
      truth.push_back(pos);
    }
    std::vector<glm::vec3> p;
    for (std::size_t s = 0; s < truth.size(); ++s) {
      cache.positionsAt(s, p);
      EXPECT_TRUE(sameBits(p, truth[s])) << "step " << s << (oneByOne ? ", portable" : ", AVX2");
    }
    detail::forceScalarCacheEncoderForTesting(false);
    return sizes;
  };
  const auto wide = run(false), single = run(true);
  EXPECT_EQ(wide, single);
}

// Memory running out in an append (the delta's code block or a keyframe) leaves the cache as it
// was: every earlier state rebuilds exactly, and the same append retried (and the wrap
// continued) stays exact. The encoder moves its tail state on before the code block is
// allocated, so without the rebuild of the tail the retried step would be coded against the
// state it is meant to reach and rebuild wrong.
TEST(IterationCacheTest, AnAppendThatRunsOutOfMemoryChangesNothing) {
  // Keyframe factors: deltas only, a keyframe every step, and a mix.
  for (const double factor : {1e9, 0.01, 2.0}) {
    const std::size_t nv = 20000;
    std::mt19937 rng(5);
    std::vector<glm::vec3> pos(nv);
    for (std::size_t v = 0; v < nv; ++v) pos[v] = glm::vec3(float(v % 200) * 0.5f, float(v / 200) * 0.5f, 1.0f);
    std::vector<VertexState> st(nv, VertexState::Free);
    IterationCache cache(factor);
    cache.reset(pos, st);
    Trajectory truth{{pos}, {st}};
    std::vector<std::uint32_t> moved, restated;
    for (int s = 1; s <= 16; ++s) {
      stepOnce(rng, s, pos, st, moved, restated);
      if (s % 3 == 1) {  // steps 1, 4, ..., 16: the first after the basis, a sparse one (7) among them
        const std::size_t size = cache.size(), bytes = cache.bytes(), keyframes = cache.keyframeCount();
        detail::failCacheAllocationForTesting(0);
        EXPECT_THROW(cache.append(pos, st, moved, restated, StepStats{}), std::bad_alloc) << "step " << s;
        detail::failCacheAllocationForTesting(-1);
        ASSERT_EQ(cache.size(), size);
        EXPECT_EQ(cache.bytes(), bytes);
        EXPECT_EQ(cache.keyframeCount(), keyframes);
        std::vector<glm::vec3> p;
        cache.positionsAt(size - 1, p);
        ASSERT_TRUE(sameBits(p, truth.pos.back())) << "after the failed append of step " << s;
      }
      cache.append(pos, st, moved, restated, StepStats{});
      truth.pos.push_back(pos);
      truth.st.push_back(st);
    }
    if (factor > 1e8) {
      EXPECT_EQ(cache.keyframeCount(), 1u);
    } else if (factor < 0.1) {
      EXPECT_EQ(cache.keyframeCount(), cache.size() - 1);  // every step but the empty step 11
    }
    for (std::size_t s = 0; s < truth.pos.size(); ++s) {
      std::vector<glm::vec3> p;
      std::vector<VertexState> q;
      cache.positionsAt(s, p);
      cache.statesAt(s, q);
      ASSERT_TRUE(sameBits(p, truth.pos[s])) << "step " << s << ", keyframe factor " << factor;
      ASSERT_EQ(q, truth.st[s]) << "step " << s;
    }
  }
}

TEST(IterationCacheTest, RejectsUnsortedOrOutOfRangeMovedLists) {
  std::vector<glm::vec3> pos(10, glm::vec3(1.0f));
  std::vector<VertexState> st(10, VertexState::Free);
  IterationCache cache;
  cache.reset(pos, st);
  const std::vector<std::uint32_t> unsorted{3, 2}, outside{4, 10};
  EXPECT_THROW(cache.append(pos, st, unsorted, {}, StepStats{}), ValueError);
  EXPECT_THROW(cache.append(pos, st, outside, {}, StepStats{}), ValueError);
  EXPECT_EQ(cache.size(), 1u);  // nothing appended
  pos[2] = glm::vec3(2.0f);
  const std::vector<std::uint32_t> ok{2};
  cache.append(pos, st, ok, {}, StepStats{});
  std::vector<glm::vec3> p;
  cache.positionsAt(1, p);
  EXPECT_TRUE(sameBits(p, pos));
  // The same checks when the step becomes a keyframe (a tiny keyframe factor forces it), and
  // for the restated list: typed errors, nothing appended.
  IterationCache keyframing(0.01);
  keyframing.reset(pos, st);
  EXPECT_THROW(keyframing.append(pos, st, outside, {}, StepStats{}), ValueError);
  EXPECT_THROW(keyframing.append(pos, st, unsorted, {}, StepStats{}), ValueError);
  EXPECT_THROW(keyframing.append(pos, st, ok, outside, StepStats{}), ValueError);
  EXPECT_EQ(keyframing.size(), 1u);
  keyframing.append(pos, st, ok, {}, StepStats{});
  keyframing.positionsAt(1, p);
  EXPECT_TRUE(sameBits(p, pos));
}

}  // namespace
}  // namespace surfwrap

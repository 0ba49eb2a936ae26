#pragma once
// The deform layer's big per-vertex arrays (the iteration cache, the deformer's scratch) on transparent huge pages
// (Linux, madvise mode). A million-vertex mesh's arrays span thousands of 4 KB pages each; a step streams through a
// dozen of them, and on 4 KB pages the TLB misses and the prefetchers' stops at every page boundary cost a few percent
// of the step. Allocations below 2 MB use malloc.
#include <cstddef>
#include <new>
#include <utility>
#include <vector>

namespace surfwrap::detail {

/// Big blocks come straight from the kernel (mmap, huge pages advised; freed with munmap), so
/// no run reuses another's pages. Throws std::bad_alloc.
void* allocateHugeBlock(std::size_t bytes);
void freeHugeBlock(void* p, std::size_t bytes) noexcept;

template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(allocateHugeBlock(n * sizeof(T))); }
  // resize() default-initialises (no zero fill): the users write every element before reading it.
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
  void deallocate(T* p, std::size_t n) noexcept { freeHugeBlock(p, n * sizeof(T)); }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const noexcept {
    return true;
  }
};
template <class T>
using HugeVector = std::vector<T, HugePageAllocator<T>>;

}  // namespace surfwrap::detail

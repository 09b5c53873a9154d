#pragma once
// A std::vector for arrays of megabytes that are read at random (per-vertex quadrics, face
// lists, sort buffers). On Linux their memory is asked for in 2 MiB pages (transparent huge
// pages, by madvise): a first touch then faults once per 2 MiB instead of once per 4 KiB, and
// random reads miss the TLB far less. Where the kernel has huge pages off, or off Linux, it is
// ordinary memory. Arrays under 2 MiB come from operator new as usual.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <vector>
#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace facet {

template <class T>
struct HugePageAllocator {
  using value_type = T;
  static constexpr std::size_t kPage = std::size_t(2) << 20;

  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}

  T* allocate(std::size_t n) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (n >= kPage / sizeof(T)) {
      if (n > SIZE_MAX / sizeof(T) - 2 * kPage) throw std::bad_array_new_length();
      const std::size_t size = rounded(n);
      // One page more than needed, so that a 2 MiB boundary falls inside; the rest goes back.
      void* p = mmap(nullptr, size + kPage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      if (p == MAP_FAILED) throw std::bad_alloc();
      const auto first = reinterpret_cast<std::uintptr_t>(p);
      const std::uintptr_t at = (first + kPage - 1) & ~std::uintptr_t(kPage - 1);
      if (at > first) munmap(p, at - first);
      munmap(reinterpret_cast<void*>(at + size), first + kPage - at);  // (at < first + kPage)
      madvise(reinterpret_cast<void*>(at), size, MADV_HUGEPAGE);  // a hint: failure is harmless
      return reinterpret_cast<T*>(at);
    }
#endif
    return std::allocator<T>().allocate(n);
  }

  void deallocate(T* p, std::size_t n) noexcept {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (n >= kPage / sizeof(T)) {
      munmap(p, rounded(n));
      return;
    }
#endif
    std::allocator<T>().deallocate(p, n);
  }

  friend bool operator==(const HugePageAllocator&, const HugePageAllocator&) noexcept { return true; }

 private:
  static std::size_t rounded(std::size_t n) { return (n * sizeof(T) + kPage - 1) & ~(kPage - 1); }
};

template <class T>
using BigVector = std::vector<T, HugePageAllocator<T>>;

}  // namespace facet

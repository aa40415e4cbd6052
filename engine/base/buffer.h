// Buffer<T>: a std::vector whose resize() leaves new elements of a trivial type uninitialised,
// big ones in huge pages where the kernel has them.
// A city-scale result array is then first touched by the parallel loop that writes every
// element (its pages fault in on the threads that use them), not zero-filled by one thread.
#pragma once

#include <cstddef>
#include <cstring>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace flashcov {

// Big buffers (≥ kHugeBufferBytes) are mapped on their own, 2 MiB aligned, with the kernel
// asked for transparent huge pages (madvise; no effect where THP is off): a city-scale result
// array then faults in 2 MiB at a time, not 4 KiB (on 10 M points, 59 k faults cost 0.4 s).
// The mapping ends where the array ends, so no huge page reaches past it (no extra RSS).
inline constexpr std::size_t kHugeBufferBytes = std::size_t{8} << 20;
void* AllocateHugeBuffer(std::size_t bytes);  // throws std::bad_alloc
void FreeHugeBuffer(void* p, std::size_t bytes) noexcept;

// Large std::vector arrays (a mesh's vertices, a world's task points) are touched once, front
// to back, and first touch dominates their cost: one page fault per 4 KiB. Asking for
// transparent huge pages on the 2 MiB-aligned part makes it one fault per 2 MiB (on the
// project's VMs, reading a 250 MB mesh went from about 2.5 s to under 1 s). Only a hint:
// harmless where unsupported. Call it before the memory is first written.
void AdviseHugePages(const void* data, std::size_t bytes) noexcept;

// v.reserve(n), the new memory advised for huge pages (v empty before: nothing is copied).
template <class T, class A>
void ReserveLarge(std::vector<T, A>& v, std::size_t n) {
  v.reserve(n);
  AdviseHugePages(v.data(), v.capacity() * sizeof(T));
}

template <class T>
class UninitAllocator : public std::allocator<T> {
 public:
  template <class U>
  struct rebind {
    using other = UninitAllocator<U>;
  };
  UninitAllocator() noexcept = default;
  template <class U>
  UninitAllocator(const UninitAllocator<U>&) noexcept {}

  T* allocate(std::size_t n) {
    if (n > ~std::size_t{0} / sizeof(T)) throw std::bad_array_new_length();
    if (n * sizeof(T) >= kHugeBufferBytes)
      return static_cast<T*>(AllocateHugeBuffer(n * sizeof(T)));
    return std::allocator<T>::allocate(n);
  }
  void deallocate(T* p, std::size_t n) noexcept {
    if (n * sizeof(T) >= kHugeBufferBytes) return FreeHugeBuffer(p, n * sizeof(T));
    std::allocator<T>::deallocate(p, n);
  }

  // Value-less construction is default-initialisation: nothing for a trivial type.
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

template <class T>
using Buffer = std::vector<T, UninitAllocator<T>>;

// v resized to n elements of zero bytes (v's old contents dropped). A big buffer freshly
// mapped (v had less room) is the kernel's zero pages already, and is left untouched: its
// pages fault in only where a later write lands, so a writer that skips zeros (Evaluate's
// step 3) touches a fraction of it. Anything else is cleared front to back.
template <class T>
void ResizeZeroed(Buffer<T>& v, std::size_t n) {
  static_assert(std::is_trivial_v<T>);
  v.clear();
  const bool fresh_mapping = v.capacity() < n && n * sizeof(T) >= kHugeBufferBytes;
  v.resize(n);
  if (!fresh_mapping && n > 0) std::memset(static_cast<void*>(v.data()), 0, n * sizeof(T));
}

}  // namespace flashcov

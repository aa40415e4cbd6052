// Buffer<T>: a std::vector whose resize() leaves new elements of a trivial type uninitialised.
// A city-scale result array is then first touched by the parallel loop that writes every
// element (its pages fault in on the threads that use them), not zero-filled by one thread.
#pragma once

#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace flashcov {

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

}  // namespace flashcov

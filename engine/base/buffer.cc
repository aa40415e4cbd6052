#include "engine/base/buffer.h"

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>

namespace flashcov {

namespace {

constexpr std::size_t kHugePage = std::size_t{2} << 20;

std::size_t PageSize() {
  static const std::size_t page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  return page;
}

std::size_t RoundUp(std::size_t n, std::size_t to) {
  return (n + to - 1) / to * to;
}

}  // namespace

void* AllocateHugeBuffer(std::size_t bytes) {
  const std::size_t length = RoundUp(bytes, PageSize());
  // Over-map by one huge page, keep a 2 MiB aligned window of `length`, unmap the rest.
  const std::size_t mapped = length + kHugePage;
  void* raw = mmap(nullptr, mapped, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED) throw std::bad_alloc();
  const auto begin = reinterpret_cast<std::uintptr_t>(raw);
  const std::uintptr_t aligned = RoundUp(begin, kHugePage);
  if (aligned > begin) munmap(raw, aligned - begin);
  const std::uintptr_t end = begin + mapped, kept_end = aligned + length;
  if (end > kept_end) munmap(reinterpret_cast<void*>(kept_end), end - kept_end);
#ifdef MADV_HUGEPAGE
  madvise(reinterpret_cast<void*>(aligned), length, MADV_HUGEPAGE);  // advice only: may fail
#endif
  return reinterpret_cast<void*>(aligned);
}

void FreeHugeBuffer(void* p, std::size_t bytes) noexcept {
  if (p) munmap(p, RoundUp(bytes, PageSize()));
}

void AdviseHugePages(const void* data, std::size_t bytes) noexcept {
#ifdef MADV_HUGEPAGE
  const auto start = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t begin = RoundUp(start, kHugePage);
  const std::uintptr_t end = (start + bytes) / kHugePage * kHugePage;
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)data;
  (void)bytes;
#endif
}

}  // namespace flashcov

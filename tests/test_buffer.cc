// engine/base/buffer.h: big buffers on their own huge-page-aligned mappings, and ResizeZeroed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "engine/base/buffer.h"

namespace flashcov {
namespace {

TEST(Buffer, BigBuffersAreHugePageAlignedAndBehaveAsVectors) {
  // Below kHugeBufferBytes the standard allocator; from it on a mapping of its own, 2 MiB
  // aligned (for transparent huge pages). Either way a vector: contents survive growth,
  // copies and moves.
  Buffer<std::uint32_t> small(1000);
  for (std::uint32_t i = 0; i < small.size(); ++i) small[i] = i * 3;
  const std::size_t n = kHugeBufferBytes / sizeof(double) + 12345;  // past the threshold
  Buffer<double> big(n);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % (std::size_t{2} << 20), 0u);
  for (std::size_t i = 0; i < n; ++i) big[i] = 0.5 * static_cast<double>(i);
  big.resize(2 * n);  // reallocates: copies into a new mapping
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % (std::size_t{2} << 20), 0u);
  for (std::size_t i = 0; i < n; i += 997) ASSERT_EQ(big[i], 0.5 * static_cast<double>(i)) << i;
  big[2 * n - 1] = -1;  // the last element of the mapping is writable
  Buffer<double> copy = big;
  EXPECT_EQ(copy[n - 1], 0.5 * static_cast<double>(n - 1));
  EXPECT_EQ(copy[2 * n - 1], -1);
  Buffer<double> moved = std::move(copy);
  EXPECT_EQ(moved[12345], 0.5 * 12345);
  moved.resize(10);
  moved.shrink_to_fit();  // back to the standard allocator
  EXPECT_EQ(moved[9], 4.5);
  for (std::uint32_t i = 0; i < small.size(); ++i) ASSERT_EQ(small[i], i * 3);
}

TEST(Buffer, ResizeZeroedGivesZerosWhateverWasThere) {
  // Evaluate's step 3 writes only the non-zero coverage, k and Δ: the rest must read as +0
  // whether the buffer is new (small: the standard allocator, which does not clear; big: a
  // fresh mapping, cleared by the kernel) or recycled from an earlier evaluation.
  const auto all_plus_zero = [](const Buffer<double>& v) {
    for (std::size_t i = 0; i < v.size(); ++i)
      if (std::signbit(v[i]) || v[i] != 0) return false;
    return true;
  };
  const std::size_t big_n = kHugeBufferBytes / sizeof(double) + 777;
  for (const std::size_t n : {std::size_t{1}, std::size_t{1000}, big_n}) {
    SCOPED_TRACE("n " + std::to_string(n));
    Buffer<double> v;
    ResizeZeroed(v, n);
    ASSERT_EQ(v.size(), n);
    EXPECT_TRUE(all_plus_zero(v));
    std::fill(v.begin(), v.end(), -1.5);  // recycled: an earlier evaluation's values
    ResizeZeroed(v, n);
    EXPECT_TRUE(all_plus_zero(v));
    std::fill(v.begin(), v.end(), -0.0);
    ResizeZeroed(v, n / 2 + 1);  // shrinking keeps the room: cleared by hand
    EXPECT_EQ(v.size(), n / 2 + 1);
    EXPECT_TRUE(all_plus_zero(v));
    v.back() = 7;
    ResizeZeroed(v, 2 * n);  // growing: a new allocation, zeros throughout
    EXPECT_EQ(v.size(), 2 * n);
    EXPECT_TRUE(all_plus_zero(v));
  }
  Buffer<std::uint16_t> small(3000, 0xABCD);
  small.clear();
  ResizeZeroed(small, 2000);  // in the room of the old contents
  for (const std::uint16_t x : small) ASSERT_EQ(x, 0);
}

}  // namespace
}  // namespace flashcov

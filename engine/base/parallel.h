// The one thin wrapper over TBB (a habit of the code base: heavy dependencies at the edges). Work
// is cut into blocks whose boundaries do not depend on the thread count; per-block partial results
// are reduced in block order, so every sum is bit-identical for any --threads.
#pragma once

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <cstddef>
#include <memory>

namespace flashcov {

// Limits TBB (and so flashcov's loops) to `threads` workers while alive; 0 = all cores.
class ThreadLimit {
 public:
  explicit ThreadLimit(int threads) {
    if (threads > 0)
      control_ = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                       static_cast<std::size_t>(threads));
  }

 private:
  std::unique_ptr<tbb::global_control> control_;
};

// Calls f(block) for block in [0, block_count), in parallel, one block per task.
template <class F>
void ParallelForBlocks(std::size_t block_count, const F& f) {
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, block_count, 1),
      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t b = r.begin(); b != r.end(); ++b) f(b);
      },
      tbb::simple_partitioner());
}

inline std::size_t BlockCount(std::size_t n, std::size_t block) {
  return (n + block - 1) / block;
}

}  // namespace flashcov

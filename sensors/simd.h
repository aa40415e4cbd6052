// The one CPU-dispatch mechanism of the project: which SIMD level the kernels of the engine
// (engine/coverage/kernels.cc) and of the ray backend (occlusion/occlusion.cc) may use on this
// CPU. Code compiled for a level (`__attribute__((target("avx2")))`) runs only where
// BestSimdLevel() says so.
#pragma once

#if defined(__x86_64__) && defined(__GNUC__)
#define FLASHCOV_X86_SIMD 1
#include <immintrin.h>
#endif

namespace flashcov {

// The instruction sets the kernels can use; kBest is the widest this CPU has.
enum class SimdLevel { kScalar, kSse2, kAvx2, kBest };

// The widest level this CPU runs, decided once: AVX2 where the CPU has it, else SSE2 (the
// x86-64 baseline); scalar on other architectures.
inline SimdLevel BestSimdLevel() {
#ifdef FLASHCOV_X86_SIMD
  static const SimdLevel best =
      __builtin_cpu_supports("avx2") ? SimdLevel::kAvx2 : SimdLevel::kSse2;
  return best;
#else
  return SimdLevel::kScalar;
#endif
}

}  // namespace flashcov

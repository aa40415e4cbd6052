// What the SIMD kernels (engine/kernels.cc: MeasurePoints, SquaredPointBounds,
// MakeVisibilitySegments and their scalar, SSE2 and AVX2 levels, declared in
// engine/evaluator.h) share with the evaluator's own bounds in engine/evaluator.cc. Internal to
// the engine.
#pragma once

#include <cmath>

#if defined(__x86_64__) && defined(__GNUC__)
#define FLASHCOV_X86_SIMD 1
#include <immintrin.h>
#endif

namespace flashcov::evaluator_internal {

// The rest of SquaredPointBound once the largest term g is known (every SIMD level of
// SquaredPointBounds ends in the same operations).
inline double SquaredBoundFromMaxTerm(double g) {
  g -= 1e-9 * (1.0 + std::abs(g));
  if (!(g > 1.0)) return 0.0;
  const double delta = std::ceil(g) - 1.0;
  return g * g * (1.0 + delta * delta);
}

}  // namespace flashcov::evaluator_internal

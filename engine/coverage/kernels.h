// What the SIMD kernels (engine/kernels.cc: MeasurePoints, SquaredPointBounds,
// MakeVisibilitySegments and their scalar, SSE2 and AVX2 levels, declared in
// engine/evaluator.h) share with the evaluator's own bounds in engine/evaluator.cc. Internal to
// the engine.
#pragma once

#include <cmath>

#include "sensors/simd.h"  // FLASHCOV_X86_SIMD, BestSimdLevel

namespace flashcov::evaluator_internal {

// The slack of every lower bound of Γ's largest term (block bounds, point bounds): a bound
// is computed in another order than Γ itself, so its rounding may land a few ulps (≈ 1e-15
// relative) above the exact value; lowering it by 1e-9 (1 + |g|), six orders more, keeps
// it below Γ for any scene, while a bound that close to 1 decides nothing (engine/README.md,
// "Step 0: block bounds and culling").
inline constexpr double kBoundSlack = 1e-9;

// The rest of SquaredPointBound once the largest term g is known (every SIMD level of
// SquaredPointBounds ends in the same operations).
inline double SquaredBoundFromMaxTerm(double g) {
  g -= kBoundSlack * (1.0 + std::abs(g));
  if (!(g > 1.0)) return 0.0;
  const double delta = std::ceil(g) - 1.0;
  return g * g * (1.0 + delta * delta);
}

}  // namespace flashcov::evaluator_internal

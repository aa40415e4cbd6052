// Scalar helpers so that one templated kernel serves values (double) and derivatives
// (Eigen's forward-mode AutoDiffScalar) — by design: Γ is written once.
#pragma once

#include <unsupported/Eigen/AutoDiff>

#include "sensors/types.h"

namespace flashcov {

// Forward-mode dual number with the six pose derivatives (sensors/README.md, "Gradient with V,
// cells and Δ frozen").
using Dual6 = Eigen::AutoDiffScalar<Vec6>;

inline double Value(double x) {
  return x;
}
template <class D>
double Value(const Eigen::AutoDiffScalar<D>& x) {
  return x.value();
}

// A constant of scalar type T (zero derivatives for AutoDiff).
template <class T>
T Constant(double x) {
  return T(x);
}

}  // namespace flashcov

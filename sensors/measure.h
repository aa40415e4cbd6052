// Poses, frames and the per-point performance measure (sensors/README.md, "Euler convention", §4;
// paper eq. 7-12, 25-28). Every function is templated on the scalar so that the gradient
// (sensors/README.md, "Gradient with V, cells and Δ frozen") runs the same code with forward-mode
// AutoDiff: there is one Γ, one Ψ and one d_s in flashcov.
#pragma once

#include <cmath>

#include "sensors/region.h"
#include "sensors/scalar.h"

namespace flashcov {

// eq. 7: q = [x, y, z, η, ω, γ].
template <class T>
struct PoseT {
  Vec3T<T> position;  // r_s, world frame (m)
  Vec3T<T> euler;     // Φ = (η, ω, γ) (rad)
};
using Pose = PoseT<double>;

// sensors/README.md, "Euler convention": R = Rz(γ) · Ry(ω) · Rx(η).
template <class T>
Mat3T<T> RotationFromEuler(const Vec3T<T>& euler) {
  using std::cos;
  using std::sin;
  const T ca = cos(euler[0]), sa = sin(euler[0]);  // η about X
  const T cb = cos(euler[1]), sb = sin(euler[1]);  // ω about Y
  const T cg = cos(euler[2]), sg = sin(euler[2]);  // γ about Z
  Mat3T<T> r;
  r << cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa,  //
      sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa,   //
      -sb, cb * sa, cb * ca;
  return r;
}

// Euler angles (η, ω, γ) of a rotation matrix, inverse of RotationFromEuler (ω in [−π/2, π/2]).
Vec3 EulerFromRotation(const Mat3& r);

// A sensor's frame, computed once per sensor and pose.
template <class T>
struct SensorFrameT {
  Mat3T<T> world_from_sensor;  // R
  Vec3T<T> position;           // r_s
  Vec3T<T> boresight;          // n_s = R J, eq. 11
};

template <class T>
SensorFrameT<T> MakeSensorFrame(const PoseT<T>& pose) {
  SensorFrameT<T> f;
  f.world_from_sensor = RotationFromEuler<T>(pose.euler);
  f.position = pose.position;
  f.boresight = f.world_from_sensor.col(2);  // eq. 11, J = [0, 0, 1]
  return f;
}

// eq. 9: p_s = Rᵀ (r_t − r_s).
template <class T>
Vec3T<T> SensorFromWorld(const SensorFrameT<T>& f, const Vec3& r_t) {
  return f.world_from_sensor.transpose() * (r_t.template cast<T>() - f.position);
}

// eq. 12: n_t from its polar angle ρ and azimuth σ.
inline Vec3 NormalFromAngles(double rho, double sigma) {
  return {std::sin(rho) * std::cos(sigma), std::sin(rho) * std::sin(sigma), std::cos(rho)};
}

// eq. 10 (and sensors/README.md options): cos θ_t = −n_s · n_t, or n_t · (r_s − r_t)/‖r_s − r_t‖
// for `view_angle: ray`; |·| when two-sided; clamped to [−1, 1].
template <class T>
T CosViewAngle(const SensorFrameT<T>& f, const Vec3& r_t, const Vec3& n_t, ViewAngleMode mode,
               bool two_sided) {
  T c;
  if (mode == ViewAngleMode::kBoresight) {
    c = -f.boresight.dot(n_t.template cast<T>());
  } else {
    const Vec3T<T> to_sensor = f.position - r_t.template cast<T>();
    c = to_sensor.dot(n_t.template cast<T>()) / to_sensor.norm();
  }
  if (two_sided && Value(c) < 0) c = -c;
  if (Value(c) > 1) return T(1.0);
  if (Value(c) < -1) return T(-1.0);
  return c;
}

// eq. 25 in sensors/README.md's stable form: Ψ = sqrt((1 − cos θ_t)/(1 + cos θ_t)) / tan(θ_a/2).
// cos θ_t = −1 gives ∞; at θ_t = 0 (the kink) the derivative is 0 (sensors/README.md).
template <class T>
T Psi(const T& cos_view, double tan_half_acceptable) {
  using std::sqrt;
  const double c = Value(cos_view);
  if (c >= 1.0) return T(0.0);
  if (c <= -1.0) return T(kInf);
  return sqrt((1.0 - cos_view) / (1.0 + cos_view)) / tan_half_acceptable;
}

// eq. 27 (sensors/README.md reading): Δ = max(0, ⌈max(Γ, Ψ)⌉ − 1), a floating-point number (∞ stays
// ∞).
inline double Delta(double gamma, double psi) {
  return std::max(0.0, std::ceil(std::max(gamma, psi)) - 1.0);
}

// eq. 26: d_s = sqrt(Γ² + Ψ² + Δ²(Γ + Ψ)²), Δ given (held fixed under differentiation).
template <class T>
T DistanceMeasure(const T& gamma, const T& psi, double delta) {
  using std::sqrt;
  if (!std::isfinite(Value(psi)) || !std::isfinite(delta)) return T(kInf);
  const T sum = gamma + psi;
  return sqrt(gamma * gamma + psi * psi + delta * delta * sum * sum);
}

// eq. 28 without visibility: exp(−μ d_s); 0 when d_s = ∞.
template <class T>
T GeometricCoverage(const T& distance, double decay) {
  using std::exp;
  // exp(x) is exactly 0 for x < −745.2; returning it directly skips libm's slow underflow path
  // (which sets errno), taken by every far pair of a city scene. The value is unchanged.
  constexpr double kExpUnderflow = -746.0;
  if (!std::isfinite(Value(distance)) || -decay * Value(distance) < kExpUnderflow) return T(0.0);
  return exp(-decay * distance);
}

// Everything the measure needs about one sensor model, precomputed once.
struct SensorGeometry {
  SensingRegion region;
  double tan_half_acceptable = 1;  // tan(θ_a/2)
  double decay = 0.01;             // μ
  ViewAngleMode view_angle = ViewAngleMode::kBoresight;
  bool two_sided = false;
};

SensorGeometry MakeSensorGeometry(const SensorModel& model, const DerivedRanges& ranges,
                                  const Application& app);

template <class T>
struct PointMeasureT {
  T gamma;                              // Γ, eq. 24
  T psi;                                // Ψ, eq. 25
  double delta;                         // Δ, eq. 27
  T distance;                           // d_s, eq. 26
  T coverage;                           // exp(−μ d_s): C of eq. 28 for a visible point
  Constraint exit = Constraint::kNone;  // the constraint where the ray from O_c leaves D_E
};
using PointMeasure = PointMeasureT<double>;

// Ψ of eq. 25 for one sensor and one task point.
template <class T>
T PointPsi(const SensorGeometry& g, const SensorFrameT<T>& f, const Vec3& r_t, const Vec3& n_t) {
  return Psi<T>(CosViewAngle<T>(f, r_t, n_t, g.view_angle, g.two_sided), g.tan_half_acceptable);
}

// With `view_angle: boresight` Ψ depends on the normal alone, not on the point: callers may
// reuse it across points with the same normal.
inline bool PsiDependsOnNormalOnly(const SensorGeometry& g) {
  return g.view_angle == ViewAngleMode::kBoresight;
}

// The per-point measure of sensors/README.md given Ψ = PointPsi(g, f, r_t, n_t).
template <class T, bool kWithCoverage = true>
PointMeasureT<T> MeasurePointWithPsi(const SensorGeometry& g, const SensorFrameT<T>& f,
                                     const Vec3& r_t, const T& psi,
                                     const double* fixed_delta = nullptr) {
  PointMeasureT<T> m;
  m.gamma = Gamma<T>(g.region, SensorFromWorld<T>(f, r_t), &m.exit);
  m.psi = psi;
  m.delta = fixed_delta ? *fixed_delta : Delta(Value(m.gamma), Value(m.psi));
  m.distance = DistanceMeasure<T>(m.gamma, m.psi, m.delta);
  m.coverage = kWithCoverage ? GeometricCoverage<T>(m.distance, g.decay) : T(0.0);
  return m;
}

// The per-point measure of sensors/README.md for one sensor and one task point (centroid r_t, unit
// normal n_t, world frame). With `fixed_delta` (the gradient, sensors/README.md, "Gradient with V,
// cells and Δ frozen") Δ is not recomputed. `kWithCoverage = false` leaves `coverage` at 0: for
// callers that only compare d_s.
template <class T, bool kWithCoverage = true>
PointMeasureT<T> MeasurePoint(const SensorGeometry& g, const SensorFrameT<T>& f, const Vec3& r_t,
                              const Vec3& n_t, const double* fixed_delta = nullptr) {
  return MeasurePointWithPsi<T, kWithCoverage>(g, f, r_t, PointPsi<T>(g, f, r_t, n_t), fixed_delta);
}

// engine/README.md: geometrically covered (Γ ≤ 1 and Ψ ≤ 1); with V = 1 the point is covered.
inline bool GeometricallyCovered(double gamma, double psi) {
  return gamma <= 1.0 && psi <= 1.0;
}

}  // namespace flashcov

// The effective sensing region D_E = D_1 ∩ D_2 ∩ D_3 (sensors/README.md, eq. 13-18) and the
// proximity measure Γ (sensors/README.md, eq. 19-24), in the sensor frame.
//
// D_E is kept as six half-spaces a_k·x ≤ β_k (four receiver-pyramid faces, z_min, z_max) and
// the emitter cone F_2(R_lᵀ(x − b)) ≤ 0, z_l ≥ 0. Γ is computed in the gauge form of
// sensors/README.md, which is safe at p = O_c and under automatic differentiation, and agrees with
// the exact ray/boundary exit form l_t / l_i (GammaByExit, kept for tests and diagnostics).
#pragma once

#include <array>

#include "sensors/model.h"
#include "sensors/scalar.h"

namespace flashcov {

// The constraints of D_E, in engine/README.md's tie order (pyramid faces, z_min, z_max, cone).
enum class Constraint : int {
  kFovPosX = 0,  // x ≤ z tan(θ_d,a/2)
  kFovNegX = 1,  // −x ≤ z tan(θ_d,a/2)
  kFovPosY = 2,  // y ≤ z tan(θ_d,e/2)
  kFovNegY = 3,  // −y ≤ z tan(θ_d,e/2)
  kNear = 4,     // z ≥ z_min
  kFar = 5,      // z ≤ z_max
  kCone = 6,     // emitter cone, eq. 14
  kNone = 7,
};
inline constexpr int kHalfSpaceCount = 6;

struct SensingRegion {
  std::array<Vec3, kHalfSpaceCount> normal;    // a_k
  std::array<double, kHalfSpaceCount> offset;  // β_k
  // 1 / (β_k − a_k·O_c): the gauge's scale per half-space (finite: O_c strictly inside).
  std::array<double, kHalfSpaceCount> inv_slack;
  Vec3 center = Vec3::Zero();  // O_c
  double tan_half_az = 0, tan_half_el = 0;
  double z_min = 0, z_max = 0;

  bool has_cone = false;
  Mat3 emitter_from_sensor = Mat3::Identity();  // R_lᵀ
  Vec3 baseline = Vec3::Zero();                 // b
  double cone_inv_tan2_az = 0;                  // 1 / tan²(θ_l,a/2)
  double cone_inv_tan2_el = 0;                  // 1 / tan²(θ_l,e/2)
  Vec3 center_emitter = Vec3::Zero();           // o_l = R_lᵀ(O_c − b)
  double cone_at_center = 0;                    // F_2(o_l) < 0 when O_c is inside the cone
};

// Builds D_E of a model with its derived ranges (no validation).
SensingRegion MakeSensingRegion(const SensorModel& model, const DerivedRanges& ranges);

// eq. 14: F_2 at a point (emitter frame).
template <class T>
T EmitterConeFunction(const SensingRegion& r, const Vec3T<T>& p_emitter) {
  return p_emitter.x() * p_emitter.x() * r.cone_inv_tan2_az +
         p_emitter.y() * p_emitter.y() * r.cone_inv_tan2_el - p_emitter.z() * p_emitter.z();
}

// The largest distance from O_c to a point of the six half-spaces' frustum (its farthest
// corner). The gauge over those half-spaces is at least |p − O_c| / this radius at every
// sensor-frame point p, so Γ ≥ (|r − r_s| − |O_c|) / radius for a world point r and a sensor at
// r_s, whatever the sensor's rotation: what bounds the reach of a sensor that moves and turns
// (apps/README.md, "mpirun").
double RegionRadius(const SensingRegion& r);

// Membership (closed sets), sensor-frame points.
bool InReceiverPyramid(const SensingRegion& r, const Vec3& p);  // D_1, eq. 13
bool InEmitterCone(const SensingRegion& r, const Vec3& p);      // D_2, eq. 14 (one nappe)
bool InDepthSlab(const SensingRegion& r, const Vec3& p);        // D_3, eq. 15-17
bool InSensingRegion(const SensingRegion& r, const Vec3& p);    // D_E, eq. 18
// O_c strictly inside D_E (every slack positive, F_2(o_l) < 0 with z_l > 0).
bool CenterStrictlyInside(const SensingRegion& r);

// eq. 19-24 in gauge form: Γ = max(max_k a_k·D / (β_k − a_k·O_c), u_cone), D = p − O_c.
// `active` (optional) receives the constraint attaining the maximum (first in tie order).
template <class T>
T Gamma(const SensingRegion& r, const Vec3T<T>& p_sensor, Constraint* active = nullptr) {
  const Vec3T<T> d = p_sensor - r.center.template cast<T>();
  T best = T(-kInf);
  int arg = static_cast<int>(Constraint::kNone);
  for (int k = 0; k < kHalfSpaceCount; ++k) {
    const T term = (r.normal[k].template cast<T>().dot(d)) * r.inv_slack[k];
    if (Value(term) > Value(best)) {
      best = term;
      arg = k;
    }
  }
  if (r.has_cone) {
    // Largest positive root u of F_2(o_l) u² + B u + Q(D_l) = 0 (sensors/README.md): u = 1/s where
    // the ray o_l + s D_l leaves the nappe. F_2(o_l) < 0, so the quadratic is proper.
    const Vec3T<T> dl = r.emitter_from_sensor.template cast<T>() * d;
    const Vec3& o = r.center_emitter;
    const T q = EmitterConeFunction<T>(r, dl);
    const T b = 2.0 * (o.x() * dl.x() * r.cone_inv_tan2_az + o.y() * dl.y() * r.cone_inv_tan2_el -
                       o.z() * dl.z());
    const double a = r.cone_at_center;
    const T disc = b * b - 4.0 * a * q;
    if (Value(disc) >= 0) {
      using std::sqrt;
      const T sq = sqrt(disc);
      // (B + √disc) / (−2a), in the form without cancellation for B < 0.
      const T u = Value(b) >= 0 ? T((b + sq) / (-2.0 * a)) : T(2.0 * q / (sq - b));
      if (Value(u) > 0 && Value(u) > Value(best)) {
        best = u;
        arg = static_cast<int>(Constraint::kCone);
      }
    }
  }
  if (active) *active = static_cast<Constraint>(arg);
  return Value(best) > 0 ? best : T(0.0);  // Γ = 0 at p = O_c (eq. 20), derivative 0
}

// eq. 21: l_i, the distance from O_c along the unit direction v to ∂D_E (exact exit over the
// six half-spaces and the cone quadratic).
double ExitDistance(const SensingRegion& r, const Vec3& v);
// eq. 24: Γ = l_t / l_i, with Γ = 0 at p = O_c (eq. 20).
double GammaByExit(const SensingRegion& r, const Vec3& p_sensor);

}  // namespace flashcov

// sensors/README.md, "Euler convention" and §4: frames, Γ (eq. 19-24), Ψ (eq. 25), Δ (eq. 27), d_s
// (eq. 26), C (eq. 28).
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "sensors/measure.h"
#include "sensors/region.h"
#include "test_util.h"

namespace flashcov {
namespace {

SensingRegion RegionOf(const SensorModel& m) {
  Application a;
  a.acceptable_view_angle = DegToRad(60);
  return MakeSensingRegion(m, DeriveRanges(m, a));
}

TEST(Gamma, HandComputedWithoutCone) {
  SensorModel m = test::BistaticModel();
  m.emitter_divergence.reset();
  const SensingRegion r = RegionOf(m);
  const double zmin = r.z_min, zmax = r.z_max, zc = (zmin + zmax) / 2;
  const double ta = std::tan(DegToRad(30));
  EXPECT_DOUBLE_EQ(Gamma<double>(r, Vec3(0, 0, zc)), 0.0);  // at O_c
  EXPECT_NEAR(Gamma<double>(r, Vec3(0, 0, zmax)), 1.0, 1e-12);
  EXPECT_NEAR(Gamma<double>(r, Vec3(0, 0, zmin)), 1.0, 1e-12);
  EXPECT_NEAR(Gamma<double>(r, Vec3(0, 0, (zc + zmax) / 2)), 0.5, 1e-12);
  EXPECT_NEAR(Gamma<double>(r, Vec3(zc * ta, 0, zc)), 1.0, 1e-12);   // +x pyramid face
  EXPECT_NEAR(Gamma<double>(r, Vec3(-zc * ta, 0, zc)), 1.0, 1e-12);  // −x face
  EXPECT_NEAR(Gamma<double>(r, Vec3(2 * zc * ta, 0, zc)), 2.0, 1e-12);
  EXPECT_NEAR(Gamma<double>(r, Vec3(0, 0, zc + 3 * (zmax - zc))), 3.0, 1e-12);
  Constraint c;
  Gamma<double>(r, Vec3(0, 0, zmax + 1), &c);
  EXPECT_EQ(c, Constraint::kFar);
  Gamma<double>(r, Vec3(0, 0, zmin - 1), &c);
  EXPECT_EQ(c, Constraint::kNear);
  Gamma<double>(r, Vec3(0, -zc, zc), &c);
  EXPECT_EQ(c, Constraint::kFovNegY);
}

TEST(Gamma, HandComputedCone) {
  // Mono-static cone narrower than the pyramid: the cone's side at depth z_c has Γ = 1.
  SensorModel m = test::BistaticModel();
  m.emitter_baseline = Vec3::Zero();
  m.emitter_rotation = Vec3::Zero();
  m.emitter_divergence = std::array<double, 2>{DegToRad(40), DegToRad(20)};
  const SensingRegion r = RegionOf(m);
  const double zc = (r.z_min + r.z_max) / 2;
  Constraint c;
  EXPECT_NEAR(Gamma<double>(r, Vec3(zc * std::tan(DegToRad(20)), 0, zc), &c), 1.0, 1e-12);
  EXPECT_EQ(c, Constraint::kCone);
  EXPECT_NEAR(Gamma<double>(r, Vec3(0, zc * std::tan(DegToRad(10)), zc), &c), 1.0, 1e-12);
  EXPECT_EQ(c, Constraint::kCone);
  EXPECT_NEAR(Gamma<double>(r, Vec3(0, 2 * zc * std::tan(DegToRad(10)), zc)), 2.0, 1e-12);
}

// Every face of D_E (each pyramid face, z_min, z_max, the cone) for the bi-static model: on the
// boundary point where the ray from O_c leaves, Γ = 1, the membership tests of eq. 13-18 flip,
// Γ is linear along the ray, and the gauge and exact-exit forms agree.
TEST(Gamma, OneOnEveryFaceOfBistaticRegion) {
  const SensingRegion r = RegionOf(test::BistaticModel());
  ASSERT_TRUE(CenterStrictlyInside(r));
  std::mt19937 rng(7);
  std::normal_distribution<double> nd;
  std::set<Constraint> seen;
  for (int trial = 0; trial < 4000; ++trial) {
    Vec3 v(nd(rng), nd(rng), nd(rng));
    v.normalize();
    const double l = ExitDistance(r, v);
    ASSERT_TRUE(std::isfinite(l));
    const Vec3 on = r.center + l * v;
    Constraint c;
    EXPECT_NEAR(Gamma<double>(r, on, &c), 1.0, 1e-9);
    seen.insert(c);
    EXPECT_TRUE(InSensingRegion(r, r.center + l * (1 - 1e-7) * v));
    EXPECT_FALSE(InSensingRegion(r, r.center + l * (1 + 1e-7) * v));
    EXPECT_LT(Gamma<double>(r, r.center + 0.999 * l * v), 1.0);
    EXPECT_NEAR(Gamma<double>(r, r.center + 0.37 * l * v), 0.37, 1e-9);  // linear along rays
    EXPECT_NEAR(Gamma<double>(r, r.center + 2.5 * l * v), 2.5, 1e-9);
    EXPECT_NEAR(GammaByExit(r, r.center + 1.7 * l * v), 1.7, 1e-9);
  }
  EXPECT_EQ(seen.size(), 7u) << "every constraint should be active for some direction";
}

TEST(Gamma, GaugeMatchesExitFormEverywhere) {
  const SensingRegion r = RegionOf(test::BistaticModel());
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-12, 12);
  for (int i = 0; i < 2000; ++i) {
    const Vec3 p(u(rng), u(rng), u(rng));
    EXPECT_NEAR(Gamma<double>(r, p), GammaByExit(r, p), 1e-9 * (1 + GammaByExit(r, p)));
    EXPECT_EQ(Gamma<double>(r, p) <= 1.0, InSensingRegion(r, p)) << p.transpose();
  }
}

TEST(Psi, Equation25) {
  const double ta = std::tan(DegToRad(60) / 2);
  EXPECT_NEAR(Psi<double>(std::cos(DegToRad(60)), ta), 1.0, 1e-12);  // θ_t = θ_a
  EXPECT_DOUBLE_EQ(Psi<double>(1.0, ta), 0.0);                       // θ_t = 0
  EXPECT_NEAR(Psi<double>(std::cos(DegToRad(30)), ta), std::tan(DegToRad(15)) / ta, 1e-12);
  EXPECT_TRUE(std::isinf(Psi<double>(-1.0, ta)));  // facing away
  // The kink at θ_t = 0: derivative 0, not NaN.
  const Dual6 c(1.0, 6, 0);
  const Dual6 psi = Psi<Dual6>(c, ta);
  EXPECT_EQ(psi.value(), 0.0);
  EXPECT_TRUE(psi.derivatives().allFinite());
  EXPECT_EQ(psi.derivatives().norm(), 0.0);
}

TEST(Delta, Equation27SpecReading) {
  EXPECT_EQ(Delta(0.3, 0.2), 0.0);
  EXPECT_EQ(Delta(1.0, 0.0), 0.0);  // on the boundary: inside
  EXPECT_EQ(Delta(1.0 + 1e-12, 0.0), 1.0);
  EXPECT_EQ(Delta(0.1, 2.0), 1.0);
  EXPECT_EQ(Delta(2.5, 0.1), 2.0);
  EXPECT_TRUE(std::isinf(Delta(0.5, kInf)));
}

TEST(DistanceAndCoverage, HandComputed) {
  // Inside: Δ = 0, d_s = sqrt(Γ² + Ψ²).
  EXPECT_NEAR(DistanceMeasure<double>(0.6, 0.8, 0.0), 1.0, 1e-15);
  // Γ = 1.5, Ψ = 0.5: Δ = 1, d_s = sqrt(2.25 + 0.25 + 1 · 4) = sqrt(6.5).
  EXPECT_NEAR(DistanceMeasure<double>(1.5, 0.5, Delta(1.5, 0.5)), std::sqrt(6.5), 1e-15);
  // Γ = 2.5, Ψ = 0: Δ = 2, d_s = sqrt(6.25 + 4 · 6.25) = 2.5 sqrt(5).
  EXPECT_NEAR(DistanceMeasure<double>(2.5, 0.0, Delta(2.5, 0)), 2.5 * std::sqrt(5.0), 1e-14);
  EXPECT_NEAR(GeometricCoverage<double>(std::sqrt(6.5), 0.01), std::exp(-0.01 * std::sqrt(6.5)),
              1e-15);
  EXPECT_EQ(GeometricCoverage<double>(DistanceMeasure<double>(0.5, kInf, kInf), 0.01), 0.0);
}

TEST(Frames, EulerConvention) {
  // [180, 0, 0]: looking straight down; a point 5 m below maps to (0, 0, 5).
  Pose p{Vec3(3, 4, 10), Vec3(kPi, 0, 0)};
  auto f = MakeSensorFrame<double>(p);
  EXPECT_TRUE(f.boresight.isApprox(Vec3(0, 0, -1), 1e-12));
  EXPECT_TRUE(SensorFromWorld<double>(f, Vec3(3, 4, 5)).isApprox(Vec3(0, 0, 5), 1e-12));
  // [90, 0, 90]: R = Rz(90) Ry(0) Rx(90) gives n_s = +X (the reversed order would give −Y).
  p.euler = Vec3(kPi / 2, 0, kPi / 2);
  f = MakeSensorFrame<double>(p);
  EXPECT_NEAR((f.boresight - Vec3(1, 0, 0)).norm(), 0, 1e-12);
  // Identity: looking straight up (sensors/README.md, "Euler convention").
  p.euler = Vec3::Zero();
  EXPECT_TRUE(MakeSensorFrame<double>(p).boresight.isApprox(Vec3(0, 0, 1)));
  // ω about Y: Ry(90°) turns +z into +x.
  p.euler = Vec3(0, kPi / 2, 0);
  EXPECT_NEAR((MakeSensorFrame<double>(p).boresight - Vec3(1, 0, 0)).norm(), 0, 1e-12);
}

TEST(Frames, EulerRoundTrip) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3, 3), half(-1.5, 1.5);
  for (int i = 0; i < 200; ++i) {
    const Vec3 e(u(rng), half(rng), u(rng));
    const Mat3 r = RotationFromEuler<double>(e);
    EXPECT_TRUE(RotationFromEuler<double>(EulerFromRotation(r)).isApprox(r, 1e-10));
  }
}

TEST(Frames, NormalFromAnglesEquation12) {
  EXPECT_TRUE(NormalFromAngles(0, 0).isApprox(Vec3(0, 0, 1)));
  EXPECT_NEAR((NormalFromAngles(kPi / 2, kPi / 2) - Vec3(0, 1, 0)).norm(), 0, 1e-12);
}

TEST(ViewAngle, BoresightRayAndTwoSided) {
  const Pose p{Vec3(0, 0, 10), Vec3(kPi, 0, 0)};  // looking down
  const auto f = MakeSensorFrame<double>(p);
  const Vec3 up(0, 0, 1);
  EXPECT_NEAR(CosViewAngle<double>(f, Vec3(5, 0, 0), up, ViewAngleMode::kBoresight, false), 1.0,
              1e-12);
  // ray mode: from (5, 0, 0) to the sensor, cos = 10 / sqrt(125).
  EXPECT_NEAR(CosViewAngle<double>(f, Vec3(5, 0, 0), up, ViewAngleMode::kRay, false),
              10 / std::sqrt(125.0), 1e-12);
  // A face pointing down is seen from behind: cos = −1 unless two-sided.
  EXPECT_NEAR(CosViewAngle<double>(f, Vec3(5, 0, 0), -up, ViewAngleMode::kBoresight, false), -1.0,
              1e-12);
  EXPECT_NEAR(CosViewAngle<double>(f, Vec3(5, 0, 0), -up, ViewAngleMode::kBoresight, true), 1.0,
              1e-12);
}

TEST(MeasurePoint, AutoDiffMatchesCentralDifferences) {
  SensorGeometry g;
  g.region = RegionOf(test::BistaticModel());
  g.tan_half_acceptable = std::tan(DegToRad(35));
  g.decay = 0.3;
  const Pose p0{Vec3(0.2, -0.3, 5.5), Vec3(kPi - 0.1, 0.05, 0.2)};
  const Vec3 target(0.8, 0.4, 0.1), normal = Vec3(0.1, -0.2, 1).normalized();
  PoseT<Dual6> pd;
  for (int k = 0; k < 3; ++k) {
    pd.position[k] = Dual6(p0.position[k], 6, k);
    pd.euler[k] = Dual6(p0.euler[k], 6, 3 + k);
  }
  const auto md = MeasurePoint<Dual6>(g, MakeSensorFrame<Dual6>(pd), target, normal);
  const double delta = md.delta;
  for (int k = 0; k < 6; ++k) {
    const double h = 1e-6;
    Pose a = p0, b = p0;
    (k < 3 ? a.position[k] : a.euler[k - 3]) += h;
    (k < 3 ? b.position[k] : b.euler[k - 3]) -= h;
    const double ca =
        MeasurePoint<double>(g, MakeSensorFrame<double>(a), target, normal, &delta).coverage;
    const double cb =
        MeasurePoint<double>(g, MakeSensorFrame<double>(b), target, normal, &delta).coverage;
    EXPECT_NEAR(md.coverage.derivatives()[k], (ca - cb) / (2 * h), 1e-7) << "component " << k;
  }
}

}  // namespace
}  // namespace flashcov

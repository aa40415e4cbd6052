// sensors/README.md-3: derived ranges (paper Table I/II) and the sensing region's membership tests.
#include <gtest/gtest.h>

#include "sensors/error.h"
#include "sensors/measure.h"
#include "sensors/model.h"
#include "sensors/region.h"

namespace flashcov {
namespace {

SensorModel Vu8() {
  SensorModel m;
  m.name = "vu8";
  m.receiver_fov_azimuth = DegToRad(92);
  m.receiver_fov_elevation = DegToRad(3);
  m.emitter_divergence = std::array<double, 2>{DegToRad(100), DegToRad(3)};
  m.width_px = 8;
  m.height_px = 1;
  m.pulse_width_s = 20e-9;
  m.nominal_range = 34;
  return m;
}

Application App() {
  Application a;
  a.acceptable_view_angle = DegToRad(60);
  return a;
}

TEST(Resolution, PaperTableTwo) {
  // eq. 1-3 at z_r = 1.37 m (sensors/README.md, "Paper check").
  EXPECT_NEAR(LateralResolutionV(DegToRad(3), 1, 1.37), 0.0717, 5e-5);
  EXPECT_NEAR(DepthResolution(20e-9, 20e-9), 2.998, 5e-4);
  EXPECT_NEAR(DepthResolution(20e-9, 20e-9), 299792458.0 * 20e-9 / 2, 1e-12);
  EXPECT_NEAR(LateralResolutionH(DegToRad(92), 8, 1.37), 0.3547, 5e-5);
  EXPECT_NEAR(LateralResolutionH(DegToRad(90), 8, 1.37), 0.3425, 5e-5);  // the paper's 0.34
}

TEST(Resolution, TimerCoarserThanPulse) {
  EXPECT_DOUBLE_EQ(DepthResolution(5e-9, 10e-9), kSpeedOfLight * 10e-9 / 2);
  EXPECT_DOUBLE_EQ(DepthResolution(10e-9, 5e-9), kSpeedOfLight * 10e-9 / 2);
}

TEST(Ranges, MinimumAndMaximum) {
  EXPECT_DOUBLE_EQ(MinimumRange(1, 3, 2), 3);             // eq. 4
  EXPECT_DOUBLE_EQ(MaximumRange(34, 15.45, 100), 15.45);  // eq. 5
  // eq. 6 (diagonal reading): z_h = R_d w / (2 tan(θ_d,a/2)); VU8 with R_d = 4 m.
  EXPECT_NEAR(ResolutionLimitedRange(4.0, DegToRad(92), 8), 4.0 * 8 / (2 * std::tan(DegToRad(46))),
              1e-12);
  EXPECT_NEAR(ResolutionLimitedRange(4.0, DegToRad(92), 8), 15.45, 5e-3);  // apps/README.md example
}

TEST(Ranges, DeriveVu8) {
  Application a = App();
  a.required_resolution = 4.0;
  const DerivedRanges d = DeriveRanges(Vu8(), a);
  EXPECT_NEAR(d.R_c, 2.99792458, 1e-9);
  EXPECT_DOUBLE_EQ(d.z_min, d.R_c);
  EXPECT_NEAR(d.z_h, 15.4518, 1e-3);
  EXPECT_NEAR(d.z_v, 4.0 / (2 * std::tan(DegToRad(1.5))), 1e-9);  // 76.4 m: not binding
  EXPECT_DOUBLE_EQ(d.z_max, d.z_h);
  EXPECT_DOUBLE_EQ(d.center.z(), (d.z_min + d.z_max) / 2);
  // Without R_d, z_h = z_v = ∞ and z_max = z_n.
  const DerivedRanges e = DeriveRanges(Vu8(), App());
  EXPECT_TRUE(std::isinf(e.z_h));
  EXPECT_DOUBLE_EQ(e.z_max, 34);
}

TEST(Validate, EmptySensingRegionNamesBothValues) {
  SensorModel m = Vu8();
  m.nominal_range = 2.0;  // below z_min = R_c ≈ 3 m
  try {
    ValidateModel(m, App(), "s.yaml", "models.vu8");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "s.yaml");
    EXPECT_EQ(e.key(), "models.vu8");
    EXPECT_NE(std::string(e.what()).find("z_min = 2.99792"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("z_max = 2 m"), std::string::npos) << e.what();
  }
}

TEST(Validate, AnglesPixelsAndCentre) {
  auto expect_key = [](const SensorModel& m, const std::string& key) {
    try {
      ValidateModel(m, App(), "s.yaml", "models.vu8");
      ADD_FAILURE() << "no error for " << key;
    } catch (const InputError& e) {
      EXPECT_EQ(e.key(), key) << e.what();
    }
  };
  SensorModel m = Vu8();
  m.receiver_fov_azimuth = DegToRad(180);
  expect_key(m, "models.vu8.receiver_fov_deg[0]");
  m = Vu8();
  m.receiver_fov_elevation = 0;
  expect_key(m, "models.vu8.receiver_fov_deg[1]");
  m = Vu8();
  (*m.emitter_divergence)[1] = DegToRad(-3);
  expect_key(m, "models.vu8.emitter_divergence_deg[1]");
  m = Vu8();
  m.width_px = 0;
  expect_key(m, "models.vu8.pixels[0]");
  m = Vu8();
  m.center = Vec3(0, 0, 40);  // beyond z_max
  expect_key(m, "models.vu8.center");
  m = Vu8();
  m.emitter_rotation = Vec3(0, DegToRad(60), 0);  // the cone misses the axis point
  m.emitter_divergence = std::array<double, 2>{DegToRad(20), DegToRad(20)};
  expect_key(m, "models.vu8");
  Application a = App();
  a.acceptable_view_angle = 0;
  EXPECT_THROW(ValidateApplication(a, "s.yaml"), InputError);
  a = App();
  a.decay = -1;
  EXPECT_THROW(ValidateApplication(a, "s.yaml"), InputError);
}

TEST(Region, MembershipOfEachSet) {
  SensorModel m = Vu8();
  m.emitter_divergence = std::array<double, 2>{DegToRad(80), DegToRad(2)};
  const SensingRegion r = MakeSensingRegion(m, DeriveRanges(m, App()));
  const double ta = std::tan(DegToRad(46)), te = std::tan(DegToRad(1.5));
  // D_1, eq. 13: the pyramid |x| ≤ z tan(θ_d,a/2), |y| ≤ z tan(θ_d,e/2), z ≥ 0.
  EXPECT_TRUE(InReceiverPyramid(r, Vec3(10 * ta * 0.999, 0, 10)));
  EXPECT_FALSE(InReceiverPyramid(r, Vec3(10 * ta * 1.001, 0, 10)));
  EXPECT_TRUE(InReceiverPyramid(r, Vec3(0, -10 * te * 0.999, 10)));
  EXPECT_FALSE(InReceiverPyramid(r, Vec3(0, -10 * te * 1.001, 10)));
  EXPECT_FALSE(InReceiverPyramid(r, Vec3(0, 0, -1)));
  // D_2, eq. 14: the emitter cone (one nappe), here narrower in azimuth than the pyramid.
  const double tl = std::tan(DegToRad(40));
  EXPECT_TRUE(InEmitterCone(r, Vec3(10 * tl * 0.999, 0, 10)));
  EXPECT_FALSE(InEmitterCone(r, Vec3(10 * tl * 1.001, 0, 10)));
  EXPECT_FALSE(InEmitterCone(r, Vec3(0, 0, -10)));  // the other nappe
  // D_3, eq. 15-17.
  EXPECT_FALSE(InDepthSlab(r, Vec3(0, 0, 2.9)));
  EXPECT_TRUE(InDepthSlab(r, Vec3(0, 0, 3.1)));
  EXPECT_TRUE(InDepthSlab(r, Vec3(0, 0, 34)));
  EXPECT_FALSE(InDepthSlab(r, Vec3(0, 0, 34.01)));
  // eq. 18.
  EXPECT_TRUE(InSensingRegion(r, Vec3(5 * tl * 0.9, 0, 5)));
  EXPECT_FALSE(InSensingRegion(r, Vec3(5 * tl * 1.1, 0, 5)));  // in D_1, not in D_2
}

// RegionRadius: the farthest corner of the frustum from O_c, so Γ ≥ (|p| − |O_c|) / radius at
// every sensor-frame point p (any rotation of the sensor: only |p| enters). Points in every
// direction and at every distance, and along the farthest corner's ray, where the half-space
// gauge grows exactly as the distance over the radius (a smaller radius fails there).
TEST(Region, RadiusBoundsTheGaugeWhateverTheRotation) {
  for (const double fov_az : {92.0, 150.0}) {
    SensorModel m = Vu8();
    m.receiver_fov_azimuth = DegToRad(fov_az);
    const SensingRegion r = MakeSensingRegion(m, DeriveRanges(m, App()));
    const double radius = RegionRadius(r);
    Vec3 farthest = Vec3::Zero();
    for (const double z : {r.z_min, r.z_max})
      for (const double sx : {-1.0, 1.0})
        for (const double sy : {-1.0, 1.0}) {
          const Vec3 corner(sx * z * r.tan_half_az, sy * z * r.tan_half_el, z);
          EXPECT_LE((corner - r.center).norm(), radius * (1 + 1e-12));
          if ((corner - r.center).norm() > (farthest - r.center).norm()) farthest = corner;
        }
    EXPECT_NEAR((farthest - r.center).norm(), radius, 1e-12 * radius);
    const auto bound = [&](const Vec3& p) { return (p.norm() - r.center.norm()) / radius; };
    for (const double k : {1.5, 2.0, 5.0, 40.0}) {
      const Vec3 p = r.center + k * (farthest - r.center);
      EXPECT_GE(Gamma<double>(r, p), k * (1 - 1e-9)) << k;
      EXPECT_GE(Gamma<double>(r, p), bound(p) * (1 - 1e-9)) << k;
    }
    std::uint64_t state = 12345;
    const auto uniform = [&] {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      return static_cast<double>(state >> 11) * 0x1p-53 * 2 - 1;  // [-1, 1)
    };
    for (int i = 0; i < 20000; ++i) {
      const Vec3 dir = Vec3(uniform(), uniform(), uniform()).normalized();
      const Vec3 p = dir * (300 * (uniform() + 1) / 2);
      EXPECT_GE(Gamma<double>(r, p), bound(p) * (1 - 1e-9) - 1e-12) << p.transpose();
    }
  }
}

}  // namespace
}  // namespace flashcov

// engine/evaluator's SIMD kernels of the geometric pass (sensors/README.md): every level gives the
// bits of the scalar code it replaces.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "engine/coverage/evaluator.h"
#include "sensors/measure.h"
#include "test_util.h"

namespace flashcov {
namespace {

constexpr std::size_t kGuard = 5;  // slots past the last point that must stay untouched
constexpr double kUntouched = -12345.678;

bool SameBits(double a, double b) {
  return std::memcmp(&a, &b, sizeof(double)) == 0;
}

// The bi-static model (every constraint of D_E can be active), or the same without its
// emitter cone.
SensorGeometry Geometry(bool cone, bool two_sided, ViewAngleMode mode) {
  SensorModel m = test::BistaticModel();
  if (!cone) m.emitter_divergence.reset();
  Application app;
  app.acceptable_view_angle = DegToRad(60);
  app.two_sided = two_sided;
  app.view_angle = mode;
  const SensorGeometry g = MakeSensorGeometry(m, DeriveRanges(m, app), app);
  EXPECT_EQ(g.region.has_cone, cone);
  return g;
}

// Each kernel test runs once per SIMD level; a level this CPU lacks is skipped (and reported
// as skipped), not passed without a comparison.
class EveryLevel : public ::testing::TestWithParam<SimdLevel> {
 protected:
  void SetUp() override {
    if (GetParam() > BestSimdLevel())
      GTEST_SKIP() << "this CPU lacks SIMD level " << static_cast<int>(GetParam());
  }
};

std::string LevelName(const ::testing::TestParamInfo<SimdLevel>& p) {
  switch (p.param) {
    case SimdLevel::kScalar:
      return "Scalar";
    case SimdLevel::kSse2:
      return "Sse2";
    case SimdLevel::kAvx2:
      return "Avx2";
    default:
      return "Best";
  }
}

INSTANTIATE_TEST_SUITE_P(Kernels, EveryLevel,
                         ::testing::Values(SimdLevel::kScalar, SimdLevel::kSse2, SimdLevel::kAvx2),
                         LevelName);

TEST_P(EveryLevel, MeasurePointsGiveTheScalarMeasureBitForBit) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::size_t compared = 0, cone_exits = 0, at_center = 0, inside = 0, psi_zero = 0, psi_inf = 0;
  for (int trial = 0; trial < 240; ++trial) {
    const bool cone = trial % 2 == 0, two_sided = trial % 3 == 0;
    const ViewAngleMode mode = trial % 5 == 4 ? ViewAngleMode::kRay : ViewAngleMode::kBoresight;
    const SensorGeometry g = Geometry(cone, two_sided, mode);
    const Pose pose{Vec3(30 * u(rng), 30 * u(rng), 5 + 3 * u(rng)),
                    Vec3(kPi + 0.6 * u(rng), 0.6 * u(rng), kPi * u(rng))};
    const SensorFrameT<double> f = MakeSensorFrame<double>(pose);
    const std::size_t n_points = 70;
    std::vector<Vec3> centroids(n_points), normals(n_points);
    for (std::size_t k = 0; k < n_points; ++k) {
      // Points in the sensor frame from inside D_E to far outside it, behind the sensor too.
      const double reach = k % 3 == 0 ? 4 : k % 3 == 1 ? 12 : 200;
      const Vec3 ps(reach * u(rng), reach * u(rng), reach * u(rng) + (k % 2 ? 5 : 0));
      centroids[k] = f.position + f.world_from_sensor * ps;
      // Runs of repeated normals (the scalar code reuses Ψ across them), and ones at the view
      // angle's extremes: facing the sensor (cos θ = 1, Ψ = 0) and facing away (Ψ = ∞).
      normals[k] = k % 7 == 1   ? Vec3(-f.boresight)
                   : k % 7 == 2 ? Vec3(f.boresight)
                   : k % 4 == 3 ? normals[k - 1]
                                : Vec3(u(rng), u(rng), u(rng) + 1.5).normalized();
    }
    centroids[0] = f.position + f.world_from_sensor * g.region.center;  // p = O_c: Γ = 0
    const std::size_t count = static_cast<std::size_t>(trial) % 66;
    std::vector<std::uint16_t> index(count);
    for (std::size_t j = 0; j < count; ++j)
      index[j] = static_cast<std::uint16_t>(j < 3 ? j : rng() % n_points);
    // One slot of each measured point per `stride`, as the evaluator's pair arrays.
    const std::size_t stride = 1 + static_cast<std::size_t>(trial) % 4;
    {
      const SimdLevel level = GetParam();
      SCOPED_TRACE("trial " + std::to_string(trial) + ", SIMD level " +
                   std::to_string(static_cast<int>(level)));
      const std::size_t slots = (n_points + kGuard) * stride;
      std::vector<double> gamma(slots, kUntouched), psi(slots, kUntouched), ds(slots, kUntouched);
      std::vector<std::uint8_t> exit(slots, 0xAB);
      MeasurePoints(g, f, centroids.data(), normals.data(), index.data(), count,
                    PointMeasureArrays{gamma.data(), psi.data(), ds.data(), exit.data(), stride},
                    level);
      std::vector<bool> measured(n_points, false);
      for (std::size_t j = 0; j < count; ++j) {
        const std::size_t p = index[j], q = p * stride;
        measured[p] = true;
        const PointMeasure m = MeasurePoint<double, false>(g, f, centroids[p], normals[p]);
        ASSERT_TRUE(SameBits(gamma[q], m.gamma))
            << "point " << p << ": " << gamma[q] << " vs " << m.gamma;
        ASSERT_TRUE(SameBits(psi[q], m.psi)) << "point " << p << ": " << psi[q] << " vs " << m.psi;
        ASSERT_TRUE(SameBits(ds[q], m.distance))
            << "point " << p << ": " << ds[q] << " vs " << m.distance;
        ASSERT_EQ(exit[q], static_cast<std::uint8_t>(m.exit)) << "point " << p;
        ++compared;
        cone_exits += m.exit == Constraint::kCone;
        at_center += m.gamma == 0;
        inside += m.gamma <= 1;
        psi_zero += m.psi == 0;
        psi_inf += m.psi == kInf;
      }
      for (std::size_t q = 0; q < slots; ++q) {
        if (q % stride == 0 && q / stride < n_points && measured[q / stride]) continue;
        ASSERT_TRUE(SameBits(gamma[q], kUntouched) && SameBits(psi[q], kUntouched) &&
                    SameBits(ds[q], kUntouched) && exit[q] == 0xAB)
            << "slot " << q << " written, not a measured point's";
      }
    }
  }
  // The cases the lanes' blends stand for all came up (counts of this level alone).
  EXPECT_GT(compared, 5000u);
  EXPECT_GT(cone_exits, 100u);
  EXPECT_GT(at_center, 0u);  // every term ≤ 0 (the frames' rounding moves most off O_c)
  EXPECT_GT(inside, 500u);
  EXPECT_GT(psi_zero, 100u);
  EXPECT_GT(psi_inf, 100u);
}

// The reason search (NearerThan, sensors/README.md, "Reason") orders sensors by d_s and cannot
// order a NaN: one met first would stay the nearest. d_s is never NaN, whatever the point: Γ maps a
// NaN gauge term to 0 (no term exceeds −∞), a NaN or infinite Ψ gives d_s = ∞, and an
// infinite Γ gives Δ = ∞ and d_s = ∞. Points at the sensor and at O_c, at infinity, at a NaN
// coordinate, 1e300 m away, with zero, NaN and ±boresight normals, in both view-angle modes,
// at every SIMD level, which also gives the scalar code's bits here.
TEST_P(EveryLevel, MeasuredDistanceIsNeverNaN) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::size_t infinite = 0, finite = 0;
  for (int trial = 0; trial < 24; ++trial) {
    const bool cone = trial % 2 == 0, two_sided = trial % 3 == 0;
    const ViewAngleMode mode = trial % 4 >= 2 ? ViewAngleMode::kRay : ViewAngleMode::kBoresight;
    const SensorGeometry g = Geometry(cone, two_sided, mode);
    const Pose pose{Vec3(3, -2, 6), Vec3(kPi + 0.1 * trial, 0.05 * trial, 0.3 * trial)};
    const SensorFrameT<double> f = MakeSensorFrame<double>(pose);
    const Vec3 at_center = f.position + f.world_from_sensor * g.region.center;
    const std::vector<Vec3> points = {f.position,
                                      at_center,
                                      f.position + 1e-300 * f.boresight,
                                      Vec3(kInf, 0, 0),
                                      Vec3(-kInf, kInf, 1),
                                      Vec3(nan, 0, 0),
                                      Vec3(1e300, -1e300, 1e300),
                                      f.position + 10 * f.boresight,
                                      f.position - 10 * f.boresight,
                                      Vec3(0, 0, 0)};
    const std::vector<Vec3> normals = {Vec3(0, 0, 1),     Vec3(0, 0, 0),      Vec3(nan, 0, 1),
                                       Vec3(f.boresight), Vec3(-f.boresight), Vec3(kInf, 0, 0)};
    std::vector<Vec3> centroids, point_normals;
    for (const Vec3& c : points)
      for (const Vec3& n : normals) centroids.push_back(c), point_normals.push_back(n);
    std::vector<std::uint16_t> index(centroids.size());
    for (std::size_t j = 0; j < index.size(); ++j) index[j] = static_cast<std::uint16_t>(j);
    {
      const SimdLevel level = GetParam();
      SCOPED_TRACE("trial " + std::to_string(trial) + ", SIMD level " +
                   std::to_string(static_cast<int>(level)));
      const std::size_t n = centroids.size();
      std::vector<double> gamma(n), psi(n), ds(n);
      std::vector<std::uint8_t> exit(n);
      MeasurePoints(g, f, centroids.data(), point_normals.data(), index.data(), n,
                    PointMeasureArrays{gamma.data(), psi.data(), ds.data(), exit.data(), 1}, level);
      for (std::size_t j = 0; j < n; ++j) {
        const PointMeasure m = MeasurePoint<double, false>(g, f, centroids[j], point_normals[j]);
        ASSERT_FALSE(std::isnan(m.distance)) << "point " << j;
        ASSERT_FALSE(std::isnan(m.gamma)) << "point " << j;
        ASSERT_TRUE(SameBits(ds[j], m.distance))
            << "point " << j << ": " << ds[j] << " vs " << m.distance;
        ASSERT_TRUE(SameBits(gamma[j], m.gamma)) << "point " << j;
        (std::isinf(m.distance) ? infinite : finite) += 1;
      }
    }
  }
  EXPECT_GT(infinite, 100u);  // both outcomes came up
  EXPECT_GT(finite, 100u);
}

TEST_P(EveryLevel, SquaredPointBoundsGiveTheFormulaBitForBit) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  std::size_t positive = 0, zero = 0;
  for (int trial = 0; trial < 200; ++trial) {
    // Six affine terms, as a sensor's half-space terms of Γ in world coordinates; lanes 6-7
    // hold NaN, which must not be read.
    double b[8], wx[8], wy[8], wz[8];
    for (int k = 0; k < 8; ++k) {
      const bool read = k < kHalfSpaceCount;
      const double nan = std::numeric_limits<double>::quiet_NaN();
      b[k] = read ? 3 * u(rng) : nan;
      wx[k] = read ? 0.2 * u(rng) : nan;
      wy[k] = read ? 0.2 * u(rng) : nan;
      wz[k] = read ? 0.2 * u(rng) : nan;
    }
    const std::size_t n = static_cast<std::size_t>(trial) % 41, stride = 1 + trial % 5;
    std::vector<double> x(n), y(n), z(n);
    for (std::size_t j = 0; j < n; ++j) {
      const double reach = j % 2 ? 5 : 80;
      x[j] = reach * u(rng), y[j] = reach * u(rng), z[j] = reach * u(rng);
    }
    // A NaN coordinate makes terms NaN, which the max skips (std::max(g, NaN) is g).
    if (n > 6) x[trial % 6] = std::numeric_limits<double>::quiet_NaN();
    // One NaN term among finite ones (the last term in some trials), skipped the same way.
    if (trial % 7 == 0) b[trial % kHalfSpaceCount] = std::numeric_limits<double>::quiet_NaN();
    {
      const SimdLevel level = GetParam();
      SCOPED_TRACE("trial " + std::to_string(trial) + ", SIMD level " +
                   std::to_string(static_cast<int>(level)));
      std::vector<double> out((n + kGuard) * stride, kUntouched);
      SquaredPointBounds(b, wx, wy, wz, x.data(), y.data(), z.data(), n, out.data(), stride, level);
      for (std::size_t q = 0; q < out.size(); ++q) {
        if (q % stride != 0 || q / stride >= n) {
          ASSERT_TRUE(SameBits(out[q], kUntouched)) << "slot " << q << " written";
          continue;
        }
        const std::size_t j = q / stride;
        double g = -kInf;
        for (int k = 0; k < kHalfSpaceCount; ++k)
          g = std::max(g, ((b[k] + wx[k] * x[j]) + wy[k] * y[j]) + wz[k] * z[j]);
        g -= 1e-9 * (1.0 + std::abs(g));
        const double delta = std::ceil(g) - 1.0;
        const double expected = g > 1.0 ? g * g * (1.0 + delta * delta) : 0.0;
        ASSERT_TRUE(SameBits(out[q], expected))
            << "point " << j << ": " << out[q] << " vs " << expected;
        (expected > 0 ? positive : zero) += 1;
      }
    }
  }
  EXPECT_GT(positive, 1000u);  // both sides of G > 1 came up
  EXPECT_GT(zero, 200u);
  std::printf("[ info ] widest SIMD level here: %d (0 scalar, 1 SSE2, 2 AVX2)\n",
              static_cast<int>(BestSimdLevel()));
}

// SortCandidates gives std::sort's order by (decreasing C, increasing slot), ties included:
// C drawn from a few values, and zeros (a geometrically covered pair below the floor).
TEST(SortCandidates, DecreasingCoverageTiesToTheLowerSlot) {
  std::mt19937 rng(5);
  std::vector<double> g(100);
  for (int trial = 0; trial < 3000; ++trial) {
    const std::uint16_t A = static_cast<std::uint16_t>(1 + rng() % 100);
    const int distinct = 1 + static_cast<int>(rng() % 6);
    for (std::uint16_t a = 0; a < A; ++a)
      g[a] = rng() % 7 == 0 ? 0.0 : std::exp(-0.1 * static_cast<double>(rng() % distinct));
    std::vector<std::uint16_t> cb;
    for (std::uint16_t a = 0; a < A; ++a)
      if (rng() % 3) cb.push_back(a);  // the candidates among the slots, in increasing order
    std::vector<std::uint16_t> expected = cb;
    std::sort(expected.begin(), expected.end(), [&](std::uint16_t x, std::uint16_t y) {
      return g[x] > g[y] || (g[x] == g[y] && x < y);
    });
    SortCandidates(g.data(), cb.data(), static_cast<std::uint16_t>(cb.size()));
    ASSERT_EQ(cb, expected) << "trial " << trial << ", " << expected.size() << " candidates";
  }
}

}  // namespace
}  // namespace flashcov

// eq. 40: the gradient of H (AutoDiff through the measure, V, cells and Δ frozen) against
// central differences, closed-form derivatives and every active constraint of D_E.
#include <gtest/gtest.h>

#include <random>

#include "test_util.h"

namespace flashcov {
namespace {

using Fixture = test::SceneFixture;
using test::BiSceneText;
using test::MakeFixture;

// Central differences of H with V, cells and Δ frozen (sensors/README.md, "Gradient with V, cells
// and Δ frozen") against eq. 40.
void CheckGradient(const Fixture& f, const char* what) {
  const Evaluator ev = f.Eval();
  const std::vector<PlacedSensor> placed = PlaceSensors(f.scene.sensors, f.world);
  const Evaluation e = ev.Evaluate(placed, {});
  const std::vector<Vec6> grad = ev.Gradient(placed, e.points);
  for (std::size_t i = 0; i < placed.size(); ++i) {
    const double norm = grad[i].norm();
    ASSERT_GT(norm, 0) << what;
    for (int k = 0; k < 6; ++k) {
      const double h = 1e-6;
      std::vector<PlacedSensor> a = placed, b = placed;
      (k < 3 ? a[i].pose.position[k] : a[i].pose.euler[k - 3]) += h;
      (k < 3 ? b[i].pose.position[k] : b[i].pose.euler[k - 3]) -= h;
      const double fd = (ev.FrozenH(a, e.points) - ev.FrozenH(b, e.points)) / (2 * h);
      EXPECT_NEAR(grad[i][k], fd, 1e-4 * norm)
          << what << ": sensor " << i << " component " << kPoseComponentNames[k];
    }
  }
}

// One small triangle (0.02 m) centred at `c` with normal `n`.
RawMesh Speck(const Vec3& c, const Vec3& n) {
  const Vec3 u = n.unitOrthogonal() * 0.01, v = n.cross(u);
  RawMesh m;
  for (const Vec3& p : {Vec3(c - u - v), Vec3(c + u - v), Vec3(c + 2 * v)})
    m.positions.insert(m.positions.end(), {p.x(), p.y(), p.z()});
  m.triangles = {0, 1, 2};
  return m;
}

// Places the task point where `target` is the active constraint of Γ (found by scanning
// directions from O_c), at `scale` times the exit distance (inside < 1 < outside).
Vec3 PointWithActive(const SensingRegion& r, Constraint target, double scale, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd;
  for (int trial = 0; trial < 100000; ++trial) {
    Vec3 v(nd(rng), nd(rng), nd(rng));
    v.normalize();
    const Vec3 p = r.center + scale * ExitDistance(r, v) * v;
    Constraint c;
    Gamma<double>(r, p, &c);
    // Away from ties with a second constraint (the gauge's max has a kink there).
    Constraint c2;
    Gamma<double>(r, r.center + 1.02 * (p - r.center), &c2);
    Constraint c3;
    Gamma<double>(r, r.center + 0.98 * (p - r.center), &c3);
    if (c == target && c2 == target && c3 == target) return p;
  }
  ADD_FAILURE() << "no direction for constraint " << static_cast<int>(target);
  return r.center;
}

TEST(Gradient, MatchesFiniteDifferencesForEveryActiveConstraint) {
  const std::string model =
      "    emitter_divergence_deg: [69.44, 47.16]\n    emitter_baseline: [0.05, -0.03, 0.02]\n"
      "    emitter_rotation_deg: [1, -1.5, 2]\n";
  const std::string sensor =
      "  - {model: bi, position: [0.3, -0.2, 6], rotation_deg: [172, 4, 10]}\n";
  auto probe = MakeFixture(BiSceneText(model, "", sensor), Speck(Vec3(0, 0, 0), Vec3(0, 0, 1)));
  const SensingRegion& region = probe->scene.geometry[0].region;
  const SensorFrameT<double> frame = MakeSensorFrame<double>(probe->scene.sensors[0].pose);
  for (int c = 0; c <= static_cast<int>(Constraint::kCone); ++c) {
    for (double scale : {0.7, 1.6}) {  // inside (Δ = 0) and outside (Δ = 1)
      const Vec3 p_sensor = PointWithActive(region, static_cast<Constraint>(c), scale, 17 + c);
      const Vec3 world = frame.world_from_sensor * p_sensor + frame.position;
      // A normal facing the sensor but tilted, so that Ψ is away from its kink at 0.
      const Vec3 n = ((frame.position - world).normalized() + Vec3(0.3, -0.2, 0.1)).normalized();
      for (const char* app : {"", "  view_angle: ray\n"}) {
        auto f = MakeFixture(BiSceneText(model, app, sensor), Speck(world, n));
        CheckGradient(*f, (std::string("constraint ") + std::to_string(c) + " scale " +
                           std::to_string(scale) + (app[0] ? " ray" : " boresight"))
                              .c_str());
      }
      // two_sided: the same point seen from behind.
      auto g = MakeFixture(BiSceneText(model, "", sensor, "  two_sided: true\n"), Speck(world, -n));
      CheckGradient(*g, ("two_sided constraint " + std::to_string(c)).c_str());
    }
  }
}

TEST(Gradient, SeveralSensorsOverAGround) {
  RawMesh m;
  test::AddGrid(m, -4, -4, 4, 4, 0, 20);
  test::AddWallX(m, 0.5, -4, 4, 0, 1.5);
  auto f = MakeFixture(
      BiSceneText("    emitter_divergence_deg: [50, 50]\n", "  decay: 0.05\n",
                  "  - {model: bi, position: [-1, 0.2, 5], rotation_deg: [175, 5, 20]}\n"
                  "  - {model: bi, position: [1.5, -0.5, 4.5], rotation_deg: [190, -8, -30]}\n"),
      m);
  CheckGradient(*f, "ground");
}

// Hand-derived (sensors/README.md, "Gradient with V, cells and Δ frozen"): a sensor straight above
// a small level triangle of area A at height d, looking down. On the axis Γ = (z_c − d)/(z_c −
// z_min) for d < z_c and (d − z_c)/(z_max − z_c) for d > z_c, Ψ = 0, d_s = Γ, C = exp(−μΓ), H = A
// C; so dH/dz = A μ C / (z_c − z_min) below z_c and −A μ C / (z_max − z_c) above; the other five
// components vanish (the Ψ kink at θ_t = 0 gives 0, not NaN).
TEST(Gradient, HandDerivedSensorAboveLevelTriangle) {
  const double A_side = 0.02;
  RawMesh m;
  m.positions = {-A_side, -A_side / 2, 0, A_side, -A_side / 2, 0, 0, A_side, 0};
  m.triangles = {0, 1, 2};
  const double cy = 0;  // the centroid: the sensor is right above it
  for (double d : {2.5, 6.5}) {
    auto f = MakeFixture(BiSceneText("", "  decay: 0.01\n",
                                     "  - {model: bi, position: [0, " + std::to_string(cy) + ", " +
                                         std::to_string(d) + "], rotation_deg: [180, 0, 0]}\n"),
                         m);
    const Evaluator ev = f->Eval();
    const auto placed = PlaceSensors(f->scene.sensors, f->world);
    const Evaluation e = ev.Evaluate(placed, {});
    const Vec6 g = ev.Gradient(placed, e.points)[0];
    const double z_min = f->scene.ranges[0].z_min, z_max = 8, z_c = (z_min + z_max) / 2;
    const double area = f->world.points.area[0];
    const double gamma = d < z_c ? (z_c - d) / (z_c - z_min) : (d - z_c) / (z_max - z_c);
    const double C = std::exp(-0.01 * gamma);
    EXPECT_NEAR(e.H, area * C, 1e-12);
    const double want =
        d < z_c ? area * 0.01 * C / (z_c - z_min) : -area * 0.01 * C / (z_max - z_c);
    EXPECT_NEAR(g[kZ], want, 1e-9 * std::abs(want)) << "d = " << d;
    for (int k : {kX, kY, kEta, kOmega, kGamma}) {
      EXPECT_TRUE(std::isfinite(g[k]));
      EXPECT_NEAR(g[k], 0.0, 1e-12) << kPoseComponentNames[k];
    }
  }
}

}  // namespace
}  // namespace flashcov

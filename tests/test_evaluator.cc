// engine/evaluator: closed-form coverage scenes (engine/README.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "engine/base/parallel.h"
#include "engine/coverage/evaluator.h"
#include "engine/output/output.h"
#include "engine/world/scene.h"
#include "engine/world/task_points.h"
#include "test_util.h"

namespace flashcov {
namespace {

// Pyramid 60° × 40°, z ∈ [R_c, 8] with R_c = c · 10 ns / 2 ≈ 1.499 m, no emitter cone.
const char* kScene = R"(
scene:
  mesh: ground.obj
  origin: [0, 0, 0]
models:
  box:
    receiver_fov_deg: [60, 40]
    pixels: [64, 32]
    pulse_width_ns: 10
    nominal_range: 8
EMITTER
application:
  acceptable_view_angle_deg: 60
OCCLUSION
sensors:
SENSORS
)";

using test::Sub;

struct Fixture : test::SceneFixture {
  Evaluation Run(bool occlusion = true) {
    Evaluator ev(scene, world, rays.get());
    EvaluateOptions o;
    o.occlusion = occlusion;
    return ev.Evaluate(PlaceSensors(scene.sensors, world), o);
  }
};

std::unique_ptr<Fixture> Make(const std::string& sensors, const RawMesh& mesh,
                              const std::string& emitter = "", const std::string& occlusion = "",
                              const std::string& scene_keys = "") {
  auto f = std::make_unique<Fixture>();
  std::string t =
      Sub(Sub(Sub(kScene, "SENSORS", sensors), "EMITTER", emitter), "OCCLUSION", occlusion);
  t = Sub(t, "  origin: [0, 0, 0]\n", "  origin: [0, 0, 0]\n" + scene_keys);
  f->Build(t, mesh);
  return f;
}

constexpr double kCell = 0.05;
RawMesh Ground() {
  RawMesh m;
  test::AddGrid(m, -5, -5, 5, 5, 0, static_cast<int>(10 / kCell));
  return m;
}

const double kTanA = std::tan(DegToRad(30)), kTanE = std::tan(DegToRad(20));

double AreaWhere(const Fixture& f, const Evaluation& ev, auto pred) {
  double a = 0;
  for (std::size_t i = 0; i < f.world.points.size(); ++i)
    if (pred(i, ev)) a += f.world.points.area[i];
  return a;
}

TEST(Evaluate, FootprintOfDownwardSensorOnFlatGround) {
  auto f = Make("  - {model: box, position: [0, 0, 5], rotation_deg: [180, 0, 0]}", Ground());
  const Evaluation ev = f->Run();
  // D_E ∩ {z = 0}: depth 5, so |x| ≤ 5 tan 30°, |y| ≤ 5 tan 20°.
  const double w = 2 * 5 * kTanA, h = 2 * 5 * kTanE;
  const double tol = 0.25 * 2 * (w + h) * kCell;  // discretisation along the outline
  EXPECT_NEAR(ev.covered_area, w * h, tol);
  EXPECT_NEAR(ev.sensors[0].covered_area, w * h, tol);
  EXPECT_NEAR(ev.total_area, 100.0, 1e-9);
  EXPECT_NEAR(ev.covered_fraction, ev.covered_area / 100.0, 1e-12);
  EXPECT_NEAR(ev.k_histogram[1], ev.covered_area, 1e-12);
  EXPECT_NEAR(ev.k_histogram[0] + ev.k_histogram[1], 100.0, 1e-9);
  // Each task point is covered exactly when its centroid lies in the analytic rectangle.
  for (std::size_t i = 0; i < f->world.points.size(); ++i) {
    const bool inside = std::abs(f->world.points.cx[i]) <= 5 * kTanA &&
                        std::abs(f->world.points.cy[i]) <= 5 * kTanE;
    EXPECT_EQ(ev.points.k[i] == 1, inside) << i;
  }
  // H summed directly: every ground point is visible; C = exp(−μ d_s) with Ψ = 0.
  double H = 0;
  const SensorFrameT<double> frame = MakeSensorFrame<double>(f->scene.sensors[0].pose);
  for (std::size_t i = 0; i < f->world.points.size(); ++i) {
    const PointMeasure m = MeasurePoint<double>(
        f->scene.geometry[0], frame, f->world.points.Centroid(i), f->world.points.Normal(i));
    EXPECT_EQ(m.psi, 0.0);
    H += f->world.points.area[i] * m.coverage;
  }
  EXPECT_NEAR(ev.H, H, 1e-9 * H);
  EXPECT_NEAR(ev.H_normalized, H / 100.0, 1e-12);
  // Why the rest is not covered: outside the pyramid (no point is too near or too far here).
  EXPECT_NEAR(ev.area_by_reason[static_cast<int>(Reason::kOutsideFov)], 100.0 - ev.covered_area,
              1e-9);
  EXPECT_NEAR(ev.area_by_reason[static_cast<int>(Reason::kCovered)], ev.covered_area, 1e-12);
}

TEST(Evaluate, TooFarAndTooNear) {
  // At 9 m the ground lies beyond z_max = 8 m; at 1 m it lies inside the blind zone z_min ≈ 1.5 m.
  auto far = Make("  - {model: box, position: [0, 0, 9], rotation_deg: [180, 0, 0]}", Ground());
  Evaluation ev = far->Run();
  EXPECT_EQ(ev.covered_area, 0.0);
  EXPECT_GT(ev.area_by_reason[static_cast<int>(Reason::kTooFar)],
            0.5 * 2 * 8 * kTanA * 2 * 8 * kTanE);
  EXPECT_GT(ev.H, 0.0);  // C > 0 outside D_E (engine/README.md note)
  auto near = Make("  - {model: box, position: [0, 0, 1], rotation_deg: [180, 0, 0]}", Ground());
  ev = near->Run();
  EXPECT_EQ(ev.covered_area, 0.0);
  EXPECT_GT(ev.area_by_reason[static_cast<int>(Reason::kTooNear)], 0.0);
}

TEST(Evaluate, WallCastsAnalyticShadow) {
  // A wall x = 1, 0 ≤ z ≤ 2, between the sensor at (0, 0, 5) and the ground: a ray to
  // (x_g, y, 0) crosses x = 1 at height 5 (1 − 1/x_g), below 2 m for x_g < 5/3.
  RawMesh m = Ground();
  test::AddWallX(m, 1.0, -6, 6, 0, 2);
  auto f = Make("  - {model: box, position: [0, 0, 5], rotation_deg: [180, 0, 0]}", m);
  const Evaluation ev = f->Run(true);
  const Evaluation free = f->Run(false);
  const double w = 2 * 5 * kTanA, h = 2 * 5 * kTanE, shadow = (5.0 / 3 - 1.0) * h;
  const double tol = 0.25 * 2 * (w + h + 2 * h) * kCell;
  EXPECT_NEAR(free.covered_area, w * h, tol);  // removing occlusion restores the footprint
  EXPECT_NEAR(ev.covered_area, w * h - shadow, tol);
  EXPECT_NEAR(ev.area_by_reason[static_cast<int>(Reason::kOccluded)], shadow, tol);
  EXPECT_GT(ev.rays_cast, 0u);
  EXPECT_EQ(free.rays_cast, 0u);
  // Point by point: ground points with 1 < x < 5/3 inside the footprint are occluded.
  for (std::size_t i = 0; i < f->world.points.size(); ++i) {
    const auto& p = f->world.points;
    if (p.nz[i] != 1.0 || std::abs(p.cy[i]) > 5 * kTanE - kCell) continue;
    if (p.cx[i] > 1 + kCell && p.cx[i] < 5.0 / 3 - kCell) {
      EXPECT_EQ(ev.points.reason[i], static_cast<int>(Reason::kOccluded)) << p.cx[i];
    }
    if (p.cx[i] > 5.0 / 3 + kCell && p.cx[i] < 5 * kTanA - kCell) {
      EXPECT_EQ(ev.points.k[i], 1) << p.cx[i];
    }
  }
}

TEST(Evaluate, EmitterShadowInBistaticCase) {
  // Emitter 2 m to +x of the receiver (sensor x = world x for rotation [180, 0, 0]): the wall
  // also hides ground points with 1/3 < x_g < 1 from the emitter at (2, 0, 5).
  RawMesh m = Ground();
  test::AddWallX(m, 1.0, -6, 6, 0, 2);
  const std::string sensor = "  - {model: box, position: [0, 0, 5], rotation_deg: [180, 0, 0]}";
  const std::string emitter = "    emitter_baseline: [2, 0, 0]";
  auto rx_only = Make(sensor, m, emitter);
  auto both = Make(sensor, m, emitter, "  occlusion: {emitter: true}");
  const double h = 2 * 5 * kTanE, cell_tol = 0.25 * 4 * h * kCell;
  const Evaluation a = rx_only->Run(), b = both->Run();
  EXPECT_NEAR(a.covered_area - b.covered_area, (1.0 - 1.0 / 3) * h, cell_tol);
  EXPECT_GT(b.rays_cast, a.rays_cast);
}

TEST(Evaluate, CellsSplitWhereDistancesAreEqual) {
  auto f = Make(
      "  - {model: box, position: [0, 0, 5], rotation_deg: [180, 0, 0]}\n"
      "  - {model: box, position: [2, 0, 5], rotation_deg: [180, 0, 0]}",
      Ground());
  const Evaluation ev = f->Run();
  const auto& p = f->world.points;
  const auto f0 = MakeSensorFrame<double>(f->scene.sensors[0].pose);
  const auto f1 = MakeSensorFrame<double>(f->scene.sensors[1].pose);
  int split_checked = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double d0 =
        MeasurePoint<double>(f->scene.geometry[0], f0, p.Centroid(i), p.Normal(i)).distance;
    const double d1 =
        MeasurePoint<double>(f->scene.geometry[0], f1, p.Centroid(i), p.Normal(i)).distance;
    // eq. 30: the smaller d_s owns the point; exact ties (where the elevation faces bound Γ for
    // both sensors) go to the lower index.
    EXPECT_EQ(ev.points.Best(i), d0 <= d1 ? 0 : 1) << p.cx[i] << " " << p.cy[i];
    // Near the x axis the azimuth faces bound Γ: the cells meet at x = 1.
    if (std::abs(p.cy[i]) < 0.3 && std::abs(p.cx[i] - 1) > 1e-9 && std::abs(p.cx[i] - 1) < 1.5) {
      EXPECT_EQ(ev.points.Best(i), p.cx[i] < 1 ? 0 : 1) << p.cx[i];
      ++split_checked;
    }
  }
  EXPECT_GT(split_checked, 100);
  // The overlap of the footprints has k = 2.
  const double h = 2 * 5 * kTanE, overlap = (2 * 5 * kTanA - 2) * h;
  EXPECT_NEAR(ev.k_histogram[2], overlap, 0.25 * 2 * (overlap / h + h) * kCell);
  EXPECT_NEAR(ev.sensors[0].cell_H + ev.sensors[1].cell_H, ev.H, 1e-9 * ev.H);
}

TEST(Evaluate, IdenticalSensorsTieToTheLowerIndex) {
  auto f = Make(
      "  - {model: box, position: [0.3, 0, 5], rotation_deg: [180, 0, 0]}\n"
      "  - {model: box, position: [0.3, 0, 5], rotation_deg: [180, 0, 0]}",
      Ground());
  const Evaluation ev = f->Run();
  for (std::size_t i = 0; i < f->world.points.size(); ++i) EXPECT_NE(ev.points.Best(i), 1);
  EXPECT_EQ(ev.sensors[1].cell_area, 0.0);
  EXPECT_NEAR(ev.sensors[0].cell_area, 100.0, 1e-9);
  EXPECT_EQ(ev.sensors[0].covered_area, ev.sensors[1].covered_area);
  EXPECT_EQ(ev.k_histogram[1], 0.0);
  EXPECT_NEAR(ev.k_histogram[2], ev.covered_area, 1e-12);
  for (std::size_t i = 0; i < f->world.points.size(); ++i) {
    EXPECT_EQ(ev.points.CoveredBy(i, 0), ev.points.k[i] == 2);
    EXPECT_EQ(ev.points.CoveredBy(i, 1), ev.points.k[i] == 2);
  }
}

// The rule of the reason search itself (engine/README.md): nearest by d_s, exact ties to the lower
// index, whatever order the contenders are met in. No scene here puts two sensors at the
// same d_s with different reasons, so the tie is pinned at the rule.
TEST(Reason, NearestByDistanceThenLowerIndex) {
  constexpr std::size_t S = 4;  // j = S: no nearest yet
  EXPECT_TRUE(NearerThan(kInf, 3, 0.0, S, S));
  EXPECT_TRUE(NearerThan(1.0, 3, 2.0, 0, S));   // nearer, whatever the index
  EXPECT_FALSE(NearerThan(2.0, 0, 1.0, 3, S));  // farther, whatever the index
  EXPECT_TRUE(NearerThan(2.0, 1, 2.0, 3, S));   // a tie goes to the lower index
  EXPECT_FALSE(NearerThan(2.0, 3, 2.0, 1, S));
  EXPECT_FALSE(NearerThan(2.0, 2, 2.0, 2, S));  // strict: not nearer than itself
  EXPECT_TRUE(NearerThan(kInf, 0, kInf, 2, S));
  EXPECT_FALSE(NearerThan(kInf, 2, kInf, 0, S));
  // Every order of meeting six sensors, three of them tied at the least d_s, ends at the
  // lowest index of the three.
  const std::vector<double> ds = {3.0, 1.5, 2.0, 1.5, kInf, 1.5};
  std::vector<std::size_t> order = {0, 1, 2, 3, 4, 5};
  int orders = 0;
  do {
    std::size_t j = ds.size();
    for (const std::size_t i : order)
      if (NearerThan(ds[i], i, j == ds.size() ? 0.0 : ds[j], j, ds.size())) j = i;
    ASSERT_EQ(j, 1u) << "order " << orders;
    ++orders;
  } while (std::next_permutation(order.begin(), order.end()));
  EXPECT_EQ(orders, 720);
}

TEST(Reason, OfTheNearestSensor) {
  constexpr std::size_t S = 3;
  const double above = std::nextafter(1.0, 2.0);
  EXPECT_EQ(ReasonOfNearest(S, S, 1.0, 0.5, 0.5, Constraint::kNone), Reason::kViewAngle);
  EXPECT_EQ(ReasonOfNearest(0, S, kInf, 0.5, kInf, Constraint::kNone), Reason::kViewAngle);
  EXPECT_EQ(ReasonOfNearest(0, S, 1.4, 1.0, 1.0, Constraint::kNone), Reason::kOccluded);
  EXPECT_EQ(ReasonOfNearest(0, S, 1.4, 1.0, above, Constraint::kNone), Reason::kViewAngle);
  EXPECT_EQ(ReasonOfNearest(0, S, 1.4, above, 0.5, Constraint::kNear), Reason::kTooNear);
  EXPECT_EQ(ReasonOfNearest(0, S, 1.4, above, 0.5, Constraint::kFar), Reason::kTooFar);
  EXPECT_EQ(ReasonOfNearest(0, S, 1.4, above, 0.5, Constraint::kCone), Reason::kOutsideBeam);
  for (const Constraint c :
       {Constraint::kFovPosX, Constraint::kFovNegX, Constraint::kFovPosY, Constraint::kFovNegY})
    EXPECT_EQ(ReasonOfNearest(0, S, 1.4, above, 2.0, c), Reason::kOutsideFov);
}

TEST(Evaluate, ViewAngleReasonAndTwoSided) {
  // A ground seen from below: faces point away (cos θ_t = −1): Ψ = ∞, C = 0, reason view_angle.
  auto f = Make("  - {model: box, position: [0, 0, -5], rotation_deg: [0, 0, 0]}", Ground());
  const Evaluation ev = f->Run();
  EXPECT_EQ(ev.H, 0.0);
  EXPECT_NEAR(ev.area_by_reason[static_cast<int>(Reason::kViewAngle)], 100.0, 1e-9);
  // two_sided: the same ground is covered from below like from above.
  std::string t = Sub(
      Sub(Sub(kScene, "SENSORS", "  - {model: box, position: [0, 0, -5], rotation_deg: [0, 0, 0]}"),
          "EMITTER", ""),
      "OCCLUSION", "");
  t = Sub(t, "  origin: [0, 0, 0]\n", "  origin: [0, 0, 0]\n  two_sided: true\n");
  Fixture g;
  g.scene = ParseScene(t, "s.yaml", ".", {}, false);
  g.world = BuildWorld(g.scene, {Ground()}, {"m.obj"});
  g.rays = std::make_unique<RayScene>(g.world.vertices_f.data(), g.world.vertices.size() / 3,
                                      g.world.triangles.data(), g.world.TriangleCount());
  const Evaluation two = g.Run();
  EXPECT_NEAR(two.covered_area, 2 * 5 * kTanA * 2 * 5 * kTanE, 0.25 * 2 * (5.77 + 3.64) * kCell);
}

TEST(Evaluate, CoverageFloorSkipsRaysButNotCoveredPairs) {
  RawMesh m = Ground();
  test::AddWallX(m, 1.0, -6, 6, 0, 2);
  auto f = Make(
      "  - {model: box, position: [0, 0, 5], rotation_deg: [180, 0, 0]}\n"
      "  - {model: box, position: [-3, 2, 5], rotation_deg: [180, 0, 0]}",
      m);
  const Evaluation floor_default = f->Run();
  f->scene.app.coverage_floor = 0;
  const Evaluation exact = f->Run();
  f->scene.app.coverage_floor = 0.5;  // a floor above many C values: fewer rays
  const Evaluation high = f->Run();
  EXPECT_LE(high.rays_cast, exact.rays_cast);
  EXPECT_EQ(high.covered_area, exact.covered_area);  // covered pairs always get their ray
  EXPECT_NEAR(floor_default.H, exact.H, 1e-12 * 100);
}

// Evaluator::MayReach against brute force: a sensor anywhere in a box, at any rotation; every
// pair whose C reaches the floor, or which is geometrically covered, has MayReach from the box
// to its point. Points from 0.1 m to 3 km away: the far ones are not reached (a bound that
// always holds would fail), and no candidate is missed (a radius too small would).
TEST(Evaluate, MayReachHoldsEveryCandidateOfASensorThatMovesAndTurns) {
  auto f = Make("  - {model: box, position: [0, 0, 5], rotation_deg: [180, 0, 0]}", Ground(),
                "    emitter_baseline: [0.3, 0, 0]\n    emitter_divergence_deg: [70, 50]\n");
  const Box origin{Vec3(-1, -2, 4), Vec3(1, 2, 6)};
  std::uint64_t state = 7;
  const auto uniform = [&] {  // [0, 1)
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * 0x1p-53;
  };
  const auto in = [&](double lo, double hi) { return lo + (hi - lo) * uniform(); };
  for (const double floor : {1e-12, 1e-3, 0.3}) {
    f->scene.app.coverage_floor = floor;
    int candidates = 0, unreached = 0;
    for (int i = 0; i < 100000; ++i) {
      Pose pose;
      for (int k = 0; k < 3; ++k) {
        pose.position[k] = in(origin.min[k], origin.max[k]);
        pose.euler[k] = in(-kPi, kPi);
      }
      const Vec3 dir = Vec3(in(-1, 1), in(-1, 1), in(-1, 1)).normalized();
      const Vec3 r = pose.position + dir * std::exp(in(std::log(0.1), std::log(3000.0)));
      const Vec3 n = Vec3(in(-1, 1), in(-1, 1), in(-1, 1)).normalized();
      const PointMeasure m =
          MeasurePoint<double>(f->scene.geometry[0], MakeSensorFrame<double>(pose), r, n);
      const bool candidate =
          (m.coverage > 0 && m.coverage >= floor) || GeometricallyCovered(m.gamma, m.psi);
      const bool reach = Evaluator::MayReach(f->scene, origin, Box{r, r});
      if (candidate) {
        ++candidates;
        EXPECT_TRUE(reach) << floor << ": " << r.transpose();
      }
      unreached += !reach;
    }
    EXPECT_GT(candidates, 200) << floor;
    EXPECT_GT(unreached, 10000) << floor;
  }
}

// Progress comes from the workers of one parallel loop: strictly increasing fractions, one
// call at a time, ending at 1; the results are those of a run without it.
TEST(Evaluate, ProgressIncreasesToOneWithoutChangingResults) {
  RawMesh m = Ground();
  test::AddWallX(m, 1.0, -6, 6, 0, 2);
  auto f = Make(
      "  - {model: box, position: [0, 0, 5], rotation_deg: [180, 0, 0]}\n"
      "  - {model: box, position: [-3, 2, 5], rotation_deg: [180, 0, 0]}",
      m);
  ASSERT_GT(f->world.points.size(), 50u * 1024u);  // more blocks than reports
  const Evaluation plain = f->Run();
  Evaluator ev(f->scene, f->world, f->rays.get());
  EvaluateOptions o;
  std::vector<double> fractions;
  std::atomic<int> inside{0};
  bool overlapped = false;
  o.progress = [&](double x) {
    overlapped |= inside.fetch_add(1) != 0;
    fractions.push_back(x);
    inside.fetch_sub(1);
  };
  const Evaluation with = ev.Evaluate(PlaceSensors(f->scene.sensors, f->world), o);
  EXPECT_FALSE(overlapped);
  ASSERT_GE(fractions.size(), 2u);
  for (std::size_t k = 1; k < fractions.size(); ++k) EXPECT_LT(fractions[k - 1], fractions[k]);
  EXPECT_GT(fractions.front(), 0.0);
  EXPECT_EQ(fractions.back(), 1.0);
  EXPECT_EQ(with.H, plain.H);
  EXPECT_EQ(with.rays_cast, plain.rays_cast);
  for (std::size_t t = 0; t < f->world.points.size(); ++t) {
    ASSERT_EQ(with.points.coverage[t], plain.points.coverage[t]) << t;
    ASSERT_EQ(with.points.Best(t), plain.points.Best(t)) << t;
    ASSERT_EQ(with.points.reason[t], plain.points.reason[t]) << t;
  }
}

TEST(Evaluate, RecycledResultsAreRewrittenEverywhere) {
  // EvaluateOptions::recycle hands over an earlier evaluation's arrays; step 3 writes only
  // the non-zero coverage, k and Δ, so every point the earlier poses covered and these do
  // not must come out as a fresh evaluation's (zeros, not the old values).
  RawMesh m = Ground();
  test::AddWallX(m, 1.0, -6, 6, 0, 2);
  auto f = Make(
      "  - {model: box, position: [0, 0, 5], rotation_deg: [180, 0, 0]}\n"
      "  - {model: box, position: [-3, 2, 5], rotation_deg: [180, 0, 0]}",
      m);
  Evaluator ev(f->scene, f->world, f->rays.get());
  std::vector<PlacedSensor> before = PlaceSensors(f->scene.sensors, f->world);
  std::vector<PlacedSensor> after = before;
  after[0].pose.euler = Vec3::Zero();  // the first sensor looks up, at nothing
  after[1].pose.position += Vec3(0, 0, 1.5);
  Evaluation earlier = ev.Evaluate(before, EvaluateOptions{});
  const Evaluation fresh = ev.Evaluate(after, EvaluateOptions{});
  EvaluateOptions o;
  o.recycle = &earlier.points;
  const Evaluation recycled = ev.Evaluate(after, o);
  const PointResults &a = recycled.points, &b = fresh.points;
  for (std::size_t t = 0; t < f->world.points.size(); ++t) {
    ASSERT_EQ(std::memcmp(&a.coverage[t], &b.coverage[t], sizeof(double)), 0) << t;
    ASSERT_EQ(std::memcmp(&a.delta[t], &b.delta[t], sizeof(float)), 0) << t;
    ASSERT_EQ(a.Best(t), b.Best(t)) << t;
    ASSERT_EQ(a.k[t], b.k[t]) << t;
    ASSERT_EQ(a.reason[t], b.reason[t]) << t;
  }
  EXPECT_TRUE(a.covered_begin == b.covered_begin);
  EXPECT_TRUE(a.covered_by == b.covered_by);
  EXPECT_EQ(recycled.H, fresh.H);
  // The case the test is for: coverage, k and Δ non-zero before and zero after (the earlier
  // arrays were moved into `recycled`: evaluated again to count them).
  const Evaluation again = ev.Evaluate(before, EvaluateOptions{});
  std::size_t lost_coverage = 0, lost_k = 0, lost_delta = 0;
  for (std::size_t t = 0; t < f->world.points.size(); ++t) {
    lost_coverage += again.points.coverage[t] != 0 && b.coverage[t] == 0;
    lost_k += again.points.k[t] != 0 && b.k[t] == 0;
    lost_delta += again.points.delta[t] != 0 && b.delta[t] == 0;
  }
  EXPECT_GT(lost_coverage, 1000u);
  EXPECT_GT(lost_k, 1000u);
  EXPECT_GT(lost_delta, 1000u);
}

}  // namespace
}  // namespace flashcov

namespace flashcov {
namespace {

// The evaluator's shortcuts (block culling of sensors, sub-block and per-point bounds in the
// reason search, early termination of the ray search) against a brute force over every pair,
// on a scene where most blocks cull most sensors (μ = 1: the floor 1e-12 is hit near Γ ≈ 5).
// Every shortcut of Evaluate (block and point bounds, the floor distance, Ψ shared by points
// with one normal, the reason search) against every pair measured and cast one by one, for
// both view-angle modes (Ψ depends on the normal only with `boresight`) and for no emitter
// cone, a cone a little wider than the receiver's pyramid, and a narrower, shifted and tilted
// one (the cone's supporting planes bound Γ).
struct ShortcutCase {
  const char* view_angle;
  const char* emitter;
};
void PrintTo(const ShortcutCase& c, std::ostream* os) {
  *os << c.view_angle << (c.emitter[0] ? ", emitter cone" : ", no cone");
}
class EvaluateShortcuts : public ::testing::TestWithParam<ShortcutCase> {};

// What Evaluate must find for one task point (engine/README.md), from every pair measured and every
// needed segment cast one by one, without any of Evaluate's shortcuts.
struct Expected {
  int best = -1;
  double coverage = 0;
  std::vector<std::uint16_t> covering;  // increasing
  Reason reason = Reason::kCovered;
  bool best_segment_empty = false;  // the best sensor's segment was empty (visible, no ray)
  // engine/README.md's work: pairs worth a ray (C ≥ floor or geometrically covered), and those the
  // rule asks about: every covered one, and the candidates in decreasing C (ties to the lower
  // index) up to the first visible one.
  std::size_t candidates = 0, requested = 0;
};
std::vector<Expected> BruteForce(const Fixture& f, std::size_t* empty_segments = nullptr) {
  const auto& tp = f.world.points;
  const auto placed = PlaceSensors(f.scene.sensors, f.world);
  const double floor = f.scene.app.coverage_floor;
  std::vector<Expected> out(tp.size());
  if (empty_segments) *empty_segments = 0;
  for (std::size_t t = 0; t < tp.size(); ++t) {
    Expected& e = out[t];
    double ds_min = kInf;
    int nearest = -1;
    PointMeasure near_m{};
    struct Candidate {
      double value;
      std::size_t index;
      bool covered, visible;
    };
    std::vector<Candidate> candidates;
    for (std::size_t i = 0; i < placed.size(); ++i) {
      const auto frame = MakeSensorFrame<double>(placed[i].pose);
      const PointMeasure pm = MeasurePoint<double>(f.scene.geometry[placed[i].model], frame,
                                                   tp.Centroid(t), tp.Normal(t));
      if (nearest < 0 || pm.distance < ds_min)
        nearest = static_cast<int>(i), ds_min = pm.distance, near_m = pm;
      const bool covered = GeometricallyCovered(pm.gamma, pm.psi);
      if (!covered && !(pm.coverage > 0 && pm.coverage >= floor)) continue;
      Segment seg;
      std::uint8_t occ = 0;
      const bool empty =
          !MakeVisibilitySegment(frame.position, tp.Centroid(t), tp.Normal(t),
                                 f.scene.app.segment_margin, f.world.max_abs_coord, seg);
      if (!empty) f.rays->Occluded(&seg, 1, &occ);  // else nothing can lie between: visible
      if (empty && empty_segments) ++*empty_segments;
      candidates.push_back({pm.coverage, i, covered, !occ});
      if (occ) continue;
      if (covered) e.covering.push_back(static_cast<std::uint16_t>(i));
      if (pm.coverage > e.coverage)
        e.coverage = pm.coverage, e.best = static_cast<int>(i), e.best_segment_empty = empty;
    }
    std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
      return a.value != b.value ? a.value > b.value : a.index < b.index;
    });
    e.candidates = candidates.size();
    bool open = true;  // no visible candidate met yet, in the order of decreasing C
    for (const Candidate& c : candidates) {
      e.requested += open || c.covered;
      open = open && !c.visible;
    }
    if (e.covering.empty()) {
      if (!std::isfinite(ds_min))
        e.reason = Reason::kViewAngle;
      else if (near_m.gamma <= 1 && near_m.psi <= 1)
        e.reason = Reason::kOccluded;
      else if (near_m.gamma <= 1)
        e.reason = Reason::kViewAngle;
      else if (near_m.exit == Constraint::kNear)
        e.reason = Reason::kTooNear;
      else if (near_m.exit == Constraint::kFar)
        e.reason = Reason::kTooFar;
      else if (near_m.exit == Constraint::kCone)
        e.reason = Reason::kOutsideBeam;
      else
        e.reason = Reason::kOutsideFov;
    }
  }
  return out;
}

// Evaluate's per-point results against the brute force's, point by point.
void ExpectPointsMatch(const Evaluation& ev, const std::vector<Expected>& expected) {
  std::uint32_t listed_so_far = 0;
  for (std::size_t t = 0; t < expected.size(); ++t) {
    const Expected& e = expected[t];
    ASSERT_EQ(ev.points.Best(t), e.best) << t;
    ASSERT_EQ(ev.points.coverage[t], e.coverage) << t;
    ASSERT_EQ(ev.points.k[t], e.covering.size()) << t;
    ASSERT_EQ(ev.points.reason[t], static_cast<int>(e.reason)) << t;
    const std::span<const std::uint16_t> covering = ev.points.Covering(t);
    const std::vector<std::uint16_t> listed(covering.begin(), covering.end());
    ASSERT_EQ(listed, e.covering) << t;
    // The lists lie one after another in point order, and points without one have begin 0.
    ASSERT_EQ(ev.points.covered_begin[t], e.covering.empty() ? 0u : listed_so_far) << t;
    listed_so_far += static_cast<std::uint32_t>(e.covering.size());
  }
  EXPECT_EQ(ev.points.covered_begin.size(), expected.size());
  EXPECT_EQ(listed_so_far, ev.points.covered_by.size());
}

// The work avoided against one ray per pair, as engine/README.md rules it pair by pair: the pairs
// worth a ray, and those asked (every covered one, and the candidates up to the first visible).
// Returns the brute force's (candidates, requested).
std::pair<std::size_t, std::size_t> ExpectWorkMatches(const Evaluation& ev,
                                                      const std::vector<Expected>& expected) {
  std::size_t candidates = 0, requested = 0;
  for (const Expected& e : expected) candidates += e.candidates, requested += e.requested;
  EXPECT_EQ(ev.candidate_pairs, candidates);
  EXPECT_EQ(ev.requested_pairs, requested);
  EXPECT_LE(ev.rays_cast, requested);  // one ray a request here, none for an empty segment
  return {candidates, requested};
}

TEST_P(EvaluateShortcuts, AgreeWithBruteForceOverEveryPair) {
  RawMesh m;
  test::AddGrid(m, -200, -200, 200, 200, 0, 100);
  for (double x : {-150.0, -40.0, 30.0, 120.0}) test::AddWallX(m, x, -180, 150, 0, 6);
  std::string sensors;
  const double pos[][2] = {{-180, -170}, {-120, 60}, {-60, -20}, {-10, 150},  {20, -110}, {60, 40},
                           {100, -160},  {140, 110}, {170, -30}, {-170, 170}, {0, 0},     {90, 90}};
  for (int i = 0; i < 12; ++i)
    sensors += "  - {model: box, position: [" + std::to_string(pos[i][0]) + ", " +
               std::to_string(pos[i][1]) + ", 6], rotation_deg: [" + std::to_string(150 + 5 * i) +
               ", " + std::to_string(-10 + 2 * i) + ", " + std::to_string(30 * i) + "]}\n";
  const ShortcutCase& sc = GetParam();
  // A relevance box over part of the city: φ < 1 there (the weighted sums).
  auto f = Make(sensors, m, sc.emitter, std::string("  decay: 1.0\n  view_angle: ") + sc.view_angle,
                "  relevance:\n    - {box: [[-100, -120, -1], [60, 80, 10]], phi: 0.3}\n");
  ASSERT_EQ(f->scene.app.view_angle == ViewAngleMode::kRay, std::string(sc.view_angle) == "ray");
  ASSERT_EQ(f->scene.geometry[0].region.has_cone, std::string(sc.emitter).size() > 0);
  const Evaluation ev = f->Run();
  const auto& tp = f->world.points;
  EXPECT_GT(ev.culled_pairs, ev.pairs / 2) << "the scene must exercise the culling";
  ASSERT_GT(tp.size(), 4 * kSumBlockSize);
  const std::vector<Expected> expected = BruteForce(*f);
  ExpectPointsMatch(ev, expected);
  const std::size_t candidates = ExpectWorkMatches(ev, expected).first;
  EXPECT_LT(candidates, ev.pairs - ev.culled_pairs) << "the floor settles pairs beyond the culled";
  // The sums of report.json from the brute force's results, in the order kSumBlockSize
  // documents: per block of the spatial order, point by point in that order (every point adds
  // its A φ C, 0 or not), then the blocks in order. They must match bit for bit.
  const std::size_t S = f->scene.sensors.size();
  struct Sums {
    double H = 0, total = 0, weighted = 0, covered = 0;
    std::vector<double> k_hist, reasons, covered_area, cell_area, cell_H;
  };
  const auto make_sums = [&] {
    Sums s;
    s.k_hist.assign(S + 1, 0.0), s.reasons.assign(kReasonCount, 0.0);
    s.covered_area.assign(S, 0.0), s.cell_area.assign(S, 0.0), s.cell_H.assign(S, 0.0);
    return s;
  };
  Sums all = make_sums(), block = make_sums();
  const auto add_block = [&] {
    all.H += block.H, all.total += block.total;
    all.weighted += block.weighted, all.covered += block.covered;
    for (std::size_t k = 0; k <= S; ++k) all.k_hist[k] += block.k_hist[k];
    for (int r = 0; r < kReasonCount; ++r) all.reasons[r] += block.reasons[r];
    for (std::size_t i = 0; i < S; ++i) {
      all.covered_area[i] += block.covered_area[i];
      all.cell_area[i] += block.cell_area[i];
      all.cell_H[i] += block.cell_H[i];
    }
    block = make_sums();
  };
  bool phi_below_one = false;
  for (std::size_t p = 0; p < tp.size(); ++p) {
    const std::uint32_t t = tp.order[p];
    const Expected& e = expected[t];
    const double area = tp.area[t], phi = tp.Phi(t);
    phi_below_one |= phi < 1;
    block.H += area * phi * e.coverage;
    block.total += area;
    block.weighted += area * phi;
    if (!e.covering.empty()) block.covered += area;
    block.k_hist[e.covering.size()] += area;
    block.reasons[static_cast<int>(e.reason)] += area;
    for (const std::uint16_t i : e.covering) block.covered_area[i] += area;
    if (e.best >= 0)
      block.cell_area[e.best] += area, block.cell_H[e.best] += area * phi * e.coverage;
    if ((p + 1) % kSumBlockSize == 0 || p + 1 == tp.size()) add_block();
  }
  EXPECT_TRUE(phi_below_one);
  EXPECT_EQ(ev.H, all.H);
  EXPECT_EQ(ev.total_area, all.total);
  EXPECT_EQ(ev.weighted_area, all.weighted);
  EXPECT_EQ(ev.covered_area, all.covered);
  EXPECT_GT(ev.covered_area, 0.0);
  EXPECT_EQ(ev.k_histogram, all.k_hist);
  for (int r = 0; r < kReasonCount; ++r) EXPECT_EQ(ev.area_by_reason[r], all.reasons[r]) << r;
  for (std::size_t i = 0; i < S; ++i) {
    EXPECT_EQ(ev.sensors[i].covered_area, all.covered_area[i]) << i;
    EXPECT_EQ(ev.sensors[i].cell_area, all.cell_area[i]) << i;
    EXPECT_EQ(ev.sensors[i].cell_H, all.cell_H[i]) << i;
  }
}

// engine/README.md: a segment the margin leaves empty has nothing between its ends: visible without
// a ray. A triangle 40 km out makes the float32 term of the margin 32 ε R / 0.05 ≈ 3 m, so a sensor
// 0.1 m above the ground looking along it (cos θ < 0.07) has empty segments to the candidates
// within about 3 m, and rays to those beyond, stopped 3 m short: a low wall at x = 4 hides the
// ground beyond x ≈ 7. A downward sensor before it in slot order, beside its footprint, has
// segments that are never empty; with all points in one block, a round starts plain and turns
// paired at the grazing sensor's run.
TEST(Evaluate, EmptySegmentsAreVisibleWithoutARay) {
  RawMesh m;
  test::AddGrid(m, -10, -10, 10, 10, 0, 20);
  test::AddWallX(m, 4.0, -3, 3, 0, 0.08);
  const auto base = static_cast<std::uint32_t>(m.VertexCount());
  m.positions.insert(m.positions.end(), {40000, 0, 0, 40000.5, 0, 0, 40000, 0.5, 0});
  m.triangles.insert(m.triangles.end(), {base, base + 1, base + 2});
  auto f = Make(
      "  - {model: box, position: [-7, 0, 5], rotation_deg: [180, 0, 0]}\n"
      "  - {model: box, position: [0, 0, 0.1], rotation_deg: [0, 90, 0]}\n",
      m);
  ASSERT_GT(f->world.max_abs_coord, 39999.0);
  ASSERT_LE(f->world.points.size(), kSumBlockSize);
  std::size_t empty = 0;
  const std::vector<Expected> expected = BruteForce(*f, &empty);
  EXPECT_GT(empty, 20u);
  const Evaluation ev = f->Run();
  ExpectPointsMatch(ev, expected);
  // Sensor 1 is the best at some points behind an empty segment and at some behind a ray;
  // sensor 0 at some; the wall hides some of sensor 1's candidates.
  std::size_t best0 = 0, best1_empty = 0, best1_ray = 0, hidden = 0;
  for (const Expected& e : expected) {
    best0 += e.best == 0;
    best1_empty += e.best == 1 && e.best_segment_empty;
    best1_ray += e.best == 1 && !e.best_segment_empty;
  }
  for (std::size_t t = 0; t < expected.size(); ++t) {
    const auto placed = PlaceSensors(f->scene.sensors, f->world);
    const auto frame = MakeSensorFrame<double>(placed[1].pose);
    Segment seg;
    std::uint8_t occ = 0;
    if (MakeVisibilitySegment(frame.position, f->world.points.Centroid(t),
                              f->world.points.Normal(t), f->scene.app.segment_margin,
                              f->world.max_abs_coord, seg))
      f->rays->Occluded(&seg, 1, &occ);
    hidden += occ && f->world.points.cx[t] > 4.0;
  }
  EXPECT_GT(best0, 0u);
  EXPECT_GT(best1_empty, 0u);
  EXPECT_GT(best1_ray, 0u);
  EXPECT_GT(hidden, 0u);
  EXPECT_GT(ev.rays_cast, 0u);
}

constexpr const char* kWiderCone = "    emitter_divergence_deg: [64, 44]";
constexpr const char* kShiftedCone =
    "    emitter_divergence_deg: [50, 30]\n    emitter_baseline: [0.3, 0.1, 0]\n"
    "    emitter_rotation_deg: [2, -3, 0]";
INSTANTIATE_TEST_SUITE_P(ViewAnglesAndCones, EvaluateShortcuts,
                         ::testing::Values(ShortcutCase{"boresight", ""}, ShortcutCase{"ray", ""},
                                           ShortcutCase{"boresight", kWiderCone},
                                           ShortcutCase{"ray", kWiderCone},
                                           ShortcutCase{"boresight", kShiftedCone}));

// Rounds run plain (segment s answers request s) without a cache or with one that keeps no
// blockers, and paired (every segment carries its request) from the start with blockers. A
// sensor with an emitter baseline (two segments a request) after one without pairs a plain
// round midway. All three must find the same.
TEST(Evaluate, PlainAndPairedRoundsAgree) {
  RawMesh m = Ground();
  test::AddWallX(m, 1.0, -6, 6, 0, 2);
  test::AddWallX(m, -1.5, -2, 3, 0, 1);
  const std::string bistatic =
      "  bistatic:\n    receiver_fov_deg: [60, 40]\n    pixels: [64, 32]\n    pulse_width_ns: 10\n"
      "    nominal_range: 8\n    emitter_divergence_deg: [64, 44]\n    emitter_baseline: [0.6, "
      "0.2, 0]";
  auto f = Make(
      "  - {model: box, position: [0, 0, 5], rotation_deg: [180, 0, 0]}\n"
      "  - {model: bistatic, position: [1.5, 0.5, 5], rotation_deg: [175, 0, 0]}\n"
      "  - {model: box, position: [-2.5, 1, 5], rotation_deg: [180, 5, 0]}",
      m, bistatic, "  occlusion: {emitter: true}");
  ASSERT_TRUE(f->scene.app.occlusion_emitter);
  ASSERT_GT(f->scene.models[1].emitter_baseline.norm(), 0.0);
  Evaluator evaluator(f->scene, f->world, f->rays.get());
  const auto placed = PlaceSensors(f->scene.sensors, f->world);
  const Evaluation plain = evaluator.Evaluate(placed, {});
  EXPECT_GT(plain.points.covered_by.size(), 1000u);
  std::size_t hidden = 0;
  for (std::size_t t = 0; t < f->world.points.size(); ++t)
    hidden += plain.points.reason[t] == static_cast<std::uint8_t>(Reason::kOccluded);
  EXPECT_GT(hidden, 100u);
  for (const bool blockers : {false, true}) {
    VisibilityCache cache;
    cache.use_blockers = blockers;
    EvaluateOptions o;
    o.cache = &cache;
    const Evaluation e = evaluator.Evaluate(placed, o);
    EXPECT_EQ(cache.keeps_blockers, blockers);
    EXPECT_EQ(e.rays_cast, plain.rays_cast) << blockers;
    EXPECT_EQ(e.H, plain.H) << blockers;
    EXPECT_TRUE(e.points.coverage == plain.points.coverage) << blockers;
    EXPECT_TRUE(e.points.cell == plain.points.cell) << blockers;
    EXPECT_TRUE(e.points.k == plain.points.k) << blockers;
    EXPECT_TRUE(e.points.reason == plain.points.reason) << blockers;
    EXPECT_TRUE(e.points.covered_by == plain.points.covered_by) << blockers;
  }
}

// Far-field points (outside every D_E, C above the floor) behind walls: each point's search
// goes from its best-C sensor, hidden, to the next, round after round, with requests from
// many sensors in one round, whose answers are read back by the search (run_start[a] +
// asked_at[p]). Evaluate must find what the brute force finds.
TEST(Evaluate, SearchThroughHiddenCandidatesMatchesBruteForce) {
  RawMesh m;
  test::AddGrid(m, -30, -30, 30, 30, 0, 60);
  for (const double x : {-18.0, -6.0, 6.0, 18.0}) test::AddWallX(m, x, -25, 25, 0, 3);
  const double pos[][2] = {{-24, -10}, {-12, 12}, {-10, -20}, {0, 5},
                           {2, -15},   {12, 20},  {14, -4},   {25, 8}};
  std::string sensors;
  for (const auto& p : pos)
    sensors += "  - {model: box, position: [" + std::to_string(p[0]) + ", " + std::to_string(p[1]) +
               ", 4], rotation_deg: [180, 0, 0]}\n";
  auto f = Make(sensors, m);
  const Evaluation ev = f->Run();
  const std::vector<Expected> expected = BruteForce(*f);
  ExpectPointsMatch(ev, expected);
  const auto [candidates, requested] = ExpectWorkMatches(ev, expected);
  EXPECT_LT(requested, candidates * 9 / 10) << "early termination must save rays here";
  // The scene exercises the search: many points end at a sensor other than their best-C one,
  // and those sensors are several (requests from several slots in one round).
  const auto placed = PlaceSensors(f->scene.sensors, f->world);
  const auto& tp = f->world.points;
  std::size_t later = 0;
  std::vector<bool> best_later(placed.size(), false);
  for (std::size_t t = 0; t < tp.size(); ++t) {
    if (expected[t].best < 0) continue;
    double top = -1;
    int top_i = -1;
    for (std::size_t i = 0; i < placed.size(); ++i) {
      const PointMeasure pm = MeasurePoint<double>(f->scene.geometry[placed[i].model],
                                                   MakeSensorFrame<double>(placed[i].pose),
                                                   tp.Centroid(t), tp.Normal(t));
      if (pm.coverage > top) top = pm.coverage, top_i = static_cast<int>(i);
    }
    if (expected[t].best != top_i) ++later, best_later[expected[t].best] = true;
  }
  EXPECT_GT(later, 500u);
  EXPECT_GE(std::count(best_later.begin(), best_later.end(), true), 4);
}

// The per-point CSV is formatted in parallel pieces of rows, handed out in order, with
// std::to_chars: the same bytes for any thread count, and each number as printf's %.15g
// (centroids) or %.10g (the rest) writes it. 320 k points: several batches of pieces.
TEST(PerPointCsv, SameBytesForAnyThreadCountAndPrintfDigits) {
  RawMesh m;
  test::AddGrid(m, -20, -20, 20, 20, 0, 400);
  test::AddWallX(m, 1.0, -6, 6, 0, 2);
  auto f = Make(
      "  - {model: box, position: [0.3, 0.1, 5], rotation_deg: [175, 3, 10]}\n"
      "  - {model: box, position: [-3, 2, 5], rotation_deg: [180, 0, 0]}",
      m);
  const std::size_t n = f->world.points.size();
  ASSERT_GT(n, 300000u);
  const Evaluation ev = f->Run();
  const auto placed = PlaceSensors(f->scene.sensors, f->world);
  std::string one, two;
  {
    ThreadLimit limit(1);
    one = PerPointCsv(f->scene, f->world, placed, ev);
  }
  {
    ThreadLimit limit(2);
    two = PerPointCsv(f->scene, f->world, placed, ev);
  }
  ASSERT_TRUE(one == two);
  const auto printf_g = [](const char* format, double x) {
    char buf[64];
    std::snprintf(buf, sizeof buf, format, x);
    return std::string(buf);
  };
  const auto frames = SensorFrames(placed);
  std::istringstream in(one);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line,
            "index,cx,cy,cz,nx,ny,nz,area,phi,coverage,best_sensor,k,gamma,psi,reason,surface");
  std::size_t rows = 0, with_best = 0;
  while (std::getline(in, line)) {
    const std::size_t t = rows++;
    if (t % 997 != 0 && ev.points.Best(t) < 0) continue;  // every row with a best, and a sample
    std::vector<std::string> field;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) field.push_back(x);
    if (line.back() == ',') field.push_back("");
    ASSERT_EQ(field.size(), 16u) << line;
    EXPECT_EQ(field[0], std::to_string(t));
    const Vec3 c = f->world.ToFile(f->world.points.Centroid(t));
    for (int k = 0; k < 3; ++k) EXPECT_EQ(field[1 + k], printf_g("%.15g", c[k])) << line;
    const auto& tp = f->world.points;
    const double rest[] = {tp.nx[t],   tp.ny[t],  tp.nz[t],
                           tp.area[t], tp.Phi(t), ev.points.coverage[t]};
    for (int k = 0; k < 6; ++k) EXPECT_EQ(field[4 + k], printf_g("%.10g", rest[k])) << line;
    EXPECT_EQ(field[10], std::to_string(ev.points.Best(t)));
    EXPECT_EQ(field[11], std::to_string(ev.points.k[t]));
    const auto best = BestMeasure(f->scene, f->world, placed, frames, ev.points, t);
    if (best) {
      ++with_best;
      EXPECT_EQ(field[12], printf_g("%.10g", best->gamma)) << line;
      EXPECT_EQ(field[13], std::isfinite(best->psi) ? printf_g("%.10g", best->psi) : "inf") << line;
    } else {
      EXPECT_EQ(field[12], "");
      EXPECT_EQ(field[13], "");
    }
    EXPECT_EQ(field[14], ReasonName(static_cast<Reason>(ev.points.reason[t])));
    EXPECT_EQ(field[15], "other");  // an OBJ-like mesh without classes
  }
  EXPECT_EQ(rows, n);
  EXPECT_GT(with_best, 1000u);
}

}  // namespace
}  // namespace flashcov

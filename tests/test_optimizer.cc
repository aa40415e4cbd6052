// sensors/README.md, "Gradient with V, cells and Δ frozen"-7: the gradient of H (eq. 40) against
// finite differences, the control law (eq. 32-36), the paper's scenario, and greedy selection.
#include <gtest/gtest.h>

#include <random>

#include "engine/coverage/session.h"
#include "engine/optimize/optimizer.h"
#include "engine/output/output.h"
#include "sensors/error.h"
#include "test_util.h"

namespace flashcov {
namespace {
namespace fs = std::filesystem;

using Fixture = test::SceneFixture;
using test::BiSceneText;
using test::MakeFixture;

TEST(ControlLaw, LinearSpeedSaturatesByNorm) {
  ControlLaw law;  // paper defaults
  const Vec6 g = (Vec6() << 300, -400, 0, 0, 0, 0).finished();
  const Vec6 u = ControlVelocity(g, law, {});
  EXPECT_NEAR(u.head<3>().norm(), law.max_linear_speed, 1e-15);
  EXPECT_NEAR(u[0] / u[1], -0.75, 1e-12);  // direction kept
  const Pose p0{Vec3(1, 2, 3), Vec3::Zero()};
  const Pose p1 = EulerStep(p0, u, law.dt, std::nullopt);
  EXPECT_NEAR((p1.position - p0.position).norm(), law.max_linear_speed * law.dt, 1e-15);  // 5 mm
  // Below the limit: u = K_x ∂H/∂r exactly.
  const Vec6 small = (Vec6() << 0.01, 0.02, -0.03, 0, 0, 0).finished();
  EXPECT_NEAR(ControlVelocity(small, law, {})[2], 0.5 * -0.03, 1e-15);
}

TEST(ControlLaw, AngularSpeedSaturatesPerAxis) {
  ControlLaw law;
  const Vec6 g = (Vec6() << 0, 0, 0, 1e4, -10, 100).finished();  // K_φ g = 0.1, −1e-4, 1e-3
  const Vec6 u = ControlVelocity(g, law, {});
  EXPECT_DOUBLE_EQ(u[kEta], 0.005);
  EXPECT_DOUBLE_EQ(u[kOmega], 1e-5 * -10);
  EXPECT_DOUBLE_EQ(u[kGamma], 1e-5 * 100);
}

TEST(ControlLaw, BoundsAndFixedComponentsHold) {
  ControlLaw law;
  std::array<bool, 6> fixed{};
  fixed[kZ] = true;
  fixed[kEta] = true;
  const Vec6 g = (Vec6() << 0, 0, 1000, 1e6, 0, 0).finished();
  const Vec6 u = ControlVelocity(g, law, fixed);
  EXPECT_EQ(u[kZ], 0.0);
  EXPECT_EQ(u[kEta], 0.0);
  Box b{Vec3(0, 0, 0), Vec3(1, 1, 1)};
  const Pose p = EulerStep(Pose{Vec3(0.999, 0.5, 0.5), Vec3::Zero()},
                           (Vec6() << 0.05, 0, 0, 0, 0, 0).finished(), 0.1, b);
  EXPECT_EQ(p.position.x(), 1.0);  // clamped to the box
}

TEST(Optimizer, PaperScenarioRisesAndLevelsOff) {
  const fs::path scene = fs::path(FLASHCOV_SOURCE_DIR) / "data/scenes/paper_sim.yaml";
  SessionOptions so;
  so.load.allow_no_sensors = true;
  Scene sc = LoadScene(scene, so.load);
  sc.sensors = RandomInitialSensors(*sc.optimize.random_init, sc);
  ASSERT_EQ(sc.sensors.size(), 7u);
  const auto session = OpenSession(sc, so);
  const Evaluator ev = session->MakeEvaluator();
  GradientRunOptions go;
  go.duration = 90;
  const GradientRunResult r = RunGradientOptimizer(ev, session->scene.sensors, go);
  const auto& tr = r.trajectory;
  ASSERT_EQ(tr.size(), 901u);
  EXPECT_GT(tr.back().H, tr.front().H);
  EXPECT_GT(tr.back().covered_fraction, 1.5 * tr.front().covered_fraction);
  // The last 10 s change H by less than 1 %, and the rise slows down (Fig. 11's shape).
  EXPECT_LT(std::abs(tr.back().H - tr[800].H), 0.01 * tr.back().H);
  EXPECT_LT(tr[900].H - tr[450].H, tr[450].H - tr[0].H);
  // Each step raises H evaluated with V, cells and Δ frozen at the start of the step.
  for (std::size_t s = 0; s + 1 < tr.size(); ++s)
    EXPECT_GE(tr[s].frozen_H_after, tr[s].H) << "step " << s;
  // The sensors spread: the mean distance to their centroid grows.
  auto spread = [](const std::vector<Pose>& poses) {
    Vec3 c = Vec3::Zero();
    for (const auto& p : poses) c += p.position / poses.size();
    double d = 0;
    for (const auto& p : poses) d += (p.position - c).head<2>().norm() / poses.size();
    return d;
  };
  EXPECT_GT(spread(tr.back().poses), 1.5 * spread(tr.front().poses));
  // Speed limit: no sensor moved more than w_max · Δt in any step.
  for (std::size_t s = 1; s < tr.size(); ++s)
    for (std::size_t i = 0; i < 7; ++i)
      EXPECT_LE((tr[s].poses[i].position - tr[s - 1].poses[i].position).norm(), 0.05 * 0.1 + 1e-12);
}

TEST(Optimizer, VisibilityCacheGivesIdenticalResults) {
  RawMesh m;
  test::AddGrid(m, -4, -4, 4, 4, 0, 20);
  test::AddWallX(m, 0.5, -4, 4, 0, 1.5);
  auto f = MakeFixture(
      BiSceneText("", "",
                  "  - {model: bi, position: [-1, 0.2, 5], rotation_deg: [175, 5, 20]}\n"
                  "  - {model: bi, position: [1.5, -0.5, 4.5], rotation_deg: [190, -8, -30]}\n"),
      m);
  const Evaluator ev = f->Eval();
  auto placed = PlaceSensors(f->scene.sensors, f->world);
  VisibilityCache cache;
  EvaluateOptions eo;
  eo.cache = &cache;
  const Evaluation a = ev.Evaluate(placed, eo);
  placed[0].pose.euler[2] += 0.3;  // rotation only: no origin moved, no new rays
  const Evaluation b = ev.Evaluate(placed, eo);
  const Evaluation b_fresh = ev.Evaluate(placed, {});
  EXPECT_GT(cache.reused, 0u);
  EXPECT_LT(b.rays_cast, b_fresh.rays_cast);
  EXPECT_EQ(b.H, b_fresh.H);
  EXPECT_EQ(b.points.cell, b_fresh.points.cell);
  EXPECT_EQ(b.points.k, b_fresh.points.k);
  placed[1].pose.position.x() += 0.2;  // sensor 1 moved: its rays are recast
  const Evaluation c = ev.Evaluate(placed, eo);
  const Evaluation c_fresh = ev.Evaluate(placed, {});
  EXPECT_EQ(c.H, c_fresh.H);
  EXPECT_EQ(c.points.k, c_fresh.points.k);
  (void)a;
}

// Two evaluations of the same poses give the same results, point by point (reasons apart).
void ExpectSameResults(const Evaluation& a, const Evaluation& b, int step) {
  EXPECT_EQ(a.H, b.H) << step;
  EXPECT_EQ(a.covered_area, b.covered_area) << step;
  EXPECT_EQ(a.points.coverage, b.points.coverage) << step;
  EXPECT_EQ(a.points.cell, b.points.cell) << step;
  EXPECT_EQ(a.points.k, b.points.k) << step;
  EXPECT_EQ(a.points.delta, b.points.delta) << step;
  EXPECT_EQ(a.points.covered_by, b.points.covered_by) << step;
}

// Walls and overhangs over a ground grid, and three bistatic sensors above them (with the
// emitter's rays too when `emitter_rays`): the scene of the blocker tests.
std::unique_ptr<Fixture> CreepScene(bool emitter_rays) {
  RawMesh m;
  test::AddGrid(m, -4, -4, 4, 4, 0, 40);
  test::AddWallX(m, 0.5, -4, 1, 0, 1.5);
  test::AddWallX(m, -1.5, -1, 4, 0, 1.0);
  test::AddPlate(m, 1.0, 0.5, 3.0, 2.5, 0.8);
  test::AddPlate(m, -3.0, -3.0, -1.0, -0.5, 1.2);
  const std::string model =
      "    emitter_divergence_deg: [64, 44]\n    emitter_baseline: [0.25, -0.1, 0]\n";
  const std::string app = emitter_rays ? "  occlusion: {enabled: true, emitter: true}\n" : "";
  auto f = MakeFixture(
      BiSceneText(model, app,
                  "  - {model: bi, position: [-1, 0.2, 5], rotation_deg: [175, 5, 20]}\n"
                  "  - {model: bi, position: [1.5, -0.5, 4.5], rotation_deg: [190, -8, -30]}\n"
                  "  - {model: bi, position: [0.1, 1.8, 3.5], rotation_deg: [160, 10, 90]}\n"),
      m);
  return f;
}

// One creeping step of the blocker tests: a few millimetres to centimetres and milliradians.
void Creep(std::vector<PlacedSensor>& placed, double scale) {
  for (std::size_t i = 0; i < placed.size(); ++i) {
    placed[i].pose.position += scale * Vec3(0.004, -0.003 * double(i), 0.002 * double(2 - i));
    placed[i].pose.euler += scale * Vec3(0.001, -0.0015, 0.002 * double(i));
  }
}

// Blockers (CachedPair::blocker): sensors creep in small steps, as under the control law,
// among walls and overhangs; every step with the cache must equal a fresh evaluation, pair by
// pair, while most hidden pairs are settled by re-checking their last blocker (no ray). With
// the emitter's rays too (a bistatic model), whose blockers are tagged as the emitter's.
void CheckBlockersMatchFreshEvaluations(bool emitter_rays) {
  auto f = CreepScene(emitter_rays);
  const Evaluator ev = f->Eval();
  auto placed = PlaceSensors(f->scene.sensors, f->world);
  VisibilityCache cache;
  EvaluateOptions eo;
  eo.cache = &cache;
  std::uint64_t confirmed = 0, rays = 0, fresh_rays = 0;
  for (int step = 0; step < 6; ++step) {
    const Evaluation a = ev.Evaluate(placed, eo);
    const Evaluation b = ev.Evaluate(placed, {});
    ExpectSameResults(a, b, step);
    EXPECT_EQ(a.points.reason, b.points.reason) << step;
    if (::testing::Test::HasFailure()) return;
    if (step > 0) confirmed += cache.confirmed, rays += a.rays_cast, fresh_rays += b.rays_cast;
    for (std::size_t i = 0; i < placed.size(); ++i) {  // a few millimetres and milliradians
      placed[i].pose.position += Vec3(0.004, -0.003 * double(i), 0.002);
      placed[i].pose.euler += Vec3(0.001, -0.002, 0.003 * double(i));
    }
  }
  // Pairs settled by blockers save rays. Every candidate with a blocker is re-checked before
  // the search, also those it does not reach, so confirmations may outnumber the rays saved
  // (with emitter rays a fresh hidden pair may take two).
  EXPECT_GT(confirmed, fresh_rays / (emitter_rays ? 8 : 4));
  EXPECT_LE(rays + fresh_rays / (emitter_rays ? 8 : 4), fresh_rays)
      << rays << " " << confirmed << " " << fresh_rays;
  EXPECT_TRUE(cache.keeps_blockers);
}

// Certificates (EvaluateOptions::certificates): sensors creep among walls and overhangs for 40
// steps of 1 to 3 cm, far enough for the certificates near edges to run out. Every step with
// them must equal a fresh evaluation, and cast the same rays and record the same blockers as the
// same steps without them (the rounds do not depend on how a hidden pair was found hidden). The
// cached states are the same but where a certified pair is left unknown and the re-checks
// store it hidden (the search reached it).
void CheckCertificatesChangeNothing(bool emitter_rays) {
  auto f = CreepScene(emitter_rays);
  const Evaluator ev = f->Eval();
  auto placed = PlaceSensors(f->scene.sensors, f->world);
  VisibilityCache with_cache, without_cache;
  EvaluateOptions with, without;
  with.cache = &with_cache, without.cache = &without_cache;
  with.reasons = without.reasons = false;
  with.certificates = true;
  std::uint64_t certified = 0, confirmed = 0, rays = 0, left_unknown = 0;
  for (int step = 0; step < 40; ++step) {
    const Evaluation a = ev.Evaluate(placed, with);
    const Evaluation b = ev.Evaluate(placed, without);
    const Evaluation fresh = ev.Evaluate(placed, {});
    ExpectSameResults(a, fresh, step);
    ASSERT_FALSE(::testing::Test::HasFailure());
    ASSERT_EQ(a.rays_cast, b.rays_cast) << step;
    std::vector<std::uint8_t> with_state, without_state;
    std::vector<std::uint32_t> with_blocker, without_blocker;
    with_cache.Dense(f->world.points.order, &with_state, &with_blocker);
    without_cache.Dense(f->world.points.order, &without_state, &without_blocker);
    ASSERT_EQ(with_blocker, without_blocker) << step;
    for (std::size_t k = 0; k < with_state.size(); ++k) {
      if (with_state[k] == without_state[k]) continue;
      ASSERT_EQ(with_state[k], 0) << step << " " << k;
      ASSERT_EQ(without_state[k], 2) << step << " " << k;
      ++left_unknown;
    }
    certified += with_cache.certified, confirmed += with_cache.confirmed, rays += a.rays_cast;
    Creep(placed, 2.5);
  }
  // Most hidden pairs are certified.
  EXPECT_GT(certified, 2 * confirmed);
  EXPECT_GT(confirmed, 0u);  // re-checks of new blockers, and of certificates that ran out
  EXPECT_GT(rays, 0u);
  EXPECT_GT(left_unknown, 0u);
}

TEST(Optimizer, CertificatesChangeNothing) {
  CheckCertificatesChangeNothing(false);
}
TEST(Optimizer, CertificatesOfEmitterBlockersChangeNothing) {
  CheckCertificatesChangeNothing(true);
}

// Stale steps (visibility_refresh_steps > 1: two steps in three reuse the last exact step's
// visibility): blockers change nothing there either, as a cache without them answers each pair
// a stale step asks from the visibility it stored. With certificates too, the exact steps are
// fresh evaluations (certificates are neither made nor read at origins the cache did not
// record); the stale steps may differ, as certified pairs are stored unknown (the optimizer
// uses certificates only when every step is exact).
void CheckStaleSteps(bool emitter_rays) {
  auto f = CreepScene(emitter_rays);
  const Evaluator ev = f->Eval();
  auto placed = PlaceSensors(f->scene.sensors, f->world);
  VisibilityCache blockers, plain, certified;
  plain.use_blockers = false;
  EvaluateOptions with_blockers, without_blockers, with_certificates;
  with_blockers.cache = &blockers, without_blockers.cache = &plain;
  with_certificates.cache = &certified;
  with_certificates.reasons = false, with_certificates.certificates = true;
  std::uint64_t n_certified = 0;
  for (int step = 0; step < 40; ++step) {
    const bool stale = step % 3 != 0;
    blockers.reuse_stale = plain.reuse_stale = certified.reuse_stale = stale;
    const Evaluation a = ev.Evaluate(placed, with_blockers);
    const Evaluation b = ev.Evaluate(placed, without_blockers);
    const Evaluation c = ev.Evaluate(placed, with_certificates);
    n_certified += certified.certified;
    ExpectSameResults(a, b, step);
    std::vector<std::uint8_t> blockers_state, plain_state;
    blockers.Dense(f->world.points.order, &blockers_state, nullptr);
    plain.Dense(f->world.points.order, &plain_state, nullptr);
    EXPECT_EQ(blockers_state, plain_state) << step;
    if (!stale) {
      const Evaluation fresh = ev.Evaluate(placed, {});
      ExpectSameResults(a, fresh, step);
      ExpectSameResults(c, fresh, step);
    }
    ASSERT_FALSE(::testing::Test::HasFailure());
    Creep(placed, 2.5);
  }
  EXPECT_GT(n_certified, 0u);
}

TEST(Optimizer, StaleStepsAreTheSameWithBlockers) {
  CheckStaleSteps(false);
}
TEST(Optimizer, StaleStepsAreTheSameWithEmitterBlockers) {
  CheckStaleSteps(true);
}

TEST(Optimizer, BlockersGiveFreshResultsWithFewerRays) {
  CheckBlockersMatchFreshEvaluations(false);
}
TEST(Optimizer, BlockersOfEmitterRaysGiveFreshResults) {
  CheckBlockersMatchFreshEvaluations(true);
}

// The control law's trajectory is the same with and without blockers, and a step casts fewer
// rays with them.
// `occlusion: {enabled: false}` (V = 1) holds for the optimizers as for `evaluate`: no ray is
// cast, and every H they report is the one without occlusion, which a wall here lowers.
TEST(Optimizer, OcclusionOffMeansNoRays) {
  RawMesh m;
  test::AddGrid(m, -4, -4, 4, 4, 0, 30);
  test::AddWallX(m, 0.5, -4, 1, 0, 1.5);
  test::AddPlate(m, 1.0, 0.5, 3.0, 2.5, 0.8);
  const std::string sensors =
      "  - {model: bi, position: [-1, 0.2, 5], rotation_deg: [175, 5, 20]}\n"
      "  - {model: bi, position: [1.5, -0.5, 4.5], rotation_deg: [190, -8, -30]}\n";
  auto f = MakeFixture(BiSceneText("", "  occlusion: {enabled: false}\n", sensors), m);
  ASSERT_FALSE(f->scene.app.occlusion_enabled);
  const Evaluator ev = f->Eval();
  EvaluateOptions off;
  off.occlusion = false;
  const auto H_off = [&](const std::vector<SensorSpec>& s) {
    return ev.Evaluate(PlaceSensors(s, f->world), off).H;
  };
  // The wall and the plate hide part of the floor: occlusion would change H.
  ASSERT_LT(ev.Evaluate(PlaceSensors(f->scene.sensors, f->world), {}).H, H_off(f->scene.sensors));

  GradientRunOptions go;
  go.duration = 0.3;
  const GradientRunResult r = RunGradientOptimizer(ev, f->scene.sensors, go);
  EXPECT_EQ(r.rays_cast, 0u);
  EXPECT_EQ(r.initial_evaluation.H, H_off(f->scene.sensors));
  EXPECT_EQ(r.final_evaluation.H, H_off(r.final_sensors));
  EXPECT_EQ(r.final_evaluation.rays_cast, 0u);

  const GreedyResult g = RunGreedy(ev, f->scene.sensors, 1.0, 2);
  ASSERT_FALSE(g.rows.empty());
  std::vector<SensorSpec> chosen;
  for (std::size_t k = 0; k < g.rows.size(); ++k) {
    chosen.push_back(f->scene.sensors[static_cast<std::size_t>(g.picks[k])]);
    EXPECT_EQ(g.rows[k].H, H_off(chosen)) << k;
  }
}

TEST(Optimizer, TrajectoryIsTheSameWithoutBlockers) {
  RawMesh m;
  test::AddGrid(m, -4, -4, 4, 4, 0, 30);
  test::AddWallX(m, 0.5, -4, 1, 0, 1.5);
  test::AddPlate(m, 1.0, 0.5, 3.0, 2.5, 0.8);
  auto f = MakeFixture(
      BiSceneText("", "",
                  "  - {model: bi, position: [-1, 0.2, 5], rotation_deg: [175, 5, 20]}\n"
                  "  - {model: bi, position: [1.5, -0.5, 4.5], rotation_deg: [190, -8, -30]}\n"),
      m);
  const Evaluator ev = f->Eval();
  GradientRunOptions with;
  with.duration = 1.0;
  GradientRunOptions without = with;
  without.blockers = false;
  const GradientRunResult a = RunGradientOptimizer(ev, f->scene.sensors, with);
  const GradientRunResult b = RunGradientOptimizer(ev, f->scene.sensors, without);
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  for (std::size_t s = 0; s < a.trajectory.size(); ++s) {
    EXPECT_EQ(a.trajectory[s].H, b.trajectory[s].H) << s;
    EXPECT_EQ(a.trajectory[s].covered_fraction, b.trajectory[s].covered_fraction) << s;
    for (std::size_t i = 0; i < a.trajectory[s].poses.size(); ++i)
      EXPECT_EQ(a.trajectory[s].poses[i].position, b.trajectory[s].poses[i].position) << s;
  }
  EXPECT_GT(a.confirmed, 0u);
  EXPECT_EQ(b.confirmed, 0u);
  EXPECT_LT(a.rays_cast, b.rays_cast);
  // Without the initial per-point arrays (optimize's run): the same trajectory, the initial
  // sums kept, its arrays not.
  GradientRunOptions lean = with;
  lean.keep_initial_points = false;
  const GradientRunResult c = RunGradientOptimizer(ev, f->scene.sensors, lean);
  ASSERT_EQ(c.trajectory.size(), a.trajectory.size());
  for (std::size_t s = 0; s < a.trajectory.size(); ++s)
    EXPECT_EQ(c.trajectory[s].H, a.trajectory[s].H) << s;
  EXPECT_EQ(c.initial_evaluation.H, a.initial_evaluation.H);
  EXPECT_EQ(c.initial_evaluation.covered_area, a.initial_evaluation.covered_area);
  EXPECT_EQ(c.initial_evaluation.points.coverage.size(), 0u);
  EXPECT_EQ(a.initial_evaluation.points.coverage.size(), f->world.points.size());
  ExpectSameResults(c.final_evaluation, a.final_evaluation, -1);
}

// The scene of the blocker tests, with two sensors.
std::unique_ptr<Fixture> WallsAndPlates(const std::string& app_extra = "") {
  RawMesh m;
  test::AddGrid(m, -4, -4, 4, 4, 0, 30);
  test::AddWallX(m, 0.5, -4, 1, 0, 1.5);
  test::AddPlate(m, 1.0, 0.5, 3.0, 2.5, 0.8);
  return MakeFixture(
      BiSceneText("", app_extra,
                  "  - {model: bi, position: [-1, 0.2, 5], rotation_deg: [175, 5, 20]}\n"
                  "  - {model: bi, position: [1.5, -0.5, 4.5], rotation_deg: [190, -8, -30]}\n"),
      m);
}

// EvaluateOptions::reasons false: every result but the reasons of uncovered points is the
// full evaluation's, rays included; those reasons are kReasonNotSearched.
TEST(Evaluator, WithoutReasonsTheRestIsTheSame) {
  auto f = WallsAndPlates();
  const Evaluator ev = f->Eval();
  const std::vector<PlacedSensor> placed = PlaceSensors(f->scene.sensors, f->world);
  EvaluateOptions lean;
  lean.reasons = false;
  const Evaluation a = ev.Evaluate(placed, {});
  const Evaluation b = ev.Evaluate(placed, lean);
  EXPECT_EQ(a.H, b.H);
  EXPECT_EQ(a.covered_area, b.covered_area);
  EXPECT_EQ(a.k_histogram, b.k_histogram);
  EXPECT_EQ(a.rays_cast, b.rays_cast);
  EXPECT_EQ(a.points.coverage, b.points.coverage);
  EXPECT_EQ(a.points.cell, b.points.cell);
  EXPECT_EQ(a.points.k, b.points.k);
  EXPECT_EQ(a.points.delta, b.points.delta);
  EXPECT_EQ(a.points.covered_by, b.points.covered_by);
  ASSERT_EQ(a.sensors.size(), b.sensors.size());
  for (std::size_t i = 0; i < a.sensors.size(); ++i) {
    EXPECT_EQ(a.sensors[i].cell_H, b.sensors[i].cell_H);
    EXPECT_EQ(a.sensors[i].covered_area, b.sensors[i].covered_area);
  }
  std::size_t uncovered = 0, searched = 0;
  for (std::size_t t = 0; t < a.points.reason.size(); ++t) {
    if (a.points.reason[t] == static_cast<std::uint8_t>(Reason::kCovered)) {
      EXPECT_EQ(b.points.reason[t], a.points.reason[t]) << t;
    } else {
      ++uncovered;
      EXPECT_EQ(b.points.reason[t], kReasonNotSearched) << t;
    }
  }
  for (int r = 0; r < kReasonCount; ++r) {
    const bool covered = r == static_cast<int>(Reason::kCovered);
    EXPECT_EQ(b.area_by_reason[r], covered ? a.area_by_reason[r] : 0.0) << r;
    searched += a.area_by_reason[r] > 0 && !covered;
  }
  EXPECT_GT(uncovered, a.points.reason.size() / 10);
  EXPECT_GE(searched, 2u);  // occluded and at least one geometric reason
  EXPECT_EQ(b.reason_measures, 0u);
}

// The optimizer's steps search no reasons but its last evaluation does, also when it stops
// early on an exact step: the final evaluation is the full one of the final poses.
TEST(Optimizer, FinalEvaluationHasReasonsAfterAnEarlyStop) {
  auto f = WallsAndPlates();
  const Evaluator ev = f->Eval();
  for (const bool early : {false, true}) {
    GradientRunOptions o;
    o.duration = 2.0;
    if (early) o.stop_window = 0.3, o.stop_rel_tol = 1.0;  // stops at t = 0.3
    const GradientRunResult r = RunGradientOptimizer(ev, f->scene.sensors, o);
    ASSERT_EQ(r.stopped_early, early);
    ASSERT_EQ(r.trajectory.size(), early ? 4u : 21u);
    const Evaluation fresh = ev.Evaluate(PlaceSensors(r.final_sensors, f->world), {});
    EXPECT_EQ(r.final_evaluation.H, fresh.H) << early;
    EXPECT_EQ(r.trajectory.back().H, fresh.H) << early;
    EXPECT_EQ(r.final_evaluation.points.reason, fresh.points.reason) << early;
    for (int k = 0; k < kReasonCount; ++k)
      EXPECT_EQ(r.final_evaluation.area_by_reason[k], fresh.area_by_reason[k]) << early << k;
    EXPECT_GT(r.final_evaluation.rays_cast, 0u) << early;  // the step's rays, not the re-run's
  }
}

TEST(Greedy, PicksTheKnownOptimumAndNeverLosesCoverage) {
  // Three strips; candidates: one looking at each strip, one looking at the gap between two
  // (covering half of each), and a duplicate of the first. The optimum for 3 sensors covers all
  // three strips; greedy must take the three strip sensors.
  RawMesh m;
  for (double x0 : {0.0, 10.0, 20.0}) test::AddGrid(m, x0, -1, x0 + 4, 1, 0, 16);
  auto f = MakeFixture(
      BiSceneText("", "", "  - {model: bi, position: [2, 0, 4], rotation_deg: [180, 0, 0]}\n"), m);
  std::vector<SensorSpec> cand;
  for (double x : {2.0, 12.0, 22.0, 7.0, 2.0}) {
    SensorSpec s = f->scene.sensors[0];
    s.pose.position.x() = x;
    s.pose.position.z() =
        x == 12.0 ? 3.0 : 4.0;  // the middle strip from lower: a smaller footprint
    cand.push_back(s);
  }
  const GreedyResult g = RunGreedy(f->Eval(), cand, 0.999, 5);
  ASSERT_GE(g.picks.size(), 3u);
  std::vector<int> first3(g.picks.begin(), g.picks.begin() + 3);
  std::sort(first3.begin(), first3.end());
  EXPECT_EQ(first3, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(g.picks[0], 0);  // largest footprint first, ties to the lower index (0 before 4)
  for (std::size_t i = 1; i < g.rows.size(); ++i)
    EXPECT_GE(g.rows[i].covered_fraction, g.rows[i - 1].covered_fraction);
  EXPECT_EQ(std::count(g.picks.begin(), g.picks.end(), 4), 0);  // the duplicate adds nothing
}

// The sparse cache (VisibilityCache::blocks): twelve sensors spread over a 48 m square with
// walls, each seeing a few metres of it. The cache keeps only the pairs of the sensors each
// block's culling keeps, far fewer than points × sensors (what a dense cache would hold), while
// blockers still settle most hidden pairs of the creeping sensors, and every step equals a
// fresh evaluation, pair by pair, reasons included (and with certificates, without reasons).
TEST(Optimizer, FarBlocksAreSettledFromTheirBoxesAsAFreshEvaluationSettlesThem) {
  // A 2 km strip of ground with two sensors at its west end: the blocks of the east end lie
  // beyond every sensor's reach (the coverage floor's), the others not.
  RawMesh m;
  for (double x = 0; x < 2000; x += 40) test::AddGrid(m, x, 0, x + 40, 8, 0, 8);
  for (double x : {10.0, 30.0}) test::AddWallX(m, x, 0, 8, 0, 1.5);
  auto f = MakeFixture(BiSceneText("", "",
                                   "  - {model: bi, position: [2, 4, 4], rotation_deg: [180, 20, "
                                   "0]}\n  - {model: bi, position: [20, 3, 3], rotation_deg: "
                                   "[170, -10, 30]}\n"),
                       m);
  const Evaluator ev = f->Eval();
  auto at = PlaceSensors(f->scene.sensors, f->world);
  VisibilityCache cache;
  EvaluateOptions eo;
  eo.cache = &cache;
  eo.reasons = false;
  for (int step = 0; step < 4; ++step) {
    const Evaluation a = ev.Evaluate(at, eo);
    EvaluateOptions fresh;
    fresh.reasons = false;
    const Evaluation b = ev.Evaluate(at, fresh);
    ExpectSameResults(a, b, step);
    EXPECT_EQ(a.points.reason, b.points.reason) << step;  // kReasonNotSearched where uncovered
    EXPECT_EQ(a.culled_pairs, b.culled_pairs) << step;
    if (step == 0) {
      EXPECT_EQ(a.rays_cast, b.rays_cast);
    }
    ASSERT_FALSE(::testing::Test::HasFailure());
    // Some blocks are far, not all; a far block keeps no pair.
    EXPECT_GT(cache.far_blocks, 0u) << step;
    EXPECT_LT(cache.far_blocks, cache.blocks.size()) << step;
    ASSERT_EQ(cache.block_box.size(), 2 * cache.blocks.size());
    std::size_t empty = 0;
    for (const auto& blk : cache.blocks) empty += blk.empty();
    EXPECT_GE(empty, cache.far_blocks) << step;
    Creep(at, 1.0);
  }
  // With reasons (the run's last evaluation) every block takes the steps: none is settled so.
  eo.reasons = true;
  ev.Evaluate(at, eo);
  EXPECT_EQ(cache.far_blocks, 0u);
}

TEST(Optimizer, SparseCacheStoresFewPairsAndMatchesFreshEvaluations) {
  RawMesh m;
  test::AddGrid(m, -24, -24, 24, 24, 0, 64);
  for (double x : {-18.0, -6.0, 6.0, 18.0}) test::AddWallX(m, x + 0.5, -24, 24, 0, 1.5);
  for (double y : {-12.0, 0.0, 12.0}) test::AddPlate(m, -22, y + 0.5, 22, y + 1.5, 1.2);
  std::string sensors;
  for (int k = 0; k < 12; ++k) {
    const double x = -18 + 12 * (k % 4), y = -16 + 14 * (k / 4);
    sensors += "  - {model: bi, position: [" + std::to_string(x) + ", " + std::to_string(y) +
               ", 4], rotation_deg: [" + std::to_string(170 + 2 * k) + ", " +
               std::to_string(5 - k) + ", " + std::to_string(15 * k) + "]}\n";
  }
  auto f = MakeFixture(BiSceneText("", "", sensors), m);
  const Evaluator ev = f->Eval();
  auto placed = PlaceSensors(f->scene.sensors, f->world);
  const std::size_t dense_pairs = f->world.points.size() * placed.size();
  for (const bool certificates : {false, true}) {
    VisibilityCache cache;
    EvaluateOptions eo;
    eo.cache = &cache;
    eo.reasons = !certificates;
    eo.certificates = certificates;
    std::uint64_t confirmed = 0, certified = 0;
    auto at = placed;
    for (int step = 0; step < 8; ++step) {
      const Evaluation a = ev.Evaluate(at, eo);
      const Evaluation b = ev.Evaluate(at, {});
      ExpectSameResults(a, b, step);
      if (!certificates) {
        EXPECT_EQ(a.points.reason, b.points.reason) << step;
      }
      ASSERT_FALSE(::testing::Test::HasFailure());
      EXPECT_GT(cache.StoredPairs(), 0u);
      EXPECT_LT(4 * cache.StoredPairs(), dense_pairs) << step;
      // 12 bytes a pair, a block's memory within an eighth (and 4 pairs) of its pairs.
      EXPECT_LE(cache.Bytes(),
                sizeof(CachedPair) * (cache.StoredPairs() * 9 / 8 + 4 * cache.blocks.size() + 8) +
                    cache.blocks.size() * sizeof(std::vector<CachedPair>));
      if (step > 0) confirmed += cache.confirmed, certified += cache.certified;
      Creep(at, 1.0);
    }
    EXPECT_TRUE(cache.keeps_blockers);
    EXPECT_GT(confirmed + certified, 1000u) << certificates;
    if (certificates) {
      EXPECT_GT(certified, 0u);
    }
  }
}

// Two strips, 4 m × 2 m each, 10 m apart; a relevance box gives the first φ = 0.25 (the second
// keeps φ = 1), and one sensor looks straight down at the first. Covered fraction: the covered
// area over 16 m²; weighted: 0.25 × the covered area over 0.25 · 8 + 1 · 8 = 10 m² (0.2 when
// the first strip is covered whole).
std::unique_ptr<Fixture> TwoStripsWithRelevance(const std::string& sensors) {
  RawMesh m;
  test::AddGrid(m, 0, -1, 4, 1, 0, 16);
  test::AddGrid(m, 10, -1, 14, 1, 0, 16);
  return MakeFixture(
      BiSceneText("", "", sensors,
                  "  relevance:\n    - {box: [[-1, -2, -1], [5, 2, 1]], phi: 0.25}\n"),
      m);
}

TEST(CoveredWeightedFraction, IsTheRelevanceWeightedShareOfTheCoveredArea) {
  auto f =
      TwoStripsWithRelevance("  - {model: bi, position: [2, 0, 4], rotation_deg: [180, 0, 0]}\n");
  const Evaluation ev = f->Eval().Evaluate(PlaceSensors(f->scene.sensors, f->world), {});
  ASSERT_NEAR(ev.total_area, 16.0, 1e-12);
  ASSERT_NEAR(ev.weighted_area, 10.0, 1e-12);
  // The sensor's footprint takes the first strip whole (4 m × 2 m from 4 m up, 60° × 40°
  // field of view: 4.6 m × 2.9 m), and nothing of the second.
  EXPECT_NEAR(ev.covered_area, 8.0, 1e-12);
  EXPECT_NEAR(ev.covered_fraction, 0.5, 1e-12);
  EXPECT_NEAR(ev.covered_weighted_fraction, 0.2, 1e-12);
  // Without relevance boxes the two fractions are the same bits.
  RawMesh m;
  test::AddGrid(m, 0, -1, 4, 1, 0, 16);
  auto plain = MakeFixture(
      BiSceneText("", "", "  - {model: bi, position: [2, 0, 4], rotation_deg: [180, 0, 0]}\n"), m);
  const Evaluation pe =
      plain->Eval().Evaluate(PlaceSensors(plain->scene.sensors, plain->world), {});
  EXPECT_EQ(pe.covered_weighted_fraction, pe.covered_fraction);
  // report.json carries it beside covered_fraction.
  const std::string json = ReportJson(f->scene, f->world, f->scene.sensors, ev, {});
  EXPECT_NE(json.find("\"covered_fraction\": 0.5,\n  \"covered_weighted_fraction\": 0.2,"),
            std::string::npos)
      << json.substr(0, 300);
}

// A sensor seen partly over the second strip (half in, φ = 1 there): the weighted fraction is
// Σ φ A over the covered points / Σ φ A, summed here point by point from the per-point results.
TEST(CoveredWeightedFraction, MatchesItsSumOverThePoints) {
  auto f = TwoStripsWithRelevance(
      "  - {model: bi, position: [3.5, 0, 4], rotation_deg: [180, 0, 0]}\n"
      "  - {model: bi, position: [11, 0.5, 3], rotation_deg: [180, 0, 0]}\n");
  const Evaluation ev = f->Eval().Evaluate(PlaceSensors(f->scene.sensors, f->world), {});
  const TaskPoints& tp = f->world.points;
  double covered_weighted = 0, weighted = 0;
  for (std::size_t t = 0; t < tp.size(); ++t) {
    weighted += tp.area[t] * tp.Phi(t);
    if (ev.points.k[t] > 0) covered_weighted += tp.area[t] * tp.Phi(t);
  }
  ASSERT_GT(covered_weighted, 0.0);
  EXPECT_NEAR(ev.covered_weighted_fraction, covered_weighted / weighted, 1e-12);
  EXPECT_GT(std::abs(ev.covered_weighted_fraction - ev.covered_fraction), 0.01);
}

// Greedy rows come from each candidate's pairs, evaluated once: every row's H, covered
// fraction and covered weighted fraction are the bits a fresh evaluation of the chosen set
// gives, among walls and plates with occlusion on (and with the emitter's rays), and the target
// is met on the weighted fraction.
void CheckGreedyRowsAreFreshEvaluations(bool emitter_rays) {
  RawMesh m;
  test::AddGrid(m, -4, -4, 4, 4, 0, 30);
  test::AddWallX(m, 0.5, -4, 1, 0, 1.5);
  test::AddWallX(m, -1.5, -1, 4, 0, 1.0);
  test::AddPlate(m, 1.0, 0.5, 3.0, 2.5, 0.8);
  const std::string model =
      "    emitter_divergence_deg: [64, 44]\n    emitter_baseline: [0.25, -0.1, 0]\n";
  const std::string app = emitter_rays ? "  occlusion: {enabled: true, emitter: true}\n" : "";
  auto f = MakeFixture(
      BiSceneText(model, app, "  - {model: bi, position: [0, 0, 4], rotation_deg: [180, 0, 0]}\n",
                  "  relevance:\n    - {box: [[-4, -4, -1], [0, 4, 3]], phi: 0.2}\n"),
      m);
  const Evaluator ev = f->Eval();
  std::vector<SensorSpec> cand;
  for (double x : {-3.0, -1.0, 1.0, 3.0})
    for (double y : {-3.0, 0.0, 3.0})
      for (double eta : {175.0, 190.0}) {
        SensorSpec s = f->scene.sensors[0];
        s.pose.position = Vec3(x, y, 3.5);
        s.pose.euler = Vec3(eta, 10.0 * x, 20.0 * y) * (kPi / 180);
        cand.push_back(s);
      }
  const GreedyResult all = RunGreedy(ev, cand, 1.0, static_cast<int>(cand.size()));
  ASSERT_GE(all.rows.size(), 4u);
  std::vector<SensorSpec> chosen;
  for (std::size_t k = 0; k < all.rows.size(); ++k) {
    chosen.push_back(cand[static_cast<std::size_t>(all.picks[k])]);
    const Evaluation fresh = ev.Evaluate(PlaceSensors(chosen, f->world), {});
    EXPECT_EQ(all.rows[k].H, fresh.H) << k;
    EXPECT_EQ(all.rows[k].covered_fraction, fresh.covered_fraction) << k;
    EXPECT_EQ(all.rows[k].covered_weighted_fraction, fresh.covered_weighted_fraction) << k;
    EXPECT_GT(all.rows[k].H, 0.0);
  }
  // The relevance box makes the two fractions differ, and the target reads the weighted one:
  // with the target at row 2's weighted fraction, greedy stops after row 2.
  EXPECT_NE(all.rows[2].covered_weighted_fraction, all.rows[2].covered_fraction);
  const GreedyResult to_target =
      RunGreedy(ev, cand, all.rows[2].covered_weighted_fraction, static_cast<int>(cand.size()));
  EXPECT_EQ(to_target.rows.size(), 3u);
  EXPECT_EQ(to_target.picks, std::vector<int>(all.picks.begin(), all.picks.begin() + 3));
}

TEST(Greedy, RowsAreFreshEvaluationsOfTheChosenSet) {
  CheckGreedyRowsAreFreshEvaluations(false);
}
TEST(Greedy, RowsAreFreshEvaluationsWithEmitterRays) {
  CheckGreedyRowsAreFreshEvaluations(true);
}

// optimize.step_rule normalized: every sensor at the top speed along its own gradient.
TEST(ControlLaw, NormalizedRuleMovesAtTopSpeedAlongTheGradient) {
  ControlLaw law;
  law.rule = StepRule::kNormalized;
  const Vec6 g = (Vec6() << 3e-4, -4e-4, 0, 2e-6, -1e-6, 5e-7).finished();
  const Vec6 u = ControlVelocity(g, law, {});
  EXPECT_NEAR(u[kX], 0.05 * 0.6, 1e-15);
  EXPECT_NEAR(u[kY], 0.05 * -0.8, 1e-15);
  EXPECT_EQ(u[kZ], 0.0);
  EXPECT_DOUBLE_EQ(u[kEta], 0.005);  // the largest angular component at τ_max
  EXPECT_DOUBLE_EQ(u[kOmega], -0.0025);
  EXPECT_DOUBLE_EQ(u[kGamma], 0.00125);
  // The paper's law would barely move: K_x g = 2.5e-4 m/s.
  EXPECT_LT(ControlVelocity(g, ControlLaw{}, {}).head<3>().norm(), 3e-4);
  // Fixed components stay, and the rest keep the top speed; a zero gradient stays put.
  std::array<bool, 6> fixed{};
  fixed[kX] = fixed[kEta] = true;
  const Vec6 v = ControlVelocity(g, law, fixed);
  EXPECT_EQ(v[kX], 0.0);
  EXPECT_DOUBLE_EQ(v[kY], -0.05);
  EXPECT_EQ(v[kEta], 0.0);
  EXPECT_DOUBLE_EQ(v[kOmega], -0.005);
  EXPECT_EQ(ControlVelocity(Vec6::Zero(), law, {}), Vec6::Zero());
}

TEST(StepRule, ParsesTheThreeRulesAndNamesTheKeyOfABadOne) {
  const auto parse = [](const std::string& optimize) {
    return ParseScene(
        BiSceneText("", "", "  - {model: bi, position: [0, 0, 4]}\n") + "optimize:\n" + optimize,
        "s.yaml", ".", {}, false);
  };
  EXPECT_EQ(parse("  k_x: 0.5\n").optimize.step_rule, StepRule::kPaper);
  EXPECT_EQ(parse("  step_rule: paper\n").optimize.step_rule, StepRule::kPaper);
  EXPECT_EQ(parse("  step_rule: normalized\n").optimize.step_rule, StepRule::kNormalized);
  EXPECT_EQ(parse("  step_rule: line_search\n").optimize.step_rule, StepRule::kLineSearch);
  const auto error = [&](const std::string& optimize) {
    try {
      parse(optimize);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string bad = error("  step_rule: steepest\n");
  EXPECT_NE(bad.find("s.yaml"), std::string::npos) << bad;
  EXPECT_NE(bad.find("optimize.step_rule"), std::string::npos) << bad;
  EXPECT_NE(bad.find("'steepest'"), std::string::npos) << bad;
  const std::string stale = error("  visibility_refresh_steps: 3\n  step_rule: line_search\n");
  EXPECT_NE(stale.find("optimize.step_rule"), std::string::npos) << stale;
  EXPECT_NE(stale.find("visibility_refresh_steps"), std::string::npos) << stale;
}

// The rules on the blocker tests' scene: normalized moves every sensor w_max Δt a step;
// line_search never lowers H, moves at most w_max Δt, and every row and the final evaluation
// (with reasons) are fresh evaluations of their poses.
TEST(StepRule, NormalizedAndLineSearchRunsAreExact) {
  for (const StepRule rule : {StepRule::kNormalized, StepRule::kLineSearch}) {
    auto f = WallsAndPlates();
    f->scene.optimize.step_rule = rule;
    const Evaluator ev = f->Eval();
    GradientRunOptions go;
    go.duration = 1.0;
    const GradientRunResult r = RunGradientOptimizer(ev, f->scene.sensors, go);
    const auto& tr = r.trajectory;
    ASSERT_EQ(tr.size(), 11u);
    bool moved = false;
    for (std::size_t s = 1; s < tr.size(); ++s) {
      for (std::size_t i = 0; i < tr[s].poses.size(); ++i) {
        const double d = (tr[s].poses[i].position - tr[s - 1].poses[i].position).norm();
        EXPECT_LE(d, 0.05 * 0.1 * (1 + 1e-12)) << s;
        if (rule == StepRule::kNormalized) {
          EXPECT_NEAR(d, 0.005, 1e-12) << s << " " << i;
        }
        moved |= d > 0;
      }
      if (rule == StepRule::kLineSearch) {
        EXPECT_GE(tr[s].H, tr[s - 1].H) << s;
      }
      const Evaluation fresh = ev.Evaluate(PlaceSensors(
                                               [&] {
                                                 std::vector<SensorSpec> at = f->scene.sensors;
                                                 for (std::size_t i = 0; i < at.size(); ++i)
                                                   at[i].pose = tr[s].poses[i];
                                                 return at;
                                               }(),
                                               f->world),
                                           {});
      EXPECT_EQ(tr[s].H, fresh.H) << s;
      EXPECT_EQ(tr[s].covered_fraction, fresh.covered_fraction) << s;
    }
    EXPECT_TRUE(moved);
    EXPECT_GT(tr.back().H, tr.front().H);
    const Evaluation fresh = ev.Evaluate(PlaceSensors(r.final_sensors, f->world), {});
    ExpectSameResults(r.final_evaluation, fresh, -1);
    EXPECT_EQ(r.final_evaluation.points.reason, fresh.points.reason);
    if (rule == StepRule::kLineSearch) {
      EXPECT_GE(r.evaluations, tr.size() + 1);
    }
  }
}

}  // namespace
}  // namespace flashcov

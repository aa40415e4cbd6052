// The deployment optimizer (sensors/README.md, "Gradient with V, cells and Δ frozen" and
// "Saturation of the control law"; paper Section IV): the gradient control law of eq. 32-36 with
// workspace bounds and fixed components, and a greedy selection from candidate poses (beyond the
// paper: coverage is submodular, so lazy greedy picks well).
#pragma once

#include <functional>
#include <optional>
#include <vector>

#include "engine/coverage/evaluator.h"
#include "engine/world/scene.h"

namespace flashcov {

// eq. 33-36 parameters (sensors/README.md, "Saturation of the control law"): gains, the Euler step
// and the speed limits.
struct ControlLaw {
  double k_x = 0.5;                  // K_x
  double k_phi = 1e-5;               // K_φ
  double dt = 0.1;                   // Δt (s)
  double max_linear_speed = 0.05;    // w_max (m/s), by norm (eq. 35)
  double max_angular_speed = 0.005;  // τ_max (rad/s), per axis (eq. 36)
  StepRule rule = StepRule::kPaper;  // optimize.step_rule
};
// optimize.step_rule line_search: the step lengths tried, Δt, Δt / 2, … (this many).
inline constexpr int kLineSearchTrials = 3;
ControlLaw ControlLawFrom(const OptimizeOptions& o);

// eq. 33-36: u = [K_x ∂H/∂r, K_φ ∂H/∂Φ], w saturated by norm, τ per axis; components listed
// in `fixed` do not move (their velocity is 0 before the saturation). With the rules
// normalized and line_search (engine/README.md, "Step rules") the gains adapt to the gradient
// instead: w = w_max ∂H/∂r / ‖∂H/∂r‖ and τ = τ_max ∂H/∂Φ / max_k |∂H/∂Φ_k| (0 where the
// gradient is 0), the direction of eq. 33 at the largest speed eq. 35-36 allow.
Vec6 ControlVelocity(const Vec6& gradient, const ControlLaw& law, const std::array<bool, 6>& fixed);

// eq. 32, explicit Euler: q ← q + Δt u, then the position clamped to `bounds` (file frame).
Pose EulerStep(const Pose& pose, const Vec6& velocity, double dt, const std::optional<Box>& bounds);

// Deterministic sensors of `optimize.random_init` (own PRNG, the same on every platform).
std::vector<SensorSpec> RandomInitialSensors(const RandomInit& init, const Scene& scene);

struct TrajectoryRow {
  double t = 0;
  double H = 0, H_normalized = 0, covered_fraction = 0, covered_weighted_fraction = 0;
  std::vector<Pose> poses;    // file frame
  bool exact = true;          // computed with fresh visibility
  double frozen_H_after = 0;  // H of the next poses with V, cells, Δ frozen at this row
};

struct GradientRunOptions {
  double duration = 90;
  int visibility_refresh_steps = 1;
  std::optional<double> stop_window;
  double stop_rel_tol = 1e-4;
  // Re-check the triangle that hid a pair at the last pose before casting its ray again
  // (CachedPair::blocker; exact, the same trajectory either way).
  bool blockers = true;
  // False: initial_evaluation keeps its sums but not its per-point arrays (PointResults), which
  // a city's run would otherwise hold beside the running evaluation's.
  bool keep_initial_points = true;
  // Progress: (t, duration, H), from the calling thread.
  std::function<void(double, double, double)> progress;
};

struct GradientRunResult {
  std::vector<TrajectoryRow> trajectory;  // initial configuration first, last row exact
  std::vector<SensorSpec> initial_sensors;
  Evaluation initial_evaluation;  // of the initial poses (see keep_initial_points)
  std::vector<SensorSpec> final_sensors;
  Evaluation final_evaluation;  // exact, of the final poses
  bool stopped_early = false;
  std::uint64_t rays_cast = 0;  // over the whole run
  std::uint64_t confirmed =
      0;  // pairs found hidden by their last blocker's re-check, without a ray
  std::uint64_t certified = 0;    // pairs found hidden by their blocker's certificate (no re-check)
  std::uint64_t evaluations = 0;  // Evaluate calls (line_search: up to kLineSearchTrials a step)
  // The visibility cache at its largest over the run: pairs stored and bytes.
  std::size_t cache_pairs = 0, cache_bytes = 0;
};

// Runs the control law from `sensors` (file frame).
GradientRunResult RunGradientOptimizer(const Evaluator& evaluator, std::vector<SensorSpec> sensors,
                                       const GradientRunOptions& options);

// A greedy row: the chosen set's numbers, the bits Evaluate of that set gives.
struct GreedyRow {
  int count = 0;
  double covered_fraction = 0, covered_weighted_fraction = 0, H = 0;
  int added = -1;  // candidate index
};

struct GreedyResult {
  std::vector<GreedyRow> rows;
  std::vector<int> picks;       // candidate indices, in pick order
  std::uint64_t rays_cast = 0;  // by the picks' RaiseBest (CoveredSets' not included)
};

// Lazy greedy maximum coverage: picks candidates one at a time by the covered area they add,
// weighted by φ (ties to the lower index), until the covered weighted fraction (the covered
// fraction without relevance boxes) reaches `target` or `max_sensors`. Each candidate's
// covered set is found once (Evaluator::CoveredSets) and each pick adds its own pairs to the
// rows' H (Evaluator::RaiseBest); no pick evaluates the scene again.
GreedyResult RunGreedy(const Evaluator& evaluator, const std::vector<SensorSpec>& candidates,
                       double target_covered_fraction, int max_sensors,
                       const std::function<void(int, double)>& progress = {});

// Candidate poses on a grid of mounting positions × orientations (optimize.candidate_grid).
std::vector<SensorSpec> GridCandidates(const CandidateGrid& grid, const Scene& scene);

}  // namespace flashcov

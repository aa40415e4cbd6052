#include "engine/optimize/optimizer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <queue>

#include "engine/base/limits.h"
#include "engine/base/parallel.h"
#include "sensors/error.h"

namespace flashcov {

ControlLaw ControlLawFrom(const OptimizeOptions& o) {
  ControlLaw law;
  law.k_x = o.k_x;
  law.k_phi = o.k_phi;
  law.dt = o.dt;
  law.max_linear_speed = o.max_linear_speed;
  law.max_angular_speed = o.max_angular_speed;
  law.rule = o.step_rule;
  return law;
}

Vec6 ControlVelocity(const Vec6& g, const ControlLaw& law, const std::array<bool, 6>& fixed) {
  Vec6 u;
  if (law.rule != StepRule::kPaper) {
    // The direction of eq. 33 (the gains are positive: ∂H/∂q itself), at the top speed.
    Vec6 d = g;
    for (int k = 0; k < 6; ++k)
      if (fixed[k]) d[k] = 0;
    u.setZero();
    const double linear = d.head<3>().norm();
    if (linear > 0) u.head<3>() = d.head<3>() * (law.max_linear_speed / linear);
    const double angular = d.tail<3>().cwiseAbs().maxCoeff();
    if (angular > 0) u.tail<3>() = d.tail<3>() * (law.max_angular_speed / angular);
    return u;
  }
  for (int k = 0; k < 3; ++k) u[k] = law.k_x * g[k];    // eq. 33, w = K_x ∂H/∂r
  for (int k = 3; k < 6; ++k) u[k] = law.k_phi * g[k];  // eq. 33, τ = K_φ ∂H/∂Φ
  for (int k = 0; k < 6; ++k)
    if (fixed[k]) u[k] = 0;
  const double w = u.head<3>().norm();
  if (w > law.max_linear_speed) u.head<3>() *= law.max_linear_speed / w;  // eq. 35, by norm
  for (int k = 3; k < 6; ++k)                                             // eq. 36, per axis
    if (std::abs(u[k]) > law.max_angular_speed) u[k] = std::copysign(law.max_angular_speed, u[k]);
  return u;
}

Pose EulerStep(const Pose& pose, const Vec6& u, double dt, const std::optional<Box>& bounds) {
  Pose next = pose;  // eq. 32: q ← q + Δt u
  next.position += dt * u.head<3>();
  next.euler += dt * u.tail<3>();
  if (bounds) next.position = next.position.cwiseMax(bounds->min).cwiseMin(bounds->max);
  return next;
}

namespace {

// splitmix64: a small generator whose output is the same with every compiler and library.
struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t Next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1p-53; }  // [0, 1)
};

const std::optional<Box>& BoundsOf(const SensorSpec& s, const Scene& scene) {
  return s.bounds ? s.bounds : scene.optimize.bounds;  // a sensor's own bounds win
}

}  // namespace

std::vector<SensorSpec> RandomInitialSensors(const RandomInit& init, const Scene& scene) {
  SplitMix64 rng{init.seed};
  std::vector<SensorSpec> out;
  for (int i = 0; i < init.count; ++i) {
    SensorSpec s;
    s.model = init.model;
    s.model_index = scene.ModelIndex(init.model);
    for (int k = 0; k < 3; ++k)
      s.pose.position[k] = init.box.min[k] + (init.box.max[k] - init.box.min[k]) * rng.Uniform();
    for (int k = 0; k < 3; ++k)
      s.pose.euler[k] = init.rotation[k] + init.jitter * (2 * rng.Uniform() - 1);
    out.push_back(s);
  }
  return out;
}

namespace {

// One run of the gradient method as its steps: the initial evaluation (the constructor), a
// step of the control law (ControlStep) or of the line search (LineSearchStep), each telling
// whether H levelled off, and the final evaluation (Finish).
class GradientRun {
 public:
  GradientRun(const Evaluator& evaluator, std::vector<SensorSpec> sensors,
              const GradientRunOptions& options)
      : evaluator_(evaluator),
        scene_(evaluator.scene()),
        world_(evaluator.world()),
        law_(ControlLawFrom(scene_.optimize)),
        options_(options),
        sensors_(std::move(sensors)) {
    cache_.use_blockers = options.blockers;
    eo_.occlusion = scene_.app.occlusion_enabled;  // `occlusion: {enabled: false}`: V = 1
    eo_.cache = &cache_;
    ev_ = evaluator_.Evaluate(PlaceSensors(sensors_, world_), eo_);
    result_.rays_cast += ev_.rays_cast;
    ++result_.evaluations;
    MeasureCache();
    Record(0.0, true);
    result_.initial_sensors = sensors_;
    if (options.keep_initial_points) {
      result_.initial_evaluation = ev_;
    } else {
      PointResults points = std::move(ev_.points);
      result_.initial_evaluation = ev_;
      ev_.points = std::move(points);
    }
    if (options.progress) options.progress(0.0, options.duration, ev_.H);
  }

  // The step at time step · Δt; true where H levelled off (the run stops there).
  bool Step(int step, int steps) {
    // Gradient with V, cells and Δ frozen at the start of the step (sensors/README.md, "Gradient
    // with V, cells and Δ frozen"), then eq. 32-36.
    const std::vector<Vec6> grad = evaluator_.Gradient(PlaceSensors(sensors_, world_), ev_.points);
    const bool stop = law_.rule == StepRule::kLineSearch ? LineSearchStep(step, grad)
                                                         : ControlStep(step, steps, grad);
    if (stop) result_.stopped_early = true;
    return stop;
  }

  GradientRunResult Finish(int steps) {
    if (law_.rule == StepRule::kLineSearch && steps > 0) {
      // The final poses again with reasons (the results are the same; where the last trial was
      // the one taken, the cache answers every pair the search asks).
      eo_.reasons = true;
      eo_.certificates = false;
      eo_.recycle = &ev_.points;
      ev_ = evaluator_.Evaluate(PlaceSensors(sensors_, world_), eo_);
      result_.rays_cast += ev_.rays_cast;
      ++result_.evaluations;
    }
    result_.trajectory.back().frozen_H_after = result_.trajectory.back().H;
    result_.final_sensors = sensors_;
    result_.final_evaluation = std::move(ev_);
    return std::move(result_);
  }

 private:
  // The normalized direction, its length Δt, Δt / 2, … until H rises (the first trial that
  // raises it is taken); where none does, the sensors stay. Every trial is an exact evaluation
  // without reasons (the run's last one gets them in Finish).
  bool LineSearchStep(int step, const std::vector<Vec6>& grad) {
    std::vector<Vec6> u(sensors_.size());
    for (std::size_t i = 0; i < sensors_.size(); ++i)
      u[i] = ControlVelocity(grad[i], law_, sensors_[i].fixed);
    eo_.reasons = false;
    eo_.certificates = true;
    bool moved_any = false;
    for (int trial = 0; trial < kLineSearchTrials && !moved_any; ++trial) {
      std::vector<SensorSpec> next = sensors_;
      const double h = std::ldexp(law_.dt, -trial);
      for (std::size_t i = 0; i < sensors_.size(); ++i)
        next[i].pose = EulerStep(sensors_[i].pose, u[i], h, BoundsOf(sensors_[i], scene_));
      const std::vector<PlacedSensor> moved = PlaceSensors(next, world_);
      eo_.recycle = &spare_;
      Evaluation tried = evaluator_.Evaluate(moved, eo_);
      CountStep(tried);
      if (tried.H > ev_.H) {
        result_.trajectory.back().frozen_H_after = evaluator_.FrozenH(moved, ev_.points);
        spare_ = std::move(ev_.points);
        ev_ = std::move(tried);
        sensors_ = std::move(next);
        moved_any = true;
      } else {
        spare_ = std::move(tried.points);
      }
    }
    if (!moved_any) result_.trajectory.back().frozen_H_after = result_.trajectory.back().H;
    const double t = step * law_.dt;
    Record(t, true);
    if (options_.progress) options_.progress(t, options_.duration, ev_.H);
    return LevelledOff(t);
  }

  // eq. 32-36 with Δt, every sensor moved; visibility recast (exact) or, with
  // visibility_refresh_steps K, reused from the last refresh for K − 1 steps.
  bool ControlStep(int step, int steps, const std::vector<Vec6>& grad) {
    for (std::size_t i = 0; i < sensors_.size(); ++i) {
      const Vec6 u = ControlVelocity(grad[i], law_, sensors_[i].fixed);
      sensors_[i].pose = EulerStep(sensors_[i].pose, u, law_.dt, BoundsOf(sensors_[i], scene_));
    }
    const std::vector<PlacedSensor> moved = PlaceSensors(sensors_, world_);
    result_.trajectory.back().frozen_H_after = evaluator_.FrozenH(moved, ev_.points);

    const bool last = step == steps;
    const bool exact = last || options_.visibility_refresh_steps <= 1 ||
                       step % options_.visibility_refresh_steps == 0;
    cache_.reuse_stale = !exact;
    eo_.recycle = &ev_.points;  // the last step's per-point arrays are no longer needed
    // Reasons only where they are read: the last evaluation (an early stop makes its own).
    // Without them, pairs whose blocker's certificate holds need neither measure nor re-check.
    eo_.reasons = last;
    // (Certificates leave the cache's state of the pairs they settle unknown, where a re-check
    // stores them hidden: the same to an exact step, not to a stale one.)
    eo_.certificates = !last && options_.visibility_refresh_steps <= 1;
    ev_ = evaluator_.Evaluate(moved, eo_);
    CountStep(ev_);
    const double t = step * law_.dt;
    Record(t, exact);
    if (options_.progress) options_.progress(t, options_.duration, ev_.H);
    if (!LevelledOff(t)) return false;

    // The run stops here: its last row exact and with reasons.
    eo_.reasons = true;
    eo_.certificates = false;
    if (exact && !last) {
      // The step's evaluation without reasons, again with them: the same poses, so the cache
      // answers every pair its search asks (no ray), and the results are the same. Its rays
      // are the step's.
      const std::uint64_t rays = ev_.rays_cast;
      eo_.recycle = &ev_.points;
      ev_ = evaluator_.Evaluate(moved, eo_);
      FLASHCOV_CHECK_EQ(ev_.rays_cast, std::uint64_t{0});  // the step's search, answered
      ev_.rays_cast = rays;
    } else if (!exact) {
      cache_.reuse_stale = false;
      eo_.recycle = &ev_.points;
      ev_ = evaluator_.Evaluate(moved, eo_);
      result_.rays_cast += ev_.rays_cast;
      result_.confirmed += cache_.confirmed;
      result_.trajectory.pop_back();
      Record(t, true);
    }
    return true;
  }

  // Early stop: H at time t rose by less than rel_tol over the window.
  bool LevelledOff(double t) const {
    if (!options_.stop_window || t < *options_.stop_window - 1e-9) return false;
    const double t0 = t - *options_.stop_window;
    const TrajectoryRow* past = nullptr;
    for (const TrajectoryRow& r : result_.trajectory)
      if (r.t <= t0 + 1e-9) past = &r;
    return past && ev_.H - past->H < options_.stop_rel_tol * std::abs(past->H);
  }

  void Record(double t, bool exact) {
    TrajectoryRow row;
    row.t = t;
    row.H = ev_.H;
    row.H_normalized = ev_.H_normalized;
    row.covered_fraction = ev_.covered_fraction;
    row.covered_weighted_fraction = ev_.covered_weighted_fraction;
    row.exact = exact;
    for (const SensorSpec& s : sensors_) row.poses.push_back(s.pose);
    result_.trajectory.push_back(std::move(row));
  }

  // A step's evaluation: its rays, the pairs the cache settled, the cache's size.
  void CountStep(const Evaluation& ev) {
    result_.rays_cast += ev.rays_cast;
    result_.confirmed += cache_.confirmed;
    result_.certified += cache_.certified;
    ++result_.evaluations;
    MeasureCache();
  }

  void MeasureCache() {
    result_.cache_pairs = std::max(result_.cache_pairs, cache_.StoredPairs());
    result_.cache_bytes = std::max(result_.cache_bytes, cache_.Bytes());
  }

  const Evaluator& evaluator_;
  const Scene& scene_;
  const World& world_;
  const ControlLaw law_;
  const GradientRunOptions& options_;
  std::vector<SensorSpec> sensors_;
  VisibilityCache cache_;
  EvaluateOptions eo_;
  Evaluation ev_;
  PointResults spare_;  // line_search: the per-point arrays of the trial evaluations
  GradientRunResult result_;
};

}  // namespace

GradientRunResult RunGradientOptimizer(const Evaluator& evaluator, std::vector<SensorSpec> sensors,
                                       const GradientRunOptions& options) {
  const ControlLaw law = ControlLawFrom(evaluator.scene().optimize);
  const int steps = static_cast<int>(ControlSteps(options.duration, law.dt));
  // ParseOptimize admits line_search only with visibility_refresh_steps 1: every trial exact.
  FLASHCOV_CHECK(law.rule != StepRule::kLineSearch || options.visibility_refresh_steps <= 1);
  GradientRun run(evaluator, std::move(sensors), options);
  for (int step = 1; step <= steps; ++step)
    if (run.Step(step, steps)) break;
  return run.Finish(steps);
}

namespace {

// Hands `add` this world's doubles `local`, or with `parts` every part's, gathered, in part
// order (the parts come in block order).
template <class Add>
void ForEachPartsDoubles(const Peers* parts, const std::vector<double>& local, const Add& add) {
  if (!parts) return add(local.data(), local.size());
  std::vector<std::uint8_t> bytes(local.size() * sizeof(double));
  if (!bytes.empty()) std::memcpy(bytes.data(), local.data(), bytes.size());
  parts->Agree(nullptr);
  for (const std::vector<std::uint8_t>& theirs : parts->AllGather(bytes)) {
    std::vector<double> v(theirs.size() / sizeof(double));
    if (!v.empty()) std::memcpy(v.data(), theirs.data(), theirs.size());
    add(v.data(), v.size());
  }
}

// Per-block values of the spatial order added in block order: this world's blocks' (each a
// run of `K` doubles in `local`), or with `parts` every part's. The same bits either way.
template <std::size_t K>
std::array<double, K> AddInBlockOrder(const Peers* parts, const std::vector<double>& local) {
  std::array<double, K> sum{};
  ForEachPartsDoubles(parts, local, [&](const double* v, std::size_t count) {
    for (std::size_t i = 0; i < count; i += K)
      for (std::size_t k = 0; k < K; ++k) sum[k] += v[i + k];
  });
  return sum;
}

// The greedy rows' sums, as Evaluate takes them: per block of kSumBlockSize task points of
// the spatial order, point by point in that order, the block sums added in block order (with
// `parts`, every part's blocks), so that each row's numbers are the bits a fresh evaluation
// of the chosen set gives. Only the blocks a pick touched are summed again.
struct GreedySums {
  const TaskPoints& tp;
  const Peers* parts;
  std::vector<char> covered;            // per point: a chosen sensor covers it
  BestSoFar best;                       // per point: max_i C_i over the chosen sensors
  std::vector<std::uint32_t> block_of;  // per point: its block of the spatial order
  std::vector<std::uint32_t> place;     // per point: its place in the spatial order
  std::vector<double> block_sums;       // per block: covered, weighted covered, H
  std::vector<char> dirty;
  double total = 0, weighted = 0;

  GreedySums(const TaskPoints& points, const Peers* peers) : tp(points), parts(peers) {
    const std::size_t n = tp.size(), n_blocks = BlockCount(n, kSumBlockSize);
    covered.assign(n, 0), best.coverage.assign(n, 0.0), best.has.assign(n, 0);
    block_of.resize(n), place.resize(n);
    block_sums.assign(3 * n_blocks, 0.0), dirty.assign(n_blocks, 0);
    std::vector<double> areas(2 * n_blocks);
    for (std::size_t blk = 0; blk < n_blocks; ++blk) {
      double t_sum = 0, w_sum = 0;
      for (std::size_t p = blk * kSumBlockSize; p < std::min(n, (blk + 1) * kSumBlockSize); ++p) {
        const std::uint32_t t = tp.order[p];
        block_of[t] = static_cast<std::uint32_t>(blk), place[t] = static_cast<std::uint32_t>(p);
        t_sum += tp.area[t], w_sum += tp.area[t] * tp.Phi(t);
      }
      areas[2 * blk] = t_sum, areas[2 * blk + 1] = w_sum;
    }
    const std::array<double, 2> all = AddInBlockOrder<2>(parts, areas);
    total = all[0], weighted = all[1];
  }
  void Touch(const std::vector<std::uint32_t>& points) {
    for (const std::uint32_t t : points) dirty[block_of[t]] = 1;
  }
  void Cover(const std::vector<std::uint32_t>& points) {
    for (const std::uint32_t t : points) covered[t] = 1;
    Touch(points);
  }
  // The row of the chosen set: the dirty blocks' sums again, then the totals.
  void Row(GreedyRow& row) {
    const std::size_t n = tp.size();
    for (std::size_t blk = 0; blk < dirty.size(); ++blk) {
      if (!dirty[blk]) continue;
      double c = 0, cw = 0, h = 0;
      for (std::size_t p = blk * kSumBlockSize; p < std::min(n, (blk + 1) * kSumBlockSize); ++p) {
        const std::uint32_t t = tp.order[p];
        const double area = tp.area[t], phi = tp.Phi(t);
        if (covered[t]) c += area, cw += area * phi;
        if (best.has[t]) h += area * phi * best.coverage[t];
      }
      block_sums[3 * blk] = c, block_sums[3 * blk + 1] = cw, block_sums[3 * blk + 2] = h;
      dirty[blk] = 0;
    }
    const std::array<double, 3> all = AddInBlockOrder<3>(parts, block_sums);
    row.H = all[2];
    row.covered_fraction = total > 0 ? all[0] / total : 0.0;
    row.covered_weighted_fraction = weighted > 0 ? all[1] / weighted : 0.0;
  }

  // The gains of candidates `which`: Σ A φ over the points each covers (`covers`, in the
  // spatial order) that are not covered yet (A alone without relevance boxes, where φ = 1), per
  // block, the blocks that hold one of its points added in block order (with `parts`, every
  // part's).
  std::vector<double> Gains(const std::vector<std::vector<std::uint32_t>>& covers,
                            const std::vector<std::size_t>& which) const {
    // Per candidate: its blocks' count, then their partial gains.
    std::vector<double> local;
    for (const std::size_t c : which) {
      const std::size_t at = local.size();
      local.push_back(0);
      std::uint32_t blk = 0xFFFFFFFFu;
      for (const std::uint32_t t : covers[c]) {
        if (block_of[t] != blk) blk = block_of[t], local.push_back(0.0), local[at] += 1;
        if (!covered[t]) local.back() += tp.area[t] * tp.Phi(t);
      }
    }
    std::vector<double> gains(which.size(), 0.0);
    ForEachPartsDoubles(parts, local, [&](const double* v, std::size_t size) {
      std::size_t i = 0;
      for (double& g : gains) {
        const auto count = static_cast<std::size_t>(v[i++]);
        for (std::size_t k = 0; k < count; ++k) g += v[i++];
      }
      FLASHCOV_CHECK_EQ(i, size);
    });
    return gains;
  }
};

}  // namespace

GreedyResult RunGreedy(const Evaluator& evaluator, const std::vector<SensorSpec>& candidates,
                       double target, int max_sensors,
                       const std::function<void(int, double)>& progress) {
  const World& world = evaluator.world();
  const TaskPoints& tp = world.points;
  const bool occlusion = evaluator.scene().app.occlusion_enabled;
  const std::vector<PlacedSensor> placed = PlaceSensors(candidates, world);
  // Each candidate's covered set, every geometrically covered pair's ray cast once (V, Γ ≤ 1,
  // Ψ ≤ 1 depend on that pair alone).
  std::vector<std::vector<std::uint32_t>> covers = evaluator.CoveredSets(placed, occlusion);
  const std::size_t n = candidates.size();
  GreedyResult result;
  GreedySums sums(tp, evaluator.parts());
  // The gains are taken in the spatial order (GreedySums::Gains).
  ParallelForBlocks(n, [&](std::size_t c) {
    std::sort(covers[c].begin(), covers[c].end(),
              [&](std::uint32_t a, std::uint32_t b) { return sums.place[a] < sums.place[b]; });
  });
  // Lazy greedy: a max-heap of upper bounds (stale gains); ties to the lower index.
  using Entry = std::pair<double, int>;  // gain, −index
  std::priority_queue<Entry> heap;
  std::vector<std::size_t> all(n);
  for (std::size_t c = 0; c < n; ++c) all[c] = c;
  const std::vector<double> first = sums.Gains(covers, all);
  for (std::size_t c = 0; c < n; ++c) heap.push({first[c], -static_cast<int>(c)});
  double fraction = 0;  // the covered weighted fraction of the chosen set
  while (static_cast<int>(result.picks.size()) < max_sensors && !heap.empty()) {
    if (sums.weighted > 0 && fraction >= target) break;
    Entry top = heap.top();
    heap.pop();
    const int c = -top.second;
    const double fresh = sums.Gains(covers, {static_cast<std::size_t>(c)})[0];
    if (!heap.empty() &&
        (fresh < heap.top().first || (fresh == heap.top().first && -heap.top().second < c))) {
      heap.push({fresh, top.second});  // no longer the best: re-queue with its true gain
      continue;
    }
    if (fresh <= 0) break;  // nothing adds coverage
    const auto pick = static_cast<std::size_t>(c);
    sums.Cover(covers[pick]);
    // H: the pick's candidate pairs that could raise a point's best, their rays alone.
    sums.Touch(evaluator.RaiseBest(placed[pick], occlusion, sums.best, result.rays_cast));
    result.picks.push_back(c);
    GreedyRow row;
    sums.Row(row);
    row.count = static_cast<int>(result.picks.size());
    row.added = c;
    fraction = row.covered_weighted_fraction;
    result.rows.push_back(row);
    if (progress) progress(row.count, row.covered_weighted_fraction);
  }
  return result;
}

std::vector<SensorSpec> GridCandidates(const CandidateGrid& grid, const Scene& scene) {
  std::vector<SensorSpec> out;
  auto count = [&](int k) {
    return grid.step[k] > 0 ? static_cast<int>(GridPositionsAlong(grid.box.max[k] - grid.box.min[k],
                                                                  grid.step[k]))
                            : 1;
  };
  for (int iz = 0; iz < count(2); ++iz)
    for (int iy = 0; iy < count(1); ++iy)
      for (int ix = 0; ix < count(0); ++ix)
        for (const Vec3& rot : grid.rotations) {
          SensorSpec s;
          s.model = grid.model;
          s.model_index = scene.ModelIndex(grid.model);
          s.pose.position =
              grid.box.min + Vec3(ix * grid.step[0], iy * grid.step[1], iz * grid.step[2]);
          s.pose.euler = rot;
          out.push_back(s);
        }
  FLASHCOV_CHECK_LE(out.size(), kMaxSensors);  // the parser bounds the grid (ParseOptimize)
  return out;
}

}  // namespace flashcov

// Coverage evaluation (engine/README.md): the geometric measure of every (task point, sensor) pair
// in a tight loop, then visibility rays only where they decide something — for max_i C_i the
// sensors in decreasing C until the first visible one (pairs below the coverage floor need
// none), and every geometrically covered pair (for k and the per-sensor covered sets).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <exception>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "engine/base/buffer.h"
#include "engine/coverage/visibility_cache.h"
#include "engine/world/scene.h"
#include "engine/world/task_points.h"
#include "occlusion/occlusion.h"
#include "sensors/region.h"
#include "sensors/simd.h"

namespace flashcov {

// Evaluate's sums of report.json (H, the areas, the k histogram, the per-sensor sums) are each
// taken over the blocks of this many task points of the spatial order, point by point in that
// order, and the block sums are added in block order: the same bits for any thread count and
// any number of processes (the tests pin this).
inline constexpr std::size_t kSumBlockSize = 1024;

// sensors/README.md, "Reason", in report order.
enum class Reason : std::uint8_t {
  kCovered = 0,
  kOccluded,
  kViewAngle,
  kTooNear,
  kTooFar,
  kOutsideFov,
  kOutsideBeam,
};
inline constexpr int kReasonCount = 7;
// PointResults::reason of an uncovered point where the evaluation did not search reasons
// (EvaluateOptions::reasons false).
inline constexpr std::uint8_t kReasonNotSearched = 0xFE;
const char* ReasonName(Reason r);

// A sensor as the evaluator sees it: its model and its pose in the local (re-centred) frame.
struct PlacedSensor {
  int model = 0;
  Pose pose;  // local frame
};

// Converts the scene's sensors (file coordinates) to the local frame of `world`.
std::vector<PlacedSensor> PlaceSensors(const std::vector<SensorSpec>& sensors, const World& world);

// Evaluate writes reason and covered_by whole; coverage, cell, k, delta and covered_begin
// start as zeros and are written only where their value is not 0 (Buffer: no zero-fill of
// its own).
struct PointResults {
  Buffer<double> coverage;  // max_i C_i (eq. 28, 29)
  // The Voronoi cell (eq. 30) plus one, 0 for none (the sensors number under 65535): zeros
  // where no sensor has C > 0, most of a city, which Evaluate leaves unwritten. Read it
  // through Best(t).
  Buffer<std::uint16_t> cell;
  Buffer<std::uint16_t> k;  // sensors covering the point
  // Δ of the best sensor (eq. 27; 0 for none), all the gradient needs of the frozen measure:
  // an integer, exact in float below 2^24, which any pair with C > 0 meets unless
  // μ < 3e-12 /m (C > 0 needs μ d_s < 746, and d_s ≥ Δ²). Γ and Ψ of the best are recomputed
  // where they are written out (BestMeasure), which keeps 12 bytes per task point out of a
  // city-scale run.
  Buffer<float> delta;
  Buffer<std::uint8_t> reason;  // Reason (or kReasonNotSearched)
  // The sensors covering each point (V = 1, Γ ≤ 1, Ψ ≤ 1), in increasing index, the points'
  // lists one after another in point order: point t's k[t] sensors are
  // covered_by[covered_begin[t] .. covered_begin[t] + k[t]) (covered_begin[t] = 0 where
  // k[t] = 0). Use Covering(t) or CoveredBy(t, i).
  Buffer<std::uint32_t> covered_begin;
  Buffer<std::uint16_t> covered_by;
  // The best sensor of point t (eq. 30), −1 for none.
  int Best(std::size_t t) const { return static_cast<int>(cell[t]) - 1; }
  std::span<const std::uint16_t> Covering(std::size_t t) const {
    if (k[t] == 0) return {};
    return {covered_by.data() + covered_begin[t], k[t]};
  }
  bool CoveredBy(std::size_t t, int sensor) const {
    for (const std::uint16_t i : Covering(t))
      if (i == sensor) return true;
    return false;
  }
};

struct SensorSummary {
  double covered_area = 0;  // area this sensor covers (V = 1, Γ ≤ 1, Ψ ≤ 1)
  double cell_area = 0;     // area of its Voronoi cell
  double cell_H = 0;        // Σ over its cell of A φ C
};

struct Evaluation {
  PointResults points;
  double H = 0, H_normalized = 0, total_area = 0, weighted_area = 0;
  double covered_area = 0, covered_fraction = 0;
  // Σ A φ over the covered points (k ≥ 1), and its share of weighted_area (0 when that is 0):
  // the covered fraction with the relevance boxes' weights (covered_fraction without them).
  double covered_weighted_area = 0, covered_weighted_fraction = 0;
  std::vector<double> k_histogram;  // area with k = 0 … n
  std::array<double, kReasonCount> area_by_reason{};
  // total_area and covered_area split by the points' surface classes (by Surface code; without
  // classes all of it other): report.json's area_by_surface and covered_area_by_surface.
  std::array<double, kSurfaceCount> area_by_surface{}, covered_area_by_surface{};
  std::vector<SensorSummary> sensors;
  std::uint64_t rays_cast = 0;
  std::uint64_t pairs = 0;         // (task point, sensor) pairs: task points × sensors
  std::uint64_t culled_pairs = 0;  // pairs settled by the block bound, never measured
  // The work a ray pass avoids against one ray per pair (engine/README.md): candidate_pairs are the
  // pairs worth a ray (C ≥ coverage_floor, or geometrically covered; the rest, culled pairs
  // included, are settled by the floor without one), requested_pairs those whose visibility
  // the evaluation asked for: every geometrically covered pair and each point's candidates in
  // decreasing C up to its first visible one (early termination skips the rest). With
  // occlusion off none are asked. A request is one ray, two with an emitter baseline, none
  // where its segment is empty; with a visibility cache, a pair the cache or its blocker
  // settles is not asked, and one its blocker's certificate settles is no candidate either.
  std::uint64_t candidate_pairs = 0;
  std::uint64_t requested_pairs = 0;
  // Exact measures made only to find an uncovered point's nearest sensor (engine/README.md reason):
  // pairs culled by the block bound, or skipped by the point bound, that could be the nearest.
  std::uint64_t reason_measures = 0;
};

struct EvaluateOptions {
  bool occlusion = true;             // false: V = 1 (--no-occlusion)
  VisibilityCache* cache = nullptr;  // optional, see VisibilityCache
  // Called with the fraction done (0 … 1), increasing, one call at a time, from whichever
  // thread completes the work (a worker of the parallel loop, or the caller); may be empty.
  std::function<void(double)> progress;
  // When set, Evaluate takes these per-point arrays over (leaving them empty) and writes its
  // results into their memory: a loop of evaluations (the optimizer) then touches no fresh
  // pages. The results are the same.
  PointResults* recycle = nullptr;
  // When set, every segment cast is appended here in cast order (the benchmark's replay).
  std::vector<Segment>* record_segments = nullptr;
  // False: the engine/README.md reason of an uncovered point is not searched (the optimizer's steps
  // between its first and last evaluations, whose reasons nothing reads): it is
  // kReasonNotSearched, area_by_reason holds only the covered area, and reason_measures is 0;
  // every other result (rays included) is the same.
  bool reasons = true;
  // With a cache keeping blockers and `reasons` false: a pair of a moved sensor whose blocker's
  // certificate covers its origin's path since (CachedPair::expiry) is hidden without its
  // measure or re-check, whether or not it is a candidate, and re-checks that pass make
  // certificates. Hidden pairs are never a point's best and never count in k, and the re-check
  // of every candidate with a blocker comes before the search, so each point asks the same rays
  // in the same rounds: every result is the same, rays included; only VisibilityCache::confirmed
  // then counts none of the certified pairs. The cache's state of a certified pair stays
  // unknown where a re-check would store it hidden: the same to a later exact evaluation, not
  // to a stale one (reuse_stale), so callers with stale steps go without (the optimizer does).
  bool certificates = false;
  // When set, the sums of report.json are also written here per block of the spatial order,
  // packed, for AddPackedBlockSums in the process that adds every process's blocks (under
  // mpirun, each holding a part of the world: engine/README.md, "Across processes").
  std::vector<std::uint8_t>* block_sums = nullptr;
};

// Sets `ev`'s sums (H, the areas and their fractions, the k histogram, the areas by reason and
// surface, the per-sensor sums) from the packed block sums of every part of the world, in block
// order (`packed` by part, the parts in block order): the bits Evaluate of the whole world
// gives. `classes`: the world has surface classes.
void AddPackedBlockSums(const std::vector<std::vector<std::uint8_t>>& packed, std::size_t n_sensors,
                        bool classes, Evaluation& ev);

// The per-point best of a set of sensors as greedy selection grows it (Evaluator::RaiseBest):
// max_i C_i over the set's visible candidate pairs (eq. 29), and whether the point has one.
struct BestSoFar {
  std::vector<double> coverage;
  std::vector<char> has;
};

// The processes among which an evaluation is shared (apps/README.md, "mpirun"), as the
// Evaluator needs them: an agreement step and an all-gather.
class Peers {
 public:
  virtual ~Peers() = default;
  // Every process calls it at the same step with its failure (null for none). Returns when
  // none failed; otherwise rethrows `failure` where there is one and throws elsewhere.
  virtual void Agree(std::exception_ptr failure) const = 0;
  // Every process's bytes, in process order, on every process.
  virtual std::vector<std::vector<std::uint8_t>> AllGather(
      const std::vector<std::uint8_t>& mine) const = 0;
};

// Runs `f` on this process, then agrees with `peers` (none: just runs it): a failure on any
// process stops every process at this step.
template <class F>
void RunAgreed(const Peers* peers, const F& f) {
  if (!peers) return f();
  std::exception_ptr failure;
  try {
    f();
  } catch (...) {
    failure = std::current_exception();
  }
  peers->Agree(failure);
}

// An evaluation shared among processes that each hold the whole world (engine/README.md,
// "Across processes"): process `rank` runs the blocks [starts[rank], starts[rank + 1]) of the
// spatial order, and every process receives every other's per-point results, so that each
// holds the whole Evaluation (and Gradient, FrozenH) a single process makes, bit for bit: the
// sums are taken from the whole per-point arrays as one process takes them.
class BlockPartition : public Peers {
 public:
  int rank = 0;
  std::vector<std::size_t> starts;  // one per process, and the block count last
};

class Evaluator {
 public:
  // `rays` may be null when occlusion is off. With `partition`, Evaluate runs this process's
  // blocks only and exchanges the rest (BlockPartition); the results are the same. With
  // `parts`, the world is this process's part (World::part) and the others hold the rest:
  // Evaluate, Gradient and FrozenH give the whole world's sums (each process's block sums
  // gathered and added in block order, as one process adds them), while the per-point results
  // stay the part's.
  Evaluator(const Scene& scene, const World& world, const RayScene* rays,
            const BlockPartition* partition = nullptr, const Peers* parts = nullptr);

  Evaluation Evaluate(const std::vector<PlacedSensor>& sensors,
                      const EvaluateOptions& options) const;

  // Greedy selection's passes (engine/README.md, "Greedy placement"). CoveredSets: per sensor,
  // the task points it covers (V = 1, Γ ≤ 1, Ψ ≤ 1), in increasing index, each geometrically
  // covered pair's ray cast once. RaiseBest: `sensor` joins the set whose per-point best is
  // `best` (sized to the task points): rays only for its candidate pairs whose C exceeds the
  // point's best so far (or where there is none), which is what Evaluate of the grown set
  // would find (its best is the first visible candidate by C). Returns the points whose best
  // changed; adds its rays to `rays`.
  std::vector<std::vector<std::uint32_t>> CoveredSets(const std::vector<PlacedSensor>& sensors,
                                                      bool occlusion) const;
  std::vector<std::uint32_t> RaiseBest(const PlacedSensor& sensor, bool occlusion, BestSoFar& best,
                                       std::uint64_t& rays) const;

  // The geometric pass alone (no rays, no reductions beyond a checksum): for the benchmark.
  double GeometricPassChecksum(const std::vector<PlacedSensor>& sensors) const;

  // eq. 40: ∂H/∂q_i for every sensor, over its cell, with V, cells and Δ of `frozen` held
  // fixed (sensors/README.md, "Gradient with V, cells and Δ frozen"), per metre and per radian.
  std::vector<Vec6> Gradient(const std::vector<PlacedSensor>& sensors,
                             const PointResults& frozen) const;
  // H with V, cells and Δ frozen from `frozen` (the quantity the gradient differentiates).
  double FrozenH(const std::vector<PlacedSensor>& sensors, const PointResults& frozen) const;

  // Per block of the spatial order (BlockPartition's decomposition, engine/README.md "Across
  // processes"): the box of its task points, the box that also holds the ray origins of every
  // sensor step 0 keeps there (every visibility segment Evaluate casts for the block lies in
  // it), and how many sensors it keeps (the block's work, beyond its points).
  struct BlockReach {
    Box points, rays;
    std::uint32_t active = 0;
  };
  std::vector<BlockReach> BlockReaches(const std::vector<PlacedSensor>& sensors) const;
  // The same from the boxes of the blocks' task points (`boxes`, local), before a world holds
  // them (LoadWorldPart's choice).
  static std::vector<BlockReach> BlockReachesOf(const Scene& scene,
                                                const std::vector<PlacedSensor>& sensors,
                                                const std::vector<Box>& boxes);

  // Whether a sensor of the scene whose position lies in `origin` may have a candidate pair (C
  // at the coverage floor or above, or geometrically covered) with a point of `block`, whatever
  // its rotation and model: where it may not, it casts no ray there (engine/README.md, "Across
  // processes": the halo of sensors that move).
  static bool MayReach(const Scene& scene, const Box& origin, const Box& block);

  const World& world() const { return world_; }
  const Scene& scene() const { return scene_; }
  const Peers* parts() const { return parts_; }  // the other parts' holders, when a part

 private:
  const Scene& scene_;
  const World& world_;
  const RayScene* rays_;
  const BlockPartition* partition_;
  const Peers* parts_;

  Evaluation EvaluateHere(const std::vector<PlacedSensor>& sensors,
                          const EvaluateOptions& options) const;
};

// The frame of every sensor (sensors/README.md, "Euler convention"), in sensor order.
std::vector<SensorFrameT<double>> SensorFrames(const std::vector<PlacedSensor>& sensors);

// Γ, Ψ (and the rest) of task point t's best sensor, recomputed; nullopt for none. `frames`
// are SensorFrames(sensors), computed once by the caller.
std::optional<PointMeasure> BestMeasure(const Scene& scene, const World& world,
                                        const std::vector<PlacedSensor>& sensors,
                                        const std::vector<SensorFrameT<double>>& frames,
                                        const PointResults& results, std::size_t t);

// engine/README.md: the visibility segment from `origin` to the task point at `target` (normal n),
// stopped short by max(m L, 32 ε R / max(cos θ, 0.05)). Returns false when the segment is
// empty after the margin (nothing can lie between).
inline bool MakeVisibilitySegment(const Vec3& origin, const Vec3& target, const Vec3& normal,
                                  double segment_margin, double max_abs_coord, Segment& out) {
  // Every operation spelled out, in the order MakeVisibilitySegments' lanes follow (and
  // Eigen's norm and dot took before: the same bits).
  const double dx = target[0] - origin[0], dy = target[1] - origin[1], dz = target[2] - origin[2];
  const double length = std::sqrt((dx * dx + dy * dy) + dz * dz);
  if (!(length > 0)) return false;
  const double ux = dx / length, uy = dy / length, uz = dz / length;
  // sensors/README.md, "Self-occlusion margin": relative term and a float32 term for grazing rays.
  const double cos_theta = std::abs((ux * normal[0] + uy * normal[1]) + uz * normal[2]);
  const double margin =
      std::max(segment_margin * length,
               32.0 * kFloatEpsilon * max_abs_coord / std::max(cos_theta, kGrazingCosFloor));
  const double tfar = length - margin;
  if (!(tfar > 0)) return false;
  out.org[0] = static_cast<float>(origin[0]);
  out.org[1] = static_cast<float>(origin[1]);
  out.org[2] = static_cast<float>(origin[2]);
  out.dir[0] = static_cast<float>(ux);
  out.dir[1] = static_cast<float>(uy);
  out.dir[2] = static_cast<float>(uz);
  out.tfar = static_cast<float>(tfar);
  return true;
}

// The point bound of the evaluator's step 1 (engine/evaluator.cc, SquaredPointBound over the
// half-space terms): with the six half-space terms of Γ (sensors/README.md, gauge form of eq.
// 19-24) as affine functions b_k + w_k·r of the world point r, in b[k], wx[k], wy[k], wz[k] for k <
// kHalfSpaceCount (only those are read), G = max_k ((b_k + wx_k x) + wy_k y) + wz_k z made smaller
// by 1e-9 (1 + |G|), and out[j · stride] = G² (1 + (⌈G⌉ − 1)²) for the point (x[j], y[j], z[j])
// when G > 1, else 0: the square of a lower bound of d_s (eq. 26). Every term in the same IEEE
// operations at every level (no fused multiply-add; ⌈⌉ exact; the max as std::max(G, term), which
// skips a NaN term), so the same bits: two (SSE2) or four (AVX2) points at a time. `level` below
// kBest is for tests; it must not exceed BestSimdLevel().
void SquaredPointBounds(const double* b, const double* wx, const double* wy, const double* wz,
                        const double* x, const double* y, const double* z, std::size_t n,
                        double* out, std::size_t stride, SimdLevel level = SimdLevel::kBest);

// Sorts a point's candidate slots cb[0 .. nc), given in increasing order, by decreasing C
// (g[slot], never NaN), ties to the lower slot (eq. 30): a strict total order, so one result
// whatever the method.
void SortCandidates(const double* g, std::uint16_t* cb, std::uint16_t nc);

// sensors/README.md, "Reason", the rule of the reason search: sensor i at d_s = d is nearer than
// sensor j at d_j (j = S: none yet) by (d_s, index), ties to the lower index. A NaN could not be
// ordered (met first, it would stay the nearest), but d_s is never NaN: ∞ where Ψ or Δ is not
// finite, and Γ is never NaN (MeasurePoints.DistanceIsNeverNaN pins it at every SIMD level).
inline bool NearerThan(double d, std::size_t i, double d_j, std::size_t j, std::size_t S) {
  return j == S || d < d_j || (d == d_j && i < j);
}
// sensors/README.md, "Reason" of an uncovered point whose nearest sensor is j (S: none) with this
// d_s, Γ, Ψ and exit constraint.
Reason ReasonOfNearest(std::size_t j, std::size_t S, double ds_j, double gamma_j, double psi_j,
                       Constraint exit_j);

// Where MeasurePoints writes the measure of point index[j]: at index[j] · stride.
struct PointMeasureArrays {
  double* gamma;       // Γ, eq. 24
  double* psi;         // Ψ, eq. 25
  double* distance;    // d_s, eq. 26
  std::uint8_t* exit;  // the Constraint where the ray from O_c leaves D_E
  std::size_t stride;
};

// MeasurePoint<double, false> (sensors/README.md: Γ, Ψ, Δ, d_s; no coverage) of one sensor at the
// task points centroids[index[j]], normals[index[j]] for j < count. With `view_angle: boresight`
// and AVX2 (picked at run time) four points at a time in SIMD lanes, every operation in the
// order of the scalar code's (Eigen's product Rᵀ v row by row as ((a + b) + c), R_lᵀ D as
// ((a + b) + c) in its first two rows and (a + (b + c)) in its third, as g++ compiles Eigen 3.4
// for x86-64; tests/test_kernels.cc checks it), so the same bits; the scalar code otherwise.
// `level` below kBest is for tests; it must not exceed BestSimdLevel().
void MeasurePoints(const SensorGeometry& g, const SensorFrameT<double>& f, const Vec3* centroids,
                   const Vec3* normals, const std::uint16_t* index, std::size_t count,
                   const PointMeasureArrays& out, SimdLevel level = SimdLevel::kBest);

// MakeVisibilitySegment (engine/README.md visibility segment and margin) from one origin to
// targets[index[j]] (normal normals[index[j]]) for j < count: out[j] and ok[j] (its return value;
// out[j] is unspecified where ok[j] = 0). Returns the number of segments made (ok[j] = 1). Two
// (SSE2) or four (AVX2, picked at run time) segments at a time in SIMD lanes: the same IEEE
// operations in the same order, so the same bits at every level; the lanes share the square root
// and the four divisions of a segment, which bound the one-at-a-time loop. `level` below kBest is
// for tests; it must not exceed BestSimdLevel().
std::size_t MakeVisibilitySegments(const Vec3& origin, const Vec3* targets, const Vec3* normals,
                                   const std::uint16_t* index, std::size_t count,
                                   double segment_margin, double max_abs_coord, Segment* out,
                                   std::uint8_t* ok, SimdLevel level = SimdLevel::kBest);

// The margins of a blocker's re-check (RayScene::SegmentCrossesWellInside) for the visibility
// segment from `origin` to `target` (engine/README.md, as MakeVisibilitySegment makes it with
// `segment_margin` and R = `max_abs_coord`): the segment stops short of the target by at most
// end_gap = m L + 32 ε R / 0.05; the float segment Embree gets lies within 2 ε (max(R, |o|) + L)
// of the double one; and Embree's watertight test (robust mode, flashcov's only one) errs by a
// few ulps of the coordinates, taken as 64 ε max(R, |o| + L, 1). The operations are
// BlockerMarginsOf's (occlusion/occlusion.h), which the evaluator's re-checks make in SIMD
// lanes from a run's origin (RayScene::SegmentsCrossWellInside(BlockerRun)).
struct BlockerMargins {
  double end_gap, margin;
};
inline BlockerMargins BlockerRecheckMargins(const Vec3& origin, const Vec3& target,
                                            double segment_margin, double max_abs_coord) {
  const double dx = target[0] - origin[0], dy = target[1] - origin[1], dz = target[2] - origin[2];
  const double length = std::sqrt((dx * dx + dy * dy) + dz * dz);
  const double o = std::max({std::abs(origin[0]), std::abs(origin[1]), std::abs(origin[2])});
  BlockerMargins m;
  BlockerMarginsOf(length, o, segment_margin, BlockerGapConstant(max_abs_coord), max_abs_coord,
                   m.end_gap, m.margin);
  return m;
}

}  // namespace flashcov

#include "engine/coverage/evaluator.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <numeric>

#include "engine/base/cancel.h"
#include "engine/base/parallel.h"
#include "engine/coverage/evaluator_block.h"
#include "engine/coverage/kernels.h"
#include "sensors/error.h"

namespace flashcov {

using namespace evaluator_internal;  // the per-block state (engine/evaluator_block.h)

namespace {

Reason ReasonFromConstraint(Constraint c) {
  switch (c) {
    case Constraint::kNear:
      return Reason::kTooNear;
    case Constraint::kFar:
      return Reason::kTooFar;
    case Constraint::kCone:
      return Reason::kOutsideBeam;
    default:
      return Reason::kOutsideFov;
  }
}

// Which bound terms a bound uses: the half-space terms alone (cheaper), or with the cone's.
enum class Terms { kHalfSpaces, kAll };
inline int TermCount(const SensorRuntime& s, Terms terms) {
  return terms == Terms::kAll ? s.term_count : kHalfSpaceCount;
}

// A lower bound of Γ (sensors/README.md) over the box [lo, hi]: the largest of the bound terms,
// each at its minimum over the box (a corner: the terms are affine), made safely smaller still.
inline double GammaLowerBound(const SensorRuntime& s, const Vec3& lo, const Vec3& hi, Terms terms) {
  double g = -kInf;
  for (int k = 0, n = TermCount(s, terms); k < n; ++k) {
    const Vec3& w = s.term_w[k];
    double m = s.term_b[k];
    // With lo ≤ hi, w lo ≤ w hi when w ≥ 0 and w lo ≥ w hi when w ≤ 0 (rounding is
    // monotone): the minimum is the lower corner's product, taken without a branch (equal
    // products may differ in the sign of a zero, which the sum and the final max lose).
    for (int d = 0; d < 3; ++d) m += std::min(w[d] * lo[d], w[d] * hi[d]);
    g = std::max(g, m);
  }
  // Rounding: the bound is computed differently from Γ itself; keep it safely below.
  return g - kBoundSlack * (1.0 + std::abs(g));
}

// A lower bound of d_s over every point of the box [lo, hi] (see step 0 of GeometricBlock).
// d_s (eq. 26) grows with Γ and Ψ ≥ 0, and Δ ≥ ⌈Γ⌉ − 1 (eq. 27), so with G ≤ Γ:
// d_s ≥ sqrt(G² + Δ² G²) ≥ G sqrt(1 + (⌈G⌉ − 1)²).
inline double DistanceLowerBound(const SensorRuntime& s, const Vec3& lo, const Vec3& hi,
                                 Terms terms) {
  const double g = GammaLowerBound(s, lo, hi, terms);
  if (!(g > 1.0)) return 0.0;  // possibly inside D_E: no bound
  const double delta = std::ceil(g) - 1.0;
  return g * std::sqrt(1.0 + delta * delta);
}

// The largest bound term at the point c: max_k ((b_k + w_k0 c0) + w_k1 c1) + w_k2 c2, every
// term in the same IEEE operations as GammaLowerBound's (no fused multiply-add), so the same
// bits whatever the lanes (max is exact, and the terms are finite: no NaN to order).
inline double MaxTermAtPoint(const SensorRuntime& s, const Vec3& c, Terms terms) {
#ifdef FLASHCOV_X86_SIMD
  const int lanes = terms == Terms::kAll && s.term_count > kHalfSpaceCount
                        ? SensorRuntime::kLanes
                        : SensorRuntime::kHalfSpaceLanes;
  const __m128d cx = _mm_set1_pd(c[0]), cy = _mm_set1_pd(c[1]), cz = _mm_set1_pd(c[2]);
  const auto term = [&](int k) {
    const __m128d bx =
        _mm_add_pd(_mm_loadu_pd(&s.lane_b[k]), _mm_mul_pd(_mm_loadu_pd(&s.lane_wx[k]), cx));
    const __m128d by = _mm_add_pd(bx, _mm_mul_pd(_mm_loadu_pd(&s.lane_wy[k]), cy));
    return _mm_add_pd(by, _mm_mul_pd(_mm_loadu_pd(&s.lane_wz[k]), cz));
  };
  // Two terms an instruction, their maxima taken as a tree rather than a chain.
  __m128d g = _mm_max_pd(_mm_max_pd(term(0), term(2)), _mm_max_pd(term(4), term(6)));
  if (lanes == SensorRuntime::kLanes)
    g = _mm_max_pd(g, _mm_max_pd(_mm_max_pd(term(8), term(10)), _mm_max_pd(term(12), term(14))));
  return std::max(_mm_cvtsd_f64(g), _mm_cvtsd_f64(_mm_unpackhi_pd(g, g)));
#else
  double g = -kInf;
  for (int k = 0, n = TermCount(s, terms); k < n; ++k) {
    const Vec3& w = s.term_w[k];
    g = std::max(g, s.term_b[k] + w[0] * c[0] + w[1] * c[1] + w[2] * c[2]);
  }
  return g;
#endif
}

// The square of DistanceLowerBound(s, c, c), the bound at the single point c (0 when it may
// lie in D_E). Compared in squares, without a square root: the bound's slack dwarfs the
// rounding of the squares.
inline double SquaredPointBound(const SensorRuntime& s, const Vec3& c, Terms terms) {
  // GammaLowerBound(s, c, c) without the corner selection (the same operations).
  return SquaredBoundFromMaxTerm(MaxTermAtPoint(s, c, terms));
}

// The culling rule of Evaluate's step 0: with d_s ≥ `bound` everywhere in a box, the sensor's
// C lies below the coverage floor there (and no point is inside D_E: the bound is 0 otherwise).
bool CulledByBound(const SensorRuntime& s, double bound, double floor) {
  return floor > 0 && bound > 0 && GeometricCoverage<double>(bound, s.geometry->decay) < floor;
}

std::vector<SensorRuntime> MakeRuntime(const Scene& scene,
                                       const std::vector<PlacedSensor>& sensors) {
  std::vector<SensorRuntime> rt;
  rt.reserve(sensors.size());
  for (const PlacedSensor& s : sensors) {
    SensorRuntime r;
    r.geometry = &scene.geometry[s.model];
    r.frame = MakeSensorFrame<double>(s.pose);
    const Vec3& b = scene.models[s.model].emitter_baseline;
    r.emitter_origin = r.frame.position + r.frame.world_from_sensor * b;
    r.has_baseline = b.squaredNorm() > 0;
    const double floor = scene.app.coverage_floor;
    r.floor_distance = floor > 0 ? (1.0 - std::log(floor)) / r.geometry->decay : kInf;
    r.floor_distance2 = r.floor_distance * r.floor_distance;
    const SensingRegion& reg = r.geometry->region;
    // A gauge term a·(p − O_c) / slack of a sensor-frame point p = Rᵀ(r − r_s), in the world
    // point r: (R a / slack)·r − (R a / slack)·r_s − a·O_c / slack.
    r.term_count = 0;
    const auto add_term = [&](const Vec3& a, double inv_slack) {
      Vec3& w = r.term_w[r.term_count];
      w = r.frame.world_from_sensor * a * inv_slack;
      r.term_b[r.term_count++] = -w.dot(r.frame.position) - a.dot(reg.center) * inv_slack;
    };
    for (int k = 0; k < kHalfSpaceCount; ++k) add_term(reg.normal[k], reg.inv_slack[k]);
    if (reg.has_cone) {
      // The cone (x/A)² + (y/E)² ≤ z² (emitter frame, apex at the emitter) lies within every
      // half-space (x/A) cos φ + (y/E) sin φ − z ≤ 0 (Cauchy-Schwarz); its normal n in the
      // sensor frame is R_l n, its slack at O_c is −n·o_l > 0 (O_c strictly inside the cone).
      const double ia = std::sqrt(reg.cone_inv_tan2_az), ie = std::sqrt(reg.cone_inv_tan2_el);
      for (int k = 0; k < kConeSupportPlanes; ++k) {
        const double phi = 2.0 * kPi * k / kConeSupportPlanes;
        const Vec3 n(std::cos(phi) * ia, std::sin(phi) * ie, -1.0);
        const double slack = -n.dot(reg.center_emitter);
        FLASHCOV_CHECK(slack > 0);
        add_term(reg.emitter_from_sensor.transpose() * n, 1.0 / slack);
      }
    }
    r.lane_b.fill(-kInf);
    r.lane_wx.fill(0.0), r.lane_wy.fill(0.0), r.lane_wz.fill(0.0);
    for (int k = 0; k < r.term_count; ++k) {
      const int lane =
          k < kHalfSpaceCount ? k : k - kHalfSpaceCount + SensorRuntime::kHalfSpaceLanes;
      r.lane_b[lane] = r.term_b[k];
      r.lane_wx[lane] = r.term_w[k][0];
      r.lane_wy[lane] = r.term_w[k][1];
      r.lane_wz[lane] = r.term_w[k][2];
    }
    rt.push_back(r);
  }
  return rt;
}

// Partial sums of H and the areas over a block of the spatial order.
struct PointOrderSums {
  double H = 0, total = 0, weighted = 0, covered = 0, k0 = 0;  // k0: area with k = 0
  double covered_weighted = 0;                                 // Σ A φ over covered points
  std::array<double, kReasonCount> reasons{};
  // By surface class (only when the world has classes): the area, and the covered area.
  std::array<double, kSurfaceCount> surface{}, surface_covered{};
  // The sums of the histogram for k ≥ 1 and of the sensors that the block's points added to
  // (SumSlots), as (slot, sum), in the order of their first term; the others are +0.
  std::vector<std::pair<std::uint32_t, double>> slots;
};

// The slots of PointOrderSums::slots: 3 per sensor (covered area, cell area, cell H), then
// the histogram's k ≥ 1 at 3 n + k − 1. A thread's block sums them densely, marking the slots
// it touches, and hands back those alone: a block of a city-scale run touches a few sensors.
struct SumSlots {
  std::vector<double> sum;
  std::vector<std::uint8_t> touched;
  std::vector<std::uint32_t> order;
  void Add(std::uint32_t slot, double x) {
    if (!touched[slot]) touched[slot] = 1, order.push_back(slot);
    sum[slot] += x;
  }
};

// The covering sensors of every point as CSR in task point order, over blocks of point
// indices. On entry, a point t with k > 0 has its sensors at staged[covered_begin[t] ...) (k
// of them, increasing), and block b of point indices starts at covered_by[block_start[b]].
void LayOutCoveredSets(const TaskPoints& tp, const std::vector<std::uint16_t>& staged,
                       const std::vector<std::uint32_t>& block_start, PointResults& pr) {
  ParallelForBlocks(BlockCount(tp.size(), kSumBlockSize), [&](std::size_t blk) {
    const std::size_t t0 = blk * kSumBlockSize, t1 = std::min(tp.size(), t0 + kSumBlockSize);
    std::uint32_t offset = block_start[blk];
    for (std::size_t t = t0; t < t1; ++t) {
      if (pr.reason[t] != static_cast<std::uint8_t>(Reason::kCovered) || pr.k[t] == 0) continue;
      const std::uint32_t k = pr.k[t];
      std::copy_n(&staged[pr.covered_begin[t]], k, &pr.covered_by[offset]);
      pr.covered_begin[t] = offset;
      offset += k;
    }
  });
}

// The sums of report.json from the per-point results, per block of the spatial order (the
// evaluation's blocks), point by point in that order: each block's sums depend on its points
// alone, so that they are the same bits in any process that holds the block (engine/README.md,
// "Across processes"), and AddBlockSums adds them in block order.
std::vector<PointOrderSums> BlockOrderSums(const World& world, std::size_t n_sensors,
                                           const PointResults& pr) {
  const TaskPoints& tp = world.points;
  std::vector<PointOrderSums> sums(BlockCount(tp.size(), kSumBlockSize));
  const std::size_t n_slots = 4 * n_sensors;
  const auto hist_slot = [&](std::uint32_t k) {
    return static_cast<std::uint32_t>(3 * n_sensors + k - 1);
  };
  const bool classes = !world.surface.empty();
  tbb::enumerable_thread_specific<SumSlots> slots_tls([&] {
    return SumSlots{std::vector<double>(n_slots, 0.0), std::vector<std::uint8_t>(n_slots, 0), {}};
  });
  ParallelForBlocks(sums.size(), [&](std::size_t blk) {
    PointOrderSums& bs = sums[blk];
    SumSlots& slots = slots_tls.local();
    // The sums every point adds to live in locals (registers: no chain of stores and reloads
    // through memory the arrays' doubles might alias), each fed the same terms in the same
    // order. A point adds its area to the sum of its reason and +0 to the six others, which
    // leaves them as they are (they start at +0 and only grow: no −0 to turn into +0), so
    // that the reason needs no indexed store.
    double H = 0, total = 0, weighted = 0, covered = 0, k0 = 0, covered_weighted = 0;
    std::array<double, kReasonCount> reasons{};
    const std::size_t p0 = blk * kSumBlockSize, p1 = std::min(tp.size(), p0 + kSumBlockSize);
    for (std::size_t p = p0; p < p1; ++p) {
      const std::uint32_t t = tp.order[p];
      const double area = tp.area[t], phi = tp.Phi(t);
      // Only covered points have k > 0 (no uncovered reason is kCovered): the k of the rest
      // is not read.
      const std::uint8_t reason = pr.reason[t];
      const std::uint32_t k = reason == static_cast<std::uint8_t>(Reason::kCovered) ? pr.k[t] : 0u;
      if (k > 0) {
        const std::uint16_t* from = &pr.covered_by[pr.covered_begin[t]];
        for (std::uint32_t c = 0; c < k; ++c) slots.Add(3u * from[c], area);
        covered += area;
        covered_weighted += area * phi;
        slots.Add(hist_slot(k), area);
      } else {
        k0 += area;
      }
      if (classes) {
        const int s = static_cast<int>(world.SurfaceOfPoint(t));
        bs.surface[s] += area;
        if (k > 0) bs.surface_covered[s] += area;
      }
      // A point without a best sensor has C = 0, and its A φ C = +0 (A, φ finite and ≥ 0)
      // would leave every sum as it is: its coverage is not read.
      const std::int32_t best = pr.Best(t);
      if (best >= 0) {
        const double cov = pr.coverage[t];
        slots.Add(3u * static_cast<std::uint32_t>(best) + 1, area);
        slots.Add(3u * static_cast<std::uint32_t>(best) + 2, area * phi * cov);
        H += area * phi * cov;  // eq. 29/31
      }
      total += area;
      weighted += area * phi;
      for (int r = 0; r < kReasonCount; ++r) reasons[r] += r == reason ? area : 0.0;
    }
    bs.H = H, bs.total = total, bs.weighted = weighted, bs.covered = covered, bs.k0 = k0;
    bs.covered_weighted = covered_weighted;
    bs.reasons = reasons;
    bs.slots.clear();
    for (const std::uint32_t slot : slots.order) {
      bs.slots.push_back({slot, slots.sum[slot]});
      slots.sum[slot] = 0, slots.touched[slot] = 0;
    }
    slots.order.clear();
  });
  return sums;
}

// The block sums added in block order into `ev` (its sums start at zero); `classes`: the world
// has surface classes (without, the surface sums are the totals, all of them other).
void AddBlockSums(const std::vector<PointOrderSums>& sums, std::size_t n_sensors, bool classes,
                  Evaluation& ev) {
  ev.k_histogram.assign(n_sensors + 1, 0.0);
  ev.sensors.assign(n_sensors, SensorSummary{});
  for (const PointOrderSums& bs : sums) {
    ev.H += bs.H;
    ev.total_area += bs.total;
    ev.weighted_area += bs.weighted;
    ev.covered_area += bs.covered;
    ev.covered_weighted_area += bs.covered_weighted;
    for (int r = 0; r < kReasonCount; ++r) ev.area_by_reason[r] += bs.reasons[r];
    for (int s = 0; s < kSurfaceCount; ++s)
      ev.area_by_surface[s] += bs.surface[s],
          ev.covered_area_by_surface[s] += bs.surface_covered[s];
    ev.k_histogram[0] += bs.k0;
    // A slot the block did not touch would add +0: the sum stays as it is.
    for (const auto& [slot, sum] : bs.slots) {
      if (slot >= 3 * n_sensors) {
        ev.k_histogram[slot - 3 * n_sensors + 1] += sum;
        continue;
      }
      SensorSummary& ss = ev.sensors[slot / 3];
      (slot % 3 == 0 ? ss.covered_area : slot % 3 == 1 ? ss.cell_area : ss.cell_H) += sum;
    }
  }
  if (!classes) {
    ev.area_by_surface[static_cast<int>(Surface::kOther)] = ev.total_area;
    ev.covered_area_by_surface[static_cast<int>(Surface::kOther)] = ev.covered_area;
  }
}

// The fractions of the sums.
void SetFractions(Evaluation& ev) {
  ev.H_normalized = ev.weighted_area > 0 ? ev.H / ev.weighted_area : 0.0;
  ev.covered_fraction = ev.total_area > 0 ? ev.covered_area / ev.total_area : 0.0;
  ev.covered_weighted_fraction =
      ev.weighted_area > 0 ? ev.covered_weighted_area / ev.weighted_area : 0.0;
}

// EvaluateOptions::block_sums: per block its doubles, then its slot count and slots.
template <class T>
void Put(std::vector<std::uint8_t>& out, T v);
template <class T>
T Take(const std::vector<std::uint8_t>& in, std::size_t& at);

void PackBlockSums(const std::vector<PointOrderSums>& sums, std::vector<std::uint8_t>& out) {
  out.clear();
  Put(out, static_cast<std::uint64_t>(sums.size()));
  for (const PointOrderSums& bs : sums) {
    for (const double x : {bs.H, bs.total, bs.weighted, bs.covered, bs.k0, bs.covered_weighted})
      Put(out, x);
    for (const double x : bs.reasons) Put(out, x);
    for (const double x : bs.surface) Put(out, x);
    for (const double x : bs.surface_covered) Put(out, x);
    Put(out, static_cast<std::uint32_t>(bs.slots.size()));
    for (const auto& [slot, sum] : bs.slots) Put(out, slot), Put(out, sum);
  }
}

void UnpackBlockSums(const std::vector<std::uint8_t>& in, std::vector<PointOrderSums>& sums) {
  std::size_t at = 0;
  const auto n = Take<std::uint64_t>(in, at);
  for (std::uint64_t b = 0; b < n; ++b) {
    PointOrderSums& bs = sums.emplace_back();
    for (double* x : {&bs.H, &bs.total, &bs.weighted, &bs.covered, &bs.k0, &bs.covered_weighted})
      *x = Take<double>(in, at);
    for (double& x : bs.reasons) x = Take<double>(in, at);
    for (double& x : bs.surface) x = Take<double>(in, at);
    for (double& x : bs.surface_covered) x = Take<double>(in, at);
    const auto n_slots = Take<std::uint32_t>(in, at);
    for (std::uint32_t k = 0; k < n_slots; ++k) {
      const auto slot = Take<std::uint32_t>(in, at);
      bs.slots.push_back({slot, Take<double>(in, at)});
    }
  }
  FLASHCOV_CHECK_EQ(at, in.size());
}

// The bounding box of sub-block `sub` (kSubBlock points) of the block.
struct SubBlockBox {
  Vec3 lo, hi;
};
SubBlockBox SubBlockBounds(const BlockView& bv, std::size_t sub, const Scratch& sc) {
  SubBlockBox box{Vec3::Constant(kInf), Vec3::Constant(-kInf)};
  const std::size_t q1 = std::min(bv.nb, (sub + 1) * kSubBlock);
  for (std::size_t q = sub * kSubBlock; q < q1; ++q) {
    box.lo = box.lo.cwiseMin(sc.centroid[q]);
    box.hi = box.hi.cwiseMax(sc.centroid[q]);
  }
  return box;
}
// Culled sensor i's bound over the sub-block: its block bound lb, or the tighter one.
double SubBlockBound(const BlockView& bv, const SubBlockBox& box, double lb, std::size_t i) {
  return std::max(lb, DistanceLowerBound(bv.rt[i], box.lo, box.hi, Terms::kHalfSpaces));
}

// The culled sensors of the block by their bound over sub-block `sub` (sc.sub_culled, sorted
// by bound, then index): much tighter than the block's, so that few culled sensors need their
// exact measure in UncoveredReason.
void PrepareSubBlock(const BlockView& bv, std::size_t sub, Scratch& sc) {
  sc.sub_block = sub;
  const SubBlockBox box = SubBlockBounds(bv, sub, sc);
  sc.sub_culled.clear();
  for (const auto& [lb, i] : sc.culled) sc.sub_culled.push_back({SubBlockBound(bv, box, lb, i), i});
  std::sort(sc.sub_culled.begin(), sc.sub_culled.end());
}

// sensors/README.md, "Reason" of point p of the block when no sensor covers it: the nearest sensor
// by d_s (visibility ignored, ties to the lower index) decides. Active sensors were measured in
// step 1; those settled by their point bound there, and the culled ones, are measured only
// while their bound could still beat the nearest.
Reason UncoveredReason(const BlockView& bv, std::size_t p, Scratch& sc, std::uint64_t& measures) {
  const std::size_t S = bv.rt.size(), A = sc.active.size();
  double ds_j = kInf, gamma_j = 0, psi_j = 0;
  std::size_t j = S;
  Constraint exit_j = Constraint::kNone;
  bool bounded = false;
  for (std::size_t a = 0; a < A; ++a) {
    const std::size_t q = p * A + a, i = sc.active[a];
    if (sc.exit[q] == kExitBounded) {
      bounded = true;
      continue;
    }
    if (NearerThan(sc.ds[q], i, ds_j, j, S)) {
      j = i, ds_j = sc.ds[q], gamma_j = sc.gamma[q], psi_j = sc.psi[q];
      exit_j = static_cast<Constraint>(sc.exit[q]);
    }
  }
  const Vec3& c = sc.centroid[p];
  const Vec3& n = sc.normal[p];
  // (d_s, index) decides, so the order in which contenders are measured does not matter.
  const auto contend = [&](std::uint16_t i) {
    ++measures;
    const PointMeasure m = MeasurePoint<double, false>(*bv.rt[i].geometry, bv.rt[i].frame, c, n);
    if (NearerThan(m.distance, i, ds_j, j, S))
      j = i, ds_j = m.distance, gamma_j = m.gamma, psi_j = m.psi, exit_j = m.exit;
  };
  if (bounded)
    for (std::size_t a = 0; a < A; ++a) {
      const std::size_t q = p * A + a;
      if (sc.exit[q] == kExitBounded && !(j != S && sc.ds[q] > ds_j * ds_j)) contend(sc.active[a]);
    }
  // culled is sorted by its block bound: when even the least beats no contender, none of
  // the culled sensors can be the nearest (their sub-block bounds are larger still), and the
  // sub-block bounds are not needed.
  if (!sc.culled.empty() && !(j != S && sc.culled.front().first > ds_j)) {
    const std::size_t sub = p / kSubBlock;
    if (sub != sc.sub_block) PrepareSubBlock(bv, sub, sc);
    for (const auto& [lb, i] : sc.sub_culled) {
      if (j != S && lb > ds_j) break;  // sorted by bound: no later one can be nearer
      // The same bound at the point itself (a box of one point) skips most measures. The
      // half-space terms alone (half the lanes) mostly suffice; the bound grows with the terms
      // it takes, so trying them first decides the same.
      if (j != S && (SquaredPointBound(bv.rt[i], c, Terms::kHalfSpaces) > ds_j * ds_j ||
                     SquaredPointBound(bv.rt[i], c, Terms::kAll) > ds_j * ds_j))
        continue;
      contend(i);
    }
  }
  return ReasonOfNearest(j, S, ds_j, gamma_j, psi_j, exit_j);
}

// UncoveredReason of every point of sub-block `sub` in a block without active sensors (most
// of a city's roofs), into sc.reason: the same search, made one contender at a time over the
// sub-block's points instead of one point at a time, so that the bounds and measures go in
// SIMD lanes. Each point meets the contenders in the same order (sub_culled's) and leaves the
// search where UncoveredReason breaks; the bounds and measures are the same bits (engine/README.md:
// the nearest sensor by (d_s, index) decides, visibility ignored).
void ReasonsWithoutActive(const BlockView& bv, std::size_t sub, Scratch& sc,
                          std::uint64_t& measures) {
  const std::size_t S = bv.rt.size();
  const std::size_t p0 = sub * kSubBlock, n = std::min(bv.nb, p0 + kSubBlock) - p0;
  // sub_culled, but only as far as any point's search can reach. A sensor's sub-block bound is
  // at least its block bound, by which culled is sorted: the first contender (least sub-block
  // bound, then index) is among the sensors up to the first whose block bound exceeds the
  // least sub-block bound so far, and no point's search passes a sensor whose bound exceeds
  // the largest d_s of the first contender (a point's nearest d_s only decreases, and its
  // search ends at the first bound above it). The rest are never computed.
  const SubBlockBox box = SubBlockBounds(bv, sub, sc);
  sc.sub_block = ~std::size_t{0};  // sub_culled is cut short: not UncoveredReason's
  sc.sub_culled.clear();
  std::size_t next_culled = 0;
  // The culled sensors whose block bound is at most `limit` (tightened to the least sub-block
  // bound so far if `least`), in culled's order, into sub_culled, sorted after.
  const auto take_culled_up_to = [&](double limit, bool least) {
    for (; next_culled < sc.culled.size() && !(sc.culled[next_culled].first > limit);
         ++next_culled) {
      const auto& [lb, i] = sc.culled[next_culled];
      sc.sub_culled.push_back({SubBlockBound(bv, box, lb, i), i});
      if (least) limit = std::min(limit, sc.sub_culled.back().first);
    }
    std::sort(sc.sub_culled.begin(), sc.sub_culled.end());
  };
  take_culled_up_to(kInf, true);
  // Every point's first contender is the sub-block's first sensor by bound.
  std::size_t n_open = n;
  for (std::size_t k = 0; k < n; ++k) sc.open[k] = static_cast<std::uint16_t>(p0 + k);
  const auto measure = [&](const SensorRuntime& s, const std::uint16_t* points, std::size_t count,
                           bool first) {
    measures += count;
    MeasurePoints(*s.geometry, s.frame, sc.centroid.data(), sc.normal.data(), points, count,
                  first ? PointMeasureArrays{sc.near_gamma.data(), sc.near_psi.data(),
                                             sc.near_ds.data(), sc.near_exit.data(), 1}
                        : PointMeasureArrays{sc.try_gamma.data(), sc.try_psi.data(),
                                             sc.try_ds.data(), sc.try_exit.data(), 1});
  };
  const std::uint16_t first = sc.sub_culled.front().second;
  measure(bv.rt[first], sc.open.data(), n, true);
  std::fill_n(&sc.near_sensor[p0], n, first);
  double reach = 0;  // the largest d_s of the first contender (∞ past a NaN)
  for (std::size_t p = p0; p < p0 + n; ++p)
    reach = std::isnan(sc.near_ds[p]) ? kInf : std::max(reach, sc.near_ds[p]);
  take_culled_up_to(reach, false);  // the first contender stays first: its bound is the least
  for (std::size_t next = 1; next < sc.sub_culled.size() && n_open > 0; ++next) {
    const auto& [lb, i] = sc.sub_culled[next];
    const SensorRuntime& s = bv.rt[i];
    // Sorted by bound: a point whose nearest beats this one's bound is done.
    std::size_t still = 0;
    for (std::size_t k = 0; k < n_open; ++k)
      if (!(lb > sc.near_ds[sc.open[k]])) sc.open[still++] = sc.open[k];
    n_open = still;
    if (n_open == 0) break;
    // The half-space bound at each point, in lanes over the sub-block when many are open
    // (SquaredPointBounds gives SquaredPointBound's bits), then the cone's where it is not
    // enough; the rest are measured.
    const bool lanes = 4 * n_open >= n;
    if (lanes)
      SquaredPointBounds(s.lane_b.data(), s.lane_wx.data(), s.lane_wy.data(), s.lane_wz.data(),
                         &sc.px[p0], &sc.py[p0], &sc.pz[p0], n, sc.sub_bound2.data(), 1);
    std::size_t n_try = 0;
    for (std::size_t k = 0; k < n_open; ++k) {
      const std::size_t p = sc.open[k];
      const double d2 = sc.near_ds[p] * sc.near_ds[p];
      const double half =
          lanes ? sc.sub_bound2[p - p0] : SquaredPointBound(s, sc.centroid[p], Terms::kHalfSpaces);
      if (half > d2 || SquaredPointBound(s, sc.centroid[p], Terms::kAll) > d2) continue;
      sc.measured[n_try++] = static_cast<std::uint16_t>(p);
    }
    measure(s, sc.measured.data(), n_try, false);
    for (std::size_t k = 0; k < n_try; ++k) {
      const std::size_t p = sc.measured[k];
      if (NearerThan(sc.try_ds[p], i, sc.near_ds[p], sc.near_sensor[p], S)) {
        sc.near_sensor[p] = i, sc.near_ds[p] = sc.try_ds[p];
        sc.near_gamma[p] = sc.try_gamma[p], sc.near_psi[p] = sc.try_psi[p];
        sc.near_exit[p] = sc.try_exit[p];
      }
    }
  }
  for (std::size_t p = p0; p < p0 + n; ++p)
    sc.reason[p] = static_cast<std::uint8_t>(
        ReasonOfNearest(sc.near_sensor[p], S, sc.near_ds[p], sc.near_gamma[p], sc.near_psi[p],
                        static_cast<Constraint>(sc.near_exit[p])));
}

// Step 0 of GeometricBlock: the block's points gathered into `sc`, and its sensors split into
// active and culled.
void CullSensors(const BlockView& bv, double floor, Scratch& sc) {
  const std::size_t nb = bv.nb, S = bv.rt.size();
  const std::vector<SensorRuntime>& rt = bv.rt;
  // 0. Spatial culling of sensors for the block (exact): over the block's bounding box, each
  //    half-space term of Γ is linear in the point, so its minimum at a box corner bounds Γ
  //    from below, and with it d_s ≥ G sqrt(1 + (⌈G⌉ − 1)²) (sensors/README.md, Δ ≥ ⌈Γ⌉ − 1). A
  //    sensor whose bound puts every point outside D_E and below the coverage floor needs neither
  //    the measure nor a ray; it can only matter for the reason of an uncovered point,
  //    which UncoveredReason (ReasonsWithoutActive in a block without active sensors)
  //    settles exactly.
  Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
  for (std::size_t p = 0; p < nb; ++p) {
    const std::size_t t = bv.order[p];
    if (p + kResultPrefetch < nb) {  // the lines of a point ahead (the order jumps between runs)
      const std::size_t ahead = bv.order[p + kResultPrefetch];
      for (const Buffer<double>* v :
           {&bv.tp.cx, &bv.tp.cy, &bv.tp.cz, &bv.tp.nx, &bv.tp.ny, &bv.tp.nz})
        __builtin_prefetch(v->data() + ahead);
    }
    sc.centroid[p] = Vec3(bv.tp.cx[t], bv.tp.cy[t], bv.tp.cz[t]);
    sc.px[p] = bv.tp.cx[t], sc.py[p] = bv.tp.cy[t], sc.pz[p] = bv.tp.cz[t];
    sc.normal[p] = Vec3(bv.tp.nx[t], bv.tp.ny[t], bv.tp.nz[t]);
    lo = lo.cwiseMin(sc.centroid[p]);
    hi = hi.cwiseMax(sc.centroid[p]);
  }
  sc.active.clear();
  sc.culled.clear();
  sc.sub_block = ~std::size_t{0};
  for (std::size_t i = 0; i < S; ++i) {
    const double lb = DistanceLowerBound(rt[i], lo, hi, Terms::kAll);
    if (CulledByBound(rt[i], lb, floor))
      sc.culled.push_back({lb, static_cast<std::uint16_t>(i)});
    else
      sc.active.push_back(static_cast<std::uint16_t>(i));
  }
  std::sort(sc.culled.begin(), sc.culled.end());  // by bound, then index
  sc.ResizePairs(nb, sc.active.size());
}

// Step 1 of GeometricBlock: the measure of every active pair (or its bound, or its certificate).
void MeasureActive(const BlockView& bv, Scratch& sc, BlockCertificates* cert) {
  const std::size_t nb = bv.nb, A = sc.active.size();
  const std::vector<SensorRuntime>& rt = bv.rt;
  // 1. Geometric pass: Γ, Ψ, Δ, d_s and exp(−μ d_s) for every remaining pair (sensors/README.md),
  // one
  //    sensor at a time over the block's points, in SIMD lanes. First the bound of step 0 at
  //    each point itself (half-space terms: cheaper, and rarely beaten by the cone's here),
  //    into ds: most far pairs are settled by it without their measure. Such a pair is no
  //    candidate and outside D_E; its squared bound stays in ds for UncoveredReason, which
  //    measures it only if it could be the nearest. The others get their measure, but for
  //    those hidden by their blocker's certificate (no candidate, never covering).
  for (std::size_t a = 0; a < A; ++a) {
    const std::size_t i = sc.active[a];
    const SensorRuntime& s = rt[i];
    SquaredPointBounds(s.lane_b.data(), s.lane_wx.data(), s.lane_wy.data(), s.lane_wz.data(),
                       sc.px.data(), sc.py.data(), sc.pz.data(), nb, sc.ds.data() + a, A);
    std::size_t n_measured = 0;
    const bool certifiable = cert && cert->usable[i];
    const double receiver_path = certifiable ? cert->receiver_path[i] : 0;
    const double emitter_path = certifiable ? cert->emitter_path[i] : 0;
    for (std::size_t p = 0; p < nb; ++p) {
      const std::size_t q = p * A + a;
      if (sc.ds[q] > s.floor_distance2) {
        sc.g[q] = 0;
        sc.gamma[q] = sc.psi[q] = kInf;
        sc.exit[q] = kExitBounded;
        continue;
      }
      if (certifiable) {
        const std::uint32_t hint = cert->blocker[q];
        const double path = hint & kBlockerFromEmitter ? emitter_path : receiver_path;
        if (hint != kNoHit && path < cert->expiry[q]) {
          sc.g[q] = 0;
          sc.gamma[q] = sc.psi[q] = kInf;
          sc.exit[q] = kExitCertified;
          ++cert->certified;
          continue;
        }
      }
      sc.measured[n_measured++] = static_cast<std::uint16_t>(p);
    }
    MeasurePoints(*s.geometry, s.frame, sc.centroid.data(), sc.normal.data(), sc.measured.data(),
                  n_measured,
                  PointMeasureArrays{sc.gamma.data() + a, sc.psi.data() + a, sc.ds.data() + a,
                                     sc.exit.data() + a, A});
  }
}

// The rest of step 1: each point's candidates by decreasing C, and the reason of every point
// no sensor can cover.
void PointCandidates(const BlockView& bv, double floor, bool reasons, Scratch& sc,
                     std::uint64_t& reason_measures) {
  const std::size_t nb = bv.nb, A = sc.active.size();
  const std::vector<SensorRuntime>& rt = bv.rt;
  //    Then each point's candidates: C = exp(−μ d_s) where it can reach the coverage floor.
  //    No sensor is active (a block far from all): the reasons, a sub-block at a time.
  const bool without_active = reasons && A == 0 && !sc.culled.empty();
  for (std::size_t p = 0; p < nb; ++p) {
    if (without_active && p % kSubBlock == 0)
      ReasonsWithoutActive(bv, p / kSubBlock, sc, reason_measures);
    std::uint16_t nc = 0;
    bool may_cover = false;
    std::uint16_t* cb = sc.cand.data() + p * A;
    for (std::size_t a = 0; a < A; ++a) {
      const std::size_t q = p * A + a;
      if (sc.exit[q] == kExitBounded || sc.exit[q] == kExitCertified) continue;
      const SensorRuntime& s = rt[sc.active[a]];
      const double coverage = sc.ds[q] <= s.floor_distance
                                  ? GeometricCoverage<double>(sc.ds[q], s.geometry->decay)
                                  : 0.0;
      sc.g[q] = coverage;
      // sensors/README.md, "Coverage floor": below it C counts as 0 and needs no ray, except a
      // geometrically covered pair, which always gets its ray.
      const bool covered = GeometricallyCovered(sc.gamma[q], sc.psi[q]);
      may_cover |= covered;
      if ((coverage > 0 && coverage >= floor) || covered) cb[nc++] = static_cast<std::uint16_t>(a);
    }
    // Decreasing C, ties to the lower index (eq. 30: exact ties go to the lower index; slots
    // are in increasing sensor index). A strict total order: one result whatever the sort.
    SortCandidates(sc.g.data() + p * A, cb, nc);
    sc.ncand[p] = nc;
    sc.cursor[p] = 0;
    sc.best[p] = -1;
    // A point no sensor covers geometrically has k = 0 whatever the rays say (culled sensors
    // have Γ > 1 on the whole block): its reason is geometric and settled here (or above,
    // by ReasonsWithoutActive, for the sub-block).
    if (!without_active)
      sc.reason[p] = may_cover ? kReasonUnknown
                     : !reasons
                         ? kReasonNotSearched
                         : static_cast<std::uint8_t>(UncoveredReason(bv, p, sc, reason_measures));
  }
}

// Steps 0 and 1 of Evaluate for one block (the benchmark's geometric pass runs exactly this).
// Leaves in `sc` the active and culled sensors, the measure of every active pair, each point's
// candidates by decreasing C, and the reason of every point that no sensor can cover. Returns
// the pairs culled. Without `reasons`, the reason of such a point is kReasonNotSearched.
std::uint64_t GeometricBlock(const BlockView& bv, double floor, bool reasons, Scratch& sc,
                             std::uint64_t& reason_measures, BlockCertificates* cert = nullptr) {
  sc.ResizePoints(bv.nb);
  CullSensors(bv, floor, sc);
  MeasureActive(bv, sc, cert);
  PointCandidates(bv, floor, reasons, sc, reason_measures);
  std::fill(sc.state.begin(), sc.state.end(), kUnknown);
  return static_cast<std::uint64_t>(sc.culled.size()) * bv.nb;
}

}  // namespace

// By insertion: a point has a few candidates, mostly. (Counting each one's place instead,
// without a branch, in AVX2 lanes, took as long on the 10 M scene, where a point has up to 64:
// 8-9 % of the geometric pass either way.)
void SortCandidates(const double* g, std::uint16_t* cb, std::uint16_t nc) {
  for (std::uint16_t r = 1; r < nc; ++r) {
    const std::uint16_t a = cb[r];
    std::uint16_t w = r;
    for (; w > 0 && (g[a] > g[cb[w - 1]] || (g[a] == g[cb[w - 1]] && a < cb[w - 1])); --w)
      cb[w] = cb[w - 1];
    cb[w] = a;
  }
}

Reason ReasonOfNearest(std::size_t j, std::size_t S, double ds_j, double gamma_j, double psi_j,
                       Constraint exit_j) {
  if (j == S || !std::isfinite(ds_j)) return Reason::kViewAngle;
  if (gamma_j <= 1 && psi_j <= 1) return Reason::kOccluded;
  if (gamma_j <= 1) return Reason::kViewAngle;
  return ReasonFromConstraint(exit_j);
}

const char* ReasonName(Reason r) {
  static const char* const kNames[kReasonCount] = {
      "covered", "occluded", "view_angle", "too_near", "too_far", "outside_fov", "outside_beam"};
  // Only an evaluation without reasons holds kReasonNotSearched; nothing writes those out.
  FLASHCOV_CHECK_LT(static_cast<int>(r), kReasonCount);
  return kNames[static_cast<int>(r)];
}

std::vector<PlacedSensor> PlaceSensors(const std::vector<SensorSpec>& sensors, const World& world) {
  std::vector<PlacedSensor> out;
  out.reserve(sensors.size());
  for (const SensorSpec& s : sensors) {
    PlacedSensor p;
    p.model = s.model_index;
    p.pose.position = world.ToLocal(s.pose.position);
    p.pose.euler = s.pose.euler;
    out.push_back(p);
  }
  return out;
}

std::vector<SensorFrameT<double>> SensorFrames(const std::vector<PlacedSensor>& sensors) {
  std::vector<SensorFrameT<double>> frames;
  frames.reserve(sensors.size());
  for (const PlacedSensor& s : sensors) frames.push_back(MakeSensorFrame<double>(s.pose));
  return frames;
}

std::optional<PointMeasure> BestMeasure(const Scene& scene, const World& world,
                                        const std::vector<PlacedSensor>& sensors,
                                        const std::vector<SensorFrameT<double>>& frames,
                                        const PointResults& results, std::size_t t) {
  const std::int32_t b = results.Best(t);
  if (b < 0) return std::nullopt;
  const auto i = static_cast<std::size_t>(b);
  return MeasurePoint<double>(scene.geometry[sensors[i].model], frames[i], world.points.Centroid(t),
                              world.points.Normal(t));
}

namespace {

// What the blocks of one evaluation share: its inputs, and the outputs the blocks add to
// (atomics, or behind their mutexes).
struct EvaluationContext {
  const TaskPoints& tp;
  const std::vector<SensorRuntime>& rt;
  const RayScene* rays;
  std::size_t n_points;
  double floor, margin, max_abs_coord;
  bool occlusion, emitter_rays, reasons;
  std::vector<Segment>* record_segments;  // EvaluateOptions::record_segments
  CacheUse* cache;                        // null without a cache (or without occlusion)
  PointResults& pr;
  std::vector<BlockSums> sums;  // per block
  // The covering sensors: step 3 stages each block's lists (in whatever order the blocks
  // finish) and leaves in covered_begin[t] where point t's list starts, for points with
  // k > 0; it counts k over blocks of point indices (integers: the same in any order).
  // LayOutCoveredSets lays them out in point order.
  std::vector<std::atomic<std::uint64_t>> index_block_k;
  std::vector<std::uint16_t> staged{};
  std::mutex staged_mutex{}, record_mutex{};
  std::atomic<std::uint64_t> culled_pairs{0};
  tbb::enumerable_thread_specific<Scratch> scratch_tls{};
};

// A round of step 2: its requests by sensor slot (coherent origins), points in increasing
// order within (slot a's points are asked[a nb … a nb + n_asked[a])), and its segments.
struct Round {
  std::size_t n_requests = 0;
  std::size_t n_segments = 0;
  // A round starts plain: one segment per request, in the order of the slots' runs, so
  // that a segment's request is known from its place and the states are set from the
  // answers. A blocker to re-check, an emitter baseline (two segments a request) or an
  // empty segment makes it paired from there on: every segment carries its request
  // (segment_pair), the states of its requests set first to visible.
  bool paired = false;
  bool asked_by_search = false;  // this round's requests come from the search, one a point
};

// Steps 0 and 1 (GeometricBlock), with the certificates when the cache makes them.
void GeometricStep(EvaluationContext& ctx, BlockState& b) {
  Scratch& sc = b.sc;
  if (ctx.cache) {
    // GeometricBlock's steps, with the block's stored pairs loaded once the culling has
    // picked its active sensors.
    sc.ResizePoints(b.nb);
    CullSensors(b.bv, ctx.floor, sc);
    b.A = sc.active.size();
    ctx.cache->LoadBlock(b);
    if (ctx.cache->certify()) {
      BlockCertificates bc = ctx.cache->Certificates(b);
      MeasureActive(b.bv, sc, &bc);
      ctx.cache->AddCertified(bc.certified);
    } else {
      MeasureActive(b.bv, sc, nullptr);
    }
    PointCandidates(b.bv, ctx.floor, ctx.reasons, sc, b.bs.reason_measures);
    std::fill(sc.state.begin(), sc.state.end(), kUnknown);
    ctx.culled_pairs += static_cast<std::uint64_t>(sc.culled.size()) * b.nb;
  } else {
    ctx.culled_pairs += GeometricBlock(b.bv, ctx.floor, ctx.reasons, sc, b.bs.reason_measures);
  }
  b.A = sc.active.size();
  for (std::size_t p = 0; p < b.nb; ++p) b.bs.candidates += sc.ncand[p];
}

// Round 1's requests: for every point its first candidate not known to be hidden, and (for
// k) every geometrically covered one.
void FirstRequests(BlockState& b, Round& round) {
  Scratch& sc = b.sc;
  const std::size_t nb = b.nb, A = b.A;
  sc.asked.resize(A * nb);
  std::fill(sc.n_asked.begin(), sc.n_asked.end(), 0u);
  std::size_t n_requests = 0;
  sc.searching.clear();
  for (std::size_t p = 0; p < nb; ++p) {
    if (sc.ncand[p] > 0) sc.searching.push_back(static_cast<std::uint16_t>(p));
    // A point whose reason step 1 settled has no geometrically covered pair.
    const bool may_cover = sc.reason[p] == kReasonUnknown;
    bool first = true;
    for (std::uint16_t r = 0; r < sc.ncand[p] && (first || may_cover); ++r) {
      const std::size_t a = sc.cand[p * A + r], q = p * A + a;
      if (sc.state[q] == kHidden || sc.state[q] == kConfirmed) continue;
      if ((first || GeometricallyCovered(sc.gamma[q], sc.psi[q])) && sc.state[q] == kUnknown) {
        sc.state[q] = kPending;
        sc.asked[a * nb + sc.n_asked[a]++] = static_cast<std::uint16_t>(p);
        ++n_requests;
      }
      first = false;
    }
  }
  round.n_requests = n_requests;
}

// Makes the plain slots a < a_end paired: their segments' requests, their states visible.
void PairUp(BlockState& b, Round& round, std::size_t a_end) {
  Scratch& sc = b.sc;
  const std::size_t nb = b.nb, A = b.A;
  std::size_t j = 0;
  for (std::size_t s = 0; s < a_end; ++s)
    for (std::size_t k = 0; k < sc.n_asked[s]; ++k) {
      const std::size_t p = sc.asked[s * nb + k];
      sc.segment_pair[j++] = PackRequest(p, s);
      sc.state[p * A + s] = kVisible;
    }
  round.paired = true;
}

// Slot a's run in a plain round (one segment per request, no baseline): the run's points are
// the segments' targets as they are, built in place.
void PlainRun(const EvaluationContext& ctx, BlockState& b, Round& round, std::size_t a) {
  Scratch& sc = b.sc;
  const std::size_t A = b.A;
  const std::uint16_t* run = &sc.asked[a * b.nb];
  const std::size_t run_length = sc.n_asked[a];
  const std::size_t i = sc.active[a];
  sc.build_ok.resize(run_length);
  Segment* built = &sc.segments[round.n_segments];
  const std::size_t made =
      MakeVisibilitySegments(ctx.rt[i].frame.position, sc.centroid.data(), sc.normal.data(), run,
                             run_length, ctx.margin, ctx.max_abs_coord, built, sc.build_ok.data());
  if (made == run_length) {
    round.n_segments += run_length;
    return;
  }
  // (rare) an empty segment: its request is visible, and the next ones move up.
  PairUp(b, round, a);
  std::size_t n_segments = round.n_segments;
  for (std::size_t k = 0; k < run_length; ++k) {
    const std::size_t p = run[k];
    sc.state[p * A + a] = kVisible;
    if (!sc.build_ok[k]) continue;
    if (&sc.segments[n_segments] != built + k) sc.segments[n_segments] = built[k];
    sc.segment_pair[n_segments++] = PackRequest(p, a);
  }
  round.n_segments = n_segments;
}

// Slot a's run in a paired round (pairing it first if the round was plain): with an emitter
// baseline (`two`) two segments a request. Every request of the run needs its ray (known
// blockers were re-checked before the rounds): the run's points are the segments' targets.
void PairedRun(const EvaluationContext& ctx, BlockState& b, Round& round, std::size_t a, bool two) {
  Scratch& sc = b.sc;
  const std::size_t A = b.A;
  const bool blockers = b.cached_blocker != nullptr;
  const std::uint16_t* run = &sc.asked[a * b.nb];
  const std::size_t i = sc.active[a];
  if (!round.paired) PairUp(b, round, a);
  std::size_t n_segments = round.n_segments;
  const std::size_t nbuild = sc.n_asked[a];
  sc.build_pair.resize(nbuild);
  for (std::size_t k = 0; k < nbuild; ++k) {
    sc.build_pair[k] = PackRequest(run[k], a);
    sc.state[run[k] * A + a] = kVisible;  // until a segment says otherwise
  }
  sc.build_ok.resize(2 * nbuild);
  // Receiver segments in place; with a baseline, both origins' segments go to the side
  // and are interleaved (receiver, emitter) per request, the order of the rays cast.
  Segment* receiver = &sc.segments[n_segments];
  if (two) {
    sc.build_segments.resize(2 * nbuild);
    receiver = sc.build_segments.data();
  }
  const std::size_t made =
      MakeVisibilitySegments(ctx.rt[i].frame.position, sc.centroid.data(), sc.normal.data(), run,
                             nbuild, ctx.margin, ctx.max_abs_coord, receiver, sc.build_ok.data());
  if (two) {
    MakeVisibilitySegments(ctx.rt[i].emitter_origin, sc.centroid.data(), sc.normal.data(), run,
                           nbuild, ctx.margin, ctx.max_abs_coord, receiver + nbuild,
                           sc.build_ok.data() + nbuild);
    for (std::size_t j = 0; j < nbuild; ++j)
      for (std::size_t k = 0; k < 2; ++k) {
        if (!sc.build_ok[j + k * nbuild]) continue;
        sc.segments[n_segments] = receiver[j + k * nbuild];
        sc.segment_pair[n_segments] = sc.build_pair[j];
        if (blockers) sc.segment_origin[n_segments] = k ? kBlockerFromEmitter : 0u;
        ++n_segments;
      }
  } else if (made == nbuild) {  // the usual case: every segment in place already
    std::copy_n(sc.build_pair.data(), nbuild, &sc.segment_pair[n_segments]);
    if (blockers) std::fill_n(&sc.segment_origin[n_segments], nbuild, 0u);
    n_segments += nbuild;
  } else {
    for (std::size_t j = 0; j < nbuild; ++j) {
      if (!sc.build_ok[j]) continue;  // (rare) empty segment: the next ones move up
      if (&sc.segments[n_segments] != receiver + j) sc.segments[n_segments] = receiver[j];
      sc.segment_pair[n_segments] = sc.build_pair[j];
      if (blockers) sc.segment_origin[n_segments] = 0;
      ++n_segments;
    }
  }
  round.n_segments = n_segments;
}

// A round's segments: one run of requests per sensor slot, plain while it can be.
void BuildSegments(const EvaluationContext& ctx, BlockState& b, Round& round) {
  Scratch& sc = b.sc;
  // At most two segments per request; sized first (uninitialised), trimmed after.
  const std::size_t max_segments = (ctx.emitter_rays ? 2 : 1) * round.n_requests;
  sc.segments.resize(max_segments);
  sc.segment_pair.resize(max_segments);
  if (b.cached_blocker) sc.segment_origin.resize(max_segments);
  round.n_segments = 0;
  round.paired = b.cached_blocker != nullptr;
  for (std::size_t a = 0; a < b.A; ++a) {
    if (sc.n_asked[a] == 0) continue;
    const std::size_t i = sc.active[a];
    const bool two = ctx.emitter_rays && ctx.rt[i].has_baseline;
    if (!round.paired && !two)
      PlainRun(ctx, b, round, a);
    else
      PairedRun(ctx, b, round, a, two);
  }
  sc.segments.resize(round.n_segments);
  sc.segment_pair.resize(round.n_segments);
  if (b.cached_blocker) sc.segment_origin.resize(round.n_segments);
}

// A round's segments cast as one batch (with their blockers when the cache keeps them).
void CastSegments(EvaluationContext& ctx, BlockState& b) {
  Scratch& sc = b.sc;
  sc.occluded.resize(sc.segments.size());
  if (b.cached_blocker) {
    sc.blocker.resize(sc.segments.size());
    ctx.rays->OccludedWithBlockers(sc.segments.data(), sc.segments.size(), sc.occluded.data(),
                                   sc.blocker.data());
  } else {
    ctx.rays->Occluded(sc.segments.data(), sc.segments.size(), sc.occluded.data());
  }
  b.bs.rays += sc.segments.size();
  if (ctx.record_segments) {
    std::lock_guard<std::mutex> lock(ctx.record_mutex);
    ctx.record_segments->insert(ctx.record_segments->end(), sc.segments.begin(), sc.segments.end());
  }
}

// The answers of a round into the pairs' states (and the cache). Returns whether the search
// reads them itself instead (see below).
bool ApplyAnswers(const EvaluationContext& ctx, BlockState& b, const Round& round) {
  Scratch& sc = b.sc;
  const std::size_t nb = b.nb, A = b.A;
  if (round.paired && b.cached_blocker) {
    ctx.cache->RecordHidden(b);  // with the pairs' new blockers
  } else if (round.paired) {
    for (std::size_t s = 0; s < sc.segments.size(); ++s) {
      if (!sc.occluded[s]) continue;
      const std::uint32_t r = sc.segment_pair[s];
      sc.state[RequestPoint(r) * A + RequestSlot(r)] = kHidden;
    }
  }
  // Where the search made this round's requests (one per point: its cursor's candidate) and
  // no cache is written from the states, the search reads each point's answer itself, at
  // segment run_start[a] + asked_at[p]: one pass instead of two. The requests, segments and
  // their order are unchanged.
  static_assert(kHidden == kVisible + 1);
  const bool answers_in_search = !round.paired && !b.cached && round.asked_by_search;
  if (answers_in_search) {
    std::uint32_t start = 0;
    for (std::size_t a = 0; a < A; ++a) sc.run_start[a] = start, start += sc.n_asked[a];
  } else if (!round.paired) {
    // Segment s is the s-th request of the runs.
    std::size_t s = 0;
    for (std::size_t a = 0; a < A; ++a)
      for (std::size_t k = 0; k < sc.n_asked[a]; ++k, ++s)
        sc.state[sc.asked[a * nb + k] * A + a] =
            static_cast<std::uint8_t>(kVisible + sc.occluded[s]);
  }
  if (b.cached) ctx.cache->WriteRound(b);
  return answers_in_search;
}

// The next round's requests: every point still looking for its best visible candidate asks
// its next candidate not known to be hidden; a point stops at its first visible one.
void NextRequests(BlockState& b, Round& round, bool answers_in_search) {
  Scratch& sc = b.sc;
  const std::size_t nb = b.nb, A = b.A;
  std::fill(sc.n_asked.begin(), sc.n_asked.end(), 0u);
  std::size_t n_requests = 0;
  // Points still looking for their best visible candidate, in increasing p. (The
  // arrays through locals: the byte stores below could alias the vectors' own fields.)
  std::size_t still = 0;
  const std::uint16_t* const cand = sc.cand.data();
  const std::uint16_t* const ncand = sc.ncand.data();
  std::uint16_t* const cursor = sc.cursor.data();
  std::uint8_t* const state = sc.state.data();
  std::uint16_t* const asked = sc.asked.data();
  std::uint32_t* const n_asked = sc.n_asked.data();
  std::uint16_t* const searching = sc.searching.data();
  std::uint16_t* const asked_at = sc.asked_at.data();
  const std::uint32_t* const run_start = sc.run_start.data();
  const std::uint8_t* const occluded = sc.occluded.data();
  const std::uint8_t* const settled = sc.reason.data();
  std::int32_t* const best = sc.best.data();
  const std::size_t n_searching = sc.searching.size();
  for (std::size_t j = 0; j < n_searching; ++j) {
    const std::size_t p = searching[j];
    const std::uint16_t* const pc = cand + p * A;
    std::uint8_t* const ps = state + p * A;
    const std::size_t nc = ncand[p];
    std::size_t cur = cursor[p];
    if (answers_in_search && settled[p] != kReasonUnknown) {
      // A point without a geometrically covered pair (its reason settled in step 1) had
      // only its cursor's candidate asked in each round, and without a cache nothing
      // else gave a state: every candidate after the cursor is unknown. Nothing reads
      // such a point's states after the rounds (step 3 reads those of points whose
      // reason is open; a paired round sets its requests' states itself), so the walk
      // skips them: the answer decides, and a hidden candidate's successor is asked.
      const std::size_t a = pc[cur];
      if (!occluded[run_start[a] + asked_at[p]]) {
        best[p] = static_cast<std::int32_t>(a);
        continue;
      }
      if (++cur < nc) {
        const std::size_t next = pc[cur];
        asked_at[p] = static_cast<std::uint16_t>(n_asked[next]);
        asked[next * nb + n_asked[next]++] = static_cast<std::uint16_t>(p);
        ++n_requests;
        searching[still++] = static_cast<std::uint16_t>(p);
      }
      cursor[p] = static_cast<std::uint16_t>(cur);
      continue;
    }
    if (answers_in_search) {
      const std::size_t a = pc[cur];
      ps[a] = static_cast<std::uint8_t>(kVisible + occluded[run_start[a] + asked_at[p]]);
    }
    bool open = true;
    for (; cur < nc; ++cur) {
      const std::size_t a = pc[cur];
      const std::uint8_t st = ps[a];
      if (st == kHidden || st == kConfirmed) continue;  // the next candidate
      if (st == kVisible) {
        best[p] = static_cast<std::int32_t>(a);
        open = false;
      } else if (st == kUnknown) {
        ps[a] = kPending;
        asked_at[p] = static_cast<std::uint16_t>(n_asked[a]);
        asked[a * nb + n_asked[a]++] = static_cast<std::uint16_t>(p);
        ++n_requests;
      }
      break;
    }
    cursor[p] = static_cast<std::uint16_t>(cur);
    if (open && cur < nc) searching[still++] = static_cast<std::uint16_t>(p);
  }
  sc.searching.resize(still);
  round.n_requests = n_requests;
  round.asked_by_search = true;
}

// The rounds of step 2, from round 1's requests until no point asks any more.
void VisibilityRounds(EvaluationContext& ctx, BlockState& b) {
  Round round;
  FirstRequests(b, round);
  bool first_round = true;
  while (round.n_requests > 0 || first_round) {
    ThrowIfCancelled();
    first_round = false;
    b.bs.requests += round.n_requests;
    BuildSegments(ctx, b, round);
    CastSegments(ctx, b);
    const bool answers_in_search = ApplyAnswers(ctx, b, round);
    NextRequests(b, round, answers_in_search);
  }
}

// 2. Visibility, in rounds: covered pairs and the best candidate first, then the next
//    candidate of every point whose best so far was hidden. With a cache, its states first
//    and the re-checks of known blockers; without occlusion, every pair visible.
void VisibilityStep(EvaluationContext& ctx, BlockState& b) {
  Scratch& sc = b.sc;
  if (!ctx.occlusion) {
    std::fill(sc.state.begin(), sc.state.end(), kVisible);
    for (std::size_t p = 0; p < b.nb; ++p)
      if (sc.ncand[p] > 0) sc.best[p] = sc.cand[p * b.A];
    return;
  }
  if (ctx.cache) ctx.cache->ReadBlock(b);
  VisibilityRounds(ctx, b);
  if (ctx.cache) {
    ctx.cache->WriteConfirmed(b);
    ctx.cache->StoreBlock(b);
  }
}

// 3. Per point results (the sums follow in task point order, after all blocks).
void PointResultsStep(EvaluationContext& ctx, BlockState& b) {
  Scratch& sc = b.sc;
  PointResults& pr = ctx.pr;
  const std::size_t nb = b.nb, A = b.A;
  const std::uint32_t* const order = b.bv.order;
  sc.covered_by.clear();
  sc.covered_points.clear();
  for (std::size_t p = 0; p < nb; ++p) {
    const std::size_t t = order[p];
    if (p + kResultPrefetch < nb) {
      const std::size_t ahead = order[p + kResultPrefetch];
      __builtin_prefetch(&pr.reason[ahead], 1);
    }
    int k = 0;
    // Step 1 settled the reason of a point with no geometrically covered pair: k = 0.
    const std::size_t a_end = sc.reason[p] != kReasonUnknown ? 0 : A;
    for (std::size_t a = 0; a < a_end; ++a) {
      const std::size_t q = p * A + a;
      if (sc.state[q] == kVisible && GeometricallyCovered(sc.gamma[q], sc.psi[q])) {
        ++k;
        sc.covered_by.push_back(sc.active[a]);
      }
    }
    if (k > 0) {
      sc.covered_points.push_back(
          {static_cast<std::uint32_t>(t), static_cast<std::uint32_t>(sc.covered_by.size() - k)});
      ctx.index_block_k[t / kBlockSize].fetch_add(static_cast<std::uint64_t>(k),
                                                  std::memory_order_relaxed);
    }
    const std::int32_t slot = sc.best[p];
    const std::int32_t best = slot >= 0 ? sc.active[static_cast<std::size_t>(slot)] : -1;
    std::uint8_t reason = static_cast<std::uint8_t>(Reason::kCovered);
    if (k == 0)
      reason = sc.reason[p] != kReasonUnknown ? sc.reason[p]
               : !ctx.reasons
                   ? kReasonNotSearched
                   : static_cast<std::uint8_t>(UncoveredReason(b.bv, p, sc, b.bs.reason_measures));
    pr.reason[t] = reason;
    // Zeros are there already (k = 0; without a best sensor no cell, C = 0 and Δ = 0).
    if (k > 0) pr.k[t] = static_cast<std::uint16_t>(k);
    if (best >= 0) {
      const std::size_t q = p * A + static_cast<std::size_t>(slot);
      pr.cell[t] = static_cast<std::uint16_t>(best + 1);
      pr.coverage[t] = sc.g[q];
      pr.delta[t] = static_cast<float>(Delta(sc.gamma[q], sc.psi[q]));
    }
  }
}

struct CoveringOverflow {};

// The block's covering lists, staged (EvaluationContext::staged), and where each point's
// list starts there.
void StageCoveredLists(EvaluationContext& ctx, BlockState& b) {
  const Scratch& sc = b.sc;
  if (sc.covered_by.empty()) return;
  std::size_t base;
  {
    std::lock_guard<std::mutex> lock(ctx.staged_mutex);
    base = ctx.staged.size();
    ctx.staged.insert(ctx.staged.end(), sc.covered_by.begin(), sc.covered_by.end());
  }
  // covered_begin holds 32-bit offsets: a city with more (point, covering sensor) pairs is
  // too big for one evaluation (Evaluate reports it against the scene).
  if (base + sc.covered_by.size() > std::size_t{0xFFFFFFFFu}) throw CoveringOverflow{};
  for (const auto& [t, local] : sc.covered_points)
    ctx.pr.covered_begin[t] = static_cast<std::uint32_t>(base + local);
}

// A block of an evaluation with the cache and without reasons (the optimizer's steps) whose
// box, as step 0 takes it, culls every sensor: what steps 0-3 would make of it, without its
// points (no candidate, so no ray: each point uncovered, its reason not searched, and the
// cache keeps none of its pairs). Most blocks of a city are such. False where the block needs
// the steps.
bool SettleFarBlock(EvaluationContext& ctx, std::size_t blk, std::size_t nb) {
  if (!ctx.cache || ctx.reasons || ctx.record_segments) return false;
  const Vec3* box = ctx.cache->BlockBox(blk);
  if (!box) return false;
  for (const SensorRuntime& s : ctx.rt)
    if (!CulledByBound(s, DistanceLowerBound(s, box[0], box[1], Terms::kAll), ctx.floor))
      return false;
  const std::uint32_t* order = &ctx.tp.order[blk * kBlockSize];
  for (std::size_t p = 0; p < nb; ++p) ctx.pr.reason[order[p]] = kReasonNotSearched;
  ctx.cache->ClearBlock(blk);
  ctx.culled_pairs += static_cast<std::uint64_t>(ctx.rt.size()) * nb;
  return true;
}

// Steps 0-3 of one block, on one thread with its own scratch.
void RunBlock(EvaluationContext& ctx, std::size_t blk) {
  ThrowIfCancelled();  // engine/base/cancel.h: a signal stops the run between blocks
  FaultPoint("block");
  Scratch& sc = ctx.scratch_tls.local();
  const std::size_t p0 = blk * kBlockSize;
  const std::size_t nb = std::min(kBlockSize, ctx.n_points - p0);
  BlockSums& bs = ctx.sums[blk];
  bs.reason_measures = 0;
  if (SettleFarBlock(ctx, blk, nb)) return;
  BlockState b{sc, bs, BlockView{ctx.tp, &ctx.tp.order[p0], nb, ctx.rt}, p0, nb, ctx.rt.size()};
  GeometricStep(ctx, b);
  VisibilityStep(ctx, b);
  PointResultsStep(ctx, b);
  StageCoveredLists(ctx, b);
}

// f(b) for every block b in parallel, reporting progress (when set) as the blocks complete.
template <class F>
void ForEachBlock(std::size_t n_blocks, const std::function<void(double)>& progress, const F& f) {
  if (!progress) {
    ParallelForBlocks(n_blocks, f);
    return;
  }
  // One parallel loop (no barrier between slices of it): the thread that completes a
  // fiftieth of the blocks reports, one report at a time, in increasing fraction.
  const std::size_t step = std::max<std::size_t>(1, n_blocks / 50);
  std::atomic<std::size_t> done{0};
  std::mutex progress_mutex;
  std::size_t reported = 0;
  ParallelForBlocks(n_blocks, [&](std::size_t b) {
    f(b);
    const std::size_t d = ++done;
    if (d % step != 0 || d == n_blocks) return;
    std::lock_guard<std::mutex> lock(progress_mutex);
    if (d <= reported) return;
    reported = d;
    // Isolated: should the callback run parallel work, this thread takes no other block
    // (whose report would wait on the mutex it holds).
    tbb::this_task_arena::isolate(
        [&] { progress(static_cast<double>(d) / static_cast<double>(n_blocks)); });
  });
  progress(1.0);
}

// BlockPartition: the packed results of this process's blocks, for the other processes. Five
// counters (rays, reason measures, candidates, requests, culled pairs), then per point of the
// blocks in spatial order its reason and cell, its C and Δ where it has a best sensor, and
// its k and covering sensors where k > 0.
template <class T>
void Put(std::vector<std::uint8_t>& out, T v) {
  const std::size_t at = out.size();
  out.resize(at + sizeof(T));
  std::memcpy(out.data() + at, &v, sizeof(T));
}
template <class T>
T Take(const std::vector<std::uint8_t>& in, std::size_t& at) {
  T v;
  FLASHCOV_CHECK_LE(at + sizeof(T), in.size());
  std::memcpy(&v, in.data() + at, sizeof(T));
  at += sizeof(T);
  return v;
}

std::vector<std::uint8_t> PackBlocks(const EvaluationContext& ctx, std::size_t b0, std::size_t b1,
                                     const std::array<std::uint64_t, 5>& counters) {
  std::vector<std::uint8_t> out;
  for (const std::uint64_t c : counters) Put(out, c);
  const PointResults& pr = ctx.pr;
  const std::size_t p1 = std::min(ctx.n_points, b1 * kBlockSize);
  for (std::size_t p = b0 * kBlockSize; p < p1; ++p) {
    const std::uint32_t t = ctx.tp.order[p];
    Put(out, pr.reason[t]);
    Put(out, pr.cell[t]);
    if (pr.cell[t] != 0) Put(out, pr.coverage[t]), Put(out, pr.delta[t]);
    if (pr.k[t] != 0) {
      Put(out, pr.k[t]);
      for (std::uint16_t c = 0; c < pr.k[t]; ++c) Put(out, ctx.staged[pr.covered_begin[t] + c]);
    }
  }
  return out;
}

// The other way: process blocks [b0, b1)'s results into the per-point arrays and the staged
// covering lists; adds its counters to `counters`.
void UnpackBlocks(EvaluationContext& ctx, std::size_t b0, std::size_t b1,
                  const std::vector<std::uint8_t>& in, std::array<std::uint64_t, 5>& counters) {
  std::size_t at = 0;
  for (std::uint64_t& c : counters) c += Take<std::uint64_t>(in, at);
  PointResults& pr = ctx.pr;
  const std::size_t p1 = std::min(ctx.n_points, b1 * kBlockSize);
  for (std::size_t p = b0 * kBlockSize; p < p1; ++p) {
    const std::uint32_t t = ctx.tp.order[p];
    pr.reason[t] = Take<std::uint8_t>(in, at);
    pr.cell[t] = Take<std::uint16_t>(in, at);
    if (pr.cell[t] != 0) {
      pr.coverage[t] = Take<double>(in, at);
      pr.delta[t] = Take<float>(in, at);
    }
    // Only a covered point has k > 0 (step 3).
    if (pr.reason[t] != static_cast<std::uint8_t>(Reason::kCovered)) continue;
    const std::uint16_t k = Take<std::uint16_t>(in, at);
    pr.k[t] = k;
    if (ctx.staged.size() + k > std::size_t{0xFFFFFFFFu}) throw CoveringOverflow{};
    pr.covered_begin[t] = static_cast<std::uint32_t>(ctx.staged.size());
    for (std::uint16_t c = 0; c < k; ++c) ctx.staged.push_back(Take<std::uint16_t>(in, at));
    ctx.index_block_k[t / kBlockSize].fetch_add(k, std::memory_order_relaxed);
  }
  FLASHCOV_CHECK_EQ(at, in.size());
}

// Under a partition, after this process ran the blocks [b0, b1): agrees on `failure` with the
// others, then gives them its blocks' per-point results and counters (rays, reason measures,
// candidates, requests, culled pairs) and takes theirs into `ctx`; returns the counters of all.
std::array<std::uint64_t, 5> ShareBlocks(const BlockPartition& partition, EvaluationContext& ctx,
                                         std::size_t b0, std::size_t b1, std::exception_ptr failure,
                                         const InputError& overflow) {
  std::array<std::uint64_t, 5> counters{};
  for (const BlockSums& bs : ctx.sums)
    counters[0] += bs.rays, counters[1] += bs.reason_measures, counters[2] += bs.candidates,
        counters[3] += bs.requests;
  counters[4] = ctx.culled_pairs;
  std::vector<std::uint8_t> mine;
  if (!failure) mine = PackBlocks(ctx, b0, b1, counters);
  partition.Agree(failure);
  const std::vector<std::vector<std::uint8_t>> all = partition.AllGather(mine);
  counters = {};
  try {
    for (std::size_t r = 0; r < all.size(); ++r) {
      if (static_cast<int>(r) == partition.rank) {
        std::size_t at = 0;
        for (std::uint64_t& c : counters) c += Take<std::uint64_t>(mine, at);
        continue;
      }
      UnpackBlocks(ctx, partition.starts[r], partition.starts[r + 1], all[r], counters);
    }
  } catch (const CoveringOverflow&) {
    throw overflow;
  }
  return counters;
}

}  // namespace

Evaluator::Evaluator(const Scene& scene, const World& world, const RayScene* rays,
                     const BlockPartition* partition, const Peers* parts)
    : scene_(scene), world_(world), rays_(rays), partition_(partition), parts_(parts) {
  FLASHCOV_CHECK(!parts_ || (world_.part && !partition_));
}

std::vector<Evaluator::BlockReach> Evaluator::BlockReaches(
    const std::vector<PlacedSensor>& sensors) const {
  const TaskPoints& tp = world_.points;
  std::vector<Box> boxes(BlockCount(tp.size(), kBlockSize));
  ParallelForBlocks(boxes.size(), [&](std::size_t b) {
    // The block's box as step 0 takes it (CullSensors).
    Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
    for (std::size_t p = b * kBlockSize; p < std::min(tp.size(), (b + 1) * kBlockSize); ++p) {
      const std::uint32_t t = tp.order[p];
      const Vec3 c(tp.cx[t], tp.cy[t], tp.cz[t]);
      lo = lo.cwiseMin(c), hi = hi.cwiseMax(c);
    }
    boxes[b] = Box{lo, hi};
  });
  return BlockReachesOf(scene_, sensors, boxes);
}

std::vector<Evaluator::BlockReach> Evaluator::BlockReachesOf(
    const Scene& scene, const std::vector<PlacedSensor>& sensors, const std::vector<Box>& boxes) {
  const std::vector<SensorRuntime> rt = MakeRuntime(scene, sensors);
  std::vector<BlockReach> out(boxes.size());
  ParallelForBlocks(out.size(), [&](std::size_t b) {
    // The block's culling rule (CullSensors).
    const Vec3 &lo = boxes[b].min, &hi = boxes[b].max;
    BlockReach& r = out[b];
    r.points = r.rays = boxes[b];
    for (std::size_t i = 0; i < rt.size(); ++i) {
      if (CulledByBound(rt[i], DistanceLowerBound(rt[i], lo, hi, Terms::kAll),
                        scene.app.coverage_floor))
        continue;
      ++r.active;
      for (const Vec3& o : {rt[i].frame.position, rt[i].emitter_origin})
        r.rays.min = r.rays.min.cwiseMin(o), r.rays.max = r.rays.max.cwiseMax(o);
    }
  });
  return out;
}

namespace {

// A part's counters in its message for the whole world's sums: rays, reason measures,
// candidates, requests, culled pairs, and whether the part has surface classes.
constexpr std::size_t kPartCounters = 6;

}  // namespace

bool Evaluator::MayReach(const Scene& scene, const Box& origin, const Box& block) {
  // Γ ≥ (|r − r_s| − |O_c|) / RegionRadius whatever the rotation (sensors/region.h), and a pair
  // with a lower bound of d_s whose C lies below the floor is no candidate (CulledByBound's
  // rule, with Γ > 1: outside D_E, so not geometrically covered either). The bound is kept a
  // millionth below, far beyond its rounding.
  const double floor = scene.app.coverage_floor;
  if (!(floor > 0)) return true;
  const Vec3 gap = (origin.min - block.max).cwiseMax(block.min - origin.max).cwiseMax(0.0);
  const double distance = gap.norm();
  for (const SensorGeometry& g : scene.geometry) {
    const double lb =
        (distance - g.region.center.norm()) / RegionRadius(g.region) * (1 - 1e-6) - 1e-6;
    if (!(lb > 1.0)) return true;
    const double delta = std::ceil(lb) - 1.0;
    if (GeometricCoverage<double>(lb * std::sqrt(1.0 + delta * delta), g.decay) >= floor)
      return true;
  }
  return false;
}

Evaluation Evaluator::Evaluate(const std::vector<PlacedSensor>& sensors,
                               const EvaluateOptions& options) const {
  if (!parts_) return EvaluateHere(sensors, options);
  // This part's evaluation and its message, agreed on (a failure anywhere stops every process
  // here), then every part's counters and block sums, added in block order as one process adds
  // them.
  std::vector<std::uint8_t> packed, mine;
  EvaluateOptions here = options;
  here.block_sums = &packed;
  Evaluation ev;
  std::exception_ptr failure;
  try {
    ev = EvaluateHere(sensors, here);
    const std::array<std::uint64_t, kPartCounters> counters = {
        ev.rays_cast,       ev.reason_measures, ev.candidate_pairs,
        ev.requested_pairs, ev.culled_pairs,    world_.surface.empty() ? 0u : 1u};
    mine.reserve(sizeof counters + packed.size());
    for (const std::uint64_t c : counters) Put(mine, c);
    mine.insert(mine.end(), packed.begin(), packed.end());
  } catch (...) {
    failure = std::current_exception();
  }
  parts_->Agree(failure);
  std::array<std::uint64_t, kPartCounters> total{};
  std::vector<std::vector<std::uint8_t>> sums;
  for (const std::vector<std::uint8_t>& m : parts_->AllGather(mine)) {
    std::size_t at = 0;
    for (std::uint64_t& c : total) c += Take<std::uint64_t>(m, at);
    sums.emplace_back(m.begin() + static_cast<std::ptrdiff_t>(at), m.end());
  }
  AddPackedBlockSums(sums, sensors.size(), total[5] > 0, ev);
  ev.rays_cast = total[0], ev.reason_measures = total[1];
  ev.candidate_pairs = total[2], ev.requested_pairs = total[3], ev.culled_pairs = total[4];
  ev.pairs = static_cast<std::uint64_t>(world_.part->total_points) * sensors.size();
  if (options.block_sums) *options.block_sums = std::move(packed);
  return ev;
}

Evaluation Evaluator::EvaluateHere(const std::vector<PlacedSensor>& sensors,
                                   const EvaluateOptions& options) const {
  const TaskPoints& tp = world_.points;
  const std::size_t n_points = tp.size();
  const std::size_t n_sensors = sensors.size();
  FLASHCOV_CHECK_LT(n_sensors, std::size_t{65535});
  const bool occlusion = options.occlusion && rays_ != nullptr;
  const bool emitter_rays = occlusion && scene_.app.occlusion_emitter;
  const std::vector<SensorRuntime> rt = MakeRuntime(scene_, sensors);
  // Blocks follow the spatial order of the task points (tight bounding boxes for culling,
  // coherent rays); results land at each point's own index.
  FLASHCOV_CHECK_EQ(tp.order.size(), n_points);

  Evaluation ev;
  PointResults& pr = ev.points;
  if (options.recycle) pr = std::move(*options.recycle);
  // reason uninitialised: step 3 writes every element, on the thread that owns the block.
  // coverage, cell, k and delta start as zeros, and step 3 writes only their non-zero values
  // (most points of a city have none: no sensor reaches them): its scattered writes were its
  // cost, and a fresh page written is one the kernel zeroes first.
  ResizeZeroed(pr.coverage, n_points);
  ResizeZeroed(pr.cell, n_points);
  ResizeZeroed(pr.k, n_points);
  ResizeZeroed(pr.delta, n_points);
  pr.reason.resize(n_points);
  // covered_begin starts as zeros and is written only where k > 0, like coverage (a city's
  // covered points are few: on 10 M points, writing all of it cost a tenth of the replay's
  // time, most of it the kernel zeroing 40 MB of fresh pages).
  ResizeZeroed(pr.covered_begin, n_points);

  // The visibility cache: a sensor's entries stay valid while its ray origins stay put.
  std::optional<CacheUse> cache;
  if (occlusion && options.cache)
    cache.emplace(*options.cache, rt, n_points, emitter_rays, *rays_, scene_.app.segment_margin,
                  world_.max_abs_coord, options.certificates);
  // The reason search needs every measure.
  FLASHCOV_CHECK(!(cache && cache->certify() && options.reasons));
  if (cache && !options.reasons && !options.record_segments) cache->MakeBlockBoxes(tp);
  const std::size_t n_blocks = BlockCount(n_points, kBlockSize);
  EvaluationContext ctx{.tp = tp,
                        .rt = rt,
                        .rays = rays_,
                        .n_points = n_points,
                        .floor = scene_.app.coverage_floor,
                        .margin = scene_.app.segment_margin,
                        .max_abs_coord = world_.max_abs_coord,
                        .occlusion = occlusion,
                        .emitter_rays = emitter_rays,
                        .reasons = options.reasons,
                        .record_segments = options.record_segments,
                        .cache = cache ? &*cache : nullptr,
                        .pr = pr,
                        .sums = std::vector<BlockSums>(n_blocks),
                        .index_block_k = std::vector<std::atomic<std::uint64_t>>(n_blocks)};
  const InputError overflow(scene_.FileName(), "sensors",
                            "more than 2^32 (task point, covering sensor) pairs: use fewer "
                            "sensors or a coarser scene.max_edge");
  // With a partition, this process's blocks only; the others' results come after them.
  const std::size_t b0 = partition_ ? partition_->starts[partition_->rank] : 0;
  const std::size_t b1 = partition_ ? partition_->starts[partition_->rank + 1] : n_blocks;
  if (partition_) FLASHCOV_CHECK_EQ(partition_->starts.back(), n_blocks);
  std::exception_ptr failure;
  try {
    ForEachBlock(b1 - b0, options.progress, [&](std::size_t b) { RunBlock(ctx, b0 + b); });
  } catch (const CoveringOverflow&) {
    failure = std::make_exception_ptr(overflow);
  } catch (...) {
    failure = std::current_exception();
  }
  std::array<std::uint64_t, 5> counters{};
  if (partition_)
    counters = ShareBlocks(*partition_, ctx, b0, b1, failure, overflow);
  else if (failure)
    std::rethrow_exception(failure);

  // Where each block of point indices starts in covered_by: the prefix of the counts.
  std::vector<std::uint32_t> index_block_start(n_blocks + 1, 0);
  std::uint64_t n_covered = 0;
  for (std::size_t b = 0; b < n_blocks; ++b) {
    index_block_start[b] = static_cast<std::uint32_t>(n_covered);
    n_covered += ctx.index_block_k[b].load(std::memory_order_relaxed);
  }
  FLASHCOV_CHECK_EQ(n_covered, static_cast<std::uint64_t>(ctx.staged.size()));
  index_block_start[n_blocks] = static_cast<std::uint32_t>(n_covered);
  pr.covered_by.resize(n_covered);
  for (const BlockSums& bs : ctx.sums) {
    ev.rays_cast += bs.rays, ev.reason_measures += bs.reason_measures;
    ev.candidate_pairs += bs.candidates, ev.requested_pairs += bs.requests;
  }
  if (partition_) {
    ev.rays_cast = counters[0], ev.reason_measures = counters[1];
    ev.candidate_pairs = counters[2], ev.requested_pairs = counters[3];
  }
  LayOutCoveredSets(tp, ctx.staged, index_block_start, pr);
  std::vector<std::uint16_t>().swap(ctx.staged);
  {
    const std::vector<PointOrderSums> sums = BlockOrderSums(world_, n_sensors, pr);
    AddBlockSums(sums, n_sensors, !world_.surface.empty(), ev);
    if (options.block_sums) PackBlockSums(sums, *options.block_sums);
  }
  if (cache) cache->Finish();
  SetFractions(ev);
  ev.pairs = static_cast<std::uint64_t>(n_points) * n_sensors;
  ev.culled_pairs = partition_ ? counters[4] : ctx.culled_pairs.load();
  return ev;
}

void AddPackedBlockSums(const std::vector<std::vector<std::uint8_t>>& packed, std::size_t n_sensors,
                        bool classes, Evaluation& ev) {
  std::vector<PointOrderSums> sums;
  for (const std::vector<std::uint8_t>& part : packed) UnpackBlockSums(part, sums);
  ev.H = ev.total_area = ev.weighted_area = ev.covered_area = ev.covered_weighted_area = 0;
  ev.area_by_reason = {}, ev.area_by_surface = {}, ev.covered_area_by_surface = {};
  AddBlockSums(sums, n_sensors, classes, ev);
  SetFractions(ev);
}

namespace {

// What the greedy passes share of Evaluate: the context of an evaluation without a cache or
// reasons, and one round of requests chosen by `ask(p, slot)` cast for a block after its steps
// 0 and 1; `visible(p, slot)` is then called for each request found visible.
struct GreedyPass {
  const Scene& scene;
  const World& world;
  const RayScene* rays;
  std::vector<SensorRuntime> rt;
  PointResults unused{};
  std::unique_ptr<EvaluationContext> ctx;

  GreedyPass(const Scene& s, const World& w, const RayScene* r,
             const std::vector<PlacedSensor>& sensors, bool occlusion_on)
      : scene(s), world(w), rays(r), rt(MakeRuntime(s, sensors)) {
    const bool occlusion = occlusion_on && rays != nullptr;
    const std::size_t n_points = world.points.size();
    ctx.reset(
        new EvaluationContext{.tp = world.points,
                              .rt = rt,
                              .rays = rays,
                              .n_points = n_points,
                              .floor = scene.app.coverage_floor,
                              .margin = scene.app.segment_margin,
                              .max_abs_coord = world.max_abs_coord,
                              .occlusion = occlusion,
                              .emitter_rays = occlusion && scene.app.occlusion_emitter,
                              .reasons = false,
                              .record_segments = nullptr,
                              .cache = nullptr,
                              .pr = unused,
                              .sums = std::vector<BlockSums>(BlockCount(n_points, kBlockSize)),
                              .index_block_k = {}});
  }
  template <class Ask, class Visible>
  void Run(const Ask& ask, const Visible& visible) {
    EvaluationContext& c = *ctx;
    const TaskPoints& tp = world.points;
    ParallelForBlocks(BlockCount(c.n_points, kBlockSize), [&](std::size_t blk) {
      Scratch& sc = c.scratch_tls.local();
      const std::size_t p0 = blk * kBlockSize, nb = std::min(kBlockSize, c.n_points - p0);
      BlockState b{sc, c.sums[blk], BlockView{tp, &tp.order[p0], nb, rt}, p0, nb, rt.size()};
      // Steps 0 and 1 without the candidates' order (no search here) or reasons.
      sc.ResizePoints(nb);
      CullSensors(b.bv, c.floor, sc);
      const std::size_t A = b.A = sc.active.size();
      if (A == 0) return;
      MeasureActive(b.bv, sc, nullptr);
      std::fill(sc.state.begin(), sc.state.end(), kUnknown);
      sc.asked.resize(A * nb);
      std::fill(sc.n_asked.begin(), sc.n_asked.end(), 0u);
      Round round;
      for (std::size_t p = 0; p < nb; ++p)
        for (std::size_t a = 0; a < A; ++a) {
          // PointCandidates' candidates: C at the coverage floor or above, or covered.
          const std::size_t q = p * A + a;
          if (sc.exit[q] == kExitBounded) continue;
          const SensorRuntime& s = rt[sc.active[a]];
          sc.g[q] = sc.ds[q] <= s.floor_distance
                        ? GeometricCoverage<double>(sc.ds[q], s.geometry->decay)
                        : 0.0;
          if (!((sc.g[q] > 0 && sc.g[q] >= c.floor) ||
                GeometricallyCovered(sc.gamma[q], sc.psi[q])) ||
              !ask(b, p, a))
            continue;
          sc.state[p * A + a] = c.occlusion ? kPending : kVisible;
          sc.asked[a * nb + sc.n_asked[a]++] = static_cast<std::uint16_t>(p);
          ++round.n_requests;
        }
      if (c.occlusion && round.n_requests > 0) {
        BuildSegments(c, b, round);
        CastSegments(c, b);
        ApplyAnswers(c, b, round);
      }
      for (std::size_t a = 0; a < A; ++a)
        for (std::size_t k = 0; k < sc.n_asked[a]; ++k) {
          const std::size_t p = sc.asked[a * nb + k];
          if (sc.state[p * A + a] == kVisible) visible(b, p, a);
        }
    });
  }
  std::uint64_t Rays() const {
    std::uint64_t n = 0;
    for (const BlockSums& bs : ctx->sums) n += bs.rays;
    return n;
  }
};

}  // namespace

std::vector<std::vector<std::uint32_t>> Evaluator::CoveredSets(
    const std::vector<PlacedSensor>& sensors, bool occlusion) const {
  FLASHCOV_CHECK_LT(sensors.size(), std::size_t{65535});
  GreedyPass pass(scene_, world_, rays_, sensors, occlusion);
  const std::size_t n_blocks = BlockCount(world_.points.size(), kBlockSize);
  // Per block, its covering pairs (sensor, point), in block order.
  std::vector<std::vector<std::pair<std::uint16_t, std::uint32_t>>> found(n_blocks);
  pass.Run(
      [&](const BlockState& b, std::size_t p, std::size_t a) {
        const std::size_t q = p * b.A + a;
        return GeometricallyCovered(b.sc.gamma[q], b.sc.psi[q]);
      },
      [&](const BlockState& b, std::size_t p, std::size_t a) {
        found[b.p0 / kBlockSize].push_back({b.sc.active[a], b.bv.order[p]});
      });
  std::vector<std::vector<std::uint32_t>> out(sensors.size());
  for (const auto& f : found)
    for (const auto& [i, t] : f) out[i].push_back(t);
  for (auto& v : out) std::sort(v.begin(), v.end());  // the blocks follow the spatial order
  return out;
}

std::vector<std::uint32_t> Evaluator::RaiseBest(const PlacedSensor& sensor, bool occlusion,
                                                BestSoFar& best, std::uint64_t& rays) const {
  GreedyPass pass(scene_, world_, rays_, {sensor}, occlusion);
  const std::size_t n_blocks = BlockCount(world_.points.size(), kBlockSize);
  std::vector<std::vector<std::uint32_t>> changed(n_blocks);
  pass.Run(
      [&](const BlockState& b, std::size_t p, std::size_t a) {
        const std::uint32_t t = b.bv.order[p];
        return !best.has[t] || b.sc.g[p * b.A + a] > best.coverage[t];
      },
      [&](const BlockState& b, std::size_t p, std::size_t a) {
        const std::uint32_t t = b.bv.order[p];
        best.coverage[t] = b.sc.g[p * b.A + a];
        best.has[t] = 1;
        changed[b.p0 / kBlockSize].push_back(t);
      });
  rays += pass.Rays();
  std::vector<std::uint32_t> out;
  for (const auto& c : changed) out.insert(out.end(), c.begin(), c.end());
  return out;
}

double Evaluator::GeometricPassChecksum(const std::vector<PlacedSensor>& sensors) const {
  // Steps 0 and 1 of Evaluate, the same code (GeometricBlock): block culling, the measure of
  // the remaining pairs, candidates, and the reason of every point no sensor can cover.
  const TaskPoints& tp = world_.points;
  const std::vector<SensorRuntime> rt = MakeRuntime(scene_, sensors);
  const std::size_t n_blocks = BlockCount(tp.size(), kBlockSize);
  tbb::enumerable_thread_specific<Scratch> scratch_tls;
  std::vector<double> partial(n_blocks, 0.0);
  ParallelForBlocks(n_blocks, [&](std::size_t blk) {
    Scratch& sc = scratch_tls.local();
    const std::size_t p0 = blk * kBlockSize, nb = std::min(kBlockSize, tp.size() - p0);
    std::uint64_t measures = 0;
    GeometricBlock(BlockView{tp, &tp.order[p0], nb, rt}, scene_.app.coverage_floor, true, sc,
                   measures);
    const std::size_t A = sc.active.size();
    double acc = 0;
    for (std::size_t p = 0; p < nb; ++p) {
      for (std::uint16_t r = 0; r < sc.ncand[p]; ++r) acc += sc.g[p * A + sc.cand[p * A + r]];
      acc += sc.reason[p];
    }
    partial[blk] = acc;
  });
  return std::accumulate(partial.begin(), partial.end(), 0.0);
}

namespace {

// A pose whose six components carry unit derivatives (forward mode, sensors/README.md, "Gradient
// with V, cells and Δ frozen").
PoseT<Dual6> DualPose(const Pose& p) {
  PoseT<Dual6> d;
  for (int k = 0; k < 3; ++k) {
    d.position[k] = Dual6(p.position[k], 6, k);
    d.euler[k] = Dual6(p.euler[k], 6, 3 + k);
  }
  return d;
}

}  // namespace

namespace {

// A scalar of the frozen sums in a part's message: its value, and its six derivatives for Dual6.
void PutScalar(std::vector<std::uint8_t>& out, double v) {
  Put(out, v);
}
void PutScalar(std::vector<std::uint8_t>& out, const Dual6& v) {
  Put(out, v.value());
  for (int k = 0; k < 6; ++k) Put(out, v.derivatives()[k]);
}
void TakeScalar(const std::vector<std::uint8_t>& in, std::size_t& at, double& v) {
  v = Take<double>(in, at);
}
void TakeScalar(const std::vector<std::uint8_t>& in, std::size_t& at, Dual6& v) {
  v = Dual6(Take<double>(in, at), Vec6::Zero());
  for (int k = 0; k < 6; ++k) v.derivatives()[k] = Take<double>(in, at);
}

// One block's frozen sums: the sensors that own one of its points, in increasing order, and
// their sums.
template <class T>
struct FrozenBlock {
  std::vector<std::uint32_t> sensor;
  std::vector<T> sum;
};

// The blocks' sums of every part of the world, in block order: each part packs its blocks
// with an owner (its global block index, then its sensors and sums), the parts gather them.
template <class T>
std::vector<FrozenBlock<T>> GatherFrozenBlocks(const Peers& parts, const WorldPart& part,
                                               const std::vector<FrozenBlock<T>>& mine) {
  std::vector<std::uint8_t> out;
  for (std::size_t blk = 0; blk < mine.size(); ++blk) {
    if (mine[blk].sensor.empty()) continue;
    Put(out, static_cast<std::uint64_t>(part.first_block + blk));
    Put(out, static_cast<std::uint32_t>(mine[blk].sensor.size()));
    for (std::size_t j = 0; j < mine[blk].sensor.size(); ++j)
      Put(out, mine[blk].sensor[j]), PutScalar(out, mine[blk].sum[j]);
  }
  parts.Agree(nullptr);
  std::vector<FrozenBlock<T>> all;
  std::uint64_t last = 0;
  for (const std::vector<std::uint8_t>& in : parts.AllGather(out)) {
    std::size_t at = 0;
    while (at < in.size()) {
      const auto blk = Take<std::uint64_t>(in, at);
      FLASHCOV_CHECK(all.empty() || blk > last);  // the parts come in block order
      last = blk;
      FrozenBlock<T>& b = all.emplace_back();
      const auto n = Take<std::uint32_t>(in, at);
      b.sensor.resize(n), b.sum.resize(n);
      for (std::uint32_t j = 0; j < n; ++j)
        b.sensor[j] = Take<std::uint32_t>(in, at), TakeScalar(in, at, b.sum[j]);
    }
  }
  return all;
}

// Σ over each sensor's cell of A φ C_i with V, cells and Δ frozen (eq. 31, 40), per sensor, in
// scalar T: double for H itself, Dual6 for H and its six pose derivatives. Fixed-order sums:
// per block of the spatial order, its points in that order, the blocks added in block order
// (with `parts`, every part's blocks). A block adds only to the sensors that own one of its
// points: its +0 to the others would leave their bits as they are (no sum is ever −0).
template <class T>
std::vector<T> FrozenCellSums(const Scene& scene, const World& world, const Peers* parts,
                              const std::vector<PlacedSensor>& sensors,
                              const std::vector<SensorFrameT<T>>& frames,
                              const PointResults& frozen) {
  const TaskPoints& tp = world.points;
  const std::size_t S = sensors.size();
  const std::size_t n_blocks = BlockCount(tp.size(), kBlockSize);
  std::vector<FrozenBlock<T>> blocks(n_blocks);
  ParallelForBlocks(n_blocks, [&](std::size_t blk) {
    std::vector<T> acc(S, T(0.0));
    std::vector<char> owns(S, 0);
    const std::size_t p0 = blk * kBlockSize, p1 = std::min(tp.size(), p0 + kBlockSize);
    for (std::size_t p = p0; p < p1; ++p) {
      const std::uint32_t t = tp.order[p];
      const std::int32_t i = frozen.Best(t);
      if (i < 0) continue;
      // Δ of the owner at the frozen configuration (the paper's split into V_i¹ and V_i²).
      const double delta = frozen.delta[t];
      const Vec3 c(tp.cx[t], tp.cy[t], tp.cz[t]);
      const Vec3 n(tp.nx[t], tp.ny[t], tp.nz[t]);
      const auto m = MeasurePoint<T>(scene.geometry[sensors[i].model], frames[i], c, n, &delta);
      // With T = Dual6, ∂C/∂q = −μ C ∂d_s/∂q is carried by AutoDiff through exp (eq. 28, 40).
      acc[i] += tp.area[t] * tp.Phi(t) * m.coverage;
      owns[i] = 1;
    }
    for (std::size_t i = 0; i < S; ++i)
      if (owns[i]) blocks[blk].sensor.push_back(static_cast<std::uint32_t>(i));
    for (const std::uint32_t i : blocks[blk].sensor) blocks[blk].sum.push_back(acc[i]);
  });
  if (parts) blocks = GatherFrozenBlocks(*parts, *world.part, blocks);
  std::vector<T> sums(S, T(0.0));
  for (const FrozenBlock<T>& b : blocks)
    for (std::size_t j = 0; j < b.sensor.size(); ++j) sums[b.sensor[j]] += b.sum[j];
  return sums;
}

}  // namespace

std::vector<Vec6> Evaluator::Gradient(const std::vector<PlacedSensor>& sensors,
                                      const PointResults& frozen) const {
  std::vector<SensorFrameT<Dual6>> frames;
  for (const PlacedSensor& s : sensors) frames.push_back(MakeSensorFrame<Dual6>(DualPose(s.pose)));
  std::vector<Vec6> grad;
  for (const Dual6& sum : FrozenCellSums<Dual6>(scene_, world_, parts_, sensors, frames, frozen))
    grad.push_back(sum.derivatives());
  return grad;
}

double Evaluator::FrozenH(const std::vector<PlacedSensor>& sensors,
                          const PointResults& frozen) const {
  const std::vector<double> sums =
      FrozenCellSums<double>(scene_, world_, parts_, sensors, SensorFrames(sensors), frozen);
  return std::accumulate(sums.begin(), sums.end(), 0.0);
}

}  // namespace flashcov

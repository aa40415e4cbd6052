// The evaluator's per-block state (engine/README.md, "Evaluation, step by step"), shared by
// engine/evaluator.cc (the steps) and engine/visibility_cache.cc (the visibility cache's part
// of step 2). Internal to the engine: include engine/evaluator.h instead.
#pragma once

#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "engine/base/buffer.h"
#include "engine/coverage/evaluator.h"

namespace flashcov::evaluator_internal {

constexpr std::size_t kBlockSize = kSumBlockSize;  // task points per block (fixed: determinism)
// Task points per sub-block of the reason search: the sensors culled for a block are
// re-bounded over each sub-block's tighter box; 128 points keep the box tight while its
// bounds cost one pass over the culled sensors per 128 points.
constexpr std::size_t kSubBlock = 128;
// Points ahead whose scattered result lines step 3 prefetches: the points of a block land at
// their own indices, far apart in memory. 16 ahead lets a line arrive before it is written,
// and is few enough that it is still in cache when it is.
constexpr std::size_t kResultPrefetch = 16;

// Per-pair ray state inside a block (Scratch::state).
// kConfirmed: hidden by its blocker's re-check before the rounds (the cache stores it as hidden
// only where the search reaches it, as it stores the pairs it asks).
enum PairState : std::uint8_t {
  kUnknown = 0,
  kPending = 1,
  kVisible = 2,
  kHidden = 3,
  kConfirmed = 4
};

constexpr float kInfF = std::numeric_limits<float>::infinity();
// A float at most x, for the double x rounded to nearest from a sum: at most the exact sum.
inline float FloatBelow(double x) {
  const double lo = std::nextafter(x, -kInf);
  float f = static_cast<float>(lo);
  if (static_cast<double>(f) > lo) f = std::nextafter(f, -kInfF);
  return f;
}

// Supporting planes of the emitter cone D_2 (sensors/README.md, eq. 14) used in the bounds of Γ
// (azimuths k · 360° / count): the pyramid they form lies within 1/cos(22.5°) of the cone's
// gauge (sensors/README.md, gauge form of eq. 19-24).
constexpr int kConeSupportPlanes = 8;
constexpr int kBoundTerms = kHalfSpaceCount + kConeSupportPlanes;

// A sensor with everything the hot loop needs precomputed.
struct SensorRuntime {
  const SensorGeometry* geometry;
  SensorFrameT<double> frame;
  Vec3 emitter_origin;  // r_s + R b
  bool has_baseline;
  // Lower bounds of Γ as affine functions of the world point, w_k · r + b_k: the six
  // half-space terms of Γ, then (with an emitter cone) the gauges of kConeSupportPlanes planes
  // tangent to the cone along its apex, each containing the cone, so that each gauge is at
  // most Γ's cone term (the gauge of a superset is smaller). Γ ≥ max_k of them.
  std::array<Vec3, kBoundTerms> term_w;
  std::array<double, kBoundTerms> term_b;
  int term_count;
  // The same terms by coordinate, for SquaredPointBound's SIMD lanes: the half-space terms in
  // lanes 0-5, two lanes that never win (b = −∞, w = 0) in 6-7, the cone's in 8-15 (or more
  // that never win).
  static constexpr int kLanes = 16, kHalfSpaceLanes = 8;
  std::array<double, kLanes> lane_b, lane_wx, lane_wy, lane_wz;
  // Beyond this d_s, exp(−μ d_s) (eq. 28) lies below the coverage floor (engine/README.md) by a
  // factor e or more, so step 1 skips the exponential (∞ without a floor).
  double floor_distance;
  double floor_distance2;  // its square
};

static_assert(kHalfSpaceCount <= SensorRuntime::kHalfSpaceLanes &&
              kConeSupportPlanes <= SensorRuntime::kLanes - SensorRuntime::kHalfSpaceLanes);

// What a (spatial) block hands back besides the per-point results.
struct BlockSums {
  std::uint64_t rays = 0;
  std::uint64_t reason_measures = 0;  // measures made only to find an uncovered point's nearest
  std::uint64_t candidates = 0;       // pairs worth a ray (Evaluation::candidate_pairs)
  std::uint64_t requests = 0;         // pairs asked for their visibility (requested_pairs)
};

// Scratch of one thread for one block. A pair (point p, sensor active[a]) of the block lives
// at q = p × A + a, A = active.size(): only the sensors that survive the block's culling
// (typically a few of many) take room, so a point's pairs share cache lines.
struct Scratch {
  std::vector<Vec3> centroid, normal;     // B: the block's task points, gathered once
  std::vector<double> px, py, pz;         // B: the centroids again, by coordinate
  std::vector<std::uint16_t> measured;    // B: the points one call of MeasurePoints takes
  std::vector<double> g, gamma, psi, ds;  // B × A
  std::vector<std::uint8_t> exit, state;  // B × A
  std::vector<std::uint16_t> cand;        // B × A candidate slots a, by decreasing C
  std::vector<std::uint16_t> ncand, cursor;
  std::vector<std::int32_t> best;        // B: slot of the best visible candidate, −1 none
  std::vector<std::uint8_t> reason;      // B: Reason, or kReasonUnknown until settled
  Buffer<std::uint16_t> asked;           // A × B: each slot's asked points (a round's requests)
  std::vector<std::uint32_t> n_asked;    // A
  std::vector<std::uint16_t> searching;  // points whose best visible candidate is open
  std::vector<std::uint16_t> asked_at;   // B: a point's place in its slot's run of requests
  std::vector<std::uint32_t> run_start;  // A: a slot's first segment in a plain round
  // A round's segments, written in place (a segment built on the stack and copied in stalls
  // on the reload of its partly forwarded stores: 15 % of the ray loop).
  Buffer<Segment> segments;
  Buffer<std::uint32_t> segment_pair;    // the request (PackRequest) a segment is of
  Buffer<std::uint32_t> segment_origin;  // with blockers: 0 receiver, kBlockerFromEmitter
  // One sensor's run of a round: its requests, their segments (with an emitter baseline) and
  // MakeVisibilitySegments' answers.
  Buffer<std::uint32_t> build_pair;
  Buffer<Segment> build_segments;
  Buffer<std::uint8_t> build_ok;
  // With blockers: one origin's re-checks of known blockers, made before the rounds: the block
  // points, their triangles and the answers.
  Buffer<std::uint16_t> check_point;
  Buffer<std::uint32_t> check_prim;
  Buffer<std::uint8_t> check_crosses;
  std::vector<std::uint8_t> occluded;
  std::vector<std::uint32_t> blocker;  // per segment, with CachedPair::blocker
  // Step 3: the covering sensors of the block's points with k > 0, point by point, and for
  // each such point its task point index and where its sensors start in covered_by.
  std::vector<std::uint16_t> covered_by;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> covered_points;
  std::vector<std::uint16_t> active;                         // sensors measured, increasing
  std::vector<std::pair<double, std::uint16_t>> culled;      // (d_s lower bound, sensor)
  std::vector<std::pair<double, std::uint16_t>> sub_culled;  // the same over a sub-block
  std::size_t sub_block = ~std::size_t{0};                   // the sub-block sub_culled is of
  // ReasonsWithoutActive, by block point: the nearest sensor so far and its measure, the
  // points still searching, the measure of the contenders of one sensor, one sensor's bounds.
  std::vector<double> near_gamma, near_psi, near_ds;
  std::vector<std::uint8_t> near_exit;
  std::vector<std::uint16_t> near_sensor, open;
  std::vector<double> try_gamma, try_psi, try_ds;
  std::vector<std::uint8_t> try_exit;
  std::vector<double> sub_bound2;  // kSubBlock
  // With a visibility cache: the block's stored pairs of its active sensors, B × A like the
  // pairs above (CacheUse::LoadBlock): states (CachedVisibility), blockers, certificates; and
  // per sensor its active slot (−1: culled), S.
  std::vector<std::uint8_t> cache_state;
  std::vector<std::uint32_t> cache_blocker;
  std::vector<float> cache_expiry;
  std::vector<std::int32_t> slot_of;
  std::vector<CachedPair> cache_pairs;  // CacheUse::StoreBlock's pairs, before they are kept
  void ResizePoints(std::size_t b) {
    centroid.resize(b), normal.resize(b);
    px.resize(b), py.resize(b), pz.resize(b), measured.resize(b);
    near_gamma.resize(b), near_psi.resize(b), near_ds.resize(b), near_exit.resize(b);
    near_sensor.resize(b), open.resize(b);
    try_gamma.resize(b), try_psi.resize(b), try_ds.resize(b), try_exit.resize(b);
    sub_bound2.resize(kSubBlock);
    ncand.resize(b), cursor.resize(b), best.resize(b), reason.resize(b), asked_at.resize(b);
  }
  void ResizePairs(std::size_t b, std::size_t a) {
    const std::size_t n = b * a;
    g.resize(n), gamma.resize(n), psi.resize(n), ds.resize(n);
    exit.resize(n), state.resize(n), cand.resize(n);
    n_asked.resize(a), run_start.resize(a);
  }
};

constexpr std::uint8_t kReasonUnknown = 0xFF;
static_assert(kReasonNotSearched != kReasonUnknown && kReasonNotSearched >= kReasonCount);

// The pair a segment is of (Scratch::segment_pair): active slot a in the high half, block
// point p in the low half.
static_assert(kBlockSize <= 0x10000);
inline std::uint32_t PackRequest(std::size_t p, std::size_t a) {
  return static_cast<std::uint32_t>(a << 16 | p);
}
inline std::size_t RequestPoint(std::uint32_t r) {
  return r & 0xFFFFu;
}
inline std::size_t RequestSlot(std::uint32_t r) {
  return r >> 16;
}
// Scratch::exit of an active pair settled by its point bound in step 1 (ds holds the bound²).
constexpr std::uint8_t kExitBounded = 0xFE;
// Scratch::exit of an active pair hidden by its blocker's certificate (no measure; only
// without reasons, see EvaluateOptions::certificates).
constexpr std::uint8_t kExitCertified = 0xFD;

// What GeometricBlock needs of the certificates (EvaluateOptions::certificates): the cache's
// pairs of the block's points and active sensors (pair (p, slot a) at p × A + a), and per
// sensor the path lengths of its origins and whether its origins are the ones the cache
// recorded (else none is read).
struct BlockCertificates {
  const float* expiry;
  const std::uint32_t* blocker;
  std::size_t A;
  const double* receiver_path;
  const double* emitter_path;
  const char* usable;
  std::uint64_t certified = 0;  // out: the pairs GeometricBlock found certified
};

// One block of task points as the steps of Evaluate see it: points order[0 .. nb).
struct BlockView {
  const TaskPoints& tp;
  const std::uint32_t* order;  // the block's first entry of TaskPoints::order
  std::size_t nb;              // points in the block
  const std::vector<SensorRuntime>& rt;
};

// One block as its steps see it: points order[p0 .. p0 + nb) of the spatial order, the
// thread's scratch (pair (p, active slot a) at p A + a), the block's sums, and with a cache
// its rows of the block's points (pair (p, sensor i) at p S + i).
struct BlockState {
  Scratch& sc;
  BlockSums& bs;
  BlockView bv;
  std::size_t p0, nb, S;
  std::size_t A = 0;  // active sensors, after step 1
  // With a cache, the block's stored pairs (Scratch::cache_state, cache_blocker with blockers;
  // pair (p, slot a) at p × A + a).
  std::uint8_t* cached = nullptr;
  std::uint32_t* cached_blocker = nullptr;
  std::uint64_t confirmed = 0;  // pairs hidden by their blocker's re-check
};

// Step 2's use of a VisibilityCache in one evaluation (the optimizer's; `flashcov evaluate`
// runs without one), in engine/visibility_cache.cc: which sensors' entries stay valid (their
// ray origins stayed put), which origins are the ones the cache recorded, and the counts
// handed back at the end. Evaluate makes one only when EvaluateOptions::cache is set (with
// occlusion on); each block then calls LoadBlock after its culling, ReadBlock before its
// rounds, RecordHidden (with blockers) and WriteRound with each round's answers, and
// WriteConfirmed and StoreBlock after the rounds.
class CacheUse {
 public:
  CacheUse(VisibilityCache& cache, const std::vector<SensorRuntime>& rt, std::size_t n_points,
           bool emitter_rays, const RayScene& rays, double segment_margin, double max_abs_coord,
           bool certificates);
  // After step 0's culling: the block's stored pairs of its active sensors into the scratch
  // (b.cached, b.cached_blocker), those of the culled ones dropped.
  void LoadBlock(BlockState& b);
  // EvaluateOptions::certificates, with blockers: step 1 reads them (Certificates) and
  // reports the pairs it found certified (AddCertified).
  bool certify() const { return certify_; }
  BlockCertificates Certificates(const BlockState& b) const;
  void AddCertified(std::uint64_t n) { certified_ += n; }
  // Before the rounds: the block's rows (b.cached, b.cached_blocker), the states of the
  // sensors that stayed put, and the re-checks of known blockers.
  void ReadBlock(BlockState& b);
  // A paired round's answers with blockers: the hidden pairs' states and their new blockers.
  void RecordHidden(BlockState& b);
  // A round's requests' states into the cache.
  void WriteRound(BlockState& b);
  // After the rounds: the confirmed pairs the search reached, then the block's pairs that hold
  // a state or a blocker back into the cache.
  void WriteConfirmed(BlockState& b);
  void StoreBlock(BlockState& b);
  // The counts (VisibilityCache::reused, confirmed, certified), after every block.
  void Finish();
  // The box of block `blk`'s points (lo, hi), or null before the cache holds the boxes.
  const Vec3* BlockBox(std::size_t blk) const;
  // Block `blk` keeps no pair, as StoreBlock leaves a block without active sensors; counted in
  // VisibilityCache::far_blocks.
  void ClearBlock(std::size_t blk);
  // Makes VisibilityCache::block_box for `tp` where it is missing.
  void MakeBlockBoxes(const TaskPoints& tp);

 private:
  void RecheckKnownBlockers(BlockState& b);

  VisibilityCache& cache_;
  const std::vector<SensorRuntime>& rt_;
  const RayScene& rays_;
  double margin_, max_abs_coord_;
  bool emitter_rays_;
  std::vector<char> valid_, exact_origin_;  // per sensor
  bool blockers_ = false;                   // the cache keeps blockers
  bool none_valid_ = false;                 // every sensor moved (the optimizer's usual step)
  bool certify_ = false;
  std::atomic<std::uint64_t> certified_{0}, confirmed_{0}, reused_{0}, far_blocks_{0};
};

}  // namespace flashcov::evaluator_internal

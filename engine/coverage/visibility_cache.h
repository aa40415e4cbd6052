// The visibility cache of the optimizer's evaluations (Evaluator::Evaluate with
// EvaluateOptions::cache): the state of the (task point, sensor) pairs that can matter, the
// origins they were cast from, and the known blockers with their certificates
// (occlusion/README.md, "Blockers and certificates"). engine/visibility_cache.cc holds what the
// evaluation does with it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "sensors/types.h"

namespace flashcov {

// A pair's visibility as the cache stores it.
enum class CachedVisibility : std::uint8_t { kUnknown = 0, kVisible = 1, kHidden = 2 };

// One stored (task point, sensor) pair of VisibilityCache::blocks: `key` holds the point's place
// in its block (bits 16-25), the sensor (bits 0-15) and its CachedVisibility (bits 30-31);
// `blocker` and `expiry` as described below (kNoHit and −∞ for none).
struct CachedPair {
  std::uint32_t key;
  std::uint32_t blocker;
  float expiry;
  std::size_t Point() const { return (key >> 16) & 0x3FFu; }
  std::size_t Sensor() const { return key & 0xFFFFu; }
  CachedVisibility State() const { return static_cast<CachedVisibility>(key >> 30); }
  static std::uint32_t Key(std::size_t p, std::size_t sensor, CachedVisibility v) {
    return static_cast<std::uint32_t>(static_cast<std::uint32_t>(v) << 30 | p << 16 | sensor);
  }
};

// Visibility of (task point, sensor) pairs kept between evaluations (the optimizer): a
// visibility ray depends only on the ray origins, so a sensor whose receiver (and emitter)
// origin did not move needs no new rays. Sparse: per block of the evaluation (kSumBlockSize
// task points of the spatial order, engine/README.md), the pairs of the sensors the block's
// culling keeps that hold a state or a blocker, in (point, sensor) order; the pairs of a sensor
// culled for the block (below the coverage floor by the block bound, with margin: no candidate)
// are dropped, so that the cache grows with the candidate pairs, not with points × sensors.
// Dropping a pair only costs its ray when it matters again: every result is the same.
struct VisibilityCache {
  std::vector<std::vector<CachedPair>> blocks;
  std::size_t n_points = 0, n_sensors = 0;  // the evaluation the blocks are of
  std::vector<Vec3> receiver, emitter;      // the origins the entries were cast from
  // When set, entries are reused even if an origin moved (the optimizer's approximate
  // `visibility_refresh_steps` > 1); the next exact evaluation clears it.
  bool reuse_stale = false;
  std::uint64_t reused = 0;  // pairs answered from the cache in the last evaluation
  // Blockers: for each hidden pair, a triangle that met one of its segments (with
  // kBlockerFromEmitter set when it was the emitter's), else kNoHit. When a sensor moves, its
  // pairs lose their state but keep their blocker; a pair whose blocker still crosses its new
  // segment well inside (RayScene::SegmentCrossesWellInside) is hidden without a ray. That is
  // exact, not an approximation: V = 0 as soon as one triangle meets one of the pair's
  // engine/README.md segments, and a crossing that far inside is one Embree's watertight test
  // reports too. The optimizer's small steps leave most blockers in place. Kept when the cache is
  // created with use_blockers (and the mesh's triangles number under kBlockerFromEmitter).
  bool use_blockers = true;
  bool keeps_blockers = false;  // set by the first evaluation
  // Certificates (EvaluateOptions::certificates): for a pair whose blocker's re-check passed,
  // the length of its blocker origin's path (receiver_path, emitter_path) up to which the
  // blocker still hides it (RayScene::BlockerCertificate's ρ added to the path when it was
  // made; −∞ for none): CachedPair::expiry. An origin that travelled a path of length ℓ is
  // within ℓ of where it was, so while the path is shorter the re-check would pass. Reset with
  // every new blocker.
  // Per sensor, the length of the path of its receiver (emitter) origin over the evaluations
  // that recorded it (at least the sum of the distances between the origins recorded).
  std::vector<double> receiver_path, emitter_path;
  std::uint64_t certified = 0;  // pairs found hidden by their certificate in the last evaluation
  // Candidate pairs hidden by their blocker's re-check in the last evaluation. Every candidate
  // with a blocker and no state is re-checked before any ray, also those the search then does
  // not reach, so that a point's rays go in the same rounds however its hidden pairs were found.
  std::uint64_t confirmed = 0;
  // Per block, the box of its points' centroids (lo, hi: two entries a block), as step 0 of
  // the evaluation computes it; made by the first evaluation without reasons. A block whose box
  // culls every sensor is settled from it, without its points (engine/README.md, "Step 0").
  std::vector<Vec3> block_box;
  std::uint64_t far_blocks = 0;  // blocks settled from their box in the last evaluation

  // The pairs stored, and the bytes the blocks take (their capacity and headers).
  std::size_t StoredPairs() const;
  std::size_t Bytes() const;
  // The stored pairs as dense arrays, point × sensor row-major in the task points' index
  // order (`order` is TaskPoints::order): states (CachedVisibility), blockers, expiries. For
  // tests.
  void Dense(const std::vector<std::uint32_t>& order, std::vector<std::uint8_t>* state,
             std::vector<std::uint32_t>* blocker, std::vector<float>* expiry = nullptr) const;
};
inline constexpr std::uint32_t kBlockerFromEmitter = 0x80000000u;
// RayScene::BlockerCertificate's cap: a metre lasts 200 optimizer steps at the default top speed
// (0.05 m/s, Δt = 0.1 s), and widens the margins it assumes by a metre's worth of length.
inline constexpr double kCertificateCap = 1.0;

}  // namespace flashcov

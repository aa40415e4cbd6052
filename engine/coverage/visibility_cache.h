// The visibility cache of the optimizer's evaluations (Evaluator::Evaluate with
// EvaluateOptions::cache): the state of every (task point, sensor) pair, the origins it was
// cast from, and the known blockers with their certificates (occlusion/README.md, "Blockers
// and certificates"). engine/visibility_cache.cc holds what the evaluation does with it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "sensors/types.h"

namespace flashcov {

// A pair's byte in VisibilityCache::state.
enum class CachedVisibility : std::uint8_t { kUnknown = 0, kVisible = 1, kHidden = 2 };

// Visibility of (task point, sensor) pairs kept between evaluations (the optimizer): a
// visibility ray depends only on the ray origins, so a sensor whose receiver (and emitter)
// origin did not move needs no new rays. One byte per pair, a CachedVisibility.
struct VisibilityCache {
  std::vector<std::uint8_t> state;      // task point × sensor, row-major (CachedVisibility)
  std::vector<Vec3> receiver, emitter;  // the origins the entries were cast from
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
  // created with use_blockers and at most kMaxBlockerPairs pairs.
  std::vector<std::uint32_t> blocker;
  bool use_blockers = true;
  // Certificates (EvaluateOptions::certificates): for a pair whose blocker's re-check passed,
  // the length of its blocker origin's path (receiver_path, emitter_path) up to which the
  // blocker still hides it (RayScene::BlockerCertificate's ρ added to the path when it was
  // made; −∞ for none). An origin that travelled a path of length ℓ is within ℓ of where it
  // was, so while the path is shorter the re-check would pass. Reset with every new blocker.
  std::vector<float> expiry;  // per pair, with blocker
  // Per sensor, the length of the path of its receiver (emitter) origin over the evaluations
  // that recorded it (at least the sum of the distances between the origins recorded).
  std::vector<double> receiver_path, emitter_path;
  std::uint64_t certified = 0;  // pairs found hidden by their certificate in the last evaluation
  // Candidate pairs hidden by their blocker's re-check in the last evaluation. Every candidate
  // with a blocker and no state is re-checked before any ray, also those the search then does
  // not reach, so that a point's rays go in the same rounds however its hidden pairs were found.
  std::uint64_t confirmed = 0;
};
inline constexpr std::uint32_t kBlockerFromEmitter = 0x80000000u;
inline constexpr std::size_t kMaxBlockerPairs = std::size_t{1} << 26;  // 256 MiB of blockers
// RayScene::BlockerCertificate's cap: a metre lasts 200 optimizer steps at the default top speed
// (0.05 m/s, Δt = 0.1 s), and widens the margins it assumes by a metre's worth of length.
inline constexpr double kCertificateCap = 1.0;

}  // namespace flashcov

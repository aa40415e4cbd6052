#include "engine/coverage/visibility_cache.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine/base/parallel.h"
#include "engine/coverage/evaluator_block.h"

namespace flashcov {

std::size_t VisibilityCache::StoredPairs() const {
  std::size_t n = 0;
  for (const auto& b : blocks) n += b.size();
  return n;
}

std::size_t VisibilityCache::Bytes() const {
  std::size_t n = blocks.capacity() * sizeof(std::vector<CachedPair>);
  for (const auto& b : blocks) n += b.capacity() * sizeof(CachedPair);
  return n;
}

void VisibilityCache::Dense(const std::vector<std::uint32_t>& order,
                            std::vector<std::uint8_t>* state, std::vector<std::uint32_t>* blocker,
                            std::vector<float>* expiry) const {
  const std::size_t S = n_sensors;
  if (state) state->assign(n_points * S, 0);
  if (blocker) blocker->assign(n_points * S, kNoHit);
  if (expiry) expiry->assign(n_points * S, -std::numeric_limits<float>::infinity());
  for (std::size_t blk = 0; blk < blocks.size(); ++blk)
    for (const CachedPair& e : blocks[blk]) {
      const std::size_t pair = order[blk * kSumBlockSize + e.Point()] * S + e.Sensor();
      if (state) (*state)[pair] = static_cast<std::uint8_t>(e.State());
      if (blocker) (*blocker)[pair] = e.blocker;
      if (expiry) (*expiry)[pair] = e.expiry;
    }
}

namespace evaluator_internal {

namespace {

// The byte Scratch::cache_state holds for `v`.
constexpr std::uint8_t Byte(CachedVisibility v) {
  return static_cast<std::uint8_t>(v);
}

}  // namespace

CacheUse::CacheUse(VisibilityCache& cache, const std::vector<SensorRuntime>& rt,
                   std::size_t n_points, bool emitter_rays, const RayScene& rays,
                   double segment_margin, double max_abs_coord, bool certificates)
    : cache_(cache),
      rt_(rt),
      rays_(rays),
      margin_(segment_margin),
      max_abs_coord_(max_abs_coord),
      emitter_rays_(emitter_rays) {
  const std::size_t n_sensors = rt.size();
  valid_.assign(n_sensors, 0);
  exact_origin_.assign(n_sensors, 0);
  const bool fresh = cache_.n_points != n_points || cache_.n_sensors != n_sensors ||
                     cache_.blocks.size() != BlockCount(n_points, kBlockSize);
  if (fresh) {
    cache_.n_points = n_points;
    cache_.n_sensors = n_sensors;
    cache_.blocks.assign(BlockCount(n_points, kBlockSize), {});
    cache_.keeps_blockers = cache_.use_blockers && rays.triangle_count() < kBlockerFromEmitter;
    cache_.receiver.assign(n_sensors, Vec3::Constant(kInf));
    cache_.emitter.assign(n_sensors, Vec3::Constant(kInf));
    cache_.receiver_path.assign(n_sensors, 0.0);
    cache_.emitter_path.assign(n_sensors, 0.0);
  }
  // A path's length grows by at least the distance between the origins recorded: the norm
  // enlarged past its rounding (a norm's relative error is a few ulps, 2^-52 each: 2^-40
  // covers it with room), the sum rounded up.
  constexpr double kNormRoundingSlack = 0x1p-40;
  const auto walk = [](double& path, const Vec3& from, const Vec3& to) {
    path = std::nextafter(path + (to - from).norm() * (1 + kNormRoundingSlack), kInf);
  };
  for (std::size_t i = 0; i < n_sensors; ++i) {
    const bool same = cache_.receiver[i] == rt[i].frame.position &&
                      (!emitter_rays || cache_.emitter[i] == rt[i].emitter_origin);
    valid_[i] = !fresh && (same || cache_.reuse_stale);
    if (!valid_[i]) {
      if (!fresh) {
        walk(cache_.receiver_path[i], cache_.receiver[i], rt[i].frame.position);
        walk(cache_.emitter_path[i], cache_.emitter[i], rt[i].emitter_origin);
      }
      cache_.receiver[i] = rt[i].frame.position;
      cache_.emitter[i] = rt[i].emitter_origin;
    }
    // Certificates are made and read only from the origins the cache recorded.
    exact_origin_[i] = cache_.receiver[i] == rt[i].frame.position &&
                       (!emitter_rays || cache_.emitter[i] == rt[i].emitter_origin);
  }
  cache_.reused = 0;
  cache_.confirmed = 0;
  cache_.certified = 0;
  blockers_ = cache_.keeps_blockers;
  none_valid_ = std::none_of(valid_.begin(), valid_.end(), [](char v) { return v; });
  certify_ = blockers_ && certificates;
}

// The block's stored pairs of its active sensors, B × A into the scratch: a moved sensor's
// pairs lose their state (but keep their blockers, to be re-checked); a valid sensor's states
// stay, to be reused. The pairs of sensors culled for the block are dropped.
void CacheUse::LoadBlock(BlockState& b) {
  Scratch& sc = b.sc;
  const std::size_t nb = b.nb, S = b.S, A = sc.active.size();
  sc.cache_state.assign(nb * A, Byte(CachedVisibility::kUnknown));
  if (blockers_) {
    sc.cache_blocker.assign(nb * A, kNoHit);
    sc.cache_expiry.assign(nb * A, -kInfF);
  }
  sc.slot_of.assign(S, -1);
  for (std::size_t a = 0; a < A; ++a) sc.slot_of[sc.active[a]] = static_cast<std::int32_t>(a);
  for (const CachedPair& e : cache_.blocks[b.p0 / kBlockSize]) {
    const std::int32_t a = sc.slot_of[e.Sensor()];
    if (a < 0) continue;
    const std::size_t q = e.Point() * A + static_cast<std::size_t>(a);
    if (valid_[e.Sensor()]) sc.cache_state[q] = static_cast<std::uint8_t>(e.State());
    if (blockers_) sc.cache_blocker[q] = e.blocker, sc.cache_expiry[q] = e.expiry;
  }
  b.cached = sc.cache_state.data();
  b.cached_blocker = blockers_ ? sc.cache_blocker.data() : nullptr;
}

BlockCertificates CacheUse::Certificates(const BlockState& b) const {
  return BlockCertificates{b.sc.cache_expiry.data(),   b.sc.cache_blocker.data(),
                           b.sc.active.size(),         cache_.receiver_path.data(),
                           cache_.emitter_path.data(), exact_origin_.data()};
}

void CacheUse::Finish() {
  cache_.reused = reused_, cache_.confirmed = confirmed_, cache_.certified = certified_;
  cache_.far_blocks = far_blocks_;
}

// The valid sensors' states into the pairs' states, then the re-checks.
void CacheUse::ReadBlock(BlockState& b) {
  Scratch& sc = b.sc;
  const std::size_t nb = b.nb, A = b.A;
  std::uint64_t hits = 0;
  if (!none_valid_)
    for (std::size_t a = 0; a < A; ++a) {
      if (!valid_[sc.active[a]]) continue;
      for (std::size_t p = 0; p < nb; ++p) {
        const std::uint8_t c = b.cached[p * A + a];
        if (c != Byte(CachedVisibility::kUnknown))
          sc.state[p * A + a] = c == Byte(CachedVisibility::kVisible) ? kVisible : kHidden, ++hits;
      }
    }
  reused_ += hits;
  if (b.cached_blocker) RecheckKnownBlockers(b);
}

// A moved sensor's known blockers, re-checked before any ray (engine/README.md: a triangle that
// still crosses the pair's new segment well inside hides it): every candidate with a
// blocker and no state, by sensor slot, points in increasing order, the receiver's
// blockers as one run and then (with a baseline) the emitter's. A pair so confirmed is
// hidden before the search starts, which then asks rays only of pairs that need one: a
// point's k-th ray goes in the k-th round whatever blockers hid the candidates before
// it, so the rounds (and the batches Embree gets) do not depend on how a hidden pair
// was found hidden.
void CacheUse::RecheckKnownBlockers(BlockState& b) {
  Scratch& sc = b.sc;
  const std::size_t nb = b.nb, A = b.A;
  const std::uint32_t* const cached_blocker = b.cached_blocker;
  const std::vector<SensorRuntime>& rt = rt_;
  const double margin = margin_;
  sc.asked.resize(A * nb);
  std::fill(sc.n_asked.begin(), sc.n_asked.end(), 0u);
  for (std::size_t p = 0; p < nb; ++p)
    for (std::uint16_t r = 0; r < sc.ncand[p]; ++r) {
      const std::size_t a = sc.cand[p * A + r];
      if (sc.state[p * A + a] == kUnknown && cached_blocker[p * A + a] != kNoHit)
        sc.asked[a * nb + sc.n_asked[a]++] = static_cast<std::uint16_t>(p);
    }
  std::uint64_t block_confirmed = 0;
  for (std::size_t a = 0; a < A; ++a) {
    const std::uint16_t* run = &sc.asked[a * nb];
    const std::size_t run_length = sc.n_asked[a];
    if (run_length == 0) continue;
    const std::size_t i = sc.active[a];
    const bool two = emitter_rays_ && rt[i].has_baseline;
    sc.check_point.resize(run_length);
    sc.check_prim.resize(run_length);
    sc.check_crosses.resize(run_length);
    for (int from_emitter = 0; from_emitter < (two ? 2 : 1); ++from_emitter) {
      std::size_t n_checks = 0;
      for (std::size_t k = 0; k < run_length; ++k) {
        const std::uint32_t hint = cached_blocker[run[k] * A + a];
        if (((hint & kBlockerFromEmitter) != 0) != (from_emitter != 0)) continue;
        sc.check_point[n_checks] = run[k];
        sc.check_prim[n_checks++] = hint & ~kBlockerFromEmitter;
      }
      if (n_checks == 0) continue;
      const Vec3& origin = from_emitter ? rt[i].emitter_origin : rt[i].frame.position;
      BlockerRun check_run;
      std::copy_n(origin.data(), 3, check_run.from);
      static_assert(sizeof(Vec3) == 3 * sizeof(double));  // centroids as 3 doubles each
      check_run.targets = sc.centroid.data()->data();
      check_run.segment_margin = margin;
      check_run.max_abs_coord = max_abs_coord_;
      rays_.SegmentsCrossWellInside(check_run, sc.check_point.data(), sc.check_prim.data(),
                                    n_checks, sc.check_crosses.data());
      const double path = from_emitter ? cache_.emitter_path[i] : cache_.receiver_path[i];
      for (std::size_t c = 0; c < n_checks; ++c) {
        if (!sc.check_crosses[c]) continue;
        const std::size_t p = sc.check_point[c];
        sc.state[p * A + a] = kConfirmed;
        ++block_confirmed;
        if (certify_ && exact_origin_[i]) {
          const double rho =
              rays_.BlockerCertificate(check_run.from, sc.centroid[p].data(), sc.check_prim[c],
                                       margin, max_abs_coord_, kCertificateCap);
          sc.cache_expiry[p * A + a] = rho > 0 ? FloatBelow(path + rho) : -kInfF;
        }
      }
    }
  }
  b.confirmed += block_confirmed;
}

void CacheUse::RecordHidden(BlockState& b) {
  Scratch& sc = b.sc;
  const std::size_t A = b.A;
  std::uint32_t* const cached_blocker = b.cached_blocker;
  for (std::size_t s = 0; s < sc.segments.size(); ++s) {
    if (!sc.occluded[s]) continue;
    const std::uint32_t r = sc.segment_pair[s];
    const std::size_t q = RequestPoint(r) * A + RequestSlot(r);
    sc.state[q] = kHidden;
    cached_blocker[q] = sc.blocker[s] | sc.segment_origin[s];
    // A new blocker has no certificate yet. (A certificate that ran out stays out,
    // as paths only grow; this keeps one from outliving its blocker where a stale
    // step found a new one from an origin the cache did not record.)
    sc.cache_expiry[q] = -kInfF;
  }
}

// The states of a round's requests into the cache (a visible pair's blocker is dropped).
void CacheUse::WriteRound(BlockState& b) {
  const Scratch& sc = b.sc;
  const std::size_t nb = b.nb, A = b.A;
  std::uint8_t* const cached = b.cached;
  std::uint32_t* const cached_blocker = b.cached_blocker;
  for (std::size_t a = 0; a < A; ++a)
    for (std::size_t k = 0; k < sc.n_asked[a]; ++k) {
      const std::size_t p = sc.asked[a * nb + k], q = p * A + a;
      const bool visible = sc.state[q] == kVisible;
      cached[q] = Byte(visible ? CachedVisibility::kVisible : CachedVisibility::kHidden);
      if (cached_blocker && visible) cached_blocker[q] = kNoHit;
    }
}

// The cache stores the confirmed pairs the search reached, as it stores those it asked
// (a stale step reuses them): a point's candidates up to its best visible one (all of
// them without one), and with a geometrically covered pair every covered one (round 1).
void CacheUse::WriteConfirmed(BlockState& b) {
  const Scratch& sc = b.sc;
  const std::size_t nb = b.nb, A = b.A;
  if (b.confirmed > 0)
    for (std::size_t p = 0; p < nb; ++p) {
      const std::size_t nc = sc.ncand[p];
      const bool may_cover = sc.reason[p] == kReasonUnknown;
      for (std::size_t r = 0; r < nc; ++r) {
        const std::size_t a = sc.cand[p * A + r], q = p * A + a;
        if (sc.state[q] != kConfirmed) continue;
        if (r <= sc.cursor[p] || (may_cover && GeometricallyCovered(sc.gamma[q], sc.psi[q])))
          b.cached[q] = Byte(CachedVisibility::kHidden);
      }
    }
  confirmed_ += b.confirmed;
}

// The block's pairs that hold a state or a blocker, in (point, slot) order (slots in
// increasing sensor index): the block's new entry in the cache.
void CacheUse::StoreBlock(BlockState& b) {
  Scratch& sc = b.sc;
  const std::size_t nb = b.nb, A = b.A;
  std::vector<CachedPair>& out = sc.cache_pairs;
  out.clear();
  for (std::size_t p = 0; p < nb; ++p)
    for (std::size_t a = 0; a < A; ++a) {
      const std::size_t q = p * A + a;
      const std::uint8_t st = b.cached[q];
      const std::uint32_t blocker = b.cached_blocker ? b.cached_blocker[q] : kNoHit;
      if (st == Byte(CachedVisibility::kUnknown) && blocker == kNoHit) continue;
      out.push_back({CachedPair::Key(p, sc.active[a], static_cast<CachedVisibility>(st)), blocker,
                     b.cached_blocker ? sc.cache_expiry[q] : -kInfF});
    }
  // Into the cache at their own size (a block's pairs change little from step to step: its
  // memory is reused while it fits within an eighth).
  std::vector<CachedPair>& kept = cache_.blocks[b.p0 / kBlockSize];
  if (kept.capacity() < out.size() || kept.capacity() > out.size() + out.size() / 8 + 4)
    kept = std::vector<CachedPair>(out.begin(), out.end());
  else
    kept.assign(out.begin(), out.end());
}

const Vec3* CacheUse::BlockBox(std::size_t blk) const {
  return cache_.block_box.size() == 2 * cache_.blocks.size() ? &cache_.block_box[2 * blk] : nullptr;
}

void CacheUse::ClearBlock(std::size_t blk) {
  ++far_blocks_;
  std::vector<CachedPair>& kept = cache_.blocks[blk];
  // StoreBlock's sizing with no pair to keep.
  if (kept.capacity() > 4)
    kept = std::vector<CachedPair>();
  else
    kept.clear();
}

void CacheUse::MakeBlockBoxes(const TaskPoints& tp) {
  const std::size_t n_blocks = cache_.blocks.size();
  if (cache_.block_box.size() == 2 * n_blocks) return;
  cache_.block_box.assign(2 * n_blocks, Vec3::Zero());
  ParallelForBlocks(n_blocks, [&](std::size_t blk) {
    // CullSensors' box: the same minima and maxima of the same centroids.
    Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
    const std::size_t p0 = blk * kBlockSize, p1 = std::min(tp.size(), p0 + kBlockSize);
    for (std::size_t p = p0; p < p1; ++p) {
      const std::size_t t = tp.order[p];
      const Vec3 c(tp.cx[t], tp.cy[t], tp.cz[t]);
      lo = lo.cwiseMin(c);
      hi = hi.cwiseMax(c);
    }
    cache_.block_box[2 * blk] = lo;
    cache_.block_box[2 * blk + 1] = hi;
  });
}

}  // namespace evaluator_internal

}  // namespace flashcov

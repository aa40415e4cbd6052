// The ray-casting backend (Embree 3) behind a small interface: no Embree header leaves this
// folder (behind a pimpl, like Open3D's RaycastingScene). It answers batches; the engine
// decides how batches are spread over threads. Every call is thread-safe.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "sensors/types.h"

namespace flashcov {

enum class BuildQuality { kLow, kMedium, kHigh };

struct RaySceneOptions {
  BuildQuality quality = BuildQuality::kMedium;  // Embree's BVH build quality
  bool robust = true;  // RTC_SCENE_FLAG_ROBUST: watertight edges, no leaks between triangles
  int threads = 0;     // threads for the BVH build; 0 = all
};

// A segment from `org` along `dir` (unit length) up to distance `tfar`.
struct Segment {
  float org[3];
  float dir[3];
  float tfar;
};

// A ray for first-hit queries (`dir` need not be unit; t is in units of |dir|).
struct Ray {
  float org[3];
  float dir[3];
  float tfar;
};

inline constexpr std::uint32_t kNoHit = 0xFFFFFFFFu;

struct Hit {
  float t = 0;                  // distance along the ray, in units of |dir|
  std::uint32_t prim = kNoHit;  // triangle index, kNoHit when nothing was hit
  float u = 0, v = 0;           // barycentrics of the hit (Embree's: p = (1-u-v) v0 + u v1 + v v2)
  float ng[3] = {0, 0, 0};      // geometric normal (unnormalised, from the winding)
};

// The margins of a blocker's re-check (the engine's BlockerRecheckMargins states why) for a
// segment of length L from an origin whose largest |coordinate| is o, in scenes whose largest
// |coordinate| is R: end_gap = m L + g (g = BlockerGapConstant(R), m the segment margin of
// sensors/README.md, "Self-occlusion margin"), and margin = 64 ε max(R, o + L, 1) + 2 ε (max(R, o)
// + L), ε = 2^-23. Spelled out once here; the lanes of
// RayScene::SegmentsCrossWellInside(BlockerRun) make the same operations.
inline double BlockerGapConstant(double max_abs_coord) {
  return 32.0 * kFloatEpsilon * max_abs_coord / kGrazingCosFloor;
}
inline void BlockerMarginsOf(double length, double o, double segment_margin, double gap_constant,
                             double max_abs_coord, double& end_gap, double& margin) {
  end_gap = segment_margin * length + gap_constant;
  const double rounding = 2.0 * kFloatEpsilon * ((max_abs_coord < o ? o : max_abs_coord) + length);
  const double reach = o + length;
  const double largest = std::max(std::max(max_abs_coord, reach), 1.0);
  margin = 64.0 * kFloatEpsilon * largest + rounding;
}

// Re-checks of known blockers from one origin (one sensor's run of requests): query k is the
// segment from `from` toward the target targets[3 index[k] .. 3 index[k] + 3) against
// triangle prims[k], with BlockerMarginsOf's margins of its length.
struct BlockerRun {
  double from[3] = {0, 0, 0};
  const double* targets = nullptr;
  double segment_margin = 0;
  double max_abs_coord = 0;
};

class RayScene {
 public:
  // Builds a BVH over `triangle_count` triangles. The buffers are shared, not copied: they
  // must outlive the RayScene. `vertices` holds 3 floats per vertex (plus one float of
  // padding readable after the last vertex, as Embree reads 16 bytes).
  RayScene(const float* vertices, std::size_t vertex_count, const std::uint32_t* triangles,
           std::size_t triangle_count, const RaySceneOptions& options = {});
  ~RayScene();
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;

  // occluded[i] = 1 when a triangle meets segment i, else 0. Uses rtcOccluded1M over the
  // batch (callers order it for coherence).
  void Occluded(const Segment* segments, std::size_t count, std::uint8_t* occluded) const;
  // The same answers as Occluded, and for each occluded segment a triangle that meets it
  // (the first one Embree's traversal found; kNoHit for the others): a witness that
  // SegmentCrossesWellInside can re-check after the segment moved a little.
  void OccludedWithBlockers(const Segment* segments, std::size_t count, std::uint8_t* occluded,
                            std::uint32_t* blocker) const;
  // Whether segment `s` crosses triangle `prim` at least `margin` (metres, along the segment
  // and in the triangle's plane) inside the triangle's edges and the segment's ends, at an
  // angle of incidence whose cosine is at least 0.05 (the margin grows as 1/cos). Computed in
  // double from the float vertices and segment Embree sees: where it holds, Embree's
  // watertight test finds the hit too, so the segment is occluded without a traversal.
  bool SegmentCrossesWellInside(const Segment& s, std::uint32_t prim, double margin) const;
  // The same for the segment from `from` toward `to` (double, world frame of the BVH) that
  // stops `end_gap` metres or more short of `to`: no float segment needs to be built. The
  // caller's margin covers the float rounding of the segment Embree would be given.
  bool SegmentCrossesWellInside(const double from[3], const double to[3], double end_gap,
                                std::uint32_t prim, double margin) const;
  // A run of re-checks from one origin: crosses[k] (1 or 0) is
  // SegmentCrossesWellInside(run.from, target k, end_gap, prims[k], margin) with the margins of
  // BlockerMarginsOf, in the same IEEE operations in the same order, four queries at a time in
  // AVX2 lanes where the CPU has them (`lanes` false: one at a time, for tests), which make
  // the margins from the length they find anyway.
  void SegmentsCrossWellInside(const BlockerRun& run, const std::uint16_t* index,
                               const std::uint32_t* prims, std::size_t count, std::uint8_t* crosses,
                               bool lanes = true) const;
  // A certificate for a blocker that moving origins keep: the radius ρ (0 for none) of a ball
  // of origins around `from` from each of which the segment toward `to` crosses triangle `prim`
  // well inside as the re-check (SegmentCrossesWellInside with BlockerMarginsOf's margins, the
  // `segment_margin` (sensors/README.md, "Self-occlusion margin") and R = `max_abs_coord`)
  // requires, at most `cap`. Each condition of the re-check is a bound on the distance of the
  // origin o' to a fixed plane (T's, and the three through `to` and an edge of T), which moves by
  // at most |o' − o|; they are met with twice the margins of a segment up to `cap` longer, whose
  // excess outweighs the re-check's double rounding by orders of magnitude. Derivation in
  // occlusion.cc.
  double BlockerCertificate(const double from[3], const double to[3], std::uint32_t prim,
                            double segment_margin, double max_abs_coord, double cap) const;
  // The same through rtcOccluded1, one ray at a time (baseline for the benchmark).
  void OccludedSingle(const Segment* segments, std::size_t count, std::uint8_t* occluded) const;
  // First hit of each ray.
  void Intersect(const Ray* rays, std::size_t count, Hit* hits) const;
  // The first hit of each ray by a rule that does not depend on the BVH: among the hits that
  // count (the occlusion queries' rule, occlusion/README.md "Hits the BVH cannot cull"), the
  // smallest t, ties to the lowest triangle index (every hit at the nearest t is visited).
  // With a BVH over a subset of the triangles in their order, the answer is the whole set's
  // wherever the whole set's first hit is in the subset.
  void IntersectTiesToLowest(const Ray* rays, std::size_t count, Hit* hits) const;

  std::size_t triangle_count() const { return triangle_count_; }
  // Errors Embree reported through its callback (empty when none).
  std::string errors() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::size_t triangle_count_ = 0;
};

}  // namespace flashcov

// The ray-casting backend (Embree 3) behind a small interface: no Embree header leaves this
// folder (STYLE: Open3D's RaycastingScene behind a pimpl). It answers batches; the engine
// decides how batches are spread over threads. Every call is thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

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
  float t = 0;                   // distance along the ray, in units of |dir|
  std::uint32_t prim = kNoHit;   // triangle index, kNoHit when nothing was hit
  float u = 0, v = 0;            // barycentrics of the hit (Embree's: p = (1-u-v) v0 + u v1 + v v2)
  float ng[3] = {0, 0, 0};       // geometric normal (unnormalised, from the winding)
};

// One re-check of a known blocker (RayScene::SegmentsCrossWellInside): the segment from
// `from` toward `to` that stops `end_gap` metres short of it, against triangle `prim`.
struct BlockerQuery {
  double from[3];
  double to[3];
  double end_gap;
  double margin;
  std::uint32_t prim;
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
  // SegmentCrossesWellInside(q.from, q.to, q.end_gap, q.prim, q.margin) of each query, into
  // crosses[k] (1 or 0): the same IEEE operations in the same order, four queries at a time
  // in AVX2 lanes where the CPU has them (`lanes` false: one at a time, for tests).
  void SegmentsCrossWellInside(const BlockerQuery* queries, std::size_t count,
                               std::uint8_t* crosses, bool lanes = true) const;
  // The same through rtcOccluded1, one ray at a time (baseline for the benchmark).
  void OccludedSingle(const Segment* segments, std::size_t count, std::uint8_t* occluded) const;
  // First hit of each ray.
  void Intersect(const Ray* rays, std::size_t count, Hit* hits) const;

  std::size_t triangle_count() const { return triangle_count_; }
  // Errors Embree reported through its callback (empty when none).
  std::string errors() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::size_t triangle_count_ = 0;
};

}  // namespace flashcov

#include "occlusion/occlusion.h"

#include <embree3/rtcore.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>

#include "sensors/simd.h"

namespace flashcov {

namespace {

// Debian's Embree is built with ray masks: a ray with mask 0 silently hits nothing.
constexpr unsigned kAllMask = 0xFFFFFFFFu;
constexpr std::size_t kStreamChunk = 256;  // rays per rtcOccluded1M call (stack buffer)

}  // namespace

struct RayScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  const float* vertices = nullptr;  // shared with Embree
  const std::uint32_t* triangles = nullptr;
  mutable std::mutex error_mutex;
  std::string errors;  // recorded by the callback, never thrown across C

  static void OnError(void* user, RTCError code, const char* message) {
    auto* self = static_cast<Impl*>(user);
    std::lock_guard<std::mutex> lock(self->error_mutex);
    if (!self->errors.empty()) self->errors += "; ";
    self->errors +=
        "embree error " + std::to_string(static_cast<int>(code)) + ": " + (message ? message : "");
  }
};

RayScene::RayScene(const float* vertices, std::size_t vertex_count, const std::uint32_t* triangles,
                   std::size_t triangle_count, const RaySceneOptions& options)
    : impl_(std::make_unique<Impl>()), triangle_count_(triangle_count) {
  const std::string config =
      options.threads > 0 ? "threads=" + std::to_string(options.threads) : std::string();
  impl_->device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!impl_->device) throw std::runtime_error("cannot create the Embree device");
  rtcSetDeviceErrorFunction(impl_->device, &Impl::OnError, impl_.get());

  impl_->vertices = vertices;
  impl_->triangles = triangles;
  impl_->scene = rtcNewScene(impl_->device);
  // The context filter serves the occlusion queries (FilterHits); Intersect passes none.
  rtcSetSceneFlags(
      impl_->scene,
      static_cast<RTCSceneFlags>((options.robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE) |
                                 RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION));
  const RTCBuildQuality quality = options.quality == BuildQuality::kLow ? RTC_BUILD_QUALITY_LOW
                                  : options.quality == BuildQuality::kHigh
                                      ? RTC_BUILD_QUALITY_HIGH
                                      : RTC_BUILD_QUALITY_MEDIUM;
  rtcSetSceneBuildQuality(impl_->scene, quality);

  RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetGeometryBuildQuality(geom, quality);
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, vertices, 0,
                             3 * sizeof(float), vertex_count);
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, triangles, 0,
                             3 * sizeof(std::uint32_t), triangle_count);
  rtcSetGeometryMask(geom, kAllMask);
  rtcCommitGeometry(geom);
  rtcAttachGeometry(impl_->scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(impl_->scene);
  if (!impl_->errors.empty()) {
    const std::string e = impl_->errors;
    rtcReleaseScene(impl_->scene);
    rtcReleaseDevice(impl_->device);
    impl_->scene = nullptr;
    impl_->device = nullptr;
    throw std::runtime_error("building the ray-tracing scene failed: " + e);
  }
}

RayScene::~RayScene() {
  if (impl_->scene) rtcReleaseScene(impl_->scene);
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

std::string RayScene::errors() const {
  std::lock_guard<std::mutex> lock(impl_->error_mutex);
  return impl_->errors;
}

namespace {

inline void FillRay(RTCRay& r, const float* org, const float* dir, float tfar) {
  r.org_x = org[0], r.org_y = org[1], r.org_z = org[2];
  r.dir_x = dir[0], r.dir_y = dir[1], r.dir_z = dir[2];
  r.tnear = 0.0f;
  r.tfar = tfar;
  r.time = 0.0f;
  r.mask = kAllMask;
  r.id = 0;
  r.flags = 0;
}

}  // namespace

namespace {

// The context of an occlusion query: Embree passes the context it was given to the filter, so
// the filter finds the segments, the mesh and the blocker array (or null) behind it; ray ids
// index the segments.
struct OcclusionContext {
  RTCIntersectContext base;
  const Segment* segments;
  const float* vertices;
  const std::uint32_t* triangles;
  std::uint32_t* blocker;
};

// Whether a hit on triangle `prim` by segment `s` counts (occlusion/README.md, "Hits the BVH
// cannot cull"): the slab test of Embree's node traversal passes for the triangle's own box over
// [0, tfar], a direction component below 1e-18 taken as +1e-18 as the traversal takes it, in
// double with a slack of 2^-24 each side (the robust traversal's is 2^-22, the rest covering its
// float rounding). Every node holding the triangle has a box around that one and passes too, so
// a hit that counts is met in any BVH over any set of triangles holding it, and the answer does
// not depend on the BVH.
bool HitCounts(const OcclusionContext& c, const Segment& s, std::uint32_t prim) {
  const std::uint32_t* t = c.triangles + 3 * static_cast<std::size_t>(prim);
  double near = 0.0, far = s.tfar;
  for (int k = 0; k < 3; ++k) {
    const float a = c.vertices[3 * t[0] + k], b = c.vertices[3 * t[1] + k],
                e = c.vertices[3 * t[2] + k];
    const double lo = std::min(a, std::min(b, e)), hi = std::max(a, std::max(b, e));
    const double d = std::abs(s.dir[k]) < 1e-18f ? 1e-18 : double(s.dir[k]);
    const double t0 = (lo - s.org[k]) / d, t1 = (hi - s.org[k]) / d;
    near = std::max(near, std::min(t0, t1));
    far = std::min(far, std::max(t0, t1));
  }
  return near * (1.0 - 0x1p-24) <= far * (1.0 + 0x1p-24);
}

// Rejects the hits that do not count (HitCounts) and records the triangle of those that do.
void FilterHits(const RTCFilterFunctionNArguments* args) {
  const auto* context = reinterpret_cast<const OcclusionContext*>(args->context);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    const unsigned id = RTCRayN_id(args->ray, args->N, i);
    const std::uint32_t prim = RTCHitN_primID(args->hit, args->N, i);
    if (!HitCounts(*context, context->segments[id], prim)) {
      args->valid[i] = 0;
      continue;
    }
    if (context->blocker) context->blocker[id] = prim;
  }
}

// Occluded and OccludedWithBlockers (`blocker` null for the former): rtcOccluded1M over
// chunks of kStreamChunk coherent rays.
void OccludedStream(RTCScene scene, const float* vertices, const std::uint32_t* triangles,
                    const Segment* segments, std::size_t count, std::uint8_t* occluded,
                    std::uint32_t* blocker) {
  OcclusionContext context;
  rtcInitIntersectContext(&context.base);
  context.base.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  context.base.filter = &FilterHits;
  context.vertices = vertices;
  context.triangles = triangles;
  context.blocker = nullptr;
  RTCRay rays[kStreamChunk];
  for (std::size_t start = 0; start < count; start += kStreamChunk) {
    const std::size_t n = std::min(kStreamChunk, count - start);
    for (std::size_t i = 0; i < n; ++i) {
      const Segment& s = segments[start + i];
      FillRay(rays[i], s.org, s.dir, s.tfar);
      rays[i].id = static_cast<unsigned>(i);
    }
    context.segments = segments + start;
    if (blocker) {
      std::fill(blocker + start, blocker + start + n, kNoHit);
      context.blocker = blocker + start;
    }
    rtcOccluded1M(scene, &context.base, rays, static_cast<unsigned>(n), sizeof(RTCRay));
    // Embree sets tfar to -inf for an occluded ray.
    for (std::size_t i = 0; i < n; ++i) {
      occluded[start + i] = rays[i].tfar < 0.0f ? 1 : 0;
      if (blocker && !occluded[start + i]) blocker[start + i] = kNoHit;
    }
  }
}

}  // namespace

void RayScene::Occluded(const Segment* segments, std::size_t count, std::uint8_t* occluded) const {
  OccludedStream(impl_->scene, impl_->vertices, impl_->triangles, segments, count, occluded,
                 nullptr);
}

void RayScene::OccludedWithBlockers(const Segment* segments, std::size_t count,
                                    std::uint8_t* occluded, std::uint32_t* blocker) const {
  OccludedStream(impl_->scene, impl_->vertices, impl_->triangles, segments, count, occluded,
                 blocker);
}

bool RayScene::SegmentCrossesWellInside(const double from[3], const double to[3], double end_gap,
                                        std::uint32_t prim, double margin) const {
  if (prim >= triangle_count_) return false;
  const std::uint32_t* tri = impl_->triangles + 3 * static_cast<std::size_t>(prim);
  double v[3][3];
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j) v[k][j] = impl_->vertices[3 * static_cast<std::size_t>(tri[k]) + j];
  const double* o = from;
  const double d[3] = {to[0] - o[0], to[1] - o[1], to[2] - o[2]};  // x(u) = o + u d, u ∈ [0, 1]
  const double e1[3] = {v[1][0] - v[0][0], v[1][1] - v[0][1], v[1][2] - v[0][2]};
  const double e2[3] = {v[2][0] - v[0][0], v[2][1] - v[0][1], v[2][2] - v[0][2]};
  const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                       e1[0] * e2[1] - e1[1] * e2[0]};
  const double nn = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
  const double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
  const double denom = n[0] * d[0] + n[1] * d[1] + n[2] * d[2];
  // cos of the incidence angle = |denom| / (|n| |d|) ≥ 0.05, in squares (no root, no division).
  if (!(denom * denom >= kGrazingCosFloor * kGrazingCosFloor * nn * dd)) return false;
  const double inv = 1.0 / denom;
  // The crossing point x = o + u d, t = u L metres from `from`; the margin grows as 1 / cos:
  // m = margin |n| L / |denom|.
  const double u =
      (n[0] * (v[0][0] - o[0]) + n[1] * (v[0][1] - o[1]) + n[2] * (v[0][2] - o[2])) * inv;
  const double length = std::sqrt(dd);
  const double t = u * length;
  const double m = margin * std::sqrt(nn) * length * std::abs(inv);
  if (!(t >= m && t <= length - end_gap - m)) return false;
  const double x[3] = {o[0] + u * d[0], o[1] + u * d[1], o[2] + u * d[2]};
  // Distance of x from each edge line in the plane, (e × (x − p))·n / (|e| |n|) ≥ m, in squares.
  const double m2_nn = m * m * nn;
  for (int k = 0; k < 3; ++k) {
    const double* p = v[k];
    const double* q = v[(k + 1) % 3];
    const double e[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]};
    const double w[3] = {x[0] - p[0], x[1] - p[1], x[2] - p[2]};
    const double c[3] = {e[1] * w[2] - e[2] * w[1], e[2] * w[0] - e[0] * w[2],
                         e[0] * w[1] - e[1] * w[0]};
    const double inside = c[0] * n[0] + c[1] * n[1] + c[2] * n[2];
    const double ee = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
    if (!(inside > 0 && inside * inside >= m2_nn * ee)) return false;
  }
  return true;
}

namespace {

#ifdef FLASHCOV_X86_SIMD
#define FLASHCOV_AVX2 __attribute__((target("avx2"))) inline
FLASHCOV_AVX2 __m256d sub(__m256d a, __m256d b) {
  return _mm256_sub_pd(a, b);
}
FLASHCOV_AVX2 __m256d mul(__m256d a, __m256d b) {
  return _mm256_mul_pd(a, b);
}
FLASHCOV_AVX2 __m256d add(__m256d a, __m256d b) {
  return _mm256_add_pd(a, b);
}
// ((a0 b0 + a1 b1) + a2 b2), the scalar code's order.
FLASHCOV_AVX2 __m256d dot(const __m256d* a, const __m256d* b) {
  return add(add(mul(a[0], b[0]), mul(a[1], b[1])), mul(a[2], b[2]));
}
FLASHCOV_AVX2 void cross(const __m256d* a, const __m256d* b, __m256d* c) {
  c[0] = sub(mul(a[1], b[2]), mul(a[2], b[1]));
  c[1] = sub(mul(a[2], b[0]), mul(a[0], b[2]));
  c[2] = sub(mul(a[0], b[1]), mul(a[1], b[0]));
}
#undef FLASHCOV_AVX2

// The margins of a run's lanes (BlockerMarginsOf), broadcast.
struct RunLanes {
  __m256d segment_margin, gap_constant, max_abs_coord, o, one, c2, c64;
};

// SegmentCrossesWellInside of four lanes: triangle vertices vv (vertex, coordinate), origins
// oo and targets tt, the margins computed from each lane's length as BlockerMarginsOf does.
// Every early return of the scalar code becomes a mask, and each operation is the scalar one
// (no contraction: -ffp-contract=off and explicit intrinsics), so the answers are its bits.
// Returns the lanes' answers as a 4-bit mask.
__attribute__((target("avx2"))) inline int CrossLanes(const __m256d (&vv)[3][3],
                                                      const __m256d (&oo)[3],
                                                      const __m256d (&tt)[3], const RunLanes& run) {
  __m256d d[3], e1[3], e2[3], n[3];
  for (int c = 0; c < 3; ++c) {
    d[c] = sub(tt[c], oo[c]);
    e1[c] = sub(vv[1][c], vv[0][c]);
    e2[c] = sub(vv[2][c], vv[0][c]);
  }
  cross(e1, e2, n);
  const __m256d nn = dot(n, n), dd = dot(d, d), denom = dot(n, d);
  constexpr double kCos2 = kGrazingCosFloor * kGrazingCosFloor;
  __m256d ok =
      _mm256_cmp_pd(mul(denom, denom), mul(mul(_mm256_set1_pd(kCos2), nn), dd), _CMP_GE_OQ);
  const __m256d inv = _mm256_div_pd(_mm256_set1_pd(1.0), denom);
  __m256d ov[3];
  for (int c = 0; c < 3; ++c) ov[c] = sub(vv[0][c], oo[c]);
  const __m256d u = mul(dot(n, ov), inv);
  const __m256d length = _mm256_sqrt_pd(dd);
  // BlockerMarginsOf, operation for operation (the max of non-NaN values is the same; with a
  // NaN length both give a NaN margin, and the answer no).
  const __m256d gap = add(mul(run.segment_margin, length), run.gap_constant);
  const __m256d rounding = mul(run.c2, add(_mm256_max_pd(run.max_abs_coord, run.o), length));
  const __m256d largest =
      _mm256_max_pd(_mm256_max_pd(run.max_abs_coord, add(run.o, length)), run.one);
  const __m256d margin = add(mul(run.c64, largest), rounding);
  const __m256d t = mul(u, length);
  const __m256d abs_inv = _mm256_andnot_pd(_mm256_set1_pd(-0.0), inv);
  const __m256d m = mul(mul(mul(margin, _mm256_sqrt_pd(nn)), length), abs_inv);
  ok = _mm256_and_pd(ok, _mm256_cmp_pd(t, m, _CMP_GE_OQ));
  ok = _mm256_and_pd(ok, _mm256_cmp_pd(t, sub(sub(length, gap), m), _CMP_LE_OQ));
  __m256d x[3];
  for (int c = 0; c < 3; ++c) x[c] = add(oo[c], mul(u, d[c]));
  const __m256d m2_nn = mul(mul(m, m), nn);
  for (int k = 0; k < 3; ++k) {
    __m256d e[3], w[3], c[3];
    for (int i = 0; i < 3; ++i) {
      e[i] = sub(vv[(k + 1) % 3][i], vv[k][i]);
      w[i] = sub(x[i], vv[k][i]);
    }
    cross(e, w, c);
    const __m256d inside = dot(c, n), ee = dot(e, e);
    ok = _mm256_and_pd(ok, _mm256_cmp_pd(inside, _mm256_setzero_pd(), _CMP_GT_OQ));
    ok = _mm256_and_pd(ok, _mm256_cmp_pd(mul(inside, inside), mul(m2_nn, ee), _CMP_GE_OQ));
  }
  return _mm256_movemask_pd(ok);
}

// Four lanes' rows (x, y, z, w) as the coordinates x, y, z of the four lanes (a 4 × 4
// transpose without its w row).
__attribute__((target("avx2"))) inline void TransposeRows(__m256d r0, __m256d r1, __m256d r2,
                                                          __m256d r3, __m256d (&out)[3]) {
  const __m256d t0 = _mm256_unpacklo_pd(r0, r1);  // x0 x1 z0 z1
  const __m256d t1 = _mm256_unpackhi_pd(r0, r1);  // y0 y1 w0 w1
  const __m256d t2 = _mm256_unpacklo_pd(r2, r3);  // x2 x3 z2 z3
  const __m256d t3 = _mm256_unpackhi_pd(r2, r3);  // y2 y3 w2 w3
  out[0] = _mm256_permute2f128_pd(t0, t2, 0x20);
  out[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
  out[2] = _mm256_permute2f128_pd(t0, t2, 0x31);
}

// SegmentCrossesWellInside for a run of re-checks from one origin, queries [0, count) four at
// a time, returning how many it did (a multiple of four); the margins are computed in the
// lanes. The lanes' vertices and targets are loaded as rows and transposed in registers
// (storing them lane by lane and loading them whole stalled on every load: the stores do not
// forward).
// A vertex row reads four floats, the fourth the next vertex's x or, after the last vertex,
// the padding the constructor requires; the conversions to double are exact, so the bits are
// those of the scalar code.
__attribute__((target("avx2"))) std::size_t CrossWellInsideRunAvx2(
    const float* vertices, const std::uint32_t* triangles, std::size_t triangle_count,
    const BlockerRun& run, double o, const std::uint16_t* index, const std::uint32_t* prims,
    std::size_t count, std::uint8_t* crosses) {
  const RunLanes lanes{_mm256_set1_pd(run.segment_margin),
                       _mm256_set1_pd(BlockerGapConstant(run.max_abs_coord)),
                       _mm256_set1_pd(run.max_abs_coord),
                       _mm256_set1_pd(o),
                       _mm256_set1_pd(1.0),
                       _mm256_set1_pd(2.0 * kFloatEpsilon),
                       _mm256_set1_pd(64.0 * kFloatEpsilon)};
  static constexpr float kNoVertex[4] = {0, 0, 0, 0};
  const __m256i xyz = _mm256_set_epi64x(0, -1, -1, -1);  // a target's three doubles
  __m256d oo[3];
  for (int c = 0; c < 3; ++c) oo[c] = _mm256_set1_pd(run.from[c]);
  std::size_t j = 0;
  for (; j + 4 <= count; j += 4) {
    const float* corner[4][3];
    int known = 0;  // lanes whose triangle exists
    for (int l = 0; l < 4; ++l) {
      const std::uint32_t prim = prims[j + l];
      const bool ok = prim < triangle_count;
      known |= ok << l;
      for (int k = 0; k < 3; ++k)
        corner[l][k] = ok ? vertices + 3 * static_cast<std::size_t>(
                                               triangles[3 * static_cast<std::size_t>(prim) + k])
                          : kNoVertex;
    }
    __m256d vv[3][3], tt[3];
    for (int k = 0; k < 3; ++k)
      TransposeRows(_mm256_cvtps_pd(_mm_loadu_ps(corner[0][k])),
                    _mm256_cvtps_pd(_mm_loadu_ps(corner[1][k])),
                    _mm256_cvtps_pd(_mm_loadu_ps(corner[2][k])),
                    _mm256_cvtps_pd(_mm_loadu_ps(corner[3][k])), vv[k]);
    const double* target[4];
    for (int l = 0; l < 4; ++l)
      target[l] = run.targets + 3 * static_cast<std::size_t>(index[j + l]);
    TransposeRows(_mm256_maskload_pd(target[0], xyz), _mm256_maskload_pd(target[1], xyz),
                  _mm256_maskload_pd(target[2], xyz), _mm256_maskload_pd(target[3], xyz), tt);
    const int mask = CrossLanes(vv, oo, tt, lanes) & known;
    for (int l = 0; l < 4; ++l) crosses[j + l] = static_cast<std::uint8_t>((mask >> l) & 1);
  }
  _mm256_zeroupper();
  return j;
}
#endif

}  // namespace

void RayScene::SegmentsCrossWellInside(const BlockerRun& run, const std::uint16_t* index,
                                       const std::uint32_t* prims, std::size_t count,
                                       std::uint8_t* crosses, bool lanes) const {
  const double o = std::max({std::abs(run.from[0]), std::abs(run.from[1]), std::abs(run.from[2])});
  std::size_t j = 0;
#ifdef FLASHCOV_X86_SIMD
  static const bool avx2 = BestSimdLevel() >= SimdLevel::kAvx2;
  if (lanes && avx2)
    j = CrossWellInsideRunAvx2(impl_->vertices, impl_->triangles, triangle_count_, run, o, index,
                               prims, count, crosses);
#else
  (void)lanes;
#endif
  const double gap_constant = BlockerGapConstant(run.max_abs_coord);
  for (; j < count; ++j) {
    const double* to = run.targets + 3 * static_cast<std::size_t>(index[j]);
    const double d[3] = {to[0] - run.from[0], to[1] - run.from[1], to[2] - run.from[2]};
    const double length = std::sqrt((d[0] * d[0] + d[1] * d[1]) + d[2] * d[2]);
    double end_gap, margin;
    BlockerMarginsOf(length, o, run.segment_margin, gap_constant, run.max_abs_coord, end_gap,
                     margin);
    crosses[j] = SegmentCrossesWellInside(run.from, to, end_gap, prims[j], margin) ? 1 : 0;
  }
}

// For an origin o' within ρ ≤ cap of o, target p, triangle T (unit normal n̂ of e1 × e2 and
// h(x) = n̂·(x − v0)): with L' = |p − o'| and cos' = |n̂·(p − o')| / L', the re-check's
// crossing lies t' = |h(o')| / cos' from o' and L' − t' = |h(p)| / cos' from p when o' and p
// lie on opposite sides of T's plane, and its margin is m' = margin' / cos'. Its conditions:
//   cos' ≥ 0.05:           |h(p)| + |h(o')| ≥ 0.05 L'            (|n̂·(p − o')| = |h(p)| + |h(o')|)
//   t' ≥ m':               |h(o')| ≥ margin'
//   t' ≤ L' − gap' − m':   |h(p)| ≥ gap' cos' + margin', implied by |h(p)| ≥ gap' + margin'
//   inside edge k by m':   σ_k(o') ≥ margin' L' / r_k
// where σ_k is the signed distance to the plane through p and edge k (positive on T's side;
// along the line from p it grows linearly, so the crossing's in-plane distance to the edge is
// σ_k(o') r_k / (L' cos'), r_k = the distance from p to edge k's line). Every distance to a
// plane changes by at most ρ, L' ≤ L + cap and |o'|∞ ≤ |o|∞ + cap, so margin' ≤ M and gap' ≤
// G, the margins at length L + cap from |o|∞ + cap. ρ is the least of cap and what each
// condition leaves with 2 M for margin' and 0.051 for 0.05.
// The certificate's cos condition keeps 0.001 above the re-check's floor: a slack for the
// rounding of the re-check's own test. (1 + 0.051 is 1.051 exactly in double.)
constexpr double kCertificateCosFloor = 0.051;

double RayScene::BlockerCertificate(const double from[3], const double to[3], std::uint32_t prim,
                                    double segment_margin, double max_abs_coord, double cap) const {
  if (prim >= triangle_count_ || !(cap > 0)) return 0;
  const std::uint32_t* tri = impl_->triangles + 3 * static_cast<std::size_t>(prim);
  Eigen::Vector3d v[3];
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j) v[k][j] = impl_->vertices[3 * static_cast<std::size_t>(tri[k]) + j];
  const Eigen::Vector3d o(from[0], from[1], from[2]), p(to[0], to[1], to[2]);
  const Eigen::Vector3d normal = (v[1] - v[0]).cross(v[2] - v[0]);
  const double nn = normal.norm();
  if (!(nn > 0)) return 0;
  const Eigen::Vector3d nh = normal / nn;
  const double hp = nh.dot(p - v[0]), ho = nh.dot(o - v[0]);
  if (!(hp != 0) || !(hp > 0 ? ho < 0 : ho > 0)) return 0;  // the plane between them
  const double length = (p - o).norm();
  const double o_inf = o.cwiseAbs().maxCoeff();
  double gap, margin;
  BlockerMarginsOf(length + cap, o_inf + cap, segment_margin, BlockerGapConstant(max_abs_coord),
                   max_abs_coord, gap, margin);
  if (!(std::abs(hp) >= gap + 2 * margin)) return 0;
  double rho = cap;
  const auto at_most = [&rho](double x) { rho = x >= rho ? rho : x; };  // a NaN x: NaN
  at_most(std::abs(ho) - 2 * margin);
  at_most((std::abs(hp) + std::abs(ho) - kCertificateCosFloor * length) /
          (1 + kCertificateCosFloor));
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d& a = v[k];
    const Eigen::Vector3d& b = v[(k + 1) % 3];
    const Eigen::Vector3d& c = v[(k + 2) % 3];
    Eigen::Vector3d side = (a - p).cross(b - p);  // the plane through p and edge k
    const double side_norm = side.norm();
    const double edge = (b - a).norm();
    if (!(side_norm > 0) || !(edge > 0)) return 0;
    side /= side_norm;
    if (side.dot(c - p) < 0) side = -side;  // positive on T's side
    const double r = (b - a).cross(p - a).norm() / edge;
    if (!(r > 0)) return 0;
    at_most(side.dot(o - p) - 2 * margin * (length + cap) / r);
  }
  return rho > 0 ? rho : 0;  // NaN: none
}

bool RayScene::SegmentCrossesWellInside(const Segment& s, std::uint32_t prim, double margin) const {
  const double from[3] = {s.org[0], s.org[1], s.org[2]};
  const double to[3] = {from[0] + double(s.dir[0]) * s.tfar, from[1] + double(s.dir[1]) * s.tfar,
                        from[2] + double(s.dir[2]) * s.tfar};
  return SegmentCrossesWellInside(from, to, 0.0, prim, margin);
}

void RayScene::OccludedSingle(const Segment* segments, std::size_t count,
                              std::uint8_t* occluded) const {
  OcclusionContext context;
  rtcInitIntersectContext(&context.base);
  context.base.filter = &FilterHits;
  context.vertices = impl_->vertices;
  context.triangles = impl_->triangles;
  context.blocker = nullptr;
  for (std::size_t i = 0; i < count; ++i) {
    RTCRay r;
    FillRay(r, segments[i].org, segments[i].dir, segments[i].tfar);
    context.segments = segments + i;
    rtcOccluded1(impl_->scene, &context.base, &r);
    occluded[i] = r.tfar < 0.0f ? 1 : 0;
  }
}

namespace {

// Lane i of a packet of eight first-hit queries: ray `r`, its id i, no hit yet.
void FillLane(RTCRayHit8& rh, std::size_t i, const Ray& r) {
  rh.ray.org_x[i] = r.org[0], rh.ray.org_y[i] = r.org[1], rh.ray.org_z[i] = r.org[2];
  rh.ray.dir_x[i] = r.dir[0], rh.ray.dir_y[i] = r.dir[1], rh.ray.dir_z[i] = r.dir[2];
  rh.ray.tnear[i] = 0.0f;
  rh.ray.tfar[i] = r.tfar;
  rh.ray.time[i] = 0.0f;
  rh.ray.mask[i] = kAllMask;
  rh.ray.id[i] = static_cast<unsigned>(i);
  rh.ray.flags[i] = 0;
  rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID[i] = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
}

}  // namespace

void RayScene::Intersect(const Ray* rays, std::size_t count, Hit* hits) const {
  // Packets of eight consecutive rays (a map's neighbouring pixels: coherent) through
  // rtcIntersect8, the last one partly valid.
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  constexpr std::size_t kLanes = 8;
  for (std::size_t start = 0; start < count; start += kLanes) {
    const std::size_t n = std::min(kLanes, count - start);
    alignas(32) int valid[kLanes];
    alignas(32) RTCRayHit8 rh;
    for (std::size_t i = 0; i < kLanes; ++i) {
      const Ray& r = rays[start + std::min(i, n - 1)];
      valid[i] = i < n ? -1 : 0;
      FillLane(rh, i, r);
    }
    rtcIntersect8(valid, impl_->scene, &context, &rh);
    for (std::size_t i = 0; i < n; ++i) {
      Hit& h = hits[start + i];
      if (rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) {
        h = Hit{};
        continue;
      }
      h.t = rh.ray.tfar[i];
      h.prim = rh.hit.primID[i];
      h.u = rh.hit.u[i];
      h.v = rh.hit.v[i];
      h.ng[0] = rh.hit.Ng_x[i], h.ng[1] = rh.hit.Ng_y[i], h.ng[2] = rh.hit.Ng_z[i];
    }
  }
}

namespace {

// The context of IntersectTiesToLowest: the packet's rays, the mesh, and per lane the best hit
// that counts so far.
struct NearestContext {
  RTCIntersectContext base;
  OcclusionContext counts;  // its segments: the packet's rays as segments
  Hit* best;
};

// Records a hit that counts when it beats the lane's best (t, then triangle) and rejects the
// others. An accepted hit leaves the ray's tfar one float beyond its t (Embree lets a filter
// set it), so that the traversal still meets every hit at that t but none farther.
void FilterNearest(const RTCFilterFunctionNArguments* args) {
  const auto* context = reinterpret_cast<const NearestContext*>(args->context);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    args->valid[i] = 0;
    const unsigned id = RTCRayN_id(args->ray, args->N, i);
    const std::uint32_t prim = RTCHitN_primID(args->hit, args->N, i);
    if (!HitCounts(context->counts, context->counts.segments[id], prim)) continue;
    float& tfar = RTCRayN_tfar(args->ray, args->N, i);
    const float t = tfar;  // the candidate's distance
    Hit& b = context->best[id];
    if (b.prim != kNoHit && (t > b.t || (t == b.t && prim >= b.prim))) continue;
    args->valid[i] = -1;
    tfar = std::nextafter(t, std::numeric_limits<float>::infinity());
    b.t = t;
    b.prim = prim;
    b.u = RTCHitN_u(args->hit, args->N, i);
    b.v = RTCHitN_v(args->hit, args->N, i);
    b.ng[0] = RTCHitN_Ng_x(args->hit, args->N, i);
    b.ng[1] = RTCHitN_Ng_y(args->hit, args->N, i);
    b.ng[2] = RTCHitN_Ng_z(args->hit, args->N, i);
  }
}

}  // namespace

void RayScene::IntersectTiesToLowest(const Ray* rays, std::size_t count, Hit* hits) const {
  // Packets of eight as Intersect; each ray is also the segment HitCounts tests.
  NearestContext context;
  rtcInitIntersectContext(&context.base);
  context.base.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  context.base.filter = &FilterNearest;
  context.counts.vertices = impl_->vertices;
  context.counts.triangles = impl_->triangles;
  context.counts.blocker = nullptr;
  constexpr std::size_t kLanes = 8;
  Segment segments[kLanes];
  context.counts.segments = segments;
  for (std::size_t start = 0; start < count; start += kLanes) {
    const std::size_t n = std::min(kLanes, count - start);
    alignas(32) int valid[kLanes];
    alignas(32) RTCRayHit8 rh;
    context.best = hits + start;
    for (std::size_t i = 0; i < kLanes; ++i) {
      const Ray& r = rays[start + std::min(i, n - 1)];
      valid[i] = i < n ? -1 : 0;
      for (int k = 0; k < 3; ++k) segments[i].org[k] = r.org[k], segments[i].dir[k] = r.dir[k];
      segments[i].tfar = r.tfar;
      if (i < n) hits[start + i] = Hit{};
      FillLane(rh, i, r);
    }
    rtcIntersect8(valid, impl_->scene, &context.base, &rh);
  }
}

}  // namespace flashcov

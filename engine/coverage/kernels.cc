// The SIMD kernels of the evaluator's steps 1 and 2 (engine/README.md, "Evaluation, step by
// step"): MeasurePoints, SquaredPointBounds and MakeVisibilitySegments, each at the scalar,
// SSE2 and AVX2 levels with the same bits (tests/test_kernels.cc).
#include "engine/coverage/kernels.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "engine/coverage/evaluator.h"
#include "sensors/error.h"

namespace flashcov {

using namespace evaluator_internal;  // SquaredBoundFromMaxTerm

namespace {

// The lanes of one SIMD step hold segments j … j + W − 1. Each lane does MakeVisibilitySegment's
// operations in its order: d = target − origin, L = sqrt((dx² + dy²) + dz²), u = d / L,
// cos = |(ux nx + uy ny) + uz nz|, margin = std::max(m L, 32 ε R / std::max(cos, 0.05)),
// tfar = L − margin (IEEE operations, no fused multiply-add: the same bits). maxpd(a, b) is
// (a > b ? a : b), so std::max(x, y) = (x < y ? y : x) is maxpd(y, x), NaN included.
struct SegmentInputs {
  const Vec3& origin;
  const Vec3* targets;
  const Vec3* normals;
  const std::uint16_t* index;
  double segment_margin, max_abs_coord;
};

// Stores W lanes' floats (the directions, tfar) as segments j … j + W − 1 with their flags.
template <int W>
std::size_t StoreSegments(const float* fo, const float* fx, const float* fy, const float* fz,
                          const float* ft, int valid, std::size_t j, Segment* out,
                          std::uint8_t* ok) {
  for (int l = 0; l < W; ++l) {
    Segment& s = out[j + static_cast<std::size_t>(l)];
    s.org[0] = fo[0], s.org[1] = fo[1], s.org[2] = fo[2];
    s.dir[0] = fx[l], s.dir[1] = fy[l], s.dir[2] = fz[l];
    s.tfar = ft[l];
    ok[j + static_cast<std::size_t>(l)] = static_cast<std::uint8_t>((valid >> l) & 1);
  }
  return static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(valid)));
}

std::size_t SegmentsScalar(const SegmentInputs& in, std::size_t j, std::size_t count, Segment* out,
                           std::uint8_t* ok) {
  std::size_t made = 0;
  for (; j < count; ++j) {
    ok[j] = MakeVisibilitySegment(in.origin, in.targets[in.index[j]], in.normals[in.index[j]],
                                  in.segment_margin, in.max_abs_coord, out[j]);
    made += ok[j];
  }
  return made;
}

#ifdef FLASHCOV_X86_SIMD
std::size_t SegmentsSse2(const SegmentInputs& in, std::size_t j, std::size_t count, Segment* out,
                         std::uint8_t* ok) {
  const Vec3& o = in.origin;
  const __m128d ox = _mm_set1_pd(o[0]), oy = _mm_set1_pd(o[1]), oz = _mm_set1_pd(o[2]);
  const __m128d relative = _mm_set1_pd(in.segment_margin);
  const __m128d grazing = _mm_set1_pd(32.0 * kFloatEpsilon * in.max_abs_coord);
  const __m128d cos_floor = _mm_set1_pd(kGrazingCosFloor), zero = _mm_setzero_pd();
  const __m128d abs_mask = _mm_castsi128_pd(_mm_set1_epi64x(0x7FFFFFFFFFFFFFFFll));
  const float fo[3] = {static_cast<float>(o[0]), static_cast<float>(o[1]),
                       static_cast<float>(o[2])};
  std::size_t made = 0;
  for (; j + 2 <= count; j += 2) {
    const double* c0 = in.targets[in.index[j]].data();
    const double* c1 = in.targets[in.index[j + 1]].data();
    const double* n0 = in.normals[in.index[j]].data();
    const double* n1 = in.normals[in.index[j + 1]].data();
    const __m128d dx = _mm_sub_pd(_mm_set_pd(c1[0], c0[0]), ox);
    const __m128d dy = _mm_sub_pd(_mm_set_pd(c1[1], c0[1]), oy);
    const __m128d dz = _mm_sub_pd(_mm_set_pd(c1[2], c0[2]), oz);
    const __m128d length = _mm_sqrt_pd(
        _mm_add_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy)), _mm_mul_pd(dz, dz)));
    const __m128d ux = _mm_div_pd(dx, length), uy = _mm_div_pd(dy, length),
                  uz = _mm_div_pd(dz, length);
    const __m128d dot = _mm_add_pd(_mm_add_pd(_mm_mul_pd(ux, _mm_set_pd(n1[0], n0[0])),
                                              _mm_mul_pd(uy, _mm_set_pd(n1[1], n0[1]))),
                                   _mm_mul_pd(uz, _mm_set_pd(n1[2], n0[2])));
    const __m128d cos_theta = _mm_max_pd(cos_floor, _mm_and_pd(dot, abs_mask));
    const __m128d margin = _mm_max_pd(_mm_div_pd(grazing, cos_theta), _mm_mul_pd(relative, length));
    const __m128d tfar = _mm_sub_pd(length, margin);
    const int valid =
        _mm_movemask_pd(_mm_and_pd(_mm_cmpgt_pd(length, zero), _mm_cmpgt_pd(tfar, zero)));
    alignas(16) float fx[4], fy[4], fz[4], ft[4];
    _mm_store_ps(fx, _mm_cvtpd_ps(ux));
    _mm_store_ps(fy, _mm_cvtpd_ps(uy));
    _mm_store_ps(fz, _mm_cvtpd_ps(uz));
    _mm_store_ps(ft, _mm_cvtpd_ps(tfar));
    made += StoreSegments<2>(fo, fx, fy, fz, ft, valid, j, out, ok);
  }
  return made + SegmentsScalar(in, j, count, out, ok);
}

// The same four lanes wide (AVX2 machines; picked at run time).
static_assert(sizeof(Segment) == 28 && offsetof(Segment, dir) == 12 &&
                  offsetof(Segment, tfar) == 24,
              "SegmentsAvx2 stores a segment as seven consecutive floats");

struct SegmentConstantsAvx2 {
  __m256d ox, oy, oz, relative, grazing, cos_floor, zero, abs_mask;
  __m128 org;  // the origin's floats, then a 0
};

// The coordinates x, y, z of four lanes' vectors, each loaded as a row (a masked load of its
// three doubles: none is read past a vector) and transposed in registers.
__attribute__((target("avx2"))) inline void LanesOf(const Vec3* const* v, __m256d (&out)[3]) {
  const __m256i xyz = _mm256_set_epi64x(0, -1, -1, -1);
  const __m256d r0 = _mm256_maskload_pd(v[0]->data(), xyz),
                r1 = _mm256_maskload_pd(v[1]->data(), xyz),
                r2 = _mm256_maskload_pd(v[2]->data(), xyz),
                r3 = _mm256_maskload_pd(v[3]->data(), xyz);
  const __m256d t0 = _mm256_unpacklo_pd(r0, r1);  // x0 x1 z0 z1
  const __m256d t1 = _mm256_unpackhi_pd(r0, r1);  // y0 y1 0 0
  const __m256d t2 = _mm256_unpacklo_pd(r2, r3);  // x2 x3 z2 z3
  const __m256d t3 = _mm256_unpackhi_pd(r2, r3);  // y2 y3 0 0
  out[0] = _mm256_permute2f128_pd(t0, t2, 0x20);
  out[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
  out[2] = _mm256_permute2f128_pd(t0, t2, 0x31);
}
// Segments j … j + 3 into out and ok; returns how many are valid. (A lambda would not
// inherit the target attribute: the lanes are spelled out.)
__attribute__((target("avx2"), always_inline)) inline std::size_t SegmentLanesAvx2(
    const SegmentInputs& in, const SegmentConstantsAvx2& k, std::size_t j, Segment* out,
    std::uint8_t* ok) {
  const Vec3* c[4];
  const Vec3* n[4];
  for (std::size_t l = 0; l < 4; ++l)
    c[l] = &in.targets[in.index[j + l]], n[l] = &in.normals[in.index[j + l]];
  __m256d cl[3], nl[3];
  LanesOf(c, cl);
  LanesOf(n, nl);
  const __m256d dx = _mm256_sub_pd(cl[0], k.ox), dy = _mm256_sub_pd(cl[1], k.oy),
                dz = _mm256_sub_pd(cl[2], k.oz);
  const __m256d nx = nl[0], ny = nl[1], nz = nl[2];
  const __m256d length = _mm256_sqrt_pd(_mm256_add_pd(
      _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz)));
  const __m256d ux = _mm256_div_pd(dx, length), uy = _mm256_div_pd(dy, length),
                uz = _mm256_div_pd(dz, length);
  const __m256d dot = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(ux, nx), _mm256_mul_pd(uy, ny)),
                                    _mm256_mul_pd(uz, nz));
  const __m256d cos_theta = _mm256_max_pd(k.cos_floor, _mm256_and_pd(dot, k.abs_mask));
  const __m256d margin =
      _mm256_max_pd(_mm256_div_pd(k.grazing, cos_theta), _mm256_mul_pd(k.relative, length));
  const __m256d tfar = _mm256_sub_pd(length, margin);
  const int valid = _mm256_movemask_pd(_mm256_and_pd(_mm256_cmp_pd(length, k.zero, _CMP_GT_OQ),
                                                     _mm256_cmp_pd(tfar, k.zero, _CMP_GT_OQ)));
  // Lane l's (dir, tfar) as one row of four floats (the same conversions), stored over bytes
  // 12-27 of its segment after the origin's row over bytes 0-15: two stores a segment.
  __m128 r0 = _mm256_cvtpd_ps(ux), r1 = _mm256_cvtpd_ps(uy), r2 = _mm256_cvtpd_ps(uz),
         r3 = _mm256_cvtpd_ps(tfar);
  _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
  float* s = reinterpret_cast<float*>(out + j);
  _mm_storeu_ps(s, k.org), _mm_storeu_ps(s + 3, r0);
  _mm_storeu_ps(s + 7, k.org), _mm_storeu_ps(s + 10, r1);
  _mm_storeu_ps(s + 14, k.org), _mm_storeu_ps(s + 17, r2);
  _mm_storeu_ps(s + 21, k.org), _mm_storeu_ps(s + 24, r3);
  for (int l = 0; l < 4; ++l) ok[j + static_cast<std::size_t>(l)] = (valid >> l) & 1;
  return static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(valid)));
}

__attribute__((target("avx2"))) std::size_t SegmentsAvx2(const SegmentInputs& in, std::size_t j,
                                                         std::size_t count, Segment* out,
                                                         std::uint8_t* ok) {
  const Vec3& o = in.origin;
  const SegmentConstantsAvx2 k{_mm256_set1_pd(o[0]),
                               _mm256_set1_pd(o[1]),
                               _mm256_set1_pd(o[2]),
                               _mm256_set1_pd(in.segment_margin),
                               _mm256_set1_pd(32.0 * kFloatEpsilon * in.max_abs_coord),
                               _mm256_set1_pd(kGrazingCosFloor),
                               _mm256_setzero_pd(),
                               _mm256_castsi256_pd(_mm256_set1_epi64x(0x7FFFFFFFFFFFFFFFll)),
                               _mm_setr_ps(static_cast<float>(o[0]), static_cast<float>(o[1]),
                                           static_cast<float>(o[2]), 0.0f)};
  std::size_t made = 0;
  // Eight at a time: two independent chains of divisions in flight.
  for (; j + 8 <= count; j += 8)
    made += SegmentLanesAvx2(in, k, j, out, ok) + SegmentLanesAvx2(in, k, j + 4, out, ok);
  for (; j + 4 <= count; j += 4) made += SegmentLanesAvx2(in, k, j, out, ok);
  return made + SegmentsSse2(in, j, count, out, ok);
}
#endif

}  // namespace

std::size_t MakeVisibilitySegments(const Vec3& origin, const Vec3* targets, const Vec3* normals,
                                   const std::uint16_t* index, std::size_t count,
                                   double segment_margin, double max_abs_coord, Segment* out,
                                   std::uint8_t* ok, SimdLevel level) {
  const SegmentInputs in{origin, targets, normals, index, segment_margin, max_abs_coord};
  if (level == SimdLevel::kBest) level = BestSimdLevel();
  FLASHCOV_CHECK(level <= BestSimdLevel());
#ifdef FLASHCOV_X86_SIMD
  if (level == SimdLevel::kAvx2) return SegmentsAvx2(in, 0, count, out, ok);
  if (level == SimdLevel::kSse2) return SegmentsSse2(in, 0, count, out, ok);
#endif
  return SegmentsScalar(in, 0, count, out, ok);
}

namespace {

void BoundsScalar(const double* b, const double* wx, const double* wy, const double* wz,
                  const double* x, const double* y, const double* z, std::size_t j, std::size_t n,
                  double* out, std::size_t stride) {
  for (; j < n; ++j) {
    double g = -kInf;
    for (int k = 0; k < kHalfSpaceCount; ++k)
      g = std::max(g, ((b[k] + wx[k] * x[j]) + wy[k] * y[j]) + wz[k] * z[j]);
    out[j * stride] = SquaredBoundFromMaxTerm(g);
  }
}

#ifdef FLASHCOV_X86_SIMD
void BoundsSse2(const double* b, const double* wx, const double* wy, const double* wz,
                const double* x, const double* y, const double* z, std::size_t j, std::size_t n,
                double* out, std::size_t stride) {
  for (; j + 2 <= n; j += 2) {
    const __m128d px = _mm_loadu_pd(x + j), py = _mm_loadu_pd(y + j), pz = _mm_loadu_pd(z + j);
    __m128d g = _mm_set1_pd(-kInf);
    for (int k = 0; k < kHalfSpaceCount; ++k) {
      const __m128d t = _mm_add_pd(_mm_set1_pd(b[k]), _mm_mul_pd(_mm_set1_pd(wx[k]), px));
      const __m128d u = _mm_add_pd(t, _mm_mul_pd(_mm_set1_pd(wy[k]), py));
      // maxpd(t, g) is (t > g ? t : g), std::max(g, t) exactly, NaN included.
      g = _mm_max_pd(_mm_add_pd(u, _mm_mul_pd(_mm_set1_pd(wz[k]), pz)), g);
    }
    out[j * stride] = SquaredBoundFromMaxTerm(_mm_cvtsd_f64(g));
    out[(j + 1) * stride] = SquaredBoundFromMaxTerm(_mm_cvtsd_f64(_mm_unpackhi_pd(g, g)));
  }
  BoundsScalar(b, wx, wy, wz, x, y, z, j, n, out, stride);
}

__attribute__((target("avx2"))) void BoundsAvx2(const double* b, const double* wx, const double* wy,
                                                const double* wz, const double* x, const double* y,
                                                const double* z, std::size_t n, double* out,
                                                std::size_t stride) {
  const __m256d one = _mm256_set1_pd(1.0), rel = _mm256_set1_pd(kBoundSlack);
  const __m256d abs_mask = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7FFFFFFFFFFFFFFFll));
  std::size_t j = 0;
  for (; j + 4 <= n; j += 4) {
    const __m256d px = _mm256_loadu_pd(x + j), py = _mm256_loadu_pd(y + j),
                  pz = _mm256_loadu_pd(z + j);
    __m256d g = _mm256_set1_pd(-kInf);
    for (int k = 0; k < kHalfSpaceCount; ++k) {
      const __m256d t =
          _mm256_add_pd(_mm256_set1_pd(b[k]), _mm256_mul_pd(_mm256_set1_pd(wx[k]), px));
      const __m256d u = _mm256_add_pd(t, _mm256_mul_pd(_mm256_set1_pd(wy[k]), py));
      g = _mm256_max_pd(_mm256_add_pd(u, _mm256_mul_pd(_mm256_set1_pd(wz[k]), pz)), g);
    }
    // SquaredBoundFromMaxTerm in lanes: the comparison's mask zeroes !(g > 1), NaN included.
    g = _mm256_sub_pd(g, _mm256_mul_pd(rel, _mm256_add_pd(one, _mm256_and_pd(g, abs_mask))));
    const __m256d inside = _mm256_cmp_pd(g, one, _CMP_GT_OQ);
    const __m256d delta = _mm256_sub_pd(_mm256_round_pd(g, _MM_FROUND_TO_POS_INF), one);
    const __m256d sq =
        _mm256_mul_pd(_mm256_mul_pd(g, g), _mm256_add_pd(one, _mm256_mul_pd(delta, delta)));
    alignas(32) double r[4];
    _mm256_store_pd(r, _mm256_and_pd(sq, inside));
    for (std::size_t l = 0; l < 4; ++l) out[(j + l) * stride] = r[l];
  }
  // Clean upper halves before the SSE2 code that follows (g++ 12 left them dirty here, and on
  // Intel cores every later SSE2 instruction then pays for merging them: the pass ran 50 %
  // slower).
  _mm256_zeroupper();
  BoundsSse2(b, wx, wy, wz, x, y, z, j, n, out, stride);
}
#endif

// MeasurePoint<double, false> one point at a time. Ψ of boresight mode depends on the normal
// only, and city points share a few normals: it is reused while the normal repeats.
void MeasureScalar(const SensorGeometry& g, const SensorFrameT<double>& f, const Vec3* centroids,
                   const Vec3* normals, const std::uint16_t* index, std::size_t j,
                   std::size_t count, const PointMeasureArrays& out) {
  const bool per_normal = PsiDependsOnNormalOnly(g);
  Vec3 last = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());  // equal to no normal
  double psi = 0;
  for (; j < count; ++j) {
    const std::size_t p = index[j], q = p * out.stride;
    if (!per_normal || !(normals[p] == last)) {
      psi = PointPsi<double>(g, f, centroids[p], normals[p]);
      last = normals[p];
    }
    const PointMeasure m = MeasurePointWithPsi<double, false>(g, f, centroids[p], psi);
    out.gamma[q] = m.gamma, out.psi[q] = m.psi, out.distance[q] = m.distance;
    out.exit[q] = static_cast<std::uint8_t>(m.exit);
  }
}

#ifdef FLASHCOV_X86_SIMD
// (Lambdas would not inherit the target attribute: helpers.)
__attribute__((target("avx2"))) inline __m256d Bc(double v) {
  return _mm256_set1_pd(v);
}
// Row i of R_lᵀ D (Eigen's 3 × 3 product: ((a + b) + c) in rows 0 and 1, (a + (b + c)) in 2).
__attribute__((target("avx2"))) inline __m256d EmitterRow(const Mat3& m, int i, const __m256d* d) {
  const __m256d a = _mm256_mul_pd(Bc(m(i, 0)), d[0]), b = _mm256_mul_pd(Bc(m(i, 1)), d[1]),
                e = _mm256_mul_pd(Bc(m(i, 2)), d[2]);
  return i < 2 ? _mm256_add_pd(_mm256_add_pd(a, b), e) : _mm256_add_pd(a, _mm256_add_pd(b, e));
}

// MeasurePoint<double, false> four points at a time (boresight mode): each lane does the scalar
// code's operations in its order (sensors/measure.h, sensors/region.h); a branch of the scalar
// code is a blend of both sides, a comparison as there (_OQ: false on NaN, as C++'s).
__attribute__((target("avx2"))) std::size_t MeasureAvx2(const SensorGeometry& g,
                                                        const SensorFrameT<double>& f,
                                                        const Vec3* centroids, const Vec3* normals,
                                                        const std::uint16_t* index,
                                                        std::size_t count,
                                                        const PointMeasureArrays& out) {
  const SensingRegion& r = g.region;
  const Mat3& rot = f.world_from_sensor;
  const __m256d zero = _mm256_setzero_pd(), one = Bc(1.0), inf = Bc(kInf);
  const __m256d sign = Bc(-0.0),
                abs_mask = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7FFFFFFFFFFFFFFFll));
  const __m256d pos0 = Bc(f.position[0]), pos1 = Bc(f.position[1]), pos2 = Bc(f.position[2]);
  const __m256d oc0 = Bc(r.center[0]), oc1 = Bc(r.center[1]), oc2 = Bc(r.center[2]);
  const __m256d bs0 = Bc(f.boresight[0]), bs1 = Bc(f.boresight[1]), bs2 = Bc(f.boresight[2]);
  const __m256d tan_half = Bc(g.tan_half_acceptable);
  const Mat3& em = r.emitter_from_sensor;
  const Vec3& o = r.center_emitter;
  const __m256d iaz = Bc(r.cone_inv_tan2_az), iel = Bc(r.cone_inv_tan2_el);
  const __m256d four_a = Bc(4.0 * r.cone_at_center), minus_two_a = Bc(-2.0 * r.cone_at_center);
  const __m256d two = Bc(2.0);
  std::size_t j = 0;
  for (; j + 4 <= count; j += 4) {
    const Vec3* c[4];
    const Vec3* n[4];
    for (std::size_t l = 0; l < 4; ++l)
      c[l] = &centroids[index[j + l]], n[l] = &normals[index[j + l]];
    // eq. 9: p_s = Rᵀ (r_t − r_s), row i = (R0i v0 + R1i v1) + R2i v2; D = p_s − O_c.
    __m256d cl[3], nl[3];
    LanesOf(c, cl);
    LanesOf(n, nl);
    const __m256d v0 = _mm256_sub_pd(cl[0], pos0), v1 = _mm256_sub_pd(cl[1], pos1),
                  v2 = _mm256_sub_pd(cl[2], pos2);
    __m256d d[3];
    for (int i = 0; i < 3; ++i) {
      const __m256d ps = _mm256_add_pd(
          _mm256_add_pd(_mm256_mul_pd(Bc(rot(0, i)), v0), _mm256_mul_pd(Bc(rot(1, i)), v1)),
          _mm256_mul_pd(Bc(rot(2, i)), v2));
      d[i] = _mm256_sub_pd(ps, i == 0 ? oc0 : i == 1 ? oc1 : oc2);
    }
    // Γ (eq. 19-24, gauge form): the first largest half-space term, then the cone's root.
    __m256d best = Bc(-kInf), arg = Bc(static_cast<double>(Constraint::kNone));
    for (int k = 0; k < kHalfSpaceCount; ++k) {
      const Vec3& a = r.normal[k];
      const __m256d dot =
          _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(Bc(a[0]), d[0]), _mm256_mul_pd(Bc(a[1]), d[1])),
                        _mm256_mul_pd(Bc(a[2]), d[2]));
      const __m256d term = _mm256_mul_pd(dot, Bc(r.inv_slack[k]));
      const __m256d better = _mm256_cmp_pd(term, best, _CMP_GT_OQ);
      best = _mm256_blendv_pd(best, term, better);
      arg = _mm256_blendv_pd(arg, Bc(k), better);
    }
    if (r.has_cone) {
      const __m256d l0 = EmitterRow(em, 0, d), l1 = EmitterRow(em, 1, d), l2 = EmitterRow(em, 2, d);
      const __m256d q = _mm256_sub_pd(_mm256_add_pd(_mm256_mul_pd(_mm256_mul_pd(l0, l0), iaz),
                                                    _mm256_mul_pd(_mm256_mul_pd(l1, l1), iel)),
                                      _mm256_mul_pd(l2, l2));
      const __m256d b = _mm256_mul_pd(
          two, _mm256_sub_pd(_mm256_add_pd(_mm256_mul_pd(_mm256_mul_pd(Bc(o[0]), l0), iaz),
                                           _mm256_mul_pd(_mm256_mul_pd(Bc(o[1]), l1), iel)),
                             _mm256_mul_pd(Bc(o[2]), l2)));
      const __m256d disc = _mm256_sub_pd(_mm256_mul_pd(b, b), _mm256_mul_pd(four_a, q));
      const __m256d sq = _mm256_sqrt_pd(disc);
      // One division of the chosen operands (IEEE division: the same quotient).
      const __m256d b_nonneg = _mm256_cmp_pd(b, zero, _CMP_GE_OQ);
      const __m256d u =
          _mm256_div_pd(_mm256_blendv_pd(_mm256_mul_pd(two, q), _mm256_add_pd(b, sq), b_nonneg),
                        _mm256_blendv_pd(_mm256_sub_pd(sq, b), minus_two_a, b_nonneg));
      const __m256d take = _mm256_and_pd(
          _mm256_cmp_pd(disc, zero, _CMP_GE_OQ),
          _mm256_and_pd(_mm256_cmp_pd(u, zero, _CMP_GT_OQ), _mm256_cmp_pd(u, best, _CMP_GT_OQ)));
      best = _mm256_blendv_pd(best, u, take);
      arg = _mm256_blendv_pd(arg, Bc(static_cast<double>(Constraint::kCone)), take);
    }
    const __m256d gamma = _mm256_and_pd(best, _mm256_cmp_pd(best, zero, _CMP_GT_OQ));
    // eq. 10 (boresight), two-sided |·|, clamped; eq. 25.
    __m256d cv = _mm256_xor_pd(
        _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(bs0, nl[0]), _mm256_mul_pd(bs1, nl[1])),
                      _mm256_mul_pd(bs2, nl[2])),
        sign);
    if (g.two_sided)
      cv = _mm256_blendv_pd(cv, _mm256_xor_pd(cv, sign), _mm256_cmp_pd(cv, zero, _CMP_LT_OQ));
    cv = _mm256_blendv_pd(cv, one, _mm256_cmp_pd(cv, one, _CMP_GT_OQ));
    cv = _mm256_blendv_pd(cv, _mm256_xor_pd(one, sign),
                          _mm256_cmp_pd(cv, _mm256_xor_pd(one, sign), _CMP_LT_OQ));
    __m256d psi = _mm256_div_pd(
        _mm256_sqrt_pd(_mm256_div_pd(_mm256_sub_pd(one, cv), _mm256_add_pd(one, cv))), tan_half);
    psi = _mm256_blendv_pd(psi, inf, _mm256_cmp_pd(cv, _mm256_xor_pd(one, sign), _CMP_LE_OQ));
    psi = _mm256_blendv_pd(psi, zero, _mm256_cmp_pd(cv, one, _CMP_GE_OQ));
    // eq. 27: Δ = max(0, ⌈max(Γ, Ψ)⌉ − 1), std::max(x, y) being maxpd(y, x).
    const __m256d delta = _mm256_max_pd(
        _mm256_sub_pd(_mm256_round_pd(_mm256_max_pd(psi, gamma), _MM_FROUND_TO_POS_INF), one),
        zero);
    // eq. 26, ∞ unless Ψ and Δ are finite.
    const __m256d sum = _mm256_add_pd(gamma, psi);
    const __m256d ds = _mm256_sqrt_pd(
        _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(gamma, gamma), _mm256_mul_pd(psi, psi)),
                      _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(delta, delta), sum), sum)));
    const __m256d finite =
        _mm256_and_pd(_mm256_cmp_pd(_mm256_and_pd(psi, abs_mask), inf, _CMP_LT_OQ),
                      _mm256_cmp_pd(_mm256_and_pd(delta, abs_mask), inf, _CMP_LT_OQ));
    alignas(32) double gs[4], ps[4], dss[4], as[4];
    _mm256_store_pd(gs, gamma);
    _mm256_store_pd(ps, psi);
    _mm256_store_pd(dss, _mm256_blendv_pd(inf, ds, finite));
    _mm256_store_pd(as, arg);
    for (std::size_t l = 0; l < 4; ++l) {
      const std::size_t q = index[j + l] * out.stride;
      out.gamma[q] = gs[l], out.psi[q] = ps[l], out.distance[q] = dss[l];
      out.exit[q] = static_cast<std::uint8_t>(as[l]);
    }
  }
  _mm256_zeroupper();  // before the SSE2 code that follows (see BoundsAvx2)
  return j;
}
#endif

}  // namespace

void MeasurePoints(const SensorGeometry& g, const SensorFrameT<double>& f, const Vec3* centroids,
                   const Vec3* normals, const std::uint16_t* index, std::size_t count,
                   const PointMeasureArrays& out, SimdLevel level) {
  if (level == SimdLevel::kBest) level = BestSimdLevel();
  FLASHCOV_CHECK(level <= BestSimdLevel());
  std::size_t j = 0;
#ifdef FLASHCOV_X86_SIMD
  if (level == SimdLevel::kAvx2 && g.view_angle == ViewAngleMode::kBoresight)
    j = MeasureAvx2(g, f, centroids, normals, index, count, out);
#endif
  MeasureScalar(g, f, centroids, normals, index, j, count, out);
}

void SquaredPointBounds(const double* b, const double* wx, const double* wy, const double* wz,
                        const double* x, const double* y, const double* z, std::size_t n,
                        double* out, std::size_t stride, SimdLevel level) {
  if (level == SimdLevel::kBest) level = BestSimdLevel();
  FLASHCOV_CHECK(level <= BestSimdLevel());
#ifdef FLASHCOV_X86_SIMD
  if (level == SimdLevel::kAvx2) return BoundsAvx2(b, wx, wy, wz, x, y, z, n, out, stride);
  if (level == SimdLevel::kSse2) return BoundsSse2(b, wx, wy, wz, x, y, z, 0, n, out, stride);
#endif
  BoundsScalar(b, wx, wy, wz, x, y, z, 0, n, out, stride);
}

}  // namespace flashcov

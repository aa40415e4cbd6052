#include "engine/heatmap.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/draw.h"
#include "engine/output.h"
#include "engine/palette.h"
#include "engine/parallel.h"
#include "sensors/error.h"
#include "sensors/measure.h"
#include "sensors/region.h"

namespace flashcov {

namespace {

constexpr int kRowsPerBlock = 8;  // map rows per parallel block (fixed: determinism)
constexpr double kUiReferenceSide = 1024;  // px of map side at which decorations have u = 1
constexpr double kUiMax = 2;
// Lambert shading: light from the north-west, above (the cartographic convention).
constexpr double kAmbient = 0.45, kDiffuse = 0.55;
constexpr double kShadeMin = 0.4, kShadeMax = 1.2;
// A height step between neighbouring pixels above max(kEdgeStepMin, kEdgeStepPerPixel ×
// resolution) is drawn as a dark line (the outline of a building); the per-pixel term keeps
// slopes up to about 68° free of lines.
constexpr double kEdgeStepMin = 0.5;   // m
constexpr double kEdgeStepPerPixel = 2.5;
constexpr double kEdgeDarken = 0.5;
constexpr double kCellPastel = 0.6;    // sensor field: cell colour = 0.6 palette + 0.4 white
constexpr double kLeafInsideTolerance = -1e-3;  // barycentric slack accepting a descended leaf
constexpr double kVerticalBoresight = 0.1;      // |horizontal part| below: drawn as a ring

std::string Printf(const char* fmt, auto... args) {
  char buf[512];
  std::snprintf(buf, sizeof buf, fmt, args...);
  return buf;
}

std::string Percent(double part, double total) {
  if (!(total > 0)) return "-";
  const double p = 100.0 * part / total;
  if (p > 0 && p < 0.1) return "<0.1 %";
  return Printf("%.1f %%", p);
}

cv::Vec3b Scale(const cv::Vec3b& c, double f) {
  cv::Vec3b o;
  for (int k = 0; k < 3; ++k) o[k] = cv::saturate_cast<std::uint8_t>(c[k] * f);
  return o;
}

Rgb Pastel(const Rgb& c) {
  Rgb o;
  for (int k = 0; k < 3; ++k)
    o[k] = static_cast<std::uint8_t>(std::lround(kCellPastel * c[k] + (1 - kCellPastel) * 255));
  return o;
}

// Barycentric coordinates of `p` in triangle (a, b, c) in 3D (p projected onto its plane).
std::array<double, 3> Barycentric(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& p) {
  const Vec3 e0 = b - a, e1 = c - a, e2 = p - a;
  const double d00 = e0.dot(e0), d01 = e0.dot(e1), d11 = e1.dot(e1);
  const double d20 = e2.dot(e0), d21 = e2.dot(e1);
  const double den = d00 * d11 - d01 * d01;
  if (!(den > 0)) return {-kInf, -kInf, -kInf};
  const double v = (d11 * d20 - d01 * d21) / den, w = (d00 * d21 - d01 * d20) / den;
  return {1 - v - w, v, w};
}

double LeafScore(const World& world, std::uint32_t point, const Vec3& p) {
  const double* k = &world.points.corners[9 * static_cast<std::size_t>(point)];
  const auto b = Barycentric(Vec3(k[0], k[1], k[2]), Vec3(k[3], k[4], k[5]), Vec3(k[6], k[7], k[8]), p);
  return std::min({b[0], b[1], b[2]});
}

// Depth d with 4^d = n, or −1.
int QuadDepth(std::uint32_t n) {
  int d = 0;
  while (n > 1) {
    if (n % 4 != 0) return -1;
    n /= 4;
    ++d;
  }
  return d;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Layout

std::array<int, 2> HeatmapLayout::ImagePixel(double x, double y) const {
  return {left + static_cast<int>(std::floor((x - x0) / resolution)),
          top + static_cast<int>(std::floor((y1 - y) / resolution))};
}

std::array<double, 2> HeatmapLayout::ImagePoint(double x, double y) const {
  return {left + (x - x0) / resolution - 0.5, top + (y1 - y) / resolution - 0.5};
}

HeatmapLayout ComputeHeatmapLayout(const Scene& scene, const World& world) {
  HeatmapLayout l;
  const double dx = world.bounds_max.x() - world.bounds_min.x();
  const double dy = world.bounds_max.y() - world.bounds_min.y();
  const double longest = std::max(dx, dy);
  l.resolution = scene.heatmap.resolution > 0 ? scene.heatmap.resolution
                                              : (longest > 0 ? longest / kAutoLongestSide : 1.0);
  // Sizes in double first: a tiny resolution must not overflow an int.
  const double w = std::max(1.0, std::ceil(dx / l.resolution - 1e-9));
  const double h = std::max(1.0, std::ceil(dy / l.resolution - 1e-9));
  const double ui = std::clamp(std::max(w, h) / kUiReferenceSide, 1.0, kUiMax);
  auto px = [&](int base) { return static_cast<int>(std::lround(base * ui)); };
  const double img_w = w + px(kMarginLeft) + px(kMarginRight);
  const double img_h = std::max(h, static_cast<double>(px(kMinPanelHeight))) + px(kMarginTop) +
                       px(kMarginBottom);
  if (img_w > kMaxImageSide || img_h > kMaxImageSide || img_w * img_h > kMaxImagePixels) {
    throw InputError(
        scene.FileName(), "output.heatmap.resolution",
        Printf("%.6g m per px over a %.6g m x %.6g m scene makes a %.0f x %.0f px map; images are "
               "limited to %d px per side and %.0f Mpx: use a coarser resolution (or auto)",
               l.resolution, dx, dy, img_w, img_h, kMaxImageSide, kMaxImagePixels / 1e6));
  }
  l.map_width = static_cast<int>(w);
  l.map_height = static_cast<int>(h);
  l.ui = ui;
  l.left = px(kMarginLeft);
  l.right = px(kMarginRight);
  l.top = px(kMarginTop);
  l.bottom = px(kMarginBottom);
  l.panel_height = std::max(l.map_height, px(kMinPanelHeight));
  l.image_width = static_cast<int>(img_w);
  l.image_height = static_cast<int>(img_h);
  l.x0 = world.bounds_min.x();
  l.y1 = world.bounds_max.y();
  return l;
}

// ---------------------------------------------------------------------------------------------
// First hits

std::uint32_t TaskPointAtHit(const World& world, std::uint32_t triangle, double u, double v,
                             const Vec3& p) {
  const std::uint32_t begin = world.point_begin[triangle];
  const std::uint32_t count = world.point_begin[triangle + 1] - begin;
  if (count <= 1 || world.points.corners.empty()) return begin;
  const int depth = QuadDepth(count);
  if (depth >= 0) {
    // Descend the split of SPEC §5 in the parent's barycentrics (w0, w1, w2) = (1−u−v, u, v):
    // children (v0,m01,m20), (m01,v1,m12), (m20,m12,v2), (m01,m12,m20), leaves depth-first.
    double w0 = 1 - u - v, w1 = u, w2 = v;
    std::uint32_t leaf = 0;
    for (int level = 0; level < depth; ++level) {
      std::uint32_t child;
      if (w0 >= 0.5) {
        child = 0, w1 *= 2, w2 *= 2, w0 = 1 - w1 - w2;
      } else if (w1 >= 0.5) {
        child = 1, w0 *= 2, w2 *= 2, w1 = 1 - w0 - w2;
      } else if (w2 >= 0.5) {
        child = 2, w0 *= 2, w1 *= 2, w2 = 1 - w0 - w1;
      } else {
        child = 3;
        const double a = 1 - 2 * w2, b = 1 - 2 * w0, c = 1 - 2 * w1;
        w0 = a, w1 = b, w2 = c;
      }
      leaf = 4 * leaf + child;
    }
    if (LeafScore(world, begin + leaf, p) >= kLeafInsideTolerance) return begin + leaf;
  }
  // A subdivision that is not uniform (or a hit the descent missed): the leaf containing the
  // point, else the nearest (largest smallest barycentric), ties to the lower index.
  std::uint32_t best = begin;
  double best_score = -kInf;
  for (std::uint32_t i = begin; i < begin + count; ++i) {
    const double s = LeafScore(world, i, p);
    if (s > best_score) best_score = s, best = i;
  }
  return best;
}

MapHits ComputeMapHits(const Scene& scene, const World& world, const RayScene& rays) {
  MapHits h;
  h.layout = ComputeHeatmapLayout(scene, world);
  const HeatmapLayout& L = h.layout;
  const std::size_t W = static_cast<std::size_t>(L.map_width);
  const std::size_t H = static_cast<std::size_t>(L.map_height);
  h.point.assign(W * H, kNoPoint);
  h.z.assign(W * H, std::numeric_limits<float>::quiet_NaN());
  h.shade.assign(W * H, 1.0f);
  const double extent = (world.bounds_max - world.bounds_min).norm();
  const double z_top = world.bounds_max.z() + std::max(1.0, 1e-3 * extent);
  const float tfar = static_cast<float>(z_top - world.bounds_min.z() + 1.0);
  const Vec3 light = Vec3(-0.5, 0.5, 1.0).normalized();
  const double flat = kAmbient + kDiffuse * light.z();

  ParallelForBlocks(BlockCount(H, kRowsPerBlock), [&](std::size_t block) {
    const std::size_t r0 = block * kRowsPerBlock, r1 = std::min(H, r0 + kRowsPerBlock);
    std::vector<Ray> batch((r1 - r0) * W);
    std::vector<Hit> hits(batch.size());
    for (std::size_t r = r0; r < r1; ++r)
      for (std::size_t c = 0; c < W; ++c) {
        Ray& ray = batch[(r - r0) * W + c];
        ray.org[0] = static_cast<float>(L.PixelX(static_cast<int>(c)));
        ray.org[1] = static_cast<float>(L.PixelY(static_cast<int>(r)));
        ray.org[2] = static_cast<float>(z_top);
        ray.dir[0] = 0, ray.dir[1] = 0, ray.dir[2] = -1;
        ray.tfar = tfar;
      }
    rays.Intersect(batch.data(), batch.size(), hits.data());
    for (std::size_t i = 0; i < batch.size(); ++i) {
      const Hit& hit = hits[i];
      if (hit.prim == kNoHit) continue;
      const std::size_t r = r0 + i / W, c = i % W, pixel = r * W + c;
      const Vec3 p(L.PixelX(static_cast<int>(c)), L.PixelY(static_cast<int>(r)), z_top - hit.t);
      h.point[pixel] = TaskPointAtHit(world, hit.prim, hit.u, hit.v, p);
      h.z[pixel] = static_cast<float>(p.z());
      Vec3 n(hit.ng[0], hit.ng[1], hit.ng[2]);
      const double len = n.norm();
      double shade = 1.0;
      if (len > 0) {
        n /= len;
        if (n.z() < 0) n = -n;  // seen from above: the side facing the viewer
        shade = std::clamp((kAmbient + kDiffuse * std::max(0.0, n.dot(light))) / flat, kShadeMin,
                           kShadeMax);
      }
      h.shade[pixel] = static_cast<float>(shade);
    }
  });
  return h;
}

// ---------------------------------------------------------------------------------------------
// Colours

Rgb CoverageFieldColour(double value, double lo, double hi) {
  unsigned char rgb[3];
  CoverageColour(value, lo, hi, rgb);
  return {rgb[0], rgb[1], rgb[2]};
}

Rgb KColour(int k) {
  // A sequential ramp (light green → dark blue), one step per sensor, the last for k ≥ 8.
  static constexpr std::array<Rgb, 8> kRamp = {{{199, 233, 180},
                                                {127, 205, 187},
                                                {65, 182, 196},
                                                {29, 145, 192},
                                                {34, 94, 168},
                                                {37, 52, 148},
                                                {8, 29, 88},
                                                {4, 15, 50}}};
  if (k <= 0) return kZeroKColour;
  return kRamp[static_cast<std::size_t>(std::min(k, 8) - 1)];
}

namespace {

const char* ReasonHint(Reason r) {
  switch (r) {
    case Reason::kCovered: return "covered";
    case Reason::kOccluded: return "occluded (hidden)";
    case Reason::kViewAngle: return "view_angle (too oblique)";
    case Reason::kTooNear: return "too_near (z < z_min)";
    case Reason::kTooFar: return "too_far (z > z_max)";
    case Reason::kOutsideFov: return "outside_fov (receiver)";
    case Reason::kOutsideBeam: return "outside_beam (emitter)";
  }
  return "";
}

// Per-point colours and the legend of one map.
struct FieldColours {
  std::vector<cv::Vec3b> point;  // BGR per task point
  HeatmapLegend legend;
};

void SetContinuousTicks(HeatmapLegend& lg) {
  lg.tick_values.clear();
  lg.tick_labels.clear();
  if (!lg.has_range) return;
  constexpr int kIntervals = 4;
  if (lg.hi > lg.lo) {
    for (int i = 0; i <= kIntervals; ++i)
      lg.tick_values.push_back(i == kIntervals ? lg.hi : lg.lo + (lg.hi - lg.lo) * i / kIntervals);
  } else {
    lg.tick_values.push_back(lg.lo);
  }
  const int digits = draw::DigitsToSeparate(lg.lo, lg.hi, (lg.hi - lg.lo) / kIntervals);
  for (double v : lg.tick_values) lg.tick_labels.push_back(draw::FormatSignificant(v, digits));
}


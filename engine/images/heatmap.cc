#include "engine/images/heatmap.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "engine/base/cancel.h"
#include "engine/base/palette.h"
#include "engine/base/parallel.h"
#include "engine/images/draw.h"
#include "engine/images/png.h"
#include "engine/output/output.h"
#include "sensors/error.h"
#include "sensors/measure.h"
#include "sensors/region.h"

namespace flashcov {

namespace {

constexpr int kRowsPerBlock = 8;           // map rows per parallel block (fixed: determinism)
constexpr std::size_t kBandRows = 256;     // map rows a world held in parts exchanges at a time
constexpr double kUiReferenceSide = 1024;  // px of map side at which decorations have u = 1
constexpr double kUiMax = 2;
// Lambert shading: light from the north-west, above (the cartographic convention).
constexpr double kAmbient = 0.45, kDiffuse = 0.55;
constexpr double kShadeMin = 0.4, kShadeMax = 1.2;
constexpr double kMutedShading = 0.35;  // overview, uncovered: 0.4 … 1.2 becomes 0.79 … 1.07
// A height step between neighbouring pixels above max(kEdgeStepMin, kEdgeStepPerPixel ×
// resolution) is drawn as a dark line (the outline of a building); the per-pixel term keeps
// slopes up to about 68° free of lines.
constexpr double kEdgeStepMin = 0.5;  // m
constexpr double kEdgeStepPerPixel = 2.5;
constexpr double kEdgeDarken = 0.5;
constexpr double kCellPastel = 0.6;  // sensor field: cell colour = 0.6 palette + 0.4 white
constexpr double kLeafInsideTolerance = -1e-3;  // barycentric slack accepting a descended leaf
constexpr int kPanelGap = 24, kPanelEdge = 8;   // px at u = 1: map to legend, legend to edge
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

// The smallest barycentric of `p` in the leaf with corners k[0 … 9).
double LeafScore(const double* k, const Vec3& p) {
  const auto b =
      Barycentric(Vec3(k[0], k[1], k[2]), Vec3(k[3], k[4], k[5]), Vec3(k[6], k[7], k[8]), p);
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

namespace {

// The layout of a map over the local box [x0, x0 + dx] × [y1 − dy, y1] at `resolution`, its
// legend panel at least `min_panel` px (at u = 1) high. Sizes in double: a tiny resolution must
// not overflow an int (the caller checks the limits).
HeatmapLayout MakeLayout(double x0, double y1, double dx, double dy, double resolution,
                         int min_panel, std::array<double, 2>* size = nullptr) {
  HeatmapLayout l;
  l.resolution = resolution;
  const double w = std::max(1.0, std::ceil(dx / l.resolution - 1e-9));
  const double h = std::max(1.0, std::ceil(dy / l.resolution - 1e-9));
  const double ui = std::clamp(std::max(w, h) / kUiReferenceSide, 1.0, kUiMax);
  auto px = [&](int base) { return static_cast<int>(std::lround(base * ui)); };
  const double img_w = w + px(kMarginLeft) + px(kMarginRight);
  const double img_h =
      std::max(h, static_cast<double>(px(min_panel))) + px(kMarginTop) + px(kMarginBottom);
  if (size) *size = {img_w, img_h};
  if (img_w > kMaxImageSide || img_h > kMaxImageSide || img_w * img_h > kMaxImagePixels)
    return l;  // map_width 0: too large
  l.map_width = static_cast<int>(w);
  l.map_height = static_cast<int>(h);
  l.ui = ui;
  l.left = px(kMarginLeft);
  l.right = px(kMarginRight);
  l.top = px(kMarginTop);
  l.bottom = px(kMarginBottom);
  l.panel_height = std::max(l.map_height, px(min_panel));
  l.image_width = static_cast<int>(img_w);
  l.image_height = static_cast<int>(img_h);
  l.x0 = x0;
  l.y1 = y1;
  return l;
}

}  // namespace

HeatmapLayout ComputeHeatmapLayout(const Scene& scene, const World& world) {
  const double dx = world.bounds_max.x() - world.bounds_min.x();
  const double dy = world.bounds_max.y() - world.bounds_min.y();
  const double longest = std::max(dx, dy);
  const double resolution = scene.heatmap.resolution > 0
                                ? scene.heatmap.resolution
                                : (longest > 0 ? longest / kAutoLongestSide : 1.0);
  std::array<double, 2> size{};
  const HeatmapLayout l = MakeLayout(world.bounds_min.x(), world.bounds_max.y(), dx, dy, resolution,
                                     kMinPanelHeight, &size);
  if (l.map_width == 0) {
    throw InputError(
        scene.FileName(), "output.heatmap.resolution",
        Printf("%.6g m per px over a %.6g m x %.6g m scene makes a %.0f x %.0f px map; images are "
               "limited to %d px per side and %.0f Mpx: use a coarser resolution (or auto)",
               resolution, dx, dy, size[0], size[1], kMaxImageSide, kMaxImagePixels / 1e6));
  }
  return l;
}

// ---------------------------------------------------------------------------------------------
// First hits

namespace {

// The leaf (0 … count − 1) of a triangle's subdivision holding the hit at Embree barycentrics
// (u, v); score(i) is LeafScore of leaf i for the hit point.
template <class Score>
std::uint32_t LeafAtHit(std::uint32_t count, double u, double v, const Score& score) {
  const int depth = QuadDepth(count);
  if (depth >= 0) {
    // Descend the split of sensors/README.md, "Task points", in the parent's barycentrics (w0, w1,
    // w2) = (1−u−v, u, v): children (v0,m01,m20), (m01,v1,m12), (m20,m12,v2), (m01,m12,m20), leaves
    // depth-first.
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
    if (score(leaf) >= kLeafInsideTolerance) return leaf;
  }
  // A subdivision that is not uniform (or a hit the descent missed): the leaf containing the
  // point, else the nearest (largest smallest barycentric), ties to the lower index.
  std::uint32_t best = 0;
  double best_score = -kInf;
  for (std::uint32_t i = 0; i < count; ++i) {
    const double s = score(i);
    if (s > best_score) best_score = s, best = i;
  }
  return best;
}

// The corners of leaf `leaf` of a uniform subdivision of depth `depth` of (a, b, c), by the
// midpoints SubdivideTriangle takes (the same doubles as its leaves').
void PathCorners(Vec3 a, Vec3 b, Vec3 c, int depth, std::uint32_t leaf, double* k) {
  for (int level = depth - 1; level >= 0; --level) {
    const Vec3 m01 = (a + b) / 2, m12 = (b + c) / 2, m20 = (c + a) / 2;
    switch ((leaf >> (2 * level)) & 3u) {
      case 0:
        b = m01, c = m20;
        break;
      case 1:
        a = m01, c = m12;
        break;
      case 2:
        a = m20, b = m12;
        break;
      default:
        a = m01, b = m12, c = m20;
    }
  }
  for (int d = 0; d < 3; ++d) k[d] = a[d], k[3 + d] = b[d], k[6 + d] = c[d];
}

// TaskPointAtHit on a part of the world: the whole world's index of the point hit on held
// triangle `triangle`, its leaves' corners found from the triangle (a part keeps only its own).
// A leaf count of 4^d is a uniform subdivision of depth d, whose leaves PathCorners rebuilds:
// the 4^k triangles at depth k are congruent up to rounding, so their split decisions can differ
// only at the one depth where the longest edge is within rounding of max_edge, leaving leaves
// at depths d and d + 1; with m of the 4^d nodes at depth d split, there are 4^d + 3m leaves,
// a power of 4 only for m = 0 or m = 4^d. Any other count takes SubdivideTriangle's leaves.
std::uint32_t PartPointAtHit(const World& world, std::uint32_t triangle, double u, double v,
                             const Vec3& p) {
  const WorldPart& part = *world.part;
  if (part.triangle_points.empty()) return part.triangle_global[triangle];
  const std::uint32_t begin = part.triangle_points[2 * std::size_t{triangle}];
  const std::uint32_t count = part.triangle_points[2 * std::size_t{triangle} + 1] - begin;
  if (count <= 1) return begin;
  const std::uint32_t* t = &world.triangles[3 * std::size_t{triangle}];
  const Vec3 a = world.LocalVertex(t[0]), b = world.LocalVertex(t[1]), c = world.LocalVertex(t[2]);
  const int depth = QuadDepth(count);
  std::vector<double> leaves;  // all of them, for a subdivision that is not uniform
  return begin + LeafAtHit(count, u, v, [&](std::uint32_t i) {
           double k[9];
           if (depth >= 0) {
             PathCorners(a, b, c, depth, i, k);
             return LeafScore(k, p);
           }
           if (leaves.empty()) SubdivideTriangle(a, b, c, part.max_edge, leaves);
           return LeafScore(&leaves[9 * std::size_t{i}], p);
         });
}

}  // namespace

std::uint32_t TaskPointAtHit(const World& world, std::uint32_t triangle, double u, double v,
                             const Vec3& p) {
  const std::pair<std::uint32_t, std::uint32_t> points = world.PointsOfTriangle(triangle);
  const std::uint32_t begin = points.first, count = points.second - points.first;
  if (count <= 1 || world.points.corners.empty()) return begin;
  return begin + LeafAtHit(count, u, v, [&](std::uint32_t i) {
           return LeafScore(&world.points.corners[9 * std::size_t{begin + i}], p);
         });
}

MapHits ComputeMapHits(const Scene& scene, const World& world, const RayScene& rays) {
  return ComputeMapHits(world, rays, ComputeHeatmapLayout(scene, world));
}

namespace {

// The shade of a hit in percent, from its geometric normal (the side facing up).
std::uint8_t ShadeOf(const float ng[3]) {
  const Vec3 light = Vec3(-0.5, 0.5, 1.0).normalized();
  const double flat = kAmbient + kDiffuse * light.z();
  Vec3 n(ng[0], ng[1], ng[2]);
  const double len = n.norm();
  double shade = 1.0;
  if (len > 0) {
    n /= len;
    if (n.z() < 0) n = -n;  // seen from above: the side facing the viewer
    shade = std::clamp((kAmbient + kDiffuse * std::max(0.0, n.dot(light))) / flat, kShadeMin,
                       kShadeMax);
  }
  return static_cast<std::uint8_t>(std::lround(100 * shade));
}

// A part's own task points by the triangle they lie on: per held triangle, (index in the whole
// world, index in the part) by the former.
struct OwnedPoints {
  std::vector<std::uint32_t> begin;  // per held triangle, and the end
  std::vector<std::pair<std::uint32_t, std::uint32_t>> points;

  explicit OwnedPoints(const World& part) {
    const std::size_t n = part.points.size(), n_tri = part.TriangleCount();
    begin.assign(n_tri + 1, 0);
    for (std::size_t i = 0; i < n; ++i) ++begin[part.TriangleOfPoint(i) + 1];
    for (std::size_t k = 0; k < n_tri; ++k) begin[k + 1] += begin[k];
    points.resize(n);
    std::vector<std::uint32_t> at(begin.begin(), begin.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      points[at[part.TriangleOfPoint(i)]++] = {part.part->global_index[i],
                                               static_cast<std::uint32_t>(i)};
    for (std::size_t k = 0; k < n_tri; ++k)
      if (begin[k + 1] - begin[k] > 1)
        std::sort(points.begin() + begin[k], points.begin() + begin[k + 1]);
  }
  // Whether held triangle `triangle` has a point of the part's own.
  bool Holds(std::uint32_t triangle) const { return begin[triangle + 1] > begin[triangle]; }
  // The part's index of point `global` on held triangle `triangle`, kNoPoint when not its own.
  std::uint32_t Find(std::uint32_t triangle, std::uint32_t global) const {
    const auto first = points.begin() + begin[triangle],
               last = points.begin() + begin[triangle + 1];
    const auto it =
        std::lower_bound(first, last, std::pair<std::uint32_t, std::uint32_t>{global, 0});
    return it != last && it->first == global ? it->second : kNoPoint;
  }
};

constexpr NearestKey kNoKey{std::numeric_limits<float>::infinity(),
                            std::numeric_limits<std::int32_t>::max()};

bool Before(const NearestKey& a, const NearestKey& b) {
  return a.t < b.t || (a.t == b.t && a.triangle < b.triangle);
}

// ComputeMapHits, on a part with `owned` its own points.
MapHits CastMapHits(const World& world, const RayScene& rays, const HeatmapLayout& layout,
                    const MapPeers* peers, const OwnedPoints* owned) {
  MapHits h;
  h.layout = layout;
  const HeatmapLayout& L = h.layout;
  const std::size_t W = static_cast<std::size_t>(L.map_width);
  const std::size_t H = static_cast<std::size_t>(L.map_height);
  h.point.assign(W * H, kNoPoint);
  h.z.assign(W * H, std::numeric_limits<float>::quiet_NaN());
  h.shade.assign(W * H, 100);
  const double extent = (world.bounds_max - world.bounds_min).norm();
  const double z_top = world.bounds_max.z() + std::max(1.0, 1e-3 * extent);
  const float tfar = static_cast<float>(z_top - world.bounds_min.z() + 1.0);
  // On a part, a band of rows at a time: this process's first hit of each pixel of the band
  // (the part's point there where it owns it), then the least of every process's.
  const std::size_t band_rows = peers ? kBandRows : H;
  // The keys name the whole world's triangles as MPI's int.
  if (peers)
    FLASHCOV_CHECK_LE(world.part->total_triangles,
                      static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()));
  std::vector<NearestKey> mine, all;
  for (std::size_t b0 = 0; b0 < H; b0 += band_rows) {
    const std::size_t b1 = std::min(H, b0 + band_rows), first = b0 * W;
    if (peers) mine.assign((b1 - b0) * W, kNoKey);
    RunAgreed(peers, [&] {
      ParallelForBlocks(BlockCount(b1 - b0, kRowsPerBlock), [&](std::size_t block) {
        const std::size_t r0 = b0 + block * kRowsPerBlock, r1 = std::min(b1, r0 + kRowsPerBlock);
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
        rays.IntersectTiesToLowest(batch.data(), batch.size(), hits.data());
        for (std::size_t i = 0; i < batch.size(); ++i) {
          const Hit& hit = hits[i];
          if (hit.prim == kNoHit) continue;
          const std::size_t r = r0 + i / W, c = i % W, pixel = r * W + c;
          const Vec3 p(L.PixelX(static_cast<int>(c)), L.PixelY(static_cast<int>(r)), z_top - hit.t);
          h.shade[pixel] = ShadeOf(hit.ng);
          if (!peers) {
            h.point[pixel] = TaskPointAtHit(world, hit.prim, hit.u, hit.v, p);
            h.z[pixel] = static_cast<float>(p.z());
            continue;
          }
          mine[pixel - first] = {hit.t,
                                 static_cast<std::int32_t>(world.part->triangle_global[hit.prim])};
          if (owned->Holds(hit.prim))
            h.point[pixel] =
                owned->Find(hit.prim, PartPointAtHit(world, hit.prim, hit.u, hit.v, p));
        }
      });
    });
    if (!peers) continue;
    // The pixel is the whole world's where this process's hit is the least.
    all = mine;
    peers->NearestOfAll(all);
    RunAgreed(peers, [&] {
      for (std::size_t i = 0; i < all.size(); ++i) {
        const NearestKey& k = all[i];
        const std::size_t pixel = first + i;
        if (k.triangle != kNoKey.triangle) h.z[pixel] = static_cast<float>(z_top - k.t);
        if (mine[i].t != k.t || mine[i].triangle != k.triangle) h.point[pixel] = kNoPoint;
        if (h.point[pixel] == kNoPoint) h.shade[pixel] = 0;
      }
    });
  }
  if (!peers) return h;
  peers->OrToRoot(h.shade);
  if (peers->Root())
    for (std::size_t pixel = 0; pixel < W * H; ++pixel)
      if (std::isnan(h.z[pixel])) h.shade[pixel] = 100;
  return h;
}

}  // namespace

MapHits ComputeMapHits(const World& world, const RayScene& rays, const HeatmapLayout& layout,
                       const MapPeers* peers) {
  if (!peers) return CastMapHits(world, rays, layout, nullptr, nullptr);
  FLASHCOV_CHECK(world.part.has_value());
  const OwnedPoints owned(world);
  return CastMapHits(world, rays, layout, peers, &owned);
}

// The defaults of MapPeers, through AllGather.

namespace {

template <class T>
std::vector<std::uint8_t> BytesOf(const std::vector<T>& v) {
  std::vector<std::uint8_t> b(v.size() * sizeof(T));
  if (!b.empty()) std::memcpy(b.data(), v.data(), b.size());
  return b;
}

// Combines every process's copy of `values` into it, element by element.
template <class T, class Combine>
void CombineAll(const Peers& peers, std::vector<T>& values, const Combine& combine) {
  peers.Agree(nullptr);
  const auto all = peers.AllGather(BytesOf(values));
  for (const auto& bytes : all) {
    FLASHCOV_CHECK_EQ(bytes.size(), values.size() * sizeof(T));
    for (std::size_t i = 0; i < values.size(); ++i) {
      T other;
      std::memcpy(&other, bytes.data() + i * sizeof(T), sizeof(T));
      values[i] = combine(values[i], other);
    }
  }
}

}  // namespace

void MapPeers::NearestOfAll(std::vector<NearestKey>& keys) const {
  CombineAll(*this, keys,
             [](const NearestKey& a, const NearestKey& b) { return Before(b, a) ? b : a; });
}
void MapPeers::MinOfAll(std::vector<double>& values) const {
  CombineAll(*this, values, [](double a, double b) { return std::min(a, b); });
}
void MapPeers::MaxOfAll(std::vector<double>& values) const {
  CombineAll(*this, values, [](double a, double b) { return std::max(a, b); });
}
void MapPeers::OrToRoot(std::vector<std::uint8_t>& bytes) const {
  std::vector<std::uint8_t> mine = bytes;
  CombineAll(*this, mine, [](std::uint8_t a, std::uint8_t b) { return std::uint8_t(a | b); });
  if (Root()) bytes = std::move(mine);
}

// ---------------------------------------------------------------------------------------------
// Colours

Rgb CoverageFieldColour(double value, double lo, double hi) {
  unsigned char rgb[3];
  CoverageColour(value, lo, hi, rgb);
  return {rgb[0], rgb[1], rgb[2]};
}

Rgb OverviewRampColour(double value, double lo, double hi) {
  unsigned char rgb[3];
  OverviewColour(value, lo, hi, rgb);
  return {rgb[0], rgb[1], rgb[2]};
}

Rgb KColour(int k) {
  // Viridis-like steps from green to purple, then warm for many sensors (the last for k ≥ 8).
  static constexpr std::array<Rgb, 8> kRamp = {{{122, 209, 81},
                                                {34, 168, 132},
                                                {42, 120, 142},
                                                {65, 68, 135},
                                                {68, 1, 84},
                                                {120, 28, 109},
                                                {187, 55, 84},
                                                {237, 105, 37}}};
  if (k <= 0) return kZeroKColour;
  return kRamp[static_cast<std::size_t>(std::min(k, 8) - 1)];
}

namespace {

const char* ReasonHint(Reason r) {
  switch (r) {
    case Reason::kCovered:
      return "covered";
    case Reason::kOccluded:
      return "occluded (hidden)";
    case Reason::kViewAngle:
      return "view_angle (too oblique)";
    case Reason::kTooNear:
      return "too_near (z < z_min)";
    case Reason::kTooFar:
      return "too_far (z > z_max)";
    case Reason::kOutsideFov:
      return "outside_fov (receiver)";
    case Reason::kOutsideBeam:
      return "outside_beam (emitter)";
  }
  return "";
}

// The legend of one map and the colour of each task point on it, found as a pixel needs it
// (no array per task point: a city's tens of millions stay out of the map's memory).
struct FieldColours {
  HeatmapField field = HeatmapField::kOverview;
  const PointResults* pr = nullptr;
  HeatmapLegend legend;

  cv::Vec3b Colour(std::size_t t) const {
    const HeatmapLegend& lg = legend;
    switch (field) {
      case HeatmapField::kOverview:
        if (pr->k[t] > 0) return draw::Bgr3(OverviewRampColour(pr->coverage[t], lg.lo, lg.hi));
        return draw::Bgr3(kMutedReasonPalette[pr->reason[t]]);
      case HeatmapField::kCoverage:
        if (pr->Best(t) >= 0) return draw::Bgr3(CoverageFieldColour(pr->coverage[t], lg.lo, lg.hi));
        return draw::Bgr3(kNoSensorColour);
      case HeatmapField::kCovered:
        return draw::Bgr3(pr->k[t] > 0 ? kCoveredColour : kUncoveredColour);
      case HeatmapField::kK:
        return draw::Bgr3(KColour(pr->k[t]));
      case HeatmapField::kSensor:
        return draw::Bgr3(pr->Best(t) >= 0 ? Pastel(SensorColour(pr->Best(t))) : kNoSensorColour);
      case HeatmapField::kReason:
        return draw::Bgr3(kReasonPalette[pr->reason[t]]);
    }
    return draw::Bgr3(kNoSensorColour);
  }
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
  constexpr int kMinDigits = 3;
  const int digits =
      std::max(kMinDigits, draw::DigitsToSeparate(lg.lo, lg.hi, (lg.hi - lg.lo) / kIntervals));
  for (double v : lg.tick_values)
    lg.tick_labels.push_back(draw::FormatSignificant(v, digits, /*keep_zeros=*/true));
}

// The area in no Voronoi cell: the total less every cell's, 0 where that is rounding (below
// 1e-9 of the total).
double AreaOutsideEveryCell(const Evaluation& ev) {
  double none = ev.total_area;
  for (const SensorSummary& s : ev.sensors) none -= s.cell_area;
  return none > 1e-9 * ev.total_area ? none : 0.0;
}

FieldColours MakeFieldColours(const HeatmapRequest& q, const std::vector<PlacedSensor>& placed) {
  const TaskPoints& tp = q.world.points;
  const PointResults& pr = q.evaluation.points;
  const std::size_t n = tp.size();
  FLASHCOV_CHECK_EQ(pr.coverage.size(), n);
  const Evaluation& ev = q.evaluation;
  const double total = ev.total_area;
  FieldColours fc;
  fc.field = q.field;
  fc.pr = &pr;
  HeatmapLegend& lg = fc.legend;
  auto entry = [&](const std::string& label, const Rgb& colour) {
    lg.entries.push_back(label);
    lg.entry_colours.push_back(colour);
  };
  // A continuous field: its range over the points `each` visits (each(f) calls f(value) for
  // them); on a part, over every part's points.
  auto range = [&](const auto& each) {
    lg.continuous = true;
    lg.lo = kInf, lg.hi = -kInf;
    each([&](double v) { lg.lo = std::min(lg.lo, v), lg.hi = std::max(lg.hi, v); });
    if (q.peers) {
      std::vector<double> lo{lg.lo}, hi{lg.hi};
      q.peers->MinOfAll(lo);
      q.peers->MaxOfAll(hi);
      lg.lo = lo[0], lg.hi = hi[0];
    }
    lg.has_range = lg.lo <= lg.hi;
    if (!lg.has_range) lg.lo = lg.hi = 0;
    SetContinuousTicks(lg);
  };
  // Fields coloured by reason need an evaluation with reasons.
  if (q.field == HeatmapField::kOverview || q.field == HeatmapField::kReason)
    for (std::size_t t = 0; t < n; ++t) FLASHCOV_CHECK_LT(pr.reason[t], kReasonCount);

  switch (q.field) {
    case HeatmapField::kOverview: {
      // Covered points on the ramp of C (its ends their min and max), the rest muted by why.
      lg.heading = "covered: C = exp(-mu d_s)";
      lg.ramp_top = kOverviewRampTop;
      lg.note = "ends = covered points' min, max";
      range([&](const auto& f) {
        for (std::size_t t = 0; t < n; ++t)
          if (pr.k[t] > 0) f(pr.coverage[t]);
      });
      lg.entries.push_back("covered  " + Percent(ev.covered_area, total) + " (the bar)");
      lg.entry_colours.push_back(OverviewRampColour(0.5, 0, 1));
      for (int r = 1; r < kReasonCount; ++r)
        entry(std::string("not: ") + ReasonHint(static_cast<Reason>(r)) + "  " +
                  Percent(ev.area_by_reason[r], total),
              kMutedReasonPalette[r]);
      break;
    }
    case HeatmapField::kCoverage: {
      lg.heading = "max C = exp(-mu d_s)";
      lg.note = "ends = data min, max; C > 0 is not 'covered'";
      range([&](const auto& f) {
        for (std::size_t t = 0; t < n; ++t)
          if (pr.Best(t) >= 0) f(pr.coverage[t]);
      });
      // No C > 0 is no Voronoi cell (the parts' sums give every cell's area).
      entry("no sensor sees it  " + Percent(AreaOutsideEveryCell(ev), total), kNoSensorColour);
      break;
    }
    case HeatmapField::kCovered: {
      lg.heading = "covered by >= 1 sensor";
      entry("covered  " + Percent(ev.covered_area, total), kCoveredColour);
      entry("not covered  " + Percent(total - ev.covered_area, total), kUncoveredColour);
      break;
    }
    case HeatmapField::kK: {
      lg.heading = "k: sensors covering";
      int k_max = 1;
      for (std::size_t t = 0; t < n; ++t) k_max = std::max<int>(k_max, pr.k[t]);
      if (q.peers) {
        std::vector<double> most{static_cast<double>(k_max)};
        q.peers->MaxOfAll(most);
        k_max = static_cast<int>(most[0]);
      }
      // k ≥ 8 share the ramp's last colour: one entry "k >= 8" with their summed area.
      for (int k = 0; k <= std::min(k_max, 8); ++k) {
        double area = 0;
        for (std::size_t j = static_cast<std::size_t>(k); j < ev.k_histogram.size(); ++j) {
          area += ev.k_histogram[j];
          if (k < 8) break;
        }
        const std::string name = k == 0                  ? std::string("k = 0 (not covered)")
                                 : (k == 8 && k_max > 8) ? std::string("k >= 8")
                                                         : Printf("k = %d", k);
        entry(name + "  " + Percent(area, total), KColour(k));
      }
      break;
    }
    case HeatmapField::kSensor: {
      lg.heading = "Voronoi cell (best sensor)";
      for (std::size_t i = 0; i < placed.size(); ++i)
        entry(Printf("sensor %zu  ", i) + Percent(ev.sensors[i].cell_area, total),
              Pastel(SensorColour(i)));
      entry("none  " + Percent(AreaOutsideEveryCell(ev), total), kNoSensorColour);
      break;
    }
    case HeatmapField::kReason: {
      lg.heading = "why (not) covered";
      for (int r = 0; r < kReasonCount; ++r)
        entry(std::string(ReasonHint(static_cast<Reason>(r))) + "  " +
                  Percent(ev.area_by_reason[r], total),
              kReasonPalette[r]);
      break;
    }
  }
  return fc;
}

const char* FieldDescription(HeatmapField f) {
  switch (f) {
    case HeatmapField::kOverview:
      return "covered by C, the rest by why not";
    case HeatmapField::kCoverage:
      return "max C over the sensors, soft: not 'covered'";
    case HeatmapField::kCovered:
      return "covered or not";
    case HeatmapField::kK:
      return "number of sensors covering";
    case HeatmapField::kSensor:
      return "Voronoi cell = best sensor";
    case HeatmapField::kReason:
      return "why a point is (not) covered";
  }
  return "";
}

// Draws sensor i's marker: a filled circle in its colour, its index in a label box, and the
// boresight arrow (horizontal part) or a ring for a vertical boresight.
void DrawMarker(cv::Mat& img, cv::Point at, int index, const Vec3& boresight, const draw::Style& st,
                bool highlight) {
  const cv::Scalar colour = highlight ? draw::Bgr(SensorColour(index)) : cv::Scalar(150, 150, 150);
  const int radius = highlight ? st.Px(7) : st.Px(4);
  if (highlight) {
    const double h = std::hypot(boresight.x(), boresight.y());
    if (h >= kVerticalBoresight) {
      const double len = st.Px(30) + st.Px(50) * h;  // longer the more horizontal
      const cv::Point tip(at.x + static_cast<int>(std::lround(len * boresight.x() / h)),
                          at.y - static_cast<int>(std::lround(len * boresight.y() / h)));
      cv::arrowedLine(img, at, tip, draw::kWhite, st.Thick(4), cv::LINE_AA, 0, 0.25);
      cv::arrowedLine(img, at, tip, draw::kBlack, st.Thick(2), cv::LINE_AA, 0, 0.25);
    } else {
      cv::circle(img, at, st.Px(13), draw::kWhite, st.Thick(4), cv::LINE_AA);
      cv::circle(img, at, st.Px(13), draw::kBlack, st.Thick(2), cv::LINE_AA);
    }
  }
  cv::circle(img, at, radius, colour, cv::FILLED, cv::LINE_AA);
  cv::circle(img, at, radius, draw::kBlack, st.Thick(1), cv::LINE_AA);
  const std::string label = std::to_string(index);
  const double font = st.Font(highlight ? 0.5 : 0.4);
  const int thick = st.Thick(highlight ? 1.4 : 1);
  int baseline = 0;
  const cv::Size ts = draw::TextSize(label, font, thick, &baseline);
  const cv::Point org(at.x + radius + st.Px(3), at.y - radius - st.Px(2));
  const cv::Rect box(org.x - st.Px(2), org.y - ts.height - st.Px(2), ts.width + st.Px(4),
                     ts.height + st.Px(4) + baseline / 2);
  cv::rectangle(img, box, draw::kWhite, cv::FILLED);
  cv::rectangle(img, box, highlight ? draw::kBlack : cv::Scalar(150, 150, 150), 1);
  draw::Text(img, label, org, font, highlight ? draw::kBlack : draw::kDarkGrey, thick);
}

// What a map's drawing steps share: the request, the map's first hits and layout, the placed
// sensors and their frames, the style and the image being drawn.
struct MapCanvas {
  const HeatmapRequest& q;
  const MapHits& hits;
  const HeatmapLayout& L;
  const std::vector<PlacedSensor>& placed;
  const std::vector<SensorFrameT<double>>& frames;
  const draw::Style& st;
  cv::Mat& img;
  int W, H;  // the map's size in pixels
};

// Where sensor i's marker goes on the image.
cv::Point MarkerAt(const MapCanvas& c, std::size_t i) {
  const auto ip = c.L.ImagePoint(c.placed[i].pose.position.x(), c.placed[i].pose.position.y());
  return cv::Point(static_cast<int>(std::lround(ip[0])), static_cast<int>(std::lround(ip[1])));
}

// 1. Surface colours. Per map pixel the colour of the task point hit (B, G, R) and 1 where its
// shading is muted (`muted(point)`: the overview's uncovered tones stay lighter than its ramp
// on any slope), four bytes a pixel, 0 where nothing is hit. On a part, those of the pixels
// whose point it owns, merged on the root (each hit pixel has one owner).
template <class ColourOf, class Muted>
std::vector<std::uint8_t> PixelColours(const MapHits& hits, const MapPeers* peers,
                                       const ColourOf& colour_of, const Muted& muted) {
  std::vector<std::uint8_t> px(4 * hits.point.size(), 0);
  RunAgreed(peers, [&] {
    FaultPoint("map");
    const std::size_t n = hits.point.size();
    const std::size_t block = kRowsPerBlock * static_cast<std::size_t>(hits.layout.map_width);
    ParallelForBlocks(BlockCount(n, block), [&](std::size_t b) {
      for (std::size_t i = b * block, i1 = std::min(n, i + block); i < i1; ++i) {
        const std::uint32_t pt = hits.point[i];
        if (pt == kNoPoint) continue;
        const cv::Vec3b c = colour_of(pt);
        px[4 * i] = c[0], px[4 * i + 1] = c[1], px[4 * i + 2] = c[2];
        px[4 * i + 3] = muted(pt) ? 1 : 0;
      }
    });
  });
  if (peers) peers->OrToRoot(px);
  return px;
}

// The surface: each hit pixel's colour (PixelColours) × shade, dark where the height steps.
void DrawSurface(const MapCanvas& canvas, const std::vector<std::uint8_t>& colours) {
  const HeatmapLayout& L = canvas.L;
  const MapHits* hits = &canvas.hits;
  const int W = canvas.W, H = canvas.H;
  cv::Mat map = canvas.img(cv::Rect(L.left, L.top, W, H));
  const double step = std::max(kEdgeStepMin, kEdgeStepPerPixel * L.resolution);
  auto idx = [W](int r, int c) { return static_cast<std::size_t>(r) * W + c; };
  ParallelForBlocks(BlockCount(static_cast<std::size_t>(H), kRowsPerBlock), [&](std::size_t b) {
    const int r0 = static_cast<int>(b) * kRowsPerBlock, r1 = std::min(H, r0 + kRowsPerBlock);
    for (int r = r0; r < r1; ++r) {
      cv::Vec3b* row = map.ptr<cv::Vec3b>(r);
      for (int c = 0; c < W; ++c) {
        const float z = hits->z[idx(r, c)];
        if (std::isnan(z)) continue;
        bool edge = false;
        const int nb[4][2] = {{r - 1, c}, {r + 1, c}, {r, c - 1}, {r, c + 1}};
        for (const auto& q2 : nb) {
          if (q2[0] < 0 || q2[0] >= H || q2[1] < 0 || q2[1] >= W) continue;
          const float zn = hits->z[idx(q2[0], q2[1])];
          if (std::isnan(zn) || std::abs(zn - z) > step) edge = true;
        }
        const std::uint8_t* px = &colours[4 * idx(r, c)];
        double f = hits->Shade(idx(r, c));
        if (px[3]) f = 1 + kMutedShading * (f - 1);
        if (edge) f *= kEdgeDarken;
        row[c] = Scale(cv::Vec3b(px[0], px[1], px[2]), f);
      }
    }
  });
  cv::rectangle(canvas.img, cv::Rect(L.left - 1, L.top - 1, W + 2, H + 2), draw::kDarkGrey, 1);
}

// 2. Footprints: the map pixels whose hit point lies in a sensor's D_E.

// The map pixels that can hold D_E: the box of the truncated receiver pyramid's eight corners
// (D_E lies inside it, sensors/README.md, eq. 13-18), one pixel wider, clipped to the map.
cv::Rect RegionPixelRect(const SensingRegion& region, const SensorFrameT<double>& frame,
                         const HeatmapLayout& L) {
  double x_lo = kInf, x_hi = -kInf, y_lo = kInf, y_hi = -kInf;
  for (const double z : {region.z_min, region.z_max})
    for (const double sx : {-1.0, 1.0})
      for (const double sy : {-1.0, 1.0}) {
        const Vec3 p = frame.world_from_sensor *
                           Vec3(sx * z * region.tan_half_az, sy * z * region.tan_half_el, z) +
                       frame.position;
        x_lo = std::min(x_lo, p.x()), x_hi = std::max(x_hi, p.x());
        y_lo = std::min(y_lo, p.y()), y_hi = std::max(y_hi, p.y());
      }
  // In double, clamped to the map, before any cast (a far sensor must not overflow an int).
  auto col = [&](double x) {
    return std::clamp(std::floor((x - L.x0) / L.resolution), -1.0, L.map_width + 1.0);
  };
  auto row = [&](double y) {
    return std::clamp(std::floor((L.y1 - y) / L.resolution), -1.0, L.map_height + 1.0);
  };
  const int c0 = std::max(0, static_cast<int>(col(x_lo)) - 1);
  const int c1 = std::min(L.map_width - 1, static_cast<int>(col(x_hi)) + 1);
  const int r0 = std::max(0, static_cast<int>(row(y_hi)) - 1);
  const int r1 = std::min(L.map_height - 1, static_cast<int>(row(y_lo)) + 1);
  if (!(std::isfinite(x_lo) && std::isfinite(y_lo)) || c1 < c0 || r1 < r0) return {};
  return cv::Rect(c0, r0, c1 - c0 + 1, r1 - r0 + 1);
}

// The footprint within `rect` (map pixels): 255 where the hit point lies in D_E.
cv::Mat FootprintMask(const SensingRegion& region, const SensorFrameT<double>& frame,
                      const MapHits& hits, const cv::Rect& rect) {
  const HeatmapLayout& L = hits.layout;
  cv::Mat mask(rect.height, rect.width, CV_8UC1, cv::Scalar(0));
  ParallelForBlocks(BlockCount(static_cast<std::size_t>(rect.height), kRowsPerBlock),
                    [&](std::size_t b) {
                      const int r0 = static_cast<int>(b) * kRowsPerBlock;
                      const int r1 = std::min(rect.height, r0 + kRowsPerBlock);
                      for (int r = r0; r < r1; ++r) {
                        std::uint8_t* m = mask.ptr<std::uint8_t>(r);
                        const int mr = rect.y + r;
                        for (int c = 0; c < rect.width; ++c) {
                          const int mc = rect.x + c;
                          const float z = hits.z[static_cast<std::size_t>(mr) * L.map_width + mc];
                          if (std::isnan(z)) continue;
                          const Vec3 p(L.PixelX(mc), L.PixelY(mr), z);
                          if (InSensingRegion(region, SensorFromWorld<double>(frame, p)))
                            m[c] = 255;
                        }
                      }
                    });
  return mask;
}

// A sensor's footprint on a map: its outline and the box of its pixels (map pixels).
struct MapFootprint {
  std::vector<std::vector<cv::Point>> contours;
  cv::Rect box;  // empty: no map pixel lies in D_E
};

MapFootprint FindFootprint(const SensingRegion& region, const SensorFrameT<double>& frame,
                           const MapHits& hits) {
  MapFootprint f;
  const cv::Rect rect = RegionPixelRect(region, frame, hits.layout);
  if (rect.area() == 0) return f;
  cv::Mat mask = FootprintMask(region, frame, hits, rect);
  const cv::Rect inner = cv::boundingRect(mask);
  if (inner.area() == 0) return f;
  f.box = inner + rect.tl();
  cv::findContours(mask, f.contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE, rect.tl());
  return f;
}

// Every sensor's footprint on the shared map (side by side over the sensors).
std::vector<MapFootprint> FindFootprints(const Scene& scene,
                                         const std::vector<PlacedSensor>& placed,
                                         const std::vector<SensorFrameT<double>>& frames,
                                         const MapHits& hits) {
  std::vector<MapFootprint> out(placed.size());
  ParallelForBlocks(placed.size(), [&](std::size_t i) {
    out[i] = FindFootprint(scene.geometry[placed[i].model].region, frames[i], hits);
  });
  return out;
}

}  // namespace

std::vector<FootprintPixels> MapFootprintPixels(const Scene& scene,
                                                const std::vector<PlacedSensor>& placed,
                                                const MapHits& hits) {
  const std::vector<SensorFrameT<double>> frames = SensorFrames(placed);
  std::vector<FootprintPixels> out(placed.size());
  ParallelForBlocks(placed.size(), [&](std::size_t i) {
    const SensingRegion& region = scene.geometry[placed[i].model].region;
    const cv::Rect rect = RegionPixelRect(region, frames[i], hits.layout);
    if (rect.area() == 0) return;
    const cv::Mat mask = FootprintMask(region, frames[i], hits, rect);
    FootprintPixels& f = out[i];
    f.x = rect.x, f.y = rect.y, f.width = rect.width, f.height = rect.height;
    f.mask.resize(static_cast<std::size_t>(rect.area()));
    for (int r = 0; r < rect.height; ++r) {
      const std::uint8_t* m = mask.ptr<std::uint8_t>(r);
      for (int c = 0; c < rect.width; ++c)
        f.mask[static_cast<std::size_t>(r) * rect.width + c] = m[c] != 0;
    }
  });
  return out;
}

namespace {

// The outline of a footprint, drawn with a dark casing so it shows on any colour.
void DrawOutline(cv::Mat& img, const MapFootprint& f, cv::Point offset, const cv::Scalar& colour,
                 const draw::Style& st) {
  cv::drawContours(img, f.contours, -1, draw::kBlack, st.Thick(4), cv::LINE_8, cv::noArray(),
                   INT_MAX, offset);
  cv::drawContours(img, f.contours, -1, colour, st.Thick(2), cv::LINE_8, cv::noArray(), INT_MAX,
                   offset);
}

// 3. Paths (file coordinates), the start marked by a square.
void DrawPaths(const MapCanvas& canvas) {
  const HeatmapRequest& q = canvas.q;
  const draw::Style& st = canvas.st;
  cv::Mat& img = canvas.img;
  for (std::size_t i = 0; i < q.paths->size() && i < canvas.placed.size(); ++i) {
    if (q.only_sensor >= 0 && static_cast<int>(i) != q.only_sensor) continue;
    const std::vector<Vec3>& path = (*q.paths)[i];
    if (path.empty()) continue;
    std::vector<cv::Point> pts;
    for (const Vec3& p : path) {
      const Vec3 lp = q.world.ToLocal(p);
      const auto ip = canvas.L.ImagePoint(lp.x(), lp.y());
      pts.emplace_back(static_cast<int>(std::lround(ip[0])), static_cast<int>(std::lround(ip[1])));
    }
    const cv::Scalar colour = draw::Bgr(SensorColour(i));
    cv::polylines(img, pts, false, draw::kWhite, st.Thick(4), cv::LINE_AA);
    cv::polylines(img, pts, false, colour, st.Thick(2), cv::LINE_AA);
    const int s = st.Px(6);
    const cv::Rect start(pts.front().x - s, pts.front().y - s, 2 * s, 2 * s);
    cv::rectangle(img, start, draw::kWhite, cv::FILLED);
    cv::rectangle(img, start, colour, st.Thick(2));
  }
}

// 4. Markers (the selected sensor last, on top); on a framed map only those inside it. Returns
// whether a selected sensor's boresight is vertical (drawn as a ring, which the key explains).
bool DrawMarkers(const MapCanvas& canvas) {
  const HeatmapRequest& q = canvas.q;
  const std::vector<SensorFrameT<double>>& frames = canvas.frames;
  const cv::Rect map_rect(canvas.L.left, canvas.L.top, canvas.W, canvas.H);
  bool any_vertical = false;
  for (std::size_t i = 0; i < canvas.placed.size(); ++i) {
    const bool selected = q.only_sensor < 0 || static_cast<int>(i) == q.only_sensor;
    if (selected &&
        std::hypot(frames[i].boresight.x(), frames[i].boresight.y()) < kVerticalBoresight)
      any_vertical = true;
    if (q.only_sensor >= 0) {
      // A framed map: the other sensors inside it, clipped to the map.
      if (selected || !map_rect.contains(MarkerAt(canvas, i))) continue;
      cv::Mat map = canvas.img(map_rect);
      DrawMarker(map, MarkerAt(canvas, i) - map_rect.tl(), static_cast<int>(i), frames[i].boresight,
                 canvas.st, false);
      continue;
    }
    DrawMarker(canvas.img, MarkerAt(canvas, i), static_cast<int>(i), frames[i].boresight, canvas.st,
               selected);
  }
  if (q.only_sensor >= 0)
    DrawMarker(canvas.img, MarkerAt(canvas, q.only_sensor), q.only_sensor,
               frames[q.only_sensor].boresight, canvas.st, true);
  return any_vertical;
}

// 5. Title: what this is, H and the covered fraction (engine/README.md note: images show both).
void DrawTitle(const MapCanvas& canvas) {
  const HeatmapRequest& q = canvas.q;
  const HeatmapLayout& L = canvas.L;
  const draw::Style& st = canvas.st;
  const Evaluation& ev = q.evaluation;
  const int text_w = L.image_width - 2 * L.left;
  std::string line1, line2;
  if (q.only_sensor >= 0) {
    const int i = q.only_sensor;
    const SensorSpec& s = q.sensors[i];
    line1 = Printf("%s | sensor %d (%s) at [%.2f, %.2f, %.2f]: what it covers", q.title.c_str(), i,
                   s.model.c_str(), s.pose.position.x(), s.pose.position.y(), s.pose.position.z());
    line2 = Printf(
        "sensor %d covers %.4g m^2 = %.2f %% of the area | its cell %.4g m^2, cell H %.5g"
        " | all sensors: H = %.6g, covered %.2f %%",
        i, ev.sensors[i].covered_area,
        ev.total_area > 0 ? 100 * ev.sensors[i].covered_area / ev.total_area : 0.0,
        ev.sensors[i].cell_area, ev.sensors[i].cell_H, ev.H, 100 * ev.covered_fraction);
  } else {
    line1 = Printf("%s | field: %s (%s)", q.title.c_str(), HeatmapFieldName(q.field),
                   FieldDescription(q.field));
    line2 = Printf(
        "H = %.6g (H_normalized %.4f) | covered %.2f %% of %.6g m^2 | %zu sensors | "
        "%.3g m per px",
        ev.H, ev.H_normalized, 100 * ev.covered_fraction, ev.total_area, canvas.placed.size(),
        L.resolution);
  }
  draw::Text(canvas.img, line1, {L.left, st.Px(26)}, st.Font(0.62), draw::kBlack, st.Thick(1.6),
             text_w);
  draw::Text(canvas.img, line2, {L.left, st.Px(52)}, st.Font(0.48), draw::kBlack, st.Thick(1.2),
             text_w);
}

// 6. The legend panel right of the map: its place, its text and rows, and the height `y` it
// has been filled down to.
struct LegendPanel {
  int px0, panel_w, panel_bottom;
  double font;
  int thick, row_h, sw;
  int y;
};

LegendPanel MakeLegendPanel(const MapCanvas& canvas) {
  const HeatmapLayout& L = canvas.L;
  const draw::Style& st = canvas.st;
  LegendPanel p;
  p.px0 = L.left + canvas.W + st.Px(kPanelGap);
  p.panel_w = L.image_width - p.px0 - st.Px(kPanelEdge);
  p.panel_bottom = L.top + L.panel_height;
  p.font = st.Font(0.45);
  p.thick = st.Thick(1.1);
  p.row_h = st.Px(24), p.sw = st.Px(16);
  p.y = L.top + st.Px(14);
  return p;
}

// A continuous field's colour bar with its ticks, or the note that no point has a value.
void DrawColourBar(const MapCanvas& canvas, const HeatmapLegend& lg, LegendPanel& p) {
  const draw::Style& st = canvas.st;
  cv::Mat& img = canvas.img;
  int& y = p.y;
  if (lg.has_range) {
    // A shorter bar on per-sensor maps leaves room for the zoom on the footprint.
    const double bar_share = canvas.q.only_sensor >= 0 ? 0.3 : 0.45;
    const int bar_h =
        std::clamp(static_cast<int>(bar_share * canvas.L.panel_height), st.Px(120), st.Px(300));
    const cv::Rect bar(p.px0, y, st.Px(22), bar_h);
    std::vector<double> f;
    for (double v : lg.tick_values)
      f.push_back(lg.hi > lg.lo ? (v - lg.lo) / (lg.hi - lg.lo) : 1.0);
    draw::ColourBar(
        img, bar,
        [&lg](double s) {
          return draw::Bgr3(lg.ramp_top < 1 ? OverviewRampColour(s, 0.0, 1.0)
                                            : CoverageFieldColour(s, 0.0, 1.0));
        },
        f, lg.tick_labels, st, p.font);
    y += bar_h + st.Px(10);
    draw::Text(img, lg.note.empty() ? std::string("ends = data min, max") : lg.note,
               {p.px0, y + st.Px(12)}, st.Font(0.38), draw::kDarkGrey, st.Thick(1), p.panel_w);
    y += st.Px(24);
  } else {
    draw::Text(img, "no point has a value", {p.px0, y + st.Px(12)}, p.font, draw::kBlack, p.thick,
               p.panel_w);
    y += p.row_h;
  }
}

// The legend's heading, colour bar (a continuous field) and entries.
void DrawLegend(const MapCanvas& canvas, const HeatmapLegend& lg, LegendPanel& p) {
  const draw::Style& st = canvas.st;
  cv::Mat& img = canvas.img;
  const int px0 = p.px0, panel_w = p.panel_w, panel_bottom = p.panel_bottom;
  const double font = p.font;
  const int thick = p.thick, row_h = p.row_h, sw = p.sw;
  int& y = p.y;
  draw::Text(img, lg.heading, {px0, y}, st.Font(0.52), draw::kBlack, st.Thick(1.5), panel_w);
  y += lg.continuous ? st.Px(24) : st.Px(14);
  if (lg.continuous) DrawColourBar(canvas, lg, p);
  for (std::size_t e = 0; e < lg.entries.size(); ++e) {
    if (y + 2 * row_h > panel_bottom && e + 1 < lg.entries.size()) {
      draw::Text(img, Printf("... %zu more", lg.entries.size() - e), {px0, y + sw - st.Px(2)}, font,
                 draw::kBlack, thick, panel_w);
      y += row_h;
      break;
    }
    draw::Swatch(img, {px0, y}, sw, draw::Bgr(lg.entry_colours[e]));
    draw::Text(img, lg.entries[e], {px0 + sw + st.Px(8), y + sw - st.Px(2)}, font, draw::kBlack,
               thick, panel_w - sw - st.Px(8));
    y += row_h;
  }
  if (!lg.continuous && y + row_h <= panel_bottom) {
    // Walls count in the area shares but are edge-on, so unseen, from above.
    draw::Text(img, "% of the area, walls included", {px0, y + st.Px(10)}, st.Font(0.38),
               draw::kDarkGrey, st.Thick(1), panel_w);
    y += st.Px(20);
  }
}

// Key to the symbols.
void DrawKey(const MapCanvas& canvas, bool any_vertical, LegendPanel& p) {
  const HeatmapRequest& q = canvas.q;
  const draw::Style& st = canvas.st;
  cv::Mat& img = canvas.img;
  const int px0 = p.px0, panel_w = p.panel_w, panel_bottom = p.panel_bottom;
  const int row_h = p.row_h, sw = p.sw;
  int& y = p.y;
  y += st.Px(14);
  auto key_row = [&](const std::string& label, auto&& symbol) {
    if (y + row_h > panel_bottom) return;
    symbol(cv::Point(px0 + sw / 2, y + sw / 2));
    draw::Text(img, label, {px0 + sw + st.Px(16), y + sw - st.Px(2)}, st.Font(0.42), draw::kBlack,
               st.Thick(1), panel_w - sw - st.Px(16));
    y += row_h;
  };
  if (y + row_h < panel_bottom)
    draw::Text(img, "key", {px0, y + st.Px(12)}, st.Font(0.5), draw::kBlack, st.Thick(1.5));
  y += st.Px(22);
  const cv::Scalar key_colour = draw::Bgr(SensorColour(q.only_sensor >= 0 ? q.only_sensor : 0));
  key_row("sensor and its index", [&](cv::Point c) {
    cv::circle(img, c, st.Px(7), key_colour, cv::FILLED, cv::LINE_AA);
    cv::circle(img, c, st.Px(7), draw::kBlack, st.Thick(1), cv::LINE_AA);
  });
  key_row("footprint: D_E on the surface", [&](cv::Point c) {
    cv::line(img, {c.x - st.Px(12), c.y}, {c.x + st.Px(12), c.y}, draw::kBlack, st.Thick(4));
    cv::line(img, {c.x - st.Px(12), c.y}, {c.x + st.Px(12), c.y}, key_colour, st.Thick(2));
  });
  key_row("boresight (horizontal part)", [&](cv::Point c) {
    cv::arrowedLine(img, {c.x - st.Px(12), c.y}, {c.x + st.Px(12), c.y}, draw::kBlack, st.Thick(2),
                    cv::LINE_AA, 0, 0.35);
  });
  if (any_vertical)
    key_row("ring: boresight vertical", [&](cv::Point c) {
      cv::circle(img, c, st.Px(9), draw::kBlack, st.Thick(2), cv::LINE_AA);
    });
  if (q.paths)
    key_row("path (square = start)", [&](cv::Point c) {
      cv::line(img, {c.x - st.Px(12), c.y}, {c.x + st.Px(12), c.y}, key_colour, st.Thick(2));
      cv::rectangle(img, cv::Rect(c.x - st.Px(12) - st.Px(4), c.y - st.Px(4), st.Px(8), st.Px(8)),
                    key_colour, st.Thick(2));
    });
  key_row("dark line: height step", [&](cv::Point c) {
    cv::line(img, {c.x - st.Px(12), c.y}, {c.x + st.Px(12), c.y}, cv::Scalar(60, 60, 60),
             st.Thick(2));
  });
}

// 7. Scale bar (a round length) and the extent in file coordinates.
void DrawScaleBar(const MapCanvas& canvas) {
  const HeatmapLayout& L = canvas.L;
  const draw::Style& st = canvas.st;
  cv::Mat& img = canvas.img;
  const int W = canvas.W, H = canvas.H;
  const int text_w = L.image_width - 2 * L.left;
  const int sy = L.top + L.panel_height + st.Px(14);
  const double bar_m = draw::NiceFloor(std::max(L.resolution, 0.25 * W * L.resolution));
  const int bar_px = std::max(2, static_cast<int>(std::lround(bar_m / L.resolution)));
  const int bh = st.Px(8);
  cv::rectangle(img, cv::Rect(L.left, sy, bar_px / 2, bh), draw::kBlack, cv::FILLED);
  cv::rectangle(img, cv::Rect(L.left, sy, bar_px, bh), draw::kBlack, st.Thick(1));
  draw::Text(img, draw::FormatSignificant(bar_m, 6) + " m", {L.left + bar_px + st.Px(8), sy + bh},
             st.Font(0.48), draw::kBlack, st.Thick(1.2));
  const Vec3 lo = canvas.q.world.ToFile(Vec3(L.x0, L.y1 - H * L.resolution, 0));
  const Vec3 hi = canvas.q.world.ToFile(Vec3(L.x0 + W * L.resolution, L.y1, 0));
  draw::Text(img,
             Printf("top view, north (+y) up | x %.2f .. %.2f m, y %.2f .. %.2f m (scene file "
                    "coordinates) | %d x %d px",
                    lo.x(), hi.x(), lo.y(), hi.y(), W, H),
             {L.left, sy + bh + st.Px(26)}, st.Font(0.4), draw::kDarkGrey, st.Thick(1), text_w);
}

// ---------------------------------------------------------------------------------------------
// sensor_<i>.png: each sensor's map, framed on what it reaches.

constexpr int kSensorMapSide = 600;      // px: the longer side of a per-sensor map's frame
constexpr int kSensorPanelHeight = 660;  // px at u = 1: legend, key and locator
constexpr double kFramePad = 0.12;       // of the frame's longer side, on every side
constexpr double kMinFrameShared = 16;   // the frame's shortest side, in shared-map pixels
constexpr double kCellReach = 2;         // the framed part of a cell: within 2 z_max
constexpr int kLocatorMaxHeight = 160;   // px at u = 1

// What every per-sensor map of one evaluation shares, computed once: per sensor the range of
// its own C over the points it covers, the box of its Voronoi cell (local x, y of the task
// points' centroids) and its footprint on the shared map; and the locator, a small grey view of
// the whole scene.
struct SensorMapShared {
  std::vector<double> c_lo, c_hi;           // +inf, −inf for a sensor covering nothing
  std::vector<std::array<double, 4>> cell;  // x_lo, y_lo, x_hi, y_hi (inf: empty)
  std::vector<MapFootprint> footprints;     // on `hits`
  cv::Mat locator;                          // BGR, the whole map scaled down
  double locator_scale = 1;                 // locator px per shared-map px
};

SensorMapShared MakeSensorMapShared(const HeatmapRequest& q,
                                    const std::vector<PlacedSensor>& placed,
                                    const std::vector<SensorFrameT<double>>& frames,
                                    const MapHits& hits, std::vector<MapFootprint> footprints) {
  const TaskPoints& tp = q.world.points;
  const PointResults& pr = q.evaluation.points;
  const std::size_t n = tp.size(), m = placed.size();
  SensorMapShared sh;
  sh.footprints = std::move(footprints);
  // Per block of points, per sensor: min and max of its C where it covers, its cell's box.
  // Min and max do not depend on the order they are taken in: the same for any thread count.
  struct Acc {
    std::vector<double> lo, hi;
    std::vector<std::array<double, 4>> cell;
  };
  auto fresh = [m] {
    return Acc{std::vector<double>(m, kInf), std::vector<double>(m, -kInf),
               std::vector<std::array<double, 4>>(m, {kInf, kInf, -kInf, -kInf})};
  };
  tbb::enumerable_thread_specific<Acc> accs(fresh);
  constexpr std::size_t kPointsPerBlock = 1 << 14;
  ParallelForBlocks(BlockCount(n, kPointsPerBlock), [&](std::size_t b) {
    Acc& a = accs.local();
    const std::size_t t0 = b * kPointsPerBlock, t1 = std::min(n, t0 + kPointsPerBlock);
    for (std::size_t t = t0; t < t1; ++t) {
      const int best = pr.Best(t);
      if (best < 0) continue;  // no C > 0: neither covered nor in a cell
      // The cell within kCellReach z_max of the sensor (horizontally): with the soft measure a
      // cell can have a few points at the horizon, which would frame the whole scene.
      const Vec3& at = placed[best].pose.position;
      const double reach = kCellReach * q.scene.geometry[placed[best].model].region.z_max;
      if (std::hypot(tp.cx[t] - at.x(), tp.cy[t] - at.y()) <= reach) {
        auto& box = a.cell[best];
        box[0] = std::min(box[0], tp.cx[t]), box[1] = std::min(box[1], tp.cy[t]);
        box[2] = std::max(box[2], tp.cx[t]), box[3] = std::max(box[3], tp.cy[t]);
      }
      for (const std::uint16_t i : pr.Covering(t)) {
        const double c = MeasurePoint<double>(q.scene.geometry[placed[i].model], frames[i],
                                              tp.Centroid(t), tp.Normal(t))
                             .coverage;
        a.lo[i] = std::min(a.lo[i], c), a.hi[i] = std::max(a.hi[i], c);
      }
    }
  });
  Acc all = fresh();
  accs.combine_each([&](const Acc& a) {
    for (std::size_t i = 0; i < m; ++i) {
      all.lo[i] = std::min(all.lo[i], a.lo[i]), all.hi[i] = std::max(all.hi[i], a.hi[i]);
      for (int k = 0; k < 2; ++k) all.cell[i][k] = std::min(all.cell[i][k], a.cell[i][k]);
      for (int k = 2; k < 4; ++k) all.cell[i][k] = std::max(all.cell[i][k], a.cell[i][k]);
    }
  });
  if (q.peers) {  // over every part's points
    std::vector<double> lo = all.lo, hi = all.hi;
    for (const auto& c : all.cell)
      lo.insert(lo.end(), {c[0], c[1]}), hi.insert(hi.end(), {c[2], c[3]});
    q.peers->MinOfAll(lo);
    q.peers->MaxOfAll(hi);
    for (std::size_t i = 0; i < m; ++i) {
      all.lo[i] = lo[i], all.hi[i] = hi[i];
      all.cell[i] = {lo[m + 2 * i], lo[m + 2 * i + 1], hi[m + 2 * i], hi[m + 2 * i + 1]};
    }
  }
  sh.c_lo = std::move(all.lo);
  sh.c_hi = std::move(all.hi);
  sh.cell = std::move(all.cell);

  // The locator: the shaded surface in grey, scaled to the legend panel's width.
  const HeatmapLayout& L = hits.layout;
  cv::Mat grey(L.map_height, L.map_width, CV_8UC3, draw::Bgr(kBackgroundColour));
  for (int r = 0; r < L.map_height; ++r) {
    cv::Vec3b* row = grey.ptr<cv::Vec3b>(r);
    for (int c = 0; c < L.map_width; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * L.map_width + c;
      if (!std::isnan(hits.z[i])) row[c] = Scale(draw::Bgr3(kNoSensorColour), hits.Shade(i));
    }
  }
  const int width = kMarginRight - kPanelGap - kPanelEdge;  // the legend panel's, at u = 1
  sh.locator_scale = std::min(static_cast<double>(width) / L.map_width,
                              static_cast<double>(kLocatorMaxHeight) / L.map_height);
  const cv::Size size(std::max(1, static_cast<int>(std::lround(L.map_width * sh.locator_scale))),
                      std::max(1, static_cast<int>(std::lround(L.map_height * sh.locator_scale))));
  cv::resize(grey, sh.locator, size, 0, 0, cv::INTER_AREA);
  return sh;
}

// The frame of sensor i's map (local x, y): its marker, its footprint on the shared map and its
// cell, padded; at least kMinFrameShared shared-map pixels a side.
std::array<double, 4> SensorFrameBox(const SensorMapShared& sh, const MapHits& hits,
                                     const std::vector<PlacedSensor>& placed, std::size_t i) {
  const HeatmapLayout& L = hits.layout;
  const Vec3& at = placed[i].pose.position;
  double x0 = at.x(), y0 = at.y(), x1 = at.x(), y1 = at.y();
  auto add = [&](double xa, double ya, double xb, double yb) {
    x0 = std::min(x0, xa), y0 = std::min(y0, ya), x1 = std::max(x1, xb), y1 = std::max(y1, yb);
  };
  const cv::Rect& f = sh.footprints[i].box;
  if (f.area() > 0)
    add(L.x0 + f.x * L.resolution, L.y1 - (f.y + f.height) * L.resolution,
        L.x0 + (f.x + f.width) * L.resolution, L.y1 - f.y * L.resolution);
  const auto& c = sh.cell[i];
  if (c[0] <= c[2]) add(c[0], c[1], c[2], c[3]);
  const double min_side = kMinFrameShared * L.resolution;
  const double pad = kFramePad * std::max({x1 - x0, y1 - y0, min_side});
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  const double hx = 0.5 * std::max(x1 - x0, min_side) + pad;
  const double hy = 0.5 * std::max(y1 - y0, min_side) + pad;
  return {cx - hx, cy - hy, cx + hx, cy + hy};
}

// The legend of sensor i's map: its own C = exp(−μ d_s) (eq. 28, V = 1) on the points it covers.
HeatmapLegend SensorLegend(const SensorMapShared& sh, int i) {
  HeatmapLegend lg;
  lg.heading = Printf("C of sensor %d where it covers", i);
  lg.continuous = true;
  lg.has_range = sh.c_lo[i] <= sh.c_hi[i];
  lg.lo = lg.has_range ? sh.c_lo[i] : 0;
  lg.hi = lg.has_range ? sh.c_hi[i] : 0;
  SetContinuousTicks(lg);
  lg.entries = {std::string("its cell (best sensor), not covered by it"),
                Printf("not covered by sensor %d", i)};
  lg.entry_colours = {kOwnCellColour, kNoSensorColour};
  return lg;
}

// The locator at the bottom of the panel: the whole scene, the frame on it and the sensor.
void DrawLocator(const MapCanvas& canvas, const SensorMapShared& sh, const MapHits& shared,
                 const std::array<double, 4>& frame, LegendPanel& p) {
  const draw::Style& st = canvas.st;
  cv::Mat& img = canvas.img;
  const cv::Mat& loc = sh.locator;
  const int x = p.px0, y = p.y + st.Px(40);
  if (y + loc.rows > p.panel_bottom || x + loc.cols > img.cols) return;  // no room left
  draw::Text(img, "where: the framed area on the whole scene", {x, y - st.Px(6)}, st.Font(0.4),
             draw::kBlack, st.Thick(1), p.panel_w);
  loc.copyTo(img(cv::Rect(x, y, loc.cols, loc.rows)));
  cv::rectangle(img, cv::Rect(x - 1, y - 1, loc.cols + 2, loc.rows + 2), draw::kDarkGrey, 1);
  const HeatmapLayout& L = shared.layout;
  auto to_loc = [&](double lx, double ly) {
    return cv::Point(
        x + static_cast<int>(std::lround((lx - L.x0) / L.resolution * sh.locator_scale)),
        y + static_cast<int>(std::lround((L.y1 - ly) / L.resolution * sh.locator_scale)));
  };
  const cv::Point a = to_loc(frame[0], frame[3]), b = to_loc(frame[2], frame[1]);
  const cv::Scalar colour = draw::Bgr(SensorColour(canvas.q.only_sensor));
  cv::Rect box(a, b);
  if (box.width < st.Px(6) || box.height < st.Px(6)) {
    // Too small to see: a ring around it.
    const cv::Point c((a.x + b.x) / 2, (a.y + b.y) / 2);
    cv::circle(img, c, st.Px(9), draw::kBlack, st.Thick(3), cv::LINE_AA);
    cv::circle(img, c, st.Px(9), colour, st.Thick(1.5), cv::LINE_AA);
  }
  cv::rectangle(img, box, draw::kBlack, st.Thick(3));
  cv::rectangle(img, box, colour, st.Thick(1));
}

// The pixels of a BGR image as R, G, B bytes, row by row.
std::vector<std::uint8_t> RgbBytes(const cv::Mat& bgr) {
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(bgr.rows) * bgr.cols * 3);
  std::size_t at = 0;
  for (int r = 0; r < bgr.rows; ++r)
    for (int c = 0; c < bgr.cols; ++c, at += 3) {
      const cv::Vec3b& p = bgr.at<cv::Vec3b>(r, c);
      rgb[at] = p[2], rgb[at + 1] = p[1], rgb[at + 2] = p[0];
    }
  return rgb;
}

// sensor_<i>.png: its own rays over its frame, its C where it covers, its cell, its outline.
// On a part (base.peers), `owned` are its own points.
HeatmapImage RenderSensorMap(const HeatmapRequest& base, const MapHits& shared,
                             const SensorMapShared& sh, const std::vector<PlacedSensor>& placed,
                             const std::vector<SensorFrameT<double>>& frames, int i,
                             const OwnedPoints* owned) {
  HeatmapRequest q = base;
  q.only_sensor = i;
  const std::array<double, 4> frame = SensorFrameBox(sh, shared, placed, i);
  const double dx = frame[2] - frame[0], dy = frame[3] - frame[1];
  const HeatmapLayout L =
      MakeLayout(frame[0], frame[3], dx, dy, std::max(dx, dy) / kSensorMapSide, kSensorPanelHeight);
  FLASHCOV_CHECK(L.map_width > 0);
  const MapHits hits = CastMapHits(q.world, q.rays, L, q.peers, owned);
  const draw::Style st{L.ui};
  HeatmapImage out;
  out.layout = L;
  out.legend = SensorLegend(sh, i);

  const TaskPoints& tp = q.world.points;
  const PointResults& pr = q.evaluation.points;
  const SensorGeometry& g = q.scene.geometry[placed[i].model];
  const bool has_range = out.legend.has_range;
  const double lo = out.legend.lo, hi = out.legend.hi;
  const std::vector<std::uint8_t> colours = PixelColours(
      hits, q.peers,
      [&](std::uint32_t t) {
        if (has_range && pr.CoveredBy(t, i)) {
          const double c =
              MeasurePoint<double>(g, frames[i], tp.Centroid(t), tp.Normal(t)).coverage;
          return draw::Bgr3(CoverageFieldColour(c, lo, hi));
        }
        return draw::Bgr3(pr.Best(t) == i ? kOwnCellColour : kNoSensorColour);
      },
      [](std::uint32_t) { return false; });
  if (q.peers && !q.peers->Root()) return out;  // the root draws
  cv::Mat img(L.image_height, L.image_width, CV_8UC3, draw::Bgr(kBackgroundColour));
  const MapCanvas canvas{q, hits, L, placed, frames, st, img, L.map_width, L.map_height};
  DrawSurface(canvas, colours);
  DrawOutline(img, FindFootprint(g.region, frames[i], hits), cv::Point(L.left, L.top),
              draw::Bgr(SensorColour(i)), st);
  const bool any_vertical = DrawMarkers(canvas);
  DrawTitle(canvas);
  LegendPanel panel = MakeLegendPanel(canvas);
  DrawLegend(canvas, out.legend, panel);
  DrawKey(canvas, any_vertical, panel);
  DrawLocator(canvas, sh, shared, frame, panel);
  DrawScaleBar(canvas);
  out.png = draw::EncodeMapPng(img);
  if (q.keep_rgb) out.rgb = RgbBytes(img);
  return out;
}

// heatmap.png (before.png, after.png): the field over the whole scene.
HeatmapImage RenderWholeMap(const HeatmapRequest& q, const MapHits& hits,
                            const std::vector<PlacedSensor>& placed,
                            const std::vector<SensorFrameT<double>>& frames,
                            const std::vector<MapFootprint>& footprints) {
  const HeatmapLayout& L = hits.layout;
  const FieldColours fc = MakeFieldColours(q, placed);
  const draw::Style st{L.ui};
  HeatmapImage out;
  out.layout = L;
  out.legend = fc.legend;
  const bool overview = q.field == HeatmapField::kOverview;
  const PointResults& pr = q.evaluation.points;
  const std::vector<std::uint8_t> colours = PixelColours(
      hits, q.peers, [&](std::uint32_t t) { return fc.Colour(t); },
      [&](std::uint32_t t) { return overview && pr.k[t] == 0; });
  if (q.peers && !q.peers->Root()) return out;  // the root draws
  cv::Mat img(L.image_height, L.image_width, CV_8UC3, draw::Bgr(kBackgroundColour));
  const MapCanvas canvas{q, hits, L, placed, frames, st, img, L.map_width, L.map_height};
  DrawSurface(canvas, colours);
  for (std::size_t i = 0; i < placed.size(); ++i)
    DrawOutline(img, footprints[i], cv::Point(L.left, L.top), draw::Bgr(SensorColour(i)), st);
  if (q.paths) DrawPaths(canvas);
  const bool any_vertical = DrawMarkers(canvas);
  DrawTitle(canvas);
  LegendPanel panel = MakeLegendPanel(canvas);
  DrawLegend(canvas, out.legend, panel);
  DrawKey(canvas, any_vertical, panel);
  DrawScaleBar(canvas);
  out.png = draw::EncodeMapPng(img);
  if (q.keep_rgb) out.rgb = RgbBytes(img);
  return out;
}

}  // namespace

HeatmapImage RenderHeatmap(const HeatmapRequest& q) {
  std::optional<OwnedPoints> owned;  // on a part, for its own rays
  if (q.peers && (!q.hits || q.only_sensor >= 0)) owned.emplace(q.world);
  MapHits own;
  const MapHits* hits = q.hits;
  if (!hits) {
    own = CastMapHits(q.world, q.rays, ComputeHeatmapLayout(q.scene, q.world), q.peers,
                      owned ? &*owned : nullptr);
    hits = &own;
  }
  FLASHCOV_CHECK_LT(q.only_sensor, static_cast<int>(q.sensors.size()));
  FLASHCOV_CHECK_EQ(q.evaluation.points.coverage.size(), q.world.points.size());
  const std::vector<PlacedSensor> placed = PlaceSensors(q.sensors, q.world);
  const std::vector<SensorFrameT<double>> frames = SensorFrames(placed);
  std::vector<MapFootprint> footprints = FindFootprints(q.scene, placed, frames, *hits);
  if (q.only_sensor < 0) return RenderWholeMap(q, *hits, placed, frames, footprints);
  const SensorMapShared sh = MakeSensorMapShared(q, placed, frames, *hits, std::move(footprints));
  return RenderSensorMap(q, *hits, sh, placed, frames, q.only_sensor, owned ? &*owned : nullptr);
}

std::string RenderHeatmapPng(const HeatmapRequest& request) {
  return RenderHeatmap(request).png;
}

MapTimes RenderMaps(const HeatmapRequest& request, bool heatmap, bool sensor_maps,
                    const PngSink& emit, const MapProgressFn& progress) {
  using Clock = std::chrono::steady_clock;
  auto seconds = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  MapTimes times;
  if (!heatmap && !sensor_maps) return times;
  const auto t0 = Clock::now();
  FLASHCOV_CHECK_EQ(request.evaluation.points.coverage.size(), request.world.points.size());
  const std::vector<PlacedSensor> placed = PlaceSensors(request.sensors, request.world);
  const std::vector<SensorFrameT<double>> frames = SensorFrames(placed);
  const MapPeers* peers = request.peers;
  std::optional<OwnedPoints> owned;
  if (peers) owned.emplace(request.world);
  const OwnedPoints* own_points = owned ? &*owned : nullptr;
  MapHits own;
  const MapHits* hits = request.hits;
  if (!hits) {
    own = CastMapHits(request.world, request.rays,
                      ComputeHeatmapLayout(request.scene, request.world), peers, own_points);
    hits = &own;
  }
  std::vector<MapFootprint> footprints = FindFootprints(request.scene, placed, frames, *hits);
  SensorMapShared sh;
  if (sensor_maps)
    sh = MakeSensorMapShared(request, placed, frames, *hits, std::move(footprints));
  else
    sh.footprints = std::move(footprints);
  const double shared_s = seconds(t0, Clock::now());

  // The maps side by side (a map alone keeps few threads busy), heatmap.png first, a batch of a
  // few per thread at a time, handed on in order: the same bytes for any thread count, and the
  // memory of a batch whatever the sensor count. Isolated: a thread waiting inside one map's
  // parallel loops takes no other map, so at most one map per thread is being drawn.
  const std::size_t n_sensor_maps = sensor_maps ? placed.size() : 0;
  const std::size_t total = (heatmap ? 1 : 0) + n_sensor_maps;
  const std::size_t batch =
      2 * static_cast<std::size_t>(std::max(1, tbb::this_task_arena::max_concurrency()));
  std::vector<std::string> png(std::min(batch, total));
  double heatmap_job_s = 0;
  auto name_of = [&](std::size_t job) {
    return heatmap && job == 0 ? std::string("heatmap.png")
                               : "sensor_" + std::to_string(job - (heatmap ? 1 : 0)) + ".png";
  };
  auto render = [&](std::size_t job) {
    if (heatmap && job == 0) {
      const auto start = Clock::now();
      HeatmapRequest whole = request;
      whole.only_sensor = -1;
      std::string out = RenderWholeMap(whole, *hits, placed, frames, sh.footprints).png;
      heatmap_job_s = seconds(start, Clock::now());
      return out;
    }
    const int i = static_cast<int>(job - (heatmap ? 1 : 0));
    return RenderSensorMap(request, *hits, sh, placed, frames, i, own_points).png;
  };
  // Parts: one map after another on the calling thread, which takes part in each map's
  // exchanges; the root hands them on.
  for (std::size_t job = 0; peers && job < total; ++job) {
    std::string map = render(job);
    if (peers->Root()) emit(name_of(job), std::move(map));
    if (progress) progress(name_of(job), job + 1, total);
  }
  for (std::size_t first = 0; !peers && first < total; first += batch) {
    const std::size_t count = std::min(batch, total - first);
    ParallelForBlocks(count, [&](std::size_t b) {
      tbb::this_task_arena::isolate([&] { png[b] = render(first + b); });
    });
    for (std::size_t b = 0; b < count; ++b) {
      const std::string name = name_of(first + b);
      emit(name, std::move(png[b]));
      png[b] = std::string();
      if (progress) progress(name, first + b + 1, total);
    }
  }
  const double all_s = seconds(t0, Clock::now());
  // The shared work counts for heatmap.png when there is one; the maps overlap, so the sensor
  // maps get the rest of the wall time.
  times.heatmap_s = heatmap ? shared_s + heatmap_job_s : 0;
  times.sensor_maps_s = sensor_maps ? all_s - times.heatmap_s : 0;
  return times;
}

}  // namespace flashcov

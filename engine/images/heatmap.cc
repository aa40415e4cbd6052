#include "engine/images/heatmap.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/base/palette.h"
#include "engine/base/parallel.h"
#include "engine/images/draw.h"
#include "engine/output/output.h"
#include "sensors/error.h"
#include "sensors/measure.h"
#include "sensors/region.h"

namespace flashcov {

namespace {

constexpr int kRowsPerBlock = 8;           // map rows per parallel block (fixed: determinism)
constexpr double kUiReferenceSide = 1024;  // px of map side at which decorations have u = 1
constexpr double kUiMax = 2;
// Lambert shading: light from the north-west, above (the cartographic convention).
constexpr double kAmbient = 0.45, kDiffuse = 0.55;
constexpr double kShadeMin = 0.4, kShadeMax = 1.2;
// A height step between neighbouring pixels above max(kEdgeStepMin, kEdgeStepPerPixel ×
// resolution) is drawn as a dark line (the outline of a building); the per-pixel term keeps
// slopes up to about 68° free of lines.
constexpr double kEdgeStepMin = 0.5;  // m
constexpr double kEdgeStepPerPixel = 2.5;
constexpr double kEdgeDarken = 0.5;
constexpr double kCellPastel = 0.6;  // sensor field: cell colour = 0.6 palette + 0.4 white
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
  const double img_h =
      std::max(h, static_cast<double>(px(kMinPanelHeight))) + px(kMarginTop) + px(kMarginBottom);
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
  const auto [begin, end] = world.PointsOfTriangle(triangle);
  const std::uint32_t count = end - begin;
  if (count <= 1 || world.points.corners.empty()) return begin;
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
  constexpr int kMinDigits = 3;
  const int digits =
      std::max(kMinDigits, draw::DigitsToSeparate(lg.lo, lg.hi, (lg.hi - lg.lo) / kIntervals));
  for (double v : lg.tick_values)
    lg.tick_labels.push_back(draw::FormatSignificant(v, digits, /*keep_zeros=*/true));
}

FieldColours MakeFieldColours(const HeatmapRequest& q, const std::vector<PlacedSensor>& placed) {
  const TaskPoints& tp = q.world.points;
  const PointResults& pr = q.evaluation.points;
  const std::size_t n = tp.size();
  FLASHCOV_CHECK_EQ(pr.coverage.size(), n);
  const Evaluation& ev = q.evaluation;
  const double total = ev.total_area;
  FieldColours fc;
  fc.point.assign(n, draw::Bgr3(kNoSensorColour));
  HeatmapLegend& lg = fc.legend;
  auto entry = [&](const std::string& label, const Rgb& colour) {
    lg.entries.push_back(label);
    lg.entry_colours.push_back(colour);
  };
  // A continuous field: its range and colours over the points `each` visits, in increasing
  // index (each(f) calls f(t, value) for them).
  auto range = [&](const auto& each) {
    lg.continuous = true;
    lg.lo = kInf, lg.hi = -kInf;
    each([&](std::size_t, double v) { lg.lo = std::min(lg.lo, v), lg.hi = std::max(lg.hi, v); });
    lg.has_range = lg.lo <= lg.hi;
    if (!lg.has_range) lg.lo = lg.hi = 0;
    each([&](std::size_t t, double v) {
      fc.point[t] = draw::Bgr3(CoverageFieldColour(v, lg.lo, lg.hi));
    });
    SetContinuousTicks(lg);
  };

  if (q.only_sensor >= 0) {
    // One sensor: its own C = exp(−μ d_s) (eq. 28, V = 1) on the points it covers.
    const int i = q.only_sensor;
    const SensorFrameT<double> frame = MakeSensorFrame<double>(placed[i].pose);
    const SensorGeometry& g = q.scene.geometry[placed[i].model];
    // The points it covers (a city's few), with their C.
    std::vector<std::pair<std::size_t, double>> own;
    for (std::size_t t = 0; t < n; ++t)
      if (pr.k[t] > 0 && pr.CoveredBy(t, i))
        own.push_back({t, MeasurePoint<double>(g, frame, tp.Centroid(t), tp.Normal(t)).coverage});
    lg.heading = Printf("C of sensor %d where it covers", i);
    range([&](const auto& f) {
      for (const auto& [t, c] : own) f(t, c);
    });
    entry(Printf("not covered by sensor %d", i), kNoSensorColour);
    return fc;
  }

  switch (q.field) {
    case HeatmapField::kCoverage: {
      lg.heading = "max C = exp(-mu d_s)";
      range([&](const auto& f) {
        for (std::size_t t = 0; t < n; ++t)
          if (pr.Best(t) >= 0) f(t, pr.coverage[t]);
      });
      double none = 0;
      for (std::size_t t = 0; t < n; ++t)
        if (pr.Best(t) < 0) none += tp.area[t];
      entry("no sensor sees it  " + Percent(none, total), kNoSensorColour);
      break;
    }
    case HeatmapField::kCovered: {
      lg.heading = "covered by >= 1 sensor";
      for (std::size_t t = 0; t < n; ++t)
        fc.point[t] = draw::Bgr3(pr.k[t] > 0 ? kCoveredColour : kUncoveredColour);
      entry("covered  " + Percent(ev.covered_area, total), kCoveredColour);
      entry("not covered  " + Percent(total - ev.covered_area, total), kUncoveredColour);
      break;
    }
    case HeatmapField::kK: {
      lg.heading = "k: sensors covering";
      int k_max = 1;
      for (std::size_t t = 0; t < n; ++t) {
        fc.point[t] = draw::Bgr3(KColour(pr.k[t]));
        k_max = std::max<int>(k_max, pr.k[t]);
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
      double none = total;
      for (std::size_t t = 0; t < n; ++t)
        if (pr.Best(t) >= 0) fc.point[t] = draw::Bgr3(Pastel(SensorColour(pr.Best(t))));
      for (std::size_t i = 0; i < placed.size(); ++i) {
        entry(Printf("sensor %zu  ", i) + Percent(ev.sensors[i].cell_area, total),
              Pastel(SensorColour(i)));
        none -= ev.sensors[i].cell_area;
      }
      entry("none  " + Percent(std::max(0.0, none), total), kNoSensorColour);
      break;
    }
    case HeatmapField::kReason: {
      lg.heading = "why (not) covered";
      for (std::size_t t = 0; t < n; ++t) {
        FLASHCOV_CHECK_LT(pr.reason[t], kReasonCount);  // an evaluation with reasons
        fc.point[t] = draw::Bgr3(kReasonPalette[pr.reason[t]]);
      }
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
    case HeatmapField::kCoverage:
      return "max C over the sensors";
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

// The outline of a footprint mask, drawn with a dark casing so it shows on any colour.
void DrawOutline(cv::Mat& img, const cv::Mat& mask, cv::Point offset, const cv::Scalar& colour,
                 const draw::Style& st) {
  std::vector<std::vector<cv::Point>> contours;
  cv::Mat work = mask.clone();  // findContours may modify its input (OpenCV < 3.2)
  cv::findContours(work, contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  cv::drawContours(img, contours, -1, draw::kBlack, st.Thick(4), cv::LINE_8, cv::noArray(), INT_MAX,
                   offset);
  cv::drawContours(img, contours, -1, colour, st.Thick(2), cv::LINE_8, cv::noArray(), INT_MAX,
                   offset);
}

// A magnified copy of the map around a footprint (and its sensor) in `room`, when it gains at
// least kMinZoom; the zoomed area is framed on the map.
void DrawZoom(cv::Mat& img, const cv::Mat& mask, cv::Point marker, const HeatmapLayout& L,
              const draw::Style& st, const cv::Rect& room) {
  constexpr double kMinZoom = 1.5, kMaxZoom = 8, kPad = 0.15;
  const cv::Rect map_rect(L.left, L.top, L.map_width, L.map_height);
  cv::Rect box = cv::boundingRect(mask);
  if (box.area() == 0) return;
  box.x += L.left, box.y += L.top;
  box |= cv::Rect(marker.x - st.Px(10), marker.y - st.Px(10), st.Px(20), st.Px(20));
  const int pad = static_cast<int>(kPad * std::max(box.width, box.height)) + st.Px(10);
  box = cv::Rect(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad) & map_rect;
  const int label_h = st.Px(22);
  if (box.area() == 0 || room.width <= 0 || room.height <= label_h) return;
  const double zoom = std::min({static_cast<double>(room.width) / box.width,
                                static_cast<double>(room.height - label_h) / box.height, kMaxZoom});
  if (zoom < kMinZoom) return;
  cv::Mat inset;
  cv::resize(img(box), inset, cv::Size(), zoom, zoom, cv::INTER_NEAREST);
  const cv::Rect at(room.x, room.y + label_h, inset.cols, inset.rows);
  if ((at & cv::Rect(0, 0, img.cols, img.rows)) != at) return;
  draw::Text(img, Printf("zoom x%.1f on the framed area", zoom), {room.x, room.y + st.Px(14)},
             st.Font(0.42), draw::kBlack, st.Thick(1), room.width);
  inset.copyTo(img(at));
  cv::rectangle(img, at, draw::kDarkGrey, st.Thick(1));
  cv::rectangle(img, box, draw::kDarkGrey, st.Thick(1));
}

// What RenderHeatmap's steps share: the request, the map's first hits and layout, the placed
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

// 1. Surface colours: field colour × shade, dark where the height steps.
void DrawSurface(const MapCanvas& canvas, const std::vector<cv::Vec3b>& point_colour) {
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
        const std::uint32_t pt = hits->point[idx(r, c)];
        if (pt == kNoPoint) continue;
        const float z = hits->z[idx(r, c)];
        bool edge = false;
        const int nb[4][2] = {{r - 1, c}, {r + 1, c}, {r, c - 1}, {r, c + 1}};
        for (const auto& q2 : nb) {
          if (q2[0] < 0 || q2[0] >= H || q2[1] < 0 || q2[1] >= W) continue;
          const float zn = hits->z[idx(q2[0], q2[1])];
          if (std::isnan(zn) || std::abs(zn - z) > step) edge = true;
        }
        double f = hits->shade[idx(r, c)];
        if (edge) f *= kEdgeDarken;
        row[c] = Scale(point_colour[pt], f);
      }
    }
  });
  cv::rectangle(canvas.img, cv::Rect(L.left - 1, L.top - 1, W + 2, H + 2), draw::kDarkGrey, 1);
}

// 2. Footprints: surface pixels whose hit point lies in the sensor's D_E. Returns the
// per-sensor map's footprint (for its zoom), empty on the other maps.
cv::Mat DrawFootprints(const MapCanvas& canvas) {
  const HeatmapRequest& q = canvas.q;
  const HeatmapLayout& L = canvas.L;
  const MapHits* hits = &canvas.hits;
  const std::vector<PlacedSensor>& placed = canvas.placed;
  const std::vector<SensorFrameT<double>>& frames = canvas.frames;
  const int W = canvas.W, H = canvas.H;
  auto idx = [W](int r, int c) { return static_cast<std::size_t>(r) * W + c; };
  const cv::Point offset(L.left, L.top);
  cv::Mat selected_mask;  // the per-sensor map's footprint (for its zoom)
  for (std::size_t i = 0; i < placed.size(); ++i) {
    if (q.only_sensor >= 0 && static_cast<int>(i) != q.only_sensor) continue;
    const SensingRegion& region = q.scene.geometry[placed[i].model].region;
    cv::Mat mask(H, W, CV_8UC1, cv::Scalar(0));
    ParallelForBlocks(BlockCount(static_cast<std::size_t>(H), kRowsPerBlock), [&](std::size_t b) {
      const int r0 = static_cast<int>(b) * kRowsPerBlock, r1 = std::min(H, r0 + kRowsPerBlock);
      for (int r = r0; r < r1; ++r) {
        std::uint8_t* m = mask.ptr<std::uint8_t>(r);
        for (int c = 0; c < W; ++c) {
          const float z = hits->z[idx(r, c)];
          if (std::isnan(z)) continue;
          const Vec3 p(L.PixelX(c), L.PixelY(r), z);
          if (InSensingRegion(region, SensorFromWorld<double>(frames[i], p))) m[c] = 255;
        }
      }
    });
    DrawOutline(canvas.img, mask, offset, draw::Bgr(SensorColour(i)), canvas.st);
    if (q.only_sensor >= 0) selected_mask = mask;
  }
  return selected_mask;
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

// 4. Markers (the selected sensor last, on top). Returns whether a selected sensor's boresight
// is vertical (drawn as a ring, which the key then explains).
bool DrawMarkers(const MapCanvas& canvas) {
  const HeatmapRequest& q = canvas.q;
  const std::vector<SensorFrameT<double>>& frames = canvas.frames;
  bool any_vertical = false;
  for (std::size_t i = 0; i < canvas.placed.size(); ++i) {
    const bool selected = q.only_sensor < 0 || static_cast<int>(i) == q.only_sensor;
    if (selected &&
        std::hypot(frames[i].boresight.x(), frames[i].boresight.y()) < kVerticalBoresight)
      any_vertical = true;
    if (q.only_sensor >= 0 && selected) continue;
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
  p.px0 = L.left + canvas.W + st.Px(24);
  p.panel_w = L.image_width - p.px0 - st.Px(8);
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
        img, bar, [](double s) { return draw::Bgr3(CoverageFieldColour(s, 0.0, 1.0)); }, f,
        lg.tick_labels, st, p.font);
    y += bar_h + st.Px(10);
    draw::Text(img, "ends = data min, max", {p.px0, y + st.Px(12)}, st.Font(0.38), draw::kDarkGrey,
               st.Thick(1), p.panel_w);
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

}  // namespace

HeatmapImage RenderHeatmap(const HeatmapRequest& q) {
  MapHits own;
  const MapHits* hits = q.hits;
  if (!hits) {
    own = ComputeMapHits(q.scene, q.world, q.rays);
    hits = &own;
  }
  const HeatmapLayout& L = hits->layout;
  FLASHCOV_CHECK_LT(q.only_sensor, static_cast<int>(q.sensors.size()));
  FLASHCOV_CHECK_EQ(q.evaluation.points.coverage.size(), q.world.points.size());
  const std::vector<PlacedSensor> placed = PlaceSensors(q.sensors, q.world);
  const std::vector<SensorFrameT<double>> frames = SensorFrames(placed);
  const FieldColours fc = MakeFieldColours(q, placed);
  const draw::Style st{L.ui};

  HeatmapImage out;
  out.layout = L;
  out.legend = fc.legend;
  cv::Mat img(L.image_height, L.image_width, CV_8UC3, draw::Bgr(kBackgroundColour));
  const MapCanvas canvas{q, *hits, L, placed, frames, st, img, L.map_width, L.map_height};

  DrawSurface(canvas, fc.point);
  const cv::Mat selected_mask = DrawFootprints(canvas);
  if (q.paths) DrawPaths(canvas);
  const bool any_vertical = DrawMarkers(canvas);
  DrawTitle(canvas);
  LegendPanel panel = MakeLegendPanel(canvas);
  DrawLegend(canvas, out.legend, panel);
  DrawKey(canvas, any_vertical, panel);
  if (!selected_mask.empty())
    DrawZoom(img, selected_mask, MarkerAt(canvas, q.only_sensor), L, st,
             cv::Rect(panel.px0, panel.y + st.Px(16), panel.panel_w,
                      panel.panel_bottom - panel.y - st.Px(16)));
  DrawScaleBar(canvas);

  out.png = draw::EncodePng(img);
  return out;
}

std::string RenderHeatmapPng(const HeatmapRequest& request) {
  return RenderHeatmap(request).png;
}

}  // namespace flashcov

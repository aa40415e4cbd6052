// engine/heatmap, engine/depth, engine/sensor_mesh, engine/plots: images and meshes checked
// pixel by pixel on scenes with closed-form answers (engine/README.md, §8; apps/README.md outputs).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <set>

#include "engine/base/palette.h"
#include "engine/base/parallel.h"
#include "engine/coverage/evaluator.h"
#include "engine/images/depth.h"
#include "engine/images/heatmap.h"
#include "engine/images/plots.h"
#include "engine/images/png.h"
#include "engine/output/sensor_mesh.h"
#include "engine/world/scene.h"
#include "engine/world/task_points.h"
#include "sensors/error.h"
#include "test_util.h"

namespace flashcov {
namespace {
namespace fs = std::filesystem;

cv::Mat Decode(const std::string& png) {
  const std::vector<unsigned char> buf(png.begin(), png.end());
  return cv::imdecode(buf, cv::IMREAD_UNCHANGED);
}

Rgb PixelRgb(const cv::Mat& img, const std::array<int, 2>& colrow) {
  const cv::Vec3b bgr = img.at<cv::Vec3b>(colrow[1], colrow[0]);
  return {bgr[2], bgr[1], bgr[0]};
}

using test::Sub;

// Pyramid 60° × 40°, z ∈ [R_c, 8] with R_c = c · 10 ns / 2 ≈ 1.499 m (as test_evaluator.cc).
const char* kScene = R"(
scene:
  mesh: ground.obj
  origin: [0, 0, 0]
EXTRA
models:
  box:
    receiver_fov_deg: [60, 40]
    pixels: [64, 32]
    pulse_width_ns: 10
    nominal_range: 8
EMITTER
application:
  acceptable_view_angle_deg: 60
output:
  heatmap: {resolution: RESOLUTION}
sensors:
SENSORS
)";

struct Fixture : test::SceneFixture {
  Evaluation ev;
  void Evaluate() {
    Evaluator e(scene, world, rays.get());
    ev = e.Evaluate(PlaceSensors(scene.sensors, world), EvaluateOptions{});
  }
  HeatmapRequest Request(HeatmapField field) const {
    HeatmapRequest q(scene, world, *rays, scene.sensors, ev);
    q.field = field;
    q.title = "test";
    return q;
  }
};

std::unique_ptr<Fixture> Make(const std::string& sensors, const RawMesh& mesh,
                              const std::string& resolution = "0.1",
                              const std::string& emitter = "", const std::string& extra = "",
                              bool evaluate = true) {
  auto f = std::make_unique<Fixture>();
  std::string t =
      Sub(Sub(Sub(Sub(kScene, "SENSORS", sensors), "EMITTER", emitter), "RESOLUTION", resolution),
          "EXTRA", extra);
  f->Build(t, mesh);
  if (evaluate) f->Evaluate();
  return f;
}

// The task point under image pixel `px` of a map with layout `l`: the map's own first hit
// (not the nearest centroid, which need not be the triangle under the pixel).
std::uint32_t PointUnder(const Fixture& f, const HeatmapLayout& l, const std::array<int, 2>& px) {
  const MapHits hits = ComputeMapHits(f.world, *f.rays, l);
  const std::uint32_t t =
      hits.point[static_cast<std::size_t>(px[1] - l.top) * l.map_width + (px[0] - l.left)];
  EXPECT_NE(t, kNoPoint);
  return t == kNoPoint ? 0 : t;  // a failed probe still indexes a point
}

constexpr const char* kDown = "  - {model: box, position: [0, 0, 5], rotation_deg: [180, 0, 0]}";

// A 20 m × 10 m ground (0.1 m cells) and a wall x = 1, 0 ≤ z ≤ 2, across it.
RawMesh GroundAndWall() {
  RawMesh m;
  test::AddGrid(m, -10, -5, 10, 5, 0, 100);  // 0.2 m × 0.1 m cells
  test::AddWallX(m, 1.0, -5, 5, 0, 2);
  return m;
}

// ----------------------------------------------------------------------------------------------
// Heatmap layout

TEST(HeatmapLayout, SizeFollowsTheResolutionPlusFixedMargins) {
  auto f = Make(kDown, GroundAndWall(), "0.1", "", "", false);
  const HeatmapLayout l = ComputeHeatmapLayout(f->scene, f->world);
  EXPECT_EQ(l.map_width, 200);  // 20 m / 0.1 m
  EXPECT_EQ(l.map_height, 100);
  EXPECT_EQ(l.ui, 1.0);
  // Documented in heatmap.h: width = 16 + map + 340, height = 64 + max(map, 420) + 64.
  EXPECT_EQ(l.image_width, kMarginLeft + 200 + kMarginRight);
  EXPECT_EQ(l.image_height, kMarginTop + kMinPanelHeight + kMarginBottom);
  EXPECT_EQ(l.image_width, 556);
  EXPECT_EQ(l.image_height, 548);
  f->Evaluate();
  const cv::Mat img = Decode(RenderHeatmapPng(f->Request(HeatmapField::kCoverage)));
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 556);
  EXPECT_EQ(img.rows, 548);
  EXPECT_EQ(img.type(), CV_8UC3);

  // A taller map than the legend: height = 64 + map + 64. 0.02 m per px: 1000 × 500.
  auto g = Make(kDown, GroundAndWall(), "0.02", "", "", false);
  const HeatmapLayout l2 = ComputeHeatmapLayout(g->scene, g->world);
  EXPECT_EQ(l2.map_width, 1000);
  EXPECT_EQ(l2.map_height, 500);
  EXPECT_EQ(l2.image_height, kMarginTop + 500 + kMarginBottom);

  // auto: the longer side is 2048 px; decorations scale by u = 2048 / 1024 = 2.
  auto a = Make(kDown, GroundAndWall(), "auto", "", "", false);
  const HeatmapLayout la = ComputeHeatmapLayout(a->scene, a->world);
  EXPECT_EQ(la.map_width, 2048);
  EXPECT_EQ(la.map_height, 1024);
  EXPECT_NEAR(la.resolution, 20.0 / 2048, 1e-15);
  EXPECT_EQ(la.ui, 2.0);
  EXPECT_EQ(la.image_width, 2 * kMarginLeft + 2048 + 2 * kMarginRight);
  EXPECT_EQ(la.image_height,
            2 * kMarginTop + std::max(1024, 2 * kMinPanelHeight) + 2 * kMarginBottom);
}

TEST(HeatmapLayout, TooLargeImageIsAnInputError) {
  for (const char* res : {"0.001", "0.0015"}) {  // 20000 px wide; 13334 × 6667 px (> 64 Mpx)
    auto f = Make(kDown, GroundAndWall(), res, "", "", false);
    try {
      ComputeHeatmapLayout(f->scene, f->world);
      ADD_FAILURE() << "no error for resolution " << res;
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "s.yaml");
      EXPECT_EQ(e.key(), "output.heatmap.resolution");
      EXPECT_NE(e.reason().find("16384"), std::string::npos) << e.reason();
    }
  }
  auto ok = Make(kDown, GroundAndWall(), "0.002", "", "", false);  // 10000 × 5000: allowed
  EXPECT_EQ(ComputeHeatmapLayout(ok->scene, ok->world).map_width, 10000);
}

// ----------------------------------------------------------------------------------------------
// Heatmap pixels

TEST(Heatmap, CoveredAndShadowPixelsHaveTheirColours) {
  // The sensor at (0, 0, 5) looks down: footprint |x| ≤ 5 tan 30° = 2.89, |y| ≤ 5 tan 20° = 1.82;
  // the wall x = 1 (2 m high) hides the ground with 1 < x < 5/3 (test_evaluator.cc).
  auto f = Make(kDown, GroundAndWall());
  const HeatmapLayout l = ComputeHeatmapLayout(f->scene, f->world);
  // Probe points away from the footprint outline, the marker and its label.
  const auto covered = l.ImagePixel(-1.5, -1.2), shadow = l.ImagePixel(1.45, -1.2),
             outside = l.ImagePixel(-6, 3);
  {
    const cv::Mat img = Decode(RenderHeatmapPng(f->Request(HeatmapField::kCovered)));
    EXPECT_EQ(PixelRgb(img, covered), kCoveredColour);  // flat ground: shade exactly 1
    EXPECT_EQ(PixelRgb(img, shadow), kUncoveredColour);
    EXPECT_EQ(PixelRgb(img, outside), kUncoveredColour);
  }
  {
    const cv::Mat img = Decode(RenderHeatmapPng(f->Request(HeatmapField::kReason)));
    EXPECT_EQ(PixelRgb(img, covered), kReasonPalette[static_cast<int>(Reason::kCovered)]);
    EXPECT_EQ(PixelRgb(img, shadow), kReasonPalette[static_cast<int>(Reason::kOccluded)]);
    EXPECT_EQ(PixelRgb(img, outside), kReasonPalette[static_cast<int>(Reason::kOutsideFov)]);
  }
  {
    const cv::Mat img = Decode(RenderHeatmapPng(f->Request(HeatmapField::kK)));
    EXPECT_EQ(PixelRgb(img, covered), KColour(1));
    EXPECT_EQ(PixelRgb(img, shadow), KColour(0));
  }
  {
    // Coverage: the shadow is seen by no sensor (grey); the covered point has its C's colour.
    const HeatmapImage hm = RenderHeatmap(f->Request(HeatmapField::kCoverage));
    const cv::Mat img = Decode(hm.png);
    EXPECT_EQ(PixelRgb(img, shadow), kNoSensorColour);
    const std::uint32_t best = PointUnder(*f, l, covered);
    EXPECT_EQ(PixelRgb(img, covered),
              CoverageFieldColour(f->ev.points.coverage[best], hm.legend.lo, hm.legend.hi));
  }
  {
    // The sensor field: the visible ground is sensor 0's cell (pastel of its colour), the
    // shadow nobody's.
    const cv::Mat img = Decode(RenderHeatmapPng(f->Request(HeatmapField::kSensor)));
    EXPECT_NE(PixelRgb(img, covered), kNoSensorColour);
    EXPECT_EQ(PixelRgb(img, shadow), kNoSensorColour);
  }
  {
    // The per-sensor map, framed on its footprint and cell (its own layout): covered in the
    // colour of the sensor's own C, the shadow grey, the rest of its cell lighter.
    HeatmapRequest q = f->Request(HeatmapField::kCoverage);
    q.only_sensor = 0;
    const HeatmapImage one = RenderHeatmap(q);
    const cv::Mat img = Decode(one.png);
    const HeatmapLayout& s = one.layout;
    EXPECT_LT(s.resolution, l.resolution);  // finer than the whole map
    const auto covered0 = s.ImagePixel(-1.5, -1.2), shadow0 = s.ImagePixel(1.45, -1.2),
               outside0 = s.ImagePixel(-6, 3);
    const std::uint32_t best = PointUnder(*f, s, covered0);
    const SensorFrameT<double> frame =
        MakeSensorFrame<double>(PlaceSensors(f->scene.sensors, f->world)[0].pose);
    const double c0 =
        MeasurePoint<double>(f->scene.geometry[0], frame, f->world.points.Centroid(best),
                             f->world.points.Normal(best))
            .coverage;
    EXPECT_EQ(PixelRgb(img, covered0), CoverageFieldColour(c0, one.legend.lo, one.legend.hi));
    EXPECT_EQ(PixelRgb(img, shadow0), kNoSensorColour);
    EXPECT_EQ(PixelRgb(img, outside0), kOwnCellColour);
  }
  // Background (no surface) is white: the title margin, and nothing but the map is coloured.
  const cv::Mat img = Decode(RenderHeatmapPng(f->Request(HeatmapField::kCovered)));
  EXPECT_EQ(PixelRgb(img, {l.left + l.map_width / 2, l.top + l.map_height + 5}), kBackgroundColour);
}

TEST(Heatmap, FootprintOutlineFollowsTheSensingRegion) {
  // Along the row y = −1.2 the footprint edge is at x = −5 tan 30°: the outline is drawn there
  // in the sensor's colour (with a dark casing), not deep inside or outside.
  auto f = Make(kDown, GroundAndWall());
  const HeatmapLayout l = ComputeHeatmapLayout(f->scene, f->world);
  const cv::Mat img = Decode(RenderHeatmapPng(f->Request(HeatmapField::kCovered)));
  const int row = l.ImagePixel(0, -1.2)[1];
  const double edge_x = -5 * std::tan(DegToRad(30));
  int first_outline = -1;
  for (int c = l.ImagePixel(-4, 0)[0]; c < l.ImagePixel(-2, 0)[0]; ++c)
    if (PixelRgb(img, {c, row}) == SensorColour(0)) {
      first_outline = c;
      break;
    }
  ASSERT_GE(first_outline, 0);
  const double x_found = l.PixelX(first_outline - l.left);
  EXPECT_NEAR(x_found, edge_x, 3 * l.resolution);
}

TEST(Heatmap, ColourBarEndsAreTheDataRange) {
  auto f = Make(
      kDown + std::string("\n  - {model: box, position: [-4, 1, 6], rotation_deg: [190, 10, 0]}"),
      GroundAndWall());
  const HeatmapImage hm = RenderHeatmap(f->Request(HeatmapField::kCoverage));
  double lo = kInf, hi = -kInf;
  for (std::size_t t = 0; t < f->world.points.size(); ++t)
    if (f->ev.points.Best(t) >= 0)
      lo = std::min(lo, f->ev.points.coverage[t]), hi = std::max(hi, f->ev.points.coverage[t]);
  ASSERT_TRUE(hm.legend.continuous);
  ASSERT_TRUE(hm.legend.has_range);
  EXPECT_EQ(hm.legend.lo, lo);
  EXPECT_EQ(hm.legend.hi, hi);
  ASSERT_GE(hm.legend.tick_values.size(), 2u);
  EXPECT_EQ(hm.legend.tick_values.front(), lo);
  EXPECT_EQ(hm.legend.tick_values.back(), hi);
  ASSERT_EQ(hm.legend.tick_labels.size(), hm.legend.tick_values.size());
  // The end labels read back as the data's min and max (to their printed digits), distinct.
  const double span = hi - lo;
  EXPECT_NEAR(std::stod(hm.legend.tick_labels.front()), lo, 0.05 * span);
  EXPECT_NEAR(std::stod(hm.legend.tick_labels.back()), hi, 0.05 * span);
  EXPECT_NE(hm.legend.tick_labels.front(), hm.legend.tick_labels.back());
  std::set<std::string> distinct(hm.legend.tick_labels.begin(), hm.legend.tick_labels.end());
  EXPECT_EQ(distinct.size(), hm.legend.tick_labels.size());

  // The per-sensor map's bar spans that sensor's own C over the points it covers.
  HeatmapRequest q = f->Request(HeatmapField::kCoverage);
  q.only_sensor = 1;
  const HeatmapImage one = RenderHeatmap(q);
  const SensorFrameT<double> frame =
      MakeSensorFrame<double>(PlaceSensors(f->scene.sensors, f->world)[1].pose);
  double lo1 = kInf, hi1 = -kInf;
  for (std::size_t t = 0; t < f->world.points.size(); ++t) {
    if (!f->ev.points.CoveredBy(t, 1)) continue;
    const double c = MeasurePoint<double>(f->scene.geometry[0], frame, f->world.points.Centroid(t),
                                          f->world.points.Normal(t))
                         .coverage;
    lo1 = std::min(lo1, c), hi1 = std::max(hi1, c);
  }
  ASSERT_TRUE(one.legend.has_range);
  EXPECT_EQ(one.legend.lo, lo1);
  EXPECT_EQ(one.legend.hi, hi1);

  // Discrete fields have a legend naming each entry.
  const HeatmapImage reason = RenderHeatmap(f->Request(HeatmapField::kReason));
  EXPECT_FALSE(reason.legend.continuous);
  ASSERT_EQ(reason.legend.entries.size(), static_cast<std::size_t>(kReasonCount));
  for (int r = 0; r < kReasonCount; ++r)
    EXPECT_EQ(reason.legend.entries[r].rfind(ReasonName(static_cast<Reason>(r)), 0), 0u)
        << reason.legend.entries[r];
  const HeatmapImage k = RenderHeatmap(f->Request(HeatmapField::kK));
  ASSERT_GE(k.legend.entries.size(), 2u);
  EXPECT_EQ(k.legend.entries[0].rfind("k = 0", 0), 0u);
}

TEST(Heatmap, MaxEdgeLeafUnderEveryHitIsTheOneContainingIt) {
  // Two big triangles split five times (1024 leaves each, max_edge 0.7 m): random hits on
  // each triangle must land in the leaf whose corners contain them.
  RawMesh m;
  test::AddGrid(m, -10, -5, 10, 5, 0, 1);
  auto f = Make(kDown, m, "0.1", "", "  max_edge: 0.7", false);
  ASSERT_GT(f->world.points.size(), 2000u);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(0, 1);
  for (std::uint32_t tri = 0; tri < f->world.TriangleCount(); ++tri) {
    const Vec3 a = f->world.LocalVertex(f->world.triangles[3 * tri]);
    const Vec3 b = f->world.LocalVertex(f->world.triangles[3 * tri + 1]);
    const Vec3 c = f->world.LocalVertex(f->world.triangles[3 * tri + 2]);
    for (int s = 0; s < 2000; ++s) {
      double u = U(rng), v = U(rng);
      if (u + v > 1) u = 1 - u, v = 1 - v;
      const Vec3 p = (1 - u - v) * a + u * b + v * c;
      const std::uint32_t pt = TaskPointAtHit(f->world, tri, u, v, p);
      ASSERT_GE(pt, f->world.PointsOfTriangle(tri).first);
      ASSERT_LT(pt, f->world.PointsOfTriangle(tri).second);
      // Containment in the leaf (2D: the ground is flat).
      const double* k = &f->world.points.corners[9 * pt];
      auto side = [&](int i, int j) {
        return (k[3 * j] - k[3 * i]) * (p.y() - k[3 * i + 1]) -
               (k[3 * j + 1] - k[3 * i + 1]) * (p.x() - k[3 * i]);
      };
      const double area2 = std::abs(side(0, 1) + side(1, 2) + side(2, 0));
      EXPECT_GE(std::min({side(0, 1), side(1, 2), side(2, 0)}), -1e-9 * area2) << tri << " " << s;
    }
  }
}

TEST(Heatmap, SameBytesForAnyThreadCount) {
  auto f = Make(kDown, GroundAndWall(), "0.05");
  std::string one, all;
  {
    ThreadLimit limit(1);
    one = RenderHeatmapPng(f->Request(HeatmapField::kReason));
  }
  all = RenderHeatmapPng(f->Request(HeatmapField::kReason));
  EXPECT_EQ(one, all);
}

// ----------------------------------------------------------------------------------------------
// The maps' PNG encoder

TEST(MapPng, DecodesToTheSameImageAndTheSameBytesForAnyThreadCount) {
  std::mt19937 rng(7);
  // A 1 x 1 image, one strip exactly, a strip and a row, wide and odd; smooth areas and noise.
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{
           {1, 1}, {5, draw::kPngRowsPerStrip}, {37, draw::kPngRowsPerStrip + 1}, {1001, 333}}) {
    cv::Mat img(h, w, CV_8UC3);
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c) {
        const bool noisy = (r / 17 + c / 23) % 2 == 0;
        for (int k = 0; k < 3; ++k)
          img.at<cv::Vec3b>(r, c)[k] =
              noisy ? static_cast<std::uint8_t>(rng()) : static_cast<std::uint8_t>(40 * k + r % 7);
      }
    const std::string png = draw::EncodeMapPng(img);
    const cv::Mat back = Decode(png);
    ASSERT_EQ(back.type(), CV_8UC3) << w << " x " << h;
    ASSERT_EQ(back.size(), img.size());
    EXPECT_EQ(cv::norm(back, img, cv::NORM_INF), 0) << w << " x " << h;
    ThreadLimit limit(1);
    EXPECT_EQ(draw::EncodeMapPng(img), png) << w << " x " << h;
  }
}

// ----------------------------------------------------------------------------------------------
// The overview field and its palette

// CIE L*a*b* (D65) of an sRGB colour, optionally seen with a dichromacy (Machado et al. 2009,
// severity 1: the linear-RGB matrices for deuteranopia and protanopia).
enum class Vision { kNormal, kDeuteranopia, kProtanopia };
std::array<double, 3> Lab(const Rgb& c, Vision v = Vision::kNormal) {
  auto lin = [](double x) {
    x /= 255;
    return x <= 0.04045 ? x / 12.92 : std::pow((x + 0.055) / 1.055, 2.4);
  };
  double rgb[3] = {lin(c[0]), lin(c[1]), lin(c[2])};
  static constexpr double kDeut[3][3] = {{0.367322, 0.860646, -0.227968},
                                         {0.280085, 0.672501, 0.047413},
                                         {-0.011820, 0.042940, 0.968881}};
  static constexpr double kProt[3][3] = {{0.152286, 1.052583, -0.204868},
                                         {0.114503, 0.786281, 0.099216},
                                         {-0.003882, -0.048116, 1.051998}};
  if (v != Vision::kNormal) {
    const auto& m = v == Vision::kDeuteranopia ? kDeut : kProt;
    double o[3];
    for (int i = 0; i < 3; ++i)
      o[i] = std::clamp(m[i][0] * rgb[0] + m[i][1] * rgb[1] + m[i][2] * rgb[2], 0.0, 1.0);
    std::copy(o, o + 3, rgb);
  }
  const double x = 0.4124 * rgb[0] + 0.3576 * rgb[1] + 0.1805 * rgb[2];
  const double y = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
  const double z = 0.0193 * rgb[0] + 0.1192 * rgb[1] + 0.9505 * rgb[2];
  auto f = [](double t) { return t > 0.008856 ? std::cbrt(t) : 7.787 * t + 16.0 / 116; };
  const double fx = f(x / 0.9505), fy = f(y), fz = f(z / 1.089);
  return {116 * fy - 16, 500 * (fx - fy), 200 * (fy - fz)};
}
double DeltaE(const Rgb& a, const Rgb& b, Vision v) {
  const auto p = Lab(a, v), q = Lab(b, v);
  return std::hypot(p[0] - q[0], p[1] - q[1], p[2] - q[2]);
}

TEST(Palette, OverviewTonesStayDistinct) {
  // The uncovered tones and 21 samples of the covered ramp.
  std::vector<Rgb> ramp;
  for (int i = 0; i <= 20; ++i) ramp.push_back(OverviewRampColour(i / 20.0, 0, 1));
  double ramp_l_max = 0;
  for (const Rgb& c : ramp) ramp_l_max = std::max(ramp_l_max, Lab(c)[0]);
  for (int r = 1; r < kReasonCount; ++r) {
    // Greyscale: every uncovered tone is lighter than all of the ramp.
    EXPECT_GT(Lab(kMutedReasonPalette[r])[0], ramp_l_max + 8) << r;
    for (Vision v : {Vision::kNormal, Vision::kDeuteranopia, Vision::kProtanopia}) {
      for (int s = r + 1; s < kReasonCount; ++s)
        EXPECT_GE(DeltaE(kMutedReasonPalette[r], kMutedReasonPalette[s], v), 10)
            << r << " vs " << s << " vision " << static_cast<int>(v);
      for (const Rgb& c : ramp)
        EXPECT_GE(DeltaE(kMutedReasonPalette[r], c, v), 8)
            << r << " vs the ramp, vision " << static_cast<int>(v);
    }
  }
  // The ramp itself runs from dark to light (it reads in greyscale).
  for (std::size_t i = 1; i < ramp.size(); ++i) EXPECT_GT(Lab(ramp[i])[0], Lab(ramp[i - 1])[0]);
}

TEST(Heatmap, OverviewShowsCoveredOnTheRampAndTheRestByReason) {
  // The sensor looks down from 5 m: receiver pyramid |x| ≤ 5 tan 30° = 2.89, |y| ≤ 5 tan 20° =
  // 1.82; its emitter (70° × 30°) reaches |x| ≤ 5 tan 35° = 3.50 and |y| ≤ 5 tan 15° = 1.34.
  // Probes: covered ground, the wall's shadow (1 < x < 5/3), ground in the beam but outside the
  // pyramid (x = −3.2, y = −0.2: inside the elliptic cone), ground in the pyramid but outside
  // the beam (y = 1.6).
  auto f = Make(kDown, GroundAndWall(), "0.05", "    emitter_divergence_deg: [70, 30]");
  const HeatmapLayout l = ComputeHeatmapLayout(f->scene, f->world);
  struct Probe {
    double x, y;
    int reason;
  };
  const std::array<Probe, 4> probes = {{{-1.5, -1.0, static_cast<int>(Reason::kCovered)},
                                        {1.45, -1.0, static_cast<int>(Reason::kOccluded)},
                                        {-3.2, -0.2, static_cast<int>(Reason::kOutsideFov)},
                                        {-1.5, 1.6, static_cast<int>(Reason::kOutsideBeam)}}};
  const HeatmapImage hm = RenderHeatmap(f->Request(HeatmapField::kOverview));
  const cv::Mat img = Decode(hm.png);
  const PointResults& pr = f->ev.points;
  // The ramp's ends: the covered points' min and max of C.
  double lo = kInf, hi = -kInf;
  for (std::size_t t = 0; t < f->world.points.size(); ++t)
    if (pr.k[t] > 0) lo = std::min(lo, pr.coverage[t]), hi = std::max(hi, pr.coverage[t]);
  ASSERT_TRUE(hm.legend.has_range);
  EXPECT_EQ(hm.legend.lo, lo);
  EXPECT_EQ(hm.legend.hi, hi);
  std::vector<Rgb> seen;
  for (const Probe& p : probes) {
    const auto px = l.ImagePixel(p.x, p.y);
    const std::uint32_t t = PointUnder(*f, l, px);
    ASSERT_EQ(pr.reason[t], p.reason) << p.x << ", " << p.y;
    const Rgb want = p.reason == static_cast<int>(Reason::kCovered)
                         ? OverviewRampColour(pr.coverage[t], lo, hi)
                         : kMutedReasonPalette[p.reason];
    EXPECT_EQ(PixelRgb(img, px), want) << p.x << ", " << p.y;
    seen.push_back(PixelRgb(img, px));
  }
  // Under simulated deuteranopia the four regions stay apart.
  for (std::size_t a = 0; a < seen.size(); ++a)
    for (std::size_t b = a + 1; b < seen.size(); ++b)
      EXPECT_GE(DeltaE(seen[a], seen[b], Vision::kDeuteranopia), 10) << a << " vs " << b;
  // The legend: covered, then each reason with its share of the area, as report.json's
  // area_by_reason gives it (Percent: one decimal).
  ASSERT_EQ(hm.legend.entries.size(), static_cast<std::size_t>(kReasonCount));
  const double total = f->ev.total_area;
  for (int r = 0; r < kReasonCount; ++r) {
    const std::string& e = hm.legend.entries[r];
    if (r > 0) {
      EXPECT_NE(e.find(ReasonName(static_cast<Reason>(r))), std::string::npos) << e;
      EXPECT_EQ(hm.legend.entry_colours[r], kMutedReasonPalette[r]);
    }
    const double share = 100 * f->ev.area_by_reason[r] / total;
    char want[32];
    std::snprintf(want, sizeof want, "  %.1f %%", share);
    if (share > 0 && share < 0.1) std::snprintf(want, sizeof want, "  <0.1 %%");
    EXPECT_NE(e.find(want), std::string::npos) << e << " lacks " << want;
  }
  EXPECT_GT(f->ev.area_by_reason[static_cast<int>(Reason::kOutsideBeam)], 0);
  EXPECT_GT(f->ev.area_by_reason[static_cast<int>(Reason::kOccluded)], 0);
}

// A 200 m × 100 m ground and two sensors 120 m apart, each looking down from 5 m: a sensor's
// map frames its own footprint and cell (within 2 z_max = 16 m of it), not the whole ground.
TEST(SensorMap, FramedOnItsFootprintAndCell) {
  RawMesh ground;
  test::AddGrid(ground, -100, -50, 100, 50, 0, 200);  // 200 × 200 cells of 1 m × 0.5 m
  auto f = Make(
      "  - {model: box, position: [-60, 0, 5], rotation_deg: [180, 0, 0]}\n"
      "  - {model: box, position: [60, 10, 5], rotation_deg: [180, 0, 0]}",
      ground, "auto");
  const HeatmapLayout whole = ComputeHeatmapLayout(f->scene, f->world);
  for (int i = 0; i < 2; ++i) {
    HeatmapRequest q = f->Request(HeatmapField::kCoverage);
    q.only_sensor = i;
    const HeatmapImage one = RenderHeatmap(q);
    const HeatmapLayout& s = one.layout;
    const double cx = i == 0 ? -60 : 60, cy = i == 0 ? 0 : 10;
    const double x_lo = s.x0, x_hi = s.x0 + s.map_width * s.resolution;
    const double y_hi = s.y1, y_lo = s.y1 - s.map_height * s.resolution;
    // The footprint (|x − cx| ≤ 2.89, |y − cy| ≤ 1.82) is inside; the frame reaches at most
    // 16 m (the cell's reach) plus its padding from the sensor; the other sensor is outside.
    EXPECT_LT(x_lo, cx - 2.89);
    EXPECT_GT(x_hi, cx + 2.89);
    EXPECT_LT(y_lo, cy - 1.82);
    EXPECT_GT(y_hi, cy + 1.82);
    EXPECT_GT(x_lo, cx - 16 * 1.3);
    EXPECT_LT(x_hi, cx + 16 * 1.3);
    EXPECT_LT(std::max(s.map_width, s.map_height), whole.map_width);
    EXPECT_EQ(std::max(s.map_width, s.map_height), 600);
    EXPECT_LT(s.resolution, whole.resolution);
    // Its footprint outline at x = cx − 5 tan 30° along the row y = cy − 1.2, at the map's
    // finer resolution.
    const cv::Mat img = Decode(one.png);
    const int row = s.ImagePixel(cx, cy - 1.2)[1];
    int first_outline = -1;
    for (int c = s.ImagePixel(cx - 4, 0)[0]; c < s.ImagePixel(cx - 2, 0)[0]; ++c)
      if (PixelRgb(img, {c, row}) == SensorColour(i)) {
        first_outline = c;
        break;
      }
    ASSERT_GE(first_outline, 0) << i;
    EXPECT_NEAR(s.PixelX(first_outline - s.left), cx - 5 * std::tan(DegToRad(30)),
                3 * s.resolution);
  }
}

// RenderMaps: heatmap.png then sensor_<i>.png in order, the same bytes as one map at a time,
// for one thread or all.
TEST(SensorMap, RenderMapsEmitsEveryMapInOrder) {
  auto f = Make(
      kDown + std::string("\n  - {model: box, position: [-4, 1, 6], rotation_deg: [190, 10, 0]}"),
      GroundAndWall(), "0.05");
  const HeatmapRequest q = f->Request(HeatmapField::kReason);
  auto render = [&] {
    std::vector<std::pair<std::string, std::string>> maps;
    std::vector<std::size_t> done;
    RenderMaps(
        q, true, true,
        [&](const std::string& name, std::string png) { maps.emplace_back(name, std::move(png)); },
        [&](const std::string&, std::size_t d, std::size_t total) {
          EXPECT_EQ(total, 3u);
          done.push_back(d);
        });
    EXPECT_EQ(done, (std::vector<std::size_t>{1, 2, 3}));
    return maps;
  };
  const auto all = render();
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0].first, "heatmap.png");
  EXPECT_EQ(all[1].first, "sensor_0.png");
  EXPECT_EQ(all[2].first, "sensor_1.png");
  EXPECT_EQ(all[0].second, RenderHeatmapPng(q));
  for (int i = 0; i < 2; ++i) {
    HeatmapRequest one = q;
    one.only_sensor = i;
    EXPECT_EQ(all[1 + i].second, RenderHeatmapPng(one)) << i;
  }
  {
    ThreadLimit limit(1);
    EXPECT_EQ(render(), all);
  }
  std::vector<std::string> names;
  RenderMaps(q, false, true, [&](const std::string& name, std::string) { names.push_back(name); });
  EXPECT_EQ(names, (std::vector<std::string>{"sensor_0.png", "sensor_1.png"}));
}

TEST(Heatmap, PathsAndSharedHitsRender) {
  auto f =
      Make(kDown + std::string("\n  - {model: box, position: [-4, 1, 6], look_at: [-6, 2, 0]}"),
           GroundAndWall());
  const MapHits hits = ComputeMapHits(f->scene, f->world, *f->rays);
  std::vector<std::vector<Vec3>> paths = {{{-2, -2, 5}, {-1, -1, 5}, {0, 0, 5}},
                                          {{-8, 3, 6}, {-4, 1, 6}}};
  for (HeatmapField field : {HeatmapField::kCoverage, HeatmapField::kCovered, HeatmapField::kK,
                             HeatmapField::kSensor, HeatmapField::kReason}) {
    HeatmapRequest q = f->Request(field);
    const std::string cast_here = RenderHeatmapPng(q);
    q.hits = &hits;
    EXPECT_EQ(RenderHeatmapPng(q), cast_here) << HeatmapFieldName(field);
    q.paths = &paths;
    const cv::Mat img = Decode(RenderHeatmapPng(q));
    EXPECT_EQ(img.cols, hits.layout.image_width);
    // The start of sensor 1's path is marked in its colour.
    const auto start = hits.layout.ImagePixel(-8, 3);
    bool marked = false;
    for (int dy = -8; dy <= 8; ++dy)
      for (int dx = -8; dx <= 8; ++dx)
        marked |= PixelRgb(img, {start[0] + dx, start[1] + dy}) == SensorColour(1);
    EXPECT_TRUE(marked);
  }
}

// ----------------------------------------------------------------------------------------------
// sensors.ply

TEST(SensorMesh, ClosedOutwardAndOnTheBoundaryOfDE) {
  auto f = Make(kDown, GroundAndWall(), "0.1", "    emitter_divergence_deg: [50, 30]", "", false);
  for (bool cone : {false, true}) {
    SensorModel model = f->scene.models[0];
    if (!cone) model.emitter_divergence.reset();
    const DerivedRanges d = DeriveRanges(model, f->scene.app);
    const SensingRegion r = MakeSensingRegion(model, d);
    const TriangleMesh m = SensingRegionMesh(r);
    // Closed 2-manifold: every directed edge once, its reverse once.
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
    for (const auto& t : m.triangles)
      for (int k = 0; k < 3; ++k) ++edges[{t[k], t[(k + 1) % 3]}];
    for (const auto& [e, n] : edges) {
      EXPECT_EQ(n, 1);
      EXPECT_EQ(edges.count({e.second, e.first}), 1u);
    }
    // Every vertex on ∂D_E (Γ = 1), and the volume (divergence theorem) positive: outward.
    for (const Vec3& v : m.vertices) EXPECT_NEAR(GammaByExit(r, v), 1.0, 1e-9);
    double volume = 0;
    for (const auto& t : m.triangles)
      volume += m.vertices[t[0]].dot(m.vertices[t[1]].cross(m.vertices[t[2]])) / 6;
    if (!cone) {
      // The pyramid frustum: (4/3) tan(θa/2) tan(θe/2) (z_max³ − z_min³).
      const double exact =
          4.0 / 3 * r.tan_half_az * r.tan_half_el * (std::pow(r.z_max, 3) - std::pow(r.z_min, 3));
      EXPECT_NEAR(volume, exact, 0.03 * exact);
    } else {
      EXPECT_GT(volume, 0);
    }
  }
  const std::string ply = SensorsPly(f->scene, f->scene.sensors);
  EXPECT_EQ(ply.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  const TriangleMesh one = SensingRegionMesh(f->scene.geometry[0].region);
  EXPECT_NE(ply.find("element vertex " + std::to_string(one.vertices.size()) + "\n"),
            std::string::npos);
  EXPECT_NE(ply.find("element face " + std::to_string(one.triangles.size()) + "\n"),
            std::string::npos);
  EXPECT_NE(ply.find("property double x\n"), std::string::npos);
  EXPECT_NE(ply.find("property uchar red\n"), std::string::npos);
  // The first vertex is the far pole (0, 0, z_max) of the sensor frame, in file coordinates:
  // the sensor at (0, 0, 5) looking down puts it at (0, 0, 5 − z_max).
  const std::size_t body = ply.find("end_header\n") + 11;
  double xyz[3];
  std::memcpy(xyz, ply.data() + body, 24);
  EXPECT_NEAR(xyz[0], 0, 1e-9);
  EXPECT_NEAR(xyz[1], 0, 1e-9);
  EXPECT_NEAR(xyz[2], 5 - f->scene.ranges[0].z_max, 1e-9);
  const std::size_t expected =
      body + one.vertices.size() * (24 + 3 + 4) + one.triangles.size() * (1 + 12 + 4);
  EXPECT_EQ(ply.size(), expected);
}

// ----------------------------------------------------------------------------------------------
// Depth images (sensors/README.md, "Depth image")

TEST(Depth, ScaleIsAMillimetreUnlessTheRangeWouldOverflow) {
  EXPECT_EQ(DepthScaleFor(48.95), 0.001);  // the VU8: 34 m · sqrt(1 + tan²46° + tan²1.5°)
  EXPECT_EQ(DepthScaleFor(65.535), 0.001);
  EXPECT_EQ(DepthScaleFor(65.6), 0.002);
  EXPECT_EQ(DepthScaleFor(200), 0.005);
  EXPECT_DOUBLE_EQ(DepthScaleFor(1000), 0.02);
}

// The expected PNG value of a sensor-frame direction d hitting at range r, by sensors/README.md,
// "Depth image", computed here from the region's definition (eq. 13-18) rather than the library's
// membership test.
int ExpectedValue(const Scene& scene, const Vec3& d, double r) {
  const SensorModel& m = scene.models[0];
  const DerivedRanges& rg = scene.ranges[0];
  const Vec3 p = r * d;
  const double ta = std::tan(m.receiver_fov_azimuth / 2),
               te = std::tan(m.receiver_fov_elevation / 2);
  bool in = p.z() >= rg.z_min && p.z() <= rg.z_max && std::abs(p.x()) <= p.z() * ta &&
            std::abs(p.y()) <= p.z() * te;
  if (m.emitter_divergence) {
    const double la = std::tan((*m.emitter_divergence)[0] / 2),
                 le = std::tan((*m.emitter_divergence)[1] / 2);
    in = in && p.x() * p.x() / (la * la) + p.y() * p.y() / (le * le) <= p.z() * p.z();
  }
  if (!in) return 0;
  const double r_q = rg.R_c * std::floor(r / rg.R_c);
  return static_cast<int>(std::lround(r_q / 0.001));
}

TEST(Depth, PlaneAtAKnownDistance) {
  // Ground z = 0 (40 m × 40 m), the sensor 5 m above it. Emitter 40° × 30° inside the 60° × 40°
  // receiver: corner pixels have no return. Down: every pixel at boresight depth 5 m; tilted by
  // 35°: the far rows lie beyond z_max = 8 m.
  RawMesh ground;
  test::AddGrid(ground, -20, -20, 20, 20, 0, 8);
  for (const std::string rot : {"[180, 0, 0]", "[145, 0, 0]", "[160, 15, 30]"}) {
    auto f = Make("  - {model: box, position: [0, 0, 5], rotation_deg: " + rot + "}", ground, "0.1",
                  "    emitter_divergence_deg: [40, 30]", "", false);
    const DepthImage img = RenderDepth(f->scene, f->world, *f->rays, 0);
    ASSERT_EQ(img.width, 64);
    ASSERT_EQ(img.height, 32);
    EXPECT_EQ(img.depth_scale, 0.001);
    const Mat3 R = RotationFromEuler<double>(f->scene.sensors[0].pose.euler);
    const SensingRegion& region = f->scene.geometry[0].region;
    int zeros_beam = 0, zeros_far = 0, returns = 0;
    for (int j = 0; j < img.height; ++j)
      for (int i = 0; i < img.width; ++i) {
        const Vec3 d = Vec3(region.tan_half_az * (2 * (i + 0.5) / img.width - 1),
                            region.tan_half_el * (2 * (j + 0.5) / img.height - 1), 1)
                           .normalized();
        const Vec3 dw = R * d;
        int want = 0;
        if (dw.z() < 0) {
          const double r = 5.0 / -dw.z();  // range to z = 0 along the ray
          want = ExpectedValue(f->scene, d, r);
          if (want == 0 && r * d.z() > 8)
            ++zeros_far;
          else if (want == 0)
            ++zeros_beam;
        }
        returns += want > 0;
        ASSERT_EQ(img.At(i, j), want) << rot << " pixel " << i << ", " << j;
        EXPECT_EQ(img.RangeAt(i, j),
                  want > 0 ? img.R_c * std::floor(5.0 / -dw.z() / img.R_c) : 0.0);
      }
    EXPECT_GT(returns, 100) << rot;
    EXPECT_GT(zeros_beam, 0) << rot;
    if (rot == "[145, 0, 0]") {
      EXPECT_GT(zeros_far, 10);
    }
    // The 16-bit PNG holds the same values.
    const cv::Mat png = Decode(DepthPng(img));
    ASSERT_EQ(png.type(), CV_16UC1);
    for (int j = 0; j < img.height; ++j)
      for (int i = 0; i < img.width; ++i) ASSERT_EQ(png.at<std::uint16_t>(j, i), img.At(i, j));
  }
  // Beyond z_max everywhere (9 m above the ground): no pixel returns.
  auto high = Make("  - {model: box, position: [0, 0, 9], rotation_deg: [180, 0, 0]}", ground,
                   "0.1", "", "", false);
  const DepthImage none = RenderDepth(high->scene, high->world, *high->rays, 0);
  for (std::uint16_t v : none.value) EXPECT_EQ(v, 0);
}

TEST(Depth, RowZeroIsTheTopOfTheImage) {
  // A sensor looking along +x with look_at: rows run downward (apps/README.md look_at: y = z × x).
  // A wall below the sensor's height shows in the bottom rows only.
  RawMesh low;
  test::AddWallX(low, 4, -3, 3, -2, -0.5);  // 4 m ahead, z ∈ [−2, −0.5]: below the boresight
  auto f =
      Make("  - {model: box, position: [0, 0, 0], look_at: [4, 0, 0]}", low, "0.1", "", "", false);
  const DepthImage img = RenderDepth(f->scene, f->world, *f->rays, 0);
  int top_returns = 0, bottom_returns = 0;
  for (int i = 0; i < img.width; ++i) {
    top_returns += img.At(i, 0) > 0;
    bottom_returns += img.At(i, img.height - 1) > 0;
  }
  EXPECT_EQ(top_returns, 0);
  EXPECT_EQ(bottom_returns, img.width);
}

// The paper's VU8 (Table I, Section V-A): 92° × 3°, 8 × 1 pixels, 20 ns (R_c = z_min = 2.998 m),
// emitter 100° × 3°, nominal range 34 m.
const char* kVu8Scene = R"(
scene:
  mesh: m.obj
  origin: [0, 0, 0]
models:
  vu8:
    receiver_fov_deg: [92, 3]
    emitter_divergence_deg: [100, 3]
    pixels: [8, 1]
    pulse_width_ns: 20
    nominal_range: 34
SPP
application:
  acceptable_view_angle_deg: 60
sensors:
  - {model: vu8, position: [0, 0, 0], look_at: [5, 0, 0]}
)";

struct Vu8 {
  Scene scene;
  World world;
  std::unique_ptr<RayScene> rays;
  Vu8(const RawMesh& m, int samples = 1) {
    scene = ParseScene(Sub(kVu8Scene, "SPP", "    samples_per_pixel: " + std::to_string(samples)),
                       "vu8.yaml", ".", {}, false);
    world = BuildWorld(scene, {m}, {"m.obj"});
    rays = std::make_unique<RayScene>(world.vertices_f.data(), world.vertices.size() / 3,
                                      world.triangles.data(), world.TriangleCount());
  }
  DepthImage Render(const Vec3& position) {
    scene.sensors[0].pose.position = position;
    return RenderDepth(scene, world, *rays, 0);
  }
};

// An axis-aligned box [x0, x1] × [y0, y1] × [z0, z1] with outward faces.
void AddBox(RawMesh& m, double x0, double x1, double y0, double y1, double z0, double z1) {
  const auto b = static_cast<std::uint32_t>(m.VertexCount());
  for (int k = 0; k < 8; ++k)
    m.positions.insert(m.positions.end(), {k & 1 ? x1 : x0, k & 2 ? y1 : y0, k & 4 ? z1 : z0});
  const std::uint32_t q[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                 {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  for (const auto& f : q)
    m.triangles.insert(m.triangles.end(),
                       {b + f[0], b + f[1], b + f[2], b + f[0], b + f[2], b + f[3]});
}

TEST(Depth, Vu8BoxAndWallShareAValueOnlyInOneTimerBin) {
  // The 15 × 20 × 60 cm box, front face 5 m ahead, centred on pixel 4's centre ray; a wall
  // behind it at boresight depth D. Pixels 3 and 4 look at ±x with the same |x|: pixel 3 sees
  // the wall at the range pixel 4 would see without the box.
  const double ta = std::tan(DegToRad(46));
  const double y4 = -5 * ta * (2 * 4.5 / 8 - 1);  // world y of pixel 4's ray at x = 5 (x_s → −y)
  const Vec3 d4 = Vec3(ta * (2 * 4.5 / 8 - 1), 0, 1).normalized();
  const double r_box = 5 / d4.z();
  const double R_c = kSpeedOfLight * 20e-9 / 2;
  int same = 0, different = 0;
  for (double D : {5.3, 5.8, 6.5, 7.5, 8.2, 8.7, 9.5, 11.0, 12.0, 14.5}) {
    RawMesh m;
    AddBox(m, 5.0, 5.15, y4 - 0.10, y4 + 0.10, -0.3, 0.3);
    test::AddWallX(m, D, -20, 20, -2, 2);
    Vu8 s(m);
    ASSERT_NEAR(s.scene.ranges[0].R_c, R_c, 1e-12);
    ASSERT_NEAR(s.scene.ranges[0].z_min, R_c, 1e-12);
    const DepthImage img = s.Render(Vec3::Zero());
    const double r_wall = D / d4.z();
    const int box_value = img.At(4, 0), wall_value = img.At(3, 0);
    ASSERT_GT(box_value, 0);
    ASSERT_GT(wall_value, 0);
    EXPECT_EQ(box_value, std::lround(R_c * std::floor(r_box / R_c) / 0.001));
    EXPECT_EQ(wall_value, std::lround(R_c * std::floor(r_wall / R_c) / 0.001));
    const bool one_bin = std::floor(r_box / R_c) == std::floor(r_wall / R_c);
    EXPECT_EQ(box_value == wall_value, one_bin) << D;
    if (r_wall - r_box > R_c) {
      EXPECT_NE(box_value, wall_value) << D;
    }
    (one_bin ? same : different) += 1;
  }
  EXPECT_GT(same, 0);       // the box is invisible against a wall in its timer bin
  EXPECT_GT(different, 3);  // and always seen against a wall more than R_c behind
}

// The extent of sensor positions (along `axis`, world) over which pixel (i, 0) sees `m`.
double DetectionInterval(Vu8& s, int axis, double from, double to, double step, int pixel) {
  double first = std::nan(""), last = std::nan("");
  for (double u = from; u <= to + 1e-12; u += step) {
    Vec3 p = Vec3::Zero();
    p[axis] = u;
    if (s.Render(p).At(pixel, 0) > 0) {
      if (std::isnan(first)) first = u;
      last = u;
    }
  }
  return last - first + step;  // the detected set spans [first − step/2, last + step/2]
}

TEST(Depth, Vu8LateralFootprintMatchesRhAndRvAtFiveMetres) {
  // The paper's resolution experiment (Fig. 6, 7): move a target across the beam and record
  // where pixel 4 sees it. With S × S sub-rays (S = 32) and a target R/S wide, the detection
  // interval is exactly the pixel's footprint at that depth, R_h(5) and R_v(5) (eq. 1, 2).
  constexpr int S = 32;
  const double Rh = LateralResolutionH(DegToRad(92), 8, 5.0);
  const double Rv = LateralResolutionV(DegToRad(3), 1, 5.0);
  EXPECT_NEAR(Rh, 1.2944, 1e-4);
  EXPECT_NEAR(Rv, 0.2618, 1e-4);
  {
    // A vertical post at x = 5, Rh / S wide, tall. Pixel 4 covers world y ∈ [−Rh, 0] at 5 m;
    // moving the sensor by +u in y moves the post by −u in the sensor's view.
    RawMesh m;
    test::AddWallX(m, 5, -Rh / S / 2, Rh / S / 2, -1, 1);
    Vu8 s(m, S);
    const double step = 0.004;
    EXPECT_NEAR(DetectionInterval(s, 1, -0.2, Rh + 0.2, step, 4), Rh, 1.5 * step);
  }
  {
    // A horizontal slat at x = 5, Rv / S high, 6 m wide; moved through the elevation.
    RawMesh m;
    test::AddWallX(m, 5, -3, 3, -Rv / S / 2, Rv / S / 2);
    Vu8 s(m, S);
    const double step = 0.002;
    EXPECT_NEAR(DetectionInterval(s, 2, -0.25, 0.25, step, 4), Rv, 1.5 * step);
  }
}

TEST(Depth, SidecarHasTheContractFields) {
  RawMesh m;
  test::AddWallX(m, 6, -20, 20, -2, 2);
  Vu8 s(m);
  const DepthImage img = s.Render(Vec3::Zero());
  const std::string json = DepthJson(s.scene, img);
  for (const char* k : {"depth_scale", "R_c", "width", "height", "sensor", "model",
                        "receiver_fov_deg", "position", "rotation_deg", "z_min", "z_max"})
    EXPECT_NE(json.find("\"" + std::string(k) + "\":"), std::string::npos) << k;
  EXPECT_NE(json.find("\"depth_scale\": 0.001"), std::string::npos);
  const cv::Mat preview = Decode(DepthPreviewPng(s.scene, img, "t"));
  ASSERT_FALSE(preview.empty());
  EXPECT_GE(preview.cols, 8 * 64);  // 8 × 1 is upscaled so a person can see it
}

// ----------------------------------------------------------------------------------------------
// History plot

TEST(Plots, HistoryPngDecodes) {
  std::vector<double> t, H, c;
  for (int i = 0; i <= 900; ++i) {
    t.push_back(0.1 * i);
    H.push_back(100 + 20 * (1 - std::exp(-0.05 * i * 0.1)));
    c.push_back(0.3 + 0.2 * (1 - std::exp(-0.04 * i * 0.1)));
  }
  const cv::Mat img = Decode(HistoryPng(t, H, c, "history"));
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1200);
  EXPECT_EQ(img.rows, 860);
  EXPECT_FALSE(Decode(HistoryPng({0}, {1}, {0.5}, "one sample")).empty());
  EXPECT_FALSE(Decode(HistoryPng({}, {}, {}, "empty")).empty());
}

// ----------------------------------------------------------------------------------------------
// The commands

struct CliScene {
  fs::path dir, scene;
  explicit CliScene(const std::string& output = "") {
    dir = test::TempDir("images");
    test::WriteText(dir / "ground.obj", test::ObjText(GroundAndWall()));
    scene = dir / "scene.yaml";
    test::WriteText(scene, R"(scene:
  mesh: ground.obj
models:
  box:
    receiver_fov_deg: [60, 40]
    pixels: [64, 32]
    pulse_width_ns: 10
    nominal_range: 8
application:
  acceptable_view_angle_deg: 60
sensors:
  - {model: box, position: [0, 0, 5], rotation_deg: [180, 0, 0]}
  - {model: box, position: [-5, 1, 6], look_at: [-7, 2, 0]}
)" + output);
  }
  ~CliScene() { fs::remove_all(dir); }
};

TEST(ImagesCli, EvaluateWritesTheImagesAndSensorsPly) {
  CliScene s("output:\n  heatmap: {resolution: 0.05, field: reason}\n");
  const fs::path out = s.dir / "out";
  const auto r =
      test::RunCli("evaluate " + s.scene.string() + " --out " + out.string() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"heatmap.png", "sensor_0.png", "sensor_1.png", "sensors.ply"})
    ASSERT_TRUE(fs::exists(out / f)) << f;
  const cv::Mat img = cv::imread((out / "heatmap.png").string());
  EXPECT_EQ(img.cols, kMarginLeft + 400 + kMarginRight);
  // --no-occlusion still renders (the BVH is built for the images) and uncovers the shadow.
  const fs::path free = s.dir / "free";
  const auto r2 = test::RunCli("evaluate " + s.scene.string() + " --out " + free.string() +
                               " --no-occlusion --heatmap-field covered --quiet");
  ASSERT_EQ(r2.status, 0) << r2.err;
  const cv::Mat covered = cv::imread((free / "heatmap.png").string());
  const int col = kMarginLeft + static_cast<int>((1.47 + 10) / 0.05);  // (1.47, −1.22): shadow
  const int row = kMarginTop + static_cast<int>((5 + 1.22) / 0.05);
  const cv::Vec3b bgr = covered.at<cv::Vec3b>(row, col);
  EXPECT_EQ((Rgb{bgr[2], bgr[1], bgr[0]}), kCoveredColour);
  if (fs::exists(FLASHCOV_SHARED_DIR "/tools/check_outputs.py")) {
    const int rc = std::system(
        ("python3 " FLASHCOV_SHARED_DIR "/tools/check_outputs.py " + out.string() + " >/dev/null")
            .c_str());
    EXPECT_EQ(rc, 0);
  }
}

TEST(ImagesCli, FailedEvaluateWritesNothingAndKeepsOldFiles) {
  CliScene good;
  const fs::path out = good.dir / "out";
  ASSERT_EQ(test::RunCli("evaluate " + good.scene.string() + " --out " + out.string() + " --quiet")
                .status,
            0);
  const std::string before = test::ReadText(out / "heatmap.png");
  const std::string report = test::ReadText(out / "report.json");
  // The same folder, now with a map too large to draw: exit 2 naming the key; nothing changes.
  CliScene bad("output:\n  heatmap: {resolution: 0.0001}\n");
  const auto r = test::RunCli("evaluate " + bad.scene.string() + " --out " + out.string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("output.heatmap.resolution"), std::string::npos) << r.err;
  EXPECT_EQ(test::ReadText(out / "heatmap.png"), before);
  EXPECT_EQ(test::ReadText(out / "report.json"), report);
  for (const auto& e : fs::directory_iterator(out))
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
}

TEST(ImagesCli, DepthWritesThreeFilesAndRejectsABadSensor) {
  CliScene s;
  const fs::path out = s.dir / "depth";
  auto r = test::RunCli("depth " + s.scene.string() + " --sensor 99 --out " + out.string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--sensor"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("2 sensor"), std::string::npos) << r.err;
  EXPECT_EQ(test::CountLines(r.err), 1);
  EXPECT_FALSE(fs::exists(out));  // nothing written, not even the folder
  r = test::RunCli("depth " + s.scene.string() + " --sensor -1 --out " + out.string());
  EXPECT_EQ(r.status, 2);
  r = test::RunCli("depth " + s.scene.string() + " --sensor 1 --out " + out.string() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"depth_1.png", "depth_1.json", "depth_1_preview.png"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const cv::Mat png = cv::imread((out / "depth_1.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(png.type(), CV_16UC1);
  EXPECT_EQ(png.cols, 64);
  EXPECT_EQ(png.rows, 32);
  EXPECT_EQ(test::RunCli("depth --help").status, 0);
}

TEST(ImagesCli, BundledVu8BoxScene) {
  const fs::path scene = fs::path(FLASHCOV_SOURCE_DIR) / "data/scenes/vu8_box.yaml";
  const fs::path out = test::TempDir("vu8box");
  const auto r =
      test::RunCli("depth " + scene.string() + " --sensor 0 --out " + out.string() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  const cv::Mat png = cv::imread((out / "depth_0.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(png.cols, 8);
  ASSERT_EQ(png.rows, 1);
  // Pixel 4 sees the box (5.04 m: bin [R_c, 2 R_c)), its neighbours the wall 12 m away.
  const double R_c = kSpeedOfLight * 20e-9 / 2;
  EXPECT_EQ(png.at<std::uint16_t>(0, 4), std::lround(R_c / 0.001));
  EXPECT_EQ(png.at<std::uint16_t>(0, 3), std::lround(4 * R_c / 0.001));
  fs::remove_all(out);
}

}  // namespace
}  // namespace flashcov
